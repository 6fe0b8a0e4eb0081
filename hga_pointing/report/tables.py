"""Table 3 and Table 4 of the memo, from a campaign's results, as Markdown.

Every number printed comes from the source data unchanged except for
rounding to a fixed number of decimals (:data:`TABLE3_DECIMALS`,
:data:`TABLE4_DECIMALS`); the memo's values sit in the adjacent columns and
the difference is ours minus the memo's.  :func:`parse_markdown_tables`
reads the tables back (the tests use it to check every cell).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from hga_pointing.model.error_model import PARAMETER_NAMES, PARAMETERS, to_table_units
from hga_pointing.report.memo_tables import (
    TABLE3_CALIBRATIONS,
    TableColumn,
    memo_table3,
    memo_table4,
)

TABLE3_DECIMALS = 4
"""Decimals of every Table 3 cell."""
TABLE4_DECIMALS = 3
"""Decimals of every Table 4 cell (deg)."""
MISSING = "-"
"""Printed where a value does not exist (e.g. the memo has no such column)."""

BANDS = ("x", "s")


@dataclass(frozen=True)
class Table3Column:
    """One column group of Table 3: estimate and 1-sigma per parameter, Table 3 units."""

    title: str
    calibration: TableColumn
    estimate: dict[str, float]
    sigma: dict[str, float]
    truth: dict[str, float] | None


def fmt(value: float | None, decimals: int) -> str:
    """A table cell: fixed decimals, :data:`MISSING` for None or NaN."""
    if value is None or not math.isfinite(value):
        return MISSING
    text = f"{value:.{decimals}f}"
    return "0." + "0" * decimals if text == "-0." + "0" * decimals else text


def a_priori_column(prior_mean_si: np.ndarray, prior_cov_si: np.ndarray) -> Table3Column:
    """Table 3's a priori column from ``config/prior.yaml`` (SI in, Table 3 units out)."""
    mean = to_table_units(prior_mean_si)
    sigma = to_table_units(np.sqrt(np.diag(prior_cov_si)))
    return Table3Column("A priori", "a_priori", dict(zip(PARAMETER_NAMES, map(float, mean), strict=True)),
                        dict(zip(PARAMETER_NAMES, map(float, sigma), strict=True)), None)


def table3_calibrations(calibrations: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The calibrations to tabulate: the memo's 1, 5, 11 where present, the first, and the last."""
    if not calibrations:
        return []
    ends = {id(calibrations[0]), id(calibrations[-1])}
    return [c for c in calibrations if c["number"] in TABLE3_CALIBRATIONS or id(c) in ends]


def table3_columns(campaign: dict[str, Any], prior_mean_si: np.ndarray,
                   prior_cov_si: np.ndarray) -> list[Table3Column]:
    """The a priori column and one per tabulated calibration (Table 3)."""
    columns = [a_priori_column(prior_mean_si, prior_cov_si)]
    for cal in table3_calibrations(campaign.get("calibrations", [])):
        columns.append(Table3Column(f"Calibration {cal['number']} (day {cal['day']:g})", int(cal["number"]),
                                    dict(cal["estimate"]), dict(cal["sigma"]), dict(cal.get("truth") or {})))
    return columns


def _memo_a_priori(prior: Table3Column, parameter: str) -> tuple[float, float]:
    # The memo's a priori column is config/prior.yaml (Table 3 transcribed there).
    return prior.estimate[parameter], prior.sigma[parameter]


def table3_markdown(columns: list[Table3Column]) -> str:
    """Table 3 as one Markdown table per column group."""
    d = TABLE3_DECIMALS
    out: list[str] = []
    prior = columns[0]
    for column in columns:
        out.append(f"### Table 3: {column.title}\n")
        out.append("| parameter | unit | estimate | 1-sigma | memo estimate | memo 1-sigma | "
                   "estimate - memo | truth |")
        out.append("|---|---|---:|---:|---:|---:|---:|---:|")
        for info in PARAMETERS:
            name = info.name
            if column.calibration == "a_priori":
                memo = _memo_a_priori(prior, name)
            else:
                memo = memo_table3(int(column.calibration), name)
            est, sig = column.estimate[name], column.sigma[name]
            diff = None if memo is None else est - memo[0]
            truth = None if column.truth is None else column.truth.get(name)
            out.append(f"| {name} | {info.table_unit} | {fmt(est, d)} | {fmt(sig, d)} | "
                       f"{fmt(None if memo is None else memo[0], d)} | {fmt(None if memo is None else memo[1], d)} | "
                       f"{fmt(diff, d)} | {fmt(truth, d)} |")
        out.append("")
    return "\n".join(out)


def taught_markdown(calibrations: list[dict[str, Any]]) -> str:
    """Beside Table 3: per calibration, each parameter's sigma after the pass over its sigma
    before it (:mod:`hga_pointing.estimation.information`), the information of the whole pass,
    and the parameters it could not observe.  Empty when no calibration carries it (a record
    written before it was kept)."""
    cals = [c for c in calibrations if c.get("taught")]
    if not cals:
        return ""
    out = ["### What each calibration taught\n",
           "Sigma after the pass / sigma before it (the previous estimate after the flip-flop reset; "
           "Table 3 a priori before the first). 1.00 is nothing learnt; a parameter above "
           f"{cals[0]['taught']['unobserved_sigma_ratio']:.2f} is marked * and listed as not observed.\n",
           "| parameter | " + " | ".join(f"cal {c['number']}" for c in cals) + " |",
           "|---|" + "---:|" * len(cals)]
    for info in PARAMETERS:
        cells = []
        for c in cals:
            ratio = c["taught"]["sigma_ratio"][info.name]
            cells.append(f"{ratio:.2f}" + ("*" if info.name in c["taught"]["unobserved"] else ""))
        out.append(f"| {info.name} | " + " | ".join(cells) + " |")
    out.append("| whole pass, bits | " + " | ".join(f"{c['taught']['joint_information_bits']:.1f}" for c in cals)
               + " |")
    out.append("")
    for c in cals:
        unobserved = c["taught"]["unobserved"]
        out.append(f"- Calibration {c['number']}: " + (f"not observed: {', '.join(unobserved)}" if unobserved
                                                        else "every parameter observed"))
    out.append("")
    return "\n".join(out)


def prior_check_markdown(calibrations: list[dict[str, Any]]) -> str:
    """Per calibration: did its data contradict the prior it started from
    (:mod:`hga_pointing.estimation.contradiction`), and what the reduction did.
    Empty when no calibration carries the check (a record written before it was kept)."""
    cals = [c for c in calibrations if c.get("contradiction")]
    if not cals:
        return ""
    out = ["### Did the data contradict the prior?\n",
           "Shift test: the move from the prior to the estimate against what the prior allows, over the "
           "directions the pass observed (chi-square; p below 1e-3 contradicts), with the gate, level and "
           "main-lobe cues. A contradicted pass is solved again from a wider prior (the variance scale "
           "along the shift is given).\n",
           "| calibration | shift chi2 | directions | p | contradicted | prior variance scale |",
           "|---:|---:|---:|---:|:---|---:|"]
    for c in cals:
        v = c["contradiction"]
        out.append(f"| {c['number']} | {v['shift_chi2']:.1f} | {v['shift_dof']} | {v['shift_p_value']:.2g} | "
                   f"{'**yes**' if v['contradicted'] else 'no'} | {v['inflation']:g} |")
    out.append("")
    for c in cals:
        if c["contradiction"]["contradicted"]:
            out.append(f"- Calibration {c['number']}: {c['contradiction']['summary']}")
    out.append("")
    return "\n".join(out)


@dataclass(frozen=True)
class Table4Column:
    """One column of Table 4: the worst-case items per band, degrees."""

    column: TableColumn
    items: dict[str, dict[str, float]]
    totals: dict[str, float]


def table4_columns(campaign: dict[str, Any]) -> list[Table4Column]:
    """A priori (summary) and every calibration's worst-case budget (Table 4)."""
    columns: list[Table4Column] = []
    prior = campaign.get("summary", {}).get("a_priori")
    if prior and "worst_case_items_deg" in prior:
        columns.append(Table4Column("a_priori", prior["worst_case_items_deg"], prior["worst_case_pointing_deg"]))
    for cal in campaign.get("calibrations", []):
        if "worst_case_items_deg" in cal:
            columns.append(Table4Column(int(cal["number"]), cal["worst_case_items_deg"],
                                        cal["worst_case_pointing_deg"]))
    return columns


def _column_label(column: TableColumn) -> str:
    return "a priori" if column == "a_priori" else str(column)


def _diff(ours: float, memo: float | None) -> float | None:
    return None if memo is None else ours - memo


def table4_markdown(columns: list[Table4Column]) -> str:
    """Table 4: a totals table, then every item per band and column (long format)."""
    d = TABLE4_DECIMALS
    out = ["### Table 4: total worst-case pointing (deg)\n",
           "| calibration | X ours | X memo | X ours - memo | S ours | S memo | S ours - memo |",
           "|---|---:|---:|---:|---:|---:|---:|"]
    for col in columns:
        cells = [_column_label(col.column)]
        for band in BANDS:
            ours = col.totals[band]
            memo = memo_table4(band, "total", col.column)
            cells += [fmt(ours, d), fmt(memo, d), fmt(_diff(ours, memo), d)]
        out.append("| " + " | ".join(cells) + " |")
    out.append("")
    for band in BANDS:
        out.append(f"### Table 4: {band.upper()}-band items (deg)\n")
        out.append("| calibration | item | ours | memo | ours - memo |")
        out.append("|---|---|---:|---:|---:|")
        for col in columns:
            for item, ours in col.items[band].items():
                memo = memo_table4(band, item, col.column)
                out.append(f"| {_column_label(col.column)} | {item} | {fmt(ours, d)} | {fmt(memo, d)} | "
                           f"{fmt(_diff(ours, memo), d)} |")
        out.append("")
    return "\n".join(out)


_HEADING = re.compile(r"^#+\s+(.*\S)\s*$")


def parse_markdown_tables(text: str) -> dict[str, list[dict[str, str]]]:
    """Every pipe table under a heading: heading -> rows (column name -> cell text)."""
    tables: dict[str, list[dict[str, str]]] = {}
    heading = ""
    header: list[str] | None = None
    for line in text.splitlines():
        match = _HEADING.match(line)
        if match:
            heading, header = match.group(1), None
            continue
        if not line.startswith("|"):
            header = None
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if header is None:
            header = cells
            tables[heading] = []
        elif all(set(c) <= set("-:") for c in cells):
            continue
        else:
            tables[heading].append(dict(zip(header, cells, strict=True)))
    return tables
