"""Reading bags, including unclosed, truncated and damaged ones: clear errors, and the prefix survives."""

from __future__ import annotations

import io
import shutil
import tempfile
from pathlib import Path

import pytest
import yaml
from bag_factories import DAY_NS, LATCHED_QOS, NS, TELEMETRY_QOS, agc_cdr
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from hga_pointing import topics
from hga_pointing.bag import passes
from hga_pointing.bag.format import OfferedQos, parse_qos, qos_yaml, split_files
from hga_pointing.bag.reader import (
    BagReader,
    list_passes,
    read_all,
    scan_split,
    store_for_schema,
    types_from_schema,
)
from hga_pointing.bag.split_file import TopicSpec
from hga_pointing.bag.typestore import rihs01_hash, ros2msg_schema
from hga_pointing.bag.writer import BagWriter
from hga_pointing.errors import BagError

START_NS = 19 * DAY_NS
COUNT = 60


def chunked_bag(directory: Path, spec: TopicSpec, count: int = COUNT, *, close: bool = True) -> Path:
    """A bag with one chunk per 5 messages (flushed), closed or left as a kill leaves it."""
    writer = BagWriter(directory).open()
    writer.add_topic(spec)
    for sequence in range(1, count + 1):
        writer.write(spec.name, START_NS + sequence * NS, agc_cdr(sequence, START_NS + sequence * NS))
        if sequence % 5 == 0:
            writer.flush()
    if close:
        writer.close()
    else:
        writer.abandon()
    return directory


@pytest.fixture(scope="module")
def closed_split_bytes(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    spec = TopicSpec.create(topics.AGC_X.name, topics.AGC_X.type_name, [TELEMETRY_QOS])
    directory = chunked_bag(tmp_path_factory.mktemp("whole") / "b", spec)
    return split_files(directory)[0].read_bytes()


def sequences(bag: BagReader) -> list[int]:
    return [bag.decode(m).sequence for m in bag.messages()]


def test_unclosed_bag_is_refused_with_a_clear_message(tmp_path: Path, agc_spec: TopicSpec) -> None:
    bag_dir = chunked_bag(tmp_path / "cal01_day019", agc_spec, 23, close=False)
    with pytest.raises(BagError, match=r"was not closed .*no metadata.yaml.*20 messages are readable"):
        BagReader(bag_dir)
    bag = BagReader(bag_dir, allow_unclosed=True)
    assert not bag.info.closed and not bag.info.has_metadata
    assert sequences(bag) == list(range(1, 21))  # up to the last flush
    assert any("not closed: ends at byte" in p for p in bag.info.problems)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.integers(min_value=8, max_value=1_000_000))
def test_any_truncation_leaves_a_readable_prefix(closed_split_bytes: bytes, cut: int) -> None:
    cut = min(cut, len(closed_split_bytes))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "t_0.mcap"
        path.write_bytes(closed_split_bytes[:cut])
        bag = BagReader(path, allow_unclosed=True)
        got = sequences(bag)
        assert got == list(range(1, len(got) + 1))  # a prefix, in order, nothing invented
        if cut == len(closed_split_bytes):
            assert bag.info.closed and len(got) == COUNT
        else:
            assert not bag.info.closed
            assert any("truncated at byte" in p or "not closed" in p for p in bag.info.problems)
            with pytest.raises(BagError, match="was not closed or is damaged"):
                BagReader(path)


def test_truncation_reports_the_offset(tmp_path: Path, closed_split_bytes: bytes) -> None:
    path = tmp_path / "t_0.mcap"
    path.write_bytes(closed_split_bytes[: len(closed_split_bytes) // 2])
    scan = scan_split(path)
    assert not scan.closed
    assert f"of {len(closed_split_bytes) // 2}" in scan.damage
    assert 0 < scan.readable_bytes <= len(closed_split_bytes) // 2


def test_corrupt_chunk_keeps_everything_before_it(tmp_path: Path, closed_split_bytes: bytes) -> None:
    with io.BytesIO(closed_split_bytes) as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    chunk = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)[len(summary.chunk_indexes) // 2]
    data = bytearray(closed_split_bytes)
    data[chunk.chunk_start_offset + chunk.chunk_length - 3] ^= 0xFF  # inside the chunk's records: bad CRC
    path = tmp_path / "c_0.mcap"
    path.write_bytes(bytes(data))
    scan = scan_split(path)
    assert scan.damage.startswith(f"c_0.mcap: damaged at byte {chunk.chunk_start_offset} of {len(data)}")
    assert [m.sequence for m in scan.messages] == list(range(1, len(scan.messages) + 1))
    assert 0 < len(scan.messages) < COUNT
    bag = BagReader(path)  # its summary is intact: the damage shows while reading
    read: list[int] = []
    with pytest.raises(BagError, match=r"c_0.mcap: damaged after log time .* 'hga-bag recover' keeps them"):
        for message in bag.messages():
            read.append(bag.decode(message).sequence)
    assert read == list(range(1, len(scan.messages) + 1))
    assert any("damaged after log time" in p for p in bag.check())


def test_not_an_mcap_file_is_named(tmp_path: Path) -> None:
    path = tmp_path / "x_0.mcap"
    path.write_bytes(b"hello")
    with pytest.raises(BagError, match="not an MCAP file"):
        BagReader(path)
    with pytest.raises(BagError, match="no such bag"):
        BagReader(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="no .mcap files"):
        BagReader(tmp_path / "empty")


def test_campaign_directory_is_not_a_bag(tmp_path: Path) -> None:
    passes.save_index(tmp_path, passes.CampaignIndex("mvm73", "sim"))
    with pytest.raises(BagError, match="is a campaign directory"):
        BagReader(tmp_path)


def test_metadata_that_misses_a_split_or_lists_a_missing_one(tmp_path: Path, agc_spec: TopicSpec) -> None:
    bag_dir = chunked_bag(tmp_path / "b", agc_spec, 10)
    shutil.copyfile(split_files(bag_dir)[0], bag_dir / "b_1.mcap")
    with pytest.raises(BagError, match=r"not listed in metadata.yaml: b_1.mcap"):
        BagReader(bag_dir)
    (bag_dir / "b_0.mcap").unlink()
    with pytest.raises(BagError, match="lists split\\(s\\) that are missing: b_0.mcap"):
        BagReader(bag_dir)


def test_metadata_counts_are_checked(tmp_path: Path, agc_spec: TopicSpec) -> None:
    bag_dir = chunked_bag(tmp_path / "b", agc_spec, 10)
    path = bag_dir / "metadata.yaml"
    document = yaml.safe_load(path.read_text())
    document["rosbag2_bagfile_information"]["topics_with_message_count"][0]["message_count"] = 11
    path.write_text(yaml.safe_dump(document))
    bag = BagReader(bag_dir)
    assert bag.info.closed
    assert bag.check() == [f"metadata.yaml: topic {agc_spec.name} says 11 messages, the splits hold 10"]


def raw_mcap(path: Path, schema_name: str, schema_text: str, type_hash: str, payloads: list[bytes]) -> Path:
    """An MCAP file written by hand (to plant wrong or missing schemas)."""
    with path.open("wb") as stream:
        writer = McapWriter(stream, compression=CompressionType.NONE)
        writer.start(profile="ros2", library="test")
        schema_id = writer.register_schema(schema_name, "ros2msg", schema_text.encode()) if schema_name else 0
        channel = writer.register_channel(topics.AGC_X.name, "cdr", schema_id,
                                          {"offered_qos_profiles": qos_yaml([TELEMETRY_QOS]),
                                           "topic_type_hash": type_hash})
        for i, payload in enumerate(payloads, start=1):
            writer.add_message(channel, log_time=i * NS, data=payload, publish_time=i * NS)
        writer.finish()
    return path


def test_wrong_schema_is_reported_and_undecodable_bytes_name_the_topic(tmp_path: Path) -> None:
    real = ros2msg_schema(topics.AGC_X.type_name)
    wrong = real.replace("float64 signal_dbm", "float32 signal_dbm")
    path = raw_mcap(tmp_path / "w_0.mcap", topics.AGC_X.type_name, wrong, rihs01_hash(topics.AGC_X.type_name),
                    [agc_cdr(1, NS)])
    problems = BagReader(path).check()
    assert any("wrong schema: the stored schema of hga_msgs/msg/AgcMeasurement hashes to" in p for p in problems)
    assert any("/ground/agc/x_band at log time 1000000000 ns: the CDR bytes do not fit" in p for p in problems)
    torn = raw_mcap(tmp_path / "t_0.mcap", topics.AGC_X.type_name, real, rihs01_hash(topics.AGC_X.type_name),
                    [agc_cdr(1, NS), agc_cdr(2, 2 * NS)[:12]])
    bag = BagReader(torn)
    first, second = bag.messages()
    assert bag.decode(first).sequence == 1
    with pytest.raises(BagError, match="at log time 2000000000 ns: the CDR bytes do not fit the schema of"):
        bag.decode(second)


def test_unknown_type_can_be_read_raw_but_not_decoded(tmp_path: Path) -> None:
    path = raw_mcap(tmp_path / "u_0.mcap", "", "", "", [b"\x00\x01\x00\x00\x01\x02"])
    bag = BagReader(path)
    assert any("no schema in the bag (unknown type)" in p for p in bag.info.problems)
    (message,) = bag.messages()
    assert message.data == b"\x00\x01\x00\x00\x01\x02"
    with pytest.raises(BagError, match="unknown type\\): cannot decode"):
        bag.decode(message)


def test_a_type_the_graph_does_not_know_decodes_with_the_bags_own_schema(tmp_path: Path) -> None:
    separator = "=" * 80
    old_text = (f"std_msgs/Header header\nuint64 sequence\nfloat64 level_dbm\n{separator}\nMSG: std_msgs/Header\n"
                f"builtin_interfaces/Time stamp\nstring frame_id\n{separator}\nMSG: builtin_interfaces/Time\n"
                f"int32 sec\nuint32 nanosec\n")
    types = types_from_schema("old_msgs/msg/Level", old_text)
    assert {"old_msgs/msg/Level", "std_msgs/msg/Header", "builtin_interfaces/msg/Time"} <= set(types)
    store = store_for_schema("old_msgs/msg/Level", old_text, "test")
    level = store.types["old_msgs/msg/Level"](header=store.types["std_msgs/msg/Header"](
        stamp=store.types["builtin_interfaces/msg/Time"](sec=3, nanosec=0), frame_id="x"), sequence=7,
        level_dbm=-131.5)
    payload = bytes(store.serialize_cdr(level, "old_msgs/msg/Level"))
    path = raw_mcap(tmp_path / "o_0.mcap", "old_msgs/msg/Level", old_text, store.hash_rihs01("old_msgs/msg/Level"),
                    [payload])
    bag = BagReader(path)
    assert bag.check() == []
    (message,) = bag.messages()
    assert bag.decode(message).level_dbm == pytest.approx(-131.5, abs=0.0)


def test_single_mcap_file_and_read_all(tmp_path: Path, agc_spec: TopicSpec) -> None:
    bag_dir = chunked_bag(tmp_path / "b", agc_spec, 7)
    messages = read_all(split_files(bag_dir)[0])
    assert [m.topic for m in messages] == [agc_spec.name] * 7
    assert [m.log_time_ns for m in messages] == [START_NS + i * NS for i in range(1, 8)]


def test_messages_filter_by_topic_and_time(tmp_path: Path, agc_spec: TopicSpec) -> None:
    bag = BagReader(chunked_bag(tmp_path / "b", agc_spec, 10))
    window = list(bag.messages([agc_spec.name], start_ns=START_NS + 3 * NS, stop_ns=START_NS + 6 * NS))
    assert [bag.decode(m).sequence for m in window] == [3, 4, 5]
    assert list(bag.messages(["/nothing"])) == []


def test_qos_round_trip_and_v8_integers() -> None:
    profiles = (LATCHED_QOS, OfferedQos(reliability="best_effort", deadline_ns=5 * NS))
    assert parse_qos(qos_yaml(profiles), "here") == profiles
    assert parse_qos([p.to_rosbag2() for p in profiles], "here") == profiles
    v8 = {"history": 3, "depth": 0, "reliability": 1, "durability": 1, "deadline": {"sec": 0, "nsec": 0},
          "lifespan": {"sec": 0, "nsec": 0}, "liveliness": 1, "liveliness_lease_duration": {"sec": 0, "nsec": 0},
          "avoid_ros_namespace_conventions": False}
    (parsed,) = parse_qos([v8], "v8")
    assert (parsed.history, parsed.durability, parsed.deadline_ns) == ("unknown", "transient_local", 0)
    with pytest.raises(BagError, match=r"v8\[0\].reliability: 'sometimes' is not one of"):
        parse_qos([{**v8, "reliability": "sometimes"}], "v8")
    with pytest.raises(BagError, match="misses key 'depth'"):
        parse_qos([{k: v for k, v in v8.items() if k != "depth"}], "v8")


def test_list_passes_reads_the_index(tmp_path: Path) -> None:
    index = passes.CampaignIndex("mvm73", "sim")
    index.upsert(passes.SegmentEntry.opened(passes.Segment(passes.SegmentKind.CRUISE, 0, 0.0)))
    index.upsert(passes.SegmentEntry.opened(passes.Segment(passes.SegmentKind.PASS, 1, 19.2)))
    passes.save_index(tmp_path, index)
    assert [e.name for e in list_passes(tmp_path)] == ["cruise_start", "cal01_day019"]
    assert [e.name for e in list_passes(tmp_path, passes_only=True)] == ["cal01_day019"]
