"""The eleven error parameters and the small-angle error model (memo Eqs. 3-12).

The parameter vector ``z`` is kept in SI: z1..z9 in radians, z10 in rad^-1,
z11 in dBm.  Table 3's units (mrad, rad^-1, dBm) are for people: use
:func:`to_table_units` / :func:`from_table_units` at the edges.

Eq. (4) sums the error vectors e_i, each expressed in frame i of Table 1,
into frame G::

    eps = sum_{i=1..5} T_5i e_i          (Eq. 4)
    E   = [[0, e3, -e2], [-e3, 0, e1], [e2, -e1, 0]]   (Eq. 3)
    xi  = (I + E) T_50 nu_E              (Eq. 6)

``E v = v x eps``: E is the small frame rotation by eps (same sign
convention as :func:`hga_pointing.model.frames.rot`).  Because every e_i is
linear in z1..z9, eps = M z[0:9] with a 3x9 matrix M that depends only on the
geometry (:func:`epsilon_matrix`); the estimator's Jacobian uses it.

Observability (what the data can tell apart) is reported by the estimator,
not assumed here: with the Earth direction nearly fixed in the body over one
calibration, z1..z3 and the structural terms are strongly correlated, which
is why the memo saw z1..z3 barely improve (Section V).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hga_pointing.constants import ALPHA_X_RAD, MRAD
from hga_pointing.model.frames import FrameChain

N_PARAMS = 11
"""z1..z11."""
N_GEOMETRIC = 9
"""z1..z9 enter the geometry through eps; z10, z11 enter the pattern."""


@dataclass(frozen=True)
class ParameterInfo:
    """One error parameter: its name, units and meaning (memo Table 2, lost in the scan).

    Attributes:
        name: ``"z1"`` .. ``"z11"``.
        table_unit: the unit Table 3 uses (``"mrad"``, ``"rad^-1"``, ``"dBm"``).
        si_per_table_unit: multiply a Table 3 value by this to get SI.
        meaning: what the parameter stands for.
        source: the equation that defines it.
    """

    name: str
    table_unit: str
    si_per_table_unit: float
    meaning: str
    source: str


PARAMETERS: tuple[ParameterInfo, ...] = (
    ParameterInfo("z1", "mrad", MRAD, "pitch attitude-sensor null offset", "Eq. (7)"),
    ParameterInfo("z2", "mrad", MRAD, "yaw attitude-sensor null offset", "Eq. (7)"),
    ParameterInfo("z3", "mrad", MRAD, "roll attitude-sensor null offset", "Eq. (7)"),
    ParameterInfo("z4", "mrad", MRAD, "boom deployment error about frame-2 z (K)", "Eq. (8)"),
    ParameterInfo("z5", "mrad", MRAD, "boom deployment error about frame-3 y (N)", "Eq. (9)"),
    ParameterInfo("z6", "mrad", MRAD, "boom/dish actuator axis non-orthogonality", "Eq. (10)"),
    ParameterInfo(
        "z7", "mrad", MRAD,
        "boom angle telemetry error: pot null, backlash, resolution", "Eq. (10)",
    ),
    ParameterInfo("z8", "mrad", MRAD, "antenna axes non-orthogonality", "Eq. (11)"),
    ParameterInfo(
        "z9", "mrad", MRAD,
        "dish angle telemetry error: pot null, backlash, resolution", "Eq. (11)",
    ),
    ParameterInfo("z10", "rad^-1", 1.0, "k2, radiation pattern width", "Eqs. (1), (12)"),
    ParameterInfo(
        "z11", "dBm", 1.0,
        "signal level: AGC DC bias, averaging error, space-loss discrepancy", "Eq. (2), Section III",
    ),
)

PARAMETER_NAMES: tuple[str, ...] = tuple(p.name for p in PARAMETERS)
Z10 = 9
"""Index of z10 (k2) in the parameter vector."""
Z11 = 10
"""Index of z11 (signal level) in the parameter vector."""

_TABLE_SCALE = np.array([p.si_per_table_unit for p in PARAMETERS], dtype=np.float64)


def to_table_units(z_si: NDArray[np.float64]) -> NDArray[np.float64]:
    """SI parameter vector (or 1-sigma vector) -> Table 3 units."""
    return np.asarray(z_si, dtype=np.float64) / _TABLE_SCALE


def from_table_units(z_table: NDArray[np.float64]) -> NDArray[np.float64]:
    """Table 3 units -> SI parameter vector (or 1-sigma vector)."""
    return np.asarray(z_table, dtype=np.float64) * _TABLE_SCALE


def covariance_to_table_units(cov_si: NDArray[np.float64]) -> NDArray[np.float64]:
    """An 11x11 SI covariance -> Table 3 units squared."""
    return np.asarray(cov_si, dtype=float) / np.outer(_TABLE_SCALE, _TABLE_SCALE)


def error_vector_matrices(
    beta_s_rad: float, alpha_x_rad: float = ALPHA_X_RAD
) -> tuple[NDArray[np.float64], ...]:
    """Linear maps z[0:9] -> e_i for i = 1..5 (Eqs. 7-11), each 3x9.

    Eq. (7):  e1 = (z1, z2, z3 + z1 cos(alpha_x) cot(beta_s) - z2 sin(alpha_x) cot(beta_s))
    Eq. (8):  e2 = (0, 0, z4)
    Eq. (9):  e3 = (0, z5, 0)
    Eq. (10): e4 = (z7, 0, z6)
    Eq. (11): e5 = (z8, z9, 0)

    Args:
        beta_s_rad: cone angle of the roll-reference star (Canopus) from orbit
            determination; must not be a multiple of pi (cot diverges).
        alpha_x_rad: clock angle of the spacecraft +X axis.
    """
    l1, l2, l3, l4, l5 = (m.copy() for m in _CONSTANT_MAPS)
    l1[2, 0], l1[2, 1] = _e1_z_row(beta_s_rad, alpha_x_rad)
    return l1, l2, l3, l4, l5


def error_vector_matrices_batch(
    beta_s_rad: NDArray[np.float64], alpha_x_rad: float = ALPHA_X_RAD
) -> tuple[NDArray[np.float64], ...]:
    """:func:`error_vector_matrices` for n cone angles, each map stacked (n, 3, 9).

    The two entries that depend on beta_s are worked out once per distinct value, with the
    same scalar expressions as one call of :func:`error_vector_matrices`: the same bits.
    """
    beta = np.asarray(beta_s_rad, dtype=np.float64)
    distinct, inverse = np.unique(beta, return_inverse=True)
    rows = np.array([_e1_z_row(float(b), alpha_x_rad) for b in distinct]).reshape(len(distinct), 2)
    maps = tuple(np.broadcast_to(m, (beta.size, 3, N_GEOMETRIC)).copy() for m in _CONSTANT_MAPS)
    maps[0][:, 2, 0:2] = rows[inverse.reshape(-1)]
    return maps


def _e1_z_row(beta_s_rad: float, alpha_x_rad: float) -> tuple[float, float]:
    """The z1 and z2 coefficients of e1's third component (Eq. 7)."""
    cot_b = np.cos(beta_s_rad) / np.sin(beta_s_rad)
    return np.cos(alpha_x_rad) * cot_b, -np.sin(alpha_x_rad) * cot_b


def _constant_maps() -> tuple[NDArray[np.float64], ...]:
    """The maps of Eqs. 7-11 with e1's beta_s terms left at zero."""
    l1, l2, l3, l4, l5 = (np.zeros((3, N_GEOMETRIC)) for _ in range(5))
    l1[0, 0] = l1[1, 1] = l1[2, 2] = 1.0
    l2[2, 3] = 1.0
    l3[1, 4] = 1.0
    l4[0, 6] = 1.0
    l4[2, 5] = 1.0
    l5[0, 7] = 1.0
    l5[1, 8] = 1.0
    for m in (l1, l2, l3, l4, l5):
        m.flags.writeable = False
    return l1, l2, l3, l4, l5


_CONSTANT_MAPS = _constant_maps()


def epsilon_matrix(
    chain: FrameChain, beta_s_rad: float, alpha_x_rad: float = ALPHA_X_RAD
) -> NDArray[np.float64]:
    """The 3x9 matrix M with eps = M z[0:9] (Eq. 4: eps = sum T_5i e_i)."""
    maps = error_vector_matrices(beta_s_rad, alpha_x_rad)
    return sum((t5i @ li for t5i, li in zip(chain.t5i(), maps, strict=True)), np.zeros((3, N_GEOMETRIC)))


def epsilon(
    chain: FrameChain, z_si: NDArray[np.float64], beta_s_rad: float, alpha_x_rad: float = ALPHA_X_RAD
) -> NDArray[np.float64]:
    """eps = col(eps1, eps2, eps3) of Eq. (4), radians, in frame G."""
    return epsilon_matrix(chain, beta_s_rad, alpha_x_rad) @ np.asarray(z_si, dtype=np.float64)[:N_GEOMETRIC]


def skew_e(eps: NDArray[np.float64]) -> NDArray[np.float64]:
    """The skew-symmetric matrix E of Eq. (3)."""
    e1, e2, e3 = (float(v) for v in eps)
    return np.array([[0.0, e3, -e2], [-e3, 0.0, e1], [e2, -e1, 0.0]])


def earth_direction_g(
    chain: FrameChain,
    z_si: NDArray[np.float64],
    beta_s_rad: float,
    earth_unit_a: NDArray[np.float64],
    alpha_x_rad: float = ALPHA_X_RAD,
) -> NDArray[np.float64]:
    """xi = (I + E) T_50 nu_E (Eq. 6), normalised: the Earth direction in frame G."""
    xi0 = chain.t50 @ np.asarray(earth_unit_a, dtype=float)
    e = epsilon(chain, z_si, beta_s_rad, alpha_x_rad)
    # xi0 + xi0 x eps, the cross product written out (np.cross is slow for one vector).
    xi = np.array([
        xi0[0] + xi0[1] * e[2] - xi0[2] * e[1],
        xi0[1] + xi0[2] * e[0] - xi0[0] * e[2],
        xi0[2] + xi0[0] * e[1] - xi0[1] * e[0],
    ])
    return xi / math.sqrt(float(xi @ xi))


def cone_angle_from_earth(
    chain: FrameChain,
    z_si: NDArray[np.float64],
    beta_s_rad: float,
    earth_unit_a: NDArray[np.float64],
    alpha_x_rad: float = ALPHA_X_RAD,
) -> float:
    """theta = acos(xi_hat . zeta) (Eq. 5), computed as atan2 for accuracy near 0."""
    xi = earth_direction_g(chain, z_si, beta_s_rad, earth_unit_a, alpha_x_rad)
    return float(np.arctan2(np.hypot(xi[0], xi[1]), xi[2]))
