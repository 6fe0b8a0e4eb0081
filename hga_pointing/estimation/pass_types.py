"""The data of a calibration pass's reduction: its settings, samples, outcome and gap prior.

:class:`PassSettings` configure a :class:`~hga_pointing.estimation.pipeline.CalibrationPass`; its
accepted samples are :class:`PointSample` (an AGC sample paired with the telemetry of its 5-s window,
Section IV) and the ones the level screens set aside :class:`ScreenedSample`; its outcome is a
:class:`PassResult`, with the external backlash of a flown pair as :class:`BacklashEstimate`.
:func:`gap_prior` is the gap prior (boom, dish) a pass starts from, and the resolution noises are
those of the telemetry the samples are paired with (Section III, "telemetry data resolution").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from hga_pointing.constants import (
    FINE_POT_RESOLUTION_RAD,
    PITCH_YAW_TELEMETRY_RESOLUTION_RAD,
    QUANTISATION_SIGMA,
    ROLL_TELEMETRY_RESOLUTION_RAD,
)
from hga_pointing.errors import MeasurementError
from hga_pointing.estimation.contradiction import Contradiction
from hga_pointing.estimation.measurement import Observation
from hga_pointing.model.frames import HgaMounting
from hga_pointing.sequencing.actions import CalibrationPlan, SequencerConfig
from hga_pointing.sequencing.transients import TransientConfig

MIN_GAP_SIGMA_RAD = 1.0e-4
"""Floor of a gap prior sigma, rad (a zero allowance is not a certainty)."""
TELEMETRY_QUANTUM_RAD = (PITCH_YAW_TELEMETRY_RESOLUTION_RAD, PITCH_YAW_TELEMETRY_RESOLUTION_RAD,
                         ROLL_TELEMETRY_RESOLUTION_RAD)
"""Attitude telemetry quanta (pitch, yaw, roll), rad."""
POT_SIGMA_RAD = FINE_POT_RESOLUTION_RAD * QUANTISATION_SIGMA
"""Fine-pot resolution noise, rad."""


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
        agc_lag_s: how late the AGC's samples report the pointing
            (:func:`~hga_pointing.model.agc.ramp_lag_s`): a sample is paired
            with the telemetry of its window moved back by this, to the
            telemetry period.
        attitude_accel_rad_per_s2: the largest angular acceleration of the
            limit cycle's drift (its disturbance), which bounds the error of the
            attitude recovered between telemetry quanta.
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
    agc_lag_s: float = 0.0
    attitude_accel_rad_per_s2: float = 0.0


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


def gap_prior(backlash_rad: tuple[float, float], backlash_sigma_rad: tuple[float, float] | None,
              allowance_rad: tuple[float, float]) -> tuple[tuple[float, float], tuple[float, float]]:
    """The gap prior (mean, sigma) per axis of a pass
    (see :class:`~hga_pointing.estimation.pipeline.CalibrationPass`)."""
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


__all__ = [
    "BacklashEstimate",
    "MIN_GAP_SIGMA_RAD",
    "POT_SIGMA_RAD",
    "PassResult",
    "PassSettings",
    "PointSample",
    "QUANTISATION_SIGMA",
    "ScreenedSample",
    "gap_prior",
]
