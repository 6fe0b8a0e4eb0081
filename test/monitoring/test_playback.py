"""A recorded bag as channels and messages, and playback pacing."""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.writer import Writer as McapWriter
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Rosbag2Writer

from hga_pointing.bag.typestore import graph_typestore, ros2msg_schema
from hga_pointing.errors import BagError
from hga_pointing.monitoring.channels import TopicFilter
from hga_pointing.monitoring.playback import BagMessage, BagSource, PlaybackPacer

STRING = "std_msgs/msg/String"
AGC = "hga_msgs/msg/AgcMeasurement"


def string_cdr(text: str) -> bytes:
    store = graph_typestore()
    return bytes(store.serialize_cdr(store.types[STRING](data=text), STRING))


RECORDED = [BagMessage("/a" if k % 2 else "/b", 1_000_000_000 * (10 + k), string_cdr(f"m{k}")) for k in range(6)]


def write_rosbag2(path: Path, storage: StoragePlugin) -> Path:
    with Rosbag2Writer(path, version=9, storage_plugin=storage) as writer:
        connections = {t: writer.add_connection(t, STRING, typestore=graph_typestore()) for t in ("/a", "/b")}
        for message in RECORDED:
            writer.write(connections[message.topic], message.log_time_ns, message.payload)
    return path


def write_mcap(path: Path, channels: list[tuple[str, str, str, str]], count: int, chunk_size: int = 1 << 20) -> Path:
    """channels: (topic, schema name, schema encoding, schema text); ``count`` messages on each, round robin."""
    with path.open("wb") as stream:
        writer = McapWriter(stream, chunk_size=chunk_size)
        writer.start(profile="ros2", library="test")
        ids = []
        for topic, name, encoding, text in channels:
            schema_id = writer.register_schema(name=name, encoding=encoding, data=text.encode())
            ids.append(writer.register_channel(topic=topic, message_encoding="cdr", schema_id=schema_id))
        for k in range(count):
            for channel_id in ids:
                writer.add_message(channel_id=channel_id, log_time=1000 + k, publish_time=1000 + k,
                                   data=string_cdr(f"m{k}"), sequence=k)
        writer.finish()
    return path


@pytest.mark.parametrize("storage", [StoragePlugin.MCAP, StoragePlugin.SQLITE3])
def test_rosbag2_directory_serves_its_topics_and_messages_in_order(tmp_path: Path, storage: StoragePlugin) -> None:
    source = BagSource(write_rosbag2(tmp_path / "bag", storage))
    assert sorted(source.channels) == ["/a", "/b"]
    assert source.channels["/a"].type_name == STRING
    assert source.channels["/a"].schema_text == ros2msg_schema(STRING)
    assert list(source.messages()) == RECORDED


def test_filter_leaves_denied_topics_out(tmp_path: Path) -> None:
    source = BagSource(write_rosbag2(tmp_path / "bag", StoragePlugin.MCAP), TopicFilter(deny=("/b",)))
    assert list(source.channels) == ["/a"]
    assert source.skipped == {"/b": "denied by '/b'"}
    assert list(source.messages()) == [m for m in RECORDED if m.topic == "/a"]
    nothing = BagSource(tmp_path / "bag", TopicFilter(allow=("/none",)))
    assert list(nothing.messages()) == []


def test_bare_mcap_keeps_stored_schema_and_falls_back_to_the_graph_definition(tmp_path: Path) -> None:
    path = write_mcap(tmp_path / "loose.mcap", [
        ("/stored", STRING, "ros2msg", "string data"),
        ("/fallback", AGC, "ros2idl", "module hga_msgs {};"),
        ("/unknown", "other_msgs/msg/Thing", "ros2idl", "module other_msgs {};"),
    ], count=3)
    source = BagSource(path)
    assert source.channels["/stored"].schema_text == "string data"
    assert source.channels["/fallback"].schema_text == ros2msg_schema(AGC)
    assert source.skipped["/unknown"].startswith("no schema for other_msgs/msg/Thing")
    messages = list(source.messages())
    assert [(m.topic, m.log_time_ns) for m in messages] == [(t, 1000 + k) for k in range(3)
                                                             for t in ("/stored", "/fallback")]
    assert messages[0].payload == string_cdr("m0")
    assert sorted(BagSource(tmp_path).channels) == ["/fallback", "/stored"]  # a directory of .mcap files


def test_torn_mcap_yields_the_complete_chunks_before_the_tear(tmp_path: Path) -> None:
    path = write_mcap(tmp_path / "torn.mcap", [("/stored", STRING, "ros2msg", "string data")], count=40,
                      chunk_size=256)
    whole = path.read_bytes()
    path.write_bytes(whole[: len(whole) // 2])
    messages = list(BagSource(path).messages())
    assert 0 < len(messages) < 40
    assert [m.log_time_ns for m in messages] == list(range(1000, 1000 + len(messages)))


def test_what_is_not_a_bag_is_refused(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="does not exist"):
        BagSource(tmp_path / "missing")
    with pytest.raises(BagError, match=r"has neither metadata\.yaml nor \.mcap files"):
        BagSource(tmp_path)
    (tmp_path / "metadata.yaml").write_text("not: a bag\n")
    with pytest.raises(BagError, match="cannot read"):
        BagSource(tmp_path)


def test_pacer_scales_recorded_time_by_the_rate() -> None:
    pacer = PlaybackPacer(rate=2.0)
    assert pacer.due_s(5_000_000_000, wall_now_s=100.0) == 100.0
    assert pacer.due_s(8_000_000_000, wall_now_s=100.7) == pytest.approx(101.5, abs=1e-12)
    pacer.restart()
    assert pacer.due_s(8_000_000_000, wall_now_s=200.0) == 200.0
    with pytest.raises(ValueError, match="rate: playback rate must be > 0, got 0.0"):
        PlaybackPacer(rate=0.0)
