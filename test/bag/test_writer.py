"""The rosbag2 writer: what is on disk, read back by three independent readers."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from bag_factories import DAY_NS, LATCHED_QOS, NS, TELEMETRY_QOS, agc_cdr, navigation_cdr, status_cdr
from mcap.reader import make_reader
from mcap_ros2.reader import read_ros2_messages
from rosbag2_yaml import decode_text
from rosbags.rosbag2 import Reader as RosbagsReader

from hga_pointing import topics
from hga_pointing.bag import passes
from hga_pointing.bag.format import split_files
from hga_pointing.bag.metadata import CUSTOM_REPAIRED
from hga_pointing.bag.reader import BagReader
from hga_pointing.bag.recorder import CampaignRecorder, RecorderOptions
from hga_pointing.bag.recovery import recover_bag
from hga_pointing.bag.split_file import TopicSpec
from hga_pointing.bag.typestore import graph_typestore, rihs01_hash
from hga_pointing.bag.writer import BagWriter, flush_loss_bound_s
from hga_pointing.errors import BagError

START_NS = 19 * DAY_NS


def write_agc_bag(directory: Path, spec: TopicSpec, count: int, **kwargs: object) -> BagWriter:
    writer = BagWriter(directory, **kwargs).open()  # type: ignore[arg-type]
    writer.add_topic(spec)
    for sequence in range(1, count + 1):
        writer.write(spec.name, START_NS + sequence * NS, agc_cdr(sequence, START_NS + sequence * NS))
    return writer


def test_closed_bag_reads_back_with_three_readers(tmp_path: Path, agc_spec: TopicSpec, nav_spec: TopicSpec) -> None:
    bag = tmp_path / "pass"
    writer = write_agc_bag(bag, agc_spec, 50)
    writer.add_topic(nav_spec)
    writer.write(nav_spec.name, START_NS + 51 * NS, navigation_cdr(1, START_NS + 51 * NS))
    writer.close()

    ours = BagReader(bag)
    assert ours.info.closed and ours.info.problems == []
    assert ours.info.counts() == {agc_spec.name: 50, nav_spec.name: 1}
    assert [ours.decode(m).sequence for m in ours.messages([agc_spec.name])] == list(range(1, 51))
    with RosbagsReader(bag) as rosbags:
        assert {c.topic: c.msgcount for c in rosbags.connections} == {agc_spec.name: 50, nav_spec.name: 1}
        assert sum(1 for _ in rosbags.messages()) == 51
    decoded = list(read_ros2_messages(str(split_files(bag)[0])))
    assert [m.ros_msg.sequence for m in decoded if m.channel.topic == agc_spec.name] == list(range(1, 51))
    assert decoded[-1].ros_msg.beta_s_rad == pytest.approx(0.5, abs=0.0)


def test_metadata_is_rosbag2_v9_with_offered_qos_and_type_hash(tmp_path: Path, agc_spec: TopicSpec,
                                                               nav_spec: TopicSpec) -> None:
    writer = write_agc_bag(tmp_path / "b", agc_spec, 3)
    writer.add_topic(nav_spec)
    writer.close()
    body = yaml.safe_load((tmp_path / "b" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert (body["version"], body["storage_identifier"], body["ros_distro"]) == (9, "mcap", "kilted")
    assert body["relative_file_paths"] == ["b_0.mcap"]
    assert body["message_count"] == 3
    assert body["starting_time"]["nanoseconds_since_epoch"] == START_NS + NS
    assert body["duration"]["nanoseconds"] == 2 * NS
    by_name = {t["topic_metadata"]["name"]: t for t in body["topics_with_message_count"]}
    nav = by_name[nav_spec.name]["topic_metadata"]
    assert nav["type_description_hash"] == rihs01_hash(topics.NAVIGATION.type_name)
    (profile,) = nav["offered_qos_profiles"]
    assert (profile["reliability"], profile["durability"], profile["history"]) == ("reliable", "transient_local",
                                                                                     "unknown")
    assert profile["deadline"] == {"sec": 9223372036, "nsec": 854775807}  # rmw's infinite duration
    assert by_name[nav_spec.name]["message_count"] == 0


def rosbag2_records(split: Path) -> list[dict[str, str]]:
    with split.open("rb") as stream:
        return [dict(m.metadata) for m in make_reader(stream).iter_metadata() if m.name == "rosbag2"]


def test_every_split_carries_the_bag_metadata_document_rosbag2_decodes(tmp_path: Path, agc_spec: TopicSpec,
                                                                       nav_spec: TopicSpec) -> None:
    writer = write_agc_bag(tmp_path / "b", agc_spec, 0, max_split_bytes=2000, custom_data={"campaign": "test"})
    writer.add_topic(nav_spec)
    for sequence in range(1, 61):
        writer.write(agc_spec.name, START_NS + sequence * NS, agc_cdr(sequence, START_NS + sequence * NS))
        if sequence % 10 == 0:
            writer.flush()
    writer.close()
    splits = split_files(tmp_path / "b")
    assert len(splits) >= 3
    total = 0
    for number, split in enumerate(splits):
        (record,) = rosbag2_records(split)
        assert record["ROS_DISTRO"] == "kilted"  # the entry Humble and Jazzy read
        document = decode_text(record["serialized_metadata"], f"{split.name} rosbag2 record")
        assert (document["version"], document["storage_identifier"], document["ros_distro"]) == (9, "mcap", "kilted")
        assert document["relative_file_paths"] == [p.name for p in splits[:number + 1]]
        assert document["custom_data"]["campaign"] == "test"
        total += document["files"][-1]["message_count"]
        assert document["message_count"] == total == sum(count for _, count in document["topics"])
        assert {t["name"] for t, _ in document["topics"]} == {agc_spec.name, nav_spec.name}
    assert total == 60
    on_disk = decode_text(yaml.safe_dump(yaml.safe_load((tmp_path / "b" / "metadata.yaml").read_text())[
        "rosbag2_bagfile_information"]), "metadata.yaml")
    last = decode_text(rosbag2_records(splits[-1])[0]["serialized_metadata"], "last split")
    assert on_disk == last


def test_repaired_and_recovered_splits_carry_a_document_rosbag2_decodes(tmp_path: Path,
                                                                        agc_spec: TopicSpec) -> None:
    writer = write_agc_bag(tmp_path / "b", agc_spec, 12)
    writer.flush()
    writer.abandon()
    recover_bag(tmp_path / "b", tmp_path / "fixed")
    (recovered,) = split_files(tmp_path / "fixed")
    document = decode_text(rosbag2_records(recovered)[0]["serialized_metadata"], "recovered split")
    assert document["relative_file_paths"] == [recovered.name] and document["message_count"] == 12
    assert "not closed" in document["custom_data"]["hga_recovered_from"]
    BagWriter(tmp_path / "b").open().close()  # reopening repairs b_0 in place
    repaired = split_files(tmp_path / "b")[0]
    document = decode_text(rosbag2_records(repaired)[0]["serialized_metadata"], "repaired split")
    assert document["relative_file_paths"] == ["b_0.mcap"] and document["message_count"] == 12
    assert "b_0.mcap" in document["custom_data"][CUSTOM_REPAIRED]


def test_the_rosbag2_decoder_stand_in_refuses_what_rosbag2_refuses() -> None:
    from rosbag2_yaml import DecodeError
    with pytest.raises(DecodeError, match='first invalid key: "version"'):
        decode_text("split: b_0.mcap\nmessage_count: 3\n", "old record")
    with pytest.raises(DecodeError, match='first invalid key: "version"'):
        decode_text("recovered from b_0.mcap: closed", "plain string")
    good = yaml.safe_load(yaml.safe_dump({"version": 9}))
    with pytest.raises(DecodeError, match='first invalid key: "storage_identifier"'):
        decode_text(yaml.safe_dump(good), "partial")
    with pytest.raises(DecodeError, match="is not an uint"):
        decode_text("version: 9\nstorage_identifier: mcap\nduration: {nanoseconds: -1}\n", "negative")


def test_mcap_channels_carry_qos_and_hash_and_ros2msg_schemas(tmp_path: Path, nav_spec: TopicSpec) -> None:
    writer = BagWriter(tmp_path / "b").open()
    writer.add_topic(nav_spec)
    writer.write(nav_spec.name, START_NS, navigation_cdr(1, START_NS))
    writer.close()
    with split_files(tmp_path / "b")[0].open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    (channel,) = summary.channels.values()
    schema = summary.schemas[channel.schema_id]
    assert (schema.name, schema.encoding) == (topics.NAVIGATION.type_name, "ros2msg")
    assert schema.data.decode() == graph_typestore().generate_msgdef(topics.NAVIGATION.type_name, ros_version=2)[0]
    assert channel.message_encoding == "cdr"
    assert channel.metadata["topic_type_hash"] == rihs01_hash(topics.NAVIGATION.type_name)
    assert "durability: transient_local" in channel.metadata["offered_qos_profiles"]


def test_flush_bound_is_stated_and_unflushed_messages_are_all_that_a_kill_loses(
        tmp_path: Path, agc_spec: TopicSpec, fake_clock) -> None:  # noqa: ANN001 - fixture
    assert flush_loss_bound_s(0.5) == pytest.approx(0.625, abs=1e-12)
    writer = BagWriter(tmp_path / "b", flush_period_s=0.5, clock=fake_clock).open()
    writer.add_topic(agc_spec)
    for sequence in range(1, 31):  # 10 ms apart: flushed once the oldest is 0.5 s old
        writer.write(agc_spec.name, sequence * NS, agc_cdr(sequence, sequence * NS))
        fake_clock.advance(0.01)
    assert writer.flushes == 0 and writer.unflushed == 30
    fake_clock.advance(0.2)
    assert writer.flush_if_due() is True  # the timer's check: oldest is 0.5 s old
    for sequence in range(31, 41):
        writer.write(agc_spec.name, sequence * NS, agc_cdr(sequence, sequence * NS))
    writer.abandon()  # SIGKILL: the last 10 were only in memory
    bag = BagReader(tmp_path / "b", allow_unclosed=True)
    assert not bag.info.closed
    assert [bag.decode(m).sequence for m in bag.messages()] == list(range(1, 31))


def test_a_message_that_waited_in_its_queue_is_flushed_by_its_age_since_receipt(
        tmp_path: Path, agc_spec: TopicSpec, fake_clock) -> None:  # noqa: ANN001 - fixture
    """The recorder takes queued messages in batches: the flush bound holds from each one's receipt."""
    writer = BagWriter(tmp_path / "b", flush_period_s=0.5, clock=fake_clock).open()
    writer.add_topic(agc_spec)
    writer.write(agc_spec.name, 1 * NS, agc_cdr(1, 1 * NS), waited_s=0.0)
    writer.write(agc_spec.name, 2 * NS, agc_cdr(2, 2 * NS), waited_s=0.3)  # received before the first
    fake_clock.advance(0.19)
    assert writer.flush_if_due() is False  # its age since receipt: 0.49 s
    fake_clock.advance(0.02)
    assert writer.flush_if_due() is True and writer.unflushed == 0  # 0.51 s, though the first is 0.21 s old
    writer.write(agc_spec.name, 3 * NS, agc_cdr(3, 3 * NS), waited_s=0.6)  # older than the period: at once
    assert writer.unflushed == 0 and writer.flushes == 2


def test_reopening_an_unclosed_bag_repairs_it_and_continues_in_a_new_split(tmp_path: Path,
                                                                          agc_spec: TopicSpec) -> None:
    writer = write_agc_bag(tmp_path / "b", agc_spec, 20)
    writer.flush()
    writer.abandon()
    again = BagWriter(tmp_path / "b").open()
    assert len(again.repairs) == 1 and "20 messages kept" in again.repairs[0]
    again.add_topic(agc_spec)
    for sequence in range(21, 26):
        again.write(agc_spec.name, START_NS + sequence * NS, agc_cdr(sequence, START_NS + sequence * NS))
    again.close()
    assert [p.name for p in split_files(tmp_path / "b")] == ["b_0.mcap", "b_1.mcap"]
    bag = BagReader(tmp_path / "b")
    assert bag.info.closed and all(s.closed for s in bag.info.splits)
    assert [bag.decode(m).sequence for m in bag.messages()] == list(range(1, 26))
    assert "20 messages kept" in bag.info.custom_data[CUSTOM_REPAIRED]
    with RosbagsReader(tmp_path / "b") as rosbags:
        assert sum(1 for _ in rosbags.messages()) == 25


def test_reopening_a_closed_bag_keeps_it_whole(tmp_path: Path, agc_spec: TopicSpec) -> None:
    write_agc_bag(tmp_path / "b", agc_spec, 5).close()
    again = BagWriter(tmp_path / "b").open()
    assert not (tmp_path / "b" / "metadata.yaml").exists()  # recording again: not closed until close()
    again.add_topic(agc_spec)
    again.write(agc_spec.name, START_NS + 6 * NS, agc_cdr(6, START_NS + 6 * NS))
    again.close()
    assert BagReader(tmp_path / "b").info.counts() == {agc_spec.name: 6}


def test_size_limit_starts_new_splits(tmp_path: Path, agc_spec: TopicSpec) -> None:
    writer = write_agc_bag(tmp_path / "b", agc_spec, 0, max_split_bytes=2000)
    for sequence in range(1, 101):
        writer.write(agc_spec.name, sequence * NS, agc_cdr(sequence, sequence * NS))
        if sequence % 10 == 0:
            writer.flush()
    writer.close()
    assert len(split_files(tmp_path / "b")) >= 3
    with RosbagsReader(tmp_path / "b") as rosbags:
        assert sum(1 for _ in rosbags.messages()) == 100


def test_recover_writes_a_closed_copy_of_what_is_readable(tmp_path: Path, agc_spec: TopicSpec) -> None:
    writer = write_agc_bag(tmp_path / "b", agc_spec, 12)
    writer.flush()
    writer.abandon()
    report = recover_bag(tmp_path / "b", tmp_path / "fixed")
    assert report.message_count == 12 and len(report.notes) == 1
    fixed = BagReader(tmp_path / "fixed")
    assert fixed.info.closed and fixed.check() == []
    with pytest.raises(BagError, match="exists already"):
        recover_bag(tmp_path / "b", tmp_path / "fixed")


def test_topic_spec_refuses_unknown_types_relative_names_and_wrong_hashes() -> None:
    with pytest.raises(BagError, match="unknown message type 'hga_msgs/msg/Nope'"):
        TopicSpec.create("/x", "hga_msgs/msg/Nope")
    with pytest.raises(BagError, match="absolute name"):
        TopicSpec.create("x", topics.AGC_X.type_name)
    with pytest.raises(BagError, match="wrong schema: the live type hash"):
        TopicSpec.create("/x", topics.AGC_X.type_name, live_type_hash="RIHS01_" + "0" * 64)
    spec = TopicSpec.create("/x", topics.AGC_X.type_name, [TELEMETRY_QOS, TELEMETRY_QOS],
                            live_type_hash=rihs01_hash(topics.AGC_X.type_name))
    assert spec.offered_qos == (TELEMETRY_QOS,)


def test_writing_an_unadded_topic_or_after_close_is_refused(tmp_path: Path, agc_spec: TopicSpec) -> None:
    writer = BagWriter(tmp_path / "b").open()
    with pytest.raises(BagError, match="was not added"):
        writer.write("/nope", 0, b"\x00\x01\x00\x00")
    writer.add_topic(agc_spec)
    writer.close()
    with pytest.raises(BagError, match="not open for writing"):
        writer.write(agc_spec.name, 0, agc_cdr(1, 0))


# -- the campaign recorder ---------------------------------------------------------------------------

IDLE, SETUP, PATTERN, DONE = 0, 2, 3, 5


def feed_campaign(recorder: CampaignRecorder, script: list[tuple[int, int]], per_status: int = 3) -> dict[str, int]:
    """One status per step of the script, each followed by ``per_status`` AGC samples; navigation first."""
    published = {topics.AGC_X.name: 0, topics.STATUS.name: 0}
    time_ns = START_NS
    if topics.NAVIGATION.name in recorder.specs:
        recorder.record(topics.NAVIGATION.name, navigation_cdr(1, time_ns), time_ns)
        published[topics.NAVIGATION.name] = 1
    for phase, number in script:
        time_ns += NS
        published[topics.STATUS.name] += 1
        recorder.record(topics.STATUS.name, status_cdr(published[topics.STATUS.name], time_ns, phase, number),
                        time_ns)
        for _ in range(per_status):
            time_ns += NS // 10
            published[topics.AGC_X.name] += 1
            recorder.record(topics.AGC_X.name, agc_cdr(published[topics.AGC_X.name], time_ns), time_ns)
    return published


def recorder_with_topics(campaign_dir: Path, specs: list[TopicSpec], **options: object) -> CampaignRecorder:
    recorder = CampaignRecorder(campaign_dir, "mvm73", RecorderOptions(**options))  # type: ignore[arg-type]
    for spec in specs:
        recorder.add_topic(spec)
    return recorder


def test_campaign_splits_by_pass_with_an_index(tmp_path: Path, agc_spec: TopicSpec, status_spec: TopicSpec,
                                               nav_spec: TopicSpec) -> None:
    recorder = recorder_with_topics(tmp_path, [agc_spec, status_spec, nav_spec])
    script = [(IDLE, 0), (SETUP, 1), (PATTERN, 1), (IDLE, 1), (PATTERN, 2), (DONE, 2)]
    published = feed_campaign(recorder, script)
    recorder.close()
    index = passes.load_index(tmp_path)
    names = [e.name for e in index.segments]
    assert names == ["cruise_start", "cal01_day019", "cruise_day019_after_cal01", "cal02_day019",
                     "cruise_day019_after_cal02"]
    assert all(e.closed for e in index.segments)
    assert [e.calibration_number for e in index.passes()] == [1, 2]
    total: dict[str, int] = {}
    for entry in index.segments:
        bag = BagReader(tmp_path / entry.name)
        assert bag.info.counts() == {k: v for k, v in entry.topics.items()}
        for topic, count in bag.info.counts().items():
            total[topic] = total.get(topic, 0) + count - entry.repeated_latched.get(topic, 0)
    assert total == published
    # every later segment starts with the latched navigation, counted as a repeat
    assert [e.repeated_latched.get(topics.NAVIGATION.name, 0) for e in index.segments] == [0, 1, 1, 1, 1]
    assert all(topics.STATUS.name not in e.repeated_latched for e in index.segments)
    pass_one = BagReader(tmp_path / "cal01_day019")
    first = next(iter(pass_one.messages()))
    assert first.topic == topics.NAVIGATION.name  # the pass bag stands alone


def test_status_flapping_reuses_open_bags(tmp_path: Path, agc_spec: TopicSpec, status_spec: TopicSpec) -> None:
    recorder = recorder_with_topics(tmp_path, [agc_spec, status_spec])
    published = feed_campaign(recorder, [(PATTERN, 1), (IDLE, 1)] * 20)
    recorder.close()
    index = passes.load_index(tmp_path)
    assert [e.name for e in index.segments] == ["cal01_day019", "cruise_day019_after_cal01"]
    for entry in index.segments:
        assert len(split_files(tmp_path / entry.name)) == 1
    assert sum(e.topics[topics.AGC_X.name] for e in index.segments) == published[topics.AGC_X.name]


def test_restarted_recorder_continues_the_last_segment_in_a_new_split(tmp_path: Path, agc_spec: TopicSpec,
                                                                      status_spec: TopicSpec) -> None:
    first = recorder_with_topics(tmp_path, [agc_spec, status_spec])
    feed_campaign(first, [(PATTERN, 4)])
    first.bag.flush()  # type: ignore[union-attr]
    first.bag.abandon()  # type: ignore[union-attr]  # SIGKILL
    assert passes.load_index(tmp_path).segments[-1].closed is False
    second = recorder_with_topics(tmp_path, [agc_spec, status_spec])
    second.record(agc_spec.name, agc_cdr(4, START_NS + 10 * NS), START_NS + 10 * NS)
    second.close()
    (entry,) = passes.load_index(tmp_path).segments
    assert (entry.name, entry.closed, entry.sessions) == ("cal04_day019", True, 2)
    bag = BagReader(tmp_path / "cal04_day019")
    assert len(bag.info.splits) == 2 and bag.info.closed
    assert bag.info.counts()[agc_spec.name] == 4


def test_restarted_recorder_closes_bags_left_unclosed_before_recording(tmp_path: Path, agc_spec: TopicSpec,
                                                                       status_spec: TopicSpec) -> None:
    first = recorder_with_topics(tmp_path, [agc_spec, status_spec])
    feed_campaign(first, [(PATTERN, 4)])
    first.bag.flush()  # type: ignore[union-attr]
    first.bag.abandon()  # type: ignore[union-attr]  # SIGKILL
    second = recorder_with_topics(tmp_path, [agc_spec, status_spec])
    assert len(second.repairs) == 1 and second.repairs[0].startswith("cal04_day019: 4 messages kept")
    assert BagReader(tmp_path / "cal04_day019").info.closed  # before any message arrives
    assert passes.load_index(tmp_path).segments[0].closed
    second.record(topics.STATUS.name, status_cdr(9, START_NS + 20 * NS, IDLE, 4), START_NS + 20 * NS)
    second.close()
    assert [e.name for e in passes.load_index(tmp_path).segments] == ["cal04_day019", "cruise_day019_after_cal04"]
    assert len(split_files(tmp_path / "cal04_day019")) == 1


def test_before_the_clock_runs_log_time_is_the_newest_known_sim_time(tmp_path: Path, agc_spec: TopicSpec) -> None:
    recorder = recorder_with_topics(tmp_path, [agc_spec])
    recorder.record(agc_spec.name, agc_cdr(1, START_NS), 0)  # clock reads 0: the header stamp is the best known
    recorder.record(agc_spec.name, agc_cdr(2, START_NS + NS), START_NS + 2 * NS)
    recorder.close()
    bag = BagReader(tmp_path / passes.load_index(tmp_path).segments[0].name)
    assert [m.log_time_ns for m in bag.messages()] == [START_NS, START_NS + 2 * NS]


def test_drops_are_counted_from_sequence_gaps(tmp_path: Path, agc_spec: TopicSpec) -> None:
    recorder = recorder_with_topics(tmp_path, [agc_spec])
    for sequence in (1, 2, 5, 6, 9):
        recorder.record(agc_spec.name, agc_cdr(sequence, sequence * NS), sequence * NS, publisher_gid=b"p",
                        publication_sequence=sequence)
    values = recorder.diagnostics()
    recorder.close()
    assert recorder.total_lost() == 4
    assert values[f"topic {agc_spec.name}"].startswith("received=5 lost=4 lost_dds=4")
    assert values["lost"] == "4"
    assert values["flush_loss_bound_s"] == "0.625"


def test_campaign_refuses_another_time_base(tmp_path: Path, agc_spec: TopicSpec) -> None:
    recorder = recorder_with_topics(tmp_path, [agc_spec])
    recorder.record(agc_spec.name, agc_cdr(1, NS), NS)
    recorder.close()
    with pytest.raises(BagError, match="log time base 'sim'"):
        CampaignRecorder(tmp_path, "mvm73", RecorderOptions(log_time_base="wall"))


def test_latched_qos_marks_specs(agc_spec: TopicSpec, nav_spec: TopicSpec) -> None:
    assert nav_spec.latched and not agc_spec.latched
    assert LATCHED_QOS.latched


def test_every_split_of_the_shipped_example_carries_a_document_rosbag2_decodes() -> None:
    example = Path(__file__).resolve().parents[2] / "bags" / "example"
    splits = sorted(example.glob("*/*.mcap"))
    if not splits:
        pytest.skip(f"no shipped example bag at {example}")
    for split in splits:
        (record,) = rosbag2_records(split)
        document = decode_text(record["serialized_metadata"], str(split.relative_to(example)))
        assert split.name in document["relative_file_paths"]
        assert document["custom_data"]["hga_log_time_base"] == "sim"
        on_disk = yaml.safe_load((split.parent / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        assert document["message_count"] == on_disk["message_count"]
