"""recorder: records every topic of the graph into one bag per calibration pass.

Discovers topics every ``discovery_period_s`` (wall), including those that
appear later, and subscribes to each with ``raw=True`` (CDR bytes are
written as received, never decoded), matching its publishers' offered
reliability and durability (so latched topics are received) with a large
keep-last depth (DDS does not report the publishers' depth).  The offered
profiles and the live type hash go into the bag.  It takes what has arrived
on every topic at each /clock message and at each flush check, in the order
it was published (:meth:`RecorderNode.take_all`).

Everything else is pure: :class:`hga_pointing.bag.recorder.CampaignRecorder`
(segments, bags, index, drop counting; the time base is documented there),
:mod:`hga_pointing.bag.writer` (the SIGKILL flush bound) and
:mod:`hga_pointing.bag.passes` (split policy, directory names, index).
Output: ``<output_dir>/<campaign>/<segment>/`` plus
``<output_dir>/<campaign>/index.yaml``.

Stop it with SIGINT or SIGTERM: the open bag is closed (metadata.yaml).  A
SIGKILL leaves it unclosed; a restarted recorder repairs it and continues
into a new split.
"""

from __future__ import annotations

import fnmatch
import importlib
import re
import time
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.callback_groups import CallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hga_pointing import topics
from hga_pointing.bag.format import INFINITE_NS, OfferedQos
from hga_pointing.bag.recorder import LOG_TIME_BASES, CampaignRecorder, RecorderOptions
from hga_pointing.bag.replay import parse_topic_list
from hga_pointing.bag.split_file import COMPRESSIONS, TopicSpec
from hga_pointing.bag.writer import flush_loss_bound_s
from hga_pointing.errors import BagError, ConfigError
from hga_pointing.nodes.common import HgaNode, ParamSpec
from hga_pointing.nodes.process import run_node

PARAMS = (
    ParamSpec("output_dir", "bags", "root directory of the campaigns' bags", read_only=True),
    ParamSpec("campaign", "campaign", "campaign name: bags go to <output_dir>/<campaign>/", read_only=True),
    ParamSpec("discovery_period_s", 1.0, "wall period of graph discovery (topics that appear later), s",
              0.05, 60.0, read_only=True),
    ParamSpec("flush_period_s", 0.5, "flush once the oldest unflushed message is this old, wall s "
              "(a SIGKILL loses at most 1.25 x this)", 0.01, 10.0, read_only=True),
    ParamSpec("chunk_size_bytes", 524288, "MCAP chunk size, bytes", 1024, 67108864, read_only=True),
    ParamSpec("max_split_bytes", 0, "start a new split file beyond this size, bytes (0: never)", 0,
              1 << 50, read_only=True),
    ParamSpec("compression", "none", "MCAP chunk compression: none, zstd or lz4", read_only=True),
    ParamSpec("log_time", "sim", "log time base: sim (this node's /clock time, 0 before the first /clock) "
              "or wall (system time)", read_only=True),
    ParamSpec("include", "", "topic globs to record, comma-separated (empty: every topic)", read_only=True),
    ParamSpec("exclude", "", "topic globs never to record, comma-separated", read_only=True),
    ParamSpec("include_hidden", False, "also record hidden topics (a name part starting with '_')",
              read_only=True),
    ParamSpec("depth", 10000, "keep-last depth of every subscription", 1, 1000000, read_only=True),
    ParamSpec("repeat_latched", True, "write the last value of each latched topic at the start of each "
              "segment bag", read_only=True),
    ParamSpec("index_period_s", 2.0, "wall period of index.yaml updates, s", 0.1, 600.0, read_only=True),
    ParamSpec("fsync", False, "fsync at every flush (power-loss safety; SIGKILL needs none)", read_only=True),
)

_CAMPAIGN_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


def message_class(type_name: str) -> Any:
    """The Python message class of ``pkg/msg/Type`` (rosidl_runtime_py is not available).

    Raises:
        BagError: if the package or the type is not installed.
    """
    try:
        package, kind, name = type_name.split("/")
        return getattr(importlib.import_module(f"{package}.{kind}"), name)
    except (ValueError, ImportError, AttributeError) as exc:
        raise BagError(f"type {type_name}: not installed here ({exc})") from None


def offered_qos(profile: Any) -> OfferedQos:
    """An rclpy QoSProfile (from get_publishers_info_by_topic) as the bag records it."""
    def ns(duration: Any) -> int:
        return min(int(duration.nanoseconds), INFINITE_NS)

    return OfferedQos(
        history=profile.history.name.lower(),
        depth=int(profile.depth),
        reliability=profile.reliability.name.lower(),
        durability=profile.durability.name.lower(),
        deadline_ns=ns(profile.deadline),
        lifespan_ns=ns(profile.lifespan),
        liveliness=profile.liveliness.name.lower(),
        liveliness_lease_duration_ns=ns(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def subscription_qos(offers: tuple[OfferedQos, ...], depth: int) -> QoSProfile:
    """Reliable / transient-local only if every publisher offers it (so every one matches)."""
    reliable = bool(offers) and all(o.reliability == "reliable" for o in offers)
    latched = bool(offers) and all(o.durability == "transient_local" for o in offers)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def is_hidden(topic: str) -> bool:
    return any(part.startswith("_") for part in topic.split("/"))


TAKE_LIMIT = 10000
"""The most messages taken from one subscription at a time (the timers still run in a flood)."""


class _Polled(CallbackGroup):
    """The callback group of the recorded subscriptions: the executor never runs them, so it
    never builds a wait for one of their messages; the recorder takes what has arrived itself
    (:meth:`RecorderNode.take_all`).

    A wait costs the single-threaded executor a pass over every entity of the node, and the
    recorder, woken for nearly every message of a lockstep graph (a few per topic and step, each
    arriving on its own), spent most of its time there.  (The EventsExecutor, which has no such
    cost, fails on a subscription whose callback takes the message info, which the recorder
    needs.)
    """

    def can_execute(self, entity: Any) -> bool:
        return False

    def beginning_execution(self, entity: Any) -> bool:
        return False

    def ending_execution(self, entity: Any) -> None:
        pass


def _never_called(*_args: Any) -> None:
    raise AssertionError("a recorded subscription's messages are taken by the recorder, not the executor")


class _Receiver:
    """One recorded subscription, whose queued messages the recorder takes."""

    def __init__(self, topic: str, subscription: Any) -> None:
        self.topic = topic
        self.subscription = subscription

    def take(self, limit: int) -> list[tuple[str, bytes, dict[str, Any]]]:
        """Up to ``limit`` queued messages, in the order they arrived: (topic, CDR bytes, message info)."""
        sub = self.subscription
        taken: list[tuple[str, bytes, dict[str, Any]]] = []
        while len(taken) < limit:
            try:
                with sub.handle:
                    item = sub.handle.take_message(sub.msg_type, True)
            except Exception:  # noqa: BLE001 - handle destroyed or context gone: nothing more to take
                break
            if item is None:
                break
            taken.append((self.topic, item[0], item[1]))
        return taken


class RecorderNode(HgaNode):
    def __init__(self) -> None:
        super().__init__("recorder", "infrastructure", PARAMS)
        campaign = self.param("campaign")
        if not _CAMPAIGN_NAME.match(campaign):
            raise ConfigError(f"campaign: {campaign!r} must be a plain directory name "
                              f"(letters, digits, '_', '.', '-')")
        if self.param("compression") not in COMPRESSIONS:
            raise ConfigError(f"compression: must be one of {sorted(COMPRESSIONS)}, got {self.param('compression')!r}")
        if self.param("log_time") not in LOG_TIME_BASES:
            raise ConfigError(f"log_time: must be one of {LOG_TIME_BASES}, got {self.param('log_time')!r}")
        self._sim_time = self.param("log_time") == "sim"
        self._include = parse_topic_list(self.param("include"))
        self._exclude = parse_topic_list(self.param("exclude"))
        self._depth = int(self.param("depth"))
        flush_period_s = float(self.param("flush_period_s"))
        options = RecorderOptions(
            flush_period_s=flush_period_s, chunk_size_bytes=int(self.param("chunk_size_bytes")),
            max_split_bytes=int(self.param("max_split_bytes")), compression=self.param("compression"),
            repeat_latched=bool(self.param("repeat_latched")), log_time_base=self.param("log_time"),
            index_period_s=float(self.param("index_period_s")), fsync=bool(self.param("fsync")))
        self.campaign_dir = Path(self.param("output_dir")).expanduser().resolve() / campaign
        self.recording = CampaignRecorder(self.campaign_dir, campaign, options)
        self._recorded_subs: dict[str, _Receiver] = {}
        self._polled = _Polled()
        self._skipped: dict[str, str] = {}
        self._errors = 0
        self._last_error = ""
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(float(self.param("discovery_period_s")), self._discover, clock=wall)
        self.create_timer(flush_period_s / 4.0, self._tick, clock=wall)
        self.get_logger().info(
            f"recording campaign {campaign!r} into {self.campaign_dir} (log time {self.param('log_time')}, "
            f"flush every {flush_period_s} s: a SIGKILL loses at most {flush_loss_bound_s(flush_period_s):.3f} s)")
        self._discover()

    # -- discovery ----------------------------------------------------------------------
    def _wanted(self, topic: str) -> bool:
        if is_hidden(topic) and not self.param("include_hidden"):
            return False
        if self._include and not any(fnmatch.fnmatchcase(topic, g) for g in self._include):
            return False
        return not any(fnmatch.fnmatchcase(topic, g) for g in self._exclude)

    def _discover(self) -> None:
        for topic, _types in self.get_topic_names_and_types():
            if topic in self._skipped or not self._wanted(topic):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue  # their offered QoS decides ours: wait until one shows
            if topic in self._recorded_subs:
                self._widen(topic, publishers)
                continue
            try:
                self._subscribe(topic, publishers)
            except BagError as exc:
                self._skipped[topic] = str(exc)
                self.get_logger().error(f"not recording {topic}: {exc}")

    def _subscribe(self, topic: str, publishers: list[Any]) -> None:
        type_name = publishers[0].topic_type
        same_type = [p for p in publishers if p.topic_type == type_name]
        if len(same_type) != len(publishers):
            self.get_logger().warning(f"{topic}: publishers of several types; recording {type_name}")
        spec = TopicSpec.create(topic, type_name, [offered_qos(p.qos_profile) for p in same_type],
                                live_type_hash=str(same_type[0].topic_type_hash))
        msg_type = message_class(type_name)
        self.recording.add_topic(spec)
        receiver = _Receiver(topic, self._recorded_subscription(msg_type, topic,
                                                                subscription_qos(spec.offered_qos, self._depth)))
        self._recorded_subs[topic] = receiver
        self.mark_running("recording the graph")
        self.get_logger().info(f"recording {topic} [{type_name}]"
                               f"{' (latched)' if spec.latched else ''}")

    def _widen(self, topic: str, publishers: list[Any]) -> None:
        """Re-subscribe with weaker QoS if a new publisher offers less (else it would not match).

        Only ever weakens (reliable -> best effort, transient local ->
        volatile): re-subscribing transient-local would deliver the latched
        history again.  The bag keeps the offered QoS first recorded.
        """
        receiver = self._recorded_subs[topic]
        current = receiver.subscription.qos_profile
        needed = subscription_qos(tuple(offered_qos(p.qos_profile) for p in publishers), self._depth)
        weaker_reliability = (current.reliability == ReliabilityPolicy.RELIABLE
                              and needed.reliability == ReliabilityPolicy.BEST_EFFORT)
        weaker_durability = (current.durability == DurabilityPolicy.TRANSIENT_LOCAL
                             and needed.durability == DurabilityPolicy.VOLATILE)
        if not (weaker_reliability or weaker_durability):
            return
        profile = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self._depth,
                             reliability=needed.reliability if weaker_reliability else current.reliability,
                             durability=needed.durability if weaker_durability else current.durability)
        old = receiver.subscription
        self.take_all()
        receiver.subscription = self._recorded_subscription(old.msg_type, topic, profile)
        self.destroy_subscription(old)
        self.get_logger().warning(f"{topic}: a publisher offers {profile.reliability.name.lower()}/"
                                  f"{profile.durability.name.lower()}: re-subscribed to match it")

    def _recorded_subscription(self, msg_type: Any, topic: str, profile: QoSProfile) -> Any:
        """A raw subscription whose messages the recorder takes (:meth:`take_all`).

        The one of /clock is run by the executor, and takes everything else with its message:
        in sim time the messages of a step are then taken once per step, in one go.  The rest
        are never run (:class:`_Polled`): the flush timer takes them too, when no /clock comes.
        No event handler is made for them (rclpy's default ones, for an incompatible QoS or type,
        cannot fire: the QoS is the one the publishers offer, see :meth:`_widen`, and the type is
        the first one seen); their publishers are counted on /diagnostics from
        ``get_publisher_count``.
        """
        events = SubscriptionEventCallbacks(use_default_callbacks=False)
        if topic == topics.CLOCK.name:
            return Node.create_subscription(self, msg_type, topic, self._on_clock, profile, raw=True,
                                            event_callbacks=events)
        return Node.create_subscription(self, msg_type, topic, _never_called, profile, raw=True,
                                        event_callbacks=events, callback_group=self._polled)

    # -- messages ------------------------------------------------------------------------
    def _on_clock(self, data: bytes, info: Any) -> None:
        self.take_all((topics.CLOCK.name, data, info))

    def take_all(self, first: tuple[str, bytes, dict[str, Any]] | None = None, limit: int = TAKE_LIMIT) -> int:
        """Record what has arrived on every recorded topic (up to ``limit`` per topic), in the
        order it was published (source timestamps; a sort across topics, stable within one);
        returns how many."""
        batch = [] if first is None else [first]
        for receiver in list(self._recorded_subs.values()):
            batch.extend(receiver.take(limit))
        batch.sort(key=lambda item: int(item[2].get("source_timestamp") or 0))
        for topic, data, info in batch:
            self.on_message(topic, data, info)
        return len(batch)

    def on_message(self, topic: str, data: bytes, info: Any) -> None:
        """Record one message.  The wall log time is its receipt (the rmw's received timestamp);
        the sim one is this node's sim time now, within a step of its receipt (:meth:`take_all`)."""
        now_ns = time.time_ns()
        received_ns = int(info.get("received_timestamp") or now_ns)
        log_time_ns = self.get_clock().now().nanoseconds if self._sim_time else received_ns
        gid = info.get("publisher_gid")
        try:
            self.recording.record(topic, data, log_time_ns, int(info.get("source_timestamp") or log_time_ns),
                                  bytes(gid["data"]) if gid else None, info.get("publication_sequence_number"),
                                  waited_s=max(0.0, (now_ns - received_ns) * 1e-9))
        except (BagError, OSError) as exc:
            self._error(f"writing {topic}: {exc}")

    def _tick(self) -> None:
        self.take_all()
        try:
            self.recording.tick()
        except (BagError, OSError) as exc:
            self._error(f"flushing: {exc}")

    def _error(self, reason: str) -> None:
        self._errors += 1
        if reason != self._last_error:
            self.get_logger().error(reason)
        self._last_error = reason

    # -- diagnostics ---------------------------------------------------------------------
    def fill_diagnostics(self, health: Any) -> None:
        health.values.update(self.recording.diagnostics())
        health.values["campaign_dir"] = str(self.campaign_dir)
        for topic, receiver in self._recorded_subs.items():
            health.values[f"{topic}.publishers"] = str(receiver.subscription.get_publisher_count())
        health.values["skipped"] = "; ".join(f"{t}: {r}" for t, r in sorted(self._skipped.items()))
        health.values["write_errors"] = str(self._errors)
        lost = self.recording.total_lost()
        if self._errors:
            health.level, health.message = DiagnosticStatus.ERROR, f"write errors: {self._last_error}"
        elif lost:
            health.level = DiagnosticStatus.WARN
            health.message = f"{lost} message(s) lost (sequence gaps; per topic below)"
        elif self._skipped:
            health.level, health.message = DiagnosticStatus.WARN, f"{len(self._skipped)} topic(s) not recorded"
        else:
            health.level = DiagnosticStatus.OK
            health.message = f"recording {len(self._recorded_subs)} topics"

    def close(self) -> None:
        """Record what is still queued, close the open bag (metadata.yaml) and the index.

        Called by run_node on SIGINT/SIGTERM.
        """
        drained = self.take_all(limit=1 << 30)
        if drained:
            self.get_logger().info(f"recorded {drained} queued message(s) while stopping")
        try:
            self.recording.close()
        except (BagError, OSError) as exc:
            self.get_logger().error(f"closing the bag failed: {exc}")


def main() -> int:
    return run_node(RecorderNode)


if __name__ == "__main__":
    raise SystemExit(main())
