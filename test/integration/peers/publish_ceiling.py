"""Bench peer: the fastest a Python process publishes a bag's messages into Fast DDS.

Usage: publish_ceiling.py BAG WAIT_FOR_TOPICS EXCLUDE

It makes the publishers the replay node makes (same types, same QoS,
:func:`hga_pointing.nodes.replay.replay_qos`), reads every selected message
of the bag into memory, waits until each of WAIT_FOR_TOPICS (comma-separated;
empty: none) has a subscriber, and then publishes the CDR bytes one after the other in a
plain loop: no reading, no scheduling, no counting.  The replay's own rate
can only approach this one.  It then waits (20 s at most) for every reliable
message to be acknowledged and prints one JSON line: messages published, the
publishing wall span, and the CPU time the publishing thread used in it (what
is not CPU time, the thread waited: for a core, or for a lock).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import rclpy
from rclpy.duration import Duration

from hga_pointing.bag.reader import BagReader
from hga_pointing.bag.replay import ReplayOptions, parse_topic_list
from hga_pointing.nodes.recorder import message_class
from hga_pointing.nodes.replay import replay_qos
from hga_pointing.ros_env import ensure_loopback_dds


def main() -> int:
    bag_path, wait_for = Path(sys.argv[1]), parse_topic_list(sys.argv[2])
    options = ReplayOptions(exclude=parse_topic_list(sys.argv[3]))  # the replay's own selection
    ensure_loopback_dds()
    rclpy.init()
    node = rclpy.create_node("bench_publish_ceiling")
    bag = BagReader(bag_path)
    selected = [t for t in bag.info.topics.values() if options.selects(t.name)]
    publishers = {t.name: node.create_publisher(message_class(t.type_name), t.name, replay_qos(t)) for t in selected}
    messages = [(publishers[m.topic], m.data) for m in bag.messages(sorted(publishers))]
    deadline = time.monotonic() + 20.0
    while time.monotonic() < deadline and any(publishers[t].get_subscription_count() == 0
                                              for t in wait_for if t in publishers):
        time.sleep(0.02)
    time.sleep(1.0)  # as the replay's start_delay_s: the subscriber matches every publisher
    t0, cpu0 = time.monotonic(), time.thread_time()
    for publisher, data in messages:
        publisher.publish(data)
    span_s, cpu_s = time.monotonic() - t0, time.thread_time() - cpu0
    for publisher in publishers.values():
        publisher.wait_for_all_acked(Duration(seconds=max(0.0, deadline + 20.0 - time.monotonic())))
    print(json.dumps({"published": len(messages), "span_s": span_s, "cpu_s": cpu_s}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
