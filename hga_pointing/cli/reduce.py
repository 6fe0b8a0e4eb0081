"""hga-reduce: re-run the estimator on a recorded pass or campaign, with no DDS.

``hga-reduce BAG`` reads a pass bag (``bags/<campaign>/cal04_day062/``), a
whole campaign directory (its ``index.yaml`` lists the passes) or a bare
``.mcap``; reduces every calibration pass in it from the prior the live node
published at its start; prints the per-calibration result beside the
estimate recorded in the bag, and writes it as JSON with ``--json``.  For
the same inputs the reduction equals the live estimate to float round-off
(exit 1 otherwise with ``--check``); where the live node or the recorder
lost messages, the gaps each saw are printed beside the difference.

A pass bag is reduced together with the segments recorded just before and
after it (the campaign's ``index.yaml`` names them): inputs stamped after
the start of the pass may have been logged before the recording moved to
the pass, and the last inputs of the pass after it moved on.  A campaign's passes are
reduced that way side by side, one process per core (``--jobs``); each
gets the same inputs, so the same result, as in one read of the campaign.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hga_pointing import topics
from hga_pointing.cli import frozen_at_exit
from hga_pointing.errors import HgaError
from hga_pointing.estimation.campaign import pass_settings
from hga_pointing.estimation.reduction import ReducedPass, needs_decoding, pass_ends, reduce_messages
from hga_pointing.model.error_model import PARAMETER_NAMES, to_table_units
from hga_pointing.sequencing.actions import SequencerConfig
from hga_pointing.sim.world import WorldConfig

WANTED = (topics.ESTIMATE.name, topics.STATUS.name, topics.NAVIGATION.name, topics.ATTITUDE_TELEMETRY.name,
          topics.GIMBAL_TELEMETRY.name, topics.AGC_X.name, topics.DIAGNOSTICS.name)
CHECK_RELATIVE = 1.0e-9
"""--check: largest allowed |reduced - recorded| of a mean or covariance entry,
relative to the recorded entry (a mean entry: to the larger of |value| and its 1-sigma)."""


def bag_paths(source: Path, segments: list[str] | None = None) -> list[Path]:
    """The bag directories to read, in recording order (a pass bag of a campaign:
    with the segments before and after it; ``segments``: the campaign index's segment
    names, when the caller has read them already)."""
    from hga_pointing.bag.reader import list_passes, segment_dir

    if (source / "index.yaml").is_file():
        return [segment_dir(source, entry) for entry in list_passes(source)]
    campaign = source.parent
    if segments is None and (campaign / "index.yaml").is_file():
        segments = [entry.name for entry in list_passes(campaign)]
    if segments and source.name in segments:
        at = segments.index(source.name)
        return [campaign / name for name in segments[max(0, at - 1): at + 2]]
    return [source]


def pass_units(campaign: Path) -> list[tuple[list[Path], set[int]]] | None:
    """One (bags, calibration) unit per pass of a campaign directory, for reducing passes side by
    side: the pass with the segments :func:`bag_paths` reads for it as a pass bag.  None when that
    would not be the whole campaign read in order: a calibration recorded in more than one pass
    segment, or none at all.  The index is read once."""
    from hga_pointing.bag.passes import load_index

    index = load_index(campaign)
    passes = index.passes()
    numbers = [e.calibration_number for e in passes]
    if not passes or len(set(numbers)) != len(numbers):
        return None
    segments = [entry.name for entry in index.segments]
    return [(bag_paths(campaign / e.name, segments), {e.calibration_number}) for e in passes]


GC_THRESHOLDS = (100_000, 50, 1000)
"""Python's collector thresholds while reducing (default 700, 10, 10).  A reduction allocates
a few hundred thousand objects that live until its pass closes, and no reference cycles worth
collecting; at the default, the collections rescanning them took a sixth of a campaign's
reduction time."""


@contextmanager
def _few_collections() -> Iterator[None]:
    """:data:`GC_THRESHOLDS` inside, with what is alive on entry (the imports, the configuration)
    frozen out of every rescan; the caller's collector settings are back on exit."""
    before = gc.get_threshold()
    gc.freeze()
    gc.set_threshold(*GC_THRESHOLDS)
    try:
        yield
    finally:
        gc.set_threshold(*before)
        gc.unfreeze()


def _reduce_unit(unit: tuple[Any, Any, list[Path], set[int] | None]) -> tuple[list[ReducedPass], list[str]]:
    """Reduce the passes of one unit (a worker's job); with the problems found in its bags."""
    world, settings, paths, only = unit
    with _few_collections():
        readers = open_bags(paths)
        problems = [f"hga-reduce: {reader.path}: {problem}" for reader in readers for problem in reader.info.problems]
        return reduce_messages(world, settings, read_messages(readers), recorded_ends(readers), only=only), problems


def reduce_source(source: Path, world: Any, settings: Any, jobs: int) -> list[ReducedPass]:
    """Every pass of a bag, pass bag or campaign, in schedule order; the problems found in
    the bags (damage, a schema missing) are printed to stderr, once each, in recording order.

    With ``jobs`` > 1 and a campaign directory, its passes are reduced in
    that many worker processes (:func:`hga_pointing.workers.process_pool`), each pass with its neighbouring segments
    (:func:`pass_units`); a pass gets the same inputs, so the same result,
    as when the campaign is read in one go (``jobs`` 1)."""
    paths = bag_paths(source) if source.is_dir() else [source]
    units = pass_units(source) if jobs > 1 and (source / "index.yaml").is_file() else None
    if not units:
        reduced, problems = _reduce_unit((world, settings, paths, pass_numbers(source)))
        for line in problems:
            print(line, file=sys.stderr)
        return reduced
    from hga_pointing.workers import process_pool

    work = [(world, settings, unit_paths, only) for unit_paths, only in units]
    # Forked from this process where safe: the workers then have its imports already.
    with process_pool(min(jobs, len(work)), ["hga_pointing.cli.reduce"], inherit=True) as pool:
        done = list(pool.map(_reduce_unit, work))
    # A segment read for two passes has its problems found twice: printed once.
    for line in dict.fromkeys(line for _, problems in done for line in problems):
        print(line, file=sys.stderr)
    order = world.schedule.numbers
    reduced = [r for results, _ in done for r in results]
    return sorted(reduced, key=lambda r: order.index(r.number) if r.number in order else len(order))


def pass_numbers(source: Path) -> set[int] | None:
    """The calibrations a pass bag inside a campaign holds (None: report every pass read)."""
    from hga_pointing.bag.reader import list_passes

    campaign = source.parent
    if source.is_dir() and not (source / "index.yaml").is_file() and (campaign / "index.yaml").is_file():
        numbers = {e.calibration_number for e in list_passes(campaign, passes_only=True) if e.name == source.name}
        return numbers or None
    return None


def campaign_params(source: Path) -> dict[str, Any]:
    """The calibration node's parameters recorded beside the bags (params.yaml), if any."""
    for candidate in (source / "params.yaml", source.parent / "params.yaml"):
        if candidate.is_file():
            doc = yaml.safe_load(candidate.read_text()) or {}
            return dict((doc.get("calibration") or {}).get("ros__parameters") or {})
    return {}


def open_bags(paths: list[Path]) -> list[Any]:
    """A reader of every bag directory (damage tolerated: what is readable is reduced; what is
    wrong is in each reader's ``info.problems``)."""
    from hga_pointing.bag.reader import BagReader

    return [BagReader(path, allow_unclosed=True) for path in paths]


def read_messages(readers: list[Any], wanted: tuple[str, ...] = WANTED):  # type: ignore[no-untyped-def]
    """(topic, decoded message) pairs of every wanted topic, in log-time order per bag; a message
    the reduction would ignore whatever it holds (:func:`needs_decoding`) is not decoded."""
    for reader in readers:
        for message in reader.messages(wanted):
            if needs_decoding(message.topic, message.data):
                yield message.topic, reader.decode(message)


def recorded_ends(readers: list[Any]) -> dict[int, float]:
    """End stamp of every pass with a final estimate in the bags (read before the reduction)."""
    return pass_ends(msg for _, msg in read_messages(readers, (topics.ESTIMATE.name,)))


def _table(z: np.ndarray) -> dict[str, float]:
    return {name: float(v) for name, v in zip(PARAMETER_NAMES, to_table_units(z), strict=True)}


def pass_json(reduced: ReducedPass) -> dict[str, Any]:
    result = reduced.result
    return {
        "number": reduced.number,
        "estimate": _table(result.mean),
        "sigma": _table(np.sqrt(np.diag(result.cov))),
        "samples_used": result.samples_used,
        "samples_rejected": result.samples_rejected,
        "rejections": dict(result.rejections),
        "external_backlash_deg": {axis: float(np.degrees(b.value_rad)) for axis, b in result.backlash.items()},
        "recorded_estimate": None if reduced.recorded_mean is None else _table(reduced.recorded_mean),
        "recorded_samples_used": reduced.recorded_samples_used,
        "recorded_samples_rejected": reduced.recorded_samples_rejected,
        "max_difference_sigma": reduced.max_difference_sigma,
        "max_relative_difference": reduced.max_relative_difference,
        "end_s": reduced.end_s,
        "complete": reduced.complete,
        "bag_lost": dict(reduced.bag_lost),
        "live_lost": dict(reduced.live_lost),
        "late_start_s": reduced.late_start_s,
        "messages": reduced.messages,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="hga-reduce", description=__doc__.split("\n\n")[0])
    parser.add_argument("bag", type=Path, help="a pass bag, a campaign directory, or an .mcap file")
    parser.add_argument("--json", type=Path, help="write the per-calibration results here")
    parser.add_argument("--check", action="store_true",
                        help=f"exit 1 unless every reduced estimate and covariance equals the recorded one "
                             f"(relative {CHECK_RELATIVE:g}) with the same number of samples used")
    parser.add_argument("--seed", type=int, default=None, help="ignored by the reduction (kept for symmetry)")
    parser.add_argument("--jobs", type=int, default=len(os.sched_getaffinity(0)),
                        help="reduce a campaign's passes in this many processes (default: the usable cores; "
                             "1: in this process, reading the campaign in one go)")
    for name in ("truth", "schedule", "prior", "models", "mission"):
        parser.add_argument(f"--{name}", type=Path, help=f"{name} YAML the campaign ran with (default: config/)")
    parser.add_argument("--short", type=int, default=None, help="shortened patterns with this many points")
    parser.add_argument("--short-dwell", type=float, default=None, help="dwell of a shortened pattern's points, s")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error(f"--jobs must be at least 1, got {args.jobs}")
    try:
        if not args.bag.exists():
            raise HgaError(f"{args.bag}: no such bag or directory")
        params = campaign_params(args.bag if args.bag.is_dir() else args.bag.parent)
        short = args.short if args.short is not None else int(params.get("short_points", 0) or 0)
        dwell = args.short_dwell if args.short_dwell is not None else float(params.get("short_dwell_s", 60.0))
        world = WorldConfig.load(schedule=args.schedule or params.get("schedule_file") or None,
                                 prior=args.prior or params.get("prior_file") or None,
                                 models=args.models or params.get("models_file") or None,
                                 mission=args.mission or params.get("mission_file") or None,
                                 truth=args.truth or params.get("truth_file") or None)
        seq = SequencerConfig(shortened_points=short or None, shortened_dwell_s=dwell)
        wall0 = time.perf_counter()
        reduced = reduce_source(args.bag, world, pass_settings(world, seq), args.jobs)
        wall = time.perf_counter() - wall0
    except HgaError as exc:
        print(f"hga-reduce: {exc}", file=sys.stderr)
        return 2
    results = [pass_json(r) for r in reduced]
    print("cal  samples  z7 (mrad)        z9 (mrad)        z11 (dBm)         recorded z11   |diff| (sigma)  "
          "(relative)")
    for r in results:
        est, sig = r["estimate"], r["sigma"]
        recorded = r["recorded_estimate"]
        print(f"{r['number']:3d}  {r['samples_used']:7d}  {est['z7']:+7.2f} +/- {sig['z7']:4.2f}  "
              f"{est['z9']:+7.2f} +/- {sig['z9']:4.2f}  {est['z11']:8.2f} +/- {sig['z11']:4.2f}   "
              f"{'   -   ' if recorded is None else format(recorded['z11'], '8.2f')}   "
              f"{r['max_difference_sigma']:.2e}        {r['max_relative_difference']:.1e}")
        notes = []
        if not r["complete"]:
            notes.append("the bag ends before every input of the pass")
        if r["late_start_s"]:
            notes.append(f"the bag lacks the first {r['late_start_s']:.0f} s of the pass (the recorder started late)")
        if r["bag_lost"]:
            notes.append("the bag lacks " + ", ".join(f"{n} {s}" for s, n in sorted(r["bag_lost"].items()))
                         + " message(s)")
        if r["live_lost"]:
            notes.append("the live node lost " + ", ".join(f"{n} {s}" for s, n in sorted(r["live_lost"].items()))
                         + " message(s)")
        if notes:
            print(f"     calibration {r['number']}: " + "; ".join(notes))
    messages = sum(r["messages"] for r in results)
    print(f"reduced {len(results)} pass(es), {messages} messages in {wall:.2f} s "
          f"({messages / wall if wall > 0 else float('nan'):.0f} messages/s)")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"bag": str(args.bag), "calibrations": results, "wall_time_s": wall,
                                         "messages": messages}, indent=1))
    if args.check:
        bad = [r["number"] for r in results
               if not (r["max_relative_difference"] <= CHECK_RELATIVE
                       and r["samples_used"] == r["recorded_samples_used"])]
        if bad:
            print(f"hga-reduce: the reduction differs from the recorded estimate for calibration(s) {bad}",
                  file=sys.stderr)
            return 1
    return 0


def run() -> int:
    """The executable (:func:`hga_pointing.cli.frozen_at_exit`)."""
    return frozen_at_exit(main)


if __name__ == "__main__":
    sys.exit(run())
