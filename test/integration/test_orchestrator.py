"""hga-campaign as a process: the nodes it starts never outlive it.

The orchestrator starts every node in its own session (so that a terminal's
Ctrl-C reaches the orchestrator alone, which then stops the nodes in order),
so without a watchdog nothing would stop the nodes if the orchestrator were
killed.  Each node arms the kernel's parent-death signal
(``HGA_PARENT_PID``, :func:`hga_pointing.ros_env.exit_with_parent`):

- SIGKILL of hga-campaign mid-pass: every node gets SIGTERM from the kernel
  and stops cleanly (no traceback in its log), and the recorder closes its
  bag (every segment of the campaign index closed, readable without repair);
- SIGTERM of hga-campaign: the same clean stop as Ctrl-C (exit 130), nodes
  stopped by the orchestrator, bag closed.

Both are signalled mid-pass: once its progress lines show the pattern
accepting samples.  And a campaign one of whose nodes cannot start is
refused, naming the node, before the clock ever runs.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="needs the colcon-built environment (make test)")

from hga_pointing.bag import passes  # noqa: E402
from hga_pointing.cli.orchestrator import STARTUP_TIMEOUT_S  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from graph import EXE_DIR  # noqa: E402

pytestmark = pytest.mark.integration

MID_PASS_TIMEOUT_S = 240.0
"""Wall seconds for the campaign to reach a pattern point with accepted samples (start-up included)."""
NODES = {"recorder", "mission_clock", "navigation", "attitude_control", "aps_emulator", "dss14_agc", "calibration"}
STOP_TIMEOUT_S = 30.0
"""Every node gone this long after the orchestrator (the nodes' own clean stop takes a few s)."""
NODES_STARTED_TIMEOUT_S = STARTUP_TIMEOUT_S + 30.0
"""Every node running by then: the clock starts last, once the others have matched, which the
orchestrator allows STARTUP_TIMEOUT_S for (on a loaded machine the start-up takes over a minute)."""


def _children(pid: int) -> dict[str, int]:
    """The processes whose parent is ``pid``, by executable name."""
    found: dict[str, int] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if ppid == pid and len(cmdline) > 1:
            found[Path(cmdline[1].decode()).name] = int(entry.name)
    return found


def _running(pid: int) -> bool:
    """True while ``pid`` exists and is not a zombie (an orphan's reaper may be slow)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


STOP_PROBE = """
import os, signal, threading
import rclpy
from rclpy.signals import SignalHandlerOptions
from hga_pointing.cli.orchestrator import GraphWatcher
rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
watcher = GraphWatcher(1)
for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
    signal.signal(sig, watcher.request_stop)
watcher.spin(0.2)
print("spun", watcher.stop_signal, flush=True)
threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGTERM)).start()
try:
    watcher.spin(600.0)
except KeyboardInterrupt:
    print("stopped", watcher.stop_signal, flush=True)
"""


def test_a_stop_signal_stops_the_watcher_between_two_spins() -> None:
    """The orchestrator's stop signals only set a flag its spin acts on.  A handler that raised
    landed wherever the main thread was: inside rclpy's message conversion that became a pybind11
    RuntimeError ("Unable to convert call argument '0' to Python object") and exit status 1, not
    the clean stop and 130 a SIGTERM owes (seen once in 20 runs of the SIGTERM test below)."""
    proc = subprocess.run([sys.executable, "-c", STOP_PROBE], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.split("\n")[:2] == ["spun 0", f"stopped {int(signal.SIGTERM)}"], proc.stdout + proc.stderr


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_the_nodes_stop_cleanly_when_the_orchestrator_is_killed_or_terminated(tmp_path: Path, sig: int) -> None:
    name = "watchdog"
    campaign = subprocess.Popen(
        [str(EXE_DIR / "hga-campaign"), "--short", "6", "--short-dwell", "100", "--max-calibrations", "1",
         "--speedup", "30", "--seed", "3", "--bags", str(tmp_path), "--name", name, "--timeout-s", "300"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=dict(os.environ))
    out_dir = tmp_path / name
    nodes: dict[str, int] = {}
    lines: list[str] = []
    mid_pass = threading.Event()

    def read_progress() -> None:  # the progress lines, as a user sees them
        assert campaign.stdout is not None
        for line in campaign.stdout:
            lines.append(line)
            found = re.search(r"pattern point \d+/\d+, samples accepted (\d+)", line)
            if found and int(found.group(1)) > 0:
                mid_pass.set()

    reader = threading.Thread(target=read_progress, daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + NODES_STARTED_TIMEOUT_S
        while time.monotonic() < deadline and not NODES <= set(nodes):
            assert campaign.poll() is None, "".join(lines)
            nodes = _children(campaign.pid)
            time.sleep(0.2)
        assert NODES <= set(nodes), f"not every node started within {NODES_STARTED_TIMEOUT_S:.0f} s: {sorted(nodes)}"
        assert mid_pass.wait(MID_PASS_TIMEOUT_S), "no pattern point accepted a sample:\n" + "".join(lines)
        campaign.send_signal(sig)
        campaign.wait(timeout=60.0)
        reader.join(timeout=10.0)
        output = "".join(lines)
        if sig == signal.SIGTERM:
            assert campaign.returncode == 130, output
            assert "interrupted, stopping every node" in output
        else:
            assert campaign.returncode == -signal.SIGKILL
        deadline = time.monotonic() + STOP_TIMEOUT_S
        while time.monotonic() < deadline and any(_running(p) for p in nodes.values()):
            time.sleep(0.2)
        alive = sorted(n for n, p in nodes.items() if _running(p))
        assert not alive, f"still running {STOP_TIMEOUT_S:.0f} s after the orchestrator: {alive}"
    finally:
        if campaign.poll() is None:
            campaign.kill()
            campaign.wait()
        for pid in nodes.values():
            if _running(pid):
                os.kill(pid, signal.SIGKILL)
    for node in NODES:
        log = (out_dir / f"{node}.log").read_text()
        assert "Traceback" not in log, f"{node}:\n{log[-3000:]}"
    index = passes.load_index(out_dir)
    assert index.segments and all(e.closed for e in index.segments), [(e.name, e.closed) for e in index.segments]


def test_a_campaign_whose_node_cannot_start_is_refused_naming_it(tmp_path: Path) -> None:
    """attitude_control given a telemetry period outside its range refuses to start (exit 2): the
    campaign stops every other node and exits 2 with one line naming it and why."""
    out = subprocess.run(
        [str(EXE_DIR / "hga-campaign"), "--short", "1", "--short-dwell", "90", "--max-calibrations", "1",
         "--seed", "3", "--bags", str(tmp_path), "--name", "refused", "--no-record", "--quiet",
         "--node-param", "attitude_control:period_s:=0.0", "--timeout-s", "200"],
        capture_output=True, text=True, timeout=260, env=dict(os.environ))
    assert out.returncode == 2, out.stdout + out.stderr
    errors = [line for line in out.stderr.splitlines() if line.startswith("hga-campaign: ")]
    assert len(errors) == 1, out.stderr
    assert errors[0].startswith("hga-campaign: attitude_control exited early with status 2: "), errors
    assert "refused to start" in errors[0] and "period_s" in errors[0], errors
    assert "Traceback" not in out.stderr
    logs = tmp_path / "refused"
    for node in ("navigation", "aps_emulator", "dss14_agc", "calibration"):
        assert "Traceback" not in (logs / f"{node}.log").read_text(), node


def test_exit_with_parent_reports_a_parent_already_gone_and_refuses_a_bad_pid() -> None:
    """In a child interpreter: arming the parent-death signal is process-wide state."""
    script = """
import os
from hga_pointing.errors import ConfigError
from hga_pointing.ros_env import PARENT_PID_VAR, exit_with_parent
assert exit_with_parent({}) is True  # nothing to watch
assert exit_with_parent({PARENT_PID_VAR: str(os.getppid())}) is True
assert exit_with_parent({PARENT_PID_VAR: str(os.getpid())}) is False  # not our parent: it is gone
try:
    exit_with_parent({PARENT_PID_VAR: "x1"})
except ConfigError as exc:
    assert str(exc) == f"{PARENT_PID_VAR}='x1': not a process id", exc
else:
    raise AssertionError("a bad pid was accepted")
print("ok")
"""
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60,
                         env=dict(os.environ))
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stdout + out.stderr
