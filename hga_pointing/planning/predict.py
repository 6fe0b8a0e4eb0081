"""Predicted pointing knowledge of a calibration schedule, without a simulation (memo Sections III-V).

For each calibration of a schedule, :func:`predict_schedule` lays the pattern the
sequencer would fly (:func:`~hga_pointing.sequencing.legs.build_pattern` about
:func:`~hga_pointing.sequencing.legs.flown_direction`), places on it the AGC
samples that the slew windows and their margins leave (the rule of
:mod:`hga_pointing.sequencing.transients`), and gives those samples the signal
the ground's model predicts at the ground's current mean: data that fit the mean
exactly.  The pass solver of the ground segment then reduces them, with the same
prior (flip-flop policy, z11 reset: :meth:`GroundSegment.pass_prior`), noise,
attitude-telemetry errors, pot-frame angles and joint backlash solve as a
flown pass.  Its estimate stays at the mean, and its covariance is that of the
filter linearised there: the covariance a flight would report, in expectation,
if the truth were the ground's mean.

An uncompensated pattern (the first calibration; the first in a new solution
when the flip-flop policy throws the compensation out) sits off the beam by an
offset the planner cannot know.  It is predicted at the Gauss-Hermite nodes of
that offset's a priori normal (:func:`uncompensated_offsets`), with the points
the ground's level screen leaves, re-centred where the acquisition search
would be, and its covariance is the weighted mean over the nodes.

What it does not model, and why it is still a prediction of the flown result:

- the knowledge error of a compensated pattern: it sits off the beam centre by
  the error the ground does not know yet, which changes the slopes it samples;
  after the first calibration that error is a small fraction of the 0.9 deg
  half-beamwidth;
- samples lost to the data-driven transient test and the innovation gate,
  which remove few samples of a nominal pass (about 7 % of a revised pass);
- the z11 offset and the attitude limit cycle, which move points near the
  level screen below it (the corners of revised patterns above 0.75 deg).

The encounter ellipses (Fig. 10-11) come from the covariance of the last
calibration before each encounter, mapped at the encounter's geometry.

Design notes: docs/design.md, "planning/: predicting and optimising a schedule".
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hga_pointing.config import AcquisitionSettings, Calibration, MissionEvents, Schedule
from hga_pointing.constants import SECONDS_PER_DAY
from hga_pointing.estimation.backlash import side_offset_rad
from hga_pointing.estimation.campaign import make_ground, pass_settings
from hga_pointing.estimation.ground import GroundSegment, compensation_reset
from hga_pointing.estimation.measurement import Observation, geometry_batch, signal_from_geometry
from hga_pointing.estimation.pass_solver import PassSolver
from hga_pointing.estimation.pass_types import PassSettings, PointSample, gap_prior
from hga_pointing.estimation.pipeline import level_screen
from hga_pointing.estimation.scoring import accuracy_at
from hga_pointing.model.compensation import compensated_angles
from hga_pointing.model.error_model import PARAMETER_NAMES, Z11, covariance_to_table_units
from hga_pointing.model.frames import HgaMounting
from hga_pointing.model.pointing import Solution
from hga_pointing.model.trajectory import TrajectoryStates
from hga_pointing.records import NavRecord
from hga_pointing.sequencing.acquisition import main_lobe_threshold_dbm, on_position_grid
from hga_pointing.sequencing.actions import CalibrationPlan, SequencerConfig
from hga_pointing.sequencing.legs import expected_direction, flown_direction, plan_pattern
from hga_pointing.sequencing.patterns import CalibrationPattern, PatternPoint
from hga_pointing.sim.world import NAVIGATION_PERIOD_S, Navigation, WorldConfig

FloatArray = NDArray[np.float64]
ENCOUNTERS = (("venus", "venus_day"), ("mercury", "mercury_day"))
OFFSET_JACOBIAN_SIGMAS = 0.01
"""Central-difference step of :func:`uncompensated_offsets`, in a priori sigmas of each parameter."""


@dataclass(frozen=True)
class PredictedCalibration:
    """One calibration of a predicted schedule.

    Attributes:
        calibration: the schedule's row.
        samples_per_point: point index -> samples the pattern leaves there (for an
            uncompensated pattern, the mean over its offsets).
        prior_cov, cov: the pass's prior and posterior covariance (SI).
        gap_sigma_rad: (boom, dish) 1-sigma of the external backlash after it.
        searched: the weight of the offsets at which the ground searches for the Earth
            (0 for a compensated pattern).
        compensated: whether the pattern is laid about the compensated direction.
    """

    calibration: Calibration
    samples_per_point: dict[int, float]
    prior_cov: FloatArray
    cov: FloatArray
    gap_sigma_rad: tuple[float, float]
    searched: float = 0.0
    compensated: bool = True

    @property
    def sigma_table(self) -> dict[str, float]:
        """1-sigma per parameter in Table 3 units."""
        table = covariance_to_table_units(self.cov)
        return {name: float(math.sqrt(table[k, k])) for k, name in enumerate(PARAMETER_NAMES)}


@dataclass(frozen=True)
class EncounterPrediction:
    """The predicted pointing knowledge at one encounter (Fig. 10-11)."""

    name: str
    day: float
    from_calibration: int
    sigma_dish_arcmin: float
    sigma_cross_dish_arcmin: float
    ellipse_3sigma_semimajor_arcmin: float
    ellipse_3sigma_semiminor_arcmin: float
    covariance_g_rad2: tuple[tuple[float, float], tuple[float, float]]
    """The 2 x 2 pointing covariance in (G x, G y), rad^2."""


@dataclass(frozen=True)
class SchedulePrediction:
    """Everything :func:`predict_schedule` predicts for a schedule."""

    calibrations: tuple[PredictedCalibration, ...]
    encounters: dict[str, EncounterPrediction]

    def semimajor_3sigma_arcmin(self, encounter: str) -> float:
        """The 3-sigma semi-major at ``encounter`` (inf when no calibration precedes it)."""
        found = self.encounters.get(encounter)
        return math.inf if found is None else found.ellipse_3sigma_semimajor_arcmin

    def to_json(self) -> dict[str, Any]:
        return {
            "calibrations": [{"number": p.calibration.number, "day": p.calibration.day_from_launch,
                              "solution": p.calibration.solution.value, "pattern": p.calibration.pattern.value,
                              "half_size_deg": None if p.calibration.half_size_rad is None
                              else round(math.degrees(p.calibration.half_size_rad), 9),
                              "samples": round(sum(p.samples_per_point.values()), 1),
                              "compensated": p.compensated, "searched": round(p.searched, 6),
                              "samples_per_point": {str(k): v for k, v in sorted(p.samples_per_point.items())},
                              "sigma": p.sigma_table,
                              "gap_sigma_deg": {"boom": math.degrees(p.gap_sigma_rad[0]),
                                                "dish": math.degrees(p.gap_sigma_rad[1])}}
                             for p in self.calibrations],
            "encounters": {name: {"day": e.day, "from_calibration": e.from_calibration,
                                  "sigma_dish_arcmin": e.sigma_dish_arcmin,
                                  "sigma_cross_dish_arcmin": e.sigma_cross_dish_arcmin,
                                  "ellipse_3sigma_semimajor_arcmin": e.ellipse_3sigma_semimajor_arcmin,
                                  "ellipse_3sigma_semiminor_arcmin": e.ellipse_3sigma_semiminor_arcmin,
                                  "covariance_g_rad2": [list(row) for row in e.covariance_g_rad2]}
                           for name, e in self.encounters.items()},
        }


def nominal_sample_times(pattern: CalibrationPattern, start_s: float, settings: PassSettings
                         ) -> list[tuple[float, int]]:
    """(time, slot) of every AGC sample of the pattern's points that no slew window touches.

    A sample averages (t - 5 s, t]; it is kept when that window lies inside one
    point's slot and clear of every slew's nominal window padded by the
    transient rejection's margins (``pre_margin_s`` before, ``post_margin_s``
    after: the receiver's lag and overshoot, Section IV).
    """
    conf = settings.transient
    windows = [(a - conf.pre_margin_s, b + conf.post_margin_s) for a, b in pattern.nominal_slew_windows(start_s)]
    kept = []
    for slot, (t0, point) in enumerate(zip(pattern.slot_start_times_s(start_s), pattern.points, strict=True)):
        if point.index == 0:
            continue
        k = 1
        while (t := t0 + k * conf.averaging_s) <= t0 + point.dwell_s + 1e-9:
            lo = t - conf.averaging_s
            if not any(a < t and lo < b for a, b in windows):
                kept.append((t, slot))
            k += 1
    return kept


def _observation(pattern: CalibrationPattern, point: PatternPoint, time_s: float, geometry: TrajectoryStates, k: int,
                 backlash_rad: dict[str, float]) -> Observation:
    """A sample at ``point`` with the telemetry at its commanded angles and the attitude at the
    centre of its limit cycle (the signal left at zero), geometry row ``k``."""
    boom, dish = pattern.commanded_angles_rad(point)
    earth = geometry.earth_unit_a[k]
    return Observation(
        time_s=time_s, signal_dbm=0.0, boom_rad=boom, dish_rad=dish, pitch_rad=0.0, yaw_rad=0.0, roll_rad=0.0,
        earth_unit_a=(float(earth[0]), float(earth[1]), float(earth[2])), beta_s_rad=float(geometry.beta_s_rad[k]),
        backlash_offset_boom_rad=side_offset_rad(point.boom_side, backlash_rad["boom"]),
        backlash_offset_dish_rad=side_offset_rad(point.dish_side, backlash_rad["dish"]))


def _setup_level_dbm(pattern: CalibrationPattern, plan: CalibrationPlan, navigation: Navigation, mean: FloatArray,
                     settings: PassSettings, backlash_rad: dict[str, float]) -> float:
    """The level at ``mean`` of the acquire slot (the pattern's first point, at the expected
    direction), dBm, mid-slot: what the sequencer judges the set-up point by."""
    point = pattern.points[0]
    t = pattern.slot_start_times_s(plan.start_time_s)[0] + 0.5 * point.dwell_s
    geometry = navigation.geometry([NAVIGATION_PERIOD_S * math.floor(t / NAVIGATION_PERIOD_S)])
    obs = _observation(pattern, point, t, geometry, 0, backlash_rad)
    return float(np.atleast_1d(signal_from_geometry(mean, geometry_batch([obs], settings.mounting)))[0])


def _noise_free_samples(pattern: CalibrationPattern, plan: CalibrationPlan, navigation: Navigation,
                        mean: FloatArray, settings: PassSettings, backlash_rad: dict[str, float]) -> list[PointSample]:
    """The pattern's samples with the telemetry at the commanded angles, the attitude at the
    centre of its limit cycle, and the signal the model gives at ``mean``."""
    times = nominal_sample_times(pattern, plan.start_time_s, settings)
    if not times:
        return []
    # the navigation product of the sample's 10-s bin, as the ground pairs it
    geometry = navigation.geometry([NAVIGATION_PERIOD_S * math.floor(t / NAVIGATION_PERIOD_S) for t, _ in times])
    observations, points = [], []
    for k, (t, slot) in enumerate(times):
        point = pattern.points[slot]
        observations.append(_observation(pattern, point, t, geometry, k, backlash_rad))
        points.append(point)
    signals = signal_from_geometry(mean, geometry_batch(observations, settings.mounting))
    return [PointSample(p.index, p.boom_side, p.dish_side, replace(o, signal_dbm=float(s)))
            for p, o, s in zip(points, observations, np.atleast_1d(signals), strict=True)]


OFFSET_NODES = 5
"""Gauss-Hermite nodes per axis of :func:`uncompensated_offsets` (5 x 5 in all): the encounter
ellipses of Table A1 and of the planned schedule move by under 1 % from 5 to 7 nodes, by 3-5 %
from 3 to 5."""


def _gauss_hermite(n: int) -> list[tuple[float, float]]:
    """The n-point Gauss-Hermite rule of a standard normal: (node, weight), weights summing to 1."""
    nodes, weights = np.polynomial.hermite_e.hermegauss(n)
    return [(float(x), float(w)) for x, w in zip(nodes, weights / weights.sum(), strict=True)]


def uncompensated_offsets(ground: GroundSegment, nav: NavRecord, solution: Solution, mounting: HgaMounting
                          ) -> list[tuple[float, float, float]]:
    """(weight, boom, dish) offsets, rad, that sample where an uncompensated pattern sits off the beam.

    An uncompensated calibration (the first one, and the first in a new solution
    when the flip-flop policy throws the compensation out) is laid about the
    nominal angles.  The beam sits at the compensated angles of the truth
    (Fig. 9), which the planner does not know: a priori they differ from those of
    the prior mean by J (z - mean), with J the compensation's Jacobian in
    z1...z9 and z ~ N(mean, P0) of Table 3.  The offsets are the Gauss-Hermite
    nodes (:data:`OFFSET_NODES` per axis) of that 2-D normal, in its principal axes.
    """
    mean, cov = ground.prior_mean, ground.prior_cov
    earth, beta = nav.earth_unit_a_array, nav.beta_s_rad

    def angles(z: FloatArray) -> FloatArray:
        a = compensated_angles(z, mounting, earth, beta, solution)
        return np.array([a.boom_rad, a.dish_rad])

    jac = np.zeros((2, len(mean)))
    for i in range(Z11):
        step = OFFSET_JACOBIAN_SIGMAS * math.sqrt(float(cov[i, i]))
        up, down = mean.copy(), mean.copy()
        up[i] += step
        down[i] -= step
        jac[:, i] = (angles(up) - angles(down)) / (2.0 * step)
    values, vectors = np.linalg.eigh(jac @ cov @ jac.T)
    axes = vectors * np.sqrt(np.clip(values, 0.0, None))
    nodes = []
    rule = _gauss_hermite(OFFSET_NODES)
    for a, wa in rule:
        for b, wb in rule:
            offset = axes @ np.array([a, b])
            nodes.append((wa * wb, float(offset[0]), float(offset[1])))
    return nodes


def predict_calibration(ground: GroundSegment, calibration: Calibration, index: int, total: int,
                        navigation: Navigation, settings: PassSettings,
                        acquisition: AcquisitionSettings | None = None) -> PredictedCalibration:
    """Predict one calibration from the ground's knowledge, and make its result that knowledge.

    A compensated pattern is centred on the beam of the ground's mean.  An
    uncompensated one is predicted at each offset of
    :func:`uncompensated_offsets`, and its covariance is the weighted mean of
    theirs: the covariance the flight reports, in expectation over the truth.
    Where the set-up point of an offset shows no main lobe, the ground's
    acquisition search (``acquisition``) re-centres the pattern on the beam.
    """
    nav = navigation.record(calibration.time_from_launch_s)
    boom, dish, compensated = flown_direction(settings.mounting, nav, calibration.solution, ground.last_solution,
                                              ground.estimate(), ground.backlash_rad,
                                              compensation_reset(ground.flip_flop.policy))
    plan = CalibrationPlan(calibration.number, index, total, calibration.day_from_launch, calibration.solution,
                           calibration.pattern.value, calibration.time_from_launch_s, boom, dish, compensated,
                           calibration.half_size_rad)
    prior_mean, prior_cov = ground.pass_prior(plan, nav)
    gap_mean, gap_sigma = gap_prior(ground.backlash_rad, ground.backlash_sigma_rad, settings.backlash_allowance_rad)
    backlash = {"boom": gap_mean[0], "dish": gap_mean[1]}
    # the ground's level screen, at the pass's z11 prior: a pattern off the
    # beam loses the points below the main lobe
    level_dbm, level_sigma_dbm = float(prior_mean[Z11]), math.sqrt(max(float(prior_cov[Z11, Z11]), 0.0))
    offsets = [(1.0, 0.0, 0.0)] if compensated else \
        uncompensated_offsets(ground, nav, plan.solution, settings.mounting)
    cov = np.zeros_like(prior_cov)
    gap_sigma_after = np.zeros(2)
    counts: dict[int, float] = {}
    samples_used = searched = 0.0
    for weight, d_boom, d_dish in offsets:
        flown = replace(plan, expected_boom_rad=boom + d_boom, expected_dish_rad=dish + d_dish)
        pattern = plan_pattern(flown, settings.sequencer)
        if acquisition is not None and acquisition.enabled and \
                _setup_level_dbm(pattern, flown, navigation, prior_mean, settings, backlash) < \
                main_lobe_threshold_dbm(acquisition, level_dbm, level_sigma_dbm):
            # no main lobe at the set-up point: the ground searches, and flies the
            # pattern about the beam it finds, on the Position Mode grid
            centre_boom, centre_dish, _ = expected_direction(settings.mounting, nav, plan.solution, prior_mean,
                                                             *ground.backlash_rad)
            flown = replace(plan, expected_boom_rad=on_position_grid(centre_boom),
                            expected_dish_rad=on_position_grid(centre_dish))
            pattern = plan_pattern(flown, settings.sequencer)
            searched += weight
        samples = [s for s in _noise_free_samples(pattern, flown, navigation, prior_mean, settings, backlash)
                   if not level_screen(s.observation.signal_dbm, 0.0, level_dbm, level_sigma_dbm, settings)]
        points = {p.index: p for p in pattern.points if p.index > 0}
        solver = PassSolver(flown, points, samples, prior_mean, prior_cov, settings, backlash_rad=backlash,
                            backlash_sigma_rad={"boom": gap_sigma[0], "dish": gap_sigma[1]},
                            gap_prior_rad=gap_mean, gap_prior_sigma_rad=gap_sigma)
        solution = solver.estimate(quick=True)
        cov += weight * solution.cov
        gap_sigma_after += weight * np.asarray(solution.gap_sigma_rad)
        samples_used += weight * len(samples)
        for s in samples:
            counts[s.point_index] = counts.get(s.point_index, 0.0) + weight
    gap_after = (float(gap_sigma_after[0]), float(gap_sigma_after[1]))
    ground.adopt(plan.solution, prior_mean, cov, solution.gap_rad, gap_after, round(samples_used))
    return PredictedCalibration(calibration, {k: round(v, 1) for k, v in sorted(counts.items())}, prior_cov, cov,
                                gap_after, searched, compensated)


class SchedulePredictor:
    """Predictions of many schedules of one world, each calibration predicted once per prefix.

    Schedules that share their first k calibrations share the ground's knowledge
    after them, so a planner that moves one late calibration repredicts only
    what follows it.  The truth is never used: the world gives the models, the
    prior, the trajectory and the events.
    """

    def __init__(self, world: WorldConfig, sequencer: SequencerConfig | None = None,
                 events: MissionEvents | None = None) -> None:
        self.world = world
        self.sequencer = sequencer
        self.events = events or world.schedule.events
        self.settings = pass_settings(world, sequencer)
        self.navigation = Navigation(world)
        self._after: dict[tuple[Calibration, ...], tuple[GroundSegment, PredictedCalibration]] = {}
        self.passes_predicted = 0

    def _ground_after(self, prefix: tuple[Calibration, ...], total: int) -> GroundSegment:
        if not prefix:
            return make_ground(self.world, self.sequencer)
        cached = self._after.get(prefix)
        if cached is None:
            ground = copy.deepcopy(self._ground_after(prefix[:-1], total))
            predicted = predict_calibration(ground, prefix[-1], len(prefix) - 1, total, self.navigation,
                                            self.settings, self.world.models.acquisition)
            self.passes_predicted += 1
            cached = self._after[prefix] = (ground, predicted)
        return cached[0]

    def predict(self, calibrations: Sequence[Calibration]) -> SchedulePrediction:
        """The covariance after every calibration and the encounter ellipses."""
        cals = tuple(calibrations)
        total = len(cals)
        predicted = []
        for k in range(1, total + 1):
            self._ground_after(cals[:k], total)
            predicted.append(self._after[cals[:k]][1])
        encounters: dict[str, EncounterPrediction] = {}
        for name, attribute in ENCOUNTERS:
            day = float(getattr(self.events, attribute))
            before = [k for k, c in enumerate(cals) if c.day_from_launch <= day]
            if not before:
                continue
            last = predicted[before[-1]]
            ground = self._after[cals[:before[-1] + 1]][0]
            acc = accuracy_at(self.world, self.navigation.record(day * SECONDS_PER_DAY), last.calibration.solution,
                              last.cov, ground.mean)
            cov = acc.covariance_g_rad2
            encounters[name] = EncounterPrediction(
                name, day, last.calibration.number, acc.sigma_dish_arcmin, acc.sigma_cross_dish_arcmin,
                acc.ellipse_3sigma.semi_major_arcmin, acc.ellipse_3sigma.semi_minor_arcmin,
                ((float(cov[0, 0]), float(cov[0, 1])), (float(cov[1, 0]), float(cov[1, 1]))))
        return SchedulePrediction(tuple(predicted), encounters)


def predict_schedule(world: WorldConfig, schedule: Schedule | None = None,
                     sequencer: SequencerConfig | None = None) -> SchedulePrediction:
    """The covariance after every calibration of ``schedule`` (default: the world's) and the
    encounter ellipses, from the ground's prior alone (the truth is not used)."""
    schedule = schedule or world.schedule
    return SchedulePredictor(world, sequencer, schedule.events).predict(schedule.calibrations)


__all__ = ["EncounterPrediction", "PredictedCalibration", "SchedulePrediction", "SchedulePredictor",
           "nominal_sample_times", "uncompensated_offsets",
           "predict_calibration", "predict_schedule"]
