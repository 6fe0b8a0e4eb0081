"""hga-report of a Monte Carlo JSON (hga_pointing/report/monte_carlo.py)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from hga_pointing.cli.report import main
from hga_pointing.estimation.monte_carlo import encounter_scatter, nees_band

ARCMIN = math.radians(1.0 / 60.0)


def monte_carlo_json(n: int = 400) -> dict[str, Any]:
    """A Monte Carlo JSON whose runs' errors are drawn from the covariance they report."""
    rng = np.random.default_rng(7)
    cov = {"venus": np.array([[1.0, 0.4], [0.4, 0.8]]), "mercury": np.array([[0.2, 0.0], [0.0, 0.18]])}
    runs = []
    for k in range(n):
        encounters = {}
        for name, c in cov.items():
            e = rng.multivariate_normal([0.0, 0.0], c)
            encounters[name] = {"from_calibration": 5 if name == "venus" else 11,
                                "knowledge_error_cross_dish_arcmin": float(e[0]),
                                "knowledge_error_dish_arcmin": float(e[1]),
                                "covariance_g_rad2": (c * ARCMIN**2).tolist()}
        runs.append({"run": k, "nees": [11.0], "encounters": encounters})
    lo, hi = nees_band(n)
    mc = {"seed": 3, "runs": n + 1, "runs_completed": n, "draw_from_prior": True,
          "failed_runs": [{"run": n, "error": "FloatingPointError: diverged", "traceback": "..."}],
          "calibrations": [{"number": 1, "mean_nees": 11.0, "band_95": [lo, hi], "in_band": True}],
          "encounters": encounter_scatter(runs), "nees_per_run": runs}
    return {"monte_carlo": mc, "seed": 3}


def test_the_report_sets_the_scatter_beside_the_reported_and_planned_ellipses(tmp_path: Path) -> None:
    source = tmp_path / "mc.json"
    source.write_text(json.dumps(monte_carlo_json()))
    plan = tmp_path / "plan.json"
    mercury = {"sigma_dish_arcmin": 0.42, "sigma_cross_dish_arcmin": 0.45, "ellipse_3sigma_semimajor_arcmin": 1.35,
               "covariance_g_rad2": [[0.2 * ARCMIN**2, 0.0], [0.0, 0.18 * ARCMIN**2]]}
    plan.write_text(json.dumps({"optimised": {"encounters": {"mercury": mercury}}}))
    out = tmp_path / "report"
    assert main([str(source), "--out", str(out), "--plan", str(plan)]) == 0
    md = (out / "report.md").read_text()
    assert (out / "monte_carlo_encounters.png").stat().st_size > 10_000
    assert (out / "report.html").is_file()
    assert "400 of 401 runs completed" in md and "run 400 failed: FloatingPointError: diverged" in md
    rows = {tuple(c.strip() for c in line.strip("|").split("|")[:3]): line for line in md.splitlines()
            if line.startswith("| venus") or line.startswith("| mercury")}
    # the planned sigma where the plan gives one, a dash where it does not
    assert "| 0.420 |" in rows[("mercury", "400", "dish")]
    assert rows[("venus", "400", "dish")].split("|")[4].strip() == "-"
    # the RMS over hga-plan's sigma where the plan gives one
    cells = [c.strip() for c in rows[("mercury", "400", "dish")].strip("|").split("|")]
    assert abs(float(cells[6]) - float(cells[5]) / 0.42) < 0.0025   # both cells rounded to 3 decimals
    assert rows[("venus", "400", "dish")].strip("|").split("|")[6].strip() == "-"
    # errors drawn from the reported covariance: RMS / reported within 4 standard errors of 1
    for key, line in rows.items():
        ratio, standard_error = (float(c) for c in line.strip("|").split("|")[7:9])
        assert abs(ratio - 1.0) < 4.0 * standard_error, (key, ratio)


def test_a_plan_that_is_not_an_hga_plan_json_is_refused(tmp_path: Path) -> None:
    source = tmp_path / "mc.json"
    source.write_text(json.dumps(monte_carlo_json(20)))
    bad = tmp_path / "other.json"
    bad.write_text(json.dumps({"calibrations": []}))
    assert main([str(source), "--out", str(tmp_path / "r"), "--plan", str(bad)]) == 2
