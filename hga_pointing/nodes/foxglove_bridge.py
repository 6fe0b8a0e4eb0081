"""foxglove_bridge: the running graph (or a recorded bag) for the Foxglove app.

A foxglove-sdk WebSocket server (:class:`FoxgloveBridge`) that advertises the graph's topics as ``cdr``
channels with their ``ros2msg`` schemas and relays the serialized messages as they arrive, so the Foxglove
app plots hga_msgs fields live with no ROS install on the viewer's side (open a "Foxglove WebSocket"
connection to ``ws://127.0.0.1:8765``).  Live mode relays the live topics; bag mode (``bag`` set) serves
a recorded bag with playback controls (readable bags: :mod:`hga_pointing.monitoring.playback`).
Parameters: host (127.0.0.1; a non-loopback address is refused unless allow_non_loopback: the server
has no authentication), allow_non_loopback, port (8765; 0 picks a free one), port_file, allow, deny,
sim_time, bag, rate, loop, autoplay, discovery_period_s, depth.  Clients can only watch: no publishing,
services or parameters are offered.  The pure logic lives in :mod:`hga_pointing.monitoring`.

Design notes: docs/design.md, "nodes/foxglove_bridge.py: the Foxglove bridge".
"""

from __future__ import annotations

import importlib
import threading
import time
from pathlib import Path
from typing import Any

import foxglove
from foxglove.websocket import Capability, PlaybackCommand, PlaybackControlRequest, PlaybackState, PlaybackStatus
from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hga_pointing import topics
from hga_pointing.files import write_text_atomic
from hga_pointing.monitoring.channels import (
    DEFAULT_ALLOW,
    DEFAULT_DENY,
    DEFAULT_DEPTH,
    MESSAGE_ENCODING,
    SCHEMA_ENCODING,
    ChannelSpec,
    ChannelTable,
    DiscoveredTopic,
    OfferedQos,
    TopicFilter,
    check_bind_host,
)
from hga_pointing.monitoring.playback import BagSource, PlaybackClock
from hga_pointing.nodes.common import Health, HgaNode, ParamSpec, qos_profile
from hga_pointing.nodes.process import run_node
from hga_pointing.records import stamp_ns

PARAMS = (
    ParamSpec("host", "127.0.0.1", "address to serve on; loopback only unless allow_non_loopback", read_only=True),
    ParamSpec("allow_non_loopback", False, "permit a non-loopback host (the server has no authentication)",
              read_only=True),
    ParamSpec("port", 8765, "TCP port of the WebSocket server (0: pick a free one)", 0, 65535, read_only=True),
    ParamSpec("port_file", "", "write the bound port to this file once serving ('' = do not)", read_only=True),
    ParamSpec("allow", list(DEFAULT_ALLOW), "topics to relay: globs, or re:<regex>, over the whole name",
              read_only=True),
    ParamSpec("deny", list(DEFAULT_DENY), "topics never relayed (deny wins); [''] denies nothing", read_only=True),
    ParamSpec("sim_time", True, "live: stamp relayed messages with /clock time and serve it as the server "
              "time (false: wall time, no time capability)", read_only=True),
    ParamSpec("bag", "", "serve this recorded bag instead of live topics ('' = live)", read_only=True),
    ParamSpec("rate", 1.0, "bag playback speed, recorded s per wall s (the app's speed control overrides it)",
              0.001, 1.0e6),
    ParamSpec("loop", False, "bag playback starts again at the end"),
    ParamSpec("autoplay", True, "bag playback starts with the first client subscription (false: paused until "
              "the app's play)", read_only=True),
    ParamSpec("discovery_period_s", 1.0, "wall s between graph discovery rounds", 0.1, 60.0, read_only=True),
    ParamSpec("depth", DEFAULT_DEPTH, "keep-last depth of the relay subscriptions", 1, 100000, read_only=True),
)
PLAYBACK_SETTLE_S = 0.5
"""Bag mode: wall s between the first client subscription and the first message,
so that every subscription of the client's first request is in place."""
TIME_BROADCAST_PERIOD_S = 0.1
"""Bag mode: wall s between playback-time broadcasts."""


def load_message_class(type_name: str) -> Any:
    """The Python class of ``pkg/msg/Name`` (rosidl_runtime_py is not on PyPI)."""
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def offered_qos(endpoint: Any) -> OfferedQos:
    """The reliability/durability one publisher offers."""
    profile = endpoint.qos_profile
    return OfferedQos(reliable=profile.reliability == ReliabilityPolicy.RELIABLE,
                      transient_local=profile.durability == DurabilityPolicy.TRANSIENT_LOCAL)


def subscription_profile(spec: ChannelSpec) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=spec.qos.depth,
        reliability=ReliabilityPolicy.RELIABLE if spec.qos.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if spec.qos.transient_local else DurabilityPolicy.VOLATILE)


def channel_metadata(spec: ChannelSpec) -> dict[str, str]:
    return {"reliability": "reliable" if spec.qos.reliable else "best_effort",
            "durability": "transient_local" if spec.qos.transient_local else "volatile"}


class _Listener:
    """foxglove-sdk server callbacks (run on the server's thread)."""

    def __init__(self, bridge: FoxgloveBridge) -> None:
        self._bridge = bridge

    def on_subscribe(self, client: Any, channel: Any) -> None:
        try:
            self._bridge.on_client_subscribe(channel.topic)
        except Exception as exc:  # noqa: BLE001 - never let a callback error reach the server thread
            self._bridge.get_logger().error(f"on_subscribe {channel.topic}: {exc}")

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        try:
            self._bridge.on_client_unsubscribe(channel.topic)
        except Exception as exc:  # noqa: BLE001
            self._bridge.get_logger().error(f"on_unsubscribe {channel.topic}: {exc}")

    def on_playback_control_request(self, request: PlaybackControlRequest) -> PlaybackState | None:
        try:
            return self._bridge.on_playback_control(request)
        except Exception as exc:  # noqa: BLE001
            self._bridge.get_logger().error(f"playback control request {request.request_id}: {exc}")
            return None


class FoxgloveBridge(HgaNode):
    def __init__(self) -> None:
        super().__init__("foxglove_bridge", "infrastructure", PARAMS, use_sim_time=False)
        host = check_bind_host(self.param("host"), self.param("allow_non_loopback"))
        self._filter = TopicFilter(tuple(self.param("allow")), tuple(self.param("deny")))
        self._fox_context = foxglove.Context()
        self._lock = threading.Lock()
        self._fox_channels: dict[str, foxglove.Channel] = {}
        self._relay_subscriptions: dict[str, Any] = {}
        self._latched: dict[str, bytes] = {}
        self._client_subscriptions: dict[str, int] = {}
        self._relayed = 0
        self._relayed_bytes = 0
        self._first_subscription = threading.Event()
        self._stop = threading.Event()
        self._player: threading.Thread | None = None
        self._bag: BagSource | None = None
        self._table = ChannelTable(self._filter, depth=self.param("depth"))
        bag = self.param("bag")
        time_range: tuple[int, int] | None = None
        self._playback_changed = threading.Condition(self._lock)
        self._playback_generation = 0
        """Bag mode: bumped by every play, pause, seek or speed change (the player re-plans)."""
        self._seek_to: int | None = None
        self._rate_applied = float(self.param("rate"))
        if bag:
            self._bag = BagSource(Path(bag), self._filter)
            time_range = self._bag.time_range_ns()
            self._playback = PlaybackClock(*time_range, speed=self.param("rate"))
        self._sim_time = not bag and bool(self.param("sim_time"))
        self._sim_ns = 0
        """Live, sim_time: the newest /clock time (0 until the first /clock)."""
        capabilities = [Capability.Time, Capability.PlaybackControl] if bag else \
            [Capability.Time] if self._sim_time else []
        self._server = foxglove.start_server(
            name="hga_pointing foxglove_bridge", host=host, port=self.param("port"), context=self._fox_context,
            server_listener=_Listener(self), capabilities=capabilities, playback_time_range=time_range)
        if self._sim_time:
            self.create_subscription(load_message_class(topics.CLOCK.type_name), topics.CLOCK.name, self._on_clock,
                                     qos_profile(topics.CLOCK.qos))
        self.url = f"ws://{host}:{self._server.port}"
        self._write_port_file()
        if self._bag is not None:
            for channel in self._bag.channels.values():
                self._open_channel(channel.topic, channel.type_name, channel.schema_text, {})
            for topic, reason in self._bag.skipped.items():
                self.get_logger().info(f"bag topic {topic} not served: {reason}")
            self._player = threading.Thread(target=self._play, name="bag-playback", daemon=True)
            self._player.start()
            self.get_logger().info(f"serving bag {bag} ({len(self._bag.channels)} topics) on {self.url}")
        else:
            self._discover()
            self.create_timer(self.param("discovery_period_s"), self._discover,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
            self.get_logger().info(f"serving the live graph on {self.url}")
        self.health.message = "serving"
        self.mark_running(f"serving on {self.url}")

    def _write_port_file(self) -> None:
        port_file = self.param("port_file")
        if port_file:
            write_text_atomic(port_file, f"{self._server.port}\n")

    # -- channels -----------------------------------------------------------------
    def _open_channel(self, topic: str, type_name: str, schema_text: str, metadata: dict[str, str]) -> None:
        schema = foxglove.Schema(name=type_name, encoding=SCHEMA_ENCODING, data=schema_text.encode("utf-8"))
        channel = foxglove.Channel(topic, schema=schema, message_encoding=MESSAGE_ENCODING,
                                   context=self._fox_context, metadata=metadata)
        with self._lock:
            self._fox_channels[topic] = channel

    def _close_channel(self, topic: str) -> None:
        subscription = self._relay_subscriptions.pop(topic, None)
        if subscription is not None:
            self.destroy_subscription(subscription)
        with self._lock:
            channel = self._fox_channels.pop(topic, None)
            self._latched.pop(topic, None)
        if channel is not None:
            channel.close()

    def _subscribe(self, spec: ChannelSpec) -> None:
        msg_class = load_message_class(spec.type_name)
        old = self._relay_subscriptions.pop(spec.topic, None)
        if old is not None:
            self.destroy_subscription(old)
        self._relay_subscriptions[spec.topic] = self.create_subscription(
            msg_class, spec.topic, lambda payload, s=spec: self._relay(s, payload), subscription_profile(spec),
            raw=True)

    def _discover(self) -> None:
        discovered = []
        for name, type_names in self.get_topic_names_and_types():
            publishers = tuple(offered_qos(e) for e in self.get_publishers_info_by_topic(name))
            discovered.append(DiscoveredTopic(name, tuple(type_names), publishers))
        changes = self._table.update(discovered)
        for spec in changes.removed:
            self._close_channel(spec.topic)
            self.get_logger().info(f"channel closed: {spec.topic}")
        for spec in changes.added:
            try:
                self._subscribe(spec)
            except (ImportError, AttributeError, ValueError) as exc:
                reason = f"cannot subscribe to {spec.type_name}: {exc}"
                self._table.refuse(spec.topic, reason)
                self.health.reject(f"{spec.topic}: {reason}")
                continue
            self._open_channel(spec.topic, spec.type_name, spec.schema_text, channel_metadata(spec))
            self.get_logger().info(f"channel opened: {spec.topic} [{spec.type_name}] {channel_metadata(spec)}")
        for spec in changes.resubscribed:
            self._subscribe(spec)
            self.get_logger().info(f"re-subscribed {spec.topic} {channel_metadata(spec)}")

    # -- relay ----------------------------------------------------------------------
    def _on_clock(self, message: Any) -> None:
        """Live, sim_time: /clock is the server time (the ``time`` capability) and the relay's log time."""
        self._sim_ns = stamp_ns(message.clock)
        self._server.broadcast_time(self._sim_ns)

    def _log_time_ns(self) -> int:
        """Log time of a live message: the newest /clock time, or wall time when sim_time is off."""
        return self._sim_ns if self._sim_time else time.time_ns()

    def _relay(self, spec: ChannelSpec, payload: bytes) -> None:
        with self._lock:
            channel = self._fox_channels.get(spec.topic)
            if channel is None:
                return
            if spec.qos.transient_local:
                self._latched[spec.topic] = payload
        channel.log(payload, log_time=self._log_time_ns())
        self._relayed += 1
        self._relayed_bytes += len(payload)

    def on_client_subscribe(self, topic: str) -> None:
        """A client subscribed: resend the latest latched message to it."""
        with self._lock:
            self._client_subscriptions[topic] = self._client_subscriptions.get(topic, 0) + 1
            channel = self._fox_channels.get(topic)
            latched = self._latched.get(topic)
        if channel is not None and latched is not None:
            channel.log(latched, log_time=self._log_time_ns())
        self._first_subscription.set()

    def on_client_unsubscribe(self, topic: str) -> None:
        with self._lock:
            count = self._client_subscriptions.get(topic, 0) - 1
            if count > 0:
                self._client_subscriptions[topic] = count
            else:
                self._client_subscriptions.pop(topic, None)

    # -- bag playback -----------------------------------------------------------------
    def on_playback_control(self, request: PlaybackControlRequest) -> PlaybackState:
        """The app's play, pause, seek or speed (server thread): re-plan the player, answer with the state."""
        now = time.monotonic()
        with self._playback_changed:
            if request.playback_speed > 0 and request.playback_speed != self._playback.speed:
                self._playback.set_speed(request.playback_speed, now)
            did_seek = request.seek_time is not None
            if did_seek:
                self._seek_to = self._playback.seek(request.seek_time, now)
            if request.playback_command == PlaybackCommand.Play:
                if self._playback.ended and not did_seek:  # play after the end starts again
                    self._seek_to = self._playback.seek(self._playback.start_ns, now)
                self._playback.play(now)
            else:
                self._playback.pause(now)
            self._playback_generation += 1
            self._playback_changed.notify_all()
            return self._playback_state(now, did_seek, request.request_id)

    def _playback_state(self, now: float, did_seek: bool = False, request_id: str | None = None) -> PlaybackState:
        clock = self._playback
        status = (PlaybackStatus.Playing if clock.playing else PlaybackStatus.Ended if clock.ended
                  else PlaybackStatus.Paused)
        return PlaybackState(status=status, current_time=clock.position_ns(now), playback_speed=clock.speed,
                             did_seek=did_seek, request_id=request_id)

    def _play(self) -> None:
        """Send the bag's messages when the playback clock says they are due, until stopped."""
        assert self._bag is not None
        if self.param("autoplay"):
            while not self._stop.is_set() and not self._first_subscription.wait(0.1):
                pass
            if self._stop.wait(PLAYBACK_SETTLE_S):
                return
            with self._playback_changed:
                self._playback.play(time.monotonic())
                self._playback_generation += 1
            self._server.broadcast_playback_state(self._playback_state(time.monotonic()))
        start_ns: int | None = None
        while not self._stop.is_set():
            if self._play_from(start_ns):  # a seek: start again from there
                with self._lock:
                    start_ns, self._seek_to = self._seek_to, None
                continue
            with self._playback_changed:  # the end of the recording
                self._playback.end()
                state = self._playback_state(time.monotonic())
            self._server.broadcast_playback_state(state)
            self._server.broadcast_time(self._playback.end_ns)
            if self.param("loop"):
                with self._playback_changed:
                    now = time.monotonic()
                    start_ns = self._playback.seek(self._playback.start_ns, now)
                    self._playback.play(now)
                continue
            self.health.message = "bag played to the end"
            with self._playback_changed:  # wait for a seek or a play
                while not self._stop.is_set() and self._seek_to is None and not self._playback.playing:
                    self._playback_changed.wait(0.5)
                start_ns, self._seek_to = self._seek_to, None
                if start_ns is None and self._playback.playing:
                    start_ns = self._playback.start_ns

    def _play_from(self, start_ns: int | None) -> bool:
        """Send the messages from ``start_ns`` on as they fall due; True when a seek interrupted."""
        assert self._bag is not None
        last_time_broadcast = 0.0
        for message in self._bag.messages(start_ns):
            with self._playback_changed:
                rate = self.param("rate")
                if rate != self._playback.speed and rate != self._rate_applied:
                    self._playback.set_speed(rate, time.monotonic())  # set at runtime with ros2 param
                    self._rate_applied = rate
                while True:
                    if self._stop.is_set():
                        return False
                    if self._seek_to is not None:
                        return True
                    due = self._playback.due_s(message.log_time_ns)
                    delay = None if due is None else due - time.monotonic()
                    if delay is not None and delay <= 0:
                        break
                    generation = self._playback_generation
                    self._playback_changed.wait(0.5 if delay is None else min(delay, 0.5))
                    if generation != self._playback_generation:
                        continue  # re-plan: paused, resumed, sped up or seeking
                channel = self._fox_channels.get(message.topic)
                self._playback.sent(message.log_time_ns)
            if channel is not None:
                channel.log(message.payload, log_time=message.log_time_ns)
                self._relayed += 1
                self._relayed_bytes += len(message.payload)
            if time.monotonic() - last_time_broadcast >= TIME_BROADCAST_PERIOD_S:
                self._server.broadcast_time(message.log_time_ns)
                last_time_broadcast = time.monotonic()
        return False

    # -- diagnostics / shutdown -------------------------------------------------------------
    def fill_diagnostics(self, health: Health) -> None:
        with self._lock:
            channels = len(self._fox_channels)
            subscribed = sum(self._client_subscriptions.values())
        health.values.update({
            "url": self.url,
            "mode": "bag" if self._bag is not None else "live",
            "time": "bag log time" if self._bag is not None else "/clock" if self._sim_time else "wall",
            "channels": str(channels),
            "client_subscriptions": str(subscribed),
            "relayed_messages": str(self._relayed),
            "relayed_bytes": str(self._relayed_bytes),
        })
        skipped = self._bag.skipped if self._bag is not None else {**self._table.skipped}
        health.values["skipped_topics"] = str(len(skipped))
        if skipped:
            topic, reason = sorted(skipped.items())[-1]
            health.values["last_skipped"] = f"{topic}: {reason}"
        if self._bag is None:
            health.values["denied_topics"] = str(len(self._table.denied))
        else:
            with self._lock:
                state = self._playback_state(time.monotonic())
            health.values.update({"playback": state.status.name.lower(),
                                  "playback_time_ns": str(state.current_time),
                                  "playback_speed": f"{state.playback_speed:g}"})

    def close(self) -> None:
        """Stop playback and the server, and unadvertise every channel."""
        self._stop.set()
        with self._playback_changed:
            self._playback_changed.notify_all()
        if self._player is not None:
            self._player.join(timeout=5.0)
        for topic in list(self._fox_channels):
            self._close_channel(topic)
        self._server.stop()


def main() -> int:
    return run_node(FoxgloveBridge)


if __name__ == "__main__":
    raise SystemExit(main())
