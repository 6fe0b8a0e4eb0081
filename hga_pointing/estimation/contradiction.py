"""Do a calibration's data contradict the prior it started from?

The memo's own estimates lie 7-12 sigma outside its a priori (Table 3, calibration 11: z1, z2, z9) and
z10 78 sigma out, so the ground must notice when the spacecraft disagrees with the prior rather than
trust the prior and gate the data away.  :func:`assess` returns a :class:`Contradiction` from four cues:
the **shift** of the mean over the directions the pass observed (:func:`shift_test`, chi-square), too
many samples beyond the innovation **gate**, samples above the prior's boresight **level** z11, and
samples below the **main lobe** (z11 - 10 dB, Section II) where the solution predicts it.  A contradicted
pass is solved again from a wider prior (:data:`INFLATION_LADDER`, :func:`widened_prior`); the scale is
reported, and when none resolves the contradiction the prior's solution is kept and the verdict says so.

Design notes: docs/design.md, "estimation/contradiction.py: data against the prior".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.special import chdtrc

from hga_pointing.model.error_model import PARAMETER_NAMES

OBSERVED_FRACTION = 0.1
"""A whitened direction is observed when the pass removed at least this fraction of its prior variance."""
SHIFT_TAIL_PROBABILITY = 1.0e-3
"""Chance rate of the shift cue per calibration with the prior right."""
MAX_GATED_FRACTION = 0.05
"""Pointing samples gated beyond this fraction contradict the prior."""
MIN_COUNT = 3
"""Fewest gated or above-level samples that make a cue (one or two can be a stray sample)."""
INFLATION_LADDER = (4.0, 16.0, 64.0, 256.0, 1024.0)
"""Prior covariance scales tried, in order, on a contradicted pass (sigma x2 .. x32)."""
RESOLVED_P_VALUE = 0.05
"""A widened prior resolves a contradiction when its solution's shift test has at least this p-value."""
MISPLACED_MARGIN_DB = 3.0
"""How far above the main-lobe edge the solution must put a sample measured below it, dB."""
NAMED_PARAMETERS = 3
"""How many parameters a contradiction names (largest whitened shifts first)."""
NAMED_SHIFT_SIGMA = 0.5
"""A parameter is named only when the data moved it at least this many prior sigmas."""


@dataclass(frozen=True)
class ShiftTest:
    """The shift cue (see the module docstring)."""

    chi2: float
    dof: int
    p_value: float
    whitened_shift: NDArray[np.float64]
    """(x_post - x_prior) / sigma_prior per parameter."""


def shift_test(prior_mean: NDArray[np.float64], prior_cov: NDArray[np.float64],
               mean: NDArray[np.float64], cov: NDArray[np.float64]) -> ShiftTest:
    """T over the observed directions, its degrees of freedom and its chi-square tail probability
    (``scipy.special.chdtrc``, the function ``scipy.stats.chi2.sf`` evaluates, without importing
    ``scipy.stats``: a third of a reduction tool's start-up)."""

    sigma = np.sqrt(np.diag(prior_cov))
    scale = np.outer(sigma, sigma)
    lower = np.linalg.cholesky(prior_cov / scale)
    inverse = np.linalg.inv(lower)
    whitened = (np.asarray(mean, dtype=float) - np.asarray(prior_mean, dtype=float)) / sigma
    removed = np.eye(len(sigma)) - inverse @ (np.asarray(cov, dtype=float) / scale) @ inverse.T
    fractions, vectors = np.linalg.eigh(0.5 * (removed + removed.T))
    observed = fractions > OBSERVED_FRACTION
    components = vectors[:, observed].T @ (inverse @ whitened)
    chi2 = float(np.sum(components**2 / fractions[observed]))
    dof = int(np.count_nonzero(observed))
    p_value = float(chdtrc(dof, chi2)) if dof else 1.0
    return ShiftTest(chi2, dof, p_value, whitened)


@dataclass(frozen=True)
class Contradiction:
    """The verdict on one pass: which cues fired, and what the reduction did about it."""

    shift: ShiftTest
    gated: int
    pointing_samples: int
    above_level: int
    misplaced: int
    """Samples below the main lobe where the solution predicts the main lobe."""
    no_main_lobe: int
    """Samples at the pattern points when none was in the main lobe (0 when some were)."""
    reasons: tuple[str, ...]
    parameters: tuple[str, ...]
    """The parameters the data moved furthest, in prior sigmas (empty unless contradicted)."""
    inflation: float = 1.0
    """The prior covariance scale of the reported solution (1: the prior as it was)."""

    @property
    def contradicted(self) -> bool:
        return bool(self.reasons)

    @property
    def resolved(self) -> bool:
        """No cue fired and the shift is unremarkable (p >= :data:`RESOLVED_P_VALUE`)."""
        return not self.reasons and self.shift.p_value >= RESOLVED_P_VALUE

    def summary(self) -> str:
        """One line for logs, /diagnostics and the estimate message ('' when not contradicted)."""
        if not self.contradicted:
            return ""
        moved = ", ".join(f"{name} {self.shift.whitened_shift[PARAMETER_NAMES.index(name)]:+.1f} sigma"
                          for name in self.parameters)
        solved = (f"; solved from a wider prior (variance x{self.inflation:g} along the data's shift)"
                  if self.inflation > 1.0 else "; no wider prior resolved it, the prior's solution was kept")
        return "data contradict the prior: " + "; ".join(self.reasons) + (f" ({moved})" if moved else "") + solved

    def to_json(self) -> dict[str, Any]:
        return {"contradicted": self.contradicted, "reasons": list(self.reasons), "parameters": list(self.parameters),
                "shift_chi2": self.shift.chi2, "shift_dof": self.shift.dof, "shift_p_value": self.shift.p_value,
                "whitened_shift": {n: float(v) for n, v in zip(PARAMETER_NAMES, self.shift.whitened_shift,
                                                               strict=True)},
                "gated": self.gated, "pointing_samples": self.pointing_samples, "above_level": self.above_level,
                "misplaced": self.misplaced, "no_main_lobe": self.no_main_lobe,
                "inflation": self.inflation, "summary": self.summary()}


def assess(prior_mean: NDArray[np.float64], prior_cov: NDArray[np.float64], mean: NDArray[np.float64],
           cov: NDArray[np.float64], gated: int, pointing_samples: int, above_level: int, misplaced: int = 0,
           no_main_lobe: int = 0) -> Contradiction:
    """Apply the cues of the module docstring to one pass's solution.

    Args:
        prior_mean, prior_cov: the prior the pass started from (SI).
        mean, cov: its solution.
        gated: samples the solution's innovation gate rejected, of ``pointing_samples``.
        above_level: samples above the prior's boresight level.
        misplaced: samples below the main lobe that the solution puts at least
            :data:`MISPLACED_MARGIN_DB` above its edge.
        no_main_lobe: samples at the pattern points when none was in the main lobe.
    """
    shift = shift_test(prior_mean, prior_cov, mean, cov)
    reasons = []
    if shift.p_value < SHIFT_TAIL_PROBABILITY:
        reasons.append(f"shift chi2 {shift.chi2:.1f} on {shift.dof} observed directions, p = {shift.p_value:.1g}")
    if gated >= MIN_COUNT and gated > MAX_GATED_FRACTION * pointing_samples:
        reasons.append(f"{gated} of {pointing_samples} pointing samples beyond the innovation gate")
    if above_level >= MIN_COUNT:
        reasons.append(f"{above_level} samples above the prior's boresight level")
    if misplaced >= MIN_COUNT:
        reasons.append(f"{misplaced} samples below the main lobe where the solution puts the main lobe")
    if no_main_lobe >= MIN_COUNT:
        reasons.append(f"none of the {no_main_lobe} samples at the pattern points was in the main lobe: "
                       f"the antenna is not where the prior points it")
    named: tuple[str, ...] = ()
    if reasons:
        order = np.argsort(-np.abs(shift.whitened_shift))[:NAMED_PARAMETERS]
        named = tuple(PARAMETER_NAMES[i] for i in order if abs(shift.whitened_shift[i]) >= NAMED_SHIFT_SIGMA)
    return Contradiction(shift, int(gated), int(pointing_samples), int(above_level), int(misplaced),
                         int(no_main_lobe), tuple(reasons), named)


_UNDERFLOW_GUARD = 1.0e-150
"""A whitened shift smaller than this (sigma) is scaled up before its norm is taken."""


def widened_prior(prior_cov: NDArray[np.float64], prior_mean: NDArray[np.float64], mean: NDArray[np.float64],
                  scale: float) -> NDArray[np.float64]:
    """The prior covariance widened by ``scale`` along the whitened shift and by sqrt(scale) elsewhere.

    With P = L L' and u the unit vector along L^-1 (mean - prior_mean):
    P' = L (sqrt(s) I + (s - sqrt(s)) u u') L'.  Along the shift the data
    contradicted the prior, so its variance there grows most; the rest of a
    contradicted prior is trusted less too (a truth far out along one
    parameter is only partly in the directions one pass observes).  When the
    mean did not move, the whole covariance is scaled by ``scale``.
    """
    lower = np.linalg.cholesky(prior_cov)
    shift = np.linalg.solve(lower, np.asarray(mean, dtype=float) - np.asarray(prior_mean, dtype=float))
    largest = float(np.max(np.abs(shift)))
    if 0.0 < largest < _UNDERFLOW_GUARD:
        shift = shift / largest  # its squares would underflow, and its norm with them: a direction only
    norm = float(np.linalg.norm(shift))
    if not (math.isfinite(norm) and norm > 0.0):
        return prior_cov * scale
    axis = lower @ (shift / norm)
    root = math.sqrt(scale)
    widened = prior_cov * root + (scale - root) * np.outer(axis, axis)
    return 0.5 * (widened + widened.T)


def verdict_from(fields: Any) -> Contradiction | None:
    """The verdict a ``hga_msgs/PriorCheck`` (or any object with its fields) carries;
    None when it holds none (``inflation`` 0: not assessed, or a message before the final)."""
    if fields is None or not float(fields.inflation) > 0.0:
        return None
    shift = ShiftTest(float(fields.shift_chi2), int(fields.shift_dof), float(fields.shift_p_value),
                      np.array(fields.whitened_shift, dtype=float))
    return Contradiction(shift, int(fields.gated), int(fields.pointing_samples), int(fields.above_level),
                         int(fields.misplaced), int(fields.no_main_lobe), tuple(str(r) for r in fields.reasons),
                         tuple(str(p) for p in fields.parameters), float(fields.inflation))
