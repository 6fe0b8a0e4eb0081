"""What the calibration node keeps beside the ground loop: message numbers, goals, results (pure).

The loop (:class:`~hga_pointing.estimation.ground_loop.GroundLoop`) holds the calibration; the
node around it numbers the messages it publishes, names the Slew goals it sends, waits for
their results and, in lockstep, remembers the newest input of each topic it took.  All of it
goes into the state file with the loop's state, so that a restarted node neither repeats a
goal nor loses its result (:mod:`hga_pointing.nodes.ground_restart`).
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass, field
from typing import Any


@dataclass
class ShellState:
    """The calibration node's own bookkeeping.

    Attributes:
        session: names this campaign's Slew goals (:meth:`goal_uuid`); a resumed node keeps it.
            A random identifier, as rclpy's own goal UUIDs are: nothing computed depends on it.
        sequence: the last number given to each kind of message published.
        goal_tokens: per axis, the token of the goal the sequencer waits on.
        next_goal_token: the last token given.
        goals_out: goals sent whose result has not come: token -> [axis, UUID (hex), goal fields,
            or None once the sequencer has abandoned it (it is then never sent again)].
        results: Slew results received, waiting for the step that may see them (lockstep):
            (axis, token, success, reason).
        results_applied: results the steps have seen so far.
        frontier: in lockstep, per input topic, the stamp (ns) and sequence number of the newest
            message taken (:meth:`taken_already`).
    """

    session: str = field(default_factory=lambda: uuid.uuid4().hex)
    sequence: dict[str, int] = field(default_factory=lambda: {"estimate": 0, "correction": 0, "acquisition": 0})
    goal_tokens: dict[str, int] = field(default_factory=dict)
    next_goal_token: int = 0
    goals_out: dict[int, list[Any]] = field(default_factory=dict)
    results: list[tuple[str, int, bool, str]] = field(default_factory=list)
    results_applied: int = 0
    frontier: dict[str, list[int]] = field(default_factory=dict)

    def new_token(self) -> int:
        self.next_goal_token += 1
        return self.next_goal_token

    def goal_uuid(self, token: int) -> str:
        """The UUID (hex) of this campaign's goal ``token``: the same for the node that sent it
        and for the one that replaced it, so that the APS is asked for its result, not sent it twice."""
        return uuid.uuid5(uuid.UUID(self.session), str(token)).hex

    def taken_already(self, topic: str, stamp_ns: int, sequence: int, resent: bool = False) -> bool:
        """Whether a message of ``topic`` was taken already; if not, it is taken now.

        A message equal to the newest taken (the same stamp and sequence number) is that message
        handed over again: a latched topic gives a restarted reader its last message.  A message
        its writer resent to a restarted node, or that came while it recovered (``resent``), was
        taken already when it is not newer.  Any other message is new, a stale one too: the
        stream monitors judge it and say what is wrong with it."""
        last = self.frontier.get(topic)
        if last is not None and ((stamp_ns, sequence) == (last[0], last[1]) or (resent and stamp_ns <= last[0])):
            return True
        if last is None or stamp_ns > last[0]:
            self.frontier[topic] = [stamp_ns, sequence]
        return False

    def abandon(self, axes: Any) -> None:
        """The sequencer gave up the goals on ``axes`` (an APS restart, a lost result): a late
        result is ignored, and a restarted node will not send them again if the APS has forgotten them."""
        for axis in axes:
            self.goal_tokens.pop(axis, None)
        for goal in self.goals_out.values():
            if goal[0] in axes:
                goal[2] = None

    def to_dict(self) -> dict[str, Any]:
        return {"session": self.session, "sequence": dict(self.sequence), "goal_tokens": dict(self.goal_tokens),
                "next_goal_token": self.next_goal_token,
                "goals_out": {str(t): goal for t, goal in self.goals_out.items()},
                "results": [list(r) for r in self.results], "results_applied": self.results_applied,
                "frontier": dict(self.frontier)}

    @classmethod
    def from_dict(cls, state: dict[str, Any]) -> ShellState:
        """The inverse of :meth:`to_dict` (KeyError, TypeError or ValueError on a bad state)."""
        return cls(session=str(uuid.UUID(hex=str(state["session"])).hex),
                   sequence={str(k): int(v) for k, v in state["sequence"].items()},
                   goal_tokens={str(a): int(t) for a, t in state["goal_tokens"].items()},
                   next_goal_token=int(state["next_goal_token"]),
                   goals_out={int(t): [str(g[0]), str(g[1]), None if g[2] is None else dict(g[2])]
                              for t, g in state["goals_out"].items()},
                   results=[(str(a), int(t), bool(ok), str(why)) for a, t, ok, why in state["results"]],
                   results_applied=int(state["results_applied"]),
                   frontier={str(t): [int(key[0]), int(key[1])] for t, key in state["frontier"].items()})
