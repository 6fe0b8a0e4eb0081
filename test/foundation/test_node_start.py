"""A node executable stopped while it imports (hga_pointing/nodes/__init__.py): one line, exit by SIGINT.

A SIGINT that lands inside an extension module's initialisation (rclpy's C library) comes
out as that module's ImportError, caused by the KeyboardInterrupt; it is a stop all the same.
"""

from __future__ import annotations

import os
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
