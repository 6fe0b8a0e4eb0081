"""``hga-report SOURCE [--out DIR]``: the memo's figures and tables from a campaign.

SOURCE is a campaign JSON (``hga-campaign --json``), a campaign bag
directory (``bags/<name>/`` with ``index.yaml`` and ``campaign.json``) or
one pass bag.  A Monte Carlo JSON (``hga-campaign --monte-carlo N --json``)
gives the encounter scatter beside the predicted ellipses
(:mod:`hga_pointing.report.monte_carlo`), with ``--plan`` an ``hga-plan
--json`` prediction beside them.  Writes PNG figures, ``report.md`` and ``report.html`` to DIR
(default: ``<SOURCE dir>/report``) and prints where the report is.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from hga_pointing.cli import frozen_at_exit
from hga_pointing.errors import HgaError


def default_out_dir(source: Path) -> Path:
    """``<dir>/report`` for a directory SOURCE, ``<file stem>_report`` beside a file SOURCE."""
    return source / "report" if source.is_dir() else source.with_name(f"{source.stem}_report")


def _json_or_none(path: Path) -> dict[str, Any] | None:
    """The JSON object in ``path``, or None when it is not a readable JSON file."""
    if not path.is_file():
        return None
    try:
        value = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return value if isinstance(value, dict) else None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="hga-report", description=__doc__.splitlines()[0])
    parser.add_argument("source", type=Path, help="campaign JSON, campaign bag directory, or pass bag")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default beside SOURCE)")
    parser.add_argument("--no-html", action="store_true", help="write report.md only")
    parser.add_argument("--plan", type=Path, default=None,
                        help="Monte Carlo SOURCE: an hga-plan --json file whose prediction is set beside the scatter")
    args = parser.parse_args(argv)
    from hga_pointing.report.build import load_source, markdown_to_html, write_report
    from hga_pointing.report.monte_carlo import is_monte_carlo, write_monte_carlo_report

    try:
        document = _json_or_none(args.source)
        if document is not None and is_monte_carlo(document):
            plan = None
            if args.plan is not None:
                planned = _json_or_none(args.plan)
                if planned is None or not ("optimised" in planned or "given" in planned):
                    raise HgaError(f"report: {args.plan} is not an hga-plan --json file")
                plan = planned.get("optimised") or planned["given"]
            out = args.out or default_out_dir(args.source)
            md, _ = write_monte_carlo_report(document, str(args.source), out, plan)
            html_path = None
            if not args.no_html:
                html_path = out / "report.html"
                html_path.write_text(markdown_to_html(md.read_text()))
            print(f"report: {md}" + (f" (HTML: {html_path})" if html_path else ""))
            return 0
        source = load_source(args.source)
        result = write_report(source, args.out or default_out_dir(args.source), write_html=not args.no_html)
    except HgaError as exc:
        print(f"hga-report: {exc}", file=sys.stderr)
        return 2
    print(f"report: {result.markdown}" + (f" (HTML: {result.html})" if result.html else ""))
    return 0


def run() -> int:
    """The executable (:func:`hga_pointing.cli.frozen_at_exit`)."""
    return frozen_at_exit(main)


if __name__ == "__main__":
    sys.exit(run())
