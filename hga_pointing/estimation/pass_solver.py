"""The solve of a calibration pass: z1..z11, and the external backlash with them, from its samples.

:class:`PassSolver` is built from a pass's plan, pattern points, accepted samples, prior and gap
prior, and changes none of them.  The Eq. 13 Kalman filter is run to convergence over the pointing
samples (Section III), the attitude telemetry resolution noise mapped into the signal, from the best
point of a coarse z7 x z9 grid (the gimbal angles are paired at their pot-frame values, which carry
no pot resolution error: :func:`~hga_pointing.estimation.measurement.pot_frame_angle`); from that
solution the gap is estimated jointly with z over every accepted sample (Sections IV-V,
:mod:`hga_pointing.estimation.backlash`).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hga_pointing.errors import HgaError
from hga_pointing.estimation.backlash import (
    JointSolution,
    SidedObservation,
    side_offset_rad,
    solve_joint,
)
from hga_pointing.estimation.filter import CalibrationFilter
from hga_pointing.estimation.measurement import (
    Observation,
    geometry_batch,
    jacobian_batch,
    signal_from_geometry,
)
from hga_pointing.estimation.pass_types import (
    BacklashEstimate,
    PassSettings,
    PointSample,
)
from hga_pointing.model.compensation import compensated_angles
from hga_pointing.model.error_model import Z11
from hga_pointing.sequencing.actions import CalibrationPlan
from hga_pointing.sequencing.patterns import PatternPoint

MIN_BACKLASH_SAMPLES = 6
"""Samples needed at each of the two points of a backlash pair for the pass
to report a measured gap (the joint solution always updates the ground's
knowledge of the gap, however little the pass told about it)."""
MIN_JOINT_POINTS = 3
"""Pointing points with accepted samples needed before the gap is estimated."""
SEARCH_SIGMAS = np.arange(-3.0, 3.01, 0.5)
"""Coarse search grid over z7 and z9, in prior sigmas."""
BRIGHTEST_MIN_OFFSET_RAD = math.radians(0.5)
"""The brightest sample's angles off the prior's compensated angles before a second grid is laid there."""


@dataclass(frozen=True)
class PassSolution:
    """One solve of a pass (:meth:`PassSolver.estimate`)."""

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


class PassSolver:
    """The estimate of one pass from its accepted samples (see the module docstring).

    Args:
        plan: the pass's plan (its pattern and solution).
        points: point index -> pattern point of the plan's pattern.
        samples: the accepted samples, pointing and backlash points alike.
        prior_mean, prior_cov: the prior of the solve (SI; z11 absolute).
        settings: ground settings.
        backlash_rad, backlash_sigma_rad: the gap (boom, dish) the samples are
            corrected with, and its 1-sigma.
        gap_prior_rad, gap_prior_sigma_rad: the gap prior of the joint solution.
    """

    def __init__(self, plan: CalibrationPlan, points: Mapping[int, PatternPoint], samples: list[PointSample],
                 prior_mean: NDArray[np.float64], prior_cov: NDArray[np.float64], settings: PassSettings, *,
                 backlash_rad: Mapping[str, float], backlash_sigma_rad: Mapping[str, float],
                 gap_prior_rad: tuple[float, float], gap_prior_sigma_rad: tuple[float, float]) -> None:
        self.plan = plan
        self.points = points
        self.samples = samples
        self.prior_mean = prior_mean
        self.prior_cov = prior_cov
        self.settings = settings
        self.backlash_rad = backlash_rad
        self.backlash_sigma_rad = backlash_sigma_rad
        self.gap_prior_rad = gap_prior_rad
        self.gap_prior_sigma_rad = gap_prior_sigma_rad

    def _filter(self) -> CalibrationFilter:
        return CalibrationFilter(self.settings.mounting, self.prior_mean, self.prior_cov,
                                 noise_sigma_db=self.settings.noise_sigma_db, gate_sigma=self.settings.gate_sigma)

    def pointing(self) -> list[PointSample]:
        return [s for s in self.samples if self.points[s.point_index].for_pointing]

    def _corrected(self, samples: list[PointSample], reference: NDArray[np.float64],
                   filter_stage: bool = True) -> list[Observation]:
        """Pointing observations with the backlash correction and the telemetry
        resolution noise mapped into the signal (Section III).

        The gimbal angles carry no pot resolution error: the pipeline pairs
        each sample at its pot-frame angle, the reading less its target's known
        rounding (:func:`~hga_pointing.estimation.measurement.pot_frame_angle`).
        What varies from sample to sample is the attitude telemetry resolution
        (the attitude drifts through several quanta during a point), mapped per
        sample through dS/dz1..z3 at ``reference``.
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
        if filter_stage:
            # The gap error is the same for every sample of a point: an
            # equivalent white variance n_point x (dS/dpsi x side x sigma_g / 2)^2.
            for column, axis in ((6, "boom"), (8, "dish")):
                extra = extra + counts * (jac[:, column] * 0.5 * self.backlash_sigma_rad[axis]) ** 2
        for k, name in enumerate(("pitch_sigma_rad", "yaw_sigma_rad", "roll_sigma_rad")):
            sigma = np.array([getattr(o, name) for o in observations], dtype=float)
            extra = extra + jac[:, k] ** 2 * sigma**2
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
        pointing = self.pointing()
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
        through = self.through_brightest(observations)
        if through is not None:
            centres.append(through)
        return [self._grid_best(centre, x0, sigma, info, batch, signals, weights) for centre in centres]

    def _grid_best(self, centre: NDArray[np.float64], x0: NDArray[np.float64], sigma: NDArray[np.float64],
                   info: NDArray[np.floating[Any]], batch: Any, signals: NDArray[np.float64],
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

    def through_brightest(self, observations: list[Observation]) -> NDArray[np.float64] | None:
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
        sided = [SidedObservation(o, s.boom_side, s.dish_side) for o, s in zip(observations, self.samples, strict=True)]
        variances = [self.settings.noise_sigma_db**2 + o.extra_variance_db2 for o in observations]
        return solve_joint(sided, variances, self.prior_mean, self.prior_cov, self.gap_prior_rad,
                           self.gap_prior_sigma_rad, self.settings.mounting, start_mean=reference,
                           gate_sigma=self.settings.gate_sigma)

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

    def estimate(self, quick: bool = False) -> PassSolution:
        """z (and the gap with it) from the pass's samples and prior, as they stand; ``quick``:
        the filter stage in one round from the prior mean (:meth:`solve`), as for data that fit
        the prior mean (the planner's prediction)."""
        flt, converged = self.solve(quick)
        mean, cov, used = flt.x, flt.P, flt.n_accepted
        gap, gap_sigma = self.gap_prior_rad, self.gap_prior_sigma_rad
        backlash: dict[str, BacklashEstimate] = {}
        gated = flt.n_rejected
        considered = len(self.pointing())
        pointing_points = {s.point_index for s in self.pointing()}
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
        return PassSolution(flt, mean, cov, used, gated, considered, converged, joint, gap, gap_sigma, backlash)


__all__ = [
    "BRIGHTEST_MIN_OFFSET_RAD",
    "MIN_BACKLASH_SAMPLES",
    "MIN_JOINT_POINTS",
    "PassSolution",
    "PassSolver",
    "SEARCH_SIGMAS",
]
