"""Pooling Monte Carlo consistency over seeds (hga_pointing/estimation/consistency.py)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from hga_pointing.errors import HgaError
from hga_pointing.estimation.consistency import pooled_consistency, tail_limit
from hga_pointing.estimation.monte_carlo import nees_band
from hga_pointing.model.error_model import N_PARAMS

NUMBERS = [1, 2, 4]


def synthetic(seed: int, runs: int, bias: float = 0.0) -> dict:
    """What run_monte_carlo returns for an exactly honest filter: e ~ N(bias, 1) per parameter."""
    rng = np.random.default_rng(seed)
    per_run = []
    for run in range(runs):
        e = rng.normal(bias, 1.0, size=(len(NUMBERS), N_PARAMS))
        per_run.append({"run": run, "nees": list((e ** 2).sum(axis=1)), "normalised_error": e.tolist()})
    return {"seed": seed, "calibrations": [{"number": n} for n in NUMBERS], "nees_per_run": per_run}


def test_the_pooled_band_is_that_of_all_runs_together() -> None:
    pooled = pooled_consistency([synthetic(s, 50) for s in range(4)])
    assert pooled["runs"] == 200 and pooled["seeds"] == [0, 1, 2, 3]
    assert pooled["calibrations"][0]["band_95"] == pytest.approx(list(nees_band(200)), rel=1e-12)
    assert pooled["tail_limit"] == pytest.approx(stats.chi2.ppf(1 - 1e-6, N_PARAMS), rel=1e-12)
    assert pooled["tail_limit"] == pytest.approx(48.87, abs=0.01)  # (the 44.9 sometimes quoted is the 5e-6 point)


def test_errors_of_unit_size_and_no_bias_are_consistent() -> None:
    """Every run's errors are +-1 (signs alternating over runs and parameters): NEES is exactly 11,
    the mean error exactly 0 and the variance n / (n - 1), whatever the chance."""
    runs = []
    for seed in range(4):
        per_run = [{"run": r, "nees": [float(N_PARAMS)] * len(NUMBERS),
                    "normalised_error": [[(-1.0) ** (r + j) for j in range(N_PARAMS)] for _ in NUMBERS]}
                   for r in range(50)]
        runs.append({"seed": seed, "calibrations": [{"number": n} for n in NUMBERS], "nees_per_run": per_run})
    pooled = pooled_consistency(runs)
    assert pooled["consistent"]
    for cal in pooled["calibrations"]:
        assert cal["mean_nees"] == pytest.approx(11.0, rel=1e-12) and cal["beyond_tail"] == []
        for stat in cal["normalised_error"].values():
            assert stat["mean"] == pytest.approx(0.0, abs=1e-12)
            assert stat["variance"] == pytest.approx(200 / 199, rel=1e-12)
    lo, hi = pooled["normalised_error_variance_band_95"]
    assert lo < 1.0 < hi and pooled["normalised_error_mean_band_95"] == pytest.approx([-0.1386, 0.1386], abs=1e-4)


def test_a_biased_filter_and_a_wild_run_are_named() -> None:
    runs = [synthetic(0, 50, bias=1.0), synthetic(1, 50, bias=1.0)]
    runs[1]["nees_per_run"][7]["nees"][1] = 60.0
    pooled = pooled_consistency(runs)
    assert not pooled["consistent"]
    cal2 = pooled["calibrations"][1]
    assert cal2["beyond_tail"] == [{"seed": 1, "run": 7, "nees": 60.0}]
    assert cal2["max_nees_at"] == {"seed": 1, "run": 7}
    # A bias of 1 sigma on every parameter: NEES is noncentral chi-square (11 dof, lambda 11), mean
    # 22 and variance 66, so the mean of 100 runs is 22 +- 0.8, twelve standard errors above the
    # band's upper end (12.3): no draw puts it in band.
    assert not any(c["in_band"] for c in pooled["calibrations"])
    assert pooled["calibrations"][0]["normalised_error"]["z4"]["mean"] == pytest.approx(1.0, abs=0.5)


def test_outputs_of_other_calibrations_are_refused() -> None:
    other = synthetic(1, 3)
    other["calibrations"] = [{"number": n} for n in (1, 2)]
    with pytest.raises(HgaError, match="seed 1 ran calibrations"):
        pooled_consistency([synthetic(0, 3), other])
    with pytest.raises(HgaError, match="no Monte Carlo output"):
        pooled_consistency([])


def test_tail_limit_of_11_dof() -> None:
    assert tail_limit() == pytest.approx(48.87, abs=0.01)


def test_runs_whose_data_contradicted_the_prior_are_counted_and_named() -> None:
    runs = [synthetic(0, 5), synthetic(1, 5)]
    for mc in runs:
        mc["final_boresight_error_deg"] = [0.01] * 5
        for r in mc["nees_per_run"]:
            r["contradicted"] = [False] * len(NUMBERS)
    runs[1]["nees_per_run"][2]["contradicted"] = [False, True, True]
    pooled = pooled_consistency(runs)
    assert pooled["runs_contradicted"] == 1 and pooled["fraction_contradicted"] == pytest.approx(0.1)
    assert [c["contradicted"] for c in pooled["calibrations"]] == [[], [{"seed": 1, "run": 2}],
                                                                   [{"seed": 1, "run": 2}]]
    assert pooled["final_boresight_error_deg"] == [0.01] * 10
    # Outputs from before the check was kept count no run as contradicted.
    assert pooled_consistency([synthetic(0, 5)])["runs_contradicted"] == 0
