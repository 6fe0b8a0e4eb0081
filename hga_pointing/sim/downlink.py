"""What reaches the ground through an injected downlink outage (``config/faults.yaml``).

In a flight-like outage the ground loses the spacecraft for a while and the
spacecraft goes on: attitude control limit-cycles, the APS finishes its
slews, the truth moves.  What is lost is what the ground would have heard:
the telemetry stamped inside the window and every 5-s AGC average whose
averaging span overlaps it.  Counters on board and at the station run on, so
the ground sees the loss as a sequence gap when the link is back.

Both the emulator nodes and the offline campaign ask :meth:`Downlink.delivers`
before they hand a sample on, so graph and offline lose the same samples.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

from hga_pointing.config import DownlinkOutage, Faults


@dataclass(frozen=True)
class Downlink:
    """The outages of a campaign, asked per sample."""

    outages: tuple[DownlinkOutage, ...] = ()

    @classmethod
    def of(cls, faults: Faults) -> Downlink:
        return cls(faults.downlink_outages)

    def delivers(self, time_s: float, span_s: float = 0.0) -> bool:
        """Whether a sample stamped ``time_s`` that covers ``(time_s - span_s, time_s]`` reaches the ground.

        Args:
            time_s: the sample's stamp, s of sim time.
            span_s: how far back the sample reaches (an AGC average's averaging time), s; 0 for an instant.
        """
        if not self.outages:
            return True
        # The first outage ending after the span's start is the only one that can overlap it.
        k = bisect.bisect_right([o.end_s for o in self.outages], time_s - span_s)
        if k == len(self.outages):
            return True
        outage = self.outages[k]
        return not (outage.start_s <= time_s and outage.end_s > time_s - span_s)
