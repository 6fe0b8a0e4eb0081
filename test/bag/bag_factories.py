"""Message factories for the bag tests: CDR bytes of the graph's types, built with the graph's typestore."""

from __future__ import annotations

from typing import Any

import numpy as np

from hga_pointing import topics
from hga_pointing.bag.format import OfferedQos
from hga_pointing.bag.typestore import graph_typestore

NS = 1_000_000_000
DAY_NS = 86400 * NS
TELEMETRY_QOS = OfferedQos(reliability="reliable", durability="volatile")
LATCHED_QOS = OfferedQos(reliability="reliable", durability="transient_local")
CLOCK_QOS = OfferedQos(reliability="best_effort", durability="volatile")


def _types() -> Any:
    return graph_typestore().types


def header(stamp_ns: int, frame_id: str = "test") -> Any:
    types = _types()
    stamp = types["builtin_interfaces/msg/Time"](sec=stamp_ns // NS, nanosec=stamp_ns % NS)
    return types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)


def serialize(message: Any, type_name: str) -> bytes:
    return bytes(graph_typestore().serialize_cdr(message, type_name))


def agc_cdr(sequence: int, stamp_ns: int, signal_dbm: float = -120.0) -> bytes:
    message = _types()[topics.AGC_X.type_name](
        header=header(stamp_ns, "dss14"), sequence=sequence, station="DSS-14", band=1, signal_dbm=signal_dbm,
        averaging_s=5.0, quantisation_step_db=0.1, valid=True, invalid_reason="")
    return serialize(message, topics.AGC_X.type_name)


def status_cdr(sequence: int, stamp_ns: int, phase: int, calibration_number: int) -> bytes:
    message = _types()[topics.STATUS.type_name](
        header=header(stamp_ns), sequence=sequence, phase=phase, calibration_number=calibration_number,
        calibration_index=1, calibrations_total=10, point_index=0, points_total=0, samples_accepted=0,
        samples_rejected=0, degraded_points=0, message="")
    return serialize(message, topics.STATUS.type_name)


def navigation_cdr(sequence: int, stamp_ns: int) -> bytes:
    message = _types()[topics.NAVIGATION.type_name](
        header=header(stamp_ns, "celestial_abc"), sequence=sequence, days_from_launch=stamp_ns / DAY_NS,
        earth_unit_a=np.array([1.0, 0.0, 0.0]), beta_s_rad=0.5, earth_range_m=1.0e11, sun_distance_m=1.4e11,
        earth_cone_rad=0.3, earth_clock_rad=0.2, predicted_x_level_dbm=-130.0)
    return serialize(message, topics.NAVIGATION.type_name)


def clock_cdr(time_ns: int) -> bytes:
    types = _types()
    stamp = types["builtin_interfaces/msg/Time"](sec=time_ns // NS, nanosec=time_ns % NS)
    return serialize(types[topics.CLOCK.type_name](clock=stamp), topics.CLOCK.type_name)


class FakeClock:
    """A monotonic clock the test moves by hand."""

    def __init__(self) -> None:
        self.now_s = 0.0

    def __call__(self) -> float:
        return self.now_s

    def advance(self, seconds: float) -> None:
        self.now_s += seconds
