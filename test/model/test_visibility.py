"""DSS-14 view periods (hga_pointing/model/visibility.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hga_pointing.errors import ConfigError
from hga_pointing.model.trajectory import Trajectory
from hga_pointing.model.visibility import J2000_JD, elevation_rad, gmst_rad, view_periods


def test_gmst_at_j2000_and_its_sidereal_rate() -> None:
    assert math.degrees(float(gmst_rad(J2000_JD))) == pytest.approx(280.46061837, abs=1e-9)
    # one sidereal day later it is back within a few microdegrees
    sidereal_day = 360.0 / 360.98564736629
    assert math.degrees(float(gmst_rad(J2000_JD + sidereal_day))) == pytest.approx(280.46061837, abs=1e-5)
    # 1974-01-01 0h UT by IAU 1982's expression in seconds of time (Aoki et al. 1982), an
    # independent form of the one in degrees: 24110.54841 s + 8640184.812866 s T + 0.093104 s T^2
    t = (2442048.5 - J2000_JD) / 36525.0
    seconds = (24110.54841 + 8640184.812866 * t + 0.093104 * t**2 - 6.2e-6 * t**3) % 86400.0
    assert math.degrees(float(gmst_rad(2442048.5))) * 240.0 == pytest.approx(seconds, abs=1e-3)


def test_view_periods_are_the_times_above_the_limit() -> None:
    trajectory = Trajectory.default()
    periods = view_periods(trajectory, 18.0, 24.0, 10.0)
    whole = [p for p in periods if 18.0 < p.rise_day and p.set_day < 24.0]
    assert len(whole) >= 5
    for p in whole:
        assert 8.0 < p.hours < 14.0  # a mid-latitude station sees a low-declination source for about 10 h
        inside = np.linspace(p.rise_day + 1e-3, p.set_day - 1e-3, 9)
        assert np.all(np.degrees(elevation_rad(trajectory, inside)) >= 10.0)
        outside = np.array([p.rise_day - 1e-3, p.set_day + 1e-3])
        assert np.all(np.degrees(elevation_rad(trajectory, outside)) < 10.0)
    # one period a day: rises about 4 minutes of sidereal drift plus the spacecraft's motion apart
    rises = np.array([p.rise_day for p in whole])
    assert np.all(np.abs(np.diff(rises) - 1.0) < 0.02)
    assert whole[0].holds(whole[0].rise_day + 0.01, 3600.0)
    assert not whole[0].holds(whole[0].set_day - 0.01, 3600.0)


def test_a_limit_outside_the_horizon_is_refused() -> None:
    with pytest.raises(ConfigError, match="min_elevation_deg must be in"):
        view_periods(Trajectory.default(), 18.0, 20.0, 95.0)
