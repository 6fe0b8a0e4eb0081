"""hga-reduce's reduction of a recorded pass equals the live node's, whatever the arrival order.

(README, "Bags, replay and offline reduction".)

The inputs are the recorded telemetry, AGC, navigation and status of
calibration 1 of the shipped example bag (``bags/example``).  A model of the
calibration node (:func:`live_pass`) receives them in an order a loaded
graph can produce: every stream in its own order (FIFO) but each with its
own lag behind its stamps, bounded by :data:`MAX_LAG_S` (measured on this
machine: telemetry 480 s behind the sequencer's tick at 120x under load,
and 70 s ahead of it when a pass opened), with the sequencer's ticks (the
status it publishes, the opening and the end of the pass) lagging too.
Like the node it opens the pass at the tick of its start, ends it at the
tick of its end and finishes it at the first tick at which its inputs are
complete.  Its result equals :func:`~hga_pointing.estimation.reduction.reduce_messages`
on the bag in log-time order to the last bit (mean, covariance, samples
used, every rejection count).  The result is a function of the accepted
samples (their order included) and the prior, so the interleaving tests
compare what the pass decided, sample for sample and bit for bit, with
what it decides in recording order, and leave the 1-2 s solve out.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

pytest.importorskip("rosbags", reason="reads the shipped example bag")

from hga_pointing import topics  # noqa: E402
from hga_pointing.cli.reduce import (  # noqa: E402
    bag_paths,
    campaign_params,
    open_bags,
    read_messages,
    recorded_ends,
    reduce_source,
)
from hga_pointing.estimation.campaign import pass_settings  # noqa: E402
from hga_pointing.estimation.pass_types import PassResult, PassSettings  # noqa: E402
from hga_pointing.estimation.pipeline import CalibrationPass  # noqa: E402
from hga_pointing.estimation.reduction import (  # noqa: E402
    BACKLOG_S,
    CALIBRATION_NODE,
    PassInputs,
    ReducedPass,
    _gap_sigma,
    _vector,
    needs_decoding,
    pass_ends,
    reduce_messages,
)
from hga_pointing.records import agc_record, attitude_record, gimbal_record, nav_record, status_record  # noqa: E402
from hga_pointing.sequencing.actions import CalibrationPlan, SequencerConfig  # noqa: E402
from hga_pointing.sim.world import WorldConfig  # noqa: E402

EXAMPLE = Path(__file__).resolve().parents[2] / "bags" / "example"
PASS_BAG = EXAMPLE / "cal01_day019"
NUMBER = 1
MAX_LAG_S = 500.0
"""Largest lag of a stream behind its stamps in the model, sim s (< BACKLOG_S)."""
INPUTS = {topics.NAVIGATION.name: ("nav", nav_record), topics.ATTITUDE_TELEMETRY.name: ("attitude", attitude_record),
          topics.GIMBAL_TELEMETRY.name: ("gimbal", gimbal_record), topics.AGC_X.name: ("agc", agc_record)}


@dataclass(frozen=True)
class Recorded:
    """What the example bag holds of calibration 1, decoded once."""

    world: WorldConfig
    settings: PassSettings
    messages: list[tuple[str, Any]]
    ends: dict[int, float]
    prior: Any
    inputs: dict[str, list[Any]]
    statuses: list[Any]
    reduced: ReducedPass


@pytest.fixture(scope="module")
def recorded() -> Recorded:
    if not PASS_BAG.is_dir():
        pytest.skip(f"no example bag at {PASS_BAG}")
    readers = open_bags(bag_paths(PASS_BAG))
    messages = list(read_messages(readers))
    params = campaign_params(EXAMPLE)
    world = WorldConfig.load()
    pass_config = pass_settings(world, SequencerConfig(shortened_points=int(params["short_points"]) or None,
                                                       shortened_dwell_s=float(params["short_dwell_s"])))
    ends = recorded_ends(readers)
    prior = next(m for t, m in messages if t == topics.ESTIMATE.name and m.calibration_number == NUMBER
                 and not m.final and m.samples_used == 0)
    inputs: dict[str, list[Any]] = {kind: [] for kind, _ in INPUTS.values()}
    for topic, msg in messages:
        if topic in INPUTS:
            kind, convert = INPUTS[topic]
            inputs[kind].append(convert(msg))
    statuses = [status_record(m) for t, m in messages if t == topics.STATUS.name]
    reduced = {r.number: r for r in reduce_messages(world, pass_config, messages, ends, only={NUMBER})}[NUMBER]
    return Recorded(world, pass_config, messages, ends, prior, inputs, statuses, reduced)


def _plan(recorded: Recorded) -> CalibrationPlan:
    world, start_s = recorded.world, recorded.prior.header.stamp.sec + recorded.prior.header.stamp.nanosec * 1e-9
    cal = world.schedule.calibration(NUMBER)
    return CalibrationPlan(number=NUMBER, index=1, total=len(world.schedule.calibrations),
                           day_from_launch=cal.day_from_launch, solution=cal.solution, pattern=cal.pattern.value,
                           start_time_s=start_s, expected_boom_rad=math.nan, expected_dish_rad=math.nan,
                           compensated=True)


def _arrivals(records: list[Any], lags_s: list[float]) -> list[float]:
    """Arrival times of one stream: stamp + lag, never before the previous record's (FIFO)."""
    arrivals, last = [], -math.inf
    for k, rec in enumerate(records):
        last = max(last, rec.time_s + lags_s[k % len(lags_s)])
        arrivals.append(last)
    return arrivals


def live_pass(recorded: Recorded, lags_s: dict[str, list[float]]) -> CalibrationPass:
    """The calibration node's handling of calibration 1 with the given stream lags,
    up to the moment it finishes the pass (call ``finish()`` on the pass returned).

    ``lags_s["tick"]`` delays the sequencer's ticks (its statuses, the
    opening and the end of the pass) like any other stream.  The node opens
    a pass only with a navigation product less than 60 s from the tick
    (the sequencer waits for one), so navigation lags at most 50 s more
    than the ticks.
    """
    plan = _plan(recorded)
    end_s = recorded.ends[NUMBER]
    events: list[tuple[float, int, str, Any]] = []
    for order, (kind, records) in enumerate(sorted(recorded.inputs.items())):
        for arrival, rec in zip(_arrivals(records, lags_s[kind]), records, strict=True):
            events.append((arrival, order, kind, rec))
    ticks = [s for s in recorded.statuses if s.time_s >= plan.start_time_s]
    for arrival, status in zip(_arrivals(ticks, lags_s["tick"]), ticks, strict=True):
        events.append((arrival, -1, "tick", status))
    events.append((plan.start_time_s + lags_s["tick"][0], -2, "open", None))  # the tick at the start
    events.sort(key=lambda e: (e[0], e[1]))
    inputs, current, nav, last_agc_s = PassInputs(), None, None, None
    for _, _, kind, rec in events:
        if kind == "open":
            # CalibrationStarted: the ground's prior (as published), the latest navigation.
            current = CalibrationPass(plan, _vector(recorded.prior.value),
                                      np.array(recorded.prior.covariance, dtype=float).reshape(11, 11),
                                      recorded.settings, (recorded.prior.external_backlash_boom_rad,
                                                          recorded.prior.external_backlash_dish_rad),
                                      _gap_sigma(recorded.prior))
            if nav is not None:  # (the node has one: its sequencer waits for it)
                current.on_nav(nav)
            continue
        if kind != "tick":
            if kind == "nav":
                nav = rec
            if kind == "agc":
                last_agc_s = rec.time_s
            inputs.feed(current, kind, rec)
            continue
        if current is None:
            continue
        if rec.time_s >= end_s and current.end_s is None:
            current.end(end_s)  # CalibrationFinished, before the tick's status
        if current.end_s is not None and current.complete(last_agc_s):
            return current
        current.on_status(rec)
    raise AssertionError("the modelled node never completed the pass")


def assert_same(result: PassResult, reduced: PassResult) -> None:
    assert result.samples_used == reduced.samples_used
    assert result.rejections == reduced.rejections
    assert result.samples_per_point == reduced.samples_per_point
    np.testing.assert_array_equal(result.mean, reduced.mean)  # bit for bit
    np.testing.assert_array_equal(result.cov, reduced.cov)


def decided(calibration: CalibrationPass) -> tuple[list[Any], dict[str, int], int]:
    """What the pass has decided once its last samples are (its accepted samples, in order)."""
    calibration._drain(final=True)  # what finish() does first
    return list(calibration.samples), dict(calibration.rejections), calibration.processed_agc


NO_LAG = {kind: [0.0] for kind in ("nav", "attitude", "gimbal", "agc", "tick")}


@pytest.fixture(scope="module")
def in_order(recorded: Recorded) -> tuple[list[Any], dict[str, int], int]:
    return decided(live_pass(recorded, NO_LAG))


def assert_decided_alike(calibration: CalibrationPass, in_order: tuple[list[Any], dict[str, int], int]) -> None:
    samples, rejections, processed = decided(calibration)
    assert rejections == in_order[1] and processed == in_order[2]
    assert len(samples) == len(in_order[0])
    assert samples == in_order[0]  # dataclass equality: every float bit for bit


def test_the_reduction_has_the_whole_pass(recorded: Recorded) -> None:
    assert recorded.reduced.complete and recorded.reduced.end_s == recorded.ends[NUMBER]
    assert recorded.reduced.result.samples_used > 30
    assert recorded.reduced.bag_lost == {}


def test_live_equals_the_reduction_bit_for_bit(recorded: Recorded) -> None:
    """The node's result for a pass whose streams lag by up to 500 s equals the reduction's."""
    lags = {"nav": [0.0, 40.0], "attitude": [MAX_LAG_S, 10.0, 300.0], "gimbal": [200.0], "agc": [0.0, MAX_LAG_S],
            "tick": [0.0, 120.0, 30.0]}
    assert_same(live_pass(recorded, lags).finish(), recorded.reduced.result)


def test_recording_order_decides_like_the_reduction(recorded: Recorded, in_order: Any) -> None:
    assert [s.point_index for s in in_order[0]] == sorted(s.point_index for s in in_order[0])
    assert len(in_order[0]) == sum(recorded.reduced.result.samples_per_point.values())
    assert in_order[1] == {k: v for k, v in recorded.reduced.result.rejections.items() if k != "innovation gate"}


@pytest.mark.parametrize("lagging", ["agc", "attitude", "gimbal", "nav", "tick"])
def test_one_stream_far_behind_the_others(recorded: Recorded, in_order: Any, lagging: str) -> None:
    """The largest lag on one stream only: e.g. the AGC 500 s behind (the node once
    forgot the navigation of samples that late), or the ticks 500 s behind every
    input (the pass opens after 500 s of its inputs have arrived)."""
    lags = {kind: [0.0] for kind in NO_LAG}
    lags[lagging] = [50.0 if lagging == "nav" else MAX_LAG_S]
    assert_decided_alike(live_pass(recorded, lags), in_order)


def test_agc_far_behind_keeps_the_navigation_it_needs(recorded: Recorded, in_order: Any) -> None:
    """The AGC 1000 s behind everything else: 100 navigation products arrive before
    the samples they belong to (a history of 64 products used to lose them)."""
    lags = {kind: [0.0] for kind in NO_LAG}
    lags["agc"] = [1000.0]
    assert_decided_alike(live_pass(recorded, lags), in_order)


lag_walk = st.lists(st.floats(0.0, MAX_LAG_S, allow_nan=False), min_size=1, max_size=40)
nav_walk = st.lists(st.floats(0.0, 50.0, allow_nan=False), min_size=1, max_size=40)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(nav=nav_walk, attitude=lag_walk, gimbal=lag_walk, agc=lag_walk, tick=lag_walk)
def test_any_interleaving_within_the_lag_bound_decides_alike(
        recorded: Recorded, in_order: Any, nav: list[float], attitude: list[float], gimbal: list[float],
        agc: list[float], tick: list[float]) -> None:
    lags = {"nav": nav, "attitude": attitude, "gimbal": gimbal, "agc": agc, "tick": tick}
    assert_decided_alike(live_pass(recorded, lags), in_order)


def test_the_lag_bound_is_within_the_backlog() -> None:
    assert MAX_LAG_S < BACKLOG_S


def test_a_final_estimate_logged_late_changes_nothing(recorded: Recorded) -> None:
    """Without the end stamps read beforehand, and with the final estimate logged
    after everything else (AGC samples after the end are then read first), the
    pass still ends at its first REDUCING status."""
    finals = [(t, m) for t, m in recorded.messages if t == topics.ESTIMATE.name and m.final]
    others = [(t, m) for t, m in recorded.messages if not (t == topics.ESTIMATE.name and m.final)]
    late = {r.number: r for r in reduce_messages(recorded.world, recorded.settings, others + finals,
                                                 only={NUMBER})}[NUMBER]
    assert late.end_s == recorded.ends[NUMBER]
    assert_same(late.result, recorded.reduced.result)
    np.testing.assert_array_equal(late.recorded_mean, recorded.reduced.recorded_mean)


def test_pass_ends_reads_the_final_stamps(recorded: Recorded) -> None:
    ends = pass_ends(m for t, m in recorded.messages if t == topics.ESTIMATE.name)
    assert ends == recorded.ends and NUMBER in ends and ends[NUMBER] > _plan(recorded).start_time_s


def test_a_pass_opened_late_gets_the_inputs_stamped_after_its_start(recorded: Recorded) -> None:
    plan = _plan(recorded)
    attitude = [r for r in recorded.inputs["attitude"] if plan.start_time_s - 30.0 <= r.time_s
                <= plan.start_time_s + 60.0]
    inputs = PassInputs()
    for rec in attitude[:-1]:
        inputs.feed(None, "attitude", rec)  # before the pass opened
    calibration = CalibrationPass(plan, _vector(recorded.prior.value),
                                  np.array(recorded.prior.covariance).reshape(11, 11), recorded.settings)
    inputs.feed(calibration, "attitude", attitude[-1])
    stamped_after_start = [r for r in attitude if r.time_s >= plan.start_time_s]
    assert calibration.monitors["attitude"].received == len(stamped_after_start) > 50
    assert calibration.monitors["attitude"].last_time_s == attitude[-1].time_s
    inputs.feed(calibration, "attitude", attitude[-1])  # a repeat is the pass's to drop, once
    assert calibration.monitors["attitude"].dropped == 1


def test_the_backlog_keeps_only_its_window() -> None:
    from hga_pointing.records import AttitudeRecord

    inputs = PassInputs(backlog_s=10.0)
    for k in range(100):
        inputs.feed(None, "attitude", AttitudeRecord(float(k), k + 1, 0.0, 0.0, 0.0))
    kept = inputs._recent["attitude"]
    assert [r.time_s for r in kept] == [float(k) for k in range(89, 100)]


def test_newest_stamp_grows_only_while_every_stream_is_alive() -> None:
    """What the node's finish timeout watches: the stamp every stream has reached."""
    from hga_pointing.records import AgcRecord, AttitudeRecord

    inputs = PassInputs()
    assert inputs.newest_s(("attitude", "agc")) == -math.inf
    for k in range(10):
        inputs.feed(None, "attitude", AttitudeRecord(100.0 + k, k + 1, 0.0, 0.0, 0.0))
    assert inputs.newest_s(("attitude", "agc")) == -math.inf  # no AGC yet
    inputs.feed(None, "agc", AgcRecord(105.0, 1, "X", -120.0, 5.0, 0.1, True))
    assert inputs.newest_s(("attitude", "agc")) == 105.0
    inputs.feed(None, "attitude", AttitudeRecord(200.0, 11, 0.0, 0.0, 0.0))
    assert inputs.newest_s(("attitude", "agc")) == 105.0  # the AGC stopped: no progress


def test_only_diagnostics_without_the_calibration_node_go_undecoded() -> None:
    """The raw-bytes filter never skips a /diagnostics array that holds the calibration node's
    status (the reduction reads its gap counts), and does skip the other nodes' arrays."""
    if not PASS_BAG.is_dir():
        pytest.skip(f"no example bag at {PASS_BAG}")
    skipped = kept = 0
    for reader in open_bags(bag_paths(PASS_BAG)):
        for message in reader.messages([topics.DIAGNOSTICS.name]):
            names = [str(s.name).rsplit("/", 1)[-1] for s in reader.decode(message).status]
            if CALIBRATION_NODE in names:
                assert needs_decoding(message.topic, message.data), names
                kept += 1
            elif not needs_decoding(message.topic, message.data):
                skipped += 1
    assert kept > 0 and skipped > 0
    assert all(needs_decoding(topic, b"") for topic in (topics.AGC_X.name, topics.STATUS.name))


def test_passes_reduced_side_by_side_equal_one_read_of_the_campaign(recorded: Recorded) -> None:
    """hga-reduce --jobs 2 (each pass with its neighbouring segments, in forked processes) gives
    every pass exactly what one in-order read of the whole campaign gives."""
    one = reduce_source(EXAMPLE, recorded.world, recorded.settings, jobs=1)
    two = reduce_source(EXAMPLE, recorded.world, recorded.settings, jobs=2)
    assert [r.number for r in one] == [r.number for r in two] == [1, 2]
    for a, b in zip(one, two, strict=True):
        np.testing.assert_array_equal(a.result.mean, b.result.mean)
        np.testing.assert_array_equal(a.result.cov, b.result.cov)
        assert (a.result.samples_used, a.result.samples_rejected, a.messages, a.end_s) == \
            (b.result.samples_used, b.result.samples_rejected, b.messages, b.end_s)
        assert a.result.samples_used > 0 and a.max_relative_difference <= 1e-9


def test_a_problem_of_a_segment_two_passes_read_is_printed_once(recorded: Recorded, tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    """The segment between two passes is read for both (side by side, in two processes): what is
    wrong with it is told once, and both passes are still reduced."""
    campaign = tmp_path / "campaign"
    shutil.copytree(EXAMPLE, campaign)
    (campaign / "cruise_day019_after_cal01" / "metadata.yaml").unlink()
    reduced = reduce_source(campaign, recorded.world, recorded.settings, jobs=2)
    assert [r.number for r in reduced] == [1, 2]
    lines = [line for line in capsys.readouterr().err.splitlines() if "cruise_day019_after_cal01" in line]
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"hga-reduce: {campaign / 'cruise_day019_after_cal01'}: ")


def test_a_reduction_leaves_the_callers_collector_as_it_was(recorded: Recorded) -> None:
    """The reduction raises Python's collector thresholds for itself; a caller (this test
    process, a notebook) gets its own settings back, nothing left frozen."""
    import gc

    before = gc.get_threshold()
    reduce_source(PASS_BAG, recorded.world, recorded.settings, jobs=1)
    assert gc.get_threshold() == before and gc.get_freeze_count() == 0


def test_a_reduction_imports_neither_filterpy_nor_scipy_stats() -> None:
    """Importing filterpy's package (it imports scipy.stats) was most of hga-reduce's start-up; the
    default filter and the pass verdicts need neither, nor the Lambert solver's scipy.optimize."""
    probe = ("import sys; from hga_pointing.cli.reduce import main; "
             f"code = main([{str(EXAMPLE)!r}, '--jobs', '1', '--check']); "
             "print(code, sorted(m for m in ('filterpy', 'scipy.stats', 'scipy.optimize') if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "0 []"
