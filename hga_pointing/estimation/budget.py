"""Worst-case HGA pointing budget, X and S band (memo Table 4, Section V).

"The total pointing error is the sum of all the individual error contributions which can reasonably be
expected to occur": every item is a worst case, in degrees, and the total is their plain sum
(:func:`worst_case_budget` -> :class:`WorstCaseBudget`; :class:`BandBudget` is one band's column).  The items:
residual calibration error (an input; S band adds the S/X boresight separation), attitude limit-cycle
motion (all three axes at their deadband edges, Table 1 chain; :func:`limit_cycle_deviation_rad`),
backlash (:func:`backlash_half_widths_rad`; after the backlash calibration the dish is approached from
the calibrated side of the hysteresis, Fig. 7), profile approximation / command update
(:func:`command_update_rad`) and command resolution (:func:`command_resolution_rad`).  Per-axis gimbal
errors are combined at their worst geometry, hypot(boom, dish), unless ``map_gimbal_terms_to_geometry``
(:func:`gimbal_errors_to_boresight_rad`).

Design notes: docs/design.md, "estimation/budget.py: the worst-case pointing budget".
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hga_pointing.config import BacklashSettings, BudgetSettings, Models
from hga_pointing.constants import (
    ALPHA_X_RAD,
    MEMO_RESIDUAL_CALIBRATION_ERROR_DEG,
    MEMO_WORST_CASE_S_DEG,
    MEMO_WORST_CASE_X_DEG,
    POSITION_MODE_RESOLUTION_RAD,
)
from hga_pointing.errors import HgaError
from hga_pointing.model.frames import BORESIGHT_G, HgaMounting, frame_chain
from hga_pointing.model.pointing import boresight_in_n

TableColumn = int | str
"""A Table 4 column: a calibration number or ``"a_priori"``."""


@dataclass(frozen=True)
class BudgetGeometry:
    """Where the antenna points: mounting and shaft angles, radians."""

    mounting: HgaMounting
    boom_rad: float
    dish_rad: float


def _angle_between(first: NDArray[np.float64], second: NDArray[np.float64]) -> float:
    return float(np.arctan2(np.linalg.norm(np.cross(first, second)), float(first @ second)))


def _boresight_a(geometry: BudgetGeometry, pitch_rad: float, yaw_rad: float, roll_rad: float,
                 alpha_x_rad: float) -> NDArray[np.float64]:
    chain = frame_chain(geometry.mounting, geometry.boom_rad, geometry.dish_rad,
                        pitch_rad, yaw_rad, roll_rad, alpha_x_rad)
    return chain.t50.T @ BORESIGHT_G


def limit_cycle_deviation_rad(
    geometry: BudgetGeometry, deadband_rad: float, alpha_x_rad: float = ALPHA_X_RAD
) -> float:
    """Item 2: largest boresight motion over the 8 deadband corners (Table 4).

    Args:
        geometry: mounting and shaft angles (held fixed; the body moves).
        deadband_rad: half-width of the attitude deadband per axis.
        alpha_x_rad: clock angle of the spacecraft +X axis.
    """
    if not deadband_rad >= 0.0:
        raise HgaError(f"budget: deadband_rad must be >= 0, got {deadband_rad!r}")
    nominal = _boresight_a(geometry, 0.0, 0.0, 0.0, alpha_x_rad)
    return max(
        _angle_between(nominal, _boresight_a(geometry, pitch * deadband_rad, yaw * deadband_rad,
                                             roll * deadband_rad, alpha_x_rad))
        for pitch, yaw, roll in itertools.product((-1.0, 1.0), repeat=3)
    )


def gimbal_errors_to_boresight_rad(
    boom_error_rad: float, dish_error_rad: float, geometry: BudgetGeometry | None = None
) -> float:
    """Worst boresight error from per-axis gimbal errors of the given sizes.

    Args:
        boom_error_rad, dish_error_rad: largest error per axis (>= 0).
        geometry: None for the worst geometry (|cos psi_D| = 1):
            hypot(boom, dish).  Otherwise the largest angle, over the four
            sign corners, between the boresight at the shaft angles and at
            the perturbed ones.
    """
    if not (boom_error_rad >= 0.0 and dish_error_rad >= 0.0):
        raise HgaError(
            f"budget: gimbal errors must be >= 0, got boom {boom_error_rad!r}, dish {dish_error_rad!r}"
        )
    if geometry is None:
        return math.hypot(boom_error_rad, dish_error_rad)
    nominal = boresight_in_n(geometry.boom_rad, geometry.dish_rad)
    return max(
        _angle_between(nominal, boresight_in_n(geometry.boom_rad + sb * boom_error_rad,
                                               geometry.dish_rad + sd * dish_error_rad))
        for sb, sd in itertools.product((-1.0, 1.0), repeat=2)
    )


def command_resolution_rad(
    step_rad: float = POSITION_MODE_RESOLUTION_RAD, geometry: BudgetGeometry | None = None
) -> float:
    """Item 5: half the Position-mode step per axis, combined (memo 0.09 deg)."""
    return gimbal_errors_to_boresight_rad(step_rad / 2.0, step_rad / 2.0, geometry)


def command_update_rad(
    max_step_boom_rad: float, max_step_dish_rad: float, geometry: BudgetGeometry | None = None
) -> float:
    """S-band item 5: half the largest commanded step per axis, combined (memo 0.47 deg)."""
    return gimbal_errors_to_boresight_rad(max_step_boom_rad / 2.0, max_step_dish_rad / 2.0, geometry)


def backlash_half_widths_rad(
    backlash: BacklashSettings,
    calibrated: bool = False,
    settings: BudgetSettings | None = None,
) -> tuple[float, float]:
    """(boom, dish) worst backlash error: half the internal + (remaining) structural width.

    Args:
        backlash: internal and structural widths.
        calibrated: after the backlash calibration, keep only the fractions
            ``settings.structural_backlash_remaining_*`` of the structural part.
        settings: required when ``calibrated``.
    """
    if not calibrated:
        return backlash.total_boom_rad / 2.0, backlash.total_dish_rad / 2.0
    if settings is None:
        raise HgaError("budget: calibrated backlash needs the budget settings (remaining fractions)")
    boom = backlash.internal_rad + settings.structural_backlash_remaining_boom * backlash.structural_boom_rad
    dish = backlash.internal_rad + settings.structural_backlash_remaining_dish * backlash.structural_dish_rad
    return boom / 2.0, dish / 2.0


@dataclass(frozen=True)
class BandBudget:
    """One band's column of Table 4, degrees.

    ``command_update_deg`` is None for X band, where Table 4 lists profile
    approximation and command update as one item (in
    ``profile_approximation_deg``).
    """

    residual_calibration_deg: float
    limit_cycle_deg: float
    backlash_deg: float
    profile_approximation_deg: float
    command_update_deg: float | None
    command_resolution_deg: float

    def items(self) -> tuple[tuple[str, float], ...]:
        """(label, deg) in Table 4 order."""
        rows = [
            ("residual calibration error", self.residual_calibration_deg),
            ("attitude limit cycle motion", self.limit_cycle_deg),
            ("backlash", self.backlash_deg),
        ]
        if self.command_update_deg is None:
            rows.append(("profile approximation / command update", self.profile_approximation_deg))
        else:
            rows.append(("profile approximation error", self.profile_approximation_deg))
            rows.append(("command update error", self.command_update_deg))
        rows.append(("command resolution error", self.command_resolution_deg))
        return tuple(rows)

    @property
    def total_deg(self) -> float:
        """Sum of the items, as the memo adds them."""
        return sum(value for _, value in self.items())


@dataclass(frozen=True)
class WorstCaseBudget:
    """Table 4 for one column, with the memo's numbers alongside (None if unknown)."""

    x_band: BandBudget
    s_band: BandBudget
    column: TableColumn | None = None
    memo_x_total_deg: float | None = None
    memo_s_total_deg: float | None = None
    memo_residual_x_deg: float | None = None


def _deg(angle_rad: float) -> float:
    return math.degrees(angle_rad)


def worst_case_budget(
    geometry: BudgetGeometry,
    residual_calibration_x_rad: float,
    models: Models,
    *,
    backlash_calibrated: bool = False,
    x_profile_and_update_rad: float | None = None,
    s_profile_approximation_rad: float | None = None,
    s_command_update_rad: float | None = None,
    column: TableColumn | None = None,
    alpha_x_rad: float = ALPHA_X_RAD,
) -> WorstCaseBudget:
    """Assemble Table 4's X- and S-band items at one geometry.

    Args:
        geometry: mounting and shaft angles.
        residual_calibration_x_rad: item 1, X band.
        models: ``config/models.yaml`` settings (limit cycle, backlash,
            boresight, profile, budget).
        backlash_calibrated: X-band backlash after the backlash calibration.
        x_profile_and_update_rad: X item 4; default ``profile.x_band_profile_and_update``.
        s_profile_approximation_rad: S item 4; default ``profile.s_band_fit_tolerance``.
        s_command_update_rad: S item 5; default from the largest S-band steps.
        column: Table 4 column whose memo numbers to attach.
        alpha_x_rad: clock angle of the spacecraft +X axis.
    """
    if not residual_calibration_x_rad >= 0.0:
        raise HgaError(f"budget: residual_calibration_x_rad must be >= 0, got {residual_calibration_x_rad!r}")
    gimbal_geometry = geometry if models.budget.map_gimbal_terms_to_geometry else None
    limit_cycle_deg = _deg(limit_cycle_deviation_rad(geometry, models.limit_cycle.deadband_rad, alpha_x_rad))
    resolution_deg = _deg(command_resolution_rad(geometry=gimbal_geometry))
    worst_backlash_deg = _deg(gimbal_errors_to_boresight_rad(
        *backlash_half_widths_rad(models.backlash), gimbal_geometry))
    x_backlash_deg = _deg(gimbal_errors_to_boresight_rad(
        *backlash_half_widths_rad(models.backlash, backlash_calibrated, models.budget), gimbal_geometry))
    profile = models.profile
    if s_command_update_rad is None:
        s_command_update_rad = command_update_rad(
            profile.s_band_max_step_boom_rad, profile.s_band_max_step_dish_rad, gimbal_geometry)
    x_band = BandBudget(
        residual_calibration_deg=_deg(residual_calibration_x_rad),
        limit_cycle_deg=limit_cycle_deg,
        backlash_deg=x_backlash_deg,
        profile_approximation_deg=_deg(
            profile.x_band_profile_and_update_rad if x_profile_and_update_rad is None else x_profile_and_update_rad
        ),
        command_update_deg=None,
        command_resolution_deg=resolution_deg,
    )
    s_band = BandBudget(
        residual_calibration_deg=_deg(residual_calibration_x_rad + models.boresight.s_band_separation_rad),
        limit_cycle_deg=limit_cycle_deg,
        backlash_deg=worst_backlash_deg,
        profile_approximation_deg=_deg(
            profile.s_band_fit_tolerance_rad if s_profile_approximation_rad is None else s_profile_approximation_rad
        ),
        command_update_deg=_deg(s_command_update_rad),
        command_resolution_deg=resolution_deg,
    )
    return WorstCaseBudget(
        x_band=x_band,
        s_band=s_band,
        column=column,
        memo_x_total_deg=MEMO_WORST_CASE_X_DEG.get(column) if column is not None else None,
        memo_s_total_deg=MEMO_WORST_CASE_S_DEG.get(column) if column is not None else None,
        memo_residual_x_deg=MEMO_RESIDUAL_CALIBRATION_ERROR_DEG.get(column) if column is not None else None,
    )
