"""Test peer: a topic whose second publisher offers weaker QoS than the first.

Usage: mixed_qos_publisher.py COUNT

Publishes COUNT AGC samples reliably on /test/mixed_qos once the recorder
listens, then adds a best-effort publisher on the same topic (the recorder's
reliable subscription does not match it until it re-subscribes), waits for a
subscriber and publishes COUNT more.  Prints one JSON line with the number
published by each.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hga_msgs.msg import AgcMeasurement
from hga_pointing.ros_env import ensure_loopback_dds

TOPIC = "/test/mixed_qos"


def wait_for_subscriber(node, publisher) -> bool:  # noqa: ANN001 - rclpy objects
    deadline = time.monotonic() + 20.0
    while time.monotonic() < deadline:
        if publisher.get_subscription_count() > 0:
            return True
        rclpy.spin_once(node, timeout_sec=0.05)
    return False


def publish(node, publisher, first: int, count: int) -> None:  # noqa: ANN001 - rclpy objects
    for sequence in range(first, first + count):
        publisher.publish(AgcMeasurement(sequence=sequence, station="DSS-14", signal_dbm=-120.0))
        rclpy.spin_once(node, timeout_sec=0.0)
        time.sleep(0.01)


def main() -> int:
    count = int(sys.argv[1])
    ensure_loopback_dds()
    rclpy.init()
    node = rclpy.create_node("test_mixed_qos_publisher")
    reliable = node.create_publisher(AgcMeasurement, TOPIC, QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE))
    matched_reliable = wait_for_subscriber(node, reliable)
    publish(node, reliable, 1, count)
    best_effort = node.create_publisher(AgcMeasurement, TOPIC, QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE))
    matched_best_effort = wait_for_subscriber(node, best_effort)
    publish(node, best_effort, count + 1, count)
    linger_until = time.monotonic() + 1.0
    while time.monotonic() < linger_until:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({"reliable": count if matched_reliable else 0,
                      "best_effort": count if matched_best_effort else 0}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
