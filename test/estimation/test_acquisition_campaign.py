"""Whole offline campaigns whose truth lies far outside the Table 3 prior (Sections II, IV, V).

The memo's own late estimates lie 7-12 sigma outside its a priori (z1, z2, z9 at
calibration 11).  Those z1..z9 (the memo's calibration-11 column of Table 3),
scaled so that the nominal pointing misses the Earth by 2.5, 4 or 6 deg at
calibration 1, leave the memo's box patterns with no sample in the main lobe:
the ground must find the Earth first (hga_pointing/sequencing/acquisition.py),
and the reduction must leave the prior (hga_pointing/estimation/contradiction.py).
Two Monte Carlo draws from the prior that once ended 2.1-2.2 deg off are flown
too.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from hga_pointing.estimation.campaign import run_offline
from hga_pointing.estimation.monte_carlo import monte_carlo_run
from hga_pointing.model.error_model import PARAMETER_NAMES
from hga_pointing.sim.world import WorldConfig

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from far_truth import memo_direction_truth  # noqa: E402

OBSERVED = ("z4", "z5", "z6", "z7", "z8", "z9")


@pytest.mark.parametrize("miss_deg", [2.5, 4.0, 6.0])
def test_a_truth_far_outside_the_prior_is_acquired_and_the_campaign_ends_on_the_earth(world: WorldConfig,
                                                                                    miss_deg: float) -> None:
    flown = memo_direction_truth(world, miss_deg)
    sigma_prior = np.sqrt(np.diag(world.prior_cov))
    z_table = flown.truth.z_si[:9] / sigma_prior[:9]
    assert max(abs(z_table)) > 5.0  # the truth is far outside the prior, not a lucky draw
    run = run_offline(flown)
    cals = run.calibrations
    assert len(cals) == len(world.schedule.calibrations)
    first = cals[0]
    assert first["acquisition"] is not None and first["acquisition"]["found"], "calibration 1 did not search"
    assert all(c["acquisition"]["found"] for c in cals if c["acquisition"] is not None)
    assert all(c["samples_used"] > 150 for c in cals), [c["samples_used"] for c in cals]
    assert first["contradiction"]["contradicted"] is True  # the ground says the prior was wrong
    last = cals[-1]
    assert last["boresight_error_deg"] < 0.05
    normalised = [(last["estimate"][n] - last["truth"][n]) / last["sigma"][n] for n in OBSERVED]
    assert max(abs(e) for e in normalised) < 3.0, dict(zip(OBSERVED, normalised, strict=True))


@pytest.mark.parametrize(("seed", "run", "searched"), [(0, 48, True), (1, 3, False)])
def test_the_monte_carlo_draws_that_never_acquired_now_end_on_the_earth(seed: int, run: int, searched: bool) -> None:
    """Two draws from the prior that once ended 2.1-2.2 deg off.  Seed 0 run 48: the box at the
    nominal direction sees no main lobe, and the search finds it.  Seed 1 run 3: the box touches
    the main lobe, but the reduction from the prior's grid settled in a wrong basin; the second
    coarse start, through the brightest sample, finds the right one."""
    result = monte_carlo_run((WorldConfig.load(seed=seed), None, True, None), run)
    assert len(result["nees"]) == len(WorldConfig.load(seed=seed).schedule.calibrations)
    assert result["searched"][0] is searched and result["acquired"][0] is searched
    assert result["final_boresight_error_deg"] < 0.05
    final = dict(zip(PARAMETER_NAMES, result["normalised_error"][-1], strict=True))
    assert max(abs(final[n]) for n in OBSERVED) < 3.0, final
