"""Sequence-gap and time-order checks on incoming sample streams.

Every rate message carries a header stamp and a ``sequence`` that its
publisher increments by one (hga_msgs).  The ground keeps one
:class:`StreamMonitor` per stream: a gap (lost messages), a repeated or
backwards sequence (a restarted publisher, a replay) and time going
backwards are detected and reported, and the caller decides whether the
sample may be used (a sample older than the newest one seen is stale and is
never used silently).

A publisher that restarts numbers its messages from 1 again, but the first
ones may be lost while the subscriber discovers it: a sequence that falls
to half the last one or less while the stamps go forward is a restart too
(a reordered or replayed message goes back in both, or by a few only).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, fields
from typing import Any


class Verdict(enum.Enum):
    """What a monitor says of one sample."""

    OK = "ok"
    GAP = "gap"                    # usable, but messages were lost before it
    RESTART = "restart"            # sequence went back to a low value: publisher restarted
    DUPLICATE = "duplicate"        # the same sequence again: drop
    TIME_BACKWARDS = "time_backwards"  # stamp older than the newest seen: drop (stale)
    NOT_FINITE = "not_finite"      # stamp is NaN/inf: drop


USABLE = frozenset({Verdict.OK, Verdict.GAP, Verdict.RESTART})


@dataclass
class StreamMonitor:
    """Tracks one stream's sequence numbers and stamps.

    Attributes:
        name: stream name for messages (a topic name).
        restart_below: a sequence at or below this after a higher one is read
            as a publisher restart rather than a reorder (so is a sequence
            at or below half the last one with a later stamp).
    """

    name: str
    restart_below: int = 2
    last_sequence: int | None = None
    last_time_s: float | None = None
    received: int = 0
    lost: int = 0
    gaps: int = 0
    restarts: int = 0
    dropped: int = 0
    last_problem: str = ""
    _history: list[str] = field(default_factory=list, repr=False)

    def check(self, sequence: int, time_s: float) -> Verdict:
        """Classify a sample and update the counters.

        Args:
            sequence: the message's ``sequence`` field.
            time_s: its header stamp, s.
        """
        if not math.isfinite(time_s):
            return self._drop(Verdict.NOT_FINITE, f"{self.name}: stamp is not finite ({time_s})")
        verdict = Verdict.OK
        if self.last_sequence is not None:
            if sequence == self.last_sequence:
                return self._drop(Verdict.DUPLICATE, f"{self.name}: sequence {sequence} repeated")
            if sequence < self.last_sequence:
                later = self.last_time_s is not None and time_s > self.last_time_s
                if sequence <= self.restart_below or (later and 2 * sequence <= self.last_sequence):
                    verdict = Verdict.RESTART
                    self.restarts += 1
                    self._note(f"{self.name}: publisher restarted (sequence {self.last_sequence} -> {sequence})")
                else:
                    return self._drop(Verdict.TIME_BACKWARDS,
                                      f"{self.name}: sequence went back {self.last_sequence} -> {sequence}")
            elif sequence > self.last_sequence + 1:
                missing = sequence - self.last_sequence - 1
                self.lost += missing
                self.gaps += 1
                verdict = Verdict.GAP
                self._note(f"{self.name}: {missing} message(s) lost before sequence {sequence}")
        if self.last_time_s is not None and time_s < self.last_time_s and verdict is not Verdict.RESTART:
            return self._drop(Verdict.TIME_BACKWARDS,
                              f"{self.name}: time went backwards {self.last_time_s:.3f} -> {time_s:.3f} s")
        self.last_sequence = sequence
        self.last_time_s = time_s
        self.received += 1
        return verdict

    def _drop(self, verdict: Verdict, reason: str) -> Verdict:
        self.dropped += 1
        self._note(reason)
        return verdict

    def _note(self, reason: str) -> None:
        self.last_problem = reason
        self._history.append(reason)
        del self._history[:-50]

    def to_state_dict(self) -> dict[str, object]:
        """The counters, the last sequence and stamp and the problems (JSON-able)."""
        return {**{f.name: getattr(self, f.name) for f in fields(self) if f.name != "_history"},
                "problems": list(self._history)}

    @classmethod
    def from_state_dict(cls, state: dict[str, Any]) -> StreamMonitor:
        """The monitor :meth:`to_state_dict` saved; it goes on checking where that one stopped."""
        known = {f.name for f in fields(cls)} - {"_history"}
        return cls(**{k: v for k, v in state.items() if k in known},
                   _history=[str(p) for p in state.get("problems", [])])

    @property
    def problems(self) -> list[str]:
        """The last (up to 50) problems seen, oldest first."""
        return list(self._history)
