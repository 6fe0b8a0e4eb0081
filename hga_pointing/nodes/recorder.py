"""recorder: records every topic of the graph into one bag per calibration pass.

Discovers topics every ``discovery_period_s`` (wall), including those that
appear later, and subscribes to each with ``raw=True`` (CDR bytes are
written as received, never decoded), matching its publishers' offered
reliability and durability (so latched topics are received) with a large
keep-last depth (DDS does not report the publishers' depth).  The offered
profiles and the live type hash go into the bag.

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
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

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


DRAIN_BATCH = 500
"""Messages taken per callback beyond the one the executor delivered."""


def _recorded_events() -> SubscriptionEventCallbacks:
    """The events of a recorded subscription: its matches only (counted on /diagnostics).

    rclpy's default handlers (an incompatible QoS, an incompatible type) are left out.  Each
    is one more entity in every wait of the executor, and the recorder, which waits once
    for nearly every message, spent most of its time building those waits.  Neither event
    can happen here: the subscription takes the QoS its publishers offer (:meth:`RecorderNode._widen`),
    and one type per topic (a second is named in a warning).
    """
    return SubscriptionEventCallbacks(use_default_callbacks=False)


class _Receiver:
    """Subscription callback of one topic (two arguments: rclpy passes the message info).

    The executor's per-callback overhead dominates at high rates, so each
    callback also takes what else is queued on its subscription (up to
    :data:`DRAIN_BATCH`), in order.
    """

    def __init__(self, node: RecorderNode, topic: str) -> None:
        self._node = node
        self._topic = topic
        self.subscription: Any = None

    def __call__(self, data: bytes, info: Any) -> None:
        self._node.on_message(self._topic, data, info)
        self.drain(DRAIN_BATCH)

    def drain(self, limit: int) -> int:
        """Take and record up to ``limit`` queued messages; return how many."""
        sub = self.subscription
        taken = 0
        if sub is None:
            return 0
        while taken < limit:
            try:
                with sub.handle:
                    item = sub.handle.take_message(sub.msg_type, True)
            except Exception:  # noqa: BLE001 - handle destroyed or context gone: nothing more to take
                return taken
            if item is None:
                return taken
            self._node.on_message(self._topic, item[0], item[1])
            taken += 1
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
        self._recorded_subs: dict[str, Any] = {}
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
        receiver = _Receiver(self, topic)
        receiver.subscription = self.create_subscription(
            msg_type, topic, receiver, subscription_qos(spec.offered_qos, self._depth), raw=True,
            event_callbacks=_recorded_events())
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
        receiver.drain(1 << 30)
        receiver.subscription = self.create_subscription(old.msg_type, topic, receiver, profile, raw=True,
                                                         event_callbacks=_recorded_events())
        self.destroy_subscription(old)
        self.get_logger().warning(f"{topic}: a publisher offers {profile.reliability.name.lower()}/"
                                  f"{profile.durability.name.lower()}: re-subscribed to match it")

    # -- messages ------------------------------------------------------------------------
    def on_message(self, topic: str, data: bytes, info: Any) -> None:
        log_time_ns = self.get_clock().now().nanoseconds if self._sim_time else time.time_ns()
        gid = info.get("publisher_gid")
        try:
            self.recording.record(topic, data, log_time_ns, int(info.get("source_timestamp") or log_time_ns),
                                  bytes(gid["data"]) if gid else None, info.get("publication_sequence_number"))
        except (BagError, OSError) as exc:
            self._error(f"writing {topic}: {exc}")

    def _tick(self) -> None:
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
        drained = sum(receiver.drain(1 << 30) for receiver in self._recorded_subs.values())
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
