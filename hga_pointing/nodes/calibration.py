"""calibration: the ground's calibration sequencer and estimator, as a node.

A thin shell over :class:`~hga_pointing.estimation.ground_loop.GroundLoop`
(the same loop the offline campaign drives): telemetry, AGC and navigation
messages become records fed to the loop; every ``period_s`` of sim time the
loop ticks (in lockstep, at each step of the mission clock), and its outputs
go to the publishers (status, estimate, correction), the Slew action client
(the APS) and the mission clock (a jump).  It subscribes to telemetry, AGC
and navigation only, never to /truth/..., and saves its state to
``state_file`` after every change, so a restarted node continues where it
stopped; in lockstep it also journals what it does between two saves, so a
node killed anywhere is continued exactly (:mod:`hga_pointing.nodes.ground_restart`).

Design notes: docs/design.md, "nodes/calibration.py: the ground node, its outputs and its faults".
"""

from __future__ import annotations

import functools
import json
import math
import time
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.action import ActionClient
from rclpy.clock import Clock, ClockType
from unique_identifier_msgs.msg import UUID

from hga_msgs.action import Slew
from hga_msgs.msg import (
    AcquisitionSearch,
    AgcMeasurement,
    AttitudeTelemetry,
    CalibrationEstimate,
    CalibrationStatus,
    GimbalTelemetry,
    Navigation,
    PointingCorrection,
)
from hga_msgs.srv import JumpTo, Resend
from hga_pointing import topics
from hga_pointing.constants import SECONDS_PER_DAY
from hga_pointing.errors import HgaError
from hga_pointing.estimation.ground_loop import (
    CorrectionOut,
    EstimateOut,
    GroundKnowledge,
    GroundLoop,
    PassClosed,
    PassOpened,
)
from hga_pointing.files import write_text_atomic
from hga_pointing.nodes.common import LOCKSTEP_PARAM, MATCH_SETTLE_S, SUBSCRIBER_DEPTH, HgaNode, ParamSpec, qos_profile
from hga_pointing.nodes.convert import (
    acquisition_message,
    agc_record,
    attitude_record,
    correction_message,
    estimate_message,
    gimbal_record,
    goal_fields,
    nav_record,
    status_message,
)
from hga_pointing.nodes.ground_restart import GroundRestart
from hga_pointing.nodes.process import run_node
from hga_pointing.nodes.world_params import WORLD_PARAMS, world_from_node
from hga_pointing.records import StatusRecord, stamp_ns, stamp_s
from hga_pointing.sequencing.actions import (
    AcquisitionFinished,
    CalibrationFinished,
    GoalsAbandoned,
    IssueCommand,
    Notice,
    PatternStarted,
    RequestJump,
    SequencerConfig,
)
from hga_pointing.sequencing.link import LinkLost, LinkRestored
from hga_pointing.sequencing.save_policy import SAVE_PERIOD_WALL_S, SavePolicy
from hga_pointing.sequencing.shell_state import ShellState
from hga_pointing.sim.lockstep import SLEW_GOAL, SLEW_RESULT, STAMP_RESOLUTION_S

PARAMS = (
    *WORLD_PARAMS,
    LOCKSTEP_PARAM,
    ParamSpec("period_s", 1.0, "sequencer tick and status period, s of sim time", 0.1, 60.0),
    ParamSpec("short_points", 0, "shortened patterns with this many points (0 = the full patterns)", 0, 20),
    ParamSpec("short_dwell_s", 60.0, "dwell of a shortened pattern's points, s", 20.0, 600.0),
    ParamSpec("max_calibrations", 0, "stop after this many calibrations (0 = the whole schedule)", 0, 100),
    ParamSpec("state_file", "", "where the node saves its state after every change (empty: not saved); in "
                                "lockstep its journal goes beside it (<state_file>.journal)"),
    ParamSpec("resume", True, "continue from state_file if it exists"),
    ParamSpec("link_timeout_s", 30.0, "the link is lost when neither the APS telemetry nor the X-band AGC has "
                                      "arrived for this long, s of sim time", 5.0, 600.0),
    ParamSpec("link_min_wall_s", 2.0, "... and for at least this long in wall time, s (a stalled node is not an "
                                      "outage)", 0.0, 60.0),
)
INPUT_TYPES = {topics.NAVIGATION.name: Navigation, topics.ATTITUDE_TELEMETRY.name: AttitudeTelemetry,
               topics.GIMBAL_TELEMETRY.name: GimbalTelemetry, topics.AGC_X.name: AgcMeasurement}
"""The node's inputs: telemetry, AGC and navigation (never /truth/...)."""
NUMBERED = {EstimateOut: "estimate", CorrectionOut: "correction", AcquisitionFinished: "acquisition"}
"""The outputs published with a sequence number of their own kind."""
SERVER_WAIT_S = 30.0
"""In lockstep a step that sends a goal waits this long (wall) for the APS Slew server to be
discovered before it gives up on it."""


class CalibrationNode(HgaNode):
    def __init__(self) -> None:
        super().__init__("calibration", "ground", PARAMS)
        short = int(self.param("short_points"))
        seq_config = SequencerConfig(shortened_points=short or None,
                                     shortened_dwell_s=float(self.param("short_dwell_s")),
                                     link_timeout_s=float(self.param("link_timeout_s")),
                                     link_min_wall_s=float(self.param("link_min_wall_s")))
        self.loop = GroundLoop(GroundKnowledge.of(world_from_node(self)), seq_config,
                               int(self.param("max_calibrations")) or None)
        self.book = ShellState()
        """Message numbers, goals and results in flight, the newest input taken per topic."""
        self._save_policy = SavePolicy()
        self._last_tick_s: float | None = None
        self.resumed_tick_s: float | None = None
        """The last tick of the state this node resumed from (s): in lockstep a step at or before it
        was run by the node that saved the state, and is answered without running it again."""
        self.state_path = Path(self.param("state_file")) if self.param("state_file") else None
        self._est_pub = self.create_publisher(CalibrationEstimate, topics.ESTIMATE.name,
                                              qos_profile(topics.ESTIMATE.qos))
        self._status_pub = self.create_publisher(CalibrationStatus, topics.STATUS.name, qos_profile(topics.STATUS.qos))
        self._corr_pub = self.create_publisher(PointingCorrection, topics.CORRECTION.name,
                                               qos_profile(topics.CORRECTION.qos))
        self._acq_pub = self.create_publisher(AcquisitionSearch, topics.ACQUISITION.name,
                                              qos_profile(topics.ACQUISITION.qos))
        self._feeds = {topics.NAVIGATION.name: self._feed_nav, topics.ATTITUDE_TELEMETRY.name: self._feed_attitude,
                       topics.GIMBAL_TELEMETRY.name: self._feed_gimbal, topics.AGC_X.name: self._feed_agc}
        for topic, msg_type in INPUT_TYPES.items():
            self.create_subscription(msg_type, topic, functools.partial(self._on_input, topic),
                                     qos_profile(topics.by_name(topic).qos, SUBSCRIBER_DEPTH))
        self._slew = ActionClient(self, Slew, topics.SLEW_ACTION)
        self._server_ready_since_s: float | None = None
        """Wall time (monotonic, s) this client first saw the Slew server ready, in lockstep."""
        self._jump = self.create_client(JumpTo, topics.JUMP_SERVICE)
        state = self._read_state()
        if self.param("lockstep"):
            self.join_lockstep(consumes=(*INPUT_TYPES, SLEW_RESULT), on_step=self.run_tick)
            self.create_timer(MATCH_SETTLE_S / 4.0, self._watch_slew_server,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        else:
            self.ticker = self.create_sim_ticker(self.param("period_s"), self.run_tick)
        self._resend_clients: dict[str, Any] = {}
        self.restart = GroundRestart(self, INPUT_TYPES)
        replayable = False
        if state is not None:
            replayable = self._restore(state)
        self.restart.start(resumed=state is not None, replayable=replayable)
        self.create_timer(SAVE_PERIOD_WALL_S, self._save_between_ticks, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info("waiting for /clock, /ground/navigation and /spacecraft/aps/telemetry")

    # --- inputs: message -> record -> the loop --------------------------------------
    # In lockstep the loop is fed no wall time: it then decides on sim time alone, as offline.
    @property
    def _lockstep(self) -> bool:
        return self.lockstep is not None

    def _arrival_wall_s(self) -> float | None:
        return None if self._lockstep else self._diag_wall_now_s()

    def _on_input(self, topic: str, msg: Any) -> None:
        if not self.restart.hold_input(topic, msg):
            self.take_input(topic, msg)

    def take_input(self, topic: str, msg: Any, resent: bool = False) -> bool:
        """One input message: to the loop, to the journal, counted for the step; False if it was
        taken already (in lockstep: :meth:`~hga_pointing.sequencing.shell_state.ShellState.taken_already`;
        ``resent``: resent by its writer, or held while a restarted node recovered)."""
        if self._lockstep and self.book.taken_already(topic, stamp_ns(msg.header.stamp), int(msg.sequence), resent):
            return False
        self._feeds[topic](msg)
        self.restart.journal_input(topic, msg)
        self.lockstep_received(topic, stamp_s(msg.header))
        return True

    def _feed_nav(self, msg: Navigation) -> None:
        problem = self.loop.feed_nav(nav_record(msg))
        if problem:
            self.health.reject(problem)

    def _feed_attitude(self, msg: AttitudeTelemetry) -> None:
        self.note_sample(topics.ATTITUDE_TELEMETRY.name)
        self.loop.feed_attitude(attitude_record(msg))

    def _feed_gimbal(self, msg: GimbalTelemetry) -> None:
        self.note_sample(topics.GIMBAL_TELEMETRY.name)
        self.loop.feed_gimbal(gimbal_record(msg), self._arrival_wall_s())

    def _feed_agc(self, msg: AgcMeasurement) -> None:
        self.note_sample(topics.AGC_X.name)
        self.loop.feed_agc(agc_record(msg), self._arrival_wall_s())

    # --- the tick: the loop's outputs -> publishers, the Slew client, the log ------------
    def run_tick(self, now: float) -> None:
        replaying = self.restart.replaying
        if self._lockstep and self.resumed_tick_s is not None and not replaying:
            if now < self.resumed_tick_s + STAMP_RESOLUTION_S:
                self.get_logger().info(f"lockstep step at {now:.1f} s: run before the restart (the state was "
                                       f"saved at {self.resumed_tick_s:.1f} s); answered without running it again")
                return
            self.resumed_tick_s = None
        self._last_tick_s = now
        self.mark_running(f"sequencer ticking from {now:.1f} s")
        if self._lockstep:
            # The results the APS sent before this step, in the order they came.
            assert self.lockstep is not None
            gate = self.lockstep.to_state() if self.restart.journal is not None else {}
            due = self.lockstep.due(SLEW_RESULT) - self.book.results_applied
            for axis, token, success, reason in self.book.results[:due]:
                self._apply_result(axis, token, success, reason)
            del self.book.results[:due]
            self.book.results_applied += due
            outputs = self.loop.tick(now)
        else:
            lagging = self.sim_now_s() - now > 2.0 * float(self.param("period_s"))
            outputs = self.loop.tick(now, wall_s=self._diag_wall_now_s(), lagging=lagging,
                                     actuator_ready=self._slew.server_is_ready())
        for out in outputs:
            self._carry_out(out, now)
        if self._lockstep and not replaying:
            self.restart.journal_step(now, gate)
            self._save(now)
        elif not self._lockstep:
            self._save(now)

    def _carry_out(self, out: Any, now: float) -> None:
        if isinstance(out, IssueCommand):
            self._send(out)
        elif isinstance(out, RequestJump):
            self._request_jump(out.days_from_launch)
        elif isinstance(out, GoalsAbandoned):
            self.book.abandon(out.axes)
        kind = NUMBERED.get(type(out))
        if kind is not None:
            self.book.sequence[kind] += 1
        if not self.restart.replaying:
            # A replayed step changes this node as the killed one's did; it published, logged already.
            self._report(out, now)

    def _report(self, out: Any, now: float) -> None:
        log = self.get_logger()
        if isinstance(out, StatusRecord):
            self._status_pub.publish(status_message(out))
        elif isinstance(out, EstimateOut):
            self._est_pub.publish(estimate_message(out, self.book.sequence["estimate"]))
        elif isinstance(out, CorrectionOut):
            self._corr_pub.publish(correction_message(out, self.book.sequence["correction"]))
        elif isinstance(out, LinkLost):
            log.warning(f"{out.message} (timeout {self.loop.sequencer.config.link_timeout_s:g} s); "
                        f"sequence paused at {now:.1f} s")
        elif isinstance(out, LinkRestored):
            log.info(f"{out.message}; degraded points so far {self.loop.sequencer.degraded}")
        elif isinstance(out, Notice):
            # rclpy refuses one call site logging at two severities: one line each.
            if out.warning:
                log.warning(out.message)
            else:
                log.info(out.message)
        elif isinstance(out, PassOpened):
            plan = out.plan
            log.info(f"calibration {plan.number} ({plan.index} of {plan.total}) started: day "
                     f"{plan.day_from_launch:g}, {plan.solution.value}, {plan.pattern}")
        elif isinstance(out, PatternStarted):
            log.info(f"pattern {out.plan.pattern} started at {out.start_time_s:.0f} s about boom "
                     f"{math.degrees(out.plan.expected_boom_rad):.3f} deg, dish "
                     f"{math.degrees(out.plan.expected_dish_rad):.3f} deg")
        elif isinstance(out, AcquisitionFinished):
            self._acq_pub.publish(acquisition_message(out.result, self.book.sequence["acquisition"]))
            self._publish_diagnostics()  # the search's end at once (its Notice logs it)
        elif isinstance(out, CalibrationFinished):
            log.info(f"pattern of calibration {out.plan.number} ended at {now:.1f} s; "
                     f"degraded points {list(out.degraded_points)}")
        elif isinstance(out, PassClosed):
            result = out.result
            log.info(f"calibration {result.plan.number} done: {result.samples_used} samples used, "
                     f"{result.samples_rejected} rejected, mean NIS {result.mean_nis:.2f}")
            verdict = result.contradiction
            if verdict is not None and verdict.contradicted:
                log.warning(f"calibration {result.plan.number}: {verdict.summary()}")
                self._publish_diagnostics()  # the WARN at once, not at the next 1-Hz update

    # --- the Slew action client -----------------------------------------------------------
    def _send(self, action: IssueCommand) -> None:
        axis = action.command.axis
        # One goal per axis at a time; a goal the sequencer abandoned (APS
        # restart, lost result) gets a new token on the axis, so its late
        # answer, if any, is ignored.
        token = self.book.new_token()
        fields = goal_fields(action.command)
        replayed = self.restart.goal_again(token)
        if replayed is None and self.restart.replaying:
            # Not in the journal, which has every goal before it leaves: sent, for all this node
            # knows, under the UUID of its token; the APS is asked for its result.
            self.get_logger().warning(f"journal: goal {token} ({axis}) of a replayed step not journaled")
            replayed = True
            self.book.goals_out.setdefault(token, [axis, self.book.goal_uuid(token), fields])
        if replayed is not None:
            # Sent, or found the server missing, by the node this one replaced.
            if replayed:
                self.book.goal_tokens[axis] = token
                if not self.restart.replaying:
                    self.lockstep_sent(SLEW_GOAL)  # its step was never answered: counted now
            else:
                self.loop.command_finished(axis, False, "APS Slew action server not available")
            return
        if self._lockstep:
            self._settle_slew_server()
        if not self._slew.server_is_ready():
            self.restart.journal_goal(token, axis, "", fields, sent=False)
            self.loop.command_finished(axis, False, "APS Slew action server not available")
            return
        goal_id = self.book.goal_uuid(token)
        self.book.goal_tokens[axis] = token
        self.book.goals_out[token] = [axis, goal_id, fields]
        self.restart.journal_goal(token, axis, goal_id, fields, sent=True)  # before it leaves: see GroundRestart
        self.send_goal(axis, token, goal_id, fields)
        self.lockstep_sent(SLEW_GOAL)

    def send_goal(self, axis: str, token: int, goal_id: str, fields: dict[str, Any]) -> None:
        """Send goal ``token`` (UUID ``goal_id``) to the APS; its result comes to :meth:`result_in`."""
        future = self._slew.send_goal_async(Slew.Goal(**fields), goal_uuid=UUID(uuid=list(bytes.fromhex(goal_id))))
        future.add_done_callback(lambda f, axis=axis, token=token: self._goal_sent(f, axis, token))

    def _watch_slew_server(self) -> None:
        if not self._slew.server_is_ready():
            self._server_ready_since_s = None
        elif self._server_ready_since_s is None:
            self._server_ready_since_s = time.monotonic()

    def _settle_slew_server(self) -> None:
        """In lockstep the step waits (the clock shows it) until the APS Slew server has been
        matched for :data:`MATCH_SETTLE_S`, so that a goal is not lost to discovery.

        ``server_is_ready`` is this client's side of the match; the server's readers and
        writers match this client separately, a little later, and a goal sent in between
        is lost or never answered (the APS would then wait for it at its next step).  A
        ground node that has just joined sends its first goal right after the jump."""
        if not self._slew.server_is_ready():
            self._slew.wait_for_server(timeout_sec=SERVER_WAIT_S)
        self._watch_slew_server()
        if self._server_ready_since_s is None:
            return
        wait_s = self._server_ready_since_s + MATCH_SETTLE_S - time.monotonic()
        if wait_s > 0.0:
            time.sleep(wait_s)

    def _current_goal(self, axis: str, token: int) -> bool:
        return self.book.goal_tokens.get(axis) == token

    def _goal_sent(self, future: Any, axis: str, token: int) -> None:
        handle = future.result()
        if not self._current_goal(axis, token):
            return
        if handle is None or not handle.accepted:
            self.book.goals_out.pop(token, None)
            self.book.goal_tokens.pop(axis, None)
            self.loop.command_finished(axis, False, "goal not accepted by the APS")
            return
        handle.get_result_async().add_done_callback(lambda f, axis=axis, token=token: self._goal_done(f, axis, token))

    def _goal_done(self, future: Any, axis: str, token: int) -> None:
        result = future.result().result
        self.result_in(axis, token, bool(result.success), str(result.reason))

    def result_in(self, axis: str, token: int, success: bool, reason: str) -> None:
        """The result of goal ``token`` has come (from the APS, or from the journal replayed)."""
        if self.book.goals_out.pop(token, None) is None and not self.restart.replaying:
            return  # had come already: asked again after a restart, answered twice
        self.restart.journal_result(axis, token, success, reason)
        if self._lockstep:
            self.book.results.append((axis, token, success, reason))
            self.lockstep_received(SLEW_RESULT)
            return
        self._apply_result(axis, token, success, reason)

    def _apply_result(self, axis: str, token: int, success: bool, reason: str) -> None:
        if not self._current_goal(axis, token):
            return
        self.book.goal_tokens.pop(axis, None)
        if not success:
            self.health.reject(f"{axis}: {reason}")
            self.get_logger().warning(f"APS refused a {axis} slew: {reason}")
        self.loop.command_finished(axis, success, reason)

    def _request_jump(self, days: float) -> None:
        if self._lockstep:
            self.lockstep_jump_to_s = float(days) * SECONDS_PER_DAY  # the answers carry it until the clock has jumped
            return
        if not self._jump.service_is_ready():
            self.get_logger().info(f"mission clock has no {topics.JUMP_SERVICE}: waiting for day {days:.3f}")
            return
        self._jump.call_async(JumpTo.Request(days_from_launch=float(days)))

    # --- persistence ------------------------------------------------------------------
    def _save(self, now: float) -> None:
        """Save the state when :class:`~hga_pointing.sequencing.save_policy.SavePolicy`
        says so (also between ticks, from a wall timer, so that a node killed
        while the clock is held or while it catches up with its queue loses as
        little as possible; in lockstep the journal holds what came after, and
        free-running, ``hga-reduce`` recovers it from the bag).  Not while a
        restarted node recovers what its predecessor lost."""
        if self.state_path is None or self.lockstep_hold is not None:
            return
        markers = self.loop.save_marker()
        wall_s = time.monotonic()
        if not self._save_policy.due(*markers, wall_s):
            return
        self.state_path.parent.mkdir(parents=True, exist_ok=True)
        state = self.loop.to_state_dict(now)
        state["node"] = self._node_state()
        write_text_atomic(self.state_path, json.dumps(state))
        self.restart.saved()
        self._save_policy.saved(*markers, wall_s, time.monotonic() - wall_s)

    def _save_between_ticks(self) -> None:
        if self._last_tick_s is not None:
            self._save(self._last_tick_s)

    def _node_state(self) -> dict[str, Any]:
        """The shell's own state: message sequences, goals and results in flight, lockstep counts."""
        state: dict[str, Any] = {**self.book.to_dict(), **self.restart.to_state()}
        if self.lockstep is not None:
            state["lockstep"] = self.lockstep_state()
        return state

    def _read_state(self) -> dict[str, Any] | None:
        if self.state_path is None or not self.param("resume") or not self.state_path.is_file():
            return None
        try:
            return json.loads(self.state_path.read_text())
        except ValueError as exc:
            raise HgaError(f"state file {self.state_path}: cannot resume from it (not JSON: {exc}); "
                           "move it aside to start afresh") from exc

    def _restore(self, state: dict[str, Any]) -> bool:
        """Continue from a saved state; True if it holds this node's lockstep side too, so that
        its journal can be replayed on it."""
        try:
            self.loop.restore(state)
            self.resumed_tick_s = float(state["time_s"])
            node = state.get("node") or {}
            if node:
                self.book = ShellState.from_dict(node)
                self.restart.restore(node)
            replayable = self.lockstep is not None and "lockstep" in node
            if replayable:
                self.restore_lockstep(node["lockstep"])
        except (KeyError, TypeError, ValueError, HgaError) as exc:
            # The file is left as it is: nothing of the campaign is lost by refusing it.
            raise HgaError(f"state file {self.state_path}: cannot resume from it ({type(exc).__name__}: {exc}); "
                           "move it aside to start afresh") from exc
        current = self.loop.current
        self.get_logger().info(
            f"resumed from {self.state_path}: calibration index {self.loop.sequencer.index}, "
            f"{len(current.samples) if current else 0} accepted samples in the open pass")
        return replayable

    def resend_client(self, service: str) -> Any:
        """A client of a writer's ``~/resend`` (one per service name)."""
        client = self._resend_clients.get(service)
        if client is None:
            client = self._resend_clients[service] = self.create_client(Resend, service)
        return client

    def _fill_acquisition(self, health) -> None:  # type: ignore[no-untyped-def]
        """Searching for the Earth, or a search that found nothing, is a WARN: the antenna is off it."""
        values, warning = _acquisition_values(self.loop)
        health.values.update(values)
        if warning:
            health.level = DiagnosticStatus.WARN
            health.message += f"; {warning}"

    def fill_diagnostics(self, health) -> None:  # type: ignore[no-untyped-def]
        loop = self.loop
        health.message = f"{loop.sequencer.phase.name.lower()}: {loop.sequencer.message}"
        health.values.update({
            "phase": loop.sequencer.phase.name, "calibrations_done": str(loop.ground.calibrations_done),
            "samples_used_total": str(loop.ground.samples_used_total),
            "open_pass_samples": str(len(loop.current.samples) if loop.current else 0),
            "goals_pending": str(len(self.book.goal_tokens)),
        })
        seq = loop.sequencer
        link = seq.link
        assert link is not None
        outage = link.current
        health.values.update({
            "link_state": link.state, "link_outages": str(len(link.outages)),
            "link_lost_since_s": "" if outage is None else f"{outage.start_s:.1f}",
            "link_timeout_s": f"{link.timeout_s:g}",
            "degraded_points": ",".join(str(p) for p in seq.degraded),
            "skipped_commands": str(seq.skipped_commands), "actuator_restarts": str(seq.actuator_restarts),
            "recoveries": str(seq.recoveries),
        })
        health.level = DiagnosticStatus.WARN if link.lost else DiagnosticStatus.OK
        last = loop.ground.results[-1] if loop.ground.results else None
        verdict = last.contradiction if last is not None else None
        health.values["prior_contradicted"] = "false"
        if last is not None and verdict is not None and verdict.contradicted:
            # The last finished calibration's data contradicted its prior: WARN until the next one.
            health.values["prior_contradicted"] = f"calibration {last.plan.number}"
            health.values["prior_check"] = verdict.summary()
            health.level = DiagnosticStatus.WARN
            health.message += f"; calibration {last.plan.number}: {verdict.summary()}"
        self._fill_acquisition(health)
        if loop.current is not None:
            for name, monitor in loop.current.monitors.items():
                health.values[f"{name}.gaps"] = str(monitor.gaps)
                health.values[f"{name}.lost"] = str(monitor.lost)
                if monitor.last_problem:
                    health.values[f"{name}.last_problem"] = monitor.last_problem


def _acquisition_values(loop: GroundLoop) -> tuple[dict[str, str], str]:
    """The /diagnostics keys of the Earth acquisition, and a WARN message ('' when none is due)."""
    search = loop.sequencer.search
    if search is not None:
        best = max((p.level_dbm for p in search.probes if math.isfinite(p.level_dbm)), default=math.nan)
        return ({"acquisition": "searching", "acquisition_probes": f"{len(search.probes)} of {search.lattice_size}",
                 "acquisition_best_dbm": f"{best:.2f}", "acquisition_threshold_dbm": f"{search.threshold_dbm:.2f}"},
                f"calibration {search.calibration_number}: no main lobe at the expected direction, "
                f"searching ({search.describe()})")
    plan = loop.sequencer.plan
    result = loop.acquisitions.get(plan.number) if plan is not None else None
    if result is None:
        return {"acquisition": "none"}, ""
    values = {"acquisition": "found" if result.found else "not found", "acquisition_result": result.summary()}
    return values, "" if result.found else result.summary()


def main() -> int:
    return run_node(CalibrationNode)


if __name__ == "__main__":
    raise SystemExit(main())
