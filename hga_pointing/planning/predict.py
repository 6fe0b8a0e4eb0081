"""Predicted pointing knowledge of a calibration schedule, without a simulation (memo Sections III-V).

For each calibration of a schedule, :func:`predict_schedule` lays the pattern the
sequencer would fly (:func:`~hga_pointing.sequencing.legs.build_pattern` about
:func:`~hga_pointing.sequencing.legs.expected_direction`), places on it the AGC
samples that the slew windows and their margins leave (the rule of
:mod:`hga_pointing.sequencing.transients`), and gives those samples the signal
the ground's model predicts at the ground's current mean: data that fit the mean
exactly.  The pass solver of the ground segment then reduces them, with the same
prior (flip-flop policy, z11 reset: :meth:`GroundSegment.pass_prior`), noise,
attitude-telemetry errors, pot-frame angles and joint backlash solve as a
flown pass.  Its estimate stays at the mean, and its covariance is that of the
filter linearised there: the covariance a flight would report, in expectation,
if the truth were the ground's mean.

What it does not model, and why it is still a prediction of the flown result:

- the knowledge error itself: a flown pattern sits off the beam centre by the
  error the ground does not know yet, which changes the slopes it samples;
  after the first calibrations that error is a small fraction of the 0.9 deg
  half-beamwidth; before it, the a priori error is not, which is why the planner
  keeps the first calibration to the patterns made for it (``first_patterns``,
  the initial box of Fig. 5);
- samples lost to the data-driven transient test, the innovation gate and the
  level screens, which remove few samples of a nominal pass.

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

from hga_pointing.config import Calibration, MissionEvents, Schedule
from hga_pointing.constants import SECONDS_PER_DAY
from hga_pointing.estimation.backlash import side_offset_rad
from hga_pointing.estimation.campaign import make_ground, pass_settings
from hga_pointing.estimation.ground import GroundSegment
from hga_pointing.estimation.measurement import Observation, geometry_batch, signal_from_geometry
from hga_pointing.estimation.pass_solver import PassSolver
from hga_pointing.estimation.pass_types import PassSettings, PointSample, gap_prior
from hga_pointing.estimation.scoring import accuracy_at
from hga_pointing.model.error_model import PARAMETER_NAMES, covariance_to_table_units
from hga_pointing.sequencing.actions import CalibrationPlan, SequencerConfig
from hga_pointing.sequencing.legs import expected_direction, plan_pattern
from hga_pointing.sequencing.patterns import CalibrationPattern
from hga_pointing.sim.world import NAVIGATION_PERIOD_S, Navigation, WorldConfig

FloatArray = NDArray[np.float64]
ENCOUNTERS = (("venus", "venus_day"), ("mercury", "mercury_day"))


@dataclass(frozen=True)
class PredictedCalibration:
    """One calibration of a predicted schedule.

    Attributes:
        calibration: the schedule's row.
        samples_per_point: point index -> samples the pattern leaves there.
        prior_cov, cov: the pass's prior and posterior covariance (SI).
        gap_sigma_rad: (boom, dish) 1-sigma of the external backlash after it.
    """

    calibration: Calibration
    samples_per_point: dict[int, int]
    prior_cov: FloatArray
    cov: FloatArray
    gap_sigma_rad: tuple[float, float]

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
                              "samples": sum(p.samples_per_point.values()),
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
        boom, dish = pattern.commanded_angles_rad(point)
        earth = geometry.earth_unit_a[k]
        observations.append(Observation(
            time_s=t, signal_dbm=0.0, boom_rad=boom, dish_rad=dish, pitch_rad=0.0, yaw_rad=0.0, roll_rad=0.0,
            earth_unit_a=(float(earth[0]), float(earth[1]), float(earth[2])),
            beta_s_rad=float(geometry.beta_s_rad[k]),
            backlash_offset_boom_rad=side_offset_rad(point.boom_side, backlash_rad["boom"]),
            backlash_offset_dish_rad=side_offset_rad(point.dish_side, backlash_rad["dish"])))
        points.append(point)
    signals = signal_from_geometry(mean, geometry_batch(observations, settings.mounting))
    return [PointSample(p.index, p.boom_side, p.dish_side, replace(o, signal_dbm=float(s)))
            for p, o, s in zip(points, observations, np.atleast_1d(signals), strict=True)]


def predict_calibration(ground: GroundSegment, calibration: Calibration, index: int, total: int,
                        navigation: Navigation, settings: PassSettings) -> PredictedCalibration:
    """Predict one calibration from the ground's knowledge, and make its result that knowledge."""
    nav = navigation.record(calibration.time_from_launch_s)
    boom, dish, compensated = expected_direction(settings.mounting, nav, calibration.solution, ground.estimate(),
                                                 *ground.backlash_rad)
    plan = CalibrationPlan(calibration.number, index, total, calibration.day_from_launch, calibration.solution,
                           calibration.pattern.value, calibration.time_from_launch_s, boom, dish, compensated,
                           calibration.half_size_rad)
    prior_mean, prior_cov = ground.pass_prior(plan, nav)
    gap_mean, gap_sigma = gap_prior(ground.backlash_rad, ground.backlash_sigma_rad, settings.backlash_allowance_rad)
    backlash = {"boom": gap_mean[0], "dish": gap_mean[1]}
    pattern = plan_pattern(plan, settings.sequencer)
    samples = _noise_free_samples(pattern, plan, navigation, prior_mean, settings, backlash)
    points = {p.index: p for p in pattern.points if p.index > 0}
    solver = PassSolver(plan, points, samples, prior_mean, prior_cov, settings, backlash_rad=backlash,
                        backlash_sigma_rad={"boom": gap_sigma[0], "dish": gap_sigma[1]},
                        gap_prior_rad=gap_mean, gap_prior_sigma_rad=gap_sigma)
    solution = solver.estimate(quick=True)
    ground.adopt(plan.solution, prior_mean, solution.cov, solution.gap_rad, solution.gap_sigma_rad, len(samples))
    counts: dict[int, int] = {}
    for s in samples:
        counts[s.point_index] = counts.get(s.point_index, 0) + 1
    return PredictedCalibration(calibration, counts, prior_cov, solution.cov, solution.gap_sigma_rad)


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
                                            self.settings)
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
           "nominal_sample_times",
           "predict_calibration", "predict_schedule"]
