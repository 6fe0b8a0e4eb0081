"""One side of the two-process pub/sub test: ``pub N`` or ``sub N TIMEOUT_S``.

The subscriber prints one JSON line with the sequence numbers it received.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hga_msgs.msg import AgcMeasurement
from hga_pointing.ros_env import ensure_loopback_dds

QOS = QoSProfile(
    history=HistoryPolicy.KEEP_ALL,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
TOPIC = "/test/foundation/agc"


def publish(count: int) -> int:
    node = rclpy.create_node("foundation_pub")
    pub = node.create_publisher(AgcMeasurement, TOPIC, QOS)
    deadline = time.monotonic() + 20.0
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    for sequence in range(1, count + 1):
        msg = AgcMeasurement(sequence=sequence, station="DSS-14", band=AgcMeasurement.BAND_X,
                             signal_dbm=-120.0 - 0.01 * sequence, averaging_s=5.0, valid=True)
        pub.publish(msg)
    # Stay until the subscriber has gone, so that reliable delivery completes.
    deadline = time.monotonic() + 20.0
    while pub.get_subscription_count() > 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    return 0


def subscribe(count: int, timeout_s: float) -> int:
    node = rclpy.create_node("foundation_sub")
    received: list[tuple[int, float]] = []
    node.create_subscription(AgcMeasurement, TOPIC, lambda m: received.append((m.sequence, m.signal_dbm)), QOS)
    deadline = time.monotonic() + timeout_s
    while len(received) < count and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({"sequences": [s for s, _ in received], "signals_dbm": [v for _, v in received]}), flush=True)
    node.destroy_node()
    return 0


def main() -> int:
    ensure_loopback_dds()
    rclpy.init()
    try:
        if sys.argv[1] == "pub":
            return publish(int(sys.argv[2]))
        return subscribe(int(sys.argv[2]), float(sys.argv[3]))
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
