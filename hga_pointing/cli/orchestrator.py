"""The node-graph campaign: every node its own OS process, as a launch file would.

:func:`graph_processes` is the single description of the processes and
their parameters (the orchestrator starts it, and writes it beside the bags
as ``launch.py``, a ROS 2 Python launch file for normal installs).
The orchestrator watches the graph like any monitor would (status, estimate,
correction and diagnostics topics), prints progress, and at the end scores
the final estimates against the truth it configured, printing the same
summary and writing the same JSON as ``hga-campaign --offline``.

A campaign is only called done when it measured something: every node it
started reached its running state and published each of its outputs
(:func:`node_problems`), and every calibration used samples
(:func:`~hga_pointing.estimation.summary.unmeasured_calibrations`).
Otherwise it exits with :data:`~hga_pointing.cli.campaign_options.EXIT_NOT_MEASURED`,
one line per problem.  About 680 lines for the launcher's one job: start the
graph, watch it (:class:`GraphWatcher`) and stop it.
"""

from __future__ import annotations

import importlib.util
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hga_pointing import topics
from hga_pointing.errors import ConfigError, HgaError
from hga_pointing.estimation.campaign import calibration_report, finish_reports
from hga_pointing.estimation.contradiction import verdict_from
from hga_pointing.estimation.pass_types import BacklashEstimate, PassResult
from hga_pointing.estimation.summary import summary_lines, unmeasured_calibrations
from hga_pointing.records import stamp_s
from hga_pointing.ros_env import PARENT_PID_VAR, ensure_loopback_dds, native_stacks
from hga_pointing.sequencing.actions import CalibrationPlan, SequencerConfig
from hga_pointing.sim.clock import ElapsedSimTime, campaign_end_days, campaign_start_days
from hga_pointing.sim.world import Navigation, TruthSignal, WorldConfig

NODE_EXECUTABLES = ("mission_clock", "navigation", "attitude_control", "aps_emulator", "dss14_agc", "calibration")
"""The graph's nodes, in the order the orchestrator starts them (any order works)."""


@dataclass(frozen=True)
class Process:
    """One process of the graph: executable name and its ROS parameters."""

    executable: str
    parameters: dict[str, Any] = field(default_factory=dict)


def exe_dir() -> Path:
    """Where the installed executables are (``ros2 run`` looks there too)."""
    try:
        from ament_index_python.packages import get_package_prefix

        return Path(get_package_prefix("hga_pointing")) / "lib" / "hga_pointing"
    except Exception:  # noqa: BLE001
        return Path(__file__).resolve().parents[2] / "install" / "hga_pointing" / "lib" / "hga_pointing"


def graph_processes(args: Any, world: WorldConfig, out_dir: Path, record: bool = True) -> list[Process]:
    """The processes of a campaign and their parameters (the one description)."""
    common = {"seed": int(args.seed)}
    for key, value in (("truth_file", args.truth), ("schedule_file", args.schedule), ("prior_file", args.prior),
                       ("models_file", args.models), ("mission_file", args.mission),
                       ("faults_file", getattr(args, "faults", None))):
        if value:
            common[key] = str(Path(value).resolve())
    seq = SequencerConfig()
    start_days = campaign_start_days(world.schedule.calibrations[0].time_from_launch_s, seq.lead_s)
    end_days = campaign_end_days(world.schedule.calibrations[-1].day_from_launch)
    lockstep = not getattr(args, "free_running", False)
    if not lockstep and float(args.speedup) <= 0.0:
        raise ConfigError(f"--free-running needs --speedup > 0 (sim seconds per wall second), got {args.speedup}")
    participant = {**common, "lockstep": lockstep}
    processes = [
        Process("mission_clock", {"start_days_from_launch": start_days, "end_days_from_launch": end_days,
                                  "speedup": float(args.speedup), "step_s": 1.0, "lockstep": lockstep}),
        Process("navigation", dict(participant)),
        Process("attitude_control", dict(participant)),
        Process("aps_emulator", dict(participant)),
        Process("dss14_agc", dict(participant)),
        Process("calibration", {**participant, "short_points": int(args.short or 0),
                                "short_dwell_s": float(args.short_dwell),
                                "max_calibrations": int(args.max_calibrations or 0),
                                "state_file": str(out_dir / "calibration_state.json"), "resume": False}),
    ]
    if record:
        # The lockstep handshake is the clock's business, not the campaign's data (/clock has the time).
        processes.insert(0, Process("recorder", {"output_dir": str(Path(args.bags).resolve()),
                                                 "campaign": out_dir.name, "exclude": "/lockstep/*"}))
    # Every node hears the first step: the clock holds until each participant has answered it
    # (lockstep) or it has matched every node's /clock subscription (free-running).
    processes[[p.executable for p in processes].index("mission_clock")].parameters["wait_for_nodes"] = ",".join(
        p.executable for p in processes if p.executable != "mission_clock"
        and (not lockstep or p.executable != "recorder"))
    by_name = {p.executable: p for p in processes}
    for node, name, value in (parse_node_param(text) for text in getattr(args, "node_param", None) or ()):
        if node not in by_name:
            raise ConfigError(f"--node-param {node}:{name}: no node {node!r} in this campaign "
                              f"(nodes: {', '.join(by_name)})")
        by_name[node].parameters[name] = value
    return processes


def parse_node_param(text: str) -> tuple[str, str, Any]:
    """``NODE:NAME:=VALUE`` -> (node, parameter, value parsed as YAML, as ``ros2 run -p`` does)."""
    target, sep, raw = text.partition(":=")
    node, colon, name = target.partition(":")
    if not (sep and colon and node and name):
        raise ConfigError(f"--node-param {text!r}: expected NODE:NAME:=VALUE, e.g. attitude_control:period_s:=2.0")
    try:
        return node, name, yaml.safe_load(raw)
    except yaml.YAMLError as exc:
        raise ConfigError(f"--node-param {text!r}: VALUE is not YAML: {exc}") from None


def write_params(processes: list[Process], path: Path) -> None:
    """One --params-file with a section per node."""
    doc = {p.executable: {"ros__parameters": p.parameters} for p in processes}
    path.write_text(yaml.safe_dump(doc, sort_keys=False))


def launch_file_text(processes: list[Process], params_name: str) -> str:
    """A ROS 2 Python launch file for the same processes (for normal installs).

    It finds its parameter file, ``params_name``, beside itself, so the
    campaign directory can be moved or shipped.
    """
    lines = ["import os", "", "from launch import LaunchDescription", "from launch_ros.actions import Node", "",
             f"PARAMS = os.path.join(os.path.dirname(os.path.abspath(__file__)), {params_name!r})", "",
             "", "def generate_launch_description():", "    return LaunchDescription(["]
    for p in processes:
        lines.append(f"        Node(package='hga_pointing', executable='{p.executable}', name='{p.executable}',"
                     f" parameters=[PARAMS], output='screen'),")
    lines += ["    ])", ""]
    return "\n".join(lines)


LAUNCH_ARGUMENTS: tuple[tuple[str, str, str], ...] = (
    ("speedup", "0.0", "sim seconds per wall second: at most (lockstep; 0 = as fast as the graph runs) or exactly "
                       "(lockstep:=false)"),
    ("lockstep", "true", "lockstep time (false: sim time against the wall clock at speedup)"),
    ("seed", "0", "campaign seed"),
    ("truth", "", "truth YAML ('' = the shipped config/truth.yaml)"),
    ("schedule", "", "schedule YAML ('' = the shipped config/schedule.yaml)"),
    ("faults", "", "faults injected in sim time ('' = the shipped config/faults.yaml: none)"),
    ("bags", "bags", "directory the campaign's bag directory goes in"),
    ("name", "campaign", "campaign (bag directory) name"),
    ("max_calibrations", "0", "stop after this many calibrations (0 = the whole schedule)"),
)
"""The arguments of the installed ``campaign.launch.py``: (name, default, description)."""


def launch_processes(values: dict[str, str]) -> list[Process]:
    """The processes ``ros2 launch hga_pointing campaign.launch.py`` starts, from its launch arguments.

    The arguments are read as the hga-campaign options of the same names, and
    the processes come from :func:`graph_processes`, so a launch and an
    hga-campaign run with the same options start the same graph.

    Raises:
        ConfigError: for a value hga-campaign would refuse.
    """
    from hga_pointing.cli.campaign_options import build_parser, load_world

    argv = ["--seed", values["seed"], "--speedup", values["speedup"], "--bags", values["bags"],
            "--name", values["name"]]
    for key in ("truth", "schedule", "faults"):
        if values.get(key):
            argv += [f"--{key}", values[key]]
    if int(values.get("max_calibrations") or 0) > 0:
        argv += ["--max-calibrations", values["max_calibrations"]]
    if str(values.get("lockstep", "true")).lower() in ("false", "0", "no"):
        argv.append("--free-running")
    try:
        args = build_parser().parse_args(argv)
    except SystemExit:
        raise ConfigError(f"campaign.launch.py: arguments {values} are not valid hga-campaign options") from None
    out_dir = Path(args.bags).resolve() / args.name
    out_dir.mkdir(parents=True, exist_ok=True)
    return graph_processes(args, load_world(args), out_dir)


STARTUP_TIMEOUT_S = 120.0
"""Wall seconds the nodes get to come up and match each other before the clock starts."""
RUNNING_TIMEOUT_S = 60.0
"""Wall seconds after the clock starts within which every node must report that it runs."""
FINAL_DIAGNOSTICS_WAIT_S = 5.0
"""Wall seconds the orchestrator waits, after the last final estimate, for every node's
diagnostics (1 Hz wall) to report the counts of the whole campaign."""


class GraphError(HgaError):
    """The graph did not run as a campaign needs (a node exited, never ran, or timed out)."""


def required_outputs(node: str) -> tuple[str, ...]:
    """The topics ``node`` publishes in every campaign that finishes a calibration (topics.py)."""
    return tuple(t.name for t in topics.TOPICS if t.publisher == node and t.every_campaign)


@dataclass
class NodeHealth:
    """The latest /diagnostics status of one node, as the orchestrator saw it."""

    message: str
    values: dict[str, str]
    received_wall_s: float

    @property
    def running(self) -> bool:
        return self.values.get("running") == "true"

    def published(self, topic: str) -> int:
        return int(self.values.get(f"{topic}.published", "0"))

    def matched_subscribers(self, topic: str) -> int | None:
        """How many subscriptions this node's publisher of ``topic`` has matched, from its own
        rmw "matched" event (None: the node does not report that topic)."""
        value = self.values.get(f"{topic}.subscribers")
        return None if value is None else int(value)


def node_problems(started: list[str], health: dict[str, NodeHealth]) -> list[str]:
    """Why the nodes of a campaign that ran to its end did not make it a result; empty when they did.

    One line per problem, naming the node and what was missing: no report on
    /diagnostics, no running state reached, an output never published.
    """
    problems = []
    for node in started:
        seen = health.get(node)
        if seen is None:
            problems.append(f"{node}: no /diagnostics received: the node never came up")
            continue
        if not seen.running:
            problems.append(f"{node}: never reached its running state (last status: {seen.message!r})")
            continue
        for topic in required_outputs(node):
            if seen.published(topic) == 0:
                problems.append(f"{node}: published nothing on {topic}")
    return problems


def log_tail(path: Path, lines: int = 1) -> list[str]:
    """The last ``lines`` non-empty lines of a node's log (none if there are none)."""
    try:
        kept = [line.rstrip() for line in path.read_text(errors="replace").splitlines() if line.strip()]
    except OSError:
        return []
    return kept[-lines:]


def last_log_line(path: Path) -> str:
    """The last non-empty line of a node's log ("" if there is none)."""
    tail = log_tail(path)
    return tail[0].strip() if tail else ""


STOP_LOG_LINES = 25
"""Lines of its log shown for a node that did not stop cleanly (a crash's traceback fits)."""


class GraphWatcher:
    """An rclpy node that follows the campaign through the public topics."""

    def __init__(self, expected: int | None = None, executor: str = "auto") -> None:
        import rclpy

        from hga_msgs.msg import AcquisitionSearch, CalibrationEstimate, CalibrationStatus, PointingCorrection
        from hga_pointing import topics
        from hga_pointing.monitoring.live_line import phase_names
        from hga_pointing.nodes.common import qos_profile
        from hga_pointing.nodes.process import make_executor

        self.stop_signal = 0
        """The stop signal received (0: none); acted on by :meth:`spin`."""
        self.node = rclpy.create_node("campaign_orchestrator")
        self.status = None
        self.finals: dict[int, Any] = {}
        self.starts: dict[int, float] = {}
        self.corrections: dict[int, Any] = {}
        self.acquisitions: dict[int, Any] = {}
        """Calibration number -> its Earth acquisition search (AcquisitionResult), for the calibrations that
        searched."""
        self.final_wall_s: dict[int, float] = {}
        """time.perf_counter() at which each calibration's final estimate arrived."""
        self.lines: list[str] = []
        self.expected = expected
        """Calibrations this campaign flies (the progress says "i of expected")."""
        self.wall0 = time.perf_counter()
        """Wall time the progress counts from (the orchestrator resets it when the clock starts)."""
        self.health: dict[str, NodeHealth] = {}
        """The latest /diagnostics status of each node, by node name."""
        self._last_key: tuple | None = None
        self._phase_names = {number: name.lower() for number, name in phase_names(CalibrationStatus).items()}
        self._elapsed = ElapsedSimTime(max_step_s=SequencerConfig().shortest_jump_s)
        self.node.create_subscription(CalibrationStatus, topics.STATUS.name, self._on_status,
                                      qos_profile(topics.STATUS.qos))
        self.node.create_subscription(CalibrationEstimate, topics.ESTIMATE.name, self._on_estimate,
                                      qos_profile(topics.ESTIMATE.qos))
        self.node.create_subscription(PointingCorrection, topics.CORRECTION.name, self._on_correction,
                                      qos_profile(topics.CORRECTION.qos))
        self.node.create_subscription(AcquisitionSearch, topics.ACQUISITION.name, self._on_acquisition,
                                      qos_profile(topics.ACQUISITION.qos))
        from diagnostic_msgs.msg import DiagnosticArray

        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS.name, self._on_diagnostics,
                                      qos_profile(topics.DIAGNOSTICS.qos))
        # One executor for the watcher's life (rclpy.spin_once(node) adds the node to the global
        # executor and removes it again at every call).  Its callbacks take the message alone and
        # it has no timer, so ``auto`` is the EventsExecutor (make_executor).
        self.executor = make_executor("events" if executor == "auto" else executor)
        self.executor.add_node(self.node)

    def _on_diagnostics(self, msg: Any) -> None:
        now = time.monotonic()
        for status in msg.status:
            self.health[status.name.lstrip("/")] = NodeHealth(str(status.message),
                                                              {kv.key: kv.value for kv in status.values}, now)

    def not_running(self, nodes: list[str]) -> list[str]:
        """The nodes of ``nodes`` that have not reported that they run, with their last status."""
        lines = []
        for node in nodes:
            seen = self.health.get(node)
            if seen is None:
                lines.append(f"{node} (no /diagnostics yet)")
            elif not seen.running:
                lines.append(f"{node} ({seen.message!r})")
        return lines

    def wait_for_diagnostics_after(self, nodes: list[str], wall_s: float, timeout_s: float) -> None:
        """Spin until every node of ``nodes`` has reported on /diagnostics after ``wall_s`` (monotonic)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if all(n in self.health and self.health[n].received_wall_s > wall_s for n in nodes):
                return
            self.spin(0.1)

    def _on_status(self, msg: Any) -> None:
        stamp = stamp_s(msg.header)
        self._elapsed.observe(stamp)  # the jumps over the cruise do not count
        self.status = msg
        key = (msg.calibration_number, msg.phase, msg.point_index)
        if key != self._last_key and msg.calibration_number > 0:  # 0: between or after the calibrations
            self._last_key = key
            phase = self._phase_names.get(msg.phase, str(msg.phase))
            point = f" point {msg.point_index}/{msg.points_total}" if msg.phase == 3 else ""
            total = min(self.expected or msg.calibrations_total, msg.calibrations_total)
            # Once done the pass is closed: its count is in the final estimate's line.
            accepted = "" if msg.phase == 5 else f", samples accepted {msg.samples_accepted}"
            self.lines.append(f"calibration {msg.calibration_number} ({msg.calibration_index} of {total}) "
                              f"{phase}{point}{accepted}  [{self._clock_text()}]")

    def _on_estimate(self, msg: Any) -> None:
        stamp = stamp_s(msg.header)
        if msg.samples_used == 0 and not msg.final:
            self.starts.setdefault(msg.calibration_number, stamp)
        if msg.final:
            self.finals[msg.calibration_number] = msg
            self.final_wall_s.setdefault(msg.calibration_number, time.perf_counter())
            self.lines.append(f"calibration {msg.calibration_number} final estimate: {msg.samples_used} samples "
                              f"used, {msg.samples_rejected} rejected  [{self._clock_text()}]")
        elif msg.samples_used:
            z = msg.value
            self.lines.append(f"  live estimate: {msg.samples_used} samples, z7 {z.z1_to_z9_rad[6] * 1e3:+.2f} "
                              f"+/- {msg.sigma.z1_to_z9_rad[6] * 1e3:.2f} mrad, z9 {z.z1_to_z9_rad[8] * 1e3:+.2f}"
                              f" +/- {msg.sigma.z1_to_z9_rad[8] * 1e3:.2f} mrad, z11 {z.z11_dbm:.2f} dBm")

    def _clock_text(self) -> str:
        """Wall time since the clock started, and an estimate of what is left (after one calibration)."""
        elapsed = time.perf_counter() - self.wall0
        done = len(self.finals)
        text = f"{elapsed:.0f} s wall"
        if self.expected and 0 < done < self.expected:
            text += f", about {elapsed / done * (self.expected - done):.0f} s to go"
        return text

    @property
    def sim_elapsed_s(self) -> float:
        """Stepped sim time seen on the status stream, the jumps over the cruise left out, s."""
        return self._elapsed.elapsed_s

    def _on_correction(self, msg: Any) -> None:
        self.corrections[msg.calibration_number] = msg

    def _on_acquisition(self, msg: Any) -> None:
        from hga_pointing.sequencing.acquisition import result_from

        result = result_from(msg)
        self.acquisitions[result.calibration_number] = result
        self.lines.append(result.summary())

    def spin(self, seconds: float) -> None:
        """Spin for ``seconds``; KeyboardInterrupt between two spins once a stop signal came.

        A stop signal only sets :attr:`stop_signal` (:meth:`request_stop`): an exception raised
        by a Python signal handler lands wherever the main thread is, which inside rclpy's
        message conversion becomes a pybind11 RuntimeError ("Unable to convert call argument")
        instead of a clean stop.
        """
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            if self.stop_signal:
                raise KeyboardInterrupt
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, deadline - time.monotonic())))
        if self.stop_signal:
            raise KeyboardInterrupt

    def close(self) -> None:
        """Stop the executor, then destroy the node (its handles are free by then)."""
        try:
            self.executor.shutdown(timeout_sec=5.0)
        except Exception:  # noqa: BLE001 - a context already shut down: nothing is held
            pass
        self.node.destroy_node()

    def request_stop(self, signum: int, _frame: object = None) -> None:
        """The handler of SIGINT, SIGTERM and SIGHUP: the same clean stop as Ctrl-C, at the next spin."""
        self.stop_signal = signum

    def drain_lines(self) -> list[str]:
        lines, self.lines = self.lines, []
        return lines

    def missing_matches(self, required: dict[str, tuple[str, ...]], publishers: frozenset[str]) -> list[str]:
        """``node -> topics`` it must subscribe to: the pairs not matched yet.

        A subscription in the ROS graph is not yet a match: DDS matches each writer with each
        reader on its own, and a volatile writer sends nothing to a reader it has not matched.
        Under load that takes seconds, and the first step's messages were then lost to the
        station (it started its averages late, and the campaign was no longer the offline
        one).  So each publisher node of ``publishers`` (the nodes of the campaign) must also
        report, on /diagnostics, that its writer of the topic has matched at least as many
        subscriptions as there are required readers.
        """
        missing = []
        readers: dict[str, int] = {}
        for node, names in required.items():
            for topic in names:
                subscribers = {info.node_name for info in self.node.get_subscriptions_info_by_topic(topic)}
                if node not in subscribers:
                    missing.append(f"{node} <- {topic}")
                readers[topic] = readers.get(topic, 0) + 1
        for topic, wanted in sorted(readers.items()):
            for info in self.node.get_publishers_info_by_topic(topic):
                if info.node_name not in publishers:
                    continue
                seen = self.health.get(info.node_name)
                matched = None if seen is None else seen.matched_subscribers(topic)
                if seen is None or (matched is not None and matched < wanted):
                    missing.append(f"{info.node_name}'s writer of {topic} ({0 if matched is None else matched} "
                                   f"of {wanted} readers matched)")
        return sorted(set(missing))

    def wait_for_matches(self, required: dict[str, tuple[str, ...]], publishers: frozenset[str], timeout_s: float,
                         alive: Any = None) -> None:
        """Spin until every node in ``required`` subscribes to its topics (the
        recorder finds topics by periodic discovery) and the writers of
        ``publishers`` have matched those readers (:meth:`missing_matches`), so
        that nothing stamped after the clock starts is missed; GraphError naming
        the rest on timeout."""
        deadline = time.monotonic() + timeout_s
        while True:
            missing = self.missing_matches(required, publishers)
            if not missing:
                return
            if alive is not None:
                alive()
            if time.monotonic() > deadline:
                raise GraphError(f"the graph did not come up within {timeout_s:.0f} s: not yet matched: "
                                   + ", ".join(missing))
            self.spin(0.2)


def required_subscriptions(processes: list[Process]) -> dict[str, tuple[str, ...]]:
    """Who must have matched which topic before the clock starts (every topic
    a node of this campaign publishes at start-up, /clock aside)."""
    from hga_pointing import topics

    started = {p.executable for p in processes}
    required: dict[str, tuple[str, ...]] = {
        "calibration": (topics.NAVIGATION.name, topics.ATTITUDE_TELEMETRY.name, topics.GIMBAL_TELEMETRY.name,
                        topics.AGC_X.name),
        "dss14_agc": (topics.ATTITUDE_TRUTH.name, topics.GIMBAL_TRUTH.name),
    }
    if "recorder" in started:
        required["recorder"] = tuple(t.name for t in topics.TOPICS
                                     if t is not topics.CLOCK and t.publisher in started | {"every node"})
    return {node: names for node, names in required.items() if node in started}


def _vector(params: Any) -> np.ndarray:
    return np.array([*params.z1_to_z9_rad, params.z10_per_rad, params.z11_dbm], dtype=float)


def result_from_message(world: WorldConfig, msg: Any, start_s: float) -> PassResult:
    """A PassResult rebuilt from a final CalibrationEstimate message."""
    cal = world.schedule.calibration(int(msg.calibration_number))
    plan = CalibrationPlan(number=cal.number, index=world.schedule.numbers.index(cal.number) + 1,
                           total=len(world.schedule.calibrations), day_from_launch=cal.day_from_launch,
                           solution=cal.solution, pattern=cal.pattern.value, start_time_s=start_s,
                           expected_boom_rad=math.nan, expected_dish_rad=math.nan, compensated=True,
                           half_size_rad=cal.half_size_rad)
    gap = (float(msg.external_backlash_boom_rad), float(msg.external_backlash_dish_rad))
    gap_sigma = (float(msg.external_backlash_boom_sigma_rad), float(msg.external_backlash_dish_sigma_rad))
    backlash = {}
    if cal.pattern.value == "revised_backlash":
        backlash = {"boom": BacklashEstimate("boom", gap[0], gap_sigma[0], 0),
                    "dish": BacklashEstimate("dish", gap[1], gap_sigma[1], 0)}
    # The gap the ground compensates with from now on (the scoring commands
    # the antenna with it, as the sequencer does).
    return PassResult(plan=plan, mean=_vector(msg.value), cov=np.array(msg.covariance, dtype=float).reshape(11, 11),
                      samples_used=int(msg.samples_used), samples_rejected=int(msg.samples_rejected), rejections={},
                      mean_nis=float(msg.mean_nis), last_innovation_db=float(msg.last_innovation_db),
                      backlash=backlash, degraded_points=tuple(int(p) for p in msg.degraded_points),
                      converged=True, samples_per_point={},
                      gap_rad=gap, gap_sigma_rad=gap_sigma,
                      prior_cov=np.array(msg.prior_covariance, dtype=float).reshape(11, 11),
                      contradiction=verdict_from(getattr(msg, "prior_check", None)))


def run_graph_campaign(args: Any) -> int:
    """Start the graph, follow it, score it; 0 on success."""
    import rclpy

    from hga_pointing.cli.campaign_options import EXIT_NOT_MEASURED, load_world, write_json

    ensure_loopback_dds()
    world = load_world(args)
    name = args.name or time.strftime("campaign_%Y%m%dT%H%M%S")
    out_dir = Path(args.bags).resolve() / name
    out_dir.mkdir(parents=True, exist_ok=True)
    processes = graph_processes(args, world, out_dir, record=not getattr(args, "no_record", False)
                                and importlib.util.find_spec("hga_pointing.nodes.recorder") is not None)
    params_path = out_dir / "params.yaml"
    write_params(processes, params_path)
    (out_dir / "launch.py").write_text(launch_file_text(processes, params_path.name))
    expected = len(world.schedule.calibrations) if not args.max_calibrations else min(
        args.max_calibrations, len(world.schedule.calibrations))
    lockstep = not getattr(args, "free_running", False)
    pace = (("lockstep, " + (f"at most x{args.speedup:g}" if args.speedup > 0 else "as fast as the graph runs"))
            if lockstep else f"free-running x{args.speedup:g}")
    print(f"campaign {name}: {expected} calibration(s), seed {args.seed}, {pace}; "
          f"bags and logs in {out_dir}", flush=True)
    env = dict(os.environ)
    env[PARENT_PID_VAR] = str(os.getpid())  # every node ends with us, even if we are SIGKILLed
    procs: dict[str, subprocess.Popen] = {}
    logs = []
    from rclpy.signals import SignalHandlerOptions

    # Our own handlers (below) stop the campaign between two spins; rclpy's would raise inside it.
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    watcher = GraphWatcher(expected, getattr(args, "executor", "auto"))
    wall0 = time.perf_counter()
    clock_started = finished = math.nan
    interrupted = False
    def start(p: Process) -> None:
        log = open(out_dir / f"{p.executable}.log", "w")  # noqa: SIM115 - closed below
        logs.append(log)
        procs[p.executable] = subprocess.Popen(
            [str(exe_dir() / p.executable), "--executor", getattr(args, "executor", "auto"),
             "--ros-args", "--params-file", str(params_path)],
            stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True)

    def alive() -> None:
        dead = [n for n, p in procs.items() if p.poll() is not None]
        if dead:
            raise GraphError("; ".join(
                f"{n} exited early with status {procs[n].returncode}: "
                f"{last_log_line(out_dir / f'{n}.log') or 'nothing logged'}" for n in dead)
                + f" (logs in {out_dir})")

    previous = {sig: signal.signal(sig, watcher.request_stop) for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    try:
        # Every node but the clock first; the clock once the recorder and the
        # ground have matched every publisher, so that the bag and the live
        # node get every message stamped from the first tick.
        for p in processes:
            if p.executable != "mission_clock":
                start(p)
        watcher.wait_for_matches(required_subscriptions(processes), frozenset(p.executable for p in processes),
                                 STARTUP_TIMEOUT_S, alive)
        for p in processes:
            if p.executable == "mission_clock":
                start(p)
        clock_started = watcher.wall0 = time.perf_counter()
        timeout_s = float(getattr(args, "timeout_s", 0) or 3600.0)
        all_running = False
        held_for = ""
        while len(watcher.finals) < expected:
            watcher.spin(0.5)
            clock = watcher.health.get("mission_clock")
            # The clock's WARN of a lockstep wait names the nodes it waits for (its diagnostics).
            holding = (clock.values.get("waiting_for", "")
                       if clock and clock.message.startswith("lockstep: waiting") else "")
            if not args.quiet:
                for line in watcher.drain_lines():
                    print(line, flush=True)
                if holding and holding != held_for:
                    print(f"  clock holds: {clock.message}", flush=True)
            held_for = holding
            alive()
            if not all_running:
                waiting = watcher.not_running(list(procs))
                all_running = not waiting
                if waiting and time.perf_counter() - clock_started > RUNNING_TIMEOUT_S:
                    raise GraphError(f"never reached the running state within {RUNNING_TIMEOUT_S:.0f} s of the "
                                     f"clock starting: {', '.join(waiting)} (logs in {out_dir})")
            if time.perf_counter() - wall0 > timeout_s:
                raise GraphError(f"campaign did not finish within {timeout_s:.0f} s wall time")
        finished = time.perf_counter()
        # The counts of the whole campaign: every node's diagnostics from after the last final.
        watcher.wait_for_diagnostics_after(list(procs), time.monotonic(), FINAL_DIAGNOSTICS_WAIT_S)
    except KeyboardInterrupt:
        interrupted = True
        print("hga-campaign: interrupted, stopping every node", file=sys.stderr)
    finally:
        wall = time.perf_counter() - wall0
        codes = stop_all(procs, stacks_dir=out_dir)
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        for log in logs:
            log.close()
        watcher.close()
        rclpy.try_shutdown()
    if interrupted:
        return 130
    bad = {n: c for n, c in codes.items() if c not in (0, -signal.SIGINT)}
    navigation = Navigation(world)
    truth_signal = TruthSignal(world)
    results, reports = [], []
    for number in world.schedule.numbers:
        msg = watcher.finals.get(number)
        if msg is None:
            continue
        start = watcher.starts.get(number, world.schedule.calibration(number).time_from_launch_s)
        result = result_from_message(world, msg, start)
        results.append(result)
        reports.append(calibration_report(world, truth_signal, result, navigation.record(start),
                                          watcher.acquisitions.get(number)))
    summary = finish_reports(world, truth_signal, navigation, reports, results)
    problems = node_problems(list(procs), watcher.health) + unmeasured_calibrations(reports)
    sim_s = watcher.sim_elapsed_s
    running_s = finished - clock_started
    payload = {"mode": "graph", "seed": world.seed, "calibrations": reports, "summary": summary,
               "wall_time_s": wall, "sim_time_s": sim_s, "real_time_factor": sim_s / wall if wall > 0 else math.nan,
               "wall_breakdown_s": {
                   "startup": clock_started - wall0, "clock_running": running_s,
                   "stopping": wall - (finished - wall0) if math.isfinite(finished) else math.nan,
                   "final_estimate_after_clock_start": {
                       str(n): t - clock_started for n, t in sorted(watcher.final_wall_s.items())}},
               "clock_running_real_time_factor": sim_s / running_s if running_s > 0 else math.nan,
               "speedup_requested": float(args.speedup), "lockstep": lockstep,
               "sources": world.sources, "bag": str(out_dir), "node_exit_codes": codes, "problems": problems}
    for line in summary_lines(payload):
        print(line)
    print(f"graph campaign: {sim_s:.0f} s of calibration sim time in {wall:.1f} s wall "
          f"(real-time factor {payload['real_time_factor']:.0f}; start-up {clock_started - wall0:.1f} s, "
          f"{running_s:.1f} s with the clock running at x{payload['clock_running_real_time_factor']:.0f} "
          f"{'; ' + pace})")
    if args.json:
        write_json(args.json, payload)
        print(f"wrote {args.json}")
    write_json(out_dir / "campaign.json", payload)
    for problem in problems:
        print(f"hga-campaign: not a result: {problem}", file=sys.stderr)
    if bad:
        print(f"hga-campaign: node(s) did not stop cleanly: {bad}", file=sys.stderr)
        for name in bad:
            log_path = out_dir / f"{name}.log"
            print(f"hga-campaign: the end of {log_path}:", file=sys.stderr)
            for line in log_tail(log_path, STOP_LOG_LINES):
                print(f"  {line}", file=sys.stderr)
        return 1
    return EXIT_NOT_MEASURED if problems else 0


STOP_ORDER = ("mission_clock", "calibration", "dss14_agc", "aps_emulator", "attitude_control", "navigation",
              "foxglove_bridge", "recorder")
"""The order :func:`stop_all` stops a graph's nodes in, one at a time."""


def stop_all(procs: dict[str, subprocess.Popen], timeout_s: float = 20.0,
              stacks_dir: Path | None = None) -> dict[str, int]:
    """Stop every process, one after the other: SIGINT, and wait for it to exit before the next.

    The clock goes first (sim time stops, so the others have nothing more to do) and the
    recorder last.  One at a time, because Fast DDS can deadlock when a participant is being
    destroyed while another one's endpoints are being removed: the stopping node's main thread
    waits in ``DomainParticipant::set_listener`` (inside ``rcl_node_fini``, holding the GIL, so
    no Python watchdog can run) for a discovery callback that waits for the lock it holds.
    With every node stopping at once, that hung a node's exit in the test suite.

    A node still running after ``timeout_s`` is asked for its threads' stacks
    (:data:`~hga_pointing.nodes.process.STACKS_SIGNAL`, written to its log, and
    the native ones from gdb when there is one, written to
    ``<stacks_dir>/<node>.native-stacks.txt``) and then SIGKILLed; its exit
    code is then -9."""
    order = [n for n in STOP_ORDER if n in procs] + [n for n in procs if n not in STOP_ORDER]
    codes = {}
    for name in order:
        proc = procs[name]
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            print(f"hga-campaign: {name} did not stop within {timeout_s:.0f} s of SIGINT: its threads' stacks "
                  "go to its log, then it is killed", file=sys.stderr, flush=True)
            os.kill(proc.pid, signal.SIGUSR1)  # nodes.process.STACKS_SIGNAL, without importing rclpy here
            time.sleep(1.0)
            native = native_stacks(proc.pid) if stacks_dir is not None else ""
            if native and stacks_dir is not None:
                path = stacks_dir / f"{name}.native-stacks.txt"
                path.write_text(native)
                print(f"hga-campaign: {name}'s native stacks: {path}", file=sys.stderr, flush=True)
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=5)
        codes[name] = proc.returncode
    return codes
