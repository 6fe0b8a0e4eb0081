"""The nominal Earth track in boom and dish over the mission (memo Fig. 3).

For each day the spacecraft-Earth unit vector nu_E (frame A, from
:mod:`hga_pointing.model.trajectory`) is carried into frame N with the fixed
HGA clock/cone (Table 1) and inverted into the two boom/dish pairs of
Section II (:func:`hga_pointing.model.pointing.nominal_solutions`).  The
vectorised inversion here is the same closed form as ``pointing``'s
(``n = (sin D, -sin B cos D, cos B cos D)``), written for arrays so the
whole mission (and the mounting search) is cheap; the tests check the two
agree to 1e-12.

Reachability is a *signed range margin*: the distance of boom and dish from
the nearest edge of their ranges (boom 0..255 deg, dish -4.5..184.5 deg),
positive inside.  A pair is reachable where the margin is >= 0, exactly as
:func:`hga_pointing.model.pointing.in_range`.

The flip-flop (Section II): the commanded pair is the primary one before
:data:`~hga_pointing.constants.FLIP_FLOP_DAY` (111) and the secondary one
from it on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hga_pointing.constants import (
    BOOM_MAX_RAD,
    BOOM_MIN_RAD,
    DISH_MAX_RAD,
    DISH_MIN_RAD,
    FLIP_FLOP_DAY,
)
from hga_pointing.errors import HgaError
from hga_pointing.model.frames import HgaMounting
from hga_pointing.model.pointing import (
    GimbalAngles,
    Solution,
    a_to_n,
    direction_in_n,
    nominal_solutions,
)
from hga_pointing.model.trajectory import Trajectory, TrajectoryState

BOOM_WRAP_LOW_RAD = -np.pi / 4.0
"""Boom angles are wrapped into [-45 deg, 315 deg), as pointing._wrap_boom does."""


@dataclass(frozen=True)
class NominalAngles:
    """Both boom/dish pairs for n directions, radians, (n,) each (Section II)."""

    primary_boom_rad: NDArray[np.float64]
    primary_dish_rad: NDArray[np.float64]
    secondary_boom_rad: NDArray[np.float64]
    secondary_dish_rad: NDArray[np.float64]


def wrap_boom_rad(boom_rad: ArrayLike) -> NDArray[np.float64]:
    """Wrap boom angles into [-45 deg, 315 deg) so that 0..255 deg is contiguous."""
    return np.mod(np.asarray(boom_rad, dtype=float) - BOOM_WRAP_LOW_RAD, 2.0 * np.pi) + BOOM_WRAP_LOW_RAD


def nominal_angles(direction_n: ArrayLike) -> NominalAngles:
    """Vectorised :func:`~hga_pointing.model.pointing.nominal_solutions` over (n, 3) directions in N."""
    n = np.atleast_2d(np.asarray(direction_n, dtype=float))
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    dish_p = np.arcsin(np.clip(n[:, 0], -1.0, 1.0))
    boom_p = wrap_boom_rad(np.arctan2(-n[:, 1], n[:, 2]))
    return NominalAngles(
        primary_boom_rad=boom_p,
        primary_dish_rad=dish_p,
        secondary_boom_rad=wrap_boom_rad(boom_p + np.pi),
        secondary_dish_rad=np.pi - dish_p,
    )


def range_margin_rad(boom_rad: ArrayLike, dish_rad: ArrayLike) -> NDArray[np.float64]:
    """Signed distance of (boom, dish) from the nearest range edge, rad; >= 0 is reachable."""
    boom = np.asarray(boom_rad, dtype=float)
    dish = np.asarray(dish_rad, dtype=float)
    margin: NDArray[np.float64] = np.minimum.reduce(
        [boom - BOOM_MIN_RAD, BOOM_MAX_RAD - boom, dish - DISH_MIN_RAD, DISH_MAX_RAD - dish]
    )
    return margin


def directions_in_n(mounting: HgaMounting, earth_unit_a: ArrayLike) -> NDArray[np.float64]:
    """Vectorised :func:`~hga_pointing.model.pointing.direction_in_n` for (n, 3) vectors."""
    u = np.atleast_2d(np.asarray(earth_unit_a, dtype=float))
    n = u @ a_to_n(mounting).T
    units: NDArray[np.float64] = n / np.linalg.norm(n, axis=1, keepdims=True)
    return units


@dataclass(frozen=True)
class EarthTrack:
    """The nominal Earth track of Fig. 3 over a set of days.

    Attributes:
        days: days from launch (n,).
        primary_boom_rad, primary_dish_rad: primary pair (dish < 90 deg).
        secondary_boom_rad, secondary_dish_rad: secondary pair (dish > 90 deg).
        primary_margin_rad, secondary_margin_rad: signed range margins.
        flip_flop_day: day the command switches from primary to secondary.
    """

    days: NDArray[np.float64]
    primary_boom_rad: NDArray[np.float64]
    primary_dish_rad: NDArray[np.float64]
    secondary_boom_rad: NDArray[np.float64]
    secondary_dish_rad: NDArray[np.float64]
    primary_margin_rad: NDArray[np.float64]
    secondary_margin_rad: NDArray[np.float64]
    flip_flop_day: float

    @property
    def primary_reachable(self) -> NDArray[np.bool_]:
        """Primary pair inside both ranges, per day."""
        return self.primary_margin_rad >= 0.0

    @property
    def secondary_reachable(self) -> NDArray[np.bool_]:
        """Secondary pair inside both ranges, per day."""
        return self.secondary_margin_rad >= 0.0

    @property
    def commanded_is_secondary(self) -> NDArray[np.bool_]:
        """True on and after the flip-flop day."""
        return self.days >= self.flip_flop_day

    @property
    def commanded_boom_rad(self) -> NDArray[np.float64]:
        """Boom angle of the pair in use (primary before the flip-flop)."""
        return np.where(self.commanded_is_secondary, self.secondary_boom_rad, self.primary_boom_rad)

    @property
    def commanded_dish_rad(self) -> NDArray[np.float64]:
        """Dish angle of the pair in use (primary before the flip-flop)."""
        return np.where(self.commanded_is_secondary, self.secondary_dish_rad, self.primary_dish_rad)

    def first_secondary_day(self) -> float:
        """First day the secondary pair becomes reachable (interpolated), NaN if never."""
        return _first_crossing(self.days, self.secondary_margin_rad)

    def last_primary_day(self) -> float:
        """Last day the primary pair is reachable (interpolated), NaN if never."""
        return _first_crossing(self.days[::-1], self.primary_margin_rad[::-1])


def _first_crossing(days: NDArray[np.float64], margin: NDArray[np.float64]) -> float:
    """Day where ``margin`` first becomes >= 0, linearly interpolated between samples."""
    inside = np.flatnonzero(margin >= 0.0)
    if inside.size == 0:
        return float("nan")
    index = int(inside[0])
    if index == 0:
        return float(days[0])
    m0, m1 = float(margin[index - 1]), float(margin[index])
    fraction = -m0 / (m1 - m0)
    return float(days[index - 1] + fraction * (days[index] - days[index - 1]))


def earth_track(
    trajectory: Trajectory,
    mounting: HgaMounting,
    days: ArrayLike,
    flip_flop_day: float = FLIP_FLOP_DAY,
) -> EarthTrack:
    """Nominal boom/dish for both solutions on each day (Fig. 3).

    Args:
        trajectory: the cruise geometry.
        mounting: HGA clock alpha and cone beta.
        days: days from launch, (n,).
        flip_flop_day: primary -> secondary switch day (Section II: 111).
    """
    day_arr = np.atleast_1d(np.asarray(days, dtype=float))
    states = trajectory.states(day_arr)
    angles = nominal_angles(directions_in_n(mounting, states.earth_unit_a))
    return EarthTrack(
        days=day_arr,
        primary_boom_rad=angles.primary_boom_rad,
        primary_dish_rad=angles.primary_dish_rad,
        secondary_boom_rad=angles.secondary_boom_rad,
        secondary_dish_rad=angles.secondary_dish_rad,
        primary_margin_rad=range_margin_rad(angles.primary_boom_rad, angles.primary_dish_rad),
        secondary_margin_rad=range_margin_rad(angles.secondary_boom_rad, angles.secondary_dish_rad),
        flip_flop_day=float(flip_flop_day),
    )


def nominal_geometry(
    trajectory: Trajectory,
    mounting: HgaMounting,
    day: float,
    solution: Solution,
) -> tuple[GimbalAngles, TrajectoryState]:
    """The nominal boom/dish of ``solution`` pointing at Earth on ``day`` (Section II).

    Uses :func:`~hga_pointing.model.pointing.nominal_solutions` directly.

    Raises:
        HgaError: ``solution`` is not a :class:`Solution`.
    """
    if not isinstance(solution, Solution):
        raise HgaError(f"nominal_geometry: solution must be a Solution, got {solution!r}")
    state = trajectory.state(day)
    primary, secondary = nominal_solutions(direction_in_n(mounting, state.earth_unit_a))
    return (primary if solution is Solution.PRIMARY else secondary), state
