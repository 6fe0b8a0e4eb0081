"""The Foxglove WebSocket client: frame layout, and a session with a real foxglove-sdk server."""

from __future__ import annotations

import asyncio
import json
import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hga_pointing.monitoring.ws_client import (
    SUBPROTOCOLS,
    Advertisement,
    FoxgloveClient,
    MessageData,
    ProtocolError,
    ServerTime,
    message_data_frame,
    parse_binary,
    subscribe_op,
)


@given(st.integers(0, 2**32 - 1), st.integers(0, 2**64 - 1), st.binary(max_size=64))
def test_message_data_frame_round_trips(subscription_id: int, log_time_ns: int, payload: bytes) -> None:
    frame = message_data_frame(subscription_id, log_time_ns, payload)
    assert frame[0] == 0x01
    assert frame[1:5] == struct.pack("<I", subscription_id)
    assert frame[5:13] == struct.pack("<Q", log_time_ns)
    assert parse_binary(frame) == MessageData(subscription_id, log_time_ns, payload)


def test_time_frame_and_unknown_opcodes() -> None:
    assert parse_binary(b"\x02" + struct.pack("<Q", 42_000_000_001)) == ServerTime(42_000_000_001)
    assert parse_binary(b"\x04anything") is None


def test_playback_state_and_control_frames_follow_the_protocol() -> None:
    from hga_pointing.monitoring.ws_client import PlaybackStateFrame, playback_control_frame
    # status 1 (paused), time, speed 2.5, did seek, request id "req-7"
    frame = b"\x05\x01" + struct.pack("<QfBI", 12_345, 2.5, 1, 5) + b"req-7"
    assert parse_binary(frame) == PlaybackStateFrame("paused", 12_345, 2.5, True, "req-7")
    with pytest.raises(ProtocolError, match="request id of 9 bytes"):
        parse_binary(b"\x05\x00" + struct.pack("<QfBI", 1, 1.0, 0, 9) + b"short")
    assert playback_control_frame(False, 4.0, 7_000_000_000, "req-1") == (
        b"\x03\x01" + struct.pack("<fBQI", 4.0, 1, 7_000_000_000, 5) + b"req-1")
    assert playback_control_frame(True, 1.0, None, "r") == b"\x03\x00" + struct.pack("<fBQI", 1.0, 0, 0, 1) + b"r"


@pytest.mark.parametrize(("frame", "match"), [
    (b"", "empty binary frame"),
    (b"\x01\x00\x00", "message data frame of 3 bytes, header needs 13"),
    (b"\x02\x00", "time frame of 2 bytes, needs 9"),
])
def test_truncated_frames_are_refused(frame: bytes, match: str) -> None:
    with pytest.raises(ProtocolError, match=match):
        parse_binary(frame)


def test_subscribe_op_and_advertisement_parsing() -> None:
    assert json.loads(subscribe_op({1: 7, 2: 9})) == {
        "op": "subscribe", "subscriptions": [{"id": 1, "channelId": 7}, {"id": 2, "channelId": 9}]}
    advertised = Advertisement.from_json({"id": 3, "topic": "/a", "encoding": "cdr", "schemaName": "pkg/msg/A",
                                          "schemaEncoding": "ros2msg", "schema": "int32 x"})
    assert advertised == Advertisement(3, "/a", "cdr", "pkg/msg/A", "ros2msg", "int32 x")
    with pytest.raises(ProtocolError, match="has no 'schemaName'"):
        Advertisement.from_json({"id": 3, "topic": "/a", "encoding": "cdr"})


def test_a_session_with_a_foxglove_sdk_server() -> None:
    """Handshake, serverInfo, advertise, subscribe, message data, late advertise and unadvertise."""
    foxglove = pytest.importorskip("foxglove")
    from foxglove.websocket import Capability

    context = foxglove.Context()
    schema = foxglove.Schema(name="std_msgs/msg/String", encoding="ros2msg", data=b"string data")
    channel = foxglove.Channel("/early", schema=schema, message_encoding="cdr", context=context)
    server = foxglove.start_server(name="probe", host="127.0.0.1", port=0, context=context,
                                   capabilities=[Capability.Time])

    async def session() -> None:
        async with await FoxgloveClient.connect(f"ws://127.0.0.1:{server.port}") as client:
            assert client.subprotocol == SUBPROTOCOLS[0]
            info = await client.wait_for_server_info(5.0)
            assert (info["name"], info["capabilities"]) == ("probe", ["time"])
            early = (await client.wait_for_topics(["/early"], 5.0))["/early"]
            assert (early.encoding, early.schema_name, early.schema_encoding, early.schema) == (
                "cdr", "std_msgs/msg/String", "ros2msg", "string data")
            await client.subscribe([early.id])
            message = None
            for _ in range(50):  # log until the server has registered the subscription
                channel.log(b"\x00\x01\x00\x00payload", log_time=123_456_789)
                try:
                    message = await client.next_message(0.1)
                    break
                except TimeoutError:
                    continue
            assert message is not None
            assert (message.topic, message.log_time_ns, message.payload) == ("/early", 123_456_789,
                                                                             b"\x00\x01\x00\x00payload")
            server.broadcast_time(987_654_321)
            late = foxglove.Channel("/late", schema=schema, message_encoding="cdr", context=context)
            await client.wait_for_topics(["/late"], 5.0)
            assert client.server_time_ns in (None, 987_654_321)
            late.close()
            for _ in range(50):  # until the unadvertise op has come
                if "/late" not in client.by_topic():
                    break
                await client.pump_for(0.1)
            assert "/late" not in client.by_topic()
            assert client.server_time_ns == 987_654_321
            with pytest.raises(TimeoutError, match="no message data within 0.2 s"):
                await client.next_message(0.2)

    try:
        asyncio.run(session())
    finally:
        channel.close()
        server.stop()


def test_a_client_offering_only_the_old_subprotocol_is_refused() -> None:
    foxglove = pytest.importorskip("foxglove")
    from websockets.exceptions import InvalidStatus

    server = foxglove.start_server(name="probe", host="127.0.0.1", port=0, context=foxglove.Context())

    async def attempt() -> None:
        await FoxgloveClient.connect(f"ws://127.0.0.1:{server.port}", subprotocols=["foxglove.websocket.v1"])

    try:
        with pytest.raises(InvalidStatus, match="HTTP 400"):
            asyncio.run(attempt())
    finally:
        server.stop()


class _ScriptedConnection:
    """A websocket connection that hands out scripted frames and records what is sent."""

    subprotocol = "foxglove.sdk.v1"

    def __init__(self, frames: list[object]) -> None:
        self.frames = list(frames)
        self.sent: list[str] = []

    async def recv(self) -> object:
        if not self.frames:
            await asyncio.sleep(3600)
        return self.frames.pop(0)

    async def send(self, text: str) -> None:
        self.sent.append(text)


def test_a_subscription_refused_as_to_an_unknown_channel_is_sent_again() -> None:
    """foxglove-sdk advertises a new channel, then registers it: a subscription that arrives
    in between is refused with "Unknown channel ID"; the client asks again, once per refusal."""
    channel = {"id": 3, "topic": "/ground/agc/x_band", "encoding": "cdr", "schemaName": "hga_msgs/msg/AgcMeasurement",
               "schemaEncoding": "ros2msg", "schema": ""}
    connection = _ScriptedConnection([json.dumps({"op": "advertise", "channels": [channel]})])

    async def session() -> list:
        client = FoxgloveClient(connection)
        await client.wait_for_topics(["/ground/agc/x_band"], 1.0)
        subscriptions = await client.subscribe([3])
        assert subscriptions == {1: 3}
        connection.frames += [json.dumps({"op": "status", "level": 2, "message": "Unknown channel ID: 3"}),
                              json.dumps({"op": "status", "level": 2, "message": "Unknown channel ID: 9"}),
                              message_data_frame(1, 7, b"payload")]
        received = await client.collect(lambda r: len(r) >= 1, 1.0)
        assert client.resubscriptions == 1
        return received

    received = asyncio.run(session())
    assert [json.loads(text) for text in connection.sent] == [json.loads(subscribe_op({1: 3}))] * 2
    assert [(m.topic, m.log_time_ns, m.payload) for m in received] == [("/ground/agc/x_band", 7, b"payload")]
