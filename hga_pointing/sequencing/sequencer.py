"""The calibration sequencer: what the ground commands, and when (Section IV).

:class:`CalibrationSequencer` is a pure-Python state machine driven by sim time and the gimbal telemetry:
the calibration node feeds it from topics and sends its commands through the Slew action; the offline
campaign feeds it from the emulators directly.  Per calibration of the schedule (Table A1) it goes
WAITING -> SETUP (slews to the predicted Earth direction, compensated with the current estimate, Fig. 9)
-> PATTERN (the initial box, Fig. 5, or the revised pattern, Figs. 6-7, on 3-minute centres) -> REDUCING.
A refused command degrades its point and the sequence goes on.  Link loss, APS restarts, an unavailable
APS, lost goal results and a restart of the calibration node cost points, never shift the pattern
(README, "Reliability: bad input and faults"): the tick watches for them and recovers through
:mod:`hga_pointing.sequencing.recovery`; the state a restarted node continues from is saved and
restored by :mod:`hga_pointing.sequencing.sequencer_state` (:meth:`CalibrationSequencer.restore`).

Design notes: docs/design.md, "sequencing/sequencer.py: phases".
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hga_pointing.config import AcquisitionSettings, Calibration, Schedule
from hga_pointing.constants import SECONDS_PER_DAY, SLEW_RATE_HIGH_RAD_PER_S
from hga_pointing.model.actuator import ApsCommand
from hga_pointing.model.frames import HgaMounting
from hga_pointing.model.pointing import Solution, in_range
from hga_pointing.records import GimbalRecord, NavRecord, StatusRecord
from hga_pointing.sequencing import sequencer_state
from hga_pointing.sequencing.acquisition import (
    AcquisitionSearch,
    Probe,
    check_settings,
    main_lobe_threshold_dbm,
    mean_level_dbm,
    on_position_grid,
)
from hga_pointing.sequencing.actions import (
    AcquisitionFinished,
    Action,
    CalibrationFinished,
    CalibrationPlan,
    CalibrationStarted,
    IssueCommand,
    Notice,
    PatternStarted,
    Phase,
    RequestJump,
    SequencerConfig,
)
from hga_pointing.sequencing.legs import _axis_angle, flown_direction, plan_pattern, slew_bound_s
from hga_pointing.sequencing.link import LinkWatch
from hga_pointing.sequencing.patterns import CalibrationPattern, TimedCommand
from hga_pointing.sequencing.recovery import (
    GOAL_RESULT_GRACE_S,
    _Flight,
    _Recovery,
    disrupt,
    mark_paused,
    recover,
    release_stale_goals,
    retry_setup,
    watch_actuator,
    watch_link,
)
from hga_pointing.sequencing.slots import _Slot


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
        acquisition: the Earth acquisition settings (None: never search); the
            search also needs the predicted level (:meth:`expect_level`).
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
    link: LinkWatch | None = None
    skipped_commands: int = 0
    actuator_restarts: int = 0
    recoveries: int = 0
    _pending: deque[TimedCommand] = field(default_factory=deque)
    _in_flight: dict[str, _Flight] = field(default_factory=dict)
    _slots: _Slot | None = None
    _jump_requested_for: int = -1
    _previous_end_s: float = 0.0
    _last_solution: Solution | None = None
    _last_time_s: float = 0.0
    _gimbal: GimbalRecord | None = None
    _last_gimbal_key: tuple[int, float] | None = None
    _last_issue_s: float = -math.inf
    _paused_from: Phase | None = None
    _pause_needs_recovery: bool = False
    _setup_retry_since_s: float | None = None
    _recovery: _Recovery | None = None
    acquisition: AcquisitionSettings | None = None
    _level: tuple[float, float] | None = None
    _judged: bool = False
    _setup_levels: list[tuple[float, float]] = field(default_factory=list)
    _search: AcquisitionSearch | None = None
    _search_issued_s: float = -math.inf

    def __post_init__(self) -> None:
        if self.link is None:
            self.link = LinkWatch(self.config.link_timeout_s, self.config.link_min_wall_s)
        if self.acquisition is not None:
            check_settings(self.acquisition)

    @property
    def calibrations(self) -> tuple[Calibration, ...]:
        return self.schedule.calibrations

    @property
    def current(self) -> Calibration | None:
        return self.calibrations[self.index] if self.index < len(self.calibrations) else None

    @property
    def previous_end_s(self) -> float:
        """When the last calibration's pattern ended (its CalibrationFinished), s."""
        return self._previous_end_s

    @property
    def recovering(self) -> bool:
        """True while a disrupted pattern is being re-established (status phase SETUP)."""
        rec = self._recovery
        return self.phase is Phase.PATTERN and rec is not None and (rec.needed or rec.planned)

    @property
    def reported_phase(self) -> Phase:
        """The phase the status reports: SETUP while recovering, else :attr:`phase`."""
        return Phase.SETUP if self.recovering else self.phase

    def window_start_s(self, index: int) -> float:
        """When calibration ``index`` may start: its day, or right after the previous one."""
        cal = self.calibrations[index]
        return max(cal.time_from_launch_s, self._previous_end_s + self.config.gap_s if index > 0 else 0.0)

    def point_index(self, time_s: float) -> int:
        """The pattern point being flown at ``time_s`` (0 during set-up and recovery)."""
        if self._slots is None or self.phase is not Phase.PATTERN or self.recovering:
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
            if self.recovering:
                # The recovery's slots are degraded already; its next leg or plan goes on.
                self.message = f"recovery command refused on {axis}: {reason}"
                return
            point = self.point_index(self._last_time_s)
            self._degrade([point])
            self.message = f"command refused on {axis}: {reason}; point {point} degraded"

    def state_marker(self) -> tuple[Any, ...]:
        """Changes whenever :meth:`to_state_dict` would save something new (the node saves then)."""
        return sequencer_state.state_marker(self)

    def expect_level(self, level_dbm: float, sigma_db: float) -> None:
        """The current calibration's predicted boresight level (its prior z11) and 1-sigma, dBm and dB."""
        self._level = (float(level_dbm), float(sigma_db))

    def note_agc(self, time_s: float, level_dbm: float) -> None:
        """A usable X-band AGC level stamped ``time_s``, fed in stamp order before the tick that follows it
        (the ground loop): what the acquisition judges the set-up point and the search's probes on."""
        if self.phase is Phase.ACQUIRING and self._search is not None:
            self._search.note(time_s, level_dbm)
        elif self.phase is Phase.PATTERN and not self._judged:
            self._setup_levels.append((float(time_s), float(level_dbm)))

    @property
    def search(self) -> AcquisitionSearch | None:
        """The Earth acquisition search in progress, if any."""
        return self._search if self.phase is Phase.ACQUIRING or (
            self.phase is Phase.PAUSED and self._paused_from is Phase.ACQUIRING) else None

    def note_link_sample(self, stream: str, time_s: float, wall_s: float | None = None) -> None:
        """A sample of a link stream (APS telemetry, X-band AGC) arrived (live node only)."""
        assert self.link is not None
        self.link.note(stream, time_s, wall_s)

    def tick(self, time_s: float, nav: NavRecord | None, gimbal: GimbalRecord | None,
             estimate: NDArray[np.float64] | None, backlash_rad: tuple[float, float] = (0.0, 0.0), *,
             wall_s: float | None = None, lagging: bool = False, actuator_ready: bool = True) -> list[Action]:
        """Advance the state machine to ``time_s``; return what to do now.

        Args:
            time_s: sim time.
            nav: the latest navigation product (needed to start a calibration).
            gimbal: the latest gimbal telemetry (None: not yet received).
            estimate: the ground's current estimate of z (None before any).
            backlash_rad: estimated external backlash (boom, dish).
            wall_s: wall time of the tick (live node: the link watch's wall guard).
            lagging: the tick is delivered while the node catches up with the clock.
            actuator_ready: whether the APS Slew action server is available.
        """
        self._last_time_s = time_s
        self._gimbal = gimbal
        actions: list[Action] = []
        cal = self.current
        if cal is None:
            self.phase = Phase.DONE
            self.message = "schedule complete"
            return actions
        actions.extend(watch_actuator(self, time_s, gimbal))
        actions.extend(release_stale_goals(self._in_flight, gimbal))
        actions.extend(watch_link(self, time_s, wall_s, lagging))
        if self.phase is Phase.PAUSED:
            mark_paused(self, time_s)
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
            if not actuator_ready:
                self.message = "waiting for the APS Slew action server (/spacecraft/aps/slew)"
                return actions
            actions.extend(self._start(cal, time_s, nav, estimate, backlash_rad))
            return actions
        if self.phase is Phase.SETUP:
            if self._setup_retry_since_s is not None:
                actions.extend(retry_setup(self, time_s, gimbal, actuator_ready))
                return actions
            if not self._in_flight and gimbal is not None and not gimbal.moving:
                assert self.plan is not None
                self.pattern = plan_pattern(self.plan, self.config)
                self.pattern_start_s = float(math.ceil(time_s))
                self._pending = deque(self.pattern.timed_commands(self.pattern_start_s))
                self._slots = _Slot(self.pattern.slot_start_times_s(self.pattern_start_s), self.pattern.points)
                self.phase = Phase.PATTERN
                self.message = f"pattern {self.plan.pattern} started"
                actions.append(PatternStarted(self.plan, self.pattern_start_s))
            return actions
        if self.phase is Phase.ACQUIRING:
            actions.extend(self._acquire(time_s, gimbal))
            return actions
        if self.phase is Phase.PATTERN:
            if not self._judged and self._judge_due(time_s):
                actions.extend(self._judge_setup_point(time_s))
                if self.phase is not Phase.PATTERN:
                    return actions
            if not actuator_ready and self._recovery is None and self._due(time_s):
                disrupt(self, time_s, "APS Slew action server not available", needed=True)
            if self._recovery is not None:
                actions.extend(recover(self, time_s, gimbal, actuator_ready))
            if self._recovery is None:
                actions.extend(self._issue_due(time_s, self._pending, "pattern"))
            assert self.pattern is not None and self.pattern_start_s is not None and self.plan is not None
            end = self.pattern_start_s + self.pattern.duration_s
            if time_s >= end and not self._pending and not self._in_flight and self._recovery is None:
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
            self._pending = deque()
            self._recovery = None
            self.degraded = []
            self._level = None
            self._search = None
            self._setup_levels = []
            if self.current is None:
                self.phase = Phase.DONE
                self.message = "schedule complete"
            return actions
        return actions

    def _start(self, cal: Calibration, time_s: float, nav: NavRecord, estimate: NDArray[np.float64] | None,
               backlash_rad: tuple[float, float]) -> list[Action]:
        boom, dish, compensated = flown_direction(self.mounting, nav, cal.solution, self._last_solution, estimate,
                                                  backlash_rad, self.compensation_reset_at_flip_flop)
        self._last_solution = cal.solution
        self.plan = CalibrationPlan(
            number=cal.number, index=self.index + 1, total=len(self.calibrations),
            day_from_launch=cal.day_from_launch, solution=cal.solution, pattern=cal.pattern.value,
            start_time_s=time_s, expected_boom_rad=boom, expected_dish_rad=dish, compensated=compensated,
            half_size_rad=cal.half_size_rad,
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
        self._judged = self.acquisition is None or not self.acquisition.enabled
        self._setup_levels = []
        self._search = None
        self.message = f"calibration {cal.number}: slewing to the expected Earth direction"
        actions.extend(self._setup_commands(time_s))
        return actions

    # --- Earth acquisition (hga_pointing.sequencing.acquisition) ----------------------------
    def _judge_due(self, time_s: float) -> bool:
        """The acquire slot (the pattern's first, at the expected direction) is over."""
        slots = self._slots
        if slots is None or len(slots.starts_s) < 2 or slots.points[0].use != "setup":
            self._judged = True
            return False
        return time_s >= slots.starts_s[1]

    def _judge_setup_point(self, time_s: float) -> list[Action]:
        """Judge the set-up point from the acquire slot's samples; search when it is not in the main lobe."""
        self._judged = True
        settings, level, plan, slots = self.acquisition, self._level, self.plan, self._slots
        levels = [v for t, v in self._setup_levels
                  if slots is not None and self.pattern_start_s is not None and settings is not None
                  and self.pattern_start_s + settings.settle_s < t < slots.starts_s[1]]
        self._setup_levels = []
        if settings is None or level is None or plan is None or self._recovery is not None:
            return []
        mean = mean_level_dbm(levels)
        threshold = main_lobe_threshold_dbm(settings, *level)
        if not math.isfinite(mean) or mean >= threshold:
            return []
        setup = Probe(on_position_grid(plan.expected_boom_rad), on_position_grid(plan.expected_dish_rad), mean,
                      sum(1 for v in levels if math.isfinite(v)), "setup", False)
        self._search = AcquisitionSearch(settings, plan.number, plan.expected_boom_rad, plan.expected_dish_rad,
                                         level[0], level[1], time_s, setup)
        self.phase = Phase.ACQUIRING
        self.pattern = None
        self.pattern_start_s = None
        self._slots = None
        self._pending = deque()
        self.degraded = []
        self.message = (f"calibration {plan.number}: no main lobe at the expected direction (mean {mean:.2f} dBm "
                        f"over {setup.samples} samples, threshold {threshold:.2f} dBm): acquisition search of "
                        f"{self._search.lattice_size} probes, step {math.degrees(settings.step_rad):g} deg, "
                        f"extent +-{math.degrees(settings.extent_rad):g} deg")
        return [Notice(self.message)]

    def _acquire(self, time_s: float, gimbal: GimbalRecord | None) -> list[Action]:
        """One tick of the search: fly a probe, wait for the antenna, dwell, judge."""
        search = self._search
        assert search is not None and self.plan is not None
        if self._in_flight or gimbal is None:
            self.message = search.describe()
            return []
        if search.target is None:
            target = search.next_target()
            if target is None:
                return self._end_search(time_s)
            self._search_issued_s = time_s
            self.message = search.describe()
            return [self._issue(ApsCommand.position(axis, angle, SLEW_RATE_HIGH_RAD_PER_S), 0, -1, "acquisition",
                                time_s) for axis, angle in zip(("boom", "dish"), target, strict=True)]
        if gimbal.moving or gimbal.time_s < self._search_issued_s:
            return []
        if search.arrived_s is None:
            search.arrive(time_s)
            return []
        if not search.ready(time_s):
            return []
        probe = search.conclude(time_s)
        level = "no samples" if not math.isfinite(probe.level_dbm) else f"{probe.level_dbm:.2f} dBm"
        actions: list[Action] = [Notice(f"acquisition {probe.stage} probe at boom {math.degrees(probe.boom_rad):.3f} "
                                        f"deg, dish {math.degrees(probe.dish_rad):.3f} deg: {level}"
                                        f"{', main lobe' if probe.in_main_lobe else ''}", warning=False)]
        if search.done:
            actions.extend(self._end_search(time_s))
        return actions

    def _end_search(self, time_s: float) -> list[Action]:
        """The search is over: the pattern is set up at the re-centred (or the expected) direction."""
        search = self._search
        assert search is not None and search.result is not None and self.plan is not None
        result = search.result
        if result.found:
            self.plan = dataclasses.replace(self.plan, expected_boom_rad=result.centre_boom_rad,
                                            expected_dish_rad=result.centre_dish_rad)
        self._search = None
        self.phase = Phase.SETUP
        self.message = result.summary()
        return [AcquisitionFinished(result), Notice(self.message, warning=not result.found),
                *self._setup_commands(time_s)]

    def _setup_commands(self, time_s: float) -> list[Action]:
        """The set-up slews: both axes to the expected direction at the high rate."""
        assert self.plan is not None
        actions: list[Action] = []
        targets = {"boom": on_position_grid(self.plan.expected_boom_rad),
                   "dish": on_position_grid(self.plan.expected_dish_rad)}
        for axis, target in targets.items():
            cmd = ApsCommand.position(axis, target, SLEW_RATE_HIGH_RAD_PER_S)
            actions.append(self._issue(cmd, 0, -1, "setup", time_s))
        return actions

    def _issue(self, command: ApsCommand, point_index: int, slot: int, purpose: str, time_s: float) -> IssueCommand:
        angle = _axis_angle(self._gimbal, command.axis) if self._gimbal is not None else None
        deadline = time_s + slew_bound_s(command, angle) + GOAL_RESULT_GRACE_S
        self._in_flight[command.axis] = _Flight(time_s, deadline)
        self._last_issue_s = time_s
        return IssueCommand(command, point_index, slot, purpose)

    def _due(self, time_s: float) -> bool:
        return bool(self._pending) and self._pending[0].time_s <= time_s

    def _issue_due(self, time_s: float, queue: deque[TimedCommand], purpose: str) -> list[Action]:
        actions: list[Action] = []
        held: list[TimedCommand] = []
        while queue and queue[0].time_s <= time_s:
            timed = queue.popleft()
            axis = timed.command.axis
            if axis in self._in_flight or any(h.command.axis == axis for h in held):
                held.append(timed)
                continue
            actions.append(self._issue(timed.command, timed.point_index, timed.slot, purpose, time_s))
        for timed in reversed(held):
            queue.appendleft(timed)
        return actions

    # --- degraded points (faults and recovery: hga_pointing.sequencing.recovery) -----------
    def _degrade(self, points: list[int]) -> None:
        self.degraded = sorted(set(self.degraded) | set(points))

    # --- status -----------------------------------------------------------------------
    def status(self, time_s: float, sequence: int, samples_accepted: int = 0,
               samples_rejected: int = 0) -> StatusRecord:
        """The status at ``time_s`` (what the calibration node publishes)."""
        plan = self.plan
        current = self.current
        return StatusRecord(
            time_s=time_s, sequence=sequence, phase=int(self.reported_phase),
            calibration_number=plan.number if plan else (current.number if current else 0),
            calibration_index=plan.index if plan else min(self.index + 1, len(self.calibrations)),
            calibrations_total=len(self.calibrations), point_index=self.point_index(time_s),
            points_total=self.points_total, samples_accepted=samples_accepted, samples_rejected=samples_rejected,
            degraded_points=len(self.degraded), message=self.message,
        )

    # --- persistence (hga_pointing.sequencing.sequencer_state) ------------------------------
    def to_state_dict(self) -> dict[str, Any]:
        """JSON-able state, so a restarted node continues the schedule."""
        return sequencer_state.to_state_dict(self)

    def restore(self, state: dict[str, Any], time_s: float) -> None:
        """Continue from a state saved at ``time_s``.

        A pattern in progress resumes with the commands not yet issued at the
        save (those issued then are not issued again).  At the first tick, the
        commands that fell due while the node was down are skipped and the
        backlash state re-established (:mod:`~hga_pointing.sequencing.recovery`).
        Goals in flight at the save are released by the first telemetry
        after the save that shows their axis still.  A link outage in
        progress at the save stays on until a sample arrives.
        """
        sequencer_state.restore(self, state, time_s)


__all__ = [
    "CalibrationSequencer",
]
