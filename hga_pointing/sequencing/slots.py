"""The time grid of a pattern in flight: its slots, on 3-minute centres (memo Section IV), pure Python.

:class:`_Slot` holds each slot's start time and point: which slot (and point) a time falls in, when a
slot ends, and which slots a span overlaps (the points a fault degrades).  Package-internal: the
sequencer lays it out when a pattern starts; its recovery and its saved state use it.
"""

from __future__ import annotations

from dataclasses import dataclass

from hga_pointing.sequencing.patterns import PatternPoint


@dataclass
class _Slot:
    starts_s: tuple[float, ...]
    points: tuple[PatternPoint, ...]

    def index_at(self, time_s: float) -> tuple[int, int]:
        """(slot, point index) at a time; slot -1 before the first."""
        slot = -1
        for k, start in enumerate(self.starts_s):
            if time_s >= start:
                slot = k
        return slot, (self.points[slot].index if slot >= 0 else 0)

    def end_s(self, slot: int) -> float:
        return self.starts_s[slot] + self.points[slot].dwell_s

    def overlapping(self, from_s: float, to_s: float) -> list[int]:
        """Slots whose [start, end) overlaps [from_s, to_s]."""
        return [k for k, start in enumerate(self.starts_s) if start <= to_s and self.end_s(k) > from_s]


__all__: list[str] = []
