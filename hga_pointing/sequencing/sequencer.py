"""The calibration sequencer: what the ground commands, and when (Section IV).

A state machine driven by sim time and the gimbal telemetry, pure Python:
the calibration node feeds it from topics and sends its commands through the
Slew action; the offline campaign feeds it from the emulators directly.

Per calibration of the schedule (Table A1):

1. WAITING until the calibration window opens (asks the clock to jump over
   the cruise when it is far ahead);
2. SETUP: the ground predicts the Earth direction in boom/dish for the
   calibration's solution (primary before the flip-flop, secondary after),
   compensated with the current estimate (Fig. 9) unless the flip-flop
   policy threw the compensation out, and slews both axes there in Position
   Mode at the high rate (this is the flip-flop itself for calibration 8);
3. PATTERN: the commands of the pattern (initial box, Fig. 5, or revised,
   Figs. 6-7) at their times on 3-minute centres; a command waits while its
   axis is still slewing;
4. REDUCING: the pattern is over; the estimator finishes the calibration.

A refused command (range, busy, ...) marks its point degraded and the
sequence goes on.
"""

from __future__ import annotations

import enum
import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from hga_pointing.config import SECONDS_PER_DAY, Calibration, Pattern, Schedule
from hga_pointing.constants import POSITION_MODE_RESOLUTION_RAD, SLEW_RATE_HIGH_RAD_PER_S
from hga_pointing.estimation.compensation import compensated_angles
from hga_pointing.model.actuator import ApsCommand
from hga_pointing.model.frames import HgaMounting
from hga_pointing.model.pointing import Solution, direction_in_n, in_range, nominal_solutions
from hga_pointing.records import GimbalRecord, NavRecord, StatusRecord
from hga_pointing.sequencing.patterns import (
    CalibrationPattern,
    PatternPoint,
    TimedCommand,
    initial_box_pattern,
    revised_backlash_pattern,
    shortened,
)


class Phase(enum.IntEnum):
    """Sequencer phases; values equal hga_msgs/CalibrationStatus PHASE_*."""

    IDLE = 0
    WAITING = 1
    SETUP = 2
    PATTERN = 3
    REDUCING = 4
    DONE = 5
    PAUSED = 6
    DEGRADED = 7


@dataclass(frozen=True)
class SequencerConfig:
    """Operational settings.

    Attributes:
        lead_s: the clock is asked to jump to this long before a window opens.
        jump_threshold_s: jump only when the window is further ahead than this.
        gap_s: time between two calibrations on the same day (7 and 8).
        shortened_points: if set, a shortened pattern with this many points (tests).
        shortened_dwell_s: dwell of a shortened pattern's points.
    """

    lead_s: float = 120.0
    jump_threshold_s: float = 600.0
    gap_s: float = 60.0
    shortened_points: int | None = None
    shortened_dwell_s: float = 60.0


@dataclass(frozen=True)
class CalibrationPlan:
    """What the ground decided when a calibration started (published, recorded).

    Angles are in the telemetry (pot) frame.
    """

    number: int
    index: int
    total: int
    day_from_launch: float
    solution: Solution
    pattern: str
    start_time_s: float
    expected_boom_rad: float
    expected_dish_rad: float
    compensated: bool


@dataclass(frozen=True)
class IssueCommand:
    command: ApsCommand
    point_index: int
    slot: int


@dataclass(frozen=True)
class RequestJump:
    days_from_launch: float


@dataclass(frozen=True)
class CalibrationStarted:
    plan: CalibrationPlan


@dataclass(frozen=True)
class PatternStarted:
    plan: CalibrationPlan
    start_time_s: float


@dataclass(frozen=True)
class CalibrationFinished:
    plan: CalibrationPlan
    degraded_points: tuple[int, ...]


Action = IssueCommand | RequestJump | CalibrationStarted | PatternStarted | CalibrationFinished


def build_pattern(pattern: str, expected_boom_rad: float, expected_dish_rad: float,
                  config: SequencerConfig | None = None) -> CalibrationPattern:
    """The pattern a calibration flies around the expected Earth direction."""
    conf = config or SequencerConfig()
    if pattern == Pattern.INITIAL_BOX.value:
        built = initial_box_pattern(expected_boom_rad, expected_dish_rad)
    elif pattern == Pattern.REVISED_BACKLASH.value:
        built = revised_backlash_pattern(expected_boom_rad, expected_dish_rad)
    else:
        raise ValueError(f"unknown pattern {pattern!r}")
    if conf.shortened_points is not None:
        built = shortened(built, conf.shortened_points, conf.shortened_dwell_s)
    return built


def pattern_points(pattern: str, config: SequencerConfig | None = None) -> dict[int, PatternPoint]:
    """Point index -> point (use, approach sides, backlash axis) of a pattern.

    These do not depend on the expected direction, so a bag reduction can
    rebuild them from the pattern name alone.
    """
    built = build_pattern(pattern, 1.0, 0.5, config)
    return {p.index: p for p in built.points if p.index > 0}


def expected_direction(
    mounting: HgaMounting, nav: NavRecord, solution: Solution, estimate: NDArray[np.float64] | None,
    backlash_boom_rad: float = 0.0, backlash_dish_rad: float = 0.0,
) -> tuple[float, float, bool]:
    """Boom/dish (pot frame) that point the boresight at Earth, per the ground's knowledge.

    With an estimate, the compensated angles of Fig. 9; the pointing points are
    approached clockwise, so the antenna lags the shaft by half the estimated
    external backlash, which is added back.  Without one, the nominal angles.
    """
    if estimate is not None:
        angles = compensated_angles(estimate, mounting, nav.earth_unit_a_array, nav.beta_s_rad, solution)
        return angles.boom_rad + 0.5 * backlash_boom_rad, angles.dish_rad + 0.5 * backlash_dish_rad, True
    primary, secondary = nominal_solutions(direction_in_n(mounting, nav.earth_unit_a_array))
    angles = primary if solution is Solution.PRIMARY else secondary
    return angles.boom_rad, angles.dish_rad, False


def _grid(angle_rad: float) -> float:
    return round(angle_rad / POSITION_MODE_RESOLUTION_RAD) * POSITION_MODE_RESOLUTION_RAD


@dataclass
class _Slot:
    starts_s: tuple[float, ...]
    points: tuple[PatternPoint, ...]

    def index_at(self, time_s: float) -> tuple[int, int]:
        """(slot, point index) at a time; slot -1 before the first."""
        slot = -1
        for k, start in enumerate(self.starts_s):
            if time_s >= start:
                slot = k
        return slot, (self.points[slot].index if slot >= 0 else 0)


@dataclass
class CalibrationSequencer:
    """The state machine (see the module docstring).

    Args:
        schedule: the calibrations to run, in order.
        mounting: HGA clock/cone, for the expected direction.
        config: operational settings.
        compensation_reset_at_flip_flop: True when the flip-flop policy throws
            out the primary-solution compensation (the first secondary
            calibration starts from the nominal angles).
    """

    schedule: Schedule
    mounting: HgaMounting
    config: SequencerConfig = field(default_factory=SequencerConfig)
    compensation_reset_at_flip_flop: bool = True
    index: int = 0
    phase: Phase = Phase.WAITING
    plan: CalibrationPlan | None = None
    pattern: CalibrationPattern | None = None
    pattern_start_s: float | None = None
    degraded: list[int] = field(default_factory=list)
    message: str = ""
    _pending: deque[TimedCommand] = field(default_factory=deque)
    _in_flight: dict[str, float] = field(default_factory=dict)
    _slots: _Slot | None = None
    _jump_requested_for: int = -1
    _previous_end_s: float = 0.0
    _last_solution: Solution | None = None

    @property
    def calibrations(self) -> tuple[Calibration, ...]:
        return self.schedule.calibrations

    @property
    def current(self) -> Calibration | None:
        return self.calibrations[self.index] if self.index < len(self.calibrations) else None

    def window_start_s(self, index: int) -> float:
        """When calibration ``index`` may start: its day, or right after the previous one."""
        cal = self.calibrations[index]
        return max(cal.time_from_launch_s, self._previous_end_s + self.config.gap_s if index > 0 else 0.0)

    def point_index(self, time_s: float) -> int:
        """The pattern point being flown at ``time_s`` (0 during set-up)."""
        if self._slots is None or self.phase is not Phase.PATTERN:
            return 0
        return self._slots.index_at(time_s)[1]

    @property
    def points_total(self) -> int:
        if self.pattern is None:
            return 0
        return sum(1 for p in self.pattern.points if p.index > 0)

    def axis_busy(self, axis: str) -> bool:
        return axis in self._in_flight

    # --- inputs ---------------------------------------------------------------
    def command_finished(self, axis: str, success: bool, reason: str = "") -> None:
        """The APS reported the end of a slew on ``axis`` (or refused it)."""
        self._in_flight.pop(axis, None)
        if not success:
            point = self.point_index(self._last_time_s)
            if point not in self.degraded:
                self.degraded.append(point)
            self.message = f"command refused on {axis}: {reason}; point {point} degraded"

    _last_time_s: float = 0.0

    def tick(self, time_s: float, nav: NavRecord | None, gimbal: GimbalRecord | None,
             estimate: NDArray[np.float64] | None, backlash_rad: tuple[float, float] = (0.0, 0.0)) -> list[Action]:
        """Advance the state machine to ``time_s``; return what to do now.

        Args:
            time_s: sim time.
            nav: the latest navigation product (needed to start a calibration).
            gimbal: the latest gimbal telemetry (None: not yet received).
            estimate: the ground's current estimate of z (None before any).
            backlash_rad: estimated external backlash (boom, dish).
        """
        self._last_time_s = time_s
        actions: list[Action] = []
        cal = self.current
        if cal is None:
            self.phase = Phase.DONE
            self.message = "schedule complete"
            return actions
        if self.phase is Phase.WAITING:
            start = self.window_start_s(self.index)
            if time_s + self.config.jump_threshold_s < start and self._jump_requested_for != self.index:
                self._jump_requested_for = self.index
                actions.append(RequestJump((start - self.config.lead_s) / SECONDS_PER_DAY))
            if time_s < start:
                self.message = f"waiting for calibration {cal.number} (day {cal.day_from_launch:g})"
                return actions
            if nav is None or abs(nav.time_s - time_s) > 60.0:
                self.message = "waiting for navigation (/ground/navigation)"
                return actions
            if gimbal is None:
                self.message = "waiting for gimbal telemetry (/spacecraft/aps/telemetry)"
                return actions
            actions.extend(self._start(cal, time_s, nav, estimate, backlash_rad))
            return actions
        if self.phase is Phase.SETUP:
            if not self._in_flight and gimbal is not None and not gimbal.moving:
                assert self.plan is not None
                self.pattern = build_pattern(self.plan.pattern, self.plan.expected_boom_rad,
                                             self.plan.expected_dish_rad, self.config)
                self.pattern_start_s = float(math.ceil(time_s))
                self._pending = deque(self.pattern.timed_commands(self.pattern_start_s))
                self._slots = _Slot(self.pattern.slot_start_times_s(self.pattern_start_s), self.pattern.points)
                self.phase = Phase.PATTERN
                self.message = f"pattern {self.plan.pattern} started"
                actions.append(PatternStarted(self.plan, self.pattern_start_s))
            return actions
        if self.phase is Phase.PATTERN:
            actions.extend(self._issue_due(time_s))
            assert self.pattern is not None and self.pattern_start_s is not None and self.plan is not None
            end = self.pattern_start_s + self.pattern.duration_s
            if time_s >= end and not self._pending and not self._in_flight:
                self.phase = Phase.REDUCING
                self._previous_end_s = time_s
                actions.append(CalibrationFinished(self.plan, tuple(self.degraded)))
            return actions
        if self.phase is Phase.REDUCING:
            # The estimator finished synchronously on CalibrationFinished.
            self.index += 1
            self.phase = Phase.WAITING
            self.plan = None
            self.pattern = None
            self._slots = None
            self.degraded = []
            if self.current is None:
                self.phase = Phase.DONE
                self.message = "schedule complete"
            return actions
        return actions

    def _start(self, cal: Calibration, time_s: float, nav: NavRecord, estimate: NDArray[np.float64] | None,
               backlash_rad: tuple[float, float]) -> list[Action]:
        flipped = self._last_solution is not None and cal.solution is not self._last_solution
        use_estimate = None if (flipped and self.compensation_reset_at_flip_flop) else estimate
        boom, dish, compensated = expected_direction(self.mounting, nav, cal.solution, use_estimate, *backlash_rad)
        self._last_solution = cal.solution
        self.plan = CalibrationPlan(
            number=cal.number, index=self.index + 1, total=len(self.calibrations),
            day_from_launch=cal.day_from_launch, solution=cal.solution, pattern=cal.pattern.value,
            start_time_s=time_s, expected_boom_rad=boom, expected_dish_rad=dish, compensated=compensated,
        )
        actions: list[Action] = [CalibrationStarted(self.plan)]
        if not in_range(boom, dish):
            self.message = (f"calibration {cal.number}: expected direction boom {math.degrees(boom):.2f} deg, "
                            f"dish {math.degrees(dish):.2f} deg is outside the actuator ranges; skipped")
            self.degraded = [0]
            self.phase = Phase.REDUCING
            self._previous_end_s = time_s
            actions.append(CalibrationFinished(self.plan, (0,)))
            return actions
        self.phase = Phase.SETUP
        self.message = f"calibration {cal.number}: slewing to the expected Earth direction"
        for axis, target in (("boom", _grid(boom)), ("dish", _grid(dish))):
            cmd = ApsCommand.position(axis, target, SLEW_RATE_HIGH_RAD_PER_S)
            self._in_flight[axis] = time_s
            actions.append(IssueCommand(cmd, 0, -1))
        return actions

    def _issue_due(self, time_s: float) -> list[Action]:
        actions: list[Action] = []
        held: list[TimedCommand] = []
        while self._pending and self._pending[0].time_s <= time_s:
            timed = self._pending.popleft()
            axis = timed.command.axis
            if axis in self._in_flight or any(h.command.axis == axis for h in held):
                held.append(timed)
                continue
            self._in_flight[axis] = time_s
            actions.append(IssueCommand(timed.command, timed.point_index, timed.slot))
        for timed in reversed(held):
            self._pending.appendleft(timed)
        return actions

    def status(self, time_s: float, sequence: int, samples_accepted: int = 0, samples_rejected: int = 0) -> StatusRecord:
        """The status at ``time_s`` (what the calibration node publishes)."""
        plan = self.plan
        current = self.current
        return StatusRecord(
            time_s=time_s, sequence=sequence, phase=int(self.phase),
            calibration_number=plan.number if plan else (current.number if current else 0),
            calibration_index=plan.index if plan else min(self.index + 1, len(self.calibrations)),
            calibrations_total=len(self.calibrations), point_index=self.point_index(time_s),
            points_total=self.points_total, samples_accepted=samples_accepted, samples_rejected=samples_rejected,
            degraded_points=len(self.degraded), message=self.message,
        )

    # --- persistence -----------------------------------------------------------
    def to_state_dict(self) -> dict:
        """JSON-able state, so a restarted node continues the schedule."""
        return {
            "index": self.index, "phase": int(self.phase), "degraded": list(self.degraded),
            "previous_end_s": self._previous_end_s,
            "last_solution": None if self._last_solution is None else self._last_solution.value,
            "plan": None if self.plan is None else {
                "number": self.plan.number, "index": self.plan.index, "total": self.plan.total,
                "day_from_launch": self.plan.day_from_launch, "solution": self.plan.solution.value,
                "pattern": self.plan.pattern, "start_time_s": self.plan.start_time_s,
                "expected_boom_rad": self.plan.expected_boom_rad, "expected_dish_rad": self.plan.expected_dish_rad,
                "compensated": self.plan.compensated,
            },
            "pattern_start_s": self.pattern_start_s,
        }

    def restore(self, state: dict, time_s: float) -> None:
        """Continue from a state saved at ``time_s``.  A pattern in progress
        resumes with the first command not yet issued at the save (those due
        at or before it went out then and are not issued again); commands
        that fell due while the node was down go out, late, at the next tick."""
        self.index = int(state["index"])
        self._previous_end_s = float(state["previous_end_s"])
        self._last_solution = None if state["last_solution"] is None else Solution(state["last_solution"])
        self.degraded = [int(p) for p in state["degraded"]]
        plan = state["plan"]
        self.phase = Phase(int(state["phase"]))
        if plan is None or self.phase in (Phase.WAITING, Phase.DONE):
            self.phase = Phase.WAITING if self.current is not None else Phase.DONE
            self.plan = None
            return
        self.plan = CalibrationPlan(
            number=int(plan["number"]), index=int(plan["index"]), total=int(plan["total"]),
            day_from_launch=float(plan["day_from_launch"]), solution=Solution(plan["solution"]),
            pattern=str(plan["pattern"]), start_time_s=float(plan["start_time_s"]),
            expected_boom_rad=float(plan["expected_boom_rad"]), expected_dish_rad=float(plan["expected_dish_rad"]),
            compensated=bool(plan["compensated"]),
        )
        if self.phase is Phase.SETUP or state["pattern_start_s"] is None:
            # Start the calibration again: the set-up slews re-establish a
            # known backlash state.
            self.phase = Phase.WAITING
            self.plan = None
            return
        self.pattern = build_pattern(self.plan.pattern, self.plan.expected_boom_rad, self.plan.expected_dish_rad,
                                     self.config)
        self.pattern_start_s = float(state["pattern_start_s"])
        self._slots = _Slot(self.pattern.slot_start_times_s(self.pattern_start_s), self.pattern.points)
        self._pending = deque(c for c in self.pattern.timed_commands(self.pattern_start_s) if c.time_s > time_s)
        self.phase = Phase.PATTERN if self.phase is not Phase.REDUCING else Phase.REDUCING
