"""Plain subscribers: hga-monitor's live line, and an independent subscriber of every documented topic.

One peer process publishes every topic of :data:`hga_pointing.topics.TOPICS`
with its documented QoS, every 0.1 s of wall time.  The ``hga-monitor``
executable (rclpy + hga_msgs) must print the expected line, with the
documented QoS and best-effort.  An independent subscriber process, which
knows the graph only from the interface table (QoS parsed from the table's
text), must receive every topic with the documented QoS and with
best-effort, each message equal field by field to what the peer sent.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="needs the colcon-built environment (make test)")

from hga_pointing import topics  # noqa: E402

PEERS = Path(__file__).with_name("peers")
sys.path.insert(0, str(PEERS))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from graph import exe_path  # noqa: E402
from monitor_values import EXPECTED_MONITOR_LINE, build, plain  # noqa: E402

pytestmark = pytest.mark.integration
TIMEOUT_S = 20.0


@pytest.fixture(scope="module")
def publisher() -> Iterator[subprocess.Popen[str]]:
    peer = subprocess.Popen([sys.executable, str(PEERS / "monitor_publisher.py"), "--period-s", "0.1",
                             "--duration-s", "55"], env=dict(os.environ), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        assert peer.stdout is not None and peer.stdout.readline().startswith("publishing"), "peer did not start"
        yield peer
    finally:
        peer.send_signal(signal.SIGINT)
        try:
            peer.wait(timeout=15)
        except subprocess.TimeoutExpired:
            peer.kill()
            peer.wait(timeout=5)


@pytest.mark.parametrize("qos", [[], ["--best-effort"]], ids=["documented", "best-effort"])
def test_monitor_prints_the_live_line(publisher: subprocess.Popen[str], qos: list[str]) -> None:
    run = subprocess.run([str(exe_path("hga-monitor")), *qos, "--count", "15", "--duration-s", str(TIMEOUT_S)],
                         env=dict(os.environ), capture_output=True, text=True, timeout=TIMEOUT_S + 15)
    lines = run.stdout.splitlines()
    assert run.returncode == 0, run.stderr
    assert len(lines) == 15
    assert all(line.startswith("cal ") for line in lines)
    assert lines[-1] == EXPECTED_MONITOR_LINE


def test_monitor_refuses_an_unknown_parameter() -> None:
    run = subprocess.run([str(exe_path("hga-monitor")), "--params", "z7,z12"], env=dict(os.environ),
                         capture_output=True, text=True, timeout=TIMEOUT_S)
    assert run.returncode == 2
    assert "--params: parameter 'z12' is not one of z1, z2" in run.stderr


@pytest.mark.parametrize("mode", ["documented", "best-effort"])
def test_independent_subscriber_receives_every_documented_topic(publisher: subprocess.Popen[str],
                                                                 mode: str) -> None:
    run = subprocess.run([sys.executable, str(PEERS / "monitor_subscriber.py"), mode, str(TIMEOUT_S)],
                         env=dict(os.environ), capture_output=True, text=True, timeout=TIMEOUT_S + 15)
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout.strip().splitlines()[-1])
    missing = sorted(name for name, count in report["counts"].items() if count == 0)
    assert missing == [], f"{mode}: nothing received on {missing}"
    for topic in topics.TOPICS:
        expected = json.loads(json.dumps(plain(build(topic))))
        assert report["first"][topic.name] == expected, topic.name
