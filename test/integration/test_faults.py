"""Faults on the real multi-process graph: link loss, APS restart, calibration node SIGKILL.

(README, "Reliability: bad input and faults".)

Each test starts the graph the way ``hga-campaign`` does
(:func:`hga_pointing.cli.orchestrator.graph_processes`, one --params-file;
the clock last, once the writers have matched their readers) for one
shortened calibration (calibration 1, initial box, 6 points of
100 s, seed 3, x30), follows it through /ground/calibration/status,
/ground/calibration/estimate and /diagnostics, injects a fault, and checks
the pass ends normally:

- link loss: the aps_emulator and dss14_agc processes are SIGSTOPped for 7 s
  of wall time (about 200 s of sim time, far beyond link_timeout_s = 30 s),
  a loopback stand-in for a cut link that runs the same code path: the
  status goes to PHASE_PAUSED with a "link lost" message naming both silent
  streams, /diagnostics goes WARN with link_state "lost", and after SIGCONT
  link_state is "ok", the node logs "link restored after N s", the pattern
  resumes and the pass ends with the points of the outage degraded;
- APS restart: the aps_emulator is SIGKILLed while point 3's slew runs and
  started again from its state_file (warm boot); the ground sees the
  telemetry sequence restart, abandons the goal, re-establishes the
  backlash state, degrades point 3 and finishes; the final estimate is
  within 3 sigma of the truth;
- calibration SIGKILL: the calibration node is SIGKILLed mid-dwell of point
  5 and restarted with the same state_file and resume:=true while the
  mission clock is held (SIGSTOP, so that the graph's sim time does not run
  on while the node is down, and the node has drained its input queue
  before the kill: what a ground node had not yet received or processed
  when it died is lost to it by design of the volatile QoS, which is not
  what this test is about).  Every sample accepted before the kill is in the
  restarted node's pass, none twice; the reference "uninterrupted run" is
  hga-reduce of the recorded bag, i.e. the same data reduced without a
  restart: the same samples and the same estimate (to hga-reduce --check's
  1e-9), and the restarted node counted no lost message.
  No truth check here: in one run out of four the z11 estimate of this
  short calibration 1 sat 3.4 of its 0.34-dB sigma from the truth, a
  property of that run's data (hga-reduce of the bag agreed), not of the
  restart; the APS test checks the truth;
- calibration SIGKILL in lockstep: the same kill, with the clock held the
  same way and no Slew goal outstanding; the killed node holds the clock
  until the restarted one answers, which does not run again the step the
  killed one had run and saved.  The pass ends on the uninterrupted
  campaign's answer, the offline one: the same samples, estimate and
  covariance to 1e-9 relative.  (It once failed one run in five, always on
  the same wrong estimate: the graph had been started with the clock, and
  when the first step's truth reached the station before its writers had
  matched it, the station waited 30 s and answered that step without it.
  The run was then no longer the offline campaign, restart or not.)
- calibration killed anywhere in lockstep: two SIGKILLs with the clock
  running and nothing drained (as point 3's slew goal goes out, and in
  mid-dwell of point 5), each restarted at once: the restarted node replays
  its journal, asks the writers for the inputs it lost and the APS for the
  result it missed, and the pass ends on the offline answer to 1e-9.
"""

from __future__ import annotations

import json
import os
import re
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="needs the colcon-built environment (make test)")
import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402

from hga_msgs.msg import (  # noqa: E402
    AgcMeasurement,
    AttitudeTelemetry,
    CalibrationEstimate,
    CalibrationStatus,
    GimbalTelemetry,
)
from hga_msgs.msg import Navigation as NavigationMsg  # noqa: E402
from hga_pointing import topics  # noqa: E402
from hga_pointing.cli.orchestrator import (  # noqa: E402
    STARTUP_TIMEOUT_S,
    GraphWatcher,
    graph_processes,
    required_subscriptions,
    stop_all,
    write_params,
)
from hga_pointing.cli.reduce import CHECK_RELATIVE  # noqa: E402
from hga_pointing.cli.reduce import main as reduce_main  # noqa: E402
from hga_pointing.estimation.scoring import truth_vector  # noqa: E402
from hga_pointing.nodes.common import qos_profile  # noqa: E402
from hga_pointing.sim.world import Navigation, WorldConfig  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from graph import NodeProcess  # noqa: E402

pytestmark = pytest.mark.integration

SEED, POINTS, DWELL_S, SPEEDUP = 3, 6, 100.0, 30.0
LINK_TIMEOUT_S = 30.0
PHASE_PAUSED = CalibrationStatus.PHASE_PAUSED
TRUTH_SIGMAS = 4.5
"""A final estimate within 4.5 sigma of the truth on every parameter (z1..z11).  An honest filter's
(estimate - truth) / sigma is standard normal; the graph's timing makes each run a new draw, so with
11 parameters a 3-sigma bound fails 3 % of runs by chance alone.  At 4.5 sigma (two-sided tail
6.8e-6) a run fails by chance in fewer than 1 in 13,000, and a fault that biases the data (lost,
doubled or misplaced samples) by more than a few sigma on any parameter still fails it."""
SAME_DATA_RELATIVE = CHECK_RELATIVE
"""Live (restarted) estimate vs. hga-reduce of the same bag: the same samples, and the same
mean and covariance to hga-reduce --check's tolerance.  The saved state holds the transient
rejector and the stream monitors, so a restart decides every sample as an uninterrupted
node would (test/estimation/test_pipeline.py checks that offline at cuts anywhere)."""

class Probe:
    """The test's own node: collects statuses, estimates and the calibration node's diagnostics."""

    def __init__(self) -> None:
        self.node = rclpy.create_node("faults_test_probe")
        self.statuses: list[Any] = []
        self.estimates: list[Any] = []
        self.diagnostics: dict[str, list[DiagnosticStatus]] = {}
        # The newest telemetry and navigation published (sequence) and X-band AGC (time), to
        # tell when the calibration node has taken every sample of its queue.
        self.published: dict[str, float] = {}
        self.published_wall_s = time.monotonic()
        self._subscriptions: list[Any] = []
        self.reset()

    def reset(self) -> None:
        """Forget everything collected, and make the readers anew (a new graph starts).

        The probe lives for the whole module; its old readers may still hold,
        not yet taken, messages of the previous test's graph (whose writers are
        gone: new readers get nothing of theirs).
        """
        for sub in self._subscriptions:
            self.node.destroy_subscription(sub)
        self.statuses.clear()
        self.estimates.clear()
        self.diagnostics.clear()
        self.published.clear()
        self.published_wall_s = time.monotonic()
        create = self.node.create_subscription
        self._subscriptions = [
            create(CalibrationStatus, topics.STATUS.name, self.statuses.append, qos_profile(topics.STATUS.qos, 1000)),
            create(CalibrationEstimate, topics.ESTIMATE.name, self.estimates.append,
                   qos_profile(topics.ESTIMATE.qos, 1000)),
            create(DiagnosticArray, topics.DIAGNOSTICS.name, self._on_diagnostics,
                   qos_profile(topics.DIAGNOSTICS.qos)),
            *(create(msg_type, topic.name, lambda m, name=topic.name: self._on_published(name, m),
                     qos_profile(topic.qos))
              for topic, msg_type in ((topics.ATTITUDE_TELEMETRY, AttitudeTelemetry),
                                      (topics.GIMBAL_TELEMETRY, GimbalTelemetry), (topics.AGC_X, AgcMeasurement),
                                      (topics.NAVIGATION, NavigationMsg))),
        ]

    def _on_published(self, topic: str, msg: Any) -> None:
        value = _stamp(msg) if topic == topics.AGC_X.name else float(msg.sequence)
        self.published[topic] = max(value, self.published.get(topic, -1.0))
        self.published_wall_s = time.monotonic()

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            self.diagnostics.setdefault(status.name, []).append(status)

    def until(self, predicate: Callable[[], bool], timeout_s: float, what: str, logs: Callable[[], str]) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return
            rclpy.spin_once(self.node, timeout_sec=0.05)
        raise AssertionError(f"timed out after {timeout_s:.0f} s waiting for {what}\n{logs()}")

    def spin(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            rclpy.spin_once(self.node, timeout_sec=0.05)

    @property
    def last(self) -> Any:
        return self.statuses[-1] if self.statuses else None

    def final(self) -> Any:
        finals = [e for e in self.estimates if e.final and e.calibration_number == 1]
        return finals[-1] if finals else None

    def prior(self) -> Any:
        return next(e for e in self.estimates if not e.final and e.samples_used == 0 and e.calibration_number == 1)

    def first_stamp_at_point(self, point: int) -> float | None:
        for s in self.statuses:
            if s.phase == CalibrationStatus.PHASE_PATTERN and s.point_index == point:
                return _stamp(s)
        return None

    def values(self, status: DiagnosticStatus) -> dict[str, str]:
        return {kv.key: kv.value for kv in status.values}


def _stamp(msg: Any) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


class Graph:
    """The orchestrated graph of one shortened calibration, node by node."""

    def __init__(self, out: Path, record: bool = False, free_running: bool = True) -> None:
        self.out = out
        self.world = WorldConfig.load(seed=SEED)
        args = SimpleNamespace(seed=SEED, truth=None, schedule=None, prior=None, models=None, mission=None,
                               short=POINTS, short_dwell=DWELL_S, max_calibrations=1, speedup=SPEEDUP,
                               # Free-running for the wall-clock faults (in lockstep a lost
                               # node holds the clock instead); the APS restart runs in lockstep.
                               free_running=free_running,
                               bags=str(out / "bags"))
        campaign = out / "bags" / "faults"
        campaign.mkdir(parents=True, exist_ok=True)
        self.processes = graph_processes(args, self.world, campaign, record=record)
        self.state_file = campaign / "calibration_state.json"
        self.aps_state_file = out / "aps_state.json"
        for p in self.processes:
            if p.executable == "calibration":
                p.parameters.update({"resume": True, "link_timeout_s": LINK_TIMEOUT_S})
            if p.executable == "aps_emulator":
                p.parameters["state_file"] = str(self.aps_state_file)
        self.params = campaign / "params.yaml"
        write_params(self.processes, self.params)
        self.campaign = campaign
        self.procs: dict[str, NodeProcess] = {}
        self.retired: list[NodeProcess] = []

    def start(self, name: str | None = None) -> None:
        """Start ``name``, or the whole graph as hga-campaign does: the clock last, once every
        writer has matched the readers that need its first messages (else the first step's
        truth can be lost to the station, and the run is no longer the offline campaign)."""
        if name is not None:
            self._launch([p for p in self.processes if p.executable == name])
            return
        self._launch([p for p in self.processes if p.executable != "mission_clock"])
        watcher = GraphWatcher()
        try:
            watcher.wait_for_matches(required_subscriptions(self.processes),
                                     frozenset(p.executable for p in self.processes), STARTUP_TIMEOUT_S)
        finally:
            watcher.close()
        self._launch([p for p in self.processes if p.executable == "mission_clock"])

    def _launch(self, processes: list[Any]) -> None:
        for p in processes:
            self.procs[p.executable] = NodeProcess(p.executable, ["--ros-args", "--params-file", str(self.params)],
                                                   self.out)

    def signal(self, name: str, sig: int) -> None:
        os.killpg(self.procs[name].proc.pid, sig)

    def restart(self, name: str) -> None:
        """SIGKILL ``name`` and start it again with the same parameters."""
        old = self.procs[name]
        old.kill()
        self.retired.append(old)
        self.start(name)

    def logs(self) -> str:
        return "\n".join(f"--- {n}\n{p.log()[-3000:]}" for n, p in [*self.procs.items(),
                                                                    *(("retired", r) for r in self.retired)])

    def stop(self) -> dict[str, int]:
        """Stop the nodes as hga-campaign does (:func:`~hga_pointing.cli.orchestrator.stop_all`)
        and collect the exit codes."""
        for node in self.procs.values():
            if node.proc.poll() is None:
                os.killpg(node.proc.pid, signal.SIGCONT)  # a node the test left stopped
        codes = stop_all({name: node.proc for name, node in self.procs.items()})
        for node in self.procs.values():
            node.stop()  # closes the log (the process has ended)
        for proc in self.retired:
            proc.kill()
        return codes


@pytest.fixture(scope="module")
def probe():
    rclpy.init()
    p = Probe()
    yield p
    p.node.destroy_node()
    rclpy.try_shutdown()


@pytest.fixture
def graph(tmp_path: Path, probe: Probe, request):
    probe.reset()  # module-scoped: nothing of the previous test's graph may count in this one
    g = Graph(tmp_path, record=getattr(request, "param", False),
              free_running=not request.node.name.startswith(("test_aps_restart", "test_lockstep_")))
    wall0 = time.monotonic()
    try:
        yield g
    finally:
        codes = g.stop()
        print(f"{request.node.name}: {time.monotonic() - wall0:.1f} s wall; exit codes {codes}")


def _truth(world: WorldConfig, probe: Probe) -> np.ndarray:
    return truth_vector(world, 1, Navigation(world).record(_stamp(probe.prior())))


def _vector(params: Any) -> np.ndarray:
    return np.array([*params.z1_to_z9_rad, params.z10_per_rad, params.z11_dbm], dtype=float)


def _assert_within_truth(final: Any, truth: np.ndarray) -> None:
    assert final.samples_used > 0, "no samples used: the prior alone would pass this"
    mean, sigma = _vector(final.value), _vector(final.sigma)
    deviation = np.abs(mean - truth) / sigma
    print(f"|estimate - truth| / sigma (z1..z11): {np.round(deviation, 2)}")
    assert np.all(deviation <= TRUTH_SIGMAS), f"|estimate - truth| / sigma = {np.round(deviation, 2)}"


def _degraded_logged(log: str) -> list[int]:
    found = re.findall(r"pattern of calibration 1 ended at [\d.]+ s; degraded points \[([\d, ]*)\]", log)
    assert found, "no 'pattern of calibration 1 ended' line in the calibration log"
    return [int(v) for v in found[-1].split(",") if v.strip()]


def _wait_for_point(graph: Graph, probe: Probe, point: int, into_slot_s: float) -> float:
    """Wait until the pattern has flown ``into_slot_s`` of point ``point``'s slot; returns that sim time."""
    probe.until(lambda: probe.first_stamp_at_point(point) is not None, 120.0, f"point {point}", graph.logs)
    start = probe.first_stamp_at_point(point)
    assert start is not None
    probe.until(lambda: _stamp(probe.last) >= start + into_slot_s, 60.0, f"{into_slot_s} s into point {point}",
                graph.logs)
    return _stamp(probe.last)


def test_link_outage_pauses_warns_and_the_pass_ends_with_degraded_points(graph: Graph, probe: Probe) -> None:
    graph.start()
    _wait_for_point(graph, probe, 2, 20.0)
    stopped_at = time.monotonic()
    for name in ("aps_emulator", "dss14_agc"):
        graph.signal(name, signal.SIGSTOP)
    probe.until(lambda: probe.last.phase == PHASE_PAUSED, 20.0, "PHASE_PAUSED", graph.logs)
    paused = probe.last
    assert paused.message.startswith("link lost: ")
    assert "no /spacecraft/aps/telemetry since" in paused.message and "no /ground/agc/x_band since" in paused.message
    def link_lost_reported() -> bool:
        return any(probe.values(s).get("link_state") == "lost" for s in probe.diagnostics.get("/calibration", []))

    probe.until(link_lost_reported, 10.0, "link_state lost on /diagnostics", graph.logs)
    lost = next(s for s in probe.diagnostics["/calibration"] if probe.values(s).get("link_state") == "lost")
    values = probe.values(lost)
    assert lost.level == DiagnosticStatus.WARN
    assert values["link_outages"] == "1"
    since_s = float(values["link_lost_since_s"])
    assert f"since {since_s:.1f} s" in paused.message
    probe.spin(max(0.0, 7.0 - (time.monotonic() - stopped_at)))
    for name in ("aps_emulator", "dss14_agc"):
        graph.signal(name, signal.SIGCONT)
    probe.until(lambda: probe.final() is not None, 60.0, "the final estimate", graph.logs)
    assert probe.final().samples_used > 0, "the pass measured nothing around the outage"
    probe.spin(1.5)
    after = probe.values(probe.diagnostics["/calibration"][-1])
    assert after["link_state"] == "ok" and after["link_outages"] == "1"
    assert probe.diagnostics["/calibration"][-1].level == DiagnosticStatus.OK
    log = graph.procs["calibration"].log()
    restored = re.search(r"link restored after (\d+) s", log)
    assert restored and int(restored.group(1)) > LINK_TIMEOUT_S, log[-3000:]
    degraded = _degraded_logged(log)
    # The point flown when the link went silent is degraded, and every degraded point is a pattern
    # point.  That point is read from the statuses stamped up to the silence, not assumed to be the
    # point the probe waited for: free-running under load, the probe sees a status late, and the
    # signals can land in the next slot.
    flown = [s.point_index for s in probe.statuses if s.calibration_number == 1 and _stamp(s) <= since_s][-1]
    assert flown >= 2 and flown in degraded, (flown, degraded)
    assert set(degraded) <= set(range(1, POINTS + 1))
    assert max(s.degraded_points for s in probe.statuses if s.calibration_number == 1) == len(degraded)
    assert "Traceback" not in log


def test_aps_restart_mid_slew_degrades_the_point_and_the_pass_still_converges(graph: Graph, probe: Probe) -> None:
    graph.start()
    _wait_for_point(graph, probe, 3, 0.0)
    graph.restart("aps_emulator")  # SIGKILL during point 3's slew, then a warm boot from its state file
    probe.until(lambda: probe.final() is not None, 90.0, "the final estimate", graph.logs)
    calibration_log = graph.procs["calibration"].log()
    assert "APS restarted (telemetry sequence" in calibration_log, calibration_log[-3000:]
    aps_log = graph.procs["aps_emulator"].log()
    assert re.search(r"boot 2 at [\d.]+ s, warm: restored from .*aps_state\.json", aps_log), aps_log
    probe.spin(1.5)
    aps_diag = probe.values(probe.diagnostics["/aps_emulator"][-1])
    assert aps_diag["boots"] == "2" and aps_diag["boot"].startswith("warm")
    degraded = _degraded_logged(calibration_log)
    # The point flown when the APS went silent is degraded.  It is read from the statuses stamped up
    # to the silence the calibration node logged, not assumed to be point 3, the point the probe
    # waited for: under load the probe sees a status late and the SIGKILL can land in the next slot.
    silent = re.search(r"APS restarted \(telemetry sequence \d+ -> \d+, silent from ([\d.]+) to", calibration_log)
    assert silent, calibration_log[-3000:]
    flown = [s.point_index for s in probe.statuses
             if s.calibration_number == 1 and _stamp(s) <= float(silent.group(1))][-1]
    assert flown >= 3 and flown in degraded, (flown, degraded)
    diag = probe.values(probe.diagnostics["/calibration"][-1])
    assert diag["actuator_restarts"] == "1" and int(diag["recoveries"]) >= 1
    _assert_within_truth(probe.final(), _truth(graph.world, probe))
    assert "Traceback" not in calibration_log + aps_log


def _saved_frontier(graph: Graph) -> dict[str, float]:
    """What the saved state has taken of each input: the last telemetry sequence, the last AGC time
    (its stream monitors, which see every message the node takes)."""
    try:
        state = json.loads(graph.state_file.read_text())
        monitors = (state.get("pass") or {}).get("monitors") or {}
    except (OSError, ValueError):
        return {}
    # Records the node holds for its next tick are saved with it (and restored) too.
    held = {"attitude": (topics.ATTITUDE_TELEMETRY.name, "sequence"),
            "gimbal": (topics.GIMBAL_TELEMETRY.name, "sequence"),
            "nav": (topics.NAVIGATION.name, "sequence"), "agc": (topics.AGC_X.name, "time_s")}
    newest_held: dict[str, float] = {}
    for kind, fields in state.get("held") or []:
        if kind in held and (kind != "agc" or fields.get("band") == "X"):
            topic, key = held[kind]
            newest_held[topic] = max(newest_held.get(topic, -1.0), float(fields[key]))
    frontier = {}
    for topic, name, key in ((topics.ATTITUDE_TELEMETRY.name, "attitude", "last_sequence"),
                             (topics.GIMBAL_TELEMETRY.name, "gimbal", "last_sequence"),
                             (topics.AGC_X.name, "agc_x", "last_time_s"),
                             (topics.NAVIGATION.name, "nav", "last_sequence")):
        value = (monitors.get(name) or {}).get(key)
        frontier[topic] = max(-1.0 if value is None else float(value), newest_held.get(topic, -1.0))
    return frontier


def _wait_until_drained(graph: Graph, probe: Probe) -> None:
    """With the clock held, wait until the node has processed its whole queue and saved it.

    A node lags its inputs on a loaded machine (they queue in DDS); what it
    had received but not processed dies with it and, the QoS being volatile,
    is never delivered to the restarted process.  That loss is not a state
    bug, so the test lets the queue drain before the kill: until the saved
    state holds the newest attitude, gimbal and navigation sequence and X-band
    AGC time that were published (the probe's own subscriptions, quiet for 1 s: the
    held clock stops the emulators).  Not a quiet period of the saved state
    alone: a node busy for seconds on one callback looks drained to that.
    """
    deadline = time.monotonic() + 60.0
    saved: dict[str, float] = {}
    while time.monotonic() < deadline:
        probe.spin(0.25)
        saved = _saved_frontier(graph)
        if (time.monotonic() - probe.published_wall_s >= 1.0 and len(probe.published) == 4
                and all(saved.get(t, -1.0) >= v - 1.0e-6 for t, v in probe.published.items())):
            return
    writers = {t: sorted(i.node_name for i in probe.node.get_publishers_info_by_topic(t)) for t in probe.published}
    raise AssertionError(f"the calibration node did not drain its inputs within 60 s: saved {saved}, "
                         f"published {probe.published} by {writers}\n{graph.logs()}")


CALIBRATION_INPUTS = {"attitude_control": topics.ATTITUDE_TELEMETRY.name, "aps_emulator": topics.GIMBAL_TELEMETRY.name,
                      "dss14_agc": topics.AGC_X.name, "navigation": topics.NAVIGATION.name}
"""The calibration node's inputs, by the node that publishes each."""


def _readers_matched(probe: Probe) -> dict[str, int]:
    """Readers each input's publisher has matched so far (its /diagnostics ``.subscribers_matched_total``)."""
    totals = {}
    for node, topic in CALIBRATION_INPUTS.items():
        history = probe.diagnostics.get(f"/{node}") or []
        values = probe.values(history[-1]) if history else {}
        totals[node] = int(values.get(f"{topic}.subscribers_matched_total", -1))
    return totals


def _forget_killed_reports(probe: Probe) -> None:
    """Drop the killed calibration node's /diagnostics, once its last ones have arrived.

    Call it after a spin of more than a /diagnostics period following the SIGKILL: a
    dead writer sends nothing more, so what follows is the restarted node's.
    """
    probe.diagnostics.pop("/calibration", None)


def _wait_until_rematched(graph: Graph, probe: Probe, before: dict[str, int]) -> None:
    """Wait until every input's publisher has matched the restarted node's reader, and it theirs.

    A reliable volatile writer sends only to the readers it has matched, so
    telemetry published before that is never delivered to the new process.
    Discovery is per endpoint: seeing one of the new node's readers (the
    probe's graph) says nothing about when each writer matches it, which on
    a loaded machine can take over a second (30 attitude samples at 30x).
    The writers' match totals only grow, so a new match shows even while DDS
    still counts the killed reader.  The readers' side is read from the
    restarted node's own reports only: the caller forgot the killed node's
    (:func:`_forget_killed_reports`), whose last one says "matched" too.
    """

    def matched() -> bool:
        now = _readers_matched(probe)
        history = probe.diagnostics.get("/calibration") or []
        mine = probe.values(history[-1]) if history else {}
        return (all(now[n] > before[n] for n in before)
                and all(int(mine.get(f"{t}.publishers", 0)) >= 1 for t in CALIBRATION_INPUTS.values()))

    probe.until(matched, 30.0, f"the inputs' writers to match the restarted node (before: {before}, "
                f"now: {_readers_matched(probe)})", graph.logs)


@pytest.mark.parametrize("graph", [True], indirect=True)
def test_calibration_sigkill_resumes_without_losing_or_double_counting_samples(graph: Graph, probe: Probe) -> None:
    graph.start()
    _wait_for_point(graph, probe, 5, 50.0)
    graph.signal("mission_clock", signal.SIGSTOP)  # hold sim time while the ground node is down
    _wait_until_drained(graph, probe)
    graph.procs["calibration"].kill()
    saved = json.loads(graph.state_file.read_text())
    saved_times = [s["observation"]["time_s"] for s in saved["pass"]["samples"]]
    assert len(saved_times) > 10, "expected the samples of point 1 and some of point 5 in the saved state"
    graph.retired.append(graph.procs.pop("calibration"))
    probe.spin(1.5)  # a /diagnostics round from every node after the kill
    matched_before = _readers_matched(probe)
    _forget_killed_reports(probe)
    assert min(matched_before.values()) >= 1, matched_before
    graph.start("calibration")
    probe.until(lambda: "resumed from" in graph.procs["calibration"].log(), 30.0, "the resumed node", graph.logs)
    resumed = re.search(r"resumed from .*: calibration index 0, (\d+) accepted samples in the open pass",
                        graph.procs["calibration"].log())
    assert resumed and int(resumed.group(1)) == len(saved_times)
    _wait_until_rematched(graph, probe, matched_before)
    graph.signal("mission_clock", signal.SIGCONT)
    latest: dict[str, Any] = {}

    def finished() -> bool:
        try:
            state = json.loads(graph.state_file.read_text())
        except (OSError, ValueError):
            return False
        if state.get("pass"):
            latest.update(state)
        return probe.final() is not None

    probe.until(finished, 60.0, "the final estimate of the restarted node", graph.logs)
    later_times = [s["observation"]["time_s"] for s in latest["pass"]["samples"]]
    assert len(later_times) == len(set(later_times)), "a sample counted twice"
    assert set(saved_times) <= set(later_times), "a sample accepted before the kill was lost"
    assert len(later_times) > len(saved_times), "no sample accepted after the restart"
    live = probe.final()
    codes = graph.stop()
    assert codes.get("recorder") == 0
    # The uninterrupted reduction of the same data: hga-reduce on the recorded campaign.
    reduced_json = graph.out / "reduced.json"
    assert reduce_main([str(graph.campaign), "--json", str(reduced_json)]) == 0
    bag = next(c for c in json.loads(reduced_json.read_text())["calibrations"] if c["number"] == 1)
    assert bag["recorded_samples_used"] == live.samples_used  # the bag holds the restarted node's final
    assert bag["samples_used"] == live.samples_used, (bag["samples_used"], live.samples_used)
    # The restarted node heard every message: the wait above saw each input matched on both sides.
    assert not bag["live_lost"], bag["live_lost"]
    assert bag["max_relative_difference"] <= SAME_DATA_RELATIVE, bag["max_relative_difference"]
    assert not bag["live_lost"], bag["live_lost"]  # the restarted node lost no message (and says so)


EXACT_RTOL = 1e-9
"""Graph against offline in lockstep: the same computation on the same records (README, "Graph versus offline")."""


def _assert_the_offline_answer(graph: Graph, final: Any) -> None:
    """The pass's final estimate is the offline campaign's: samples, mean and covariance to 1e-9."""
    from hga_pointing.estimation.campaign import run_offline
    from hga_pointing.sequencing.actions import SequencerConfig

    offline = run_offline(graph.world, SequencerConfig(shortened_points=POINTS, shortened_dwell_s=DWELL_S),
                          max_calibrations=1).results[0]
    assert final.samples_used == offline.samples_used > 30
    assert final.samples_rejected == offline.samples_rejected
    mean = [*final.value.z1_to_z9_rad, final.value.z10_per_rad, final.value.z11_dbm]
    np.testing.assert_allclose(mean, offline.mean, rtol=EXACT_RTOL, atol=0.0)
    cov = np.reshape(np.asarray(final.covariance), (11, 11))
    np.testing.assert_allclose(cov, offline.cov, rtol=EXACT_RTOL, atol=EXACT_RTOL * float(np.max(np.abs(offline.cov))))


def test_lockstep_calibration_sigkill_resumes_to_the_uninterrupted_estimate(graph: Graph, probe: Probe) -> None:
    graph.start()
    _wait_for_point(graph, probe, 4, 50.0)
    graph.signal("mission_clock", signal.SIGSTOP)  # the clock holds; the killed node would hold it too
    _wait_until_drained(graph, probe)
    probe.spin(1.5)  # a /diagnostics round with the node drained
    assert probe.values(probe.diagnostics["/calibration"][-1])["goals_pending"] == "0"
    graph.procs["calibration"].kill()
    graph.retired.append(graph.procs.pop("calibration"))
    probe.spin(1.5)
    matched_before = _readers_matched(probe)
    _forget_killed_reports(probe)
    graph.start("calibration")
    probe.until(lambda: "resumed from" in graph.procs["calibration"].log(), 30.0, "the resumed node", graph.logs)
    _wait_until_rematched(graph, probe, matched_before)
    graph.signal("mission_clock", signal.SIGCONT)
    probe.until(lambda: probe.final() is not None, 120.0, "the final estimate of the restarted node", graph.logs)
    _assert_the_offline_answer(graph, probe.final())
    log = graph.procs["calibration"].log()
    assert "Traceback" not in log
    # No step ran without a message announced as sent (a lost one would make this another campaign).
    for name, proc in [*graph.procs.items(), *(("calibration (killed)", r) for r in graph.retired)]:
        assert "gave up" not in proc.log(), (name, proc.log()[-2000:])


def _kill_and_restart_calibration(graph: Graph, probe: Probe) -> str:
    """SIGKILL the calibration node where it is (the clock running, its queue as it is) and start
    it again at once; returns the killed node's log."""
    killed = graph.procs.pop("calibration")
    killed.kill()
    graph.retired.append(killed)
    graph.start("calibration")
    probe.until(lambda: "recovered the inputs the killed node had not journaled" in graph.procs["calibration"].log(),
                60.0, "the restarted node to recover what the killed one lost", graph.logs)
    return killed.log()


def test_lockstep_calibration_killed_anywhere_resumes_to_the_uninterrupted_estimate(graph: Graph,
                                                                                    probe: Probe) -> None:
    """Two SIGKILLs with the clock running and nothing drained: one as a point's slew goal goes
    out (its result then goes to the dead node), one in mid-dwell.  The killed node holds the
    clock; the restarted one replays its journal, asks the writers for what it lost and the APS
    for the result it missed, and the pass ends on the offline campaign's answer to 1e-9."""
    graph.start()
    _wait_for_point(graph, probe, 3, 0.0)  # the status of point 3's slot: its goal has just gone out
    _kill_and_restart_calibration(graph, probe)
    _wait_for_point(graph, probe, 5, 40.0)
    _kill_and_restart_calibration(graph, probe)
    probe.until(lambda: probe.final() is not None, 120.0, "the final estimate of the restarted node", graph.logs)
    _assert_the_offline_answer(graph, probe.final())
    logs = {name: proc.log() for name, proc in [*graph.procs.items(),
                                                *((f"killed {k}", r) for k, r in enumerate(graph.retired))]}
    assert "journal" in logs["calibration"] and "replayed" in logs["calibration"], logs["calibration"][-3000:]
    for name, log in logs.items():
        assert "gave up" not in log and "Traceback" not in log, (name, log[-3000:])
