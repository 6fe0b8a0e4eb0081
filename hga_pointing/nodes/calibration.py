"""calibration: the ground's calibration sequencer and estimator, as a node.

A thin shell over :class:`~hga_pointing.estimation.ground_loop.GroundLoop`
(the same loop the offline campaign drives): telemetry, AGC and navigation
messages become records fed to the loop; every ``period_s`` of sim time the
loop ticks (in lockstep, at each step of the mission clock), and its outputs
go to the publishers (status, estimate, correction), the Slew action client
(the APS) and the mission clock (a jump).  It subscribes to telemetry, AGC
and navigation only, never to /truth/..., and saves its state to
``state_file`` after every change, so a restarted node continues where it
stopped.

Design notes: docs/design.md, "nodes/calibration.py: the ground node, its outputs and its faults".
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.action import ActionClient
from rclpy.clock import Clock, ClockType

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
from hga_msgs.srv import JumpTo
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
from hga_pointing.nodes.process import run_node
from hga_pointing.nodes.world_params import WORLD_PARAMS, world_from_node
from hga_pointing.records import StatusRecord, stamp_s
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
from hga_pointing.sim.lockstep import SLEW_GOAL, SLEW_RESULT, STAMP_RESOLUTION_S

PARAMS = (
    *WORLD_PARAMS,
    LOCKSTEP_PARAM,
    ParamSpec("period_s", 1.0, "sequencer tick and status period, s of sim time", 0.1, 60.0),
    ParamSpec("short_points", 0, "shortened patterns with this many points (0 = the full patterns)", 0, 20),
    ParamSpec("short_dwell_s", 60.0, "dwell of a shortened pattern's points, s", 20.0, 600.0),
    ParamSpec("max_calibrations", 0, "stop after this many calibrations (0 = the whole schedule)", 0, 100),
    ParamSpec("state_file", "", "where the node saves its state after every change (empty: not saved)"),
    ParamSpec("resume", True, "continue from state_file if it exists"),
    ParamSpec("link_timeout_s", 30.0, "the link is lost when neither the APS telemetry nor the X-band AGC has "
                                      "arrived for this long, s of sim time", 5.0, 600.0),
    ParamSpec("link_min_wall_s", 2.0, "... and for at least this long in wall time, s (a stalled node is not an "
                                      "outage)", 0.0, 60.0),
)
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
        self._sequence = {"estimate": 0, "correction": 0, "acquisition": 0}
        self._save_policy = SavePolicy()
        self._last_tick_s: float | None = None
        self._resumed_tick_s: float | None = None
        """The last tick of the state this node resumed from (s): in lockstep a step at or before it
        was run by the node that saved the state, and is answered without running it again."""
        self._goal_tokens: dict[str, int] = {}
        self._results_applied = 0
        self._next_goal_token = 0
        self._state_path = Path(self.param("state_file")) if self.param("state_file") else None
        self._est_pub = self.create_publisher(CalibrationEstimate, topics.ESTIMATE.name,
                                              qos_profile(topics.ESTIMATE.qos))
        self._status_pub = self.create_publisher(CalibrationStatus, topics.STATUS.name, qos_profile(topics.STATUS.qos))
        self._corr_pub = self.create_publisher(PointingCorrection, topics.CORRECTION.name,
                                               qos_profile(topics.CORRECTION.qos))
        self._acq_pub = self.create_publisher(AcquisitionSearch, topics.ACQUISITION.name,
                                              qos_profile(topics.ACQUISITION.qos))
        self.create_subscription(Navigation, topics.NAVIGATION.name, self._on_nav,
                                 qos_profile(topics.NAVIGATION.qos, SUBSCRIBER_DEPTH))
        self.create_subscription(AttitudeTelemetry, topics.ATTITUDE_TELEMETRY.name, self._on_attitude,
                                 qos_profile(topics.ATTITUDE_TELEMETRY.qos, SUBSCRIBER_DEPTH))
        self.create_subscription(GimbalTelemetry, topics.GIMBAL_TELEMETRY.name, self._on_gimbal,
                                 qos_profile(topics.GIMBAL_TELEMETRY.qos, SUBSCRIBER_DEPTH))
        self.create_subscription(AgcMeasurement, topics.AGC_X.name, self._on_agc,
                                 qos_profile(topics.AGC_X.qos, SUBSCRIBER_DEPTH))
        self._slew = ActionClient(self, Slew, topics.SLEW_ACTION)
        self._server_ready_since_s: float | None = None
        """Wall time (monotonic, s) this client first saw the Slew server ready, in lockstep."""
        self._jump = self.create_client(JumpTo, topics.JUMP_SERVICE)
        if self._state_path is not None and self.param("resume") and self._state_path.is_file():
            try:
                self._restore(json.loads(self._state_path.read_text()))
            except (KeyError, TypeError, ValueError, HgaError) as exc:
                # The file is left as it is: nothing of the campaign is lost by refusing it.
                raise HgaError(f"state file {self._state_path}: cannot resume from it ({type(exc).__name__}: {exc}); "
                               "move it aside to start afresh") from exc
        self._results: list[tuple[str, int, bool, str]] = []
        """Slew results received, waiting for the tick that may see them (lockstep)."""
        if self.param("lockstep"):
            self.join_lockstep(consumes=(topics.NAVIGATION.name, topics.ATTITUDE_TELEMETRY.name,
                                         topics.GIMBAL_TELEMETRY.name, topics.AGC_X.name, SLEW_RESULT),
                               on_step=self._on_tick)
            self.create_timer(MATCH_SETTLE_S / 4.0, self._watch_slew_server,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        else:
            self.ticker = self.create_sim_ticker(self.param("period_s"), self._on_tick)
        self.create_timer(SAVE_PERIOD_WALL_S, self._save_between_ticks, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info("waiting for /clock, /ground/navigation and /spacecraft/aps/telemetry")

    # --- inputs: message -> record -> the loop --------------------------------------
    # In lockstep the loop is fed no wall time: it then decides on sim time alone, as offline.
    @property
    def _lockstep(self) -> bool:
        return self.lockstep is not None

    def _arrival_wall_s(self) -> float | None:
        return None if self._lockstep else self._diag_wall_now_s()

    def _on_nav(self, msg: Navigation) -> None:
        problem = self.loop.feed_nav(nav_record(msg))
        if problem:
            self.health.reject(problem)
        self.lockstep_received(topics.NAVIGATION.name, stamp_s(msg.header))

    def _on_attitude(self, msg: AttitudeTelemetry) -> None:
        self.note_sample(topics.ATTITUDE_TELEMETRY.name)
        self.loop.feed_attitude(attitude_record(msg))
        self.lockstep_received(topics.ATTITUDE_TELEMETRY.name, stamp_s(msg.header))

    def _on_gimbal(self, msg: GimbalTelemetry) -> None:
        self.note_sample(topics.GIMBAL_TELEMETRY.name)
        self.loop.feed_gimbal(gimbal_record(msg), self._arrival_wall_s())
        self.lockstep_received(topics.GIMBAL_TELEMETRY.name, stamp_s(msg.header))

    def _on_agc(self, msg: AgcMeasurement) -> None:
        self.note_sample(topics.AGC_X.name)
        self.loop.feed_agc(agc_record(msg), self._arrival_wall_s())
        self.lockstep_received(topics.AGC_X.name, stamp_s(msg.header))

    # --- the tick: the loop's outputs -> publishers, the Slew client, the log ------------
    def _on_tick(self, now: float) -> None:
        if self._lockstep and self._resumed_tick_s is not None:
            if now < self._resumed_tick_s + STAMP_RESOLUTION_S:
                self.get_logger().info(f"lockstep step at {now:.1f} s: run before the restart (the state was "
                                       f"saved at {self._resumed_tick_s:.1f} s); answered without running it again")
                return
            self._resumed_tick_s = None
        self._last_tick_s = now
        self.mark_running(f"sequencer ticking from {now:.1f} s")
        if self._lockstep:
            # The results the APS sent before this step, in the order they came.
            assert self.lockstep is not None
            due = self.lockstep.due(SLEW_RESULT) - self._results_applied
            for axis, token, success, reason in self._results[:due]:
                self._apply_result(axis, token, success, reason)
            del self._results[:due]
            self._results_applied += due
            outputs = self.loop.tick(now)
        else:
            lagging = self.sim_now_s() - now > 2.0 * float(self.param("period_s"))
            outputs = self.loop.tick(now, wall_s=self._diag_wall_now_s(), lagging=lagging,
                                     actuator_ready=self._slew.server_is_ready())
        for out in outputs:
            self._carry_out(out, now)
        self._save(now)

    def _carry_out(self, out: Any, now: float) -> None:
        log = self.get_logger()
        if isinstance(out, StatusRecord):
            self._status_pub.publish(status_message(out))
        elif isinstance(out, EstimateOut):
            self._sequence["estimate"] += 1
            self._est_pub.publish(estimate_message(out, self._sequence["estimate"]))
        elif isinstance(out, CorrectionOut):
            self._sequence["correction"] += 1
            self._corr_pub.publish(correction_message(out, self._sequence["correction"]))
        elif isinstance(out, IssueCommand):
            self._send(out)
        elif isinstance(out, RequestJump):
            self._request_jump(out.days_from_launch)
        elif isinstance(out, GoalsAbandoned):
            for axis in out.axes:
                self._goal_tokens.pop(axis, None)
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
            self._sequence["acquisition"] += 1
            self._acq_pub.publish(acquisition_message(out.result, self._sequence["acquisition"]))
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
        if self._lockstep:
            self._settle_slew_server()
        if not self._slew.server_is_ready():
            self.loop.command_finished(axis, False, "APS Slew action server not available")
            return
        goal = Slew.Goal(**goal_fields(action.command))
        # One goal per axis at a time; a goal the sequencer abandoned (APS
        # restart, lost result) gets a new token on the axis, so its late
        # answer, if any, is ignored.
        self._next_goal_token += 1
        token = self._next_goal_token
        self._goal_tokens[axis] = token
        future = self._slew.send_goal_async(goal)
        self.lockstep_sent(SLEW_GOAL)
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
        return self._goal_tokens.get(axis) == token

    def _goal_sent(self, future: Any, axis: str, token: int) -> None:
        handle = future.result()
        if not self._current_goal(axis, token):
            return
        if handle is None or not handle.accepted:
            self._goal_tokens.pop(axis, None)
            self.loop.command_finished(axis, False, "goal not accepted by the APS")
            return
        handle.get_result_async().add_done_callback(lambda f, axis=axis, token=token: self._goal_done(f, axis, token))

    def _goal_done(self, future: Any, axis: str, token: int) -> None:
        result = future.result().result
        if self._lockstep:
            self._results.append((axis, token, bool(result.success), str(result.reason)))
            self.lockstep_received(SLEW_RESULT)
            return
        self._apply_result(axis, token, bool(result.success), str(result.reason))

    def _apply_result(self, axis: str, token: int, success: bool, reason: str) -> None:
        if not self._current_goal(axis, token):
            return
        self._goal_tokens.pop(axis, None)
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
        little as possible; what it loses, ``hga-reduce`` recovers from the bag)."""
        if self._state_path is None:
            return
        markers = self.loop.save_marker()
        wall_s = time.monotonic()
        if not self._save_policy.due(*markers, wall_s):
            return
        self._state_path.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(self._state_path, json.dumps(self.loop.to_state_dict(now)))
        self._save_policy.saved(*markers, wall_s, time.monotonic() - wall_s)

    def _save_between_ticks(self) -> None:
        if self._last_tick_s is not None:
            self._save(self._last_tick_s)

    def _restore(self, state: dict[str, Any]) -> None:
        self.loop.restore(state)
        self._resumed_tick_s = float(state["time_s"])
        current = self.loop.current
        self.get_logger().info(
            f"resumed from {self._state_path}: calibration index {self.loop.sequencer.index}, "
            f"{len(current.samples) if current else 0} accepted samples in the open pass")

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
            "goals_pending": str(len(self._goal_tokens)),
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
