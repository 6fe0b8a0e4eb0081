"""Property tests on the real node callbacks, in process (README, "Reliability: bad input and faults": bad input).

The node classes of hga_pointing.nodes are constructed in this process
(rclpy.init with the session's ROS_DOMAIN_ID; nothing is spun, so no timer
fires and nothing is discovered), and their callbacks are called directly
with hypothesis-generated input: NaN/inf/huge floats, sequences that repeat
or go back, stamps backwards or far ahead, unknown modes, axes and
directions, out-of-range steps and rates, wrong parameter types.

Properties:
- nothing raises;
- every refusal carries a non-empty reason (the Slew result, the node's
  health rejection counter and last reason, the JumpTo response, the
  SetParametersResult, or the calibration pass's stream monitor and
  rejection counts);
- a refused input changes no state (antenna, clock, parameter value, the
  open pass's buffers);
- nothing non-finite is ever accepted (a command, a clock jump, a parameter
  value, a pass sample).

The last tests pin the calibration node's own last-input state (the gimbal
state the sequencer sees, the AGC frontier a finishing pass waits for, the
navigation a pass opens with): a stale, duplicate or non-finite message does
not replace it.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import pytest

pytest.importorskip("rclpy", reason="needs the colcon-built environment (make test)")
import rclpy  # noqa: E402
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from hga_msgs.action import Slew  # noqa: E402
from hga_msgs.msg import AgcMeasurement, AttitudeTelemetry, GimbalTelemetry, Navigation  # noqa: E402
from hga_msgs.srv import JumpTo  # noqa: E402
from hga_pointing import topics  # noqa: E402
from hga_pointing.constants import (  # noqa: E402
    INCREMENTAL_MAX_STEPS,
    SLEW_RATE_HIGH_RAD_PER_S,
    SLEW_RATE_LOW_RAD_PER_S,
)
from hga_pointing.nodes.common import stamp_from_s  # noqa: E402
from hga_pointing.sequencing.streams import USABLE  # noqa: E402
from hga_pointing.sim.world import WorldConfig  # noqa: E402

# The models warn (numpy overflow) when fed inf and 1e308: expected here.
pytestmark = [pytest.mark.integration, pytest.mark.filterwarnings("ignore::RuntimeWarning")]

PROPERTY = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
SPECIAL_FLOATS = st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, -0.0, 5e-324])
WILD_FLOATS = st.one_of(st.floats(allow_nan=True, allow_infinity=True), SPECIAL_FLOATS)
SEQUENCES = st.integers(0, 2**64 - 1)
RATES = st.one_of(st.sampled_from([SLEW_RATE_LOW_RAD_PER_S, SLEW_RATE_HIGH_RAD_PER_S]), WILD_FLOATS)


def _same(a: Any, b: Any) -> bool:
    """Equality that counts NaN equal to NaN (repr of plain values and dicts of them)."""
    return repr(a) == repr(b)


@pytest.fixture(scope="module")
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


@pytest.fixture(scope="module")
def aps(ros):
    from hga_pointing.nodes.aps_emulator import ApsEmulatorNode

    node = ApsEmulatorNode()
    yield node
    node.destroy_node()


@pytest.fixture(scope="module")
def clock(ros):
    from hga_pointing.nodes.mission_clock import MissionClockNode

    node = MissionClockNode()
    yield node
    node.destroy_node()


@pytest.fixture(scope="module")
def calibration(ros):
    from hga_pointing.nodes.calibration import CalibrationNode

    node = CalibrationNode()
    yield node
    node.destroy_node()


@pytest.fixture(scope="module")
def all_nodes(ros, aps, clock, calibration):
    from hga_pointing.nodes.attitude_control import AttitudeControlNode
    from hga_pointing.nodes.dss14_agc import Dss14AgcNode
    from hga_pointing.nodes.navigation import NavigationNode

    extra = [AttitudeControlNode(), Dss14AgcNode(), NavigationNode()]
    yield {n.get_name(): n for n in (aps, clock, calibration, *extra)}
    for node in extra:
        node.destroy_node()


# --- the Slew action (aps_emulator) ---------------------------------------------------------
class FakeGoalHandle:
    """What the execute callback uses of rclpy's ServerGoalHandle."""

    def __init__(self, request: Any) -> None:
        self.request = request
        self.status = "executing"

    def abort(self) -> None:
        self.status = "aborted"

    def succeed(self) -> None:
        self.status = "succeeded"

    def publish_feedback(self, _feedback: Any) -> None:
        pass


def _execute(node: Any, goal: Any) -> tuple[FakeGoalHandle, Any, Any]:
    """Run the execute coroutine until it returns (refused) or waits for the slew (accepted):
    the goal is queued, the next step applies it."""
    handle = FakeGoalHandle(goal)
    coroutine = node._execute(handle)
    try:
        coroutine.send(None)  # queued for the next step
        node._apply_goals(len(node._queued))
        coroutine.send(None)
    except StopIteration as stop:
        return handle, stop.value, None
    return handle, None, coroutine


def _antenna_state(node: Any) -> str:
    return repr([sorted(vars(node.aps.boom).items()), sorted(vars(node.aps.dish).items()), node.aps.time_s])


def _counters(node: Any) -> tuple[int, int, int]:
    return node._accepted, node._rejected, node.health.rejected


goals = st.builds(
    Slew.Goal,
    axis=st.one_of(st.sampled_from([0, 1]), st.integers(0, 255)),
    mode=st.one_of(st.sampled_from([1, 2]), st.integers(0, 255)),
    target_rad=st.one_of(st.floats(-3.5, 3.5), WILD_FLOATS),
    steps=st.one_of(st.integers(0, 1100), st.integers(0, 2**32 - 1)),
    direction=st.one_of(st.sampled_from([1, -1]), st.integers(-128, 127)),
    rate_rad_per_s=RATES,
)


@PROPERTY
@given(goal=goals)
def test_slew_goal_is_executed_or_refused_with_a_reason_and_no_motion(aps, goal) -> None:
    saved_aps, saved_waiting, saved_accepted = copy.deepcopy(aps.aps), dict(aps._waiting), aps._accepted
    before, (accepted, rejected, health_rejected) = _antenna_state(aps), _counters(aps)
    handle, result, pending = _execute(aps, goal)
    try:
        if pending is None:  # refused
            assert handle.status == "aborted"
            assert result.success is False
            assert isinstance(result.reason, str) and result.reason.strip(), goal
            assert _antenna_state(aps) == before, f"a refused goal moved the antenna: {goal}"
            assert _counters(aps) == (accepted, rejected + 1, health_rejected + 1)
            assert aps.health.last_rejection == result.reason
        else:  # accepted: only a well-formed, finite command
            assert goal.axis in (0, 1) and goal.mode in (1, 2), goal
            assert math.isfinite(goal.rate_rad_per_s), goal
            if goal.mode == 1:
                assert math.isfinite(goal.target_rad), goal
            else:
                assert 1 <= goal.steps <= INCREMENTAL_MAX_STEPS and goal.direction in (1, -1), goal
            assert _counters(aps) == (accepted + 1, rejected, health_rejected)
    finally:
        if pending is not None:
            pending.close()
            aps.aps, aps._waiting, aps._accepted = saved_aps, saved_waiting, saved_accepted


@PROPERTY
@given(second=goals)
def test_a_busy_axis_refuses_any_second_goal_without_disturbing_the_slew(aps, second) -> None:
    saved_aps, saved_waiting, saved_accepted = copy.deepcopy(aps.aps), dict(aps._waiting), aps._accepted
    now_rad = aps.aps.dish.pot_angle_rad()
    far = now_rad + (0.1 if now_rad < 0 else -0.1)  # ~46 s at the low rate; never advanced here
    _, _, first = _execute(aps, Slew.Goal(axis=1, mode=1, target_rad=far, rate_rad_per_s=SLEW_RATE_LOW_RAD_PER_S))
    assert first is not None, "the first slew was refused"
    second.axis = 1
    before = _antenna_state(aps)
    handle, result, pending = _execute(aps, second)
    try:
        assert pending is None, f"a second goal on a slewing axis was accepted: {second}"
        assert result.success is False and result.reason.strip()
        assert _antenna_state(aps) == before
    finally:
        for coroutine in (first, pending):
            if coroutine is not None:
                coroutine.close()
        aps.aps, aps._waiting, aps._accepted = saved_aps, saved_waiting, saved_accepted


# --- the JumpTo service (mission_clock) -----------------------------------------------------
@PROPERTY
@given(days=st.one_of(st.floats(-10.0, 500.0), WILD_FLOATS))
def test_jump_moves_the_clock_forward_or_is_refused_with_a_reason(clock, days: float) -> None:
    """In lockstep (the default) an accepted jump is the clock's next step: it is held
    until the step that asked for it is done; a refused one leaves nothing held."""
    clock.clock.now_s = 10.0 * 86400.0  # day 10, well inside the default window
    clock._jump_to_s = None
    before_s, refused = clock.clock.now_s, clock.health.rejected
    response = clock._on_jump(JumpTo.Request(days_from_launch=days), JumpTo.Response())
    assert clock.clock.now_s == before_s  # no participant has answered: the clock holds
    if response.success:
        assert math.isfinite(days) and clock._jump_to_s > before_s
        assert clock._jump_to_s <= clock.clock.end_s
        assert response.reason == ""
    else:
        assert response.reason.strip(), days
        assert clock._jump_to_s is None
        assert clock.health.rejected == refused + 1 and clock.health.last_rejection == response.reason
    assert response.now_days_from_launch == pytest.approx(clock.clock.now_s / 86400.0)


# --- runtime parameter sets (every node) -------------------------------------------------------
PARAM_VALUES = st.one_of(WILD_FLOATS, st.integers(-(2**63), 2**63 - 1), st.text(max_size=8), st.booleans(),
                         st.floats(-1e3, 1e3), st.integers(-100, 1000))


@PROPERTY
@given(data=st.data(), value=PARAM_VALUES)
def test_runtime_parameter_set_is_in_range_or_refused_with_a_reason(all_nodes, data, value) -> None:
    node = all_nodes[data.draw(st.sampled_from(sorted(all_nodes)), label="node")]
    spec = node._specs[data.draw(st.sampled_from(sorted(node._specs)), label="parameter")]
    before = node.get_parameter(spec.name).value
    result = node.set_parameters([Parameter(spec.name, value=value)])[0]
    after = node.get_parameter(spec.name).value
    if result.successful:
        assert not spec.read_only, spec
        assert type(after) is type(spec.default) and _same(after, value)
        if isinstance(after, float):
            assert math.isfinite(after), (spec.name, after)
        if spec.min_value is not None and not isinstance(after, (bool, str)):
            assert spec.min_value <= after <= spec.max_value, (spec.name, after)
        node.set_parameters([Parameter(spec.name, value=before)])  # leave the node as it was
    else:
        assert result.reason.strip(), (spec.name, value)
        assert _same(after, before), (spec.name, value, after)


# --- telemetry into an open calibration pass (calibration) ------------------------------------
def _open_pass(node: Any) -> float:
    """Open the first calibration's pass in the node, as its sequencer would; returns its start, s."""
    from hga_pointing.sequencing.actions import CalibrationPlan
    from hga_pointing.sim.world import Navigation as TrueNavigation

    schedule = node.loop.knowledge.schedule
    cal = schedule.calibrations[0]
    start_s = cal.time_from_launch_s
    plan = CalibrationPlan(number=cal.number, index=1, total=len(schedule.calibrations),
                           day_from_launch=cal.day_from_launch, solution=cal.solution, pattern=cal.pattern.value,
                           start_time_s=start_s, expected_boom_rad=math.nan, expected_dish_rad=math.nan,
                           compensated=True)
    loop = node.loop
    loop.nav = TrueNavigation(WorldConfig.load()).record(start_s)
    loop.current = loop.ground.begin(plan, loop.nav)
    loop.current.on_nav(loop.nav)
    return start_s


def _stamp(time_s: float) -> Any:
    return stamp_from_s(time_s)


def _gimbal_msg(time_s: float, sequence: int, boom: float = 0.1, dish: float = -0.2, moving: bool = False) -> Any:
    msg = GimbalTelemetry(sequence=sequence)
    msg.header.stamp = _stamp(time_s)
    msg.boom.angle_rad, msg.dish.angle_rad = boom, dish
    msg.boom.moving = msg.dish.moving = moving
    return msg


def _attitude_msg(time_s: float, sequence: int, angle: float = 1e-4) -> Any:
    msg = AttitudeTelemetry(sequence=sequence, pitch_rad=angle, yaw_rad=angle, roll_rad=angle)
    msg.header.stamp = _stamp(time_s)
    return msg


def _agc_msg(time_s: float, sequence: int, signal_dbm: float = -130.0, valid: bool = True, band: int = 1) -> Any:
    msg = AgcMeasurement(sequence=sequence, station="DSS-14", band=band, signal_dbm=signal_dbm, averaging_s=5.0,
                         quantisation_step_db=0.1, valid=valid)
    msg.header.stamp = _stamp(time_s)
    return msg


STREAMS = {
    "gimbal": (topics.GIMBAL_TELEMETRY.name, "_gimbal", lambda t, s, x, flag: _gimbal_msg(t, s, x, -x, flag)),
    "attitude": (topics.ATTITUDE_TELEMETRY.name, "_attitude", lambda t, s, x, flag: _attitude_msg(t, s, x)),
    "agc_x": (topics.AGC_X.name, "_agc_pending", lambda t, s, x, flag: _agc_msg(t, s, x, flag)),
}


@st.composite
def stream_inputs(draw: Any) -> list[tuple[str, float, int, float, bool]]:
    """(stream, offset from the pass start s, sequence, value, flag): orderly and disorderly."""
    items = []
    for _ in range(draw(st.integers(1, 25))):
        items.append((draw(st.sampled_from(sorted(STREAMS))),
                      draw(st.one_of(st.integers(-5, 60).map(float), st.floats(-1e6, 1e8))),
                      draw(st.one_of(st.integers(0, 30), SEQUENCES)),
                      draw(st.one_of(st.floats(-3.0, 3.0), st.floats(-140.0, -100.0), WILD_FLOATS)),
                      draw(st.booleans())))
    return items


@contextmanager
def _fresh_calibration() -> Iterator[Any]:
    """A new calibration node per example: no state carried from one example to the next."""
    from hga_pointing.nodes.calibration import CalibrationNode

    node = CalibrationNode()
    try:
        yield node
    finally:
        node.destroy_node()


@PROPERTY
@given(inputs=stream_inputs())
def test_pass_inputs_never_raise_and_a_dropped_sample_changes_no_buffer(ros, inputs) -> None:
    with _fresh_calibration() as calibration:
        _feed_pass(calibration, inputs)


def _feed_pass(calibration: Any, inputs: list[tuple[str, float, int, float, bool]]) -> None:
    start_s = _open_pass(calibration)
    for name, offset_s, sequence, value, flag in inputs:
        topic, buffer_name, make = STREAMS[name]
        time_s = start_s + offset_s
        if not -2**31 < time_s < 2**31 - 1:
            continue
        monitor = calibration.loop.current.monitors[name]
        buffer_before = list(getattr(calibration.loop.current, buffer_name))
        dropped_before, received_before = monitor.dropped, monitor.received
        calibration._on_input(topic, make(time_s, sequence, value, flag))
        calibration.loop.take_inputs(math.inf)  # what the next tick does first
        if monitor.dropped > dropped_before:
            assert monitor.last_problem.strip()
            assert list(getattr(calibration.loop.current, buffer_name)) == buffer_before, (name, time_s, sequence)
            assert monitor.received == received_before
    assert all(isinstance(k, str) and k.strip() for k in calibration.loop.current.rejections)
    for sample in calibration.loop.current.samples:
        observation = sample.observation
        assert all(math.isfinite(v) for v in (observation.signal_dbm, observation.boom_rad, observation.dish_rad,
                                              observation.pitch_rad, observation.yaw_rad, observation.roll_rad))


def _nav_msg(time_s: float, sequence: int, a: float, b: float, c: float, days: float) -> Any:
    nav = Navigation(sequence=sequence, days_from_launch=days, beta_s_rad=a, earth_range_m=b, sun_distance_m=c,
                     earth_cone_rad=a, earth_clock_rad=b, predicted_x_level_dbm=c)
    nav.earth_unit_a = [a, b, c]
    nav.header.stamp = _stamp(time_s)
    return nav


@PROPERTY
@given(values=st.lists(st.tuples(WILD_FLOATS, WILD_FLOATS, WILD_FLOATS), min_size=1, max_size=5),
       sequence=SEQUENCES, days=WILD_FLOATS, open_pass=st.booleans())
def test_calibration_takes_any_navigation_message_without_raising(ros, values, sequence: int, days: float,
                                                                  open_pass: bool) -> None:
    with _fresh_calibration() as calibration:
        start_s = _open_pass(calibration) if open_pass else 1.6e6
        for i, (a, b, c) in enumerate(values):
            calibration._on_input(topics.NAVIGATION.name, _nav_msg(start_s + i, sequence, a, b, c, days))
            calibration.loop.take_inputs(math.inf)
        if open_pass:
            assert all(k.strip() for k in calibration.loop.current.rejections)


# --- the calibration node's own last-input state only takes what the stream checks accept -------
def test_a_stale_gimbal_sample_does_not_replace_the_current_one(ros) -> None:
    with _fresh_calibration() as calibration:
        start_s = _open_pass(calibration)
        calibration._on_input(topics.GIMBAL_TELEMETRY.name, _gimbal_msg(start_s + 10.0, 10, 0.1, -0.2))
        calibration.loop.take_inputs(math.inf)  # a tick between the two (one tick sorts by stamp)
        # Older: the pass drops it.
        calibration._on_input(topics.GIMBAL_TELEMETRY.name, _gimbal_msg(start_s + 5.0, 5, 2.5, 2.5))
        calibration.loop.take_inputs(math.inf)
        assert calibration.loop.current.monitors["gimbal"].dropped == 1
        assert calibration.loop.last_gimbal.time_s == start_s + 10.0


def test_a_dropped_agc_sample_does_not_move_the_agc_frontier(ros) -> None:
    with _fresh_calibration() as calibration:
        start_s = _open_pass(calibration)
        calibration._on_input(topics.AGC_X.name, _agc_msg(start_s + 10.0, 2))
        calibration.loop.take_inputs(math.inf)  # a tick between the two (one tick sorts by stamp)
        calibration._on_input(topics.AGC_X.name, _agc_msg(start_s + 1e7, 2))  # the same sequence again: dropped
        calibration.loop.take_inputs(math.inf)
        assert calibration.loop.current.monitors["agc_x"].dropped == 1
        assert calibration.loop.last_agc_s == start_s + 10.0


def test_a_non_finite_navigation_message_is_not_kept(ros) -> None:
    from hga_pointing.sim.world import Navigation as TrueNavigation

    with _fresh_calibration() as calibration:
        good = TrueNavigation(WorldConfig.load()).record(1.6e6)
        calibration.loop.nav = good
        calibration._on_input(topics.NAVIGATION.name, _nav_msg(1.6e6 + 10.0, 3, math.nan, 1e11, -130.0, math.nan))
        calibration.loop.take_inputs(math.inf)
        assert calibration.loop.nav is good


def test_a_restarted_gimbal_stream_with_an_older_stamp_does_not_raise(ros) -> None:
    with _fresh_calibration() as calibration:
        start_s = _open_pass(calibration)
        calibration._on_input(topics.GIMBAL_TELEMETRY.name, _gimbal_msg(start_s + 100.0, 10, moving=True))
        calibration.loop.take_inputs(math.inf)  # a tick between the two (one tick sorts by stamp)
        # A restart, with an older stamp.
        calibration._on_input(topics.GIMBAL_TELEMETRY.name, _gimbal_msg(start_s + 50.0, 1, moving=False))
        calibration.loop.take_inputs(math.inf)
        assert calibration.loop.current.rejections["stale gimbal telemetry"] == 1


def test_dss14_agc_skips_a_sample_it_cannot_compute(ros) -> None:
    from hga_msgs.msg import AttitudeTruth, GimbalTruth
    from hga_pointing.nodes.dss14_agc import Dss14AgcNode

    node = Dss14AgcNode()
    try:
        t = 1.6e6
        attitude, gimbal = AttitudeTruth(), GimbalTruth()
        attitude.header.stamp = gimbal.header.stamp = _stamp(t)
        node._on_attitude(attitude)
        node._on_gimbal(gimbal)
        assert node.health.rejected == 0 and node._last_t == t
        # a truth sample with a NaN angle: skipped with a reason
        attitude.pitch_rad = float("nan")
        attitude.header.stamp = gimbal.header.stamp = _stamp(t + 1.0)
        node._on_attitude(attitude)
        node._on_gimbal(gimbal)
        assert node.health.rejected == 1 and "skipped" in node.health.last_rejection
    finally:
        node.destroy_node()


def test_usable_verdicts_are_the_documented_ones() -> None:
    """Guards the property above: only OK, GAP and RESTART samples enter a pass's buffers."""
    assert {v.value for v in USABLE} == {"ok", "gap", "restart"}
