"""The Foxglove bridge as a viewer with no ROS install sees it.

A peer process publishes every documented topic (hga_msgs and standard
types, documented QoS; latched topics only once, before the bridge starts),
the ``foxglove_bridge`` executable serves them, and a plain WebSocket client
(:mod:`hga_pointing.monitoring.ws_client`, subprotocol ``foxglove.sdk.v1``)
reads ``serverInfo`` and ``advertise``, subscribes, and receives binary
message-data frames.  The CDR payloads are decoded by rosbags with a
typestore built from the schema text the bridge ADVERTISED (an empty store,
not our .msg files), and cross-checked with mcap_ros2's dynamic decoder;
every field must equal what the peer published.  A second test serves a
recorded bag.
"""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
import yaml

pytest.importorskip("rclpy", reason="needs the colcon-built environment (make test)")
from mcap_ros2._dynamic import generate_dynamic  # noqa: E402
from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: E402
from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: E402

from hga_pointing import topics  # noqa: E402
from hga_pointing.bag.typestore import graph_typestore  # noqa: E402
from hga_pointing.constants import MRAD  # noqa: E402
from hga_pointing.monitoring.ws_client import Advertisement, FoxgloveClient, ReceivedMessage  # noqa: E402

PEERS = Path(__file__).with_name("peers")
sys.path.insert(0, str(PEERS))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from graph import NodeProcess  # noqa: E402
from monitor_values import build, plain  # noqa: E402

pytestmark = pytest.mark.integration
TIMEOUT_S = 20.0
PEER_DURATION_S = f"{5 * TIMEOUT_S:g}"
"""How long a publisher peer publishes: longer than the bridge's start-up and the client's
four waits together (each up to TIMEOUT_S), since the peer is stopped when its test ends.
A 30-s peer could stop publishing before a client on a loaded machine had subscribed, and
the client then received nothing."""
LIVE_TOPICS = [t for t in topics.TOPICS if not t.truth]


@contextmanager
def publisher_peer(*args: str) -> Iterator[subprocess.Popen[str]]:
    peer = subprocess.Popen([sys.executable, str(PEERS / "monitor_publisher.py"), *args], env=dict(os.environ),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert peer.stdout is not None and peer.stdout.readline().startswith("publishing"), "peer did not start"
        yield peer
    finally:
        peer.send_signal(signal.SIGINT)
        try:
            peer.wait(timeout=15)
        except subprocess.TimeoutExpired:
            peer.kill()
            peer.wait(timeout=5)


@contextmanager
def bridge(tmp_path: Path, parameters: dict[str, object]) -> Iterator[str]:
    """Start the bridge executable on a free port; yield its URL."""
    port_file = tmp_path / "bridge.port"
    lines = [f"    {key}: {value!r}" if not isinstance(value, str) else f"    {key}: '{value}'"
             for key, value in {"port": 0, "port_file": str(port_file), **parameters}.items()]
    params = tmp_path / "bridge.yaml"
    params.write_text("foxglove_bridge:\n  ros__parameters:\n" + "\n".join(lines) + "\n")
    process = NodeProcess("foxglove_bridge", ["--ros-args", "--params-file", str(params)], log_dir=tmp_path)
    try:
        deadline = time.monotonic() + TIMEOUT_S
        while not port_file.is_file():
            assert process.proc.poll() is None, f"bridge exited:\n{process.log()}"
            assert time.monotonic() < deadline, f"bridge did not start serving:\n{process.log()}"
            time.sleep(0.05)
        yield f"ws://127.0.0.1:{int(port_file.read_text())}"
    finally:
        assert process.stop() == 0, process.log()


def wire_ns(time: dict[str, int]) -> int:
    """A protocol time ({sec, nsec}) in ns."""
    return int(time["sec"]) * 1_000_000_000 + int(time["nsec"])


def decode_with_advertised_schema(channel: Advertisement, payload: bytes) -> object:
    """rosbags, with only the types of the schema text the bridge sent."""
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(channel.schema, channel.schema_name))
    return store.deserialize_cdr(payload, channel.schema_name)


def first_by_topic(received: list[ReceivedMessage]) -> dict[str, ReceivedMessage]:
    first: dict[str, ReceivedMessage] = {}
    for message in received:
        first.setdefault(message.topic, message)
    return first


def test_bridge_relays_every_topic_decodable_with_its_advertised_schema(tmp_path: Path) -> None:
    names = {t.name for t in LIVE_TOPICS}

    async def session(url: str) -> tuple[dict, dict[str, Advertisement], list[ReceivedMessage], set[str],
                                         int | None]:
        async with await FoxgloveClient.connect(url) as client:
            info = await client.wait_for_server_info(TIMEOUT_S)
            channels = await client.wait_for_topics(names, TIMEOUT_S)
            await client.pump_for(2.5)  # 2.5 discovery periods more: a denied topic would have come by now
            advertised = set(client.by_topic())
            await client.subscribe(c.id for c in channels.values())
            received = await client.collect(lambda r: {m.topic for m in r} >= names, TIMEOUT_S)
            return info, channels, received, advertised, client.server_time_ns

    with publisher_peer("--latched-once", "--period-s", "0.1", "--duration-s", PEER_DURATION_S):
        with bridge(tmp_path, {}) as url:  # no deny list: the defaults must hide the truth
            info, channels, received, advertised, server_time_ns = asyncio.run(session(url))

    # Sim time, as the stock bridge with use_sim_time: the peer's /clock is the server time, and every
    # message relayed after it (the client subscribed seconds after the first /clock) carries it.
    clock = build(topics.CLOCK).clock
    clock_ns = clock.sec * 1_000_000_000 + clock.nanosec
    assert info["op"] == "serverInfo" and info["capabilities"] == ["time"]
    assert server_time_ns == clock_ns
    assert {m.log_time_ns for m in received} == {clock_ns}
    assert not {name for name in advertised if name.startswith("/truth/")}, \
        "the default deny list let a truth topic through"
    for topic in LIVE_TOPICS:
        channel = channels[topic.name]
        assert (channel.encoding, channel.schema_encoding, channel.schema_name) == ("cdr", "ros2msg", topic.type_name)
    first = first_by_topic(received)
    for topic in LIVE_TOPICS:  # latched topics were published once, before the bridge: they came from its cache
        message = first[topic.name]
        expected = plain(build(topic))
        assert plain(decode_with_advertised_schema(message.channel, message.payload)) == expected, topic.name
        dynamic = generate_dynamic(message.channel.schema_name, message.channel.schema)
        assert plain(dynamic[message.channel.schema_name](message.payload)) == expected, topic.name

    agc = decode_with_advertised_schema(channels[topics.AGC_X.name], first[topics.AGC_X.name].payload)
    assert (agc.band, agc.station, agc.signal_dbm, agc.valid) == (1, "DSS-14", -131.25, True)
    estimate = decode_with_advertised_schema(channels[topics.ESTIMATE.name], first[topics.ESTIMATE.name].payload)
    assert estimate.value.z1_to_z9_rad[6] == pytest.approx(1.5 * MRAD, abs=1e-15)
    assert estimate.sigma.z1_to_z9_rad[6] == pytest.approx(0.25 * MRAD, abs=1e-15)
    assert estimate.samples_used == 318


def test_bridge_with_sim_time_off_stamps_wall_time_and_serves_no_time(tmp_path: Path) -> None:
    async def session(url: str) -> tuple[dict, list[ReceivedMessage], int | None]:
        async with await FoxgloveClient.connect(url) as client:
            info = await client.wait_for_server_info(TIMEOUT_S)
            channels = await client.wait_for_topics([topics.AGC_X.name], TIMEOUT_S)
            await client.subscribe(c.id for c in channels.values())
            received = await client.collect(lambda r: len(r) >= 3, TIMEOUT_S)
            return info, received, client.server_time_ns

    with publisher_peer("--topics", f"{topics.CLOCK.name},{topics.AGC_X.name}", "--duration-s", PEER_DURATION_S):
        with bridge(tmp_path, {"sim_time": False}) as url:
            before_ns = time.time_ns()
            info, received, server_time_ns = asyncio.run(session(url))
            after_ns = time.time_ns()
    assert info["capabilities"] == [] and server_time_ns is None
    agc = [m for m in received if m.topic == topics.AGC_X.name]
    assert agc and all(before_ns <= m.log_time_ns <= after_ns for m in agc)


def test_bridge_serves_a_recorded_bag_with_its_log_times(tmp_path: Path) -> None:
    """A rosbag2 (MCAP) written by rosbags: payloads and log times come through unchanged, filtered."""
    from rclpy.serialization import serialize_message

    chosen = [topics.AGC_X, topics.ESTIMATE, topics.GIMBAL_TRUTH]
    start_ns = 1_000_000_000_000
    recorded: list[tuple[str, int, bytes]] = []
    with Writer(tmp_path / "bag", version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = {t.name: writer.add_connection(t.name, t.type_name, typestore=graph_typestore())
                       for t in chosen}
        for k in range(12):
            topic = chosen[k % len(chosen)]
            entry = (topic.name, start_ns + k * 100_000_000, serialize_message(build(topic)))
            writer.write(connections[topic.name], entry[1], entry[2])
            recorded.append(entry)
    served = [entry for entry in recorded if entry[0] != topics.GIMBAL_TRUTH.name]

    async def session(url: str) -> tuple[dict, set[str], list[ReceivedMessage], int | None]:
        async with await FoxgloveClient.connect(url) as client:
            info = await client.wait_for_server_info(TIMEOUT_S)
            channels = await client.wait_for_topics([topics.AGC_X.name, topics.ESTIMATE.name], TIMEOUT_S)
            await client.pump_for(0.5)
            await client.subscribe(c.id for c in channels.values())
            received = await client.collect(lambda r: len(r) >= len(served), TIMEOUT_S)
            return info, set(client.by_topic()), received, client.server_time_ns

    with bridge(tmp_path, {"bag": str(tmp_path / "bag"), "rate": 4.0}) as url:  # default deny list
        info, advertised, received, server_time_ns = asyncio.run(session(url))

    assert info["capabilities"] == ["time", "playbackControl"]
    assert advertised == {topics.AGC_X.name, topics.ESTIMATE.name}
    assert [(m.topic, m.log_time_ns, m.payload) for m in received] == served
    assert server_time_ns is not None and start_ns <= server_time_ns <= served[-1][1]
    decoded = decode_with_advertised_schema(received[0].channel, received[0].payload)
    assert plain(decoded) == plain(build(topics.AGC_X))


def test_bridge_honours_the_apps_playback_controls(tmp_path: Path) -> None:
    """Play, pause, seek and speed, as the Foxglove app sends them, each answered with the playback state."""
    from rclpy.serialization import serialize_message

    start_ns, step_ns = 2_000_000_000_000, 1_000_000_000
    with Writer(tmp_path / "bag", version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection(topics.AGC_X.name, topics.AGC_X.type_name, typestore=graph_typestore())
        recorded = []
        for k in range(40):
            message = build(topics.AGC_X)
            message.sequence = k
            entry = (start_ns + k * step_ns, serialize_message(message))
            writer.write(connection, *entry)
            recorded.append(entry)
    seek_to = recorded[25][0]

    async def session(url: str) -> dict[str, object]:
        out: dict[str, object] = {}
        async with await FoxgloveClient.connect(url) as client:
            out["info"] = await client.wait_for_server_info(TIMEOUT_S)
            channels = await client.wait_for_topics([topics.AGC_X.name], TIMEOUT_S)
            await client.subscribe(c.id for c in channels.values())
            out["first"] = await client.collect(lambda r: len(r) >= 3, TIMEOUT_S)  # autoplay at 2x
            out["paused"] = await client.control_playback(False, 2.0, TIMEOUT_S)
            await client.pump_for(0.3)  # what was already on the wire
            out["before_pause"] = client.drain()
            await client.pump_for(2.0)  # 4 recorded messages would be due at 2x
            out["while_paused"] = client.drain()
            out["seek"] = await client.control_playback(True, 8.0, TIMEOUT_S, seek_ns=seek_to)
            out["after_seek"] = await client.collect(lambda r: len(r) >= len(recorded) - 25, TIMEOUT_S)
            deadline = time.monotonic() + TIMEOUT_S
            while not any(state.status == "ended" for state in client.playback_states):
                assert time.monotonic() < deadline, client.playback_states
                await client.pump_for(0.1)
            out["states"] = list(client.playback_states)
        return out

    with bridge(tmp_path, {"bag": str(tmp_path / "bag"), "rate": 2.0}) as url:
        out = asyncio.run(session(url))

    assert {"time", "playbackControl"} <= set(out["info"]["capabilities"])  # type: ignore[index]
    info = out["info"]
    assert (wire_ns(info["dataStartTime"]), wire_ns(info["dataEndTime"])) == (start_ns, recorded[-1][0])  # type: ignore[index]
    assert [(m.log_time_ns, m.payload) for m in out["first"][:3]] == recorded[:3]  # type: ignore[index]
    paused = out["paused"]
    assert (paused.status, paused.did_seek, paused.speed) == ("paused", False, 2.0)  # type: ignore[attr-defined]
    assert out["while_paused"] == []
    sent_before = len(out["first"]) + len(out["before_pause"])  # type: ignore[arg-type]
    assert paused.current_time_ns >= recorded[sent_before - 1][0]  # type: ignore[attr-defined]
    seek = out["seek"]
    assert (seek.status, seek.did_seek, seek.speed, seek.current_time_ns) == ("playing", True, 8.0, seek_to)  # type: ignore[attr-defined]
    assert [(m.log_time_ns, m.payload) for m in out["after_seek"]] == recorded[25:]  # type: ignore[attr-defined]
    ended = [state for state in out["states"] if state.status == "ended"]  # type: ignore[attr-defined]
    assert ended[0].current_time_ns == recorded[-1][0]


def test_bridge_serves_a_campaign_directory_as_one_recording(tmp_path: Path) -> None:
    example = Path(__file__).resolve().parents[2] / "bags" / "example"
    if not (example / "index.yaml").is_file():
        pytest.skip(f"no shipped example campaign at {example}")

    index = yaml.safe_load((example / "index.yaml").read_text())
    segments = next(iter(index.values()))["segments"]
    second_pass = [s for s in segments if s["kind"] == "pass"][1]

    async def session(url: str) -> tuple[dict, list[ReceivedMessage]]:
        async with await FoxgloveClient.connect(url) as client:
            info = await client.wait_for_server_info(TIMEOUT_S)
            channels = await client.wait_for_topics([topics.AGC_X.name, topics.STATUS.name], TIMEOUT_S)
            await client.subscribe(c.id for c in channels.values())
            # The recording spans days of sim time: seek to the second pass, the way a user would.
            await client.control_playback(True, 50.0, TIMEOUT_S, seek_ns=second_pass["start_log_time_ns"])
            await client.pump_for(0.2)
            client.drain()  # what was in flight before the seek
            received = await client.collect(lambda r: len(r) >= 20, TIMEOUT_S)
            return info, received

    with bridge(tmp_path, {"bag": str(example), "rate": 1.0}) as url:
        info, received = asyncio.run(session(url))
    assert wire_ns(info["dataStartTime"]) == min(s["start_log_time_ns"] for s in segments if s["message_count"])
    assert wire_ns(info["dataEndTime"]) == max(s["end_log_time_ns"] for s in segments)
    times = [m.log_time_ns for m in received]
    assert times == sorted(times) and times[0] >= second_pass["start_log_time_ns"]
    assert times[-1] <= second_pass["end_log_time_ns"] + 60 * 1_000_000_000  # 20 messages: a minute at most


def test_bridge_refuses_a_non_loopback_host(tmp_path: Path) -> None:
    process = NodeProcess("foxglove_bridge", ["--ros-args", "-p", "host:=0.0.0.0", "-p", "port:=0"],
                          log_dir=tmp_path)
    try:
        returncode = process.proc.wait(timeout=TIMEOUT_S)
        log = process.log()
    finally:
        process.kill()
    assert returncode == 2, log
    assert "host: 0.0.0.0 is not a loopback address" in log
