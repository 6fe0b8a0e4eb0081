"""Test peer: publishes several hga_msgs types on graph topic names, like the graph does.

Usage: graph_publisher.py TICKS RATE_HZ [--start-day D] [--no-wait]

Per tick (sim time = start day + tick seconds, published on /clock first):
attitude telemetry and gimbal telemetry (sequence = tick), AGC X every 5th
tick, navigation (latched) every 10th tick, calibration status (latched)
every tick following a phase script (cruise, pass 1, cruise, pass 2).
/truth/parameters (latched) is published once, before anyone listens, so
only transient-local delivery can bring it to a late subscriber.  The AGC
S-band topic appears only halfway through (periodic discovery must find it).

Before the first tick it waits until every topic has a subscriber (the
recorder), so that nothing volatile is published unheard.  At the end it
prints "ticking" when it starts, and one JSON line at the end: per topic
the count published, rclpy's type hash of the topic, and the wall time
(time.time) of each tick.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from rosgraph_msgs.msg import Clock

from hga_msgs.msg import (
    AgcMeasurement,
    AttitudeTelemetry,
    CalibrationStatus,
    GimbalTelemetry,
    Navigation,
    TruthParameters,
)
from hga_pointing import topics
from hga_pointing.nodes.common import qos_profile, stamp_from_s
from hga_pointing.ros_env import ensure_loopback_dds

SECONDS_PER_DAY = 86400.0


def phase_of(tick: int, ticks: int) -> tuple[int, int]:
    """(phase, calibration_number): cruise, pass 1, cruise, pass 2, cruise."""
    fraction = tick / ticks
    if fraction < 0.2:
        return CalibrationStatus.PHASE_IDLE, 0
    if fraction < 0.45:
        return (CalibrationStatus.PHASE_SETUP if fraction < 0.25 else CalibrationStatus.PHASE_PATTERN), 1
    if fraction < 0.6:
        return CalibrationStatus.PHASE_IDLE, 1
    if fraction < 0.9:
        return CalibrationStatus.PHASE_PATTERN, 2
    return CalibrationStatus.PHASE_DONE, 2


def main() -> int:
    ticks, rate_hz = int(sys.argv[1]), float(sys.argv[2])
    start_day = float(sys.argv[sys.argv.index("--start-day") + 1]) if "--start-day" in sys.argv else 19.0
    wait = "--no-wait" not in sys.argv
    ensure_loopback_dds()
    rclpy.init()
    node = rclpy.create_node("test_graph_publisher")
    spec = {t.name: t for t in topics.TOPICS}
    pubs = {
        topics.CLOCK.name: node.create_publisher(Clock, topics.CLOCK.name, qos_profile(topics.CLOCK.qos)),
        topics.ATTITUDE_TELEMETRY.name: node.create_publisher(AttitudeTelemetry, topics.ATTITUDE_TELEMETRY.name,
                                                              qos_profile(topics.ATTITUDE_TELEMETRY.qos)),
        topics.GIMBAL_TELEMETRY.name: node.create_publisher(GimbalTelemetry, topics.GIMBAL_TELEMETRY.name,
                                                            qos_profile(topics.GIMBAL_TELEMETRY.qos)),
        topics.AGC_X.name: node.create_publisher(AgcMeasurement, topics.AGC_X.name, qos_profile(topics.AGC_X.qos)),
        topics.NAVIGATION.name: node.create_publisher(Navigation, topics.NAVIGATION.name,
                                                      qos_profile(topics.NAVIGATION.qos)),
        topics.STATUS.name: node.create_publisher(CalibrationStatus, topics.STATUS.name,
                                                  qos_profile(topics.STATUS.qos)),
        topics.TRUTH_PARAMETERS.name: node.create_publisher(TruthParameters, topics.TRUTH_PARAMETERS.name,
                                                            qos_profile(topics.TRUTH_PARAMETERS.qos)),
    }
    counts = {name: 0 for name in pubs}
    t0_s = start_day * SECONDS_PER_DAY
    truth = TruthParameters(sequence=1, calibration_number=0)
    truth.header.stamp = stamp_from_s(t0_s)
    pubs[topics.TRUTH_PARAMETERS.name].publish(truth)
    counts[topics.TRUTH_PARAMETERS.name] = 1

    def wait_for_subscribers(names: list[str]) -> None:
        deadline = time.monotonic() + 30.0
        while wait and time.monotonic() < deadline:
            if all(pubs[n].get_subscription_count() > 0 for n in names):
                return
            rclpy.spin_once(node, timeout_sec=0.05)

    wait_for_subscribers([n for n in pubs if n != topics.TRUTH_PARAMETERS.name])
    print("ticking", flush=True)
    tick_wall_s: list[float] = []
    period = 1.0 / rate_hz
    start = time.monotonic()
    for tick in range(1, ticks + 1):
        now_s = t0_s + tick
        stamp = stamp_from_s(now_s)
        pubs[topics.CLOCK.name].publish(Clock(clock=stamp))
        counts[topics.CLOCK.name] += 1
        att = AttitudeTelemetry(sequence=tick, pitch_rad=1e-4 * tick, yaw_rad=-1e-4 * tick, roll_rad=0.0)
        att.header.stamp, att.header.frame_id = stamp, "spacecraft_x"
        pubs[topics.ATTITUDE_TELEMETRY.name].publish(att)
        counts[topics.ATTITUDE_TELEMETRY.name] += 1
        gim = GimbalTelemetry(sequence=tick, commands_accepted=tick)
        gim.header.stamp, gim.header.frame_id = stamp, "hga"
        pubs[topics.GIMBAL_TELEMETRY.name].publish(gim)
        counts[topics.GIMBAL_TELEMETRY.name] += 1
        if tick % 5 == 0:
            for name, band in ((topics.AGC_X.name, AgcMeasurement.BAND_X), (topics.AGC_S.name, AgcMeasurement.BAND_S)):
                if name not in pubs:
                    continue
                counts[name] += 1
                agc = AgcMeasurement(sequence=counts[name], station="DSS-14", band=band,
                                     signal_dbm=-130.0 + 0.01 * tick, averaging_s=5.0, quantisation_step_db=0.1,
                                     valid=True)
                agc.header.stamp, agc.header.frame_id = stamp, "dss14"
                pubs[name].publish(agc)
        if tick % 10 == 0:
            counts[topics.NAVIGATION.name] += 1
            nav = Navigation(sequence=counts[topics.NAVIGATION.name], days_from_launch=now_s / SECONDS_PER_DAY)
            nav.header.stamp = stamp
            pubs[topics.NAVIGATION.name].publish(nav)
        phase, number = phase_of(tick, ticks)
        counts[topics.STATUS.name] += 1
        status = CalibrationStatus(sequence=counts[topics.STATUS.name], phase=phase, calibration_number=number)
        status.header.stamp = stamp
        pubs[topics.STATUS.name].publish(status)
        tick_wall_s.append(time.time())
        if tick == ticks // 2 and topics.AGC_S.name not in pubs:
            pubs[topics.AGC_S.name] = node.create_publisher(AgcMeasurement, topics.AGC_S.name,
                                                            qos_profile(spec[topics.AGC_S.name].qos))
            counts[topics.AGC_S.name] = 0
            wait_for_subscribers([topics.AGC_S.name])
            start = time.monotonic() - tick * period
        rclpy.spin_once(node, timeout_sec=0.0)
        delay = start + tick * period - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    hashes = {}
    for name in pubs:
        infos = node.get_publishers_info_by_topic(name)
        mine = [i for i in infos if i.node_name == node.get_name()]
        hashes[name] = str(mine[0].topic_type_hash) if mine else ""
    # Stay a moment so that reliable delivery of the last samples completes.
    linger_until = time.monotonic() + 1.0
    while time.monotonic() < linger_until:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({"counts": counts, "hashes": hashes, "tick_wall_s": tick_wall_s}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
