"""Per-input rate and last-sample age, and stream counters, for ``/diagnostics``.

A node notes each sample it receives (or publishes) on a :class:`SampleRate`;
:class:`hga_pointing.nodes.common.HgaNode` turns the trackers into
``DiagnosticStatus`` key/values once a second, so a console
(rqt_robot_monitor, Foxglove) shows rates and staleness with no knowledge of
hga_msgs.  Times are whatever monotonic clock the caller passes (the node
base uses wall time, so rates are per wall second).  Pure Python.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

from hga_pointing.sequencing.streams import StreamMonitor

NEVER = "never"
"""Shown as the age of an input that has not had a sample yet."""


@dataclass
class SampleRate:
    """Arrival rate and age of the last sample of one input.

    Attributes:
        window_s: the rate is measured over the arrivals of the last
            ``window_s`` seconds.
        stale_after_s: an input with no sample for longer than this is stale
            (None: never).
        count: samples noted since start.
        last_s: time of the last sample, or None.
    """

    window_s: float = 10.0
    stale_after_s: float | None = None
    count: int = 0
    last_s: float | None = None
    _arrivals: deque[float] = field(default_factory=deque, repr=False)

    def note(self, now_s: float) -> None:
        """Count one sample at ``now_s``."""
        self.count += 1
        self.last_s = now_s
        self._arrivals.append(now_s)
        self._forget(now_s)

    def _forget(self, now_s: float) -> None:
        while self._arrivals and self._arrivals[0] < now_s - self.window_s:
            self._arrivals.popleft()

    def rate_hz(self, now_s: float) -> float:
        """Samples per second over the window ending at ``now_s``.

        Measured between the first and last arrival in the window, so that
        a steady stream reads its rate from the second sample on; zero with
        fewer than two arrivals in the window.
        """
        self._forget(now_s)
        if len(self._arrivals) < 2:
            return 0.0
        span_s = self._arrivals[-1] - self._arrivals[0]
        return (len(self._arrivals) - 1) / span_s if span_s > 0 else 0.0

    def age_s(self, now_s: float) -> float | None:
        """Seconds since the last sample, or None before the first."""
        return None if self.last_s is None else max(0.0, now_s - self.last_s)

    def is_stale(self, now_s: float) -> bool:
        """True when ``stale_after_s`` is set and exceeded (or no sample yet)."""
        if self.stale_after_s is None:
            return False
        age = self.age_s(now_s)
        return age is None or age > self.stale_after_s

    def values(self, key: str, now_s: float) -> dict[str, str]:
        """Diagnostic key/values: ``<key>.rate_wall_hz``, ``.last_sample_age_s``, ``.count``."""
        age = self.age_s(now_s)
        return {
            f"{key}.rate_wall_hz": f"{self.rate_hz(now_s):.3f}",
            f"{key}.last_sample_age_s": NEVER if age is None else f"{age:.3f}",
            f"{key}.count": str(self.count),
        }

    def staleness(self, key: str, now_s: float) -> str:
        """A one-line reason for a stale input (empty when not stale)."""
        if not self.is_stale(now_s):
            return ""
        age = self.age_s(now_s)
        return f"no {key} yet" if age is None else f"no {key} for {age:.1f} s"


def stream_values(key: str, monitor: StreamMonitor) -> dict[str, str]:
    """Diagnostic key/values of a sequence-gap monitor: counts and the last problem."""
    values = {
        f"{key}.received": str(monitor.received),
        f"{key}.lost": str(monitor.lost),
        f"{key}.gaps": str(monitor.gaps),
        f"{key}.restarts": str(monitor.restarts),
        f"{key}.dropped": str(monitor.dropped),
    }
    if monitor.last_problem:
        values[f"{key}.last_problem"] = monitor.last_problem
    return values
