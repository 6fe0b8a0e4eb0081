"""The ground's reduction of a calibration pass: AGC + telemetry -> estimate.

One :class:`CalibrationPass` per calibration (settings :class:`PassSettings`, outcome :class:`PassResult`).
It is fed records (live from topics, from a bag, or from the offline loop) and decides deterministically
from their *contents*, never from their arrival order, so the live node, ``hga-reduce`` on the recorded
bag and the offline campaign accept the same samples and get the same estimate.  Each X-band AGC sample
(Section IV) is checked, screened for transients and for level (above the boresight level, or below the
main lobe, Section II), paired with the telemetry of its 5-s window and assigned by its point: pointing
points (memo: 1, 2, 3, 5, 7, 8, 9) to the Eq. 13 Kalman filter, backlash points (4, 5, 6, 7) to the
external-backlash solution, solved jointly with z1..z11 at the end of the pass; a pass whose data
contradict the prior is solved again from a wider prior.

Design notes: docs/design.md, "estimation/pipeline.py: the reduction of a pass".
"""

from __future__ import annotations

import math
from collections import Counter, deque
from dataclasses import dataclass, field, replace
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from hga_pointing.constants import (
    FINE_POT_RESOLUTION_RAD,
    MAIN_LOBE_CALIBRATION_DB,
    PITCH_YAW_TELEMETRY_RESOLUTION_RAD,
    POSITION_MODE_RESOLUTION_RAD,
    ROLL_TELEMETRY_RESOLUTION_RAD,
)
from hga_pointing.errors import HgaError, MeasurementError
from hga_pointing.estimation.backlash import (
    JointSolution,
    SidedObservation,
    quantisation_covariance,
    side_offset_rad,
    solve_joint,
)
from hga_pointing.estimation.contradiction import (
    INFLATION_LADDER,
    MIN_COUNT,
    MISPLACED_MARGIN_DB,
    Contradiction,
    assess,
    widened_prior,
)
from hga_pointing.estimation.filter import CalibrationFilter
from hga_pointing.estimation.measurement import (
    Observation,
    geometry_batch,
    jacobian_batch,
    signal_from_geometry,
)
from hga_pointing.model.agc import AgcSample, validate_sample
from hga_pointing.model.compensation import compensated_angles
from hga_pointing.model.error_model import Z11
from hga_pointing.model.frames import HgaMounting
from hga_pointing.records import AgcRecord, AttitudeRecord, GimbalRecord, NavRecord, StatusRecord, flat_dict
from hga_pointing.sequencing.actions import CalibrationPlan, Phase, SequencerConfig
from hga_pointing.sequencing.legs import pattern_points
from hga_pointing.sequencing.patterns import PatternPoint
from hga_pointing.sequencing.streams import USABLE, StreamMonitor
from hga_pointing.sequencing.transients import TransientConfig, TransientRejector

HISTORY_S = 120.0
"""Telemetry kept for pairing, s."""
MIN_BACKLASH_SAMPLES = 6
"""Samples needed at each of the two points of a backlash pair for the pass
to report a measured gap (the joint solution always updates the ground's
knowledge of the gap, however little the pass told about it)."""
MIN_JOINT_POINTS = 3
"""Pointing points with accepted samples needed before the gap is estimated."""
MIN_GAP_SIGMA_RAD = 1.0e-4
"""Floor of a gap prior sigma, rad (a zero allowance is not a certainty)."""
QUANTISATION_SIGMA = 1.0 / math.sqrt(12.0)
"""1-sigma of a uniform quantisation error, in quanta."""
TELEMETRY_SIGMA_RAD = (
    PITCH_YAW_TELEMETRY_RESOLUTION_RAD * QUANTISATION_SIGMA,
    PITCH_YAW_TELEMETRY_RESOLUTION_RAD * QUANTISATION_SIGMA,
    ROLL_TELEMETRY_RESOLUTION_RAD * QUANTISATION_SIGMA,
)
"""Attitude telemetry resolution noise (pitch, yaw, roll), rad."""
POT_SIGMA_RAD = FINE_POT_RESOLUTION_RAD * QUANTISATION_SIGMA
"""Fine-pot resolution noise, rad."""
RESCREENS = 3
"""Level re-screenings of a contradicted pass's solution (until its samples stay the same)."""
REASON_ABOVE_LEVEL = "above boresight level"
REASON_BELOW_MAIN_LOBE = "below the main lobe"
SEARCH_SIGMAS = np.arange(-3.0, 3.01, 0.5)
"""Coarse search grid over z7 and z9, in prior sigmas."""
BRIGHTEST_MIN_OFFSET_RAD = math.radians(0.5)
"""The brightest sample's angles off the prior's compensated angles before a second grid is laid there."""
_Telemetry = TypeVar("_Telemetry", AttitudeRecord, GimbalRecord, NavRecord, StatusRecord)
"""A record kept in one of a pass's time-ordered input buffers."""


@dataclass(frozen=True)
class PassSettings:
    """Ground-side settings of the reduction.

    Attributes:
        mounting: HGA clock/cone.
        noise_sigma_db: 1-sigma noise of one AGC sample (0.172 dB).
        gate_sigma: innovation gate of the filter.
        transient: transient-rejection settings.
        sequencer: pattern settings (shortened patterns in tests).
        validity_k_sigma: "physically impossible" above the boresight level.
        telemetry_period_s: nominal telemetry period.
        estimate_backlash: estimate the external backlash jointly with z.
        adapt_to_contradiction: solve a pass whose data contradict its prior
            again from a wider prior (:mod:`hga_pointing.estimation.contradiction`).
        backlash_allowance_rad: (boom, dish) external backlash the ground
            expects before it has measured it: the gap prior is
            N(allowance, allowance^2) until a calibration has estimated it.
    """

    mounting: HgaMounting
    noise_sigma_db: float
    gate_sigma: float
    transient: TransientConfig
    sequencer: SequencerConfig = field(default_factory=SequencerConfig)
    validity_k_sigma: float = 5.0
    telemetry_period_s: float = 1.0
    estimate_backlash: bool = True
    backlash_allowance_rad: tuple[float, float] = (0.0, 0.0)
    adapt_to_contradiction: bool = True


@dataclass(frozen=True)
class PointSample:
    """An accepted AGC sample with its point and approach sides."""

    point_index: int
    boom_side: int
    dish_side: int
    observation: Observation


@dataclass(frozen=True)
class BacklashEstimate:
    """External (structural) backlash from a pair of points, rad."""

    axis: str
    value_rad: float
    sigma_rad: float
    samples: int


@dataclass(frozen=True)
class ScreenedSample:
    """A pattern sample rejected by a level screen, kept for a pass that revises its prior."""

    sample: PointSample
    quantisation_step_db: float
    reason: str


@dataclass
class PassResult:
    """Outcome of one calibration pass."""

    plan: CalibrationPlan
    mean: NDArray[np.float64]
    cov: NDArray[np.float64]
    samples_used: int
    samples_rejected: int
    rejections: dict[str, int]
    mean_nis: float
    last_innovation_db: float
    backlash: dict[str, BacklashEstimate]
    degraded_points: tuple[int, ...]
    converged: bool
    samples_per_point: dict[int, int]
    gap_rad: tuple[float, float] = (0.0, 0.0)
    gap_sigma_rad: tuple[float, float] = (0.0, 0.0)
    """The ground's gap knowledge (boom, dish) after the pass: the joint posterior."""
    prior_cov: NDArray[np.float64] | None = None
    """The 11 x 11 covariance the pass started from, SI (None: not known, as from an old bag)."""
    contradiction: Contradiction | None = None
    """Whether the pass's data contradicted its prior, and what the reduction did (None: not assessed)."""


@dataclass(frozen=True)
class _Solution:
    """One solve of a pass (:meth:`CalibrationPass._estimate`)."""

    filter: CalibrationFilter
    mean: NDArray[np.float64]
    cov: NDArray[np.float64]
    used: int
    gated: int
    considered: int
    """Samples the solve could use (pointing samples; every sample when ``joint``)."""
    converged: bool
    joint: bool
    gap_rad: tuple[float, float]
    gap_sigma_rad: tuple[float, float]
    backlash: dict[str, BacklashEstimate]


def _point_sample(state: dict[str, Any]) -> PointSample:
    observation = state["observation"]
    return PointSample(int(state["point_index"]), int(state["boom_side"]), int(state["dish_side"]),
                       Observation(**{**observation, "earth_unit_a": tuple(observation["earth_unit_a"])}))


def gap_prior(backlash_rad: tuple[float, float], backlash_sigma_rad: tuple[float, float] | None,
              allowance_rad: tuple[float, float]) -> tuple[tuple[float, float], tuple[float, float]]:
    """The gap prior (mean, sigma) per axis of a pass (see :class:`CalibrationPass`)."""
    means, sigmas = [], []
    for k in range(2):
        value = float(backlash_rad[k])
        if backlash_sigma_rad is not None:
            mean, sigma = value, float(backlash_sigma_rad[k])
        elif value > 0.0:
            mean, sigma = value, POT_SIGMA_RAD
        else:
            mean, sigma = float(allowance_rad[k]), float(allowance_rad[k])
        if not (math.isfinite(mean) and math.isfinite(sigma)) or mean < 0.0 or sigma < 0.0:
            raise MeasurementError(f"backlash prior {('boom', 'dish')[k]}: mean {mean!r} and sigma {sigma!r} rad "
                                   "must be finite and >= 0")
        means.append(mean)
        sigmas.append(max(sigma, MIN_GAP_SIGMA_RAD))
    return (means[0], means[1]), (sigmas[0], sigmas[1])


class CalibrationPass:
    """The reduction of one calibration (see the module docstring).

    Args:
        plan: the sequencer's plan (number, pattern, solution, expected angles).
        prior_mean, prior_cov: the prior of this calibration (SI; z11 absolute).
        settings: ground settings.
        backlash_rad: external backlash known before this pass (boom, dish),
            0 = never measured.
        backlash_sigma_rad: its 1-sigma (boom, dish).  None: the allowance
            (mean and sigma) for an axis never measured, and the fine-pot
            resolution for one measured by a ground that recorded no sigma.
    """

    def __init__(self, plan: CalibrationPlan, prior_mean: NDArray[np.float64], prior_cov: NDArray[np.float64],
                 settings: PassSettings, backlash_rad: tuple[float, float] = (0.0, 0.0),
                 backlash_sigma_rad: tuple[float, float] | None = None) -> None:
        self.plan = plan
        self.settings = settings
        self.prior_mean = np.array(prior_mean, dtype=float)
        self.prior_cov = np.array(prior_cov, dtype=float)
        self.gap_prior_rad, self.gap_prior_sigma_rad = gap_prior(backlash_rad, backlash_sigma_rad,
                                                                 settings.backlash_allowance_rad)
        self.backlash_rad = {"boom": self.gap_prior_rad[0], "dish": self.gap_prior_rad[1]}
        self.backlash_sigma_rad = {"boom": self.gap_prior_sigma_rad[0], "dish": self.gap_prior_sigma_rad[1]}
        self.points: dict[int, PatternPoint] = pattern_points(plan.pattern, settings.sequencer)
        self.rejector = TransientRejector(settings.transient)
        self.monitors = {name: StreamMonitor(name) for name in ("attitude", "gimbal", "agc_x", "status", "nav")}
        self._attitude: deque[AttitudeRecord] = deque()
        self._gimbal: deque[GimbalRecord] = deque()
        self._status: deque[StatusRecord] = deque()
        self._nav: NavRecord | None = None
        self._nav_history: deque[NavRecord] = deque()
        self._agc_pending: deque[AgcRecord] = deque()
        self._awaiting: dict[float, AgcRecord] = {}
        self._was_moving: bool | None = None
        self._last_still_s: float | None = None
        self.samples: list[PointSample] = []
        self.screened_out: list[ScreenedSample] = []
        """Paired samples of the pattern points that the prior's level screens rejected."""
        self.rejections: Counter[str] = Counter()
        self.processed_agc = 0
        self.last_agc_time_s = -math.inf
        self.finished = False
        self.start_s = float(plan.start_time_s)
        self.end_s: float | None = None

    # --- inputs -----------------------------------------------------------------
    def on_nav(self, rec: NavRecord) -> None:
        if rec.problem():
            self.rejections["unusable navigation"] += 1
            return
        history = self._nav_history
        if history and rec.time_s <= history[-1].time_s:
            # Older than the newest product seen (a pass opens with the latest
            # product its node holds; the earlier ones follow from the backlog):
            # the product in effect before it, kept in time order.
            if all(nav.time_s != rec.time_s for nav in history):
                at = next(k for k, nav in enumerate(history) if nav.time_s > rec.time_s)
                history.insert(at, rec)
            return
        if self.monitors["nav"].check(rec.sequence, rec.time_s) in USABLE:
            if self._covered_past_end(history):
                return
            self._nav = rec
            self._nav_history.append(rec)
            # Pruned by the AGC frontier like the telemetry (a fixed length
            # would drop the navigation of samples still undecided when the
            # AGC lags).
            self._prune(self._nav_history, rec.time_s, keep=HISTORY_S * 4)

    def on_attitude(self, rec: AttitudeRecord) -> None:
        if rec.time_s < self.start_s:
            return
        if self.monitors["attitude"].check(rec.sequence, rec.time_s) in USABLE:
            if self._covered_past_end(self._attitude):
                return
            self._attitude.append(rec)
            self._prune(self._attitude, rec.time_s)
            self._drain()

    def on_gimbal(self, rec: GimbalRecord) -> None:
        if rec.time_s < self.start_s:
            return
        if self.monitors["gimbal"].check(rec.sequence, rec.time_s) not in USABLE:
            return
        if self._gimbal and rec.time_s <= self._gimbal[-1].time_s:
            # A restarted publisher (sequence back to 1) with a stamp not
            # after the last one: stale, never used (the slew windows only
            # move forward in time).
            self.rejections["stale gimbal telemetry"] += 1
            return
        if self._covered_past_end(self._gimbal):
            return
        self._slew_edges(rec)
        self._gimbal.append(rec)
        self._prune(self._gimbal, rec.time_s)
        self._drain()

    def _slew_edges(self, rec: GimbalRecord) -> None:
        """Report slew starts and stops seen in the gimbal telemetry to the rejector."""
        moving = rec.moving
        if moving and self._was_moving is False:
            # The slew began after the last telemetry that showed the gimbal still.
            self.rejector.slew_started(self._last_still_s if self._last_still_s is not None else rec.time_s)
        elif not moving and self._was_moving:
            self.rejector.slew_stopped(rec.time_s)
        elif moving and self._was_moving is None:
            self.rejector.slew_started(rec.time_s)
        if not moving:
            self._last_still_s = rec.time_s
        self._was_moving = moving

    def on_status(self, rec: StatusRecord) -> None:
        if rec.calibration_number != self.plan.number or rec.time_s < self.start_s:
            return
        if self.monitors["status"].check(rec.sequence, rec.time_s) in USABLE:
            if self._covered_past_end(self._status):
                return
            self._status.append(rec)
            self._prune(self._status, rec.time_s, keep=HISTORY_S * 4)
            self._drain()

    def on_agc(self, rec: AgcRecord) -> None:
        """An AGC sample of either band; only X band is used (Section II)."""
        if rec.band != "X" or rec.time_s < self.start_s:
            return
        if self.end_s is not None and rec.time_s > self.end_s:
            return
        if self.monitors["agc_x"].check(rec.sequence, rec.time_s) not in USABLE:
            self.rejections["sequence"] += 1
            return
        if (rec.time_s <= self.last_agc_time_s or rec.time_s in self._awaiting
                or any(p.time_s == rec.time_s for p in self._agc_pending)):
            self.rejections["already processed"] += 1
            return
        self._agc_pending.append(rec)
        self._drain()

    def _covered_past_end(self, buffer: deque[_Telemetry]) -> bool:
        """True once the pass has ended and ``buffer`` holds a record :data:`HISTORY_S`
        past the end: later records of that stream cannot change a decision (no AGC
        sample after the end is used), so they are not kept.  Without this, the
        buffers, which are pruned by the AGC frontier, would grow for as long as
        the ended pass waits for its last samples, and so would every state save."""
        return self.end_s is not None and bool(buffer) and buffer[-1].time_s >= self.end_s + HISTORY_S

    # --- processing ---------------------------------------------------------------
    def _prune(self, buffer: deque[_Telemetry], now_s: float, keep: float = HISTORY_S) -> None:
        """Forget records no undecided AGC sample can need.

        The horizon follows the AGC stream, not the newest record: when the
        AGC lags the telemetry (a fast clock, a loaded machine), the telemetry
        of its windows is kept until the samples arrive.
        """
        frontier = self.last_agc_time_s if math.isfinite(self.last_agc_time_s) else self.start_s
        if self._agc_pending:
            frontier = min(frontier, self._agc_pending[0].time_s)
        if self._awaiting:
            # Processed samples still waiting for the transient decision.
            frontier = min(frontier, min(self._awaiting))
        horizon = min(now_s, frontier) - keep
        while buffer and buffer[0].time_s < horizon:
            buffer.popleft()

    def _covered_until_s(self) -> float:
        """Samples up to this time can be decided: every input stream has passed it."""
        if not (self._attitude and self._gimbal and self._status and self._nav_history):
            return -math.inf
        return min(self._attitude[-1].time_s, self._gimbal[-1].time_s, self._status[-1].time_s,
                   self._nav_history[-1].time_s)

    def _drain(self, final: bool = False) -> None:
        limit = math.inf if final else self._covered_until_s()
        while self._agc_pending and self._agc_pending[0].time_s <= limit:
            rec = self._agc_pending.popleft()
            self.last_agc_time_s = rec.time_s
            self.processed_agc += 1
            # The level screens (above the boresight level, below the main lobe)
            # come after the transient rejection (:meth:`_decide`): they depend
            # on the prior, which a contradicted pass revises (:meth:`finish`).
            sample = validate_sample(
                AgcSample(rec.time_s, rec.band, rec.signal_dbm, rec.quantisation_step_db, rec.valid,
                          rec.invalid_reason),
                expected_boresight_dbm=math.inf, noise_sigma_db=self.settings.noise_sigma_db,
                k_sigma=self.settings.validity_k_sigma,
            )
            self._awaiting[rec.time_s] = replace(rec, valid=sample.valid, invalid_reason=sample.reason)
            for decision in self.rejector.feed(rec.time_s, rec.signal_dbm, sample.valid, sample.reason):
                self._decide(decision.time_s, decision.valid, decision.reason)
        if final:
            for decision in self.rejector.flush():
                self._decide(decision.time_s, decision.valid, decision.reason)

    def end(self, end_s: float) -> None:
        """The pass ends at ``end_s``: later AGC samples are not part of it."""
        self.end_s = float(end_s)
        while self._agc_pending and self._agc_pending[-1].time_s > self.end_s:
            self._agc_pending.pop()

    def complete(self, last_agc_s: float | None) -> bool:
        """True once every input up to the end has arrived, so :meth:`finish`
        gives the result a replay of the recorded pass gives."""
        if self.end_s is None:
            return False
        agc_done = last_agc_s is not None and last_agc_s > self.end_s - self.settings.transient.averaging_s
        return agc_done and self._covered_until_s() >= self.end_s

    def input_frontier_s(self, last_agc_s: float | None) -> float:
        """Every input :meth:`complete` waits for has arrived up to here, s
        (a finished pass that stops advancing it has lost a stream)."""
        return min(self._covered_until_s(), -math.inf if last_agc_s is None else last_agc_s)

    def _level_screen(self, signal_dbm: float, quantisation_step_db: float, level_dbm: float,
                      level_sigma_dbm: float) -> str:
        """Why a sample's level is unusable against a boresight level z11 (N(level, sigma^2)), '' if usable.

        Above z11 + 3 sigma plus the noise margin no pointing can take the
        signal (:func:`~hga_pointing.model.agc.validate_sample`); below z11 - 10 dB
        it is outside the main lobe, the only part calibrated and modelled
        (Section II).
        """
        limit = level_dbm + 3.0 * level_sigma_dbm
        if signal_dbm > limit + self.settings.validity_k_sigma * self.settings.noise_sigma_db \
                + 0.5 * quantisation_step_db:
            return REASON_ABOVE_LEVEL
        if signal_dbm < level_dbm + MAIN_LOBE_CALIBRATION_DB:
            return REASON_BELOW_MAIN_LOBE
        return ""

    def _decide(self, time_s: float, valid: bool, reason: str) -> None:
        rec = self._awaiting.pop(time_s, None)
        if rec is None:
            return
        if not valid:
            self.rejections[reason or "invalid"] += 1
            return
        point = self._point_at(time_s)
        if point is None:
            self.rejections["not in a pattern point"] += 1
            return
        if not (point.for_pointing or point.backlash_axis is not None):
            self.rejections["set-up slot"] += 1
            return
        level = self._level_screen(rec.signal_dbm, rec.quantisation_step_db, float(self.prior_mean[Z11]),
                                   math.sqrt(max(float(self.prior_cov[Z11, Z11]), 0.0)))
        if level:
            self.rejections[level] += 1
            # Kept: a pass whose data contradict the prior screens them again.
            observation = self._pair(rec, point, count=False)
            if observation is not None:
                self.screened_out.append(ScreenedSample(
                    PointSample(point.index, point.boom_side, point.dish_side, observation),
                    rec.quantisation_step_db, level))
            return
        observation = self._pair(rec, point)
        if observation is None:
            return
        self.samples.append(PointSample(point.index, point.boom_side, point.dish_side, observation))

    def _point_at(self, time_s: float) -> PatternPoint | None:
        """The pattern point flown during the whole window (t - 5 s, t], else None."""
        start = time_s - self.settings.transient.averaging_s
        relevant = [s for s in self._status if start - self.settings.telemetry_period_s <= s.time_s <= time_s]
        before = [s for s in self._status if s.time_s <= start]
        if before:
            relevant.insert(0, before[-1])
        if not relevant:
            return None
        indices = {s.point_index for s in relevant}
        phases = {s.phase for s in relevant}
        if len(indices) != 1 or phases != {int(Phase.PATTERN)}:
            return None
        return self.points.get(indices.pop())

    def _pair(self, rec: AgcRecord, point: PatternPoint, count: bool = True) -> Observation | None:
        """The sample with the telemetry of its 5-s window, or None (counted as a
        rejection when ``count``)."""
        start = rec.time_s - self.settings.transient.averaging_s
        att = [a for a in self._attitude if start < a.time_s <= rec.time_s]
        gim = [g for g in self._gimbal if start < g.time_s <= rec.time_s]
        needed = max(1, int(round(self.settings.transient.averaging_s / self.settings.telemetry_period_s)) - 1)
        reason = ""
        if len(att) < needed or len(gim) < needed:
            reason = "stale telemetry"
        elif any(g.moving for g in gim):
            reason = "slew"
        nav = self._nav_at(rec.time_s) if not reason else None
        if not reason and nav is None:
            reason = "no navigation"
        if reason or nav is None:
            if count:
                self.rejections[reason] += 1
            return None
        try:
            return Observation(
                time_s=rec.time_s, signal_dbm=rec.signal_dbm,
                boom_rad=float(np.mean([g.boom_rad for g in gim])),
                dish_rad=float(np.mean([g.dish_rad for g in gim])),
                pitch_rad=float(np.mean([a.pitch_rad for a in att])),
                yaw_rad=float(np.mean([a.yaw_rad for a in att])),
                roll_rad=float(np.mean([a.roll_rad for a in att])),
                earth_unit_a=nav.earth_unit_a, beta_s_rad=nav.beta_s_rad,
                backlash_offset_boom_rad=side_offset_rad(point.boom_side, self.backlash_rad["boom"]),
                backlash_offset_dish_rad=side_offset_rad(point.dish_side, self.backlash_rad["dish"]),
            )
        except MeasurementError as exc:
            if count:
                self.rejections[f"bad observation: {exc}"] += 1
            return None

    def _nav_at(self, time_s: float) -> NavRecord | None:
        best = None
        for nav in self._nav_history:
            if nav.time_s <= time_s + 1e-9:
                best = nav
        return best or self._nav

    # --- estimates -------------------------------------------------------------------
    def _filter(self) -> CalibrationFilter:
        return CalibrationFilter(self.settings.mounting, self.prior_mean, self._filter_prior_cov(),
                                 noise_sigma_db=self.settings.noise_sigma_db, gate_sigma=self.settings.gate_sigma)

    def _pointing(self) -> list[PointSample]:
        return [s for s in self.samples if self.points[s.point_index].for_pointing]

    def _corrected(self, samples: list[PointSample], reference: NDArray[np.float64],
                   filter_stage: bool = True) -> list[Observation]:
        """Pointing observations with the backlash correction and the telemetry
        resolution noise mapped into the signal (Section III).

        The fine-pot quantisation error of a commanded position is common to
        every sample taken there, and the pattern's positions differ by whole
        steps (box) or a fixed grid (revised), so most of it is common to the
        calibration: it is absorbed by z7/z9 ("telemetry data resolution
        error", Section III) and re-drawn at every calibration, which
        :meth:`~hga_pointing.estimation.ground.GroundSegment.pass_prior` models
        as process noise on z7 and z9.  The revised pattern's Position-mode
        targets sit at different phases of the fine-pot grid, which adds a
        per-point error (an equivalent white variance n_point x
        (dS/dpsi)^2 sigma_q^2, the same information on the point as the
        correlated error).  What varies from sample to sample is
        the attitude telemetry resolution (the attitude drifts through several
        quanta during a point), mapped per sample through dS/dz1..z3 at
        ``reference``.
        """
        observations = [replace(s.observation,
                                backlash_offset_boom_rad=side_offset_rad(s.boom_side, self.backlash_rad["boom"]),
                                backlash_offset_dish_rad=side_offset_rad(s.dish_side, self.backlash_rad["dish"]))
                        for s in samples]
        if not observations:
            return observations
        jac = jacobian_batch(reference, observations, self.settings.mounting)
        extra = np.zeros(len(observations))
        per_point = Counter(s.point_index for s in samples)
        counts = np.array([per_point[s.point_index] for s in samples], dtype=float)
        if filter_stage and self.plan.pattern == "revised_backlash":
            # Position-mode targets on the 0.125 deg grid fall on different
            # phases of the 0.04 deg fine-pot grid: a resolution error of its
            # own at every point, common to the point's samples.
            extra = extra + counts * (jac[:, 6] ** 2 + jac[:, 8] ** 2) * POT_SIGMA_RAD**2
        if filter_stage:
            # The gap error is the same for every sample of a point: an
            # equivalent white variance n_point x (dS/dpsi x side x sigma_g / 2)^2.
            for column, axis in ((6, "boom"), (8, "dish")):
                extra = extra + counts * (jac[:, column] * 0.5 * self.backlash_sigma_rad[axis]) ** 2
        for k in range(3):
            extra = extra + jac[:, k] ** 2 * TELEMETRY_SIGMA_RAD[k] ** 2
        return [replace(o, extra_variance_db2=float(v)) for o, v in zip(observations, extra, strict=True)]

    def solve(self, quick: bool = False) -> tuple[CalibrationFilter, bool]:
        """The pass's estimate from the pointing samples so far (prior if none).

        Two rounds: the telemetry-noise variances are evaluated at the prior
        mean, then again at the first solution.  ``quick`` (the live estimate
        after each point, for monitors) runs one round from the prior mean.
        The first round starts from each of the coarse starts
        (:meth:`_coarse_starts`) and keeps the solution of the lowest MAP cost,
        each sample's term capped at the innovation gate (the filter's gating).
        """
        flt = self._filter()
        pointing = self._pointing()
        if not pointing:
            return flt, True
        reference = self.prior_mean
        converged = False
        for round_ in range(1 if quick else 2):
            observations = self._corrected(pointing, reference)
            starts = [reference] if quick or round_ > 0 else self._coarse_starts(observations)
            best_cost = math.inf
            for start in starts:
                trial = self._filter()
                trial_converged = trial.process_global(observations, initial_reference=start).converged
                cost = self._gated_cost(trial.x, observations) if len(starts) > 1 else 0.0
                if cost < best_cost:
                    flt, converged, best_cost = trial, trial_converged, cost
            reference = flt.x
        return flt, converged

    def _gated_cost(self, z: NDArray[np.float64], observations: list[Observation]) -> float:
        """The MAP cost at ``z`` of the pass's prior and ``observations``, each sample's
        normalised squared residual capped at the gate (a gated sample costs the gate)."""
        batch = geometry_batch(observations, self.settings.mounting)
        signals = np.array([o.signal_dbm for o in observations])
        variances = self.settings.noise_sigma_db**2 + np.array([o.extra_variance_db2 for o in observations])
        normalised = (signals - signal_from_geometry(z, batch)) ** 2 / variances
        deviation = z - self.prior_mean
        info = np.linalg.pinv(self.prior_cov, hermitian=True)
        return float(np.sum(np.minimum(normalised, self.settings.gate_sigma**2)) + deviation @ info @ deviation)

    def _coarse_starts(self, observations: list[Observation]) -> list[NDArray[np.float64]]:
        """Where to start the relinearisation: the best point of a coarse grid, or of each of two.

        With the a priori pointing error comparable to the 0.9 deg
        half-beamwidth (calibration 1: 1.6 deg), Gauss-Newton from the prior
        mean can settle in a wrong basin.  The MAP cost is evaluated on a grid
        of z7 (boom) and z9 (dish) offsets of -3..+3 prior sigmas, with z11
        profiled out in closed form (the signal is linear in it), and the
        best grid point starts the iteration.  The prior is unchanged.

        A pattern re-centred by an Earth acquisition search
        (:mod:`hga_pointing.sequencing.acquisition`) can lie far outside
        that grid, so the same grid is also laid around the z7/z9 that put the
        boresight on the brightest sample's telemetered angles (Fig. 9's
        compensation solved for z7, z9), and its best point is a second start:
        the data, not the search's record, say where the main lobe was, so a
        replay of the bag finds the same starts.
        """
        x0 = self.prior_mean
        sigma = np.sqrt(np.diag(self.prior_cov))
        info = np.linalg.pinv(self.prior_cov, hermitian=True)
        batch = geometry_batch(observations, self.settings.mounting)
        signals = np.array([o.signal_dbm for o in observations])
        weights = 1.0 / (self.settings.noise_sigma_db**2 + np.array([o.extra_variance_db2 for o in observations]))
        centres = [x0]
        through = self._through_brightest(observations)
        if through is not None:
            centres.append(through)
        return [self._grid_best(centre, x0, sigma, info, batch, signals, weights) for centre in centres]

    def _grid_best(self, centre: NDArray[np.float64], x0: NDArray[np.float64], sigma: NDArray[np.float64],
                   info: NDArray[np.float64], batch: Any, signals: NDArray[np.float64],
                   weights: NDArray[np.float64]) -> NDArray[np.float64]:
        """The best point of the z7 x z9 grid about ``centre`` (z11 profiled out)."""
        best, best_cost = centre.copy(), math.inf
        for a, b in ((a, b) for a in SEARCH_SIGMAS for b in SEARCH_SIGMAS):
            z = centre.copy()
            z[6] += a * sigma[6]
            z[8] += b * sigma[8]
            residual = signals - signal_from_geometry(z, batch)
            shift = float(np.sum(weights * residual)) / (float(np.sum(weights)) + 1.0 / sigma[Z11] ** 2)
            z[Z11] += shift
            residual = residual - shift
            deviation = z - x0
            cost = float(np.sum(weights * residual**2) + deviation @ info @ deviation)
            if cost < best_cost:
                best, best_cost = z, cost
        return best

    def _through_brightest(self, observations: list[Observation]) -> NDArray[np.float64] | None:
        """The prior mean with z7, z9 moved so that Fig. 9's compensated angles are the
        brightest sample's telemetered angles (None when they already nearly are, or no solve)."""
        bright = max(observations, key=lambda o: o.signal_dbm)
        target = np.array([bright.boom_rad, bright.dish_rad])
        z = np.array(self.prior_mean, dtype=float)
        step = 1.0e-3

        def angles(zz: NDArray[np.float64]) -> NDArray[np.float64]:
            a = compensated_angles(zz, self.settings.mounting, np.asarray(bright.earth_unit_a), bright.beta_s_rad,
                                   self.plan.solution)
            return np.array([a.boom_rad, a.dish_rad])

        try:
            at = angles(z)
            if float(np.max(np.abs(target - at))) < BRIGHTEST_MIN_OFFSET_RAD:
                return None
            for _ in range(3):
                jac = np.empty((2, 2))
                for column, k in enumerate((6, 8)):
                    dz = z.copy()
                    dz[k] += step
                    jac[:, column] = (angles(dz) - at) / step
                z[[6, 8]] += np.linalg.solve(jac, target - at)
                at = angles(z)
        except (HgaError, np.linalg.LinAlgError):
            return None
        return z

    def _solve_joint(self, start: NDArray[np.float64]) -> JointSolution:
        """The joint (z, gap) solution over every accepted sample, from ``start``."""
        reference = start
        observations = self._corrected(self.samples, reference, filter_stage=False)
        (boom_groups, dish_groups), bias_cov = self._pot_groups(observations)
        sided = [SidedObservation(o, s.boom_side, s.dish_side, gb, gd)
                 for o, s, gb, gd in zip(observations, self.samples, boom_groups, dish_groups, strict=True)]
        variances = [self.settings.noise_sigma_db**2 + o.extra_variance_db2 for o in observations]
        return solve_joint(sided, variances, self.prior_mean, self.prior_cov, self.gap_prior_rad,
                           self.gap_prior_sigma_rad, self.settings.mounting, start_mean=reference,
                           gate_sigma=self.settings.gate_sigma,
                           telemetry_bias_sigma_rad=(POT_SIGMA_RAD, POT_SIGMA_RAD), telemetry_bias_cov=bias_cov)

    def _pot_groups(self, observations: list[Observation]
                    ) -> tuple[tuple[list[int], list[int]], tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """Which samples share one fine-pot resolution error (Section III,
        "telemetry data resolution"), per axis, and the errors' covariance.

        A Position-mode target is reached where the unquantised pot reads it,
        so the telemetry error at a target is the 0.04 deg rounding error of
        the target in the pot frame: a sawtooth of one grid phase that is
        unknown (it depends on the null) but common to the pass.  Samples
        read at one pot value share one error; errors at targets a fraction
        f of a quantum apart have the sawtooth's covariance
        (:func:`~hga_pointing.estimation.backlash.quantisation_covariance`).
        The initial box (Fig. 5) moves in whole 0.04 deg Incremental steps
        from one Position-mode centre: every point at the same phase, one
        error per axis.  The revised pattern's targets lie on the 0.125 deg
        Position-mode grid, so the target spacing between two groups is the
        multiple of 0.125 deg nearest their reading difference.  Between
        calibrations the targets move, so the errors are drawn anew while
        the nulls z7, z9 stay constant.
        """
        if self.plan.pattern != "revised_backlash":
            one = np.full((1, 1), POT_SIGMA_RAD**2)
            return ([0] * len(observations), [0] * len(observations)), (one, one.copy())
        groups: list[list[int]] = []
        covariances: list[NDArray[np.float64]] = []
        for attribute in ("boom_rad", "dish_rad"):
            keys: dict[int, int] = {}
            groups.append([keys.setdefault(int(round(getattr(o, attribute) / FINE_POT_RESOLUTION_RAD)), len(keys))
                           for o in observations])
            readings = np.array(sorted(keys, key=keys.__getitem__), dtype=float) * FINE_POT_RESOLUTION_RAD
            targets = readings[0] + np.round((readings - readings[0]) / POSITION_MODE_RESOLUTION_RAD) \
                * POSITION_MODE_RESOLUTION_RAD
            covariances.append(quantisation_covariance(targets, FINE_POT_RESOLUTION_RAD))
        return (groups[0], groups[1]), (covariances[0], covariances[1])

    def _filter_prior_cov(self) -> NDArray[np.float64]:
        """The prior of the filter stage, which sees z7 and z9 with the pass's
        pot-resolution error in them (box; the revised pattern's per-point
        errors are in the sample variances instead, :meth:`_corrected`)."""
        cov = self.prior_cov.copy()
        if self.plan.pattern != "revised_backlash":
            cov[6, 6] += POT_SIGMA_RAD**2
            cov[8, 8] += POT_SIGMA_RAD**2
        return cov

    def _measured_axes(self) -> list[str]:
        """Axes whose backlash pair (both sides, enough samples at both points) was flown."""
        axes = []
        for axis in ("boom", "dish"):
            pair = [s for s in self.samples if self.points[s.point_index].backlash_axis == axis]
            sides = {s.boom_side if axis == "boom" else s.dish_side for s in pair}
            counts = Counter(s.point_index for s in pair)
            if sides == {-1, 1} and len(counts) >= 2 and min(counts.values()) >= MIN_BACKLASH_SAMPLES:
                axes.append(axis)
        return axes

    def _estimate(self) -> _Solution:
        """z (and the gap with it) from the pass's samples and prior, as they stand."""
        flt, converged = self.solve()
        mean, cov, used = flt.x, flt.P, flt.n_accepted
        gap, gap_sigma = self.gap_prior_rad, self.gap_prior_sigma_rad
        backlash: dict[str, BacklashEstimate] = {}
        gated = flt.n_rejected
        considered = len(self._pointing())
        pointing_points = {s.point_index for s in self._pointing()}
        joint = self.settings.estimate_backlash and len(pointing_points) >= MIN_JOINT_POINTS
        if joint:
            solution = self._solve_joint(flt.x)
            mean, cov = solution.mean, solution.cov
            used = int(np.count_nonzero(solution.accepted))
            considered = len(self.samples)
            gated = considered - used
            converged = converged and solution.converged
            gap = (float(solution.gap_rad[0]), float(solution.gap_rad[1]))
            gap_sigma = (float(solution.gap_sigma_rad[0]), float(solution.gap_sigma_rad[1]))
            for axis in self._measured_axes():
                k = 0 if axis == "boom" else 1
                n_pair = sum(1 for s in self.samples if self.points[s.point_index].backlash_axis == axis)
                backlash[axis] = BacklashEstimate(axis, gap[k], gap_sigma[k], n_pair)
        return _Solution(flt, mean, cov, used, gated, considered, converged, joint, gap, gap_sigma, backlash)

    def _assess(self, solution: _Solution, prior_cov: NDArray[np.float64]) -> Contradiction:
        above = sum(1 for s in self.screened_out if s.reason == REASON_ABOVE_LEVEL)
        below = [s.sample.observation for s in self.screened_out if s.reason == REASON_BELOW_MAIN_LOBE]
        misplaced = 0
        if below:
            predicted = signal_from_geometry(solution.mean, geometry_batch(below, self.settings.mounting))
            edge = float(solution.mean[Z11]) + MAIN_LOBE_CALIBRATION_DB + MISPLACED_MARGIN_DB
            misplaced = int(np.count_nonzero(np.asarray(predicted) > edge))
        no_main_lobe = len(self.screened_out) if not self.samples and above < MIN_COUNT else 0
        return assess(self.prior_mean, prior_cov, solution.mean, solution.cov, solution.gated,
                      solution.considered, above, misplaced, no_main_lobe)

    def _rescreen(self, candidates: list[ScreenedSample], level_dbm: float, level_sigma_dbm: float) -> None:
        """Split every pattern sample again by the level screens at a revised z11."""
        self.samples, self.screened_out = [], []
        for c in candidates:
            reason = self._level_screen(c.sample.observation.signal_dbm, c.quantisation_step_db, level_dbm,
                                        level_sigma_dbm)
            if reason:
                self.screened_out.append(replace(c, reason=reason))
            else:
                self.samples.append(c.sample)

    def _adapt(self, first: _Solution, verdict: Contradiction) -> tuple[_Solution, Contradiction]:
        """Solve a contradicted pass again from a wider prior (the module docstring of
        :mod:`hga_pointing.estimation.contradiction`), its samples screened at the level each
        solution finds; the smallest scale whose solution no longer contradicts its prior is
        kept.  When none does, the first solution and its screening stay."""
        prior_cov, kept = self.prior_cov, (self.samples, self.screened_out)
        candidates = [ScreenedSample(s, 0.0, "") for s in self.samples] + list(self.screened_out)
        above = [c.sample.observation.signal_dbm for c in self.screened_out if c.reason == REASON_ABOVE_LEVEL]
        # Samples above the level the prior predicts: the level is at least the highest of them.
        level = max([float(first.mean[Z11])] + ([max(above)] if len(above) >= MIN_COUNT else []))
        toward = first.mean.copy()
        if not first.used:
            toward[Z11] = level  # no sample used: the data moved only the level
        directions = [toward]
        pointing = [s.observation for s in self._pointing()]
        through = self._through_brightest(pointing) if pointing else None
        if through is not None:
            # A pattern far from the prior's direction (an acquisition search re-centred it):
            # the first solution is a compromise with the prior, so widen toward the
            # direction of the brightest sample as well.
            through[Z11] = level
            directions.append(through)
        try:
            for toward, scale in ((t, k) for t in directions for k in INFLATION_LADDER):
                self.prior_cov = widened_prior(prior_cov, self.prior_mean, toward, scale)
                level_sigma = math.sqrt(float(self.prior_cov[Z11, Z11]))
                self._rescreen(candidates, level, level_sigma)
                solution = self._estimate()
                for _ in range(RESCREENS):
                    # The screens at the level the solution found must keep the samples it used.
                    used = [id(s) for s in self.samples]
                    self._rescreen(candidates, float(solution.mean[Z11]), level_sigma)
                    if [id(s) for s in self.samples] == used or not self.samples:
                        break
                    solution = self._estimate()
                if self._assess(solution, self.prior_cov).resolved:
                    return solution, replace(verdict, inflation=scale)
                level = float(solution.mean[Z11]) if solution.used else level
        finally:
            self.prior_cov = prior_cov
        self.samples, self.screened_out = kept
        return first, verdict

    def finish(self, degraded_points: tuple[int, ...] = ()) -> PassResult:
        """Process what is left, estimate z (and the gap with it), and return the pass's result.

        A pass whose data contradict its prior (:mod:`hga_pointing.estimation.contradiction`)
        is solved again from a wider prior, so that it converges on its data rather than
        gate them away; the verdict goes with the result.
        """
        self._drain(final=True)
        level_counts = Counter(s.reason for s in self.screened_out)
        solution = self._estimate()
        verdict = self._assess(solution, self.prior_cov)
        if verdict.contradicted and self.settings.adapt_to_contradiction and (solution.used or verdict.above_level):
            solution, verdict = self._adapt(solution, verdict)
            # The level screens' counts are those of the kept solution's screening.
            self.rejections.subtract(level_counts)
            self.rejections.update(Counter(s.reason for s in self.screened_out))
            self.rejections = +self.rejections
        if solution.joint:
            self.backlash_rad = {"boom": solution.gap_rad[0], "dish": solution.gap_rad[1]}
        elif self.samples:
            # Too few pointing points to tell the pointing from the gap (the
            # signal level at one or two positions): the filter's result over
            # the pointing samples only, the gap unchanged.
            unused = len(self.samples) - len(self._pointing())
            if unused:
                self.rejections["too few pointing points for the backlash solution"] += unused
        self.finished = True
        per_point = Counter(s.point_index for s in self.samples)
        rejections = dict(self.rejections)
        if solution.gated:
            rejections["innovation gate"] = rejections.get("innovation gate", 0) + solution.gated
        flt = solution.filter
        return PassResult(
            plan=self.plan, mean=solution.mean, cov=solution.cov, samples_used=solution.used,
            samples_rejected=sum(rejections.values()), rejections=rejections, mean_nis=flt.mean_nis,
            last_innovation_db=flt.last_innovation_db if flt.last_innovation_db is not None else float("nan"),
            backlash=solution.backlash, degraded_points=tuple(degraded_points), converged=solution.converged,
            samples_per_point=dict(sorted(per_point.items())), gap_rad=solution.gap_rad,
            gap_sigma_rad=solution.gap_sigma_rad, prior_cov=self.prior_cov.copy(), contradiction=verdict,
        )

    # --- persistence ---------------------------------------------------------------
    def to_state_dict(self) -> dict[str, Any]:
        """The accepted samples, the samples not yet decided, the transient
        rejector and the counters (JSON-able), for a restarted node.

        A pass restored from it (:meth:`restore`) and fed the rest of the
        stream decides every sample exactly as this pass would have: the
        rejector's own state (the last usable level, a jump's rejection or
        settling, the open slew) is saved, not rebuilt.
        """
        return {
            "samples": [{"point_index": s.point_index, "boom_side": s.boom_side, "dish_side": s.dish_side,
                         "observation": flat_dict(s.observation)} for s in self.samples],
            "screened_out": [{"point_index": c.sample.point_index, "boom_side": c.sample.boom_side,
                              "dish_side": c.sample.dish_side, "observation": flat_dict(c.sample.observation),
                              "quantisation_step_db": c.quantisation_step_db, "reason": c.reason}
                             for c in self.screened_out],
            "rejections": dict(self.rejections),
            "processed_agc": self.processed_agc,
            "last_processed_agc_s": self.last_agc_time_s if math.isfinite(self.last_agc_time_s) else None,
            "awaiting_agc": [flat_dict(self._awaiting[t]) for t in sorted(self._awaiting)],
            "pending_agc": [flat_dict(r) for r in self._agc_pending],
            "rejector": self.rejector.to_state_dict(),
            "was_moving": self._was_moving, "last_still_s": self._last_still_s,
            "monitors": {name: monitor.to_state_dict() for name, monitor in self.monitors.items()},
            "attitude": [flat_dict(r) for r in self._attitude],
            "gimbal": [flat_dict(r) for r in self._gimbal],
            "status": [flat_dict(r) for r in self._status],
            "nav": [{**flat_dict(r), "earth_unit_a": list(r.earth_unit_a)} for r in self._nav_history],
            "backlash_rad": dict(self.backlash_rad),
            "gap_prior_rad": list(self.gap_prior_rad), "gap_prior_sigma_rad": list(self.gap_prior_sigma_rad),
        }

    def restore(self, state: dict[str, Any]) -> None:
        """Continue from a saved state: accepted samples are neither lost nor counted twice."""
        self.samples = [_point_sample(s) for s in state["samples"]]
        self.screened_out = [ScreenedSample(_point_sample(s), float(s["quantisation_step_db"]), str(s["reason"]))
                             for s in state.get("screened_out", [])]
        self.rejections = Counter({k: int(v) for k, v in state["rejections"].items()})
        exact = "rejector" in state
        if exact:
            last = state["last_processed_agc_s"]
            self.processed_agc = int(state["processed_agc"])
            self.rejector = TransientRejector.from_state_dict(state["rejector"], self.settings.transient)
            self._awaiting = {float(r["time_s"]): AgcRecord(**r) for r in state["awaiting_agc"]}
            self._agc_pending = deque(AgcRecord(**r) for r in state["pending_agc"])
            self._was_moving, self._last_still_s = state["was_moving"], state["last_still_s"]
        else:
            # A state saved before the rejector was (``undecided_agc``, ``last_agc_time_s``):
            # the undecided samples are decided again by a fresh rejector, which can
            # decide one or two near the restart differently.
            last = state.get("last_agc_time_s")
            self._agc_pending = deque(AgcRecord(**r) for r in state.get("undecided_agc", []))
        self.last_agc_time_s = -math.inf if last is None else float(last)
        self.backlash_rad = {k: float(v) for k, v in state["backlash_rad"].items()}
        if "gap_prior_rad" in state:
            self.gap_prior_rad = (float(state["gap_prior_rad"][0]), float(state["gap_prior_rad"][1]))
            self.gap_prior_sigma_rad = (float(state["gap_prior_sigma_rad"][0]),
                                        float(state["gap_prior_sigma_rad"][1]))
            self.backlash_sigma_rad = {"boom": self.gap_prior_sigma_rad[0], "dish": self.gap_prior_sigma_rad[1]}
        # The telemetry of the last HISTORY_S, for pairing; the slew windows it shows.
        self._attitude = deque(AttitudeRecord(**r) for r in state.get("attitude", []))
        self._status = deque(StatusRecord(**r) for r in state.get("status", []))
        self._nav_history = deque((NavRecord(**{**r, "earth_unit_a": tuple(r["earth_unit_a"])})
                                   for r in state.get("nav", [])), maxlen=self._nav_history.maxlen)
        self._nav = self._nav_history[-1] if self._nav_history else self._nav
        for raw in state.get("gimbal", []):
            rec = GimbalRecord(**raw)
            if not exact:
                self._slew_edges(rec)  # the saved rejector already holds these slews
            self._gimbal.append(rec)
        if exact:
            self.monitors = {name: StreamMonitor.from_state_dict(m) for name, m in state["monitors"].items()}
            return
        for name, stream in (("attitude", self._attitude), ("gimbal", self._gimbal), ("status", self._status),
                             ("nav", self._nav_history)):
            if stream:
                self.monitors[name].last_sequence = stream[-1].sequence
                self.monitors[name].last_time_s = stream[-1].time_s

