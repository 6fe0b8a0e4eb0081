"""Tests of the main-lobe pattern, Eqs. (1)-(2)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hga_pointing.constants import MAIN_LOBE_CALIBRATION_DB, S_BAND_HZ, X_BAND_HZ, X_HALF_BEAMWIDTH_3DB_RAD
from hga_pointing.errors import ConfigError
from hga_pointing.model.pattern import (
    DB_PER_LN_AMPLITUDE,
    PATTERN_FLOOR_DB,
    BandPattern,
    band_cone_angle_rad,
    gain_k2_sensitivity_db_rad,
    gain_slope_db_per_rad,
    gain_slope_over_sin_theta,
    gain_terms,
    half_power_half_width_rad,
    main_lobe_angle_rad,
    relative_gain_db,
    signal_dbm,
)

K2_TABLE3_PER_RAD = 90.899
"""Table 3 a priori z10 (not in constants.py; see the helper's report)."""

thetas = st.floats(min_value=0.0, max_value=math.pi, allow_nan=False)
k2s = st.floats(min_value=20.0, max_value=120.0, allow_nan=False)


def test_boresight_gain_is_exactly_zero_db() -> None:
    assert relative_gain_db(0.0, K2_TABLE3_PER_RAD) == 0.0
    assert signal_dbm(0.0, K2_TABLE3_PER_RAD, -130.0) == -130.0


def test_vectorised_and_finite_on_zero_to_pi_including_exact_nulls() -> None:
    grid = np.linspace(0.0, math.pi, 20001)
    nulls = np.arange(1, 20) * math.pi / K2_TABLE3_PER_RAD
    theta = np.concatenate([grid, nulls])
    with np.errstate(all="raise"):
        gain = relative_gain_db(theta, K2_TABLE3_PER_RAD)
        slope = gain_slope_db_per_rad(theta, K2_TABLE3_PER_RAD)
        ratio = gain_slope_over_sin_theta(theta, K2_TABLE3_PER_RAD)
        k2_sens = gain_k2_sensitivity_db_rad(theta, K2_TABLE3_PER_RAD)
    assert gain.shape == theta.shape
    for values in (gain, slope, ratio, k2_sens):
        assert np.all(np.isfinite(values))
    assert np.all(gain <= 0.0)
    assert np.all(gain >= PATTERN_FLOOR_DB)
    np.testing.assert_array_equal(relative_gain_db(nulls, K2_TABLE3_PER_RAD), PATTERN_FLOOR_DB)
    np.testing.assert_array_equal(gain_slope_db_per_rad(nulls, K2_TABLE3_PER_RAD), 0.0)


def test_half_power_half_width_for_table3_k2() -> None:
    half_width = half_power_half_width_rad(K2_TABLE3_PER_RAD)
    amplitude = math.sin(K2_TABLE3_PER_RAD * half_width) / (K2_TABLE3_PER_RAD * half_width)
    assert amplitude**2 == pytest.approx(0.5, abs=1e-14)
    assert math.degrees(half_width) == pytest.approx(0.8771, abs=1e-4)
    # The memo's rounded 0.9 deg (Section I) is within 0.025 deg.
    assert abs(half_width - X_HALF_BEAMWIDTH_3DB_RAD) < math.radians(0.025)


def test_main_lobe_edge_of_calibration_region() -> None:
    edge = main_lobe_angle_rad(MAIN_LOBE_CALIBRATION_DB, K2_TABLE3_PER_RAD)
    assert float(relative_gain_db(edge, K2_TABLE3_PER_RAD)) == pytest.approx(MAIN_LOBE_CALIBRATION_DB, abs=1e-10)
    # "about two degrees from the boresight" (Section II)... the -10 dB point of this k2 is 1.5 deg.
    assert 1.4 < math.degrees(edge) < 1.6


def test_main_lobe_angle_rejects_bad_input() -> None:
    with pytest.raises(ConfigError, match="k2_per_rad"):
        main_lobe_angle_rad(-3.0, 0.0)
    with pytest.raises(ConfigError, match="relative_gain_target_db"):
        main_lobe_angle_rad(1.0, K2_TABLE3_PER_RAD)


@pytest.mark.parametrize("theta_deg", [0.01, 0.05, 0.3, 0.9, 1.5, 2.5])
def test_derivatives_match_central_differences(theta_deg: float) -> None:
    """Analytic d/dtheta and d/dk2 vs 4th-order central differences: rel 1e-7 or abs 1e-10.

    (Near theta = 0 the gain itself, log10(1 - 1e-7), carries ~1e-9 relative
    rounding, which limits the difference quotient, not the analytic value.)
    """
    theta = math.radians(theta_deg)
    k2 = K2_TABLE3_PER_RAD

    def fourth_order(func, x0: float, step: float) -> float:
        return (-func(x0 + 2 * step) + 8 * func(x0 + step) - 8 * func(x0 - step) + func(x0 - 2 * step)) / (12 * step)

    d_theta = fourth_order(lambda t: float(relative_gain_db(t, k2)), theta, 1e-6)
    d_k2 = fourth_order(lambda k: float(relative_gain_db(theta, k)), k2, 1e-4)
    assert float(gain_slope_db_per_rad(theta, k2)) == pytest.approx(d_theta, rel=1e-7, abs=1e-10)
    assert float(gain_k2_sensitivity_db_rad(theta, k2)) == pytest.approx(d_k2, rel=1e-7, abs=1e-10)
    ratio = float(gain_slope_over_sin_theta(theta, k2))
    assert ratio * math.sin(theta) == pytest.approx(float(gain_slope_db_per_rad(theta, k2)), rel=1e-12)


def test_slope_over_sin_theta_limit_at_boresight() -> None:
    limit = -DB_PER_LN_AMPLITUDE * K2_TABLE3_PER_RAD**2 / 3.0
    assert float(gain_slope_over_sin_theta(0.0, K2_TABLE3_PER_RAD)) == pytest.approx(limit, rel=1e-15)
    assert float(gain_slope_over_sin_theta(1e-9, K2_TABLE3_PER_RAD)) == pytest.approx(limit, rel=1e-12)


@settings(max_examples=200, deadline=None)
@given(theta=thetas, k2=k2s)
def test_gain_is_even_and_never_above_boresight(theta: float, k2: float) -> None:
    gain = float(relative_gain_db(theta, k2))
    assert gain <= 0.0
    assert gain == float(relative_gain_db(-theta, k2))


@settings(max_examples=200, deadline=None)
@given(theta=thetas, k2=k2s)
def test_scalar_fast_path_matches_array_functions(theta: float, k2: float) -> None:
    """gain_terms equals the vectorised functions to 1e-12 relative (or 1e-9 absolute)."""
    gain, ratio, k2_sens = gain_terms(theta, k2)
    assert gain == pytest.approx(float(relative_gain_db(theta, k2)), rel=1e-12, abs=1e-12)
    assert ratio == pytest.approx(float(gain_slope_over_sin_theta(theta, k2)), rel=1e-12, abs=1e-9)
    assert k2_sens == pytest.approx(float(gain_k2_sensitivity_db_rad(theta, k2)), rel=1e-12, abs=1e-12)


def test_x_band_pattern_uses_k2_and_zeta() -> None:
    x_band = BandPattern.x_band(K2_TABLE3_PER_RAD)
    np.testing.assert_array_equal(x_band.boresight_g(), [0.0, 0.0, 1.0])
    assert x_band.frequency_hz == X_BAND_HZ
    direction = np.array([math.sin(0.01), 0.0, math.cos(0.01)])
    assert float(x_band.cone_angle_rad(direction)) == pytest.approx(0.01, abs=1e-15)
    assert float(x_band.signal_dbm(direction, -130.0)) == pytest.approx(
        -130.0 + float(relative_gain_db(0.01, K2_TABLE3_PER_RAD)), abs=1e-12
    )


def test_s_band_pattern_is_scaled_by_frequency_and_tilted() -> None:
    offset_x, offset_y = 2.0e-3, -3.0e-3
    s_band = BandPattern.s_band(K2_TABLE3_PER_RAD, offset_x, offset_y)
    assert s_band.k2_per_rad == pytest.approx(K2_TABLE3_PER_RAD * S_BAND_HZ / X_BAND_HZ, rel=1e-15)
    x_width = half_power_half_width_rad(K2_TABLE3_PER_RAD)
    assert s_band.half_power_half_width_rad() / x_width == pytest.approx(X_BAND_HZ / S_BAND_HZ, rel=1e-12)
    boresight = s_band.boresight_g()
    assert np.linalg.norm(boresight) == pytest.approx(1.0, abs=1e-15)
    # Small-angle form (oy, -ox, 1), second-order residual.
    np.testing.assert_allclose(boresight, [offset_y, -offset_x, 1.0], atol=2e-5)
    assert float(s_band.cone_angle_rad(boresight)) == pytest.approx(0.0, abs=1e-15)
    zeta_angle = float(band_cone_angle_rad(np.array([0.0, 0.0, 1.0]), s_band))
    assert zeta_angle == pytest.approx(math.hypot(offset_x, offset_y), rel=1e-5)


def test_band_cone_angle_vectorises_over_directions() -> None:
    x_band = BandPattern.x_band(K2_TABLE3_PER_RAD)
    angles = np.array([0.0, 0.01, 0.5, math.pi])
    directions = np.stack([np.sin(angles), np.zeros(4), np.cos(angles)], axis=-1)
    np.testing.assert_allclose(x_band.cone_angle_rad(directions), angles, atol=1e-15)


def test_band_pattern_rejects_bad_constants() -> None:
    with pytest.raises(ConfigError, match="k2_per_rad must be positive"):
        BandPattern.x_band(0.0)
    with pytest.raises(ConfigError, match="offset_x_rad must be finite"):
        BandPattern.s_band(K2_TABLE3_PER_RAD, math.nan, 0.0)
