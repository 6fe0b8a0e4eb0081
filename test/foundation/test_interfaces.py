"""Every hga_msgs interface imports from Python and round-trips through CDR."""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

rclpy_serialization = pytest.importorskip("rclpy.serialization",
                                          reason="needs the colcon-built environment (make test)")

HGA_MSGS = Path(__file__).resolve().parents[2] / "hga_msgs"

SCALARS: dict[str, Any] = {
    "double": 1.25, "float": 0.5, "boolean": True, "string": "DSS-14",
    "int8": -1, "uint8": 1, "int16": -7, "uint16": 7, "int32": -70000, "uint32": 70000,
    "int64": -(2**40), "uint64": 2**40 + 3,
}


def _interface_names(kind: str) -> list[str]:
    suffix = {"msg": ".msg", "srv": ".srv", "action": ".action"}[kind]
    return sorted(p.stem for p in (HGA_MSGS / kind).glob(f"*{suffix}"))


def _value_for(type_name: str) -> Any:
    if type_name in SCALARS:
        return SCALARS[type_name]
    if type_name.endswith("]") and "[" in type_name:  # fixed array: double[9]
        base, count = type_name[:-1].split("[")
        return [_value_for(base) for _ in range(int(count))]
    if type_name.startswith("sequence<"):
        return [_value_for(type_name[len("sequence<"):-1])] * 2
    pkg, cls = type_name.split("/")
    return _filled(getattr(importlib.import_module(f"{pkg}.msg"), cls)())


def _filled(message: Any) -> Any:
    for field, type_name in message.get_fields_and_field_types().items():
        if type_name == "builtin_interfaces/Time":
            value = _value_for(type_name)
            value.sec, value.nanosec = 12, 345
        else:
            value = _value_for(type_name)
        setattr(message, field, value)
    return message


def _roundtrip(cls: type) -> None:
    original = _filled(cls())
    data = rclpy_serialization.serialize_message(original)
    back = rclpy_serialization.deserialize_message(data, cls)
    assert back == original, f"{cls.__name__} changed through CDR"
    assert len(data) > 4


def test_the_interface_set_is_the_designed_one() -> None:
    assert _interface_names("msg") == sorted([
        "AcquisitionSearch", "AgcMeasurement", "AttitudeTelemetry", "AttitudeTruth", "CalibrationEstimate",
        "CalibrationStatus", "ErrorParameters", "GimbalAxisTelemetry", "GimbalAxisTruth",
        "GimbalTelemetry", "GimbalTruth", "LockstepAck", "LockstepStep", "Navigation", "PointingCorrection",
        "PriorCheck", "TruthParameters",
    ])
    assert _interface_names("srv") == ["JumpTo", "Resend"]
    assert _interface_names("action") == ["Slew"]


@pytest.mark.parametrize("name", _interface_names("msg"))
def test_message_roundtrip(name: str) -> None:
    _roundtrip(getattr(importlib.import_module("hga_msgs.msg"), name))


@pytest.mark.parametrize("name", _interface_names("srv"))
def test_service_roundtrip(name: str) -> None:
    srv = getattr(importlib.import_module("hga_msgs.srv"), name)
    _roundtrip(srv.Request)
    _roundtrip(srv.Response)


@pytest.mark.parametrize("name", _interface_names("action"))
def test_action_roundtrip(name: str) -> None:
    action = getattr(importlib.import_module("hga_msgs.action"), name)
    for part in (action.Goal, action.Result, action.Feedback):
        _roundtrip(part)


def test_rate_messages_carry_header_and_sequence() -> None:
    """Every message that flows at a rate lets receivers detect gaps."""
    msgs = importlib.import_module("hga_msgs.msg")
    for name in ("AcquisitionSearch", "AttitudeTelemetry", "AttitudeTruth", "GimbalTelemetry", "GimbalTruth",
                 "AgcMeasurement", "Navigation", "CalibrationEstimate", "CalibrationStatus",
                 "PointingCorrection", "TruthParameters"):
        fields = getattr(msgs, name).get_fields_and_field_types()
        assert fields.get("header") == "std_msgs/Header", name
        assert fields.get("sequence") == "uint64", name


def test_field_names_state_their_units() -> None:
    """Developer rule 5: every float field name ends with a unit suffix."""
    units = ("_rad", "_rad_per_s", "_s", "_dbm", "_db", "_m", "_per_rad", "days_from_launch", "mean_nis", "_unit_a")
    mixed = ("covariance", "prior_covariance")  # SI, the products of the units of z_i and z_j (stated in the .msg)
    mixed += ("whitened_shift", "shift_chi2", "shift_p_value", "inflation")  # dimensionless (stated in the .msg)
    msgs = importlib.import_module("hga_msgs.msg")
    offenders = []
    for name in _interface_names("msg"):
        for field, type_name in getattr(msgs, name).get_fields_and_field_types().items():
            if type_name.startswith(("double", "float")) and not field.endswith(units) and field not in mixed:
                offenders.append(f"{name}.{field}")
    assert offenders == []


def test_estimate_covariance_is_11_by_11() -> None:
    est = importlib.import_module("hga_msgs.msg").CalibrationEstimate()
    assert np.asarray(est.covariance).shape == (121,)
    assert np.asarray(est.prior_covariance).shape == (121,)
