"""Two-body orbit tools: a universal-variable Lambert solver and Kepler propagation.

Used by :mod:`hga_pointing.model.trajectory` to build the patched-conic
heliocentric cruise of Mariner 10 (Earth -> Venus -> Mercury) behind the
memo's nominal Earth track (Section II, Fig. 3).  The memo itself gives no
trajectory; these are standard astrodynamics (Bate, Mueller & White,
*Fundamentals of Astrodynamics*, Ch. 5; Curtis, *Orbital Mechanics for
Engineering Students*, Algorithm 5.2 and 3.4).

Universal variable z = alpha chi^2 (alpha = 1/a): z > 0 ellipse, z = 0
parabola, z < 0 hyperbola.  The solver handles the single-revolution
problem in either direction of motion; the root in z is found with
:func:`scipy.optimize.brentq` on a bracket that is always valid.

SI units: metres, seconds, m^3/s^2.  Pure numpy/scipy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hga_pointing.errors import HgaError

Vector = NDArray[np.float64]

_Z_SINGLE_REV_MAX = 4.0 * np.pi**2
"""z < (2 pi)^2 for a transfer of less than one revolution."""
_SERIES_Z = 1.0e-3
"""Below |z| of this the Stumpff functions use their Taylor series."""


class LambertError(HgaError):
    """The Lambert or Kepler problem has no (single-revolution) solution."""


def stumpff_c(z: ArrayLike) -> NDArray[np.float64]:
    """Stumpff function C(z) = (1 - cos sqrt z) / z, vectorised, exact at z = 0."""
    z_arr = np.asarray(z, dtype=float)
    out = np.empty_like(z_arr)
    pos = z_arr > _SERIES_Z
    neg = z_arr < -_SERIES_Z
    mid = ~(pos | neg)
    sq_pos = np.sqrt(z_arr[pos])
    # 1 - cos x = 2 sin^2(x/2): keeps full precision as sqrt z -> 2 pi.
    out[pos] = 2.0 * np.sin(0.5 * sq_pos) ** 2 / z_arr[pos]
    sq_neg = np.sqrt(-z_arr[neg])
    out[neg] = (np.cosh(sq_neg) - 1.0) / (-z_arr[neg])
    zm = z_arr[mid]
    out[mid] = 0.5 - zm / 24.0 + zm**2 / 720.0 - zm**3 / 40320.0
    return out


def stumpff_s(z: ArrayLike) -> NDArray[np.float64]:
    """Stumpff function S(z) = (sqrt z - sin sqrt z) / z^1.5, vectorised, exact at z = 0."""
    z_arr = np.asarray(z, dtype=float)
    out = np.empty_like(z_arr)
    pos = z_arr > _SERIES_Z
    neg = z_arr < -_SERIES_Z
    mid = ~(pos | neg)
    sq_pos = np.sqrt(z_arr[pos])
    out[pos] = (sq_pos - np.sin(sq_pos)) / sq_pos**3
    sq_neg = np.sqrt(-z_arr[neg])
    out[neg] = (np.sinh(sq_neg) - sq_neg) / sq_neg**3
    zm = z_arr[mid]
    out[mid] = 1.0 / 6.0 - zm / 120.0 + zm**2 / 5040.0 - zm**3 / 362880.0
    return out


@dataclass(frozen=True)
class LambertSolution:
    """Velocities at both ends of the transfer arc, m/s, and the arc's z."""

    velocity_departure_m_per_s: Vector
    velocity_arrival_m_per_s: Vector
    universal_z: float
    transfer_angle_rad: float


def transfer_angle_rad(r1_m: Vector, r2_m: Vector, orbit_normal: Vector) -> float:
    """Angle swept from r1 to r2 moving in the sense of ``orbit_normal`` (0..2 pi)."""
    r1_hat = r1_m / np.linalg.norm(r1_m)
    r2_hat = r2_m / np.linalg.norm(r2_m)
    cross = np.cross(r1_hat, r2_hat)
    angle = float(np.arctan2(np.linalg.norm(cross), np.dot(r1_hat, r2_hat)))
    if np.dot(cross, orbit_normal) < 0.0:
        angle = 2.0 * np.pi - angle
    return angle


def solve_lambert(
    r1_m: ArrayLike,
    r2_m: ArrayLike,
    time_of_flight_s: float,
    mu_m3_per_s2: float,
    orbit_normal: ArrayLike = (0.0, 0.0, 1.0),
) -> LambertSolution:
    """Solve Lambert's problem (single revolution) by universal variables.

    Finds the conic through ``r1_m`` and ``r2_m`` flown in
    ``time_of_flight_s``, moving in the sense of ``orbit_normal`` (the arc's
    angular momentum has a positive component along it).

    Args:
        r1_m: departure position, m (3,).
        r2_m: arrival position, m (3,).
        time_of_flight_s: flight time, s, > 0.
        mu_m3_per_s2: gravitational parameter of the central body.
        orbit_normal: direction the angular momentum must lean towards,
            e.g. the ecliptic pole for prograde heliocentric arcs.

    Returns:
        The departure and arrival velocities.

    Raises:
        LambertError: non-positive flight time, collinear r1/r2 (transfer
            angle 0 or pi: the plane is undefined) or no root found.
    """
    r1 = np.asarray(r1_m, dtype=float)
    r2 = np.asarray(r2_m, dtype=float)
    if not time_of_flight_s > 0.0:
        raise LambertError(f"solve_lambert: time_of_flight_s must be > 0, got {time_of_flight_s!r}")
    r1_norm = float(np.linalg.norm(r1))
    r2_norm = float(np.linalg.norm(r2))
    dtheta = transfer_angle_rad(r1, r2, np.asarray(orbit_normal, dtype=float))
    if abs(np.sin(dtheta)) < 1.0e-9:
        raise LambertError(
            f"solve_lambert: r1 and r2 are collinear (transfer angle {np.degrees(dtheta):.6f} deg)"
        )
    a_coef = np.sin(dtheta) * np.sqrt(r1_norm * r2_norm / (1.0 - np.cos(dtheta)))
    sqrt_mu_t = np.sqrt(mu_m3_per_s2) * time_of_flight_s

    def y_of_z(z: float) -> float:
        c = float(stumpff_c(z))
        s = float(stumpff_s(z))
        return float(r1_norm + r2_norm + a_coef * (z * s - 1.0) / np.sqrt(c))

    def time_residual(z: float) -> float:
        # F(z) = sqrt(mu) t(z) - sqrt(mu) t, increasing in z.  Where y < 0
        # (no conic) it is extended continuously and monotonically by y, so
        # that a bracket [z_lo, z_hi] always contains exactly one root.
        y = y_of_z(z)
        if y <= 0.0:
            return float(y - sqrt_mu_t)
        c = float(stumpff_c(z))
        s = float(stumpff_s(z))
        return float((y / c) ** 1.5 * s + a_coef * np.sqrt(y) - sqrt_mu_t)

    z_hi = _Z_SINGLE_REV_MAX * (1.0 - 1.0e-8)
    if time_residual(z_hi) <= 0.0:
        raise LambertError("solve_lambert: no single-revolution solution (flight time too long)")
    z_lo = -4.0
    while time_residual(z_lo) >= 0.0:
        z_lo *= 2.0
        if z_lo < -1.0e5:
            raise LambertError("solve_lambert: could not bracket the hyperbolic root")
    from scipy.optimize import brentq  # here: the reduction tools import this module, never solve

    z = float(brentq(time_residual, z_lo, z_hi, xtol=1.0e-14, rtol=1.0e-15, maxiter=500))
    y = y_of_z(z)
    f = 1.0 - y / r1_norm
    g = a_coef * np.sqrt(y / mu_m3_per_s2)
    g_dot = 1.0 - y / r2_norm
    v1 = (r2 - f * r1) / g
    v2 = (g_dot * r2 - r1) / g
    return LambertSolution(v1, v2, z, dtheta)


def specific_energy(r_m: ArrayLike, v_m_per_s: ArrayLike, mu_m3_per_s2: float) -> float:
    """Two-body specific orbital energy v^2/2 - mu/r, J/kg."""
    r = np.asarray(r_m, dtype=float)
    v = np.asarray(v_m_per_s, dtype=float)
    return float(0.5 * np.dot(v, v) - mu_m3_per_s2 / np.linalg.norm(r))


def _kepler_residual(
    chi: NDArray[np.float64], dt: NDArray[np.float64], r0_norm: float, vr0: float, alpha: float,
    sqrt_mu: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Universal Kepler equation F(chi) = sqrt(mu) (t(chi) - dt) and dF/dchi = r(chi) > 0."""
    z = alpha * chi**2
    c = stumpff_c(z)
    s = stumpff_s(z)
    residual = (
        r0_norm * vr0 / sqrt_mu * chi**2 * c
        + (1.0 - alpha * r0_norm) * chi**3 * s
        + r0_norm * chi
        - sqrt_mu * dt
    )
    slope = r0_norm * vr0 / sqrt_mu * chi * (1.0 - z * s) + (1.0 - alpha * r0_norm) * chi**2 * c + r0_norm
    return residual, slope


def propagate_kepler(
    r0_m: ArrayLike,
    v0_m_per_s: ArrayLike,
    dt_s: ArrayLike,
    mu_m3_per_s2: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Two-body state after ``dt_s`` seconds by the universal Kepler equation.

    Vectorised over ``dt_s`` (any sign).  The universal anomaly chi solves
    F(chi) = 0 (Curtis Algorithm 3.3), F increasing in chi (its slope is r).
    Newton's method is safeguarded by a bracket [lo, hi] with F(lo) <= 0 <=
    F(hi): a step leaving the bracket is replaced by bisection, so highly
    eccentric arcs converge too.  Converged to 1e-13 relative in chi.  The
    f and g functions lose digits on extreme hyperbolae (z of -500: a 1-day,
    286-degree heliocentric arc grazing the Sun misses by ~1e-6 relative);
    on the mission's arcs the error is below 1e-9 relative.

    Args:
        r0_m: initial position, m (3,).
        v0_m_per_s: initial velocity, m/s (3,).
        dt_s: times since the initial state, s (scalar or (n,)).
        mu_m3_per_s2: gravitational parameter.

    Returns:
        (positions (n, 3), velocities (n, 3)); n = 1 for a scalar ``dt_s``.

    Raises:
        LambertError: if the iteration fails to converge.
    """
    r0 = np.asarray(r0_m, dtype=float)
    v0 = np.asarray(v0_m_per_s, dtype=float)
    dt = np.atleast_1d(np.asarray(dt_s, dtype=float))
    r0_norm = float(np.linalg.norm(r0))
    vr0 = float(np.dot(r0, v0)) / r0_norm
    alpha = 2.0 / r0_norm - float(np.dot(v0, v0)) / mu_m3_per_s2
    sqrt_mu = float(np.sqrt(mu_m3_per_s2))

    def residual(chi: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return _kepler_residual(chi, dt, r0_norm, vr0, alpha, sqrt_mu)

    # Bracket: chi has the sign of dt; widen the outer end until F changes sign.
    outer = sqrt_mu * dt / r0_norm
    for _ in range(200):
        value, _ = residual(outer)
        short = np.where(dt >= 0.0, value < 0.0, value > 0.0)
        if not np.any(short):
            break
        outer = np.where(short, 2.0 * outer, outer)
    else:
        raise LambertError("propagate_kepler: could not bracket the universal anomaly")
    lo = np.minimum(outer, 0.0)
    hi = np.maximum(outer, 0.0)
    chi = sqrt_mu * abs(alpha) * dt if alpha > 0.0 else sqrt_mu * dt / r0_norm
    chi = np.clip(chi, lo, hi)
    for _ in range(200):
        value, slope = residual(chi)
        lo = np.where(value <= 0.0, chi, lo)
        hi = np.where(value >= 0.0, chi, hi)
        newton = chi - value / slope
        inside = (newton > lo) & (newton < hi)
        updated = np.where(inside, newton, 0.5 * (lo + hi))
        scale = np.maximum(np.abs(updated), 1.0)
        done = (np.abs(updated - chi) <= 1.0e-13 * scale) | (hi - lo <= 1.0e-13 * scale)
        chi = updated
        if np.all(done):
            break
    else:
        raise LambertError("propagate_kepler: universal-anomaly iteration did not converge")
    z = alpha * chi**2
    c = stumpff_c(z)
    s = stumpff_s(z)
    f = 1.0 - chi**2 / r0_norm * c
    g = dt - chi**3 / sqrt_mu * s
    r = f[:, None] * r0 + g[:, None] * v0
    r_norm = np.linalg.norm(r, axis=1)
    f_dot = sqrt_mu / (r_norm * r0_norm) * (alpha * chi**3 * s - chi)
    g_dot = 1.0 - chi**2 / r_norm * c
    v = f_dot[:, None] * r0 + g_dot[:, None] * v0
    return r, v
