"""Fig. 13 samples at Mercury encounter (hga_pointing.report.mercury)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hga_pointing.constants import (
    DEG,
    LIMIT_CYCLE_DEADBAND_RAD,
    MEMO_MERCURY_POINTING,
    MERCURY_ENCOUNTER_DAY,
    POSITION_MODE_RESOLUTION_RAD,
    SECONDS_PER_DAY,
)
from hga_pointing.errors import HgaError
from hga_pointing.estimation.scoring import boresight_error
from hga_pointing.model.pointing import Solution
from hga_pointing.report.mercury import THRESHOLDS_DEG, grid_command, mercury_pointing
from hga_pointing.sim.world import Navigation, TruthSignal, WorldConfig


@pytest.fixture(scope="module")
def navigation(world: WorldConfig) -> Navigation:
    return Navigation(world)


def _known_backlash(world: WorldConfig) -> tuple[float, float]:
    b = world.models.backlash
    return b.structural_boom_rad, b.structural_dish_rad


def test_memo_sample_count_and_counts_match_errors(world: WorldConfig, navigation: Navigation) -> None:
    result = mercury_pointing(world, world.truth.z_si, Solution.SECONDARY, _known_backlash(world),
                              navigation=navigation)
    assert result.error_deg.size == MEMO_MERCURY_POINTING["samples"] == 78
    assert result.time_s[0] == pytest.approx(MERCURY_ENCOUNTER_DAY * SECONDS_PER_DAY)
    assert np.all(np.diff(result.time_s) > 0)
    for mark in THRESHOLDS_DEG:
        assert result.counts[mark] == int(np.sum(result.error_deg > mark))
    # Small angles: the error is the hypot of its two components to 1e-4 deg.
    np.testing.assert_allclose(result.error_deg, np.hypot(result.cross_dish_deg, result.dish_deg), atol=1e-4)


def test_perfect_knowledge_leaves_limit_cycle_and_resolution_only(world: WorldConfig,
                                                                 navigation: Navigation) -> None:
    result = mercury_pointing(world, world.truth.z_si, Solution.SECONDARY, _known_backlash(world),
                              navigation=navigation)
    # The true z and the true structural backlash: no static error (1e-6 deg) ...
    assert result.static_error_deg < 1e-6
    # ... and every sample within the deadband corners (sqrt(3) d) plus half a 0.125 deg step per axis.
    bound = (math.sqrt(3.0) * LIMIT_CYCLE_DEADBAND_RAD + math.sqrt(2.0) * POSITION_MODE_RESOLUTION_RAD / 2) / DEG
    assert float(result.error_deg.max()) <= bound + 1e-6
    assert float(result.error_deg.max()) > 0.05  # the limit cycle does move the beam


def test_static_error_is_the_scoring_boresight_error(world: WorldConfig, navigation: Navigation) -> None:
    estimate = np.array(world.truth.z_si, dtype=float)
    estimate[:9] += 2e-3  # 2 mrad off in every geometric parameter
    backlash = (0.2 * DEG, 0.1 * DEG)
    result = mercury_pointing(world, estimate, Solution.SECONDARY, backlash, navigation=navigation, n_samples=3)
    nav = navigation.record(MERCURY_ENCOUNTER_DAY * SECONDS_PER_DAY)
    expected = boresight_error(world, TruthSignal(world), nav, Solution.SECONDARY, estimate, backlash).error_rad
    assert result.static_error_deg == pytest.approx(math.degrees(expected), rel=1e-9, abs=1e-12)


def test_rejects_no_samples(world: WorldConfig) -> None:
    with pytest.raises(HgaError, match="n_samples >= 1"):
        mercury_pointing(world, None, n_samples=0)


@given(st.floats(min_value=-4.0, max_value=4.0, allow_nan=False))
def test_grid_command_rounds_to_the_position_grid(angle_rad: float) -> None:
    command = grid_command(angle_rad)
    assert abs(command - angle_rad) <= POSITION_MODE_RESOLUTION_RAD / 2 + 1e-12
    steps = command / POSITION_MODE_RESOLUTION_RAD
    assert abs(steps - round(steps)) < 1e-9
