"""The node graph as separate processes on real Fast DDS .

- every executable starts alone, comes up (its /diagnostics status), publishes
  and stops cleanly on SIGINT (exit 0), and refuses a bad parameter naming it;
- graph introspection proves the calibration node subscribes to no /truth/...
  topic while the emulators publish there;
- a shortened two-calibration campaign through the real multi-process graph
  moves the estimate toward the truth with a shrinking covariance, and, in
  lockstep, gives the offline campaign's samples, estimate and covariance to
  1e-9 (bit for bit in fact), as fast as it runs with a CPU hog on every core
  and capped at x360; the two runs' JSON is identical (README "Graph versus offline").
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="needs the colcon-built environment (make test)")
import rclpy  # noqa: E402

from hga_pointing import topics  # noqa: E402
from hga_pointing.nodes.common import qos_profile  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from graph import EXE_DIR, NodeProcess, running  # noqa: E402

pytestmark = pytest.mark.integration

SIM_NODES = ("navigation", "attitude_control", "aps_emulator", "dss14_agc", "calibration")
OUTPUTS = {
    "navigation": (topics.NAVIGATION, "hga_msgs.msg", "Navigation"),
    "attitude_control": (topics.ATTITUDE_TELEMETRY, "hga_msgs.msg", "AttitudeTelemetry"),
    "aps_emulator": (topics.GIMBAL_TELEMETRY, "hga_msgs.msg", "GimbalTelemetry"),
    "calibration": (topics.STATUS, "hga_msgs.msg", "CalibrationStatus"),
    "mission_clock": (topics.CLOCK, "rosgraph_msgs.msg", "Clock"),
}
CLOCK_ARGS = ["--ros-args", "-p", "start_days_from_launch:=18.99", "-p", "speedup:=20.0"]
STOP_TIMEOUT_S = 30.0
"""A node stops within this many wall seconds of SIGINT (its own clean stop takes about 1 s)."""
DISCOVERY_TIMEOUT_S = 60.0
"""Longest wait for the graph to be seen (a wait, not a speed check: left as soon as it holds;
CI once took over 20 s to show the calibration node with six processes starting at once)."""


@pytest.fixture(scope="module")
def ros():
    rclpy.init()
    node = rclpy.create_node("graph_test_probe")
    yield node
    node.destroy_node()
    rclpy.try_shutdown()


def _collect(node, topic, module: str, cls: str, seconds: float) -> list:
    import importlib

    msg_type = getattr(importlib.import_module(module), cls)
    got: list = []
    sub = node.create_subscription(msg_type, topic.name, got.append, qos_profile(topic.qos))
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and len(got) < 3:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_subscription(sub)
    return got


def _diagnostics_names(node, seconds: float, wanted: str) -> set[str]:
    """The status names seen on /diagnostics, as soon as ``wanted`` is among them (or after ``seconds``)."""
    from diagnostic_msgs.msg import DiagnosticArray

    names: set[str] = set()
    sub = node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS.name,
                                   lambda m: names.update(s.name for s in m.status),
                                   qos_profile(topics.DIAGNOSTICS.qos))
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and wanted not in names:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_subscription(sub)
    return names


@pytest.mark.parametrize("name", ("mission_clock", *SIM_NODES))
def test_executable_starts_alone_publishes_and_stops_cleanly(name: str, ros, tmp_path: Path) -> None:
    proc = NodeProcess(name, [], tmp_path)
    try:
        # Start-up (imports, the ephemeris, discovery) takes seconds, more on a loaded machine.
        names = _diagnostics_names(ros, DISCOVERY_TIMEOUT_S, f"/{name}")
        assert f"/{name}" in names, f"{name} published no diagnostics status:\n{proc.log()}"
        assert proc.proc.poll() is None, proc.log()
        if name != "dss14_agc":
            # Alone except for the clock it needs: its own output topic flows.
            clock = None if name == "mission_clock" else NodeProcess("mission_clock", CLOCK_ARGS, tmp_path)
            try:
                topic, module, cls = OUTPUTS[name]
                assert _collect(ros, topic, module, cls, DISCOVERY_TIMEOUT_S), f"nothing on {topic.name}:\n{proc.log()}"
            finally:
                if clock is not None:
                    assert clock.stop() == 0
    finally:
        code = proc.stop()
    assert code == 0, f"{name} exited with {code}:\n{proc.log()}"
    assert "Traceback" not in proc.log()


def _start_navigation(log: Path) -> subprocess.Popen:
    with log.open("w") as out:
        return subprocess.Popen([str(EXE_DIR / "navigation")], stdout=out, stderr=subprocess.STDOUT,
                                env=dict(os.environ), start_new_session=True)


def _wait_until_it_waits(proc: subprocess.Popen, log: Path) -> None:
    """Until the node logs that it waits for its first input (it is built and about to spin)."""
    deadline = time.monotonic() + DISCOVERY_TIMEOUT_S
    while "waiting for /" not in log.read_text() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)
    if "waiting for /" not in log.read_text():
        if proc.poll() is None:  # never left running behind a failed test
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        raise AssertionError(f"the node never said it waits (exit {proc.poll()}):\n{log.read_text()}")


def _signal_and_wait(proc: subprocess.Popen, sig: int) -> int:
    """Send ``sig`` and return the exit status; a node still running after STOP_TIMEOUT_S is killed
    (its group) and the wait's TimeoutExpired fails the test."""
    try:
        proc.send_signal(sig)
        return proc.wait(timeout=STOP_TIMEOUT_S)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def _started_with_sigint_ignored(name: str, log: Path) -> subprocess.Popen:
    """A node as a background job of a non-interactive shell starts it (CI runners, ``cmd &``)."""
    return subprocess.Popen([str(EXE_DIR / name)], stdout=log.open("w"), stderr=subprocess.STDOUT,
                            env=dict(os.environ), start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))


@pytest.mark.parametrize("when", ["importing", "running"])
def test_sigint_stops_a_node_started_with_sigint_ignored(when: str, tmp_path: Path) -> None:
    """Python installs no SIGINT handler in a process that inherits SIGINT ignored: a SIGINT before
    rclpy.init (a node imports for seconds) was lost and the node ran on until SIGKILL."""
    log = tmp_path / "attitude_control.log"
    proc = _started_with_sigint_ignored("attitude_control", log)
    if when == "importing":
        time.sleep(0.3)  # well inside the imports (rclpy, numpy, the ephemeris take seconds)
    else:
        _wait_until_it_waits(proc, log)  # /lockstep/step (the default) or /clock
    code = _signal_and_wait(proc, signal.SIGINT)
    # A string message, shown whole (a tuple's repr is cut, and with it the stacks faulthandler
    # writes to the log when the node aborts).
    assert code in (0, -signal.SIGINT), f"exit {code}:\n{log.read_text()}"
    if when == "running":
        assert code == 0 and "Traceback" not in log.read_text(), f"exit {code}:\n{log.read_text()}"


def test_a_sigint_at_any_moment_of_start_up_stops_the_node_cleanly(tmp_path: Path) -> None:
    """The launcher stops the other nodes while they start when one refuses to: a SIGINT that came
    after the node was built but before its executor was made left rclpy unable to make one
    (the context was shut down), and the node died with a traceback.  SIGINTs spread over the
    start-up, from inside the imports to just after "waiting for", each stop the node cleanly."""
    log = tmp_path / "navigation-probe.log"
    t0 = time.monotonic()
    probe = _start_navigation(log)
    _wait_until_it_waits(probe, log)
    start_up_s = time.monotonic() - t0
    probe.send_signal(signal.SIGINT)
    assert probe.wait(timeout=STOP_TIMEOUT_S) == 0, log.read_text()
    for k, fraction in enumerate(np.linspace(0.6, 1.2, 7)):
        log = tmp_path / f"navigation-{k}.log"
        proc = _start_navigation(log)
        time.sleep(fraction * start_up_s)
        code = _signal_and_wait(proc, signal.SIGINT)
        text = log.read_text()
        # Stopped by the signal (0, or the SIGINT status), never a crash: the only traceback allowed
        # is Python's KeyboardInterrupt inside the imports, before rclpy runs.
        assert code in (0, -signal.SIGINT), f"SIGINT at {fraction:.2f} of the start-up: exit {code}:\n{text}"
        assert "Traceback" not in text or ("KeyboardInterrupt" in text and "Error" not in text), \
            f"SIGINT at {fraction:.2f} of the start-up:\n{text}"


def test_a_node_that_crashes_leaves_every_thread_s_stack_in_its_log(tmp_path: Path) -> None:
    """A native crash (here a SIGSEGV sent to a running node) must not end a node without a word:
    faulthandler writes the Python stack of every thread to the node's log before it dies."""
    log = tmp_path / "navigation.log"
    proc = _start_navigation(log)
    _wait_until_it_waits(proc, log)
    code = _signal_and_wait(proc, signal.SIGSEGV)
    text = log.read_text()
    assert code == -signal.SIGSEGV, text
    assert "Fatal Python error: Segmentation fault" in text and "most recent call first" in text, text


def test_bad_parameter_is_refused_naming_it(tmp_path: Path) -> None:
    out = subprocess.run([str(EXE_DIR / "mission_clock"), "--ros-args", "-p", "speedup:=-5.0"],
                         capture_output=True, text=True, timeout=30, env=dict(os.environ))
    assert out.returncode == 2
    assert "speedup" in out.stderr + out.stdout


def test_bad_config_file_is_refused_naming_file_and_key(tmp_path: Path) -> None:
    broken = tmp_path / "truth.yaml"
    broken.write_text("z4_mrad: [1,\n")
    out = subprocess.run([str(EXE_DIR / "attitude_control"), "--ros-args", "-p", f"truth_file:={broken}"],
                         capture_output=True, text=True, timeout=30, env=dict(os.environ))
    assert out.returncode == 2
    assert str(broken) in out.stderr + out.stdout


@pytest.mark.parametrize("content", ['{"time_s": 1.0, "sequencer": {', '{"time_s": 1.0}'],
                         ids=["truncated", "not-a-state"])
def test_a_state_file_it_cannot_resume_from_is_refused_naming_it_and_kept(tmp_path: Path, content: str) -> None:
    state = tmp_path / "calibration_state.json"
    state.write_text(content)
    out = subprocess.run([str(EXE_DIR / "calibration"), "--ros-args", "-p", f"state_file:={state}",
                          "-p", "resume:=true"], capture_output=True, text=True, timeout=30, env=dict(os.environ))
    assert out.returncode == 2, out.stdout + out.stderr
    assert f"state file {state}: cannot resume" in out.stderr + out.stdout
    assert state.read_text() == content


def _subscribed_topics(node, node_name: str) -> set[str]:
    """Every topic with a subscription endpoint of a node called ``node_name``.

    By endpoint, not ``get_subscriber_names_and_types_by_node``: nodes made
    and destroyed in this pytest process by earlier modules (rclpy keeps
    their names in the graph after the context shuts down) share the name,
    and that lookup returns the first one, with no endpoints left.
    """
    return {topic for topic, _ in node.get_topic_names_and_types()
            if any(i.node_name == node_name for i in node.get_subscriptions_info_by_topic(topic))}


def test_calibration_node_never_subscribes_to_truth(ros, tmp_path: Path) -> None:
    nodes = [("mission_clock", CLOCK_ARGS), *[(n, []) for n in SIM_NODES]]
    expected = {topics.AGC_X.name, topics.GIMBAL_TELEMETRY.name, topics.ATTITUDE_TELEMETRY.name, topics.NAVIGATION.name}
    with running(nodes, tmp_path) as procs:
        deadline = time.monotonic() + DISCOVERY_TIMEOUT_S  # left as soon as the graph is seen
        subscribed: set[str] = set()
        truth_publishers: set[str] = set()
        while time.monotonic() < deadline:
            rclpy.spin_once(ros, timeout_sec=0.1)
            subscribed = _subscribed_topics(ros, "calibration")
            truth_publishers = {i.node_name for t in (topics.ATTITUDE_TRUTH, topics.GIMBAL_TRUTH)
                                for i in ros.get_publishers_info_by_topic(t.name)}
            if expected <= subscribed and truth_publishers >= {"attitude_control", "aps_emulator"}:
                break
        assert expected <= subscribed, (
            f"the calibration node's subscriptions were not seen within {DISCOVERY_TIMEOUT_S:.0f} s: {subscribed}; "
            f"nodes seen: {sorted(ros.get_node_names())}; exit codes so far: {[p.proc.poll() for p in procs]}\n"
            + "\n".join(f"--- {p.name}\n{p.log()[-1500:]}" for p in procs))
        assert [t for t in subscribed if t.startswith("/truth")] == []
        assert truth_publishers >= {"attitude_control", "aps_emulator"}
        truth_subscribers = {i.node_name for t in topics.TOPICS if t.truth
                             for i in ros.get_subscriptions_info_by_topic(t.name)}
        assert "calibration" not in truth_subscribers


def test_diagnostics_count_matched_endpoints_and_a_reconnect_as_a_new_match(ros, tmp_path: Path) -> None:
    """attitude_control reports its step publisher and its telemetry readers; a reader that
    leaves and comes back counts as a second match (the total never goes down).  In lockstep it
    runs on the EventsExecutor (``--executor auto``), and takes its sim time from the steps: it
    has no /clock subscription, so none on /diagnostics either."""
    from diagnostic_msgs.msg import DiagnosticArray

    from hga_msgs.msg import AttitudeTelemetry

    latest: dict[str, str] = {}
    stamps: list[float] = []

    def on_diag(msg) -> None:
        for status in msg.status:
            if status.name == "/attitude_control":
                latest.clear()
                latest.update({kv.key: kv.value for kv in status.values})
                stamps.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)

    telemetry = topics.ATTITUDE_TELEMETRY.name
    diag = ros.create_subscription(DiagnosticArray, topics.DIAGNOSTICS.name, on_diag,
                                   qos_profile(topics.DIAGNOSTICS.qos))

    def wait_for(predicate, what: str) -> None:
        deadline = time.monotonic() + DISCOVERY_TIMEOUT_S
        while time.monotonic() < deadline:
            rclpy.spin_once(ros, timeout_sec=0.05)
            if latest and predicate():
                return
        raise AssertionError(f"attitude_control's diagnostics never showed {what}: {latest}")

    with running([("mission_clock", CLOCK_ARGS), ("attitude_control", [])], tmp_path):
        reader = ros.create_subscription(AttitudeTelemetry, telemetry, lambda _m: None,
                                         qos_profile(topics.ATTITUDE_TELEMETRY.qos))
        try:
            wait_for(lambda: latest.get(f"{telemetry}.subscribers") == "1"
                     and latest.get("/lockstep/step.publishers") == "1", "one telemetry reader and one step publisher")
            assert latest[f"{telemetry}.subscribers_matched_total"] == "1"
            assert latest["/lockstep/step.publishers_matched_total"] == "1"
            assert not any(k.startswith("/clock.") for k in latest), latest
            # Its ROS clock runs on sim time all the same (the diagnostics' stamp): a whole step of
            # the mission clock, days after launch, not the wall clock's seconds since 1970.
            assert 0 < stamps[-1] < 1.0e9 and stamps[-1] == round(stamps[-1]), stamps[-3:]
            assert latest["executor"] == "EventsExecutor"
            assert not any(k.startswith(("/diagnostics.", "/parameter_events.")) for k in latest), latest
            ros.destroy_subscription(reader)
            wait_for(lambda: latest.get(f"{telemetry}.subscribers") == "0", "the reader gone")
            reader = ros.create_subscription(AttitudeTelemetry, telemetry, lambda _m: None,
                                             qos_profile(topics.ATTITUDE_TELEMETRY.qos))
            wait_for(lambda: latest.get(f"{telemetry}.subscribers") == "1", "the reader back")
            assert latest[f"{telemetry}.subscribers_matched_total"] == "2"
        finally:
            ros.destroy_subscription(reader)
            ros.destroy_subscription(diag)


CAMPAIGN_ARGS = ["--short", "6", "--short-dwell", "150", "--max-calibrations", "2", "--seed", "3", "--no-record",
                 "--quiet", "--timeout-s", "600"]


def _campaign(out: Path, *extra: str, record: bool = False) -> dict:
    result = out / "graph.json"
    args = [a for a in CAMPAIGN_ARGS if not (record and a == "--no-record")]
    cmd = [str(EXE_DIR / "hga-campaign"), *args, "--bags", str(out), "--name", "short",
           "--json", str(result), *extra]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=700, env=dict(os.environ))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    payload = json.loads(result.read_text())
    payload["stdout"] = proc.stdout
    return payload


@pytest.fixture(scope="module")
def graph_campaign(tmp_path_factory) -> dict:
    """Lockstep as fast as the graph runs, with both cores kept busy by a CPU hog."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(os.cpu_count() or 2)]
    try:
        return _campaign(tmp_path_factory.mktemp("graph_campaign"))
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()


@pytest.fixture(scope="module")
def capped_campaign(tmp_path_factory) -> dict:
    """Lockstep held to at most 360 sim seconds per wall second."""
    return _campaign(tmp_path_factory.mktemp("capped_campaign"), "--speedup", "360")


def test_shortened_campaign_moves_estimate_toward_truth(graph_campaign: dict) -> None:
    cals = graph_campaign["calibrations"]
    assert [c["number"] for c in cals] == [1, 2]
    prior = graph_campaign["summary"]["a_priori"]
    # The boresight error shrinks from the a priori 1.1 deg to a fraction of the 0.9 deg beam.
    assert cals[-1]["boresight_error_deg"] < 0.5 * prior["residual_calibration_error_deg"]
    assert cals[-1]["ellipse_3sigma_semimajor_arcmin"] < 0.7 * prior["ellipse_3sigma_semimajor_arcmin"]
    assert all(c["samples_used"] > 30 for c in cals)
    # The covariance shrinks with the data: every z4..z9 sigma at or below its a priori value.
    prior_sigma = {"z4": 3.1, "z5": 6.6, "z6": 3.1, "z7": 13.1, "z8": 3.5, "z9": 3.1}  # Table 3, mrad
    for key, sigma in prior_sigma.items():
        assert cals[-1]["sigma"][key] <= sigma + 1e-9, key
    assert "real-time factor" in graph_campaign["stdout"]
    assert graph_campaign["node_exit_codes"]
    assert all(code in (0, -2) for code in graph_campaign["node_exit_codes"].values())
    assert graph_campaign["problems"] == []


EXACT_RTOL = 1e-9
"""Graph and offline compute the same thing (the same ground loop on the same records in the same
order, lockstep time): they agree to the last bit, and to 1e-9 relative in any case."""


def _offline_short():  # type: ignore[no-untyped-def]
    from hga_pointing.estimation.campaign import run_offline
    from hga_pointing.sequencing.actions import SequencerConfig
    from hga_pointing.sim.world import WorldConfig

    return run_offline(WorldConfig.load(seed=3), SequencerConfig(shortened_points=6, shortened_dwell_s=150.0),
                       max_calibrations=2)


def _assert_the_offline_answer(graph: dict, offline_calibrations: list[dict], numbers: list[int]) -> None:
    """The graph's calibrations are the offline campaign's, to 1e-9 relative (in fact to the last bit)."""
    assert graph["lockstep"] is True
    assert [c["number"] for c in graph["calibrations"]] == [c["number"] for c in offline_calibrations] == numbers
    for graph_cal, off_cal in zip(graph["calibrations"], offline_calibrations, strict=True):
        assert graph_cal["samples_used"] == off_cal["samples_used"] > 30
        assert graph_cal["samples_rejected"] == off_cal["samples_rejected"]
        assert graph_cal["degraded_points"] == off_cal["degraded_points"]
        keys = list(off_cal["estimate"])
        np.testing.assert_allclose([graph_cal["estimate"][k] for k in keys], [off_cal["estimate"][k] for k in keys],
                                   rtol=EXACT_RTOL, atol=0.0)
        np.testing.assert_allclose(graph_cal["covariance_table_units"], off_cal["covariance_table_units"],
                                   rtol=EXACT_RTOL, atol=EXACT_RTOL * np.max(np.abs(off_cal["covariance_table_units"])))
        assert graph_cal["nees"] == pytest.approx(off_cal["nees"], rel=EXACT_RTOL)
        # What the pass taught: the graph's from the prior covariance the estimate message carries.
        taught, off_taught = graph_cal["taught"], off_cal["taught"]
        np.testing.assert_allclose([taught["sigma_ratio"][k] for k in keys],
                                   [off_taught["sigma_ratio"][k] for k in keys], rtol=EXACT_RTOL, atol=0.0)
        assert taught["joint_information_bits"] == pytest.approx(off_taught["joint_information_bits"], rel=EXACT_RTOL)
        assert taught["unobserved"] == off_taught["unobserved"]
        # Whether the data contradicted the prior: the estimate message carries the whole verdict.
        assert graph_cal["contradiction"] == off_cal["contradiction"]
        # The Earth acquisition search, if any: /ground/calibration/acquisition carries it whole.
        assert graph_cal["acquisition"] == off_cal["acquisition"]


@pytest.mark.parametrize("which", ["graph_campaign", "capped_campaign"])
def test_the_graph_in_lockstep_gives_the_offline_answer_at_any_speed_and_load(which: str, request) -> None:
    _assert_the_offline_answer(request.getfixturevalue(which), _offline_short().calibrations, [1, 2])


OUTAGE_AFTER_S, OUTAGE_S = 700.0, 200.0
"""A downlink outage seven minutes into the shortened calibration 1, for 200 s: the link watch
pauses the pattern, the commands of point 4 fall due inside it, and the recovery re-establishes
the backlash state before the pattern resumes (the offline side: test_campaign.py)."""


def test_a_downlink_outage_in_sim_time_flies_the_same_in_the_graph_and_offline(tmp_path: Path) -> None:
    from hga_pointing.constants import SECONDS_PER_DAY
    from hga_pointing.estimation.campaign import run_offline
    from hga_pointing.sequencing.actions import SequencerConfig
    from hga_pointing.sim.world import WorldConfig

    start_s = WorldConfig.load(seed=3).schedule.calibrations[0].time_from_launch_s + OUTAGE_AFTER_S
    faults = tmp_path / "faults.yaml"
    faults.write_text(f"downlink_outages:\n  - {{start_days_from_launch: {start_s / SECONDS_PER_DAY!r}, "
                      f"duration_s: {OUTAGE_S}}}\n")
    # One calibration is enough for the outage (the later --max-calibrations wins).
    graph = _campaign(tmp_path, "--faults", str(faults), "--max-calibrations", "1")
    world = WorldConfig.load(seed=3, faults=faults)
    offline = run_offline(world, SequencerConfig(shortened_points=6, shortened_dwell_s=150.0), max_calibrations=1)
    _assert_the_offline_answer(graph, offline.calibrations, [1])
    # The outage did what it is there for: the pattern points it overlapped are degraded, and the
    # resumed pattern measured after them (offline, which the graph equals, says which points took samples).
    degraded = graph["calibrations"][0]["degraded_points"]
    assert degraded and max(int(p) for p in offline.calibrations[0]["samples_per_point"]) > max(degraded)


def test_a_prior_the_data_contradict_is_said_on_diagnostics_and_solved_as_offline(tmp_path: Path) -> None:
    """z11 10 dB above the link prediction at calibration 1 (10 sigma of its prior): the level
    screens of the prior would reject every sample near the boresight.  The graph says so (a WARN
    in the calibration node's log and on /diagnostics, recorded in the bag; the verdict in the
    estimate message) and solves the pass from a wider prior, exactly as offline."""
    from mcap_ros2.reader import read_ros2_messages

    from hga_pointing.bag.format import split_files
    from hga_pointing.bag.passes import load_index
    from hga_pointing.estimation.campaign import run_offline
    from hga_pointing.sequencing.actions import SequencerConfig
    from hga_pointing.sim.world import WorldConfig

    truth = tmp_path / "truth.yaml"
    truth.write_text("z11_offset_dbm: {1: 10.0}\n")
    graph = _campaign(tmp_path, "--truth", str(truth), "--max-calibrations", "1", record=True)
    offline = run_offline(WorldConfig.load(seed=3, truth=truth),
                          SequencerConfig(shortened_points=6, shortened_dwell_s=150.0), max_calibrations=1)
    _assert_the_offline_answer(graph, offline.calibrations, [1])
    verdict = graph["calibrations"][0]["contradiction"]
    assert verdict["contradicted"] is True and verdict["inflation"] > 1.0
    assert any("above the prior's boresight level" in r for r in verdict["reasons"])
    assert graph["calibrations"][0]["boresight_error_deg"] < 0.1
    campaign_dir = tmp_path / "short"
    assert "calibration 1: data contradict the prior" in (campaign_dir / "calibration.log").read_text()
    warned = []
    for entry in load_index(campaign_dir).segments:
        for split in split_files(campaign_dir / entry.name):
            for message in read_ros2_messages(str(split), topics=["/diagnostics"]):
                for status in message.ros_msg.status:
                    values = {kv.key: kv.value for kv in status.values}
                    if status.name == "/calibration" and values.get("prior_contradicted") == "calibration 1":
                        warned.append((status.level, values["prior_check"]))
    assert warned, "no /diagnostics status of the calibration node says the prior was contradicted"
    assert all(level in (b"\x01", 1) for level, _ in warned)  # DiagnosticStatus.WARN
    assert warned[0][1] == verdict["summary"]


def test_an_earth_off_the_main_lobe_is_searched_for_on_the_graph_as_offline(tmp_path: Path) -> None:
    """A truth along the memo's late estimates that misses the Earth by 2.5 deg at calibration 1:
    the box at the expected direction would see no main lobe.  The graph judges the set-up point,
    searches (status phase ACQUIRING, a WARN on /diagnostics, the probes in the log), re-centres
    and flies the pattern there, and its answer is the offline campaign's to the last bit."""
    from mcap_ros2.reader import read_ros2_messages

    from hga_pointing.bag.format import split_files
    from hga_pointing.bag.passes import load_index
    from hga_pointing.estimation.campaign import run_offline
    from hga_pointing.sequencing.actions import Phase, SequencerConfig
    from hga_pointing.sim.world import WorldConfig

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
    from far_truth import memo_direction_truth, write_truth_yaml

    truth = write_truth_yaml(memo_direction_truth(WorldConfig.load(seed=3), 2.5), tmp_path / "truth.yaml")
    graph = _campaign(tmp_path, "--truth", str(truth), "--max-calibrations", "1", record=True)
    offline = run_offline(WorldConfig.load(seed=3, truth=truth),
                          SequencerConfig(shortened_points=6, shortened_dwell_s=150.0), max_calibrations=1)
    searched = offline.calibrations[0]["acquisition"]
    assert searched is not None and searched["found"] and len(searched["probes"]) > 5
    _assert_the_offline_answer(graph, offline.calibrations, [1])
    assert graph["calibrations"][0]["boresight_error_deg"] < 0.1
    log = (tmp_path / "short" / "calibration.log").read_text()
    assert "no main lobe at the expected direction" in log and "Earth acquired after" in log
    phases, diagnostics = [], []
    campaign_dir = tmp_path / "short"
    for entry in load_index(campaign_dir).segments:
        for split in split_files(campaign_dir / entry.name):
            for message in read_ros2_messages(str(split), topics=["/diagnostics", topics.STATUS.name]):
                msg = message.ros_msg
                if message.channel.topic == topics.STATUS.name:
                    phases.append((msg.phase, msg.message))
                    continue
                for status in msg.status:
                    values = {kv.key: kv.value for kv in status.values}
                    if status.name == "/calibration" and "acquisition" in values:
                        diagnostics.append((status.level, values["acquisition"]))
    searching = [text for phase, text in phases if phase == int(Phase.ACQUIRING)]
    assert searching and any(text.startswith("acquisition: probe") for text in searching)
    assert any(value == "searching" and level in (b"\x01", 1) for level, value in diagnostics)  # WARN
    assert any(value == "found" for _, value in diagnostics)
    # The recorded pass reduces to the live answer: the reduction needs no record of the search.
    reduced_json = tmp_path / "reduced.json"
    proc = subprocess.run([str(EXE_DIR / "hga-reduce"), str(campaign_dir), "--json", str(reduced_json), "--check"],
                          capture_output=True, text=True, timeout=300, env=dict(os.environ))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (reduced,) = json.loads(reduced_json.read_text())["calibrations"]
    assert reduced["samples_used"] == reduced["recorded_samples_used"] == graph["calibrations"][0]["samples_used"]
    assert reduced["max_relative_difference"] <= EXACT_RTOL


WALL_KEYS = {"wall_time_s", "real_time_factor", "wall_breakdown_s", "clock_running_real_time_factor",
             "speedup_requested", "bag", "stdout", "node_exit_codes", "sim_time_s"}
"""Fields of the wall clock or of the run's place (``sim_time_s`` is the orchestrator's reckoning
from the status messages it happened to receive, a follower's measurement)."""


def test_two_lockstep_runs_give_identical_campaign_json(graph_campaign: dict, capped_campaign: dict) -> None:
    def strip(payload: dict) -> dict:
        return {k: v for k, v in payload.items() if k not in WALL_KEYS}

    assert json.dumps(strip(graph_campaign), sort_keys=True) == json.dumps(strip(capped_campaign), sort_keys=True)
