"""The messages the monitoring peers publish, known to the tests in advance.

Every field of every message of :data:`hga_pointing.topics.TOPICS` gets a
deterministic value from its position (:func:`build`); a few fields that a
person reads get meaningful values (:data:`MEANINGFUL`).  :func:`plain`
turns an rclpy message, a rosbags-decoded message or an mcap_ros2 one into
nested lists/dicts of plain values, so the tests compare what a decoder got
with what the peer sent, field by field.

Needs the message packages (rclpy message classes), not a running node.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import Any

from hga_pointing import topics
from hga_pointing.constants import MRAD

SEQUENCE_LENGTH = 2
"""Elements put into every unbounded sequence."""

# Human-meaningful values (the rest is filler).  z in rad on the wire.
Z_VALUE_RAD = [0.25 * MRAD, -0.5 * MRAD, 0.125 * MRAD, 2.0 * MRAD, -1.0 * MRAD, 0.75 * MRAD,
               1.5 * MRAD, -0.75 * MRAD, 0.5 * MRAD]
Z_SIGMA_RAD = [0.5 * MRAD, 0.5 * MRAD, 0.5 * MRAD, 1.0 * MRAD, 1.0 * MRAD, 0.25 * MRAD,
               0.25 * MRAD, 0.125 * MRAD, 0.375 * MRAD]
MEANINGFUL: dict[str, dict[str, Any]] = {
    topics.AGC_X.name: {"band": 1, "station": "DSS-14", "signal_dbm": -131.25, "averaging_s": 5.0,
                        "valid": True, "invalid_reason": ""},
    topics.AGC_S.name: {"band": 0, "station": "DSS-14", "signal_dbm": -140.5, "averaging_s": 5.0,
                        "valid": True, "invalid_reason": ""},
    topics.ESTIMATE.name: {"calibration_number": 4, "final": False, "samples_used": 318, "samples_rejected": 3,
                           "value.z1_to_z9_rad": Z_VALUE_RAD, "sigma.z1_to_z9_rad": Z_SIGMA_RAD,
                           "value.z10_per_rad": 1.75, "sigma.z10_per_rad": 0.25,
                           "value.z11_dbm": -129.5, "sigma.z11_dbm": 0.5},
    topics.STATUS.name: {"phase": 3, "calibration_number": 4, "calibration_index": 2, "calibrations_total": 9,
                         "point_index": 12, "points_total": 40, "samples_accepted": 318, "samples_rejected": 3,
                         "degraded_points": 0, "message": "pattern point 12"},
}
EXPECTED_MONITOR_LINE = ("cal 4 (2/9) PATTERN pt 12/40 | samples 318 used 3 rej | X -131.25 dBm | "
                         "z7 +1.500+/-0.250 z8 -0.750+/-0.125 z9 +0.500+/-0.375 mrad")
"""What hga-monitor prints once it has all three topics (default parameters)."""


def message_class(type_name: str) -> Any:
    """``pkg/msg/Name`` -> the rclpy message class."""
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def _namespaced_class(slot: Any) -> Any:
    return getattr(importlib.import_module(".".join(slot.namespaces)), slot.name)


def _value(slot: Any, seed: int) -> Any:
    from rosidl_parser.definition import AbstractSequence, AbstractString, Array, BasicType, NamespacedType

    if isinstance(slot, BasicType):
        kind = slot.typename
        if kind == "boolean":
            return seed % 2 == 1
        if kind == "octet":
            return bytes([seed % 100])  # < 128: rosbags reads ROS 2 'byte' as int8
        if kind in ("float", "double"):
            return (seed % 64) * 0.25 - 8.0  # exact in float32 too
        return seed % 100  # fits every integer type
    if isinstance(slot, AbstractString):
        return f"v{seed}"
    if isinstance(slot, Array):
        return [_value(slot.value_type, seed + k) for k in range(slot.size)]
    if isinstance(slot, AbstractSequence):
        return [_value(slot.value_type, seed + k) for k in range(SEQUENCE_LENGTH)]
    if isinstance(slot, NamespacedType):
        return fill(_namespaced_class(slot)(), seed)
    raise TypeError(f"no filler for slot type {slot!r}")


def fill(message: Any, seed: int) -> Any:
    """Give every field of ``message`` a value derived from ``seed`` and its position."""
    for index, (name, slot) in enumerate(zip(message.get_fields_and_field_types(), message.SLOT_TYPES, strict=False)):
        setattr(message, name, _value(slot, seed * 37 + index * 5 + 1))
    return message


def _set_path(message: Any, path: str, value: Any) -> None:
    *parents, leaf = path.split(".")
    for parent in parents:
        message = getattr(message, parent)
    setattr(message, leaf, value)


def build(topic: topics.Topic) -> Any:
    """The message the peer publishes on ``topic`` (same every time)."""
    message = fill(message_class(topic.type_name)(), topics.TOPICS.index(topic) + 1)
    for path, value in MEANINGFUL.get(topic.name, {}).items():
        _set_path(message, path, value)
    return message


def plain(value: Any) -> Any:
    """Nested plain values of a message from rclpy, rosbags or mcap_ros2."""
    if hasattr(value, "get_fields_and_field_types"):  # rclpy
        return {name: plain(getattr(value, name)) for name in value.get_fields_and_field_types()}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):  # rosbags
        # ROS field names are lower case: upper-case entries are constants, __msgtype__ is bookkeeping
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if f.name.islower() and not f.name.startswith("__")}
    if hasattr(value, "__slots__") and not isinstance(value, (str, bytes)):  # mcap_ros2 dynamic classes
        return {name: plain(getattr(value, name)) for name in value.__slots__}
    if isinstance(value, (bytes, bytearray)):
        return value[0] if len(value) == 1 else list(value)
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return plain(value.tolist())
    if isinstance(value, (list, tuple)) or type(value).__name__ == "array":
        return [plain(v) for v in value]
    if isinstance(value, float) and value != value:
        return "nan"  # NaN marks "no value" in some fields (a target when idle): compare it as equal
    return value
