"""Every topic, action and service of the graph, described once.

Nodes take names and QoS from here, the recorder and the monitoring tests
check against it, and the README's interface table is generated from it
(``python -m hga_pointing.topics --markdown``).  Pure Python: the QoS is
described by plain values and turned into rclpy profiles in
:mod:`hga_pointing.nodes.common`.

Segments: ``/spacecraft/...`` (emulated on board), ``/ground/...`` (DSN and
mission operations), ``/truth/...`` (ground truth for the recorder and for
scoring only: the estimator and sequencer never subscribe to it).
"""

from __future__ import annotations

import argparse
import enum
import sys
from dataclasses import dataclass


class Qos(enum.Enum):
    """The QoS roles of the graph.

    TELEMETRY: reliable, volatile, keep-last 1000 (sample streams: a receiver
        that falls behind must not lose samples at the graph's rates).
    LATCHED: reliable, transient-local, keep-last 1 (state: late joiners get
        the latest value).
    CLOCK: best-effort, volatile, keep-last 1 (``/clock``, as ROS 2 does).
    DIAGNOSTICS: reliable, volatile, keep-last 100.
    """

    TELEMETRY = "reliable, volatile, keep_last(1000)"
    LATCHED = "reliable, transient_local, keep_last(1)"
    CLOCK = "best_effort, volatile, keep_last(1)"
    DIAGNOSTICS = "reliable, volatile, keep_last(100)"


@dataclass(frozen=True)
class Topic:
    """One topic of the graph."""

    name: str
    type_name: str
    qos: Qos
    publisher: str
    rate: str
    units: str
    truth: bool = False
    every_campaign: bool = True
    """Published in every campaign that finishes a calibration (False: only when something happens)."""


CLOCK = Topic("/clock", "rosgraph_msgs/msg/Clock", Qos.CLOCK, "mission_clock",
              "speed-up / step (e.g. 360 Hz)", "sim time")
NAVIGATION = Topic("/ground/navigation", "hga_msgs/msg/Navigation", Qos.LATCHED, "navigation",
                   "0.1 Hz sim", "unit vector (frame A), rad, m, dBm")
ATTITUDE_TELEMETRY = Topic("/spacecraft/attitude/telemetry", "hga_msgs/msg/AttitudeTelemetry",
                           Qos.TELEMETRY, "attitude_control", "1 Hz sim", "rad")
GIMBAL_TELEMETRY = Topic("/spacecraft/aps/telemetry", "hga_msgs/msg/GimbalTelemetry",
                         Qos.TELEMETRY, "aps_emulator", "1 Hz sim", "rad")
AGC_X = Topic("/ground/agc/x_band", "hga_msgs/msg/AgcMeasurement", Qos.TELEMETRY, "dss14_agc",
              "0.2 Hz sim (5-s averages)", "dBm")
AGC_S = Topic("/ground/agc/s_band", "hga_msgs/msg/AgcMeasurement", Qos.TELEMETRY, "dss14_agc",
              "0.2 Hz sim (5-s averages)", "dBm")
ESTIMATE = Topic("/ground/calibration/estimate", "hga_msgs/msg/CalibrationEstimate", Qos.LATCHED,
                 "calibration", "per accepted sample batch", "SI (z1..z9 rad, z10 rad^-1, z11 dBm)")
STATUS = Topic("/ground/calibration/status", "hga_msgs/msg/CalibrationStatus", Qos.LATCHED,
               "calibration", "1 Hz sim and on every phase change", "counts")
CORRECTION = Topic("/ground/calibration/correction", "hga_msgs/msg/PointingCorrection", Qos.LATCHED,
                   "calibration", "once per calibration", "rad")
ACQUISITION = Topic("/ground/calibration/acquisition", "hga_msgs/msg/AcquisitionSearch", Qos.LATCHED,
                    "calibration", "once per Earth acquisition search", "rad, dBm, s", every_campaign=False)
ATTITUDE_TRUTH = Topic("/truth/attitude", "hga_msgs/msg/AttitudeTruth", Qos.TELEMETRY,
                       "attitude_control", "1 Hz sim", "rad, rad/s", truth=True)
GIMBAL_TRUTH = Topic("/truth/aps", "hga_msgs/msg/GimbalTruth", Qos.TELEMETRY, "aps_emulator",
                     "1 Hz sim", "rad", truth=True)
TRUTH_PARAMETERS = Topic("/truth/parameters", "hga_msgs/msg/TruthParameters", Qos.LATCHED,
                         "dss14_agc", "once per calibration", "SI", truth=True)
DIAGNOSTICS = Topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", Qos.DIAGNOSTICS,
                    "every node", "1 Hz wall", "-")
LOCKSTEP_STEP = Topic("/lockstep/step", "hga_msgs/msg/LockstepStep", Qos.LATCHED, "mission_clock (lockstep)",
                      "one per step, as fast as the participants answer", "s, message counts")
LOCKSTEP_ACK = Topic("/lockstep/ack", "hga_msgs/msg/LockstepAck", Qos.LATCHED, "every lockstep participant",
                     "one per participant per step", "s, message counts")

TOPICS: tuple[Topic, ...] = (
    CLOCK, NAVIGATION, ATTITUDE_TELEMETRY, GIMBAL_TELEMETRY, AGC_X, AGC_S, ESTIMATE, STATUS,
    CORRECTION, ACQUISITION, ATTITUDE_TRUTH, GIMBAL_TRUTH, TRUTH_PARAMETERS, DIAGNOSTICS, LOCKSTEP_STEP, LOCKSTEP_ACK,
)

SLEW_ACTION = "/spacecraft/aps/slew"
"""hga_msgs/action/Slew, served by the APS emulator."""
JUMP_SERVICE = "/mission_clock/jump_to"
"""hga_msgs/srv/JumpTo, served by the mission clock."""


def by_name(name: str) -> Topic:
    """Look a topic up by its full name."""
    for topic in TOPICS:
        if topic.name == name:
            return topic
    raise KeyError(f"no topic {name!r} in hga_pointing.topics.TOPICS")


def markdown_table() -> str:
    """The README's interface table."""
    rows = ["| topic | type | QoS | publisher | rate | units |", "|---|---|---|---|---|---|"]
    for t in TOPICS:
        rows.append(f"| `{t.name}` | `{t.type_name}` | {t.qos.value} | {t.publisher} | {t.rate} | {t.units} |")
    rows.append(f"| `{SLEW_ACTION}` (action) | `hga_msgs/action/Slew` | action defaults | aps_emulator | "
                "per command | rad, rad/s |")
    rows.append(f"| `{JUMP_SERVICE}` (service) | `hga_msgs/srv/JumpTo` | service defaults | mission_clock | "
                "per call | days |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Print the graph's interface table.")
    parser.add_argument("--markdown", action="store_true", help="as a Markdown table (default)")
    parser.parse_args(argv)
    print(markdown_table())
    return 0


if __name__ == "__main__":
    sys.exit(main())
