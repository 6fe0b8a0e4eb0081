"""Tests of the gimbal compensation of Fig. 9."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hga_pointing.model.compensation import (
    compensated_angles,
    gimbal_compensation,
    residual_cone_angle_rad,
)
from hga_pointing.model.frames import HgaMounting
from hga_pointing.model.pointing import Solution, a_to_n, boresight_in_n

MOUNTING = HgaMounting(clock_alpha_rad=np.radians(30.0), cone_beta_rad=np.radians(100.0))
BETA_S_RAD = np.radians(95.0)
K2_TABLE3_PER_RAD = 90.899


def earth_on_boresight_of(boom_deg: float, dish_deg: float) -> np.ndarray:
    """The A-frame direction at which the error-free boresight points for these angles."""
    return a_to_n(MOUNTING).T @ boresight_in_n(math.radians(boom_deg), math.radians(dish_deg))


def error_vector(**components: float) -> np.ndarray:
    """z with the given z1..z9 entries (radians), k2 from Table 3, z11 = 0."""
    z = np.zeros(11)
    z[9] = K2_TABLE3_PER_RAD
    for name, value in components.items():
        z[int(name[1:]) - 1] = value
    return z


@pytest.mark.parametrize("solution", list(Solution))
def test_zero_error_needs_no_compensation(solution: Solution) -> None:
    earth = earth_on_boresight_of(120.0, 40.0)
    compensation = gimbal_compensation(error_vector(), MOUNTING, earth, BETA_S_RAD, solution)
    assert abs(compensation.boom_rad) < 1e-12
    assert abs(compensation.dish_rad) < 1e-12
    assert compensation.compensated.solution is solution


@pytest.mark.parametrize("solution", list(Solution))
@pytest.mark.parametrize("z7", [1e-3, -4e-3, 1.31e-2])
def test_boom_telemetry_error_is_compensated_by_minus_z7(solution: Solution, z7: float) -> None:
    """True boom = telemetered + z7 (Eq. 10), so the telemetry must read nominal - z7.

    First order: the residual is within 2 z7^2 in both axes.
    """
    earth = earth_on_boresight_of(120.0, 40.0)
    compensation = gimbal_compensation(error_vector(z7=z7), MOUNTING, earth, BETA_S_RAD, solution)
    assert compensation.boom_rad == pytest.approx(-z7, abs=2.0 * z7**2)
    assert abs(compensation.dish_rad) <= 2.0 * z7**2


@pytest.mark.parametrize("solution", list(Solution))
def test_dish_telemetry_error_is_compensated_by_minus_z9(solution: Solution) -> None:
    """e5 = (z8, z9, 0) in G: z9 turns about the dish axis, so the dish reads nominal - z9."""
    z9 = 3e-3
    earth = earth_on_boresight_of(60.0, 30.0)
    compensation = gimbal_compensation(error_vector(z9=z9), MOUNTING, earth, BETA_S_RAD, solution)
    assert compensation.dish_rad == pytest.approx(-z9, abs=2.0 * z9**2)
    assert abs(compensation.boom_rad) <= 2.0 * z9**2 / math.cos(math.radians(30.0))


small_z = st.lists(st.floats(-5e-3, 5e-3, allow_nan=False), min_size=9, max_size=9)


@settings(max_examples=60, deadline=None)
@given(
    z_geometric=small_z,
    boom_deg=st.floats(20.0, 230.0),
    dish_deg=st.floats(5.0, 80.0),
    solution=st.sampled_from(list(Solution)),
)
def test_residual_cone_angle_after_compensation_is_below_1e9(
    z_geometric: list[float], boom_deg: float, dish_deg: float, solution: Solution
) -> None:
    earth = earth_on_boresight_of(boom_deg, dish_deg)
    z = np.array([*z_geometric, K2_TABLE3_PER_RAD, 0.0])
    angles = compensated_angles(z, MOUNTING, earth, BETA_S_RAD, solution)
    assert residual_cone_angle_rad(z, MOUNTING, earth, BETA_S_RAD, angles) < 1e-9
    # The compensation is of the order of the errors, not a branch jump.
    compensation = gimbal_compensation(z, MOUNTING, earth, BETA_S_RAD, solution)
    bound = 5.0 * float(np.sum(np.abs(z_geometric))) / math.cos(math.radians(dish_deg)) + 1e-12
    assert abs(compensation.boom_rad) <= bound
    assert abs(compensation.dish_rad) <= bound
