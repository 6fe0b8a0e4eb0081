"""An independent subscriber: every documented topic, with the documented QoS.

``monitor_subscriber.py {documented|best-effort} TIMEOUT_S``

Knows the graph only from the README's interface table
(:data:`hga_pointing.topics.TOPICS`: name, type, and the QoS as the table
writes it, e.g. ``reliable, transient_local, keep_last(1)``, parsed here,
not taken from the nodes' code).  ``best-effort`` keeps durability and depth
and asks for best-effort delivery, as many monitors do.  Prints one JSON
line: for each topic the number of messages received and the plain values
of the first one.
"""

from __future__ import annotations

import json
import re
import sys
import time
from pathlib import Path

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

sys.path.insert(0, str(Path(__file__).resolve().parent))
from monitor_values import message_class, plain  # noqa: E402

from hga_pointing import topics  # noqa: E402
from hga_pointing.ros_env import ensure_loopback_dds  # noqa: E402

RELIABILITY = {"reliable": ReliabilityPolicy.RELIABLE, "best_effort": ReliabilityPolicy.BEST_EFFORT}
DURABILITY = {"volatile": DurabilityPolicy.VOLATILE, "transient_local": DurabilityPolicy.TRANSIENT_LOCAL}


def documented_qos(text: str, best_effort: bool) -> QoSProfile:
    """``reliable, transient_local, keep_last(1)`` -> a QoS profile."""
    reliability, durability, history = (part.strip() for part in text.split(","))
    depth = int(re.fullmatch(r"keep_last\((\d+)\)", history).group(1))  # type: ignore[union-attr]
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else RELIABILITY[reliability],
                      durability=DURABILITY[durability])


def main() -> int:
    mode, timeout_s = sys.argv[1], float(sys.argv[2])
    ensure_loopback_dds()
    rclpy.init()
    node = rclpy.create_node(f"monitor_subscriber_{mode.replace('-', '_')}")
    counts = {t.name: 0 for t in topics.TOPICS}
    first: dict[str, object] = {}

    def on_message(name: str, message: object) -> None:
        counts[name] += 1
        first.setdefault(name, plain(message))

    for topic in topics.TOPICS:
        node.create_subscription(message_class(topic.type_name), topic.name,
                                 lambda m, n=topic.name: on_message(n, m),
                                 documented_qos(topic.qos.value, mode == "best-effort"))
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not all(counts.values()):
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({"counts": counts, "first": first}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
