"""The ground's knowledge across calibrations (Section V).

Holds the current estimate and covariance of z1..z11 and the estimated
external backlash, opens a :class:`~hga_pointing.estimation.pipeline.CalibrationPass`
per calibration with the right prior, and closes it:

- the a posteriori of one calibration is the a priori of the next, except
  z11, whose mean is re-centred at the predicted link level for the new
  range, its variance reset to 1.0 dBm^2 and its correlations zeroed;
- the fine-pot resolution error changes with the commanded positions, i.e.
  from calibration to calibration, but it is known: at rest the pot-frame
  angle sits at its commanded target, so each pass takes the reading less the
  target's rounding (:func:`~hga_pointing.estimation.measurement.pot_frame_angle`),
  and no process noise is added to z7 and z9 here;
- the external backlash gap (boom, dish) is carried with its sigma: the
  joint (z, gap) posterior of one pass is the gap prior of the next
  (:mod:`hga_pointing.estimation.backlash`);
- at the flip-flop (first calibration in the other gimbal solution) the
  configured policy throws knowledge out (none | compensation_only |
  covariance | all; the memo is ambiguous: README, "Flip-flop policy").

Used identically by the calibration node and the offline campaign; its state
is JSON-able so a restarted node continues where it stopped.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hga_pointing.config import FlipFlopReset, ResetPolicy
from hga_pointing.estimation.filter import CalibrationFilter, flip_flop_reset
from hga_pointing.estimation.pass_types import PassResult, PassSettings
from hga_pointing.estimation.pipeline import CalibrationPass
from hga_pointing.model.pointing import Solution
from hga_pointing.records import NavRecord
from hga_pointing.sequencing.actions import CalibrationPlan


def compensation_reset(policy: ResetPolicy) -> bool:
    """Whether the flip-flop policy throws out the primary-solution compensation."""
    return policy in (ResetPolicy.COMPENSATION_ONLY, ResetPolicy.ALL)


@dataclass
class GroundSegment:
    """State of the ground's estimation across the campaign.

    Args:
        prior_mean, prior_cov: Table 3 a priori (SI; z11 as a deviation).
        settings: reduction settings.
        flip_flop: the flip-flop policy.
    """

    prior_mean: NDArray[np.float64]
    prior_cov: NDArray[np.float64]
    settings: PassSettings
    flip_flop: FlipFlopReset
    mean: NDArray[np.float64] | None = None
    cov: NDArray[np.float64] | None = None
    backlash_rad: tuple[float, float] = (0.0, 0.0)
    backlash_sigma_rad: tuple[float, float] | None = None
    """1-sigma of ``backlash_rad``; None until a calibration has estimated the gap."""
    last_solution: Solution | None = None
    calibrations_done: int = 0
    samples_used_total: int = 0
    results: list[PassResult] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.mean is None:
            self.mean = np.array(self.prior_mean, dtype=float)
        if self.cov is None:
            self.cov = np.array(self.prior_cov, dtype=float)

    @property
    def has_estimate(self) -> bool:
        """True once a calibration has been reduced."""
        return self.calibrations_done > 0

    def pass_prior(self, plan: CalibrationPlan, nav: NavRecord) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The prior of the calibration ``plan`` (flip-flop policy, z11 reset)."""
        assert self.mean is not None and self.cov is not None
        mean, cov = self.mean.copy(), self.cov.copy()
        if self.last_solution is not None and plan.solution is not self.last_solution:
            mean, cov = flip_flop_reset(
                self.flip_flop.policy, mean, cov, self.prior_mean, self.prior_cov,
                self.flip_flop.covariance_parameters or None,
            )
        flt = CalibrationFilter(self.settings.mounting, mean, cov, noise_sigma_db=self.settings.noise_sigma_db,
                                gate_sigma=self.settings.gate_sigma)
        flt.next_calibration(nav.predicted_x_level_dbm + float(self.prior_mean[-1]))
        return flt.x, flt.P

    def begin(self, plan: CalibrationPlan, nav: NavRecord) -> CalibrationPass:
        """Open the reduction of a calibration."""
        mean, cov = self.pass_prior(plan, nav)
        return CalibrationPass(plan, mean, cov, self.settings, self.backlash_rad, self.backlash_sigma_rad)

    def end(self, calibration: CalibrationPass, degraded_points: tuple[int, ...] = ()) -> PassResult:
        """Close a calibration: its posterior becomes the current knowledge."""
        result = calibration.finish(degraded_points)
        self.adopt(calibration.plan.solution, result.mean, result.cov, result.gap_rad, result.gap_sigma_rad,
                   result.samples_used)
        self.results.append(result)
        return result

    def adopt(self, solution: Solution, mean: NDArray[np.float64], cov: NDArray[np.float64],
              gap_rad: tuple[float, float], gap_sigma_rad: tuple[float, float], samples_used: int) -> None:
        """Make a calibration's posterior (flown, or predicted by the planner) the current knowledge."""
        self.mean, self.cov = np.array(mean, dtype=float), np.array(cov, dtype=float)
        if self.settings.estimate_backlash and samples_used > 0:
            # The joint posterior of the gap (estimated with z), however
            # little this pass told about it: the next pass's gap prior.
            self.backlash_rad = gap_rad
            self.backlash_sigma_rad = gap_sigma_rad
        self.last_solution = solution
        self.calibrations_done += 1
        self.samples_used_total += samples_used

    def estimate(self) -> NDArray[np.float64] | None:
        """The estimate the sequencer compensates with (None before any calibration)."""
        return None if not self.has_estimate or self.mean is None else self.mean.copy()

    # --- persistence -------------------------------------------------------------
    def to_state_dict(self) -> dict[str, Any]:
        assert self.mean is not None and self.cov is not None
        return {
            "mean": self.mean.tolist(), "cov": self.cov.tolist(), "backlash_rad": list(self.backlash_rad),
            "backlash_sigma_rad": None if self.backlash_sigma_rad is None else list(self.backlash_sigma_rad),
            "last_solution": None if self.last_solution is None else self.last_solution.value,
            "calibrations_done": self.calibrations_done, "samples_used_total": self.samples_used_total,
        }

    def restore(self, state: dict[str, Any]) -> None:
        self.mean = np.array(state["mean"], dtype=float)
        self.cov = np.array(state["cov"], dtype=float)
        self.backlash_rad = (float(state["backlash_rad"][0]), float(state["backlash_rad"][1]))
        sigma = state.get("backlash_sigma_rad")
        self.backlash_sigma_rad = None if sigma is None else (float(sigma[0]), float(sigma[1]))
        self.last_solution = None if state["last_solution"] is None else Solution(state["last_solution"])
        self.calibrations_done = int(state["calibrations_done"])
        self.samples_used_total = int(state["samples_used_total"])
