"""hga-campaign: run the MVM'73 calibration campaign (Table A1).

``hga-campaign --offline`` runs it on the pure core (no ROS); without
``--offline`` it runs the node graph (every node its own process) through the
orchestrator in :mod:`hga_pointing.cli.orchestrator`.  Both print the same
per-calibration summary beside the memo's numbers and write the same JSON.
"""

from __future__ import annotations

import argparse
import sys
import time

from hga_pointing.cli.campaign_options import (
    EXIT_NOT_MEASURED,
    build_parser,
    load_world,
    sequencer_config,
    write_json,
)
from hga_pointing.errors import HgaError
from hga_pointing.estimation.summary import summary_lines, unmeasured_calibrations
from hga_pointing.ros_env import stop_on_sigint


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
