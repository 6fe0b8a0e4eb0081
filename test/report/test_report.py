"""hga-report end to end: figures decode as real PNGs, every table number equals the source.

Sources: a short offline campaign made in a module fixture (2 calibrations,
shortened patterns), and the shipped example bag ``bags/example`` when it
exists.  Table cells are printed with fixed decimals, so a cell "equals" the
source when it is the source value rounded: |cell - value| <= half a unit of
the last printed digit (+1e-12).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import matplotlib.image as mpimg
import numpy as np
import pytest

from hga_pointing.cli.report import default_out_dir, main
from hga_pointing.constants import MEMO_WORST_CASE_X_DEG
from hga_pointing.estimation.campaign import run_offline
from hga_pointing.model.error_model import PARAMETER_NAMES, to_table_units
from hga_pointing.report.build import FIGURE_FILES, ReportResult, load_source, write_report
from hga_pointing.report.memo_tables import MEMO_TABLE3, memo_table4
from hga_pointing.report.tables import MISSING, TABLE3_DECIMALS, TABLE4_DECIMALS, parse_markdown_tables
from hga_pointing.sequencing.actions import SequencerConfig
from hga_pointing.sim.world import Navigation, WorldConfig

REPO = Path(__file__).resolve().parents[2]
EXAMPLE_BAG = REPO / "bags" / "example"
MIN_PNG_BYTES = 10_000


@pytest.fixture(scope="module")
def campaign_json(tmp_path_factory: pytest.TempPathFactory, world: WorldConfig) -> Path:
    run = run_offline(world, SequencerConfig(shortened_points=6, shortened_dwell_s=150.0), max_calibrations=2)
    path = tmp_path_factory.mktemp("campaign") / "campaign.json"
    path.write_text(json.dumps(run.to_json()))
    return path


@pytest.fixture(scope="module")
def json_report(campaign_json: Path, tmp_path_factory: pytest.TempPathFactory, world: WorldConfig) -> ReportResult:
    return write_report(load_source(campaign_json), tmp_path_factory.mktemp("report"), world)


@pytest.fixture(scope="module")
def bag_report(tmp_path_factory: pytest.TempPathFactory, world: WorldConfig) -> tuple[ReportResult, dict[str, Any]]:
    if not EXAMPLE_BAG.is_dir():
        pytest.skip(f"no shipped example bag at {EXAMPLE_BAG} (the lead generates it with make campaign)")
    source = load_source(EXAMPLE_BAG)
    return write_report(source, tmp_path_factory.mktemp("bag_report"), world), source.campaign


# --- checks ---------------------------------------------------------------------------------

def check_png(path: Path) -> None:
    assert path.is_file(), f"{path} missing"
    assert path.stat().st_size > MIN_PNG_BYTES, f"{path} is only {path.stat().st_size} bytes"
    image = mpimg.imread(path)
    assert image.ndim == 3 and image.shape[0] > 200 and image.shape[1] > 200, image.shape
    pixels = image[..., :3].reshape(-1, 3)
    assert float(np.ptp(pixels)) > 0.5, f"{path} is (nearly) a single colour"
    assert len(np.unique(np.round(pixels * 255).astype(int), axis=0)) > 20, f"{path} has almost no colours"


def cell_equals(cell: str, value: float | None, decimals: int) -> bool:
    if value is None or not math.isfinite(value):
        return cell == MISSING
    return abs(float(cell) - value) <= 0.5 * 10.0 ** (-decimals) + 1e-12


def check_table3(md: str, campaign: dict[str, Any], world: WorldConfig) -> int:
    tables = parse_markdown_tables(md)
    d = TABLE3_DECIMALS
    prior_mean = to_table_units(world.prior_mean)
    prior_sigma = to_table_units(np.sqrt(np.diag(world.prior_cov)))
    rows = {r["parameter"]: r for r in tables["Table 3: A priori"]}
    assert list(rows) == list(PARAMETER_NAMES)
    for k, name in enumerate(PARAMETER_NAMES):
        assert cell_equals(rows[name]["estimate"], float(prior_mean[k]), d)
        assert cell_equals(rows[name]["1-sigma"], float(prior_sigma[k]), d)
    checked = 0
    for cal in campaign["calibrations"]:
        heading = f"Table 3: Calibration {cal['number']} (day {cal['day']:g})"
        if heading not in tables:
            continue
        rows = {r["parameter"]: r for r in tables[heading]}
        for name in PARAMETER_NAMES:
            row = rows[name]
            assert cell_equals(row["estimate"], cal["estimate"][name], d), (heading, name, row)
            assert cell_equals(row["1-sigma"], cal["sigma"][name], d), (heading, name, row)
            truth = (cal.get("truth") or {}).get(name)
            assert cell_equals(row["truth"], truth, d), (heading, name, row)
            memo = MEMO_TABLE3.get(cal["number"], {}).get(name)
            assert cell_equals(row["memo estimate"], None if memo is None else memo[0], d)
            assert cell_equals(row["memo 1-sigma"], None if memo is None else memo[1], d)
            diff = None if memo is None else cal["estimate"][name] - memo[0]
            assert cell_equals(row["estimate - memo"], diff, d)
            checked += 1
    assert checked >= len(PARAMETER_NAMES), "no calibration column of Table 3 was found"
    return checked


def _column(label: str) -> int | str:
    return "a_priori" if label == "a priori" else int(label)


def check_table4(md: str, campaign: dict[str, Any]) -> int:
    tables = parse_markdown_tables(md)
    d = TABLE4_DECIMALS
    sources = {"a_priori": campaign["summary"]["a_priori"]}
    sources.update({c["number"]: c for c in campaign["calibrations"]})
    totals = tables["Table 4: total worst-case pointing (deg)"]
    assert [_column(r["calibration"]) for r in totals] == list(sources)
    for row in totals:
        src = sources[_column(row["calibration"])]
        for band in ("x", "s"):
            ours = src["worst_case_pointing_deg"][band]
            memo = memo_table4(band, "total", _column(row["calibration"]))
            assert cell_equals(row[f"{band.upper()} ours"], ours, d), row
            assert cell_equals(row[f"{band.upper()} memo"], memo, d), row
            assert cell_equals(row[f"{band.upper()} ours - memo"], None if memo is None else ours - memo, d), row
    checked = 0
    for band in ("x", "s"):
        rows = tables[f"Table 4: {band.upper()}-band items (deg)"]
        expected = [(col, item) for col, src in sources.items() for item in src["worst_case_items_deg"][band]]
        assert [(_column(r["calibration"]), r["item"]) for r in rows] == expected
        for row in rows:
            column = _column(row["calibration"])
            ours = sources[column]["worst_case_items_deg"][band][row["item"]]
            memo = memo_table4(band, row["item"], column)
            assert cell_equals(row["ours"], ours, d), row
            assert cell_equals(row["memo"], memo, d), row
            assert cell_equals(row["ours - memo"], None if memo is None else ours - memo, d), row
            checked += 1
    return checked


# --- the offline-JSON report -----------------------------------------------------------------

ALWAYS_DRAWN = {key: name for key, name in FIGURE_FILES.items() if key != "acquisition"}
"""The acquisition figure is drawn only when a calibration searched for the Earth (below)."""


def test_json_report_has_every_figure_as_a_real_png(json_report: ReportResult) -> None:
    assert set(json_report.figures) == set(ALWAYS_DRAWN)
    for _key, name in ALWAYS_DRAWN.items():
        check_png(json_report.out_dir / name)


def test_json_report_embeds_every_figure(json_report: ReportResult) -> None:
    md = json_report.markdown.read_text()
    for name in ALWAYS_DRAWN.values():
        assert f"]({name})" in md
    assert json_report.html is not None
    html = json_report.html.read_text()
    assert all(f"src='{name}'" in html for name in ALWAYS_DRAWN.values())


def test_a_search_for_the_earth_is_drawn_over_the_estimate_s_signal_map(tmp_path: Path, world: WorldConfig) -> None:
    """A truth that misses the Earth by 2.5 deg: calibration 1 searches, and the report draws it."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
    from far_truth import memo_direction_truth

    from hga_pointing.report.build import acquisition_maps

    far = memo_direction_truth(world, 2.5)
    run = run_offline(far, SequencerConfig(shortened_points=6, shortened_dwell_s=150.0), max_calibrations=1)
    path = tmp_path / "campaign.json"
    path.write_text(json.dumps(run.to_json()))
    report = write_report(load_source(path), tmp_path / "report", far)
    assert "acquisition" in report.figures
    check_png(report.out_dir / FIGURE_FILES["acquisition"])
    assert f"]({FIGURE_FILES['acquisition']})" in report.markdown.read_text()
    # The map is the estimate's: its peak lies where the pattern was re-centred (within the main lobe's core).
    (search,) = acquisition_maps(far, Navigation(far), run.to_json()["calibrations"])
    peak = np.unravel_index(np.argmax(search["map_db"]), search["map_db"].shape)
    centre = (search["centre_boom_deg"] - search["expected_boom_deg"],
              search["centre_dish_deg"] - search["expected_dish_deg"])
    assert math.hypot(search["map_boom_deg"][peak] - centre[0], search["map_dish_deg"][peak] - centre[1]) < 0.3
    assert abs(float(np.max(search["map_db"])) - (run.calibrations[0]["estimate"]["z11"]
                                                   - search["predicted_level_dbm"])) < 0.1


def test_json_report_table3_equals_the_source(json_report: ReportResult, campaign_json: Path,
                                              world: WorldConfig) -> None:
    campaign = json.loads(campaign_json.read_text())
    # The short campaign has calibrations 1 and 2: both columns (1 is the memo's; 2 the last).
    assert check_table3(json_report.markdown.read_text(), campaign, world) == 2 * len(PARAMETER_NAMES)


def test_json_report_table4_equals_the_source(json_report: ReportResult, campaign_json: Path) -> None:
    campaign = json.loads(campaign_json.read_text())
    # 3 columns (a priori, 1, 2) x (5 X items + 6 S items).
    assert check_table4(json_report.markdown.read_text(), campaign) == 3 * 11


def test_json_report_says_what_each_calibration_taught(json_report: ReportResult, campaign_json: Path) -> None:
    campaign = json.loads(campaign_json.read_text())
    table = parse_markdown_tables(json_report.markdown.read_text())["What each calibration taught"]
    assert [row["parameter"] for row in table] == [*PARAMETER_NAMES, "whole pass, bits"]
    for cal in campaign["calibrations"]:
        taught, column = cal["taught"], f"cal {cal['number']}"
        for row in table[:-1]:
            name = row["parameter"]
            unobserved = name in taught["unobserved"]
            assert row[column] == f"{taught['sigma_ratio'][name]:.2f}" + ("*" if unobserved else "")
        assert float(table[-1][column]) == pytest.approx(taught["joint_information_bits"], abs=0.05)
        assert "z10" in taught["unobserved"]


def test_json_report_says_whether_the_data_contradicted_the_prior(json_report: ReportResult,
                                                                   campaign_json: Path) -> None:
    campaign = json.loads(campaign_json.read_text())
    table = parse_markdown_tables(json_report.markdown.read_text())["Did the data contradict the prior?"]
    assert [int(row["calibration"]) for row in table] == [c["number"] for c in campaign["calibrations"]]
    for row, cal in zip(table, campaign["calibrations"], strict=True):
        verdict = cal["contradiction"]
        assert row["contradicted"] == ("**yes**" if verdict["contradicted"] else "no")
        assert float(row["shift chi2"]) == pytest.approx(verdict["shift_chi2"], abs=0.05)
        assert int(row["directions"]) == verdict["shift_dof"]
        assert float(row["prior variance scale"]) == verdict["inflation"]


def test_a_contradicted_calibration_is_listed_with_its_reasons() -> None:
    from hga_pointing.report.tables import prior_check_markdown

    verdict = {"contradicted": True, "shift_chi2": 107.9, "shift_dof": 4, "shift_p_value": 2e-22, "inflation": 16.0,
               "summary": "data contradict the prior: 100 samples above the prior's boresight level"}
    text = prior_check_markdown([{"number": 4, "contradiction": verdict}, {"number": 5, "contradiction": None}])
    assert "| 4 | 107.9 | 4 | 2e-22 | **yes** | 16 |" in text
    assert "- Calibration 4: data contradict the prior: 100 samples above the prior's boresight level" in text
    assert prior_check_markdown([{"number": 1}]) == ""


def test_a_record_without_what_it_taught_gives_no_table(json_report: ReportResult) -> None:
    from hga_pointing.report.tables import taught_markdown

    assert taught_markdown([{"number": 1, "taught": None}, {"number": 2}]) == ""


def test_memo_totals_column_is_the_constants() -> None:
    assert memo_table4("x", "total", 11) == MEMO_WORST_CASE_X_DEG[11] == 0.87
    assert memo_table4("s", "command update error", "a_priori") == 0.46
    assert memo_table4("x", "total", 3) is None


def test_json_report_without_bag_says_figs_7_8_are_simulated(json_report: ReportResult) -> None:
    assert any("flown on the models" in note for note in json_report.notes)
    assert json_report.mercury_counts is not None and set(json_report.mercury_counts) == {0.5, 0.7}


# --- the CLI ----------------------------------------------------------------------------------

def test_cli_refuses_a_missing_source(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(tmp_path / "nothing.json")]) == 2
    assert "no such file or directory" in capsys.readouterr().err


def test_cli_refuses_a_json_that_is_not_a_campaign(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "other.json"
    bad.write_text(json.dumps({"runs": 3}))
    assert main([str(bad)]) == 2
    assert "no 'calibrations' key" in capsys.readouterr().err


def test_default_out_dir(tmp_path: Path) -> None:
    assert default_out_dir(tmp_path) == tmp_path / "report"
    assert default_out_dir(tmp_path / "c.json") == tmp_path / "c_report"


# --- the shipped example bag -------------------------------------------------------------------

def test_bag_report_figures_are_real_pngs(bag_report: tuple[ReportResult, dict[str, Any]]) -> None:
    result, _ = bag_report
    for key in ("fig3", "fig5", "fig6", "fig7", "fig8", "fig10", "fig11"):
        assert key in result.figures, key
    for path in result.figures.values():
        check_png(path)
    # Fig. 8 comes from a recorded pass, not from the models.
    assert not any("flown on the models" in note for note in result.notes), result.notes


def test_bag_report_tables_equal_the_source(bag_report: tuple[ReportResult, dict[str, Any]],
                                            world: WorldConfig) -> None:
    result, campaign = bag_report
    md = result.markdown.read_text()
    assert check_table3(md, campaign, world) >= len(PARAMETER_NAMES)
    if campaign.get("summary", {}).get("a_priori"):
        assert check_table4(md, campaign) > 0
