"""Nominal boom and dish angles for a direction (memo Section II, Fig. 3).

In the error-free system, the boresight zeta = col(0, 0, 1) in frame G points
along a unit vector whose components in frame N are (Table 1 chain, B then G)::

    n = Rot(psi_B, 1)^T Rot(psi_D, 2)^T zeta
      = (sin psi_D,  -sin psi_B cos psi_D,  cos psi_B cos psi_D)

Inverting gives two boom/dish pairs for every direction: the *primary*
solution with the dish angle below 90 deg and the *secondary* one with the
dish angle above 90 deg (psi_D' = pi - psi_D, psi_B' = psi_B + pi).  A pair is
usable only where both shafts are inside their ranges (boom 0..255 deg, dish
-4.5..184.5 deg); the memo's Fig. 3 is the picture of which pair is usable on
which day.  Moving from the primary to the secondary pair is the flip-flop.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hga_pointing.constants import (
    BOOM_MAX_RAD,
    BOOM_MIN_RAD,
    DISH_MAX_RAD,
    DISH_MIN_RAD,
)
from hga_pointing.model.frames import HgaMounting, rot

TWO_PI = 2.0 * np.pi


class Solution(enum.Enum):
    """Which of the two gimbal solutions (Section II)."""

    PRIMARY = "primary"
    SECONDARY = "secondary"


@dataclass(frozen=True)
class GimbalAngles:
    """A boom/dish pair, radians, and whether both lie inside the ranges."""

    boom_rad: float
    dish_rad: float
    solution: Solution

    @property
    def reachable(self) -> bool:
        """True when boom and dish are both inside the actuator ranges."""
        return in_range(self.boom_rad, self.dish_rad)


def in_range(boom_rad: float, dish_rad: float) -> bool:
    """Return True when the shaft angles are inside boom 0..255, dish -4.5..184.5 deg."""
    return bool(BOOM_MIN_RAD <= boom_rad <= BOOM_MAX_RAD and DISH_MIN_RAD <= dish_rad <= DISH_MAX_RAD)


def a_to_n(mounting: HgaMounting, alpha_x_rad: float | None = None) -> NDArray[np.float64]:
    """A -> N with zero limit-cycle angles: T32 T21 T10 of Table 1.

    With no limit-cycle motion X' = X, so T10 = Rot(alpha_x, 3) and
    T21 = Rot(alpha, 3) Rot(-alpha_x, 3); alpha_x cancels and A -> K is
    simply Rot(alpha, 3).
    """
    del alpha_x_rad  # cancels exactly; kept for call-site symmetry
    return rot(mounting.cone_beta_rad - np.pi / 2.0, 2) @ rot(mounting.clock_alpha_rad, 3)


def direction_in_n(mounting: HgaMounting, direction_a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Components in frame N of a unit vector given in the celestial frame A."""
    v = a_to_n(mounting) @ np.asarray(direction_a, dtype=np.float64)
    return v / np.linalg.norm(v)


def _wrap_boom(boom_rad: float) -> float:
    """Wrap a boom angle into [-45 deg, 315 deg) so that 0..255 is contiguous."""
    lo = -np.pi / 4.0
    return float((boom_rad - lo) % TWO_PI + lo)


def nominal_solutions(direction_n: NDArray[np.float64]) -> tuple[GimbalAngles, GimbalAngles]:
    """Both boom/dish pairs that put zeta along ``direction_n`` (frame N).

    Args:
        direction_n: unit vector in frame N (need not be exactly normalised).

    Returns:
        (primary, secondary).  Either may be out of range; check ``reachable``.
    """
    n = np.asarray(direction_n, dtype=float)
    n = n / np.linalg.norm(n)
    dish_p = float(np.arcsin(np.clip(n[0], -1.0, 1.0)))
    # cos(dish_p) >= 0, so boom follows from (-n_y, n_z) directly.
    boom_p = _wrap_boom(float(np.arctan2(-n[1], n[2])))
    dish_s = float(np.pi - dish_p)
    boom_s = _wrap_boom(boom_p + np.pi)
    return (
        GimbalAngles(boom_p, dish_p, Solution.PRIMARY),
        GimbalAngles(boom_s, dish_s, Solution.SECONDARY),
    )


def boresight_in_n(boom_rad: float, dish_rad: float) -> NDArray[np.float64]:
    """The error-free boresight direction in frame N for given shaft angles."""
    return (rot(dish_rad, 2) @ rot(boom_rad, 1)).T @ np.array([0.0, 0.0, 1.0], dtype=np.float64)
