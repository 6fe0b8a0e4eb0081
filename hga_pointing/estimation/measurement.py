"""The observation equation and its Jacobian (memo Section III, Eq. 13).

One AGC sample (a 5-s average of the X-band signal, Section II) is modelled as::

    S = S(z_i, T_5j; t) + n(t)                      (Section III)
      = z11 + 10 log10((sin(z10 theta) / (z10 theta))^2) + n

with theta the cone angle of xi = (I + E) T_50 nu_E (Eqs. 3-6), built from the
*telemetered* boom/dish and attitude angles.  Since E v = v x eps and
eps = M z[0:9] (Eq. 4, :func:`~hga_pointing.model.error_model.epsilon_matrix`)::

    xi(z) = xi0 + xi0 x (M z) = xi0 + A z[0:9],     A = [xi0]_x M

is *linear* in z1..z9; only the pattern is nonlinear.  The geometry
(xi0, A) of an observation does not depend on z, so it is computed once per
sample (:class:`MeasurementGeometry`) and reused at every linearisation.

The Jacobian of Eq. (13) is analytic.  With r = |xi|, rho = |xi_xy| and
theta = atan2(rho, xi_z)::

    dS/dxi = q(theta) / r^3 * (xi_z xi_x, xi_z xi_y, -rho^2)
    q      = (dS/dtheta) / sin(theta)        (smooth through theta = 0)
    dS/dz[0:9] = dS/dxi A,   dS/dz10 = d gain / d k2,   dS/dz11 = 1

Noise n: 0.14 dB antenna noise and 0.1 dB pattern-model residual, both 1 sigma
(Section III), combined in :data:`MEASUREMENT_NOISE_SIGMA_DB`.
"""

from __future__ import annotations

import functools
import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hga_pointing.constants import (
    ALPHA_X_RAD,
    ANTENNA_NOISE_DB,
    FINE_POT_RESOLUTION_RAD,
    PATTERN_MODEL_RESIDUAL_DB,
    PITCH_YAW_TELEMETRY_RESOLUTION_RAD,
    ROLL_TELEMETRY_RESOLUTION_RAD,
)
from hga_pointing.errors import MeasurementError
from hga_pointing.model.actuator import quantise
from hga_pointing.model.error_model import (
    N_GEOMETRIC,
    N_PARAMS,
    Z10,
    Z11,
    epsilon_matrix,
    error_vector_matrices_batch,
)
from hga_pointing.model.frames import HgaMounting, frame_chain, rot
from hga_pointing.model.pattern import (
    gain_k2_sensitivity_db_rad,
    gain_slope_over_sin_theta,
    gain_terms,
    relative_gain_db,
)
from hga_pointing.records import UNIT_NORM_TOLERANCE, AgcRecord

FloatArray = NDArray[np.float64]

MEASUREMENT_NOISE_SIGMA_DB = math.hypot(ANTENNA_NOISE_DB, PATTERN_MODEL_RESIDUAL_DB)
"""1-sigma of n(t): sqrt(0.14^2 + 0.1^2) = 0.172 dB (Section III)."""


_NUMBER_FIELDS = ("time_s", "signal_dbm", "boom_rad", "dish_rad", "pitch_rad", "yaw_rad", "roll_rad", "beta_s_rad",
                  "backlash_offset_boom_rad", "backlash_offset_dish_rad", "extra_variance_db2", "pitch_sigma_rad",
                  "yaw_sigma_rad", "roll_sigma_rad")
"""The scalar fields of :class:`Observation` that must be finite, in the order they are checked."""


_EARTH_BYTES = struct.Struct("<3d")


def _checked_earth(earth: object) -> tuple[tuple[float, float, float], float] | None:
    """(earth / |earth| as a float 3-tuple, |earth|), or None unless 3 finite numbers.

    Every copy of an observation (``dataclasses.replace``) normalises its vector again, so the
    result for three given floats is looked up by their bytes (-0.0 is not 0.0 there) rather
    than worked out again: the same function of the same bits."""
    if type(earth) is tuple and len(earth) == 3 and all(type(v) is float for v in earth):
        return _normalised_bytes(_EARTH_BYTES.pack(*earth))
    return _normalised(earth)


@functools.lru_cache(maxsize=4096)
def _normalised_bytes(key: bytes) -> tuple[tuple[float, float, float], float] | None:
    return _normalised(_EARTH_BYTES.unpack(key))


def _normalised(earth: object) -> tuple[tuple[float, float, float], float] | None:
    vector = np.asarray(earth, dtype=float)
    if vector.shape != (3,) or not np.all(np.isfinite(vector)):
        return None
    norm = float(np.linalg.norm(vector))
    unit = vector / norm
    return (float(unit[0]), float(unit[1]), float(unit[2])), norm


@dataclass(frozen=True)
class Observation:
    """One AGC sample with the telemetry and navigation needed to predict it.

    Attributes:
        time_s: sample time (any fixed epoch), s.
        signal_dbm: the 5-s AGC average of the X-band signal, dBm.
        boom_rad: telemetered (combined coarse/fine pot) boom angle psi_B.
        dish_rad: telemetered dish angle psi_D.
        pitch_rad, yaw_rad, roll_rad: telemetered attitude phi_p, phi_y, phi_r.
        earth_unit_a: spacecraft-Earth unit vector nu_E in frame A (navigation);
            stored as a normalised 3-tuple.
        beta_s_rad: cone angle of the roll-reference star (Eq. 7).
        backlash_offset_boom_rad: known correction added to the telemetered
            boom angle (estimated external backlash, signed by approach side).
        backlash_offset_dish_rad: same for the dish.
        pitch_sigma_rad, yaw_sigma_rad, roll_sigma_rad: 1-sigma error of the
            attitude angles (default: the telemetry quantum / sqrt(12); less
            where :mod:`~hga_pointing.estimation.attitude_telemetry` recovered
            the angle between quanta).
        extra_variance_db2: variance added to R for this sample, dB^2: the
            attitude and actuator telemetry noise mapped into the expected
            signal (Section III: "Random noise ... in attitude and actuator
            angle telemetry measurements mapped into noise in expected value
            of signal strength measurements").

    Raises:
        MeasurementError: on a non-finite field, a non-unit Earth vector or a
            beta_s at which cot(beta_s) diverges.
    """

    time_s: float
    signal_dbm: float
    boom_rad: float
    dish_rad: float
    pitch_rad: float
    yaw_rad: float
    roll_rad: float
    earth_unit_a: tuple[float, float, float]
    beta_s_rad: float
    backlash_offset_boom_rad: float = 0.0
    backlash_offset_dish_rad: float = 0.0
    extra_variance_db2: float = 0.0
    pitch_sigma_rad: float = PITCH_YAW_TELEMETRY_RESOLUTION_RAD / math.sqrt(12.0)
    yaw_sigma_rad: float = PITCH_YAW_TELEMETRY_RESOLUTION_RAD / math.sqrt(12.0)
    roll_sigma_rad: float = ROLL_TELEMETRY_RESOLUTION_RAD / math.sqrt(12.0)

    def __post_init__(self) -> None:
        """Check every field and store earth_unit_a as a normalised tuple."""
        numbers = (self.time_s, self.signal_dbm, self.boom_rad, self.dish_rad, self.pitch_rad, self.yaw_rad,
                   self.roll_rad, self.beta_s_rad, self.backlash_offset_boom_rad, self.backlash_offset_dish_rad,
                   self.extra_variance_db2, self.pitch_sigma_rad, self.yaw_sigma_rad, self.roll_sigma_rad)
        if not all(map(math.isfinite, numbers)):
            for name, value in zip(_NUMBER_FIELDS, numbers, strict=True):
                if not math.isfinite(value):
                    raise MeasurementError(f"Observation at t={self.time_s!r} s: {name} is not finite ({value!r})")
        checked = _checked_earth(self.earth_unit_a)
        if checked is None:
            raise MeasurementError(
                f"Observation at t={self.time_s} s: earth_unit_a must be 3 finite numbers, got {self.earth_unit_a!r}"
            )
        if self.extra_variance_db2 < 0.0:
            raise MeasurementError(
                f"Observation at t={self.time_s} s: extra_variance_db2 must be >= 0, got {self.extra_variance_db2}"
            )
        unit, norm = checked
        if abs(norm - 1.0) > UNIT_NORM_TOLERANCE:
            raise MeasurementError(f"Observation at t={self.time_s} s: earth_unit_a has norm {norm}, expected 1")
        if abs(math.sin(self.beta_s_rad)) < 1.0e-9:
            raise MeasurementError(
                f"Observation at t={self.time_s} s: beta_s_rad={self.beta_s_rad} makes cot(beta_s) diverge (Eq. 7)"
            )
        object.__setattr__(self, "earth_unit_a", unit)

    @property
    def boom_corrected_rad(self) -> float:
        """Telemetered boom angle plus the known backlash correction."""
        return self.boom_rad + self.backlash_offset_boom_rad

    @property
    def dish_corrected_rad(self) -> float:
        """Telemetered dish angle plus the known backlash correction."""
        return self.dish_rad + self.backlash_offset_dish_rad


@dataclass(frozen=True)
class MeasurementGeometry:
    """The z-independent part of the observation equation for one or n samples.

    Attributes:
        xi0: T_50 nu_E, error-free Earth direction in G; shape (3,) or (n, 3).
        xi_jacobian: A = [xi0]_x M with xi(z) = xi0 + A z[0:9]; (3, 9) or (n, 3, 9).
    """

    xi0: FloatArray
    xi_jacobian: FloatArray


def _check_z(z: ArrayLike) -> FloatArray:
    """Return z as a float (11,) array, or raise MeasurementError."""
    z_si = np.asarray(z, dtype=float)
    if z_si.shape != (N_PARAMS,):
        raise MeasurementError(f"parameter vector z must have shape ({N_PARAMS},), got {z_si.shape}")
    return z_si


def _skew_cross(vectors: FloatArray) -> FloatArray:
    """[a]_x with [a]_x b = a x b, for a of shape (..., 3) -> (..., 3, 3)."""
    out = np.zeros(vectors.shape[:-1] + (3, 3))
    out[..., 0, 1] = -vectors[..., 2]
    out[..., 0, 2] = vectors[..., 1]
    out[..., 1, 0] = vectors[..., 2]
    out[..., 1, 2] = -vectors[..., 0]
    out[..., 2, 0] = -vectors[..., 1]
    out[..., 2, 1] = vectors[..., 0]
    return out


def geometry(obs: Observation, mounting: HgaMounting, alpha_x_rad: float = ALPHA_X_RAD) -> MeasurementGeometry:
    """xi0 and A of one observation, through frames.frame_chain (Table 1, Eqs. 4-6)."""
    chain = frame_chain(
        mounting,
        obs.boom_corrected_rad,
        obs.dish_corrected_rad,
        obs.pitch_rad,
        obs.yaw_rad,
        obs.roll_rad,
        alpha_x_rad,
    )
    xi0 = chain.t50 @ np.asarray(obs.earth_unit_a)
    m_matrix = epsilon_matrix(chain, obs.beta_s_rad, alpha_x_rad)
    return MeasurementGeometry(xi0=xi0, xi_jacobian=_skew_cross(xi0) @ m_matrix)


def _rot_batch(angles_rad: FloatArray, axis: int) -> FloatArray:
    """Rot(a, axis) of Table 1 for an array of angles -> (n, 3, 3)."""
    c = np.cos(angles_rad)
    s = np.sin(angles_rad)
    out = np.zeros(angles_rad.shape + (3, 3))
    i, j = {1: (1, 2), 2: (2, 0), 3: (0, 1)}[axis]  # the cyclic pair after the axis
    k = axis - 1
    out[..., k, k] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = s
    out[..., j, i] = -s
    return out


def geometry_batch(
    observations: Sequence[Observation], mounting: HgaMounting, alpha_x_rad: float = ALPHA_X_RAD
) -> MeasurementGeometry:
    """Vectorised :func:`geometry` over n observations: xi0 (n, 3), A (n, 3, 9)."""
    if len(observations) == 0:
        return MeasurementGeometry(np.zeros((0, 3)), np.zeros((0, 3, N_GEOMETRIC)))
    return geometry_from_columns(observation_columns(observations), mounting, alpha_x_rad)


def observation_columns(observations: Sequence[Observation]) -> FloatArray:
    """The angles of n observations as columns (n, 9): boom and dish (backlash-corrected),
    pitch, yaw, roll, beta_s, then the Earth unit vector in A."""
    return np.array(
        [
            (o.boom_corrected_rad, o.dish_corrected_rad, o.pitch_rad, o.yaw_rad, o.roll_rad, o.beta_s_rad,
             *o.earth_unit_a)
            for o in observations
        ]
    )


def geometry_from_columns(
    columns: FloatArray, mounting: HgaMounting, alpha_x_rad: float = ALPHA_X_RAD
) -> MeasurementGeometry:
    """:func:`geometry_batch` from :func:`observation_columns` (callers that vary an
    angle, e.g. the backlash correction, change the columns instead of the records)."""
    boom, dish, pitch, yaw, roll, beta_s = columns[:, :6].T
    earth = columns[:, 6:9]
    t10 = _rot_batch(roll, 3) @ _rot_batch(yaw, 2) @ _rot_batch(pitch, 1) @ rot(alpha_x_rad, 3)
    t21 = rot(mounting.clock_alpha_rad, 3) @ rot(-alpha_x_rad, 3)
    t32 = rot(mounting.cone_beta_rad - np.pi / 2.0, 2)
    t54 = _rot_batch(dish, 2)
    t53 = t54 @ _rot_batch(boom, 1)
    t52 = t53 @ t32
    t51 = t52 @ t21
    xi0 = np.einsum("nij,nj->ni", t51 @ t10, earth)
    l1, l2, l3, l4, l5 = error_vector_matrices_batch(beta_s, alpha_x_rad)
    m_matrix = t51 @ l1 + t52 @ l2 + t53 @ l3 + t54 @ l4 + l5
    return MeasurementGeometry(xi0=xi0, xi_jacobian=_skew_cross(xi0) @ m_matrix)


def _direction(z_si: FloatArray, geom: MeasurementGeometry) -> FloatArray:
    """xi(z) = xi0 + A z[0:9] (unnormalised), shape (..., 3)."""
    return geom.xi0 + geom.xi_jacobian @ z_si[:N_GEOMETRIC]


def _cone_angle(xi: FloatArray) -> FloatArray:
    """theta = atan2(|xi_xy|, xi_z) (Eq. 5)."""
    return np.arctan2(np.hypot(xi[..., 0], xi[..., 1]), xi[..., 2])


def cone_angle_from_geometry(z: ArrayLike, geom: MeasurementGeometry) -> FloatArray:
    """The modelled cone angle theta(z) of the Earth off the boresight, radians."""
    return _cone_angle(_direction(_check_z(z), geom))


def signal_from_geometry(z: ArrayLike, geom: MeasurementGeometry) -> FloatArray:
    """Expected signal z11 + relative gain(theta(z), z10), dBm; shape () or (n,)."""
    z_si = _check_z(z)
    theta = _cone_angle(_direction(z_si, geom))
    signal: FloatArray = z_si[Z11] + relative_gain_db(theta, z_si[Z10])
    return signal


def jacobian_from_geometry(z: ArrayLike, geom: MeasurementGeometry) -> FloatArray:
    """Analytic dS/dz of Eq. (13) at z; shape (11,) or (n, 11)."""
    z_si = _check_z(z)
    xi = _direction(z_si, geom)
    x, y, zc = xi[..., 0], xi[..., 1], xi[..., 2]
    rho_sq = x * x + y * y
    r_sq = rho_sq + zc * zc
    theta = np.arctan2(np.sqrt(rho_sq), zc)
    k2 = z_si[Z10]
    scale = gain_slope_over_sin_theta(theta, k2) / (r_sq * np.sqrt(r_sq))
    d_signal_d_xi = scale[..., None] * np.stack((zc * x, zc * y, -rho_sq), axis=-1)
    out = np.empty(xi.shape[:-1] + (N_PARAMS,))
    out[..., :N_GEOMETRIC] = np.einsum("...i,...ij->...j", d_signal_d_xi, geom.xi_jacobian)
    out[..., Z10] = gain_k2_sensitivity_db_rad(theta, k2)
    out[..., Z11] = 1.0
    return out


def signal_and_jacobian(z_si: FloatArray, geom: MeasurementGeometry) -> tuple[float, FloatArray]:
    """Scalar fast path for ONE sample: (S(z), dS/dz (11,)) in a single pass.

    The same model as :func:`signal_from_geometry` and
    :func:`jacobian_from_geometry` (tests hold them equal to 1e-12), written
    with the math module for the sequential filter's inner loop.  ``z_si`` must
    already be a float (11,) array; ``geom`` a single-sample geometry.
    """
    xi = geom.xi0 + geom.xi_jacobian @ z_si[:N_GEOMETRIC]
    x, y, zc = float(xi[0]), float(xi[1]), float(xi[2])
    rho_sq = x * x + y * y
    r_sq = rho_sq + zc * zc
    theta = math.atan2(math.sqrt(rho_sq), zc)
    gain_db, slope_over_sin, k2_sensitivity = gain_terms(theta, float(z_si[Z10]))
    scale = slope_over_sin / (r_sq * math.sqrt(r_sq))
    out = np.empty(N_PARAMS)
    out[:N_GEOMETRIC] = np.array((scale * zc * x, scale * zc * y, -scale * rho_sq)) @ geom.xi_jacobian
    out[Z10] = k2_sensitivity
    out[Z11] = 1.0
    return float(z_si[Z11]) + gain_db, out


def expected_signal_dbm(
    z: ArrayLike, obs: Observation, mounting: HgaMounting, alpha_x_rad: float = ALPHA_X_RAD
) -> float:
    """S(z_i, T_5j; t) of Section III for one observation, dBm.

    Builds the Table 1 chain from the telemetered angles (+ backlash
    corrections), xi from Eq. (6) and theta from Eq. (5), and evaluates
    z11 + 10 log10 sinc^2(z10 theta) (Eqs. 1-2).
    """
    return float(signal_from_geometry(z, geometry(obs, mounting, alpha_x_rad)))


def jacobian(
    z: ArrayLike, obs: Observation, mounting: HgaMounting, alpha_x_rad: float = ALPHA_X_RAD
) -> FloatArray:
    """dS/dz (11,) of Eq. (13) for one observation, evaluated at z."""
    return jacobian_from_geometry(z, geometry(obs, mounting, alpha_x_rad))


def expected_signal_dbm_batch(
    z: ArrayLike, observations: Sequence[Observation], mounting: HgaMounting, alpha_x_rad: float = ALPHA_X_RAD
) -> FloatArray:
    """Vectorised :func:`expected_signal_dbm` over n observations -> (n,)."""
    return signal_from_geometry(z, geometry_batch(observations, mounting, alpha_x_rad))


def jacobian_batch(
    z: ArrayLike, observations: Sequence[Observation], mounting: HgaMounting, alpha_x_rad: float = ALPHA_X_RAD
) -> FloatArray:
    """Vectorised :func:`jacobian` over n observations -> (n, 11)."""
    return jacobian_from_geometry(z, geometry_batch(observations, mounting, alpha_x_rad))


def signal_map_dbm(z: ArrayLike, mounting: HgaMounting, earth_unit_a: ArrayLike, beta_s_rad: float,
                   boom_rad: ArrayLike, dish_rad: ArrayLike) -> FloatArray:
    """The signal z predicts (Eqs. 1-2 through Eqs. 7-11) at telemetered angles, attitude at its null, dBm.

    ``boom_rad`` and ``dish_rad`` broadcast together (a mesh gives a map over
    the gimbal plane: what the report draws an acquisition search over).
    """
    boom, dish = np.broadcast_arrays(np.asarray(boom_rad, dtype=float), np.asarray(dish_rad, dtype=float))
    # Observation checks that there are three components.
    earth = cast("tuple[float, float, float]", tuple(float(v) for v in np.asarray(earth_unit_a, dtype=float)))
    observations = [Observation(0.0, 0.0, float(b), float(d), 0.0, 0.0, 0.0, earth, float(beta_s_rad))
                    for b, d in zip(boom.ravel(), dish.ravel(), strict=True)]
    flat = signal_from_geometry(z, geometry_batch(observations, mounting))
    return np.asarray(flat, dtype=float).reshape(boom.shape)


def pot_frame_angle(readings_rad: Sequence[float], targets_rad: Sequence[float]) -> float | None:
    """The pot-frame angle (shaft minus pot null) of an axis at rest, from its fine-pot readings
    and its commanded target, or None without one finite target in the window.

    The fine pot telemeters the pot-frame angle rounded to 0.04 deg (Section II).  At rest the
    axis sits at its target's phase of that grid: in Position Mode the servo drives the shaft
    until the analog pot reads the target on the 0.125 deg grid, and the initial box's
    Incremental steps move it whole 0.04 deg steps from such a target, the four extra steps at
    each reversal taking up the 0.16 deg internal backlash (Section IV, Fig. 5).  So the
    reading's rounding is the rounding of the target, which the ground knows from the target it
    commanded (the telemetry's ``target_rad``): the pot-frame angle is the reading minus it.
    That leaves no pot resolution error for z7 and z9 to absorb (Section III's "telemetry data
    resolution error").
    """
    targets = {float(t) for t in targets_rad}
    if len(targets) != 1 or not readings_rad:
        return None
    target = targets.pop()
    if not math.isfinite(target):
        return None
    rounding = quantise(target, FINE_POT_RESOLUTION_RAD) - target
    return float(np.mean(np.asarray(readings_rad, dtype=float))) - rounding


def screen_sample(
    sample: AgcRecord,
    expected_boresight_dbm: float,
    noise_sigma_db: float,
    k_sigma: float = 5.0,
) -> AgcRecord:
    """The ground's first check of an incoming sample: the sample, flagged if unusable.

    A sample already invalid keeps its reason.  Otherwise it becomes invalid
    with reason ``"not finite"`` (NaN/inf) or ``"above boresight level"`` (more
    than ``k_sigma`` noise sigmas, plus half a quantisation step, above the
    expected boresight level: no pointing gives more than the boresight gain).

    Args:
        sample: the sample as received.
        expected_boresight_dbm: predicted level with the boresight on Earth
            (``math.inf``: no level check, only finiteness).
        noise_sigma_db: 1-sigma noise of one sample.
        k_sigma: how many sigmas above the boresight level are tolerated.

    Raises:
        MeasurementError: the expected level or the tolerance is not usable.
    """
    sigma = noise_sigma_db
    level_ok = math.isfinite(expected_boresight_dbm) or expected_boresight_dbm == math.inf
    if not (level_ok and math.isfinite(sigma) and sigma >= 0.0 and k_sigma >= 0.0):
        raise MeasurementError(
            f"screen_sample: expected_boresight_dbm={expected_boresight_dbm!r}, "
            f"noise_sigma_db={sigma!r}, k_sigma={k_sigma!r} must be finite (the level may be +inf) and >= 0"
        )
    if not sample.valid:
        return sample
    if not math.isfinite(sample.signal_dbm):
        return replace(sample, valid=False, invalid_reason="not finite")
    if sample.signal_dbm > expected_boresight_dbm + k_sigma * sigma + 0.5 * sample.quantisation_step_db:
        return replace(sample, valid=False, invalid_reason="above boresight level")
    return sample
