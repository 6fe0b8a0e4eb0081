"""Tests of the predicted link level (hga_pointing.model.link)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hga_pointing.config import load_models
from hga_pointing.constants import S_BAND_HZ, X_BAND_HZ
from hga_pointing.errors import HgaError
from hga_pointing.model.link import LinkModel, constant_for_level, space_loss_db

CALIBRATION_1_RANGE_M = 7.2567e9
"""Earth range at day 19 from hga_pointing.model.trajectory (the anchor of the X constant)."""
TABLE_3_Z11_CAL1_DBM = -119.50


def shipped_link() -> LinkModel:
    link = load_models().link
    return LinkModel(link.x_band_constant_dbm, link.s_band_constant_dbm)


def test_space_loss_by_hand() -> None:
    # 1 AU at X band: 20 log10(4 pi 1.496e11 m / (c / 8.415 GHz)).
    wavelength_m = 299_792_458.0 / X_BAND_HZ
    expected = 20.0 * math.log10(4.0 * math.pi * 1.496e11 / wavelength_m)
    assert float(space_loss_db(1.496e11, X_BAND_HZ)) == pytest.approx(expected, abs=1e-9)
    assert expected == pytest.approx(274.45, abs=0.01)


def test_shipped_constant_reproduces_table_3_at_calibration_1() -> None:
    predicted = shipped_link().predicted_x_dbm(CALIBRATION_1_RANGE_M)
    assert predicted == pytest.approx(TABLE_3_Z11_CAL1_DBM, abs=0.01)


def test_constant_for_level_round_trips() -> None:
    constant = constant_for_level(-130.0, 2.6e10, X_BAND_HZ)
    assert LinkModel(constant, 0.0).predicted_x_dbm(2.6e10) == pytest.approx(-130.0, abs=1e-10)


@given(st.floats(min_value=1e8, max_value=1e12), st.floats(min_value=1.01, max_value=100.0))
def test_twenty_db_per_decade_of_range(range_m: float, ratio: float) -> None:
    link = shipped_link()
    drop = link.predicted_x_dbm(range_m) - link.predicted_x_dbm(range_m * ratio)
    assert drop == pytest.approx(20.0 * math.log10(ratio), abs=1e-9)


def test_s_band_has_its_own_constant_and_frequency() -> None:
    link = LinkModel(x_band_constant_dbm=100.0, s_band_constant_dbm=100.0)
    difference = link.predicted_s_dbm(5e9) - link.predicted_x_dbm(5e9)
    assert difference == pytest.approx(20.0 * math.log10(X_BAND_HZ / S_BAND_HZ), abs=1e-9)
    shifted = LinkModel(x_band_constant_dbm=100.0, s_band_constant_dbm=103.0)
    assert shifted.predicted_s_dbm(5e9) - link.predicted_s_dbm(5e9) == pytest.approx(3.0, abs=1e-12)


def test_vectorised_and_absolute_z11() -> None:
    link = shipped_link()
    ranges = np.array([7.2567e9, 2.6e10, 1.2e11])
    levels = link.predicted_x_dbm(ranges)
    assert isinstance(levels, np.ndarray) and levels.shape == (3,)
    assert np.all(np.diff(levels) < 0.0)
    assert link.absolute_z11_dbm(0.3, CALIBRATION_1_RANGE_M) == pytest.approx(-119.20, abs=0.01)


@pytest.mark.parametrize("bad_range", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_range_refused(bad_range: float) -> None:
    with pytest.raises(HgaError, match="range_m must be finite and > 0"):
        shipped_link().predicted_x_dbm(bad_range)


def test_bad_constant_refused() -> None:
    with pytest.raises(HgaError, match="x_band_constant_dbm must be a finite number"):
        LinkModel(float("nan"), 130.0)
