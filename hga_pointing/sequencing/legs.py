"""Where the sequencer sends the antenna, and how long the slews take (memo Section IV), pure Python.

:func:`build_pattern` lays a calibration's pattern (the initial box, Fig. 5, or the revised pattern,
Figs. 6-7, from sequencing/patterns.py) around the expected Earth direction, which
:func:`expected_direction` predicts: the compensated angles of Fig. 9 with an estimate, the nominal
angles without one.  :func:`approach_legs` are the Position Mode slews that leave an axis at a target
approached from a given side (the backlash side of Fig. 7: the pattern's set-up/approach legs, which
the recovery flies too); :func:`slew_bound_s` and :func:`legs_duration_s` bound how long slews take.
Angles are in the pot (telemetry) frame.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from hga_pointing.config import Pattern
from hga_pointing.constants import (
    ACTUATOR_BACKLASH_RAD,
    INCREMENTAL_STEP_RAD,
    SLEW_RATE_HIGH_RAD_PER_S,
    SLEW_RATE_LOW_RAD_PER_S,
)
from hga_pointing.model.actuator import RANGE_RAD, ApsCommand
from hga_pointing.model.compensation import compensated_angles
from hga_pointing.model.frames import HgaMounting
from hga_pointing.model.pointing import Solution, direction_in_n, nominal_solutions
from hga_pointing.records import GimbalRecord, NavRecord
from hga_pointing.sequencing.acquisition import on_position_grid
from hga_pointing.sequencing.actions import CalibrationPlan, SequencerConfig
from hga_pointing.sequencing.patterns import (
    COMMAND_MARGIN_S,
    PRELOAD_RAD,
    CalibrationPattern,
    PatternPoint,
    half_size_of,
    initial_box_pattern,
    revised_backlash_pattern,
    shortened,
)


def build_pattern(pattern: str, expected_boom_rad: float, expected_dish_rad: float,
                  config: SequencerConfig | None = None, half_size_rad: float | None = None) -> CalibrationPattern:
    """The pattern a calibration flies around the expected Earth direction (half-size: the memo's
    unless given)."""
    conf = config or SequencerConfig()
    if pattern == Pattern.INITIAL_BOX.value:
        built = initial_box_pattern(expected_boom_rad, expected_dish_rad, half_size_of(pattern, half_size_rad))
    elif pattern == Pattern.REVISED_BACKLASH.value:
        built = revised_backlash_pattern(expected_boom_rad, expected_dish_rad, half_size_of(pattern, half_size_rad))
    else:
        raise ValueError(f"unknown pattern {pattern!r}")
    if conf.shortened_points is not None:
        built = shortened(built, conf.shortened_points, conf.shortened_dwell_s)
    return built


def pattern_points(pattern: str, config: SequencerConfig | None = None,
                   half_size_rad: float | None = None) -> dict[int, PatternPoint]:
    """Point index -> point (use, approach sides, backlash axis) of a pattern.

    These do not depend on the expected direction, so a bag reduction can
    rebuild them from the pattern's name and half-size alone.
    """
    built = build_pattern(pattern, 1.0, 0.5, config, half_size_rad)
    return {p.index: p for p in built.points if p.index > 0}


def plan_pattern(plan: CalibrationPlan, config: SequencerConfig | None = None) -> CalibrationPattern:
    """The pattern ``plan`` flies: its name and half-size about its expected direction."""
    return build_pattern(plan.pattern, plan.expected_boom_rad, plan.expected_dish_rad, config, plan.half_size_rad)


def expected_direction(
    mounting: HgaMounting, nav: NavRecord, solution: Solution, estimate: NDArray[np.float64] | None,
    backlash_boom_rad: float = 0.0, backlash_dish_rad: float = 0.0,
) -> tuple[float, float, bool]:
    """Boom/dish (pot frame) that point the boresight at Earth, per the ground's knowledge.

    With an estimate, the compensated angles of Fig. 9; the pointing points are
    approached clockwise, so the antenna lags the shaft by half the estimated
    external backlash, which is added back.  Without one, the nominal angles.
    """
    if estimate is not None:
        angles = compensated_angles(estimate, mounting, nav.earth_unit_a_array, nav.beta_s_rad, solution)
        return angles.boom_rad + 0.5 * backlash_boom_rad, angles.dish_rad + 0.5 * backlash_dish_rad, True
    primary, secondary = nominal_solutions(direction_in_n(mounting, nav.earth_unit_a_array))
    angles = primary if solution is Solution.PRIMARY else secondary
    return angles.boom_rad, angles.dish_rad, False


def flown_direction(
    mounting: HgaMounting, nav: NavRecord, solution: Solution, last_solution: Solution | None,
    estimate: NDArray[np.float64] | None, backlash_rad: tuple[float, float], reset_at_flip_flop: bool,
) -> tuple[float, float, bool]:
    """The direction a calibration is flown about: :func:`expected_direction`, except that the
    first calibration in a new solution flies from the nominal angles when the flip-flop policy
    throws out the primary-solution compensation (memo Section V, Fig. 9).

    The sequencer flies it and the planner predicts it: one rule for both.
    """
    flipped = last_solution is not None and solution is not last_solution
    use_estimate = None if (flipped and reset_at_flip_flop) else estimate
    return expected_direction(mounting, nav, solution, use_estimate, *backlash_rad)


def _axis_angle(gimbal: GimbalRecord, axis: str) -> float:
    return gimbal.boom_rad if axis == "boom" else gimbal.dish_rad


def _axis_moving(gimbal: GimbalRecord, axis: str) -> bool:
    return gimbal.boom_moving if axis == "boom" else gimbal.dish_moving


def slew_bound_s(command: ApsCommand, angle_rad: float | None) -> float:
    """Upper bound of a slew's duration, s, from the axis angle at issue (None: unknown).

    Position Mode: the distance plus the internal backlash taken up at the
    rate (the whole axis range when the start is unknown); Incremental Mode:
    the steps at the rate.
    """
    rate = command.rate_rad_per_s
    if command.mode == "incremental":
        return float(command.steps or 0) * INCREMENTAL_STEP_RAD / rate
    low, high = RANGE_RAD[command.axis]
    if angle_rad is None or command.target_rad is None or not math.isfinite(angle_rad):
        distance = high - low
    else:
        distance = abs(command.target_rad - angle_rad)
    return (distance + ACTUATOR_BACKLASH_RAD) / rate


def approach_legs(axis: str, target_rad: float, side: int) -> list[ApsCommand]:
    """Position Mode slews that leave ``axis`` at ``target_rad`` approached from ``side``.

    The pattern's set-up/approach legs (sequencing/patterns.py): for side +1
    (clockwise) dip the preload below the target at the high rate and come up
    at the low rate; for -1 overshoot above and come down; for 0 (the
    pattern does not care) one slew at the high rate.  A dip that would leave
    the axis range is left out (one slew at the low rate).
    """
    target = on_position_grid(target_rad)
    if side == 0:
        return [ApsCommand.position(axis, target, SLEW_RATE_HIGH_RAD_PER_S)]
    dip = on_position_grid(target - side * PRELOAD_RAD)
    low, high = RANGE_RAD[axis]
    if not low <= dip <= high:
        return [ApsCommand.position(axis, target, SLEW_RATE_LOW_RAD_PER_S)]
    return [ApsCommand.position(axis, dip, SLEW_RATE_HIGH_RAD_PER_S),
            ApsCommand.position(axis, target, SLEW_RATE_LOW_RAD_PER_S)]


def legs_duration_s(legs: list[ApsCommand], angle_rad: float) -> float:
    """Nominal duration of consecutive legs on one axis, with the pattern's command margin."""
    total, angle = 0.0, angle_rad
    for leg in legs:
        total += slew_bound_s(leg, angle) + COMMAND_MARGIN_S
        angle = leg.target_rad if leg.target_rad is not None else angle
    return total


__all__ = [
    "approach_legs",
    "build_pattern",
    "expected_direction",
    "flown_direction",
    "legs_duration_s",
    "pattern_points",
    "slew_bound_s",
]
