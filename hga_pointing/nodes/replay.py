"""replay: publishes a recorded bag again, with its original timing and QoS.

Each topic gets a publisher with the reliability and durability its
publishers offered when it was recorded (latched topics stay latched) and
the graph's depth for it (:mod:`hga_pointing.topics`), raised to
``resend_depth`` on the volatile reliable topics and to ``latched_depth`` on the
latched ones (:func:`replay_qos`).  The CDR bytes are
published as recorded.  Timing, selection, offsets, loop and gap shortening
are :mod:`hga_pointing.bag.replay`; with ``publish_clock`` this node
publishes ``/clock`` = bag time (sim time when recorded on the sim time
base), so a node with use_sim_time processes the pass as if live.

Messages are published from a worker thread that sleeps until each due
time; the executor keeps serving diagnostics and parameters.  The worker
first reads up to ``read_ahead_messages`` of the bag into memory
(:class:`~hga_pointing.bag.replay.ReadAhead`), and the due times of a bag
read whole, so that a fast replay spends its time publishing.  After the
last message it waits until the subscribers have acknowledged every
reliable message (``drain_timeout_s`` at most) and, without ``loop``,
lingers ``linger_s`` and stops.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg

from hga_pointing import topics
from hga_pointing.bag.reader import BagMessage, BagReader, TopicInfo
from hga_pointing.bag.replay import (
    CLOCK_TOPIC,
    ReadAhead,
    ReplayOptions,
    Scheduled,
    clock_between,
    parse_topic_list,
    schedule,
)
from hga_pointing.errors import BagError, ConfigError
from hga_pointing.nodes.common import HgaNode, ParamSpec, qos_profile
from hga_pointing.nodes.process import run_node
from hga_pointing.nodes.recorder import message_class

READ_AHEAD_MESSAGES = 100000
"""Default read-ahead of the replay, messages (a pass bag holds about 15,000, some 5 MB)."""
RESEND_DEPTH = 10000
"""Default keep-last depth of the replay's volatile reliable publishers (the recorder's
subscription depth: a bag's pass holds a few thousand messages per topic)."""


PARAMS = (
    ParamSpec("bag", "", "bag directory (or .mcap file) to replay", read_only=True),
    ParamSpec("rate", 1.0, "playback speed factor (2.0: twice as fast as recorded)", 0.001, 1.0e6, read_only=True),
    ParamSpec("start_offset_s", 0.0, "skip this much bag time after the bag start, s", 0.0, 1.0e9, read_only=True),
    ParamSpec("stop_offset_s", 0.0, "stop at this bag time after the bag start, s (0: the end)", 0.0, 1.0e9,
              read_only=True),
    ParamSpec("include", "", "topic globs to replay, comma-separated (empty: all)", read_only=True),
    ParamSpec("exclude", "", "topic globs not to replay, comma-separated", read_only=True),
    ParamSpec("loop", False, "start again after the last message", read_only=True),
    ParamSpec("max_gap_s", 10.0, "bag-time gaps longer than this are shortened to it, s (0: keep)", 0.0, 1.0e9,
              read_only=True),
    ParamSpec("publish_clock", False, "publish /clock from bag time (the bag's /clock is not replayed)",
              read_only=True),
    ParamSpec("clock_period_s", 0.01, "wall period of /clock updates between messages, s", 0.001, 1.0,
              read_only=True),
    ParamSpec("start_delay_s", 0.5, "wall time from creating the publishers to the first message, s", 0.0, 60.0,
              read_only=True),
    ParamSpec("wait_for_topics", "", "topics that must have a subscriber before the replay starts, comma-separated",
              read_only=True),
    ParamSpec("wait_timeout_s", 10.0, "longest wait for those subscribers, s", 0.0, 600.0, read_only=True),
    ParamSpec("allow_unclosed", True, "replay an unclosed or damaged bag up to its damage (with a warning)",
              read_only=True),
    ParamSpec("exit_when_done", True, "stop the node after the last message (never with loop)", read_only=True),
    ParamSpec("linger_s", 1.0, "keep the publishers this long after the last message, s", 0.0, 3600.0,
              read_only=True),
    ParamSpec("drain_timeout_s", 10.0, "after the last message, wait this long at most for the subscribers to "
              "acknowledge every reliable message, s", 0.0, 3600.0, read_only=True),
    ParamSpec("read_ahead_messages", READ_AHEAD_MESSAGES, "messages read into memory before the first one is "
              "published (while the replay waits for its subscribers); a bag with no more is read once, also "
              "when looping; 0: read as it plays", 0, 100000000, read_only=True),
    ParamSpec("resend_depth", RESEND_DEPTH, "keep-last depth of the volatile reliable publishers (how many samples "
              "each can still resend)", 1, 1000000, read_only=True),
    ParamSpec("latched_depth", RESEND_DEPTH, "keep-last depth of the latched (transient-local) publishers: how many "
              "samples each can still resend, and how many past ones a subscriber joining during the replay "
              "receives (1: the last only, as in the graph, but a subscriber that falls behind an as-fast-as-"
              "possible replay can then miss latched samples)", 1, 1000000, read_only=True),
)


def replay_qos(topic: TopicInfo, resend_depth: int = RESEND_DEPTH, latched_depth: int = RESEND_DEPTH) -> QoSProfile:
    """Reliability and durability as recorded; depth from the graph's table (1000 / 1 if unknown).

    A reliable topic gets at least ``resend_depth`` (volatile) or ``latched_depth``
    (transient-local): a writer's depth is not matched against its readers' (history is not a
    request-offered policy), and it is what the writer can still resend, so an
    as-fast-as-possible replay does not overwrite a sample the transport dropped before it could
    be repaired.  On a latched topic it is also what a subscriber joining during the replay
    receives: the last ``latched_depth`` samples, where the graph's writer hands over its last
    one.  (rosbag2's player does not keep the recorded depth either: it offers its default
    keep-last 10.)"""
    offers = topic.offered_qos
    reliable = not offers or all(o.reliability == "reliable" for o in offers)
    latched = bool(offers) and all(o.durability == "transient_local" for o in offers)
    try:
        depth = qos_profile(topics.by_name(topic.name).qos).depth
    except KeyError:
        depth = 1 if latched else 1000
    if reliable:
        depth = max(depth, latched_depth if latched else resend_depth)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class ReplayNode(HgaNode):
    def __init__(self) -> None:
        super().__init__("replay", "infrastructure", PARAMS, use_sim_time=False)
        bag_path = self.param("bag")
        if not bag_path:
            raise ConfigError("bag: give the bag directory or .mcap file to replay (-p bag:=PATH)")
        try:
            self.options = ReplayOptions(
                rate=float(self.param("rate")), start_offset_s=float(self.param("start_offset_s")),
                stop_offset_s=float(self.param("stop_offset_s")), include=parse_topic_list(self.param("include")),
                exclude=parse_topic_list(self.param("exclude")), loop=bool(self.param("loop")),
                max_gap_s=float(self.param("max_gap_s")), publish_clock=bool(self.param("publish_clock")))
            self.bag = BagReader(Path(bag_path).expanduser(), allow_unclosed=bool(self.param("allow_unclosed")))
        except BagError as exc:
            raise ConfigError(f"bag: {exc}") from None
        if not self.bag.info.closed:
            self.get_logger().warning(f"replaying what is readable of a bag that is not whole: "
                                      f"{'; '.join(self.bag.info.problems)}")
        self._replay_pubs: dict[str, Any] = {}
        self._unplayable: dict[str, str] = {}
        for topic in self.bag.info.topics.values():
            if self.options.selects(topic.name):
                self._advertise(topic)
        self._clock_pub = (self.create_publisher(ClockMsg, CLOCK_TOPIC, qos_profile(topics.CLOCK.qos))
                           if self.options.publish_clock else None)
        self._last_clock_ns: int | None = None
        self._clock_period_s = float(self.param("clock_period_s"))  # read-only: read once, not per message
        self.published: dict[str, int] = {name: 0 for name in self._replay_pubs}
        self.loops = 0
        self.max_lateness_s = 0.0
        self._first_publish_s = self._last_publish_s = 0.0
        self._lateness_sum_s = 0.0
        self.done = False
        self._stop = threading.Event()
        self._worker = threading.Thread(target=self._run, name="replay", daemon=True)
        self._worker.start()
        self.get_logger().info(
            f"replaying {self.bag.path}: {len(self._replay_pubs)} topics, {self.bag.info.message_count} messages, "
            f"{self.bag.info.duration_s:.3f} s of bag time at rate {self.options.rate}")

    def _advertise(self, topic: TopicInfo) -> None:
        try:
            msg_type = message_class(topic.type_name)
        except BagError as exc:
            self._unplayable[topic.name] = str(exc)
            self.get_logger().error(f"cannot replay {topic.name}: {exc}")
            return
        qos = replay_qos(topic, int(self.param("resend_depth")), int(self.param("latched_depth")))
        self._replay_pubs[topic.name] = self.create_publisher(msg_type, topic.name, qos)

    # -- the worker ------------------------------------------------------------------------
    def _run(self) -> None:
        try:
            selected = sorted(self._replay_pubs)
            source = ReadAhead(lambda: self.bag.messages(topics=selected), int(self.param("read_ahead_messages")))
            self._wait_for_subscribers()
            if self._stop.wait(float(self.param("start_delay_s"))):
                return
            self.mark_running("publishing the bag")
            self._play(source)
            total = sum(self.published.values())
            span_s = self._last_publish_s - self._first_publish_s
            self.get_logger().info(
                f"published {total} messages in {span_s:.3f} s of wall time"
                + (f" ({total / span_s:.0f} messages/s)" if total > 1 and span_s > 0 else ""))
            self._await_acknowledgements()
        except Exception as exc:  # noqa: BLE001 - a failed replay is reported, not a silent thread death
            self.health.level, self.health.message = DiagnosticStatus.ERROR, f"replay failed: {exc}"
            self.get_logger().error(f"replay failed: {exc}")
        self.done = True
        if self.param("exit_when_done") and not self._stop.is_set():
            if not self._stop.wait(float(self.param("linger_s"))):
                self.context.try_shutdown()

    def _await_acknowledgements(self) -> None:
        """After the last message, wait (up to ``drain_timeout_s`` in all) until the subscribers
        have acknowledged every reliable message: a fast replay ends ahead of its subscribers,
        and the samples they have not received yet would die with this process's writers."""
        deadline = time.monotonic() + float(self.param("drain_timeout_s"))
        for name, publisher in sorted(self._replay_pubs.items()):
            left_s = deadline - time.monotonic()
            if self._stop.is_set() or left_s <= 0 or not publisher.wait_for_all_acked(Duration(seconds=left_s)):
                if not self._stop.is_set():
                    self.get_logger().warning(f"{name}: not every message was acknowledged within "
                                              f"{self.param('drain_timeout_s')} s after the last one")
                return

    def _wait_for_subscribers(self) -> None:
        wanted = [t for t in parse_topic_list(self.param("wait_for_topics")) if t in self._replay_pubs]
        deadline = time.monotonic() + float(self.param("wait_timeout_s"))
        while wanted and time.monotonic() < deadline and not self._stop.is_set():
            wanted = [t for t in wanted if self._replay_pubs[t].get_subscription_count() == 0]
            self._stop.wait(0.02)
        if wanted:
            self.get_logger().warning(f"starting without subscribers on {', '.join(wanted)}")

    def _play(self, source: ReadAhead[BagMessage]) -> None:
        """Publish each message at its due time.  One pass of this loop per message: an as-fast-
        as-possible replay spends in it what it does not spend in ``publish`` (so the lookups are
        local, and the sleep is entered only for a message not due yet)."""
        items: Iterable[Scheduled[BagMessage]] = schedule(source, lambda m: m.log_time_ns, self.options,
                                                          self.bag.info.start_ns)
        if source.whole and source.failure is None and not self.options.loop:
            items = list(items)  # due times too, before the first publish (a damaged bag: as it plays)
        start = time.monotonic()
        self._first_publish_s = self._last_publish_s = start
        publishers, published, monotonic = self._replay_pubs, self.published, time.monotonic
        clock = self._clock_pub is not None
        previous: Scheduled[BagMessage] | None = None
        for item in items:
            now_s = monotonic() - start
            if now_s < item.due_s:
                if not self._sleep_until(start, previous, item):
                    self._last_publish_s = start + now_s  # just after the previous publish
                    return
                now_s = monotonic() - start
            if previous is None:
                self._first_publish_s = start + now_s
            elif item.loop_index != previous.loop_index:
                self.loops += 1
            message = item.item
            if clock:
                self._publish_clock(item.bag_time_ns)
            publishers[message.topic].publish(message.data)
            published[message.topic] += 1
            if now_s > item.due_s:
                lateness = now_s - item.due_s
                self._lateness_sum_s += lateness
                if lateness > self.max_lateness_s:
                    self.max_lateness_s = lateness
            previous = item
        self._last_publish_s = monotonic()

    def _sleep_until(self, start: float, previous: Scheduled[BagMessage] | None,
                     item: Scheduled[BagMessage]) -> bool:
        """Wait for a message's due time, publishing /clock meanwhile; False if stopped."""
        period = self._clock_period_s if self._clock_pub else 0.05
        while True:
            now_s = time.monotonic() - start
            remaining = item.due_s - now_s
            if remaining <= 0.0:
                return True
            if self._clock_pub is not None and previous is not None:
                self._publish_clock(clock_between(previous, item, now_s, self.options.rate))
            if self._stop.wait(min(remaining, period)):
                return False

    def _publish_clock(self, bag_time_ns: int) -> None:
        """/clock at ``bag_time_ns``, unless it already reads that (messages logged at the same
        time, as a tick's topics are, share one /clock: a repeat tells a subscriber nothing and
        would double the publishes of an as-fast-as-possible replay)."""
        assert self._clock_pub is not None
        if bag_time_ns == self._last_clock_ns:
            return
        self._last_clock_ns = bag_time_ns
        msg = ClockMsg()
        msg.clock.sec, msg.clock.nanosec = divmod(int(bag_time_ns), 1_000_000_000)
        self._clock_pub.publish(msg)

    # -- diagnostics ---------------------------------------------------------------------------
    def fill_diagnostics(self, health: Any) -> None:
        total = sum(self.published.values())
        health.values.update({
            "bag": str(self.bag.path),
            "bag_closed": str(self.bag.info.closed),
            "published": str(total),
            "loops": str(self.loops),
            "max_lateness_s": f"{self.max_lateness_s:.4f}",
            "mean_lateness_s": f"{self._lateness_sum_s / total:.4f}" if total else "0",
            "unplayable": "; ".join(f"{t}: {r}" for t, r in sorted(self._unplayable.items())),
            "done": str(self.done),
        })
        for topic, count in sorted(self.published.items()):
            health.values[f"topic {topic}"] = str(count)
        if health.level == DiagnosticStatus.ERROR:
            return
        if not self.bag.info.closed or self._unplayable:
            health.level = DiagnosticStatus.WARN
            health.message = "bag not whole: " + "; ".join(self.bag.info.problems + list(self._unplayable.values()))
        else:
            health.level = DiagnosticStatus.OK
            health.message = "done" if self.done else "replaying"

    def close(self) -> None:
        """Stop the worker (called by run_node on stop)."""
        self._stop.set()
        self._worker.join(timeout=5.0)


def main() -> int:
    return run_node(ReplayNode)


if __name__ == "__main__":
    raise SystemExit(main())
