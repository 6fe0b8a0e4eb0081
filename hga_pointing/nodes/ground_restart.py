"""How the calibration node continues after it was killed: its journal, replayed; what it lost, asked again.

The node saves its state now and then; in lockstep it also keeps a journal
(:mod:`hga_pointing.sequencing.journal`) of every input it took, every Slew goal
(written before the goal leaves), every Slew result and every step it ran.  A
node that resumes from the state file:

1. replays the journal after the state: the inputs are taken again, the steps
   run again on them with nothing published or sent (the killed node did that),
   so the loop, the step counts and the goals in flight are the killed node's;
2. asks the writers of its inputs (``~/resend``, ``hga_msgs/srv/Resend``) for
   what they published after the newest message it holds: what the killed node
   had received but not yet journaled, or not yet received, died with it, the
   topics being volatile.  Steps wait meanwhile (``lockstep_hold``), and live
   messages are held, then taken after the resent ones;
3. asks the APS for the result of every goal sent and not yet answered (the
   action's ``get_result`` service, by the goal's UUID, which the restarted
   node knows: :meth:`~hga_pointing.sequencing.shell_state.ShellState.goal_uuid`): the APS answered the killed
   node.  A goal the APS does not know (it left the killed node's journal but not
   the process) is sent now, with the same UUID.

The step the clock holds is then run as the killed node would have run it: a
goal that node had sent in it is not sent again (the journal has it), but counted.
Free-running there is no journal, and a resumed node does the third only.
"""

from __future__ import annotations

import base64
import math
import time
from typing import TYPE_CHECKING, Any

from action_msgs.msg import GoalStatus
from rclpy.clock import Clock, ClockType
from rclpy.serialization import deserialize_message, serialize_message

from hga_msgs.action import Slew
from hga_msgs.srv import Resend
from hga_pointing import topics
from hga_pointing.errors import HgaError
from hga_pointing.nodes.common import LOST_MESSAGE_WAIT_S, MATCH_SETTLE_S
from hga_pointing.sequencing.journal import Journal, read_journal
from hga_pointing.sim.lockstep import STAMP_RESOLUTION_S

if TYPE_CHECKING:
    from hga_pointing.nodes.calibration import CalibrationNode

ASK_AGAIN_S = 3.0
"""Wall seconds after which a resend or result request not yet answered is sent again (the
answers are the same; a second one is ignored)."""


class GroundRestart:
    """The calibration node's journal, and its continuation of a node that was killed.

    Args:
        node: the calibration node.
        input_types: its input topics and their message types.
    """

    def __init__(self, node: CalibrationNode, input_types: dict[str, Any]) -> None:
        self.node = node
        self.input_types = input_types
        self.replaying = False
        """True while the journal is replayed: the node takes, runs and counts, and sends nothing."""
        self.serial = 0
        """Serial of the last journal entry the state includes."""
        self.journal: Journal | None = None
        self._again: dict[int, bool] = {}
        """Goals the killed node journaled in the step it did not answer: token -> sent (False: it
        found no APS server).  The step runs again and meets them (:meth:`goal_again`)."""
        self._held: dict[str, list[Any]] | None = None
        """While recovering, the live input messages held per topic not recovered yet."""
        self._asked: dict[str, tuple[float, list[Any]]] = {}
        """Per input topic, when its writers were last asked (wall, monotonic s) and their answers."""
        self._since_s = 0.0
        self._timer: Any = None
        self._results_client: Any = None
        self._inherited: set[int] = set()
        """The goals in flight when the killed node died (asked for their results once)."""
        self._results_asked: dict[int, float] = {}
        """When (wall, monotonic s) each inherited goal's result was last asked for."""
        self._ready_since: dict[int, float] = {}
        state_path = node.state_path
        self.path = (state_path.with_name(state_path.name + ".journal")
                     if state_path is not None and node.lockstep is not None else None)

    # --- the journal as the node goes ------------------------------------------------
    @property
    def _writing(self) -> bool:
        return self.journal is not None and not self.replaying

    def journal_input(self, topic: str, msg: Any) -> None:
        if self._writing:
            assert self.journal is not None
            self.journal.append({"in": topic, "cdr": base64.b64encode(serialize_message(msg)).decode()})

    def journal_goal(self, token: int, axis: str, goal_id: str, fields: dict[str, Any], sent: bool) -> None:
        if self._writing:
            assert self.journal is not None
            self.journal.append({"goal": token, "axis": axis, "uuid": goal_id, "fields": fields, "sent": sent})

    def journal_result(self, axis: str, token: int, success: bool, reason: str) -> None:
        if self._writing:
            assert self.journal is not None
            self.journal.append({"res": token, "axis": axis, "ok": success, "why": reason})

    def journal_step(self, now_s: float, gate: dict[str, Any]) -> None:
        """Step ``now_s`` has run and its outputs are out; ``gate`` is the step gate as it ran it."""
        self._again.clear()
        if self._writing:
            assert self.journal is not None
            self.journal.append({"step": gate["last_index"], "t": now_s, "gate": gate,
                                 "counts": self.node.lockstep_counts()})

    def goal_again(self, token: int) -> bool | None:
        """Whether the killed node had sent goal ``token`` (None: it had not journaled it)."""
        return self._again.pop(token, None)

    def to_state(self) -> dict[str, Any]:
        """What the saved state holds of the journal."""
        return {"journal_serial": None if self.journal is None else self.journal.serial,
                "goals_again": {str(t): sent for t, sent in self._again.items()}}

    def restore(self, node_state: dict[str, Any]) -> None:
        self.serial = int(node_state.get("journal_serial") or 0)
        self._again = {int(t): bool(sent) for t, sent in (node_state.get("goals_again") or {}).items()}

    def saved(self) -> None:
        """A state including every entry so far is on disk: the journal starts again."""
        if self.journal is not None:
            self.journal.clear()

    # --- continuing a killed node -----------------------------------------------------
    def start(self, resumed: bool, replayable: bool) -> None:
        """Open the journal; after a resume (``resumed``), replay it (when the state can be
        continued from it: ``replayable``) and recover what the killed node lost."""
        node = self.node
        log = node.get_logger()
        if self.path is not None:
            entries: list[dict[str, Any]] = []
            last = self.serial
            if resumed and replayable:
                entries, last, note = read_journal(self.path, self.serial)
                if note:
                    log.warning(note)
            elif self.path.is_file():
                log.info(f"journal {self.path}: not of the state resumed from; emptied")
            self.journal = Journal(self.path, last)
            if entries:
                self._replay(entries)
            else:
                self.journal.clear()
        if not resumed:
            return
        if node.lockstep is not None and replayable:
            node.lockstep.reopen_last()
            node.lockstep_hold = "recovering the inputs the killed node had not journaled"
            self._held = {topic: [] for topic in self.input_types}
            self._since_s = time.monotonic()
        self._inherited = set(node.book.goals_out)
        self._results_client = node.create_client(Slew.Impl.GetResultService,
                                                  f"{topics.SLEW_ACTION}/_action/get_result")
        self._timer = node.create_timer(0.1, self._recover, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _replay(self, entries: list[dict[str, Any]]) -> None:
        node = self.node
        assert node.lockstep is not None
        counts = {"in": 0, "step": 0, "goal": 0, "res": 0}
        self.replaying = True
        try:
            for entry in entries:
                try:
                    self._replay_entry(entry, counts)
                except (KeyError, TypeError, ValueError, RuntimeError) as exc:
                    raise HgaError(f"journal {self.path}, entry {entry.get('n')}: cannot be replayed "
                                   f"({type(exc).__name__}: {exc}); move it and the state file aside to "
                                   "start afresh") from exc
        finally:
            self.replaying = False
        node.get_logger().info(
            f"journal {self.path}: replayed {counts['in']} inputs, {counts['step']} steps (to "
            f"{node.resumed_tick_s:.1f} s), {counts['goal']} goals and {counts['res']} results")

    def _replay_entry(self, entry: dict[str, Any], counts: dict[str, int]) -> None:
        node = self.node
        assert node.lockstep is not None
        if "in" in entry:
            topic = entry["in"]
            node.take_input(topic, deserialize_message(base64.b64decode(entry["cdr"]), self.input_types[topic]))
            counts["in"] += 1
        elif "goal" in entry:
            token = int(entry["goal"])
            self._again[token] = bool(entry["sent"])
            if entry["sent"]:
                node.book.goals_out[token] = [str(entry["axis"]), str(entry["uuid"]), dict(entry["fields"])]
            counts["goal"] += 1
        elif "res" in entry:
            node.result_in(str(entry["axis"]), int(entry["res"]), bool(entry["ok"]), str(entry["why"]))
            counts["res"] += 1
        elif "step" in entry:
            node.lockstep.restore(entry["gate"])
            node.run_tick(float(entry["t"]))
            node.restore_lockstep_counts(entry["counts"])
            node.resumed_tick_s = float(entry["t"])
            self._again.clear()
            counts["step"] += 1
        else:
            raise ValueError(f"unknown entry {sorted(entry)}")

    def hold_input(self, topic: str, msg: Any) -> bool:
        """True if ``msg`` is held until ``topic`` is recovered (the resent messages go first)."""
        if self._held is not None and topic in self._held:
            self._held[topic].append(msg)
            return True
        return False

    def _settled(self, client: Any) -> bool:
        """The service has been ready for :data:`MATCH_SETTLE_S`: a request sent sooner can be lost,
        the server's side of the match coming a little after the client's."""
        if not client.service_is_ready():
            self._ready_since.pop(id(client), None)
            return False
        since = self._ready_since.setdefault(id(client), time.monotonic())
        return time.monotonic() - since >= MATCH_SETTLE_S

    def _recover(self) -> None:
        """Ask each input's writers for what the killed node lost, and each goal's result; ask again
        what has not been answered after :data:`ASK_AGAIN_S` (a request can be lost to discovery)."""
        node = self.node
        self._ask_results()
        if self._held is None:
            if not self._unanswered():
                node.destroy_timer(self._timer)
            return
        now = time.monotonic()
        waited_s = now - self._since_s
        for topic in list(self._held):
            asked = self._asked.get(topic)
            if asked is not None and (not asked[1] or all(f.done() for f in asked[1]) or now - asked[0] < ASK_AGAIN_S):
                continue
            me = (node.get_namespace(), node.get_name())
            writers = [i for i in node.get_publishers_info_by_topic(topic) if (i.node_namespace, i.node_name) != me]
            clients = [node.resend_client(f"{i.node_namespace.rstrip('/')}/{i.node_name}/resend") for i in writers]
            if writers and all(self._settled(c) for c in clients):
                request = Resend.Request(topic=topic)
                request.after.sec, request.after.nanosec = divmod(self._after_ns(topic), 1_000_000_000)
                self._asked[topic] = (now, [c.call_async(request) for c in clients])
            elif waited_s > LOST_MESSAGE_WAIT_S and asked is None:
                node.get_logger().warning(
                    f"{topic}: no writer of it answered {'~/resend' if writers else '(none found)'} within "
                    f"{LOST_MESSAGE_WAIT_S:g} s (wall); what the killed node had not journaled of it is lost")
                self._asked[topic] = (now, [])
        for topic, (_, futures) in list(self._asked.items()):
            if topic in self._held and (all(f.done() for f in futures) or waited_s > 2.0 * LOST_MESSAGE_WAIT_S):
                self._take_resent(topic, futures)
        if not self._held:
            self._held = None
            node.get_logger().info("recovered the inputs the killed node had not journaled; stepping on")
            node.release_lockstep_hold()

    def _after_ns(self, topic: str) -> int:
        """From when (stamp, ns) the killed node may have lost messages of ``topic``: after the
        newest it took, or, if it took none, from the last step it ran (what was sent before,
        it never waited for: it had joined later)."""
        taken = self.node.book.frontier.get(topic)
        if taken is not None:
            return taken[0]
        current = self.node.lockstep.current if self.node.lockstep is not None else None
        return 0 if current is None else max(0, round(current.time_s * 1e9) - round(STAMP_RESOLUTION_S * 1e9))

    def _take_resent(self, topic: str, futures: list[Any]) -> None:
        node = self.node
        assert self._held is not None
        msg_type = self.input_types[topic]
        resent: list[Any] = []
        for future in futures:
            response = future.result() if future.done() else None
            if response is None:
                node.get_logger().warning(f"{topic}: a writer asked for what the killed node lost never answered")
                continue
            if not response.complete:
                node.get_logger().warning(f"{topic}: {response.reason}; the oldest of them are lost")
            data = bytes(response.data)
            offset = 0
            for size in response.sizes:
                resent.append(deserialize_message(data[offset:offset + size], msg_type))
                offset += size
        resent.sort(key=lambda m: (m.header.stamp.sec, m.header.stamp.nanosec))
        held = self._held.pop(topic)
        taken = 0
        for msg in (*resent, *held):
            taken += node.take_input(topic, msg, resent=True)
        if resent:
            node.get_logger().info(f"{topic}: {len(resent)} message(s) resent by its writer, {taken} taken "
                                   f"with the {len(held)} held")

    def _unanswered(self) -> dict[int, list[Any]]:
        """The goals in flight at the kill whose result has not come yet."""
        return {t: g for t, g in self.node.book.goals_out.items() if t in self._inherited}

    def _ask_results(self) -> None:
        client = self._results_client
        if client is None or not self._unanswered() or not self._settled(client):
            return
        now = time.monotonic()
        for token, (axis, goal_id, fields) in self._unanswered().items():
            if now - self._results_asked.get(token, -math.inf) < ASK_AGAIN_S:
                continue
            request = Slew.Impl.GetResultService.Request()
            request.goal_id.uuid = list(bytes.fromhex(goal_id))
            self._results_asked[token] = now
            client.call_async(request).add_done_callback(
                lambda f, axis=axis, token=token, goal_id=goal_id, fields=fields:
                self._result(f, axis, token, goal_id, fields))

    def _result(self, future: Any, axis: str, token: int, goal_id: str, fields: dict[str, Any] | None) -> None:
        node = self.node
        response = future.result()
        if response is None or token not in self._inherited or token not in node.book.goals_out:
            return  # answered already (the request was sent again), or sent again itself
        if response.status == GoalStatus.STATUS_UNKNOWN and fields is None:
            node.book.goals_out.pop(token, None)  # abandoned, and the APS has forgotten it (it restarted)
            return
        if response.status == GoalStatus.STATUS_UNKNOWN:
            node.get_logger().warning(f"the APS holds no goal {goal_id} ({axis}, sent before the restart): "
                                      "sent again with the same UUID")
            self._inherited.discard(token)  # its result now comes to the action client
            node.send_goal(axis, token, goal_id, fields)
            return
        node.get_logger().info(f"result of goal {goal_id} ({axis}, sent before the restart) asked and received")
        node.result_in(axis, token, bool(response.result.success), str(response.result.reason))
