"""Start real node executables as separate processes, and watch them.

Used by integration tests: the nodes run from the colcon install space
exactly as ``ros2 run hga_pointing <exe>`` would start them, on the test
session's own ROS_DOMAIN_ID (test/conftest.py) and loopback-only DDS.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
EXE_DIR = REPO / "install" / "hga_pointing" / "lib" / "hga_pointing"


def exe_path(name: str) -> Path:
    path = EXE_DIR / name
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: run 'make setup'")
    return path


class NodeProcess:
    """One node executable running as its own OS process.

    ``prefix`` goes before the executable (e.g. ``ip netns exec NAME``, which
    execs it, so the pid is still the node's), ``env`` replaces the
    environment, and ``executable`` runs another program (a test peer) in
    place of the installed ``name``.
    """

    def __init__(self, name: str, args: Sequence[str] = (), log_dir: Path | None = None, *,
                 prefix: Sequence[str] = (), env: Mapping[str, str] | None = None,
                 executable: str | Path | None = None) -> None:
        self.name = name
        self.log_path = (log_dir or Path("/tmp")) / f"{name}-{os.getpid()}-{time.monotonic_ns()}.log"
        self._log = open(self.log_path, "w")  # noqa: SIM115 - closed in stop()
        program = str(executable) if executable is not None else str(exe_path(name))
        self.proc = subprocess.Popen([*prefix, program, *args], stdout=self._log, stderr=subprocess.STDOUT,
                                     env=dict(os.environ if env is None else env), start_new_session=True)

    def log(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors="replace")

    def stop(self, sig: int = signal.SIGINT, timeout_s: float = 15.0) -> int:
        """Send ``sig`` and wait; SIGKILL the group if it does not stop in time."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired as exc:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=5)
                self._log.close()
                raise AssertionError(f"{self.name} did not stop within {timeout_s} s of signal {sig}:\n"
                                     f"{self.log()}") from exc
        self._log.close()
        return self.proc.returncode

    def kill(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=5)
        if not self._log.closed:
            self._log.close()


@contextmanager
def running(nodes: Sequence[tuple[str, Sequence[str]]], log_dir: Path | None = None) -> Iterator[list[NodeProcess]]:
    """Start several executables; stop them all (SIGINT) at the end, whatever happens."""
    procs: list[NodeProcess] = []
    try:
        for name, args in nodes:
            procs.append(NodeProcess(name, args, log_dir))
        yield procs
    finally:
        for p in procs:
            try:
                p.stop()
            except AssertionError:
                p.kill()
                raise
