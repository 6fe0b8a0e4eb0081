"""Tests of the attitude limit cycle and sensor telemetry (hga_pointing/model/attitude.py)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hga_pointing.constants import (
    ALPHA_X_RAD,
    DEG,
    LIMIT_CYCLE_DEADBAND_RAD,
    MRAD,
    PITCH_YAW_TELEMETRY_RESOLUTION_RAD,
    ROLL_TELEMETRY_RESOLUTION_RAD,
)
from hga_pointing.errors import ConfigError, HgaError
from hga_pointing.model.attitude import (
    OVERSHOOT_BOUND_RAD,
    AttitudeControl,
    LimitCycle,
    LimitCycleConfig,
    limit_cycle_period_s,
    null_offsets_rad,
)
from hga_pointing.sim.world import WorldConfig

SHIPPED = WorldConfig.load(seed=0).limit_cycle_configs
"""The limit cycles of config/models.yaml (their only source of settings), one per axis."""
PITCH = SHIPPED["pitch"]

CONFIGS = [
    PITCH,
    replace(PITCH, disturbance_accel_rad_per_s2=-5.0e-9, rate_after_firing_rad_per_s=20.0e-6),
    replace(PITCH, disturbance_accel_rad_per_s2=0.0, rate_after_firing_rad_per_s=5.0e-6),
    replace(PITCH, disturbance_accel_rad_per_s2=2.0e-8, rate_after_firing_rad_per_s=5.0e-6),  # one-sided
    replace(PITCH, disturbance_accel_rad_per_s2=-2.0e-8, rate_after_firing_rad_per_s=5.0e-6),  # one-sided, other edge
]


@settings(max_examples=60, deadline=None)
@given(
    st.integers(min_value=0, max_value=2**32 - 1),
    st.floats(min_value=0.05, max_value=400.0),
    st.sampled_from(range(len(CONFIGS))),
)
def test_angle_never_leaves_the_deadband(seed: int, dt_s: float, which: int) -> None:
    """|phi| <= D + 1e-12 rad over about three periods, any seed and time step."""
    config = CONFIGS[which]
    cycle = LimitCycle(config, np.random.default_rng(seed))
    n_steps = min(400, int(3.0 * cycle.period_s / dt_s) + 1)
    for _ in range(n_steps):
        cycle.advance(dt_s)
        assert abs(cycle.angle_rad) <= config.deadband_rad + OVERSHOOT_BOUND_RAD


def test_default_period_is_about_half_an_hour() -> None:
    period = limit_cycle_period_s(PITCH)
    assert period == pytest.approx(1773.44, abs=0.05)
    assert 60.0 < period < 3600.0


@pytest.mark.parametrize("config", CONFIGS)
def test_simulated_period_matches_analytic_formula(config: LimitCycleConfig) -> None:
    """Time between firings at the same edge equals the formula within 1 %."""
    cycle = LimitCycle(config, np.random.default_rng(1))
    edges_times: dict[int, list[float]] = {1: [], -1: []}
    for _ in range(12):
        cycle.advance_to(cycle.next_firing_time_s)
        edge = 1 if cycle.angle_rad > 0.0 else -1
        edges_times[edge].append(cycle.time_s)
    for times in edges_times.values():
        if len(times) >= 2:
            measured = float(np.mean(np.diff(times)))
            assert measured == pytest.approx(cycle.period_s, rel=0.01)


@pytest.mark.parametrize("config", CONFIGS[:3])
def test_period_formula_against_independent_time_stepping(config: LimitCycleConfig) -> None:
    """A plain fixed-step simulation (0.25 s) of the bang-bang law gives the same period within 1 %."""
    d = config.deadband_rad
    a = config.disturbance_accel_rad_per_s2
    w_f = config.rate_after_firing_rad_per_s
    dt = 0.25
    angle, rate, t = d, -w_f, 0.0
    firings_at_top = []
    while len(firings_at_top) < 3:
        angle += rate * dt + 0.5 * a * dt * dt
        rate += a * dt
        t += dt
        if angle >= d and rate > 0.0:
            rate = -w_f
            firings_at_top.append(t)
        elif angle <= -d and rate < 0.0:
            rate = w_f
    measured = firings_at_top[2] - firings_at_top[1]
    assert measured == pytest.approx(limit_cycle_period_s(config), rel=0.01)


def test_propagation_is_exact_whatever_the_time_chopping() -> None:
    one = LimitCycle(PITCH, np.random.default_rng(5))
    many = LimitCycle(PITCH, np.random.default_rng(5))
    rng = np.random.default_rng(99)
    for dt in rng.uniform(0.0, 50.0, size=500):
        many.advance(float(dt))
    one.advance_to(many.time_s)
    assert many.angle_rad == pytest.approx(one.angle_rad, abs=1e-15)
    assert many.rate_rad_per_s == pytest.approx(one.rate_rad_per_s, abs=1e-18)
    assert many.firings == one.firings > 0


def test_rate_after_firing_and_reversal_at_edge() -> None:
    config = PITCH
    cycle = LimitCycle(config, np.random.default_rng(2))
    cycle.advance_to(cycle.next_firing_time_s)
    assert abs(cycle.angle_rad) == config.deadband_rad
    assert abs(cycle.rate_rad_per_s) == config.rate_after_firing_rad_per_s
    assert cycle.angle_rad * cycle.rate_rad_per_s < 0.0  # rate now points inward


def test_determinism_with_seed() -> None:
    z = np.zeros(11)

    def trajectory(seed: int) -> list[tuple[float, float, float]]:
        control = AttitudeControl(np.random.default_rng(seed), z, SHIPPED)
        out = []
        for _ in range(50):
            control.advance(37.0)
            att = control.limit_cycle_angles()
            out.append((att.pitch_rad, att.yaw_rad, att.roll_rad))
        return out

    assert trajectory(11) == trajectory(11)
    assert trajectory(11) != trajectory(12)


def _z_with_nulls() -> np.ndarray:
    z = np.zeros(11)
    z[0], z[1], z[2] = 1.2 * MRAD, -0.7 * MRAD, 0.3 * MRAD
    z[6] = 20.0 * MRAD  # not an attitude term: must not enter
    return z


@settings(max_examples=50, deadline=None)
@given(st.floats(min_value=0.0, max_value=5000.0), st.floats(min_value=20.0, max_value=160.0))
def test_telemetry_is_true_minus_null_offsets_quantised(t_s: float, beta_s_deg: float) -> None:
    z = _z_with_nulls()
    control = AttitudeControl(np.random.default_rng(3), z, SHIPPED)
    control.advance_to(t_s)
    beta_s = beta_s_deg * DEG
    tele = control.attitude_telemetry(beta_s).as_array()
    true = control.true_attitude(beta_s).as_array()
    np.testing.assert_allclose(true - control.limit_cycle_angles().as_array(), null_offsets_rad(z, beta_s), atol=1e-15)
    cot_b = math.cos(beta_s) / math.sin(beta_s)
    e1 = np.array([z[0], z[1], z[2] + z[0] * math.cos(ALPHA_X_RAD) * cot_b - z[1] * math.sin(ALPHA_X_RAD) * cot_b])
    np.testing.assert_allclose(null_offsets_rad(z, beta_s), e1, atol=1e-15)
    pitch_yaw = PITCH_YAW_TELEMETRY_RESOLUTION_RAD
    resolutions = np.array([pitch_yaw, pitch_yaw, ROLL_TELEMETRY_RESOLUTION_RAD])
    counts = tele / resolutions
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)  # exact multiples of the quantum
    assert np.all(np.abs(tele - (true - e1)) <= 0.5 * resolutions + 1e-15)


def test_telemetry_steps_are_exactly_one_quantum() -> None:
    control = AttitudeControl(np.random.default_rng(4), _z_with_nulls(), SHIPPED)
    pitch_values = set()
    for _ in range(400):
        control.advance(5.0)
        pitch = control.attitude_telemetry(90.0 * DEG).pitch_rad
        pitch_values.add(round(pitch / PITCH_YAW_TELEMETRY_RESOLUTION_RAD, 9))
    levels = np.array(sorted(pitch_values))
    assert len(levels) > 10
    np.testing.assert_allclose(np.diff(levels), 1.0, atol=1e-9)  # consecutive telemetered levels one quantum apart
    assert LIMIT_CYCLE_DEADBAND_RAD / PITCH_YAW_TELEMETRY_RESOLUTION_RAD == pytest.approx(12.5)


def test_errors() -> None:
    with pytest.raises(ConfigError, match="rate_after_firing_rad_per_s"):
        replace(PITCH, rate_after_firing_rad_per_s=0.0)
    with pytest.raises(ConfigError, match="deadband_rad"):
        replace(PITCH, deadband_rad=float("nan"))
    with pytest.raises(ConfigError, match="z_si"):
        AttitudeControl(np.random.default_rng(0), np.zeros(5), SHIPPED)
    with pytest.raises(ConfigError, match="exactly the axes"):
        AttitudeControl(np.random.default_rng(0), np.zeros(11), {"spin": PITCH})
    with pytest.raises(ConfigError, match="exactly the axes"):
        AttitudeControl(np.random.default_rng(0), np.zeros(11), {"pitch": PITCH, "yaw": PITCH})
    cycle = LimitCycle(PITCH, np.random.default_rng(0), start_time_s=100.0)
    assert cycle.time_s == 100.0
    with pytest.raises(HgaError, match="cannot advance"):
        cycle.advance_to(50.0)
