"""Spacecraft and HGA structure coordinate systems (memo Table 1).

The chain, numbered as the memo numbers it::

    0 A   spacecraft-centred celestial abc (c = roll axis to the Sun, Fig. 4)
      X   S/C XYZ before limit-cycle motion     Rot(alpha_x, 3) from A
    1 X'  S/C XYZ after limit-cycle motion      Rot(phi_r,3) Rot(phi_y,2) Rot(phi_p,1) from X
      A'  S/C body-fixed abc                    Rot^-1(alpha_x, 3) from X'
    2 K   HGA zero reference after clock        Rot(alpha, 3) from A'
    3 N   HGA zero reference after cone         Rot(beta - pi/2, 2) from K
    4 B   HGA rotating after boom angle         Rot(psi_B, 1) from N
    5 G   HGA coordinates (boresight = +z)      Rot(psi_D, 2) from B

``Rot(a, i)`` is a positive rotation of the *coordinate frame* about its
i-th axis by ``a`` (Table 1, note 1): it maps a vector's components in the old
frame to its components in the new one.  ``T_ij`` maps components in frame j to
frame i (note 3), so ``T_50 = T_54 T_43 T_32 T_21 T_10``.

Frame 1 is X' (the body XYZ axes about which the attitude sensors measure
pitch, yaw and roll); the memo's table puts A' in the same row, and the
transformation from 1 to 2 passes through A', i.e. ``T_21 = Rot(alpha,3)
Rot(-alpha_x,3)``.  This is the reading under which Eq. (7)'s error vector
(pitch, yaw, roll nulls) is expressed in frame 1.

All angles are radians.  Pure numpy; no ROS.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hga_pointing.constants import ALPHA_X_RAD

Matrix = NDArray[np.float64]

BORESIGHT_G = np.array([0.0, 0.0, 1.0], dtype=np.float64)
"""HGA boresight unit vector zeta = col(0, 0, 1) in frame G (Eq. 5)."""


def rot(angle_rad: float, axis: int) -> Matrix:
    """Return Rot(a, i): the frame rotation by ``angle_rad`` about axis ``axis``.

    Args:
        angle_rad: rotation angle a, radians (positive right-handed).
        axis: 1, 2 or 3 (the memo numbers axes from 1).

    Returns:
        3x3 direction-cosine matrix mapping old-frame to new-frame components.

    Raises:
        ValueError: if ``axis`` is not 1, 2 or 3.
    """
    c = float(np.cos(angle_rad))
    s = float(np.sin(angle_rad))
    if axis == 1:
        return np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])
    if axis == 2:
        return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])
    if axis == 3:
        return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    raise ValueError(f"rot: axis must be 1, 2 or 3, got {axis!r}")


@dataclass(frozen=True)
class HgaMounting:
    """The fixed HGA clock and cone settings alpha and beta (Table 1), radians.

    They stayed constant throughout the flight (Section III).  The values used
    by the project are chosen so that the nominal Earth track obeys the memo's
    availability statements (primary only before day 75, secondary only after
    day 135); they live in ``config/mission.yaml``.
    """

    clock_alpha_rad: float
    cone_beta_rad: float


@dataclass(frozen=True)
class FrameChain:
    """All the transformations of Table 1 for one instant.

    Attributes:
        t10: A  -> X'  (frame 0 to 1)
        t21: X' -> K   (frame 1 to 2, through A')
        t32: K  -> N
        t43: N  -> B
        t54: B  -> G
    """

    t10: Matrix
    t21: Matrix
    t32: Matrix
    t43: Matrix
    t54: Matrix

    @property
    def t50(self) -> Matrix:
        """A -> G, the product T54 T43 T32 T21 T10."""
        return self.t54 @ self.t43 @ self.t32 @ self.t21 @ self.t10

    def t5i(self) -> tuple[Matrix, Matrix, Matrix, Matrix, Matrix]:
        """Return (T51, T52, T53, T54, T55) used by Eq. (4)."""
        t55 = np.eye(3)
        t54 = self.t54
        t53 = t54 @ self.t43
        t52 = t53 @ self.t32
        t51 = t52 @ self.t21
        return t51, t52, t53, t54, t55


def attitude_rotation(pitch_rad: float, yaw_rad: float, roll_rad: float) -> Matrix:
    """X -> X': Rot(phi_r, 3) Rot(phi_y, 2) Rot(phi_p, 1) (Table 1, row 1)."""
    return rot(roll_rad, 3) @ rot(yaw_rad, 2) @ rot(pitch_rad, 1)


def frame_chain(
    mounting: HgaMounting,
    boom_rad: float,
    dish_rad: float,
    pitch_rad: float = 0.0,
    yaw_rad: float = 0.0,
    roll_rad: float = 0.0,
    alpha_x_rad: float = ALPHA_X_RAD,
) -> FrameChain:
    """Build the Table 1 chain for given gimbal and limit-cycle angles.

    Args:
        mounting: HGA clock alpha and cone beta.
        boom_rad: boom angle psi_B.
        dish_rad: dish angle psi_D.
        pitch_rad, yaw_rad, roll_rad: limit-cycle angles phi_p, phi_y, phi_r.
        alpha_x_rad: clock angle of the spacecraft +X axis (-60 deg).
    """
    t10 = attitude_rotation(pitch_rad, yaw_rad, roll_rad) @ rot(alpha_x_rad, 3)
    t21 = rot(mounting.clock_alpha_rad, 3) @ rot(-alpha_x_rad, 3)
    t32 = rot(mounting.cone_beta_rad - np.pi / 2.0, 2)
    t43 = rot(boom_rad, 1)
    t54 = rot(dish_rad, 2)
    return FrameChain(t10=t10, t21=t21, t32=t32, t43=t43, t54=t54)


def earth_in_hga(chain: FrameChain, earth_unit_a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return T50 nu_E: the error-free spacecraft-Earth direction in frame G."""
    return chain.t50 @ np.asarray(earth_unit_a, dtype=np.float64)


def cone_angle_rad(direction_g: NDArray[np.float64]) -> float:
    """Angle between a direction in G and the boresight zeta (Eq. 5).

    Uses atan2(|xi x zeta|, xi . zeta) rather than acos, so it stays accurate
    near the boresight where acos loses half its digits.
    """
    d = np.asarray(direction_g, dtype=float)
    return float(np.arctan2(np.hypot(d[0], d[1]), d[2]))
