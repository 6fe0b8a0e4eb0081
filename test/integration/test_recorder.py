"""The recorder executable on real Fast DDS: everything recorded, read back by two independent readers.

A peer process publishes seven hga_msgs/std types on graph topic names
(incrementing ``sequence``, latched topics, /clock, a status script with
two passes, one topic that appears halfway).  The ``recorder`` executable
records them; after SIGINT the bags are read with ``mcap_ros2`` (decoding
every message from the schemas in the file) and with ``rosbags``, and the
counts must equal what the peer published.  A second test SIGKILLs the
recorder mid-stream: the bag reads back up to the last flush (bound:
1.25 x flush_period_s, plus delivery), the tools say it was not closed, and a
restarted recorder repairs it and continues into a new split.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

pytest.importorskip("rclpy", reason="needs the colcon-built environment (make test)")

from mcap.reader import make_reader  # noqa: E402
from mcap_ros2.reader import read_ros2_messages  # noqa: E402
from rosbags.rosbag2 import Reader as RosbagsReader  # noqa: E402

from hga_pointing import topics  # noqa: E402
from hga_pointing.bag import passes  # noqa: E402
from hga_pointing.bag.format import split_files  # noqa: E402
from hga_pointing.bag.metadata import CUSTOM_REPAIRED  # noqa: E402
from hga_pointing.bag.reader import BagReader  # noqa: E402
from hga_pointing.bag.writer import flush_loss_bound_s  # noqa: E402
from hga_pointing.errors import BagError  # noqa: E402

PEERS = Path(__file__).with_name("peers")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from graph import NodeProcess, exe_path  # noqa: E402

pytestmark = pytest.mark.integration
CAMPAIGN = "mvm73_test"
FLUSH_PERIOD_S = 0.2
TICKS, TICK_RATE_HZ = 1200, 80.0
DELIVERY_MARGIN_S = 0.5
"""Allowance for DDS delivery and executor latency on top of the flush bound (generous, stated)."""


def recorder_args(out: Path) -> list[str]:
    return ["--ros-args", "-p", f"output_dir:={out}", "-p", f"campaign:={CAMPAIGN}", "-p",
            "discovery_period_s:=0.2", "-p", f"flush_period_s:={FLUSH_PERIOD_S}", "-p", "index_period_s:=0.5"]


def start_publisher(ticks: int, rate_hz: float) -> subprocess.Popen[str]:
    peer = subprocess.Popen([sys.executable, str(PEERS / "graph_publisher.py"), str(ticks), str(rate_hz)],
                            env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert peer.stdout is not None
    line = peer.stdout.readline()
    assert line.strip() == "ticking", f"publisher did not start: {line!r} {peer.stderr.read() if peer.stderr else ''}"
    return peer


def finish_publisher(peer: subprocess.Popen[str]) -> dict:
    out, err = peer.communicate(timeout=90)
    assert peer.returncode == 0, err
    return json.loads(out.strip().splitlines()[-1])


def recorded_counts(campaign_dir: Path) -> dict[str, int]:
    """Messages per topic over every segment, latched repeats taken out."""
    totals: dict[str, int] = {}
    for entry in passes.load_index(campaign_dir).segments:
        for topic, count in BagReader(campaign_dir / entry.name).info.counts().items():
            totals[topic] = totals.get(topic, 0) + count - entry.repeated_latched.get(topic, 0)
    return totals


def test_recorder_records_every_topic_and_two_readers_agree(tmp_path: Path) -> None:
    recorder = NodeProcess("recorder", recorder_args(tmp_path), log_dir=tmp_path)
    try:
        published = finish_publisher(start_publisher(400, 200.0))
    finally:
        assert recorder.stop() == 0, recorder.log()
    campaign_dir = tmp_path / CAMPAIGN
    index = passes.load_index(campaign_dir)
    assert [e.name for e in index.segments] == ["cruise_start", "cal01_day019", "cruise_day019_after_cal01",
                                                "cal02_day019", "cruise_day019_after_cal02"]
    assert all(e.closed for e in index.segments)

    counts = recorded_counts(campaign_dir)
    assert {t: counts.get(t) for t in published["counts"]} == published["counts"]

    mcap_counts: dict[str, int] = {}
    rosbags_counts: dict[str, int] = {}
    for entry in index.segments:
        bag_dir = campaign_dir / entry.name
        for split in split_files(bag_dir):
            for message in read_ros2_messages(str(split)):  # decodes with the schema stored in the file
                mcap_counts[message.channel.topic] = mcap_counts.get(message.channel.topic, 0) + 1
        with RosbagsReader(bag_dir) as reader:
            for connection, _, _raw in reader.messages():
                rosbags_counts[connection.topic] = rosbags_counts.get(connection.topic, 0) + 1
        ours = BagReader(bag_dir)
        assert ours.check() == []
    for topic, count in published["counts"].items():
        repeats = sum(e.repeated_latched.get(topic, 0) for e in index.segments)
        assert mcap_counts[topic] - repeats == count, topic
        assert rosbags_counts[topic] - repeats == count, topic

    sequences: list[int] = []
    for entry in index.segments:
        bag = BagReader(campaign_dir / entry.name)
        sequences += [bag.decode(m).sequence for m in bag.messages([topics.ATTITUDE_TELEMETRY.name])]
    assert sequences == list(range(1, 401))  # in order across the pass bags

    first_pass = yaml.safe_load((campaign_dir / "cal01_day019" / "metadata.yaml").read_text())
    meta = {t["topic_metadata"]["name"]: t["topic_metadata"]
            for t in first_pass["rosbag2_bagfile_information"]["topics_with_message_count"]}
    for topic, live_hash in published["hashes"].items():
        assert meta[topic]["type_description_hash"] == live_hash, topic  # rclpy's TopicEndpointInfo hash
    with split_files(campaign_dir / "cal01_day019")[0].open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    for channel in summary.channels.values():
        if channel.topic in published["hashes"]:
            assert channel.metadata["topic_type_hash"] == published["hashes"][channel.topic]
    for latched in (topics.NAVIGATION, topics.STATUS, topics.TRUTH_PARAMETERS):
        assert {p["durability"] for p in meta[latched.name]["offered_qos_profiles"]} == {"transient_local"}
    assert {p["reliability"] for p in meta[topics.CLOCK.name]["offered_qos_profiles"]} == {"best_effort"}

    diagnostics = recorder_diagnostics(campaign_dir / index.segments[-1].name)
    assert diagnostics["lost"] == "0" and int(diagnostics["received"]) > 0
    assert diagnostics["flush_loss_bound_s"] == f"{flush_loss_bound_s(FLUSH_PERIOD_S):.3f}"


def recorder_diagnostics(bag_dir: Path) -> dict[str, str]:
    """The recorder's last /diagnostics values, as it recorded them itself."""
    bag = BagReader(bag_dir)
    values: dict[str, str] = {}
    for message in bag.messages([topics.DIAGNOSTICS.name]):
        for status in bag.decode(message).status:
            if status.name.endswith("recorder"):
                values = {kv.key: kv.value for kv in status.values}
    assert values, "the recorder's diagnostics were not recorded"
    return values


def on_disk_sequences(campaign_dir: Path, topic: str) -> set[int]:
    found: set[int] = set()
    for entry in passes.load_index(campaign_dir).segments:
        bag = BagReader(campaign_dir / entry.name, allow_unclosed=True)
        found |= {bag.decode(m).sequence for m in bag.messages([topic])}
    return found


SIGKILL_TICKS = 2000
"""The SIGKILL test's stream: pass 1 from 5.0 s to 11.25 s after "ticking", so that the
recorder, killed 0.5 s into it, is back before the pass ends: the check of the killed bag
and the restart take about 3 s of start-up (more on a loaded machine), and with 1,200 ticks
(pass 1 ending 3.25 s after the kill) a restart that came late began the next segment instead."""


def _shm_ports(pid: int) -> list[str]:
    """The Fast DDS shared-memory port queues process ``pid`` maps (its listening ports among them)."""
    try:
        maps = Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return []
    return sorted({line.rsplit("/", 1)[1] for line in maps.splitlines() if "/dev/shm/fastdds_port" in line})


def test_sigkill_keeps_everything_up_to_the_last_flush_and_a_restart_continues(tmp_path: Path) -> None:
    campaign_dir = tmp_path / CAMPAIGN
    recorder = NodeProcess("recorder", recorder_args(tmp_path), log_dir=tmp_path)
    peer = start_publisher(SIGKILL_TICKS, TICK_RATE_HZ)
    restarted: NodeProcess | None = None
    ports: dict[str, list[str]] = {}
    try:
        time.sleep(0.2 * SIGKILL_TICKS / TICK_RATE_HZ + 0.5)  # 0.5 s into pass 1
        killed_at_s = time.time()
        ports["killed"] = _shm_ports(recorder.proc.pid)
        recorder.kill()  # SIGKILL
        killed_segment = campaign_dir / passes.load_index(campaign_dir).segments[-1].name
        with pytest.raises(BagError, match="was not closed"):
            BagReader(killed_segment)
        check = subprocess.run([str(exe_path("hga-bag")), "check", str(killed_segment)], capture_output=True,
                               text=True, env=dict(os.environ), timeout=60)
        assert check.returncode == 1 and "NOT CLOSED" in check.stderr and "did not close this bag" in check.stderr
        after_kill = on_disk_sequences(campaign_dir, topics.ATTITUDE_TELEMETRY.name)
        time.sleep(0.2)
        restarted = NodeProcess("recorder", recorder_args(tmp_path), log_dir=tmp_path)
        published = finish_publisher(peer)
    finally:
        if peer.poll() is None:
            peer.kill()
        if restarted is not None:
            ports["restarted"] = _shm_ports(restarted.proc.pid)
            assert restarted.stop() == 0, restarted.log()
    ticks = published["tick_wall_s"]
    must_have = {tick for tick, wall_s in enumerate(ticks, start=1)
                 if wall_s < killed_at_s - flush_loss_bound_s(FLUSH_PERIOD_S) - DELIVERY_MARGIN_S}
    assert len(must_have) > 100
    assert must_have <= after_kill, f"lost before the last flush: {sorted(must_have - after_kill)[:10]}"
    assert after_kill == set(range(1, max(after_kill) + 1))  # a prefix: nothing torn out of the middle

    assert killed_segment.name == "cal01_day019"
    bag = BagReader(killed_segment)  # repaired by the restarted recorder, which continued the pass
    assert len(bag.info.splits) == 2 and all(split.intact for split in bag.info.splits)
    assert "messages kept" in bag.info.custom_data[CUSTOM_REPAIRED]
    entry = passes.load_index(campaign_dir).by_name(killed_segment.name)
    assert entry is not None and entry.sessions == 2 and entry.closed
    with RosbagsReader(killed_segment) as reader:
        assert sum(1 for _ in reader.messages()) == bag.info.message_count
    final = on_disk_sequences(campaign_dir, topics.ATTITUDE_TELEMETRY.name)
    # The restarted recorder records the rest of the stream (how soon after the restart it is
    # subscribed again depends on the machine's load, so only the end is required).
    # Seen once: the restarted recorder matched the peer yet heard nothing from it for the
    # whole stream (only its own /rosout and /diagnostics).  Which shared-memory ports each
    # recorder mapped tells whether the new one took over the killed one's listening port.
    assert SIGKILL_TICKS in final and final - after_kill, (
        f"the restarted recorder has ticks {min(final - after_kill, default=None)}.."
        f"{max(final - after_kill, default=None)} of {SIGKILL_TICKS}; per split: "
        f"{[split.counts for split in bag.info.splits]}; Fast DDS ports mapped: {ports}\n"
        f"{restarted.log() if restarted else ''}")


def test_a_publisher_with_weaker_qos_joining_later_is_recorded_too(tmp_path: Path) -> None:
    recorder = NodeProcess("recorder", recorder_args(tmp_path), log_dir=tmp_path)
    try:
        run = subprocess.run([sys.executable, str(PEERS / "mixed_qos_publisher.py"), "50"], capture_output=True,
                             text=True, env=dict(os.environ), timeout=60)
    finally:
        assert recorder.stop() == 0, recorder.log()
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout.strip().splitlines()[-1]) == {"reliable": 50, "best_effort": 50}
    campaign_dir = tmp_path / CAMPAIGN
    (entry,) = passes.load_index(campaign_dir).segments
    bag = BagReader(campaign_dir / entry.name)
    sequences = [bag.decode(m).sequence for m in bag.messages(["/test/mixed_qos"])]
    assert sorted(set(sequences)) == list(range(1, 101))
    assert "re-subscribed to match it" in recorder.log()
