"""Fault watch and recovery of the calibration sequencer (README, "Reliability: bad input and faults").

Every tick, before its phase's own work, :class:`~hga_pointing.sequencing.sequencer.CalibrationSequencer`
asks what went wrong: an APS restart seen in the gimbal telemetry (:func:`watch_actuator`), goals whose
result is overdue while the telemetry shows their axis still (:func:`release_stale_goals`,
:data:`GOAL_RESULT_GRACE_S`), the link lost or back (:func:`watch_link`, sequencing/link.py).  A
disruption of the pattern (those, an unavailable APS, a restart of the calibration node) opens a
recovery (:func:`disrupt`) that :func:`recover` carries out: the commands that fell due meanwhile are
skipped, never issued late; if none was and none can have gone astray the pattern simply continues;
otherwise the set-up slews re-establish the backlash state (Fig. 7) of the slot before the first one
they can reach in time, and the pattern resumes there on its 3-minute grid (Section IV).  A fault
costs points, never shifts the pattern.

The functions take the sequencer as their first argument, or only the goals in flight when that is all
they touch: the recovery reads and writes the same state as the tick (pending commands, goals in
flight, degraded points, phase), and passing it explicitly keeps one owner of that state.

Design notes: docs/design.md, "sequencing/recovery.py: faults and recovery".
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from hga_pointing.records import GimbalRecord
from hga_pointing.sequencing.actions import Action, GoalsAbandoned, Notice, Phase
from hga_pointing.sequencing.legs import _axis_angle, _axis_moving, approach_legs, legs_duration_s
from hga_pointing.sequencing.link import LinkLost, LinkRestored
from hga_pointing.sequencing.patterns import COMMAND_MARGIN_S, TimedCommand

if TYPE_CHECKING:
    from hga_pointing.sequencing.sequencer import CalibrationSequencer

GOAL_RESULT_GRACE_S = 60.0
"""Sim seconds past a slew's upper-bound duration before a goal with no result may be released."""
RECOVERY_MARGIN_S = 10.0
"""Sim seconds allowed beyond the recovery slews' nominal durations (command round trips)."""


@dataclass(frozen=True)
class _Flight:
    """A goal in flight: when it was issued, and when its result is overdue."""

    issued_s: float
    deadline_s: float


@dataclass
class _Recovery:
    """A disruption of the pattern being dealt with (see the module docstring).

    Attributes:
        since_s: when the disruption began: commands due after it are skipped,
            slots from it on are degraded.
        fresh_after_s: the plan waits for gimbal telemetry stamped at or after this.
    """

    reason: str
    since_s: float
    needed: bool
    fresh_after_s: float = -math.inf
    planned: bool = False
    resume_slot: int = -1
    resume_s: float = math.inf
    queue: deque[TimedCommand] = field(default_factory=deque)


def _degrade_span(seq: CalibrationSequencer, from_s: float, to_s: float) -> None:
    """Degrade every pattern point whose slot overlaps [from_s, to_s]."""
    if seq._slots is None:
        return
    seq._degrade([seq._slots.points[k].index for k in seq._slots.overlapping(from_s, to_s)
                  if seq._slots.points[k].index > 0])


def watch_actuator(seq: CalibrationSequencer, time_s: float, gimbal: GimbalRecord | None) -> list[Action]:
    """An APS restart seen in the telemetry: sequence back, stamps forward."""
    if gimbal is None:
        return []
    key = (int(gimbal.sequence), float(gimbal.time_s))
    previous = seq._last_gimbal_key
    if previous == key:
        return []
    seq._last_gimbal_key = key
    if previous is None or not (key[0] < previous[0] and key[1] >= previous[1]):
        return []
    seq.actuator_restarts += 1
    reason = (f"APS restarted (telemetry sequence {previous[0]} -> {key[0]}, "
              f"silent from {previous[1]:.1f} to {key[1]:.1f} s)")
    actions: list[Action] = [Notice(reason)]
    if seq._in_flight:
        actions.append(GoalsAbandoned(tuple(sorted(seq._in_flight)), reason))
        seq._in_flight.clear()
    phase = seq._paused_from if seq.phase is Phase.PAUSED else seq.phase
    if phase is Phase.PATTERN:
        _degrade_span(seq, previous[1], time_s)
        if seq.phase is Phase.PAUSED:
            seq._pause_needs_recovery = True
        else:
            disrupt(seq, previous[1], reason, needed=True, fresh_after_s=key[1])
    elif phase is Phase.SETUP:
        seq._setup_retry_since_s = key[1]
    elif phase is Phase.ACQUIRING and seq._search is not None:
        seq._search.again()
    return actions


def release_stale_goals(in_flight: dict[str, _Flight], gimbal: GimbalRecord | None) -> list[Action]:
    """Release goals whose result is overdue while the telemetry shows their axis still."""
    if gimbal is None or not in_flight:
        return []
    stale = sorted(axis for axis, flight in in_flight.items()
                   if gimbal.time_s > flight.deadline_s and not _axis_moving(gimbal, axis))
    if not stale:
        return []
    for axis in stale:
        del in_flight[axis]
    reason = (f"no Slew result for {', '.join(stale)} by {gimbal.time_s:.1f} s and the telemetry shows "
              f"the axis still: released")
    return [GoalsAbandoned(tuple(stale), reason), Notice(reason)]


def watch_link(seq: CalibrationSequencer, time_s: float, wall_s: float | None, lagging: bool) -> list[Action]:
    """The link lost (pause) or back (resume the phase left; a pattern opens a recovery)."""
    assert seq.link is not None
    active = seq.phase in (Phase.WAITING, Phase.SETUP, Phase.PATTERN, Phase.ACQUIRING)
    event = seq.link.update(time_s, wall_s, active=active, lagging=lagging)
    if isinstance(event, LinkLost):
        seq._paused_from = seq.phase
        seq.phase = Phase.PAUSED
        outage = event.outage
        if seq._paused_from is Phase.PATTERN:
            seq._pause_needs_recovery = (seq._pause_needs_recovery or bool(seq._in_flight)
                                         or seq._last_issue_s >= outage.start_s)
        mark_paused(seq, time_s)
        return [event]
    if isinstance(event, LinkRestored):
        if seq.phase is Phase.PAUSED:
            outage = event.outage
            resumed = seq._paused_from or Phase.WAITING
            seq.phase = resumed
            seq._paused_from = None
            if resumed is Phase.ACQUIRING and seq._search is not None:
                seq._search.again()
            if resumed is Phase.PATTERN:
                assert outage.end_s is not None
                _degrade_span(seq, outage.start_s, outage.end_s)
                disrupt(seq, outage.start_s, f"link outage from {outage.start_s:.1f} s",
                        seq._pause_needs_recovery, fresh_after_s=time_s)
            seq._pause_needs_recovery = False
            seq.message = event.message
        return [event]
    return []


def mark_paused(seq: CalibrationSequencer, time_s: float) -> None:
    """While paused: degrade the pattern points the outage overlaps so far, and say so."""
    assert seq.link is not None
    outage = seq.link.current
    if outage is None:
        return
    if seq._paused_from is Phase.PATTERN:
        _degrade_span(seq, outage.start_s, time_s)
    left = (seq._paused_from or Phase.WAITING).name.lower()
    seq.message = (f"link lost: {outage.describe()} (timeout {seq.link.timeout_s:g} s); "
                   f"{left} paused since {outage.detected_s:.1f} s, no commands")


def retry_setup(seq: CalibrationSequencer, time_s: float, gimbal: GimbalRecord | None,
                actuator_ready: bool) -> list[Action]:
    """After an APS restart in SETUP: issue the set-up slews again once the APS is back."""
    since = seq._setup_retry_since_s
    assert since is not None
    if not actuator_ready or gimbal is None or gimbal.time_s < since or seq._in_flight:
        seq.message = "set-up interrupted by an APS restart: waiting for the APS"
        return []
    seq._setup_retry_since_s = None
    seq.message = "set-up slews issued again after the APS restart"
    return [Notice(seq.message, warning=False), *seq._setup_commands(time_s)]


def disrupt(seq: CalibrationSequencer, since_s: float, reason: str, needed: bool,
            fresh_after_s: float | None = None) -> None:
    """Open (or widen) a recovery of the pattern (see the module docstring)."""
    fresh = since_s if fresh_after_s is None else fresh_after_s
    if seq._recovery is None:
        seq._recovery = _Recovery(reason, since_s, needed, fresh)
        return
    rec = seq._recovery
    rec.reason = reason if rec.reason == reason else f"{rec.reason}; {reason}"
    rec.needed = rec.needed or needed or rec.planned
    rec.since_s = min(rec.since_s, since_s)
    rec.fresh_after_s = max(rec.fresh_after_s, fresh)
    rec.planned = False
    rec.queue.clear()


def _skip_past_due(seq: CalibrationSequencer, time_s: float, after_s: float) -> int:
    """Drop the commands that fell due in (after_s, time_s); those due before
    ``after_s`` were held for a busy axis and still go out when it is free."""
    kept = deque(c for c in seq._pending if not after_s < c.time_s < time_s)
    skipped = len(seq._pending) - len(kept)
    seq._pending = kept
    seq.skipped_commands += skipped
    return skipped


def recover(seq: CalibrationSequencer, time_s: float, gimbal: GimbalRecord | None,
            actuator_ready: bool) -> list[Action]:
    """One tick of the open recovery: continue, wait, give up, plan, or fly the planned slews."""
    rec = seq._recovery
    assert rec is not None and seq._slots is not None and seq.pattern is not None
    if not rec.planned:
        skipped = _skip_past_due(seq, time_s, rec.since_s)
        rec.needed = rec.needed or skipped > 0
        if not rec.needed:
            seq._recovery = None
            seq.message = f"pattern continues after {rec.reason} (no command missed)"
            return [Notice(seq.message, warning=False)]
        waiting = _recovery_blocked(seq._in_flight, rec, gimbal, actuator_ready)
        end_s = (seq.pattern_start_s or 0.0) + seq.pattern.duration_s
        if waiting and time_s >= end_s:
            return _give_up(seq, rec, time_s, waiting)
        if waiting:
            seq.message = f"recovering from {rec.reason}: waiting for {waiting}"
            return []
        return _plan_recovery(seq, rec, time_s, gimbal)
    actions = seq._issue_due(time_s, rec.queue, "recovery")
    if not rec.queue and not seq._in_flight and time_s >= rec.resume_s:
        seq._recovery = None
        if rec.resume_slot < len(seq._slots.starts_s):
            if time_s > rec.resume_s + COMMAND_MARGIN_S:
                seq._degrade([seq._slots.points[rec.resume_slot].index])
            point = seq._slots.points[rec.resume_slot]
            seq.message = f"pattern resumed at slot {rec.resume_slot} (point {point.index}) after {rec.reason}"
        else:
            seq.message = f"pattern ended after {rec.reason}: no slot left to resume"
        actions.append(Notice(seq.message, warning=False))
    return actions


def _give_up(seq: CalibrationSequencer, rec: _Recovery, time_s: float, waiting: str) -> list[Action]:
    """The pattern's time is over while the recovery still waits: end the calibration."""
    assert seq._slots is not None
    actions: list[Action] = []
    if seq._in_flight:
        reason = f"pattern over while waiting for {waiting}"
        actions.append(GoalsAbandoned(tuple(sorted(seq._in_flight)), reason))
        seq._in_flight.clear()
    seq.skipped_commands += len(seq._pending)
    seq._pending.clear()
    _degrade_span(seq, rec.since_s, time_s)
    seq._recovery = None
    seq.message = f"pattern ended while recovering from {rec.reason} (still waiting for {waiting})"
    actions.append(Notice(seq.message))
    return actions


def _recovery_blocked(in_flight: dict[str, _Flight], rec: _Recovery, gimbal: GimbalRecord | None,
                      actuator_ready: bool) -> str:
    """What the recovery still waits for ('' when it can be planned)."""
    if not actuator_ready:
        return "the APS Slew action server"
    if in_flight:
        return f"the result of the {', '.join(sorted(in_flight))} slew"
    if gimbal is None or gimbal.time_s < rec.fresh_after_s:
        return "gimbal telemetry from after the disruption"
    if gimbal.moving:
        return "the gimbal to stop"
    return ""


def _plan_recovery(seq: CalibrationSequencer, rec: _Recovery, time_s: float,
                   gimbal: GimbalRecord | None) -> list[Action]:
    """Pick the resume slot and queue the set-up slews that reach its predecessor's state."""
    assert seq._slots is not None and seq.pattern is not None and gimbal is not None
    slots = seq._slots
    current = slots.index_at(time_s)[0]
    count = len(slots.starts_s)
    chosen, legs_by_axis = count, {}
    for slot in range(max(current + 1, 1), count):
        previous = slots.points[slot - 1]
        angles = dict(zip(("boom", "dish"), seq.pattern.commanded_angles_rad(previous), strict=True))
        sides = {"boom": previous.boom_side, "dish": previous.dish_side}
        legs = {axis: approach_legs(axis, angles[axis], sides[axis]) for axis in ("boom", "dish")}
        duration = max(legs_duration_s(legs[axis], _axis_angle(gimbal, axis)) for axis in legs)
        if slots.starts_s[slot] >= time_s + duration + RECOVERY_MARGIN_S:
            chosen, legs_by_axis = slot, legs
            break
    first = slots.index_at(rec.since_s)[0]
    lost = [slots.points[k].index for k in range(max(first, 0), chosen) if slots.points[k].index > 0]
    seq._degrade(lost)
    while seq._pending and seq._pending[0].slot < chosen:
        seq._pending.popleft()
        seq.skipped_commands += 1
    rec.planned = True
    rec.resume_slot = chosen
    end = seq.pattern_start_s + seq.pattern.duration_s if seq.pattern_start_s is not None else time_s
    rec.resume_s = slots.starts_s[chosen] if chosen < count else end
    rec.queue = deque(TimedCommand(time_s, -1, 0, leg, None)
                      for axis in ("boom", "dish") for leg in legs_by_axis.get(axis, []))
    seq.recoveries += 1
    if chosen < count:
        target = slots.points[chosen - 1]
        seq.message = (f"recovering from {rec.reason}: set-up slews to the state of slot {chosen - 1} "
                       f"(point {target.index}), pattern resumes at slot {chosen} at {rec.resume_s:.1f} s; "
                       f"degraded points {seq.degraded}")
    else:
        seq.message = (f"recovering from {rec.reason}: no slot can be reached in time; the rest of the "
                       f"pattern is skipped; degraded points {seq.degraded}")
    return [Notice(seq.message), *seq._issue_due(time_s, rec.queue, "recovery")]


def pause_if_lost(seq: CalibrationSequencer) -> None:
    """Pause a restored sequencer whose saved link outage is still on."""
    assert seq.link is not None
    if seq.link.lost and seq.phase in (Phase.WAITING, Phase.PATTERN):
        seq._paused_from = seq.phase
        seq.phase = Phase.PAUSED
        mark_paused(seq, seq._last_time_s)


__all__ = [
    "GOAL_RESULT_GRACE_S",
    "RECOVERY_MARGIN_S",
    "disrupt",
    "mark_paused",
    "pause_if_lost",
    "recover",
    "release_stale_goals",
    "retry_setup",
    "watch_actuator",
    "watch_link",
]
