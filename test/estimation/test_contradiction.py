"""The prior-contradiction check: the shift test, the cues, the widened prior, and whole passes."""

from __future__ import annotations

import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from scipy import stats

from hga_pointing.estimation.campaign import run_offline
from hga_pointing.estimation.contradiction import (
    MIN_COUNT,
    SHIFT_TAIL_PROBABILITY,
    assess,
    shift_test,
    verdict_from,
    widened_prior,
)
from hga_pointing.model.error_model import PARAMETER_NAMES
from hga_pointing.sim.world import WorldConfig


def _linear_pass(prior_cov: np.ndarray, h: np.ndarray, noise_var: float) -> np.ndarray:
    """Posterior covariance of a linear Gaussian update with rows ``h``."""
    info = np.linalg.inv(prior_cov) + h.T @ h / noise_var
    return np.linalg.inv(info)


def test_the_shift_counts_only_the_directions_the_pass_observed() -> None:
    prior = np.eye(4)
    post = np.diag([0.5, 0.5, 1.0, 1.0])  # the pass halved the variance of the first two
    test = shift_test(np.zeros(4), prior, np.array([1.0, 0.0, 5.0, 0.0]), post)
    # Removed fractions 0.5, 0.5 (observed), 0, 0: the 5-sigma move of an unobserved parameter is no evidence.
    assert test.dof == 2
    assert test.chi2 == pytest.approx(1.0 / 0.5)
    assert test.p_value == pytest.approx(stats.chi2.sf(2.0, 2))
    np.testing.assert_allclose(test.whitened_shift, [1.0, 0.0, 5.0, 0.0])


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 11), st.floats(0.01, 30.0))
def test_the_tail_probability_is_scipy_stats_chi2_sf_bit_for_bit(seed: int, n: int, spread: float) -> None:
    """The shift test calls scipy.special.chdtrc, not scipy.stats (whose import is a third of a
    reduction tool's start-up): the same value, to the last bit."""
    rng = np.random.default_rng(seed)
    root = rng.normal(size=(n, n))
    prior = root @ root.T + np.eye(n)
    post = prior * rng.uniform(0.01, 0.8)
    test = shift_test(np.zeros(n), prior, rng.normal(size=n) * spread, post)
    assert test.dof == n
    assert test.p_value == float(stats.chi2.sf(test.chi2, test.dof))


def test_the_shift_of_a_right_prior_is_chi_square_over_many_passes() -> None:
    """A linear pass observing 3 of 5 correlated parameters, truths drawn from the prior:
    the shift statistic has the chi-square(3) mean and tail (pooled over 4 seeds, 2,000 passes)."""
    a = np.array([[1.0, 0.3, 0.0, 0.1, 0.0], [0.3, 2.0, 0.2, 0.0, 0.0], [0.0, 0.2, 0.5, 0.0, 0.1],
                  [0.1, 0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.1, 0.0, 3.0]])
    prior = a @ a.T
    h = np.array([[1.0, 0.0, 0.0, 0.0, 0.0], [0.0, 1.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0, 0.0]]) * 3.0
    noise = 1.0
    post = _linear_pass(prior, h, noise)
    gain = post @ h.T / noise
    values = []
    for seed in range(4):
        rng = np.random.default_rng(seed)
        for _ in range(500):
            truth = rng.multivariate_normal(np.zeros(5), prior)
            y = h @ truth + rng.normal(0.0, math.sqrt(noise), 3)
            values.append(shift_test(np.zeros(5), prior, gain @ y, post))
    assert {v.dof for v in values} == {3}
    chi2 = np.array([v.chi2 for v in values])
    # Mean of 2,000 chi-square(3): 3 +- 3.3 * sqrt(6 / 2000) at 1e-3.
    assert abs(chi2.mean() - 3.0) < 3.3 * math.sqrt(6.0 / len(chi2))
    beyond = int(np.sum(chi2 > stats.chi2.isf(0.05, 3)))
    assert stats.binom(len(chi2), 0.05).ppf(1e-4) <= beyond <= stats.binom(len(chi2), 0.05).isf(1e-4)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3), st.sampled_from([4.0, 16.0, 256.0]))
@example([0.0, 0.0, 4.4705786272271245e-161], 4.0)  # its squares underflow: found by this test
@example([1.0e-300, -2.0e-300, 3.0e-301], 16.0)
def test_the_widened_prior_grows_s_along_the_shift_and_root_s_across(shift: list[float], scale: float) -> None:
    a = np.array([[2.0, 0.5, 0.0], [0.5, 1.0, 0.2], [0.0, 0.2, 0.7]])
    prior = a @ a.T
    lower = np.linalg.cholesky(prior)
    mean = lower @ np.array(shift)
    widened = widened_prior(prior, np.zeros(3), mean, scale)
    inv = np.linalg.inv(lower)
    whitened = inv @ widened @ inv.T
    largest = float(np.max(np.abs(shift)))
    if largest == 0.0:
        np.testing.assert_allclose(widened, prior * scale)
        return
    # A shift whose largest entry is subnormal has lost its direction in lower @ shift already.
    assume(largest >= 1.0e-300)
    u = np.array(shift) / largest  # scaled first: the squares of a shift of 1e-160 underflow
    u = u / np.linalg.norm(u)
    assert u @ whitened @ u == pytest.approx(scale, rel=1e-9)
    across = np.linalg.svd(u[None, :])[2][1:]  # an orthonormal basis of the rest
    np.testing.assert_allclose(across @ whitened @ across.T, math.sqrt(scale) * np.eye(2), atol=1e-9 * scale)


def test_each_cue_fires_on_its_own_and_names_what_moved() -> None:
    prior, post = np.eye(11), np.eye(11) * 0.5
    quiet = assess(np.zeros(11), prior, np.full(11, 0.1), post, gated=2, pointing_samples=300, above_level=2)
    assert not quiet.contradicted and quiet.summary() == "" and quiet.parameters == ()
    assert quiet.shift.dof == 11 and quiet.shift.p_value > SHIFT_TAIL_PROBABILITY
    moved = np.zeros(11)
    moved[5] = 4.0  # z6 four prior sigmas, with half its variance removed: chi2 32 on 11
    verdict = assess(np.zeros(11), prior, moved, post, gated=0, pointing_samples=300, above_level=0)
    assert verdict.contradicted and verdict.parameters == ("z6",)
    assert verdict.reasons[0].startswith("shift chi2 32.0 on 11 observed directions")
    gated = assess(np.zeros(11), prior, np.zeros(11), post, gated=16, pointing_samples=300, above_level=0)
    assert gated.reasons == ("16 of 300 pointing samples beyond the innovation gate",)
    assert not assess(np.zeros(11), prior, np.zeros(11), post, gated=15, pointing_samples=300,
                      above_level=0).contradicted  # 5 % exactly is not beyond
    level = assess(np.zeros(11), prior, np.zeros(11), post, 0, 300, above_level=MIN_COUNT)
    assert level.reasons == (f"{MIN_COUNT} samples above the prior's boresight level",)
    lobe = assess(np.zeros(11), prior, np.zeros(11), post, 0, 0, 0, misplaced=5, no_main_lobe=40)
    assert lobe.reasons == ("5 samples below the main lobe where the solution puts the main lobe",
                            "none of the 40 samples at the pattern points was in the main lobe: the antenna is "
                            "not where the prior points it")
    assert "no wider prior resolved it" in lobe.summary()
    assert "variance x16" in replace(lobe, inflation=16.0).summary()


def test_a_verdict_survives_the_message_fields() -> None:
    moved = np.zeros(11)
    moved[10] = 9.5
    verdict = replace(assess(np.zeros(11), np.eye(11), moved, np.eye(11) * 0.2, 0, 200, 40), inflation=64.0)
    j = verdict.to_json()
    fields = SimpleNamespace(**{k: j[k] for k in ("shift_chi2", "shift_dof", "shift_p_value", "gated",
                                                   "pointing_samples", "above_level", "misplaced", "no_main_lobe",
                                                   "inflation", "reasons", "parameters")},
                             whitened_shift=list(j["whitened_shift"].values()), contradicted=True)
    back = verdict_from(fields)
    assert back is not None and back.to_json() == j
    assert verdict_from(SimpleNamespace(**{**vars(fields), "inflation": 0.0})) is None  # not assessed
    assert verdict_from(None) is None  # a message from before the check was kept


# --- whole passes: truths far outside the prior ------------------------------------------

def _first_calibration(world: WorldConfig, z_sigmas: dict[str, float] | None = None,
                       z11_offset_dbm: float | None = None, acquisition: bool = True) -> dict:
    truth = world.truth
    z = truth.z_si.copy()
    sigma = np.sqrt(np.diag(world.prior_cov))
    for name, k in (z_sigmas or {}).items():
        j = PARAMETER_NAMES.index(name)
        z[j] = world.prior_mean[j] + k * sigma[j]
    offsets = dict(truth.z11_offset_dbm)
    if z11_offset_dbm is not None:
        offsets = {c.number: z11_offset_dbm for c in world.schedule.calibrations}
    flown = world.with_truth(replace(truth, z_si=z, z11_offset_dbm=offsets))
    if not acquisition:
        flown = replace(flown, models=replace(flown.models,
                                              acquisition=replace(flown.models.acquisition, enabled=False)))
    run = run_offline(flown, max_calibrations=1)
    return run.calibrations[0]


def _normalised(cal: dict, names: tuple[str, ...]) -> list[float]:
    return [(cal["estimate"][n] - cal["truth"][n]) / cal["sigma"][n] for n in names]


def test_a_truth_inside_the_prior_is_not_contradicted_and_keeps_its_answer(world: WorldConfig) -> None:
    cal = _first_calibration(world)
    assert cal["contradiction"]["contradicted"] is False and cal["contradiction"]["inflation"] == 1.0
    assert cal["contradiction"]["summary"] == ""


@pytest.mark.parametrize(("z_sigmas", "z11", "acquisition", "cue"), [
    ({"z6": 10.0}, None, True, "shift chi2"),
    ({"z9": 10.0}, None, True, "shift chi2"),
    (None, 10.0, True, "samples above the prior's boresight level"),
    ({"z2": 10.0}, None, False, "samples below the main lobe where the solution puts the main lobe"),
])
def test_a_truth_ten_sigma_out_is_contradicted_and_still_converges(world: WorldConfig, z_sigmas, z11, acquisition,
                                                                   cue) -> None:
    """z6 10 sigma out (observed), z9 10 sigma out (1.8 deg: the Earth is found by the acquisition
    search), z11 10 dB above its prediction (the level screens would reject every on-boresight
    sample), z2 10 sigma out without the search (the pattern misses the main lobe and the prior's
    solution settles in a wrong basin 2 deg off): each is said, and the pass solved from a wider
    prior ends on the Earth, its posterior consistent with the truth.

    Consistent jointly, not per parameter: one pass sees z4 and z9 (boom and dish offsets about
    the same axis) as one direction (posterior correlation about -0.94 with z9 10 sigma out), so
    their difference keeps what the wider prior leaves of the truth's offset: 10 sigma over a
    prior widened x4 in sigma, about 3 sigma of z4 and of z9 each (2.6 to 3.2 over seeds 0-3),
    and about 9 of the NEES.  The campaign separates them (the later geometries), where
    test_acquisition_campaign.py holds each of z4..z9 within 3 sigma."""
    cal = _first_calibration(world, z_sigmas, z11, acquisition)
    verdict = cal["contradiction"]
    assert verdict["contradicted"] is True
    assert any(cue in r for r in verdict["reasons"]), verdict["reasons"]
    assert verdict["inflation"] > 1.0
    assert cal["samples_used"] > 30
    assert cal["boresight_error_deg"] < 0.1
    assert cal["nees"] < stats.chi2.isf(1.0e-3, len(PARAMETER_NAMES))
    assert max(abs(e) for e in _normalised(cal, ("z5", "z6", "z7", "z8"))) < 3.0


def test_a_truth_ten_sigma_out_in_z2_is_found_by_the_search_and_seen_as_z7(world: WorldConfig) -> None:
    """z2 (yaw sensor null) barely shows in one pass (Section V: z1..z3 barely improve): 15 mrad of
    it points the boresight 0.9 deg off, which the search finds; over the box the data see it as a
    z7 (boom telemetry) error of about 4 sigma, a shift the test does not call beyond chance.  The
    pass ends on the Earth all the same."""
    cal = _first_calibration(world, {"z2": 10.0})
    assert cal["acquisition"] is not None and cal["acquisition"]["found"]
    assert cal["samples_used"] > 200
    assert cal["boresight_error_deg"] < 0.05
    assert cal["rejections"].get("below the main lobe", 0) == 0
