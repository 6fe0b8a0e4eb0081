"""A recorded bag as channels and messages, and playback pacing."""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.writer import Writer as McapWriter
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Rosbag2Writer

from hga_pointing.bag import passes
from hga_pointing.bag.typestore import graph_typestore, ros2msg_schema
from hga_pointing.errors import BagError
from hga_pointing.monitoring.channels import TopicFilter
from hga_pointing.monitoring.playback import BagMessage, BagSource, PlaybackClock

STRING = "std_msgs/msg/String"
NS = 1_000_000_000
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


def test_messages_start_at_a_log_time_and_the_time_range_spans_them(tmp_path: Path) -> None:
    source = BagSource(write_rosbag2(tmp_path / "bag", StoragePlugin.MCAP))
    assert list(source.messages(start_ns=RECORDED[3].log_time_ns)) == RECORDED[3:]
    assert source.time_range_ns() == (RECORDED[0].log_time_ns, RECORDED[-1].log_time_ns)
    loose = BagSource(write_mcap(tmp_path / "loose.mcap", [("/stored", STRING, "ros2msg", "string data")], count=5))
    assert [m.log_time_ns for m in loose.messages(start_ns=1003)] == [1003, 1004]
    assert loose.time_range_ns() == (1000, 1004)


def test_a_campaign_directory_plays_its_segments_in_recording_order(tmp_path: Path) -> None:
    campaign = tmp_path / "campaign"
    halves = [("cruise_start", passes.SegmentKind.CRUISE, 0, RECORDED[:3]),
              ("cal01_day019", passes.SegmentKind.PASS, 1, RECORDED[3:])]
    index = passes.CampaignIndex(campaign="campaign", log_time_base="sim")
    for name, kind, number, recorded in halves:
        with Rosbag2Writer(campaign / name, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            connections = {t: writer.add_connection(t, STRING, typestore=graph_typestore()) for t in ("/a", "/b")}
            for message in recorded:
                writer.write(connections[message.topic], message.log_time_ns, message.payload)
        index.upsert(passes.SegmentEntry(name, kind, number, 0.0, 0.0, recorded[0].log_time_ns,
                                         recorded[-1].log_time_ns, len(recorded), closed=True))
    passes.save_index(campaign, index)
    source = BagSource(campaign)
    assert sorted(source.channels) == ["/a", "/b"]
    assert list(source.messages()) == RECORDED
    assert list(source.messages(start_ns=RECORDED[2].log_time_ns)) == RECORDED[2:]
    assert source.time_range_ns() == (RECORDED[0].log_time_ns, RECORDED[-1].log_time_ns)
    empty = tmp_path / "empty"
    passes.save_index(empty, passes.CampaignIndex(campaign="empty", log_time_base="sim"))
    with pytest.raises(BagError, match="campaign .* has no segment bags"):
        BagSource(empty)


def test_playback_clock_plays_pauses_seeks_and_changes_speed() -> None:
    clock = PlaybackClock(10 * NS, 100 * NS, speed=2.0)
    assert clock.due_s(10 * NS) is None and clock.position_ns(0.0) == 10 * NS  # paused until play
    clock.play(wall_now_s=50.0)
    assert clock.due_s(10 * NS) == 50.0
    assert clock.due_s(16 * NS) == pytest.approx(53.0, abs=1e-12)  # 6 s recorded at 2x: 3 s of wall time
    assert clock.position_ns(51.5) == 13 * NS
    clock.pause(wall_now_s=51.5)
    assert clock.due_s(16 * NS) is None and clock.position_ns(99.0) == 13 * NS
    clock.play(wall_now_s=60.0)  # resumes where it paused
    assert clock.due_s(16 * NS) == pytest.approx(61.5, abs=1e-12)
    clock.set_speed(0.5, wall_now_s=61.0)  # at 15 s recorded
    assert clock.due_s(16 * NS) == pytest.approx(63.0, abs=1e-12)
    assert clock.seek(40 * NS, wall_now_s=63.0) == 40 * NS
    assert clock.due_s(41 * NS) == pytest.approx(65.0, abs=1e-12)
    assert clock.seek(5 * NS, wall_now_s=70.0) == 10 * NS  # clamped to the recording
    assert clock.seek(500 * NS, wall_now_s=70.0) == 100 * NS
    assert clock.position_ns(1000.0) == 100 * NS  # never past the end
    clock.end()
    assert (clock.playing, clock.ended, clock.position_ns(2000.0)) == (False, True, 100 * NS)
    with pytest.raises(ValueError, match="rate: playback speed must be > 0, got 0.0"):
        PlaybackClock(0, 1, speed=0.0)
    with pytest.raises(ValueError, match="ends"):
        PlaybackClock(5, 1)

