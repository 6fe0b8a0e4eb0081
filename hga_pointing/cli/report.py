"""``hga-report SOURCE [--out DIR]``: the memo's figures and tables from a campaign.

SOURCE is a campaign JSON (``hga-campaign --json``), a campaign bag
directory (``bags/<name>/`` with ``index.yaml`` and ``campaign.json``) or
one pass bag.  Writes PNG figures, ``report.md`` and ``report.html`` to DIR
(default: ``<SOURCE dir>/report``) and prints where the report is.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hga_pointing.errors import HgaError


def default_out_dir(source: Path) -> Path:
    """``<dir>/report`` for a directory SOURCE, ``<file stem>_report`` beside a file SOURCE."""
    return source / "report" if source.is_dir() else source.with_name(f"{source.stem}_report")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="hga-report", description=__doc__.splitlines()[0])
    parser.add_argument("source", type=Path, help="campaign JSON, campaign bag directory, or pass bag")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default beside SOURCE)")
    parser.add_argument("--no-html", action="store_true", help="write report.md only")
    args = parser.parse_args(argv)
    from hga_pointing.report.build import load_source, write_report

    try:
        source = load_source(args.source)
        result = write_report(source, args.out or default_out_dir(args.source), write_html=not args.no_html)
    except HgaError as exc:
        print(f"hga-report: {exc}", file=sys.stderr)
        return 2
    print(f"report: {result.markdown}" + (f" (HTML: {result.html})" if result.html else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
