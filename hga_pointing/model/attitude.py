"""Attitude-control limit cycle and celestial-sensor telemetry (memo Sections II, V; Table 1, Table 4).

:class:`LimitCycle` moves one axis (pitch, yaw or roll) inside the +-0.25 deg deadband
(:data:`~hga_pointing.constants.LIMIT_CYCLE_DEADBAND_RAD`) under a constant disturbance ``a``, exactly
(parabolas between minimum-impulse firings that set the rate to ``-+ w_f``; ``|phi|`` exceeds the deadband
by at most :data:`OVERSHOOT_BOUND_RAD`).  :func:`limit_cycle_period_s`, with D the deadband half-width:
``a = 0``: ``T = 4 D / w_f``; two-sided (``w_f^2 > 4 |a| D``):
``T = (w_f - sqrt(w_f^2 - 4|a|D)) / |a| + (sqrt(w_f^2 + 4|a|D) - w_f) / |a|``; one-sided
(``w_f^2 <= 4 |a| D``): ``T = 2 w_f / |a|``.  :class:`AttitudeControl` holds the three and the sensor telemetry
(Section II, Eq. 7): true angle minus the null offsets (:func:`null_offsets_rad`, with Eq. (7)'s Canopus
coupling for roll), quantised; the limit cycle runs about the sensor null.  Initial phases are drawn
from the caller's Generator (order: pitch, yaw, roll).

Design notes: docs/design.md, "model/attitude.py: the limit cycle and sensor telemetry".
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hga_pointing.constants import (
    PITCH_YAW_TELEMETRY_RESOLUTION_RAD,
    ROLL_TELEMETRY_RESOLUTION_RAD,
)
from hga_pointing.errors import ConfigError, HgaError
from hga_pointing.model.error_model import N_GEOMETRIC, error_vector_matrices

ATTITUDE_AXES: tuple[str, ...] = ("pitch", "yaw", "roll")
"""The three attitude axes, in the order of e1's components (Eq. 7)."""

TELEMETRY_RESOLUTION_RAD: dict[str, float] = {
    "pitch": PITCH_YAW_TELEMETRY_RESOLUTION_RAD,
    "yaw": PITCH_YAW_TELEMETRY_RESOLUTION_RAD,
    "roll": ROLL_TELEMETRY_RESOLUTION_RAD,
}
"""Celestial-sensor telemetry quantum per axis (Section II)."""

OVERSHOOT_BOUND_RAD = 1.0e-12
"""|phi| <= deadband + this, always (floating-point rounding only)."""

_MAX_FIRINGS_PER_ADVANCE = 10_000_000
"""Guard against a runaway loop (a one-sided cycle with absurd parameters)."""


@dataclass(frozen=True)
class LimitCycleConfig:
    """Parameters of one axis's limit cycle.  No defaults: their one source is
    config/models.yaml (``limit_cycle``); :attr:`WorldConfig.limit_cycle_configs
    <hga_pointing.sim.world.WorldConfig.limit_cycle_configs>` builds these from it.

    Attributes:
        deadband_rad: deadband half-width D (memo: 0.25 deg).
        disturbance_accel_rad_per_s2: constant disturbance a (either sign).
        rate_after_firing_rad_per_s: rate magnitude w_f set by a firing (> 0).
    """

    deadband_rad: float
    disturbance_accel_rad_per_s2: float
    rate_after_firing_rad_per_s: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.deadband_rad) and self.deadband_rad > 0.0):
            raise ConfigError(f"LimitCycleConfig.deadband_rad must be > 0, got {self.deadband_rad!r}")
        if not math.isfinite(self.disturbance_accel_rad_per_s2):
            raise ConfigError(
                "LimitCycleConfig.disturbance_accel_rad_per_s2 must be finite, "
                f"got {self.disturbance_accel_rad_per_s2!r}"
            )
        if not (math.isfinite(self.rate_after_firing_rad_per_s) and self.rate_after_firing_rad_per_s > 0.0):
            raise ConfigError(
                f"LimitCycleConfig.rate_after_firing_rad_per_s must be > 0, got {self.rate_after_firing_rad_per_s!r}"
            )


def limit_cycle_period_s(config: LimitCycleConfig) -> float:
    """The analytic period of the limit cycle (see the module docstring)."""
    d = config.deadband_rad
    a = abs(config.disturbance_accel_rad_per_s2)
    w = config.rate_after_firing_rad_per_s
    if a == 0.0:
        return 4.0 * d / w
    disc = w * w - 4.0 * a * d
    if disc <= 0.0:
        return 2.0 * w / a
    # Written to avoid cancellation: (w - sqrt(w^2 - x)) = x / (w + sqrt(w^2 - x)).
    x = 4.0 * a * d
    against = x / (w + math.sqrt(disc)) / a
    along = x / (math.sqrt(w * w + x) + w) / a
    return against + along


def _smallest_positive_roots(half_a: float, b: float, c: float) -> list[float]:
    """Real roots > 0 of half_a t^2 + b t + c = 0 (numerically stable)."""
    if half_a == 0.0:
        if b == 0.0:
            return []
        root = -c / b
        return [root] if root > 0.0 else []
    disc = b * b - 4.0 * half_a * c
    if disc < 0.0:
        return []
    sq = math.sqrt(disc)
    q = -0.5 * (b + math.copysign(sq, b)) if b != 0.0 else -0.5 * sq
    roots = []
    if q != 0.0:
        roots.append(q / half_a)
        roots.append(c / q)
    else:
        roots.append(0.0)
    return sorted(r for r in roots if r > 0.0)


class LimitCycle:
    """One axis of the cold-gas bang-bang limit cycle, propagated exactly.

    Args:
        config: deadband, disturbance and rate after firing.
        rng: draws the initial phase (one uniform draw).
        start_time_s: sim time of the initial state.
    """

    def __init__(self, config: LimitCycleConfig, rng: np.random.Generator, start_time_s: float = 0.0) -> None:
        if not math.isfinite(start_time_s):
            raise ConfigError(f"LimitCycle: start_time_s must be finite, got {start_time_s!r}")
        self._config = config
        self._period_s = limit_cycle_period_s(config)
        phase_s = float(rng.uniform(0.0, self._period_s))
        # Start just after a firing at +D, settle onto the cycle with two
        # firings, then run on by the random phase; finally shift the clock.
        self._time_s = 0.0
        self._seg_time_s = 0.0
        self._seg_angle_rad = config.deadband_rad
        self._seg_rate_rad_per_s = -config.rate_after_firing_rad_per_s
        self._firings = 0
        self._last_firing_time_s: float | None = None
        self._next_firing_s, self._next_edge = self._next_firing()
        self.advance_to(self._next_firing_s)
        self.advance_to(self._next_firing_s)
        self.advance_to(self._time_s + phase_s)
        shift = float(start_time_s) - self._time_s
        self._time_s += shift
        self._seg_time_s += shift
        self._next_firing_s += shift
        self._firings = 0
        self._last_firing_time_s = None

    @property
    def config(self) -> LimitCycleConfig:
        """The parameters."""
        return self._config

    @property
    def period_s(self) -> float:
        """Analytic period (:func:`limit_cycle_period_s`)."""
        return self._period_s

    @property
    def time_s(self) -> float:
        """Current sim time."""
        return self._time_s

    @property
    def angle_rad(self) -> float:
        """True limit-cycle angle now."""
        tau = self._time_s - self._seg_time_s
        a = self._config.disturbance_accel_rad_per_s2
        return self._seg_angle_rad + self._seg_rate_rad_per_s * tau + 0.5 * a * tau * tau

    @property
    def rate_rad_per_s(self) -> float:
        """True angular rate now."""
        tau = self._time_s - self._seg_time_s
        return self._seg_rate_rad_per_s + self._config.disturbance_accel_rad_per_s2 * tau

    @property
    def firings(self) -> int:
        """Jet firings since start_time_s."""
        return self._firings

    @property
    def last_firing_time_s(self) -> float | None:
        """Time of the latest firing since start (None if none yet)."""
        return self._last_firing_time_s

    @property
    def next_firing_time_s(self) -> float:
        """Time of the next firing."""
        return self._next_firing_s

    def _next_firing(self) -> tuple[float, int]:
        """Time and edge (+1/-1) of the next outward crossing of an edge."""
        d = self._config.deadband_rad
        a = self._config.disturbance_accel_rad_per_s2
        w0 = self._seg_rate_rad_per_s
        best_tau = math.inf
        best_edge = 0
        for edge in (1, -1):
            for tau in _smallest_positive_roots(0.5 * a, w0, self._seg_angle_rad - edge * d):
                if (w0 + a * tau) * edge > 0.0:  # the first outward crossing of this edge
                    if tau < best_tau:
                        best_tau, best_edge = tau, edge
                    break
        if best_edge == 0:
            raise HgaError(f"LimitCycle: no future firing from angle {self._seg_angle_rad} rate {w0}")
        return self._seg_time_s + best_tau, best_edge

    def advance(self, dt_s: float) -> None:
        """Move the clock on by ``dt_s`` >= 0."""
        if not math.isfinite(dt_s) or dt_s < 0.0:
            raise HgaError(f"LimitCycle: advance dt_s must be finite and >= 0, got {dt_s!r}")
        self.advance_to(self._time_s + dt_s)

    def advance_to(self, t_s: float) -> None:
        """Move the clock to ``t_s``, firing the jets exactly at each edge on the way."""
        if not math.isfinite(t_s) or t_s < self._time_s:
            raise HgaError(f"LimitCycle: cannot advance to t={t_s!r} s from t={self._time_s} s")
        for _ in range(_MAX_FIRINGS_PER_ADVANCE):
            if t_s < self._next_firing_s:
                break
            self._fire()
        else:
            raise HgaError(f"LimitCycle: more than {_MAX_FIRINGS_PER_ADVANCE} firings in one advance")
        self._time_s = float(t_s)

    def _fire(self) -> None:
        edge = self._next_edge
        self._seg_time_s = self._next_firing_s
        self._seg_angle_rad = edge * self._config.deadband_rad
        self._seg_rate_rad_per_s = -edge * self._config.rate_after_firing_rad_per_s
        self._time_s = self._seg_time_s
        self._firings += 1
        self._last_firing_time_s = self._seg_time_s
        self._next_firing_s, self._next_edge = self._next_firing()


@dataclass(frozen=True)
class AttitudeAngles:
    """Pitch, yaw and roll limit-cycle angles (phi_p, phi_y, phi_r of Table 1), radians."""

    pitch_rad: float
    yaw_rad: float
    roll_rad: float

    def as_array(self) -> np.ndarray:
        """(pitch, yaw, roll) as an array."""
        return np.array([self.pitch_rad, self.yaw_rad, self.roll_rad])


def _quantise(value: float, step: float) -> float:
    return math.floor(value / step + 0.5) * step


def null_offsets_rad(z_si: ArrayLike, beta_s_rad: float) -> NDArray[np.float64]:
    """e1 of Eq. (7): the (pitch, yaw, roll) sensor null offsets for the true z."""
    z = np.asarray(z_si, dtype=np.float64)
    return error_vector_matrices(beta_s_rad)[0] @ z[:N_GEOMETRIC]


class AttitudeControl:
    """The three limit cycles and the celestial-sensor telemetry.

    Args:
        rng: draws each axis's initial phase, in the order pitch, yaw, roll.
        z_si: the true error parameters (SI; z1..z3 are the sensor nulls).
        configs: one :class:`LimitCycleConfig` per axis of :data:`ATTITUDE_AXES`.
        start_time_s: initial sim time.

    Raises:
        ConfigError: z_si is shorter than 9 or not finite, or an unknown axis
            appears in ``configs``.
    """

    def __init__(
        self,
        rng: np.random.Generator,
        z_si: ArrayLike,
        configs: Mapping[str, LimitCycleConfig],
        start_time_s: float = 0.0,
    ) -> None:
        z = np.asarray(z_si, dtype=float)
        if z.ndim != 1 or z.size < N_GEOMETRIC or not np.all(np.isfinite(z[:N_GEOMETRIC])):
            raise ConfigError(f"AttitudeControl: z_si must be a finite vector of >= {N_GEOMETRIC} values, got {z!r}")
        configs = dict(configs)
        if set(configs) != set(ATTITUDE_AXES):
            raise ConfigError(f"AttitudeControl: configs must name exactly the axes {ATTITUDE_AXES}, "
                              f"got {sorted(configs)}")
        self._z = z.copy()
        self._axes = {
            name: LimitCycle(configs[name], rng, start_time_s) for name in ATTITUDE_AXES
        }

    @property
    def time_s(self) -> float:
        """Current sim time."""
        return self._axes["pitch"].time_s

    def axis(self, name: str) -> LimitCycle:
        """The limit cycle of ``name`` (pitch, yaw or roll)."""
        if name not in self._axes:
            raise HgaError(f"AttitudeControl: unknown axis {name!r}; expected one of {ATTITUDE_AXES}")
        return self._axes[name]

    @property
    def firings(self) -> int:
        """Jet firings on all axes since start."""
        return sum(cycle.firings for cycle in self._axes.values())

    def advance(self, dt_s: float) -> None:
        """Advance all axes by ``dt_s``."""
        self.advance_to(self.time_s + dt_s)

    def advance_to(self, t_s: float) -> None:
        """Advance all axes to ``t_s``."""
        for cycle in self._axes.values():
            cycle.advance_to(t_s)

    def limit_cycle_angles(self) -> AttitudeAngles:
        """The controlled (sensed) angles: the limit cycle about the sensor nulls."""
        return AttitudeAngles(*(self._axes[name].angle_rad for name in ATTITUDE_AXES))

    def true_attitude(self, beta_s_rad: float) -> AttitudeAngles:
        """Truth for the Table 1 chain: the limit cycle plus the sensor nulls.

        The control loop regulates what the sensors sense, so the deadband is
        centred on the sensor null: true = sensed + e1 (Eq. 7), and the
        telemetry (:meth:`attitude_telemetry`) is the sensed angle quantised.
        A ground that points with zero telemetered attitude therefore has the
        true attitude at e1, which is what the error model assumes.
        """
        offsets = null_offsets_rad(self._z, beta_s_rad)
        sensed = self.limit_cycle_angles().as_array()
        return AttitudeAngles(*(float(v) for v in sensed + offsets))

    def true_rates_rad_per_s(self) -> tuple[float, float, float]:
        """Truth: (pitch, yaw, roll) rates."""
        return (
            self._axes["pitch"].rate_rad_per_s,
            self._axes["yaw"].rate_rad_per_s,
            self._axes["roll"].rate_rad_per_s,
        )

    def attitude_telemetry(self, beta_s_rad: float) -> AttitudeAngles:
        """Telemetered attitude: true - e1 (Eq. 7), quantised 0.02/0.02/0.03 deg.

        Args:
            beta_s_rad: Canopus cone angle from orbit determination (Eq. 7).
        """
        true = self.true_attitude(beta_s_rad).as_array()
        offsets = null_offsets_rad(self._z, beta_s_rad)
        values = [
            _quantise(float(true[i] - offsets[i]), TELEMETRY_RESOLUTION_RAD[name])
            for i, name in enumerate(ATTITUDE_AXES)
        ]
        return AttitudeAngles(*values)


__all__ = [
    "ATTITUDE_AXES",
    "AttitudeAngles",
    "AttitudeControl",
    "LimitCycle",
    "LimitCycleConfig",
    "OVERSHOOT_BOUND_RAD",
    "TELEMETRY_RESOLUTION_RAD",
    "limit_cycle_period_s",
    "null_offsets_rad",
]
