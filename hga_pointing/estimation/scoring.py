"""Scoring a calibration against the hidden truth, and the memo's figures of merit.

Only the campaign reports and the tests use the truth; the ground segment
(pipeline, ground, sequencer) never sees it.

- NEES of the estimate against the truth (is the filter honest?);
- the true boresight pointing error when the antenna is commanded with an
  estimate (Table 4 item 1, "residual calibration error", evaluated at the
  next calibration as the memo did; Fig. 13 at Mercury);
- the calibration accuracy (Fig. 10) and error ellipses (Fig. 11);
- the worst-case pointing budget (Table 4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hga_pointing.estimation.accuracy import (
    CalibrationAccuracy,
    calibration_accuracy,
    earth_pointed_chain,
    pointing_sensitivity,
)
from hga_pointing.estimation.budget import BudgetGeometry, WorstCaseBudget, worst_case_budget
from hga_pointing.model.attitude import null_offsets_rad
from hga_pointing.model.error_model import Z11
from hga_pointing.model.pointing import Solution
from hga_pointing.records import NavRecord
from hga_pointing.sequencing.legs import expected_direction
from hga_pointing.sim.world import TruthSignal, WorldConfig, true_z11_offset_dbm, z11_pass_number


def truth_vector(world: WorldConfig, calibration: int, nav: NavRecord) -> NDArray[np.float64]:
    """The true z of a calibration in the filter's convention (z11 absolute, dBm)."""
    z = np.array(world.truth.z_si, dtype=float)
    z[Z11] = nav.predicted_x_level_dbm + true_z11_offset_dbm(world, z11_pass_number(world.schedule, calibration))
    return z


def nees(mean: NDArray[np.float64], cov: NDArray[np.float64], truth: NDArray[np.float64]) -> float:
    """Normalised estimation error squared over all 11 parameters."""
    error = np.asarray(mean, dtype=float) - np.asarray(truth, dtype=float)
    return float(error @ np.linalg.solve(cov, error))


@dataclass(frozen=True)
class PointingGeometry:
    """The commanded shaft angles and the resulting true pointing error."""

    boom_command_rad: float
    dish_command_rad: float
    error_rad: float


def boresight_error(world: WorldConfig, truth_signal: TruthSignal, nav: NavRecord, solution: Solution,
                    estimate: NDArray[np.float64] | None, backlash_rad: tuple[float, float]) -> PointingGeometry:
    """True angle between boresight and Earth when pointed with ``estimate``.

    The ground commands the compensated angles (nominal without an estimate)
    approached clockwise; the true shaft is the command plus the pot null, the
    antenna lags by half the true structural backlash, and the attitude sits
    at the centre of its limit cycle (telemetry zero, true = sensor null).
    """
    boom_cmd, dish_cmd, _ = expected_direction(world.mounting, nav, solution, estimate, *backlash_rad)
    z = world.truth.z_si
    b = world.models.backlash
    boom_antenna = boom_cmd + z[6] - 0.5 * b.structural_boom_rad
    dish_antenna = dish_cmd + z[8] - 0.5 * b.structural_dish_rad
    pitch, yaw, roll = (float(v) for v in null_offsets_rad(z, nav.beta_s_rad))
    xi = truth_signal.earth_in_g(nav, (pitch, yaw, roll), boom_antenna, dish_antenna)
    return PointingGeometry(boom_cmd, dish_cmd, float(math.atan2(math.hypot(xi[0], xi[1]), xi[2])))


def accuracy_at(world: WorldConfig, nav: NavRecord, solution: Solution, cov: NDArray[np.float64],
                mean: NDArray[np.float64] | None = None) -> CalibrationAccuracy:
    """Calibration accuracy (dish, cross-dish, ellipses) of ``cov`` at a geometry."""
    chain, _ = earth_pointed_chain(world.mounting, nav.earth_unit_a_array, solution)
    return calibration_accuracy(chain, nav.beta_s_rad, nav.earth_unit_a_array, cov, mean)


def knowledge_error_at(world: WorldConfig, nav: NavRecord, solution: Solution, estimate: NDArray[np.float64],
                       truth_si: NDArray[np.float64]) -> NDArray[np.float64]:
    """J (z^ - z): the estimate's error mapped into (G x, G y) at a geometry, rad (Section V, Fig. 10).

    The quantity whose covariance :func:`accuracy_at` gives: the Monte Carlo
    scatter of it is what a predicted ellipse is checked against.
    """
    chain, _ = earth_pointed_chain(world.mounting, nav.earth_unit_a_array, solution)
    sensitivity = pointing_sensitivity(chain, nav.beta_s_rad, nav.earth_unit_a_array, estimate)
    return np.asarray(sensitivity @ (np.asarray(estimate, dtype=float) - np.asarray(truth_si, dtype=float)))


def budget_at(world: WorldConfig, nav: NavRecord, solution: Solution, residual_x_rad: float,
              backlash_calibrated: bool, column: int | str | None) -> WorstCaseBudget:
    """Table 4 at a geometry."""
    _, angles = earth_pointed_chain(world.mounting, nav.earth_unit_a_array, solution)
    return worst_case_budget(BudgetGeometry(world.mounting, angles.boom_rad, angles.dish_rad), residual_x_rad,
                             world.models, backlash_calibrated=backlash_calibrated, column=column)
