"""A minimal client of the Foxglove WebSocket protocol, as foxglove-sdk serves it.

Enough of the protocol to watch a bridge from a test or a console, with
nothing but the ``websockets`` package:

- handshake: the client offers the subprotocols ``foxglove.sdk.v1`` (what
  foxglove-sdk 0.30 requires) and ``foxglove.websocket.v1``;
- text frames are JSON objects with an ``op``: ``serverInfo`` first, then
  ``advertise`` (``channels``: ``id``, ``topic``, ``encoding``,
  ``schemaName``, ``schemaEncoding``, ``schema``), ``unadvertise``
  (``channelIds``), ``status``; the client sends ``subscribe``
  (``subscriptions``: ``id``, ``channelId``) and ``unsubscribe``
  (``subscriptionIds``);
- binary frames start with an opcode byte.  ``0x01`` message data: u32 LE
  subscription id, u64 LE log time in ns, then the payload (CDR for the
  bridge's channels).  ``0x02`` time: u64 LE server time in ns.  ``0x05``
  playback state (a server with the ``playbackControl`` capability): u8
  status (0 playing, 1 paused, 2 buffering, 3 ended), u64 LE current time in
  ns, f32 LE speed, u8 did-seek, u32 LE length and the request id;
- the client's binary ``0x03`` playback control request: u8 command (0
  play, 1 pause), f32 LE speed, u8 has-seek, u64 LE seek time in ns, u32 LE
  length and the request id.

Run ``python -m hga_pointing.monitoring.ws_client --help`` for a console
listing of a bridge's channels and messages.  Pure Python (no rclpy).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import re
import struct
import sys
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from hga_pointing.errors import HgaError

SUBPROTOCOLS: tuple[str, ...] = ("foxglove.sdk.v1", "foxglove.websocket.v1")
"""Offered at the handshake, preferred first."""
OP_MESSAGE_DATA = 0x01
OP_TIME = 0x02
MESSAGE_DATA_HEADER = struct.Struct("<BIQ")
"""opcode u8, subscription id u32, log time ns u64 (little-endian)."""
TIME_FRAME = struct.Struct("<BQ")
"""opcode u8, server time ns u64 (little-endian)."""
OP_PLAYBACK_STATE = 0x05
PLAYBACK_STATE_HEADER = struct.Struct("<BBQfBI")
"""opcode u8, status u8, current time ns u64, speed f32, did-seek u8, request id length u32."""
OP_PLAYBACK_CONTROL = 0x03
PLAYBACK_CONTROL_HEADER = struct.Struct("<BBfBQI")
"""opcode u8, command u8, speed f32, has-seek u8, seek time ns u64, request id length u32."""
PLAYBACK_STATUSES = ("playing", "paused", "buffering", "ended")
MAX_FRAME_BYTES = 1 << 24
UNKNOWN_CHANNEL = re.compile(r"Unknown channel ID: (\d+)")
"""The foxglove-sdk server's status when a subscription names a channel it does not know (yet)."""


class ProtocolError(HgaError):
    """A frame that does not follow the Foxglove WebSocket protocol."""


@dataclass(frozen=True)
class Advertisement:
    """One channel a server advertised."""

    id: int
    topic: str
    encoding: str
    schema_name: str
    schema_encoding: str
    schema: str

    @classmethod
    def from_json(cls, channel: dict[str, Any]) -> Advertisement:
        """From one entry of an ``advertise`` op's ``channels``.

        Raises:
            ProtocolError: when a required key is missing.
        """
        try:
            return cls(id=int(channel["id"]), topic=str(channel["topic"]), encoding=str(channel["encoding"]),
                       schema_name=str(channel["schemaName"]),
                       schema_encoding=str(channel.get("schemaEncoding", "")),
                       schema=str(channel.get("schema", "")))
        except KeyError as exc:
            raise ProtocolError(f"advertise: channel {channel!r} has no {exc.args[0]!r}") from exc


@dataclass(frozen=True)
class MessageData:
    """One binary message-data frame (opcode 0x01)."""

    subscription_id: int
    log_time_ns: int
    payload: bytes


@dataclass(frozen=True)
class ServerTime:
    """One binary time frame (opcode 0x02)."""

    time_ns: int


@dataclass(frozen=True)
class PlaybackStateFrame:
    """One binary playback-state frame (opcode 0x05)."""

    status: str
    current_time_ns: int
    speed: float
    did_seek: bool
    request_id: str


@dataclass(frozen=True)
class ReceivedMessage:
    """A message with the channel it came on."""

    channel: Advertisement
    log_time_ns: int
    payload: bytes

    @property
    def topic(self) -> str:
        return self.channel.topic


def parse_binary(frame: bytes) -> MessageData | ServerTime | PlaybackStateFrame | None:
    """Decode a server binary frame; None for opcodes this client ignores.

    Raises:
        ProtocolError: for an empty or truncated frame.
    """
    if not frame:
        raise ProtocolError("empty binary frame")
    opcode = frame[0]
    if opcode == OP_MESSAGE_DATA:
        if len(frame) < MESSAGE_DATA_HEADER.size:
            raise ProtocolError(f"message data frame of {len(frame)} bytes, header needs {MESSAGE_DATA_HEADER.size}")
        _, subscription_id, log_time_ns = MESSAGE_DATA_HEADER.unpack_from(frame)
        return MessageData(subscription_id, log_time_ns, bytes(frame[MESSAGE_DATA_HEADER.size:]))
    if opcode == OP_TIME:
        if len(frame) < TIME_FRAME.size:
            raise ProtocolError(f"time frame of {len(frame)} bytes, needs {TIME_FRAME.size}")
        return ServerTime(TIME_FRAME.unpack_from(frame)[1])
    if opcode == OP_PLAYBACK_STATE:
        if len(frame) < PLAYBACK_STATE_HEADER.size:
            raise ProtocolError(f"playback state frame of {len(frame)} bytes, needs {PLAYBACK_STATE_HEADER.size}")
        _, status, current_ns, speed, did_seek, id_length = PLAYBACK_STATE_HEADER.unpack_from(frame)
        request_id = frame[PLAYBACK_STATE_HEADER.size:PLAYBACK_STATE_HEADER.size + id_length]
        if len(request_id) != id_length or status >= len(PLAYBACK_STATUSES):
            raise ProtocolError(f"playback state frame: status {status}, request id of {id_length} bytes "
                                f"in a frame of {len(frame)}")
        return PlaybackStateFrame(PLAYBACK_STATUSES[status], current_ns, speed, bool(did_seek),
                                  request_id.decode("utf-8"))
    return None


def playback_control_frame(play: bool, speed: float, seek_ns: int | None, request_id: str) -> bytes:
    """Encode a playback control request (what the Foxglove app sends for play, pause, seek, speed)."""
    encoded = request_id.encode("utf-8")
    return PLAYBACK_CONTROL_HEADER.pack(OP_PLAYBACK_CONTROL, 0 if play else 1, speed, seek_ns is not None,
                                        seek_ns or 0, len(encoded)) + encoded


def message_data_frame(subscription_id: int, log_time_ns: int, payload: bytes) -> bytes:
    """Encode a message-data frame (the server side of :func:`parse_binary`; for tests)."""
    return MESSAGE_DATA_HEADER.pack(OP_MESSAGE_DATA, subscription_id, log_time_ns) + payload


def subscribe_op(subscriptions: dict[int, int]) -> str:
    """The ``subscribe`` op for subscription id -> channel id."""
    return json.dumps({"op": "subscribe",
                       "subscriptions": [{"id": sub, "channelId": chan} for sub, chan in subscriptions.items()]})


class FoxgloveClient:
    """One connection to a Foxglove WebSocket server.

    Use :meth:`connect` (an async context manager works too)::

        async with await FoxgloveClient.connect("ws://127.0.0.1:8765") as client:
            channels = await client.wait_for_topics(["/ground/agc/x_band"], timeout_s=10)
            await client.subscribe([channels["/ground/agc/x_band"].id])
            message = await client.next_message(timeout_s=10)
    """

    def __init__(self, connection: Any) -> None:
        self._connection = connection
        self.subprotocol: str | None = connection.subprotocol
        self.server_info: dict[str, Any] | None = None
        self.channels: dict[int, Advertisement] = {}
        self.statuses: list[dict[str, Any]] = []
        self.server_time_ns: int | None = None
        self.playback_states: list[PlaybackStateFrame] = []
        self._next_request = 1
        self._subscriptions: dict[int, int] = {}
        self._next_subscription = 1
        self._inbox: deque[ReceivedMessage] = deque()
        self._refused: set[int] = set()
        self.resubscriptions = 0
        """Subscriptions sent again after the server refused them as to an unknown channel."""

    @classmethod
    async def connect(cls, url: str, *, open_timeout_s: float = 10.0,
                      subprotocols: Sequence[str] = SUBPROTOCOLS) -> FoxgloveClient:
        """Open the connection (the server then sends ``serverInfo`` and ``advertise``)."""
        from websockets.asyncio.client import connect

        connection = await connect(url, subprotocols=list(subprotocols), open_timeout=open_timeout_s,  # type: ignore[list-item]
                                   max_size=MAX_FRAME_BYTES)
        return cls(connection)

    async def close(self) -> None:
        await self._connection.close()

    async def __aenter__(self) -> FoxgloveClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    # -- frames ------------------------------------------------------------------
    def _on_text(self, text: str) -> None:
        try:
            message = json.loads(text)
            op = message["op"]
        except (ValueError, KeyError, TypeError) as exc:
            raise ProtocolError(f"text frame is not a JSON op: {text[:120]!r}") from exc
        if op == "serverInfo":
            self.server_info = message
        elif op == "advertise":
            for channel in message.get("channels", []):
                advertised = Advertisement.from_json(channel)
                self.channels[advertised.id] = advertised
        elif op == "unadvertise":
            for channel_id in message.get("channelIds", []):
                self.channels.pop(int(channel_id), None)
        elif op == "status":
            self.statuses.append(message)
            refused = UNKNOWN_CHANNEL.search(str(message.get("message", "")))
            if refused and int(refused.group(1)) in self.channels:
                # The server advertised the channel before it could take subscriptions to it
                # (foxglove-sdk advertises a new channel, then registers it): ask again.
                channel_id = int(refused.group(1))
                self._refused.update(sub for sub, ch in self._subscriptions.items() if ch == channel_id)

    def _on_binary(self, frame: bytes) -> None:
        parsed = parse_binary(frame)
        if isinstance(parsed, ServerTime):
            self.server_time_ns = parsed.time_ns
        elif isinstance(parsed, PlaybackStateFrame):
            self.playback_states.append(parsed)
        elif isinstance(parsed, MessageData):
            channel_id = self._subscriptions.get(parsed.subscription_id)
            if channel_id is None:
                raise ProtocolError(f"message data for unknown subscription {parsed.subscription_id}")
            channel = self.channels.get(channel_id)
            if channel is not None:  # else unadvertised while the frame was in flight: drop it
                self._inbox.append(ReceivedMessage(channel, parsed.log_time_ns, parsed.payload))

    async def _pump(self, deadline: float) -> bool:
        """Handle one frame; False when the deadline passed first."""
        remaining = deadline - asyncio.get_running_loop().time()
        if remaining <= 0:
            return False
        try:
            frame = await asyncio.wait_for(self._connection.recv(), remaining)
        except TimeoutError:
            return False
        if isinstance(frame, str):
            self._on_text(frame)
        else:
            self._on_binary(frame)
        if self._refused:
            again = {sub: self._subscriptions[sub] for sub in sorted(self._refused) if sub in self._subscriptions}
            self._refused.clear()
            self.resubscriptions += len(again)
            await self._connection.send(subscribe_op(again))
        return True

    def _deadline(self, timeout_s: float) -> float:
        return asyncio.get_running_loop().time() + timeout_s

    # -- requests ----------------------------------------------------------------
    def by_topic(self) -> dict[str, Advertisement]:
        """The advertised channels by topic name."""
        return {channel.topic: channel for channel in self.channels.values()}

    async def wait_for_topics(self, topics: Iterable[str], timeout_s: float) -> dict[str, Advertisement]:
        """Wait until every topic in ``topics`` is advertised.

        Raises:
            TimeoutError: naming the topics still missing.
        """
        wanted = set(topics)
        deadline = self._deadline(timeout_s)
        while not wanted <= set(self.by_topic()):
            if not await self._pump(deadline):
                missing = sorted(wanted - set(self.by_topic()))
                raise TimeoutError(f"not advertised within {timeout_s} s: {', '.join(missing)}")
        return {topic: channel for topic, channel in self.by_topic().items() if topic in wanted}

    async def wait_for_server_info(self, timeout_s: float) -> dict[str, Any]:
        """The ``serverInfo`` op (the first frame a server sends)."""
        deadline = self._deadline(timeout_s)
        while self.server_info is None:
            if not await self._pump(deadline):
                raise TimeoutError(f"no serverInfo within {timeout_s} s")
        return self.server_info

    async def pump_for(self, duration_s: float) -> None:
        """Handle whatever frames arrive for ``duration_s`` (advertisements, messages, time)."""
        deadline = self._deadline(duration_s)
        while await self._pump(deadline):
            pass

    async def subscribe(self, channel_ids: Iterable[int]) -> dict[int, int]:
        """Subscribe to channels; returns subscription id -> channel id."""
        new: dict[int, int] = {}
        for channel_id in channel_ids:
            new[self._next_subscription] = channel_id
            self._next_subscription += 1
        self._subscriptions.update(new)
        await self._connection.send(subscribe_op(new))
        return new

    async def unsubscribe(self, subscription_ids: Iterable[int]) -> None:
        ids = [sub for sub in subscription_ids if sub in self._subscriptions]
        await self._connection.send(json.dumps({"op": "unsubscribe", "subscriptionIds": ids}))
        for sub in ids:
            del self._subscriptions[sub]

    async def control_playback(self, play: bool, speed: float, timeout_s: float,
                               seek_ns: int | None = None) -> PlaybackStateFrame:
        """Send a playback control request and wait for the playback state that answers it.

        Messages that arrive meanwhile stay queued for :meth:`collect`.

        Raises:
            TimeoutError: when no state with the request's id arrives.
        """
        request_id = f"req-{self._next_request}"
        self._next_request += 1
        await self._connection.send(playback_control_frame(play, speed, seek_ns, request_id))
        deadline = self._deadline(timeout_s)
        while True:
            for state in self.playback_states:
                if state.request_id == request_id:
                    return state
            if not await self._pump(deadline):
                raise TimeoutError(f"no playback state for {request_id} within {timeout_s} s")

    def drain(self) -> list[ReceivedMessage]:
        """The messages received and not yet collected."""
        drained = list(self._inbox)
        self._inbox.clear()
        return drained

    async def next_message(self, timeout_s: float) -> ReceivedMessage:
        """The next message on any subscribed channel.

        Raises:
            TimeoutError: when none arrives within ``timeout_s``.
        """
        deadline = self._deadline(timeout_s)
        while not self._inbox:
            if not await self._pump(deadline):
                raise TimeoutError(f"no message data within {timeout_s} s")
        return self._inbox.popleft()

    async def collect(self, done: Callable[[list[ReceivedMessage]], bool], timeout_s: float) -> list[ReceivedMessage]:
        """Receive messages until ``done(received)`` holds.

        Raises:
            TimeoutError: when ``done`` still fails after ``timeout_s``.
        """
        received: list[ReceivedMessage] = []
        deadline = self._deadline(timeout_s)
        while not done(received):
            while self._inbox:
                received.append(self._inbox.popleft())
            if done(received):
                break
            if not await self._pump(deadline):
                raise TimeoutError(f"condition not met within {timeout_s} s after {len(received)} message(s)")
        return received


async def _watch(url: str, count: int, timeout_s: float, topics: Sequence[str]) -> int:
    async with await FoxgloveClient.connect(url) as client:
        info = await client.wait_for_server_info(timeout_s)
        print(f"server {info.get('name')!r} ({client.subprotocol}), capabilities {info.get('capabilities')}")
        if topics:
            await client.wait_for_topics(topics, timeout_s)
        else:
            await client.pump_for(min(1.0, timeout_s))
        chosen = [c for c in client.channels.values() if not topics or c.topic in topics]
        for channel in sorted(chosen, key=lambda c: c.topic):
            print(f"channel {channel.id:4d} {channel.topic} {channel.schema_name} "
                  f"({channel.encoding}/{channel.schema_encoding})")
        if count <= 0 or not chosen:
            return 0
        await client.subscribe(c.id for c in chosen)
        for _ in range(count):
            message = await client.next_message(timeout_s)
            print(f"{message.log_time_ns / 1e9:.3f} {message.topic} {len(message.payload)} bytes", flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="List a Foxglove WebSocket server's channels and watch messages.")
    parser.add_argument("--url", default="ws://127.0.0.1:8765")
    parser.add_argument("--count", type=int, default=0, help="messages to print (0: only list channels)")
    parser.add_argument("--timeout-s", type=float, default=10.0)
    parser.add_argument("topics", nargs="*", help="only these topics (default: all)")
    args = parser.parse_args(argv)
    try:
        return asyncio.run(_watch(args.url, args.count, args.timeout_s, args.topics))
    except (OSError, TimeoutError, HgaError) as exc:
        print(f"ws_client: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
