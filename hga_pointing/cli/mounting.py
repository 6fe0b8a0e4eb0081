"""Search the HGA mounting (Table 1 clock alpha, cone beta) and write ``config/mission.yaml``.

The search itself is :func:`hga_pointing.model.mounting_search.search_mounting`;
this command prints its result and, with ``--write``, stores it in the
mission file's ``hga:`` section, keeping the other sections:

    python -m hga_pointing.cli.mounting [--write] [--path FILE] [--weight DEG_PER_DAY]
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import yaml

from hga_pointing.config import default_path, load_mission
from hga_pointing.constants import DEG
from hga_pointing.model.mission import CLOCK_KEY, CONE_KEY, HGA_SECTION, MISSION_YAML_NAME
from hga_pointing.model.mounting_search import DECIMALS, SHORTFALL_WEIGHT_DEG_PER_DAY, SearchResult, search_mounting


def mission_yaml_text(result: SearchResult, other_sections: dict[str, object] | None = None) -> str:
    """The ``config/mission.yaml`` text: a comment saying how, then ``hga:``."""
    score = result.score
    clock_deg = round(result.mounting.clock_alpha_rad / DEG, DECIMALS)
    cone_deg = round(result.mounting.cone_beta_rad / DEG, DECIMALS)
    header = [
        "# Mission configuration (hga_pointing).",
        "#",
        "# hga: the HGA clock alpha and cone beta of Table 1, constant for the whole",
        "# flight. The memo does not print them; they were chosen so that the nominal",
        "# Earth track (DE421 + patched-conic Lambert cruise) obeys Section II /",
        "# Table A1: primary only to day 75, both on day 111, secondary only from",
        "# day 135 to 150, each calibration's pair reachable; among those, maximise",
        "# range margin minus 1 deg per day lost from the (75, 135) both-usable window.",
        f"# Result: both usable from day {score.first_secondary_day:.1f} to day "
        f"{score.last_primary_day:.1f}; smallest margin {score.margin_rad / DEG:.1f} deg.",
        "# Rerun: python -m hga_pointing.cli.mounting --write",
    ]
    body: dict[str, object] = {HGA_SECTION: {CLOCK_KEY: clock_deg, CONE_KEY: cone_deg}}
    text = "\n".join(header) + "\n" + yaml.safe_dump(body, sort_keys=False)
    if other_sections:
        text += "\n" + yaml.safe_dump(other_sections, sort_keys=False)
    return text


def write_mission_yaml(result: SearchResult, path: Path) -> None:
    """Write ``result`` into the ``hga:`` section of ``path``, keeping other sections."""
    others: dict[str, object] = {}
    if path.is_file():
        parsed = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
        if isinstance(parsed, dict):
            others = {key: value for key, value in parsed.items() if key != HGA_SECTION}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(mission_yaml_text(result, others), encoding="utf-8")


def _describe(result: SearchResult) -> str:
    score = result.score
    return (
        f"clock alpha = {result.mounting.clock_alpha_rad / DEG:.2f} deg, "
        f"cone beta = {result.mounting.cone_beta_rad / DEG:.2f} deg\n"
        f"feasible coarse cells: {result.feasible_coarse_cells}\n"
        f"secondary first reachable on day {score.first_secondary_day:.2f}, "
        f"primary last reachable on day {score.last_primary_day:.2f} "
        f"(shortfall {score.shortfall_days:.2f} days)\n"
        f"smallest margin {score.margin_rad / DEG:.2f} deg, objective {score.objective_deg:.2f}\n"
        f"violations: {list(score.violations) or 'none'}"
    )


def main(argv: Sequence[str] | None = None) -> int:
    """CLI: run the search, print it, optionally write ``config/mission.yaml``."""
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--write", action="store_true", help="store the result in the mission file")
    parser.add_argument("--path", type=Path, default=None,
                        help=f"mission YAML file (default: the shipped config/{MISSION_YAML_NAME})")
    parser.add_argument("--weight", type=float, default=SHORTFALL_WEIGHT_DEG_PER_DAY,
                        help="deg of margin traded per day of window shortfall")
    args = parser.parse_args(argv)
    result = search_mounting(shortfall_weight_deg_per_day=args.weight)
    print(_describe(result))
    if args.write:
        path = args.path if args.path is not None else default_path(MISSION_YAML_NAME)
        write_mission_yaml(result, path)
        print(f"wrote {path}: {load_mission(path)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
