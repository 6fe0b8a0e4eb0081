"""Environment guards shared by every entry point that touches DDS.

Developer rule 3: DDS stays on loopback unless the user decided otherwise.
Every executable calls :func:`ensure_loopback_dds` before ``rclpy.init`` so
that a node started by hand (``ros2 run``, a script, a test) never sends a
packet off the machine, even without ``scripts/env.sh``.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

from hga_pointing.errors import ConfigError

EXECUTORS = ("auto", "single", "multi", "events")
"""The ``--executor`` choices of every node and of ``hga-campaign`` (the benchmark measures them;
:func:`hga_pointing.nodes.process.make_executor` says what ``auto`` picks)."""

LOOPBACK_PROFILE_NAME = "fastdds_loopback.xml"

PARENT_PID_VAR = "HGA_PARENT_PID"
"""Set by a launcher (``hga-campaign``) in its nodes' environment: its own pid.
A node that sees it ends when that process ends, however it ends."""

_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def stop_on_sigint() -> None:
    """Make SIGINT raise KeyboardInterrupt in this process, even if it was started with SIGINT ignored.

    A background job of a non-interactive shell (``cmd &`` in a script, many CI
    runners) starts with SIGINT ignored, and so does every process it starts.
    Python then installs no handler of its own: a SIGINT that arrives before
    ``rclpy.init`` (a node spends seconds importing) is lost and the node runs
    on until it is killed, and one that arrives later only shuts down the rcl
    context behind the node's back, never raising KeyboardInterrupt.  Every
    executable calls this first; a handler someone installed is left alone.
    """
    try:
        if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
            signal.signal(signal.SIGINT, signal.default_int_handler)
    except ValueError:  # not the main thread of the main interpreter: nothing to do here
        pass


def loopback_profile_path() -> Path | None:
    """The project's Fast DDS loopback profile, from the source tree or the install."""
    here = Path(__file__).resolve()
    candidates = [here.parents[1] / "config" / LOOPBACK_PROFILE_NAME]
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.append(Path(get_package_share_directory("hga_pointing")) / "config" / LOOPBACK_PROFILE_NAME)
    except Exception:  # noqa: BLE001 - not installed through colcon: source tree only
        pass
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    return None


def ensure_loopback_dds(environ: dict[str, str] | None = None) -> dict[str, str]:
    """Set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and the loopback profile unless set.

    Args:
        environ: the mapping to update (default: ``os.environ``).

    Returns:
        The same mapping, for chaining into ``subprocess`` calls.
    """
    env = os.environ if environ is None else environ
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if "FASTDDS_DEFAULT_PROFILES_FILE" not in env:
        profile = loopback_profile_path()
        if profile is not None:
            env["FASTDDS_DEFAULT_PROFILES_FILE"] = str(profile)
    return env  # type: ignore[return-value]


def exit_with_parent(environ: dict[str, str] | None = None) -> bool:
    """Make this process get SIGTERM when the launcher named by ``HGA_PARENT_PID`` dies.

    ``hga-campaign`` starts each node in its own session (so that a Ctrl-C
    reaches the orchestrator, which stops the nodes in order), so nothing
    would stop the nodes if the orchestrator itself were killed (SIGKILL,
    OOM): they would run on, holding the DDS domain and an open bag.  On
    Linux the kernel's parent-death signal (``prctl(PR_SET_PDEATHSIG)``)
    closes that hole; SIGTERM is a clean stop for every node (the recorder
    closes its bag).  Elsewhere it is a no-op.

    Returns:
        False if the parent had already gone before the signal was armed
        (the caller should not start), else True (also when the variable is
        unset: nothing to watch).

    Raises:
        ConfigError: ``HGA_PARENT_PID`` is set but not a process id.
    """
    env = os.environ if environ is None else environ
    raw = env.get(PARENT_PID_VAR, "")
    if not raw:
        return True
    try:
        parent = int(raw)
    except ValueError:
        raise ConfigError(f"{PARENT_PID_VAR}={raw!r}: not a process id") from None
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0) != 0:
            err = ctypes.get_errno()
            raise OSError(err, f"prctl(PR_SET_PDEATHSIG): {os.strerror(err)}")
    # Armed only now: a parent that died before this has already reparented us.
    return os.getppid() == parent


def native_stacks(pid: int, timeout_s: float = 60.0) -> str:
    """Every thread's native (C/C++) stack of process ``pid``, from gdb; "" without gdb.

    A hang below Python (in rcl, the rmw or Fast DDS) shows in the Python stack
    only as the call into the extension; this says where it waits."""
    gdb = shutil.which("gdb")
    if gdb is None:
        return ""
    # Into a file, not a pipe: gdb stops every thread of the process it attaches to, which
    # may be the one that would read the pipe (a node dumping its own stacks).
    with tempfile.TemporaryFile(mode="w+", encoding="utf-8", errors="replace") as out:
        try:
            subprocess.run([gdb, "-p", str(pid), "-batch", "-nx", "-ex", "set pagination off",
                            "-ex", "thread apply all bt"], stdin=subprocess.DEVNULL, stdout=out,
                           stderr=subprocess.STDOUT, timeout=timeout_s, check=False)
        except (OSError, subprocess.SubprocessError) as exc:
            out.write(f"\ngdb failed: {exc}\n")
        out.seek(0)
        return out.read()
