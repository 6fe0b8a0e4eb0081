"""The live line of hga-monitor, from message-like objects."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from hga_pointing.constants import MRAD
from hga_pointing.monitoring.live_line import format_live_line, parameter_si, phase_names


class FakeStatus:
    PHASE_IDLE = 0
    PHASE_PATTERN = 3
    phase = 3  # not a constant: lower case


NAMES = phase_names(FakeStatus)


def params(z_rad: list[float], z10: float, z11: float) -> SimpleNamespace:
    return SimpleNamespace(z1_to_z9_rad=z_rad, z10_per_rad=z10, z11_dbm=z11)


ESTIMATE = SimpleNamespace(
    calibration_number=4, final=False, samples_used=318, samples_rejected=3,
    value=params([0.0] * 6 + [1.5 * MRAD, -0.75 * MRAD, 0.5 * MRAD], 1.75, -129.5),
    sigma=params([0.0] * 6 + [0.25 * MRAD, 0.125 * MRAD, 0.375 * MRAD], 0.25, 0.5))
STATUS = SimpleNamespace(phase=3, calibration_number=4, calibration_index=2, calibrations_total=9, point_index=12,
                         points_total=40, samples_accepted=300, samples_rejected=2)
AGC = SimpleNamespace(valid=True, signal_dbm=-131.25, invalid_reason="")


def test_phase_names_come_from_the_constants() -> None:
    assert NAMES == {0: "IDLE", 3: "PATTERN"}


def test_full_line() -> None:
    assert format_live_line(status=STATUS, estimate=ESTIMATE, agc_x=AGC, names=NAMES) == (
        "cal 4 (2/9) PATTERN pt 12/40 | samples 318 used 3 rej | X -131.25 dBm | "
        "z7 +1.500+/-0.250 z8 -0.750+/-0.125 z9 +0.500+/-0.375 mrad")


def test_parameters_in_table3_units_grouped_by_unit() -> None:
    line = format_live_line(estimate=ESTIMATE, parameters=("z7", "z10", "z11"))
    assert line.endswith("z7 +1.500+/-0.250 mrad z10 +1.750+/-0.250 rad^-1 z11 -129.500+/-0.500 dBm")
    assert parameter_si(ESTIMATE.value, "z9") == pytest.approx(0.5 * MRAD, abs=1e-15)


def test_missing_parts_show_dashes_and_status_counts_stand_in_for_the_estimate() -> None:
    assert format_live_line() == "cal -- -- | samples -- | X -- dBm | z7 -- z8 -- z9 -- mrad"
    assert format_live_line(status=STATUS, names=NAMES, parameters=()) == (
        "cal 4 (2/9) PATTERN pt 12/40 | samples 300 used 2 rej | X -- dBm")
    assert format_live_line(estimate=ESTIMATE, parameters=()).startswith("cal 4 -- | samples 318 used 3 rej")


def test_invalid_agc_final_estimate_and_unknown_phase() -> None:
    final = SimpleNamespace(**{**vars(ESTIMATE), "final": True})
    line = format_live_line(status=SimpleNamespace(**{**vars(STATUS), "phase": 9}), estimate=final,
                            agc_x=SimpleNamespace(valid=False, signal_dbm=0.0, invalid_reason="out of lock"),
                            names=NAMES, parameters=())
    assert line == "cal 4 (2/9) phase 9 pt 12/40 | samples 318 used 3 rej | X invalid (out of lock) | final"


def test_unknown_parameter_is_refused() -> None:
    with pytest.raises(KeyError, match="parameter 'z12' is not one of z1, z2"):
        format_live_line(parameters=("z12",))
    with pytest.raises(KeyError, match="parameter 'k2' is not one of"):
        parameter_si(ESTIMATE.value, "k2")
