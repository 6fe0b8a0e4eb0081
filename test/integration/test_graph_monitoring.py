"""Monitoring the real node graph: diagnostics per node, a refused command, the bridge.

These tests start the planned executables (``setup.py``); each one skips,
naming what is missing, until the node modules it needs exist, and turns on
by itself when they land.  The graph runs with each node's default
parameters (change :data:`NODE_ARGS` if a node needs a file).
"""

from __future__ import annotations

import asyncio
import importlib.util
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("rclpy", reason="needs the colcon-built environment (make test)")
import rclpy  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

from hga_pointing import topics  # noqa: E402
from hga_pointing.constants import BOOM_MAX_RAD, DEG, SLEW_RATE_LOW_RAD_PER_S  # noqa: E402
from hga_pointing.nodes.common import qos_profile  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
sys.path.insert(0, str(Path(__file__).with_name("peers")))
from graph import running  # noqa: E402
from monitor_values import message_class, plain  # noqa: E402

pytestmark = pytest.mark.integration
GRAPH_NODES = ("mission_clock", "navigation", "attitude_control", "aps_emulator", "dss14_agc", "calibration")
"""The executables of the graph; each node is named like its executable."""
NODE_ARGS: dict[str, list[str]] = {name: [] for name in GRAPH_NODES}
# Lockstep at most 360x (the default is as fast as the graph runs), a pace the bridge follows.
NODE_ARGS["mission_clock"] = ["--ros-args", "-p", "speedup:=360.0"]
SEGMENTS = {"spacecraft", "ground", "infrastructure"}
TIMEOUT_S = 25.0
STATUS_ABORTED = 6
BRIDGE_TOPICS = [topics.CLOCK, topics.DIAGNOSTICS, topics.ATTITUDE_TELEMETRY, topics.GIMBAL_TELEMETRY,
                 topics.NAVIGATION, topics.STATUS]
"""Topics the graph publishes from the start with default parameters (the bridge must advertise them)."""
EMULATORS = tuple(name for name in GRAPH_NODES if name != "calibration")
"""The graph without the ground's calibration node."""


def require_nodes(*names: str) -> None:
    """Skip unless every named node module is importable."""
    missing = [n for n in names if importlib.util.find_spec(f"hga_pointing.nodes.{n}") is None]
    if missing:
        pytest.skip(f"node modules not written yet: {', '.join(f'hga_pointing.nodes.{n}' for n in missing)}")


@contextmanager
def graph(names: tuple[str, ...], tmp_path: Path, extra: list[tuple[str, list[str]]] | None = None) -> Iterator[None]:
    with running([(n, NODE_ARGS[n]) for n in names] + (extra or []), log_dir=tmp_path):
        yield


@contextmanager
def ros_node(name: str) -> Iterator[tuple[Any, SingleThreadedExecutor]]:
    """An rclpy node of the test process, on its own context."""
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node(name, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def spin_until(executor: SingleThreadedExecutor, done: Callable[[], bool], timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while not done() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    return done()


def diagnostics_subscriber(node: Any) -> list[Any]:
    arrays: list[Any] = []
    node.create_subscription(message_class(topics.DIAGNOSTICS.type_name), topics.DIAGNOSTICS.name, arrays.append,
                             qos_profile(topics.DIAGNOSTICS.qos))
    return arrays


def statuses_by_name(arrays: list[Any]) -> dict[str, list[Any]]:
    by_name: dict[str, list[Any]] = {}
    for array in arrays:
        for status in array.status:
            by_name.setdefault(status.name, []).append(status)
    return by_name


def test_every_node_reports_one_status_on_diagnostics(tmp_path: Path) -> None:
    require_nodes(*GRAPH_NODES)
    expected = {f"/{name}" for name in GRAPH_NODES}
    with graph(GRAPH_NODES, tmp_path), ros_node("diagnostics_watcher") as (node, executor):
        arrays = diagnostics_subscriber(node)
        spin_until(executor, lambda: all(len(statuses_by_name(arrays).get(n, [])) >= 2 for n in expected), TIMEOUT_S)
    by_name = statuses_by_name(arrays)
    assert expected <= set(by_name), f"no /diagnostics status from {sorted(expected - set(by_name))}"
    for array in arrays:
        names = [status.name for status in array.status]
        assert len(names) == len(set(names)), f"one node sent several statuses under one name: {names}"
    for name in sorted(expected):
        for status in by_name[name]:
            keys = {kv.key for kv in status.values}
            assert status.hardware_id in SEGMENTS, (name, status.hardware_id)
            assert status.level in (b"\x00", b"\x01", b"\x02", b"\x03"), (name, status.level)
            assert status.message, f"{name}: empty diagnostic message"
            assert "rejected" in keys, f"{name}: no 'rejected' count in {sorted(keys)}"


def test_a_refused_slew_shows_its_reason_on_diagnostics(tmp_path: Path) -> None:
    require_nodes("mission_clock", "aps_emulator")
    from rclpy.action import ActionClient

    from hga_msgs.action import Slew

    goal = Slew.Goal(axis=Slew.Goal.AXIS_BOOM, mode=Slew.Goal.MODE_POSITION, target_rad=BOOM_MAX_RAD + 10.0 * DEG,
                     steps=0, direction=Slew.Goal.DIRECTION_CW, rate_rad_per_s=SLEW_RATE_LOW_RAD_PER_S)
    with graph(("mission_clock", "aps_emulator"), tmp_path), ros_node("slew_commander") as (node, executor):
        arrays = diagnostics_subscriber(node)
        client = ActionClient(node, Slew, topics.SLEW_ACTION)
        assert client.wait_for_server(timeout_sec=TIMEOUT_S), f"no action server on {topics.SLEW_ACTION}"
        # wait_for_server can answer before the goal-request reader has matched (rclpy), and a
        # request sent then is lost: send again (the goal is refused, so a duplicate does nothing).
        for _ in range(3):
            sent = client.send_goal_async(goal)
            if spin_until(executor, sent.done, TIMEOUT_S / 3):
                break
        assert sent.done(), "the APS never answered the goal request"
        handle = sent.result()
        assert handle.accepted, "the APS must accept, then abort with a reason (a rejected goal has none)"
        result_future = handle.get_result_async()
        assert spin_until(executor, result_future.done, TIMEOUT_S)
        outcome = result_future.result()
        assert outcome.status == STATUS_ABORTED
        assert not outcome.result.success
        reason = outcome.result.reason
        assert "out of range" in reason, reason

        def aps_reports_it() -> bool:
            for status in statuses_by_name(arrays).get("/aps_emulator", []):
                values = {kv.key: kv.value for kv in status.values}
                if reason in values.get("last_rejection", "") and int(values.get("rejected", "0")) >= 1:
                    return True
            return False

        assert spin_until(executor, aps_reports_it, TIMEOUT_S), (
            f"/aps_emulator never reported last_rejection containing {reason!r}")


LATE_GROUND_TIMEOUT_S = 180.0
"""Wall seconds for the late ground node's shortened calibration 1 (about 20 s on an idle
machine; a step that gave up on a message would show in the logs after 30 s)."""


def test_a_ground_node_started_late_by_hand_joins_the_lockstep_and_flies_its_calibration(tmp_path: Path) -> None:
    """A user starts the emulators, then the calibration node by hand: it joins the running
    lockstep, asks for the jump over the cruise and flies calibration 1, and no step of any
    node waits for a message that was never missing."""
    require_nodes(*GRAPH_NODES)
    ground = ("calibration", ["--ros-args", "-p", "short_points:=3", "-p", "short_dwell_s:=60.0",
                              "-p", "max_calibrations:=1"])
    with running([(n, NODE_ARGS[n]) for n in EMULATORS], log_dir=tmp_path) as emulators, \
            ros_node("late_ground_watcher") as (node, executor):
        clock: list[Any] = []
        node.create_subscription(message_class(topics.CLOCK.type_name), topics.CLOCK.name,
                                 lambda m: clock.append(m.clock.sec), qos_profile(topics.CLOCK.qos))
        assert spin_until(executor, lambda: bool(clock) and clock[-1] >= 60, TIMEOUT_S), (
            f"the emulators' lockstep never reached 60 s: {clock[-1:]}")
        with running([ground], log_dir=tmp_path) as (calibration,):
            done = spin_until(executor, lambda: "calibration 1 done" in calibration.log(), LATE_GROUND_TIMEOUT_S)
            logs = {p.name: p.log() for p in [*emulators, calibration]}
    assert done, f"calibration 1 never finished:\n{logs['calibration'][-3000:]}"
    line = next(ln for ln in logs["calibration"].splitlines() if "calibration 1 done" in ln)
    used = int(line.split("done: ")[1].split(" samples used")[0])
    assert used > 0, line
    stalled = {n: [ln for ln in log.splitlines() if "gave up" in ln] for n, log in logs.items()}
    assert not any(stalled.values()), f"a step waited for a message that never came: {stalled}"
    assert "jumped to day" in logs["mission_clock"]


def test_bridge_relays_the_real_graph(tmp_path: Path) -> None:
    """Foxglove client vs an rclpy subscriber: the same GimbalTelemetry, matched by sequence."""
    require_nodes(*GRAPH_NODES, "foxglove_bridge")
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from hga_pointing.monitoring.ws_client import FoxgloveClient

    port_file = tmp_path / "bridge.port"
    bridge_args = ["--ros-args", "-p", "port:=0", "-p", f"port_file:={port_file}"]

    async def session(url: str) -> dict[int, Any]:
        async with await FoxgloveClient.connect(url) as client:
            channels = await client.wait_for_topics([t.name for t in BRIDGE_TOPICS], TIMEOUT_S)
            await client.subscribe(c.id for c in channels.values())
            received = await client.collect(
                lambda r: sum(m.topic == topics.GIMBAL_TELEMETRY.name for m in r) >= 20, TIMEOUT_S)
        decoded: dict[int, Any] = {}
        for message in received:
            store = get_typestore(Stores.EMPTY)
            store.register(get_types_from_msg(message.channel.schema, message.channel.schema_name))
            value = store.deserialize_cdr(message.payload, message.channel.schema_name)  # every channel decodes
            if message.topic == topics.GIMBAL_TELEMETRY.name:
                decoded[value.sequence] = plain(value)
        return decoded

    with graph(GRAPH_NODES, tmp_path, [("foxglove_bridge", bridge_args)]), ros_node("telemetry_watcher") as (
            node, executor):
        seen: dict[int, Any] = {}
        node.create_subscription(message_class(topics.GIMBAL_TELEMETRY.type_name), topics.GIMBAL_TELEMETRY.name,
                                 lambda m: seen.setdefault(m.sequence, plain(m)),
                                 qos_profile(topics.GIMBAL_TELEMETRY.qos))
        stop = threading.Event()
        spinner = threading.Thread(target=lambda: spin_until(executor, stop.is_set, 3 * TIMEOUT_S))
        spinner.start()
        try:
            deadline = time.monotonic() + TIMEOUT_S
            while not port_file.is_file():
                assert time.monotonic() < deadline, "bridge did not start serving"
                time.sleep(0.05)
            # The rclpy side first: on a quiet machine the bridge can relay its 20 samples
            # before this subscriber has matched, and the two sides then share no sequence.
            while not seen:
                assert time.monotonic() < deadline, "the rclpy subscriber never received GimbalTelemetry"
                time.sleep(0.05)
            relayed = asyncio.run(session(f"ws://127.0.0.1:{int(port_file.read_text())}"))
            time.sleep(0.5)  # let the rclpy side catch up with the last relayed sequences
        finally:
            stop.set()
            spinner.join(timeout=10)
    common = sorted(set(relayed) & set(seen))
    assert len(common) >= 10, f"too few GimbalTelemetry sequences seen on both sides: {common}"
    for sequence in common:
        assert relayed[sequence] == seen[sequence], f"sequence {sequence} differs"
