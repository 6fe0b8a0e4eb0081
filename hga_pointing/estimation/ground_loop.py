"""The ground's calibration loop: sequencer, estimator and the open pass, in one place.

One :class:`GroundLoop` is what DSS-14 operations did for Mariner 10
(Section V): it runs the schedule (Table A1) with the
:class:`~hga_pointing.sequencing.sequencer.CalibrationSequencer`, opens a
:class:`~hga_pointing.estimation.pipeline.CalibrationPass` per calibration
with the prior of the :class:`~hga_pointing.estimation.ground.GroundSegment`,
feeds it the telemetry, AGC and navigation, closes it once every input up to
the end of the pattern is in, and hands out the estimate and the Fig. 9
correction.  The calibration node and the offline campaign both drive it:

- :meth:`GroundLoop.feed` takes one input record (what a subscription delivers);
- :meth:`GroundLoop.tick` advances the loop to a sim time and returns what the
  ground does then, as :data:`Output` values (commands, clock jumps,
  messages to publish, log lines);
- :meth:`GroundLoop.command_finished` reports a Slew result;
- :meth:`GroundLoop.to_state_dict` / :meth:`GroundLoop.restore` persist it.

It knows only what the ground may know (:class:`GroundKnowledge`): the
mounting, the Table 3 prior, the schedule and the models, never the truth.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hga_pointing import config as cfg
from hga_pointing.estimation.accuracy import calibration_accuracy, earth_pointed_chain
from hga_pointing.estimation.budget import BudgetGeometry, worst_case_budget
from hga_pointing.estimation.contradiction import Contradiction
from hga_pointing.estimation.ground import GroundSegment, compensation_reset
from hga_pointing.estimation.pass_types import PassResult, PassSettings
from hga_pointing.estimation.pipeline import CalibrationPass
from hga_pointing.estimation.reduction import PassInputs
from hga_pointing.model.agc import ramp_lag_s
from hga_pointing.model.compensation import gimbal_compensation
from hga_pointing.model.frames import HgaMounting
from hga_pointing.model.pointing import Solution
from hga_pointing.records import AgcRecord, AttitudeRecord, GimbalRecord, NavRecord, StatusRecord, wire_time_s
from hga_pointing.sequencing.acquisition import AcquisitionResult
from hga_pointing.sequencing.actions import (
    AcquisitionFinished,
    Action,
    CalibrationFinished,
    CalibrationPlan,
    CalibrationStarted,
    GoalsAbandoned,
    IssueCommand,
    Notice,
    PatternStarted,
    Phase,
    RequestJump,
    SequencerConfig,
)
from hga_pointing.sequencing.link import AGC_STREAM, GIMBAL_STREAM, LinkLost, LinkRestored
from hga_pointing.sequencing.sequencer import CalibrationSequencer
from hga_pointing.sequencing.streams import USABLE, StreamMonitor
from hga_pointing.sim.world import agc_config, transient_config

TELEMETRY_PERIOD_S = 1.0
"""Sim-time period of the spacecraft telemetry the ground reduces (1 s)."""
FINISH_TIMEOUT_S = 300.0
"""A finished pass waits for its last inputs as long as they keep coming; it is
reduced anyway once they have made no progress for this many sim seconds and
:data:`FINISH_STALL_WALL_S` wall seconds (a stream has died), never because
they lag (a loaded machine at a high speed-up)."""
FINISH_STALL_WALL_S = 20.0
"""Wall seconds without progress of the inputs before a finished pass gives up on them."""


@dataclass(frozen=True)
class GroundKnowledge:
    """What the ground may know: the mounting, the prior, the schedule and the models.

    Built from a :class:`~hga_pointing.sim.world.WorldConfig` by :meth:`of`,
    which copies exactly these fields; the truth and the seed stay behind.
    """

    mounting: HgaMounting
    prior_mean: NDArray[np.float64]
    prior_cov: NDArray[np.float64]
    schedule: cfg.Schedule
    models: cfg.Models

    @classmethod
    def of(cls, world: Any) -> GroundKnowledge:
        return cls(world.mounting, np.array(world.prior_mean, dtype=float), np.array(world.prior_cov, dtype=float),
                   world.schedule, world.models)

    @property
    def noise_sigma_db(self) -> float:
        return self.models.measurement_noise.total_db

    def pass_settings(self, sequencer: SequencerConfig | None = None) -> PassSettings:
        """The reduction settings of every pass."""
        f = self.models.filter
        return PassSettings(
            mounting=self.mounting, noise_sigma_db=self.noise_sigma_db, gate_sigma=f.gate_sigma,
            transient=transient_config(self.models), sequencer=sequencer or SequencerConfig(),
            telemetry_period_s=TELEMETRY_PERIOD_S,
            backlash_allowance_rad=(f.backlash_allowance_boom_rad, f.backlash_allowance_dish_rad),
            agc_lag_s=ramp_lag_s(agc_config(self.models)),
            attitude_accel_rad_per_s2=float(np.max(np.abs(self.models.limit_cycle.disturbance_rad_per_s2.as_array()))),
        )

    def ground_segment(self, sequencer: SequencerConfig | None = None) -> GroundSegment:
        return GroundSegment(self.prior_mean, self.prior_cov, self.pass_settings(sequencer),
                             self.models.flip_flop_reset)

    def sequencer(self, config: SequencerConfig | None = None) -> CalibrationSequencer:
        return CalibrationSequencer(self.schedule, self.mounting, config or SequencerConfig(),
                                    compensation_reset(self.models.flip_flop_reset.policy),
                                    acquisition=self.models.acquisition)


# --- what a tick returns --------------------------------------------------------------

@dataclass(frozen=True)
class EstimateOut:
    """A CalibrationEstimate to publish: the pass's prior (``used`` 0), the
    estimate after a pattern point, or the final one."""

    time_s: float
    calibration_number: int
    final: bool
    mean: NDArray[np.float64]
    cov: NDArray[np.float64]
    samples_used: int
    samples_rejected: int
    samples_used_total: int
    mean_nis: float
    last_innovation_db: float
    backlash_rad: tuple[float, float]
    backlash_sigma_rad: tuple[float, float] | None
    prior_cov: NDArray[np.float64]
    """The covariance the pass started from (what the pass has taught is measured against it)."""
    degraded_points: tuple[int, ...] = ()
    """The pattern points degraded so far (the final estimate: the pass's)."""
    contradiction: Contradiction | None = None
    """The final estimate: whether the pass's data contradicted its prior (None before)."""


@dataclass(frozen=True)
class CorrectionOut:
    """The Fig. 9 gimbal compensation of a finished calibration, with its accuracy and Table 4 budget."""

    time_s: float
    calibration_number: int
    days_from_launch: float
    solution: Solution
    boom_compensation_rad: float
    dish_compensation_rad: float
    sigma_dish_rad: float
    sigma_cross_dish_rad: float
    ellipse_semimajor_1sigma_rad: float
    ellipse_semiminor_1sigma_rad: float
    ellipse_orientation_rad: float
    worst_case_x_rad: float
    worst_case_s_rad: float


@dataclass(frozen=True)
class PassOpened:
    plan: CalibrationPlan
    nav: NavRecord


@dataclass(frozen=True)
class PassClosed:
    """A calibration reduced; ``inputs_complete`` False when a stream died before its end."""

    result: PassResult
    end_s: float
    inputs_complete: bool
    frontier_s: float


Output = Action | EstimateOut | CorrectionOut | PassOpened | PassClosed | StatusRecord
"""What :meth:`GroundLoop.tick` returns: sequencer actions the shell carries out
(:class:`IssueCommand`, :class:`RequestJump`, :class:`GoalsAbandoned`), messages
to publish (:class:`EstimateOut`, :class:`CorrectionOut`, the status record),
and events to log (:class:`Notice` among them)."""


class GroundLoop:
    """The ground segment's calibration loop (see the module docstring).

    Args:
        knowledge: what the ground knows.
        sequencer_config: sequencer settings (shortened patterns, link watch).
        max_calibrations: stop after this many calibrations (None: the whole schedule).
    """

    def __init__(self, knowledge: GroundKnowledge, sequencer_config: SequencerConfig | None = None,
                 max_calibrations: int | None = None) -> None:
        self.knowledge = knowledge
        self.sequencer_config = sequencer_config or SequencerConfig()
        self.ground = knowledge.ground_segment(self.sequencer_config)
        self.sequencer = knowledge.sequencer(self.sequencer_config)
        self.max_calibrations = max_calibrations
        self.current: CalibrationPass | None = None
        self.nav: NavRecord | None = None
        self.last_gimbal: GimbalRecord | None = None
        self.inputs = PassInputs()
        self._gimbal_monitor = StreamMonitor(GIMBAL_STREAM)
        self._agc_monitor = StreamMonitor(AGC_STREAM)
        self.last_agc_s: float | None = None
        self._arrivals: dict[str, float | None] = {}
        self._status_seq = 0
        self._last_point = 0
        self._finishing: tuple[CalibrationFinished, float] | None = None
        self._finish_progress: tuple[tuple[float, float], float, float | None] | None = None
        self.fed = 0
        """Input records fed so far (every stream, navigation included)."""
        self._held: list[tuple[str, Any, float | None]] = []
        self.acquisitions: dict[int, AcquisitionResult] = {}
        """Calibration number -> its Earth acquisition search (only the calibrations that searched)."""

    # --- inputs -------------------------------------------------------------------------
    # A record is held until the first tick later than its stamp, then fed in a fixed
    # order (stamp, stream, sequence): the graph delivers the streams of one step in
    # any order, and a tick at t must see the records stamped before t, all of them
    # and no other, whatever the speed (the node graph's lockstep and the offline
    # campaign then feed the loop the same way).
    def feed_nav(self, record: NavRecord) -> str:
        """A navigation product; returns its problem ("" when usable).  An unusable
        product is never the one a pass opens with; the pass refuses it too."""
        self._hold("nav", record, None)
        return record.problem()

    def feed_attitude(self, record: AttitudeRecord) -> None:
        self._hold("attitude", record, None)

    def feed_gimbal(self, record: GimbalRecord, wall_s: float | None = None) -> None:
        """APS telemetry.  The sequencer's view of the gimbal only moves forward: a
        stale, duplicate or non-finite sample does not replace it."""
        self._hold("gimbal", record, wall_s)

    def feed_agc(self, record: AgcRecord, wall_s: float | None = None) -> None:
        """An AGC sample.  Only an X-band sample the stream check accepts moves the
        frontier a finishing pass waits for (a far-future duplicate must not)."""
        self._hold("agc", record, wall_s)

    def _hold(self, kind: str, record: Any, wall_s: float | None) -> None:
        self._held.append((kind, record, wall_s))

    def take_inputs(self, until_s: float) -> None:
        """Feed the held records stamped before ``until_s`` (and any unstamped one), in
        order; every tick starts with it."""
        if not self._held:
            return
        # Stamps are to the nanosecond: compare like with like.
        cut_s = wire_time_s(until_s) if math.isfinite(until_s) else until_s
        due = [h for h in self._held if not h[1].time_s >= cut_s]
        if not due:
            return
        self._held = [h for h in self._held if h[1].time_s >= cut_s]
        due.sort(key=_feed_order)
        for kind, record, wall_s in due:
            self.fed += 1
            if kind == "nav":
                if not record.problem():
                    self.nav = record
            elif kind == "gimbal":
                self._arrivals[GIMBAL_STREAM] = wall_s
                if (self._gimbal_monitor.check(record.sequence, record.time_s) in USABLE
                        and math.isfinite(record.boom_rad) and math.isfinite(record.dish_rad)):
                    self.last_gimbal = record
            elif kind == "agc" and record.band == "X":
                self._arrivals[AGC_STREAM] = wall_s
                if self._agc_monitor.check(record.sequence, record.time_s) in USABLE:
                    self.last_agc_s = record.time_s
                    if math.isfinite(record.signal_dbm):
                        self.sequencer.note_agc(record.time_s, record.signal_dbm)
            self.inputs.feed(self.current, kind, record)

    def command_finished(self, axis: str, success: bool, reason: str = "") -> None:
        """The Slew result (or refusal) of the command on ``axis``."""
        self.sequencer.command_finished(axis, success, reason)

    # --- the tick -------------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self.sequencer.phase is Phase.DONE and self._finishing is None

    def tick(self, now_s: float, *, wall_s: float | None = None, lagging: bool = False,
             actuator_ready: bool = True) -> list[Output]:
        """Advance the ground to sim time ``now_s``.

        Args:
            now_s: the tick's sim time, s.
            wall_s: its wall time (live: the link watch's and the finishing pass's
                wall guards); None offline.
            lagging: the tick is delivered late (the node catching up with the clock).
            actuator_ready: the APS Slew server is there.
        """
        out: list[Output] = []
        self.take_inputs(now_s)
        for stream, arrived_wall_s in self._arrivals.items():
            self.sequencer.note_link_sample(stream, now_s, arrived_wall_s)
        self._arrivals.clear()
        if self.max_calibrations is not None and self.ground.calibrations_done >= self.max_calibrations:
            self.sequencer.phase = Phase.DONE
            self.sequencer.message = f"stopped after {self.max_calibrations} calibration(s)"
        elif self._finishing is not None:
            self._try_finish(now_s, wall_s, out)
        elif self.sequencer.phase is not Phase.DONE:
            for action in self.sequencer.tick(now_s, self.nav, self.last_gimbal, self.ground.estimate(),
                                              self.ground.backlash_rad, wall_s=wall_s, lagging=lagging,
                                              actuator_ready=actuator_ready):
                self._do(action, now_s, wall_s, out)
                if self._finishing is not None:
                    break
        self._status_seq += 1
        status = self.sequencer.status(now_s, self._status_seq, *self.pass_counts())
        out.append(status)
        if self.current is not None:
            self.current.on_status(status)
            point = status.point_index
            if point != self._last_point:
                if self._last_point > 0:
                    out.append(self._live_estimate(now_s))
                self._last_point = point
        return out

    def pass_counts(self) -> tuple[int, int]:
        """Samples accepted and rejected so far in the open pass."""
        if self.current is None:
            return 0, 0
        return len(self.current.samples), sum(self.current.rejections.values())

    def _do(self, action: Action, now_s: float, wall_s: float | None, out: list[Output]) -> None:
        if isinstance(action, CalibrationStarted):
            assert self.nav is not None
            self.current = self.ground.begin(action.plan, self.nav)
            self.current.on_nav(self.nav)
            self._expect_level()
            self._last_point = 0
            out.append(PassOpened(action.plan, self.nav))
            out.append(self._estimate(now_s, self.current.prior_mean, self.current.prior_cov, used=0, final=False))
        elif isinstance(action, CalibrationFinished):
            assert self.current is not None
            out.append(action)
            # Finish once every input stamped up to the end has arrived (the
            # streams lag the clock at high speed-up): the result is then the
            # one hga-reduce gets from the recorded pass.
            self.current.end(now_s)
            self._finishing = (action, now_s)
            self._try_finish(now_s, wall_s, out)
        elif isinstance(action, AcquisitionFinished):
            self.acquisitions[action.result.calibration_number] = action.result
            out.append(action)
        elif isinstance(action, (IssueCommand, RequestJump, GoalsAbandoned, Notice, PatternStarted,
                                 LinkLost, LinkRestored)):
            out.append(action)
        else:  # pragma: no cover - a new action type must be handled here
            raise TypeError(f"ground loop: unhandled sequencer action {action!r}")

    def _expect_level(self) -> None:
        """The open pass's prior z11 is the level the sequencer's acquisition expects."""
        assert self.current is not None
        z11 = len(self.current.prior_mean) - 1
        self.sequencer.expect_level(float(self.current.prior_mean[z11]),
                                    math.sqrt(max(float(self.current.prior_cov[z11, z11]), 0.0)))

    def _try_finish(self, now_s: float, wall_s: float | None, out: list[Output]) -> None:
        assert self._finishing is not None and self.current is not None
        action, end_s = self._finishing
        frontier = self.current.input_frontier_s(self.last_agc_s)
        # Progress: the pass's inputs, or the streams themselves (a stream lagging
        # across a clock jump delivers records stamped before the pass for a while).
        progress = (frontier, self.inputs.newest_s())  # both only grow
        if self._finish_progress is None or progress != self._finish_progress[0]:
            self._finish_progress = (progress, now_s, wall_s)
        _, since_s, since_wall_s = self._finish_progress
        stalled = now_s - since_s >= FINISH_TIMEOUT_S and (
            wall_s is None or since_wall_s is None or wall_s - since_wall_s >= FINISH_STALL_WALL_S)
        complete = self.current.complete(self.last_agc_s)
        if not complete and not stalled:
            self.sequencer.message = f"reducing calibration {action.plan.number}: waiting for the last samples"
            return
        if not complete:
            out.append(Notice(f"calibration {action.plan.number}: inputs stopped at {frontier:.0f} s, before the "
                              f"end of the pass ({end_s:.0f} s): reduced without them"))
        self._finishing = None
        self._finish_progress = None
        # Stamped with the end of the pass: hga-reduce cuts the recorded pass there.
        result = self.ground.end(self.current, action.degraded_points)
        out.append(PassClosed(result, end_s, complete, frontier))
        out.append(self._estimate(end_s, result.mean, result.cov, used=result.samples_used, final=True,
                                  result=result))
        correction = self.correction(end_s, result)
        if correction is not None:
            out.append(correction)
        self.current = None

    # --- outputs -------------------------------------------------------------------------
    def _live_estimate(self, now_s: float) -> EstimateOut:
        assert self.current is not None
        flt, _ = self.current.solve(quick=True)
        return self._estimate(now_s, flt.x, flt.P, used=flt.n_accepted, final=False, mean_nis=flt.mean_nis)

    def _estimate(self, now_s: float, mean: NDArray[np.float64], cov: NDArray[np.float64], *, used: int,
                  final: bool, result: PassResult | None = None, mean_nis: float = math.nan) -> EstimateOut:
        plan = self.current.plan if self.current is not None else None
        rejected = (result.samples_rejected if result else
                    (sum(self.current.rejections.values()) if self.current else 0))
        return EstimateOut(
            time_s=now_s, calibration_number=plan.number if plan else 0, final=final,
            mean=np.array(mean, dtype=float), cov=np.array(cov, dtype=float), samples_used=int(used),
            samples_rejected=int(rejected),
            samples_used_total=int(self.ground.samples_used_total + (0 if final else used)),
            mean_nis=float(result.mean_nis if result else mean_nis),
            last_innovation_db=float(result.last_innovation_db if result else math.nan),
            # The gap knowledge the pass starts from (hga-reduce reads it from the prior).
            backlash_rad=self.ground.backlash_rad, backlash_sigma_rad=self.ground.backlash_sigma_rad,
            prior_cov=np.array(self.current.prior_cov if self.current is not None else cov, dtype=float),
            degraded_points=tuple(result.degraded_points) if result else tuple(self.sequencer.degraded),
            contradiction=result.contradiction if result else None,
        )

    def correction(self, now_s: float, result: PassResult) -> CorrectionOut | None:
        """The Fig. 9 compensation of ``result`` at the latest navigation (None before any)."""
        nav = self.nav
        if nav is None:
            return None
        k = self.knowledge
        plan = result.plan
        comp = gimbal_compensation(result.mean, k.mounting, nav.earth_unit_a_array, nav.beta_s_rad, plan.solution)
        chain, angles = earth_pointed_chain(k.mounting, nav.earth_unit_a_array, plan.solution)
        acc = calibration_accuracy(chain, nav.beta_s_rad, nav.earth_unit_a_array, result.cov, result.mean)
        # The ground does not know its residual error until the next
        # calibration; the budget here uses the 3-sigma ellipse semi-major.
        budget = worst_case_budget(BudgetGeometry(k.mounting, angles.boom_rad, angles.dish_rad),
                                   acc.ellipse_3sigma.semi_major_rad, k.models,
                                   backlash_calibrated=bool(result.backlash) or self.ground.calibrations_done > 2)
        return CorrectionOut(
            time_s=now_s, calibration_number=plan.number, days_from_launch=nav.days_from_launch,
            solution=plan.solution, boom_compensation_rad=comp.boom_rad, dish_compensation_rad=comp.dish_rad,
            sigma_dish_rad=acc.sigma_dish_rad, sigma_cross_dish_rad=acc.sigma_cross_dish_rad,
            ellipse_semimajor_1sigma_rad=acc.ellipse_1sigma.semi_major_rad,
            ellipse_semiminor_1sigma_rad=acc.ellipse_1sigma.semi_minor_rad,
            ellipse_orientation_rad=acc.ellipse_1sigma.orientation_rad,
            worst_case_x_rad=math.radians(budget.x_band.total_deg),
            worst_case_s_rad=math.radians(budget.s_band.total_deg),
        )

    # --- persistence -----------------------------------------------------------------------
    def save_marker(self) -> tuple[Any, Any, int]:
        """What the state worth saving depends on: the sequencer's state, the samples
        decided, and the inputs the open pass holds (a navigation product counts: a
        restarted node never gets one it missed, the topic keeps only the newest)."""
        samples = (len(self.current.samples) if self.current else 0) + 1000 * self.ground.calibrations_done
        processed = self.current.processed_agc if self.current else 0
        return (self.sequencer.state_marker(), (samples, processed),
                self.fed + len(self._held) if self.current is not None else 0)

    def to_state_dict(self, now_s: float) -> dict[str, Any]:
        return {
            "time_s": now_s, "sequencer": self.sequencer.to_state_dict(), "ground": self.ground.to_state_dict(),
            "held": [[kind, dataclasses.asdict(record)] for kind, record, _ in self._held],
            "loop": {
                "nav": None if self.nav is None else dataclasses.asdict(self.nav),
                "last_gimbal": None if self.last_gimbal is None else dataclasses.asdict(self.last_gimbal),
                "last_agc_s": self.last_agc_s, "gimbal_monitor": self._gimbal_monitor.to_state_dict(),
                "agc_monitor": self._agc_monitor.to_state_dict(), "status_sequence": self._status_seq,
                "last_point": self._last_point, "fed": self.fed,
            },
            "acquisitions": [a.to_json() for a in self.acquisitions.values()],
            "pass": None if self.current is None else {
                **self.current.to_state_dict(),
                "prior_mean": self.current.prior_mean.tolist(), "prior_cov": self.current.prior_cov.tolist(),
            },
        }

    def restore(self, state: dict[str, Any]) -> None:
        """Continue from :meth:`to_state_dict`; a pass that was waiting for its last
        inputs when the state was saved is finished at the next tick."""
        self.ground.restore(state["ground"])
        self._held = [(kind, _record_from_dict(kind, fields), None) for kind, fields in state.get("held", [])]
        # The sequencer's view of the spacecraft (the navigation product in effect and the last
        # gimbal telemetry), so that a restart before a pass opens decides as the uninterrupted
        # loop; a state without it (written before it was saved) starts from none, as before.
        loop = state.get("loop") or {}
        self.nav = None if loop.get("nav") is None else _record_from_dict("nav", loop["nav"])
        self.last_gimbal = None if loop.get("last_gimbal") is None else _record_from_dict("gimbal", loop["last_gimbal"])
        self.last_agc_s = loop.get("last_agc_s")
        if "gimbal_monitor" in loop:
            self._gimbal_monitor = StreamMonitor.from_state_dict(loop["gimbal_monitor"])
            self._agc_monitor = StreamMonitor.from_state_dict(loop["agc_monitor"])
        self._status_seq = int(loop.get("status_sequence", 0))
        self._last_point = int(loop.get("last_point", 0))
        self.fed = int(loop.get("fed", 0))
        self.acquisitions = {int(a["calibration"]): AcquisitionResult.from_json(a)
                             for a in state.get("acquisitions", [])}
        self.sequencer.restore(state["sequencer"], float(state["time_s"]))
        saved = state.get("pass")
        if saved is not None and self.sequencer.plan is not None and self.sequencer.phase is not Phase.WAITING:
            self.current = CalibrationPass(self.sequencer.plan, np.array(saved["prior_mean"]),
                                           np.array(saved["prior_cov"]), self.ground.settings,
                                           self.ground.backlash_rad)
            self.current.restore(saved)
            self._expect_level()
            if self.sequencer.phase is Phase.REDUCING:
                end_s = self.sequencer.previous_end_s
                self.current.end(end_s)
                self._finishing = (CalibrationFinished(self.sequencer.plan, tuple(self.sequencer.degraded)), end_s)


_STREAM_ORDER = {"nav": 0, "attitude": 1, "gimbal": 2, "agc": 3}
_RECORD_TYPES = {"nav": NavRecord, "attitude": AttitudeRecord, "gimbal": GimbalRecord, "agc": AgcRecord}


def _feed_order(held: tuple[str, Any, float | None]) -> tuple[float, int, str, int]:
    kind, record, _ = held
    stamp = record.time_s if math.isfinite(record.time_s) else -math.inf
    return stamp, _STREAM_ORDER[kind], getattr(record, "band", ""), int(record.sequence)


def _record_from_dict(kind: str, fields: dict[str, Any]) -> Any:
    """A held record from its saved fields (JSON turned its tuples into lists)."""
    return _RECORD_TYPES[kind](**{k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()})
