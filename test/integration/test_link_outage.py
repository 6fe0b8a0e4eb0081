"""Link outage between the segments, over real network namespaces (README, "Reliability: bad input and faults").

The spacecraft's nodes (attitude_control, aps_emulator) run in one network
namespace, the ground's (mission_clock, navigation, dss14_agc, calibration,
recorder) in another, and DDS goes between them over one veth pair only
(test/support/netns.py: UDPv4 on the veth addresses, no shared memory, no
multicast; the namespaces have no other interface, so nothing leaves them).
DSS-14 is on the ground: it computes the received signal from the truth the
spacecraft sends, so cutting the link also cuts the AGC, as losing the
downlink does.  The mission clock is on the ground too, so the spacecraft's
emulators stand still while cut off and restart at the ground's time.

- the first test proves the set-up with a tiny pub/sub: discovery across the
  veth, no delivery while the link is down, delivery back after the restore;
- the second runs a shortened calibration, cuts the link mid-pattern for
  longer than the calibration node's ``link_timeout_s`` (sim time; shorter
  than the DDS lease, so the sides stay matched through the cut) and
  checks the outage contract of the calibration node: status PHASE_PAUSED
  with "link lost ...", diagnostics link_state lost then ok and
  link_outages >= 1, degraded points, a final estimate, no crash, and a
  recorded bag with the gap in the APS telemetry;
- the third makes the same cut in lockstep (the clock started last, once a
  waiter in the ground namespace has seen every writer matched, as
  hga-campaign does): the clock holds while the spacecraft cannot answer,
  with a WARN naming the silent nodes, DDS resends what was in flight after
  the restore, and the pass ends on the offline campaign's samples, estimate
  and covariance to 1e-9.

Run as a script (``python test_link_outage.py probe``) this file is the
ground-side probe: it prints what it receives as JSON lines.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="needs the colcon-built environment (make test)")

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from graph import NodeProcess  # noqa: E402
from netns import SegmentLink, segment_link  # noqa: E402

pytestmark = pytest.mark.integration

PEERS = Path(__file__).with_name("peers")
THIS = Path(__file__).resolve()
LEASE_S = 4.0
"""Participant lease of the link's profiles, wall s: a cut longer than this drops the other side."""
ANNOUNCE_S = 1.0
"""Participant announcement period, wall s: bounds the rediscovery after a restore."""


# --- the probe (runs inside the ground namespace) -------------------------------------
def _probe_main() -> int:
    """Print every message of interest as one JSON line (wall time, topic, fields)."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import ExternalShutdownException
    from rosgraph_msgs.msg import Clock

    from hga_msgs.msg import CalibrationEstimate, CalibrationStatus, GimbalTelemetry
    from hga_pointing import topics
    from hga_pointing.nodes.common import qos_profile, stamp_to_s
    from hga_pointing.ros_env import ensure_loopback_dds

    ensure_loopback_dds()
    rclpy.init()
    node = rclpy.create_node("link_outage_probe")
    last_clock_print = [0.0]

    def emit(topic: str, **fields: Any) -> None:
        print(json.dumps({"topic": topic, "wall": time.time(), **fields}), flush=True)

    def on_clock(msg: Clock) -> None:
        if time.monotonic() - last_clock_print[0] >= 0.2:
            last_clock_print[0] = time.monotonic()
            emit("clock", sim=stamp_to_s(msg.clock))

    def on_gimbal(msg: GimbalTelemetry) -> None:
        emit("gimbal", stamp=stamp_to_s(msg.header.stamp), sequence=int(msg.sequence))

    def on_status(msg: CalibrationStatus) -> None:
        emit("status", stamp=stamp_to_s(msg.header.stamp), phase=int(msg.phase), point=int(msg.point_index),
             number=int(msg.calibration_number), degraded=int(msg.degraded_points), message=msg.message)

    def on_estimate(msg: CalibrationEstimate) -> None:
        emit("estimate", stamp=stamp_to_s(msg.header.stamp), final=bool(msg.final), used=int(msg.samples_used),
             rejected=int(msg.samples_rejected), number=int(msg.calibration_number),
             mean=[*msg.value.z1_to_z9_rad, msg.value.z10_per_rad, msg.value.z11_dbm],
             covariance=[float(v) for v in msg.covariance])

    def on_diagnostics(msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name in ("/calibration", "/mission_clock"):
                emit("diagnostics" if status.name == "/calibration" else "clock_diagnostics",
                     level=int.from_bytes(status.level, "little") if isinstance(status.level, bytes)
                     else int(status.level), message=status.message, values={kv.key: kv.value for kv in status.values})

    node.create_subscription(Clock, topics.CLOCK.name, on_clock, qos_profile(topics.CLOCK.qos))
    node.create_subscription(GimbalTelemetry, topics.GIMBAL_TELEMETRY.name, on_gimbal,
                             qos_profile(topics.GIMBAL_TELEMETRY.qos))
    node.create_subscription(CalibrationStatus, topics.STATUS.name, on_status, qos_profile(topics.STATUS.qos))
    node.create_subscription(CalibrationEstimate, topics.ESTIMATE.name, on_estimate, qos_profile(topics.ESTIMATE.qos))
    node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS.name, on_diagnostics,
                             qos_profile(topics.DIAGNOSTICS.qos))
    emit("ready")
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


class ProbeLog:
    """Reads the probe's JSON lines from its log as they come."""

    def __init__(self, proc: NodeProcess) -> None:
        self.node = proc
        self.records: list[dict[str, Any]] = []
        self.watched: list[NodeProcess] = [proc]
        self._offset = 0

    def poll(self) -> list[dict[str, Any]]:
        self.node.log()  # flushes
        with open(self.node.log_path, "rb") as f:
            f.seek(self._offset)
            chunk = f.read()
        end = chunk.rfind(b"\n") + 1
        self._offset += end
        new = []
        for line in chunk[:end].decode(errors="replace").splitlines():
            if line.startswith("{"):
                try:
                    new.append(json.loads(line))
                except json.JSONDecodeError:
                    continue
        self.records.extend(new)
        return new

    def of(self, topic: str) -> list[dict[str, Any]]:
        return [r for r in self.records if r["topic"] == topic]

    def wait_for(self, predicate, timeout_s: float, what: str) -> dict[str, Any]:  # type: ignore[no-untyped-def]
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for record in self.poll():
                if predicate(record):
                    return record
            dead = [p for p in self.watched if p.proc.poll() is not None]
            if dead:
                raise AssertionError(f"{dead[0].name} exited ({dead[0].proc.returncode}) while waiting for "
                                     f"{what}:\n{dead[0].log()[-3000:]}")
            time.sleep(0.1)
        raise AssertionError(f"probe saw no {what} within {timeout_s} s; last records: {self.records[-5:]}")

    def sim_at(self, wall_s: float) -> float:
        """Ground sim time at a wall time, from the probe's /clock samples (linear between them)."""
        clocks = self.of("clock")
        before = [c for c in clocks if c["wall"] <= wall_s]
        after = [c for c in clocks if c["wall"] > wall_s]
        if not before or not after:
            raise AssertionError(f"no /clock around wall time {wall_s}")
        a, b = before[-1], after[0]
        return a["sim"] + (b["sim"] - a["sim"]) * (wall_s - a["wall"]) / (b["wall"] - a["wall"])


def _stop(nodes: list[NodeProcess], probe: ProbeLog) -> dict[str, int]:
    """Stop the nodes one at a time, as hga-campaign stops them, then the probe; the exit codes
    (-9: did not stop)."""
    from hga_pointing.cli.orchestrator import STOP_ORDER

    codes: dict[str, int] = {}
    for node in sorted(nodes, key=lambda n: STOP_ORDER.index(n.name)):
        try:
            codes[node.name] = node.stop()
        except AssertionError:
            codes[node.name] = -9
    probe.node.stop()
    return codes


def _start_probe(link: SegmentLink) -> ProbeLog:
    proc = link.start(link.ground, "link_outage_probe", [str(THIS), "probe"], executable=sys.executable)
    return ProbeLog(proc)


# --- 1. the set-up itself --------------------------------------------------------------
def test_dds_crosses_the_veth_and_a_cut_stops_it(tmp_path: Path) -> None:
    cut_s = LEASE_S + 3.0  # longer than the lease: the participants are dropped and rediscovered
    with segment_link(tmp_path, lease_s=LEASE_S, announce_s=ANNOUNCE_S) as link:
        probe = _start_probe(link)
        publisher = link.start(link.spacecraft, "graph_publisher", [str(PEERS / "graph_publisher.py"), "100000",
                                                                    "20", "--no-wait"], executable=sys.executable)
        try:
            probe.wait_for(lambda r: r["topic"] == "gimbal", 30.0, "telemetry across the veth")
            cut_wall = link.cut()
            time.sleep(cut_s)
            probe.poll()
            during = [r for r in probe.of("gimbal") if cut_wall + 1.0 < r["wall"]]
            last_before = max(r["sequence"] for r in probe.of("gimbal"))
            restore_wall = link.restore()
            first_after = probe.wait_for(lambda r: r["topic"] == "gimbal" and r["sequence"] > last_before,
                                         30.0, "telemetry after the restore")
            time.sleep(1.0)
            probe.poll()
            assert publisher.proc.poll() is None, publisher.log()
            assert probe.node.proc.poll() is None, probe.node.log()
        finally:
            publisher.kill()
            probe_code = probe.node.stop()
    assert during == [], f"{len(during)} samples crossed a link that was down"
    rediscovery_s = first_after["wall"] - restore_wall
    print(f"rediscovery after a {cut_s:.0f} s cut (lease {LEASE_S} s, announcements {ANNOUNCE_S} s): "
          f"{rediscovery_s:.2f} s")
    assert rediscovery_s < 15.0
    # Dropped and rediscovered (volatile): what was published during the cut is never delivered.
    sequences = [r["sequence"] for r in probe.of("gimbal")]
    assert first_after["sequence"] - last_before > 20 * (cut_s - 1.0) * 0.5, (last_before, first_after)
    assert sequences == sorted(sequences)
    assert probe_code == 0, probe.node.log()


# --- 2. a calibration through a link outage -----------------------------------------------
SPEEDUP = 30.0
"""Sim s per wall s: 60 or lower keeps the graph faithful (README "Graph versus offline")."""
LINK_TIMEOUT_S = 20.0
"""The calibration node's link_timeout_s, sim s."""
CUT_WALL_S = 10.0
"""Length of the cut, wall s: up to 300 sim s at 30x (a loaded machine's clock runs slower: 137 s
were measured in 7 s), longer than link_timeout_s and than the emulators' sim-ticker catch-up
(120 s), so the spacecraft restarts at the ground's time and the telemetry has a real gap."""
OUTAGE_LEASE_S = 30.0
"""Lease of the calibration test's profiles, wall s: longer than the cut, so DDS keeps the two
sides matched through it (reliable samples are resent after the restore).  A 4 s lease was
starved on a machine at load 12 (the APS dropped out before any cut); the first test covers the
drop and the rediscovery."""
SHORT_POINTS, SHORT_DWELL_S = 4, 150.0
SPACECRAFT_NODES = ("attitude_control", "aps_emulator")
GROUND_NODES = ("mission_clock", "navigation", "dss14_agc", "calibration", "recorder")


def _campaign_params(tmp_path: Path) -> Path:
    """One --params-file for the graph, from the orchestrator's own description."""
    from types import SimpleNamespace

    from hga_pointing.cli.campaign import load_world
    from hga_pointing.cli.orchestrator import graph_processes, write_params

    args = SimpleNamespace(seed=3, truth=None, schedule=None, prior=None, models=None, mission=None, faults=None,
                           short=SHORT_POINTS, short_dwell=SHORT_DWELL_S, max_calibrations=1, speedup=SPEEDUP,
                               # Free-running: these faults are wall-clock ones (in lockstep a
                               # lost node holds the clock instead).
                               free_running=True,
                           bags=str(tmp_path / "bags"))
    out_dir = tmp_path / "bags" / "outage"
    out_dir.mkdir(parents=True)
    processes = graph_processes(args, load_world(args), out_dir, record=True)
    for process in processes:
        if process.executable == "calibration":
            process.parameters["link_timeout_s"] = LINK_TIMEOUT_S
    path = tmp_path / "params.yaml"
    write_params(processes, path)
    return path


def _recorded_gimbal_stamps(campaign_dir: Path) -> list[float]:
    """Header stamps (sim s) of every /spacecraft/aps/telemetry message in the campaign's bags."""
    from rclpy.serialization import deserialize_message

    from hga_msgs.msg import GimbalTelemetry
    from hga_pointing import topics
    from hga_pointing.bag.reader import BagReader
    from hga_pointing.nodes.common import stamp_to_s

    stamps: list[float] = []
    bags = sorted({mcap.parent for mcap in campaign_dir.rglob("*.mcap")})
    assert bags, f"no bag recorded under {campaign_dir}"
    for bag in bags:
        for message in BagReader(bag).messages([topics.GIMBAL_TELEMETRY.name]):
            stamps.append(stamp_to_s(deserialize_message(message.data, GimbalTelemetry).header.stamp))
    return sorted(stamps)


def test_calibration_pauses_through_a_link_outage_and_finishes(tmp_path: Path) -> None:
    from hga_msgs.msg import CalibrationStatus

    params = _campaign_params(tmp_path)
    ros_args = ["--ros-args", "--params-file", str(params)]
    with segment_link(tmp_path, lease_s=OUTAGE_LEASE_S, announce_s=ANNOUNCE_S) as link:
        probe = _start_probe(link)
        nodes = [link.start(link.ground, name, ros_args) for name in GROUND_NODES]
        nodes += [link.start(link.spacecraft, name, ros_args) for name in SPACECRAFT_NODES]
        probe.watched += nodes
        try:
            probe.wait_for(lambda r: r["topic"] == "status" and r["phase"] == CalibrationStatus.PHASE_PATTERN
                           and r["point"] >= 2, 90.0, "pattern point 2")
            cut_wall = link.cut()
            paused = probe.wait_for(lambda r: r["topic"] == "status" and r["phase"] == CalibrationStatus.PHASE_PAUSED,
                                    CUT_WALL_S, "PHASE_PAUSED during the cut")
            lost = probe.wait_for(lambda r: r["topic"] == "diagnostics" and r["values"].get("link_state") == "lost",
                                  CUT_WALL_S, "link_state=lost on /diagnostics")
            time.sleep(max(0.0, cut_wall + CUT_WALL_S - time.time()))
            restore_wall = link.restore()
            ok = probe.wait_for(lambda r: r["topic"] == "diagnostics" and r["wall"] > restore_wall
                                and r["values"].get("link_state") == "ok", 30.0, "link_state=ok after the restore")
            final = probe.wait_for(lambda r: r["topic"] == "estimate" and r["final"], 90.0, "the final estimate")
            time.sleep(1.5)  # one more diagnostics and status round
            probe.poll()
            dead = {n.name: n.log()[-2000:] for n in nodes if n.proc.poll() is not None}
            assert dead == {}, f"node(s) died during the run: {dead}"
        finally:
            codes = _stop(nodes, probe)
    logs = {n.name: n.log() for n in nodes}
    assert codes == {name: 0 for name in (*GROUND_NODES, *SPACECRAFT_NODES)}, codes
    assert not [name for name, log in logs.items() if "Traceback" in log]

    # The status while lost: PHASE_PAUSED, "link lost ...".
    assert paused["message"].startswith("link lost"), paused
    assert paused["wall"] >= cut_wall
    # /diagnostics of the calibration node: lost, then ok, and the outage counted.
    assert lost["wall"] < ok["wall"]
    last_diag = probe.of("diagnostics")[-1]["values"]
    assert int(last_diag["link_outages"]) >= 1, last_diag
    # The points the outage spoiled are degraded, and the pass finished anyway.
    after = [r for r in probe.of("status") if r["wall"] > restore_wall]
    assert max(r["degraded"] for r in after) > 0, after[-1]
    assert final["used"] > 0, final

    # The bag shows the gap: no APS telemetry stamped inside the outage, data before and after.
    sim_cut, sim_restore = probe.sim_at(cut_wall), probe.sim_at(restore_wall)
    assert sim_restore - sim_cut > LINK_TIMEOUT_S
    stamps = _recorded_gimbal_stamps(tmp_path / "bags" / "outage")
    inside = [t for t in stamps if sim_cut + 3.0 < t < sim_restore]
    assert inside == [], f"{len(inside)} telemetry stamps inside the outage [{sim_cut:.0f}, {sim_restore:.0f}] s"
    assert any(t < sim_cut for t in stamps) and any(t > sim_restore for t in stamps)


def _wait_for_matches_main(required_json: str, publishers_json: str) -> int:
    """Inside the ground namespace: wait as hga-campaign does until every writer has matched the
    readers that need its first messages (then the test starts the clock)."""
    import rclpy

    from hga_pointing.cli.orchestrator import STARTUP_TIMEOUT_S, GraphWatcher
    from hga_pointing.ros_env import ensure_loopback_dds

    ensure_loopback_dds()
    rclpy.init()
    watcher = GraphWatcher()
    try:
        watcher.wait_for_matches({k: tuple(v) for k, v in json.loads(required_json).items()},
                                 frozenset(json.loads(publishers_json)), STARTUP_TIMEOUT_S)
    finally:
        watcher.close()
        rclpy.try_shutdown()
    print("matched", flush=True)
    return 0


def test_in_lockstep_a_network_cut_holds_the_clock_and_the_pass_ends_on_the_offline_answer(tmp_path: Path) -> None:
    """The same cut in lockstep: the clock holds while the spacecraft cannot answer (WARN on
    /diagnostics naming the silent nodes), DDS resends what was in flight when the link came back
    (the cut is shorter than the lease), and the pass ends on the offline campaign's samples,
    estimate and covariance to 1e-9: the outage cost wall time, not data."""
    from hga_msgs.msg import CalibrationStatus
    from hga_pointing.cli.campaign import load_world
    from hga_pointing.cli.orchestrator import graph_processes, required_subscriptions, write_params
    from hga_pointing.estimation.campaign import run_offline
    from hga_pointing.sequencing.actions import SequencerConfig

    args = SimpleNamespace(seed=3, truth=None, schedule=None, prior=None, models=None, mission=None, faults=None,
                           short=SHORT_POINTS, short_dwell=SHORT_DWELL_S, max_calibrations=1, speedup=SPEEDUP,
                           free_running=False, bags=str(tmp_path / "bags"))
    out_dir = tmp_path / "bags" / "outage"
    out_dir.mkdir(parents=True)
    world = load_world(args)
    processes = graph_processes(args, world, out_dir, record=False)
    params = tmp_path / "params.yaml"
    write_params(processes, params)
    ros_args = ["--ros-args", "--params-file", str(params)]
    required = required_subscriptions(processes)
    publishers = sorted(p.executable for p in processes)
    with segment_link(tmp_path, lease_s=OUTAGE_LEASE_S, announce_s=ANNOUNCE_S) as link:
        probe = _start_probe(link)
        ground = [name for name in GROUND_NODES if name not in ("recorder", "mission_clock")]
        nodes = [link.start(link.ground, name, ros_args) for name in ground]
        nodes += [link.start(link.spacecraft, name, ros_args) for name in SPACECRAFT_NODES]
        probe.watched += nodes
        waiter = link.start(link.ground, "match_waiter", [str(THIS), "wait-matches", json.dumps(required),
                                                          json.dumps(publishers)], executable=sys.executable)
        try:
            deadline = time.monotonic() + 120.0
            while waiter.proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.2)
            assert waiter.proc.poll() == 0 and "matched" in waiter.log(), waiter.log()[-3000:]
            nodes.append(link.start(link.ground, "mission_clock", ros_args))
            probe.watched.append(nodes[-1])
            probe.wait_for(lambda r: r["topic"] == "status" and r["phase"] == CalibrationStatus.PHASE_PATTERN
                           and r["point"] >= 2, 120.0, "pattern point 2")
            cut_wall = link.cut()
            held = probe.wait_for(lambda r: r["topic"] == "clock_diagnostics" and r["wall"] > cut_wall + 2.0
                                  and "waiting for" in r["message"], 2.0 * CUT_WALL_S, "the clock holding")
            time.sleep(max(0.0, cut_wall + CUT_WALL_S - time.time()))
            link.restore()
            final = probe.wait_for(lambda r: r["topic"] == "estimate" and r["final"], 180.0, "the final estimate")
        finally:
            codes = _stop(nodes, probe)
            waiter.stop()
    logs = {n.name: n.log() for n in nodes}
    assert codes == {n.name: 0 for n in nodes}, codes
    for name, log in logs.items():
        assert "Traceback" not in log and "gave up" not in log, (name, log[-3000:])
    assert held["level"] == 1 and any(n in held["message"] for n in SPACECRAFT_NODES), held
    offline = run_offline(world, SequencerConfig(shortened_points=SHORT_POINTS, shortened_dwell_s=SHORT_DWELL_S),
                          max_calibrations=1).results[0]
    assert (final["used"], final["rejected"]) == (offline.samples_used, offline.samples_rejected)
    assert offline.samples_used > 10  # 21 for seed 3 and this shortened box: the data, not the prior alone
    np.testing.assert_allclose(final["mean"], offline.mean, rtol=1e-9, atol=0.0)
    np.testing.assert_allclose(np.reshape(final["covariance"], (11, 11)), offline.cov, rtol=1e-9,
                               atol=1e-9 * float(np.max(np.abs(offline.cov))))


if __name__ == "__main__":
    if sys.argv[1:] == ["probe"]:
        sys.exit(_probe_main())
    if sys.argv[1:2] == ["wait-matches"] and len(sys.argv) == 4:
        sys.exit(_wait_for_matches_main(sys.argv[2], sys.argv[3]))
    sys.exit(f"usage: {sys.argv[0]} probe | wait-matches REQUIRED_JSON PUBLISHERS_JSON")
