"""What a calibration taught: its posterior against the prior it started from.

Table 3 of the memo lists each parameter's a priori sigma beside its sigma
after each calibration; its own columns show z1 to z3 barely improving and
z4 to z10 improving well.  Here each pass is measured the same way against
the prior it started from (the previous calibration's estimate after the
between-calibration reset, or the Table 3 prior at the first one):

* the sigma ratio ``sigma_post / sigma_prior`` per parameter;
* the information gained per parameter, ``log2(sigma_prior / sigma_post)``
  bits (one bit halves the sigma), from the marginal variances;
* the information of the whole pass, ``0.5 log2(det P_prior / det P_post)``
  bits: the mutual information between the pass's data and z under the
  filter's linear-Gaussian model, which also counts what was learnt about
  combinations of parameters (correlations) that no marginal shows;
* the parameters the pass could not observe: those whose sigma shrank by
  less than :data:`UNOBSERVED_SIGMA_RATIO` allows.  z10 is one in every pass:
  the box pattern moves the signal by only about 0.05 dB per rad^-1 of k2,
  so its posterior sigma stays at its prior.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hga_pointing.model.error_model import N_PARAMS, PARAMETER_NAMES

UNOBSERVED_SIGMA_RATIO = 0.9
"""A pass that leaves a parameter's sigma above this fraction of its prior sigma
(less than a 10 % reduction, 0.15 bit) did not observe that parameter."""


@dataclass(frozen=True)
class PassInformation:
    """What one calibration pass taught (see the module docstring)."""

    sigma_ratio: dict[str, float]
    """Per parameter, posterior sigma / prior sigma of the pass (1: nothing learnt)."""
    information_bits: dict[str, float]
    """Per parameter, log2(prior sigma / posterior sigma), bits."""
    joint_information_bits: float
    """0.5 log2(det P_prior / det P_post), bits."""
    unobserved: tuple[str, ...]
    """The parameters whose sigma ratio exceeds :data:`UNOBSERVED_SIGMA_RATIO`, in z order."""

    def to_json(self) -> dict[str, object]:
        return {"sigma_ratio": dict(self.sigma_ratio), "information_bits": dict(self.information_bits),
                "joint_information_bits": self.joint_information_bits, "unobserved": list(self.unobserved),
                "unobserved_sigma_ratio": UNOBSERVED_SIGMA_RATIO}


def pass_information(prior_cov: NDArray[np.float64], post_cov: NDArray[np.float64]) -> PassInformation:
    """What a pass taught, from the 11 x 11 covariance it started from and the one it ended with (SI).

    Raises:
        ValueError: a covariance that is not 11 x 11, or not positive definite
            (its determinant, or a variance, is not positive).
    """
    prior = np.asarray(prior_cov, dtype=float)
    post = np.asarray(post_cov, dtype=float)
    for name, cov in (("prior", prior), ("posterior", post)):
        if cov.shape != (N_PARAMS, N_PARAMS):
            raise ValueError(f"{name} covariance: expected {N_PARAMS} x {N_PARAMS}, got {cov.shape}")
        if not np.all(np.isfinite(cov)) or np.any(np.diag(cov) <= 0.0):
            raise ValueError(f"{name} covariance: variances must be finite and positive, got {np.diag(cov)}")
    ratio = np.sqrt(np.diag(post) / np.diag(prior))
    sign_prior, logdet_prior = np.linalg.slogdet(prior)
    sign_post, logdet_post = np.linalg.slogdet(post)
    if sign_prior <= 0 or sign_post <= 0:
        raise ValueError("a covariance is not positive definite: "
                         f"sign of det(prior) {sign_prior:g}, of det(posterior) {sign_post:g}")
    return PassInformation(
        sigma_ratio={n: float(r) for n, r in zip(PARAMETER_NAMES, ratio, strict=True)},
        information_bits={n: float(-np.log2(r)) for n, r in zip(PARAMETER_NAMES, ratio, strict=True)},
        joint_information_bits=float(0.5 * (logdet_prior - logdet_post) / np.log(2.0)),
        unobserved=tuple(n for n, r in zip(PARAMETER_NAMES, ratio, strict=True) if r > UNOBSERVED_SIGMA_RATIO),
    )
