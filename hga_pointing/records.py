"""Plain records of what flows between the segments (the pure twins of hga_msgs).

The ground pipeline consumes these, whether they come from live topics or
from a bag (the readers at the end of this module build them from rclpy
messages and rosbags dataclasses alike) or from the offline campaign loop.
One record type per message, same fields and units, so the live node, the
bag reduction and the offline campaign run the same code on the same data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

UNIT_NORM_TOLERANCE = 1.0e-6
"""How far from 1 the norm of a unit vector (the Earth direction) may be."""

_FIELD_NAMES: dict[type, tuple[str, ...]] = {}


def flat_dict(record: Any) -> dict[str, Any]:
    """The fields of a flat record dataclass (scalars and tuples of scalars) as a dict.

    What :func:`dataclasses.asdict` gives for these records, without its
    recursive deep copy (the calibration node saves its input buffers with
    this, several times a second at a high speed-up).
    """
    cls = type(record)
    names = _FIELD_NAMES.get(cls)
    if names is None:
        names = _FIELD_NAMES.setdefault(cls, tuple(f.name for f in fields(record)))
    return {name: getattr(record, name) for name in names}


@dataclass(frozen=True)
class AttitudeRecord:
    """Attitude telemetry (AttitudeTelemetry.msg), telemetered limit-cycle angles, rad."""

    time_s: float
    sequence: int
    pitch_rad: float
    yaw_rad: float
    roll_rad: float


@dataclass(frozen=True)
class GimbalRecord:
    """APS gimbal telemetry (GimbalTelemetry.msg): combined pot angles, rad."""

    time_s: float
    sequence: int
    boom_rad: float
    dish_rad: float
    boom_moving: bool
    dish_moving: bool
    boom_target_rad: float = float("nan")
    dish_target_rad: float = float("nan")

    @property
    def moving(self) -> bool:
        return self.boom_moving or self.dish_moving


@dataclass(frozen=True)
class AgcRecord:
    """One 5-s AGC sample as the station sends it and the ground takes it, from the AGC to
    the filter (AgcMeasurement.msg): the receiver's :class:`~hga_pointing.model.agc.AgcSample`
    numbered by the station; ``time_s`` is the end of the window."""

    time_s: float
    sequence: int
    band: str
    signal_dbm: float
    averaging_s: float
    quantisation_step_db: float
    valid: bool
    invalid_reason: str = ""


@dataclass(frozen=True)
class NavRecord:
    """Navigation product (Navigation.msg)."""

    time_s: float
    sequence: int
    days_from_launch: float
    earth_unit_a: tuple[float, float, float]
    beta_s_rad: float
    earth_range_m: float
    sun_distance_m: float
    earth_cone_rad: float
    earth_clock_rad: float
    predicted_x_level_dbm: float

    @property
    def earth_unit_a_array(self) -> NDArray[np.float64]:
        return np.asarray(self.earth_unit_a, dtype=float)

    def problem(self) -> str:
        """Why this navigation product cannot be used ('' if it can): non-finite
        fields, an Earth vector that is not a unit vector, a non-positive range."""
        for name in ("time_s", "days_from_launch", "beta_s_rad", "earth_range_m", "sun_distance_m",
                     "earth_cone_rad", "earth_clock_rad", "predicted_x_level_dbm"):
            value = getattr(self, name)
            if not math.isfinite(value):
                return f"navigation at t={self.time_s!r} s: {name} is not finite ({value!r})"
        earth = np.asarray(self.earth_unit_a, dtype=float)
        if (earth.shape != (3,) or not np.all(np.isfinite(earth))
                or abs(float(np.linalg.norm(earth)) - 1.0) > UNIT_NORM_TOLERANCE):
            return f"navigation at t={self.time_s} s: earth_unit_a {self.earth_unit_a!r} is not a unit vector"
        if self.earth_range_m <= 0.0 or self.sun_distance_m <= 0.0:
            return (f"navigation at t={self.time_s} s: ranges must be > 0 m (earth_range_m={self.earth_range_m}, "
                    f"sun_distance_m={self.sun_distance_m})")
        return ""


@dataclass(frozen=True)
class StatusRecord:
    """Sequencer status (CalibrationStatus.msg); phases as in :class:`hga_pointing.sequencing.actions.Phase`."""

    time_s: float
    sequence: int
    phase: int
    calibration_number: int
    calibration_index: int
    calibrations_total: int
    point_index: int
    points_total: int
    samples_accepted: int = 0
    samples_rejected: int = 0
    degraded_points: int = 0
    message: str = ""


# --- readers: message -> record -----------------------------------------------------
# They work by attribute name, so they accept rclpy messages and the dataclasses
# rosbags decodes from a bag alike (same field names): the live node and the bag
# reduction build identical records from identical messages.

BAND_NAMES = {0: "S", 1: "X"}
BAND_CODES = {"S": 0, "X": 1}


def stamp_parts(time_s: float) -> tuple[int, int]:
    """builtin_interfaces/Time (sec, nanosec) of a sim time in seconds: the
    nanoseconds rounded to nearest, carried into the seconds at 1e9."""
    sec = math.floor(time_s)
    nanosec = int(round((time_s - sec) * 1e9))
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return int(sec), nanosec


def stamp_ns(stamp: Any) -> int:
    """Nanoseconds of a builtin_interfaces/Time (exact: a lockstep step is named by it)."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def seconds_of(sec: int, nanosec: int) -> float:
    """Seconds of a builtin_interfaces/Time."""
    return float(sec) + float(nanosec) * 1e-9


def wire_time_s(time_s: float) -> float:
    """A sim time as a reader gets it from a message stamp (to the nanosecond)."""
    return seconds_of(*stamp_parts(time_s))


def on_the_wire(record: Any) -> Any:
    """A record as its reader gets it from the message: the stamp to the nanosecond
    (every other field is float64 on the wire, unchanged)."""
    return replace(record, time_s=wire_time_s(record.time_s))


def stamp_s(header: Any) -> float:
    """Seconds of a std_msgs/Header stamp."""
    return seconds_of(header.stamp.sec, header.stamp.nanosec)


def attitude_record(msg: Any) -> AttitudeRecord:
    return AttitudeRecord(stamp_s(msg.header), int(msg.sequence), float(msg.pitch_rad), float(msg.yaw_rad),
                          float(msg.roll_rad))


def gimbal_record(msg: Any) -> GimbalRecord:
    return GimbalRecord(stamp_s(msg.header), int(msg.sequence), float(msg.boom.angle_rad), float(msg.dish.angle_rad),
                        bool(msg.boom.moving), bool(msg.dish.moving), float(msg.boom.target_rad),
                        float(msg.dish.target_rad))


def agc_record(msg: Any) -> AgcRecord:
    return AgcRecord(stamp_s(msg.header), int(msg.sequence), BAND_NAMES.get(int(msg.band), "?"),
                     float(msg.signal_dbm), float(msg.averaging_s), float(msg.quantisation_step_db), bool(msg.valid),
                     str(msg.invalid_reason))


def nav_record(msg: Any) -> NavRecord:
    return NavRecord(stamp_s(msg.header), int(msg.sequence), float(msg.days_from_launch),
                     tuple(float(v) for v in msg.earth_unit_a),  # type: ignore[arg-type]
                     float(msg.beta_s_rad), float(msg.earth_range_m), float(msg.sun_distance_m),
                     float(msg.earth_cone_rad), float(msg.earth_clock_rad), float(msg.predicted_x_level_dbm))


def status_record(msg: Any) -> StatusRecord:
    return StatusRecord(stamp_s(msg.header), int(msg.sequence), int(msg.phase), int(msg.calibration_number),
                        int(msg.calibration_index), int(msg.calibrations_total), int(msg.point_index),
                        int(msg.points_total), int(msg.samples_accepted), int(msg.samples_rejected),
                        int(msg.degraded_points), str(msg.message))
