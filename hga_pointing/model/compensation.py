"""Gimbal-angle compensation from an error estimate (memo Section V, Fig. 9).

The nominal boom/dish angles (:func:`hga_pointing.model.pointing.nominal_solutions`)
point the error-free boresight at the Earth.  With an estimate z of the
error parameters, the modelled Earth direction in frame G is Eq. (6),
xi = (I + E(z)) T_50 nu_E, built from the angles *as the telemetry reads
them* (zero limit cycle).  The compensated angles are those telemetry
readings for which xi lies on the boresight zeta = (0, 0, 1); Fig. 9 plots
compensated - nominal.

Sign, for example: e4 = (z7, 0, z6) in frame B (Eq. 10).  With z7 alone,
(I + E) T_54 T_43 = T_54 Rot(psi_B + z7, 1) to first order: the true boom
angle is the telemetered one plus z7.  Pointing needs the true angle to be
the nominal one, so the telemetry must read nominal - z7: the boom
compensation is -z7.

Solved by Newton's method on the two tangential components of the
normalised xi, with a central-difference 2x2 Jacobian, from the nominal
solution; converged to below 1e-12 rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hga_pointing.constants import ALPHA_X_RAD
from hga_pointing.errors import HgaError
from hga_pointing.model.error_model import earth_direction_g
from hga_pointing.model.frames import HgaMounting, frame_chain
from hga_pointing.model.pointing import GimbalAngles, Solution, direction_in_n, nominal_solutions

FloatArray = NDArray[np.float64]

NEWTON_TOLERANCE_RAD = 1.0e-12
"""Stop when the Newton step and the residual are both below this."""
NEWTON_MAX_ITERATIONS = 30
JACOBIAN_STEP_RAD = 1.0e-6
"""Central-difference step of the 2x2 Newton Jacobian."""


@dataclass(frozen=True)
class GimbalCompensation:
    """Nominal and compensated angles and their difference (Fig. 9), radians.

    Attributes:
        nominal: error-free solution.
        compensated: telemetry readings that put the modelled Earth on boresight.
        boom_rad: compensated - nominal boom, wrapped to [-pi, pi).
        dish_rad: compensated - nominal dish.
    """

    nominal: GimbalAngles
    compensated: GimbalAngles
    boom_rad: float
    dish_rad: float


def modelled_earth_direction_g(
    z: ArrayLike,
    mounting: HgaMounting,
    earth_unit_a: ArrayLike,
    beta_s_rad: float,
    boom_rad: float,
    dish_rad: float,
    alpha_x_rad: float = ALPHA_X_RAD,
) -> FloatArray:
    """Unit xi of Eq. (6) for telemetered boom/dish angles, zero limit cycle."""
    chain = frame_chain(mounting, boom_rad, dish_rad, alpha_x_rad=alpha_x_rad)
    z_si = np.asarray(z, dtype=float)
    return earth_direction_g(chain, z_si, beta_s_rad, np.asarray(earth_unit_a, dtype=float), alpha_x_rad)


def residual_cone_angle_rad(
    z: ArrayLike,
    mounting: HgaMounting,
    earth_unit_a: ArrayLike,
    beta_s_rad: float,
    angles: GimbalAngles,
    alpha_x_rad: float = ALPHA_X_RAD,
) -> float:
    """Modelled cone angle of the Earth off the boresight at given angles (Eq. 5), radians."""
    xi = modelled_earth_direction_g(
        z, mounting, earth_unit_a, beta_s_rad, angles.boom_rad, angles.dish_rad, alpha_x_rad
    )
    return float(math.atan2(math.hypot(xi[0], xi[1]), xi[2]))


def _tangential(
    z: FloatArray,
    mounting: HgaMounting,
    earth: FloatArray,
    beta_s_rad: float,
    angles: FloatArray,
    alpha_x_rad: float,
) -> FloatArray:
    """(xi_x, xi_y) of the unit modelled Earth direction: zero on boresight."""
    xi = modelled_earth_direction_g(z, mounting, earth, beta_s_rad, float(angles[0]), float(angles[1]), alpha_x_rad)
    return xi[:2]


def compensated_angles(
    z: ArrayLike,
    mounting: HgaMounting,
    earth_unit_a: ArrayLike,
    beta_s_rad: float,
    solution: Solution,
    alpha_x_rad: float = ALPHA_X_RAD,
) -> GimbalAngles:
    """Telemetered boom/dish angles that put the modelled Earth on the boresight (Fig. 9).

    Args:
        z: error-parameter estimate (SI), (11,); only z1..z9 matter.
        mounting: HGA clock and cone settings.
        earth_unit_a: spacecraft-Earth unit vector in frame A.
        beta_s_rad: roll-reference star cone angle (Eq. 7).
        solution: primary or secondary branch to start from.
        alpha_x_rad: clock angle of the spacecraft +X axis.

    Raises:
        HgaError: if Newton's method does not converge (e.g. dish at 90 deg,
            where the boom angle is undetermined) or the solution is anti-boresight.
    """
    z_si = np.asarray(z, dtype=float)
    earth = np.asarray(earth_unit_a, dtype=float)
    primary, secondary = nominal_solutions(direction_in_n(mounting, earth))
    start = primary if solution is Solution.PRIMARY else secondary
    angles = np.array([start.boom_rad, start.dish_rad])
    step_rad = JACOBIAN_STEP_RAD
    for _ in range(NEWTON_MAX_ITERATIONS):
        residual = _tangential(z_si, mounting, earth, beta_s_rad, angles, alpha_x_rad)
        jac = np.empty((2, 2))
        for k in range(2):
            offset = np.zeros(2)
            offset[k] = step_rad
            jac[:, k] = (
                _tangential(z_si, mounting, earth, beta_s_rad, angles + offset, alpha_x_rad)
                - _tangential(z_si, mounting, earth, beta_s_rad, angles - offset, alpha_x_rad)
            ) / (2.0 * step_rad)
        try:
            newton_step = np.linalg.solve(jac, -residual)
        except np.linalg.LinAlgError as exc:
            raise HgaError(
                f"compensated_angles: singular gimbal Jacobian at boom {math.degrees(angles[0]):.4f} deg, "
                f"dish {math.degrees(angles[1]):.4f} deg"
            ) from exc
        angles = angles + newton_step
        if np.max(np.abs(newton_step)) < NEWTON_TOLERANCE_RAD and np.max(np.abs(residual)) < NEWTON_TOLERANCE_RAD:
            break
    else:
        raise HgaError(
            f"compensated_angles: Newton did not converge in {NEWTON_MAX_ITERATIONS} iterations "
            f"(last step {np.max(np.abs(newton_step)):.3g} rad)"
        )
    result = GimbalAngles(float(angles[0]), float(angles[1]), solution)
    xi = modelled_earth_direction_g(z_si, mounting, earth, beta_s_rad, result.boom_rad, result.dish_rad, alpha_x_rad)
    if xi[2] <= 0.0:
        raise HgaError("compensated_angles: converged to the anti-boresight; the estimate z is not small")
    return result


def gimbal_compensation(
    z: ArrayLike,
    mounting: HgaMounting,
    earth_unit_a: ArrayLike,
    beta_s_rad: float,
    solution: Solution,
    alpha_x_rad: float = ALPHA_X_RAD,
) -> GimbalCompensation:
    """compensated - nominal boom and dish angles (Fig. 9) for one Earth direction."""
    primary, secondary = nominal_solutions(direction_in_n(mounting, np.asarray(earth_unit_a, dtype=float)))
    nominal = primary if solution is Solution.PRIMARY else secondary
    compensated = compensated_angles(z, mounting, earth_unit_a, beta_s_rad, solution, alpha_x_rad)
    boom_delta = (compensated.boom_rad - nominal.boom_rad + math.pi) % (2.0 * math.pi) - math.pi
    return GimbalCompensation(nominal, compensated, float(boom_delta), compensated.dish_rad - nominal.dish_rad)
