"""What a calibration taught (hga_pointing/estimation/information.py): sigma ratios and bits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hga_pointing.estimation.information import UNOBSERVED_SIGMA_RATIO, pass_information
from hga_pointing.model.error_model import N_PARAMS, PARAMETER_NAMES


def _spd(rng: np.random.Generator) -> np.ndarray:
    a = rng.normal(size=(N_PARAMS, N_PARAMS))
    return a @ a.T + N_PARAMS * np.eye(N_PARAMS)


def test_diagonal_prior_and_posterior() -> None:
    prior = np.diag(np.full(N_PARAMS, 4.0))
    post_sigma = np.array([2.0, 1.0, 0.5, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 1.9, 0.02])
    info = pass_information(prior, np.diag(post_sigma ** 2))
    assert info.sigma_ratio["z1"] == pytest.approx(1.0)
    assert info.sigma_ratio["z2"] == pytest.approx(0.5)
    assert info.information_bits["z2"] == pytest.approx(1.0)  # sigma halved: one bit
    assert info.information_bits["z3"] == pytest.approx(2.0)
    assert info.information_bits["z11"] == pytest.approx(math.log2(100.0))
    # Independent parameters: the pass's information is the sum of the marginal ones.
    assert info.joint_information_bits == pytest.approx(sum(info.information_bits.values()))
    # 0.95 is above the threshold (less than 10 % learnt), 0.5 is not.
    assert UNOBSERVED_SIGMA_RATIO == 0.9
    assert info.unobserved == ("z1", "z4", "z5", "z6", "z7", "z8", "z9", "z10")


def test_a_combination_learnt_shows_in_the_pass_bits_not_in_the_marginals() -> None:
    prior = np.eye(N_PARAMS)
    # The pass measured z1 + z2 well and neither alone: each marginal sigma drops only to
    # sqrt(0.5 + 0.5 * 0.01) (0.71), the pair's information is log2(10) = 3.3 bits.
    v = np.zeros(N_PARAMS)
    v[:2] = 1.0 / math.sqrt(2.0)
    post = np.eye(N_PARAMS) - (1.0 - 0.01) * np.outer(v, v)
    info = pass_information(prior, post)
    assert info.sigma_ratio["z1"] == pytest.approx(math.sqrt(0.505))
    assert info.joint_information_bits == pytest.approx(math.log2(10.0))
    assert info.joint_information_bits > info.information_bits["z1"] + info.information_bits["z2"]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), log_scale=st.lists(st.floats(-6.0, 6.0), min_size=N_PARAMS,
                                                            max_size=N_PARAMS))
def test_units_do_not_change_what_was_learnt(seed: int, log_scale: list[float]) -> None:
    """SI or Table 3 units, mrad or rad: a change of units is a diagonal scaling of z,
    and neither the sigma ratios nor the bits may move."""
    rng = np.random.default_rng(seed)
    prior = _spd(rng)
    # A posterior no wider than the prior: a Kalman update P+ = P - P H^T S^-1 H P.
    h = rng.normal(size=(3, N_PARAMS))
    s = h @ prior @ h.T + np.eye(3)
    post = prior - prior @ h.T @ np.linalg.solve(s, h @ prior)
    d = np.diag(np.exp(log_scale))
    a, b = pass_information(prior, post), pass_information(d @ prior @ d, d @ post @ d)
    for name in PARAMETER_NAMES:
        assert b.sigma_ratio[name] == pytest.approx(a.sigma_ratio[name], rel=1e-9)
        assert a.sigma_ratio[name] <= 1.0 + 1e-12
    assert b.joint_information_bits == pytest.approx(a.joint_information_bits, rel=1e-7, abs=1e-9)
    assert a.joint_information_bits >= 0.0


def test_a_covariance_that_is_not_one_is_refused_naming_which() -> None:
    good = np.eye(N_PARAMS)
    with pytest.raises(ValueError, match="posterior covariance: expected 11 x 11"):
        pass_information(good, np.eye(3))
    bad = np.eye(N_PARAMS)
    bad[4, 4] = math.nan
    with pytest.raises(ValueError, match="prior covariance: variances must be finite and positive"):
        pass_information(bad, good)
    indefinite = np.eye(N_PARAMS)
    indefinite[0, 1] = indefinite[1, 0] = 2.0
    with pytest.raises(ValueError, match="not positive definite"):
        pass_information(good, indefinite)
