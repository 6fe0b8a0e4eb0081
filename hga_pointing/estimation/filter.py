"""The calibration Kalman filter over z1..z11 (memo Section III Eq. 13, Section V).

Each AGC sample is a scalar measurement, linearised "at the most updated
values of parameters" (Eq. 13): an extended Kalman filter on z (SI units,
:mod:`hga_pointing.model.error_model`), with an optional iterated update.
The Joseph-form update is :func:`numpy_update` by default, a plain-numpy
twin of filterpy's ``ExtendedKalmanFilter.update`` that gives the same bits
(tests hold them equal), or filterpy's own (``backend="filterpy"``).
Between calibrations the posterior is the next prior except z11, re-centred
at the predicted link level (Section V,
:meth:`CalibrationFilter.next_calibration`); the flip-flop reset is a choice,
:class:`ResetPolicy`.  One class, the filter and its state, is most of the
module.

Design notes: docs/design.md, "estimation/filter.py: the Kalman filter".
"""

from __future__ import annotations

import enum
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hga_pointing.config import ResetPolicy
from hga_pointing.constants import ALPHA_X_RAD, Z11_PRIOR_VARIANCE_DBM2
from hga_pointing.errors import ConfigError, MeasurementError
from hga_pointing.estimation.measurement import (
    MeasurementGeometry,
    Observation,
    geometry,
    geometry_batch,
    jacobian_from_geometry,
    signal_and_jacobian,
    signal_from_geometry,
)
from hga_pointing.model.error_model import N_PARAMS, PARAMETER_NAMES, Z10, Z11
from hga_pointing.model.frames import HgaMounting

FloatArray = NDArray[np.float64]


STATE_FORMAT = "hga_pointing.CalibrationFilter"
STATE_VERSION = 1

REASON_ACCEPTED = "accepted"
REASON_GATE = "innovation gate"
REASON_NOT_FINITE = "non-finite prediction"

DEFAULT_MAX_PASSES = 30
"""Relinearisation passes of :meth:`CalibrationFilter.process_global`."""
DEFAULT_STEP_TOLERANCE_SIGMA = 1.0e-4
"""Global iteration stops when no parameter moves by more than this many prior sigmas."""

_STEP_CONVERGED = 1.0e-14
"""Iterated update stops early once the relative step of x is below this."""


class Backend(str, enum.Enum):
    """Which implementation performs the scalar Kalman update."""

    FILTERPY = "filterpy"
    NUMPY = "numpy"


@dataclass(frozen=True)
class UpdateResult:
    """Outcome of one scalar update.

    Attributes:
        accepted: False when the sample was gated out (state unchanged).
        innovation_db: y - h(x_prior), dB.
        innovation_sigma_db: sqrt(H P H' + R) at the prior, dB.
        reason: ``"accepted"`` or why it was rejected, with the numbers.
        iterations: linearisations used (1 = plain EKF, 0 when rejected).
    """

    accepted: bool
    innovation_db: float
    innovation_sigma_db: float
    reason: str
    iterations: int = 1

    @property
    def normalised_innovation(self) -> float:
        """innovation / its sigma (dimensionless)."""
        return self.innovation_db / self.innovation_sigma_db


@dataclass(frozen=True)
class GlobalSolution:
    """Outcome of :meth:`CalibrationFilter.process_global`.

    Attributes:
        converged: the Gauss-Newton step fell below the tolerance.
        passes: relinearisation passes run (not counting the final one).
        results: per-sample results of the final pass, in input order.
    """

    converged: bool
    passes: int
    results: list[UpdateResult]


def _map_cost(
    z: FloatArray,
    prior_mean: FloatArray,
    prior_info: FloatArray,
    signals: FloatArray,
    batch: MeasurementGeometry,
    accepted: NDArray[np.bool_],
    noise_var: FloatArray,
) -> float:
    """MAP cost (z - x0)' P0^-1 (z - x0) + sum over accepted samples of residual^2 / R_i."""
    deviation = z - prior_mean
    residual = (signals - signal_from_geometry(z, batch))[accepted]
    return float(deviation @ prior_info @ deviation + np.sum(residual * residual / noise_var[accepted]))


def numpy_update(
    x: FloatArray, P: FloatArray, h: float, H: FloatArray, y: float, R: float
) -> tuple[FloatArray, FloatArray]:
    """One scalar EKF update in plain numpy, Joseph form: filterpy's
    ``ExtendedKalmanFilter.update`` (filterpy 2.0.0, ``kalman/EKF.py``) for one
    measurement, with its products taken in the same order, so the same bits:
    ``K = P H' S^-1``, ``x + K y``, ``(I - K H) P (I - K H)' + (K R) K'``.
    It skips what that method does besides (a 1x1 matrix inverse, copies of
    z and of the Jacobian functions' results), 1.5x its rate, and needs no
    import of filterpy, whose package imports ``scipy.stats``.

    Args:
        x: prior state (n,).
        P: prior covariance (n, n).
        h: predicted measurement h(x) (for the iterated form, the
            linearised prediction h(x_i) + H (x - x_i)).
        H: measurement Jacobian (n,).
        y: the measurement.
        R: measurement noise variance.

    Returns:
        (posterior x, posterior P); P is not symmetrised here.
    """
    pht = P @ H
    innovation_variance = H @ pht + R
    gain = pht * (1.0 / innovation_variance)
    x_post = x + gain * (y - h)
    # a[:, None] * b is np.outer(a, b) (one product per entry) without its argument handling.
    i_kh = (_IDENTITY if x.shape[0] == N_PARAMS else np.eye(x.shape[0])) - gain[:, None] * H
    p_post = i_kh @ P @ i_kh.T + (gain * R)[:, None] * gain
    return x_post, p_post


_IDENTITY = np.eye(N_PARAMS)
_IDENTITY.flags.writeable = False


def _as_vector(values: ArrayLike, what: str) -> FloatArray:
    """A finite (11,) float vector, or ConfigError naming ``what``."""
    vector = np.array(values, dtype=float)
    if vector.shape != (N_PARAMS,) or not np.all(np.isfinite(vector)):
        raise ConfigError(f"{what} must be {N_PARAMS} finite numbers, got shape {vector.shape}")
    return vector


def _as_covariance(values: ArrayLike, what: str) -> FloatArray:
    """A finite, symmetric, positive semi-definite 11x11 matrix, or ConfigError."""
    cov = np.array(values, dtype=np.float64)
    if cov.shape != (N_PARAMS, N_PARAMS) or not np.all(np.isfinite(cov)):
        raise ConfigError(f"{what} must be a finite {N_PARAMS}x{N_PARAMS} matrix, got shape {cov.shape}")
    scale = max(float(np.max(np.abs(cov))), 1.0e-300)
    if np.max(np.abs(cov - cov.T)) > 1.0e-9 * scale:
        raise ConfigError(f"{what} is not symmetric")
    smallest = float(np.min(np.linalg.eigvalsh(0.5 * (cov + cov.T))))
    if smallest < -1.0e-12 * scale:
        raise ConfigError(f"{what} is not positive semi-definite (smallest eigenvalue {smallest})")
    return 0.5 * (cov + cov.T)


def _parameter_indices(params: Iterable[str]) -> list[int]:
    """Indices of parameter names ``"z1"``..``"z11"``, or ConfigError."""
    indices = []
    for name in params:
        if name not in PARAMETER_NAMES:
            raise ConfigError(f"unknown parameter {name!r}; expected one of {', '.join(PARAMETER_NAMES)}")
        indices.append(PARAMETER_NAMES.index(name))
    return indices


def flip_flop_reset(
    policy: ResetPolicy,
    mean: FloatArray,
    cov: FloatArray,
    prior_mean: FloatArray,
    prior_cov: FloatArray,
    params: Sequence[str] | None = None,
    reset_mean: bool = False,
) -> tuple[FloatArray, FloatArray]:
    """The flip-flop knowledge reset (Section V) as a pure function.

    Args:
        policy: see :class:`ResetPolicy`.
        mean, cov: the current posterior.
        prior_mean, prior_cov: the a priori (Table 3).
        params: parameter names reset by COVARIANCE (required there).
        reset_mean: also put the reset parameters' means back to prior_mean.

    Returns:
        (new mean, new covariance), fresh arrays.

    Raises:
        ConfigError: COVARIANCE without params, or an unknown parameter name.
    """
    new_mean = np.array(mean, dtype=float)
    new_cov = np.array(cov, dtype=float)
    if policy in (ResetPolicy.NONE, ResetPolicy.COMPENSATION_ONLY):
        return new_mean, new_cov
    if policy is ResetPolicy.ALL:
        indices = list(range(N_PARAMS))
    else:
        if not params:
            raise ConfigError("flip-flop policy 'covariance' needs params, e.g. ('z7', 'z9')")
        indices = _parameter_indices(params)
    block = np.ix_(indices, indices)
    new_cov[indices, :] = 0.0
    new_cov[:, indices] = 0.0
    new_cov[block] = prior_cov[block]
    if reset_mean:
        new_mean[indices] = prior_mean[indices]
    return new_mean, new_cov


class CalibrationFilter:
    """Extended Kalman filter over z1..z11, one AGC sample at a time (Eq. 13).

    Args:
        mounting: HGA clock and cone settings used to build the frame chain.
        prior_mean: a priori z (SI), (11,).
        prior_cov: a priori covariance (SI^2), (11, 11).
        noise_sigma_db: 1-sigma of n(t) (config/models.yaml, ``measurement_noise``).
        gate_sigma: reject a sample whose |innovation| exceeds this many
            sigma of sqrt(HPH' + R) (config/models.yaml, ``filter.gate_sigma``).
        process_noise_rate: optional (11,) random-walk variances per second
            (SI^2/s), default all zero (constant parameters).
        backend: ``"numpy"`` (default, :func:`numpy_update`) or ``"filterpy"``
            (its ``ExtendedKalmanFilter``, imported only then); the same bits.
        alpha_x_rad: clock angle of the spacecraft +X axis.

    Raises:
        ConfigError: on a malformed prior, noise, gate or rate.
    """

    def __init__(
        self,
        mounting: HgaMounting,
        prior_mean: ArrayLike,
        prior_cov: ArrayLike,
        *,
        noise_sigma_db: float,
        gate_sigma: float,
        process_noise_rate: ArrayLike | None = None,
        backend: Backend | str = Backend.NUMPY,
        alpha_x_rad: float = ALPHA_X_RAD,
    ) -> None:
        if not (math.isfinite(noise_sigma_db) and noise_sigma_db > 0.0):
            raise ConfigError(f"noise_sigma_db must be positive, got {noise_sigma_db!r}")
        if not (math.isfinite(gate_sigma) and gate_sigma > 0.0):
            raise ConfigError(f"gate_sigma must be positive, got {gate_sigma!r}")
        rate = (np.zeros(N_PARAMS) if process_noise_rate is None
                else _as_vector(process_noise_rate, "process_noise_rate"))
        if np.any(rate < 0.0):
            raise ConfigError("process_noise_rate must be >= 0 for every parameter")
        try:
            self._backend = Backend(backend)
        except ValueError as exc:
            raise ConfigError(f"backend must be 'filterpy' or 'numpy', got {backend!r}") from exc
        self.mounting = mounting
        self.alpha_x_rad = float(alpha_x_rad)
        self.noise_sigma_db = float(noise_sigma_db)
        self.gate_sigma = float(gate_sigma)
        self.process_noise_rate = rate
        self._x = _as_vector(prior_mean, "prior_mean")
        self._P = _as_covariance(prior_cov, "prior_cov")
        if self._x[Z10] <= 0.0:
            raise ConfigError(f"prior_mean z10 (k2) must be positive, got {self._x[Z10]}")
        self._ekf: Any = None
        if self._backend is Backend.FILTERPY:
            from filterpy.kalman import ExtendedKalmanFilter  # imports scipy.stats: only when chosen

            self._ekf = ExtendedKalmanFilter(dim_x=N_PARAMS, dim_z=1)
            self._ekf.R = np.array([[self.noise_variance_db2]])
        self.last_time_s: float | None = None
        self.reset_statistics()

    # --- state ---------------------------------------------------------------
    @property
    def x(self) -> FloatArray:
        """Current estimate of z (SI), a copy."""
        return self._x.copy()

    @property
    def P(self) -> FloatArray:  # noqa: N802 - the Kalman-filter name
        """Current covariance (SI^2), a copy."""
        return self._P.copy()

    @property
    def backend(self) -> Backend:
        """The update implementation in use."""
        return self._backend

    @property
    def noise_variance_db2(self) -> float:
        """R = sigma_n^2, dB^2."""
        return self.noise_sigma_db * self.noise_sigma_db

    def sigma(self) -> FloatArray:
        """1-sigma of every parameter, sqrt(diag P) (SI)."""
        return np.sqrt(np.clip(np.diag(self._P), 0.0, None))

    # --- statistics ----------------------------------------------------------
    def reset_statistics(self) -> None:
        """Zero the counters and innovation statistics (done at each calibration)."""
        self.n_accepted = 0
        self.n_rejected = 0
        self.rejections: dict[str, int] = {}
        self.nis_sum = 0.0
        self.last_innovation_db: float | None = None
        self.last_innovation_sigma_db: float | None = None

    @property
    def mean_nis(self) -> float:
        """Mean normalised innovation squared of accepted samples (about 1 if consistent); NaN if none."""
        return self.nis_sum / self.n_accepted if self.n_accepted else math.nan

    # --- updates -------------------------------------------------------------
    def update(self, obs: Observation, iterations: int = 1) -> UpdateResult:
        """Process one AGC sample (Eq. 13); ``iterations > 1`` is the iterated EKF."""
        return self.update_geometry(
            obs.signal_dbm, geometry(obs, self.mounting, self.alpha_x_rad), obs.time_s, iterations,
            obs.extra_variance_db2,
        )

    def process(self, observations: Sequence[Observation], iterations: int = 1) -> list[UpdateResult]:
        """Process samples in order, with their geometry computed in one vectorised pass."""
        batch = geometry_batch(observations, self.mounting, self.alpha_x_rad)
        return [
            self.update_geometry(
                obs.signal_dbm,
                MeasurementGeometry(batch.xi0[i], batch.xi_jacobian[i]),
                obs.time_s,
                iterations,
                obs.extra_variance_db2,
            )
            for i, obs in enumerate(observations)
        ]

    def process_global(
        self,
        observations: Sequence[Observation],
        max_passes: int = DEFAULT_MAX_PASSES,
        step_tolerance_sigma: float = DEFAULT_STEP_TOLERANCE_SIGMA,
        initial_reference: ArrayLike | None = None,
    ) -> GlobalSolution:
        """Globally iterated filter over one calibration (Eq. 13 relinearised per pass).

        Each pass runs the sequential Kalman filter from the *same* prior (the
        state at the call) through every sample, linearised about one
        reference z_ref: h(x) ~ h(z_ref) + H(z_ref)(x - z_ref).  The pass's
        posterior mean is a Gauss-Newton step of the MAP cost; it is halved
        until the cost (prior term + accepted samples) does not rise, becomes
        the next reference, and the passes stop when the step is below
        ``step_tolerance_sigma`` prior sigmas.  A last pass at the converged
        reference gives the covariance, the counters and the gating.  This is
        far more robust than one sequential pass when the a priori error is
        comparable to the beamwidth (the first, on-boresight samples have no
        pointing sensitivity at the prior and otherwise lock z11).

        ``initial_reference`` starts the relinearisation somewhere else than
        the prior mean (a coarse search's best point, when the prior pointing
        uncertainty is comparable to the beamwidth); the prior stays the same.

        Returns:
            :class:`GlobalSolution` with the final pass's per-sample results.
        """
        if max_passes < 1:
            raise MeasurementError(f"max_passes must be >= 1, got {max_passes}")
        batch = geometry_batch(observations, self.mounting, self.alpha_x_rad)
        signals = np.array([obs.signal_dbm for obs in observations], dtype=float)
        variances = self.noise_variance_db2 + np.array([obs.extra_variance_db2 for obs in observations], dtype=float)
        times = [obs.time_s for obs in observations]
        x0, p0, time0 = self._x.copy(), self._P.copy(), self.last_time_s
        # numpy's stubs type linalg.pinv as floating[Any]; of a float64 matrix it is float64.
        prior_info = cast(FloatArray, np.linalg.pinv(p0, hermitian=True))
        prior_sigma = np.maximum(np.sqrt(np.diag(p0)), 1.0e-300)
        reference = x0.copy() if initial_reference is None else _as_vector(initial_reference, "initial_reference")
        converged = False
        passes = 0
        for pass_number in range(1, max_passes + 1):
            passes = pass_number
            results = self._linearised_pass(signals, variances, batch, times, reference, x0, p0, time0)
            accepted = np.array([r.accepted for r in results], dtype=bool)
            step = self._x - reference
            cost_ref = _map_cost(reference, x0, prior_info, signals, batch, accepted, variances)
            fraction = 1.0
            while fraction > 1.0 / 1024.0:
                trial = reference + fraction * step
                if trial[Z10] > 0.0 and _map_cost(
                    trial, x0, prior_info, signals, batch, accepted, variances
                ) <= cost_ref:
                    break
                fraction *= 0.5
            reference = reference + fraction * step
            if float(np.max(np.abs(fraction * step) / prior_sigma)) < step_tolerance_sigma:
                converged = True
                break
        results = self._linearised_pass(signals, variances, batch, times, reference, x0, p0, time0)
        return GlobalSolution(converged=converged, passes=passes, results=results)

    def _linearised_pass(
        self,
        signals: FloatArray,
        variances: FloatArray,
        batch: MeasurementGeometry,
        times: Sequence[float],
        reference: FloatArray,
        x0: FloatArray,
        p0: FloatArray,
        time0: float | None,
    ) -> list[UpdateResult]:
        """One sequential pass from (x0, P0), every sample linearised about ``reference``."""
        self._x, self._P, self.last_time_s = x0.copy(), p0.copy(), time0
        self.reset_statistics()
        h_ref = np.asarray(signal_from_geometry(reference, batch), dtype=float)
        jac_ref = np.asarray(jacobian_from_geometry(reference, batch), dtype=float)
        results = []
        for i, signal in enumerate(signals):
            jac = jac_ref[i]
            results.append(
                self._linear_update(float(signal), float(h_ref[i]) - float(jac @ reference), jac, times[i],
                                    float(variances[i]))
            )
        return results

    def _linear_update(self, signal_dbm: float, offset_db: float, jac: FloatArray, time_s: float,
                       noise_var: float) -> UpdateResult:
        """Scalar update with the linear model h(x) = offset + jac . x and R = noise_var."""
        self._propagate(time_s)
        prediction = offset_db + float(jac @ self._x)
        innovation = signal_dbm - prediction
        innovation_sigma = math.sqrt(float(jac @ self._P @ jac) + noise_var)
        self.last_innovation_db = innovation
        self.last_innovation_sigma_db = innovation_sigma
        reason = self._rejection_reason(innovation, innovation_sigma)
        if reason:
            return self._reject(reason, innovation, innovation_sigma)
        x_post, p_post = self._scalar_update(self._x, self._P, prediction, jac, signal_dbm, noise_var)
        self._x = x_post
        self._P = 0.5 * (p_post + p_post.T)
        self.n_accepted += 1
        self.nis_sum += innovation * innovation / (innovation_sigma * innovation_sigma)
        return UpdateResult(True, innovation, innovation_sigma, REASON_ACCEPTED, 1)

    def update_geometry(
        self, signal_dbm: float, geom: MeasurementGeometry, time_s: float, iterations: int = 1,
        extra_variance_db2: float = 0.0,
    ) -> UpdateResult:
        """Process one sample whose z-independent geometry is already known.

        Raises:
            MeasurementError: non-finite signal, iterations < 1, or time going
                backwards while process noise is on.
        """
        if not math.isfinite(signal_dbm):
            raise MeasurementError(f"signal_dbm at t={time_s} s is not finite ({signal_dbm!r})")
        if iterations < 1:
            raise MeasurementError(f"iterations must be >= 1, got {iterations}")
        self._propagate(time_s)
        x0, p0, noise_var = self._x, self._P, self.noise_variance_db2 + extra_variance_db2
        h0, jac0 = signal_and_jacobian(x0, geom)
        innovation = signal_dbm - h0
        innovation_sigma = math.sqrt(float(jac0 @ p0 @ jac0) + noise_var)
        self.last_innovation_db = innovation
        self.last_innovation_sigma_db = innovation_sigma
        reason = self._rejection_reason(innovation, innovation_sigma)
        if reason:
            return self._reject(reason, innovation, innovation_sigma)
        x_lin, h_lin, jac_lin, used = self._iterate(signal_dbm, geom, x0, p0, h0, jac0, iterations, noise_var)
        # Linearised prediction about x_lin, evaluated at x0 (Bell & Cathey).
        h_at_x0 = h_lin + float(jac_lin @ (x0 - x_lin))
        x_post, p_post = self._scalar_update(x0, p0, h_at_x0, jac_lin, signal_dbm, noise_var)
        self._x = x_post
        self._P = 0.5 * (p_post + p_post.T)
        self.n_accepted += 1
        self.nis_sum += innovation * innovation / (innovation_sigma * innovation_sigma)
        return UpdateResult(True, innovation, innovation_sigma, REASON_ACCEPTED, used)

    def _propagate(self, time_s: float) -> None:
        """Add the random-walk process noise for the time since the last sample."""
        if self.last_time_s is not None and self.process_noise_rate.any():  # every rate is >= 0
            elapsed_s = time_s - self.last_time_s
            if elapsed_s < 0.0:
                raise MeasurementError(
                    f"sample at t={time_s} s is earlier than the previous one ({self.last_time_s} s)"
                )
            self._P = self._P + np.diag(self.process_noise_rate * elapsed_s)
        self.last_time_s = float(time_s)

    def _rejection_reason(self, innovation: float, innovation_sigma: float) -> str:
        """Empty string if the sample passes, else the reason with numbers."""
        if not (math.isfinite(innovation) and math.isfinite(innovation_sigma)):
            return f"{REASON_NOT_FINITE}: innovation {innovation}, sigma {innovation_sigma}"
        normalised = abs(innovation) / innovation_sigma
        if normalised > self.gate_sigma:
            return (
                f"{REASON_GATE}: |innovation| {abs(innovation):.3f} dB = {normalised:.1f} sigma "
                f"> {self.gate_sigma:g} sigma (sigma {innovation_sigma:.3f} dB)"
            )
        return ""

    def _reject(self, reason: str, innovation: float, innovation_sigma: float) -> UpdateResult:
        """Count a rejected sample under the reason's category."""
        self.n_rejected += 1
        category = reason.split(":", 1)[0]
        self.rejections[category] = self.rejections.get(category, 0) + 1
        return UpdateResult(False, innovation, innovation_sigma, reason, 0)

    def _iterate(
        self,
        signal_dbm: float,
        geom: MeasurementGeometry,
        x0: FloatArray,
        p0: FloatArray,
        h0: float,
        jac0: FloatArray,
        iterations: int,
        noise_var: float,
    ) -> tuple[FloatArray, float, FloatArray, int]:
        """Gauss-Newton iterates of the IEKF; returns the last linearisation point.

        Returns:
            (x_i, h(x_i), H(x_i), number of linearisations) for the final step.
        """
        x_lin, h_lin, jac_lin = x0, h0, jac0
        for used in range(1, iterations):
            pht = p0 @ jac_lin
            gain = pht / (float(jac_lin @ pht) + noise_var)
            x_next = x0 + gain * (signal_dbm - h_lin - float(jac_lin @ (x0 - x_lin)))
            if x_next[Z10] <= 0.0:
                return x_lin, h_lin, jac_lin, used
            step = float(np.max(np.abs(x_next - x_lin) / np.maximum(np.sqrt(np.diag(p0)), 1.0e-300)))
            h_next, jac_next = signal_and_jacobian(x_next, geom)
            x_lin, h_lin, jac_lin = x_next, h_next, jac_next
            if step < _STEP_CONVERGED:
                return x_lin, h_lin, jac_lin, used + 1
        return x_lin, h_lin, jac_lin, iterations

    def _scalar_update(
        self, x0: FloatArray, p0: FloatArray, h: float, jac: FloatArray, signal_dbm: float, noise_var: float
    ) -> tuple[FloatArray, FloatArray]:
        """One Joseph-form scalar update through the selected backend."""
        if self._backend is Backend.NUMPY:
            return numpy_update(x0, p0, h, jac, signal_dbm, noise_var)
        ekf = self._ekf
        ekf.x = x0.copy()
        ekf.P = p0.copy()
        jac_row = jac.reshape(1, N_PARAMS)
        prediction = np.array([h])
        ekf.update(np.array([signal_dbm]), lambda _x: jac_row, lambda _x: prediction, R=np.array([[noise_var]]))
        return np.asarray(ekf.x, dtype=float).reshape(N_PARAMS), np.asarray(ekf.P, dtype=float)

    # --- between calibrations (Section V) ------------------------------------
    def next_calibration(self, z11_prior_dbm: float) -> None:
        """Turn the posterior into the next calibration's prior (Section V).

        Everything is kept except z11: its mean is re-centred at the
        predicted link level, its variance reset to 1.0 dBm^2 and its
        correlations zeroed.  Innovation statistics start afresh.

        Raises:
            ConfigError: if the level is not finite.
        """
        if not math.isfinite(z11_prior_dbm):
            raise ConfigError(f"z11_prior_dbm must be finite, got {z11_prior_dbm!r}")
        self._x[Z11] = float(z11_prior_dbm)
        self._P[Z11, :] = 0.0
        self._P[:, Z11] = 0.0
        self._P[Z11, Z11] = Z11_PRIOR_VARIANCE_DBM2
        self.last_time_s = None
        self.reset_statistics()

    def apply_flip_flop(
        self,
        policy: ResetPolicy | str,
        prior_mean: ArrayLike,
        prior_cov: ArrayLike,
        params: Sequence[str] | None = None,
        reset_mean: bool = False,
    ) -> None:
        """Apply the flip-flop knowledge reset to this filter (see :func:`flip_flop_reset`)."""
        try:
            chosen = ResetPolicy(policy)
        except ValueError as exc:
            names = ", ".join(p.value for p in ResetPolicy)
            raise ConfigError(f"unknown flip-flop policy {policy!r}; expected one of {names}") from exc
        self._x, self._P = flip_flop_reset(
            chosen,
            self._x,
            self._P,
            _as_vector(prior_mean, "prior_mean"),
            _as_covariance(prior_cov, "prior_cov"),
            params,
            reset_mean,
        )

    # --- persistence ---------------------------------------------------------
    def to_state_dict(self) -> dict[str, Any]:
        """Everything needed to continue, as JSON-able builtins (floats round-trip exactly)."""
        return {
            "format": STATE_FORMAT,
            "version": STATE_VERSION,
            "x": [float(v) for v in self._x],
            "P": [[float(v) for v in row] for row in self._P],
            "noise_sigma_db": self.noise_sigma_db,
            "gate_sigma": self.gate_sigma,
            "process_noise_rate": [float(v) for v in self.process_noise_rate],
            "backend": self._backend.value,
            "alpha_x_rad": self.alpha_x_rad,
            "mounting": {
                "clock_alpha_rad": float(self.mounting.clock_alpha_rad),
                "cone_beta_rad": float(self.mounting.cone_beta_rad),
            },
            "last_time_s": self.last_time_s,
            "n_accepted": self.n_accepted,
            "n_rejected": self.n_rejected,
            "rejections": dict(self.rejections),
            "nis_sum": self.nis_sum,
            "last_innovation_db": self.last_innovation_db,
            "last_innovation_sigma_db": self.last_innovation_sigma_db,
        }

    @classmethod
    def from_state_dict(cls, state: Mapping[str, Any]) -> CalibrationFilter:
        """Rebuild a filter from :meth:`to_state_dict` output.

        Raises:
            ConfigError: wrong format or version, or a missing or bad key.
        """
        if state.get("format") != STATE_FORMAT or state.get("version") != STATE_VERSION:
            raise ConfigError(
                f"filter state: expected format {STATE_FORMAT!r} version {STATE_VERSION}, "
                f"got {state.get('format')!r} version {state.get('version')!r}"
            )
        try:
            mounting = HgaMounting(
                clock_alpha_rad=float(state["mounting"]["clock_alpha_rad"]),
                cone_beta_rad=float(state["mounting"]["cone_beta_rad"]),
            )
            restored = cls(
                mounting,
                state["x"],
                state["P"],
                noise_sigma_db=float(state["noise_sigma_db"]),
                gate_sigma=float(state["gate_sigma"]),
                process_noise_rate=state["process_noise_rate"],
                backend=state["backend"],
                alpha_x_rad=float(state["alpha_x_rad"]),
            )
            restored._P = np.array(state["P"], dtype=float)  # exact, not re-symmetrised
            restored.last_time_s = state["last_time_s"]
            restored.n_accepted = int(state["n_accepted"])
            restored.n_rejected = int(state["n_rejected"])
            restored.rejections = {str(k): int(v) for k, v in state["rejections"].items()}
            restored.nis_sum = float(state["nis_sum"])
            restored.last_innovation_db = state["last_innovation_db"]
            restored.last_innovation_sigma_db = state["last_innovation_sigma_db"]
        except KeyError as exc:
            raise ConfigError(f"filter state: missing key {exc.args[0]!r}") from exc
        return restored
