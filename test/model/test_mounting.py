"""Tests of the HGA mounting choice (Table 1 alpha, beta) and the mission file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from hga_pointing.cli.mounting import mission_yaml_text, write_mission_yaml
from hga_pointing.config import default_path, load_mission
from hga_pointing.constants import DEG
from hga_pointing.errors import ConfigError
from hga_pointing.model.frames import HgaMounting
from hga_pointing.model.mounting_search import (
    PRIMARY_CALIBRATION_DAYS,
    SECONDARY_CALIBRATION_DAYS,
    SearchResult,
    score_mounting,
    search_mounting,
)
from hga_pointing.model.pointing import direction_in_n, nominal_solutions
from hga_pointing.model.trajectory import Trajectory

SOURCE_MISSION_YAML = Path(__file__).resolve().parents[2] / "config" / "mission.yaml"
SCHEDULE_YAML = SOURCE_MISSION_YAML.parent / "schedule.yaml"


@pytest.fixture(scope="module")
def mounting() -> HgaMounting:
    return load_mission()


def test_default_file_is_the_source_tree_one() -> None:
    assert default_path("mission.yaml") == SOURCE_MISSION_YAML
    assert SOURCE_MISSION_YAML.is_file()


def test_stored_mounting_values(mounting: HgaMounting) -> None:
    # The values written by `python -m hga_pointing.cli.mounting --write`.
    assert mounting.clock_alpha_rad / DEG == pytest.approx(13.90, abs=1e-9)
    assert mounting.cone_beta_rad / DEG == pytest.approx(91.00, abs=1e-9)


def test_stored_mounting_obeys_the_memo_pattern(mounting: HgaMounting) -> None:
    score = score_mounting(mounting)
    assert score.feasible, score.violations
    assert score.violations == ()
    assert 75.0 < score.first_secondary_day < 111.0 < score.last_primary_day < 135.0
    # Values: window 81.5..132.8 (8.7 days short of 75..135); margin 18.7 deg.
    assert score.shortfall_days == pytest.approx(8.69, abs=0.05)
    assert score.margin_rad / DEG == pytest.approx(18.67, abs=0.05)


def test_pattern_through_pointing_nominal_solutions(mounting: HgaMounting) -> None:
    """The same statements, day by day, through pointing.nominal_solutions itself."""
    trajectory = Trajectory.default()

    def pairs(day: float) -> tuple[bool, bool]:
        primary, secondary = nominal_solutions(
            direction_in_n(mounting, trajectory.state(day).earth_unit_a)
        )
        return primary.reachable, secondary.reachable

    for day in range(0, 76, 5):
        assert pairs(float(day)) == (True, False), day
    assert pairs(111.0) == (True, True)
    for day in range(135, 151, 3):
        assert pairs(float(day)) == (False, True), day
    for day in PRIMARY_CALIBRATION_DAYS:
        assert pairs(day)[0], day
    for day in SECONDARY_CALIBRATION_DAYS:
        assert pairs(day)[1], day


def test_stored_mounting_is_a_local_optimum(mounting: HgaMounting) -> None:
    best = score_mounting(mounting).objective_deg
    step = 0.05 * DEG
    for d_clock, d_cone in ((step, 0.0), (-step, 0.0), (0.0, step), (0.0, -step)):
        neighbour = HgaMounting(mounting.clock_alpha_rad + d_clock, mounting.cone_beta_rad + d_cone)
        assert score_mounting(neighbour).objective_deg <= best + 1e-9


def test_a_far_mounting_is_infeasible() -> None:
    score = score_mounting(HgaMounting(180.0 * DEG, 30.0 * DEG))
    assert not score.feasible
    assert score.objective_deg == -np.inf
    assert len(score.violations) > 0


def test_coarse_search_lands_near_the_stored_values(mounting: HgaMounting) -> None:
    result = search_mounting(coarse_step_deg=4.0, fine_step_deg=1.0, day_step=1.0)
    assert result.score.feasible
    assert result.mounting.clock_alpha_rad / DEG == pytest.approx(mounting.clock_alpha_rad / DEG, abs=4.0)
    assert result.mounting.cone_beta_rad / DEG == pytest.approx(mounting.cone_beta_rad / DEG, abs=6.0)


def test_search_needs_calibration_days_on_the_grid() -> None:
    with pytest.raises(ConfigError, match="day_step"):
        score_mounting(HgaMounting(0.0, 0.0), day_step=0.3)


def test_calibration_days_agree_with_schedule_config() -> None:
    if not SCHEDULE_YAML.is_file():
        pytest.skip("config/schedule.yaml not present")
    schedule = yaml.safe_load(SCHEDULE_YAML.read_text(encoding="utf-8"))
    def days_on(solution: str) -> set[float]:
        return {float(c["day_from_launch"]) for c in schedule["calibrations"] if c["solution"] == solution}

    primary = days_on("primary")
    secondary = days_on("secondary")
    assert primary == set(PRIMARY_CALIBRATION_DAYS)
    assert secondary | {float(schedule["events"]["mercury"])} == set(SECONDARY_CALIBRATION_DAYS)


def test_write_keeps_other_sections_and_round_trips(tmp_path: Path, mounting: HgaMounting) -> None:
    path = tmp_path / "mission.yaml"
    path.write_text("hga: {clock_alpha_deg: 1.0, cone_beta_deg: 2.0}\nother: {keep: 3}\n", encoding="utf-8")
    result = SearchResult(mounting=mounting, score=score_mounting(mounting), feasible_coarse_cells=1)
    write_mission_yaml(result, path)
    text = path.read_text(encoding="utf-8")
    assert "python -m hga_pointing.cli.mounting" in text
    parsed = yaml.safe_load(text)
    assert parsed["other"] == {"keep": 3}
    assert parsed["hga"] == {"clock_alpha_deg": 13.9, "cone_beta_deg": 91.0}
    assert load_mission(path) == HgaMounting(13.9 * DEG, 91.0 * DEG)
    assert mission_yaml_text(result).startswith("# Mission configuration")
