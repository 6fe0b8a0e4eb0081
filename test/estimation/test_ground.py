"""Tests of the ground's knowledge across calibrations (hga_pointing/estimation/ground.py, Section V)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hga_pointing.config import FlipFlopReset, ResetPolicy
from hga_pointing.estimation.campaign import make_ground, pass_settings
from hga_pointing.estimation.ground import GroundSegment, compensation_reset
from hga_pointing.estimation.pipeline import CalibrationPass
from hga_pointing.model.error_model import PARAMETER_NAMES, Z11
from hga_pointing.model.pointing import Solution
from hga_pointing.records import NavRecord
from hga_pointing.sequencing.actions import CalibrationPlan
from hga_pointing.sim.world import Navigation, WorldConfig

POT_VARIANCE_RAD2 = (math.radians(0.04) / math.sqrt(12.0)) ** 2
"""Fine-pot resolution (0.04 deg) as a uniform error, Section III."""
Z7, Z9 = 6, 8
GEOMETRY = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
"""z1..z10: everything the z11 reset leaves alone."""


@pytest.fixture(scope="module")
def nav(world: WorldConfig) -> NavRecord:
    return Navigation(world).record(73.0 * 86400.0)


def plan(number: int, solution: Solution) -> CalibrationPlan:
    return CalibrationPlan(number=number, index=1, total=9, day_from_launch=73.0, solution=solution,
                           pattern="revised_backlash", start_time_s=73.0 * 86400.0, expected_boom_rad=1.0,
                           expected_dish_rad=0.5, compensated=False)


def posterior(world: WorldConfig) -> tuple[np.ndarray, np.ndarray]:
    """A posterior-like state: shifted mean, shrunk and correlated covariance (z11 correlated too)."""
    rng = np.random.default_rng(5)
    sigma = np.sqrt(np.diag(world.prior_cov)) * 0.2
    factor = rng.normal(size=(11, 11))
    corr = factor @ factor.T
    corr /= np.sqrt(np.outer(np.diag(corr), np.diag(corr)))
    cov = corr * np.outer(sigma, sigma)
    mean = np.array(world.prior_mean, dtype=float) + sigma
    mean[Z11] = -140.0
    return mean, cov


def ground_with(world: WorldConfig, policy: ResetPolicy, parameters: tuple[str, ...] = (),
                done: int = 3, last: Solution | None = Solution.PRIMARY) -> GroundSegment:
    ground = GroundSegment(world.prior_mean, world.prior_cov, pass_settings(world), FlipFlopReset(policy, parameters))
    ground.mean, ground.cov = posterior(world)
    ground.calibrations_done = done
    ground.last_solution = last
    return ground


def test_pot_resolution_constant_matches_the_memo(world: WorldConfig) -> None:
    from hga_pointing.estimation.pass_types import POT_SIGMA_RAD

    assert POT_SIGMA_RAD**2 == pytest.approx(POT_VARIANCE_RAD2, rel=1e-12)
    assert math.degrees(math.sqrt(POT_VARIANCE_RAD2)) == pytest.approx(0.011547, abs=1e-6)


def test_first_prior_is_table_3_with_z11_at_the_predicted_level(world: WorldConfig, nav: NavRecord) -> None:
    ground = make_ground(world)
    assert not ground.has_estimate and ground.estimate() is None
    mean, cov = ground.pass_prior(plan(1, Solution.PRIMARY), nav)
    assert mean[Z11] == pytest.approx(nav.predicted_x_level_dbm + world.prior_mean[Z11], abs=1e-12)
    assert mean[Z11] == pytest.approx(nav.predicted_x_level_dbm, abs=1e-12)  # Table 3: 0 +- 1 dBm deviation
    np.testing.assert_array_equal(mean[GEOMETRY], world.prior_mean[GEOMETRY])
    np.testing.assert_array_equal(cov, world.prior_cov)  # no pot noise before the first calibration
    assert cov[Z11, Z11] == 1.0


def test_z11_is_recentred_with_unit_variance_and_no_correlations(world: WorldConfig, nav: NavRecord) -> None:
    ground = ground_with(world, ResetPolicy.NONE)
    before_mean, before_cov = ground.mean.copy(), ground.cov.copy()
    assert np.count_nonzero(before_cov[Z11, :Z11]) == Z11  # correlated before
    mean, cov = ground.pass_prior(plan(5, Solution.PRIMARY), nav)
    assert mean[Z11] == pytest.approx(nav.predicted_x_level_dbm, abs=1e-12)
    assert cov[Z11, Z11] == 1.0
    assert np.all(cov[Z11, :Z11] == 0.0) and np.all(cov[:Z11, Z11] == 0.0)
    np.testing.assert_array_equal(mean[GEOMETRY], before_mean[GEOMETRY])
    # z1..z10 unchanged: the nulls are constants; the pass models the
    # fine-pot resolution error beside them (no process noise here)
    np.testing.assert_array_equal(cov[:Z11, :Z11], before_cov[:Z11, :Z11])
    # the ground's own state is not touched by asking for a prior
    np.testing.assert_array_equal(ground.cov, before_cov)


@pytest.mark.parametrize("policy", [ResetPolicy.NONE, ResetPolicy.COMPENSATION_ONLY])
def test_flip_flop_none_and_compensation_only_keep_the_knowledge(world: WorldConfig, nav: NavRecord,
                                                                 policy: ResetPolicy) -> None:
    ground = ground_with(world, policy)
    same, _ = ground.pass_prior(plan(7, Solution.PRIMARY), nav)
    mean, cov = ground.pass_prior(plan(8, Solution.SECONDARY), nav)
    np.testing.assert_array_equal(mean, same)
    np.testing.assert_array_equal(cov[:Z11, :Z11], ground.cov[:Z11, :Z11])
    assert compensation_reset(policy) is (policy is ResetPolicy.COMPENSATION_ONLY)


def test_flip_flop_all_restores_the_prior_covariance(world: WorldConfig, nav: NavRecord) -> None:
    ground = ground_with(world, ResetPolicy.ALL)
    mean, cov = ground.pass_prior(plan(8, Solution.SECONDARY), nav)
    np.testing.assert_allclose(cov, np.array(world.prior_cov, dtype=float), rtol=1e-14, atol=0.0)
    np.testing.assert_array_equal(mean[GEOMETRY], ground.mean[GEOMETRY])  # the mean is kept
    assert compensation_reset(ResetPolicy.ALL) is True
    # same solution: no reset, whatever the policy
    _, kept = ground.pass_prior(plan(7, Solution.PRIMARY), nav)
    assert kept[0, 0] == pytest.approx(ground.cov[0, 0], rel=1e-14)
    assert kept[0, 0] < 0.1 * world.prior_cov[0, 0]


def test_flip_flop_covariance_resets_only_the_listed_parameters(world: WorldConfig, nav: NavRecord) -> None:
    listed = ("z4", "z5", "z6", "z7", "z8", "z9")
    reset = [PARAMETER_NAMES.index(p) for p in listed]
    kept = [0, 1, 2, 9]
    ground = ground_with(world, ResetPolicy.COVARIANCE, listed)
    _, cov = ground.pass_prior(plan(8, Solution.SECONDARY), nav)
    expected_block = np.array(world.prior_cov, dtype=float)[np.ix_(reset, reset)]
    np.testing.assert_allclose(cov[np.ix_(reset, reset)], expected_block, rtol=1e-14, atol=0.0)
    assert np.all(cov[np.ix_(reset, kept)] == 0.0)
    np.testing.assert_array_equal(cov[np.ix_(kept, kept)], ground.cov[np.ix_(kept, kept)])
    assert compensation_reset(ResetPolicy.COVARIANCE) is False


def test_begin_and_end_carry_the_posterior(world: WorldConfig, nav: NavRecord) -> None:
    ground = make_ground(world)
    first = plan(1, Solution.PRIMARY)
    calibration = ground.begin(first, nav)
    assert isinstance(calibration, CalibrationPass)
    prior_mean, prior_cov = ground.pass_prior(first, nav)
    np.testing.assert_array_equal(calibration.prior_mean, prior_mean)
    np.testing.assert_array_equal(calibration.prior_cov, prior_cov)
    result = ground.end(calibration, degraded_points=(3,))  # no samples: the posterior is the prior
    assert result.samples_used == 0 and result.degraded_points == (3,)
    np.testing.assert_allclose(ground.mean, prior_mean, rtol=1e-12, atol=1e-15)
    assert (ground.calibrations_done, ground.last_solution, len(ground.results)) == (1, Solution.PRIMARY, 1)
    assert ground.has_estimate
    np.testing.assert_array_equal(ground.estimate(), ground.mean)
    _, second_cov = ground.pass_prior(plan(2, Solution.PRIMARY), nav)
    assert second_cov[Z7, Z7] == ground.cov[Z7, Z7]  # no process noise on the constant nulls


def test_state_round_trip(world: WorldConfig, nav: NavRecord) -> None:
    ground = ground_with(world, ResetPolicy.COVARIANCE, ("z7", "z9"), done=4, last=Solution.SECONDARY)
    ground.backlash_rad = (0.0043, 0.0017)
    ground.samples_used_total = 812
    state = json.loads(json.dumps(ground.to_state_dict()))
    fresh = make_ground(world)
    fresh.restore(state)
    np.testing.assert_array_equal(fresh.mean, ground.mean)
    np.testing.assert_array_equal(fresh.cov, ground.cov)
    assert fresh.backlash_rad == (0.0043, 0.0017)
    assert (fresh.last_solution, fresh.calibrations_done, fresh.samples_used_total) == (Solution.SECONDARY, 4, 812)
    for number, solution in ((9, Solution.SECONDARY), (10, Solution.PRIMARY)):
        fresh.flip_flop = ground.flip_flop
        a = ground.pass_prior(plan(number, solution), nav)
        b = fresh.pass_prior(plan(number, solution), nav)
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[1], b[1])
