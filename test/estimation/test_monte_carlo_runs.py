"""Monte Carlo runs (hga_pointing/estimation/monte_carlo.py) and the engine they go through
(hga_pointing/engine.py): truths drawn per run, the aggregates, failed runs kept, the encounter
scatter beside the predicted ellipse, and the same JSON from a 2-worker LocalCluster as from a
loop in this process.
"""

from __future__ import annotations

import dataclasses
import json
import math
import operator
from typing import Any

import numpy as np
import pytest
from scipy import stats

from hga_pointing import engine as engine_module
from hga_pointing.engine import Engine, EngineError, code_fingerprint, resolve_engine, run_all
from hga_pointing.estimation import monte_carlo
from hga_pointing.estimation.campaign import CampaignRun
from hga_pointing.estimation.monte_carlo import draw_truth, encounter_scatter, nees_band, run_monte_carlo
from hga_pointing.model.error_model import PARAMETER_NAMES, Z11
from hga_pointing.sequencing.actions import SequencerConfig
from hga_pointing.sim.world import WorldConfig

SHORT = SequencerConfig(shortened_points=6, shortened_dwell_s=150.0)


def two_calibrations(world: WorldConfig) -> WorldConfig:
    schedule = dataclasses.replace(world.schedule, calibrations=world.schedule.calibrations[:2])
    return dataclasses.replace(world, schedule=schedule)


# --- draws and bands ------------------------------------------------------------------------------


def test_nees_band_is_the_chi_square_quantile_of_the_mean() -> None:
    lo, hi = nees_band(50)
    assert lo == pytest.approx(stats.chi2.ppf(0.025, 550) / 50.0, rel=1e-12)
    assert hi == pytest.approx(stats.chi2.ppf(0.975, 550) / 50.0, rel=1e-12)
    assert 9.0 < lo < 11.0 < hi < 13.0
    lo99, hi99 = nees_band(50, confidence=0.99)
    assert lo99 < lo and hi99 > hi


def test_draw_truth_is_reproducible_per_run(world: WorldConfig) -> None:
    a, b, c = draw_truth(world, 3), draw_truth(world, 3), draw_truth(world, 4)
    np.testing.assert_array_equal(a.z_si, b.z_si)
    assert a.z11_offset_dbm == b.z11_offset_dbm
    assert not np.array_equal(a.z_si, c.z_si)
    assert a.z_si[Z11] == 0.0
    assert set(a.z11_offset_dbm) == set(world.schedule.numbers)
    assert not np.array_equal(draw_truth(world.with_seed(1), 3).z_si, a.z_si)


def test_draw_truth_has_the_prior_covariance(world: WorldConfig) -> None:
    draws = [draw_truth(world, run) for run in range(2000)]
    z = np.array([d.z_si[:Z11] for d in draws])
    prior_sigma = np.sqrt(np.diag(world.prior_cov))[:Z11]
    sample_cov = np.cov(z, rowvar=False)
    # variances within 10% (the standard error of a variance from 2000 draws is 3.2%)
    np.testing.assert_allclose(np.diag(sample_cov), prior_sigma**2, rtol=0.10)
    # means within 4 standard errors (sigma / sqrt(2000)) of the prior mean
    assert np.all(np.abs(z.mean(axis=0) - world.prior_mean[:Z11]) < 4.0 * prior_sigma / math.sqrt(2000.0))
    # the shipped prior is diagonal: sample correlations within 0.1 of 0 (standard error 0.022)
    corr = sample_cov / np.outer(np.sqrt(np.diag(sample_cov)), np.sqrt(np.diag(sample_cov)))
    off = corr[~np.eye(Z11, dtype=bool)]
    assert np.max(np.abs(off)) < 0.10
    offsets = np.array([v for d in draws for v in d.z11_offset_dbm.values()])
    assert float(np.std(offsets)) == pytest.approx(1.0, abs=0.03)
    assert abs(float(np.mean(offsets))) < 0.03


# --- aggregation, on a stand-in campaign ----------------------------------------------------------


def _fake_campaign(world: WorldConfig, seen: list[tuple[int, bool]], fail: int | None = None) -> Any:
    def fake_run_offline(w: WorldConfig, seq: SequencerConfig | None = None, *args: Any) -> CampaignRun:
        run = w.seed - world.seed * 1000
        seen.append((run, w.sources["truth"] == "drawn"))
        if run == fail:
            raise FloatingPointError(f"run {run} diverged")
        cals = [{"number": n, "nees": 10.0 + run + k, "boresight_error_deg": 0.01 * run,
                 "estimate": {p: 1.0 + run for p in PARAMETER_NAMES}, "truth": {p: 1.0 for p in PARAMETER_NAMES},
                 "sigma": {p: 2.0 for p in PARAMETER_NAMES}, "contradiction": {"contradicted": run == 3},
                 "acquisition": {"found": run == 1} if run in (1, 2) and k == 0 else None}
                for k, n in enumerate((1, 2))]
        return CampaignRun(w.seed, cals, {}, 0.0, 0.0)
    return fake_run_offline


def test_run_monte_carlo_aggregates_nees_per_calibration(world: WorldConfig,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[tuple[int, bool]] = []
    monkeypatch.setattr(monte_carlo, "run_offline", _fake_campaign(world, seen))
    mc = run_monte_carlo(world, 4, SHORT, draw_from_prior=True, workers=1)
    assert sorted(seen) == [(0, True), (1, True), (2, True), (3, True)]
    lo, hi = nees_band(4)
    assert mc["runs"] == 4 and mc["runs_completed"] == 4 and mc["failed_runs"] == []
    assert mc["engine"] == {"kind": "in-process", "scheduler": None, "workers": 1}
    assert [c["number"] for c in mc["calibrations"]] == [1, 2]
    assert [c["mean_nees"] for c in mc["calibrations"]] == [11.5, 12.5]  # mean of 10..13 and 11..14
    assert all(c["band_95"] == [lo, hi] for c in mc["calibrations"])
    assert [c["in_band"] for c in mc["calibrations"]] == [lo <= 11.5 <= hi, lo <= 12.5 <= hi]
    assert mc["final_boresight_error_deg"] == [0.0, 0.01, 0.02, 0.03]
    assert [r["normalised_error"][1][0] for r in mc["nees_per_run"]] == [0.0, 0.5, 1.0, 1.5]
    assert [r["contradicted"] for r in mc["nees_per_run"]] == [[False, False]] * 3 + [[True, True]]
    assert mc["runs_contradicted"] == 1
    assert (mc["searches"], mc["searches_found"], mc["runs_searched"]) == (2, 1, 2)
    assert [r["acquired"] for r in mc["nees_per_run"]] == [[False, False], [True, False], [False, False],
                                                           [False, False]]
    assert len(mc["timing"]["campaign_wall_time_s"]) == 4
    seen.clear()
    run_monte_carlo(world, 2, SHORT, draw_from_prior=False, workers=1)
    assert seen == [(0, False), (1, False)]


def test_a_run_that_fails_is_kept_with_its_error_and_left_out_of_the_aggregates(
        world: WorldConfig, monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[tuple[int, bool]] = []
    monkeypatch.setattr(monte_carlo, "run_offline", _fake_campaign(world, seen, fail=2))
    mc = run_monte_carlo(world, 4, SHORT, workers=1)
    assert mc["runs"] == 4 and mc["runs_completed"] == 3
    [failed] = mc["failed_runs"]
    assert failed["run"] == 2 and failed["error"] == "FloatingPointError: run 2 diverged"
    assert "fake_run_offline" in failed["traceback"]
    assert [r["run"] for r in mc["nees_per_run"]] == [0, 1, 3]
    assert [c["mean_nees"] for c in mc["calibrations"]] == [pytest.approx(44 / 3 - 10 / 3), pytest.approx(12 + 1 / 3)]
    assert mc["calibrations"][0]["band_95"] == list(nees_band(3))


# --- the encounter scatter ------------------------------------------------------------------------


def test_encounter_scatter_of_errors_drawn_from_the_predicted_covariance_has_ratio_one() -> None:
    """Errors drawn from a known (G x, G y) covariance: the RMS over predicted sigma is 1 within
    4 standard errors (1 / sqrt(2 n)), per axis and for the 3-sigma semi-major."""
    arcmin = math.radians(1.0 / 60.0)
    cov_arcmin2 = np.array([[0.09, 0.05], [0.05, 0.64]])  # cross-dish 0.3', dish 0.8'
    rng = np.random.default_rng(20261224)
    n = 4000
    draws = rng.multivariate_normal([0.0, 0.0], cov_arcmin2, size=n)
    outcomes = [{"encounters": {"mercury": {
        "from_calibration": 11, "knowledge_error_cross_dish_arcmin": float(e[0]),
        "knowledge_error_dish_arcmin": float(e[1]), "covariance_g_rad2": (cov_arcmin2 * arcmin**2).tolist()}}}
        for e in draws]
    out = encounter_scatter(outcomes)
    assert set(out) == {"mercury"}
    m = out["mercury"]
    assert m["runs"] == n and m["from_calibrations"] == [11]
    assert m["predicted"]["sigma_dish_arcmin"] == pytest.approx(0.8, rel=1e-12)
    assert m["predicted"]["sigma_cross_dish_arcmin"] == pytest.approx(0.3, rel=1e-12)
    se = m["standard_error_of_ratio"]
    assert se == pytest.approx(1.0 / math.sqrt(2 * n))
    for key in ("dish", "cross_dish", "ellipse_3sigma_semimajor"):
        assert abs(m["rms_over_predicted"][key] - 1.0) < 4.0 * se, (key, m["rms_over_predicted"])


def test_a_campaign_reports_the_knowledge_error_at_each_encounter_as_the_sensitivity_times_the_error(
        world: WorldConfig) -> None:
    """J (z^ - z) of the last calibration before the encounter, in the same (G x, G y) frame as the
    reported covariance: the reported ellipse is that covariance's."""
    from hga_pointing.estimation.accuracy import accuracy_from_covariance

    mc = run_monte_carlo(two_calibrations(world), 1, SHORT, workers=1)
    [run] = mc["nees_per_run"]
    assert set(run["encounters"]) == {"venus", "mercury"}  # both after calibration 2 (day 19)
    for enc in run["encounters"].values():
        assert enc["from_calibration"] == 2
        assert math.isfinite(enc["knowledge_error_dish_arcmin"]) and math.isfinite(
            enc["knowledge_error_cross_dish_arcmin"])
        acc = accuracy_from_covariance(np.array(enc["covariance_g_rad2"]))
        assert acc.ellipse_3sigma.semi_major_arcmin == pytest.approx(enc["ellipse_3sigma_semimajor_arcmin"],
                                                                     rel=1e-12)
        # a knowledge error beyond 6 sigma of its own ellipse would be a wrong frame or unit
        assert abs(enc["knowledge_error_dish_arcmin"]) < 6.0 * enc["sigma_dish_arcmin"]
        assert abs(enc["knowledge_error_cross_dish_arcmin"]) < 6.0 * enc["sigma_cross_dish_arcmin"]
    assert set(mc["encounters"]) == {"venus", "mercury"}


# --- the engine -----------------------------------------------------------------------------------


def test_the_engine_comes_from_the_address_then_the_environment_then_this_machine(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(engine_module.SCHEDULER_ENV, raising=False)
    local = resolve_engine()
    assert local.scheduler is None and local.workers == engine_module.usable_cores()
    assert resolve_engine(workers=1).in_process
    monkeypatch.setenv(engine_module.SCHEDULER_ENV, "10.0.0.7:8786")
    from_env = resolve_engine()
    assert (from_env.scheduler, from_env.from_env) == ("tcp://10.0.0.7:8786", True)
    assert not from_env.in_process
    explicit = resolve_engine("tls://head:8786", workers=1)
    assert (explicit.scheduler, explicit.from_env, explicit.in_process) == ("tls://head:8786", False, False)
    with pytest.raises(EngineError, match="workers must be at least 1, got 0"):
        resolve_engine(workers=0)


def test_a_scheduler_that_does_not_answer_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(engine_module, "CONNECT_TIMEOUT_S", 2.0)
    with pytest.raises(EngineError, match=r"no Dask scheduler answered at tcp://127\.0\.0\.1:9 \(from "
                                          r"DASK_SCHEDULER_ADDRESS\) within 2 s"):
        run_all(operator.truediv, [1.0], Engine("tcp://127.0.0.1:9", 1, from_env=True), shared=1.0, progress=False)


def test_a_run_that_raises_on_a_worker_comes_back_with_the_workers_traceback(
        capfd: pytest.CaptureFixture[str]) -> None:
    outcomes = run_all(operator.truediv, [4.0, 0.0, 2.0], Engine(None, 2), shared=1.0, label="division",
                       progress=True)
    assert [o.index for o in outcomes] == [0, 1, 2]
    assert [o.value for o in outcomes] == [0.25, None, 0.5]
    assert outcomes[1].error == "ZeroDivisionError: float division by zero"
    assert "ZeroDivisionError" in (outcomes[1].traceback or "")
    assert outcomes[0].ok and not outcomes[1].ok
    bar = capfd.readouterr().err
    assert "division" in bar and "3/3" in bar


def test_code_fingerprint_is_stable_and_hex() -> None:
    a, b = code_fingerprint(), code_fingerprint()
    assert a == b and len(a) == 64 and int(a, 16) >= 0


def test_a_local_cluster_gives_the_json_of_one_process(world: WorldConfig) -> None:
    """Three shortened two-calibration campaigns, truths drawn from the prior: the JSON of a 2-worker
    LocalCluster equals the in-process one byte for byte, apart from the two objects that say how
    the runs went (``engine``, ``timing``)."""
    short = two_calibrations(world)
    alone = run_monte_carlo(short, 3, SHORT, workers=1, progress=False)
    cluster = run_monte_carlo(short, 3, SHORT, workers=2, progress=False)
    assert alone["engine"]["kind"] == "in-process" and cluster["engine"] == {
        "kind": "local-cluster", "scheduler": None, "workers": 2}
    assert alone["runs_completed"] == 3 and alone["failed_runs"] == []
    assert all(n > 0 for r in alone["nees_per_run"] for n in r["nees"])

    def results(mc: dict[str, Any]) -> str:
        return json.dumps({k: v for k, v in mc.items() if k not in ("engine", "timing")}, sort_keys=True)

    assert results(cluster) == results(alone)
    assert set(alone) - {"engine", "timing"} == set(cluster) - {"engine", "timing"}


def test_hga_campaign_runs_on_the_scheduler_named_by_the_environment(
        world: WorldConfig, tmp_path: Any, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    """A scheduler with one worker process, reached as a remote one through DASK_SCHEDULER_ADDRESS:
    hga-campaign checks the worker's code, runs there, and writes the JSON of one process."""
    from distributed import LocalCluster

    from hga_pointing.cli.campaign import main

    argv = ["--monte-carlo", "2", "--max-calibrations", "1", "--short", "6", "--short-dwell", "150", "--quiet"]
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as cluster:
        monkeypatch.setenv(engine_module.SCHEDULER_ENV, cluster.scheduler_address)
        assert main([*argv, "--json", str(tmp_path / "remote.json")]) == 0
    assert f"2 of 2 runs on {cluster.scheduler_address}" in capsys.readouterr().out
    monkeypatch.delenv(engine_module.SCHEDULER_ENV)
    assert main([*argv, "--workers", "1", "--json", str(tmp_path / "alone.json")]) == 0
    remote, alone = (json.loads((tmp_path / f"{n}.json").read_text()) for n in ("remote", "alone"))
    assert remote["monte_carlo"]["engine"] == {"kind": "scheduler", "scheduler": cluster.scheduler_address,
                                               "workers": None}
    assert remote["monte_carlo"]["max_calibrations"] == 1
    assert [len(r["nees"]) for r in remote["monte_carlo"]["nees_per_run"]] == [1, 1]
    for mc in (remote["monte_carlo"], alone["monte_carlo"]):
        del mc["engine"], mc["timing"]
    assert remote == alone
