"""hga-plan: predict a calibration schedule's encounter pointing knowledge, and optimise the schedule.

``hga-plan`` predicts, with the linearised filter and no simulation
(:mod:`hga_pointing.planning.predict`), the covariance after every calibration of
a schedule (default: Table A1) and the 3-sigma ellipses at Venus and Mercury.
Then it searches for a schedule that minimises the plan's objective under its
constraints (``config/plan.yaml``, :mod:`hga_pointing.planning.optimise`).  It
prints the two schedules' predicted ellipses side by side and writes the
optimised schedule as YAML that ``hga-campaign --schedule`` flies unchanged.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from hga_pointing.cli.campaign_options import add_engine_arguments
from hga_pointing.errors import HgaError
from hga_pointing.ros_env import stop_on_sigint


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hga-plan",
        description="Predict and optimise the HGA calibration schedule's pointing knowledge at the encounters "
                    "(linearised filter of JPL TM 33-740's estimator, no simulation).")
    parser.add_argument("--schedule", type=Path, help="the schedule to predict and start from (default: Table A1)")
    parser.add_argument("--plan", type=Path, help="constraints and objective (default: config/plan.yaml)")
    parser.add_argument("--prior", type=Path, help="a priori YAML (Table 3)")
    parser.add_argument("--models", type=Path, help="model settings YAML")
    parser.add_argument("--mission", type=Path, help="mission YAML (HGA clock/cone)")
    parser.add_argument("--predict-only", action="store_true", help="predict --schedule and stop")
    parser.add_argument("--out", type=Path, default=Path("out/plan_schedule.yaml"),
                        help="where to write the optimised schedule (default out/plan_schedule.yaml)")
    parser.add_argument("--json", type=Path, help="write both predictions and the search's figures here")
    add_engine_arguments(parser, "the candidate schedules")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    return parser


def schedule_yaml(schedule: Any, header: list[str]) -> str:
    """The schedule as ``config/schedule.yaml`` writes it (:func:`hga_pointing.config.load_schedule` reads it)."""
    lines = [f"# {line}" for line in header]
    lines.append("calibrations:")
    for c in schedule.calibrations:
        size = "" if c.half_size_rad is None else f", half_size_deg: {math.degrees(c.half_size_rad):.6g}"
        lines.append(f"  - {{number: {c.number}, day_from_launch: {c.day_from_launch:.5f}, "
                     f"solution: {c.solution.value}, pattern: {c.pattern.value}{size}}}")
    e = schedule.events
    lines += ["", "events:", f"  launch: {e.launch_day:g}", f"  venus: {e.venus_day:g}",
              f"  flip_flop: {e.flip_flop_day:g}", f"  mercury: {e.mercury_day:g}", ""]
    return "\n".join(lines)


def comparison_lines(named: list[tuple[str, Any]]) -> list[str]:
    """The predicted ellipses of several schedules, side by side (arcmin)."""
    width = max(len(n) for n, _ in named)
    out = [f"{'schedule':<{width}}  calibrations  {'Venus 3-sigma':>19}  {'Mercury 3-sigma':>19}",
           f"{'':<{width}}                {'semi-major/minor':>19}  {'semi-major/minor':>19}"]
    for name, prediction in named:
        cells = []
        for encounter in ("venus", "mercury"):
            e = prediction.encounters.get(encounter)
            cells.append(f"{'-':>19}" if e is None else
                         f"{e.ellipse_3sigma_semimajor_arcmin:>9.2f} / {e.ellipse_3sigma_semiminor_arcmin:<7.2f}")
        out.append(f"{name:<{width}}  {len(prediction.calibrations):>12}  {cells[0]}  {cells[1]}")
    return out


def calibration_lines(prediction: Any) -> list[str]:
    out = ["  cal   day       solution   pattern           half-size  samples  z7 sigma  z9 sigma (mrad)"]
    for p in prediction.calibrations:
        c = p.calibration
        size = "default" if c.half_size_rad is None else f"{math.degrees(c.half_size_rad):.3f} deg"
        out.append(f"  {c.number:>3}  {c.day_from_launch:9.4f}  {c.solution.value:<9}  {c.pattern.value:<17} "
                   f"{size:>9}  {sum(p.samples_per_point.values()):>7}  {p.sigma_table['z7']:8.3f}  "
                   f"{p.sigma_table['z9']:8.3f}")
    return out


def run(args: argparse.Namespace) -> int:
    from hga_pointing.config import load_plan_constraints
    from hga_pointing.engine import Session, resolve_engine
    from hga_pointing.planning.optimise import Planner
    from hga_pointing.planning.predict import SchedulePredictor
    from hga_pointing.sim.world import WorldConfig

    constraints = None if args.predict_only else load_plan_constraints(args.plan)
    world = WorldConfig.load(seed=0, schedule=args.schedule, prior=args.prior, models=args.models,
                             mission=args.mission)
    predictor = SchedulePredictor(world)
    given = predictor.predict(world.schedule.calibrations)
    label = "given" if args.schedule else "Table A1"
    if args.predict_only:
        for line in comparison_lines([(label, given)]) + calibration_lines(given):
            print(line)
        if args.json:
            _write(args.json, {"given": given.to_json(), "sources": world.sources})
        return 0
    assert constraints is not None
    progress = None if args.quiet else (lambda line: print(f"hga-plan: {line}", flush=True))
    with Session(resolve_engine(args.scheduler, args.workers)) as session:
        result = Planner(world, constraints, predictor, progress=progress, session=session).optimise()
    for line in comparison_lines([(label, given), ("optimised", result.prediction)]):
        print(line)
    print("optimised schedule:")
    for line in calibration_lines(result.prediction):
        print(line)
    print(f"objective ({constraints.objective}): {result.start_objective_arcmin:.3f} arcmin at the start, "
          f"{result.objective_arcmin:.3f} optimised; {result.schedules_evaluated} schedules, "
          f"{result.passes_predicted} passes predicted in {result.wall_time_s:.0f} s")
    print(f"binding constraints: {', '.join(result.binding) or 'none'}")
    header = [f"Generated by hga-plan: objective {constraints.objective}, predicted 3-sigma semi-major "
              f"Venus {result.prediction.semimajor_3sigma_arcmin('venus'):.2f} arcmin, "
              f"Mercury {result.prediction.semimajor_3sigma_arcmin('mercury'):.2f} arcmin.",
              f"Constraints: {args.plan or 'config/plan.yaml'}; start: {args.schedule or 'config/schedule.yaml'}.",
              "Each day_from_launch centres the pass in the DSS-14 view period rising that day."]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(schedule_yaml(result.schedule, header), encoding="utf-8")
    print(f"wrote {args.out} (fly it: hga-campaign --offline --schedule {args.out})")
    if args.json:
        _write(args.json, {"given": given.to_json(), "optimised": result.prediction.to_json(),
                           "objective": constraints.objective, "objective_arcmin": result.objective_arcmin,
                           "start_objective_arcmin": result.start_objective_arcmin,
                           "schedules_evaluated": result.schedules_evaluated,
                           "passes_predicted": result.passes_predicted, "sweeps": result.sweeps,
                           "binding": list(result.binding), "wall_time_s": result.wall_time_s,
                           "schedule": str(args.out), "sources": world.sources})
    return 0


def _write(path: Path, payload: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(payload, indent=1), encoding="utf-8")
    print(f"wrote {path}")


def main(argv: list[str] | None = None) -> int:
    stop_on_sigint()
    args = build_parser().parse_args(argv)
    try:
        return run(args)
    except HgaError as exc:
        print(f"hga-plan: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
