"""Tests of the patched-conic cruise and the frame-A geometry (Fig. 4)."""

from __future__ import annotations

import numpy as np
import pytest

from hga_pointing.constants import (
    DEG,
    MERCURY_ENCOUNTER_DAY,
    VENUS_ENCOUNTER_DAY,
)
from hga_pointing.model.trajectory import (
    CANOPUS_UNIT_ICRF,
    LAUNCH_OFFSET_M,
    MAX_DAY_FROM_LAUNCH,
    Trajectory,
    TrajectoryError,
    celestial_basis,
    clock_cone_rad,
    julian_date_from_iso_utc,
)

AU = 1.495978707e11
KM = 1000.0
MISSION_DAYS = np.linspace(0.0, 150.0, 601)


@pytest.fixture(scope="module")
def trajectory() -> Trajectory:
    return Trajectory.default()


def test_default_is_cached(trajectory: Trajectory) -> None:
    assert Trajectory.default() is trajectory


def test_julian_date_of_launch() -> None:
    # 1973-11-03 00:00 UTC is JD 2441989.5 (1402 days after 1970-01-01 = JD 2440587.5).
    assert julian_date_from_iso_utc("1973-11-03T05:45:00") == pytest.approx(2441989.7395833, abs=1e-6)


def test_encounter_days_match_table_a1_calendar_count(trajectory: Trajectory) -> None:
    # Table A1 counts calendar days (94, 147); elapsed days are 94.47 and 146.63.
    assert trajectory.venus_day == pytest.approx(VENUS_ENCOUNTER_DAY, abs=0.5)
    assert trajectory.mercury_day == pytest.approx(MERCURY_ENCOUNTER_DAY, abs=0.5)


def test_launch_starts_one_lunar_distance_from_earth(trajectory: Trajectory) -> None:
    state = trajectory.state(0.0)
    assert state.earth_range_m == pytest.approx(LAUNCH_OFFSET_M, rel=1e-9)
    assert 3.0e8 < state.earth_range_m < 5.0e8
    assert state.sun_distance_m == pytest.approx(0.992 * AU, rel=0.01)  # Earth in early November


def test_spacecraft_is_at_the_planets_at_the_flybys(trajectory: Trajectory) -> None:
    ephemeris = trajectory.ephemeris
    for body, day in (("venus", trajectory.venus_day), ("mercury", trajectory.mercury_day)):
        planet = ephemeris.heliocentric_m(body, trajectory.launch_jd + day)[0]
        spacecraft = trajectory.spacecraft_position_m([day])[0]
        assert np.linalg.norm(spacecraft - planet) < 1.0 * KM


def test_arcs_are_continuous_at_venus(trajectory: Trajectory) -> None:
    epsilon_day = 1.0e-6  # 0.0864 s: at < 60 km/s the spacecraft moves < 6 km
    before, after = trajectory.spacecraft_position_m(
        [trajectory.venus_day - epsilon_day, trajectory.venus_day + epsilon_day]
    )
    assert np.linalg.norm(after - before) < 6.0 * KM
    # The velocity does jump: the Venus gravity assist, a few km/s.
    assert 2.0e3 < trajectory.venus_velocity_jump_m_per_s < 8.0e3


def test_earth_range_late_in_cruise(trajectory: Trajectory) -> None:
    # Values of this model: 0.809 AU on day 137, 1.001 AU on day 147
    # (Mariner 10 was about 148 million km from Earth at the Mercury flyby).
    assert trajectory.state(137.0).earth_range_m / AU == pytest.approx(0.809, abs=0.01)
    assert trajectory.state(147.0).earth_range_m / AU == pytest.approx(1.001, abs=0.01)
    assert trajectory.state(trajectory.venus_day).earth_range_m / AU == pytest.approx(0.295, abs=0.01)


def test_canopus_cone_angle_stays_near_ninety(trajectory: Trajectory) -> None:
    beta_s_deg = trajectory.states(MISSION_DAYS).beta_s_rad / DEG
    # Values of this model: 80.3 deg (day 150) to 101.3 deg (day ~62).
    assert beta_s_deg.min() == pytest.approx(80.31, abs=0.05)
    assert beta_s_deg.max() == pytest.approx(101.31, abs=0.05)
    assert np.all((beta_s_deg > 70.0) & (beta_s_deg < 110.0))


def test_unit_vectors_and_right_handed_frame(trajectory: Trajectory) -> None:
    states = trajectory.states(MISSION_DAYS)
    assert np.allclose(np.linalg.norm(states.earth_unit_a, axis=1), 1.0, atol=1e-12, rtol=0.0)
    a_hat, b_hat, c_hat = celestial_basis(states.spacecraft_position_m)
    for axis in (a_hat, b_hat, c_hat):
        assert np.allclose(np.linalg.norm(axis, axis=1), 1.0, atol=1e-12, rtol=0.0)
    assert np.allclose(np.sum(a_hat * b_hat, axis=1), 0.0, atol=1e-12)
    assert np.allclose(np.sum(b_hat * c_hat, axis=1), 0.0, atol=1e-12)
    assert np.allclose(np.cross(a_hat, b_hat), c_hat, atol=1e-12)
    # c points from the spacecraft to the Sun (the Sun is the origin).
    assert np.allclose(c_hat * states.sun_distance_m[:, None], -states.spacecraft_position_m, rtol=1e-12)


def test_canopus_has_clock_zero_and_cone_beta_s(trajectory: Trajectory) -> None:
    states = trajectory.states(MISSION_DAYS)
    a_hat, b_hat, c_hat = celestial_basis(states.spacecraft_position_m)
    canopus_a = np.stack([axis @ CANOPUS_UNIT_ICRF for axis in (a_hat, b_hat, c_hat)], axis=1)
    clock, cone = clock_cone_rad(canopus_a)
    assert np.allclose(np.minimum(clock, 2.0 * np.pi - clock), 0.0, atol=1e-12)
    assert np.allclose(cone, states.beta_s_rad, atol=1e-12)


def test_earth_clock_and_cone_match_the_unit_vector(trajectory: Trajectory) -> None:
    states = trajectory.states(MISSION_DAYS)
    cone = states.earth_cone_rad
    clock = states.earth_clock_rad
    rebuilt = np.stack([np.sin(cone) * np.cos(clock), np.sin(cone) * np.sin(clock), np.cos(cone)], axis=1)
    assert np.allclose(rebuilt, states.earth_unit_a, atol=1e-12)
    assert np.all((clock >= 0.0) & (clock < 2.0 * np.pi))


def test_vectorised_states_equal_scalar_state(trajectory: Trajectory) -> None:
    days = np.array([0.0, 19.0, 94.0, 111.0, 147.0])
    states = trajectory.states(days)
    for index, day in enumerate(days):
        single = trajectory.state(float(day))
        assert single.day == day
        assert np.allclose(single.earth_unit_a, states.earth_unit_a[index], atol=1e-15)
        assert single.beta_s_rad == pytest.approx(states.beta_s_rad[index], abs=1e-15)
    assert len(states) == days.size


@pytest.mark.parametrize("bad_day", [-1.0, MAX_DAY_FROM_LAUNCH + 1.0, float("nan")])
def test_rejects_days_outside_the_model(trajectory: Trajectory, bad_day: float) -> None:
    with pytest.raises(TrajectoryError, match="day_from_launch must be in"):
        trajectory.state(bad_day)


def test_unknown_body_is_refused(trajectory: Trajectory) -> None:
    with pytest.raises(TrajectoryError, match="unknown body 'mars'"):
        trajectory.ephemeris.heliocentric_m("mars", trajectory.launch_jd)
