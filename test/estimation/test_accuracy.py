"""Tests of calibration accuracy and error ellipses (hga_pointing.estimation.accuracy)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hga_pointing.config import load_prior
from hga_pointing.constants import ARCMIN
from hga_pointing.errors import HgaError
from hga_pointing.estimation.accuracy import (
    G_X,
    G_Y,
    calibration_accuracy,
    earth_pointed_chain,
    error_ellipse,
    gimbal_compensation_covariance,
    gimbal_compensation_matrix,
    gimbal_rate_matrix,
    pointing_sensitivity,
)
from hga_pointing.model.error_model import earth_direction_g
from hga_pointing.model.frames import HgaMounting, cone_angle_rad, frame_chain
from hga_pointing.model.pointing import Solution

MOUNTING = HgaMounting(np.radians(30.0), np.radians(100.0))
BETA_S_RAD = np.radians(97.0)
# An early-cruise Earth direction in frame A (unit), like the trajectory's day 19.
EARTH_A = np.array([0.51182022, -0.85179286, -0.11175414])
EARTH_A = EARTH_A / np.linalg.norm(EARTH_A)
FD_STEP_RAD = 1e-6
FD_TOLERANCE = 1e-7


def unit_vectors():
    return st.tuples(*(st.floats(-1.0, 1.0) for _ in range(3))).filter(
        lambda v: 0.2 < np.linalg.norm(v)
    ).map(lambda v: np.array(v) / np.linalg.norm(v))


def finite_difference_sensitivity(chain, z_si: np.ndarray) -> np.ndarray:
    columns = []
    for index in range(11):
        step = np.zeros(11)
        step[index] = FD_STEP_RAD
        plus = earth_direction_g(chain, z_si + step, BETA_S_RAD, EARTH_A)
        minus = earth_direction_g(chain, z_si - step, BETA_S_RAD, EARTH_A)
        columns.append((plus - minus)[[G_X, G_Y]] / (2.0 * FD_STEP_RAD))
    return np.column_stack(columns)


@pytest.mark.parametrize("solution", [Solution.PRIMARY, Solution.SECONDARY])
def test_sensitivity_matches_finite_differences(solution: Solution) -> None:
    chain, _ = earth_pointed_chain(MOUNTING, EARTH_A, solution)
    rng = np.random.default_rng(3)
    mean_si, cov_si = load_prior()
    for z_si in (np.zeros(11), rng.multivariate_normal(mean_si, cov_si)):
        analytic = pointing_sensitivity(chain, BETA_S_RAD, EARTH_A, z_si)
        numeric = finite_difference_sensitivity(chain, z_si)
        assert analytic.shape == (2, 11)
        np.testing.assert_allclose(analytic, numeric, rtol=0.0, atol=FD_TOLERANCE)
        np.testing.assert_array_equal(analytic[:, 9:], np.zeros((2, 2)))


@settings(max_examples=30, deadline=None)
@given(st.floats(0.0, 2 * math.pi), st.floats(-0.5, 3.5), unit_vectors())
def test_sensitivity_matches_finite_differences_anywhere(boom_rad: float, dish_rad: float, earth_a) -> None:
    chain = frame_chain(MOUNTING, boom_rad, dish_rad)
    analytic = pointing_sensitivity(chain, BETA_S_RAD, earth_a)
    numeric = np.column_stack([
        (earth_direction_g(chain, np.eye(11)[i] * FD_STEP_RAD, BETA_S_RAD, earth_a)
         - earth_direction_g(chain, -np.eye(11)[i] * FD_STEP_RAD, BETA_S_RAD, earth_a))[[G_X, G_Y]]
        / (2.0 * FD_STEP_RAD)
        for i in range(11)
    ])
    np.testing.assert_allclose(analytic, numeric, rtol=0.0, atol=FD_TOLERANCE)


def test_ellipse_of_isotropic_covariance_is_a_circle() -> None:
    sigma_rad = 2.0 * ARCMIN
    ellipse = error_ellipse(np.eye(2) * sigma_rad**2, n_sigma=3.0)
    assert ellipse.semi_major_arcmin == pytest.approx(6.0, abs=1e-12)
    assert ellipse.semi_minor_arcmin == pytest.approx(6.0, abs=1e-12)
    assert ellipse.orientation_rad == 0.0


def test_ellipse_axes_and_orientation_of_a_rotated_covariance() -> None:
    angle = np.radians(30.0)
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    covariance = rotation @ np.diag([9.0, 1.0]) @ rotation.T
    ellipse = error_ellipse(covariance, n_sigma=1.0)
    assert ellipse.semi_major_rad == pytest.approx(3.0, abs=1e-12)
    assert ellipse.semi_minor_rad == pytest.approx(1.0, abs=1e-12)
    assert ellipse.orientation_deg == pytest.approx(30.0, abs=1e-9)
    flipped = error_ellipse(rotation.T @ np.diag([9.0, 1.0]) @ rotation, n_sigma=3.0)
    assert flipped.orientation_deg == pytest.approx(-30.0, abs=1e-9)
    assert flipped.semi_major_rad == pytest.approx(9.0, abs=1e-12)


@pytest.mark.parametrize(
    ("covariance", "detail"),
    [(np.eye(3), "finite 2x2"), (np.array([[1.0, 0.5], [0.2, 1.0]]), "not symmetric"),
     (np.array([[1.0, 2.0], [2.0, 1.0]]), "not positive semi-definite")],
)
def test_ellipse_refusals(covariance: np.ndarray, detail: str) -> None:
    with pytest.raises(HgaError, match=detail):
        error_ellipse(covariance)


def test_a_priori_ellipse_is_about_three_times_longer_in_dish_direction() -> None:
    chain, _ = earth_pointed_chain(MOUNTING, EARTH_A)
    _, cov_si = load_prior()
    accuracy = calibration_accuracy(chain, BETA_S_RAD, EARTH_A, cov_si)
    # Section V: "elongated in dish direction by almost a factor of 3".
    assert 2.5 < accuracy.dish_to_cross_dish_ratio < 3.5
    # Conclusion 3: 3-sigma semi-major 130 arcmin a priori; within 15 %.
    assert accuracy.ellipse_3sigma.semi_major_arcmin == pytest.approx(130.0, rel=0.15)
    assert accuracy.ellipse_3sigma.semi_major_rad == pytest.approx(3.0 * accuracy.ellipse_1sigma.semi_major_rad,
                                                                    rel=1e-12)
    assert accuracy.ellipse_1sigma.semi_major_rad >= accuracy.sigma_dish_rad - 1e-15


def test_boom_error_moves_the_beam_along_g_y_and_dish_along_g_x() -> None:
    chain, angles = earth_pointed_chain(MOUNTING, EARTH_A)
    rates = gimbal_rate_matrix(chain, EARTH_A)
    np.testing.assert_allclose(rates, [[0.0, -1.0], [math.cos(angles.dish_rad), 0.0]], atol=1e-12)
    step = 1e-6
    plus = frame_chain(MOUNTING, angles.boom_rad + step, angles.dish_rad).t50 @ EARTH_A
    minus = frame_chain(MOUNTING, angles.boom_rad - step, angles.dish_rad).t50 @ EARTH_A
    np.testing.assert_allclose((plus - minus)[[G_X, G_Y]] / (2 * step), rates[:, 0], atol=1e-8)


def test_compensation_repoints_the_boresight_to_first_order() -> None:
    chain, angles = earth_pointed_chain(MOUNTING, EARTH_A)
    z_si = np.zeros(11)
    z_si[[3, 6, 8]] = [1e-4, 2e-4, -1e-4]
    boom_step, dish_step = gimbal_compensation_matrix(chain, BETA_S_RAD, EARTH_A) @ z_si
    before = cone_angle_rad(earth_direction_g(chain, z_si, BETA_S_RAD, EARTH_A))
    moved = frame_chain(MOUNTING, angles.boom_rad + boom_step, angles.dish_rad + dish_step)
    after = cone_angle_rad(earth_direction_g(moved, z_si, BETA_S_RAD, EARTH_A))
    assert before > 1e-4
    assert after < 1e-6  # second order in |z| ~ 2e-4 rad


def test_compensation_covariance_is_symmetric_positive() -> None:
    chain, _ = earth_pointed_chain(MOUNTING, EARTH_A)
    _, cov_si = load_prior()
    covariance = gimbal_compensation_covariance(chain, BETA_S_RAD, EARTH_A, cov_si)
    np.testing.assert_array_equal(covariance, covariance.T)
    assert np.all(np.linalg.eigvalsh(covariance) > 0.0)


def test_gimbal_lock_refused() -> None:
    chain = frame_chain(MOUNTING, 1.0, math.pi / 2.0)
    with pytest.raises(HgaError, match="gimbal lock"):
        gimbal_compensation_matrix(chain, BETA_S_RAD, chain.t50.T @ np.array([0.0, 0.0, 1.0]))
