"""``schedule.yaml``: the calibration schedule of Table A1 and the mission events."""

from __future__ import annotations

import enum
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hga_pointing.config.paths import SCHEDULE_FILE, default_path
from hga_pointing.config.yaml_reading import (
    _check_keys,
    _choice,
    _describe,
    _integer,
    _mapping,
    _number,
    _top_level,
    _Where,
)
from hga_pointing.constants import (
    DEG,
    INCREMENTAL_STEP_RAD,
    POSITION_MODE_RESOLUTION_RAD,
    PRIMARY_ONLY_UNTIL_DAY,
    SECONDARY_ONLY_FROM_DAY,
    SECONDS_PER_DAY,
)
from hga_pointing.errors import ConfigError
from hga_pointing.model.pointing import Solution


class Pattern(enum.Enum):
    """Calibration slew pattern (Section IV)."""

    INITIAL_BOX = "initial_box"
    """Fig. 5: ten slews round a box, with set-up slews against internal backlash."""
    REVISED_BACKLASH = "revised_backlash"
    """Figs. 6-7: one-sided approach, also measures the external backlash."""


@dataclass(frozen=True)
class Calibration:
    """One row of Table A1.

    Attributes:
        number: the memo's calibration number (1, 2, 4, 5, 7, ...).
        day_from_launch: days from launch (1973 day 307).
        solution: gimbal solution used.
        pattern: slew pattern.
        half_size_rad: the pattern's half-size (its amplitude), or None for the
            default: 0.72 deg for the box (Fig. 5), 0.75 deg for the revised pattern.
    """

    number: int
    day_from_launch: float
    solution: Solution
    pattern: Pattern
    half_size_rad: float | None = None

    @property
    def time_from_launch_s(self) -> float:
        """Seconds from launch."""
        return self.day_from_launch * SECONDS_PER_DAY


@dataclass(frozen=True)
class MissionEvents:
    """Mission events of Table A1 and Section II, days from launch."""

    launch_day: float
    venus_day: float
    flip_flop_day: float
    mercury_day: float


@dataclass(frozen=True)
class Schedule:
    """The calibration schedule (Table A1)."""

    calibrations: tuple[Calibration, ...]
    events: MissionEvents

    @property
    def numbers(self) -> tuple[int, ...]:
        """Calibration numbers in schedule order."""
        return tuple(c.number for c in self.calibrations)

    def calibration(self, number: int) -> Calibration:
        """The calibration with this number.

        Raises:
            ConfigError: no such calibration.
        """
        for calibration in self.calibrations:
            if calibration.number == number:
                return calibration
        raise ConfigError(f"schedule: calibrations: no calibration number {number} (have {self.numbers})")


SCHEDULE_MAX_DAY = 1000.0
"""Latest day accepted (the memo's mission ends at Mercury, day 147)."""
_EVENT_KEYS = ("launch", "venus", "flip_flop", "mercury")
_CALIBRATION_KEYS = ("number", "day_from_launch", "solution", "pattern")
HALF_SIZE_GRID_RAD = {Pattern.INITIAL_BOX: INCREMENTAL_STEP_RAD, Pattern.REVISED_BACKLASH: POSITION_MODE_RESOLUTION_RAD}
"""The grid of a pattern's half-size: the box is slewed in Incremental steps (0.04 deg), the
revised pattern in Position mode (0.125 deg) (Section II)."""
HALF_SIZE_MAX_DEG = 1.8
"""Largest half-size accepted, deg: twice the 0.9-deg X-band half-beamwidth (3 dB).  The
pattern's corners then lie 2.5 deg off its centre, past the main lobe's first null (about
2 deg from boresight)."""


def half_size_on_grid(pattern: Pattern, half_size_deg: float) -> float | None:
    """``half_size_deg`` in rad when it is a positive multiple of the pattern's grid, else None."""
    step = HALF_SIZE_GRID_RAD[pattern]
    count = round(half_size_deg * DEG / step)
    if count < 1 or abs(count * step - half_size_deg * DEG) > 1e-9 * step:
        return None
    return count * step


def load_schedule(path: Path | str | None = None) -> Schedule:
    """Read the calibration schedule (Table A1).

    Raises:
        ConfigError: see :mod:`hga_pointing.config`; also a solution impossible on
            its day (primary only before day 75, secondary only after day 135,
            Section II), ``launch`` not 0, or a flip-flop outside days 75..135.
    """
    schedule_path = Path(path) if path is not None else default_path(SCHEDULE_FILE)
    doc, where = _top_level(schedule_path)
    _check_keys(doc, where, ("calibrations", "events"))
    events = _events(doc["events"], where.child("events"))
    node = doc["calibrations"]
    cal_where = where.child("calibrations")
    if not isinstance(node, list) or not node:
        raise cal_where.error(f"must be a non-empty list, got {_describe(node)}")
    calibrations: list[Calibration] = []
    for index, entry in enumerate(node):
        calibration = _calibration(entry, cal_where.item(index))
        previous = calibrations[-1] if calibrations else None
        if calibration.number in {c.number for c in calibrations}:
            raise cal_where.item(index).child("number").error(
                f"duplicated calibration number {calibration.number}"
            )
        if previous is not None and calibration.day_from_launch < previous.day_from_launch:
            raise cal_where.item(index).child("day_from_launch").error(
                f"days must be non-decreasing, got {calibration.day_from_launch:g} after "
                f"{previous.day_from_launch:g} (calibration {previous.number})"
            )
        calibrations.append(calibration)
    return Schedule(calibrations=tuple(calibrations), events=events)


def _calibration(node: Any, where: _Where) -> Calibration:
    entry = _mapping(node, where)
    _check_keys(entry, where, _CALIBRATION_KEYS, ("half_size_deg",))
    number = _integer(entry["number"], where.child("number"), minimum=1)
    day = _number(entry["day_from_launch"], where.child("day_from_launch"), minimum=0.0, maximum=SCHEDULE_MAX_DAY)
    solution = Solution(_choice(entry["solution"], where.child("solution"), (s.value for s in Solution)))
    pattern = Pattern(_choice(entry["pattern"], where.child("pattern"), (p.value for p in Pattern)))
    if day < PRIMARY_ONLY_UNTIL_DAY and solution is not Solution.PRIMARY:
        raise where.child("solution").error(
            f"only the primary solution is possible before day {PRIMARY_ONLY_UNTIL_DAY:g}, "
            f"got {solution.value} on day {day:g}"
        )
    if day > SECONDARY_ONLY_FROM_DAY and solution is not Solution.SECONDARY:
        raise where.child("solution").error(
            f"only the secondary solution is possible after day {SECONDARY_ONLY_FROM_DAY:g}, "
            f"got {solution.value} on day {day:g}"
        )
    half_size_rad = None
    if "half_size_deg" in entry:
        half_size_deg = _number(entry["half_size_deg"], where.child("half_size_deg"), minimum=0.0,
                                maximum=HALF_SIZE_MAX_DEG)
        half_size_rad = half_size_on_grid(pattern, half_size_deg)
        if half_size_rad is None:
            raise where.child("half_size_deg").error(
                f"must be a positive multiple of {HALF_SIZE_GRID_RAD[pattern] / DEG:g} deg for {pattern.value}, "
                f"got {half_size_deg:g}")
    return Calibration(number=number, day_from_launch=day, solution=solution, pattern=pattern,
                       half_size_rad=half_size_rad)


def _events(node: Any, where: _Where) -> MissionEvents:
    entry = _mapping(node, where)
    _check_keys(entry, where, _EVENT_KEYS)
    days = {
        key: _number(entry[key], where.child(key), minimum=0.0, maximum=SCHEDULE_MAX_DAY) for key in _EVENT_KEYS
    }
    if days["launch"] != 0.0:
        raise where.child("launch").error(f"must be 0 (days count from launch), got {entry['launch']!r}")
    if not PRIMARY_ONLY_UNTIL_DAY <= days["flip_flop"] <= SECONDARY_ONLY_FROM_DAY:
        raise where.child("flip_flop").error(
            f"must lie between day {PRIMARY_ONLY_UNTIL_DAY:g} and day {SECONDARY_ONLY_FROM_DAY:g} "
            f"(Section II), got {entry['flip_flop']!r}"
        )
    if not days["venus"] < days["mercury"]:
        raise where.child("mercury").error(
            f"must come after venus (day {days['venus']:g}), got {entry['mercury']!r}"
        )
    return MissionEvents(days["launch"], days["venus"], days["flip_flop"], days["mercury"])
