"""Tests of the nominal Earth track (Fig. 3) and its vectorised gimbal inversion."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hga_pointing.config import load_mission
from hga_pointing.constants import DEG, FLIP_FLOP_DAY
from hga_pointing.errors import HgaError
from hga_pointing.model.earth_track import (
    directions_in_n,
    earth_track,
    nominal_angles,
    nominal_geometry,
    range_margin_rad,
)
from hga_pointing.model.frames import HgaMounting
from hga_pointing.model.pointing import (
    Solution,
    boresight_in_n,
    direction_in_n,
    in_range,
    nominal_solutions,
)
from hga_pointing.model.trajectory import Trajectory

unit_components = st.floats(-1.0, 1.0, allow_nan=False)


@pytest.fixture(scope="module")
def trajectory() -> Trajectory:
    return Trajectory.default()


@pytest.fixture(scope="module")
def mounting() -> HgaMounting:
    return load_mission()


@settings(max_examples=200, deadline=None)
@given(x=unit_components, y=unit_components, z=unit_components)
def test_vectorised_inversion_matches_pointing(x: float, y: float, z: float) -> None:
    direction = np.array([x, y, z])
    if np.linalg.norm(direction) < 1e-3 or abs(x / np.linalg.norm(direction)) > 0.999999:
        return  # undefined boom at the boom axis (gimbal lock)
    primary, secondary = nominal_solutions(direction)
    angles = nominal_angles(direction[None, :])
    assert angles.primary_boom_rad[0] == pytest.approx(primary.boom_rad, abs=1e-12)
    assert angles.primary_dish_rad[0] == pytest.approx(primary.dish_rad, abs=1e-12)
    assert angles.secondary_boom_rad[0] == pytest.approx(secondary.boom_rad, abs=1e-12)
    assert angles.secondary_dish_rad[0] == pytest.approx(secondary.dish_rad, abs=1e-12)
    margin_p = range_margin_rad(primary.boom_rad, primary.dish_rad)
    margin_s = range_margin_rad(secondary.boom_rad, secondary.dish_rad)
    assert (margin_p >= 0.0) == primary.reachable == in_range(primary.boom_rad, primary.dish_rad)
    assert (margin_s >= 0.0) == secondary.reachable


def test_vectorised_direction_matches_pointing(trajectory: Trajectory, mounting: HgaMounting) -> None:
    unit_a = trajectory.states(np.arange(0.0, 151.0, 10.0)).earth_unit_a
    vectorised = directions_in_n(mounting, unit_a)
    for row, direction in zip(vectorised, unit_a, strict=False):
        assert np.allclose(row, direction_in_n(mounting, direction), atol=1e-12)


def test_track_follows_the_memo_pattern(trajectory: Trajectory, mounting: HgaMounting) -> None:
    """Section II: primary only to day 75, both on day 111, secondary only from 135."""
    track = earth_track(trajectory, mounting, np.arange(0.0, 151.0, 1.0))
    early = track.days <= 75.0
    late = track.days >= 135.0
    assert np.all(track.primary_reachable[early]) and not np.any(track.secondary_reachable[early])
    assert np.all(track.secondary_reachable[late]) and not np.any(track.primary_reachable[late])
    flip = int(np.flatnonzero(track.days == FLIP_FLOP_DAY)[0])
    assert track.primary_reachable[flip] and track.secondary_reachable[flip]
    # Values of this model and mounting: both usable from day 81.5 to day 132.8.
    assert track.first_secondary_day() == pytest.approx(81.5, abs=0.2)
    assert track.last_primary_day() == pytest.approx(132.8, abs=0.2)
    assert track.flip_flop_day == FLIP_FLOP_DAY


def test_commanded_pair_flips_on_day_111(trajectory: Trajectory, mounting: HgaMounting) -> None:
    track = earth_track(trajectory, mounting, np.array([110.0, 110.999, 111.0, 112.0]))
    assert list(track.commanded_is_secondary) == [False, False, True, True]
    assert np.all(track.commanded_dish_rad[:2] < 90.0 * DEG)
    assert np.all(track.commanded_dish_rad[2:] > 90.0 * DEG)
    assert np.allclose(track.commanded_boom_rad[2:], track.secondary_boom_rad[2:], atol=0.0)


def test_boom_covers_a_wider_range_than_dish(trajectory: Trajectory, mounting: HgaMounting) -> None:
    """Section V: the boom actuator covers a larger angular range than the dish."""
    track = earth_track(trajectory, mounting, np.arange(0.0, 151.0, 1.0))
    boom_span = np.ptp(np.unwrap(track.commanded_boom_rad))
    dish_span = np.ptp(track.primary_dish_rad)
    assert boom_span > 5.0 * dish_span
    assert np.all(track.primary_dish_rad < 90.0 * DEG)
    assert np.all(track.secondary_dish_rad > 90.0 * DEG)


@pytest.mark.parametrize(
    ("day", "solution"),
    [(19.0, Solution.PRIMARY), (73.0, Solution.PRIMARY), (111.0, Solution.PRIMARY),
     (111.0, Solution.SECONDARY), (137.0, Solution.SECONDARY), (147.0, Solution.SECONDARY)],
)
def test_nominal_geometry_points_the_boresight_at_earth(
    trajectory: Trajectory, mounting: HgaMounting, day: float, solution: Solution
) -> None:
    angles, state = nominal_geometry(trajectory, mounting, day, solution)
    assert angles.solution is solution
    assert angles.reachable
    assert state.day == day
    earth_n = direction_in_n(mounting, state.earth_unit_a)
    assert np.allclose(boresight_in_n(angles.boom_rad, angles.dish_rad), earth_n, atol=1e-12)
    track = earth_track(trajectory, mounting, np.array([day]))
    expected_boom = track.primary_boom_rad if solution is Solution.PRIMARY else track.secondary_boom_rad
    assert angles.boom_rad == pytest.approx(float(expected_boom[0]), abs=1e-12)


def test_nominal_geometry_rejects_a_non_solution(trajectory: Trajectory, mounting: HgaMounting) -> None:
    with pytest.raises(HgaError, match="solution must be a Solution"):
        nominal_geometry(trajectory, mounting, 19.0, "primary")  # type: ignore[arg-type]
