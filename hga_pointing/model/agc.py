"""DSS-14 AGC receiver emulation (memo Sections II, III, IV; Fig. 8 text).

:class:`AgcReceiver` (and :func:`simulate_agc`) turns the **true instantaneous received carrier level**
in dBm, supplied by the caller at the internal step :attr:`AgcConfig.step_s` (``agc.step_s`` in
config/models.yaml), into
:class:`AgcSample`: pure delay -> second-order underdamped filter (the lag and overshoot of Section IV)
-> 5-s average of the AGC voltage -> white noise (0.172 dB) -> voltage-to-dB scale factor (Section II)
-> quantiser; a sample below :attr:`AgcConfig.threshold_dbm` is invalid, reason ``"out of lock"``.
:func:`transient_metrics` measures the lag and overshoot of a configuration.  Sample k averages
``(t0 + 5k, t0 + 5(k+1)]`` and is stamped at the end of its window, in station receive time (a caller
with spacecraft event times adds the one-way light time).  Randomness: one ``rng.standard_normal()``
per emitted sample, in time order.

Design notes: docs/design.md, "model/agc.py: the AGC receiver".
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from hga_pointing.errors import ConfigError, HgaError, MeasurementError

BANDS: tuple[str, ...] = ("X", "S")
"""The two downlink bands."""

LOCK_FLOOR_BELOW_THRESHOLD_DB = 30.0
"""-inf (or very low) input levels are clamped to threshold - 30 dB before filtering."""

_GRID_TOL = 1.0e-9
"""Relative tolerance for 'is an integer multiple of the step'."""


@dataclass(frozen=True)
class AgcConfig:
    """Parameters of the AGC receiver model.  No defaults: their one source is
    config/models.yaml (sections ``agc`` and ``measurement_noise``), read by
    :func:`hga_pointing.config.load_models`; :attr:`WorldConfig.agc_config
    <hga_pointing.sim.world.WorldConfig.agc_config>` builds this from it.

    Attributes:
        step_s: internal step at which the true level is sampled.
        averaging_s: averaging window (memo: 5 s); a multiple of ``step_s``.
        delay_s: pure delay of the AGC electronics; a multiple of ``step_s``.
        damping_ratio: zeta of the second-order filter, in (0, 1) (underdamped).
        overshoot_duration_s: pi / w_d, the length of the first overshoot lobe.
        antenna_noise_db: antenna noise 1-sigma (memo: 0.14 dB for 35 K).
        pattern_residual_db: pattern-model residual 1-sigma (memo: 0.1 dB).
        scale_factor_ratio: ground scale factor / true scale factor (1.0 = exact).
        scale_reference_dbm: level at which the scale-factor error has no effect.
        quantisation_step_db: output quantum (0 = none).
        threshold_dbm: receiver lock threshold.
    """

    step_s: float
    averaging_s: float
    delay_s: float
    damping_ratio: float
    overshoot_duration_s: float
    antenna_noise_db: float
    pattern_residual_db: float
    scale_factor_ratio: float
    scale_reference_dbm: float
    quantisation_step_db: float
    threshold_dbm: float

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ConfigError(f"AgcConfig.{name} must be finite, got {value!r}")
        for name in ("step_s", "averaging_s", "overshoot_duration_s", "scale_factor_ratio"):
            if getattr(self, name) <= 0.0:
                raise ConfigError(f"AgcConfig.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("delay_s", "antenna_noise_db", "pattern_residual_db", "quantisation_step_db"):
            if getattr(self, name) < 0.0:
                raise ConfigError(f"AgcConfig.{name} must be >= 0, got {getattr(self, name)!r}")
        if not 0.0 < self.damping_ratio < 1.0:
            raise ConfigError(f"AgcConfig.damping_ratio must be in (0, 1) (underdamped), got {self.damping_ratio!r}")
        _steps_in(self.averaging_s, self.step_s, "averaging_s")
        _steps_in(self.delay_s, self.step_s, "delay_s")
        if _steps_in(self.averaging_s, self.step_s, "averaging_s") < 1:
            raise ConfigError("AgcConfig.averaging_s must hold at least one step")

    @property
    def noise_sigma_db(self) -> float:
        """1-sigma white noise of a 5-s sample: hypot(antenna, pattern residual)."""
        return math.hypot(self.antenna_noise_db, self.pattern_residual_db)

    @property
    def natural_frequency_rad_per_s(self) -> float:
        """w_n of the filter, from the overshoot duration: w_d = pi / T_o."""
        damped = math.pi / self.overshoot_duration_s
        return damped / math.sqrt(1.0 - self.damping_ratio**2)

    @property
    def samples_per_window(self) -> int:
        """Internal steps per averaging window."""
        return _steps_in(self.averaging_s, self.step_s, "averaging_s")

    @property
    def delay_steps(self) -> int:
        """Internal steps of pure delay."""
        return _steps_in(self.delay_s, self.step_s, "delay_s")


def _steps_in(duration_s: float, step_s: float, name: str) -> int:
    ratio = duration_s / step_s
    count = round(ratio)
    if abs(ratio - count) > _GRID_TOL * max(1.0, ratio):
        raise ConfigError(f"AgcConfig.{name} = {duration_s} s is not a multiple of step_s = {step_s} s")
    return int(count)


@dataclass(frozen=True)
class AgcSample:
    """What the receiver measured over one 5-s window, before the station numbers it
    and sends it as an :class:`~hga_pointing.records.AgcRecord` (a receiver restarts
    after a truth gap; the station's numbering goes on).

    Attributes:
        time_s: end of the averaging window (station receive time).
        band: ``"X"`` or ``"S"``.
        signal_dbm: averaged, noisy, scaled and quantised level.
        quantisation_step_db: quantum of ``signal_dbm`` (0 = none).
        valid: False if the sample must not be used.
        reason: why it is invalid (empty when valid).
    """

    time_s: float
    band: str
    signal_dbm: float
    quantisation_step_db: float
    valid: bool = True
    reason: str = ""


@dataclass(frozen=True)
class TransientMetrics:
    """Step-response figures of the receiver (Section IV).

    Attributes:
        lag_s: input step -> 50 % of the averaged response (electronics 50 %
            time plus half the averaging window).
        overshoot_s: how long the electronics' response stays above its final value.
        overshoot_fraction: peak overshoot as a fraction of the step.
        settling_s: input step -> the electronics stay within 1 % of the step.
    """

    lag_s: float
    overshoot_s: float
    overshoot_fraction: float
    settling_s: float


def second_order_step_response(config: AgcConfig, times_s: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit-step response of delay + second-order filter at ``times_s`` after the step (analytic)."""
    zeta = config.damping_ratio
    wn = config.natural_frequency_rad_per_s
    wd = wn * math.sqrt(1.0 - zeta * zeta)
    tau = np.clip(np.asarray(times_s, dtype=float) - config.delay_s, 0.0, None)
    phi = math.acos(zeta)
    response = 1.0 - np.exp(-zeta * wn * tau) * np.sin(wd * tau + phi) / math.sqrt(1.0 - zeta * zeta)
    return np.where(tau > 0.0, response, 0.0)


def transient_metrics(config: AgcConfig) -> TransientMetrics:
    """Lag, overshoot duration and size, settling time for ``config`` (analytic, fine grid)."""
    zeta = config.damping_ratio
    wn = config.natural_frequency_rad_per_s
    wd = wn * math.sqrt(1.0 - zeta * zeta)
    t = np.linspace(0.0, config.delay_s + 20.0 / (zeta * wn), 200_001)
    y = second_order_step_response(config, t)
    half_time = float(t[np.argmax(y >= 0.5)])
    outside = np.nonzero(np.abs(y - 1.0) > 0.01)[0]
    settling = float(t[outside[-1] + 1]) if outside.size and outside[-1] + 1 < t.size else float(t[-1])
    return TransientMetrics(
        lag_s=half_time + 0.5 * config.averaging_s,
        overshoot_s=math.pi / wd,
        overshoot_fraction=math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta)),
        settling_s=settling,
    )


def ramp_lag_s(config: AgcConfig) -> float:
    """How late the receiver's samples report a level that changes at a constant rate, s.

    A slowly drifting level (the attitude limit cycle moves the pointing at a steady rate,
    Section II) comes out of the receiver late by a fixed time: a 5-s sample reports the level
    this long before the centre of its window.  That is the pure delay plus the second-order
    electronics' ramp lag, 2 zeta / wn.  Computed on the receiver's own discrete model
    (:func:`_discretise`, the level held over each internal step), so it is the lag of
    :class:`AgcReceiver` itself.
    """
    phi, gamma = _discretise(config)
    step = config.step_s
    delay = config.delay_steps
    n = int(math.ceil(40.0 / (config.damping_ratio * config.natural_frequency_rad_per_s) / step)) + delay + 1
    state = np.array([0.0, 0.0])
    for k in range(n):
        state = phi @ state + gamma * max(k - delay, 0) * step
    # The output at the end of step n reports the level at n * step - lag_out; the window's
    # samples are the outputs at its steps' ends, half a step after the steps' centres.
    return n * step - float(state[0]) - 0.5 * step


def _discretise(config: AgcConfig) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Exact zero-order-hold discretisation of y'' + 2 zeta wn y' + wn^2 y = wn^2 u."""
    zeta = config.damping_ratio
    wn = config.natural_frequency_rad_per_s
    augmented = np.zeros((3, 3))
    augmented[0, 1] = 1.0
    augmented[1, 0] = -wn * wn
    augmented[1, 1] = -2.0 * zeta * wn
    augmented[1, 2] = wn * wn
    exp_m = scipy.linalg.expm(augmented * config.step_s)
    return exp_m[:2, :2], exp_m[:2, 2]


class AgcReceiver:
    """A stateful AGC receiver for one band.

    Args:
        band: ``"X"`` or ``"S"``.
        rng: the noise source (one standard normal per sample).
        config: model parameters.
        start_time_s: sim time at which sampling starts (window alignment).
        record_trace: keep the filter output at every internal step
            (:attr:`trace`), for tests and plots.

    Raises:
        ConfigError: unknown band or non-finite start time.
    """

    def __init__(
        self,
        band: str,
        rng: np.random.Generator,
        config: AgcConfig,
        start_time_s: float = 0.0,
        record_trace: bool = False,
    ) -> None:
        if band not in BANDS:
            raise ConfigError(f"AgcReceiver: unknown band {band!r}; expected one of {BANDS}")
        if not math.isfinite(start_time_s):
            raise ConfigError(f"AgcReceiver: start_time_s must be finite, got {start_time_s!r}")
        self._band = band
        self._rng = rng
        self._config = config
        self._phi, self._gamma = _discretise(self._config)
        self._start_time_s = float(start_time_s)
        self._steps_done = 0
        self._state: NDArray[np.float64] | None = None
        self._delay_line: deque[float] = deque()
        self._window_sum = 0.0
        self._window_count = 0
        self._record = record_trace
        self._trace_t: list[float] = []
        self._trace_y: list[float] = []
        self._last_sample: AgcSample | None = None

    @property
    def band(self) -> str:
        """``"X"`` or ``"S"``."""
        return self._band

    @property
    def config(self) -> AgcConfig:
        """The model parameters."""
        return self._config

    @property
    def time_s(self) -> float:
        """Time up to which the input has been processed (on the internal step grid)."""
        return self._start_time_s + self._steps_done * self._config.step_s

    @property
    def filtered_dbm(self) -> float:
        """Truth: current noise-free receiver output (NaN before the first input)."""
        return float("nan") if self._state is None else float(self._state[0])

    @property
    def last_sample(self) -> AgcSample | None:
        """The most recent sample emitted."""
        return self._last_sample

    @property
    def trace(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(times, filter outputs) at each internal step end, if ``record_trace``."""
        return np.array(self._trace_t), np.array(self._trace_y)

    def _clean_input(self, level_dbm: float) -> float:
        if math.isnan(level_dbm) or level_dbm == math.inf:
            raise MeasurementError(f"AgcReceiver({self._band}): true input level {level_dbm!r} dBm is not usable")
        return max(level_dbm, self._config.threshold_dbm - LOCK_FLOOR_BELOW_THRESHOLD_DB)

    def step(self, level_dbm: float) -> AgcSample | None:
        """Process one internal step with the true level held at ``level_dbm``.

        Returns:
            The sample completed at the end of this step, if any.

        Raises:
            MeasurementError: the level is NaN or +inf.
        """
        level = self._clean_input(float(level_dbm))
        if self._state is None:
            self._state = np.array([level, 0.0])
            self._delay_line.extend([level] * self._config.delay_steps)
        self._delay_line.append(level)
        delayed = self._delay_line.popleft()
        self._state = self._phi @ self._state + self._gamma * delayed
        self._steps_done += 1
        output = float(self._state[0])
        if self._record:
            self._trace_t.append(self.time_s)
            self._trace_y.append(output)
        self._window_sum += output
        self._window_count += 1
        if self._window_count < self._config.samples_per_window:
            return None
        mean = self._window_sum / self._window_count
        self._window_sum = 0.0
        self._window_count = 0
        self._last_sample = self._make_sample(mean)
        return self._last_sample

    def _make_sample(self, mean_dbm: float) -> AgcSample:
        cfg = self._config
        noisy = mean_dbm + cfg.noise_sigma_db * float(self._rng.standard_normal())
        scaled = cfg.scale_reference_dbm + cfg.scale_factor_ratio * (noisy - cfg.scale_reference_dbm)
        if cfg.quantisation_step_db > 0.0:
            scaled = float(np.floor(scaled / cfg.quantisation_step_db + 0.5)) * cfg.quantisation_step_db
        in_lock = mean_dbm >= cfg.threshold_dbm
        return AgcSample(
            time_s=self.time_s,
            band=self._band,
            signal_dbm=scaled,
            quantisation_step_db=cfg.quantisation_step_db,
            valid=in_lock,
            reason="" if in_lock else "out of lock",
        )

    def feed(self, levels_dbm: Iterable[float] | ArrayLike) -> list[AgcSample]:
        """Process consecutive internal steps, one true level per step."""
        samples = []
        for level in np.asarray(levels_dbm, dtype=float).ravel():
            sample = self.step(float(level))
            if sample is not None:
                samples.append(sample)
        return samples

    def advance_to(self, t_s: float, level_dbm: float | Callable[[float], float]) -> list[AgcSample]:
        """Process every whole internal step that ends at or before ``t_s``.

        Args:
            t_s: sim time to advance to (steps are on the grid ``start + k step``).
            level_dbm: the true level, either a constant held over the interval
                or a function of time evaluated at the start of each step.

        Returns:
            Samples completed on the way, in time order.
        """
        if not math.isfinite(t_s) or t_s < self.time_s:
            raise HgaError(f"AgcReceiver({self._band}): cannot advance to t={t_s!r} s from t={self.time_s} s")
        step = self._config.step_s
        n_target = math.floor((t_s - self._start_time_s) / step + _GRID_TOL)
        samples = []
        while self._steps_done < n_target:
            t_step = self.time_s
            level = level_dbm(t_step) if callable(level_dbm) else level_dbm
            sample = self.step(float(level))
            if sample is not None:
                samples.append(sample)
        return samples

    def advance(self, dt_s: float, level_dbm: float | Callable[[float], float]) -> list[AgcSample]:
        """Advance by ``dt_s``; see :meth:`advance_to`."""
        if not math.isfinite(dt_s) or dt_s < 0.0:
            raise HgaError(f"AgcReceiver({self._band}): advance dt_s must be finite and >= 0, got {dt_s!r}")
        return self.advance_to(self.time_s + dt_s, level_dbm)


def simulate_agc(
    levels_dbm: ArrayLike,
    band: str,
    rng: np.random.Generator,
    config: AgcConfig,
    start_time_s: float = 0.0,
) -> list[AgcSample]:
    """Batch form: run a fresh receiver over an array of true levels (one per internal step)."""
    return AgcReceiver(band, rng, config, start_time_s).feed(levels_dbm)


__all__ = [
    "AgcConfig",
    "AgcReceiver",
    "AgcSample",
    "BANDS",
    "TransientMetrics",
    "second_order_step_response",
    "simulate_agc",
    "transient_metrics",
]
