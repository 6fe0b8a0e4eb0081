"""Two network namespaces joined by one veth pair: the spacecraft-ground link.

Integration tests that need a real link between the segments (README, "Reliability: bad input and faults",
link outage) run the spacecraft's nodes in one namespace and the ground's
in the other.  DDS between them goes over the veth only:

- each namespace gets its own Fast DDS XML profile (in the test's tmp dir):
  builtin transports off, one UDPv4 transport allowlisted to the
  namespace's veth address, no shared-memory transport (``/dev/shm`` is
  shared by every namespace, so SHM would bypass the link), data sharing
  off, multicast off (an explicit metatraffic unicast locator), and the
  initial peers are the two veth addresses (the other side, and this side
  for the other participants of the same namespace);
- ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT`` (the project's default
  is LOCALHOST, for which rmw_fastrtps sets up discovery on this host
  itself) so that the discovery settings are the profile's, as written;
- each namespace has its own /etc/machine-id (``ip netns exec`` bind-mounts
  /etc/netns/<name>/machine-id over it): Fast DDS 3 takes participants with
  the same machine id for the same host and then drops their locators
  unless they are in its own allowlist, so without it nothing is discovered
  across the veth.  Two machine ids also make the two segments two hosts
  for DDS, as they are;
- nothing can leave: the namespaces have only ``lo`` and their end of the
  veth, no route and no other interface, so they are isolated from the
  host's network by construction (the /30 exists nowhere else).

A cut is ``ip link set <veth> down`` on both ends: the peer becomes
unreachable while traffic between the processes of one namespace (to the
namespace's own address, routed through ``lo``) goes on.  (``tc netem`` is
not used: the kernel here has no sch_netem.)

Needs root and iproute2; :func:`segment_link` skips the test with the
reason when either is missing.
"""

from __future__ import annotations

import itertools
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from graph import NodeProcess  # noqa: E402

NAME_PATTERN = re.compile(r"^hga-(sc|gnd)-(\d+)-(\d+)$")
"""Namespaces made here: hga-sc-<pid>-<n> and hga-gnd-<pid>-<n>."""
SUBNET = "10.231.77"
"""The link's /30 (.1 spacecraft, .2 ground); it exists only inside the two namespaces."""
VETH = {"sc": "veth-sc", "gnd": "veth-gnd"}
MAX_INITIAL_PEERS = 24
"""Participant ids probed per initial peer (the ground namespace runs up to ~8 participants)."""
NETNS_ETC = Path("/etc/netns")
_counter = itertools.count(1)


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=20, check=check)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _list_namespaces() -> list[str]:
    out = _ip("netns", "list", check=False)
    return [line.split()[0] for line in out.stdout.splitlines() if line.strip()]


def delete_stale_namespaces() -> list[str]:
    """Delete namespaces of this module's pattern whose creating pid is dead.

    Only ``hga-(sc|gnd)-<pid>-<n>`` with ``<pid>`` no longer running (left by
    a killed earlier run), and their /etc/netns/<name> files; a live pid's
    namespaces (another test session right now) are left alone.  Processes
    still inside a stale namespace are not touched (they are not this
    session's): the namespace goes when they exit.

    Returns:
        The names deleted.
    """
    deleted = []
    etc_names = [p.name for p in NETNS_ETC.iterdir()] if NETNS_ETC.is_dir() else []
    for name in sorted(set(_list_namespaces()) | set(etc_names)):
        match = NAME_PATTERN.match(name)
        if match and not _pid_alive(int(match.group(2))):
            shutil.rmtree(_netns_etc(name), ignore_errors=True)
            if _ip("netns", "del", name, check=False).returncode == 0:
                deleted.append(name)
    return deleted


def _netns_etc(name: str) -> Path:
    """/etc/netns/<name>: files that ``ip netns exec`` bind-mounts over /etc."""
    return NETNS_ETC / name


def _kill_namespace_processes(name: str) -> None:
    """SIGKILL what still runs inside a namespace this session made (its own processes only)."""
    out = _ip("netns", "pids", name, check=False)
    for token in out.stdout.split():
        try:
            os.kill(int(token), signal.SIGKILL)
        except (ProcessLookupError, ValueError):
            pass


def fastdds_profile(address: str, peers: Sequence[str], lease_s: float, announce_s: float) -> str:
    """A Fast DDS XML profile: UDPv4 on ``address`` only, unicast to ``peers``, no SHM, no multicast."""
    def duration(seconds: float) -> str:
        sec = int(seconds)
        nanosec = int(round((seconds - sec) * 1e9))
        return f"<sec>{sec}</sec><nanosec>{nanosec}</nanosec>"

    peer_xml = "".join(f"<locator><udpv4><address>{p}</address></udpv4></locator>" for p in peers)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- Generated by test/support/netns.py: DDS over the veth link only. -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>hga_udp_veth</transport_id>
        <type>UDPv4</type>
        <interfaces><allowlist><interface name="{address}"/></allowlist></interfaces>
        <maxInitialPeersRange>{MAX_INITIAL_PEERS}</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="hga_veth_participant" is_default_profile="true">
      <rtps>
        <userTransports><transport_id>hga_udp_veth</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration>{duration(lease_s)}</leaseDuration>
            <leaseAnnouncement>{duration(announce_s)}</leaseAnnouncement>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>{address}</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>{peer_xml}</initialPeersList>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="hga_veth_writer" is_default_profile="true">
      <qos><data_sharing><kind>OFF</kind></data_sharing></qos>
    </data_writer>
    <data_reader profile_name="hga_veth_reader" is_default_profile="true">
      <qos><data_sharing><kind>OFF</kind></data_sharing></qos>
    </data_reader>
  </profiles>
</dds>
"""


@dataclass(frozen=True)
class Namespace:
    """One side of the link."""

    name: str
    veth: str
    address: str
    peer_address: str
    profile: Path

    def prefix(self) -> list[str]:
        """Command prefix that runs a program inside this namespace."""
        return ["ip", "netns", "exec", self.name]

    def env(self, base: Mapping[str, str] | None = None) -> dict[str, str]:
        """The environment of a DDS process here: this side's profile, nothing else."""
        env = dict(os.environ if base is None else base)
        for key in ("ROS_STATIC_PEERS", "ROS_LOCALHOST_ONLY", "FASTDDS_BUILTIN_TRANSPORTS"):
            env.pop(key, None)
        env["FASTDDS_DEFAULT_PROFILES_FILE"] = str(self.profile)
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"
        env["ROS_DISABLE_LOANED_MESSAGES"] = "1"
        return env

    def run(self, argv: Sequence[str], timeout_s: float = 20.0) -> subprocess.CompletedProcess:
        """Run a program here to completion, with this side's DDS environment."""
        return subprocess.run([*self.prefix(), *argv], capture_output=True, text=True, timeout=timeout_s,
                              env=self.env())

    def link_up(self) -> bool:
        """This end is operationally up (``state UP``: up at both ends, carrier)."""
        return " state UP " in _ip("-n", self.name, "link", "show", self.veth).stdout


@dataclass(frozen=True)
class SegmentLink:
    """The spacecraft and ground namespaces and the veth between them."""

    spacecraft: Namespace
    ground: Namespace
    log_dir: Path

    def cut(self) -> float:
        """Take the link down at both ends; returns the wall time (time.time) of the cut."""
        for side in (self.spacecraft, self.ground):
            _ip("-n", side.name, "link", "set", side.veth, "down")
        return time.time()

    def restore(self) -> float:
        """Bring the link back up at both ends; returns the wall time of the restore."""
        for side in (self.spacecraft, self.ground):
            _ip("-n", side.name, "link", "set", side.veth, "up")
        return time.time()

    def wait_up(self, timeout_s: float = 10.0) -> None:
        """Wait until both ends are operationally up (carrier), as after creation or a restore."""
        deadline = time.monotonic() + timeout_s
        while not (self.spacecraft.link_up() and self.ground.link_up()):
            if time.monotonic() > deadline:
                raise RuntimeError(f"veth {self.spacecraft.veth}/{self.ground.veth} not up within {timeout_s} s")
            time.sleep(0.05)

    def start(self, side: Namespace, name: str, args: Sequence[str] = (), *,
              executable: str | Path | None = None) -> NodeProcess:
        """Start an installed executable (or ``executable``) inside ``side``."""
        return NodeProcess(name, args, self.log_dir, prefix=side.prefix(), env=side.env(),
                           executable=executable)


def _skip(reason: str) -> None:
    import pytest

    pytest.skip(f"link-outage tests need real network namespaces: {reason}")


@contextmanager
def segment_link(tmp_dir: Path, *, lease_s: float = 20.0, announce_s: float = 3.0) -> Iterator[SegmentLink]:
    """Create hga-sc-<pid>-<n> and hga-gnd-<pid>-<n> joined by a veth; delete them at exit.

    Args:
        tmp_dir: where the two Fast DDS profiles and the node logs go.
        lease_s: participant lease duration of both profiles, s (Fast DDS default 20).
        announce_s: participant announcement period, s (Fast DDS default 3).

    Skips the calling test (pytest.skip, naming what is missing) when not
    root, when ``ip`` is absent or when ``ip netns add`` fails.
    """
    if os.geteuid() != 0:
        _skip("not root (ip netns and veth need CAP_NET_ADMIN and CAP_SYS_ADMIN)")
    if shutil.which("ip") is None:
        _skip("the 'ip' command (iproute2) is not installed")
    delete_stale_namespaces()
    number = next(_counter)
    names = {side: f"hga-{side}-{os.getpid()}-{number}" for side in ("sc", "gnd")}
    addresses = {"sc": f"{SUBNET}.1", "gnd": f"{SUBNET}.2"}
    created: list[str] = []
    try:
        for _side, name in names.items():
            out = _ip("netns", "add", name, check=False)
            if out.returncode != 0:
                _skip(f"'ip netns add {name}' failed: {out.stderr.strip()}")
            created.append(name)
            etc = _netns_etc(name)
            etc.mkdir(parents=True, exist_ok=True)
            (etc / "machine-id").write_text(uuid.uuid4().hex + "\n")
        veth = _ip("link", "add", VETH["sc"], "netns", names["sc"], "type", "veth",
                   "peer", "name", VETH["gnd"], "netns", names["gnd"], check=False)
        if veth.returncode != 0:
            _skip(f"creating the veth pair failed: {veth.stderr.strip()}")
        sides = {}
        for side, name in names.items():
            other = "gnd" if side == "sc" else "sc"
            _ip("-n", name, "addr", "add", f"{addresses[side]}/30", "dev", VETH[side])
            _ip("-n", name, "link", "set", "lo", "up")
            _ip("-n", name, "link", "set", VETH[side], "up")
            profile = tmp_dir / f"fastdds_{name}.xml"
            profile.write_text(fastdds_profile(addresses[side], [addresses[other], addresses[side]],
                                               lease_s, announce_s))
            sides[side] = Namespace(name, VETH[side], addresses[side], addresses[other], profile)
        link = SegmentLink(sides["sc"], sides["gnd"], tmp_dir)
        # Fast DDS leaves out an allowlisted interface that is not operationally up yet.
        link.wait_up()
        yield link
    finally:
        for name in created:
            _kill_namespace_processes(name)
            _ip("netns", "del", name, check=False)
            shutil.rmtree(_netns_etc(name), ignore_errors=True)
        try:
            NETNS_ETC.rmdir()  # only when empty: nobody else's namespace files there
        except OSError:
            pass
