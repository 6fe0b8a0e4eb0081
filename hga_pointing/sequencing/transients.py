"""Transient rejection in the AGC sample stream (memo Section IV, Fig. 8 text).

"A time delay before, and an overshoot after, a transient response in signal strength measurements, each
lasting for five to ten seconds, were observed ... signal strength data immediately before and after a
transient was removed from further processing, resulting in about 2.5 minutes of valid data at each
measurement point."  A sample is rejected by a slew window (reason ``"slew"``; slew times on the station
receive time scale) or by the data-driven jump test (``"transient"``, then ``"settling"``); samples
already invalid keep their reason.  :func:`reject_transients` takes whole arrays; :class:`TransientRejector`
is fed one sample at a time, returns decisions delayed by at most ``pre_samples`` samples (plus what
:meth:`TransientRejector.flush` releases at the end), gives the same decisions when slew starts and stops
are reported before later samples, and is saved and rebuilt with ``to_state_dict`` / ``from_state_dict``.

Design notes: docs/design.md, "sequencing/transients.py: transient rejection".
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hga_pointing.errors import ConfigError, HgaError
from hga_pointing.model.agc import AgcSample

SlewWindow = tuple[float, float]
"""(start_s, stop_s) of one slew, station receive time."""


@dataclass(frozen=True)
class TransientConfig:
    """Parameters of the transient rejection.  No defaults: their one source is
    config/models.yaml (``transient_rejection``, with ``agc.averaging_s`` and
    ``measurement_noise``); :func:`hga_pointing.sim.world.transient_config`
    builds this from it.

    Attributes:
        averaging_s: AGC averaging window (5 s).
        pre_margin_s: slew window padding before the start.
        post_margin_s: slew window padding after the stop (lag + overshoot).
        noise_sigma_db: 1-sigma noise of one sample.
        jump_sigmas: jump threshold, in sigmas of a difference of two samples.
        settle_sigmas: stability threshold, same units.
        pre_samples: samples before a jump also rejected (= the decision delay).
        post_samples: samples after a jump rejected before settling is tested.
    """

    averaging_s: float
    pre_margin_s: float
    post_margin_s: float
    noise_sigma_db: float
    jump_sigmas: float
    settle_sigmas: float
    pre_samples: int
    post_samples: int

    def __post_init__(self) -> None:
        for name in ("averaging_s", "noise_sigma_db", "jump_sigmas", "settle_sigmas"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(f"TransientConfig.{name} must be > 0, got {value!r}")
        for name in ("pre_margin_s", "post_margin_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"TransientConfig.{name} must be >= 0, got {value!r}")
        for name in ("pre_samples", "post_samples"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ConfigError(f"TransientConfig.{name} must be an integer >= 0, got {value!r}")
        if self.pre_margin_s > self.pre_samples * self.averaging_s:
            raise ConfigError(
                f"TransientConfig.pre_margin_s {self.pre_margin_s} s exceeds pre_samples x averaging_s "
                f"= {self.pre_samples * self.averaging_s} s (streaming could not honour it)"
            )

    @property
    def jump_threshold_db(self) -> float:
        """Consecutive-sample difference above which a jump is declared."""
        return self.jump_sigmas * math.sqrt(2.0) * self.noise_sigma_db

    @property
    def settle_threshold_db(self) -> float:
        """Consecutive-sample difference within which the level counts as stable."""
        return self.settle_sigmas * math.sqrt(2.0) * self.noise_sigma_db


@dataclass(frozen=True)
class TransientDecision:
    """The verdict on one sample.

    Attributes:
        index: position of the sample in the stream (0-based).
        time_s: its time stamp.
        valid: True if the sample may be used.
        reason: why not (empty when valid).
    """

    index: int
    time_s: float
    valid: bool
    reason: str


def _in_window(time_s: float, start_s: float, stop_s: float, config: TransientConfig) -> bool:
    return time_s > start_s - config.pre_margin_s and time_s - config.averaging_s < stop_s + config.post_margin_s


def _check_window(start_s: float, stop_s: float) -> None:
    if not (math.isfinite(start_s) and not math.isnan(stop_s) and stop_s >= start_s):
        raise HgaError(f"transients: slew window ({start_s!r}, {stop_s!r}) must have finite start <= stop")


@dataclass
class _Pending:
    index: int
    time_s: float
    input_reason: str
    data_reason: str


class TransientRejector:
    """Streaming transient rejection (see the module docstring for the rules).

    Args:
        config: thresholds and margins.
    """

    def __init__(self, config: TransientConfig) -> None:
        self._config = config
        self._windows: list[SlewWindow] = []
        self._open_starts: deque[float] = deque()
        self._pending: deque[_Pending] = deque()
        self._count = 0
        self._last_usable: float | None = None
        self._reject_until = -1
        self._settling = False

    @property
    def config(self) -> TransientConfig:
        """The parameters."""
        return self._config

    @property
    def delay_samples(self) -> int:
        """Upper bound of the decision delay, in samples."""
        return self._config.pre_samples

    def add_slew(self, start_s: float, stop_s: float) -> None:
        """Report a complete slew window."""
        _check_window(start_s, stop_s)
        self._windows.append((float(start_s), float(stop_s)))

    def slew_started(self, start_s: float) -> None:
        """Report a slew start whose stop is not known yet."""
        _check_window(start_s, math.inf)
        self._open_starts.append(float(start_s))

    def slew_stopped(self, stop_s: float) -> None:
        """Report the stop of the earliest open slew."""
        if not self._open_starts:
            raise HgaError(f"transients: slew_stopped({stop_s!r}) with no open slew")
        start = self._open_starts.popleft()
        self.add_slew(start, stop_s)

    def _slew_reason(self, time_s: float) -> bool:
        cfg = self._config
        if any(_in_window(time_s, start, stop, cfg) for start, stop in self._windows):
            return True
        return any(_in_window(time_s, start, math.inf, cfg) for start in self._open_starts)

    def feed(self, time_s: float, signal_dbm: float, valid: bool = True, reason: str = "") -> list[TransientDecision]:
        """Add one sample; return the decisions that became final.

        Args:
            time_s: sample time stamp (end of its averaging window).
            signal_dbm: the sample value.
            valid: False if the sample arrives already invalid.
            reason: its reason when not valid.
        """
        cfg = self._config
        index = self._count
        self._count += 1
        own = _input_reason(signal_dbm, valid, reason)
        data_reason = ""
        if not own:
            data_reason = self._classify(index, float(signal_dbm))
        self._pending.append(_Pending(index, float(time_s), own, data_reason))
        ready = []
        while self._pending and self._pending[0].index <= index - cfg.pre_samples:
            ready.append(self._decide(self._pending.popleft()))
        return ready

    def _classify(self, index: int, value: float) -> str:
        cfg = self._config
        step = None if self._last_usable is None else abs(value - self._last_usable)
        self._last_usable = value
        if step is not None and step > cfg.jump_threshold_db:
            for pending in self._pending:
                if pending.index >= index - cfg.pre_samples and not pending.input_reason:
                    pending.data_reason = "transient"
            self._reject_until = index + cfg.post_samples
            self._settling = True
            return "transient"
        if index <= self._reject_until:
            return "transient"
        if self._settling:
            if step is None or step <= cfg.settle_threshold_db:
                self._settling = False
                return ""
            return "settling"
        return ""

    def _decide(self, pending: _Pending) -> TransientDecision:
        reason = pending.input_reason
        if not reason and self._slew_reason(pending.time_s):
            reason = "slew"
        reason = reason or pending.data_reason
        return TransientDecision(pending.index, pending.time_s, not reason, reason)

    def to_state_dict(self) -> dict[str, Any]:
        """Everything the next decisions depend on (JSON-able), for a restarted node.

        The samples fed but not yet decided, the last usable value, the jump's
        rejection and settling state and the slew windows: a rejector rebuilt
        with :meth:`from_state_dict` decides the rest of the stream exactly as
        this one would.
        """
        return {
            "windows": [list(w) for w in self._windows],
            "open_starts": list(self._open_starts),
            "pending": [[p.index, p.time_s, p.input_reason, p.data_reason] for p in self._pending],
            "count": self._count,
            "last_usable": self._last_usable,
            "reject_until": self._reject_until,
            "settling": self._settling,
        }

    @classmethod
    def from_state_dict(cls, state: dict[str, Any], config: TransientConfig) -> TransientRejector:
        """The rejector :meth:`to_state_dict` saved, with ``config`` (thresholds are not saved).

        Raises:
            HgaError: a state that is not one :meth:`to_state_dict` wrote (the key named).
        """
        rejector = cls(config)
        try:
            for start, stop in state["windows"]:
                rejector.add_slew(float(start), float(stop))
            for start in state["open_starts"]:
                _check_window(float(start), math.inf)
                rejector._open_starts.append(float(start))
            rejector._pending = deque(_Pending(int(i), float(t), str(own), str(data))
                                      for i, t, own, data in state["pending"])
            rejector._count = int(state["count"])
            last = state["last_usable"]
            rejector._last_usable = None if last is None else float(last)
            rejector._reject_until = int(state["reject_until"])
            rejector._settling = bool(state["settling"])
        except (KeyError, TypeError, ValueError) as exc:
            raise HgaError(f"transients: saved rejector state is malformed ({type(exc).__name__}: {exc})") from exc
        return rejector

    def flush(self) -> list[TransientDecision]:
        """Decide every sample still pending (end of stream)."""
        ready = [self._decide(p) for p in self._pending]
        self._pending.clear()
        return ready


def _input_reason(signal_dbm: float, valid: bool, reason: str) -> str:
    if not valid:
        return reason or "invalid"
    if not math.isfinite(signal_dbm):
        return "not finite"
    return ""


@dataclass(frozen=True)
class TransientResult:
    """Batch decisions.

    Attributes:
        valid: one flag per sample.
        reasons: one reason per sample (empty when valid).
    """

    valid: NDArray[np.bool_]
    reasons: tuple[str, ...]


def reject_transients(
    times_s: ArrayLike,
    signal_dbm: ArrayLike,
    slew_windows: Iterable[SlewWindow],
    config: TransientConfig,
    input_valid: ArrayLike | None = None,
    input_reasons: Sequence[str] | None = None,
) -> TransientResult:
    """Batch transient rejection, the same rules as :class:`TransientRejector`.

    Args:
        times_s: sample time stamps (ends of the averaging windows), ascending.
        signal_dbm: sample values.
        slew_windows: (start, stop) pairs, station receive time.
        config: thresholds and margins.
        input_valid: optional validity of the incoming samples.
        input_reasons: their reasons when invalid.

    Raises:
        HgaError: arrays of different lengths, or a malformed window.
    """
    cfg = config
    times = np.asarray(times_s, dtype=float).ravel()
    values = np.asarray(signal_dbm, dtype=float).ravel()
    n = times.size
    if values.size != n:
        raise HgaError(f"reject_transients: {n} times but {values.size} values")
    valid_in = np.ones(n, dtype=bool) if input_valid is None else np.asarray(input_valid, dtype=bool).ravel()
    reasons_in = [""] * n if input_reasons is None else list(input_reasons)
    if valid_in.size != n or len(reasons_in) != n:
        raise HgaError(f"reject_transients: input_valid/input_reasons must have {n} entries")
    windows = list(slew_windows)
    for start, stop in windows:
        _check_window(start, stop)

    reasons = [_input_reason(float(values[i]), bool(valid_in[i]), reasons_in[i]) for i in range(n)]
    data = _data_reasons(values, [not r for r in reasons], cfg)
    out = []
    for i in range(n):
        reason = reasons[i]
        if not reason and any(_in_window(float(times[i]), start, stop, cfg) for start, stop in windows):
            reason = "slew"
        out.append(reason or data[i])
    return TransientResult(valid=np.array([not r for r in out], dtype=bool), reasons=tuple(out))


def _data_reasons(values: NDArray[np.float64], usable: list[bool], cfg: TransientConfig) -> list[str]:
    """The data-driven part of the batch rule: jumps, their neighbours, settling."""
    n = values.size
    usable_idx = [i for i in range(n) if usable[i]]
    diffs: dict[int, float] = {}
    previous: float | None = None
    for i in usable_idx:
        diffs[i] = math.nan if previous is None else abs(float(values[i]) - previous)  # nan: no predecessor
        previous = float(values[i])
    jumps = [i for i in usable_idx if diffs[i] > cfg.jump_threshold_db]
    reasons = [""] * n
    for j in jumps:
        for k in range(max(0, j - cfg.pre_samples), min(n, j + cfg.post_samples + 1)):
            if usable[k]:
                reasons[k] = "transient"
    settling = False
    last_jump_end = -1
    jump_set = set(jumps)
    for i in usable_idx:
        if i in jump_set:
            settling = True
            last_jump_end = i + cfg.post_samples
            continue
        if i <= last_jump_end or not settling:
            continue
        step = diffs[i]
        if math.isnan(step) or step <= cfg.settle_threshold_db:
            settling = False
        else:
            reasons[i] = reasons[i] or "settling"
    return reasons


def reject_agc_samples(
    samples: Sequence[AgcSample],
    slew_windows: Iterable[SlewWindow],
    config: TransientConfig,
) -> list[AgcSample]:
    """Batch rejection on :class:`~hga_pointing.model.agc.AgcSample` objects; returns flagged copies."""
    result = reject_transients(
        [s.time_s for s in samples],
        [s.signal_dbm for s in samples],
        slew_windows,
        config,
        input_valid=[s.valid for s in samples],
        input_reasons=[s.reason for s in samples],
    )
    return [
        s if (s.valid == bool(ok) and s.reason == why) else replace(s, valid=bool(ok), reason=why)
        for s, ok, why in zip(samples, result.valid, result.reasons, strict=True)
    ]


def valid_seconds_per_slot(
    times_s: ArrayLike,
    valid: ArrayLike,
    slot_starts_s: ArrayLike,
    slot_length_s: float,
    averaging_s: float,
) -> NDArray[np.float64]:
    """Seconds of valid data in each slot: valid samples whose window lies in the slot, x averaging_s."""
    times = np.asarray(times_s, dtype=float)
    ok = np.asarray(valid, dtype=bool)
    starts = np.asarray(slot_starts_s, dtype=float)
    out = np.empty(starts.size)
    for k, start in enumerate(starts):
        inside = (times - averaging_s >= start - 1e-9) & (times <= start + slot_length_s + 1e-9)
        out[k] = np.count_nonzero(inside & ok) * averaging_s
    return out


__all__ = [
    "SlewWindow",
    "TransientConfig",
    "TransientDecision",
    "TransientRejector",
    "TransientResult",
    "reject_agc_samples",
    "reject_transients",
    "valid_seconds_per_slot",
]
