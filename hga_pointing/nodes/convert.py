"""Pure records -> hga_msgs, and the Slew action's goal fields, for the nodes.

The readers (message -> record) are in :mod:`hga_pointing.records`, which
the bag reduction uses too; they are imported here for the nodes.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from hga_pointing.estimation.contradiction import Contradiction
from hga_pointing.model.error_model import Z10, Z11
from hga_pointing.model.pointing import Solution
from hga_pointing.records import (  # noqa: F401  (the readers, for the nodes)
    BAND_CODES,
    BAND_NAMES,
    NavRecord,
    StatusRecord,
    agc_record,
    attitude_record,
    gimbal_record,
    nav_record,
    stamp_s,
    status_record,
)
from hga_pointing.sequencing.acquisition import AcquisitionResult

if TYPE_CHECKING:
    from hga_pointing.estimation.ground_loop import CorrectionOut, EstimateOut

def fill_header(msg: Any, time_s: float, frame_id: str, sequence: int) -> Any:
    """Set header stamp/frame and sequence of an outgoing message."""
    from hga_pointing.nodes.common import stamp_from_s

    msg.header.stamp = stamp_from_s(time_s)
    msg.header.frame_id = frame_id
    msg.sequence = sequence
    return msg


def nav_message(rec: NavRecord) -> Any:
    from hga_msgs.msg import Navigation

    msg = Navigation(days_from_launch=rec.days_from_launch, beta_s_rad=rec.beta_s_rad,
                     earth_range_m=rec.earth_range_m, sun_distance_m=rec.sun_distance_m,
                     earth_cone_rad=rec.earth_cone_rad, earth_clock_rad=rec.earth_clock_rad,
                     predicted_x_level_dbm=rec.predicted_x_level_dbm)
    msg.earth_unit_a = [float(v) for v in rec.earth_unit_a]
    return fill_header(msg, rec.time_s, "celestial_abc", rec.sequence)


def status_message(rec: StatusRecord) -> Any:
    from hga_msgs.msg import CalibrationStatus

    msg = CalibrationStatus(phase=rec.phase, calibration_number=rec.calibration_number,
                            calibration_index=rec.calibration_index, calibrations_total=rec.calibrations_total,
                            point_index=rec.point_index, points_total=rec.points_total,
                            samples_accepted=rec.samples_accepted, samples_rejected=rec.samples_rejected,
                            degraded_points=rec.degraded_points, message=rec.message)
    return fill_header(msg, rec.time_s, "ground", rec.sequence)


def parameters_message(z: Any, z11_dbm: float | None = None) -> Any:
    """ErrorParameters from z1..z11 (SI); ``z11_dbm`` in place of z[10] when given."""
    from hga_msgs.msg import ErrorParameters

    msg = ErrorParameters(z10_per_rad=float(z[Z10]), z11_dbm=float(z[Z11] if z11_dbm is None else z11_dbm))
    msg.z1_to_z9_rad = [float(v) for v in z[:9]]
    return msg


def estimate_message(out: EstimateOut, sequence: int) -> Any:
    """CalibrationEstimate from the ground loop's :class:`~hga_pointing.estimation.ground_loop.EstimateOut`."""
    from hga_msgs.msg import CalibrationEstimate

    msg = CalibrationEstimate(
        calibration_number=out.calibration_number, final=out.final, value=parameters_message(out.mean),
        sigma=parameters_message(np.sqrt(np.maximum(np.diag(out.cov), 0.0))), samples_used=out.samples_used,
        samples_rejected=out.samples_rejected, samples_used_total=out.samples_used_total,
        mean_nis=out.mean_nis, last_innovation_db=out.last_innovation_db,
        external_backlash_boom_rad=float(out.backlash_rad[0]), external_backlash_dish_rad=float(out.backlash_rad[1]),
    )
    sigma = out.backlash_sigma_rad
    msg.external_backlash_boom_sigma_rad = math.nan if sigma is None else float(sigma[0])
    msg.external_backlash_dish_sigma_rad = math.nan if sigma is None else float(sigma[1])
    msg.covariance = [float(v) for v in out.cov.ravel()]
    msg.prior_covariance = [float(v) for v in out.prior_cov.ravel()]
    msg.degraded_points = [int(p) for p in out.degraded_points]
    if out.contradiction is not None:
        prior_check_into(msg.prior_check, out.contradiction)
    return fill_header(msg, out.time_s, "ground", sequence)


def prior_check_into(msg: Any, verdict: Contradiction) -> None:
    """Fill a ``hga_msgs/PriorCheck`` from a :class:`~hga_pointing.estimation.contradiction.Contradiction`."""
    msg.contradicted = verdict.contradicted
    msg.reasons = list(verdict.reasons)
    msg.parameters = list(verdict.parameters)
    msg.whitened_shift = [float(v) for v in verdict.shift.whitened_shift]
    msg.shift_chi2, msg.shift_dof, msg.shift_p_value = verdict.shift.chi2, verdict.shift.dof, verdict.shift.p_value
    msg.gated, msg.pointing_samples, msg.above_level = verdict.gated, verdict.pointing_samples, verdict.above_level
    msg.misplaced, msg.no_main_lobe, msg.inflation = verdict.misplaced, verdict.no_main_lobe, verdict.inflation



def acquisition_message(result: AcquisitionResult, sequence: int) -> Any:
    """AcquisitionSearch from a finished :class:`~hga_pointing.sequencing.acquisition.AcquisitionResult`."""
    from hga_msgs.msg import AcquisitionSearch

    msg = AcquisitionSearch(
        calibration_number=result.calibration_number, found=result.found,
        expected_boom_rad=result.expected_boom_rad, expected_dish_rad=result.expected_dish_rad,
        centre_boom_rad=result.centre_boom_rad, centre_dish_rad=result.centre_dish_rad,
        predicted_level_dbm=result.predicted_level_dbm, threshold_dbm=result.threshold_dbm,
        started_s=result.started_s, ended_s=result.ended_s)
    msg.probe_boom_rad = [p.boom_rad for p in result.probes]
    msg.probe_dish_rad = [p.dish_rad for p in result.probes]
    msg.probe_level_dbm = [p.level_dbm for p in result.probes]
    msg.probe_samples = [p.samples for p in result.probes]
    msg.probe_stage = [p.stage for p in result.probes]
    msg.probe_in_main_lobe = [p.in_main_lobe for p in result.probes]
    return fill_header(msg, result.ended_s, "ground", sequence)


def correction_message(out: CorrectionOut, sequence: int) -> Any:
    """PointingCorrection from the ground loop's :class:`~hga_pointing.estimation.ground_loop.CorrectionOut`."""
    from hga_msgs.msg import PointingCorrection

    msg = PointingCorrection(
        calibration_number=out.calibration_number, days_from_launch=out.days_from_launch,
        solution=PointingCorrection.SOLUTION_PRIMARY if out.solution is Solution.PRIMARY
        else PointingCorrection.SOLUTION_SECONDARY,
        boom_compensation_rad=out.boom_compensation_rad, dish_compensation_rad=out.dish_compensation_rad,
        sigma_dish_rad=out.sigma_dish_rad, sigma_cross_dish_rad=out.sigma_cross_dish_rad,
        ellipse_semimajor_1sigma_rad=out.ellipse_semimajor_1sigma_rad,
        ellipse_semiminor_1sigma_rad=out.ellipse_semiminor_1sigma_rad,
        ellipse_orientation_rad=out.ellipse_orientation_rad,
        worst_case_x_rad=out.worst_case_x_rad, worst_case_s_rad=out.worst_case_s_rad,
    )
    return fill_header(msg, out.time_s, "ground", sequence)


# --- Slew action <-> ApsCommand ----------------------------------------------------

AXIS_CODES = {0: "boom", 1: "dish"}
MODE_CODES = {1: "position", 2: "incremental"}
DIRECTION_CODES = {1: "cw", -1: "ccw"}


def command_from_goal(axis: int, mode: int, target_rad: float, steps: int, direction: int,
                      rate_rad_per_s: float) -> Any:
    """An :class:`~hga_pointing.model.actuator.ApsCommand` from Slew goal fields.

    Raises:
        CommandError: unknown axis, mode or direction code (the ApsAxis checks
            ranges, steps, rates and NaN when the command is issued).
    """
    from hga_pointing.errors import CommandError
    from hga_pointing.model.actuator import ApsCommand

    if axis not in AXIS_CODES:
        raise CommandError(f"Slew goal: unknown axis {axis} (0 = boom, 1 = dish)")
    if mode not in MODE_CODES:
        raise CommandError(f"Slew goal: unknown mode {mode} (1 = position, 2 = incremental)")
    name = AXIS_CODES[axis]
    if MODE_CODES[mode] == "position":
        return ApsCommand.position(name, float(target_rad), float(rate_rad_per_s))
    if direction not in DIRECTION_CODES:
        raise CommandError(f"Slew goal: unknown direction {direction} (1 = cw, -1 = ccw)")
    return ApsCommand.incremental(name, int(steps), DIRECTION_CODES[direction], float(rate_rad_per_s))


def goal_fields(command: Any) -> dict[str, Any]:
    """Slew goal fields of an ApsCommand (the calibration node sends these)."""
    axis = {v: k for k, v in AXIS_CODES.items()}[command.axis]
    mode = {v: k for k, v in MODE_CODES.items()}[command.mode]
    fields: dict[str, Any] = {"axis": axis, "mode": mode, "rate_rad_per_s": float(command.rate_rad_per_s)}
    if command.mode == "position":
        fields["target_rad"] = float(command.target_rad)
    else:
        fields["steps"] = int(command.steps)
        fields["direction"] = {v: k for k, v in DIRECTION_CODES.items()}[command.direction]
    return fields
