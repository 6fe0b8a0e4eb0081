"""Tests of the error model, Eqs. 3-11 (hga_pointing/model/error_model.py), with hand-computed cases.

In the reference chain of test_frames.py (alpha = alpha_x, beta = 90 deg, both gimbals at zero,
no attitude) every T5i is the identity but T51 = T52 = ... = I as well, so Eq. (4) reduces to
eps = e1 + e2 + e3 + e4 + e5, and each parameter's place in eps can be read off by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hga_pointing.constants import ALPHA_X_RAD, MRAD
from hga_pointing.model.error_model import (
    N_GEOMETRIC,
    PARAMETER_NAMES,
    cone_angle_from_earth,
    covariance_to_table_units,
    earth_direction_g,
    epsilon,
    epsilon_matrix,
    error_vector_matrices,
    error_vector_matrices_batch,
    from_table_units,
    skew_e,
    to_table_units,
)
from hga_pointing.model.frames import HgaMounting, frame_chain

REFERENCE = HgaMounting(clock_alpha_rad=ALPHA_X_RAD, cone_beta_rad=math.pi / 2.0)
C_AXIS = np.array([0.0, 0.0, 1.0])
small = st.floats(-5e-3, 5e-3, allow_nan=False)


def unit(k: int) -> np.ndarray:
    z = np.zeros(11)
    z[k] = 1.0 * MRAD
    return z


def test_eq7_couples_the_roll_null_through_cot_beta_s() -> None:
    """e1 = (z1, z2, z3 + z1 cos(alpha_x) cot(beta_s) - z2 sin(alpha_x) cot(beta_s)); alpha_x = -60 deg."""
    l1 = error_vector_matrices(math.pi / 4.0)[0]  # cot 45 deg = 1
    z = np.array([1.0, 2.0, 3.0, 0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(l1 @ z, [1.0, 2.0, 3.0 + 0.5 * 1.0 + math.sqrt(3.0) / 2.0 * 2.0], atol=1e-15)
    l1_90 = error_vector_matrices(math.pi / 2.0)[0]  # cot 90 deg = 0: no coupling
    np.testing.assert_allclose(l1_90 @ z, [1.0, 2.0, 3.0], atol=1e-15)


@given(st.lists(st.sampled_from([0.3, 1.2, 1.65, 1.6580627893946132, 2.9, -1.1]) | st.floats(0.05, 3.1),
                min_size=1, max_size=12), st.floats(-math.pi, math.pi))
def test_the_batch_maps_are_the_single_ones_bit_for_bit(betas: list[float], alpha_x_rad: float) -> None:
    """Stacked for n cone angles (repeats among them), each (3, 9) map is the one a single call
    gives: the batch geometry and the per-sample geometry see the same numbers."""
    batch = error_vector_matrices_batch(np.array(betas), alpha_x_rad)
    for k, beta in enumerate(betas):
        for stacked, single in zip(batch, error_vector_matrices(beta, alpha_x_rad), strict=True):
            np.testing.assert_array_equal(stacked[k], single)
    assert all(m.shape == (len(betas), 3, N_GEOMETRIC) and m.flags.c_contiguous for m in batch)


def test_eqs_8_to_11_put_each_parameter_on_its_axis() -> None:
    _, l2, l3, l4, l5 = error_vector_matrices(1.0)
    z = np.arange(1.0, 10.0)  # z1..z9 = 1..9
    np.testing.assert_array_equal(l2 @ z, [0.0, 0.0, 4.0])   # e2 = (0, 0, z4)
    np.testing.assert_array_equal(l3 @ z, [0.0, 5.0, 0.0])   # e3 = (0, z5, 0)
    np.testing.assert_array_equal(l4 @ z, [7.0, 0.0, 6.0])   # e4 = (z7, 0, z6)
    np.testing.assert_array_equal(l5 @ z, [8.0, 9.0, 0.0])   # e5 = (z8, z9, 0)


def test_eq4_in_the_reference_chain_is_the_sum_of_the_error_vectors() -> None:
    chain = frame_chain(REFERENCE, 0.0, 0.0)
    z = np.arange(1.0, 12.0) * MRAD
    # beta_s = 90 deg: e1 = (z1, z2, z3).
    expected = np.array([1.0 + 7.0 + 8.0, 2.0 + 5.0 + 9.0, 3.0 + 4.0 + 6.0]) * MRAD
    np.testing.assert_allclose(epsilon(chain, z, math.pi / 2.0), expected, atol=1e-18)
    assert epsilon_matrix(chain, math.pi / 2.0).shape == (3, N_GEOMETRIC)


@given(small, small, small, st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))
def test_eq3_skew_matrix_is_the_cross_product_with_eps(e1: float, e2: float, e3: float,
                                                       x: float, y: float, w: float) -> None:
    v = np.array([x, y, w])
    np.testing.assert_allclose(skew_e(np.array([e1, e2, e3])) @ v, np.cross(v, [e1, e2, e3]), atol=1e-15)


def test_eq6_a_dish_axis_error_tilts_the_earth_off_the_boresight_by_itself() -> None:
    """z8 = 1 mrad alone: eps = (1 mrad, 0, 0) and xi = (0, 1e-3, 1)/|.|, a cone angle of atan(1e-3)."""
    chain = frame_chain(REFERENCE, 0.0, 0.0)
    xi = earth_direction_g(chain, unit(7), math.pi / 2.0, C_AXIS)
    np.testing.assert_allclose(xi, np.array([0.0, 1e-3, 1.0]) / math.hypot(1e-3, 1.0), atol=1e-16)
    assert cone_angle_from_earth(chain, unit(7), math.pi / 2.0, C_AXIS) == pytest.approx(math.atan(1e-3), rel=1e-12)
    # z9 on the other axis: xi = (-1e-3, 0, 1)/|.|.
    xi9 = earth_direction_g(chain, unit(8), math.pi / 2.0, C_AXIS)
    np.testing.assert_allclose(xi9, np.array([-1e-3, 0.0, 1.0]) / math.hypot(1e-3, 1.0), atol=1e-16)


def test_a_roll_like_error_about_the_boresight_leaves_an_earth_on_it_there() -> None:
    """z3, z4 and z6 rotate about the boresight (eps3) in the reference chain: no cone angle."""
    chain = frame_chain(REFERENCE, 0.0, 0.0)
    for k in (2, 3, 5):
        assert cone_angle_from_earth(chain, unit(k), math.pi / 2.0, C_AXIS) == pytest.approx(0.0, abs=1e-15)


@given(st.lists(small, min_size=9, max_size=9), st.floats(0.2, 2.9), st.floats(0.1, 3.0), st.floats(-1.0, 1.0))
def test_the_cone_angle_is_first_order_in_z(z9: list[float], beta_s: float, boom: float, dish: float) -> None:
    """Eq. (6) is linear in eps: the Earth direction moves by xi0 x eps to first order."""
    chain = frame_chain(HgaMounting(0.3, 1.6), boom, dish)
    earth = np.array([0.3, -0.4, math.sqrt(1.0 - 0.25)])
    z = np.zeros(11)
    z[:9] = z9
    xi0 = chain.t50 @ earth
    eps = epsilon(chain, z, beta_s)
    moved = earth_direction_g(chain, z, beta_s, earth)
    first_order = (xi0 + np.cross(xi0, eps)) / np.linalg.norm(xi0 + np.cross(xi0, eps))
    np.testing.assert_allclose(moved, first_order, atol=1e-15)
    assert np.linalg.norm(moved - xi0) <= 1.0001 * np.linalg.norm(eps) + 1e-15


def test_table_units_round_trip_and_scale_the_covariance() -> None:
    z_table = np.arange(1.0, 12.0)
    z_si = from_table_units(z_table)
    np.testing.assert_allclose(z_si[:9], z_table[:9] * MRAD)
    assert z_si[9] == z_table[9] and z_si[10] == z_table[10]  # rad^-1 and dBm are SI already
    np.testing.assert_allclose(to_table_units(z_si), z_table)
    cov = np.diag(z_si**2)
    np.testing.assert_allclose(np.diag(covariance_to_table_units(cov)), z_table**2)
    assert PARAMETER_NAMES == tuple(f"z{k}" for k in range(1, 12))
