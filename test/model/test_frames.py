"""Tests of the Table 1 coordinate chain (hga_pointing/model/frames.py), with hand-computed cases.

The reference configuration makes every link but T10 the identity: the HGA clock equal to the
+X clock (alpha = alpha_x, so T21 = I), the cone at 90 deg (T32 = I) and both gimbals at zero.
Then T50 = Rot(alpha_x, 3), and a direction along the c axis (the roll axis, Fig. 4) lies on the
boresight.  Each single rotation away from it is then a textbook case.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hga_pointing.constants import ALPHA_X_RAD, DEG
from hga_pointing.model.frames import (
    BORESIGHT_G,
    HgaMounting,
    attitude_rotation,
    cone_angle_rad,
    earth_in_hga,
    frame_chain,
    rot,
)

REFERENCE = HgaMounting(clock_alpha_rad=ALPHA_X_RAD, cone_beta_rad=math.pi / 2.0)
C_AXIS = np.array([0.0, 0.0, 1.0])
angles = st.floats(-math.pi, math.pi, allow_nan=False)


def test_rot_is_a_frame_rotation() -> None:
    """Rot(90 deg, 3): the new x axis is the old y, so an old x vector reads (0, -1, 0)."""
    np.testing.assert_allclose(rot(math.pi / 2.0, 3) @ [1.0, 0.0, 0.0], [0.0, -1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(rot(math.pi / 2.0, 1) @ [0.0, 1.0, 0.0], [0.0, 0.0, -1.0], atol=1e-15)
    np.testing.assert_allclose(rot(math.pi / 2.0, 2) @ [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], atol=1e-15)
    with pytest.raises(ValueError, match="axis must be 1, 2 or 3"):
        rot(0.1, 4)


@given(angles, angles, st.sampled_from([1, 2, 3]))
def test_rotations_about_one_axis_compose_and_are_orthonormal(a: float, b: float, axis: int) -> None:
    m = rot(a, axis)
    np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(m) == pytest.approx(1.0, abs=1e-14)
    np.testing.assert_allclose(rot(a, axis) @ rot(b, axis), rot(a + b, axis), atol=1e-14)
    # The axis itself is unchanged.
    unit = np.eye(3)[axis - 1]
    np.testing.assert_allclose(m @ unit, unit, atol=1e-15)


def test_the_reference_chain_is_rot_alpha_x_and_puts_the_c_axis_on_the_boresight() -> None:
    chain = frame_chain(REFERENCE, 0.0, 0.0)
    for link in (chain.t21, chain.t32, chain.t43, chain.t54):
        np.testing.assert_allclose(link, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(chain.t50, rot(ALPHA_X_RAD, 3), atol=1e-15)
    np.testing.assert_allclose(earth_in_hga(chain, C_AXIS), BORESIGHT_G, atol=1e-15)
    assert cone_angle_rad(earth_in_hga(chain, C_AXIS)) == 0.0


@given(st.floats(0.0, math.pi, allow_nan=False))
def test_a_dish_angle_tilts_the_boresight_by_itself_about_g_y(dish: float) -> None:
    """Rot(psi_D, 2) of the c axis is (-sin psi_D, 0, cos psi_D): the cone angle is psi_D."""
    xi = earth_in_hga(frame_chain(REFERENCE, 0.0, dish), C_AXIS)
    np.testing.assert_allclose(xi, [-math.sin(dish), 0.0, math.cos(dish)], atol=1e-15)
    assert cone_angle_rad(xi) == pytest.approx(dish, abs=1e-14)


@given(st.floats(0.0, math.pi, allow_nan=False))
def test_a_boom_angle_tilts_the_boresight_by_itself_about_n_x(boom: float) -> None:
    """Rot(psi_B, 1) of the c axis is (0, sin psi_B, cos psi_B)."""
    xi = earth_in_hga(frame_chain(REFERENCE, boom, 0.0), C_AXIS)
    np.testing.assert_allclose(xi, [0.0, math.sin(boom), math.cos(boom)], atol=1e-15)
    assert cone_angle_rad(xi) == pytest.approx(boom, abs=1e-14)


def test_the_cone_setting_acts_like_a_dish_angle_and_the_clock_like_a_roll() -> None:
    """beta - 90 deg about K's y axis, then the dish: the two add; alpha - alpha_x about z leaves c."""
    tilted = HgaMounting(clock_alpha_rad=ALPHA_X_RAD + 0.3, cone_beta_rad=math.pi / 2.0 + 0.2)
    xi = earth_in_hga(frame_chain(tilted, 0.0, 0.1), C_AXIS)
    assert cone_angle_rad(xi) == pytest.approx(0.3, abs=1e-14)


def test_attitude_is_roll_yaw_pitch_in_that_order() -> None:
    p, y, r = 0.01, -0.02, 0.03
    np.testing.assert_allclose(attitude_rotation(p, y, r), rot(r, 3) @ rot(y, 2) @ rot(p, 1), atol=1e-16)
    # A pitch (about X') moves the c axis off the boresight by the pitch angle in the reference chain.
    xi = earth_in_hga(frame_chain(REFERENCE, 0.0, 0.0, pitch_rad=p), C_AXIS)
    assert cone_angle_rad(xi) == pytest.approx(p, abs=1e-15)


@given(angles, angles, angles, angles, st.floats(-0.01, 0.01), st.floats(-0.01, 0.01), st.floats(-0.01, 0.01))
def test_t5i_are_the_partial_products_of_t50(alpha: float, beta: float, boom: float, dish: float,
                                            p: float, y: float, r: float) -> None:
    chain = frame_chain(HgaMounting(alpha, beta), boom, dish, p, y, r)
    t51, t52, t53, t54, t55 = chain.t5i()
    np.testing.assert_allclose(t51 @ chain.t10, chain.t50, atol=1e-14)
    np.testing.assert_allclose(t52 @ chain.t21, t51, atol=1e-14)
    np.testing.assert_allclose(t53 @ chain.t32, t52, atol=1e-14)
    np.testing.assert_allclose(t54 @ chain.t43, t53, atol=1e-14)
    np.testing.assert_allclose(t55, np.eye(3))
    np.testing.assert_allclose(chain.t50 @ chain.t50.T, np.eye(3), atol=1e-13)


def test_the_cone_angle_keeps_its_digits_near_the_boresight() -> None:
    """atan2 of the transverse part, not acos: 1e-9 rad stays 1e-9 (acos gives 0 or 2.1e-8)."""
    assert cone_angle_rad(np.array([1e-9, 0.0, 1.0])) == pytest.approx(1e-9, rel=1e-12)
    assert cone_angle_rad(np.array([0.0, 0.0, -1.0])) == pytest.approx(math.pi)
    assert cone_angle_rad(np.array([3.0, 4.0, 0.0])) == pytest.approx(math.pi / 2.0)
    assert cone_angle_rad(np.array([1.0, 0.0, 1.0]) * 7.0) == pytest.approx(45.0 * DEG)
