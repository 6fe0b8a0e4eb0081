"""calibration: the ground's calibration sequencer and estimator.

Runs the schedule (:class:`~hga_pointing.sequencing.sequencer.CalibrationSequencer`),
commands the APS through the Slew action, asks the mission clock to jump
over the cruise, reduces each pass live
(:class:`~hga_pointing.estimation.pipeline.CalibrationPass` inside
:class:`~hga_pointing.estimation.ground.GroundSegment`) and publishes:

- /ground/calibration/status every second of sim time (latched);
- /ground/calibration/estimate at the start of a pass (its prior), after
  every pattern point (the estimate so far) and at the end (final), latched;
- /ground/calibration/correction once per calibration (latched).

It subscribes to telemetry, AGC and navigation only: never to /truth/...
Its state (ground knowledge, schedule position, the open pass's accepted
samples) is saved to ``state_file`` after every change, so a restarted node
continues where it stopped.

Faults (README, "Reliability: bad input and faults"; the policies are the sequencer's, sequencing/sequencer.py):
the node tells the sequencer's link watch of every APS telemetry and X-band
AGC sample, and whether the Slew action server is available.  When neither
stream has arrived for ``link_timeout_s`` of sim time (and
``link_min_wall_s`` of wall time) the status goes to PHASE_PAUSED with a
message starting "link lost", and /diagnostics turns WARN with
``link_state`` = "lost", ``link_outages`` and ``link_lost_since_s``; when
samples flow again it logs "link restored after N s" and ``link_state`` is
"ok".  An APS restart, a lost goal result and an unavailable APS are dealt
with by the sequencer too; goals it abandons are forgotten here, so a late
answer is ignored.  Also on /diagnostics: ``degraded_points``,
``skipped_commands``, ``actuator_restarts``, ``recoveries``.
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.action import ActionClient
from rclpy.clock import Clock, ClockType

from hga_msgs.action import Slew
from hga_msgs.msg import (
    AgcMeasurement,
    AttitudeTelemetry,
    CalibrationEstimate,
    CalibrationStatus,
    ErrorParameters,
    GimbalTelemetry,
    Navigation,
    PointingCorrection,
)
from hga_msgs.srv import JumpTo
from hga_pointing import topics
from hga_pointing.errors import HgaError
from hga_pointing.estimation.accuracy import earth_pointed_chain
from hga_pointing.estimation.budget import BudgetGeometry, worst_case_budget
from hga_pointing.estimation.campaign import make_ground, make_sequencer
from hga_pointing.estimation.compensation import gimbal_compensation
from hga_pointing.estimation.pipeline import CalibrationPass, PassResult
from hga_pointing.estimation.reduction import PassInputs
from hga_pointing.estimation.scoring import accuracy_at
from hga_pointing.model.error_model import Z10, Z11
from hga_pointing.model.pointing import Solution
from hga_pointing.nodes.common import SUBSCRIBER_DEPTH, HgaNode, ParamSpec, qos_profile, run_node
from hga_pointing.nodes.convert import (
    agc_record,
    attitude_record,
    fill_header,
    gimbal_record,
    goal_fields,
    nav_record,
    status_message,
)
from hga_pointing.nodes.world_params import WORLD_PARAMS, world_from_node
from hga_pointing.sequencing.link import LINK_STREAMS, LinkLost, LinkRestored
from hga_pointing.sequencing.streams import USABLE, StreamMonitor
from hga_pointing.sequencing.save_policy import SAVE_PERIOD_WALL_S, SavePolicy
from hga_pointing.sequencing.sequencer import (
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

FINISH_TIMEOUT_S = 300.0
"""A finished pass waits for its last inputs as long as they keep coming; it is
reduced anyway once they have made no progress for this many sim seconds and
:data:`FINISH_STALL_WALL_S` wall seconds (a stream has died), never because
they lag (a loaded machine at a high speed-up)."""
FINISH_STALL_WALL_S = 20.0
"""Wall seconds without progress of the inputs before a finished pass gives up on them."""

PARAMS = (
    *WORLD_PARAMS,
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


def _parameters(z: np.ndarray) -> ErrorParameters:
    msg = ErrorParameters(z10_per_rad=float(z[Z10]), z11_dbm=float(z[Z11]))
    msg.z1_to_z9_rad = [float(v) for v in z[:9]]
    return msg


class CalibrationNode(HgaNode):
    def __init__(self) -> None:
        super().__init__("calibration", "ground", PARAMS)
        self.world = world_from_node(self)
        short = int(self.param("short_points"))
        self.seq_config = SequencerConfig(shortened_points=short or None,
                                          shortened_dwell_s=float(self.param("short_dwell_s")),
                                          link_timeout_s=float(self.param("link_timeout_s")),
                                          link_min_wall_s=float(self.param("link_min_wall_s")))
        self.ground = make_ground(self.world, self.seq_config)
        self.sequencer = make_sequencer(self.world, self.seq_config)
        self.max_calibrations = int(self.param("max_calibrations")) or None
        self.current: CalibrationPass | None = None
        self.current_prior: tuple[np.ndarray, np.ndarray] | None = None
        self.nav = None
        self.last_gimbal = None
        self._status_seq = 0
        self._estimate_seq = 0
        self._correction_seq = 0
        self._last_point = 0
        self._save_policy = SavePolicy()
        self._last_tick_s: float | None = None
        self._results: list[PassResult] = []
        self._goals_pending = 0
        self._goal_tokens: dict[str, int] = {}
        self._next_goal_token = 0
        self._link_counts: dict[str, int] = {}
        self._finishing: tuple[CalibrationFinished, float] | None = None
        self._finish_progress: tuple[tuple[float, float], float, float] | None = None
        self._inputs = PassInputs()
        self._gimbal_monitor = StreamMonitor(topics.GIMBAL_TELEMETRY.name)
        self._agc_monitor = StreamMonitor(topics.AGC_X.name)
        self._last_agc_s: float | None = None
        self._state_path = Path(self.param("state_file")) if self.param("state_file") else None
        self._est_pub = self.create_publisher(CalibrationEstimate, topics.ESTIMATE.name, qos_profile(topics.ESTIMATE.qos))
        self._status_pub = self.create_publisher(CalibrationStatus, topics.STATUS.name, qos_profile(topics.STATUS.qos))
        self._corr_pub = self.create_publisher(PointingCorrection, topics.CORRECTION.name,
                                               qos_profile(topics.CORRECTION.qos))
        self.create_subscription(Navigation, topics.NAVIGATION.name, self._on_nav,
                                 qos_profile(topics.NAVIGATION.qos, SUBSCRIBER_DEPTH))
        self.create_subscription(AttitudeTelemetry, topics.ATTITUDE_TELEMETRY.name, self._on_attitude,
                                 qos_profile(topics.ATTITUDE_TELEMETRY.qos, SUBSCRIBER_DEPTH))
        self.create_subscription(GimbalTelemetry, topics.GIMBAL_TELEMETRY.name, self._on_gimbal,
                                 qos_profile(topics.GIMBAL_TELEMETRY.qos, SUBSCRIBER_DEPTH))
        self.create_subscription(AgcMeasurement, topics.AGC_X.name, self._on_agc, qos_profile(topics.AGC_X.qos, SUBSCRIBER_DEPTH))
        self._slew = ActionClient(self, Slew, topics.SLEW_ACTION)
        self._jump = self.create_client(JumpTo, topics.JUMP_SERVICE)
        if self._state_path is not None and self.param("resume") and self._state_path.is_file():
            try:
                self._restore(json.loads(self._state_path.read_text()))
            except (KeyError, TypeError, ValueError, HgaError) as exc:
                # The file is left as it is: nothing of the campaign is lost by refusing it.
                raise HgaError(f"state file {self._state_path}: cannot resume from it ({type(exc).__name__}: {exc}); "
                               "move it aside to start afresh") from exc
        self.ticker = self.create_sim_ticker(self.param("period_s"), self._on_tick)
        self.create_timer(SAVE_PERIOD_WALL_S, self._save_between_ticks, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info("waiting for /clock, /ground/navigation and /spacecraft/aps/telemetry")

    # --- inputs --------------------------------------------------------------------
    # Every input goes through PassInputs, as in hga-reduce: a pass that opens
    # after inputs stamped from its start have arrived still gets them.
    def _on_nav(self, msg: Navigation) -> None:
        record = nav_record(msg)
        problem = record.problem()
        if problem:
            # Never the product a pass is opened with; the pass refuses it too
            # (the same rule in hga-reduce), and the bag keeps it.
            self.health.reject(problem)
        else:
            self.nav = record
        self._inputs.feed(self.current, "nav", record)

    def _on_attitude(self, msg: AttitudeTelemetry) -> None:
        self.note_sample(topics.ATTITUDE_TELEMETRY.name)
        self._inputs.feed(self.current, "attitude", attitude_record(msg))

    def _on_gimbal(self, msg: GimbalTelemetry) -> None:
        self.note_sample(topics.GIMBAL_TELEMETRY.name)
        record = gimbal_record(msg)
        # The sequencer's view of the gimbal only moves forward: a stale,
        # duplicate or non-finite sample does not replace it.
        if (self._gimbal_monitor.check(record.sequence, record.time_s) in USABLE
                and math.isfinite(record.boom_rad) and math.isfinite(record.dish_rad)):
            self.last_gimbal = record
        self._inputs.feed(self.current, "gimbal", record)

    def _on_agc(self, msg: AgcMeasurement) -> None:
        self.note_sample(topics.AGC_X.name)
        record = agc_record(msg)
        # Only a sample the stream check accepts moves the frontier the
        # finishing pass waits for (a far-future duplicate must not).
        if record.band == "X" and self._agc_monitor.check(record.sequence, record.time_s) in USABLE:
            self._last_agc_s = record.time_s
        self._inputs.feed(self.current, "agc", record)

    # --- the sequencer tick --------------------------------------------------------------
    def _on_tick(self, now: float) -> None:
        self._last_tick_s = now
        self.mark_running(f"sequencer ticking from {now:.1f} s")
        self._note_link_arrivals(now)
        if self.max_calibrations is not None and self.ground.calibrations_done >= self.max_calibrations:
            self.sequencer.phase = Phase.DONE
            self.sequencer.message = f"stopped after {self.max_calibrations} calibration(s)"
        elif self._finishing is not None:
            self._try_finish(now)
        elif self.sequencer.phase is not Phase.DONE:
            lagging = self.sim_now_s() - now > 2.0 * float(self.param("period_s"))
            for action in self.sequencer.tick(now, self.nav, self.last_gimbal, self.ground.estimate(),
                                              self.ground.backlash_rad, wall_s=self._diag_wall_now_s(),
                                              lagging=lagging, actuator_ready=self._slew.server_is_ready()):
                self._do(action, now)
                if self._finishing is not None:
                    break
        accepted = len(self.current.samples) if self.current else 0
        rejected = sum(self.current.rejections.values()) if self.current else 0
        self._status_seq += 1
        status = self.sequencer.status(now, self._status_seq, accepted, rejected)
        self._status_pub.publish(status_message(status))
        if self.current is not None:
            self.current.on_status(status)
            point = status.point_index
            if point != self._last_point:
                if self._last_point > 0:
                    self._publish_live_estimate(now)
                self._last_point = point
        self._save(now)

    def _note_link_arrivals(self, now: float) -> None:
        """Tell the link watch of the APS telemetry and X-band AGC that arrived since the last tick.

        The input callbacks count every sample on /diagnostics (``note_sample``);
        the counts and the wall time of the last one are read here.
        """
        for stream in LINK_STREAMS:
            tracker = self._diag_inputs.get(stream)
            if tracker is None or tracker.count <= self._link_counts.get(stream, 0):
                continue
            self._link_counts[stream] = tracker.count
            self.sequencer.note_link_sample(stream, now, tracker.last_s)

    def _do(self, action: Any, now: float) -> None:
        if isinstance(action, IssueCommand):
            self._send(action)
        elif isinstance(action, LinkLost):
            self.get_logger().warning(f"{action.message} (timeout {self.sequencer.config.link_timeout_s:g} s); "
                                      f"sequence paused at {now:.1f} s")
        elif isinstance(action, LinkRestored):
            self.get_logger().info(f"{action.message}; degraded points so far {self.sequencer.degraded}")
        elif isinstance(action, GoalsAbandoned):
            for axis in action.axes:
                self._goal_tokens.pop(axis, None)
        elif isinstance(action, Notice):
            # rclpy refuses one call site logging at two severities: one line each.
            if action.warning:
                self.get_logger().warning(action.message)
            else:
                self.get_logger().info(action.message)
        elif isinstance(action, RequestJump):
            self._request_jump(action.days_from_launch)
        elif isinstance(action, CalibrationStarted):
            assert self.nav is not None
            self.current = self.ground.begin(action.plan, self.nav)
            self.current_prior = (self.current.prior_mean, self.current.prior_cov)
            self.current.on_nav(self.nav)
            self._last_point = 0
            self.get_logger().info(
                f"calibration {action.plan.number} ({action.plan.index} of {action.plan.total}) started: day "
                f"{action.plan.day_from_launch:g}, {action.plan.solution.value}, {action.plan.pattern}")
            self._publish_estimate(now, self.current.prior_mean, self.current.prior_cov, used=0, final=False)
        elif isinstance(action, PatternStarted):
            self.get_logger().info(f"pattern {action.plan.pattern} started at {action.start_time_s:.0f} s")
        elif isinstance(action, CalibrationFinished):
            assert self.current is not None
            # Finish once every input stamped up to the end has arrived (the
            # streams lag the clock at high speed-up): the result is then the
            # one hga-reduce gets from the recorded pass.
            self.get_logger().info(f"pattern of calibration {action.plan.number} ended at {now:.1f} s; "
                                   f"degraded points {list(action.degraded_points)}")
            self.current.end(now)
            self._finishing = (action, now)
            self._try_finish(now)

    def _try_finish(self, now: float) -> None:
        assert self._finishing is not None and self.current is not None
        action, end_s = self._finishing
        frontier = self.current.input_frontier_s(self._last_agc_s)
        # Progress: the pass's inputs, or the streams themselves (a stream lagging
        # across a clock jump delivers records stamped before the pass for a while).
        progress = (frontier, self._inputs.newest_s())  # both only grow
        if self._finish_progress is None or progress != self._finish_progress[0]:
            self._finish_progress = (progress, now, time.monotonic())
        _, since_s, since_wall_s = self._finish_progress
        stalled = now - since_s >= FINISH_TIMEOUT_S and time.monotonic() - since_wall_s >= FINISH_STALL_WALL_S
        if not self.current.complete(self._last_agc_s) and not stalled:
            self.sequencer.message = f"reducing calibration {action.plan.number}: waiting for the last samples"
            return
        if stalled and not self.current.complete(self._last_agc_s):
            self.get_logger().warning(
                f"calibration {action.plan.number}: inputs stopped at {frontier:.0f} s, before the end of the pass "
                f"({end_s:.0f} s): reduced without them")
        self._finishing = None
        self._finish_progress = None
        # Stamped with the end of the pass: hga-reduce cuts the recorded pass there.
        result = self.ground.end(self.current, action.degraded_points)
        self._results.append(result)
        self._publish_estimate(end_s, result.mean, result.cov, used=result.samples_used, final=True,
                               result=result)
        self._publish_correction(end_s, result)
        self.get_logger().info(
            f"calibration {action.plan.number} done: {result.samples_used} samples used, "
            f"{result.samples_rejected} rejected, mean NIS {result.mean_nis:.2f}")
        self.current = None
        self.current_prior = None

    def _send(self, action: IssueCommand) -> None:
        axis = action.command.axis
        if not self._slew.server_is_ready():
            self.sequencer.command_finished(axis, False, "APS Slew action server not available")
            return
        goal = Slew.Goal(**goal_fields(action.command))
        # One goal per axis at a time; a goal the sequencer abandoned (APS
        # restart, lost result) gets a new token on the axis, so its late
        # answer, if any, is ignored.
        self._next_goal_token += 1
        token = self._next_goal_token
        self._goal_tokens[axis] = token
        self._goals_pending = len(self._goal_tokens)
        future = self._slew.send_goal_async(goal)
        future.add_done_callback(lambda f, axis=axis, token=token: self._goal_sent(f, axis, token))

    def _current_goal(self, axis: str, token: int) -> bool:
        return self._goal_tokens.get(axis) == token

    def _goal_sent(self, future: Any, axis: str, token: int) -> None:
        handle = future.result()
        if not self._current_goal(axis, token):
            return
        if handle is None or not handle.accepted:
            self._goal_tokens.pop(axis, None)
            self._goals_pending = len(self._goal_tokens)
            self.sequencer.command_finished(axis, False, "goal not accepted by the APS")
            return
        handle.get_result_async().add_done_callback(lambda f, axis=axis, token=token: self._goal_done(f, axis, token))

    def _goal_done(self, future: Any, axis: str, token: int) -> None:
        if not self._current_goal(axis, token):
            return
        self._goal_tokens.pop(axis, None)
        self._goals_pending = len(self._goal_tokens)
        result = future.result().result
        if not result.success:
            self.health.reject(f"{axis}: {result.reason}")
            self.get_logger().warning(f"APS refused a {axis} slew: {result.reason}")
        self.sequencer.command_finished(axis, bool(result.success), str(result.reason))

    def _request_jump(self, days: float) -> None:
        if not self._jump.service_is_ready():
            self.get_logger().info(f"mission clock has no {topics.JUMP_SERVICE}: waiting for day {days:.3f}")
            return
        self._jump.call_async(JumpTo.Request(days_from_launch=float(days)))

    # --- outputs ----------------------------------------------------------------------
    def _publish_live_estimate(self, now: float) -> None:
        assert self.current is not None
        flt, _ = self.current.solve(quick=True)
        self._publish_estimate(now, flt.x, flt.P, used=flt.n_accepted, final=False, mean_nis=flt.mean_nis)

    def _publish_estimate(self, now: float, mean: np.ndarray, cov: np.ndarray, *, used: int, final: bool,
                          result: PassResult | None = None, mean_nis: float = math.nan) -> None:
        plan = self.current.plan if self.current is not None else None
        self._estimate_seq += 1
        msg = CalibrationEstimate(
            calibration_number=plan.number if plan else 0, final=final, value=_parameters(mean),
            sigma=_parameters(np.sqrt(np.maximum(np.diag(cov), 0.0))), samples_used=int(used),
            samples_rejected=int(result.samples_rejected if result else
                                 (sum(self.current.rejections.values()) if self.current else 0)),
            samples_used_total=int(self.ground.samples_used_total + (0 if final else used)),
            mean_nis=float(result.mean_nis if result else mean_nis),
            last_innovation_db=float(result.last_innovation_db if result else math.nan),
            external_backlash_boom_rad=float(self.ground.backlash_rad[0]),
            external_backlash_dish_rad=float(self.ground.backlash_rad[1]),
        )
        # The gap knowledge the pass starts from (hga-reduce reads it from the prior).
        gap_sigma = self.ground.backlash_sigma_rad
        msg.external_backlash_boom_sigma_rad = math.nan if gap_sigma is None else float(gap_sigma[0])
        msg.external_backlash_dish_sigma_rad = math.nan if gap_sigma is None else float(gap_sigma[1])
        msg.covariance = [float(v) for v in np.asarray(cov, dtype=float).ravel()]
        self._est_pub.publish(fill_header(msg, now, "ground", self._estimate_seq))

    def _publish_correction(self, now: float, result: PassResult) -> None:
        plan = result.plan
        nav = self.nav
        if nav is None:
            return
        comp = gimbal_compensation(result.mean, self.world.mounting, nav.earth_unit_a_array, nav.beta_s_rad,
                                   plan.solution)
        acc = accuracy_at(self.world, nav, plan.solution, result.cov, result.mean)
        _, angles = earth_pointed_chain(self.world.mounting, nav.earth_unit_a_array, plan.solution)
        # The ground does not know its residual error until the next
        # calibration; the budget here uses the 3-sigma ellipse semi-major.
        budget = worst_case_budget(BudgetGeometry(self.world.mounting, angles.boom_rad, angles.dish_rad),
                                   acc.ellipse_3sigma.semi_major_rad, self.world.models,
                                   backlash_calibrated=bool(result.backlash) or self.ground.calibrations_done > 2)
        self._correction_seq += 1
        msg = PointingCorrection(
            calibration_number=plan.number, days_from_launch=nav.days_from_launch,
            solution=PointingCorrection.SOLUTION_PRIMARY if plan.solution is Solution.PRIMARY
            else PointingCorrection.SOLUTION_SECONDARY,
            boom_compensation_rad=comp.boom_rad, dish_compensation_rad=comp.dish_rad,
            sigma_dish_rad=acc.sigma_dish_rad, sigma_cross_dish_rad=acc.sigma_cross_dish_rad,
            ellipse_semimajor_1sigma_rad=acc.ellipse_1sigma.semi_major_rad,
            ellipse_semiminor_1sigma_rad=acc.ellipse_1sigma.semi_minor_rad,
            ellipse_orientation_rad=acc.ellipse_1sigma.orientation_rad,
            worst_case_x_rad=math.radians(budget.x_band.total_deg),
            worst_case_s_rad=math.radians(budget.s_band.total_deg),
        )
        self._corr_pub.publish(fill_header(msg, now, "ground", self._correction_seq))

    # --- persistence ------------------------------------------------------------------
    def _save(self, now: float) -> None:
        """Save the state when :class:`~hga_pointing.sequencing.save_policy.SavePolicy`
        says so (also between ticks, from a wall timer, so that a node killed
        while the clock is held or while it catches up with its queue loses as
        little as possible; what it loses, ``hga-reduce`` recovers from the bag)."""
        if self._state_path is None:
            return
        samples = (len(self.current.samples) if self.current else 0) + 1000 * self.ground.calibrations_done
        processed = self.current.processed_agc if self.current else 0
        markers = (self.sequencer.state_marker(), (samples, processed),
                   self._input_count() if self.current is not None else 0)
        wall_s = time.monotonic()
        if not self._save_policy.due(*markers, wall_s):
            return
        state = {
            "time_s": now, "sequencer": self.sequencer.to_state_dict(), "ground": self.ground.to_state_dict(),
            "pass": None if self.current is None else {
                **self.current.to_state_dict(),
                "prior_mean": self.current.prior_mean.tolist(), "prior_cov": self.current.prior_cov.tolist(),
            },
        }
        self._state_path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self._state_path.with_suffix(".tmp")
        tmp.write_text(json.dumps(state))
        os.replace(tmp, self._state_path)
        self._save_policy.saved(*markers, wall_s, time.monotonic() - wall_s)

    def _input_count(self) -> int:
        """Telemetry and AGC samples received so far (the /diagnostics counts)."""
        return sum(tracker.count for key in (topics.ATTITUDE_TELEMETRY.name, topics.GIMBAL_TELEMETRY.name,
                                             topics.AGC_X.name) if (tracker := self._diag_inputs.get(key)))

    def _save_between_ticks(self) -> None:
        if self._last_tick_s is not None:
            self._save(self._last_tick_s)

    def _restore(self, state: dict[str, Any]) -> None:
        self.ground.restore(state["ground"])
        self.sequencer.restore(state["sequencer"], float(state["time_s"]))
        saved = state.get("pass")
        if saved is not None and self.sequencer.plan is not None and self.sequencer.phase is not Phase.WAITING:
            self.current = CalibrationPass(self.sequencer.plan, np.array(saved["prior_mean"]),
                                           np.array(saved["prior_cov"]), self.ground.settings,
                                           self.ground.backlash_rad)
            self.current.restore(saved)
            if self.sequencer.phase is Phase.REDUCING:
                # Killed while the finished pass waited for its last inputs: finish it now.
                end_s = self.sequencer.previous_end_s
                self.current.end(end_s)
                self._finishing = (CalibrationFinished(self.sequencer.plan, tuple(self.sequencer.degraded)), end_s)
        self.get_logger().info(
            f"resumed from {self._state_path}: calibration index {self.sequencer.index}, "
            f"{len(self.current.samples) if self.current else 0} accepted samples in the open pass")

    def fill_diagnostics(self, health) -> None:  # type: ignore[no-untyped-def]
        health.message = f"{self.sequencer.phase.name.lower()}: {self.sequencer.message}"
        health.values.update({
            "phase": self.sequencer.phase.name, "calibrations_done": str(self.ground.calibrations_done),
            "samples_used_total": str(self.ground.samples_used_total),
            "open_pass_samples": str(len(self.current.samples) if self.current else 0),
            "goals_pending": str(self._goals_pending),
        })
        seq = self.sequencer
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
        if self.current is not None:
            for name, monitor in self.current.monitors.items():
                health.values[f"{name}.gaps"] = str(monitor.gaps)
                health.values[f"{name}.lost"] = str(monitor.lost)
                if monitor.last_problem:
                    health.values[f"{name}.last_problem"] = monitor.last_problem


def main() -> int:
    return run_node(CalibrationNode)


if __name__ == "__main__":
    raise SystemExit(main())
