"""Tests of the universal-variable Lambert solver and Kepler propagation."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from hga_pointing.model.lambert import (
    LambertError,
    propagate_kepler,
    solve_lambert,
    specific_energy,
    stumpff_c,
    stumpff_s,
)

MU_EARTH = 398600.0e9
"""m^3/s^2, the value of Curtis Example 5.2."""
MU_SUN = 1.32712440018e20
AU = 1.495978707e11
DAY = 86400.0
HIT_TOLERANCE_M = 1000.0
"""The Lambert arc, integrated numerically, must reach r2 within 1 km."""


def two_body(_t: float, state: np.ndarray, mu: float) -> np.ndarray:
    r = state[:3]
    return np.concatenate([state[3:], -mu * r / np.linalg.norm(r) ** 3])


def integrate(r0: np.ndarray, v0: np.ndarray, duration_s: float, mu: float) -> np.ndarray:
    solution = solve_ivp(
        two_body, (0.0, duration_s), np.concatenate([r0, v0]), args=(mu,),
        method="DOP853", rtol=1.0e-12, atol=1.0e-6,
    )
    assert solution.success
    return solution.y[:, -1]


def test_stumpff_series_matches_closed_form_across_switch() -> None:
    z = np.array([-1.0e-3 - 1e-12, -1.0e-3 + 1e-12, 1.0e-3 - 1e-12, 1.0e-3 + 1e-12])
    assert np.allclose(stumpff_c(z[0]), stumpff_c(z[1]), rtol=1e-12)
    assert np.allclose(stumpff_s(z[2]), stumpff_s(z[3]), rtol=1e-12)
    assert float(stumpff_c(0.0)) == pytest.approx(0.5, abs=1e-15)
    assert float(stumpff_s(0.0)) == pytest.approx(1.0 / 6.0, abs=1e-15)


def test_curtis_example_5_2() -> None:
    """Curtis, Orbital Mechanics, Example 5.2: velocities printed to 5 figures."""
    r1 = np.array([5000.0, 10000.0, 2100.0]) * 1e3
    r2 = np.array([-14600.0, 2500.0, 7000.0]) * 1e3
    solution = solve_lambert(r1, r2, 3600.0, MU_EARTH)
    assert solution.velocity_departure_m_per_s == pytest.approx([-5992.5, 1925.4, 3245.6], abs=0.1)
    assert solution.velocity_arrival_m_per_s == pytest.approx([-3312.5, -4196.6, -385.29], abs=0.1)


def test_heliocentric_arc_hits_target_when_integrated() -> None:
    """A 90-day Earth-to-Venus-like arc, integrated with DOP853, lands within 1 km."""
    r1 = AU * np.array([1.0, 0.0, 0.0])
    r2 = 0.72 * AU * np.array([np.cos(2.3), np.sin(2.3), 0.03])
    tof = 90.0 * DAY
    solution = solve_lambert(r1, r2, tof, MU_SUN)
    final = integrate(r1, solution.velocity_departure_m_per_s, tof, MU_SUN)
    assert np.linalg.norm(final[:3] - r2) < HIT_TOLERANCE_M
    assert np.linalg.norm(final[3:] - solution.velocity_arrival_m_per_s) < 1.0e-3  # m/s
    e1 = specific_energy(r1, solution.velocity_departure_m_per_s, MU_SUN)
    e2 = specific_energy(r2, solution.velocity_arrival_m_per_s, MU_SUN)
    assert e2 == pytest.approx(e1, rel=1e-10)
    assert e1 < 0.0  # bound heliocentric orbit
    assert solution.universal_z > 0.0


def test_long_way_transfer_when_normal_is_reversed() -> None:
    r1 = AU * np.array([1.0, 0.0, 0.0])
    r2 = 0.72 * AU * np.array([np.cos(1.0), np.sin(1.0), 0.0])
    solution = solve_lambert(r1, r2, 200.0 * DAY, MU_SUN, orbit_normal=(0.0, 0.0, -1.0))
    assert solution.transfer_angle_rad == pytest.approx(2.0 * np.pi - 1.0, abs=1e-12)
    angular_momentum = np.cross(r1, solution.velocity_departure_m_per_s)
    assert angular_momentum[2] < 0.0
    final = integrate(r1, solution.velocity_departure_m_per_s, 200.0 * DAY, MU_SUN)
    assert np.linalg.norm(final[:3] - r2) < HIT_TOLERANCE_M


def test_hyperbolic_short_transfer() -> None:
    r1 = AU * np.array([1.0, 0.0, 0.0])
    r2 = AU * np.array([0.0, 1.2, 0.0])
    solution = solve_lambert(r1, r2, 20.0 * DAY, MU_SUN)
    assert solution.universal_z < 0.0
    assert specific_energy(r1, solution.velocity_departure_m_per_s, MU_SUN) > 0.0
    r_end, _ = propagate_kepler(r1, solution.velocity_departure_m_per_s, 20.0 * DAY, MU_SUN)
    assert np.linalg.norm(r_end[0] - r2) < HIT_TOLERANCE_M


def test_kepler_propagation_matches_integration_and_reverses() -> None:
    r0 = AU * np.array([0.9, 0.2, 0.01])
    v0 = np.array([-8000.0, 32000.0, 500.0])
    times = np.array([10.0, 45.0, 90.0]) * DAY
    positions, velocities = propagate_kepler(r0, v0, times, MU_SUN)
    for time_s, position, velocity in zip(times, positions, velocities, strict=False):
        final = integrate(r0, v0, float(time_s), MU_SUN)
        assert np.linalg.norm(final[:3] - position) < HIT_TOLERANCE_M
        assert np.linalg.norm(final[3:] - velocity) < 1.0e-3
    back, _ = propagate_kepler(positions[-1], velocities[-1], -times[-1], MU_SUN)
    assert np.linalg.norm(back[0] - r0) < 1.0  # m


@settings(max_examples=40, deadline=None)
@given(
    r1_au=st.floats(0.3, 1.5),
    r2_au=st.floats(0.3, 1.5),
    angle_rad=st.floats(0.2, 2.0 * np.pi - 0.2),
    tof_day=st.floats(10.0, 300.0),  # shorter, long-way arcs graze the Sun at 1000s of km/s
    tilt=st.floats(-0.1, 0.1),
)
# A near-radial arc (e = 0.97) on which plain Newton on chi used to diverge.
@example(r1_au=0.3125, r2_au=0.3125, angle_rad=0.2, tof_day=15.0, tilt=0.1)
def test_solution_reaches_target_and_conserves_energy(
    r1_au: float, r2_au: float, angle_rad: float, tof_day: float, tilt: float
) -> None:
    r1 = r1_au * AU * np.array([1.0, 0.0, 0.0])
    r2 = r2_au * AU * np.array([np.cos(angle_rad), np.sin(angle_rad), tilt])
    solution = solve_lambert(r1, r2, tof_day * DAY, MU_SUN)
    r_end, v_end = propagate_kepler(r1, solution.velocity_departure_m_per_s, tof_day * DAY, MU_SUN)
    assert np.linalg.norm(r_end[0] - r2) < 1.0e-7 * np.linalg.norm(r2)
    assert np.allclose(v_end[0], solution.velocity_arrival_m_per_s, rtol=1e-6, atol=1e-3)
    assert specific_energy(r2, solution.velocity_arrival_m_per_s, MU_SUN) == pytest.approx(
        specific_energy(r1, solution.velocity_departure_m_per_s, MU_SUN), rel=1e-8
    )


def test_rejects_non_positive_time_of_flight() -> None:
    with pytest.raises(LambertError, match="time_of_flight_s must be > 0"):
        solve_lambert([AU, 0.0, 0.0], [0.0, AU, 0.0], 0.0, MU_SUN)


def test_rejects_collinear_positions() -> None:
    with pytest.raises(LambertError, match="collinear"):
        solve_lambert([AU, 0.0, 0.0], [2.0 * AU, 0.0, 0.0], 50.0 * DAY, MU_SUN)
