"""Two separate processes exchange an hga_msgs message over loopback DDS.

The session's own ROS_DOMAIN_ID comes from test/conftest.py.  A raw-socket
sniffer proves that the RTPS traffic stays on ``lo``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="needs the colcon-built environment (make test)")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from rtps_sniffer import RtpsSniffer  # noqa: E402

PEER = Path(__file__).with_name("peers") / "pubsub_peer.py"
COUNT = 200


def _run_pair() -> dict[str, list]:
    env = dict(os.environ)
    sub = subprocess.Popen([sys.executable, str(PEER), "sub", str(COUNT), "40"], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    pub = subprocess.Popen([sys.executable, str(PEER), "pub", str(COUNT)], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    sub_out, sub_err = sub.communicate(timeout=60)
    pub.communicate(timeout=60)
    assert sub.returncode == 0, sub_err
    assert pub.returncode == 0
    return json.loads(sub_out.strip().splitlines()[-1])


def test_domain_id_is_the_sessions_own() -> None:
    assert os.environ["ROS_DOMAIN_ID"] not in ("", "0")
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"


def test_two_processes_exchange_agc_messages_on_loopback_only() -> None:
    try:
        sniffer = RtpsSniffer()
    except PermissionError:
        sniffer = None
    if sniffer is None:
        received = _run_pair()
    else:
        with sniffer:
            received = _run_pair()
    assert received["sequences"] == list(range(1, COUNT + 1))
    assert received["signals_dbm"][-1] == pytest.approx(-120.0 - 0.01 * COUNT, abs=1e-12)
    if sniffer is None:
        pytest.skip("no CAP_NET_RAW: exchange checked, loopback confinement not sniffed")
    assert sniffer.counts["lo"] > 0, "sniffer saw no RTPS on lo: the positive control failed"
    assert sniffer.off_loopback() == {}, f"RTPS packets left loopback: {sniffer.off_loopback()}"
