"""The memo's Table 3 and Table 4 cells that :mod:`hga_pointing.constants` does not hold.

Used only to print the memo's values next to ours in the report.  The
totals and the X-band residual of Table 4 come from ``constants``
(``MEMO_WORST_CASE_*``, ``MEMO_RESIDUAL_CALIBRATION_ERROR_DEG``); the a
priori column of Table 3 comes from ``config/prior.yaml``.
"""

from __future__ import annotations

from hga_pointing.constants import (
    MEMO_RESIDUAL_CALIBRATION_ERROR_DEG,
    MEMO_WORST_CASE_S_DEG,
    MEMO_WORST_CASE_X_DEG,
)

TableColumn = int | str
"""A memo table column: a calibration number or ``"a_priori"``."""

MEMO_TABLE3: dict[int, dict[str, tuple[float, float]]] = {
    1: {
        "z1": (0.0, 1.5), "z2": (0.7, 1.5), "z3": (-0.1, 0.3), "z4": (11.1, 2.4), "z5": (-6.1, 6.1),
        "z6": (5.5, 3.1), "z7": (20.9, 5.1), "z8": (1.8, 3.4), "z9": (11.4, 2.3), "z10": (90.753, 0.010),
        "z11": (-119.50, 0.27),
    },
    5: {
        "z1": (0.0, 1.5), "z2": (2.7, 1.5), "z3": (-0.1, 0.3), "z4": (10.4, 1.4), "z5": (24.8, 1.9),
        "z6": (1.8, 1.8), "z7": (15.0, 3.6), "z8": (2.5, 3.3), "z9": (5.5, 1.5), "z10": (90.430, 0.006),
        "z11": (-133.39, 0.13),
    },
    11: {
        "z1": (10.4, 1.4), "z2": (18.2, 1.2), "z3": (0.1, 0.3), "z4": (10.4, 0.5), "z5": (3.3, 1.5),
        "z6": (11.1, 1.1), "z7": (35.6, 1.2), "z8": (9.8, 0.2), "z9": (30.0, 0.2), "z10": (90.116, 0.004),
        "z11": (-148.14, 0.10),
    },
}
"""Table 3: (estimated value, 1-sigma) at calibrations 1, 5 and 11, Table 3 units
(mrad; z10 rad^-1; z11 dBm), as printed in the memo."""

TABLE3_CALIBRATIONS: tuple[int, ...] = (1, 5, 11)
"""The calibrations Table 3 shows ("closest to launch, Venus encounter and Mercury encounter")."""

TABLE4_COLUMNS: tuple[TableColumn, ...] = ("a_priori", 1, 2, 4, 5, 7, 8, 9, 10, 11)
"""Table 4's columns."""

_X_LIMIT_CYCLE = (0.28, 0.28, 0.32, 0.37, 0.35, 0.43, 0.43, 0.43, 0.43, 0.37)
_X_BACKLASH = (0.27, 0.27, 0.27, 0.27, 0.27, 0.24, 0.24, 0.22, 0.22, 0.22)
_S_RESIDUAL = (1.87, 0.66, 0.46, 0.38, 0.38, 0.32, 0.89, 0.31, 0.29, 0.29)
_S_PROFILE = (0.90, 0.90, 0.93, 0.95, 0.96, 0.95, 0.95, 0.95, 0.95, 0.95)
_S_UPDATE = (0.46, 0.46, 0.47, 0.47, 0.47, 0.47, 0.47, 0.47, 0.47, 0.47)


def _by_column(values: tuple[float, ...]) -> dict[TableColumn, float]:
    return dict(zip(TABLE4_COLUMNS, values, strict=True))


def _constant(value: float) -> dict[TableColumn, float]:
    return {column: value for column in TABLE4_COLUMNS}


MEMO_TABLE4: dict[str, dict[str, dict[TableColumn, float]]] = {
    "x": {
        "residual calibration error": dict(MEMO_RESIDUAL_CALIBRATION_ERROR_DEG),
        "attitude limit cycle motion": _by_column(_X_LIMIT_CYCLE),
        "backlash": _by_column(_X_BACKLASH),
        "profile approximation / command update": _constant(0.12),
        "command resolution error": _constant(0.09),
        "total": dict(MEMO_WORST_CASE_X_DEG),
    },
    "s": {
        "residual calibration error": _by_column(_S_RESIDUAL),
        "attitude limit cycle motion": _by_column(_X_LIMIT_CYCLE),
        "backlash": _constant(0.27),
        "profile approximation error": _by_column(_S_PROFILE),
        "command update error": _by_column(_S_UPDATE),
        "command resolution error": _constant(0.09),
        "total": dict(MEMO_WORST_CASE_S_DEG),
    },
}
"""Table 4, HGA worst-case pointing (deg), per band, item and column, as printed
in the memo (item names as :meth:`hga_pointing.estimation.budget.BandBudget.items`).

The X-band items add up to the printed totals.  The S-band ones do for the
a priori and calibration 1 columns only; from calibration 2 on the printed
total is 0.07-0.10 deg below the sum of the printed items (the scan's
digits, kept as printed)."""


def memo_table4(band: str, item: str, column: TableColumn) -> float | None:
    """The memo's Table 4 cell, None where the memo has no such column or item."""
    return MEMO_TABLE4.get(band, {}).get(item, {}).get(column)


def memo_table3(calibration: int, parameter: str) -> tuple[float, float] | None:
    """The memo's Table 3 (estimate, 1-sigma) of a calibration, None if not tabulated."""
    return MEMO_TABLE3.get(calibration, {}).get(parameter)
