"""Tests of the Table 4 worst-case budget (hga_pointing.estimation.budget)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hga_pointing.config import load_models
from hga_pointing.constants import DEG, LIMIT_CYCLE_DEADBAND_RAD, MEMO_WORST_CASE_X_DEG
from hga_pointing.errors import HgaError
from hga_pointing.estimation.budget import (
    BudgetGeometry,
    backlash_half_widths_rad,
    command_resolution_rad,
    command_update_rad,
    gimbal_errors_to_boresight_rad,
    limit_cycle_deviation_rad,
    worst_case_budget,
)
from hga_pointing.model.frames import HgaMounting

MOUNTING = HgaMounting(np.radians(30.0), np.radians(100.0))
MODELS = load_models()


def geometries():
    return st.builds(
        lambda boom, dish: BudgetGeometry(MOUNTING, boom, dish),
        st.floats(0.0, math.radians(255.0)), st.floats(math.radians(-4.5), math.radians(184.5)),
    )


def test_command_resolution_is_memo_0p09() -> None:
    assert math.degrees(command_resolution_rad()) == pytest.approx(0.088, abs=0.001)


def test_s_band_command_update_is_memo_0p47() -> None:
    update = command_update_rad(MODELS.profile.s_band_max_step_boom_rad, MODELS.profile.s_band_max_step_dish_rad)
    assert math.degrees(update) == pytest.approx(0.47, abs=0.005)


@settings(max_examples=60, deadline=None)
@given(geometries())
def test_limit_cycle_term_in_memo_range(geometry: BudgetGeometry) -> None:
    term_deg = math.degrees(limit_cycle_deviation_rad(geometry, LIMIT_CYCLE_DEADBAND_RAD))
    assert 0.25 <= term_deg <= 0.44
    # Tighter: |w x b| over the corners lies in [sqrt(2), sqrt(3)] x 0.25 deg (+ 2nd order).
    assert math.sqrt(2.0) * 0.25 - 1e-3 <= term_deg <= math.sqrt(3.0) * 0.25 + 1e-3


def test_backlash_worst_and_calibrated() -> None:
    worst = gimbal_errors_to_boresight_rad(*backlash_half_widths_rad(MODELS.backlash))
    assert math.degrees(worst) == pytest.approx(math.hypot(0.205, 0.13), abs=1e-9)
    calibrated = gimbal_errors_to_boresight_rad(
        *backlash_half_widths_rad(MODELS.backlash, calibrated=True, settings=MODELS.budget))
    assert math.degrees(calibrated) == pytest.approx(0.22, abs=0.005)
    with pytest.raises(HgaError, match="needs the budget settings"):
        backlash_half_widths_rad(MODELS.backlash, calibrated=True)


@settings(max_examples=40, deadline=None)
@given(geometries(), st.floats(0.0, 0.01), st.floats(0.0, 0.01))
def test_mapped_gimbal_error_never_exceeds_the_worst_geometry(geometry, boom_error, dish_error) -> None:
    mapped = gimbal_errors_to_boresight_rad(boom_error, dish_error, geometry)
    worst = gimbal_errors_to_boresight_rad(boom_error, dish_error)
    assert mapped <= worst + 1e-12
    # A boom error moves the beam by |cos dish| times itself (small-angle, 1e-3 relative).
    expected = math.hypot(boom_error * math.cos(geometry.dish_rad), dish_error)
    assert mapped == pytest.approx(expected, rel=2e-2, abs=1e-9)


@settings(max_examples=20, deadline=None)
@given(geometries(), st.floats(0.0, 2.0), st.booleans())
def test_totals_are_sums(geometry: BudgetGeometry, residual_deg: float, calibrated: bool) -> None:
    budget = worst_case_budget(geometry, residual_deg * DEG, MODELS, backlash_calibrated=calibrated)
    for band in (budget.x_band, budget.s_band):
        assert band.total_deg == pytest.approx(sum(value for _, value in band.items()), abs=1e-12)
    x = budget.x_band
    assert x.total_deg == pytest.approx(
        x.residual_calibration_deg + x.limit_cycle_deg + x.backlash_deg
        + x.profile_approximation_deg + x.command_resolution_deg, abs=1e-12)
    assert len(budget.s_band.items()) == 6 and len(x.items()) == 5


def test_calibration_11_column_side_by_side() -> None:
    geometry = BudgetGeometry(MOUNTING, 1.0, 0.3)
    budget = worst_case_budget(geometry, 0.07 * DEG, MODELS, backlash_calibrated=True, column=11)
    assert budget.memo_x_total_deg == MEMO_WORST_CASE_X_DEG[11]
    assert budget.memo_residual_x_deg == 0.07
    x, s = budget.x_band, budget.s_band
    assert x.residual_calibration_deg == pytest.approx(0.07, abs=1e-12)
    assert s.residual_calibration_deg - x.residual_calibration_deg == pytest.approx(0.22, abs=0.005)
    assert x.profile_approximation_deg == pytest.approx(0.12, abs=1e-12)
    assert x.command_update_deg is None
    assert s.limit_cycle_deg == x.limit_cycle_deg
    assert s.backlash_deg > x.backlash_deg  # S band never profits from the backlash calibration
    assert x.total_deg == pytest.approx(budget.memo_x_total_deg, abs=0.1)


def test_mapping_to_geometry_shrinks_gimbal_terms() -> None:
    mapped_models = dataclasses.replace(
        MODELS, budget=dataclasses.replace(MODELS.budget, map_gimbal_terms_to_geometry=True))
    geometry = BudgetGeometry(MOUNTING, 1.0, math.radians(150.0))
    mapped = worst_case_budget(geometry, 0.0, mapped_models)
    worst = worst_case_budget(geometry, 0.0, MODELS)
    assert mapped.x_band.backlash_deg < worst.x_band.backlash_deg
    assert mapped.x_band.command_resolution_deg < worst.x_band.command_resolution_deg
    assert mapped.x_band.limit_cycle_deg == worst.x_band.limit_cycle_deg


def test_negative_inputs_refused() -> None:
    with pytest.raises(HgaError, match="residual_calibration_x_rad must be >= 0"):
        worst_case_budget(BudgetGeometry(MOUNTING, 1.0, 0.3), -0.01, MODELS)
    with pytest.raises(HgaError, match="gimbal errors must be >= 0"):
        gimbal_errors_to_boresight_rad(-1e-3, 0.0)
