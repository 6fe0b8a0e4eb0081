"""The replay executable on real Fast DDS: a fresh subscriber gets every message, in order, on time.

Bags are written by :class:`hga_pointing.bag.writer.BagWriter` with known log
times (irregular steps and a 1000-s clock jump), then replayed into a
separate subscriber process.  Timing tolerance (stated): at rate 2 each
message arrives within 50 ms of its due time relative to the first one
(bag-time offset, with gaps over ``max_gap_s`` shortened, divided by the rate).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="needs the colcon-built environment (make test)")

from hga_pointing import topics  # noqa: E402
from hga_pointing.bag.format import OfferedQos  # noqa: E402
from hga_pointing.bag.replay import compressed_delta_ns  # noqa: E402
from hga_pointing.bag.split_file import TopicSpec  # noqa: E402
from hga_pointing.bag.typestore import graph_typestore  # noqa: E402
from hga_pointing.bag.writer import BagWriter  # noqa: E402

PEERS = Path(__file__).with_name("peers")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from graph import NodeProcess  # noqa: E402

pytestmark = pytest.mark.integration
NS = 1_000_000_000
START_NS = 19 * 86400 * NS
RATE = 2.0
MAX_GAP_S = 1.0
TIMING_TOLERANCE_S = 0.05


def cdr(type_name: str, **fields: object) -> bytes:
    store = graph_typestore()
    return bytes(store.serialize_cdr(store.types[type_name](**fields), type_name))


def stamp(time_ns: int) -> object:
    return graph_typestore().types["builtin_interfaces/msg/Time"](sec=time_ns // NS, nanosec=time_ns % NS)


def header(time_ns: int) -> object:
    return graph_typestore().types["std_msgs/msg/Header"](stamp=stamp(time_ns), frame_id="test")


def write_pass_bag(directory: Path, count: int = 60, *, close: bool = True, flush_after: int = 0) -> list[int]:
    """AGC, latched navigation every 10th step and /clock, at irregular log times; returns the AGC log times."""
    import numpy as np

    writer = BagWriter(directory).open()
    agc = writer.add_topic(TopicSpec.create(topics.AGC_X.name, topics.AGC_X.type_name, [OfferedQos()]))
    nav = writer.add_topic(TopicSpec.create(topics.NAVIGATION.name, topics.NAVIGATION.type_name,
                                            [OfferedQos(durability="transient_local")]))
    clock = writer.add_topic(TopicSpec.create(topics.CLOCK.name, topics.CLOCK.type_name,
                                              [OfferedQos(reliability="best_effort")]))
    time_ns = START_NS
    times: list[int] = []
    for sequence in range(1, count + 1):
        time_ns += (100 + 37 * (sequence % 5)) * 1_000_000
        if sequence == count // 2:
            time_ns += 1000 * NS  # the mission clock jumped
        times.append(time_ns)
        writer.write(clock.name, time_ns, cdr(topics.CLOCK.type_name, clock=stamp(time_ns)))
        if sequence % 10 == 1:
            writer.write(nav.name, time_ns, cdr(
                topics.NAVIGATION.type_name, header=header(time_ns), sequence=sequence // 10 + 1,
                days_from_launch=time_ns / (86400 * NS), earth_unit_a=np.array([1.0, 0.0, 0.0]), beta_s_rad=0.5,
                earth_range_m=1e11, sun_distance_m=1.4e11, earth_cone_rad=0.1, earth_clock_rad=0.2,
                predicted_x_level_dbm=-130.0))
        writer.write(agc.name, time_ns, cdr(
            topics.AGC_X.type_name, header=header(time_ns), sequence=sequence, station="DSS-14", band=1,
            signal_dbm=-120.0, averaging_s=5.0, quantisation_step_db=0.1, valid=True, invalid_reason=""))
        if flush_after and sequence == flush_after:
            writer.flush()
    if close:
        writer.close()
    else:
        writer.abandon()
    return times


def subscriber(expected: int, timeout_s: float, *flags: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, str(PEERS / "replay_subscriber.py"), str(expected), str(timeout_s),
                             *flags], env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def result(peer: subprocess.Popen[str]) -> dict:
    out, err = peer.communicate(timeout=90)
    assert peer.returncode == 0, err
    return json.loads(out.strip().splitlines()[-1])


def replay_args(bag: Path, *params: str) -> list[str]:
    args = ["--ros-args", "-p", f"bag:={bag}"]
    for param in params:
        args += ["-p", param]
    return args


def wait_exit(process: NodeProcess, timeout_s: float) -> int:
    process.proc.wait(timeout=timeout_s)
    return process.stop()


def test_replay_delivers_every_message_in_order_with_original_timing(tmp_path: Path) -> None:
    bag_times = write_pass_bag(tmp_path / "cal01_day019")
    peer = subscriber(len(bag_times), 60.0, "--clock")
    replay = NodeProcess("replay", replay_args(
        tmp_path / "cal01_day019", f"rate:={RATE}", "publish_clock:=true", f"max_gap_s:={MAX_GAP_S}",
        f"wait_for_topics:={topics.AGC_X.name},{topics.NAVIGATION.name}", "start_delay_s:=0.3", "linger_s:=0.5"),
        log_dir=tmp_path)
    try:
        received = result(peer)
        assert wait_exit(replay, 30.0) == 0, replay.log()  # it stops by itself when done
    finally:
        replay.kill()
    agc = [r for r in received["received"] if r["topic"] == topics.AGC_X.name]
    assert [r["sequence"] for r in agc] == list(range(1, len(bag_times) + 1))
    assert [r["stamp_ns"] for r in agc] == bag_times
    nav = [r["sequence"] for r in received["received"] if r["topic"] == topics.NAVIGATION.name]
    assert nav == list(range(1, 7))
    expected_s = [0.0]
    for earlier, later in zip(bag_times, bag_times[1:], strict=False):
        expected_s.append(expected_s[-1] + compressed_delta_ns(later - earlier, MAX_GAP_S) / NS / RATE)
    errors_s = [(r["wall_s"] - agc[0]["wall_s"]) - due for r, due in zip(agc, expected_s, strict=False)]
    assert max(abs(e) for e in errors_s) <= TIMING_TOLERANCE_S, errors_s
    clock = received["clock_ns"]
    assert clock == sorted(clock) and len(clock) > len(bag_times)  # interpolated between messages
    assert bag_times[-2] <= clock[-1] <= bag_times[-1]  # best effort: the very last one may be dropped
    assert min(clock) >= bag_times[0] - NS


@pytest.mark.parametrize(("latched_depth", "expected"), [(None, [1, 2]), (1, [2])])
def test_latched_topic_reaches_a_late_subscriber(tmp_path: Path, latched_depth: int | None,
                                                 expected: list[int]) -> None:
    """A subscriber that joins after the whole bag was published gets the latched navigation:
    by default every sample (the writer keeps ``latched_depth`` = 10,000, so that none is lost
    to a subscriber that falls behind), with ``latched_depth:=1`` the last one only, as from
    the graph's own writer."""
    write_pass_bag(tmp_path / "b", count=20)
    params = ["rate:=100.0", "start_delay_s:=0.0", "linger_s:=8.0"]
    if latched_depth is not None:
        params.append(f"latched_depth:={latched_depth}")
    replay = NodeProcess("replay", replay_args(tmp_path / "b", *params), log_dir=tmp_path)
    try:
        time.sleep(3.0)  # the whole bag has been published (0.04 s of replay) before the subscriber exists
        late = result(subscriber(0, 20.0, "--late-latched"))
        nav = [r["sequence"] for r in late["received"] if r["topic"] == topics.NAVIGATION.name]
        assert nav == expected  # in publication order, the bag's last navigation last
    finally:
        replay.kill()


def test_replay_of_an_unclosed_bag_delivers_everything_before_the_damage(tmp_path: Path) -> None:
    bag_times = write_pass_bag(tmp_path / "b", count=40, close=False, flush_after=30)
    peer = subscriber(30, 30.0)
    replay = NodeProcess("replay", replay_args(tmp_path / "b", "rate:=20.0", f"wait_for_topics:={topics.AGC_X.name}",
                                               "linger_s:=0.5"), log_dir=tmp_path)
    try:
        received = result(peer)
        assert wait_exit(replay, 30.0) == 0, replay.log()
    finally:
        replay.kill()
    agc = [r for r in received["received"] if r["topic"] == topics.AGC_X.name]
    assert [r["stamp_ns"] for r in agc] == bag_times[:30]
    assert "bag that is not whole" in replay.log() and "did not close this bag" in replay.log()
