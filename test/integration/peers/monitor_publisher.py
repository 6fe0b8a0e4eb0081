"""Publish the graph's topics with their documented QoS, as the nodes would.

``monitor_publisher.py [--topics NAME,...] [--period-s 0.1] [--duration-s 60] [--latched-once]``

Every topic of :data:`hga_pointing.topics.TOPICS` (or those named) gets the
fixed message of :func:`monitor_values.build`, published once at start and
then every ``period_s`` of wall time; with ``--latched-once`` the latched
topics are published only once (a late joiner must get them from the
transient-local history).  Stops on SIGINT/SIGTERM or after ``duration_s``.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException

sys.path.insert(0, str(Path(__file__).resolve().parent))
from monitor_values import build, message_class  # noqa: E402

from hga_pointing import topics  # noqa: E402
from hga_pointing.nodes.common import qos_profile  # noqa: E402
from hga_pointing.ros_env import ensure_loopback_dds  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--topics", default="", help="comma-separated topic names (default: all)")
    parser.add_argument("--period-s", type=float, default=0.1)
    parser.add_argument("--duration-s", type=float, default=60.0)
    parser.add_argument("--latched-once", action="store_true")
    args = parser.parse_args()
    chosen = [topics.by_name(n) for n in args.topics.split(",") if n] or list(topics.TOPICS)

    ensure_loopback_dds()
    rclpy.init()
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    node = rclpy.create_node("monitor_publisher")
    publishers = [(t, node.create_publisher(message_class(t.type_name), t.name, qos_profile(t.qos)), build(t))
                  for t in chosen]

    def publish(first: bool) -> None:
        for topic, publisher, message in publishers:
            if first or not (args.latched_once and topic.qos is topics.Qos.LATCHED):
                publisher.publish(message)

    publish(first=True)
    node.create_timer(args.period_s, lambda: publish(first=False))
    print("publishing", ",".join(t.name for t in chosen), flush=True)
    deadline = time.monotonic() + args.duration_s
    try:
        while rclpy.ok() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
