"""Test peer: subscribes like a node of a fresh graph and logs what a replay delivers.

Usage: replay_subscriber.py EXPECTED TIMEOUT_S [--clock] [--late-latched]

Subscribes to /ground/agc/x_band (AgcMeasurement, telemetry QoS) and
/ground/navigation (Navigation, latched QoS); with --clock also to /clock.
With --late-latched it subscribes only to /ground/navigation, with a reader
depth of 10 so that it keeps every sample the writer hands a late joiner,
and waits for the latched samples (it joins after the replay published them).  Stops
after EXPECTED AGC messages or TIMEOUT_S, then prints one JSON line: per
message (topic, sequence, header stamp ns, wall receive time s), and the
/clock values received.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from rosgraph_msgs.msg import Clock

from hga_msgs.msg import AgcMeasurement, Navigation
from hga_pointing import topics
from hga_pointing.nodes.common import qos_profile
from hga_pointing.ros_env import ensure_loopback_dds


def main() -> int:
    expected, timeout_s = int(sys.argv[1]), float(sys.argv[2])
    late_latched = "--late-latched" in sys.argv
    ensure_loopback_dds()
    rclpy.init()
    node = rclpy.create_node("test_replay_subscriber")
    received: list[dict] = []
    clock_ns: list[int] = []

    def keep(topic: str):
        def callback(msg) -> None:  # noqa: ANN001 - rclpy message
            stamp = msg.header.stamp
            received.append({"topic": topic, "sequence": int(msg.sequence), "wall_s": time.monotonic(),
                             "stamp_ns": stamp.sec * 1_000_000_000 + stamp.nanosec})
        return callback

    nav_qos = qos_profile(topics.NAVIGATION.qos)
    if late_latched:
        nav_qos.depth = 10
    node.create_subscription(Navigation, topics.NAVIGATION.name, keep(topics.NAVIGATION.name), nav_qos)
    if not late_latched:
        node.create_subscription(AgcMeasurement, topics.AGC_X.name, keep(topics.AGC_X.name),
                                 qos_profile(topics.AGC_X.qos))
    if "--clock" in sys.argv:
        node.create_subscription(Clock, topics.CLOCK.name,
                                 lambda m: clock_ns.append(m.clock.sec * 1_000_000_000 + m.clock.nanosec),
                                 qos_profile(topics.CLOCK.qos))

    def done() -> bool:
        if late_latched:
            return any(r["topic"] == topics.NAVIGATION.name for r in received)
        return sum(r["topic"] == topics.AGC_X.name for r in received) >= expected

    deadline = time.monotonic() + timeout_s
    while not done() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.01)
    linger_until = time.monotonic() + 0.3  # what was sent just before the last message (e.g. /clock)
    while time.monotonic() < linger_until:
        rclpy.spin_once(node, timeout_sec=0.01)
    print(json.dumps({"received": received, "clock_ns": clock_ns}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
