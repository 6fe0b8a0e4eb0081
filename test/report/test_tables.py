"""Table 3 / Table 4 rendering and the Markdown read-back (hga_pointing.report.tables)."""

from __future__ import annotations

import numpy as np
import pytest

from hga_pointing.constants import MEMO_RESIDUAL_CALIBRATION_ERROR_DEG, MEMO_WORST_CASE_S_DEG
from hga_pointing.model.error_model import PARAMETER_NAMES
from hga_pointing.report.figures import last_motion_sign
from hga_pointing.report.memo_tables import MEMO_TABLE3, MEMO_TABLE4, TABLE4_COLUMNS
from hga_pointing.report.tables import (
    fmt,
    parse_markdown_tables,
    table3_calibrations,
    table3_columns,
    table3_markdown,
    table4_columns,
    table4_markdown,
)
from hga_pointing.report.traces import slew_windows_from_moving


def _cal(number: int, value: float) -> dict:
    table = {n: value for n in PARAMETER_NAMES}
    items = {"x": {"residual calibration error": 0.1, "backlash": 0.25}, "s": {"backlash": 0.3}}
    return {"number": number, "day": float(number * 10), "estimate": table, "sigma": table, "truth": table,
            "worst_case_items_deg": items, "worst_case_pointing_deg": {"x": 0.35, "s": 0.3}}


def test_fmt_fixed_decimals_and_missing() -> None:
    assert fmt(1.23456, 3) == "1.235"
    assert fmt(-0.00001, 3) == "0.000"
    assert fmt(None, 2) == "-"
    assert fmt(float("nan"), 2) == "-"


def test_table3_picks_memo_calibrations_plus_first_and_last() -> None:
    cals = [_cal(n, 1.0) for n in (1, 2, 4, 5, 7, 8, 9, 10, 11)]
    assert [c["number"] for c in table3_calibrations(cals)] == [1, 5, 11]
    assert [c["number"] for c in table3_calibrations(cals[1:4])] == [2, 5]
    assert table3_calibrations([]) == []


def test_table3_round_trip_and_memo_columns() -> None:
    campaign = {"calibrations": [_cal(5, 2.5)]}
    columns = table3_columns(campaign, np.zeros(11), np.eye(11) * 1e-6)
    tables = parse_markdown_tables(table3_markdown(columns))
    rows = {r["parameter"]: r for r in tables["Table 3: Calibration 5 (day 50)"]}
    assert rows["z5"]["estimate"] == "2.5000"
    assert float(rows["z5"]["memo estimate"]) == MEMO_TABLE3[5]["z5"][0] == 24.8
    assert float(rows["z5"]["estimate - memo"]) == pytest.approx(2.5 - 24.8, abs=5e-5)
    prior = {r["parameter"]: r for r in tables["Table 3: A priori"]}
    assert prior["z1"]["1-sigma"] == "1.0000"  # sqrt(1e-6 rad^2) = 1 mrad
    assert prior["z1"]["truth"] == "-"


def test_table4_long_format_with_memo_and_missing_columns() -> None:
    campaign = {"calibrations": [_cal(3, 0.0)], "summary": {}}
    md = table4_markdown(table4_columns(campaign))
    tables = parse_markdown_tables(md)
    total = tables["Table 4: total worst-case pointing (deg)"]
    assert total == [{"calibration": "3", "X ours": "0.350", "X memo": "-", "X ours - memo": "-",
                      "S ours": "0.300", "S memo": "-", "S ours - memo": "-"}]
    assert [r["item"] for r in tables["Table 4: X-band items (deg)"]] == ["residual calibration error", "backlash"]


def test_memo_table4_items_as_transcribed_against_its_totals() -> None:
    """X band: items sum to the printed totals (0.005 deg).  S band: so do the a priori and
    calibration 1 columns; from calibration 2 on the printed total is 0.07-0.10 deg below the
    sum of the printed items (as the memo prints them; noted in memo_tables)."""
    for column in TABLE4_COLUMNS:
        x_items = sum(v[column] for k, v in MEMO_TABLE4["x"].items() if k != "total")
        assert x_items == pytest.approx(MEMO_TABLE4["x"]["total"][column], abs=0.005), column
        s_items = sum(v[column] for k, v in MEMO_TABLE4["s"].items() if k != "total")
        s_excess = s_items - MEMO_TABLE4["s"]["total"][column]
        if column in ("a_priori", 1):
            assert s_excess == pytest.approx(0.0, abs=0.005), column
        else:
            assert 0.065 <= s_excess <= 0.105, (column, s_excess)
    assert MEMO_TABLE4["x"]["residual calibration error"] == MEMO_RESIDUAL_CALIBRATION_ERROR_DEG
    assert MEMO_TABLE4["s"]["total"] == MEMO_WORST_CASE_S_DEG


def test_slew_windows_from_moving_flags() -> None:
    times = np.arange(10.0)
    moving = np.array([0, 0, 1, 1, 0, 0, 0, 1, 0, 0], dtype=bool)
    assert slew_windows_from_moving(times, moving) == [(1.0, 4.0), (6.0, 8.0)]
    assert slew_windows_from_moving(times[:3], moving[:3]) == [(1.0, 2.0)]


def test_last_motion_sign_carries_the_side() -> None:
    np.testing.assert_array_equal(last_motion_sign(np.array([0.0, 0.0, 1.0, 1.0, 0.5, 0.5])),
                                  [0, 0, 1, 1, -1, -1])


def test_longest_run_drops_samples_before_a_clock_jump() -> None:
    from hga_pointing.report.traces import longest_run

    times = [0.0, 5.0, 1000.0, 1005.0, 1010.0, 1015.0, 5000.0]
    assert longest_run(times) == (1000.0, 1015.0)
    assert longest_run([3.0]) == (3.0, 3.0)
