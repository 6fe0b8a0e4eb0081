"""Three shortened graph campaigns in a row leave nothing behind.

Each run of ``hga-campaign`` (its smallest form that still measures: one
calibration shortened to one point of 90 s, no recorder; a 20-s point loses
every sample to the slew and transient rejection) is watched while it runs:
every process it starts (tracked by pid and start time, and by session:
the orchestrator starts each node in its own session), every socket they
hold, and every /dev/shm file they map or open.  After each run:

- no process of the run is left (none of its pids with the same start time,
  nothing in any of its sessions);
- none of its UDP sockets is still bound (by socket inode, so another
  test's socket on a reused port does not count);
- of the Fast DDS shared-memory files it used, none that no live process
  holds remains, except what Fast DDS normally leaves (measured): at most a
  couple of SHM port queues (``fastdds_port<N>`` with its
  ``sem.fastdds_port<N>_mutex``) without their ``_el`` lock file, which the
  next participant to open that port reclaims.  No participant segment
  (``fastdds_<16 hex>``), no ``_el`` lock file of this domain's ports and no
  data-sharing pool (``fast_datasharing*``) remains, and the leftovers of this session's
  domain do not pile up from run to run.  (Files another live process holds
  are not counted, and the unique-flow port queues from 7000 up, shared by
  every Fast DDS process of the machine whatever its domain, are checked for
  kind only: who left them cannot be told.)
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="needs the colcon-built environment (make test)")

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from graph import EXE_DIR  # noqa: E402

pytestmark = pytest.mark.integration

RUNS = 3
SHM = Path("/dev/shm")
PORT_FILE = re.compile(r"^(?:sem\.)?fastdds_port(\d+)(?:_mutex)?$")
FAST_DDS_FILE = re.compile(r"^(?:sem\.)?fast(?:dds|rtps|_datasharing)")
PARTICIPANT_SEGMENT = re.compile(r"^fastdds_[0-9a-f]{16}$")
MAX_PORTS_LEFT_PER_PARTICIPANT = 1
"""Fast DDS may leave the shared-memory port queue of a participant behind (ownerless, no _el lock:
the next participant that opens that port reclaims it).  Measured: 0-1 per run on a loaded
development machine, 6 of a run's 9 participants on a quiet CI machine; what must not happen
is a pile-up from run to run."""
PORT_BASE, DOMAIN_GAIN = 7400, 250
"""RTPS well-known ports: domain d uses [7400 + 250 d, 7400 + 250 (d + 1)).  Ports outside (the
unique-flow ports from 7000) are shared by every Fast DDS process on the machine, whatever its domain."""


def _port(name: str) -> int | None:
    """The port number of a Fast DDS port file (queue, mutex or lock), None for other files."""
    found = re.match(r"^(?:sem\.)?fastdds_port(\d+)", name)
    return int(found.group(1)) if found else None


def _domain_ports(domain: int) -> range:
    base = PORT_BASE + DOMAIN_GAIN * domain
    return range(base, base + DOMAIN_GAIN)


@dataclass(frozen=True)
class Proc:
    pid: int
    start_ticks: int
    sid: int
    cmdline: str


@dataclass
class RunTrace:
    """What one campaign run held while it ran."""

    procs: dict[int, Proc] = field(default_factory=dict)
    socket_inodes: set[str] = field(default_factory=set)
    shm_names: set[str] = field(default_factory=set)


def _stat(pid: int) -> tuple[int, int, int] | None:
    """(ppid, sid, start time in clock ticks) of a process, None if it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return int(fields[1]), int(fields[3]), int(fields[19])


def _all_pids() -> list[int]:
    return [int(d) for d in os.listdir("/proc") if d.isdigit()]


def _descendants(root: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for pid in _all_pids():
        stat = _stat(pid)
        if stat is not None:
            children.setdefault(stat[0], []).append(pid)
    found, todo = [], [root]
    while todo:
        pid = todo.pop()
        found.append(pid)
        todo.extend(children.get(pid, []))
    return found


def _sample(root: int, trace: RunTrace) -> None:
    """Add what the run's processes hold right now to ``trace``."""
    for pid in _descendants(root):
        stat = _stat(pid)
        if stat is None:
            continue
        if pid not in trace.procs:
            try:
                cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            except OSError:
                continue
            # Empty while the process is inside execve (its old image gone, the new one not yet
            # mapped): seen so, a node would never be known by its command line.  The next sample
            # reads it again.
            if cmdline:
                trace.procs[pid] = Proc(pid, stat[2], stat[1], cmdline)
        shm, sockets = _held(pid)
        trace.shm_names |= shm
        trace.socket_inodes |= sockets


def _held(pid: int) -> tuple[set[str], set[str]]:
    """The /dev/shm names a process maps or holds open, and its socket inodes (empty if it is gone)."""
    shm: set[str] = set()
    sockets: set[str] = set()
    try:
        for line in Path(f"/proc/{pid}/maps").read_text().splitlines():
            if "/dev/shm/" in line:
                shm.add(line.split("/dev/shm/", 1)[1].split(" ")[0])
        for fd in os.listdir(f"/proc/{pid}/fd"):
            try:
                target = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            if target.startswith("/dev/shm/"):
                shm.add(target[len("/dev/shm/"):])
            elif target.startswith("socket:["):
                sockets.add(target[len("socket:["):-1])
    except OSError:
        pass
    return shm, sockets


def _shm_in_use() -> set[str]:
    """/dev/shm names some live process maps or holds open now (other tests' participants)."""
    names: set[str] = set()
    for pid in _all_pids():
        names |= _held(pid)[0]
    return names


def _bound_udp_inodes() -> set[str]:
    inodes = set()
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        inodes.update(line.split()[9] for line in lines if len(line.split()) > 9)
    return inodes


def _leftover_processes(trace: RunTrace) -> list[str]:
    sessions = {p.sid for p in trace.procs.values()}
    left = []
    for pid in _all_pids():
        stat = _stat(pid)
        if stat is None:
            continue
        known = trace.procs.get(pid)
        if (known is not None and known.start_ticks == stat[2]) or stat[1] in sessions and pid != os.getpid():
            left.append(f"{pid} {known.cmdline if known else Path(f'/proc/{pid}/cmdline').read_bytes()!r}")
    return left


def _run_campaign(out: Path, name: str) -> tuple[int, str, RunTrace, float]:
    cmd = [str(EXE_DIR / "hga-campaign"), "--short", "1", "--short-dwell", "90", "--max-calibrations", "1",
           "--speedup", "60", "--seed", "3", "--bags", str(out), "--name", name, "--no-record", "--quiet",
           "--json", str(out / f"{name}.json"), "--timeout-s", "240"]
    trace = RunTrace()
    wall0 = time.monotonic()
    with open(out / f"{name}.out", "w") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=dict(os.environ),
                                start_new_session=True)
        while proc.poll() is None:
            _sample(proc.pid, trace)
            time.sleep(0.2)
            if time.monotonic() - wall0 > 300:  # --timeout-s failed: stop the run (our own group only)
                os.killpg(proc.pid, 9)
                proc.wait(timeout=10)
    return proc.returncode, (out / f"{name}.out").read_text(), trace, time.monotonic() - wall0


def test_three_campaigns_leave_no_processes_sockets_or_shm(tmp_path: Path) -> None:
    walls = []
    left_by_runs: set[str] = set()
    ports = _domain_ports(int(os.environ["ROS_DOMAIN_ID"]))
    for run in range(1, RUNS + 1):
        code, output, trace, wall_s = _run_campaign(tmp_path, f"leak{run}")
        walls.append(wall_s)
        assert code == 0, output
        payload = json.loads((tmp_path / f"leak{run}.json").read_text())
        assert set(payload["node_exit_codes"].values()) <= {0}, payload["node_exit_codes"]
        # A campaign, not a start and a stop: every node ran and published, the calibration measured.
        assert payload["problems"] == [], payload["problems"]
        assert [c["samples_used"] for c in payload["calibrations"]] and payload["calibrations"][0]["samples_used"] > 0
        # Positive controls: the watcher saw the run's nodes, sockets and shared memory.
        nodes = [p for p in trace.procs.values() if "install/hga_pointing/lib/hga_pointing" in p.cmdline]
        assert len(nodes) >= 7, [p.cmdline for p in trace.procs.values()]
        assert trace.socket_inodes and trace.shm_names

        assert _leftover_processes(trace) == []
        assert trace.socket_inodes & _bound_udp_inodes() == set()

        # Fast DDS's files only (LTTng's per-user lttng-ust-wait-* files are shared by every process).
        # What another live process holds (the unique-flow ports 7000+ are shared by every domain) is not ours.
        remaining = {name for name in trace.shm_names if FAST_DDS_FILE.match(name) and (SHM / name).exists()}
        remaining -= _shm_in_use()
        # A unique-flow port's lock file (7000 up) may be any Fast DDS process's of the machine (a test
        # session beside this one): of those only this domain's can be told to be this run's.
        unexpected = {name for name in remaining if not PORT_FILE.match(name)
                      and not (name.endswith("_el") and _port(name) is not None and _port(name) not in ports)}
        assert unexpected == set(), f"run {run} left shared memory Fast DDS cleans up: {sorted(unexpected)}"
        assert not [n for n in remaining if PARTICIPANT_SEGMENT.match(n) or n.startswith("fast_datasharing")
                    or (n.endswith("_el") and _port(n) in ports)]
        # Normal: at most a couple of ownerless port queues per run (no _el lock: the next participant
        # that opens the port reclaims it), and they do not pile up from run to run.
        # The shared unique-flow ports are anybody's: only this domain's are counted.
        participants = len(nodes) + 1  # the nodes and the orchestrator
        left_ports = {port for name in remaining if (port := int(PORT_FILE.match(name).group(1))) in ports}
        assert len(left_ports) <= MAX_PORTS_LEFT_PER_PARTICIPANT * participants, sorted(remaining)
        left_by_runs |= {name for name in remaining if int(PORT_FILE.match(name).group(1)) in ports}
        left_by_runs = {name for name in left_by_runs if (SHM / name).exists()} - _shm_in_use()
        # No pile-up: the next run's participants reclaim the ports, so the ownerless ones of all
        # the runs together stay within what one run can leave.
        assert len({PORT_FILE.match(n).group(1) for n in left_by_runs}) <= MAX_PORTS_LEFT_PER_PARTICIPANT * participants
        print(f"run {run}: {wall_s:.1f} s wall, {len(trace.procs)} processes, {len(trace.socket_inodes)} sockets, "
              f"{len([n for n in trace.shm_names if FAST_DDS_FILE.match(n)])} Fast DDS shm files used, "
              f"left ownerless: {sorted(remaining)}")
    print(f"campaign wall times: {', '.join(f'{w:.1f} s' for w in walls)}; "
          f"ownerless Fast DDS files of these runs still on disk: {sorted(left_by_runs)}")
