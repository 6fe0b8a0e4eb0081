"""hga-campaign: run the MVM'73 calibration campaign (Table A1).

``hga-campaign --offline`` runs it on the pure core (no ROS); without
``--offline`` it runs the node graph (every node its own process) through the
orchestrator in :mod:`hga_pointing.cli.orchestrator`.  Both print the same
per-calibration summary beside the memo's numbers and write the same JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from hga_pointing.errors import HgaError
from hga_pointing.ros_env import stop_on_sigint
from hga_pointing.estimation.summary import summary_lines, unmeasured_calibrations
from hga_pointing.sequencing.sequencer import SequencerConfig
from hga_pointing.sim.world import WorldConfig

EXIT_NOT_MEASURED = 3
"""Exit status of a campaign that ran to its end but is not a result: a calibration used no
samples, or (graph) a node never ran or never published one of its outputs."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hga-campaign",
        description="Run the Mariner 10 HGA pointing-calibration campaign (JPL TM 33-740, Table A1).",
    )
    parser.add_argument("--offline", action="store_true", help="run on the pure core, without ROS")
    parser.add_argument("--truth", type=Path, help="truth YAML (z1_mrad ... z9_mrad, z10_per_rad, z11_offset_dbm)")
    parser.add_argument("--schedule", type=Path, help="schedule YAML (calibrations: number, day, solution, pattern)")
    parser.add_argument("--prior", type=Path, help="a priori YAML (Table 3)")
    parser.add_argument("--models", type=Path, help="model settings YAML")
    parser.add_argument("--mission", type=Path, help="mission YAML (HGA clock/cone)")
    parser.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    parser.add_argument("--monte-carlo", type=int, metavar="N", default=0,
                        help="N offline runs over all cores, truth drawn from the prior unless --truth is given")
    parser.add_argument("--workers", type=int, default=None, help="Monte Carlo worker processes (default: all cores)")
    parser.add_argument("--json", type=Path, help="write the results here")
    parser.add_argument("--max-calibrations", type=int, default=None, help="stop after this many calibrations")
    parser.add_argument("--short", type=int, metavar="POINTS", default=None,
                        help="shortened patterns with this many points (tests, demos)")
    parser.add_argument("--short-dwell", type=float, default=60.0, help="dwell of a shortened pattern's points, s")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    # graph-only options
    parser.add_argument("--speedup", type=float, default=360.0, help="graph: sim seconds per wall second")
    parser.add_argument("--bags", type=Path, default=Path("bags"), help="graph: where to record the campaign bag")
    parser.add_argument("--name", default=None, help="graph: campaign (bag directory) name")
    parser.add_argument("--report", type=Path, default=None, help="write the figures and report.md here")
    parser.add_argument("--executor", choices=("single", "multi", "events"), default="single",
                        help="graph: rclpy executor of every node (the benchmark measures the choice)")
    parser.add_argument("--no-record", action="store_true", help="graph: do not start the recorder")
    parser.add_argument("--node-param", action="append", default=[], metavar="NODE:NAME:=VALUE",
                        help="graph: set one ROS parameter of one node (VALUE in YAML; repeatable), "
                             "e.g. attitude_control:period_s:=2.0")
    parser.add_argument("--timeout-s", type=float, default=3600.0, help="graph: give up after this wall time")
    return parser


def sequencer_config(args: argparse.Namespace) -> SequencerConfig:
    if args.short is None:
        return SequencerConfig()
    return SequencerConfig(shortened_points=args.short, shortened_dwell_s=args.short_dwell)


def load_world(args: argparse.Namespace) -> WorldConfig:
    return WorldConfig.load(seed=args.seed, truth=args.truth, schedule=args.schedule, prior=args.prior,
                            models=args.models, mission=args.mission)


def write_json(path: Path, payload: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(payload, indent=1, sort_keys=False))
    tmp.replace(path)


def run_offline_cli(args: argparse.Namespace) -> int:
    from hga_pointing.estimation.campaign import run_monte_carlo, run_offline

    world = load_world(args)
    seq = sequencer_config(args)
    if args.monte_carlo:
        mc = run_monte_carlo(world, args.monte_carlo, seq, draw_from_prior=args.truth is None, workers=args.workers)
        print(f"Monte Carlo: {mc['runs']} runs on {mc['workers']} workers in {mc['wall_time_s']:.1f} s")
        print("cal   mean NEES   95% band (11 dof)")
        for c in mc["calibrations"]:
            lo, hi = c["band_95"]
            print(f"{c['number']:3d}   {c['mean_nees']:8.2f}   [{lo:.2f}, {hi:.2f}] {'ok' if c['in_band'] else 'OUT'}")
        if args.json:
            write_json(args.json, {"monte_carlo": mc, "sources": world.sources, "seed": world.seed})
        return 0
    progress = None if args.quiet else (lambda line: print(line, flush=True))
    wall0 = time.perf_counter()
    run = run_offline(world, seq, progress, args.max_calibrations)
    payload = {"mode": "offline", **run.to_json(), "sources": world.sources}
    for line in summary_lines(payload):
        print(line)
    print(f"offline campaign: {run.sim_time_s:.0f} s of sim time in {time.perf_counter() - wall0:.1f} s wall")
    if args.json:
        write_json(args.json, payload)
        print(f"wrote {args.json}")
    problems = unmeasured_calibrations(payload["calibrations"])
    for problem in problems:
        print(f"hga-campaign: not a result: {problem}", file=sys.stderr)
    return EXIT_NOT_MEASURED if problems else 0


def main(argv: list[str] | None = None) -> int:
    stop_on_sigint()
    args = build_parser().parse_args(argv)
    try:
        if args.offline or args.monte_carlo:
            return run_offline_cli(args)
        from hga_pointing.cli.orchestrator import run_graph_campaign

        return run_graph_campaign(args)
    except HgaError as exc:
        print(f"hga-campaign: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hga-campaign: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
