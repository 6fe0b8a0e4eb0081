"""Tests of the record-driven pass reduction (hga_pointing/estimation/pipeline.py).

A synthetic calibration is built from the model itself: a shortened revised
pattern (7 points, 150-s dwell) flown around the compensated Earth direction
of a known true z, gimbal telemetry that slews between the commanded angles,
a slow attitude motion, status records that follow the pattern's slots, the
navigation product every 10 s and 5-s AGC samples whose value is the
observation equation (Eq. 13) averaged over the window plus 0.172 dB noise.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hga_pointing.constants import DEG, FINE_POT_RESOLUTION_RAD, MAIN_LOBE_CALIBRATION_DB
from hga_pointing.estimation.campaign import pass_settings
from hga_pointing.estimation.measurement import Observation, expected_signal_dbm_batch
from hga_pointing.estimation.pass_types import PassSettings
from hga_pointing.estimation.pipeline import CalibrationPass, _extended, _widened
from hga_pointing.model.actuator import quantise
from hga_pointing.model.compensation import compensated_angles
from hga_pointing.model.error_model import Z11
from hga_pointing.model.pointing import Solution
from hga_pointing.records import AgcRecord, AttitudeRecord, GimbalRecord, NavRecord, StatusRecord
from hga_pointing.sequencing.actions import CalibrationPlan, Phase, SequencerConfig
from hga_pointing.sequencing.legs import build_pattern
from hga_pointing.sequencing.patterns import CalibrationPattern
from hga_pointing.sim.world import Navigation, WorldConfig

SEQUENCER = SequencerConfig(shortened_points=7, shortened_dwell_s=150.0)
DAY = 62.0
SETUP_LEAD_S = 60.0
"""Set-up time between the calibration start and the pattern start."""
TAIL_S = 40.0
"""Records after the pattern (status REDUCING): they flush the rejector's delay."""
Z11_TRUE_OFFSET_DBM = 0.4
START_OFFSET_RAD = 2.0 * DEG
"""The antenna starts this far below the pattern centre, so the acquire slew moves."""
RANK = {NavRecord: 0, AgcRecord: 1, AttitudeRecord: 2, GimbalRecord: 3, StatusRecord: 4}
"""Feeding order of records with the same stamp (the offline loop's order)."""


@dataclass
class Synthetic:
    """A synthetic calibration: plan, prior, settings, truth and time-ordered records."""

    plan: CalibrationPlan
    prior_mean: np.ndarray
    prior_cov: np.ndarray
    settings: PassSettings
    z_true: np.ndarray
    records: list[Any]
    pattern_start_s: float
    pattern_end_s: float
    pattern: CalibrationPattern

    def new_pass(self, prior_mean: np.ndarray | None = None) -> CalibrationPass:
        mean = self.prior_mean if prior_mean is None else prior_mean
        return CalibrationPass(self.plan, mean, self.prior_cov, self.settings)

    def still_agc_times(self, point_index: int) -> list[float]:
        """AGC stamps well inside the still part of a point's dwell (>= 60 s after the slot start)."""
        k = [p.index for p in self.pattern.points].index(point_index)
        start = self.pattern.slot_start_times_s(self.pattern_start_s)[k]
        return [r.time_s for r in self.records if isinstance(r, AgcRecord)
                and start + 60.0 <= r.time_s <= start + 140.0]


def _axis_track(start_rad: float,
                commands: list[tuple[float, float, float]]) -> Callable[[float], tuple[float, bool, float]]:
    """Shaft angle (pot frame), motion flag and telemetered target (NaN before the first command)
    at time t for a sequence of (time, target, rate) Position commands."""
    legs = []
    angle = start_rad
    for t_cmd, target, rate in commands:
        duration = abs(target - angle) / rate
        legs.append((t_cmd, t_cmd + duration, angle, target))
        angle = target

    def at(t: float) -> tuple[float, bool, float]:
        value, target = start_rad, math.nan
        for t0, t1, a0, a1 in legs:
            if t < t0:
                break
            if t < t1:
                return a0 + (a1 - a0) * (t - t0) / (t1 - t0), True, a1
            value = target = a1
        return value, False, target

    return at


def make_synthetic(seed: int = 7) -> Synthetic:
    world = WorldConfig.load(seed=0)
    navigation = Navigation(world)
    t0 = DAY * 86400.0
    nav0 = navigation.record(t0)
    z_true = np.array(world.truth.z_si, dtype=float)
    z_true[Z11] = nav0.predicted_x_level_dbm + Z11_TRUE_OFFSET_DBM
    aim = compensated_angles(z_true, world.mounting, nav0.earth_unit_a_array, nav0.beta_s_rad, Solution.PRIMARY)
    plan = CalibrationPlan(number=4, index=3, total=9, day_from_launch=DAY, solution=Solution.PRIMARY,
                           pattern="revised_backlash", start_time_s=t0, expected_boom_rad=aim.boom_rad,
                           expected_dish_rad=aim.dish_rad, compensated=True)
    pattern = build_pattern(plan.pattern, aim.boom_rad, aim.dish_rad, SEQUENCER)
    start = t0 + SETUP_LEAD_S
    end = start + pattern.duration_s
    slot_starts = pattern.slot_start_times_s(start)
    timed = pattern.timed_commands(start)
    tracks = {
        axis: _axis_track(
            (pattern.centre_boom_rad if axis == "boom" else pattern.centre_dish_rad) - START_OFFSET_RAD,
            [(c.time_s, float(c.command.target_rad), c.command.rate_rad_per_s) for c in timed
             if c.command.axis == axis])
        for axis in ("boom", "dish")
    }
    rng = np.random.default_rng(seed)
    times = np.arange(t0, end + TAIL_S + 0.5, 1.0)
    records: list[Any] = []
    navs: list[NavRecord] = []
    gimbal_states = []
    attitude_states = []
    for k, t in enumerate(times):
        if k % 10 == 0:
            navs.append(navigation.record(float(t)))
            records.append(navs[-1])
        boom, boom_moving, boom_target = tracks["boom"](t)
        dish, dish_moving, dish_target = tracks["dish"](t)
        pitch = 0.2e-3 * math.sin(2.0 * math.pi * (t - t0) / 300.0)
        yaw = 0.15e-3 * math.cos(2.0 * math.pi * (t - t0) / 420.0)
        roll = 0.05e-3
        gimbal_states.append((boom, dish))
        attitude_states.append((pitch, yaw, roll))
        records.append(AttitudeRecord(float(t), k + 1, pitch, yaw, roll))
        # The pots telemeter the shaft angle rounded to 0.04 deg (Section II).
        records.append(GimbalRecord(float(t), k + 1, quantise(boom, FINE_POT_RESOLUTION_RAD),
                                    quantise(dish, FINE_POT_RESOLUTION_RAD), boom_moving, dish_moving,
                                    boom_target, dish_target))
        in_pattern = start <= t < end
        point = pattern.points[int(np.searchsorted(slot_starts, t, side="right")) - 1].index if in_pattern else 0
        phase = Phase.PATTERN if in_pattern else (Phase.SETUP if t < start else Phase.REDUCING)
        records.append(StatusRecord(float(t), k + 1, int(phase), plan.number, plan.index, plan.total, point, 7))
    # The true level at every second (Eq. 13 at the true z), then 5-s averages + noise.
    nav_of = [navs[k // 10] for k in range(len(times))]
    instant = [Observation(float(t), 0.0, b, d, p, y, r, nav.earth_unit_a, nav.beta_s_rad)
               for t, (b, d), (p, y, r), nav in zip(times, gimbal_states, attitude_states, nav_of, strict=True)]
    level = expected_signal_dbm_batch(z_true, instant, world.mounting)
    agc_seq = 0
    for k in range(5, len(times), 5):
        agc_seq += 1
        mean = float(np.mean(level[k - 4:k + 1])) + float(rng.normal(0.0, world.noise_sigma_db))
        records.append(AgcRecord(float(times[k]), agc_seq, "X", mean, 5.0, 0.0, True))
    records.sort(key=lambda r: (r.time_s, RANK[type(r)]))
    prior_mean = np.array(world.prior_mean, dtype=float)
    prior_mean[Z11] = nav0.predicted_x_level_dbm
    # The synthetic station averages the level of the telemetry's own window: no receiver lag.
    settings = replace(pass_settings(world, SEQUENCER), agc_lag_s=0.0)
    return Synthetic(plan, prior_mean, np.array(world.prior_cov, dtype=float), settings,
                     z_true, records, start, end, pattern)


def feed(calibration: CalibrationPass, records: list[Any]) -> CalibrationPass:
    for rec in records:
        if isinstance(rec, NavRecord):
            calibration.on_nav(rec)
        elif isinstance(rec, AgcRecord):
            calibration.on_agc(rec)
        elif isinstance(rec, AttitudeRecord):
            calibration.on_attitude(rec)
        elif isinstance(rec, GimbalRecord):
            calibration.on_gimbal(rec)
        else:
            calibration.on_status(rec)
    return calibration


def arrival_order(records: list[Any], seed: int, max_lag_s: dict[type, float]) -> list[Any]:
    """Records as they might arrive: each stream keeps its order, the streams are
    interleaved with random delays up to ``max_lag_s[type]``."""
    rng = np.random.default_rng(seed)
    arrival: list[tuple[float, int, Any]] = []
    latest: dict[type, float] = {}
    for rec in records:
        kind = type(rec)
        lag = float(rng.uniform(0.0, max_lag_s.get(kind, 0.0)))
        at = max(rec.time_s + lag, latest.get(kind, -math.inf))
        latest[kind] = at
        arrival.append((at, RANK[kind], rec))
    arrival.sort(key=lambda item: (item[0], item[1]))
    return [rec for _, _, rec in arrival]


def sample_table(calibration: CalibrationPass) -> list[dict[str, Any]]:
    return [asdict(s) for s in calibration.samples]


@pytest.fixture(scope="module")
def synthetic() -> Synthetic:
    return make_synthetic()


@pytest.fixture(scope="module")
def baseline(synthetic: Synthetic) -> CalibrationPass:
    return feed(synthetic.new_pass(), synthetic.records)


def _replaced_agc(records: list[Any], time_s: float, **changes: Any) -> list[Any]:
    return [replace(r, **changes) if isinstance(r, AgcRecord) and r.time_s == time_s else r for r in records]


# --- the synthetic pass itself ------------------------------------------------------


def test_baseline_accepts_most_still_samples_and_rejects_setup(synthetic: Synthetic,
                                                                baseline: CalibrationPass) -> None:
    per_point = {p: sum(1 for s in baseline.samples if s.point_index == p) for p in range(1, 8)}
    # 150-s dwell = 30 samples; slews, their 20-s post margin and transients cost a few.
    assert all(18 <= n <= 30 for n in per_point.values()), per_point
    assert baseline.rejections["not in a pattern point"] + baseline.rejections["set-up slot"] > 0
    assert baseline.rejections.get("stale telemetry", 0) == 0
    assert baseline.rejections.get("below the main lobe", 0) == 0
    # points 4 and 6 are approached ccw (backlash only), 1, 2, 3, 5, 7 for pointing
    sides = {s.point_index: (s.boom_side, s.dish_side) for s in baseline.samples}
    assert sides[4][0] == -1 and sides[5][0] == 1
    assert sides[6][1] == -1 and sides[7][1] == 1


def test_solve_recovers_the_pointing_parameters(synthetic: Synthetic, baseline: CalibrationPass) -> None:
    flt, converged = baseline.solve()
    assert converged
    sigma = np.sqrt(np.diag(flt.P))
    error = (flt.x - synthetic.z_true) / sigma
    # every parameter within 4 sigma of the truth; z11 to 0.1 dB
    assert np.all(np.abs(error) < 4.0), error
    assert abs(flt.x[Z11] - synthetic.z_true[Z11]) < 0.1
    assert flt.n_accepted == sum(1 for s in baseline.samples if baseline.points[s.point_index].for_pointing)


# --- determinism: contents, not arrival order -------------------------------------------


@pytest.mark.parametrize("seed", [1, 2])
def test_shuffled_arrival_gives_identical_samples_and_solution(synthetic: Synthetic, baseline: CalibrationPass,
                                                               seed: int) -> None:
    lags = {AgcRecord: 25.0, AttitudeRecord: 25.0, GimbalRecord: 25.0, StatusRecord: 25.0}
    shuffled = arrival_order(synthetic.records, seed, lags)
    assert shuffled != synthetic.records
    other = feed(synthetic.new_pass(), shuffled)
    assert sample_table(other) == sample_table(baseline)
    assert dict(other.rejections) == dict(baseline.rejections)
    flt_a, _ = baseline.solve()
    flt_b, _ = other.solve()
    np.testing.assert_array_equal(flt_b.x, flt_a.x)
    np.testing.assert_array_equal(flt_b.P, flt_a.P)


def test_late_navigation_does_not_change_the_samples(synthetic: Synthetic, baseline: CalibrationPass) -> None:
    late_nav = arrival_order(synthetic.records, 3, {NavRecord: 15.0})
    other = feed(synthetic.new_pass(), late_nav)
    assert sample_table(other) == sample_table(baseline)


# --- rejection reasons --------------------------------------------------------------------


def _accepted_times(calibration: CalibrationPass) -> set[float]:
    return {s.observation.time_s for s in calibration.samples}


def test_nan_sample_is_rejected_as_not_finite(synthetic: Synthetic, baseline: CalibrationPass) -> None:
    t = synthetic.still_agc_times(2)[3]
    assert t in _accepted_times(baseline)
    other = feed(synthetic.new_pass(), _replaced_agc(synthetic.records, t, signal_dbm=float("nan")))
    assert other.rejections["not finite"] == 1
    assert _accepted_times(other) == _accepted_times(baseline) - {t}


def test_a_lone_sample_above_boresight_level_is_rejected_as_a_transient(synthetic: Synthetic,
                                                                          baseline: CalibrationPass) -> None:
    t = synthetic.still_agc_times(3)[4]
    assert t in _accepted_times(baseline)
    boresight_dbm = float(synthetic.z_true[Z11])
    other = feed(synthetic.new_pass(), _replaced_agc(synthetic.records, t, signal_dbm=boresight_dbm + 10.0))
    # The level screens come after the transient rejection: a 10-dB spike is a jump of the data.
    assert t not in _accepted_times(other)
    assert other.rejections["transient"] > baseline.rejections["transient"]
    assert t not in {c.sample.observation.time_s for c in other.screened_out}


def test_samples_above_boresight_level_are_screened_out_and_kept(synthetic: Synthetic,
                                                                 baseline: CalibrationPass) -> None:
    """Every level 10 dB up (z11 10 sigma above its prior): the prior's screen rejects each sample
    it would have used, and keeps it paired, for a pass that revises its prior."""
    raised = [replace(r, signal_dbm=r.signal_dbm + 10.0) if isinstance(r, AgcRecord) else r
              for r in synthetic.records]
    other = feed(synthetic.new_pass(), raised)
    assert other.samples == []
    assert {c.reason for c in other.screened_out} == {"above boresight level"}
    assert {c.sample.observation.time_s for c in other.screened_out} == _accepted_times(baseline)
    assert other.rejections["above boresight level"] >= len(baseline.samples)
    restored = synthetic.new_pass()
    restored.restore(json.loads(json.dumps(other.to_state_dict())))
    assert restored.screened_out == other.screened_out


def test_sample_while_the_gimbal_moves_is_rejected_as_slew(synthetic: Synthetic, baseline: CalibrationPass) -> None:
    t = synthetic.still_agc_times(5)[2]
    assert t in _accepted_times(baseline)
    moving_at = t - 2.0
    records = [replace(r, dish_moving=True) if isinstance(r, GimbalRecord) and r.time_s == moving_at else r
               for r in synthetic.records]
    other = feed(synthetic.new_pass(), records)
    lost = _accepted_times(baseline) - _accepted_times(other)
    assert t in lost
    assert _accepted_times(other) <= _accepted_times(baseline)
    assert other.rejections["slew"] - baseline.rejections["slew"] == len(lost)


def test_samples_are_paired_at_their_position_mode_targets(synthetic: Synthetic, baseline: CalibrationPass) -> None:
    """The revised pattern is flown in Position Mode, so a sample's angles are the commanded targets
    (on the 0.125 deg grid), not the 0.04-deg pot readings; a window without its telemetered target
    is rejected, by name, and nothing else changes."""
    grid = math.radians(0.125)
    for sample in baseline.samples:
        for angle in (sample.observation.boom_rad, sample.observation.dish_rad):
            assert angle / grid == pytest.approx(round(angle / grid), abs=1e-9)
    t = synthetic.still_agc_times(3)[4]
    assert t in _accepted_times(baseline)
    records = [replace(r, boom_target_rad=math.nan) if isinstance(r, GimbalRecord) and r.time_s == t - 1.0 else r
               for r in synthetic.records]
    other = feed(synthetic.new_pass(), records)
    assert _accepted_times(other) == _accepted_times(baseline) - {t}
    assert other.rejections["no commanded target in the telemetry"] == 1


def test_sample_with_missing_telemetry_is_rejected_as_stale(synthetic: Synthetic, baseline: CalibrationPass) -> None:
    t = synthetic.still_agc_times(1)[5]
    assert t in _accepted_times(baseline)
    # two attitude records of the sample's 5-s window lost: 3 of the 4 needed remain
    records = [r for r in synthetic.records
               if not (isinstance(r, AttitudeRecord) and r.time_s in (t - 1.0, t - 2.0))]
    other = feed(synthetic.new_pass(), records)
    assert other.rejections["stale telemetry"] == 1
    assert _accepted_times(other) == _accepted_times(baseline) - {t}
    assert other.monitors["attitude"].lost == 2


def test_samples_below_the_main_lobe_are_rejected(synthetic: Synthetic, baseline: CalibrationPass) -> None:
    # With the prior level 12 dB above the truth every sample lies more than
    # 10 dB (the calibrated main lobe, Section II) below the prior boresight level.
    raised = synthetic.prior_mean.copy()
    raised[Z11] += 12.0
    cut_dbm = raised[Z11] + MAIN_LOBE_CALIBRATION_DB
    assert max(s.observation.signal_dbm for s in baseline.samples) < cut_dbm
    other = feed(synthetic.new_pass(raised), synthetic.records)
    assert other.samples == []
    assert other.rejections["below the main lobe"] == len(baseline.samples)


def test_other_band_and_other_calibration_are_ignored(synthetic: Synthetic, baseline: CalibrationPass) -> None:
    extra: list[Any] = []
    for rec in synthetic.records:
        extra.append(rec)
        if isinstance(rec, AgcRecord):
            extra.append(replace(rec, band="S", signal_dbm=rec.signal_dbm + 5.0))
    other = feed(synthetic.new_pass(), extra)
    assert sample_table(other) == sample_table(baseline)
    foreign = feed(synthetic.new_pass(), [replace(r, calibration_number=5) if isinstance(r, StatusRecord) else r
                                          for r in synthetic.records])
    assert foreign.samples == []
    assert foreign.processed_agc == 0


def test_duplicate_and_backwards_agc_are_refused(synthetic: Synthetic, baseline: CalibrationPass) -> None:
    calibration = synthetic.new_pass()
    half = len(synthetic.records) // 2
    feed(calibration, synthetic.records[:half])
    last = [r for r in synthetic.records[:half] if isinstance(r, AgcRecord)][-1]
    processed = calibration.processed_agc
    calibration.on_agc(last)                                                   # the same sample again
    calibration.on_agc(replace(last, sequence=last.sequence - 3))              # sequence backwards
    calibration.on_agc(replace(last, sequence=last.sequence + 1, time_s=last.time_s - 5.0))  # time backwards
    assert calibration.rejections["sequence"] == 3
    assert calibration.monitors["agc_x"].dropped == 3
    assert calibration.processed_agc == processed
    # none of them disturbed the stream: the rest of the pass gives the baseline's samples
    feed(calibration, synthetic.records[half:])
    assert sample_table(calibration) == sample_table(baseline)
    assert calibration.processed_agc == baseline.processed_agc


# --- persistence ----------------------------------------------------------------------


def test_state_round_trip_gives_the_same_result(synthetic: Synthetic, baseline: CalibrationPass) -> None:
    original = feed(synthetic.new_pass(), synthetic.records)
    state = json.loads(json.dumps(original.to_state_dict()))
    restored = synthetic.new_pass()
    restored.restore(state)
    assert sample_table(restored) == sample_table(original)
    assert dict(restored.rejections) == dict(original.rejections)
    # a sample processed before the restart is not counted twice; it is refused as it
    # would have been without the restart (the stream monitor's state is saved too)
    last_agc = [r for r in synthetic.records if isinstance(r, AgcRecord)][-1]
    sequence_refusals = original.rejections["sequence"]
    restored.on_agc(last_agc)
    original.on_agc(last_agc)
    assert restored.rejections["sequence"] == sequence_refusals + 1
    assert dict(restored.rejections) == dict(original.rejections)
    assert len(restored.samples) == len(original.samples)
    result_a = original.finish()
    result_b = restored.finish()
    np.testing.assert_allclose(result_b.mean, result_a.mean, rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(result_b.cov, result_a.cov, rtol=1e-12, atol=1e-12 * float(np.max(np.abs(result_a.cov))))
    assert result_b.samples_used == result_a.samples_used
    assert result_b.samples_per_point == result_a.samples_per_point
    assert set(result_b.backlash) == set(result_a.backlash)
    for axis, est in result_a.backlash.items():
        assert result_b.backlash[axis].value_rad == pytest.approx(est.value_rad, rel=1e-12, abs=1e-15)


def _telemetry_after(records: list[Any], from_s: float, until_s: float) -> list[Any]:
    """Attitude, gimbal and status records continuing the last ones of ``records``,
    1 s apart from ``from_s`` to ``until_s`` (what the streams keep sending while
    an ended pass waits for its last samples)."""
    last = {kind: next(r for r in reversed(records) if isinstance(r, kind))
            for kind in (AttitudeRecord, GimbalRecord, StatusRecord)}
    out: list[Any] = []
    for k, t in enumerate(np.arange(from_s, until_s, 1.0), start=1):
        for _kind, rec in last.items():
            out.append(replace(rec, time_s=float(t), sequence=rec.sequence + k))
    return out


def test_an_ended_pass_keeps_no_telemetry_beyond_its_history_past_the_end(synthetic: Synthetic,
                                                                          baseline: CalibrationPass) -> None:
    """While an ended pass waits for its last samples (a lagging node at a fast
    clock) the streams go on; the buffers, and so every state save, must not
    grow with them, and the result must not change."""
    from hga_pointing.estimation.pipeline import HISTORY_S

    end_s = synthetic.pattern_end_s
    head = [r for r in synthetic.records if r.time_s <= end_s]
    last_s = max(r.time_s for r in head)

    def ended_pass(wait_s: float) -> CalibrationPass:
        calibration = feed(synthetic.new_pass(), head)
        calibration.end(end_s)
        return feed(calibration, _telemetry_after(head, last_s + 1.0, end_s + wait_s))

    short, long = ended_pass(HISTORY_S + 30.0), ended_pass(20.0 * HISTORY_S)
    for buffer in ("_attitude", "_gimbal", "_status"):
        newest = getattr(long, buffer)[-1].time_s
        assert end_s + HISTORY_S <= newest <= end_s + HISTORY_S + 1.0, buffer
    assert len(json.dumps(long.to_state_dict())) == len(json.dumps(short.to_state_dict()))
    assert long.complete(last_s) and short.complete(last_s)
    result_short, result_long = short.finish(), long.finish()
    np.testing.assert_array_equal(result_long.mean, result_short.mean)
    np.testing.assert_array_equal(result_long.cov, result_short.cov)
    assert result_long.samples_used == result_short.samples_used > 0


def _legacy_state(state: dict[str, Any]) -> dict[str, Any]:
    """``state`` in the format saved before the rejector and monitors were (up to 2026-12-17):
    the undecided samples and the time up to which samples were decided, nothing more."""
    new_keys = ("rejector", "awaiting_agc", "pending_agc", "processed_agc", "last_processed_agc_s", "was_moving",
                "last_still_s", "monitors")
    old = {k: v for k, v in state.items() if k not in new_keys}
    undecided = sorted(state["awaiting_agc"] + state["pending_agc"], key=lambda r: r["time_s"])
    last = state["last_processed_agc_s"]
    old["undecided_agc"] = undecided
    old["last_agc_time_s"] = (undecided[0]["time_s"] if undecided else last + 1.0) - 1.0e-6
    return old


@pytest.mark.parametrize("legacy", [False, True], ids=["current", "legacy-state"])
def test_mid_pass_restart_loses_no_sample(synthetic: Synthetic, baseline: CalibrationPass, legacy: bool) -> None:
    saved_at = synthetic.still_agc_times(3)[6]
    head = [r for r in synthetic.records if r.time_s <= saved_at]
    tail = [r for r in synthetic.records if r.time_s > saved_at]
    before = feed(synthetic.new_pass(), head)
    restarted = synthetic.new_pass()
    state = json.loads(json.dumps(before.to_state_dict()))
    restarted.restore(_legacy_state(state) if legacy else state)
    feed(restarted, tail)
    assert _accepted_times(restarted) == _accepted_times(baseline)


def _restart_every(synthetic: Synthetic, records: list[Any], cut_every: int) -> CalibrationPass:
    """Feed ``records``, saving (through JSON) and restoring into a fresh pass every ``cut_every`` records."""
    calibration = synthetic.new_pass()
    for k in range(0, len(records), cut_every):
        feed(calibration, records[k:k + cut_every])
        restarted = synthetic.new_pass()
        restarted.restore(json.loads(json.dumps(calibration.to_state_dict())))
        calibration = restarted
    return calibration


@pytest.mark.parametrize("cut_every", [7, 23, 101])
def test_restarts_anywhere_decide_every_sample_as_the_uninterrupted_pass(synthetic: Synthetic, cut_every: int) -> None:
    """A restart may fall while samples wait for the transient decision, while a slew
    is open, during a jump's rejection or its settling: the restored pass carries on
    exactly (same samples, same rejections with the same reasons), as if never stopped.
    Two points get an injected disturbance outside any slew (a 40-s dip of 4 dB, then
    a level alternating by +/-0.5 dB, between the 0.73-dB settle and the 1.22-dB jump
    thresholds) so that cuts cross the data-driven rule's jump, post-samples and
    settling states."""

    def disturbance_db(time_s: float) -> float:
        for start in (synthetic.still_agc_times(2)[0], synthetic.still_agc_times(5)[0]):
            k = round((time_s - start) / 5.0)
            if 0 <= k < 8:
                return -4.0
            if 12 <= k < 20:
                return 0.5 if k % 2 else -0.5
        return 0.0

    stepped = [replace(r, signal_dbm=r.signal_dbm + disturbance_db(r.time_s)) if isinstance(r, AgcRecord) else r
               for r in synthetic.records]
    uninterrupted = feed(synthetic.new_pass(), stepped)
    assert uninterrupted.rejections["transient"] >= 6 and uninterrupted.rejections["settling"] >= 1, \
        uninterrupted.rejections
    restarted = _restart_every(synthetic, stepped, cut_every)
    assert sample_table(restarted) == sample_table(uninterrupted)
    assert dict(restarted.rejections) == dict(uninterrupted.rejections)
    assert restarted.processed_agc == uninterrupted.processed_agc
    a, b = uninterrupted.finish(), restarted.finish()
    np.testing.assert_array_equal(b.mean, a.mean)
    np.testing.assert_array_equal(b.cov, a.cov)


@given(st.one_of(st.none(), st.tuples(st.floats(allow_nan=True), st.floats(allow_nan=True))),
       st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=20))
def test_the_attitude_extremes_in_one_go_are_the_fold_of_one_value_at_a_time(
        extremes: tuple[float, float] | None, values: list[float]) -> None:
    """The extremes the dequantisation starts from are taken over a window's records in one go;
    they equal the value-by-value fold bit for bit, NaN included (same comparisons, same order)."""
    folded = extremes
    for v in values:
        folded = _widened(folded, v)
    assert repr(_extended(extremes, values)) == repr(folded)
