"""hga-monitor: watch a calibration live, one compact line per update.

The example of a plain subscriber: it needs nothing of the project but the
message package and the documented interface.  It subscribes with rclpy to

- ``/ground/calibration/estimate`` (``hga_msgs/msg/CalibrationEstimate``),
- ``/ground/calibration/status`` (``hga_msgs/msg/CalibrationStatus``),
- ``/ground/agc/x_band`` (``hga_msgs/msg/AgcMeasurement``),

with the QoS of the README's interface table (:mod:`hga_pointing.topics`:
latched = reliable + transient-local depth 1, telemetry = reliable +
volatile depth 1000), or best-effort with ``--best-effort`` as many
monitors do, and prints after every message received::

    cal 4 (2/9) PATTERN pt 12/40 | samples 318 used 3 rej | X -131.25 dBm | z7 +1.500+/-0.250 z8 ... mrad

(format: :mod:`hga_pointing.monitoring.live_line`).  A best-effort
subscriber gets no transient-local history (checked with Fast DDS): it
shows the estimate and status from their next publication on, not the
latched last value.  Example::

    scripts/with-env hga-monitor --best-effort --params z1,z2,z7,z9

DDS stays on loopback (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) unless
the user set otherwise.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args

from hga_msgs.msg import AgcMeasurement, CalibrationEstimate, CalibrationStatus
from hga_pointing import topics
from hga_pointing.monitoring.live_line import DEFAULT_PARAMETERS, format_live_line, phase_names
from hga_pointing.nodes.common import qos_profile
from hga_pointing.ros_env import ensure_loopback_dds

WATCHED = {
    topics.ESTIMATE.name: ("estimate", CalibrationEstimate, topics.ESTIMATE.qos),
    topics.STATUS.name: ("status", CalibrationStatus, topics.STATUS.qos),
    topics.AGC_X.name: ("agc_x", AgcMeasurement, topics.AGC_X.qos),
}


def monitor_qos(role: topics.Qos, best_effort: bool) -> QoSProfile:
    """The documented QoS of a role, or the same with best-effort reliability."""
    profile = qos_profile(role)
    if best_effort:
        profile.reliability = ReliabilityPolicy.BEST_EFFORT
    return profile


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hga-monitor", description=__doc__.split("\n\n")[0])
    parser.add_argument("--best-effort", action="store_true",
                        help="subscribe best-effort (durability and depth as documented)")
    parser.add_argument("--params", default=",".join(DEFAULT_PARAMETERS),
                        help="parameters to show, comma-separated (z1..z11; default %(default)s)")
    parser.add_argument("--count", type=int, default=0, help="exit after this many lines (0: run until Ctrl-C)")
    parser.add_argument("--duration-s", type=float, default=0.0,
                        help="exit after this many seconds of wall time (0: no limit)")
    return parser


class LiveMonitor:
    """Latest message per watched topic, and the line they make."""

    def __init__(self, parameters: list[str], emit: Any = print) -> None:
        self.latest: dict[str, Any] = {}
        self.lines = 0
        self._parameters = parameters
        self._names = phase_names(CalibrationStatus)
        self._emit = emit
        format_live_line(parameters=parameters)  # refuse unknown parameter names before subscribing

    def on_message(self, key: str, message: Any) -> None:
        self.latest[key] = message
        self._emit(format_live_line(status=self.latest.get("status"), estimate=self.latest.get("estimate"),
                                    agc_x=self.latest.get("agc_x"), names=self._names,
                                    parameters=self._parameters))
        self.lines += 1


def main(argv: list[str] | None = None) -> int:
    raw = sys.argv if argv is None else [sys.argv[0], *argv]
    args = build_parser().parse_args(remove_ros_args(raw)[1:])
    parameters = [p.strip() for p in args.params.split(",") if p.strip()]
    try:
        monitor = LiveMonitor(parameters, emit=lambda line: print(line, flush=True))
    except KeyError as exc:
        print(f"hga-monitor: --params: {exc.args[0]}", file=sys.stderr)
        return 2
    ensure_loopback_dds()
    rclpy.init(args=raw)
    node = rclpy.create_node(f"hga_monitor_{os.getpid()}")
    for name, (key, msg_type, role) in WATCHED.items():
        node.create_subscription(msg_type, name, lambda m, k=key: monitor.on_message(k, m),
                                 monitor_qos(role, args.best_effort))
    deadline = time.monotonic() + args.duration_s if args.duration_s > 0 else None
    try:
        while rclpy.ok() and (args.count <= 0 or monitor.lines < args.count):
            if deadline is not None and time.monotonic() >= deadline:
                break
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0 if args.count <= 0 or monitor.lines >= args.count else 1


if __name__ == "__main__":
    sys.exit(main())
