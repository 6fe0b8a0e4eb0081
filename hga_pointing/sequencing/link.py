"""Link-loss detection on the ground (README, "Reliability: bad input and faults"), pure Python.

The ground hears the spacecraft through two streams that flow all through a
calibration: the APS gimbal telemetry (/spacecraft/aps/telemetry, 1 Hz) and
the DSS-14 X-band AGC (/ground/agc/x_band, one 5-s average every 5 s).  When
*neither* has delivered a sample for more than ``timeout_s`` of sim time the
link is lost; it is back as soon as one of them delivers again.

:class:`LinkWatch` is told of every arrival (:meth:`LinkWatch.note`, with the
sim time and, live, the wall time it arrived) and asked at every sequencer
tick (:meth:`LinkWatch.update`) whether the link changed state.  Three guards
keep a busy or restarted ground from taking its own silence for an outage:

- ``min_wall_s``: live, the silence must also have lasted this long in wall
  time.  At a high speed-up a node whose executor stalls for a fraction of a
  second sees tens of sim seconds pass with its samples still queued behind
  the tick; a real outage lasts seconds of wall time.
- ``lagging``: a tick delivered while the node catches up with the clock
  (its tick time well behind the clock) is not judged at all: the samples of
  that time are still in the queue.
- a clock jump (over the cruise: the tick time moves by more than
  :data:`CLOCK_JUMP_S`) and a restore from a saved state restart the silence
  count at the tick: nothing could arrive during the jump or while the node
  was down.

Outages are kept (:class:`Outage`: when the link went silent, when that was
noticed, when it came back) for the degraded-point marking, the diagnostics
and the saved state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

from hga_pointing import topics
from hga_pointing.errors import ConfigError, MeasurementError

GIMBAL_STREAM = topics.GIMBAL_TELEMETRY.name
"""The APS telemetry stream the link watch listens to."""
AGC_STREAM = topics.AGC_X.name
"""The X-band AGC stream the link watch listens to."""
LINK_STREAMS: tuple[str, ...] = (GIMBAL_STREAM, AGC_STREAM)
"""Both streams: the link is lost when neither delivers."""
DEFAULT_TIMEOUT_S = 30.0
"""Default ``link_timeout_s`` of the calibration node, s of sim time."""
TIMEOUT_RANGE_S = (5.0, 600.0)
"""Allowed ``link_timeout_s``, s of sim time."""
DEFAULT_MIN_WALL_S = 2.0
"""Default wall-time guard, s."""
CLOCK_JUMP_S = 120.0
"""A tick further than this after the previous one is a clock jump, not an
outage (the sim-time ticker's catch-up limit, :meth:`HgaNode.create_sim_ticker`)."""


@dataclass(frozen=True)
class Outage:
    """One loss of the link.

    Attributes:
        start_s: sim time of the last arrival before the silence (either stream).
        detected_s: sim time the loss was declared (``start_s`` + more than the timeout).
        silent_since: (stream, sim time of its last arrival or None if never heard).
        end_s: sim time of the tick that saw the first arrival again (None: still lost).
    """

    start_s: float
    detected_s: float
    silent_since: tuple[tuple[str, float | None], ...]
    end_s: float | None = None

    @property
    def duration_s(self) -> float | None:
        """How long the link was silent, s of sim time (None while it still is)."""
        return None if self.end_s is None else self.end_s - self.start_s

    def describe(self) -> str:
        """``"no /spacecraft/aps/telemetry since 1641612.0 s, no /ground/agc/x_band since ..."``."""
        parts = [f"no {stream} since {since:.1f} s" if since is not None else f"no {stream} yet"
                 for stream, since in self.silent_since]
        return ", ".join(parts)

    def to_dict(self) -> dict[str, Any]:
        return {"start_s": self.start_s, "detected_s": self.detected_s, "end_s": self.end_s,
                "silent_since": [[stream, since] for stream, since in self.silent_since]}

    @classmethod
    def from_dict(cls, state: dict[str, Any]) -> Outage:
        return cls(start_s=float(state["start_s"]), detected_s=float(state["detected_s"]),
                   end_s=None if state.get("end_s") is None else float(state["end_s"]),
                   silent_since=tuple((str(s), None if t is None else float(t)) for s, t in state["silent_since"]))


@dataclass(frozen=True)
class LinkLost:
    """The link was just declared lost (an action of the sequencer too)."""

    outage: Outage

    @property
    def message(self) -> str:
        return f"link lost: {self.outage.describe()}"


@dataclass(frozen=True)
class LinkRestored:
    """Samples flow again (an action of the sequencer too); ``outage.end_s`` is set."""

    outage: Outage

    @property
    def message(self) -> str:
        duration = self.outage.duration_s or 0.0
        return f"link restored after {duration:.0f} s (silent since {self.outage.start_s:.1f} s)"


LinkEvent = LinkLost | LinkRestored


@dataclass
class LinkWatch:
    """Declares the link lost and restored (see the module docstring).

    Args:
        timeout_s: silence of both streams that makes an outage, s of sim time.
        min_wall_s: the silence must also last this long in wall time, s
            (checked only when wall times are given).
        streams: the watched streams.

    Raises:
        ConfigError: a timeout outside :data:`TIMEOUT_RANGE_S` or a negative wall guard.
    """

    timeout_s: float = DEFAULT_TIMEOUT_S
    min_wall_s: float = DEFAULT_MIN_WALL_S
    streams: tuple[str, ...] = LINK_STREAMS
    last_s: dict[str, float] = field(default_factory=dict)
    last_wall_s: dict[str, float] = field(default_factory=dict)
    arrivals: int = 0
    outages: list[Outage] = field(default_factory=list)
    _arrivals_at_loss: int = 0
    _last_update_s: float | None = None
    _rebase: bool = False

    def __post_init__(self) -> None:
        low, high = TIMEOUT_RANGE_S
        if not (math.isfinite(self.timeout_s) and low <= self.timeout_s <= high):
            raise ConfigError(f"link_timeout_s: {self.timeout_s!r} outside [{low}, {high}] s")
        if not (math.isfinite(self.min_wall_s) and self.min_wall_s >= 0.0):
            raise ConfigError(f"link_min_wall_s: must be finite and >= 0, got {self.min_wall_s!r}")

    # --- state --------------------------------------------------------------------
    @property
    def armed(self) -> bool:
        """True once a watched stream has delivered (or after a restore): silence counts."""
        return bool(self.last_s)

    @property
    def lost(self) -> bool:
        return bool(self.outages) and self.outages[-1].end_s is None

    @property
    def current(self) -> Outage | None:
        """The outage in progress, if any."""
        return self.outages[-1] if self.lost else None

    @property
    def state(self) -> str:
        """``"lost"`` or ``"ok"`` (the diagnostics' ``link_state``)."""
        return "lost" if self.lost else "ok"

    # --- inputs ---------------------------------------------------------------------
    def note(self, stream: str, time_s: float, wall_s: float | None = None) -> None:
        """A sample of ``stream`` arrived at sim time ``time_s`` (wall time ``wall_s``).

        Raises:
            MeasurementError: ``stream`` is not watched, or ``time_s`` is not finite.
        """
        if stream not in self.streams:
            raise MeasurementError(f"link watch: unknown stream {stream!r}; watched: {', '.join(self.streams)}")
        if not math.isfinite(time_s):
            raise MeasurementError(f"link watch: arrival time of {stream} is not finite ({time_s!r})")
        self.last_s[stream] = max(self.last_s.get(stream, -math.inf), float(time_s))
        if wall_s is not None:
            self.last_wall_s[stream] = max(self.last_wall_s.get(stream, -math.inf), float(wall_s))
        self.arrivals += 1

    def update(self, time_s: float, wall_s: float | None = None, *, active: bool = True,
               lagging: bool = False) -> LinkEvent | None:
        """Judge the link at a tick; returns the change, if any.

        Args:
            time_s: tick time, sim s.
            wall_s: wall time of the tick (live), s; None: no wall guard.
            active: whether a loss may be declared now (the sequencer's phase).
            lagging: the tick is delivered while catching up with the clock.
        """
        jumped = self._last_update_s is not None and time_s - self._last_update_s > CLOCK_JUMP_S
        self._last_update_s = time_s
        outage = self.current
        if outage is not None:
            if self.arrivals > self._arrivals_at_loss:
                ended = replace(outage, end_s=float(time_s))
                self.outages[-1] = ended
                return LinkRestored(ended)
            return None
        if self._rebase or (jumped and self.armed):
            self._rebase = False
            for stream in self.streams:
                self.last_s[stream] = float(time_s)
                if wall_s is not None:
                    self.last_wall_s[stream] = float(wall_s)
                else:
                    self.last_wall_s.pop(stream, None)
            return None
        if not active or lagging or not self.armed:
            return None
        newest_s = max(self.last_s.values())
        if time_s - newest_s <= self.timeout_s:
            return None
        if wall_s is not None and self.last_wall_s and wall_s - max(self.last_wall_s.values()) < self.min_wall_s:
            return None
        lost = Outage(start_s=newest_s, detected_s=float(time_s),
                      silent_since=tuple((stream, self.last_s.get(stream)) for stream in self.streams))
        self.outages.append(lost)
        self._arrivals_at_loss = self.arrivals
        return LinkLost(lost)

    # --- persistence ------------------------------------------------------------------
    def to_state_dict(self) -> dict[str, Any]:
        """The outages (JSON-able); arrival times are not kept (see :meth:`restore`)."""
        return {"outages": [o.to_dict() for o in self.outages], "armed": self.armed}

    def restore(self, state: dict[str, Any]) -> None:
        """Continue from a saved state.

        The outages are kept (a loss in progress stays lost until the first
        arrival); if the watch was armed, the silence is counted again from
        the first tick after the restore, since nothing could be heard while
        the node was down.
        """
        self.outages = [Outage.from_dict(o) for o in state.get("outages", [])]
        self.last_s.clear()
        self.last_wall_s.clear()
        self.arrivals = 0
        self._arrivals_at_loss = 0
        self._last_update_s = None
        self._rebase = bool(state.get("armed", False))
