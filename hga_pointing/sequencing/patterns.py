"""HGA calibration patterns as data (memo Section IV, Figs. 5-7).

A pattern is a sequence of *points*, one per slot of :data:`~hga_pointing.constants.SLEW_CENTRE_SPACING_S`
(3 min, "slews were on three-minute centers"), each listing the APS commands issued at given offsets from
the start of its slot, the commanded offsets of the shaft angles from the expected Earth direction, the
dwell, what the data are for (``use``) and from which side each axis was approached (the side of the
backlash hysteresis, Fig. 7).  :func:`initial_box_pattern` is the initial box (Fig. 5, calibrations 1-2,
13 slots), :func:`revised_backlash_pattern` the revised pattern that also measures the structural
backlash of Section V (Figs. 6-7, calibrations 3-11, 11 slots); :func:`shortened` makes a few-point,
short-dwell variant for tests.  Offsets and angles are in the **pot (telemetry) frame**, the frame
commands use; Position targets are on the 0.125 deg grid.

Design notes: docs/design.md, "sequencing/patterns.py: the calibration patterns".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from hga_pointing.constants import (
    ACTUATOR_BACKLASH_RAD,
    DEG,
    INCREMENTAL_STEP_RAD,
    POSITION_MODE_RESOLUTION_RAD,
    REVERSAL_EXTRA_STEPS,
    SLEW_CENTRE_SPACING_S,
    SLEW_RATE_HIGH_RAD_PER_S,
    SLEW_RATE_LOW_RAD_PER_S,
)
from hga_pointing.errors import ConfigError
from hga_pointing.model.actuator import DIRECTION_SIGN, RANGE_RAD, ApsCommand

USES: tuple[str, ...] = ("pointing", "backlash", "setup")
"""What a point's data are for."""

INITIAL_HALF_SIZE_STEPS = 18
"""Initial box half-size: "CWI 18" = 0.72 deg (Fig. 5)."""
REVISED_HALF_SIZE_RAD = 6 * POSITION_MODE_RESOLUTION_RAD
"""Revised pattern half-size, 0.75 deg (our choice near the box's 0.72 deg)."""
DEFAULT_HALF_SIZE_RAD = {"initial_box": INITIAL_HALF_SIZE_STEPS * INCREMENTAL_STEP_RAD,
                         "revised_backlash": REVISED_HALF_SIZE_RAD}
"""The half-size a pattern flies when its calibration names none."""


def half_size_of(pattern: str, half_size_rad: float | None) -> float:
    """The half-size ``pattern`` flies: ``half_size_rad``, or its default when None."""
    return DEFAULT_HALF_SIZE_RAD[pattern] if half_size_rad is None else half_size_rad
PRELOAD_RAD = 4 * POSITION_MODE_RESOLUTION_RAD
"""Preload excursion, 0.5 deg: more than internal + structural backlash (0.41 deg boom)."""
COMMAND_MARGIN_S = 2.0
"""Extra time allowed after a slew's nominal duration before the next command on that axis."""

_GRID_TOL = 1.0e-9


@dataclass(frozen=True)
class PatternCommand:
    """A command issued at ``offset_s`` after the start of its point's slot.

    Attributes:
        offset_s: issue time relative to the slot start.
        command: the APS command.
        nominal_duration_s: upper bound of the slew duration, assuming the
            nominal internal backlash (None where the starting angle is
            unknown to the pattern, i.e. the acquire slew).
    """

    offset_s: float
    command: ApsCommand
    nominal_duration_s: float | None


@dataclass(frozen=True)
class PatternPoint:
    """One point of a calibration pattern.

    Attributes:
        index: the memo's position number (1-based); 0 for set-up slots (as
            ``hga_msgs/CalibrationStatus.point_index`` counts them).
        boom_offset_rad: commanded boom shaft angle minus the expected Earth
            direction's boom angle (pot frame).
        dish_offset_rad: same for dish.
        commands: commands issued in this slot, in time order.
        dwell_s: slot length (the slew centres are this far apart).
        use: ``"pointing"``, ``"backlash"`` or ``"setup"``.
        backlash_axis: the axis whose external backlash this point helps
            measure (points 4-7 of the revised pattern), else None.
        boom_side: approach side of the boom at the end of the slot:
            +1 cw (antenna lags below the shaft), -1 ccw, 0 unknown.
        dish_side: same for the dish.
        label: short human-readable name.
    """

    index: int
    boom_offset_rad: float
    dish_offset_rad: float
    commands: tuple[PatternCommand, ...]
    dwell_s: float
    use: str
    backlash_axis: str | None = None
    boom_side: int = 0
    dish_side: int = 0
    label: str = ""

    @property
    def for_pointing(self) -> bool:
        """True when the data go into the pointing calibration."""
        return self.use == "pointing"

    @property
    def for_backlash(self) -> bool:
        """True when the data go into the backlash determination."""
        return self.backlash_axis is not None

    @property
    def commands_end_s(self) -> float:
        """Nominal end of the last slew, from the slot start (0 if no commands)."""
        ends = [c.offset_s + (c.nominal_duration_s or 0.0) for c in self.commands]
        return max(ends, default=0.0)


@dataclass(frozen=True)
class TimedCommand:
    """A pattern command placed on the time line.

    Attributes:
        time_s: issue time.
        slot: position of its point in :attr:`CalibrationPattern.points`.
        point_index: the point's index.
        command: the APS command.
        nominal_end_s: time by which the slew should have ended (None if unknown).
    """

    time_s: float
    slot: int
    point_index: int
    command: ApsCommand
    nominal_end_s: float | None


@dataclass(frozen=True)
class CalibrationPattern:
    """A whole calibration pattern.

    Attributes:
        name: ``"initial_box"`` or ``"revised_backlash"`` (or a shortened one).
        expected_boom_rad: expected Earth direction, boom (pot frame).
        expected_dish_rad: expected Earth direction, dish.
        centre_boom_rad: pattern centre, the expected boom angle on the 0.125 deg grid.
        centre_dish_rad: same for dish.
        points: the points in time order.
    """

    name: str
    expected_boom_rad: float
    expected_dish_rad: float
    centre_boom_rad: float
    centre_dish_rad: float
    points: tuple[PatternPoint, ...]

    @property
    def duration_s(self) -> float:
        """Total length: the sum of the dwells."""
        return sum(p.dwell_s for p in self.points)

    def slot_start_times_s(self, start_time_s: float = 0.0) -> tuple[float, ...]:
        """Start time of each point's slot."""
        starts = []
        t = start_time_s
        for point in self.points:
            starts.append(t)
            t += point.dwell_s
        return tuple(starts)

    def timed_commands(self, start_time_s: float = 0.0) -> tuple[TimedCommand, ...]:
        """All commands with their issue times, in time order."""
        timed = []
        for slot, (t0, point) in enumerate(zip(self.slot_start_times_s(start_time_s), self.points, strict=True)):
            for pc in point.commands:
                end = None if pc.nominal_duration_s is None else t0 + pc.offset_s + pc.nominal_duration_s
                timed.append(TimedCommand(t0 + pc.offset_s, slot, point.index, pc.command, end))
        return tuple(sorted(timed, key=lambda c: c.time_s))

    def nominal_slew_windows(self, start_time_s: float = 0.0) -> tuple[tuple[float, float], ...]:
        """(start, nominal end) of every slew with a known duration."""
        return tuple(
            (c.time_s, c.nominal_end_s) for c in self.timed_commands(start_time_s) if c.nominal_end_s is not None
        )

    def pointing_points(self) -> tuple[PatternPoint, ...]:
        """Points whose data go into the pointing calibration."""
        return tuple(p for p in self.points if p.for_pointing)

    def backlash_points(self) -> tuple[PatternPoint, ...]:
        """Points whose data go into the backlash determination."""
        return tuple(p for p in self.points if p.for_backlash)

    def commanded_angles_rad(self, point: PatternPoint) -> tuple[float, float]:
        """Absolute commanded (boom, dish) shaft angles of ``point`` (pot frame)."""
        return self.expected_boom_rad + point.boom_offset_rad, self.expected_dish_rad + point.dish_offset_rad


# ----------------------------------------------------------------- builders
def _multiple_of(value_rad: float, step_rad: float, name: str) -> int:
    ratio = value_rad / step_rad
    count = round(ratio)
    if not math.isfinite(ratio) or abs(ratio - count) > _GRID_TOL * max(1.0, abs(ratio)) or count <= 0:
        raise ConfigError(
            f"pattern: {name} = {value_rad / DEG!r} deg must be a positive multiple of {step_rad / DEG} deg"
        )
    return int(count)


def _check_rate(rate_rad_per_s: float) -> float:
    if rate_rad_per_s not in (SLEW_RATE_LOW_RAD_PER_S, SLEW_RATE_HIGH_RAD_PER_S):
        raise ConfigError(f"pattern: rate_rad_per_s {rate_rad_per_s!r} is neither 0.125 nor 1.0 deg/s")
    return rate_rad_per_s


def _check_dwell(dwell_s: float) -> float:
    if not (math.isfinite(dwell_s) and dwell_s > 0.0):
        raise ConfigError(f"pattern: dwell_s must be > 0, got {dwell_s!r}")
    return dwell_s


class _AxisPlanner:
    """Tracks one axis's commanded shaft angle (pot frame) while a pattern is built."""

    def __init__(self, axis: str, centre_rad: float) -> None:
        self.axis = axis
        self.centre_rad = centre_rad
        self.angle_rad: float | None = None
        self.last_direction = 0

    def _check_range(self, angle_rad: float, label: str) -> None:
        low, high = RANGE_RAD[self.axis]
        if not low <= angle_rad <= high:
            raise ConfigError(
                f"pattern point {label}: {self.axis} angle {angle_rad / DEG:.4f} deg outside "
                f"[{low / DEG:.4f}, {high / DEG:.4f}] deg"
            )

    def position(self, offset_rad: float, rate: float, label: str) -> tuple[ApsCommand, float | None]:
        target = self.centre_rad + offset_rad
        self._check_range(target, label)
        if self.angle_rad is None:
            duration = None
            self.last_direction = 0
        else:
            delta = target - self.angle_rad
            duration = (abs(delta) + ACTUATOR_BACKLASH_RAD) / rate
            if delta != 0.0:
                self.last_direction = 1 if delta > 0.0 else -1
        self.angle_rad = target
        return ApsCommand.position(self.axis, target, rate), duration

    def incremental(self, steps: int, direction: str, rate: float, label: str) -> tuple[ApsCommand, float]:
        assert self.angle_rad is not None
        sign = DIRECTION_SIGN[direction]
        reversal = self.last_direction != 0 and sign != self.last_direction
        total = steps + (REVERSAL_EXTRA_STEPS if reversal else 0)
        self.angle_rad += sign * steps * INCREMENTAL_STEP_RAD
        self._check_range(self.angle_rad, label)
        self.last_direction = sign
        return ApsCommand.incremental(self.axis, total, direction, rate), total * INCREMENTAL_STEP_RAD / rate


class _PatternBuilder:
    def __init__(self, expected_boom_rad: float, expected_dish_rad: float, dwell_s: float) -> None:
        for name, value in (("expected_boom_rad", expected_boom_rad), ("expected_dish_rad", expected_dish_rad)):
            if not math.isfinite(value):
                raise ConfigError(f"pattern: {name} must be finite, got {value!r}")
        self.expected = {"boom": float(expected_boom_rad), "dish": float(expected_dish_rad)}
        self.centre = {
            axis: round(value / POSITION_MODE_RESOLUTION_RAD) * POSITION_MODE_RESOLUTION_RAD
            for axis, value in self.expected.items()
        }
        self.axes = {axis: _AxisPlanner(axis, self.centre[axis]) for axis in ("boom", "dish")}
        self.dwell_s = _check_dwell(dwell_s)
        self.points: list[PatternPoint] = []

    def add(
        self,
        index: int,
        use: str,
        label: str,
        legs: dict[str, list[tuple[str, float, float]]],
        backlash_axis: str | None = None,
    ) -> None:
        """Add a point.  ``legs[axis]`` is a list of (kind, value, rate) run in order on that axis.

        kind ``"pos"``: value = offset from the centre (rad); kind ``"cw"``/
        ``"ccw"``: value = incremental step count (before reversal steps).
        """
        commands: list[PatternCommand] = []
        for axis, axis_legs in legs.items():
            planner = self.axes[axis]
            offset_s = 0.0
            for kind, value, rate in axis_legs:
                if kind == "pos":
                    cmd, duration = planner.position(value, rate, label)
                else:
                    cmd, duration = planner.incremental(int(value), kind, rate, label)
                commands.append(PatternCommand(offset_s, cmd, duration))
                offset_s += (duration or 0.0) + COMMAND_MARGIN_S
        commands.sort(key=lambda c: c.offset_s)
        sides = {axis: planner.last_direction for axis, planner in self.axes.items()}
        boom_rad, dish_rad = self.axes["boom"].angle_rad, self.axes["dish"].angle_rad
        # Every pattern's first point (the set-up's acquire) positions both axes.
        assert boom_rad is not None and dish_rad is not None
        point = PatternPoint(
            index=index,
            boom_offset_rad=float(boom_rad) - self.expected["boom"],
            dish_offset_rad=float(dish_rad) - self.expected["dish"],
            commands=tuple(commands),
            dwell_s=self.dwell_s,
            use=use,
            backlash_axis=backlash_axis,
            boom_side=sides["boom"],
            dish_side=sides["dish"],
            label=label,
        )
        _check_fits(point)
        self.points.append(point)

    def setup(self, preload_offset_rad: float) -> None:
        """Acquire (both axes to the centre), then preload to ``preload_offset_rad`` (Fig. 5 set-up).

        The preload sits below the first measurement point on both axes, so
        that point is approached clockwise with both backlash stages engaged.
        """
        high = SLEW_RATE_HIGH_RAD_PER_S
        both_to = {axis: [("pos", 0.0, high)] for axis in ("boom", "dish")}
        self.add(0, "setup", "acquire", both_to)
        preload = {axis: [("pos", preload_offset_rad, high)] for axis in ("boom", "dish")}
        self.add(0, "setup", "preload", preload)

    def build(self, name: str) -> CalibrationPattern:
        return CalibrationPattern(
            name=name,
            expected_boom_rad=self.expected["boom"],
            expected_dish_rad=self.expected["dish"],
            centre_boom_rad=self.centre["boom"],
            centre_dish_rad=self.centre["dish"],
            points=tuple(self.points),
        )


def _check_fits(point: PatternPoint) -> None:
    if point.commands_end_s > point.dwell_s:
        raise ConfigError(
            f"pattern point {point.label or point.index}: slews end at {point.commands_end_s:.1f} s, "
            f"after the dwell of {point.dwell_s:.1f} s"
        )


BOX_SLEWS: tuple[tuple[str, str], ...] = (
    ("boom", "cw"),
    ("dish", "cw"),
    ("boom", "ccw"),
    ("boom", "ccw"),
    ("dish", "ccw"),
    ("dish", "ccw"),
    ("boom", "cw"),
    ("boom", "cw"),
    ("dish", "cw"),
    ("boom", "ccw"),
)
"""The ten box slews of :func:`initial_box_pattern`, each of one half-size (Fig. 5, our path)."""


def initial_box_pattern(
    expected_boom_rad: float,
    expected_dish_rad: float,
    half_size_rad: float = INITIAL_HALF_SIZE_STEPS * INCREMENTAL_STEP_RAD,
    dwell_s: float = SLEW_CENTRE_SPACING_S,
    rate_rad_per_s: float = SLEW_RATE_LOW_RAD_PER_S,
    preload_rad: float = PRELOAD_RAD,
) -> CalibrationPattern:
    """The initial box pattern of Fig. 5 (see the module docstring for the design).

    Args:
        expected_boom_rad: expected Earth direction, boom angle (pot frame).
        expected_dish_rad: expected Earth direction, dish angle (pot frame).
        half_size_rad: box half-size, a multiple of 0.04 deg (default 18 steps).
        dwell_s: slot length per point (default 3 min).
        rate_rad_per_s: slew rate of the box slews and the centre approach.
        preload_rad: set-up excursion below the centre, a multiple of 0.125 deg.

    Raises:
        ConfigError: a size is off its grid, a rate is unknown, a point lies
            out of the actuator range, or a slot is too short for its slews.
    """
    steps = _multiple_of(half_size_rad, INCREMENTAL_STEP_RAD, "half_size_rad")
    preload = _multiple_of(preload_rad, POSITION_MODE_RESOLUTION_RAD, "preload_rad") * POSITION_MODE_RESOLUTION_RAD
    rate = _check_rate(rate_rad_per_s)
    builder = _PatternBuilder(expected_boom_rad, expected_dish_rad, dwell_s)
    builder.setup(-preload)
    builder.add(1, "pointing", "centre", {axis: [("pos", 0.0, rate)] for axis in ("boom", "dish")})
    for number, (axis, direction) in enumerate(BOX_SLEWS, start=2):
        planner = builder.axes[axis]
        reversal = planner.last_direction != DIRECTION_SIGN[direction]
        total = steps + (REVERSAL_EXTRA_STEPS if reversal else 0)
        label = f"{direction.upper()}I {total} {axis}"
        builder.add(number, "pointing", label, {axis: [(direction, steps, rate)]})
    return builder.build("initial_box")


def revised_backlash_pattern(
    expected_boom_rad: float,
    expected_dish_rad: float,
    half_size_rad: float = REVISED_HALF_SIZE_RAD,
    dwell_s: float = SLEW_CENTRE_SPACING_S,
    rate_rad_per_s: float = SLEW_RATE_LOW_RAD_PER_S,
    preload_rad: float = PRELOAD_RAD,
) -> CalibrationPattern:
    """The revised pattern of Figs. 6-7, positions 1..9 (see the module docstring).

    Args:
        expected_boom_rad: expected Earth direction, boom angle (pot frame).
        expected_dish_rad: expected Earth direction, dish angle (pot frame).
        half_size_rad: half-size, a multiple of 0.125 deg (default 0.75 deg).
        dwell_s: slot length per point (default 3 min).
        rate_rad_per_s: rate of the final approach to each point (resets run
            at the high rate).
        preload_rad: overshoot used to re-approach from below / above.

    Raises:
        ConfigError: as for :func:`initial_box_pattern`.
    """
    h = _multiple_of(half_size_rad, POSITION_MODE_RESOLUTION_RAD, "half_size_rad") * POSITION_MODE_RESOLUTION_RAD
    p = _multiple_of(preload_rad, POSITION_MODE_RESOLUTION_RAD, "preload_rad") * POSITION_MODE_RESOLUTION_RAD
    rate = _check_rate(rate_rad_per_s)
    fast = SLEW_RATE_HIGH_RAD_PER_S
    b = _PatternBuilder(expected_boom_rad, expected_dish_rad, dwell_s)
    b.setup(-h - p)

    def up_to(offset: float) -> list[tuple[str, float, float]]:
        """Approach ``offset`` clockwise: dip below it fast, come up slow."""
        return [("pos", offset - p, fast), ("pos", offset, rate)]

    def down_to(offset: float) -> list[tuple[str, float, float]]:
        """Approach ``offset`` counter-clockwise: overshoot above it fast, come down slow."""
        return [("pos", offset + p, fast), ("pos", offset, rate)]

    b.add(1, "pointing", "1", {"boom": [("pos", -h, rate)], "dish": [("pos", -h, rate)]})
    b.add(2, "pointing", "2", {"boom": [("pos", 0.0, rate)]})
    b.add(3, "pointing", "3", {"boom": [("pos", h, rate)]})
    b.add(4, "backlash", "4 boom ccw", {"boom": down_to(h), "dish": [("pos", 0.0, rate)]}, backlash_axis="boom")
    b.add(5, "pointing", "5 boom cw", {"boom": up_to(h)}, backlash_axis="boom")
    b.add(6, "backlash", "6 dish ccw", {"boom": up_to(0.0), "dish": down_to(h)}, backlash_axis="dish")
    b.add(7, "pointing", "7 dish cw", {"dish": up_to(h)}, backlash_axis="dish")
    b.add(8, "pointing", "8", {"boom": up_to(-h)})
    b.add(9, "pointing", "9", {"boom": [("pos", 0.0, rate)], "dish": up_to(0.0)})
    return b.build("revised_backlash")


def shortened(pattern: CalibrationPattern, n_points: int = 3, dwell_s: float = 40.0) -> CalibrationPattern:
    """A short variant for tests: the set-up slots plus the first ``n_points`` points, short dwell.

    Raises:
        ConfigError: ``n_points`` < 1, or a slot becomes too short for its slews.
    """
    if n_points < 1:
        raise ConfigError(f"shortened: n_points must be >= 1, got {n_points!r}")
    dwell = _check_dwell(dwell_s)
    kept: list[PatternPoint] = []
    measured = 0
    for point in pattern.points:
        if point.use != "setup":
            if measured == n_points:
                break
            measured += 1
        short = replace(point, dwell_s=dwell)
        _check_fits(short)
        kept.append(short)
    return replace(pattern, name=f"{pattern.name}_short", points=tuple(kept))


__all__ = [
    "BOX_SLEWS",
    "COMMAND_MARGIN_S",
    "CalibrationPattern",
    "INITIAL_HALF_SIZE_STEPS",
    "PRELOAD_RAD",
    "PatternCommand",
    "PatternPoint",
    "REVISED_HALF_SIZE_RAD",
    "TimedCommand",
    "USES",
    "initial_box_pattern",
    "revised_backlash_pattern",
    "shortened",
]
