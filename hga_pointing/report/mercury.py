"""Boresight pointing error at Mercury encounter (memo Fig. 13).

"Figure 13 illustrates pointing performance observed at a time when the
profile was optimized (Mercury encounter) and the actual effect of limit
cycle motion is taken into account ... Estimates of boresight pointing are
based on the last calibration ten days earlier.  Of the 78 points plotted,
only six have pointing error in excess of 0.5 deg, none is greater than
0.7 deg" (Section V).

Here: :data:`~hga_pointing.constants.MEMO_MERCURY_POINTING` samples, evenly
spread over :data:`DEFAULT_SPAN_S` from the encounter day.  At each the
ground commands the compensated angles of the estimate (as
:func:`hga_pointing.estimation.scoring.boresight_error` does: approached
clockwise, half the estimated external backlash added back), rounded to the
0.125 deg Position Mode grid (the command resolution); the true antenna is
the command plus the pot null minus half the true structural backlash; the
true attitude is the seeded limit cycle (:func:`hga_pointing.sim.world.make_attitude`)
plus the sensor nulls.  The error is the angle between boresight and the
true Earth direction in frame G; its G x (cross-dish) and G y (dish)
components are kept for the scatter plot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hga_pointing.constants import (
    DEG,
    MEMO_MERCURY_POINTING,
    MERCURY_ENCOUNTER_DAY,
    POSITION_MODE_RESOLUTION_RAD,
    SECONDS_PER_DAY,
)
from hga_pointing.errors import HgaError
from hga_pointing.model.attitude import null_offsets_rad
from hga_pointing.model.pointing import Solution
from hga_pointing.sequencing.legs import expected_direction
from hga_pointing.sim.world import Navigation, TruthSignal, WorldConfig, make_attitude

FloatArray = NDArray[np.float64]

DEFAULT_SPAN_S = 6.5 * 3600.0
"""Time over which the samples are spread: one DSS-14 pass (our choice; the memo gives none)."""
THRESHOLDS_DEG: tuple[float, float] = (0.5, 0.7)
"""The memo's marks in Fig. 13."""


@dataclass(frozen=True)
class MercuryPointing:
    """Fig. 13 samples.

    Attributes:
        time_s: sample times, s from launch.
        error_deg: boresight-to-Earth angle.
        cross_dish_deg, dish_deg: its G x and G y components (Earth offset from boresight).
        static_error_deg: the error with the command unrounded and the attitude at the
            centre of its limit cycle, at the first sample.
    """

    time_s: FloatArray
    error_deg: FloatArray
    cross_dish_deg: FloatArray
    dish_deg: FloatArray
    static_error_deg: float

    def count_above(self, threshold_deg: float) -> int:
        """Samples whose error exceeds ``threshold_deg``."""
        return int(np.count_nonzero(self.error_deg > threshold_deg))

    @property
    def counts(self) -> dict[float, int]:
        """Samples above each of the memo's marks (0.5 and 0.7 deg)."""
        return {t: self.count_above(t) for t in THRESHOLDS_DEG}


def grid_command(angle_rad: float, step_rad: float = POSITION_MODE_RESOLUTION_RAD) -> float:
    """A Position Mode command: the angle rounded to the 0.125 deg grid."""
    return round(angle_rad / step_rad) * step_rad


def _error_components(xi: FloatArray) -> tuple[float, float, float]:
    error = math.atan2(math.hypot(float(xi[0]), float(xi[1])), float(xi[2]))
    return error / DEG, math.atan2(float(xi[0]), float(xi[2])) / DEG, math.atan2(float(xi[1]), float(xi[2])) / DEG


def mercury_pointing(
    world: WorldConfig,
    estimate_si: FloatArray | None,
    solution: Solution = Solution.SECONDARY,
    backlash_rad: tuple[float, float] = (0.0, 0.0),
    *,
    navigation: Navigation | None = None,
    day: float = MERCURY_ENCOUNTER_DAY,
    n_samples: int = MEMO_MERCURY_POINTING["samples"],
    span_s: float = DEFAULT_SPAN_S,
) -> MercuryPointing:
    """The Fig. 13 pointing errors with the antenna commanded from ``estimate_si``.

    Args:
        world: configuration and hidden truth.
        estimate_si: the last calibration's z (SI); None for the nominal angles.
        solution: gimbal solution in use (secondary at Mercury).
        backlash_rad: estimated external backlash (boom, dish) the ground adds back.
        navigation: reuse a navigation object.
        day: days from launch of the first sample.
        n_samples: number of samples (memo: 78).
        span_s: time over which they are spread.

    Raises:
        HgaError: ``n_samples`` < 1 or ``span_s`` < 0.
    """
    if n_samples < 1 or not span_s >= 0.0:
        raise HgaError(f"mercury_pointing: need n_samples >= 1 and span_s >= 0, got {n_samples!r}, {span_s!r}")
    navigation = navigation or Navigation(world)
    truth = TruthSignal(world)
    z = world.truth.z_si
    lag = world.models.backlash
    t0 = day * SECONDS_PER_DAY
    times = t0 + np.linspace(0.0, span_s, n_samples)
    attitude = make_attitude(world, t0)
    errors, cross, dish = [], [], []
    static = float("nan")
    for k, t in enumerate(times):
        nav = navigation.record(float(t))
        boom_cmd, dish_cmd, _ = expected_direction(world.mounting, nav, solution, estimate_si, *backlash_rad)
        if k == 0:
            nulls = tuple(float(v) for v in null_offsets_rad(z, nav.beta_s_rad))
            xi0 = truth.earth_in_g(nav, nulls, boom_cmd + float(z[6]) - 0.5 * lag.structural_boom_rad,
                                   dish_cmd + float(z[8]) - 0.5 * lag.structural_dish_rad)
            static = _error_components(xi0)[0]
        boom_antenna = grid_command(boom_cmd) + float(z[6]) - 0.5 * lag.structural_boom_rad
        dish_antenna = grid_command(dish_cmd) + float(z[8]) - 0.5 * lag.structural_dish_rad
        attitude.advance_to(float(t))
        att = attitude.true_attitude(nav.beta_s_rad)
        xi = truth.earth_in_g(nav, (att.pitch_rad, att.yaw_rad, att.roll_rad), boom_antenna, dish_antenna)
        e, cx, cy = _error_components(xi)
        errors.append(e)
        cross.append(cx)
        dish.append(cy)
    return MercuryPointing(times, np.array(errors), np.array(cross), np.array(dish), static)
