"""External (structural) backlash estimated jointly with z1..z11 (memo Sections IV-V).

The revised pattern (Figs. 6-7) reaches points 4/5 (boom) and 6/7 (dish)
from both sides so that the "backlash magnitude" can be estimated; the
pointing points are all approached from one side, where an error in the
assumed gap g is indistinguishable from a pot null offset (a constant -g/2 on
the axis).  Solving g with z held fixed and then z with g held fixed (and
reporting z's covariance as if g were exact) makes the filter overconfident
in z7 and z9 by exactly that gap error, and a bad gap from a weak pair
(an uncompensated box after the flip-flop) then biases every later
calibration.

So the pass's last step estimates the augmented state theta = (z1..z11,
g_boom, g_dish) in one Gauss-Newton / information-form solve over the same
accepted samples: a linearised batch update from the pass prior
(z ~ N(z0, P0), g ~ N(g0, sigma_g^2): the ground's knowledge of the gap from
earlier calibrations, or the configured allowance before any) is
algebraically the sequential Kalman filter of Eq. (13) on the augmented state,
so the z covariance it returns carries the gap uncertainty (the marginal of
the joint covariance) and the gap estimate carries z's.  The model of a sample
approached from ``side`` (+1 clockwise, -1 counter-clockwise) is the telemetered
angle plus ``-side x g / 2`` (the antenna lags the shaft by half the gap).

Pure numpy; no rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal, overload

import numpy as np
from numpy.typing import NDArray

from hga_pointing.errors import MeasurementError
from hga_pointing.estimation.measurement import (
    Observation,
    geometry_from_columns,
    jacobian_from_geometry,
    observation_columns,
    signal_from_geometry,
)
from hga_pointing.model.error_model import N_PARAMS, Z10
from hga_pointing.model.frames import HgaMounting

FloatArray = NDArray[np.float64]

GAP = slice(N_PARAMS, N_PARAMS + 2)
"""The state is z1..z11, g_boom, g_dish, then one pot-resolution error per
group of samples read at one phase of the fine-pot grid, boom groups first."""
FD_STEP_RAD = 1.0e-6
"""Central-difference step for dS/d(angle), rad."""
MAX_ITERATIONS = 20
STEP_TOLERANCE_SIGMA = 1.0e-4
"""Iteration stops when no component moves by more than this many prior sigmas."""


@dataclass(frozen=True)
class SidedObservation:
    """An accepted sample with the sides from which its boom and dish were approached.

    ``boom_group`` / ``dish_group`` number the phases of the fine-pot grid the
    pass's samples were read at: samples of one group share one (unknown)
    resolution error of that axis's telemetry.
    """

    observation: Observation
    boom_side: int
    dish_side: int
    boom_group: int = 0
    dish_group: int = 0


@dataclass(frozen=True)
class JointSolution:
    """The joint (z, g) estimate of one pass.

    Attributes:
        mean: z1..z11 (SI).
        cov: their covariance, the marginal of the joint covariance (11x11).
        gap_rad: (boom, dish) gap estimate, rad (>= 0).
        gap_cov: its 2x2 covariance.
        cross_cov: cov(z, g), 11x2.
        accepted: per-sample flags (post-fit gate).
        iterations: Gauss-Newton iterations used.
        converged: the step fell below the tolerance.
    """

    mean: FloatArray
    cov: FloatArray
    gap_rad: FloatArray
    gap_cov: FloatArray
    cross_cov: FloatArray
    accepted: NDArray[np.bool_]
    iterations: int
    converged: bool

    @property
    def gap_sigma_rad(self) -> FloatArray:
        return np.sqrt(np.maximum(np.diag(self.gap_cov), 0.0))


@overload
def side_offset_rad(side: float, gap_rad: float) -> float: ...
@overload
def side_offset_rad(side: FloatArray, gap_rad: float | FloatArray) -> FloatArray: ...
@overload
def side_offset_rad(side: float | FloatArray, gap_rad: FloatArray) -> FloatArray: ...
def side_offset_rad(side: float | FloatArray, gap_rad: float | FloatArray) -> float | FloatArray:
    """Telemetry -> antenna correction: the antenna lags the shaft by half the gap
    behind the direction of the last motion (side +1 after clockwise motion).
    Scalars or arrays."""
    return -0.5 * side * gap_rad


def with_gap(samples: Sequence[SidedObservation], gap_rad: Sequence[float]) -> list[Observation]:
    """The observations with the backlash correction for the gap ``gap_rad``."""
    return [replace(s.observation,
                    backlash_offset_boom_rad=side_offset_rad(s.boom_side, float(gap_rad[0])),
                    backlash_offset_dish_rad=side_offset_rad(s.dish_side, float(gap_rad[1])))
            for s in samples]


@dataclass(frozen=True)
class _Layout:
    """Where the states are, and which samples each pot-resolution state acts on."""

    sides: FloatArray                 # (n, 2)
    groups: tuple[NDArray[np.int_], NDArray[np.int_]]
    offsets: tuple[int, int]          # first state index of the boom / dish groups
    counts: tuple[int, int]           # number of groups per axis (0: not estimated)

    @property
    def size(self) -> int:
        return N_PARAMS + 2 + self.counts[0] + self.counts[1]


@overload
def _model(theta: FloatArray, base: FloatArray, layout: _Layout, mounting: HgaMounting,
           with_jacobian: Literal[True] = True) -> tuple[FloatArray, FloatArray]: ...
@overload
def _model(theta: FloatArray, base: FloatArray, layout: _Layout, mounting: HgaMounting,
           with_jacobian: Literal[False]) -> tuple[FloatArray, None]: ...
def _model(theta: FloatArray, base: FloatArray, layout: _Layout, mounting: HgaMounting,
           with_jacobian: bool = True) -> tuple[FloatArray, FloatArray | None]:
    """Predicted signals (n,) and the joint Jacobian (n, size) at ``theta``.

    ``base``: the samples' :func:`observation_columns` without any backlash
    correction.  The angle used for a sample is its telemetered angle plus
    ``-side x g / 2`` plus its group's resolution correction.
    """
    z = theta[:N_PARAMS]
    columns = base.copy()
    for k in range(2):
        columns[:, k] += side_offset_rad(layout.sides[:, k], theta[N_PARAMS + k])
        if layout.counts[k]:
            columns[:, k] += theta[layout.offsets[k] + layout.groups[k]]
    batch = geometry_from_columns(columns, mounting)
    predicted = np.asarray(signal_from_geometry(z, batch), dtype=float)
    if not with_jacobian:
        return predicted, None
    n = base.shape[0]
    jac = np.zeros((n, layout.size))
    jac[:, :N_PARAMS] = jacobian_from_geometry(z, batch)
    rows = np.arange(n)
    for k in range(2):
        if not (np.any(layout.sides[:, k]) or layout.counts[k]):
            continue
        up, down = columns.copy(), columns.copy()
        up[:, k] += FD_STEP_RAD
        down[:, k] -= FD_STEP_RAD
        d_angle = (np.asarray(signal_from_geometry(z, geometry_from_columns(up, mounting)))
                   - np.asarray(signal_from_geometry(z, geometry_from_columns(down, mounting)))) / (2.0 * FD_STEP_RAD)
        jac[:, N_PARAMS + k] = side_offset_rad(layout.sides[:, k], 1.0) * d_angle
        if layout.counts[k]:
            jac[rows, layout.offsets[k] + layout.groups[k]] = d_angle
    return predicted, jac


def _cost(theta: FloatArray, prior: FloatArray, prior_info: FloatArray, signals: FloatArray,
          base: FloatArray, layout: _Layout, weights: FloatArray,
          mounting: HgaMounting) -> float:
    predicted, _ = _model(theta, base, layout, mounting, with_jacobian=False)
    deviation = theta - prior
    residual = signals - predicted
    return float(deviation @ prior_info @ deviation + np.sum(weights * residual**2))


def _iterate(theta: FloatArray, prior: FloatArray, prior_info: FloatArray, prior_sigma: FloatArray,
             signals: FloatArray, base: FloatArray, layout: _Layout, weights: FloatArray,
             mounting: HgaMounting, active: NDArray[np.bool_]) -> tuple[FloatArray, int, bool]:
    """Damped Gauss-Newton on the joint MAP cost over the ``active`` states;
    returns (theta, iterations, converged)."""
    for iterations in range(1, MAX_ITERATIONS + 1):
        predicted, jac = _model(theta, base, layout, mounting)
        info = prior_info + jac.T @ (weights[:, None] * jac)
        gradient = jac.T @ (weights * (signals - predicted)) - prior_info @ (theta - prior)
        step = np.zeros(layout.size)
        step[active] = np.linalg.solve(info[np.ix_(active, active)], gradient[active])
        cost_now = _cost(theta, prior, prior_info, signals, base, layout, weights, mounting)
        fraction = 1.0
        trial = theta
        while fraction > 1.0 / 1024.0:
            trial = theta + fraction * step
            trial[GAP] = np.maximum(trial[GAP], 0.0)
            if trial[Z10] > 0.0 and _cost(trial, prior, prior_info, signals, base, layout, weights,
                                          mounting) <= cost_now:
                break
            fraction *= 0.5
        else:
            return theta, iterations, True  # no descent left: at the minimum to round-off
        moved = trial - theta
        theta = trial
        if float(np.max(np.abs(moved) / prior_sigma)) < STEP_TOLERANCE_SIGMA:
            return theta, iterations, True
    return theta, MAX_ITERATIONS, False


def solve_joint(
    samples: Sequence[SidedObservation],
    variances_db2: Sequence[float],
    prior_mean: FloatArray,
    prior_cov: FloatArray,
    gap_prior_rad: Sequence[float],
    gap_prior_sigma_rad: Sequence[float],
    mounting: HgaMounting,
    start_mean: FloatArray | None = None,
    *,
    gate_sigma: float,
    telemetry_bias_sigma_rad: Sequence[float] = (0.0, 0.0),
) -> JointSolution:
    """MAP estimate of (z, g) over one pass's samples, with its covariance.

    Args:
        samples: accepted samples (pointing and backlash points) with their sides.
        variances_db2: per-sample measurement variance (noise + mapped
            telemetry noise), dB^2.
        prior_mean, prior_cov: the pass prior of z (SI).
        gap_prior_rad, gap_prior_sigma_rad: (boom, dish) gap prior, rad.
        mounting: HGA mounting.
        start_mean: where to start the iteration in z (default: the prior mean).
        gate_sigma: post-fit residual gate, in sample sigmas.
        telemetry_bias_sigma_rad: (boom, dish) 1-sigma of the fine-pot
            resolution error of each group of samples (``boom_group`` /
            ``dish_group``); 0 = none.  The data see that error only beside
            the nulls z7 and z9, so estimating it with z keeps z7's and z9's
            covariance honest about the nulls themselves.

    Raises:
        MeasurementError: no samples, or a non-positive prior sigma.
    """
    if not samples:
        raise MeasurementError("solve_joint: no samples")
    sigma_g = np.asarray(gap_prior_sigma_rad, dtype=float)
    if sigma_g.shape != (2,) or not np.all(sigma_g > 0.0):
        raise MeasurementError(f"solve_joint: gap prior sigmas must be two positive numbers, "
                               f"got {gap_prior_sigma_rad!r}")
    sigma_q = np.asarray(telemetry_bias_sigma_rad, dtype=float)
    if sigma_q.shape != (2,) or not np.all(sigma_q >= 0.0):
        raise MeasurementError(f"solve_joint: telemetry bias sigmas must be two numbers >= 0, "
                               f"got {telemetry_bias_sigma_rad!r}")
    groups = (np.array([s.boom_group for s in samples], dtype=int),
              np.array([s.dish_group for s in samples], dtype=int))
    if min(int(g.min()) for g in groups) < 0:
        raise MeasurementError("solve_joint: pot groups must be >= 0")
    counts = tuple(int(g.max()) + 1 if sigma_q[k] > 0.0 else 0 for k, g in enumerate(groups))
    layout = _Layout(sides=np.array([[s.boom_side, s.dish_side] for s in samples], dtype=float), groups=groups,
                     offsets=(N_PARAMS + 2, N_PARAMS + 2 + counts[0]), counts=counts)  # type: ignore[arg-type]
    size = layout.size
    prior = np.concatenate([np.asarray(prior_mean, dtype=float), np.asarray(gap_prior_rad, dtype=float),
                            np.zeros(size - N_PARAMS - 2)])
    prior_joint_cov = np.zeros((size, size))
    prior_joint_cov[:N_PARAMS, :N_PARAMS] = prior_cov
    prior_joint_cov[GAP, GAP] = np.diag(sigma_g**2)
    for k in range(2):
        if not counts[k]:
            continue
        block = slice(layout.offsets[k], layout.offsets[k] + counts[k])
        prior_joint_cov[block, block] = np.eye(counts[k]) * sigma_q[k] ** 2
    active = np.diag(prior_joint_cov) > 0.0
    prior_info = np.zeros((size, size))
    prior_info[np.ix_(active, active)] = np.linalg.pinv(prior_joint_cov[np.ix_(active, active)], hermitian=True)
    prior_sigma = np.maximum(np.sqrt(np.diag(prior_joint_cov)), 1.0e-300)
    signals = np.array([s.observation.signal_dbm for s in samples], dtype=float)
    variances = np.asarray(variances_db2, dtype=float)
    base = observation_columns([replace(s.observation, backlash_offset_boom_rad=0.0, backlash_offset_dish_rad=0.0)
                                for s in samples])
    theta = prior.copy()
    if start_mean is not None:
        theta[:N_PARAMS] = start_mean
    # Gate at the start with the gap's prior uncertainty in the innovation
    # (a gap far from its prior must not gate out the points that measure it),
    # then again at the solution with the sample noise alone.
    predicted, jac = _model(theta, base, layout, mounting)
    spread = variances + (jac[:, GAP] ** 2) @ (sigma_g**2)
    accepted = np.abs(signals - predicted) <= gate_sigma * np.sqrt(spread)
    iterations, converged = 0, False
    for _ in range(3):
        weights = np.where(accepted, 1.0 / variances, 0.0)
        theta, used, converged = _iterate(theta, prior, prior_info, prior_sigma, signals, base, layout, weights,
                                          mounting, active)
        iterations += used
        predicted, _ = _model(theta, base, layout, mounting)
        regated = np.abs(signals - predicted) <= gate_sigma * np.sqrt(variances)
        if np.array_equal(regated, accepted):
            break
        accepted = regated
    weights = np.where(accepted, 1.0 / variances, 0.0)
    predicted, jac = _model(theta, base, layout, mounting)
    info = prior_info + jac.T @ (weights[:, None] * jac)
    cov = np.zeros((size, size))
    cov[np.ix_(active, active)] = np.linalg.inv(info[np.ix_(active, active)])
    cov = 0.5 * (cov + cov.T)
    if not np.all(np.isfinite(cov)):
        raise MeasurementError("solve_joint: the joint information matrix is singular")
    return JointSolution(
        mean=theta[:N_PARAMS].copy(), cov=cov[:N_PARAMS, :N_PARAMS].copy(), gap_rad=theta[GAP].copy(),
        gap_cov=cov[GAP, GAP].copy(), cross_cov=cov[:N_PARAMS, GAP].copy(),
        accepted=accepted, iterations=iterations, converged=converged,
    )
