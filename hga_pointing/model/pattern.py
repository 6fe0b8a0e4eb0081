"""The HGA main-lobe radiation pattern (memo Section II, Eqs. 1-2).

Eq. (1) models the gain at cone angle theta off the boresight as::

    G(theta) = k1 (sin(k2 theta) / theta)^2

and Eq. (2) the received signal strength as S = 10 log10 G.  The boresight
gain is G(0) = k1 k2^2, so the signal is the boresight level plus the
*relative* gain::

    S(theta) = S0 + 10 log10((sin(k2 theta) / (k2 theta))^2)

The estimator's z11 is that boresight level S0 in dBm (k1, the space loss and
the station gains are absorbed in it) and z10 is k2 in rad^-1 (Table 3).

The model is meant for the main lobe only (0 to -10 dB, Section II).  To stay
finite everywhere, the relative gain is clipped from below at
:data:`PATTERN_FLOOR_DB` (-60 dB); where it is clipped (at and around the
nulls, k2 theta = n pi) every derivative is zero.

The S band shares the dish, so its pattern is the X-band one scaled by
frequency (beamwidth proportional to wavelength: k2_S = k2_X f_S / f_X), about
a boresight slightly tilted from the X-band one (:class:`BandPattern`).

Pure numpy; all functions broadcast over arrays of theta and k2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hga_pointing.constants import S_BAND_HZ, X_BAND_HZ
from hga_pointing.errors import ConfigError

FloatArray = NDArray[np.float64]

PATTERN_FLOOR_DB = -60.0
"""Lowest relative gain returned, dB (not a memo number: a numerical floor).

Exactly at a null the model gain is -inf dB; clipping at -60 dB keeps every
value finite.  The main lobe used for calibration ends at -10 dB, far above.
"""

HALF_POWER_DB = 10.0 * math.log10(0.5)
"""Relative gain at the half-power (3 dB) point, 10 log10(1/2) = -3.0103 dB."""

DB_PER_LN_AMPLITUDE = 20.0 / math.log(10.0)
"""d(20 log10 a) / d(ln a) = 20 / ln 10 = 8.6859 dB."""

_SERIES_LIMIT = 0.1
"""Below |k2 theta| = 0.1 the slope kernel uses its Taylor series."""

_SIN_THETA_MIN = 1.0e-12
"""Within this sin(theta) of theta = pi (Earth behind the dish) the slope is set to 0."""


def _floor_power(floor_db: float) -> float:
    """The power ratio (sin u / u)^2 corresponding to ``floor_db``."""
    return float(10.0 ** (floor_db / 10.0))


def _sinc_amplitude(u: FloatArray) -> FloatArray:
    """sin(u) / u, exactly 1 at u = 0 (numpy's sinc is sin(pi x)/(pi x))."""
    return np.sinc(u / np.pi)


def _slope_kernel(u: FloatArray) -> FloatArray:
    """h(u) = (cot u - 1/u) / u, the kernel of every pattern derivative.

    d/du [20 log10(sin u / u)] = DB_PER_LN_AMPLITUDE * u * h(u).  h is even and
    smooth near 0, h(0) = -1/3; below |u| = 0.1 the Taylor series of cot u is
    used (truncation error < 1e-16 there), above it the closed form.
    """
    u2 = u * u
    series = -(1.0 / 3.0) - u2 * (
        1.0 / 45.0 + u2 * (2.0 / 945.0 + u2 * (1.0 / 4725.0 + u2 * (2.0 / 93555.0)))
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        closed = (u * np.cos(u) - np.sin(u)) / (u2 * np.sin(u))
    return np.where(np.abs(u) < _SERIES_LIMIT, series, closed)


def _above_floor(u: FloatArray, floor_db: float) -> NDArray[np.bool_]:
    """True where the relative gain is not clipped at the floor."""
    amplitude = _sinc_amplitude(u)
    return amplitude * amplitude > _floor_power(floor_db)


def relative_gain_db(
    theta_rad: ArrayLike, k2_per_rad: ArrayLike, floor_db: float = PATTERN_FLOOR_DB
) -> FloatArray:
    """Relative gain 10 log10((sin(k2 theta) / (k2 theta))^2), dB (Eqs. 1-2).

    Exactly 0 dB at theta = 0, even in theta, never above 0 dB, clipped from
    below at ``floor_db``.  Finite (no NaN, no warning) for every finite theta.

    Args:
        theta_rad: cone angle(s) off the boresight, radians.
        k2_per_rad: pattern constant k2 (z10), rad^-1; broadcasts with theta.
        floor_db: lowest value returned (default :data:`PATTERN_FLOOR_DB`).

    Returns:
        Relative gain in dB, the broadcast shape of the inputs (0-d for scalars).
    """
    u = np.asarray(k2_per_rad, dtype=float) * np.asarray(theta_rad, dtype=float)
    amplitude = _sinc_amplitude(u)
    power = np.maximum(amplitude * amplitude, _floor_power(floor_db))
    return 10.0 * np.log10(power)


def signal_dbm(
    theta_rad: ArrayLike,
    k2_per_rad: ArrayLike,
    level_dbm: ArrayLike,
    floor_db: float = PATTERN_FLOOR_DB,
) -> FloatArray:
    """Signal strength S(theta) = level + relative gain, dBm (Eq. 2).

    Args:
        theta_rad: cone angle off the boresight, radians.
        k2_per_rad: pattern constant k2 (z10), rad^-1.
        level_dbm: boresight signal level (z11; k1 is absorbed in it), dBm.
        floor_db: lower clip of the relative gain.
    """
    return np.asarray(level_dbm, dtype=float) + relative_gain_db(theta_rad, k2_per_rad, floor_db)


def gain_slope_db_per_rad(
    theta_rad: ArrayLike, k2_per_rad: ArrayLike, floor_db: float = PATTERN_FLOOR_DB
) -> FloatArray:
    """d(relative gain)/d(theta), dB/rad: 8.686 k2^2 theta h(k2 theta).

    Zero at theta = 0 (the peak) and wherever the gain is clipped at the floor.
    """
    k2 = np.asarray(k2_per_rad, dtype=float)
    theta = np.asarray(theta_rad, dtype=float)
    u = k2 * theta
    slope = DB_PER_LN_AMPLITUDE * k2 * k2 * theta * _slope_kernel(u)
    return np.where(_above_floor(u, floor_db), slope, 0.0)


def gain_k2_sensitivity_db_rad(
    theta_rad: ArrayLike, k2_per_rad: ArrayLike, floor_db: float = PATTERN_FLOOR_DB
) -> FloatArray:
    """d(relative gain)/d(k2), dB per rad^-1: 8.686 k2 theta^2 h(k2 theta).

    This is dS/dz10 of the observation equation; zero where clipped.
    """
    k2 = np.asarray(k2_per_rad, dtype=float)
    theta = np.asarray(theta_rad, dtype=float)
    u = k2 * theta
    sensitivity = DB_PER_LN_AMPLITUDE * k2 * theta * theta * _slope_kernel(u)
    return np.where(_above_floor(u, floor_db), sensitivity, 0.0)


def gain_slope_over_sin_theta(
    theta_rad: ArrayLike, k2_per_rad: ArrayLike, floor_db: float = PATTERN_FLOOR_DB
) -> FloatArray:
    """(d relative gain / d theta) / sin(theta), dB/rad: smooth through theta = 0.

    The Jacobian of S with respect to a direction vector carries 1/sin(theta)
    from d(theta); this product is finite there (limit -8.686 k2^2 / 3).  At
    theta = pi (sin theta = 0, where theta is not differentiable) it is 0.
    """
    k2 = np.asarray(k2_per_rad, dtype=float)
    theta = np.asarray(theta_rad, dtype=float)
    u = k2 * theta
    theta_over_sin = 1.0 / np.sinc(theta / np.pi)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ratio = DB_PER_LN_AMPLITUDE * k2 * k2 * _slope_kernel(u) * theta_over_sin
    near_antipode = (np.abs(theta) > 1.0) & (np.abs(np.sin(theta)) <= _SIN_THETA_MIN)
    usable = _above_floor(u, floor_db) & ~near_antipode
    return np.where(usable, ratio, 0.0)


def _slope_kernel_scalar(u: float) -> float:
    """Scalar (math-module) twin of :func:`_slope_kernel`."""
    u2 = u * u
    if abs(u) < _SERIES_LIMIT:
        return -(1.0 / 3.0) - u2 * (1.0 / 45.0 + u2 * (2.0 / 945.0 + u2 * (1.0 / 4725.0 + u2 * (2.0 / 93555.0))))
    return (u * math.cos(u) - math.sin(u)) / (u2 * math.sin(u))


def gain_terms(theta_rad: float, k2_per_rad: float, floor_db: float = PATTERN_FLOOR_DB) -> tuple[float, float, float]:
    """Scalar fast path: (relative gain dB, slope / sin(theta), d gain / d k2).

    The same numbers as :func:`relative_gain_db`,
    :func:`gain_slope_over_sin_theta` and :func:`gain_k2_sensitivity_db_rad`
    for one (theta, k2), computed with the math module: about 20 times faster
    than the array versions on a single sample, which is what the sequential
    Kalman update needs.
    """
    u = k2_per_rad * theta_rad
    amplitude = math.sin(u) / u if u != 0.0 else 1.0
    power = amplitude * amplitude
    floor_power = _floor_power(floor_db)
    if power <= floor_power:
        return 10.0 * math.log10(floor_power), 0.0, 0.0
    kernel = _slope_kernel_scalar(u)
    sin_theta = math.sin(theta_rad)
    if abs(theta_rad) > 1.0 and abs(sin_theta) <= _SIN_THETA_MIN:
        slope_over_sin = 0.0
    else:
        theta_over_sin = theta_rad / sin_theta if theta_rad != 0.0 else 1.0
        slope_over_sin = DB_PER_LN_AMPLITUDE * k2_per_rad * k2_per_rad * kernel * theta_over_sin
    k2_sensitivity = DB_PER_LN_AMPLITUDE * k2_per_rad * theta_rad * theta_rad * kernel
    return 10.0 * math.log10(power), slope_over_sin, k2_sensitivity


def main_lobe_angle_rad(relative_gain_target_db: float, k2_per_rad: float) -> float:
    """Cone angle on the main lobe where the relative gain equals a target, radians.

    Solves (sin u / u)^2 = 10^(g/10) for u in (0, pi) by bisection (sin u / u is
    monotone there), then theta = u / k2.

    Args:
        relative_gain_target_db: g < 0 dB, e.g. :data:`HALF_POWER_DB` or the
            -10 dB edge of the calibration region.
        k2_per_rad: pattern constant, > 0.

    Raises:
        ConfigError: if k2 is not positive and finite or the target is not < 0 dB.
    """
    if not (math.isfinite(k2_per_rad) and k2_per_rad > 0.0):
        raise ConfigError(f"main_lobe_angle_rad: k2_per_rad must be positive and finite, got {k2_per_rad!r}")
    if not (math.isfinite(relative_gain_target_db) and relative_gain_target_db < 0.0):
        raise ConfigError(
            f"main_lobe_angle_rad: relative_gain_target_db must be < 0 dB, got {relative_gain_target_db!r}"
        )
    amplitude_target = 10.0 ** (relative_gain_target_db / 20.0)
    lo, hi = 0.0, math.pi
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if math.sin(mid) / mid > amplitude_target:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 4.0 * math.ulp(hi):
            break
    return 0.5 * (lo + hi) / k2_per_rad


def half_power_half_width_rad(k2_per_rad: float) -> float:
    """Half-power (3 dB) half-beamwidth, radians: solves sinc^2(k2 theta) = 1/2.

    For Table 3's a priori k2 = 90.899 rad^-1 this is 0.877 deg; the memo
    rounds it to 0.9 deg (Section I).
    """
    return main_lobe_angle_rad(HALF_POWER_DB, k2_per_rad)


@dataclass(frozen=True)
class BandPattern:
    """The main-lobe pattern of one downlink band, with its boresight in frame G.

    The boresight is zeta tilted by two small angles, with the same
    frame-rotation convention as Table 1: it is the +z axis of the frame
    reached from G by Rot(offset_x, 1) then Rot(offset_y, 2), i.e. in G::

        b = (sin oy, -sin ox cos oy, cos ox cos oy)  ~  (oy, -ox, 1)

    X band (the calibrated one) has zero offsets; S band has its own.

    Attributes:
        name: ``"X"`` or ``"S"`` (free text, for reports).
        frequency_hz: carrier frequency.
        k2_per_rad: pattern constant of this band, rad^-1.
        offset_x_rad: tilt of this band's boresight about G's x axis.
        offset_y_rad: tilt of this band's boresight about the tilted y axis.
    """

    name: str
    frequency_hz: float
    k2_per_rad: float
    offset_x_rad: float = 0.0
    offset_y_rad: float = 0.0

    def __post_init__(self) -> None:
        """Validate: positive finite frequency and k2, finite offsets."""
        if not (math.isfinite(self.frequency_hz) and self.frequency_hz > 0.0):
            raise ConfigError(f"BandPattern {self.name}: frequency_hz must be positive, got {self.frequency_hz!r}")
        if not (math.isfinite(self.k2_per_rad) and self.k2_per_rad > 0.0):
            raise ConfigError(f"BandPattern {self.name}: k2_per_rad must be positive, got {self.k2_per_rad!r}")
        for field_name in ("offset_x_rad", "offset_y_rad"):
            value = getattr(self, field_name)
            if not math.isfinite(value):
                raise ConfigError(f"BandPattern {self.name}: {field_name} must be finite, got {value!r}")

    @classmethod
    def x_band(cls, k2_per_rad: float) -> BandPattern:
        """The X-band pattern: k2 = z10 directly, boresight = zeta."""
        return cls("X", X_BAND_HZ, k2_per_rad)

    @classmethod
    def s_band(cls, k2_x_per_rad: float, offset_x_rad: float = 0.0, offset_y_rad: float = 0.0) -> BandPattern:
        """The S-band pattern: k2 scaled by S_BAND_HZ / X_BAND_HZ, tilted boresight."""
        return cls("S", S_BAND_HZ, k2_x_per_rad * S_BAND_HZ / X_BAND_HZ, offset_x_rad, offset_y_rad)

    def boresight_g(self) -> FloatArray:
        """This band's boresight unit vector in frame G."""
        cx, sx = math.cos(self.offset_x_rad), math.sin(self.offset_x_rad)
        cy, sy = math.cos(self.offset_y_rad), math.sin(self.offset_y_rad)
        return np.array([sy, -sx * cy, cx * cy])

    def cone_angle_rad(self, direction_g: ArrayLike) -> FloatArray:
        """Cone angle of G-frame direction(s) from this band's boresight, radians."""
        return band_cone_angle_rad(direction_g, self)

    def half_power_half_width_rad(self) -> float:
        """This band's 3 dB half-beamwidth, radians."""
        return half_power_half_width_rad(self.k2_per_rad)

    def relative_gain_db(self, theta_rad: ArrayLike) -> FloatArray:
        """Relative gain of this band at cone angle(s) theta from its boresight."""
        return relative_gain_db(theta_rad, self.k2_per_rad)

    def signal_dbm(self, direction_g: ArrayLike, level_dbm: ArrayLike) -> FloatArray:
        """Signal for an Earth direction in G, given this band's boresight level."""
        return signal_dbm(self.cone_angle_rad(direction_g), self.k2_per_rad, level_dbm)


def band_cone_angle_rad(direction_g: ArrayLike, band: BandPattern) -> FloatArray:
    """Angle between G-frame direction(s) (..., 3) and a band's boresight, radians.

    atan2(|b x d|, b . d): accurate near 0 and pi; the direction need not be
    normalised.
    """
    direction = np.asarray(direction_g, dtype=float)
    b = band.boresight_g()
    d0, d1, d2 = direction[..., 0], direction[..., 1], direction[..., 2]
    # |b x d| written out: np.cross is slow for single vectors.
    c0 = b[1] * d2 - b[2] * d1
    c1 = b[2] * d0 - b[0] * d2
    c2 = b[0] * d1 - b[1] * d0
    angle: FloatArray = np.arctan2(np.sqrt(c0 * c0 + c1 * c1 + c2 * c2), b[0] * d0 + b[1] * d1 + b[2] * d2)
    return angle
