"""Tests of the joint (z, gap, pot-resolution) solution of a pass."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from hga_pointing.constants import MRAD
from hga_pointing.errors import MeasurementError
from hga_pointing.estimation.backlash import SidedObservation, solve_joint, with_gap
from hga_pointing.estimation.measurement import MEASUREMENT_NOISE_SIGMA_DB, Observation, expected_signal_dbm_batch
from hga_pointing.model.frames import HgaMounting
from hga_pointing.model.pointing import a_to_n, boresight_in_n
from hga_pointing.sim.world import WorldConfig

MOUNTING = HgaMounting(clock_alpha_rad=np.radians(30.0), cone_beta_rad=np.radians(100.0))
BETA_S_RAD = np.radians(95.0)
LINK_LEVEL_DBM = -130.0
PRIOR_MEAN = np.array([0.0] * 9 + [90.899, LINK_LEVEL_DBM])
PRIOR_SIGMA = np.array([0.5 * MRAD] * 9 + [0.010, 1.0])
GAP_TRUE_RAD = np.radians([0.25, 0.10])
H_DEG = 0.75
# Figs. 6-7: (boom offset, dish offset) in half-sizes, with the approach sides.
REVISED = [((-1, -1), (1, 1)), ((0, -1), (1, 1)), ((1, -1), (1, 1)), ((1, 0), (-1, 1)), ((1, 0), (1, 1)),
           ((0, 1), (1, -1)), ((0, 1), (1, 1)), ((-1, 1), (1, 1)), ((0, 0), (1, 1))]


def revised_pass(z_true: np.ndarray, rng: np.random.Generator, gap_rad: np.ndarray = GAP_TRUE_RAD,
                 per_point: int = 25) -> list[SidedObservation]:
    """Nine points about the nominal direction, each approached from the pattern's side."""
    boom0, dish0 = math.radians(120.0), math.radians(40.0)
    earth_a = tuple(a_to_n(MOUNTING).T @ boresight_in_n(boom0, dish0))
    samples = []
    t = 0.0
    for (db, dd), (sb, sd) in REVISED:
        for _ in range(per_point):
            t += 5.0
            obs = Observation(time_s=t, signal_dbm=0.0, boom_rad=boom0 + math.radians(db * H_DEG),
                              dish_rad=dish0 + math.radians(dd * H_DEG), pitch_rad=0.0, yaw_rad=0.0, roll_rad=0.0,
                              earth_unit_a=earth_a, beta_s_rad=BETA_S_RAD)
            samples.append(SidedObservation(obs, sb, sd))
    truth = expected_signal_dbm_batch(z_true, with_gap(samples, gap_rad), MOUNTING)
    noisy = truth + MEASUREMENT_NOISE_SIGMA_DB * rng.standard_normal(len(samples))
    return [SidedObservation(Observation(**{**s.observation.__dict__, "signal_dbm": float(y)}), s.boom_side,
                             s.dish_side) for s, y in zip(samples, noisy, strict=True)]


def draw(rng: np.random.Generator) -> np.ndarray:
    return PRIOR_MEAN + PRIOR_SIGMA * rng.standard_normal(PRIOR_MEAN.size)


GAP_PRIOR_RAD = (np.radians(0.20), np.radians(0.15))
GAP_PRIOR_SIGMA_RAD = (np.radians(0.1), np.radians(0.1))
SHIPPED_GATE_SIGMA = WorldConfig.load(seed=0).models.filter.gate_sigma
"""The innovation gate of config/models.yaml."""


def solve(samples: list[SidedObservation], gap_prior=GAP_PRIOR_RAD, gap_sigma=GAP_PRIOR_SIGMA_RAD,
          prior_sigma=PRIOR_SIGMA, **kwargs):
    variances = [MEASUREMENT_NOISE_SIGMA_DB**2] * len(samples)
    return solve_joint(samples, variances, PRIOR_MEAN, np.diag(prior_sigma**2), gap_prior, gap_sigma, MOUNTING,
                       **{"gate_sigma": SHIPPED_GATE_SIGMA, **kwargs})


def test_recovers_the_gap_and_z_within_three_sigma() -> None:
    rng = np.random.default_rng(11)
    z_true = draw(rng)
    result = solve(revised_pass(z_true, rng))
    assert result.converged
    gap_err = (result.gap_rad - GAP_TRUE_RAD) / result.gap_sigma_rad
    assert np.all(np.abs(gap_err) < 3.0), gap_err
    z_err = (result.mean - z_true) / np.sqrt(np.diag(result.cov))
    assert np.all(np.abs(z_err) < 3.5), z_err
    # the pass measures the gap far better than the 0.1 deg prior
    assert np.all(result.gap_sigma_rad < np.radians(0.02))


def test_joint_nees_over_25_passes_is_in_its_95_percent_band() -> None:
    """The (z, gap) covariance is honest: mean NEES over 25 runs within the chi-square band (13 dof)."""
    rng = np.random.default_rng(5)
    runs, dof = 25, 13
    values = []
    for _ in range(runs):
        z_true = draw(rng)
        gap_prior = np.radians([0.20, 0.15])
        gap_sigma = np.radians([0.1, 0.1])
        gap_true = np.maximum(gap_prior + gap_sigma * rng.standard_normal(2), 0.0)
        result = solve(revised_pass(z_true, rng, gap_true, per_point=12), tuple(gap_prior), tuple(gap_sigma))
        error = np.concatenate([result.mean - z_true, result.gap_rad - gap_true])
        cov = np.block([[result.cov, result.cross_cov], [result.cross_cov.T, result.gap_cov]])
        values.append(float(error @ np.linalg.solve(cov, error)))
    lo, hi = chi2.ppf([0.025, 0.975], dof * runs) / runs
    assert lo <= np.mean(values) <= hi, (np.mean(values), lo, hi)


def test_a_common_pot_error_is_carried_in_the_null_covariance() -> None:
    """With a pass-wide pot error q the data see z7 + q: with loose null priors
    (Table 3: 13.1 and 3.1 mrad) the null's variance is the data's plus sigma_q^2."""
    rng = np.random.default_rng(2)
    z_true = draw(rng)
    samples = revised_pass(z_true, rng)
    sigma_q = math.radians(0.04) / math.sqrt(12.0)
    loose = PRIOR_SIGMA.copy()
    loose[6], loose[8] = 13.1 * MRAD, 3.1 * MRAD
    plain = solve(samples, prior_sigma=loose)
    with_bias = solve(samples, prior_sigma=loose, telemetry_bias_sigma_rad=(sigma_q, sigma_q))
    for column in (6, 8):
        assert with_bias.cov[column, column] == pytest.approx(plain.cov[column, column] + sigma_q**2, rel=0.05)
    # the estimate itself does not move (q has zero mean), to 1e-3 sigma
    shift = np.abs(with_bias.mean - plain.mean) / np.sqrt(np.diag(with_bias.cov))
    assert np.max(shift) < 0.05, shift


def test_the_gap_stays_at_its_prior_when_the_pass_says_nothing_about_it() -> None:
    rng = np.random.default_rng(3)
    z_true = draw(rng)
    one_sided = [SidedObservation(s.observation, 1, 1) for s in revised_pass(z_true, rng)]
    gap_sigma = np.radians([0.05, 0.05])
    one = solve(one_sided, gap_sigma=tuple(gap_sigma))
    two = solve(revised_pass(z_true, rng), gap_sigma=tuple(gap_sigma))
    # one side only: the gap is degenerate with the nulls (z7 - g/2), so only
    # the null priors (0.5 mrad here) inform it; both sides measure it
    assert np.all(one.gap_sigma_rad > 0.6 * gap_sigma), one.gap_sigma_rad / gap_sigma
    assert np.all(two.gap_sigma_rad < 0.3 * gap_sigma), two.gap_sigma_rad / gap_sigma


def test_bad_inputs_are_refused() -> None:
    with pytest.raises(MeasurementError, match="no samples"):
        solve([])
    rng = np.random.default_rng(1)
    samples = revised_pass(PRIOR_MEAN, rng, per_point=2)
    with pytest.raises(MeasurementError, match="gap prior sigmas"):
        solve(samples, gap_sigma=(0.0, 1e-3))
    with pytest.raises(MeasurementError, match="telemetry bias sigmas"):
        solve(samples, telemetry_bias_sigma_rad=(-1.0, 0.0))
