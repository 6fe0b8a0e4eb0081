"""The ground's reduction of a calibration pass: AGC + telemetry -> estimate.

One :class:`CalibrationPass` per calibration (settings :class:`~hga_pointing.estimation.pass_types.PassSettings`,
outcome :class:`~hga_pointing.estimation.pass_types.PassResult`).
It is fed records (live from topics, from a bag, or from the offline loop) and decides deterministically
from their *contents*, never from their arrival order, so the live node, ``hga-reduce`` on the recorded
bag and the offline campaign accept the same samples and get the same estimate.  Each X-band AGC sample
(Section IV) is checked, screened for transients and for level (above the boresight level, or below the
main lobe, Section II), paired with the telemetry of its 5-s window and assigned by its point: pointing
points (memo: 1, 2, 3, 5, 7, 8, 9) to the Eq. 13 Kalman filter, backlash points (4, 5, 6, 7) to the
external-backlash solution, solved jointly with z1..z11 at the end of the pass
(:mod:`hga_pointing.estimation.pass_solver`); a pass whose data contradict the prior is solved again
from a wider prior.  What a restarted node resumes from is :mod:`hga_pointing.estimation.pass_state`.

Design notes: docs/design.md, "estimation/pipeline.py: the reduction of a pass".
"""

from __future__ import annotations

import math
import operator
from collections import Counter, deque
from dataclasses import replace
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from hga_pointing.constants import MAIN_LOBE_CALIBRATION_DB
from hga_pointing.errors import MeasurementError
from hga_pointing.estimation.attitude_telemetry import dequantised
from hga_pointing.estimation.backlash import side_offset_rad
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
    pot_frame_angle,
    screen_sample,
    signal_from_geometry,
)
from hga_pointing.estimation.pass_solver import PassSolution, PassSolver
from hga_pointing.estimation.pass_state import pass_state_dict, restore_pass
from hga_pointing.estimation.pass_types import (
    TELEMETRY_QUANTUM_RAD,
    PassResult,
    PassSettings,
    PointSample,
    ScreenedSample,
    gap_prior,
)
from hga_pointing.model.error_model import Z11
from hga_pointing.records import AgcRecord, AttitudeRecord, GimbalRecord, NavRecord, StatusRecord
from hga_pointing.sequencing.actions import CalibrationPlan, Phase
from hga_pointing.sequencing.legs import pattern_points
from hga_pointing.sequencing.patterns import PatternPoint
from hga_pointing.sequencing.streams import USABLE, StreamMonitor
from hga_pointing.sequencing.transients import TransientRejector

HISTORY_S = 120.0
"""Telemetry kept for pairing, s."""
ATTITUDE_NAMES = ("pitch_rad", "yaw_rad", "roll_rad")
_ATTITUDE_ANGLE_OF = tuple(operator.attrgetter(name) for name in ATTITUDE_NAMES)
ATTITUDE_LOOKBACK_S = 110.0
"""Attitude telemetry before a sample's window searched for quantum crossings, s (within
:data:`HISTORY_S` of it, so the same records whatever the arrival order)."""
RESCREENS = 3
"""Level re-screenings of a contradicted pass's solution (until its samples stay the same)."""
REASON_ABOVE_LEVEL = "above boresight level"
REASON_BELOW_MAIN_LOBE = "below the main lobe"
_Telemetry = TypeVar("_Telemetry", AttitudeRecord, GimbalRecord, NavRecord, StatusRecord)
"""A record kept in one of a pass's time-ordered input buffers."""


def level_screen(signal_dbm: float, quantisation_step_db: float, level_dbm: float, level_sigma_dbm: float,
                 settings: PassSettings) -> str:
    """Why a sample's level is unusable against a boresight level z11 (N(level, sigma^2)), '' if usable.

    Above z11 + 3 sigma plus the noise margin no pointing can take the
    signal (:func:`~hga_pointing.estimation.measurement.screen_sample`); below z11 - 10 dB
    it is outside the main lobe, the only part calibrated and modelled
    (Section II).  The pass applies it to the flown samples, the planner to
    the samples it predicts.
    """
    limit = level_dbm + 3.0 * level_sigma_dbm
    if signal_dbm > limit + settings.validity_k_sigma * settings.noise_sigma_db + 0.5 * quantisation_step_db:
        return REASON_ABOVE_LEVEL
    if signal_dbm < level_dbm + MAIN_LOBE_CALIBRATION_DB:
        return REASON_BELOW_MAIN_LOBE
    return ""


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
        self.points: dict[int, PatternPoint] = pattern_points(plan.pattern, settings.sequencer,
                                                                     plan.half_size_rad)
        self.rejector = TransientRejector(settings.transient)
        self.monitors = {name: StreamMonitor(name) for name in ("attitude", "gimbal", "agc_x", "status", "nav")}
        self._attitude: deque[AttitudeRecord] = deque()
        self._attitude_extremes: list[tuple[float, float] | None] = [None, None, None]
        """(least, greatest) pitch, yaw, roll of the attitude records pruned so far."""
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
            for gone in self._prune(self._attitude, rec.time_s):
                self._attitude_extremes = [_widened(extreme, angle_of(gone)) for extreme, angle_of
                                           in zip(self._attitude_extremes, _ATTITUDE_ANGLE_OF, strict=True)]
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
            # As the other telemetry: a sample needs the status of its averaging window and the
            # one before it (_point_at), and the state saved during a pass holds this buffer.
            self._prune(self._status, rec.time_s)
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
    def _prune(self, buffer: deque[_Telemetry], now_s: float, keep: float = HISTORY_S) -> list[_Telemetry]:
        """Forget records no undecided AGC sample can need; returns them, oldest first.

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
        gone = []
        while buffer and buffer[0].time_s < horizon:
            gone.append(buffer.popleft())
        return gone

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
            screened = screen_sample(rec, expected_boresight_dbm=math.inf, noise_sigma_db=self.settings.noise_sigma_db,
                                     k_sigma=self.settings.validity_k_sigma)
            self._awaiting[rec.time_s] = screened
            for decision in self.rejector.feed(rec.time_s, rec.signal_dbm, screened.valid, screened.invalid_reason):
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
        level = level_screen(rec.signal_dbm, rec.quantisation_step_db, float(self.prior_mean[Z11]),
                             math.sqrt(max(float(self.prior_cov[Z11, Z11]), 0.0)), self.settings)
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
        """The sample with the telemetry of its 5-s window moved back by the AGC's lag
        (:attr:`~hga_pointing.estimation.pass_types.PassSettings.agc_lag_s`: the pointing the
        sample measured), or None (counted as a rejection when ``count``); a slew anywhere from
        the window's start to the sample rejects it."""
        period = self.settings.telemetry_period_s
        # The sample reports the level agc_lag_s before its window's centre; the telemetry
        # records of the window (t - 5, t] are centred half a period after it.
        end = rec.time_s - round((self.settings.agc_lag_s + 0.5 * period) / period) * period
        start = end - self.settings.transient.averaging_s
        att = [a for a in self._attitude if start < a.time_s <= end]
        gim = [g for g in self._gimbal if start < g.time_s <= end]
        needed = max(1, int(round(self.settings.transient.averaging_s / period)) - 1)
        reason = ""
        if len(att) < needed or len(gim) < needed:
            reason = "stale telemetry"
        elif any(g.moving for g in self._gimbal if start < g.time_s <= rec.time_s):
            reason = "slew"
        boom_rad, dish_rad = self._gimbal_angles(gim) if not reason else (None, None)
        if not reason and (boom_rad is None or dish_rad is None):
            reason = "no commanded target in the telemetry"
        nav = self._nav_at(rec.time_s) if not reason else None
        if not reason and nav is None:
            reason = "no navigation"
        if reason or nav is None or boom_rad is None or dish_rad is None:
            if count:
                self.rejections[reason] += 1
            return None
        attitude = self._attitude_angles(start, end)
        try:
            return Observation(
                time_s=rec.time_s, signal_dbm=rec.signal_dbm,
                boom_rad=boom_rad, dish_rad=dish_rad,
                pitch_rad=attitude[0][0], yaw_rad=attitude[1][0], roll_rad=attitude[2][0],
                pitch_sigma_rad=attitude[0][1], yaw_sigma_rad=attitude[1][1], roll_sigma_rad=attitude[2][1],
                earth_unit_a=nav.earth_unit_a, beta_s_rad=nav.beta_s_rad,
                backlash_offset_boom_rad=side_offset_rad(point.boom_side, self.backlash_rad["boom"]),
                backlash_offset_dish_rad=side_offset_rad(point.dish_side, self.backlash_rad["dish"]),
            )
        except MeasurementError as exc:
            if count:
                self.rejections[f"bad observation: {exc}"] += 1
            return None

    def _attitude_angles(self, start: float, end: float) -> list[tuple[float, float]]:
        """(angle, 1-sigma) of pitch, yaw and roll over a sample's window (start, end]: the
        mean of its records' angles recovered between quanta from the telemetry of the
        :data:`ATTITUDE_LOOKBACK_S` before it
        (:func:`~hga_pointing.estimation.attitude_telemetry.dequantised`), and the mean of
        their sigmas (one error, nearly common to the window's records)."""
        upto = [a for a in self._attitude if a.time_s <= end]
        since = end - ATTITUDE_LOOKBACK_S
        history = [a for a in upto if a.time_s > since]
        times = [a.time_s for a in history]
        window = [k for k, t in enumerate(times) if t > start]
        accel = self.settings.attitude_accel_rad_per_s2
        out = []
        for axis, (angle_of, quantum) in enumerate(zip(_ATTITUDE_ANGLE_OF, TELEMETRY_QUANTUM_RAD, strict=True)):
            extremes = _extended(self._attitude_extremes[axis], list(map(angle_of, upto)))
            angles = dequantised(times, list(map(angle_of, history)), quantum, window, accel, extremes)
            out.append((float(np.mean([a for a, _ in angles])), float(np.mean([s for _, s in angles]))))
        return out

    @staticmethod
    def _gimbal_angles(gim: list[GimbalRecord]) -> tuple[float | None, float | None]:
        """The boom and dish pot-frame angles of a sample's window: the mean pot readings
        less their targets' known rounding
        (:func:`~hga_pointing.estimation.measurement.pot_frame_angle`; None for an axis
        without one telemetered target in the window)."""
        return (pot_frame_angle([g.boom_rad for g in gim], [g.boom_target_rad for g in gim]),
                pot_frame_angle([g.dish_rad for g in gim], [g.dish_target_rad for g in gim]))

    def _nav_at(self, time_s: float) -> NavRecord | None:
        best = None
        for nav in self._nav_history:
            if nav.time_s <= time_s + 1e-9:
                best = nav
        return best or self._nav

    # --- estimates -------------------------------------------------------------------
    def _solver(self, prior_cov: NDArray[np.float64] | None = None) -> PassSolver:
        """The solver of the pass's accepted samples as they stand, from its prior (covariance
        ``prior_cov`` instead when given: :meth:`_adapt`'s wider prior)."""
        cov = self.prior_cov if prior_cov is None else prior_cov
        return PassSolver(self.plan, self.points, self.samples, self.prior_mean, cov, self.settings,
                          backlash_rad=self.backlash_rad, backlash_sigma_rad=self.backlash_sigma_rad,
                          gap_prior_rad=self.gap_prior_rad, gap_prior_sigma_rad=self.gap_prior_sigma_rad)

    def solve(self, quick: bool = False) -> tuple[CalibrationFilter, bool]:
        """The pass's estimate from the pointing samples so far (prior if none); ``quick`` is the
        one-round live estimate (:meth:`~hga_pointing.estimation.pass_solver.PassSolver.solve`)."""
        return self._solver().solve(quick)

    def _estimate(self, prior_cov: NDArray[np.float64] | None = None) -> PassSolution:
        """z (and the gap with it) from the pass's samples and prior, as they stand (see :meth:`_solver`)."""
        return self._solver(prior_cov).estimate()

    def _assess(self, solution: PassSolution, prior_cov: NDArray[np.float64]) -> Contradiction:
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
            reason = level_screen(c.sample.observation.signal_dbm, c.quantisation_step_db, level_dbm,
                                  level_sigma_dbm, self.settings)
            if reason:
                self.screened_out.append(replace(c, reason=reason))
            else:
                self.samples.append(c.sample)

    def _adapt(self, first: PassSolution, verdict: Contradiction) -> tuple[PassSolution, Contradiction]:
        """Solve a contradicted pass again from a wider prior (the module docstring of
        :mod:`hga_pointing.estimation.contradiction`), its samples screened at the level each
        solution finds; the smallest scale whose solution no longer contradicts its prior is
        kept.  When none does, the first solution and its screening stay."""
        kept = (self.samples, self.screened_out)
        candidates = [ScreenedSample(s, 0.0, "") for s in self.samples] + list(self.screened_out)
        above = [c.sample.observation.signal_dbm for c in self.screened_out if c.reason == REASON_ABOVE_LEVEL]
        # Samples above the level the prior predicts: the level is at least the highest of them.
        level = max([float(first.mean[Z11])] + ([max(above)] if len(above) >= MIN_COUNT else []))
        toward = first.mean.copy()
        if not first.used:
            toward[Z11] = level  # no sample used: the data moved only the level
        directions = [toward]
        solver = self._solver()
        pointing = [s.observation for s in solver.pointing()]
        through = solver.through_brightest(pointing) if pointing else None
        if through is not None:
            # A pattern far from the prior's direction (an acquisition search re-centred it):
            # the first solution is a compromise with the prior, so widen toward the
            # direction of the brightest sample as well.
            through[Z11] = level
            directions.append(through)
        for toward, scale in ((t, k) for t in directions for k in INFLATION_LADDER):
            widened = widened_prior(self.prior_cov, self.prior_mean, toward, scale)
            level_sigma = math.sqrt(float(widened[Z11, Z11]))
            self._rescreen(candidates, level, level_sigma)
            solution = self._estimate(widened)
            for _ in range(RESCREENS):
                # The screens at the level the solution found must keep the samples it used.
                used = [id(s) for s in self.samples]
                self._rescreen(candidates, float(solution.mean[Z11]), level_sigma)
                if [id(s) for s in self.samples] == used or not self.samples:
                    break
                solution = self._estimate(widened)
            if self._assess(solution, widened).resolved:
                return solution, replace(verdict, inflation=scale)
            level = float(solution.mean[Z11]) if solution.used else level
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
            unused = len(self.samples) - len(self._solver().pointing())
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
        """The pass's state (JSON-able) for a restarted node
        (:func:`~hga_pointing.estimation.pass_state.pass_state_dict`)."""
        return pass_state_dict(self)

    def restore(self, state: dict[str, Any]) -> None:
        """Continue from a saved state (:func:`~hga_pointing.estimation.pass_state.restore_pass`)."""
        restore_pass(self, state)


def _widened(extremes: tuple[float, float] | None, value: float) -> tuple[float, float]:
    """(least, greatest) with ``value``."""
    return (value, value) if extremes is None else (min(extremes[0], value), max(extremes[1], value))


def _extended(extremes: tuple[float, float] | None, values: list[float]) -> tuple[float, float] | None:
    """:func:`_widened` with each of ``values`` in turn, the same comparisons in the same order
    (``min(lo, v)`` is ``v`` exactly when ``v < lo``), without a call per value."""
    if not values:
        return extremes
    lo, hi = (values[0], values[0]) if extremes is None else extremes
    for v in values:
        if v < lo:
            lo = v
        if v > hi:
            hi = v
    return lo, hi


__all__ = [
    "CalibrationPass",
    "HISTORY_S",
    "REASON_ABOVE_LEVEL",
    "REASON_BELOW_MAIN_LOBE",
    "RESCREENS",
    "level_screen",
]
