"""hga-campaign's options and what both of its modes share (offline and graph).

Both :mod:`hga_pointing.cli.campaign` (the command, and the offline mode) and
:mod:`hga_pointing.cli.orchestrator` (the graph mode, and the launch file's
arguments) read the campaign from these options.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from hga_pointing.ros_env import EXECUTORS
from hga_pointing.sequencing.actions import SequencerConfig
from hga_pointing.sim.world import WorldConfig

EXIT_NOT_MEASURED = 3
"""Exit status of a campaign that ran to its end but is not a result: a calibration used no
samples, (graph) a node never ran or never published one of its outputs, or (Monte Carlo) a run
failed (kept in the JSON with its error)."""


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
    parser.add_argument("--faults", type=Path,
                        help="faults injected in sim time (downlink_outages: start_days_from_launch, duration_s)")
    parser.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    parser.add_argument("--monte-carlo", type=int, metavar="N", default=0,
                        help="N offline runs over all cores, truth drawn from the prior unless --truth is given")
    add_engine_arguments(parser, "Monte Carlo: the runs")
    parser.add_argument("--json", type=Path, help="write the results here")
    parser.add_argument("--max-calibrations", type=int, default=None, help="stop after this many calibrations")
    parser.add_argument("--short", type=int, metavar="POINTS", default=None,
                        help="shortened patterns with this many points (tests, demos)")
    parser.add_argument("--short-dwell", type=float, default=60.0, help="dwell of a shortened pattern's points, s")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    # graph-only options
    parser.add_argument("--speedup", type=float, default=0.0,
                        help="graph: sim seconds per wall second, at most (lockstep; 0, the default: as fast as "
                             "the graph runs) or exactly (--free-running, which needs > 0)")
    parser.add_argument("--free-running", action="store_true",
                        help="graph: sim time runs against the wall clock at --speedup instead of in lockstep "
                             "(hardware or a human in the loop); the result then depends on the machine's speed")
    parser.add_argument("--bags", type=Path, default=Path("bags"), help="graph: where to record the campaign bag")
    parser.add_argument("--name", default=None, help="graph: campaign (bag directory) name")
    parser.add_argument("--report", type=Path, default=None, help="write the figures and report.md here")
    parser.add_argument("--executor", choices=EXECUTORS, default="auto",
                        help="graph: rclpy executor of every node (auto: the EventsExecutor for the nodes "
                             "in lockstep, the SingleThreadedExecutor for the others; the benchmark "
                             "measures the choice)")
    parser.add_argument("--no-record", action="store_true", help="graph: do not start the recorder")
    parser.add_argument("--node-param", action="append", default=[], metavar="NODE:NAME:=VALUE",
                        help="graph: set one ROS parameter of one node (VALUE in YAML; repeatable), "
                             "e.g. attitude_control:period_s:=2.0")
    parser.add_argument("--timeout-s", type=float, default=3600.0, help="graph: give up after this wall time")
    return parser


def add_engine_arguments(parser: argparse.ArgumentParser, what: str) -> None:
    """``--workers`` and ``--scheduler``: where ``what`` go (:func:`hga_pointing.engine.resolve_engine`)."""
    parser.add_argument("--workers", type=int, default=None,
                        help=f"{what} go to a local Dask cluster of this many worker processes (default: the "
                             "usable cores; 1: no cluster, in this process)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help=f"{what} go to the Dask cluster of this scheduler (tcp://host:8786; default: "
                             "$DASK_SCHEDULER_ADDRESS, else a local cluster)")


def sequencer_config(args: argparse.Namespace) -> SequencerConfig:
    if args.short is None:
        return SequencerConfig()
    return SequencerConfig(shortened_points=args.short, shortened_dwell_s=args.short_dwell)


def load_world(args: argparse.Namespace) -> WorldConfig:
    return WorldConfig.load(seed=args.seed, truth=args.truth, schedule=args.schedule, prior=args.prior,
                            models=args.models, mission=args.mission, faults=args.faults)


def write_json(path: Path, payload: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(payload, indent=1, sort_keys=False))
    tmp.replace(path)
