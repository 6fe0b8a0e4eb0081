"""When DSS-14 sees the spacecraft: its elevation at Goldstone, and the view periods (memo Section I).

The calibrations were flown on DSS-14 (the 64-m antenna at Goldstone) while it
tracked the spacecraft, so a calibration can only be placed where the whole pass
lies above the station's elevation limit.  The spacecraft's geocentric direction
comes from the trajectory (heliocentric spacecraft minus DE421 Earth, ICRF).  It
is turned into the station's horizon frame by the Greenwich mean sidereal time
(IAU 1982, UT1 taken equal to UTC, as the trajectory takes TDB) and the station's
geodetic latitude and longitude.  Precession and nutation from J2000 to 1974 are
left out: about 0.35 deg of direction, a minute or two on a rise or set time.

Design notes: docs/design.md, "planning/: predicting and optimising a schedule".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hga_pointing.errors import ConfigError
from hga_pointing.model.trajectory import Trajectory

FloatArray = NDArray[np.float64]

DSS14_LATITUDE_DEG = 35.4259
"""DSS-14 geodetic latitude, deg north."""
DSS14_LONGITUDE_DEG = -116.8895
"""DSS-14 longitude, deg east (243.1105 E)."""
J2000_JD = 2451545.0
"""Julian date of J2000.0."""


def gmst_rad(jd_ut1: ArrayLike) -> FloatArray:
    """Greenwich mean sidereal time (IAU 1982 expression in degrees), rad in [0, 2 pi)."""
    jd = np.asarray(jd_ut1, dtype=float)
    t = (jd - J2000_JD) / 36525.0
    deg = 280.46061837 + 360.98564736629 * (jd - J2000_JD) + 0.000387933 * t**2 - t**3 / 38710000.0
    return np.asarray(np.radians(np.mod(deg, 360.0)))


def elevation_rad(trajectory: Trajectory, days: ArrayLike, latitude_deg: float = DSS14_LATITUDE_DEG,
                  longitude_deg: float = DSS14_LONGITUDE_DEG) -> FloatArray:
    """Elevation of the spacecraft above the station's horizon at ``days`` from launch, rad."""
    day_arr = np.atleast_1d(np.asarray(days, dtype=float))
    jd = trajectory.launch_jd + day_arr
    spacecraft = trajectory.spacecraft_position_m(day_arr)
    geocentric = spacecraft - trajectory.ephemeris.heliocentric_m("earth", jd)
    unit = geocentric / np.linalg.norm(geocentric, axis=1)[:, None]
    right_ascension = np.arctan2(unit[:, 1], unit[:, 0])
    declination = np.arcsin(np.clip(unit[:, 2], -1.0, 1.0))
    hour_angle = gmst_rad(jd) + math.radians(longitude_deg) - right_ascension
    lat = math.radians(latitude_deg)
    sin_el = math.sin(lat) * np.sin(declination) + math.cos(lat) * np.cos(declination) * np.cos(hour_angle)
    return np.asarray(np.arcsin(np.clip(sin_el, -1.0, 1.0)))


@dataclass(frozen=True)
class ViewPeriod:
    """One pass of the spacecraft above the elevation limit, days from launch."""

    rise_day: float
    set_day: float

    @property
    def hours(self) -> float:
        return (self.set_day - self.rise_day) * 24.0

    def holds(self, start_day: float, duration_s: float) -> bool:
        """Whether [start, start + duration] lies inside the period."""
        return self.rise_day <= start_day and start_day + duration_s / 86400.0 <= self.set_day


def view_periods(trajectory: Trajectory, first_day: float, last_day: float, min_elevation_deg: float,
                 step_s: float = 120.0) -> list[ViewPeriod]:
    """The view periods between ``first_day`` and ``last_day`` (rise and set to ``step_s``, then
    refined by bisection to a second)."""
    if not (math.isfinite(min_elevation_deg) and -5.0 <= min_elevation_deg < 90.0):
        raise ConfigError(f"min_elevation_deg must be in [-5, 90), got {min_elevation_deg!r}")
    if last_day <= first_day:
        return []
    days = np.arange(first_day, last_day + step_s / 86400.0, step_s / 86400.0)
    above = elevation_rad(trajectory, days) >= math.radians(min_elevation_deg)
    edges = np.flatnonzero(np.diff(above.astype(int)))

    def crossing(k: int) -> float:
        lo, hi = float(days[k]), float(days[k + 1])
        lo_above = bool(above[k])
        for _ in range(12):  # 120 s / 2^12 < 0.1 s
            mid = 0.5 * (lo + hi)
            if (elevation_rad(trajectory, [mid])[0] >= math.radians(min_elevation_deg)) == lo_above:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    periods, rise = [], (float(days[0]) if above[0] else None)
    for k in edges:
        if not above[k]:
            rise = crossing(int(k))
        elif rise is not None:
            periods.append(ViewPeriod(rise, crossing(int(k))))
            rise = None
    if rise is not None:
        periods.append(ViewPeriod(rise, float(days[-1])))
    return periods
