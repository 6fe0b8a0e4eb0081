"""Tests of the stair-step pointing profile and its errors (Section V, Table 4, Fig. 12)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hga_pointing.config import load_mission
from hga_pointing.constants import DEG, POSITION_MODE_RESOLUTION_RAD
from hga_pointing.errors import ConfigError
from hga_pointing.model.earth_track import EarthTrack, earth_track
from hga_pointing.model.pointing import boresight_in_n
from hga_pointing.model.profile import (
    CRUISE_S_BAND,
    X_BAND_STATION_RISE,
    PiecewiseLinearProfile,
    StairStepCommands,
    boresight_angle_rad,
    boresight_in_n_array,
    command_update_error,
    fit_piecewise_linear,
    half_step_error_rad,
    knot_days_for,
    profile_approximation_error,
    stair_step_by_interval,
    stair_step_by_step_size,
    station_pass_error,
    strategy_report,
)
from hga_pointing.model.trajectory import Trajectory

DAY_S = 86400.0


@pytest.fixture(scope="module")
def trajectory() -> Trajectory:
    return Trajectory.default()


@pytest.fixture(scope="module")
def dense_track(trajectory: Trajectory) -> EarthTrack:
    """Commanded track sampled every 15 minutes over days 0..150."""
    return earth_track(trajectory, load_mission(), np.arange(0.0, 150.0 + 1e-9, 1.0 / 96.0))


def ramp(
    days: np.ndarray, boom_rate_deg_per_day: float, dish_rate_deg_per_day: float
) -> tuple[np.ndarray, np.ndarray]:
    return 40.0 * DEG + boom_rate_deg_per_day * DEG * days, 10.0 * DEG + dish_rate_deg_per_day * DEG * days


def approximation_rad(
    days: np.ndarray, boom: np.ndarray, dish: np.ndarray, n: int, fixed: tuple[float, ...] = ()
) -> float:
    profile = fit_piecewise_linear(days, boom, dish, n, fixed)
    return profile_approximation_error(days, boom, dish, profile).max_boresight_rad


@pytest.mark.parametrize("n_segments", [1, 2, 3, 5])
def test_linear_track_has_zero_approximation_error(n_segments: int) -> None:
    days = np.linspace(0.0, 30.0, 301)
    boom, dish = ramp(days, 1.7, -0.4)
    profile = fit_piecewise_linear(days, boom, dish, n_segments)
    error = profile_approximation_error(days, boom, dish, profile)
    assert error.max_boresight_rad < 1e-12
    assert error.max_boom_rad < 1e-12 and error.max_dish_rad < 1e-12
    assert profile.n_segments == n_segments


@settings(max_examples=30, deadline=None)
@given(curvature=st.floats(0.01, 1.0), rate=st.floats(-3.0, 3.0))
def test_error_decreases_with_segments_on_a_smooth_track(curvature: float, rate: float) -> None:
    days = np.linspace(0.0, 40.0, 801)
    boom = 60.0 * DEG + rate * DEG * days + curvature * DEG * days**2 / 40.0
    dish = 15.0 * DEG + 0.5 * curvature * DEG * np.sin(days / 12.0)
    errors = [approximation_rad(days, boom, dish, n) for n in (1, 2, 4, 8, 16)]
    assert all(later < earlier for earlier, later in zip(errors, errors[1:], strict=False))


@pytest.mark.parametrize("phase", ["primary", "secondary"])
def test_error_decreases_with_segments_on_the_earth_track(
    dense_track: EarthTrack, trajectory: Trajectory, phase: str
) -> None:
    mask = ~dense_track.commanded_is_secondary if phase == "primary" else dense_track.commanded_is_secondary
    days = dense_track.days[mask]
    boom = np.unwrap(dense_track.commanded_boom_rad[mask])
    dish = dense_track.commanded_dish_rad[mask]
    fixed = (trajectory.venus_day,)  # the flyby kink (primary phase only)
    errors = [approximation_rad(days, boom, dish, n, fixed) for n in range(1, 13)]
    assert all(later < earlier for earlier, later in zip(errors, errors[1:], strict=False))


def test_fixed_knot_moves_the_nearest_interior_knot() -> None:
    knots = knot_days_for(0.0, 100.0, 5, (94.47,))
    assert knots == pytest.approx([0.0, 20.0, 40.0, 60.0, 94.47, 100.0])
    assert knot_days_for(0.0, 100.0, 1, (50.0,)) == pytest.approx([0.0, 100.0])  # no interior knot
    assert knot_days_for(0.0, 100.0, 4, (150.0,)) == pytest.approx([0.0, 25.0, 50.0, 75.0, 100.0])


@pytest.mark.parametrize("steps", [1, 3, 7])
def test_step_size_update_error_on_a_ramp_is_half_the_step(steps: int) -> None:
    step = steps * POSITION_MODE_RESOLUTION_RAD
    days = np.linspace(0.0, 20.0, 200001)
    boom, dish = ramp(days, 2.0, 0.9)
    profile = fit_piecewise_linear(days, boom, dish, 1)
    commands = stair_step_by_step_size(profile, days, step)
    error = command_update_error(days, profile, commands)
    sample_motion = 2.0 * DEG * (days[1] - days[0])
    assert error.max_boom_rad == pytest.approx(step / 2.0, abs=sample_motion)
    assert error.max_dish_rad == pytest.approx(step / 2.0, abs=sample_motion)
    levels = commands.boom_rad / POSITION_MODE_RESOLUTION_RAD
    assert np.allclose(levels, np.round(levels), atol=1e-9)


def test_interval_update_error_on_a_ramp_is_half_the_step() -> None:
    days = np.linspace(0.0, 10.0, 10 * 96 + 1)
    boom, dish = ramp(days, 2.0, -0.8)
    profile = fit_piecewise_linear(days, boom, dish, 1)
    interval_day = 0.5
    commands = stair_step_by_interval(profile, 0.0, 10.0, interval_day * DAY_S, resolution_rad=0.0)
    error = command_update_error(days, profile, commands)
    assert error.max_boom_rad == pytest.approx(2.0 * DEG * interval_day / 2.0, rel=1e-9)
    assert error.max_dish_rad == pytest.approx(0.8 * DEG * interval_day / 2.0, rel=1e-9)
    boom_step, dish_step = commands.max_step_rad()
    assert boom_step == pytest.approx(2.0 * DEG * interval_day, rel=1e-9)
    assert dish_step == pytest.approx(0.8 * DEG * interval_day, rel=1e-9)


def test_interval_commands_are_quantised_to_position_mode() -> None:
    days = np.linspace(0.0, 5.0, 481)
    boom, dish = ramp(days, 1.3, 0.37)
    profile = fit_piecewise_linear(days, boom, dish, 2)
    commands = stair_step_by_interval(profile, 0.0, 5.0, 0.4 * DAY_S)
    for axis in (commands.boom_rad, commands.dish_rad):
        levels = axis / POSITION_MODE_RESOLUTION_RAD
        assert np.allclose(levels, np.round(levels), atol=1e-9)
    assert commands.command_days[0] == 0.0
    assert np.allclose(np.diff(commands.command_days), 0.4, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(boom=st.floats(-1.0, 5.0), dish=st.floats(-0.1, 3.2))
def test_vectorised_boresight_matches_pointing(boom: float, dish: float) -> None:
    assert np.allclose(boresight_in_n_array(boom, dish), boresight_in_n(boom, dish), atol=1e-12)


def test_small_offsets_map_to_the_boresight_angle() -> None:
    dish = 20.0 * DEG
    d_boom, d_dish = 1.0e-4, 0.5e-4
    angle = boresight_angle_rad(1.0, dish, 1.0 + d_boom, dish + d_dish)
    assert float(angle) == pytest.approx(np.hypot(d_boom * np.cos(dish), d_dish), rel=1e-4)


def test_memo_half_step_arithmetic() -> None:
    """0.87 deg boom and 0.37 deg dish steps 'contributed 0.47 deg error' (Section V)."""
    commands = StairStepCommands(
        np.array([0.0, 1.0]), np.array([0.0, 0.87 * DEG]), np.array([0.0, 0.37 * DEG])
    )
    assert half_step_error_rad(commands) / DEG == pytest.approx(0.47, abs=0.005)


def test_defaults_mirror_the_memo_numbers(dense_track: EarthTrack, trajectory: Trajectory) -> None:
    """Values on this trajectory/mounting; memo in comments (Table 4, Section V)."""
    report = strategy_report(dense_track, fixed_knot_days=(trajectory.venus_day,))
    assert max(report.cruise_approximation_deg) == pytest.approx(0.926, abs=0.005)  # memo 0.90-0.96
    assert report.cruise_max_step_deg[1] == pytest.approx((0.875, 0.375), abs=1e-9)  # memo 0.87 / 0.37
    assert max(report.cruise_half_step_deg) == pytest.approx(0.476, abs=0.002)  # memo 0.47
    assert max(report.cruise_update_deg) == pytest.approx(0.484, abs=0.005)
    assert report.x_band_combined_deg == pytest.approx(0.188, abs=0.005)  # memo 0.12 + 0.09
    unquantised = strategy_report(
        dense_track,
        dataclasses.replace(CRUISE_S_BAND, resolution_rad=0.0),
        dataclasses.replace(X_BAND_STATION_RISE, resolution_rad=0.0),
        fixed_knot_days=(trajectory.venus_day,),
    )
    assert unquantised.x_band_combined_deg == pytest.approx(0.123, abs=0.005)  # memo 0.12
    assert max(unquantised.cruise_update_deg) == pytest.approx(0.438, abs=0.005)  # memo 0.47


def test_profile_evaluation_holds_outside_the_knots() -> None:
    profile = PiecewiseLinearProfile(np.array([0.0, 1.0]), np.array([0.0, 1.0]), np.array([2.0, 2.0]))
    boom, dish = profile.evaluate(np.array([-1.0, 0.5, 2.0]))
    assert boom == pytest.approx([0.0, 0.5, 1.0])
    assert dish == pytest.approx([2.0, 2.0, 2.0])


def test_bad_parameters_are_refused(dense_track: EarthTrack) -> None:
    days = np.linspace(0.0, 1.0, 11)
    boom, dish = ramp(days, 1.0, 1.0)
    with pytest.raises(ConfigError, match="n_segments must be >= 1"):
        fit_piecewise_linear(days, boom, dish, 0)
    with pytest.raises(ConfigError, match="cannot fit 20 segments"):
        fit_piecewise_linear(days, boom, dish, 20)
    profile = fit_piecewise_linear(days, boom, dish, 1)
    with pytest.raises(ConfigError, match="update_interval_s must be > 0"):
        stair_step_by_interval(profile, 0.0, 1.0, 0.0)
    with pytest.raises(ConfigError, match="end_day"):
        stair_step_by_interval(profile, 1.0, 1.0, 3600.0)
    with pytest.raises(ConfigError, match="not a whole multiple"):
        stair_step_by_step_size(profile, days, 0.2 * DEG)
    with pytest.raises(ConfigError, match="step_rad must be >= resolution_rad"):
        stair_step_by_step_size(profile, days, 0.1 * DEG)
    with pytest.raises(ConfigError, match="spans the flip-flop"):
        station_pass_error(dense_track, 110.9)
