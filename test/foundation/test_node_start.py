"""A node executable stopped while it imports (hga_pointing/nodes/__init__.py): one line, exit by SIGINT.

A SIGINT that lands inside an extension module's initialisation (rclpy's C library) comes
out as that module's ImportError, caused by the KeyboardInterrupt; it is a stop all the same.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _run(body: str) -> subprocess.CompletedProcess:
    code = "import hga_pointing.nodes\n" + textwrap.dedent(body)
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60)


@pytest.mark.parametrize("body", [
    "raise KeyboardInterrupt",
    """
    try:
        raise KeyboardInterrupt
    except KeyboardInterrupt as exc:
        raise ImportError("initialization failed") from exc
    """,
])
def test_a_stop_while_importing_is_one_line_and_an_exit_by_sigint(body: str) -> None:
    proc = _run(body)
    assert proc.returncode == -signal.SIGINT, proc.stderr
    assert proc.stderr.strip().endswith("stopped while starting") and "Traceback" not in proc.stderr


def test_any_other_import_error_keeps_its_traceback() -> None:
    proc = _run('raise ImportError("no such module")')
    assert proc.returncode == 1
    assert "Traceback" in proc.stderr and "no such module" in proc.stderr


def test_a_teardown_that_hangs_is_bounded_and_leaves_its_stacks_in_the_log() -> None:
    """The teardown below rclpy has been seen to block for ever in ``destroy_node``: the watchdog
    around it writes the node's Python stacks (and the native ones, with gdb) and ends the process
    cleanly once its time is up, instead of waiting for the launcher's SIGKILL."""
    proc = _run("""
    import time
    from hga_pointing.nodes.process import _TeardownWatchdog
    with _TeardownWatchdog("probe", timeout_s=0.5):
        time.sleep(120.0)  # a destroy_node that never returns
    print("returned")
    """)
    assert proc.returncode == 0, proc.stderr
    assert "returned" not in proc.stdout
    assert "[probe] the middleware's teardown (destroy_node, rcl shutdown) has not returned within 0.5 s" in proc.stderr
    assert "most recent call first" in proc.stderr, proc.stderr
    assert re.search(r'File "<string>", line \d+ in <module>', proc.stderr), proc.stderr
    if shutil.which("gdb"):
        assert "[probe] native stacks:" in proc.stderr and "Thread 1" in proc.stderr, proc.stderr


def test_a_teardown_that_returns_in_time_is_left_alone() -> None:
    proc = _run("""
    from hga_pointing.nodes.process import _TeardownWatchdog
    with _TeardownWatchdog("probe", timeout_s=30.0):
        pass
    print("returned")
    """)
    assert proc.returncode == 0 and proc.stdout.strip() == "returned", proc.stderr
    assert "teardown" not in proc.stderr


def test_auto_gives_the_events_executor_to_the_nodes_that_can_run_on_it_and_single_to_the_rest() -> None:
    """``--executor auto`` (every node's default): the EventsExecutor for a node that says it can run
    on it (a lockstep participant, the lockstep clock), the SingleThreadedExecutor for the others
    (sim-time timers, the recorder's callbacks that take the message info)."""
    proc = _run("""
    from types import SimpleNamespace
    import rclpy
    from hga_pointing.nodes.process import make_executor
    rclpy.init()
    picked = [make_executor("auto", SimpleNamespace(events_executor_ok=True)),
              make_executor("auto", SimpleNamespace(events_executor_ok=False)), make_executor("auto", object()),
              make_executor("single", SimpleNamespace(events_executor_ok=True))]
    print(*(type(e).__name__ for e in picked))
    for e in picked:
        e.shutdown()
    rclpy.shutdown()
    """)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["EventsExecutor", "SingleThreadedExecutor", "SingleThreadedExecutor",
                                   "SingleThreadedExecutor"]
