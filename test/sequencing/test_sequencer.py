"""Tests of the calibration sequencer (hga_pointing/sequencing/sequencer.py, Section IV).

Driven with the shipped schedule (Table A1) and mounting, navigation records
from the real trajectory (:class:`hga_pointing.sim.world.Navigation`) and
synthetic gimbal telemetry; the APS is played by the test, which reports the
end of every slew a second after it was commanded.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pytest

from hga_pointing.config import load_mission, load_schedule
from hga_pointing.constants import DEG, POSITION_MODE_RESOLUTION_RAD, SECONDS_PER_DAY, SLEW_RATE_HIGH_RAD_PER_S
from hga_pointing.model.actuator import ApsCommand
from hga_pointing.model.compensation import compensated_angles
from hga_pointing.model.pointing import Solution, a_to_n, direction_in_n, nominal_solutions
from hga_pointing.records import GimbalRecord, NavRecord
from hga_pointing.sequencing.actions import (
    Action,
    CalibrationFinished,
    CalibrationStarted,
    GoalsAbandoned,
    IssueCommand,
    Notice,
    PatternStarted,
    Phase,
    RequestJump,
    SequencerConfig,
)
from hga_pointing.sequencing.legs import approach_legs, build_pattern, expected_direction, legs_duration_s, slew_bound_s
from hga_pointing.sequencing.link import AGC_STREAM, GIMBAL_STREAM, LinkLost, LinkRestored
from hga_pointing.sequencing.patterns import CalibrationPattern
from hga_pointing.sequencing.sequencer import CalibrationSequencer
from hga_pointing.sim.world import Navigation, WorldConfig

SCHEDULE = load_schedule()
MOUNTING = load_mission()
FIRST_START_S = SCHEDULE.calibrations[0].time_from_launch_s
SHORT = SequencerConfig(shortened_points=2, shortened_dwell_s=60.0)
BACKLASH_RAD = (0.25 * DEG, 0.10 * DEG)


def still(time_s: float) -> GimbalRecord:
    return GimbalRecord(time_s, int(time_s) + 1, 1.5, 0.3, False, False)


def moving(time_s: float) -> GimbalRecord:
    return GimbalRecord(time_s, int(time_s) + 1, 1.5, 0.3, True, False)


@pytest.fixture(scope="module")
def navigation(world: WorldConfig) -> Navigation:
    return Navigation(world)


@pytest.fixture(scope="module")
def nav_first(navigation: Navigation) -> NavRecord:
    return navigation.record(FIRST_START_S)


@pytest.fixture(scope="module")
def estimate(world: WorldConfig) -> np.ndarray:
    """A plausible ground estimate: the hidden truth (only z1..z9 matter here)."""
    return np.array(world.truth.z_si, dtype=float)


def sequencer(config: SequencerConfig | None = None, reset: bool = True) -> CalibrationSequencer:
    return CalibrationSequencer(SCHEDULE, MOUNTING, config or SequencerConfig(), reset)


def start_first(seq: CalibrationSequencer, nav: NavRecord) -> tuple[list[Action], float]:
    """Tick at the first window; complete both set-up slews; start the pattern."""
    started = seq.tick(FIRST_START_S, nav, still(FIRST_START_S), None)
    for axis in ("boom", "dish"):
        seq.command_finished(axis, True)
    t = FIRST_START_S + 5.0
    actions = seq.tick(t, nav, still(t), None)
    assert isinstance(actions[0], PatternStarted)
    return started, actions[0].start_time_s


Issued = list[tuple[float, IssueCommand]]


def fly(seq: CalibrationSequencer, nav: NavRecord, t_from: float, t_to: float,
        on_issue: Callable[[float, IssueCommand], float | None] | None = None) -> tuple[Issued, list[Action]]:
    """Tick every second in [t_from, t_to]; each slew ends 1 s after it was commanded
    (``on_issue`` may return another delay, or None for never)."""
    issued: Issued = []
    others: list[Action] = []
    finishing: list[tuple[float, str]] = []
    t = t_from
    while t <= t_to:
        for done_at, axis in [f for f in finishing if f[0] <= t]:
            finishing.remove((done_at, axis))
            seq.command_finished(axis, True)
        for action in seq.tick(t, nav, still(t), None):
            if isinstance(action, IssueCommand):
                issued.append((t, action))
                delay = 1.0 if on_issue is None else on_issue(t, action)
                if delay is not None:
                    finishing.append((t + delay, action.command.axis))
            else:
                others.append(action)
        t += 1.0
    return issued, others


# --- waiting -----------------------------------------------------------------------------


def test_far_before_the_window_asks_for_one_jump(nav_first: NavRecord) -> None:
    seq = sequencer()
    actions = seq.tick(0.0, None, None, None)
    assert len(actions) == 1 and isinstance(actions[0], RequestJump)
    assert actions[0].days_from_launch == pytest.approx((FIRST_START_S - 120.0) / SECONDS_PER_DAY, rel=1e-15)
    assert actions[0].days_from_launch == pytest.approx(19.0 - 120.0 / 86400.0, rel=1e-15)
    assert seq.phase is Phase.WAITING
    assert seq.message == "waiting for calibration 1 (day 19)"
    assert seq.tick(10.0, None, None, None) == []  # asked once per calibration
    # within the 600-s jump threshold: no jump, just waiting
    near = sequencer()
    assert near.tick(FIRST_START_S - 500.0, nav_first, still(0.0), None) == []


def test_at_the_window_it_waits_for_navigation_and_gimbal(navigation: Navigation, nav_first: NavRecord) -> None:
    seq = sequencer()
    assert seq.tick(FIRST_START_S, None, still(FIRST_START_S), None) == []
    assert "/ground/navigation" in seq.message
    stale = navigation.record(FIRST_START_S - 61.0)
    assert seq.tick(FIRST_START_S, stale, still(FIRST_START_S), None) == []
    assert "/ground/navigation" in seq.message
    assert seq.tick(FIRST_START_S, nav_first, None, None) == []
    assert "/spacecraft/aps/telemetry" in seq.message
    assert seq.phase is Phase.WAITING


def test_start_slews_both_axes_to_the_nominal_direction_on_the_grid(nav_first: NavRecord) -> None:
    seq = sequencer()
    actions = seq.tick(FIRST_START_S, nav_first, still(FIRST_START_S), None)
    assert isinstance(actions[0], CalibrationStarted)
    plan = actions[0].plan
    primary, _ = nominal_solutions(direction_in_n(MOUNTING, nav_first.earth_unit_a_array))
    assert (plan.number, plan.index, plan.total) == (1, 1, 9)
    assert plan.day_from_launch == 19.0 and plan.solution is Solution.PRIMARY and plan.pattern == "initial_box"
    assert plan.start_time_s == FIRST_START_S and plan.compensated is False
    assert plan.expected_boom_rad == primary.boom_rad and plan.expected_dish_rad == primary.dish_rad
    commands = [a for a in actions[1:] if isinstance(a, IssueCommand)]
    assert len(commands) == 2 == len(actions) - 1
    assert {c.command.axis for c in commands} == {"boom", "dish"}
    for c in commands:
        expected = plan.expected_boom_rad if c.command.axis == "boom" else plan.expected_dish_rad
        steps = c.command.target_rad / POSITION_MODE_RESOLUTION_RAD
        assert c.command.mode == "position"
        assert c.command.rate_rad_per_s == SLEW_RATE_HIGH_RAD_PER_S
        assert abs(steps - round(steps)) < 1e-9  # on the 0.125 deg grid
        assert abs(c.command.target_rad - expected) <= 0.5 * POSITION_MODE_RESOLUTION_RAD + 1e-12
        assert (c.point_index, c.slot) == (0, -1)
        assert seq.axis_busy(c.command.axis)
    assert seq.phase is Phase.SETUP
    status = seq.status(FIRST_START_S, 17, samples_accepted=3, samples_rejected=2)
    assert (status.phase, status.calibration_number, status.calibration_index, status.calibrations_total) == (
        int(Phase.SETUP), 1, 1, 9)
    assert (status.sequence, status.point_index, status.samples_accepted, status.samples_rejected) == (17, 0, 3, 2)


def test_pattern_starts_when_both_slews_ended_and_the_gimbal_is_still(nav_first: NavRecord) -> None:
    seq = sequencer()
    seq.tick(FIRST_START_S, nav_first, still(FIRST_START_S), None)
    seq.command_finished("boom", True)
    assert seq.tick(FIRST_START_S + 3.0, nav_first, still(FIRST_START_S + 3.0), None) == []  # dish in flight
    seq.command_finished("dish", True)
    assert seq.tick(FIRST_START_S + 4.0, nav_first, moving(FIRST_START_S + 4.0), None) == []  # still moving
    assert seq.tick(FIRST_START_S + 5.5, nav_first, None, None) == []  # no telemetry
    actions = seq.tick(FIRST_START_S + 6.5, nav_first, still(FIRST_START_S + 6.5), None)
    assert len(actions) == 1 and isinstance(actions[0], PatternStarted)
    assert actions[0].start_time_s == FIRST_START_S + 7.0  # the next whole second
    assert actions[0].plan == seq.plan
    assert seq.phase is Phase.PATTERN
    assert seq.points_total == 11  # initial box: centre + ten slews (Fig. 5)
    assert seq.message == "pattern initial_box started"


# --- the pattern ------------------------------------------------------------------------------


def test_pattern_commands_come_out_at_their_times(nav_first: NavRecord) -> None:
    seq = sequencer()
    _, start = start_first(seq, nav_first)
    assert seq.plan is not None
    pattern = build_pattern(seq.plan.pattern, seq.plan.expected_boom_rad, seq.plan.expected_dish_rad)
    expected = pattern.timed_commands(start)
    end = start + pattern.duration_s
    assert pattern.duration_s == 13 * 180.0
    issued, others = fly(seq, nav_first, start, end)
    assert [i.command for _, i in issued] == [c.command for c in expected]
    for (t, action), timed in zip(issued, expected, strict=True):
        assert timed.time_s <= t < timed.time_s + 1.0
        assert (action.point_index, action.slot) == (timed.point_index, timed.slot)
    assert len(others) == 1 and isinstance(others[0], CalibrationFinished)
    assert others[0].degraded_points == ()
    assert seq.phase is Phase.REDUCING


def test_status_follows_the_pattern_points(nav_first: NavRecord) -> None:
    seq = sequencer()
    _, start = start_first(seq, nav_first)
    fly(seq, nav_first, start, start + 4 * 180.0 + 30.0)
    status = seq.status(start + 4 * 180.0 + 30.0, 1)
    # slots: acquire, preload (point 0), centre (1), then the slews 2..11
    assert (status.phase, status.point_index, status.points_total) == (int(Phase.PATTERN), 3, 11)
    assert seq.point_index(start + 10.0) == 0
    assert seq.point_index(start + 2 * 180.0 + 1.0) == 1


def test_a_command_waits_while_its_axis_is_busy(nav_first: NavRecord) -> None:
    seq = sequencer()
    _, start = start_first(seq, nav_first)
    first = seq.tick(start, nav_first, still(start), None)
    assert sorted(a.command.axis for a in first) == ["boom", "dish"]  # acquire slot
    seq.command_finished("dish", True)  # the boom slew does not end (the telemetry shows it moving)
    preload = start + 180.0
    held = seq.tick(preload, nav_first, moving(preload), None)
    assert [(a.command.axis, a.slot) for a in held] == [("dish", 1)]
    assert seq.tick(preload + 1.0, nav_first, moving(preload + 1.0), None) == []
    assert seq.axis_busy("boom")
    seq.command_finished("boom", True)
    released = seq.tick(preload + 2.0, nav_first, still(preload + 2.0), None)
    assert [(a.command.axis, a.slot, a.point_index) for a in released] == [("boom", 1, 0)]


def test_a_refused_command_degrades_its_point(nav_first: NavRecord) -> None:
    seq = sequencer()
    _, start = start_first(seq, nav_first)
    slot_5 = start + 5 * 180.0  # point 4 (third box slew)

    def refuse(t: float, action: IssueCommand) -> float | None:
        if action.slot == 5:
            seq.command_finished(action.command.axis, False, "boom angle 260.000 deg out of range")
            return None
        return 1.0

    issued, others = fly(seq, nav_first, start, slot_5 + 1.0, refuse)
    assert any(a.slot == 5 for _, a in issued)
    assert seq.degraded == [4]
    assert seq.message == "command refused on boom: boom angle 260.000 deg out of range; point 4 degraded"
    assert seq.status(slot_5 + 1.0, 1).degraded_points == 1
    assert not seq.axis_busy("boom")
    _, others = fly(seq, nav_first, slot_5 + 2.0, start + 13 * 180.0)
    finished = [a for a in others if isinstance(a, CalibrationFinished)]
    assert len(finished) == 1 and finished[0].degraded_points == (4,)


def test_out_of_range_direction_skips_the_calibration(nav_first: NavRecord) -> None:
    # Earth 30 deg below the dish range (dish = asin(n_x) = -30 deg < -4.5 deg)
    n = np.array([-0.5, 0.0, math.sqrt(0.75)])
    earth_a = tuple(float(v) for v in a_to_n(MOUNTING).T @ n)
    nav = NavRecord(FIRST_START_S, 1, 19.0, earth_a, nav_first.beta_s_rad, nav_first.earth_range_m,
                    nav_first.sun_distance_m, nav_first.earth_cone_rad, nav_first.earth_clock_rad,
                    nav_first.predicted_x_level_dbm)
    seq = sequencer()
    actions = seq.tick(FIRST_START_S, nav, still(FIRST_START_S), None)
    assert [type(a) for a in actions] == [CalibrationStarted, CalibrationFinished]
    assert actions[1].degraded_points == (0,)
    assert "outside the actuator ranges; skipped" in seq.message
    assert "dish -30.00 deg" in seq.message
    assert seq.phase is Phase.REDUCING


def test_after_the_pattern_the_next_calibration(nav_first: NavRecord) -> None:
    seq = sequencer()
    _, start = start_first(seq, nav_first)
    end = start + 13 * 180.0
    fly(seq, nav_first, start, end)
    assert seq.phase is Phase.REDUCING
    assert seq.tick(end + 1.0, nav_first, still(end + 1.0), None) == []
    assert (seq.phase, seq.index, seq.plan, seq.degraded) == (Phase.WAITING, 1, None, [])
    actions = seq.tick(end + 2.0, nav_first, still(end + 2.0), None)
    assert actions == [RequestJump((35.0 * SECONDS_PER_DAY - 120.0) / SECONDS_PER_DAY)]
    assert seq.status(end + 2.0, 9).calibration_number == 2


def test_the_whole_schedule_runs_to_done(navigation: Navigation) -> None:
    seq = sequencer(SHORT)
    started: list[tuple[int, float]] = []
    finished: list[tuple[int, float]] = []
    finishing: list[tuple[float, str]] = []
    nav = navigation.record(0.0)
    t = 0.0
    while seq.phase is not Phase.DONE and t < 200.0 * SECONDS_PER_DAY:
        for item in [f for f in finishing if f[0] <= t]:
            finishing.remove(item)
            seq.command_finished(item[1], True)
        if seq.phase is Phase.WAITING and t >= seq.window_start_s(seq.index) and abs(nav.time_s - t) > 60.0:
            nav = navigation.record(t)
        jump = None
        for action in seq.tick(t, nav, still(t), None):
            if isinstance(action, RequestJump):
                jump = action.days_from_launch * SECONDS_PER_DAY
            elif isinstance(action, IssueCommand):
                finishing.append((t + 1.0, action.command.axis))
            elif isinstance(action, CalibrationStarted):
                started.append((action.plan.number, t))
            elif isinstance(action, CalibrationFinished):
                finished.append((action.plan.number, t))
        t = jump if jump is not None and jump > t else t + 1.0
    assert [n for n, _ in started] == list(SCHEDULE.numbers) == [n for n, _ in finished]
    days = {c.number: c.time_from_launch_s for c in SCHEDULE.calibrations}
    starts = dict(started)
    for number in (1, 2, 4, 5, 7, 9, 10, 11):
        # the jump lands 120 s ahead (days -> s round trip: to 1e-9 s); it starts on the day
        assert days[number] - 1e-6 <= starts[number] < days[number] + 1.0
    assert starts[8] == dict(finished)[7] + 60.0  # same day: right after calibration 7 (gap_s)
    assert seq.phase is Phase.DONE and seq.message == "schedule complete"
    assert seq.tick(t, nav, still(t), None) == []
    assert seq.current is None


# --- where to point ---------------------------------------------------------------------------------


def test_expected_direction_nominal_or_compensated(nav_first: NavRecord, estimate: np.ndarray) -> None:
    earth = nav_first.earth_unit_a_array
    primary, secondary = nominal_solutions(direction_in_n(MOUNTING, earth))
    assert expected_direction(MOUNTING, nav_first, Solution.PRIMARY, None) == (
        primary.boom_rad, primary.dish_rad, False)
    assert expected_direction(MOUNTING, nav_first, Solution.SECONDARY, None, *BACKLASH_RAD) == (
        secondary.boom_rad, secondary.dish_rad, False)  # no backlash term without an estimate
    comp = compensated_angles(estimate, MOUNTING, earth, nav_first.beta_s_rad, Solution.PRIMARY)
    boom, dish, compensated = expected_direction(MOUNTING, nav_first, Solution.PRIMARY, estimate, *BACKLASH_RAD)
    assert compensated is True
    assert boom == pytest.approx(comp.boom_rad + 0.125 * DEG, abs=1e-15)
    assert dish == pytest.approx(comp.dish_rad + 0.05 * DEG, abs=1e-15)
    # the estimate really moves the aim (z7 = 15 mrad is a boom pot null)
    assert abs(comp.boom_rad - primary.boom_rad) > 5e-3


def test_tick_with_an_estimate_plans_the_compensated_direction(nav_first: NavRecord, estimate: np.ndarray) -> None:
    seq = sequencer()
    actions = seq.tick(FIRST_START_S, nav_first, still(FIRST_START_S), estimate, BACKLASH_RAD)
    plan = actions[0].plan
    boom, dish, _ = expected_direction(MOUNTING, nav_first, Solution.PRIMARY, estimate, *BACKLASH_RAD)
    assert plan.compensated is True
    assert (plan.expected_boom_rad, plan.expected_dish_rad) == (boom, dish)


def _at_calibration(index: int, last_solution: str, reset: bool, previous_end_s: float) -> CalibrationSequencer:
    seq = sequencer(reset=reset)
    seq.restore({"index": index, "phase": int(Phase.WAITING), "degraded": [], "previous_end_s": previous_end_s,
                 "last_solution": last_solution, "plan": None, "pattern_start_s": None}, previous_end_s)
    return seq


@pytest.mark.parametrize("reset", [True, False])
def test_flip_flop_calibration_8_starts_uncompensated_when_the_policy_says_so(
        navigation: Navigation, estimate: np.ndarray, reset: bool) -> None:
    index_8 = SCHEDULE.numbers.index(8)
    end_7 = SCHEDULE.calibration(7).time_from_launch_s + 2400.0
    seq = _at_calibration(index_8, "primary", reset, end_7)
    start = seq.window_start_s(index_8)
    assert start == end_7 + 60.0
    nav = navigation.record(start)
    actions = seq.tick(start, nav, still(start), estimate, BACKLASH_RAD)
    plan = actions[0].plan
    assert (plan.number, plan.solution) == (8, Solution.SECONDARY)
    assert plan.compensated is (not reset)
    _, secondary = nominal_solutions(direction_in_n(MOUNTING, nav.earth_unit_a_array))
    if reset:
        assert (plan.expected_boom_rad, plan.expected_dish_rad) == (secondary.boom_rad, secondary.dish_rad)
    else:
        boom, dish, _ = expected_direction(MOUNTING, nav, Solution.SECONDARY, estimate, *BACKLASH_RAD)
        assert (plan.expected_boom_rad, plan.expected_dish_rad) == (boom, dish)
    assert plan.expected_dish_rad > 90.0 * DEG  # the secondary solution


def test_after_the_flip_flop_compensation_is_used_again(navigation: Navigation, estimate: np.ndarray) -> None:
    index_9 = SCHEDULE.numbers.index(9)
    seq = _at_calibration(index_9, "secondary", True, SCHEDULE.calibration(8).time_from_launch_s + 5000.0)
    start = SCHEDULE.calibration(9).time_from_launch_s
    actions = seq.tick(start, navigation.record(start), still(start), estimate, BACKLASH_RAD)
    assert actions[0].plan.number == 9 and actions[0].plan.compensated is True


# --- persistence -------------------------------------------------------------------------------------


def test_state_round_trip_mid_pattern_keeps_the_remaining_commands(nav_first: NavRecord) -> None:
    original = sequencer()
    _, start = start_first(original, nav_first)
    saved_at = start + 6 * 180.0 + 90.0  # mid slot 6 (point 5), every slew ended
    fly(original, nav_first, start, saved_at)
    state = json.loads(json.dumps(original.to_state_dict()))
    restored = sequencer()
    restored.restore(state, saved_at)
    assert (restored.index, restored.phase, restored.plan) == (original.index, Phase.PATTERN, original.plan)
    assert restored.pattern_start_s == original.pattern_start_s == start
    assert restored.point_index(saved_at) == original.point_index(saved_at) == 5
    end = start + 13 * 180.0
    rest_original, done_original = fly(original, nav_first, saved_at + 1.0, end)
    rest_restored, done_restored = fly(restored, nav_first, saved_at + 1.0, end)
    assert rest_restored == rest_original
    assert len(rest_restored) == sum(1 for c in restored.pattern.timed_commands(start) if c.time_s > saved_at)
    assert all(t > saved_at for t, _ in rest_restored)
    assert [type(a) for a in done_restored] == [Notice, CalibrationFinished]  # "pattern continues ..."
    assert isinstance(done_restored[0], Notice) and "no command missed" in done_restored[0].message
    assert [type(a) for a in done_original] == [CalibrationFinished]
    assert done_restored[1].plan == done_original[0].plan


def test_restore_from_setup_or_waiting_restarts_the_calibration(nav_first: NavRecord) -> None:
    seq = sequencer()
    seq.tick(FIRST_START_S, nav_first, still(FIRST_START_S), None)
    state = json.loads(json.dumps(seq.to_state_dict()))
    assert state["phase"] == int(Phase.SETUP) and state["plan"]["number"] == 1
    again = sequencer()
    again.restore(state, FIRST_START_S + 30.0)
    assert (again.phase, again.plan, again.index) == (Phase.WAITING, None, 0)
    actions = again.tick(FIRST_START_S + 30.0, nav_first, still(FIRST_START_S + 30.0), None)
    assert isinstance(actions[0], CalibrationStarted) and len(actions) == 3
    done = sequencer()
    done.restore({**state, "index": len(SCHEDULE.calibrations), "phase": int(Phase.WAITING), "plan": None},
                 FIRST_START_S)
    assert done.phase is Phase.DONE


def _pattern_state_at_slot_start(nav_first: NavRecord) -> tuple[dict, float, float]:
    seq = sequencer()
    _, start = start_first(seq, nav_first)
    slot_3 = start + 3 * 180.0
    issued, _ = fly(seq, nav_first, start, slot_3)
    assert issued[-1][0] == slot_3  # the slot's command went out on this tick
    return json.loads(json.dumps(seq.to_state_dict())), start, slot_3


def test_restore_at_the_save_time_does_not_reissue_a_command_issued_then(nav_first: NavRecord) -> None:
    state, start, slot_3 = _pattern_state_at_slot_start(nav_first)
    restored = sequencer()
    restored.restore(state, slot_3)
    again, _ = fly(restored, nav_first, slot_3 + 1.0, slot_3 + 2.0)
    assert again == []


def test_restore_later_skips_the_commands_that_fell_due_while_down_and_recovers(nav_first: NavRecord) -> None:
    state, start, slot_3 = _pattern_state_at_slot_start(nav_first)
    restored = sequencer()
    restored.restore(state, slot_3)
    later = start + 5 * 180.0 + 60.0  # slots 4 and 5 passed while the node was down
    issued, others = fly(restored, nav_first, later, later + 1.0)
    assert all(i.purpose == "recovery" for _, i in issued), "no pattern command may go out late"
    assert restored.skipped_commands == 2  # the commands of slots 4 and 5
    assert restored.recovering and restored.status(later, 1).phase == int(Phase.SETUP)
    # down from the save in slot 3 (point 2) on; the recovery reaches slot 6 (point 5) in time
    assert restored.degraded == [2, 3, 4]
    assert any(isinstance(a, Notice) and "pattern resumes at slot 6" in a.message for a in others)


# --- faults (README, "Reliability") --------------------------------------------------------------
# A small APS and link played by the test: telemetry every second (AGC every 5 s) while the
# link is up, slews ending ``slew_s`` after they were commanded, Position/Incremental kinematics
# on the telemetered angle, and a restart that numbers the telemetry from 1 again.

SLOT_S = 180.0


class Spacecraft:
    def __init__(self, seq: CalibrationSequencer, nav: NavRecord, boom_rad: float, dish_rad: float) -> None:
        self.seq, self.nav = seq, nav
        self.angle = {"boom": boom_rad, "dish": dish_rad}
        self.sequence = 0
        self.slewing: dict[str, tuple[float, ApsCommand]] = {}
        self.lost_results: set[str] = set()
        self.link_up = True
        self.aps_up = True
        self.ready = True
        self.gimbal: GimbalRecord | None = None
        self.issued: Issued = []
        self.others: list[Action] = []

    def _land(self, axis: str, cmd: ApsCommand) -> None:
        if cmd.mode == "position":
            self.angle[axis] = float(cmd.target_rad)
        else:
            sign = 1.0 if cmd.direction == "cw" else -1.0
            self.angle[axis] += sign * int(cmd.steps) * 0.04 * DEG

    def restart_aps(self) -> None:
        """The APS reboots where it stands: slews stop, telemetry numbers from 1."""
        self.slewing.clear()
        self.sequence = 0

    def step(self, t: float, slew_s: float = 1.0) -> list[Action]:
        for axis, (end, cmd) in list(self.slewing.items()):
            if end <= t and self.aps_up:
                del self.slewing[axis]
                self._land(axis, cmd)
                if self.link_up and axis not in self.lost_results:
                    self.seq.command_finished(axis, True)
        if self.aps_up and self.link_up:
            self.sequence += 1
            self.gimbal = GimbalRecord(t, self.sequence, self.angle["boom"], self.angle["dish"],
                                       "boom" in self.slewing, "dish" in self.slewing)
            self.seq.note_link_sample(GIMBAL_STREAM, t)
        if self.link_up and t % 5.0 == 0.0:
            self.seq.note_link_sample(AGC_STREAM, t)
        actions = self.seq.tick(t, self.nav, self.gimbal, None, actuator_ready=self.ready)
        for action in actions:
            if isinstance(action, IssueCommand):
                self.issued.append((t, action))
                if self.aps_up and self.link_up:
                    self.slewing[action.command.axis] = (t + slew_s, action.command)
            else:
                self.others.append(action)
        return actions

    def fly(self, t_from: float, t_to: float) -> None:
        t = t_from
        while t <= t_to:
            self.step(t)
            t += 1.0


def in_pattern(nav: NavRecord) -> tuple[CalibrationSequencer, Spacecraft, float]:
    """A sequencer flying the full initial box (13 slots of 180 s) with the test's spacecraft."""
    seq = sequencer()
    boom, dish, _ = expected_direction(MOUNTING, nav, Solution.PRIMARY, None)
    craft = Spacecraft(seq, nav, boom, dish)
    craft.fly(FIRST_START_S, FIRST_START_S + 10.0)
    started = [a for a in craft.others if isinstance(a, PatternStarted)]
    assert len(started) == 1
    return seq, craft, started[0].start_time_s


def pattern_commands_between(craft: Spacecraft, t_from: float, t_to: float) -> Issued:
    return [(t, a) for t, a in craft.issued if t_from <= t <= t_to and a.purpose == "pattern"]


def test_link_outage_within_a_dwell_pauses_degrades_the_point_and_the_pattern_goes_on(nav_first: NavRecord) -> None:
    seq, craft, start = in_pattern(nav_first)
    last_heard = start + 4 * SLOT_S + 60.0  # slot 4 = point 3, its slew long over
    craft.fly(start, last_heard)
    craft.link_up = False
    craft.fly(last_heard + 1.0, last_heard + 30.0)
    assert seq.phase is Phase.PATTERN  # 30 s of silence: not more than the 30-s timeout
    craft.fly(last_heard + 31.0, last_heard + 49.0)
    lost = [a for a in craft.others if isinstance(a, LinkLost)]
    assert len(lost) == 1 and lost[0].outage.detected_s == last_heard + 31.0
    status = seq.status(last_heard + 49.0, 1)
    assert status.phase == int(Phase.PAUSED) == 6 and status.point_index == 0
    assert status.message.startswith("link lost: ")
    assert f"no /spacecraft/aps/telemetry since {last_heard:.1f} s" in status.message
    assert f"no /ground/agc/x_band since {5.0 * math.floor(last_heard / 5.0):.1f} s" in status.message
    assert status.degraded_points == 1 and seq.degraded == [3]
    craft.link_up = True
    craft.fly(last_heard + 50.0, start + 13 * SLOT_S)
    restored = [a for a in craft.others if isinstance(a, LinkRestored)]
    assert len(restored) == 1 and restored[0].message.startswith("link restored after 50 s")
    # nothing was due during the outage: every later command goes out on time, no recovery
    expected = [c for c in seq.pattern.timed_commands(start) if c.time_s > last_heard]
    later = pattern_commands_between(craft, last_heard, start + 13 * SLOT_S)
    assert [a.command for _, a in later] == [c.command for c in expected]
    assert all(c.time_s <= t < c.time_s + 1.0 for (t, _), c in zip(later, expected, strict=True))
    assert seq.recoveries == 0 and seq.skipped_commands == 0
    finished = [a for a in craft.others if isinstance(a, CalibrationFinished)]
    assert len(finished) == 1 and finished[0].degraded_points == (3,)


def test_link_outage_over_commands_skips_them_and_recovers_the_backlash_state(nav_first: NavRecord) -> None:
    seq, craft, start = in_pattern(nav_first)
    last_heard = start + 4 * SLOT_S + 60.0
    back = start + 6 * SLOT_S + 30.0  # slots 5 and 6 (points 4 and 5) began during the outage
    craft.fly(start, last_heard)
    craft.link_up = False
    craft.fly(last_heard + 1.0, back - 1.0)
    assert seq.phase is Phase.PAUSED and seq.degraded == [3, 4, 5]
    assert pattern_commands_between(craft, last_heard + 1.0, back - 1.0) == []  # no commands while paused
    craft.link_up = True
    craft.fly(back, back + 40.0)
    assert seq.skipped_commands == 2  # slot 5's and slot 6's, never issued late
    status = seq.status(back + 40.0, 1)
    assert (status.phase, status.point_index) == (int(Phase.SETUP), 0)  # recovering: no samples used
    recovery = [a for _, a in craft.issued if a.purpose == "recovery"]
    point_5 = seq.pattern.points[6]
    assert point_5.index == 5 and (point_5.boom_side, point_5.dish_side) == (-1, 1)
    boom, dish = seq.pattern.commanded_angles_rad(point_5)
    grid = POSITION_MODE_RESOLUTION_RAD
    assert [(a.command.axis, a.command.rate_rad_per_s) for a in recovery] == [
        ("boom", SLEW_RATE_HIGH_RAD_PER_S), ("dish", SLEW_RATE_HIGH_RAD_PER_S),
        ("boom", SLEW_RATE_HIGH_RAD_PER_S / 8.0), ("dish", SLEW_RATE_HIGH_RAD_PER_S / 8.0)]
    # boom last moved ccw: comes down onto its angle from 0.5 deg above; dish comes up from below
    assert recovery[0].command.target_rad == pytest.approx(round(boom / grid) * grid + 0.5 * DEG, abs=1e-12)
    assert recovery[1].command.target_rad == pytest.approx(round(dish / grid) * grid - 0.5 * DEG, abs=1e-12)
    assert recovery[2].command.target_rad == pytest.approx(round(boom / grid) * grid, abs=1e-12)
    assert abs(recovery[2].command.target_rad - boom) <= 0.5 * grid
    assert all(a.command.mode == "position" for a in recovery)
    craft.fly(back + 41.0, start + 13 * SLOT_S)
    slot_7 = start + 7 * SLOT_S
    assert pattern_commands_between(craft, back, slot_7 - 1.0) == []
    resumed = pattern_commands_between(craft, slot_7, slot_7 + 1.0)
    assert [a.slot for _, a in resumed] == [7]
    finished = [a for a in craft.others if isinstance(a, CalibrationFinished)]
    assert len(finished) == 1 and finished[0].degraded_points == (3, 4, 5)
    assert seq.recoveries == 1


def test_status_after_a_recovery_is_the_pattern_point_again(nav_first: NavRecord) -> None:
    seq, craft, start = in_pattern(nav_first)
    last_heard = start + 4 * SLOT_S + 60.0
    craft.fly(start, last_heard)
    craft.link_up = False
    craft.fly(last_heard + 1.0, start + 6 * SLOT_S + 29.0)
    craft.link_up = True
    slot_7 = start + 7 * SLOT_S
    craft.fly(start + 6 * SLOT_S + 30.0, slot_7 + 10.0)
    status = seq.status(slot_7 + 10.0, 1)
    assert (status.phase, status.point_index) == (int(Phase.PATTERN), 6)
    assert "pattern resumed at slot 7" in seq.message


def test_aps_restart_abandons_the_goal_degrades_the_point_and_recovers(nav_first: NavRecord) -> None:
    seq, craft, start = in_pattern(nav_first)
    slot_5 = start + 5 * SLOT_S  # point 4: a boom slew issued at the slot start
    craft.fly(start, slot_5)
    assert seq.axis_busy("boom")
    craft.aps_up = False  # dies mid-slew (no link loss: the AGC keeps arriving)
    craft.fly(slot_5 + 1.0, slot_5 + 11.0)
    craft.restart_aps()
    craft.aps_up = True
    actions = craft.step(slot_5 + 12.0)
    notices = [a for a in actions if isinstance(a, Notice)]
    assert notices and notices[0].message.startswith("APS restarted (telemetry sequence")
    assert GoalsAbandoned(("boom",), notices[0].message) in actions
    assert seq.actuator_restarts == 1 and seq.degraded == [4]
    assert any(a.purpose == "recovery" for a in actions if isinstance(a, IssueCommand))
    craft.fly(slot_5 + 13.0, start + 13 * SLOT_S)
    assert [a.slot for _, a in pattern_commands_between(craft, slot_5 + 1.0, start + 6 * SLOT_S)] == [6]
    finished = [a for a in craft.others if isinstance(a, CalibrationFinished)]
    assert len(finished) == 1 and finished[0].degraded_points == (4,)


def test_unavailable_aps_holds_the_command_and_recovers_when_it_is_back(nav_first: NavRecord) -> None:
    seq, craft, start = in_pattern(nav_first)
    slot_5 = start + 5 * SLOT_S
    craft.fly(start, slot_5 - 1.0)
    craft.ready = False
    craft.fly(slot_5, slot_5 + 20.0)
    assert pattern_commands_between(craft, slot_5, slot_5 + 20.0) == []
    assert seq.message == "recovering from APS Slew action server not available: waiting for the APS Slew action server"
    craft.ready = True
    craft.fly(slot_5 + 21.0, start + 13 * SLOT_S)
    assert seq.skipped_commands == 1 and seq.recoveries == 1
    finished = [a for a in craft.others if isinstance(a, CalibrationFinished)]
    assert finished[0].degraded_points == (4,)


def test_a_goal_whose_result_never_comes_is_released_by_the_telemetry(nav_first: NavRecord) -> None:
    seq, craft, start = in_pattern(nav_first)
    slot_5 = start + 5 * SLOT_S
    craft.fly(start, slot_5 - 1.0)
    craft.lost_results.add("boom")  # the slew runs, its result is lost
    craft.fly(slot_5, slot_5 + 10.0)
    assert seq.axis_busy("boom")
    craft.lost_results.clear()
    bound = 22 * 0.04 / 0.125  # CCWI 22 at 0.125 deg/s
    craft.fly(slot_5 + 11.0, slot_5 + math.ceil(bound) + 61.0)
    assert not seq.axis_busy("boom")
    released = [a for a in craft.others if isinstance(a, GoalsAbandoned)]
    assert len(released) == 1 and released[0].axes == ("boom",)
    assert "telemetry shows the axis still" in released[0].reason
    craft.fly(slot_5 + math.ceil(bound) + 62.0, start + 13 * SLOT_S)
    finished = [a for a in craft.others if isinstance(a, CalibrationFinished)]
    assert finished[0].degraded_points == () and seq.skipped_commands == 0


def test_state_round_trip_while_paused_keeps_the_outage(nav_first: NavRecord) -> None:
    seq, craft, start = in_pattern(nav_first)
    last_heard = start + 4 * SLOT_S + 60.0
    craft.fly(start, last_heard)
    craft.link_up = False
    craft.fly(last_heard + 1.0, last_heard + 40.0)
    state = json.loads(json.dumps(seq.to_state_dict()))
    assert state["phase"] == int(Phase.PAUSED) and state["link"]["outages"][0]["end_s"] is None
    again = sequencer()
    again.restore(state, last_heard + 40.0)
    assert again.phase is Phase.PAUSED and again.link.lost and again.degraded == [3]
    again.tick(last_heard + 41.0, nav_first, craft.gimbal, None)
    assert again.status(last_heard + 41.0, 1).message.startswith("link lost: ")
    again.note_link_sample(GIMBAL_STREAM, last_heard + 60.0)
    actions = again.tick(last_heard + 60.0, nav_first, replace(craft.gimbal, time_s=last_heard + 60.0,
                                                               sequence=craft.gimbal.sequence + 20), None)
    assert any(isinstance(a, LinkRestored) for a in actions)
    assert again.phase is Phase.PATTERN and len(again.link.outages) == 1


def test_aps_restart_during_setup_issues_the_setup_slews_again(nav_first: NavRecord) -> None:
    seq = sequencer()
    first = seq.tick(FIRST_START_S, nav_first, GimbalRecord(FIRST_START_S, 40, 1.5, 0.3, False, False), None)
    setup = [a for a in first if isinstance(a, IssueCommand)]
    assert [a.purpose for a in setup] == ["setup", "setup"]
    t = FIRST_START_S + 5.0
    actions = seq.tick(t, nav_first, GimbalRecord(t, 1, 1.5, 0.3, False, False), None, actuator_ready=False)
    assert GoalsAbandoned(("boom", "dish"), actions[0].message) in actions
    assert not any(isinstance(a, IssueCommand) for a in actions)
    again = seq.tick(t + 1.0, nav_first, GimbalRecord(t + 1.0, 2, 1.5, 0.3, False, False), None)
    assert [a.command for a in again if isinstance(a, IssueCommand)] == [a.command for a in setup]
    assert seq.phase is Phase.SETUP


def test_link_loss_while_waiting_only_after_a_first_sample(nav_first: NavRecord) -> None:
    seq = sequencer()
    t0 = FIRST_START_S - 500.0  # waiting for the window, within the jump threshold
    for k in range(100):
        assert seq.tick(t0 + k, None, None, None) == []
    seq.note_link_sample(AGC_STREAM, t0 + 100.0)
    for k in range(100, 131):
        assert seq.tick(t0 + k, None, None, None) == []
    actions = seq.tick(t0 + 131.0, None, None, None)
    assert [type(a) for a in actions] == [LinkLost] and seq.phase is Phase.PAUSED
    assert "waiting paused since" in seq.message and seq.degraded == []
    seq.note_link_sample(GIMBAL_STREAM, t0 + 140.0)
    assert [type(a) for a in seq.tick(t0 + 140.0, None, None, None)] == [LinkRestored]
    assert seq.phase is Phase.WAITING


def test_restore_keeps_a_held_command_and_releases_the_orphaned_goal(nav_first: NavRecord) -> None:
    seq, craft, start = in_pattern(nav_first)
    slot_5, slot_6 = start + 5 * SLOT_S, start + 6 * SLOT_S  # a boom slew each (CCWI 22, CCWI 18)
    craft.fly(start, slot_5)
    craft.lost_results.add("boom")  # slot 5's result never arrives: the boom stays "busy"
    craft.slewing["boom"] = (math.inf, craft.slewing["boom"][1])  # and the telemetry shows it moving
    craft.fly(slot_5 + 1.0, slot_6 + 3.0)
    assert seq.axis_busy("boom") and not pattern_commands_between(craft, slot_6, slot_6 + 3.0)
    state = json.loads(json.dumps(seq.to_state_dict()))
    held = seq.pattern.timed_commands(start)[state["pending"][0]]
    assert state["in_flight"].keys() == {"boom"} and (held.slot, held.command.axis) == (6, "boom")
    again = sequencer()
    again.restore(state, slot_6 + 3.0)
    assert again.axis_busy("boom")  # its result went to the process that died
    t = slot_6 + 5.0
    assert not any(isinstance(a, IssueCommand) for a in again.tick(t, nav_first, replace(craft.gimbal, time_s=t), None))
    still = replace(craft.gimbal, time_s=t + 1.0, sequence=craft.gimbal.sequence + 3, boom_moving=False)
    actions = again.tick(t + 1.0, nav_first, still, None)
    assert any(isinstance(a, GoalsAbandoned) and a.axes == ("boom",) for a in actions)
    issued = [a for a in actions if isinstance(a, IssueCommand)]
    assert [(a.command, a.slot, a.purpose) for a in issued] == [(held.command, 6, "pattern")]  # held, not lost
    assert again.skipped_commands == 0 and again.degraded == [] and again.recoveries == 0


def test_restore_in_reducing_stays_reducing_and_moves_on(nav_first: NavRecord) -> None:
    seq, craft, start = in_pattern(nav_first)
    craft.fly(start, start + 13 * SLOT_S)
    assert seq.phase is Phase.REDUCING
    again = sequencer()
    again.restore(json.loads(json.dumps(seq.to_state_dict())), start + 13 * SLOT_S)
    assert again.phase is Phase.REDUCING and again.plan == seq.plan
    assert again.previous_end_s == seq.previous_end_s
    again.tick(start + 13 * SLOT_S + 1.0, nav_first, craft.gimbal, None)
    assert (again.phase, again.index) == (Phase.WAITING, 1)


def test_approach_legs_and_slew_bounds() -> None:
    boom = 100.0 * DEG
    cw = approach_legs("boom", boom + 0.01 * DEG, 1)  # onto the grid, approached from below
    assert [(c.target_rad, c.rate_rad_per_s) for c in cw] == [
        (pytest.approx(boom - 0.5 * DEG, abs=1e-12), SLEW_RATE_HIGH_RAD_PER_S),
        (pytest.approx(boom, abs=1e-12), SLEW_RATE_HIGH_RAD_PER_S / 8.0)]
    ccw = approach_legs("dish", 10.0 * DEG, -1)
    assert ccw[0].target_rad == pytest.approx(10.5 * DEG, abs=1e-12)
    assert [c.target_rad for c in approach_legs("dish", 10.0 * DEG, 0)] == [pytest.approx(10.0 * DEG, abs=1e-12)]
    # a dip that would leave the dish range (-4.5 deg): one slow slew instead
    low = approach_legs("dish", -4.25 * DEG, 1)
    assert len(low) == 1 and low[0].rate_rad_per_s == SLEW_RATE_HIGH_RAD_PER_S / 8.0
    # bounds: distance plus the 0.16 deg internal backlash at the rate; steps at the rate
    assert slew_bound_s(cw[0], boom + 1.5 * DEG) == pytest.approx(2.16, abs=1e-9)
    assert slew_bound_s(ApsCommand.incremental("boom", 22, "cw"), None) == pytest.approx(22 * 0.04 / 0.125, rel=1e-12)
    assert legs_duration_s(cw, boom + 1.5 * DEG) == pytest.approx(2.16 + 2.0 + 0.66 / 0.125 + 2.0, abs=1e-9)


def test_a_recovery_still_waiting_at_the_end_of_the_pattern_ends_the_calibration(nav_first: NavRecord) -> None:
    seq, craft, start = in_pattern(nav_first)
    slot_11 = start + 11 * SLOT_S
    craft.fly(start, slot_11 + 1.0)
    craft.aps_up = False  # dies for good after slot 11's slew went out (no telemetry, no result)
    craft.ready = False
    craft.fly(slot_11 + 2.0, start + 13 * SLOT_S + 5.0)
    finished = [a for a in craft.others if isinstance(a, CalibrationFinished)]
    # slot 12 (point 11) found the APS gone; nothing told the ground during point 10
    assert len(finished) == 1 and finished[0].degraded_points == (11,)
    assert seq.phase is Phase.WAITING and not seq.axis_busy("boom") and not seq.axis_busy("dish")  # next calibration
    assert any(isinstance(a, Notice) and "pattern ended while recovering" in a.message for a in craft.others)


def test_a_calibration_flies_the_half_size_its_schedule_row_names_and_restores_it(nav_first: NavRecord) -> None:
    """A schedule row's half_size_deg reaches the plan, the commanded box and the saved state."""
    box_steps = 15  # 0.60 deg on the box's 0.04-deg Incremental grid, against the default 18
    first = replace(SCHEDULE.calibrations[0], half_size_rad=box_steps * 0.04 * DEG)
    seq = CalibrationSequencer(replace(SCHEDULE, calibrations=(first, *SCHEDULE.calibrations[1:])), MOUNTING,
                               SequencerConfig(), True)
    _, start = start_first(seq, nav_first)
    default = sequencer()
    start_first(default, nav_first)
    assert seq.plan is not None and seq.plan.half_size_rad == first.half_size_rad
    assert default.plan is not None and default.plan.half_size_rad is None

    def boom_span(pattern: CalibrationPattern) -> float:
        booms = [pattern.commanded_angles_rad(p)[0] for p in pattern.points if p.index > 0]
        return max(booms) - min(booms)

    assert boom_span(seq.pattern) == pytest.approx(2 * box_steps * 0.04 * DEG, abs=1e-12)
    assert boom_span(default.pattern) == pytest.approx(2 * 18 * 0.04 * DEG, abs=1e-12)
    saved_at = start + 2 * 180.0 + 90.0
    fly(seq, nav_first, start, saved_at)
    restored = sequencer()
    restored.restore(json.loads(json.dumps(seq.to_state_dict())), saved_at)
    assert restored.plan == seq.plan
    assert restored.pattern.timed_commands(start) == seq.pattern.timed_commands(start)
