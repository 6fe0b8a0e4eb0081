"""Calibration accuracy (memo Fig. 10) and error ellipses (Fig. 11).

"Calibration accuracy is the mapping, into the antenna coordinate system, of the effect on boresight
pointing accuracy of the eleven parameters being estimated" (Section V).  With eps = M z[0:9] (Eq. 4) and
Eq. (6), :func:`pointing_sensitivity` is the 2 x 11 sensitivity J of the boresight pointing error (the
G x and G y rows of d xi / d z) and :func:`pointing_covariance` J P J^T the 2 x 2 pointing covariance;
:func:`error_ellipse` gives its n-sigma ellipse and :func:`calibration_accuracy` the
:class:`CalibrationAccuracy` of an 11 x 11 parameter covariance at one geometry.  Directions: **dish
direction = G y** (:data:`G_Y`, where a boom-angle error moves the beam), **cross-dish direction = G x**
(:data:`G_X`, "perpendicular to the dish", where the dish actuator moves it).  With the Table 3 prior
this reproduces the memo's a priori ellipse elongated ~3 times in dish direction at launch (conclusion 3).

Design notes: docs/design.md, "estimation/accuracy.py: calibration accuracy and error ellipses".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import NDArray

from hga_pointing.constants import ALPHA_X_RAD, ARCMIN
from hga_pointing.errors import HgaError
from hga_pointing.model.error_model import N_GEOMETRIC, N_PARAMS, epsilon_matrix
from hga_pointing.model.frames import FrameChain, HgaMounting, frame_chain
from hga_pointing.model.pointing import GimbalAngles, Solution, direction_in_n, nominal_solutions

FloatArray = NDArray[np.float64]

G_X = 0
"""Row of the cross-dish component (G x) in a sensitivity or covariance."""
G_Y = 1
"""Row of the dish-direction component (G y)."""
GIMBAL_LOCK_COS_LIMIT = 1.0e-6
"""|cos psi_D| below this: the boom no longer moves the beam (gimbal lock)."""


def cross_matrix(vector: FloatArray) -> FloatArray:
    """[a]x with [a]x b = a x b."""
    a1, a2, a3 = (float(v) for v in vector)
    return np.array([[0.0, -a3, a2], [a3, 0.0, -a1], [-a2, a1, 0.0]])


def earth_pointed_chain(
    mounting: HgaMounting,
    earth_unit_a: FloatArray,
    solution: Solution = Solution.PRIMARY,
    alpha_x_rad: float = ALPHA_X_RAD,
) -> tuple[FrameChain, GimbalAngles]:
    """The Table 1 chain with the error-free boresight on the Earth (no limit cycle).

    Args:
        mounting: HGA clock and cone.
        earth_unit_a: spacecraft-Earth unit vector in frame A.
        solution: which gimbal solution (Section II).
        alpha_x_rad: clock angle of the spacecraft +X axis.

    Returns:
        (chain, gimbal angles); the angles may be out of the shaft ranges.
    """
    primary, secondary = nominal_solutions(direction_in_n(mounting, earth_unit_a))
    angles = primary if solution is Solution.PRIMARY else secondary
    chain = frame_chain(mounting, angles.boom_rad, angles.dish_rad, alpha_x_rad=alpha_x_rad)
    return chain, angles


def direction_sensitivity(
    chain: FrameChain,
    beta_s_rad: float,
    earth_unit_a: FloatArray,
    z_si: FloatArray | None = None,
    alpha_x_rad: float = ALPHA_X_RAD,
) -> FloatArray:
    """3 x 11 Jacobian of the normalised Earth direction xi in G (Eq. 6) with respect to z.

    Args:
        chain: Table 1 chain at the geometry.
        beta_s_rad: Canopus cone angle (Eq. 7).
        earth_unit_a: spacecraft-Earth unit vector in frame A.
        z_si: linearisation point (11,), SI; default zero.
        alpha_x_rad: clock angle of the spacecraft +X axis.
    """
    m = epsilon_matrix(chain, beta_s_rad, alpha_x_rad)
    xi0 = chain.t50 @ np.asarray(earth_unit_a, dtype=float)
    z_geo = np.zeros(N_GEOMETRIC) if z_si is None else np.asarray(z_si, dtype=float)[:N_GEOMETRIC]
    xi_raw = xi0 + np.cross(xi0, m @ z_geo)
    norm = float(np.linalg.norm(xi_raw))
    xi = xi_raw / norm
    jacobian = np.zeros((3, N_PARAMS))
    jacobian[:, :N_GEOMETRIC] = (np.eye(3) - np.outer(xi, xi)) @ cross_matrix(xi0) @ m / norm
    return jacobian


def pointing_sensitivity(
    chain: FrameChain,
    beta_s_rad: float,
    earth_unit_a: FloatArray,
    z_si: FloatArray | None = None,
    alpha_x_rad: float = ALPHA_X_RAD,
) -> FloatArray:
    """2 x 11 sensitivity J: rows d xi_Gx / dz (cross-dish) and d xi_Gy / dz (dish).

    Columns for z10 and z11 are zero: they enter the pattern, not the geometry.
    """
    return direction_sensitivity(chain, beta_s_rad, earth_unit_a, z_si, alpha_x_rad)[[G_X, G_Y], :]


def _checked_covariance(cov_si: FloatArray) -> FloatArray:
    cov = np.asarray(cov_si, dtype=float)
    if cov.shape != (N_PARAMS, N_PARAMS) or not np.all(np.isfinite(cov)):
        raise HgaError(f"accuracy: cov_si must be a finite {N_PARAMS}x{N_PARAMS} matrix, got shape {cov.shape}")
    return cov


def pointing_covariance(sensitivity: FloatArray, cov_si: FloatArray) -> FloatArray:
    """2 x 2 pointing covariance J P J^T in (G x, G y), rad^2."""
    jacobian = np.asarray(sensitivity, dtype=np.float64)
    covariance = jacobian @ _checked_covariance(cov_si) @ jacobian.T
    return 0.5 * (covariance + covariance.T)


@dataclass(frozen=True)
class ErrorEllipse:
    """An n-sigma error ellipse in the (G x, G y) plane (Fig. 11).

    Attributes:
        n_sigma: scale of the ellipse (1 or 3 in the memo).
        semi_major_rad: n_sigma * sqrt(largest eigenvalue).
        semi_minor_rad: n_sigma * sqrt(smallest eigenvalue).
        orientation_rad: angle of the major axis from G x towards G y, in
            (-pi/2, pi/2]; 0 for a circle.
    """

    n_sigma: float
    semi_major_rad: float
    semi_minor_rad: float
    orientation_rad: float

    @property
    def semi_major_arcmin(self) -> float:
        """Semi-major axis in arc-minutes (the memo's unit)."""
        return self.semi_major_rad / ARCMIN

    @property
    def semi_minor_arcmin(self) -> float:
        """Semi-minor axis in arc-minutes."""
        return self.semi_minor_rad / ARCMIN

    @property
    def orientation_deg(self) -> float:
        """Orientation in degrees."""
        return math.degrees(self.orientation_rad)


def error_ellipse(covariance_2x2: FloatArray, n_sigma: float = 1.0) -> ErrorEllipse:
    """Semi-axes and orientation of the n-sigma ellipse of a 2 x 2 covariance.

    Raises:
        HgaError: not a finite, symmetric positive semi-definite 2 x 2 matrix,
            or n_sigma <= 0.
    """
    cov = np.asarray(covariance_2x2, dtype=float)
    if cov.shape != (2, 2) or not np.all(np.isfinite(cov)):
        raise HgaError(f"error_ellipse: covariance must be a finite 2x2 matrix, got shape {cov.shape}")
    if not n_sigma > 0.0:
        raise HgaError(f"error_ellipse: n_sigma must be > 0, got {n_sigma!r}")
    scale = max(abs(cov[0, 0]), abs(cov[1, 1]), 1e-300)
    if abs(cov[0, 1] - cov[1, 0]) > 1e-9 * scale:
        raise HgaError(f"error_ellipse: covariance not symmetric: {cov[0, 1]!r} vs {cov[1, 0]!r}")
    eigenvalues, eigenvectors = np.linalg.eigh(0.5 * (cov + cov.T))
    if eigenvalues[0] < -1e-12 * scale:
        raise HgaError(f"error_ellipse: covariance not positive semi-definite (eigenvalue {eigenvalues[0]!r})")
    minor, major = (math.sqrt(max(float(v), 0.0)) for v in eigenvalues)
    if major - minor <= 1e-12 * max(major, 1e-300):
        orientation = 0.0
    else:
        vx, vy = eigenvectors[:, 1]
        orientation = math.atan2(vy, vx)
        if orientation <= -math.pi / 2.0:
            orientation += math.pi
        elif orientation > math.pi / 2.0:
            orientation -= math.pi
    return ErrorEllipse(n_sigma, n_sigma * major, n_sigma * minor, orientation)


@dataclass(frozen=True, eq=False)
class CalibrationAccuracy:
    """Pointing accuracy at one geometry (Figs. 10 and 11), SI.

    Attributes:
        sigma_dish_rad: 1-sigma along G y (dish direction).
        sigma_cross_dish_rad: 1-sigma along G x (cross-dish direction).
        covariance_g_rad2: 2 x 2 covariance in (G x, G y).
        ellipse_1sigma, ellipse_3sigma: error ellipses.
    """

    sigma_dish_rad: float
    sigma_cross_dish_rad: float
    covariance_g_rad2: FloatArray
    ellipse_1sigma: ErrorEllipse
    ellipse_3sigma: ErrorEllipse

    @property
    def sigma_dish_arcmin(self) -> float:
        """Dish-direction 1-sigma, arc-minutes."""
        return self.sigma_dish_rad / ARCMIN

    @property
    def sigma_cross_dish_arcmin(self) -> float:
        """Cross-dish 1-sigma, arc-minutes."""
        return self.sigma_cross_dish_rad / ARCMIN

    @property
    def dish_to_cross_dish_ratio(self) -> float:
        """sigma_dish / sigma_cross_dish (memo: ~3 a priori, ~2 at Venus, ~1 at Mercury)."""
        return self.sigma_dish_rad / self.sigma_cross_dish_rad


def accuracy_from_covariance(covariance_g_rad2: FloatArray) -> CalibrationAccuracy:
    """Dish / cross-dish sigmas and the 1- and 3-sigma ellipses of a (G x, G y) covariance."""
    cov = np.asarray(covariance_g_rad2, dtype=float)
    return CalibrationAccuracy(
        sigma_dish_rad=math.sqrt(max(float(cov[G_Y, G_Y]), 0.0)),
        sigma_cross_dish_rad=math.sqrt(max(float(cov[G_X, G_X]), 0.0)),
        covariance_g_rad2=cov,
        ellipse_1sigma=error_ellipse(cov, 1.0),
        ellipse_3sigma=error_ellipse(cov, 3.0),
    )


def calibration_accuracy(
    chain: FrameChain,
    beta_s_rad: float,
    earth_unit_a: FloatArray,
    cov_si: FloatArray,
    z_si: FloatArray | None = None,
    alpha_x_rad: float = ALPHA_X_RAD,
) -> CalibrationAccuracy:
    """Calibration accuracy of an 11 x 11 parameter covariance at one geometry (Fig. 10).

    Args:
        chain: Table 1 chain with the antenna (nominally) on the Earth.
        beta_s_rad: Canopus cone angle.
        earth_unit_a: spacecraft-Earth unit vector in frame A.
        cov_si: parameter covariance, SI units squared.
        z_si: linearisation point, default zero.
        alpha_x_rad: clock angle of the spacecraft +X axis.
    """
    sensitivity = pointing_sensitivity(chain, beta_s_rad, earth_unit_a, z_si, alpha_x_rad)
    return accuracy_from_covariance(pointing_covariance(sensitivity, cov_si))


def gimbal_rate_matrix(chain: FrameChain, earth_unit_a: FloatArray) -> FloatArray:
    """2 x 2 K = d(xi_Gx, xi_Gy) / d(psi_B, psi_D) of the error-free Earth direction.

    d xi/d psi_B = xi x (T54 e1) and d xi/d psi_D = xi x e2 (derivatives of the
    frame rotations of Table 1); on boresight K = [[0, -1], [cos psi_D, 0]].
    """
    xi0 = chain.t50 @ np.asarray(earth_unit_a, dtype=float)
    xi0 = xi0 / np.linalg.norm(xi0)
    d_boom = np.cross(xi0, chain.t54 @ np.array([1.0, 0.0, 0.0]))
    d_dish = np.cross(xi0, np.array([0.0, 1.0, 0.0]))
    return np.column_stack([d_boom[[G_X, G_Y]], d_dish[[G_X, G_Y]]])


def gimbal_compensation_matrix(
    chain: FrameChain,
    beta_s_rad: float,
    earth_unit_a: FloatArray,
    z_si: FloatArray | None = None,
    alpha_x_rad: float = ALPHA_X_RAD,
) -> FloatArray:
    """2 x 11 C with (d psi_B, d psi_D) = C z to first order (Fig. 9).

    The telemetered-angle change that brings the modelled Earth direction
    back onto the boresight: K d_psi + J z = 0, so C = -K^-1 J.

    Raises:
        HgaError: at gimbal lock (|cos psi_D| tiny), where the boom cannot
            move the beam.
    """
    rates = gimbal_rate_matrix(chain, earth_unit_a)
    determinant = float(np.linalg.det(rates))
    if abs(determinant) < GIMBAL_LOCK_COS_LIMIT:
        raise HgaError(f"gimbal compensation: gimbal lock, det d(xi)/d(psi) = {determinant:.3g}")
    sensitivity = pointing_sensitivity(chain, beta_s_rad, earth_unit_a, z_si, alpha_x_rad)
    # numpy's stubs type linalg.solve as floating[Any]; of float64 arrays it is float64.
    return -cast(FloatArray, np.linalg.solve(rates, sensitivity))


def gimbal_compensation_covariance(
    chain: FrameChain,
    beta_s_rad: float,
    earth_unit_a: FloatArray,
    cov_si: FloatArray,
    z_si: FloatArray | None = None,
    alpha_x_rad: float = ALPHA_X_RAD,
) -> FloatArray:
    """2 x 2 covariance of the (boom, dish) compensation C P C^T, rad^2 (Figs. 9-10)."""
    compensation = gimbal_compensation_matrix(chain, beta_s_rad, earth_unit_a, z_si, alpha_x_rad)
    covariance = compensation @ _checked_covariance(cov_si) @ compensation.T
    return 0.5 * (covariance + covariance.T)
