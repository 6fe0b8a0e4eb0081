"""Count RTPS (DDS wire protocol) packets per network interface.

A raw AF_PACKET socket sees every frame on every interface of the current
network namespace.  The tests use it to prove that DDS stays on loopback:
RTPS packets must show up on ``lo`` (positive control) and on no other
interface.  Needs CAP_NET_RAW (root); callers skip the test otherwise.
"""

from __future__ import annotations

import socket
import struct
import threading
from collections import Counter

ETH_P_ALL = 0x0003
RTPS_MAGIC = b"RTPS"


def _udp_payload(frame: bytes) -> bytes | None:
    """Return the UDP payload of an Ethernet frame, or None if it is not UDP."""
    if len(frame) < 14:
        return None
    ethertype = struct.unpack("!H", frame[12:14])[0]
    if ethertype == 0x0800 and len(frame) >= 34:  # IPv4
        ihl = (frame[14] & 0x0F) * 4
        if frame[23] != 17:
            return None
        start = 14 + ihl + 8
        return frame[start:]
    if ethertype == 0x86DD and len(frame) >= 62:  # IPv6, no extension headers
        if frame[20] != 17:
            return None
        return frame[14 + 40 + 8:]
    return None


class RtpsSniffer:
    """Background counter of RTPS packets by interface name."""

    def __init__(self) -> None:
        self.counts: Counter[str] = Counter()
        self._sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
        self._sock.settimeout(0.2)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> RtpsSniffer:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._sock.close()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                frame, address = self._sock.recvfrom(65535)
            except TimeoutError:
                continue
            except OSError:
                return
            payload = _udp_payload(frame)
            if payload is not None and payload.startswith(RTPS_MAGIC):
                self.counts[address[0]] += 1

    def off_loopback(self) -> dict[str, int]:
        """RTPS packet counts on every interface except ``lo``."""
        return {name: n for name, n in self.counts.items() if name != "lo"}
