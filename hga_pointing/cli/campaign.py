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
from hga_pointing.sequencing.actions import SequencerConfig
from hga_pointing.sim.world import WorldConfig


def run_offline_cli(args: argparse.Namespace) -> int:
    from hga_pointing.estimation.campaign import run_offline

    world = load_world(args)
    seq = sequencer_config(args)
    if args.monte_carlo:
        return monte_carlo_cli(args, world, seq)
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


def monte_carlo_cli(args: argparse.Namespace, world: WorldConfig, seq: SequencerConfig) -> int:
    """``--monte-carlo N``: the runs on the engine, the NEES table, the encounter scatter, failed runs."""
    from hga_pointing.engine import resolve_engine
    from hga_pointing.estimation.monte_carlo import run_monte_carlo

    engine = resolve_engine(args.scheduler, args.workers)
    mc = run_monte_carlo(world, args.monte_carlo, seq, draw_from_prior=args.truth is None, engine=engine,
                         progress=None if not args.quiet else False, max_calibrations=args.max_calibrations)
    where = engine.scheduler or ("this process" if engine.in_process else f"a LocalCluster of {engine.workers}")
    print(f"Monte Carlo: {mc['runs_completed']} of {mc['runs']} runs on {where} "
          f"in {mc['timing']['wall_time_s']:.1f} s")
    print("cal   mean NEES   95% band (11 dof)")
    for c in mc["calibrations"]:
        lo, hi = c["band_95"]
        print(f"{c['number']:3d}   {c['mean_nees']:8.2f}   [{lo:.2f}, {hi:.2f}] {'ok' if c['in_band'] else 'OUT'}")
    for name, enc in mc["encounters"].items():
        p, m = enc["predicted"], enc["monte_carlo"]
        print(f"{name}: 3-sigma semi-major predicted {p['ellipse_3sigma_semimajor_arcmin']:.2f} arcmin, "
              f"Monte Carlo {m['ellipse_3sigma_semimajor_arcmin']:.2f}; RMS/predicted sigma dish "
              f"{enc['rms_over_predicted']['dish']:.2f}, cross-dish {enc['rms_over_predicted']['cross_dish']:.2f} "
              f"(standard error {enc['standard_error_of_ratio']:.2f}, {enc['runs']} runs)")
    if args.json:
        write_json(args.json, {"monte_carlo": mc, "sources": world.sources, "seed": world.seed})
    for failed in mc["failed_runs"]:
        print(f"hga-campaign: Monte Carlo run {failed['run']} failed: {failed['error']}", file=sys.stderr)
    return EXIT_NOT_MEASURED if mc["failed_runs"] else 0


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
