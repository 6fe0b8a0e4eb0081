"""Save and restore of the calibration sequencer's state, so that a restarted calibration node continues.

:func:`to_state_dict` is the JSON-able dict the node writes to its state file, :func:`state_marker`
changes whenever that dict would, and :func:`restore` continues a sequencer from it (the bodies of
:class:`~hga_pointing.sequencing.sequencer.CalibrationSequencer`'s methods of those names).  The dict is
the state files' format on disk: a restarted node reads files that older code wrote (keys added since
are read with defaults).  A pattern in progress resumes with the commands not yet issued at the save,
and the restart opens a recovery (sequencing/recovery.py): it costs points, never shifts the pattern
(README, "Reliability: bad input and faults").
"""

from __future__ import annotations

import math
from collections import deque
from typing import TYPE_CHECKING, Any

from hga_pointing.model.pointing import Solution
from hga_pointing.sequencing.actions import CalibrationPlan, Phase
from hga_pointing.sequencing.legs import plan_pattern
from hga_pointing.sequencing.recovery import _Flight, _Recovery, pause_if_lost
from hga_pointing.sequencing.slots import _Slot

if TYPE_CHECKING:
    from hga_pointing.sequencing.sequencer import CalibrationSequencer


def state_marker(seq: CalibrationSequencer) -> tuple[Any, ...]:
    """What :meth:`CalibrationSequencer.state_marker` returns: changes whenever :func:`to_state_dict`
    would, except for what comes with each input (the link's arrival times, the acquire slot's
    levels): the node saves that with the inputs, which change with it."""
    assert seq.link is not None
    rec = seq._recovery
    return (seq.index, int(seq.phase), len(seq._pending), tuple(sorted(seq._in_flight)), len(seq.degraded),
            len(seq.link.outages), seq.link.lost, None if rec is None else (rec.planned, rec.resume_slot),
            seq.actuator_restarts, seq._paused_from)


def _pending_indices(seq: CalibrationSequencer) -> list[int] | None:
    if seq.pattern is None or seq.pattern_start_s is None:
        return None
    remaining = list(seq._pending)
    indices, cursor = [], 0
    for k, timed in enumerate(seq.pattern.timed_commands(seq.pattern_start_s)):
        if cursor < len(remaining) and remaining[cursor] == timed:
            indices.append(k)
            cursor += 1
    return indices


def to_state_dict(seq: CalibrationSequencer) -> dict[str, Any]:
    """The JSON-able state of :meth:`CalibrationSequencer.to_state_dict` (the format state files have)."""
    assert seq.link is not None
    rec = seq._recovery
    return {
        "index": seq.index, "phase": int(seq.phase), "degraded": list(seq.degraded),
        "previous_end_s": seq._previous_end_s,
        "last_solution": None if seq._last_solution is None else seq._last_solution.value,
        "plan": None if seq.plan is None else {
            "number": seq.plan.number, "index": seq.plan.index, "total": seq.plan.total,
            "day_from_launch": seq.plan.day_from_launch, "solution": seq.plan.solution.value,
            "pattern": seq.plan.pattern, "start_time_s": seq.plan.start_time_s,
            "expected_boom_rad": seq.plan.expected_boom_rad, "expected_dish_rad": seq.plan.expected_dish_rad,
            "compensated": seq.plan.compensated, "half_size_rad": seq.plan.half_size_rad,
        },
        "pattern_start_s": seq.pattern_start_s,
        "pending": _pending_indices(seq),
        "in_flight": {axis: [f.issued_s, f.deadline_s] for axis, f in seq._in_flight.items()},
        "paused_from": None if seq._paused_from is None else int(seq._paused_from),
        "pause_needs_recovery": seq._pause_needs_recovery,
        "recovering": None if rec is None else {"reason": rec.reason, "needed": rec.needed or rec.planned},
        "last_gimbal": None if seq._last_gimbal_key is None else list(seq._last_gimbal_key),
        "last_issue_s": seq._last_issue_s if math.isfinite(seq._last_issue_s) else None,
        "skipped_commands": seq.skipped_commands, "actuator_restarts": seq.actuator_restarts,
        "recoveries": seq.recoveries, "link": seq.link.to_state_dict(),
        "level": None if seq._level is None else list(seq._level), "judged": seq._judged,
        "setup_levels": [list(pair) for pair in seq._setup_levels],
    }


def restore(seq: CalibrationSequencer, state: dict[str, Any], time_s: float) -> None:
    """Continue ``seq`` from a state saved at ``time_s`` (:meth:`CalibrationSequencer.restore`)."""
    assert seq.link is not None
    seq.index = int(state["index"])
    seq._previous_end_s = float(state["previous_end_s"])
    seq._last_solution = None if state["last_solution"] is None else Solution(state["last_solution"])
    seq.degraded = [int(p) for p in state["degraded"]]
    seq.skipped_commands = int(state.get("skipped_commands", 0))
    seq.actuator_restarts = int(state.get("actuator_restarts", 0))
    seq.recoveries = int(state.get("recoveries", 0))
    seq.link.restore(state.get("link", {}))
    last_gimbal = state.get("last_gimbal")
    seq._last_gimbal_key = None if last_gimbal is None else (int(last_gimbal[0]), float(last_gimbal[1]))
    last_issue = state.get("last_issue_s")
    seq._last_issue_s = -math.inf if last_issue is None else float(last_issue)
    plan = state["plan"]
    seq.phase = Phase(int(state["phase"]))
    paused_from = state.get("paused_from")
    if seq.phase is Phase.PAUSED:
        seq.phase = Phase(int(paused_from)) if paused_from is not None else Phase.WAITING
    seq._paused_from = None
    seq._recovery = None
    seq._in_flight = {}
    level = state.get("level")
    seq._level = None if level is None else (float(level[0]), float(level[1]))
    seq._judged = bool(state.get("judged", True))
    seq._search = None
    # The levels of the acquire slot, which the set-up point is judged on at the slot's end.
    seq._setup_levels = [(float(t), float(v)) for t, v in state.get("setup_levels", [])]
    if plan is None or seq.phase in (Phase.WAITING, Phase.DONE):
        seq.phase = Phase.WAITING if seq.current is not None else Phase.DONE
        seq.plan = None
        pause_if_lost(seq)
        return
    seq.plan = CalibrationPlan(
        number=int(plan["number"]), index=int(plan["index"]), total=int(plan["total"]),
        day_from_launch=float(plan["day_from_launch"]), solution=Solution(plan["solution"]),
        pattern=str(plan["pattern"]), start_time_s=float(plan["start_time_s"]),
        expected_boom_rad=float(plan["expected_boom_rad"]), expected_dish_rad=float(plan["expected_dish_rad"]),
        compensated=bool(plan["compensated"]),
        half_size_rad=None if plan.get("half_size_rad") is None else float(plan["half_size_rad"]),
    )
    if seq.phase in (Phase.SETUP, Phase.ACQUIRING) or state["pattern_start_s"] is None:
        # Start the calibration again: the set-up slews re-establish a
        # known backlash state (a search is flown again from its start).
        seq.phase = Phase.WAITING
        seq.plan = None
        pause_if_lost(seq)
        return
    seq.pattern = plan_pattern(seq.plan, seq.config)
    seq.pattern_start_s = float(state["pattern_start_s"])
    seq._slots = _Slot(seq.pattern.slot_start_times_s(seq.pattern_start_s), seq.pattern.points)
    timed = seq.pattern.timed_commands(seq.pattern_start_s)
    pending = state.get("pending")
    if pending is None:
        seq._pending = deque(c for c in timed if c.time_s > time_s)
    else:
        seq._pending = deque(timed[int(k)] for k in pending)
    if seq.phase is Phase.REDUCING:
        return
    seq.phase = Phase.PATTERN
    # Their results went to the process that died: released by the first still telemetry after the save.
    seq._in_flight = {axis: _Flight(float(v[0]), time_s) for axis, v in state.get("in_flight", {}).items()}
    recovering = state.get("recovering")
    seq._pause_needs_recovery = bool(state.get("pause_needs_recovery", False))
    needed = bool(recovering and recovering.get("needed"))
    reason = "calibration node restart" if not recovering else f"calibration node restart; {recovering['reason']}"
    seq._recovery = _Recovery(reason, time_s, needed, time_s)
    pause_if_lost(seq)


__all__ = [
    "restore",
    "state_marker",
    "to_state_dict",
]
