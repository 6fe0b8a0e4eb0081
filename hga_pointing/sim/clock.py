"""The mission clock: sim time in seconds since launch, stepped and jumped.

Sim time 0 is launch (1973-11-03, Table A1); ``days_from_launch = t / 86400``.
The clock advances in fixed steps (no step may exceed the shortest timer
period of the graph: an rclpy timer on sim time fires at most once per
/clock update) and jumps forward over the cruise between calibration
windows.  Pure Python; the mission_clock node publishes it on /clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hga_pointing.constants import SECONDS_PER_DAY
from hga_pointing.errors import CommandError


def campaign_start_days(first_window_s: float, lead_s: float) -> float:
    """Where a campaign's clock starts: ``lead_s`` before the first calibration
    window, in days from launch (the mission clock's start parameter; sim time
    is then ``days * SECONDS_PER_DAY``, the same float offline and in the graph)."""
    return max(0.0, (first_window_s - lead_s) / SECONDS_PER_DAY)


END_MARGIN_DAYS = 12.0
"""A campaign's mission window ends this long after its last calibration's day."""


def campaign_end_days(last_calibration_day: float) -> float:
    """Where a campaign's clock stops, days from launch."""
    return last_calibration_day + END_MARGIN_DAYS


@dataclass
class MissionClock:
    """Stepped sim time.

    Attributes:
        now_s: current sim time, s since launch.
        step_s: advance per tick, s.
        end_s: the clock stops advancing here (end of the mission window).
    """

    now_s: float
    step_s: float
    end_s: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.step_s) and self.step_s > 0.0):
            raise CommandError(f"mission clock: step_s must be > 0, got {self.step_s}")
        if not (math.isfinite(self.now_s) and self.now_s >= 0.0):
            raise CommandError(f"mission clock: start must be >= 0 s (launch), got {self.now_s}")
        if not (math.isfinite(self.end_s) and self.end_s >= self.now_s):
            raise CommandError(f"mission clock: end_s {self.end_s} must be >= start {self.now_s}")

    @property
    def days_from_launch(self) -> float:
        return self.now_s / SECONDS_PER_DAY

    @property
    def finished(self) -> bool:
        return self.now_s >= self.end_s

    def tick(self) -> float:
        """Advance one step (not past the end); return the new time."""
        self.now_s = min(self.now_s + self.step_s, self.end_s)
        return self.now_s

    def advance(self, jump_to_s: float | None = None) -> bool:
        """One lockstep step: to ``jump_to_s`` (a jump the ground asked for during
        the step) when it lands beyond the next step, else by ``step_s``; never
        past the end.  Returns True for a jump.  The offline campaign steps the
        same way."""
        following = self.now_s + self.step_s
        jumped = jump_to_s is not None and math.isfinite(jump_to_s) and jump_to_s > following
        self.now_s = min(jump_to_s if jump_to_s is not None and jumped else following, self.end_s)
        return jumped

    def jump_to_days(self, days_from_launch: float) -> float:
        """Jump forward to a later time.

        Raises:
            CommandError: if the target is not finite, not later than now, or
                beyond the end of the mission window.  The clock is unchanged.
        """
        target_s = days_from_launch * SECONDS_PER_DAY
        if not math.isfinite(target_s):
            raise CommandError(f"jump_to: days_from_launch must be finite, got {days_from_launch}")
        if target_s <= self.now_s:
            raise CommandError(
                f"jump_to: target day {days_from_launch:.6f} is not later than now ({self.days_from_launch:.6f})")
        if target_s > self.end_s:
            raise CommandError(
                f"jump_to: target day {days_from_launch:.6f} is beyond the end "
                f"({self.end_s / SECONDS_PER_DAY:.6f})")
        self.now_s = target_s
        return self.now_s


@dataclass
class ElapsedSimTime:
    """Stepped sim time seen through a stream of stamps, the jumps left out.

    A follower of the graph (the campaign orchestrator) sees sim time only
    through messages it happens to receive; at a high speed-up it misses
    many of them, so two stamps it does see may be far apart.  A gap is
    counted as elapsed time unless it is longer than ``max_step_s``; with
    ``max_step_s`` the sequencer's shortest jump
    (``SequencerConfig.shortest_jump_s``) the jumps over the cruise are
    left out and nothing else.  Stamps that go backwards are ignored.

    Attributes:
        max_step_s: the longest gap between two stamps still counted, s.
        elapsed_s: the sum of the counted gaps, s.
    """

    max_step_s: float
    elapsed_s: float = 0.0
    last_s: float | None = None

    def observe(self, stamp_s: float) -> None:
        """Take the next stamp, s since launch."""
        if not math.isfinite(stamp_s):
            return
        if self.last_s is not None:
            gap = stamp_s - self.last_s
            if gap < 0.0:
                return
            if gap <= self.max_step_s:
                self.elapsed_s += gap
        self.last_s = stamp_s
