"""What the calibration sequencer decides and tells its driver (memo Section IV), pure Python.

:class:`Phase` is the sequencer's phase (the status's, hga_msgs/CalibrationStatus), :class:`SequencerConfig`
its operational settings, and :class:`CalibrationPlan` what the ground decided when a calibration of the
schedule (Table A1) started: the solution, the pattern (the initial box, Fig. 5, or the revised pattern,
Figs. 6-7) and the expected Earth direction it is flown around (compensated with the current estimate,
Fig. 9, or nominal).  The other dataclasses are the actions a tick returns (:data:`Action`): the commands
to send, the clock jumps to ask for, the calibration's milestones and the notices for the operator.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from hga_pointing.model.actuator import ApsCommand
from hga_pointing.model.pointing import Solution
from hga_pointing.sequencing.acquisition import AcquisitionResult
from hga_pointing.sequencing.link import DEFAULT_MIN_WALL_S, DEFAULT_TIMEOUT_S, LinkLost, LinkRestored


class Phase(enum.IntEnum):
    """Sequencer phases; values equal hga_msgs/CalibrationStatus PHASE_*."""

    IDLE = 0
    WAITING = 1
    SETUP = 2
    PATTERN = 3
    REDUCING = 4
    DONE = 5
    PAUSED = 6
    ACQUIRING = 7


@dataclass(frozen=True)
class SequencerConfig:
    """Operational settings.

    Attributes:
        lead_s: the clock is asked to jump to this long before a window opens.
        jump_threshold_s: jump only when the window is further ahead than this.
        gap_s: time between two calibrations on the same day (7 and 8).
        shortened_points: if set, a shortened pattern with this many points (tests).
        shortened_dwell_s: dwell of a shortened pattern's points.
        link_timeout_s: silence of both link streams that pauses the sequence, s of sim time.
        link_min_wall_s: the silence must also last this long in wall time (live only), s.
    """

    lead_s: float = 120.0
    jump_threshold_s: float = 600.0
    gap_s: float = 60.0
    shortened_points: int | None = None
    shortened_dwell_s: float = 60.0
    link_timeout_s: float = DEFAULT_TIMEOUT_S
    link_min_wall_s: float = DEFAULT_MIN_WALL_S

    @property
    def shortest_jump_s(self) -> float:
        """Every jump is longer than this, s: one is asked for only when the window is more than
        ``jump_threshold_s`` ahead, and it lands ``lead_s`` before the window
        (:meth:`~hga_pointing.sequencing.sequencer.CalibrationSequencer.tick`)."""
        return self.jump_threshold_s - self.lead_s


@dataclass(frozen=True)
class CalibrationPlan:
    """What the ground decided when a calibration started (published, recorded).

    Angles are in the telemetry (pot) frame.
    """

    number: int
    index: int
    total: int
    day_from_launch: float
    solution: Solution
    pattern: str
    start_time_s: float
    expected_boom_rad: float
    expected_dish_rad: float
    compensated: bool
    half_size_rad: float | None = None
    """The pattern's half-size, or None for the memo's (:attr:`Calibration.half_size_rad`)."""


@dataclass(frozen=True)
class IssueCommand:
    """Send this command to the APS.

    Attributes:
        purpose: ``"setup"`` (the set-up slews), ``"pattern"`` or ``"recovery"``.
    """

    command: ApsCommand
    point_index: int
    slot: int
    purpose: str = "pattern"


@dataclass(frozen=True)
class RequestJump:
    days_from_launch: float


@dataclass(frozen=True)
class CalibrationStarted:
    plan: CalibrationPlan


@dataclass(frozen=True)
class PatternStarted:
    plan: CalibrationPlan
    start_time_s: float


@dataclass(frozen=True)
class CalibrationFinished:
    plan: CalibrationPlan
    degraded_points: tuple[int, ...]


@dataclass(frozen=True)
class GoalsAbandoned:
    """The goals in flight on ``axes`` will get no result worth waiting for: forget them."""

    axes: tuple[str, ...]
    reason: str


@dataclass(frozen=True)
class AcquisitionFinished:
    """The Earth acquisition search of a calibration is over (found or not)."""

    result: AcquisitionResult


@dataclass(frozen=True)
class Notice:
    """Something an operator should read in the log (APS restart, recovery, resume)."""

    message: str
    warning: bool = True


Action = (IssueCommand | RequestJump | CalibrationStarted | PatternStarted | CalibrationFinished | GoalsAbandoned
          | Notice | LinkLost | LinkRestored | AcquisitionFinished)


__all__ = [
    "AcquisitionFinished",
    "Action",
    "CalibrationFinished",
    "CalibrationPlan",
    "CalibrationStarted",
    "GoalsAbandoned",
    "IssueCommand",
    "Notice",
    "PatternStarted",
    "Phase",
    "RequestJump",
    "SequencerConfig",
]
