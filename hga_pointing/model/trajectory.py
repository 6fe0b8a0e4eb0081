"""Mariner 10's cruise and the spacecraft-Earth unit vector in frame A.

The memo gives no trajectory, only nu_E in frame A (Eq. 6, Fig. 4) and beta_s, the cone angle of Canopus
(Eq. 7), "from results of spacecraft orbit determination".  :class:`Trajectory` rebuilds both from JPL
DE421 (:class:`Ephemeris`) and the real dates of Table A1: a patched-conic path of two Lambert arcs
(:class:`Arc`), Earth -> Venus -> Mercury, starting one mean Earth-Moon distance out along the departure
asymptote (:data:`LAUNCH_OFFSET_M`, a modelling choice).  TDB is taken equal to UTC.  Frame A
(:func:`celestial_basis`): c = unit(spacecraft -> Sun), b = c x C / |c x C| (C = Canopus), a = b x c;
cone = angle from +c, clock = atan2(u.b, u.a) in [0, 2 pi) (:func:`clock_cone_rad`).  Positions are
heliocentric, ICRF axes, m; days from launch are real elapsed days from
:data:`~hga_pointing.constants.LAUNCH_UTC`.

Design notes: docs/design.md, "model/trajectory.py: the cruise and frame A".
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from datetime import UTC, datetime

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hga_pointing.constants import (
    DEG,
    LAUNCH_UTC,
    MERCURY_ENCOUNTER_UTC,
    SECONDS_PER_DAY,
    VENUS_ENCOUNTER_UTC,
)
from hga_pointing.errors import HgaError
from hga_pointing.model.lambert import propagate_kepler, solve_lambert

JD_UNIX_EPOCH = 2440587.5
"""Julian Date of 1970-01-01T00:00:00."""

CANOPUS_RA_RAD = (6.0 + 23.0 / 60.0 + 57.1 / 3600.0) * 15.0 * DEG
"""Canopus right ascension, 6h23m57.1s (J2000); held constant (no proper motion)."""
CANOPUS_DEC_RAD = -(52.0 + 41.0 / 60.0 + 44.0 / 3600.0) * DEG
"""Canopus declination, -52 deg 41' 44" (J2000)."""

OBLIQUITY_J2000_RAD = 23.4392911 * DEG
"""Mean obliquity of the ecliptic at J2000 (IAU 1980 value), for the ecliptic pole."""

LAUNCH_OFFSET_M = 3.844e8
"""Initial distance from the Earth's centre along the departure asymptote (one mean
Earth-Moon distance, a modelling choice: see the module docstring)."""

MAX_DAY_FROM_LAUNCH = 200.0
"""Last day served; past the Mercury flyby the path is an extrapolation."""

_KM = 1000.0


class TrajectoryError(HgaError):
    """A trajectory query is outside the modelled span or the ephemeris failed."""


def julian_date_from_iso_utc(iso_utc: str) -> float:
    """Julian Date of an ISO-8601 UTC timestamp (taken as TDB, see module docstring)."""
    instant = datetime.fromisoformat(iso_utc).replace(tzinfo=UTC)
    return JD_UNIX_EPOCH + instant.timestamp() / SECONDS_PER_DAY


def unit_from_ra_dec(ra_rad: float, dec_rad: float) -> NDArray[np.float64]:
    """ICRF unit vector of right ascension / declination."""
    return np.array(
        [np.cos(dec_rad) * np.cos(ra_rad), np.cos(dec_rad) * np.sin(ra_rad), np.sin(dec_rad)]
    )


CANOPUS_UNIT_ICRF = unit_from_ra_dec(CANOPUS_RA_RAD, CANOPUS_DEC_RAD)
"""The Canopus direction C of Fig. 4, ICRF."""
ECLIPTIC_POLE_ICRF = np.array([0.0, -np.sin(OBLIQUITY_J2000_RAD), np.cos(OBLIQUITY_J2000_RAD)])
"""North ecliptic pole in ICRF; heliocentric arcs are prograde about it."""


def _unit_rows(vectors: NDArray[np.float64]) -> NDArray[np.float64]:
    units: NDArray[np.float64] = vectors / np.linalg.norm(vectors, axis=-1, keepdims=True)
    return units


class Ephemeris:
    """Heliocentric planet positions from DE421 (ICRF axes, m).

    Wraps ``jplephem.ephem.Ephemeris(de421)``: the ``de421`` package ships
    the Chebyshev coefficients as numpy arrays, loaded lazily per body.
    """

    def __init__(self) -> None:
        import warnings

        import de421
        from jplephem.ephem import Ephemeris as _JplEphemeris

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self._ephem = _JplEphemeris(de421)
        au_m = float(self._ephem.AU) * _KM
        self.gm_sun_m3_per_s2 = float(self._ephem.GMS) * au_m**3 / SECONDS_PER_DAY**2
        """Sun GM from DE421's constants, m^3/s^2."""

    def _barycentric_m(self, body: str, jd: NDArray[np.float64]) -> NDArray[np.float64]:
        position_km = self._ephem.position(body, jd)
        return np.asarray(position_km, dtype=float).T.reshape(-1, 3) * _KM

    def heliocentric_m(self, body: str, jd_tdb: ArrayLike) -> NDArray[np.float64]:
        """Position of ``body`` ("earth", "venus", "mercury") from the Sun, m, shape (n, 3).

        Raises:
            TrajectoryError: unknown body or date outside DE421.
        """
        jd = np.atleast_1d(np.asarray(jd_tdb, dtype=float))
        try:
            sun = self._barycentric_m("sun", jd)
            if body == "earth":
                emb = self._barycentric_m("earthmoon", jd)
                moon_geocentric = self._barycentric_m("moon", jd)
                position = emb - moon_geocentric * float(self._ephem.earth_share)
            elif body in ("venus", "mercury"):
                position = self._barycentric_m(body, jd)
            else:
                raise TrajectoryError(f"Ephemeris: unknown body {body!r} (earth, venus, mercury)")
        except ValueError as exc:  # jplephem DateError is a ValueError
            raise TrajectoryError(f"Ephemeris: {exc}") from exc
        return position - sun


@dataclass(frozen=True)
class Arc:
    """One heliocentric conic: initial state and epoch, valid over [start, end] days."""

    start_day: float
    end_day: float
    position_m: NDArray[np.float64]
    velocity_m_per_s: NDArray[np.float64]


@dataclass(frozen=True)
class TrajectoryState:
    """Geometry at one instant (Fig. 4, Eq. 7).

    Attributes:
        day: days from launch.
        earth_unit_a: spacecraft-Earth unit vector nu_E in frame A (3,).
        beta_s_rad: Canopus cone angle.
        earth_range_m: spacecraft-Earth distance.
        sun_distance_m: spacecraft-Sun distance.
        spacecraft_position_m: heliocentric position, ICRF axes (3,).
        earth_clock_rad: Earth clock angle, [0, 2 pi).
        earth_cone_rad: Earth cone angle, [0, pi].
    """

    day: float
    earth_unit_a: NDArray[np.float64]
    beta_s_rad: float
    earth_range_m: float
    sun_distance_m: float
    spacecraft_position_m: NDArray[np.float64]
    earth_clock_rad: float
    earth_cone_rad: float


@dataclass(frozen=True)
class TrajectoryStates:
    """:class:`TrajectoryState` fields over n instants: (n,) and (n, 3) arrays."""

    day: NDArray[np.float64]
    earth_unit_a: NDArray[np.float64]
    beta_s_rad: NDArray[np.float64]
    earth_range_m: NDArray[np.float64]
    sun_distance_m: NDArray[np.float64]
    spacecraft_position_m: NDArray[np.float64]
    earth_clock_rad: NDArray[np.float64]
    earth_cone_rad: NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.day.shape[0])

    def at(self, index: int) -> TrajectoryState:
        """The state at one index."""
        return TrajectoryState(
            day=float(self.day[index]),
            earth_unit_a=self.earth_unit_a[index].copy(),
            beta_s_rad=float(self.beta_s_rad[index]),
            earth_range_m=float(self.earth_range_m[index]),
            sun_distance_m=float(self.sun_distance_m[index]),
            spacecraft_position_m=self.spacecraft_position_m[index].copy(),
            earth_clock_rad=float(self.earth_clock_rad[index]),
            earth_cone_rad=float(self.earth_cone_rad[index]),
        )


def celestial_basis(
    spacecraft_position_m: NDArray[np.float64],
    canopus_unit: NDArray[np.float64] = CANOPUS_UNIT_ICRF,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Frame A's axes (a, b, c) in ICRF for heliocentric positions (n, 3) (Fig. 4).

    Returns:
        Three (n, 3) arrays of unit vectors a-hat, b-hat, c-hat.
    """
    c_hat = _unit_rows(-np.atleast_2d(spacecraft_position_m))
    b_hat = _unit_rows(np.cross(c_hat, canopus_unit))
    a_hat = np.cross(b_hat, c_hat)
    return a_hat, b_hat, c_hat


def clock_cone_rad(unit_a: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Clock and cone angles (Fig. 4) of unit vectors given in frame A, (n, 3).

    Returns:
        (clock in [0, 2 pi), cone in [0, pi]), each (n,).
    """
    u = np.atleast_2d(unit_a)
    clock = np.mod(np.arctan2(u[:, 1], u[:, 0]), 2.0 * np.pi)
    cone = np.arctan2(np.hypot(u[:, 0], u[:, 1]), u[:, 2])
    return clock, cone


class Trajectory:
    """The patched-conic cruise and the Earth/Canopus geometry along it.

    Build with :meth:`default` (cached); query with :meth:`state` or the
    vectorised :meth:`states`.
    """

    def __init__(self, ephemeris: Ephemeris, launch_offset_m: float = LAUNCH_OFFSET_M) -> None:
        """Solve the two Lambert arcs through the Table A1 dates.

        Args:
            ephemeris: DE421 wrapper.
            launch_offset_m: start distance from Earth along the departure asymptote.
        """
        self.ephemeris = ephemeris
        self.mu_sun_m3_per_s2 = ephemeris.gm_sun_m3_per_s2
        self.launch_jd = julian_date_from_iso_utc(LAUNCH_UTC)
        self.venus_day = julian_date_from_iso_utc(VENUS_ENCOUNTER_UTC) - self.launch_jd
        self.mercury_day = julian_date_from_iso_utc(MERCURY_ENCOUNTER_UTC) - self.launch_jd
        earth0 = ephemeris.heliocentric_m("earth", self.launch_jd)[0]
        venus = ephemeris.heliocentric_m("venus", self.launch_jd + self.venus_day)[0]
        mercury = ephemeris.heliocentric_m("mercury", self.launch_jd + self.mercury_day)[0]
        # Pass 1 from the Earth's centre gives the asymptote; pass 2 starts on it.
        first = solve_lambert(earth0, venus, self.venus_day * SECONDS_PER_DAY,
                              self.mu_sun_m3_per_s2, ECLIPTIC_POLE_ICRF)
        earth_velocity = self._earth_velocity_m_per_s()
        v_inf = first.velocity_departure_m_per_s - earth_velocity
        start = earth0 + launch_offset_m * v_inf / np.linalg.norm(v_inf)
        first = solve_lambert(start, venus, self.venus_day * SECONDS_PER_DAY,
                              self.mu_sun_m3_per_s2, ECLIPTIC_POLE_ICRF)
        second = solve_lambert(venus, mercury, (self.mercury_day - self.venus_day) * SECONDS_PER_DAY,
                               self.mu_sun_m3_per_s2, ECLIPTIC_POLE_ICRF)
        self.departure_v_inf_m_per_s = float(
            np.linalg.norm(first.velocity_departure_m_per_s - earth_velocity)
        )
        self.arcs = (
            Arc(0.0, self.venus_day, start, first.velocity_departure_m_per_s),
            Arc(self.venus_day, MAX_DAY_FROM_LAUNCH, venus, second.velocity_departure_m_per_s),
        )
        self.venus_velocity_jump_m_per_s = float(
            np.linalg.norm(second.velocity_departure_m_per_s - first.velocity_arrival_m_per_s)
        )

    def _earth_velocity_m_per_s(self) -> NDArray[np.float64]:
        half_step_day = 0.01
        ahead = self.ephemeris.heliocentric_m("earth", self.launch_jd + half_step_day)[0]
        behind = self.ephemeris.heliocentric_m("earth", self.launch_jd - half_step_day)[0]
        velocity: NDArray[np.float64] = (ahead - behind) / (2.0 * half_step_day * SECONDS_PER_DAY)
        return velocity

    @classmethod
    def default(cls) -> Trajectory:
        """The mission trajectory, built once per process (about 0.1 s)."""
        return _default_trajectory()

    def spacecraft_position_m(self, days: ArrayLike) -> NDArray[np.float64]:
        """Heliocentric ICRF spacecraft positions (n, 3), m.

        Raises:
            TrajectoryError: a day outside [0, MAX_DAY_FROM_LAUNCH] or not finite.
        """
        day_arr = np.atleast_1d(np.asarray(days, dtype=float))
        bad = ~np.isfinite(day_arr) | (day_arr < 0.0) | (day_arr > MAX_DAY_FROM_LAUNCH)
        if np.any(bad):
            raise TrajectoryError(
                f"Trajectory: day_from_launch must be in [0, {MAX_DAY_FROM_LAUNCH}], "
                f"got {day_arr[bad][0]!r}"
            )
        positions = np.empty((day_arr.size, 3))
        # Arc k serves (end of arc k-1, end of arc k]; the last arc serves the rest.
        boundaries = np.array([arc.end_day for arc in self.arcs[:-1]])
        arc_index = np.searchsorted(boundaries, day_arr, side="left")
        for index, arc in enumerate(self.arcs):
            mask = arc_index == index
            if np.any(mask):
                dt_s = (day_arr[mask] - arc.start_day) * SECONDS_PER_DAY
                positions[mask], _ = propagate_kepler(
                    arc.position_m, arc.velocity_m_per_s, dt_s, self.mu_sun_m3_per_s2
                )
        return positions

    def states(self, days: ArrayLike) -> TrajectoryStates:
        """Vectorised :meth:`state` over an array of days from launch."""
        day_arr = np.atleast_1d(np.asarray(days, dtype=float))
        spacecraft = self.spacecraft_position_m(day_arr)
        earth = self.ephemeris.heliocentric_m("earth", self.launch_jd + day_arr)
        to_earth = earth - spacecraft
        earth_range = np.linalg.norm(to_earth, axis=1)
        earth_icrf = to_earth / earth_range[:, None]
        a_hat, b_hat, c_hat = celestial_basis(spacecraft)
        earth_a = np.stack(
            [np.sum(earth_icrf * a_hat, axis=1), np.sum(earth_icrf * b_hat, axis=1),
             np.sum(earth_icrf * c_hat, axis=1)],
            axis=1,
        )
        earth_a = _unit_rows(earth_a)
        clock, cone = clock_cone_rad(earth_a)
        canopus_cos = c_hat @ CANOPUS_UNIT_ICRF
        canopus_sin = np.linalg.norm(np.cross(c_hat, CANOPUS_UNIT_ICRF), axis=1)
        return TrajectoryStates(
            day=day_arr,
            earth_unit_a=earth_a,
            beta_s_rad=np.arctan2(canopus_sin, canopus_cos),
            earth_range_m=earth_range,
            sun_distance_m=np.linalg.norm(spacecraft, axis=1),
            spacecraft_position_m=spacecraft,
            earth_clock_rad=clock,
            earth_cone_rad=cone,
        )

    def state(self, day_from_launch: float) -> TrajectoryState:
        """Geometry at ``day_from_launch`` days after launch (Fig. 4, Eq. 7)."""
        return self.states(np.array([float(day_from_launch)])).at(0)


@functools.lru_cache(maxsize=1)
def _default_trajectory() -> Trajectory:
    return Trajectory(Ephemeris())
