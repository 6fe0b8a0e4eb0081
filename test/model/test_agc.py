"""Tests of the DSS-14 AGC receiver model (hga_pointing/model/agc.py)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from hga_pointing.constants import (
    AGC_AVERAGING_S,
    AGC_TRANSIENT_MAX_S,
    AGC_TRANSIENT_MIN_S,
    ANTENNA_NOISE_DB,
    PATTERN_MODEL_RESIDUAL_DB,
)
from hga_pointing.errors import ConfigError, HgaError, MeasurementError
from hga_pointing.model.agc import (
    AgcConfig,
    AgcReceiver,
    AgcSample,
    second_order_step_response,
    simulate_agc,
    transient_metrics,
)
from hga_pointing.sim.world import WorldConfig

SHIPPED = WorldConfig.load(seed=0).agc_config
"""The receiver of config/models.yaml (its only source of settings)."""
FINE = replace(SHIPPED, step_s=0.5)
"""A finer internal step than the shipped one, to resolve the lag and the overshoot lobe."""
NOISELESS = replace(FINE, antenna_noise_db=0.0, pattern_residual_db=0.0, quantisation_step_db=0.0)


def test_noise_of_averaged_samples_matches_stated_sigma() -> None:
    """1-sigma = hypot(0.14, 0.1) = 0.172 dB, within 10 %, over 2000 seeded samples."""
    receiver = AgcReceiver("X", np.random.default_rng(2024), SHIPPED)
    samples = receiver.advance_to(2000 * AGC_AVERAGING_S, -150.0)
    values = np.array([s.signal_dbm for s in samples])
    assert len(values) == 2000
    expected = math.hypot(ANTENNA_NOISE_DB, PATTERN_MODEL_RESIDUAL_DB)
    assert expected == pytest.approx(0.172, abs=5e-4)
    assert float(np.std(values, ddof=1)) == pytest.approx(expected, rel=0.10)
    assert float(np.mean(values)) == pytest.approx(-150.0, abs=4.0 * expected / math.sqrt(len(values)))
    # white: lag-1 autocorrelation of the sample stream is small
    centred = values - values.mean()
    rho = float(np.dot(centred[:-1], centred[1:]) / np.dot(centred, centred))
    assert abs(rho) < 0.1


def _step_run(config: AgcConfig, step_time_s: float = 100.0, low: float = -150.0, high: float = -145.0):
    receiver = AgcReceiver("X", np.random.default_rng(0), config, record_trace=True)
    samples = receiver.advance_to(200.0, lambda t: low if t < step_time_s else high)
    times, trace = receiver.trace
    return samples, times, trace


def test_step_input_shows_lag_and_overshoot_of_5_to_10_s() -> None:
    """Section IV: delay before and overshoot after a transient, each 5-10 s."""
    step_time = 100.0
    samples, times, trace = _step_run(NOISELESS, step_time)
    fraction = (trace - -150.0) / 5.0
    half_time = float(times[np.argmax(fraction >= 0.5)]) - step_time
    lag = half_time + 0.5 * AGC_AVERAGING_S  # electronics + mean delay of the 5-s boxcar
    first_above = int(np.argmax(fraction > 1.0))
    back_below = first_above + int(np.argmax(fraction[first_above:] <= 1.0))
    overshoot = float(times[back_below] - times[first_above])  # first lobe, on the 0.5-s grid
    assert AGC_TRANSIENT_MIN_S <= lag <= AGC_TRANSIENT_MAX_S
    assert AGC_TRANSIENT_MIN_S <= overshoot <= AGC_TRANSIENT_MAX_S
    metrics = transient_metrics(NOISELESS)
    assert metrics.lag_s == pytest.approx(lag, abs=0.5)
    assert metrics.overshoot_s == pytest.approx(overshoot, abs=0.5)
    assert AGC_TRANSIENT_MIN_S <= metrics.lag_s <= AGC_TRANSIENT_MAX_S
    assert AGC_TRANSIENT_MIN_S <= metrics.overshoot_s <= AGC_TRANSIENT_MAX_S
    # the averaged samples show both: the first window after the step still
    # reads (nearly) the old level, and one window overshoots the new one
    by_time = {s.time_s: s.signal_dbm for s in samples}
    assert by_time[step_time + 5.0] < -149.0
    assert max(by_time.values()) > -145.0 + 0.04 * 5.0  # 5-s averaging smooths the 16 % peak to ~5 %
    assert by_time[195.0] == pytest.approx(-145.0, abs=1e-6)


def test_fine_trace_matches_analytic_step_response() -> None:
    samples, times, trace = _step_run(NOISELESS, 100.0)
    after = times > 100.0
    analytic = -150.0 + 5.0 * second_order_step_response(NOISELESS, times[after] - 100.0)
    np.testing.assert_allclose(trace[after], analytic, atol=1e-9)


def test_quantisation_default_and_custom_steps() -> None:
    for step in (0.05, 0.2):
        config = replace(SHIPPED, quantisation_step_db=step)
        samples = AgcReceiver("S", np.random.default_rng(1), config).advance_to(500.0, -151.234)
        counts = np.array([s.signal_dbm for s in samples]) / step
        np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
        assert all(s.quantisation_step_db == step for s in samples)
        assert all(s.band == "S" for s in samples)
    raw = AgcReceiver("X", np.random.default_rng(1), NOISELESS).advance_to(20.0, -151.234)
    assert raw[-1].signal_dbm == pytest.approx(-151.234, abs=1e-9)


def test_determinism_and_chopping_invariance() -> None:
    levels = -150.0 - 3.0 * np.sin(np.arange(4000) * 0.01)
    first = simulate_agc(levels, "X", np.random.default_rng(42), FINE)
    second = simulate_agc(levels, "X", np.random.default_rng(42), FINE)
    assert first == second
    receiver = AgcReceiver("X", np.random.default_rng(42), FINE)
    chopped: list[AgcSample] = []
    t = 0.0
    for dt in np.random.default_rng(7).uniform(0.0, 12.0, size=400):
        t = min(t + float(dt), 2000.0)
        chopped += receiver.advance_to(t, lambda s: float(levels[round(s / 0.5)]))
    chopped += receiver.advance_to(2000.0, lambda s: float(levels[round(s / 0.5)]))
    assert chopped == first
    assert [s.time_s for s in first[:3]] == [5.0, 10.0, 15.0]


def test_scale_factor_error() -> None:
    config = replace(NOISELESS, scale_factor_ratio=1.1, scale_reference_dbm=-150.0)
    samples = AgcReceiver("X", np.random.default_rng(0), config).advance_to(20.0, -140.0)
    assert samples[-1].signal_dbm == pytest.approx(-150.0 + 1.1 * 10.0, abs=1e-9)


def test_out_of_lock_and_bad_inputs() -> None:
    receiver = AgcReceiver("X", np.random.default_rng(0), replace(SHIPPED, threshold_dbm=-170.0))
    samples = receiver.advance_to(10.0, -180.0)
    assert [(s.valid, s.reason) for s in samples] == [(False, "out of lock")] * 2
    samples = receiver.advance_to(20.0, -math.inf)  # pattern null: clamped, still out of lock
    assert all(not s.valid and math.isfinite(s.signal_dbm) for s in samples)
    with pytest.raises(MeasurementError, match="not usable"):
        receiver.step(float("nan"))
    with pytest.raises(HgaError, match="cannot advance"):
        receiver.advance_to(5.0, -150.0)


def test_config_errors() -> None:
    with pytest.raises(ConfigError, match="delay_s"):
        replace(FINE, delay_s=0.3)
    with pytest.raises(ConfigError, match="damping_ratio"):
        replace(SHIPPED, damping_ratio=1.0)
    with pytest.raises(ConfigError, match="averaging_s"):
        replace(FINE, averaging_s=5.2)
    with pytest.raises(ConfigError, match="band"):
        AgcReceiver("K", np.random.default_rng(0), SHIPPED)


@pytest.mark.parametrize("config", [SHIPPED, FINE], ids=["shipped", "0.5-s step"])
def test_a_drifting_level_comes_out_late_by_the_ramp_lag(config: AgcConfig) -> None:
    """Fed a level that rises at a constant rate, every 5-s sample reports the level ramp_lag_s
    before the centre of its window: the delay and 2 zeta / wn of the electronics, whatever the
    internal step."""
    from hga_pointing.model.agc import ramp_lag_s

    lag = ramp_lag_s(config)
    continuous = config.delay_s + 2.0 * config.damping_ratio / config.natural_frequency_rad_per_s
    assert lag == pytest.approx(continuous, abs=1e-3)
    rate_db_per_s = 0.01
    quiet = replace(config, antenna_noise_db=0.0, pattern_residual_db=0.0, quantisation_step_db=0.0)
    receiver = AgcReceiver("X", np.random.default_rng(0), quiet)
    samples = [s for s in receiver.advance_to(600.0, lambda t: -130.0 + rate_db_per_s * t) if s.time_s > 200.0]
    assert len(samples) > 50
    for sample in samples:
        reported_at_s = sample.time_s - 0.5 * config.averaging_s - lag
        assert sample.signal_dbm == pytest.approx(-130.0 + rate_db_per_s * reported_at_s, abs=1e-9)
