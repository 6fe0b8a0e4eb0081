"""Tests of the message <-> record conversions (hga_pointing/nodes/convert.py), without rclpy.

The readers work by attribute name, so ``types.SimpleNamespace`` objects with
the hga_msgs field names stand in for messages.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from hga_pointing.constants import DEG, SLEW_RATE_HIGH_RAD_PER_S, SLEW_RATE_LOW_RAD_PER_S
from hga_pointing.errors import CommandError
from hga_pointing.model.actuator import ApsCommand
from hga_pointing.nodes.convert import command_from_goal, goal_fields
from hga_pointing.records import (
    AgcRecord,
    AttitudeRecord,
    GimbalRecord,
    NavRecord,
    StatusRecord,
    agc_record,
    attitude_record,
    gimbal_record,
    nav_record,
    stamp_s,
    status_record,
)

REPO_ROOT = Path(__file__).resolve().parents[1]
GOAL_DEFAULTS = {"axis": 0, "mode": 1, "target_rad": 0.0, "steps": 0, "direction": 0, "rate_rad_per_s": 0.0}
"""A Slew goal's fields when not set (ROS defaults)."""


def header(sec: int, nanosec: int) -> SimpleNamespace:
    return SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=nanosec), frame_id="x")


def test_importing_convert_does_not_import_rclpy() -> None:
    probe = "import sys, hga_pointing.nodes.convert; sys.exit(1 if 'rclpy' in sys.modules else 0)"
    done = subprocess.run([sys.executable, "-c", probe], cwd=REPO_ROOT, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr


# --- Slew goals -----------------------------------------------------------------------------


def test_position_goal() -> None:
    cmd = command_from_goal(axis=1, mode=1, target_rad=61.125 * DEG, steps=0, direction=0,
                            rate_rad_per_s=SLEW_RATE_HIGH_RAD_PER_S)
    assert cmd == ApsCommand.position("dish", 61.125 * DEG, SLEW_RATE_HIGH_RAD_PER_S)
    assert cmd.mnemonic == "POS 61.125"


@pytest.mark.parametrize("direction, name", [(1, "cw"), (-1, "ccw")])
def test_incremental_goal(direction: int, name: str) -> None:
    cmd = command_from_goal(axis=0, mode=2, target_rad=float("nan"), steps=18, direction=direction,
                            rate_rad_per_s=SLEW_RATE_LOW_RAD_PER_S)
    assert cmd == ApsCommand.incremental("boom", 18, name, SLEW_RATE_LOW_RAD_PER_S)
    assert cmd.mnemonic == f"{name.upper()}I 18"


@pytest.mark.parametrize("fields, message", [
    ({"axis": 2}, r"Slew goal: unknown axis 2 \(0 = boom, 1 = dish\)"),
    ({"axis": -1}, r"unknown axis -1"),
    ({"mode": 0}, r"Slew goal: unknown mode 0 \(1 = position, 2 = incremental\)"),
    ({"mode": 3}, r"unknown mode 3"),
    ({"mode": 2, "steps": 4, "direction": 0}, r"Slew goal: unknown direction 0 \(1 = cw, -1 = ccw\)"),
    ({"mode": 2, "steps": 4, "direction": 2}, r"unknown direction 2"),
])
def test_unknown_codes_are_refused_naming_the_field(fields: dict, message: str) -> None:
    with pytest.raises(CommandError, match=message):
        command_from_goal(**{**GOAL_DEFAULTS, "rate_rad_per_s": SLEW_RATE_LOW_RAD_PER_S, **fields})


def test_position_mode_ignores_the_direction_code() -> None:
    cmd = command_from_goal(**{**GOAL_DEFAULTS, "target_rad": 0.5, "direction": 7,
                               "rate_rad_per_s": SLEW_RATE_LOW_RAD_PER_S})
    assert cmd == ApsCommand.position("boom", 0.5, SLEW_RATE_LOW_RAD_PER_S)


@pytest.mark.parametrize("cmd", [
    ApsCommand.position("boom", 123.375 * DEG, SLEW_RATE_HIGH_RAD_PER_S),
    ApsCommand.position("dish", -4.5 * DEG, SLEW_RATE_LOW_RAD_PER_S),
    ApsCommand.incremental("boom", 22, "ccw", SLEW_RATE_LOW_RAD_PER_S),
    ApsCommand.incremental("dish", 1023, "cw", SLEW_RATE_HIGH_RAD_PER_S),
])
def test_goal_fields_round_trip(cmd: ApsCommand) -> None:
    fields = goal_fields(cmd)
    if cmd.mode == "position":
        assert set(fields) == {"axis", "mode", "rate_rad_per_s", "target_rad"} and fields["mode"] == 1
    else:
        assert set(fields) == {"axis", "mode", "rate_rad_per_s", "steps", "direction"} and fields["mode"] == 2
        assert fields["direction"] == (1 if cmd.direction == "cw" else -1)
    assert fields["axis"] == (0 if cmd.axis == "boom" else 1)
    assert command_from_goal(**{**GOAL_DEFAULTS, **fields}) == cmd


# --- telemetry messages -> records -----------------------------------------------------------------


def test_stamp_seconds() -> None:
    assert stamp_s(header(1_641_600, 500_000_000)) == 1_641_600.5
    assert stamp_s(header(0, 1)) == pytest.approx(1e-9, rel=1e-12)


def test_attitude_record() -> None:
    msg = SimpleNamespace(header=header(12, 250_000_000), sequence=3, pitch_rad=1e-3, yaw_rad=-2e-3, roll_rad=5e-4)
    assert attitude_record(msg) == AttitudeRecord(12.25, 3, 1e-3, -2e-3, 5e-4)


def test_gimbal_record() -> None:
    boom = SimpleNamespace(angle_rad=1.5, moving=True, target_rad=1.6)
    dish = SimpleNamespace(angle_rad=0.3, moving=False, target_rad=float("nan"))
    rec = gimbal_record(SimpleNamespace(header=header(40, 0), sequence=9, boom=boom, dish=dish))
    assert (rec.time_s, rec.sequence, rec.boom_rad, rec.dish_rad, rec.boom_moving, rec.dish_moving) == (
        40.0, 9, 1.5, 0.3, True, False)
    assert rec.boom_target_rad == 1.6 and math.isnan(rec.dish_target_rad)
    assert rec.moving and isinstance(rec, GimbalRecord)


@pytest.mark.parametrize("code, band", [(1, "X"), (0, "S"), (7, "?")])
def test_agc_record(code: int, band: str) -> None:
    msg = SimpleNamespace(header=header(105, 0), sequence=21, band=code, signal_dbm=-131.25, averaging_s=5.0,
                          quantisation_step_db=0.1, valid=False, invalid_reason="out of lock")
    assert agc_record(msg) == AgcRecord(105.0, 21, band, -131.25, 5.0, 0.1, False, "out of lock")


def test_nav_record() -> None:
    msg = SimpleNamespace(header=header(86400, 0), sequence=2, days_from_launch=1.0, earth_unit_a=[0.6, -0.8, 0.0],
                          beta_s_rad=1.72, earth_range_m=7.2e9, sun_distance_m=1.47e11, earth_cone_rad=1.68,
                          earth_clock_rad=5.25, predicted_x_level_dbm=-119.5)
    rec = nav_record(msg)
    assert rec == NavRecord(86400.0, 2, 1.0, (0.6, -0.8, 0.0), 1.72, 7.2e9, 1.47e11, 1.68, 5.25, -119.5)
    assert isinstance(rec.earth_unit_a, tuple)


def test_status_record() -> None:
    msg = SimpleNamespace(header=header(7, 0), sequence=4, phase=3, calibration_number=8, calibration_index=6,
                          calibrations_total=9, point_index=5, points_total=9, samples_accepted=120,
                          samples_rejected=31, degraded_points=1, message="pattern revised_backlash started")
    assert status_record(msg) == StatusRecord(7.0, 4, 3, 8, 6, 9, 5, 9, 120, 31, 1,
                                              "pattern revised_backlash started")


def test_an_acquisition_search_survives_its_message() -> None:
    """AcquisitionSearch carries the whole search: the graph's JSON equals the offline one."""
    pytest.importorskip("hga_msgs.msg")
    from hga_pointing.nodes.convert import acquisition_message
    from hga_pointing.sequencing.acquisition import AcquisitionResult, Probe, result_from

    probes = (Probe(1.5, 0.3, -140.25, 5, "setup", False), Probe(1.51745, 0.3, math.nan, 0, "search", False),
              Probe(1.53, 0.31, -121.0, 5, "refine", True))
    result = AcquisitionResult(4, 1.5, 0.3, -119.5, -131.5, True, 1.53, 0.31, 1641801.0, 1642739.5, probes)
    msg = acquisition_message(result, 7)
    assert msg.sequence == 7 and msg.header.stamp.sec == 1642739 and msg.header.stamp.nanosec == 500_000_000
    back = result_from(msg)
    assert back.to_json() == result.to_json()
    assert math.isnan(back.probes[1].level_dbm)
