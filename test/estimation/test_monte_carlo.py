"""Monte Carlo consistency of the whole ground segment on one seed: over 50 Monte Carlo runs
the mean NEES at every calibration lies in its band, no run diverges, every run ends on the Earth.

Fifty offline campaigns of the memo's schedule (Table A1), truth drawn from the
Table 3 prior, z11 offsets N(0, 1 dBm) per calibration, on every core.  The
result is deterministic for the seed, so the test either holds or fails for a
given code, never by chance between runs.

One seed cannot carry nine 95 % bands: a perfect filter holds them all on about two seeds in
three.  So this test holds each calibration to the band whose nine together a perfect filter
passes on 99 % of seeds (Bonferroni: 1 - 0.01 / 9 each), a check chance does not decide.  The
95 % bands are the pooled check's, 200 runs over seeds 0-3 (``make bench``, section
``monte_carlo_pooled``; README, "Is the filter honest about its accuracy?").  It is the slowest
test of the suite (10-15 minutes on two cores); its wall time goes to the benchmarks, not into
an assertion.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from hga_pointing.estimation.monte_carlo import nees_band, run_monte_carlo
from hga_pointing.model.error_model import N_PARAMS
from hga_pointing.sim.world import WorldConfig

RUNS = 50
FAMILY_CONFIDENCE = 0.99
"""Chance that a perfect filter holds every calibration's band on one seed."""
CALIBRATIONS = (1, 2, 4, 5, 7, 8, 9, 10, 11)


@pytest.fixture(scope="module")
def monte_carlo() -> dict:
    return run_monte_carlo(WorldConfig.load(seed=0), RUNS)


def test_band_is_the_chi_square_band_of_the_mean_of_50_runs() -> None:
    lo, hi = nees_band(RUNS)
    assert lo == pytest.approx(chi2.ppf(0.025, N_PARAMS * RUNS) / RUNS, rel=1e-12)
    assert hi == pytest.approx(chi2.ppf(0.975, N_PARAMS * RUNS) / RUNS, rel=1e-12)
    assert (lo, hi) == pytest.approx((9.738, 12.338), abs=1e-3)


@pytest.mark.slow
@pytest.mark.timeout(2400)
def test_mean_nees_of_every_calibration_lies_in_its_family_band(monte_carlo: dict) -> None:
    assert monte_carlo["runs"] == RUNS
    numbers = [c["number"] for c in monte_carlo["calibrations"]]
    assert numbers == list(CALIBRATIONS)
    lo, hi = nees_band(RUNS, confidence=1.0 - (1.0 - FAMILY_CONFIDENCE) / len(CALIBRATIONS))
    assert lo < monte_carlo["calibrations"][0]["band_95"][0] and hi > monte_carlo["calibrations"][0]["band_95"][1]
    out = {c["number"]: round(c["mean_nees"], 2) for c in monte_carlo["calibrations"] if not lo <= c["mean_nees"] <= hi}
    assert not out, f"mean NEES outside [{lo:.2f}, {hi:.2f}]: {out}"


@pytest.mark.slow
def test_no_run_diverges(monte_carlo: dict) -> None:
    """No single run is wildly overconfident: every NEES below the chi-square 1e-6 tail point.

    (One run in 50 x 9 reaching the 99.9 % point is expected; the 1e-6 point,
    48.9 for 11 dof, is not.)
    """
    limit = chi2.ppf(1.0 - 1.0e-6, N_PARAMS)
    worst = max((max(r["nees"]), r["run"]) for r in monte_carlo["nees_per_run"])
    assert worst[0] < limit, f"run {worst[1]}: NEES {worst[0]:.1f} >= {limit:.1f}"


@pytest.mark.slow
def test_final_pointing_error_is_small_in_every_acquired_run(monte_carlo: dict) -> None:
    final = np.array([e for e in monte_carlo["final_boresight_error_deg"] if e is not None])
    assert final.size == RUNS
    # the memo's residual after calibration 11 is 0.07 deg
    assert np.median(final) < 0.02
    assert np.mean(final < 0.07) >= 0.96
