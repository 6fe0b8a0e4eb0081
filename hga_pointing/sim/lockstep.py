"""Lockstep sim time: the clock's barrier and a participant's gate, pure Python.

In lockstep the mission clock publishes one step at a time and every node
that takes part answers it.  The next step goes out only when each
participant has answered the current one and, through the counts the step
carries, every message any of them sent before it has reached its reader.
A step is then a causal cut of the graph: whatever runs at step ``t`` sees
exactly the messages sent in the steps before ``t``, whatever the speed or
the load of the machine.  The order within a step is fixed by the data:
the spacecraft emulators and the ground tick at ``t`` side by side, the
station steps once the truth of ``t`` is in, the APS applies at ``t`` the
goals the ground sent at ``t - step``, and the ground sees the telemetry of
``t`` at its tick of ``t + step`` (the offline campaign keeps that order).

:class:`StepGate` is a participant's side (its received counts and when a
step may run), :class:`LockstepBarrier` the clock's (the participants it has
heard of, the channel totals, who it waits for); the step after a step is
:meth:`hga_pointing.sim.clock.MissionClock.advance`, which the offline
campaign steps with too.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

SLEW_GOAL = "/spacecraft/aps/slew/goal"
"""Channel of the Slew goals the ground sends (counted when the APS queues them)."""
SLEW_RESULT = "/spacecraft/aps/slew/result"
"""Channel of the Slew results (counted when the APS finishes a goal, when the ground gets it)."""


STAMP_RESOLUTION_S = 1e-6
"""A message stamp and a step time closer than this are the same time (a stamp is whole
nanoseconds, a step time a float; steps are at least 0.01 s apart)."""


@dataclass(frozen=True)
class Step:
    """One step as a participant sees it: index, sim time (s) and the channel totals
    sent before it."""

    index: int
    time_s: float
    sent: Mapping[str, int]


class StepGate:
    """A participant's side of the barrier.

    It counts the messages the node receives on the channels it consumes.  A
    step may run once every count has reached the total the step announces,
    less what the node missed before it joined (a node that joins, or
    restarts, starts even with the graph at its first step).

    Args:
        consumes: the channels whose messages a step must have received.
    """

    def __init__(self, consumes: Iterable[str]) -> None:
        self.received: dict[str, int] = {c: 0 for c in consumes}
        self._offset: dict[str, int] | None = None
        self.pending: Step | None = None
        self.current: Step | None = None
        """The step being run, or the last one run."""
        self.last_index: int | None = None
        self.steps = 0
        self.forgiven: dict[str, int] = {}
        """Messages given up on, per channel (:meth:`forgive`)."""
        self._stamps: dict[str, list[float]] = {}
        """Per channel, the stamps (sim s) of the messages that arrived since the last step was announced."""

    def receive(self, channel: str, count: int = 1, stamp_s: float | None = None) -> None:
        """``count`` messages arrived on ``channel``; ``stamp_s`` is their sim time, where
        they carry the time of the step that sent them (telemetry, the navigation product,
        AGC samples) and None where they do not (Slew goals and results)."""
        if channel in self.received:
            self.received[channel] += count
            if stamp_s is not None:
                self._stamps.setdefault(channel, []).extend([stamp_s] * count)

    def announce(self, step: Step, uncounted: Iterable[str] = ()) -> bool:
        """A step arrived; False when it is one already run or announced.

        On the ``uncounted`` channels the node cannot yet receive everything sent
        (its reader has not matched the sender long enough): it counts itself
        even with the graph there, as at its first step, instead of waiting.
        """
        if self.last_index is not None and step.index <= self.last_index:
            return False
        if self.pending is not None and step.index <= self.pending.index:
            return False
        # At the first step every channel starts even; later, the uncounted ones again.  A
        # message stamped at or after this step was sent in it: it can arrive before the step
        # itself (another topic, another writer), and counting it as one sent before the step
        # would leave this node waiting, at a later step, for a message that was never missing.
        even = list(self.received) if self._offset is None else [c for c in uncounted if c in self.received]
        offset = {} if self._offset is None else self._offset
        for c in even:
            ahead = sum(1 for t in self._stamps.get(c, ()) if t > step.time_s - STAMP_RESOLUTION_S)
            offset[c] = max(0, int(step.sent.get(c, 0)) - (self.received[c] - ahead))
        self._offset = offset
        self._stamps = {}
        self.pending = step
        return True

    def due(self, channel: str) -> int:
        """Messages on ``channel`` sent before the pending step (before the current
        one while it runs); 0 before the first step."""
        step = self.pending or self.current
        if step is None or self._offset is None:
            return 0
        return max(0, int(step.sent.get(channel, 0)) - self._offset.get(channel, 0))

    def missing(self) -> dict[str, int]:
        """Per channel, the messages the pending step still waits for."""
        if self.pending is None:
            return {}
        return {c: self.due(c) - n for c, n in self.received.items() if n < self.due(c)}

    def forgive(self, channels: Iterable[str] | None = None) -> dict[str, int]:
        """Stop waiting for the messages the pending step still misses (their sender
        died before they left it, or had not matched this node when it sent them), on
        ``channels`` (default: every channel); returns what was given up, per channel."""
        missing = self.missing()
        if channels is not None:
            wanted = set(channels)
            missing = {c: n for c, n in missing.items() if c in wanted}
        if self._offset is not None:
            for channel, n in missing.items():
                self._offset[channel] = self._offset.get(channel, 0) + n
        self.forgiven = _add(self.forgiven, missing)
        return missing

    def ready(self) -> bool:
        """A step is pending and every message sent before it has arrived."""
        return self.pending is not None and not self.missing()

    def to_state(self) -> dict[str, Any]:
        """The counts a restarted node continues from (JSON); a pending step is not kept, the
        clock announces it again."""
        current = self.current
        return {"received": dict(self.received), "offset": None if self._offset is None else dict(self._offset),
                "last_index": self.last_index, "steps": self.steps, "forgiven": dict(self.forgiven),
                "current": None if current is None else [current.index, current.time_s, dict(current.sent)]}

    def restore(self, state: Mapping[str, Any]) -> None:
        """Continue from :meth:`to_state`: the same counts, as if no process had died between."""
        self.received = {c: int(state["received"].get(c, 0)) for c in self.received}
        offset = state["offset"]
        self._offset = None if offset is None else {str(c): int(n) for c, n in offset.items()}
        self.last_index = None if state["last_index"] is None else int(state["last_index"])
        self.steps = int(state["steps"])
        self.forgiven = {str(c): int(n) for c, n in state["forgiven"].items()}
        current = state["current"]
        self.current = None if current is None else Step(int(current[0]), float(current[1]),
                                                         {str(c): int(n) for c, n in current[2].items()})
        self.pending = None
        self._stamps = {}

    def reopen_last(self) -> None:
        """Let the last step run be announced again (then answered, not run again): the node
        restarted from a state saved after running it, and its answer may never have left."""
        if self.last_index is not None:
            self.last_index -= 1

    def take(self) -> Step:
        """The pending step, now run (call when :meth:`ready`)."""
        step = self.pending
        assert step is not None
        self.pending = None
        self.current = step
        self.last_index = step.index
        self.steps += 1
        return step


COUNTED, SETTLING, UNMATCHED = "counted", "settling", "unmatched"
"""The states of a consumed topic for a lockstep step (:func:`channel_state`)."""


def heard_since_match(matched_since_s: float | None, heard_s: float | None) -> bool:
    """A message of the topic has arrived since its writer matched this reader (wall times, s):
    proof that the writer has matched the reader on its side too."""
    return matched_since_s is not None and heard_s is not None and heard_s >= matched_since_s


def channel_state(matched_since_s: float | None, heard_s: float | None, now_s: float, settle_s: float,
                  writer_settle_s: float, writer_behind: bool = False) -> str:
    """Whether a step may wait for the messages of one consumed topic (all times wall, s).

    A message reaches a reader only if its writer had matched that reader when
    it was written, and DDS matches the two sides separately: the reader can see
    the writer matched before the writer sees the reader.  A message written in
    between is lost for this reader although the step counts it as sent, and
    waiting for it would hold the graph.  So a topic is :data:`COUNTED` once

    - a writer of it has been matched on the reader's side for ``settle_s``
      (``matched_since_s``) and a message has arrived since then (``heard_s``):
      the writer has matched the reader too, and with reliable, ordered
      delivery every later message of it arrives; or
    - it has been matched on the reader's side for ``writer_settle_s``: both
      sides of a match are made from the same discovery exchange, and a writer
      on the same host that is still unmatched after that long is not running
      (if it is, the step waits for its message and gives up with a warning).

    A topic whose writer is known not to have matched this reader yet
    (``writer_behind``: a step waited for its messages and none came) is
    :data:`UNMATCHED` until a message of it arrives.  Until then it is :data:`SETTLING`, and a step waits (at most
    ``writer_settle_s``) rather than run without messages that may already be
    on their way: a node that restarts, whose first steps would otherwise run
    before the telemetry of the step before them arrived.  A topic with no
    writer matched is :data:`UNMATCHED`: the node counts itself even with the
    graph on it (``uncounted`` in :meth:`StepGate.announce`), as it does when
    it joins.
    """
    if matched_since_s is None or writer_behind:
        return UNMATCHED
    age_s = now_s - matched_since_s
    if age_s >= writer_settle_s or (age_s >= settle_s and heard_since_match(matched_since_s, heard_s)):
        return COUNTED
    return SETTLING


def _add(a: Mapping[str, int], b: Mapping[str, int]) -> dict[str, int]:
    return {c: a.get(c, 0) + b.get(c, 0) for c in {*a, *b}}


@dataclass
class Participant:
    """What the clock knows of one participant."""

    instance: str
    sent: dict[str, int] = field(default_factory=dict)
    answered_ns: int | None = None
    """Stamp of the last step answered, ns since launch."""


class LockstepBarrier:
    """The clock's side: the participants it has heard of and the channel totals.

    Args:
        required: nodes that must have answered the first step before the
            second one goes out (the launcher names the graph it started).
    """

    def __init__(self, required: Iterable[str] = ()) -> None:
        self.required = {n.lstrip("/") for n in required}
        self.participants: dict[str, Participant] = {}
        self.totals: dict[str, int] = {}
        self.restarts = 0

    def answer(self, node: str, instance: str, stamp_ns: int, sent: Mapping[str, int], leaving: bool = False) -> None:
        """A participant's answer to the step stamped ``stamp_ns`` (the step's stamp,
        ns since launch: a step is named by its stamp, exactly).

        A node's counts grow by what it sent since its last answer; a node
        that restarted (a new ``instance``) counts from zero again.
        """
        node = node.lstrip("/")
        known = self.participants.get(node)
        if known is None or known.instance != instance:
            if known is not None:
                self.restarts += 1
            known = self.participants[node] = Participant(instance)
        for channel, count in sent.items():
            delta = int(count) - known.sent.get(channel, 0)
            if delta > 0:
                self.totals[channel] = self.totals.get(channel, 0) + delta
            known.sent[channel] = int(count)
        known.answered_ns = stamp_ns
        if leaving:
            del self.participants[node]
            self.required.discard(node)

    def waiting_for(self, stamp_ns: int) -> list[str]:
        """The nodes that have not answered the step stamped ``stamp_ns`` (required
        ones not heard of yet included), sorted."""
        late = {n for n, p in self.participants.items() if p.answered_ns != stamp_ns}
        return sorted(late | (self.required - set(self.participants)))

    def complete(self, stamp_ns: int) -> bool:
        """Every participant has answered the step stamped ``stamp_ns``."""
        return bool(self.participants) and not self.waiting_for(stamp_ns)


class Pace:
    """The speed cap of lockstep: at most one step per ``min_period_s`` of wall time on average.

    A step is due at its slot of an ideal schedule, one ``min_period_s`` after the last slot,
    not one period after the last step went out: the clock checks on a timer of that period, so
    a step whose answers come just after a check waits for the next one, and spacing each step
    from the last would lose up to a period at every step (capped at 60x, a campaign ran at 39x).
    The schedule lags the wall clock by at most ``slack_s`` (a hold, a slow graph), so no longer
    a burst of steps follows.

    Args:
        min_period_s: wall seconds per step at the cap (0: no cap).
        slack_s: the most the schedule may lag the wall clock, s.
    """

    def __init__(self, min_period_s: float, slack_s: float = 0.1) -> None:
        self.min_period_s = float(min_period_s)
        self.slack_s = float(slack_s)
        self._slot_s: float | None = None

    def due(self, now_wall_s: float) -> bool:
        """The next step may go out now."""
        return self.min_period_s <= 0.0 or self._slot_s is None or now_wall_s >= self._slot_s

    def stepped(self, now_wall_s: float) -> None:
        """A step went out at ``now_wall_s``: the next slot is one period after this one's."""
        if self.min_period_s <= 0.0:
            return
        slot = now_wall_s if self._slot_s is None else max(self._slot_s, now_wall_s - self.slack_s)
        self._slot_s = slot + self.min_period_s


def bin_start_due(now_s: float, last_s: float | None, period_s: float) -> bool:
    """A product made once per ``period_s`` bin of sim time (the navigation product,
    the attitude emulator's view of the Sun-Canopus geometry): due at the first
    step of each bin, whenever the node started, jumps included."""
    return last_s is None or math.floor(now_s / period_s) != math.floor(last_s / period_s)
