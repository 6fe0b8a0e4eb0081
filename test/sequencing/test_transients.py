"""Tests of transient rejection (hga_pointing/sequencing/transients.py)."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hga_pointing.constants import AGC_AVERAGING_S, SLEW_CENTRE_SPACING_S, VALID_DATA_PER_POINT_S
from hga_pointing.errors import ConfigError, HgaError
from hga_pointing.model.agc import AgcConfig, AgcReceiver, AgcSample
from hga_pointing.sequencing.transients import (
    TransientRejector,
    reject_agc_samples,
    reject_transients,
    valid_seconds_per_slot,
)
from hga_pointing.sim.world import WorldConfig

SHIPPED = WorldConfig.load(seed=0)
AGC = SHIPPED.agc_config
TRANSIENT = SHIPPED.transient_config
"""The receiver and the rejection of config/models.yaml, their only source of settings."""

SLOT = SLEW_CENTRE_SPACING_S
SLEW_S = 6.0
LEVELS_DBM = [-150.0, -153.0, -156.5, -151.0, -150.4, -158.0, -152.0, -150.0, -154.0, -150.2, -155.0]
"""One settled level per 3-min point, like Fig. 8: steps of 0.4 to 8 dB."""


def true_level(t_s: float) -> float:
    """Piecewise-constant level with a linear 6-s slew at each slot start."""
    k = min(int(t_s // SLOT), len(LEVELS_DBM) - 1)
    tau = t_s - k * SLOT
    if k == 0 or tau >= SLEW_S:
        return LEVELS_DBM[k]
    return LEVELS_DBM[k - 1] + (LEVELS_DBM[k] - LEVELS_DBM[k - 1]) * tau / SLEW_S


def synthetic(seed: int, config: AgcConfig = AGC) -> tuple[np.ndarray, np.ndarray, list[tuple[float, float]]]:
    receiver = AgcReceiver("X", np.random.default_rng(seed), config)
    samples = receiver.advance_to(len(LEVELS_DBM) * SLOT, true_level)
    times = np.array([s.time_s for s in samples])
    values = np.array([s.signal_dbm for s in samples])
    windows = [(k * SLOT, k * SLOT + SLEW_S) for k in range(1, len(LEVELS_DBM))]
    return times, values, windows


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_valid_data_per_point_is_about_2p5_minutes(seed: int) -> None:
    times, values, windows = synthetic(seed)
    result = reject_transients(times, values, windows, TRANSIENT)
    starts = [k * SLOT for k in range(1, len(LEVELS_DBM))]
    valid_s = valid_seconds_per_slot(times, result.valid, starts, SLOT, AGC.averaging_s)
    assert np.all((valid_s >= 140.0) & (valid_s <= 160.0)), valid_s
    assert float(np.mean(valid_s)) == pytest.approx(VALID_DATA_PER_POINT_S, abs=10.0)


def test_rejected_windows_cover_lag_and_overshoot() -> None:
    """Every sample whose noise-free value is off the settled level by > 0.02 dB is rejected."""
    noiseless = replace(AGC, antenna_noise_db=0.0, pattern_residual_db=0.0, quantisation_step_db=0.0)
    times, clean, _ = synthetic(0, noiseless)
    settled = np.array([LEVELS_DBM[min(int((t - 1e-9) // SLOT), len(LEVELS_DBM) - 1)] for t in times])
    disturbed = np.abs(clean - settled) > 0.02
    assert disturbed.sum() >= 3 * (len(LEVELS_DBM) - 1)  # the transients are really there
    for seed in (4, 5):
        t, noisy, windows = synthetic(seed)
        np.testing.assert_array_equal(t, times)
        result = reject_transients(t, noisy, windows, TRANSIENT)
        assert not np.any(result.valid & disturbed)
        # the data-driven detector alone catches every transient of a step above 3 dB
        alone = reject_transients(t, noisy, (), TRANSIENT)
        big = np.zeros_like(disturbed)
        for k in range(1, len(LEVELS_DBM)):
            if abs(LEVELS_DBM[k] - LEVELS_DBM[k - 1]) > 3.0:
                in_slot = (t > k * SLOT) & (t <= (k + 1) * SLOT)
                big |= in_slot & (np.abs(clean - settled) > 0.05)
        assert big.any()
        assert not np.any(alone.valid & big)


def _stream(times, values, windows, config=TRANSIENT, valid=None, reasons=None, open_windows=False, save_after=None):
    """Feed a stream to TransientRejector honouring the reporting contract; return decisions and delays.

    ``save_after``: after that many samples, replace the rejector by one rebuilt
    from its saved state (through JSON), as a restarted node does.
    """
    rejector = TransientRejector(config)
    events = []
    for start, stop in windows:
        events += [(start, "start", stop), (stop, "stop", None)] if open_windows else [(start, "add", stop)]
    events.sort(key=lambda e: (e[0], e[1] != "start"))
    decisions, delays = [], []
    for i, (t, v) in enumerate(zip(times, values, strict=False)):
        while events and events[0][0] < t:
            when, kind, stop = events.pop(0)
            if kind == "add":
                rejector.add_slew(when, stop)
            elif kind == "start":
                rejector.slew_started(when)
            else:
                rejector.slew_stopped(when)
        ok = True if valid is None else bool(valid[i])
        why = "" if reasons is None else reasons[i]
        for decision in rejector.feed(float(t), float(v), ok, why):
            decisions.append(decision)
            delays.append(i - decision.index)
        if i + 1 == save_after:
            rejector = TransientRejector.from_state_dict(json.loads(json.dumps(rejector.to_state_dict())), config)
    decisions += rejector.flush()
    return decisions, delays, rejector.delay_samples


@pytest.mark.parametrize("open_windows", [False, True])
def test_streaming_agrees_with_batch_on_synthetic_agc(open_windows: bool) -> None:
    times, values, windows = synthetic(8)
    batch = reject_transients(times, values, windows, TRANSIENT)
    decisions, delays, bound = _stream(times, values, windows, open_windows=open_windows)
    assert [d.index for d in decisions] == list(range(len(times)))
    assert [d.reason for d in decisions] == list(batch.reasons)
    assert [d.valid for d in decisions] == list(batch.valid)
    assert max(delays) <= bound == 2


def _random_stream(seed: int, n: int = 120):
    """A random walk with outliers, NaNs, invalid samples and four random slews."""
    rng = np.random.default_rng(seed)
    times = AGC_AVERAGING_S * np.arange(1, n + 1)
    values = -150.0 + np.cumsum(rng.normal(0.0, 0.4, n)) + np.where(rng.random(n) < 0.05, rng.normal(0, 4, n), 0.0)
    values[rng.random(n) < 0.05] = np.nan
    valid = rng.random(n) > 0.05
    reasons = ["" if ok else "out of lock" for ok in valid]
    starts = np.sort(rng.uniform(0.0, times[-1], 4))
    windows = [(float(s), float(s + rng.uniform(0.0, 30.0))) for s in starts]
    return times, values, valid, reasons, windows


@settings(max_examples=60, deadline=None)
@given(
    st.integers(min_value=0, max_value=10_000),
    st.integers(min_value=0, max_value=3),
    st.integers(min_value=0, max_value=6),
    st.floats(min_value=0.0, max_value=5.0),
)
def test_streaming_agrees_with_batch_on_random_streams(seed: int, pre: int, post: int, pre_margin: float) -> None:
    times, values, valid, reasons, windows = _random_stream(seed)
    config = replace(TRANSIENT, pre_samples=pre, post_samples=post,
                     pre_margin_s=min(pre_margin, pre * AGC_AVERAGING_S))
    batch = reject_transients(times, values, windows, config, valid, reasons)
    decisions, delays, bound = _stream(times, values, windows, config, valid, reasons)
    assert [d.reason for d in decisions] == list(batch.reasons)
    assert all(delay <= bound for delay in delays)


def test_reasons_and_input_flags() -> None:
    times = AGC_AVERAGING_S * np.arange(1, 13)
    values = np.full(12, -150.0)
    values[3] = np.nan
    values[7:] = -140.0  # a 10 dB jump at index 7
    valid = np.ones(12, dtype=bool)
    valid[1] = False
    reasons = [""] * 12
    reasons[1] = "out of lock"
    result = reject_transients(times, values, (), TRANSIENT, valid, reasons)
    assert result.reasons[1] == "out of lock"
    assert result.reasons[3] == "not finite"
    assert result.reasons[5:12] == ("transient",) * 7  # two before, the jump, four after
    assert result.valid[0] and result.valid[2] and result.valid[4]
    slewed = reject_transients(times, values, [(27.0, 29.0)], TRANSIENT)
    assert slewed.reasons[5:10] == ("slew",) * 5  # windows ending 30..50 s overlap [27, 49]
    assert slewed.reasons[10:12] == ("transient",) * 2


def test_settling_keeps_rejecting_until_level_is_stable() -> None:
    times = AGC_AVERAGING_S * np.arange(1, 21)
    values = np.array([-150.0] * 5 + [-140.0] + [-140.0 - 1.0 * k for k in range(1, 8)] + [-147.0] * 7)
    result = reject_transients(times, values, (), replace(TRANSIENT, post_samples=2))
    # jump at 5; 6, 7 in its post window; 8..12 keep moving by 1 dB (> 3 sigma * sqrt 2 = 0.73 dB)
    assert result.reasons[3:8] == ("transient",) * 5
    assert result.reasons[8:13] == ("settling",) * 5
    assert result.valid[13] and result.valid[19]  # -147 -> -147: stable again


def test_reject_agc_samples_flags_copies() -> None:
    times, values, windows = synthetic(6)
    samples = [AgcSample(float(t), "X", float(v), 0.05) for t, v in zip(times, values, strict=False)]
    flagged = reject_agc_samples(samples, windows, TRANSIENT)
    batch = reject_transients(times, values, windows, TRANSIENT)
    assert [s.valid for s in flagged] == list(batch.valid)
    assert [s.reason for s in flagged] == list(batch.reasons)
    assert all(s.valid for s in samples)  # inputs untouched


def test_config_and_window_errors() -> None:
    with pytest.raises(ConfigError, match="pre_margin_s"):
        replace(TRANSIENT, pre_margin_s=6.0, pre_samples=1)
    with pytest.raises(ConfigError, match="post_samples"):
        replace(TRANSIENT, post_samples=-1)
    with pytest.raises(ConfigError, match="noise_sigma_db"):
        replace(TRANSIENT, noise_sigma_db=0.0)
    with pytest.raises(HgaError, match="slew window"):
        reject_transients([5.0], [-150.0], [(10.0, 5.0)], TRANSIENT)
    with pytest.raises(HgaError, match="no open slew"):
        TransientRejector(TRANSIENT).slew_stopped(3.0)
    with pytest.raises(HgaError, match="times but"):
        reject_transients([5.0, 10.0], [-150.0], (), TRANSIENT)
    assert TRANSIENT.jump_threshold_db == pytest.approx(5.0 * math.sqrt(2.0) * 0.1720465, rel=1e-6)




@settings(max_examples=60, deadline=None)
@given(st.integers(min_value=0, max_value=10_000), st.integers(min_value=1, max_value=119), st.booleans())
def test_a_rejector_saved_and_restored_anywhere_decides_as_the_uninterrupted_one(seed: int, cut: int,
                                                                                  open_windows: bool) -> None:
    """A rejector saved through JSON after ``cut`` samples and rebuilt goes on with the
    same decisions, reasons included, as one never stopped: pending samples, the last
    usable level, a jump's rejection and settling, and open slews all survive."""
    times, values, valid, reasons, windows = _random_stream(seed)
    uninterrupted, _, _ = _stream(times, values, windows, TRANSIENT, valid, reasons, open_windows)
    assert [d.index for d in uninterrupted] == list(range(len(times)))
    restarted, _, _ = _stream(times, values, windows, TRANSIENT, valid, reasons, open_windows, save_after=cut)
    assert restarted == uninterrupted

def test_a_malformed_rejector_state_is_refused_naming_what_is_wrong() -> None:
    state = TransientRejector(TRANSIENT).to_state_dict()
    del state["pending"]
    with pytest.raises(HgaError, match="saved rejector state is malformed.*pending"):
        TransientRejector.from_state_dict(state, TRANSIENT)
    with pytest.raises(HgaError, match="slew window"):
        TransientRejector.from_state_dict({**TransientRejector(TRANSIENT).to_state_dict(), "windows": [[5.0, 1.0]]},
                                          TRANSIENT)
