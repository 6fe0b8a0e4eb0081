"""Filter consistency pooled over Monte Carlo campaigns of several seeds.

For an honest filter the normalised estimation error squared of a
calibration, NEES = (x̂ − x)ᵀ P⁻¹ (x̂ − x) over the 11 parameters, is
chi-square with 11 degrees of freedom.  Over N independent runs its mean has
the band chi2(11 N) / N, and no single run should pass the 1e-6 tail point
chi2⁻¹(1 − 1e-6; 11) = 48.9.  Per parameter, e = (ẑ − z)/σ should have mean 0
(band ±1.96/√N) and variance 1 (band chi2(N − 1)/(N − 1)).

Campaigns of one seed share that seed's random streams only through the
run index (:func:`~hga_pointing.estimation.monte_carlo.draw_truth`), so runs of
several seeds are independent draws and pool into one sample.
:func:`pooled_consistency` pools the outputs of
:func:`~hga_pointing.estimation.monte_carlo.run_monte_carlo`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from hga_pointing.errors import HgaError
from hga_pointing.model.error_model import N_PARAMS, PARAMETER_NAMES

TAIL_PROBABILITY = 1.0e-6
"""A single run's NEES beyond this tail is a modelling inconsistency, not chance."""
CONFIDENCE = 0.95
"""Two-sided confidence of the bands."""


def _chi2_band(dof: int, scale: float) -> tuple[float, float]:
    from scipy import stats

    lo = stats.chi2.ppf((1.0 - CONFIDENCE) / 2.0, dof) / scale
    hi = stats.chi2.ppf(1.0 - (1.0 - CONFIDENCE) / 2.0, dof) / scale
    return float(lo), float(hi)


def tail_limit(dof: int = N_PARAMS) -> float:
    """The NEES no run should reach: chi2⁻¹(1 − :data:`TAIL_PROBABILITY`; dof)."""
    from scipy import stats

    return float(stats.chi2.ppf(1.0 - TAIL_PROBABILITY, dof))


def pooled_consistency(monte_carlos: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Pool Monte Carlo outputs (one per seed) into one consistency verdict.

    Args:
        monte_carlos: outputs of :func:`~hga_pointing.estimation.monte_carlo.run_monte_carlo`,
            each with ``seed`` and, per run, ``nees`` and ``normalised_error`` for every calibration
            (and ``contradicted``, whether the data contradicted the prior, where known).

    Returns:
        ``runs``, ``seeds``, ``tail_limit`` and per calibration: the pooled mean NEES with its
        band and verdict, the largest NEES and the (seed, run) that reached it, the runs beyond the
        tail, the runs whose data contradicted the prior, and per parameter the mean and variance
        of the normalised error with their bands.
        ``consistent`` is true when every calibration's mean NEES is in its band and no run
        passes the tail.

    Raises:
        HgaError: no runs, or the outputs do not cover the same calibrations.
    """
    if not monte_carlos:
        raise HgaError("pooled_consistency: no Monte Carlo output to pool")
    numbers = [c["number"] for c in monte_carlos[0]["calibrations"]]
    rows: list[tuple[int, int, list[float], list[list[float]], list[bool]]] = []
    for mc in monte_carlos:
        if [c["number"] for c in mc["calibrations"]] != numbers:
            raise HgaError(f"pooled_consistency: seed {mc.get('seed')} ran calibrations "
                           f"{[c['number'] for c in mc['calibrations']]}, not {numbers}")
        for run in mc["nees_per_run"]:
            rows.append((int(mc["seed"]), int(run["run"]), run["nees"], run["normalised_error"],
                         run.get("contradicted", [False] * len(numbers))))
    n = len(rows)
    nees = np.array([r[2] for r in rows], dtype=float)  # (runs, calibrations)
    errors = np.array([r[3] for r in rows], dtype=float)  # (runs, calibrations, parameters)
    limit = tail_limit()
    band = _chi2_band(N_PARAMS * n, n)
    mean_band = 1.959963984540054 / math.sqrt(n)
    variance_band = _chi2_band(n - 1, n - 1) if n > 1 else (math.nan, math.nan)
    per_cal = []
    for k, number in enumerate(numbers):
        column = nees[:, k]
        worst = int(np.argmax(column))
        mean = float(np.mean(column))
        per_param = {}
        for j, name in enumerate(PARAMETER_NAMES):
            e = errors[:, k, j]
            per_param[name] = {"mean": float(np.mean(e)), "variance": float(np.var(e, ddof=1)) if n > 1 else math.nan}
        per_cal.append({
            "number": number, "mean_nees": mean, "band_95": list(band), "in_band": bool(band[0] <= mean <= band[1]),
            "max_nees": float(column[worst]), "max_nees_at": {"seed": rows[worst][0], "run": rows[worst][1]},
            "beyond_tail": [{"seed": rows[i][0], "run": rows[i][1], "nees": float(column[i])}
                            for i in np.flatnonzero(column >= limit)],
            "normalised_error": per_param,
            "contradicted": [{"seed": r[0], "run": r[1]} for r in rows if r[4][k]],
        })
    contradicted_runs = sum(1 for r in rows if any(r[4]))
    final = [e for mc in monte_carlos for e in mc.get("final_boresight_error_deg", [])]
    return {"runs": n, "seeds": sorted({r[0] for r in rows}), "tail_probability": TAIL_PROBABILITY,
            "runs_contradicted": contradicted_runs, "fraction_contradicted": contradicted_runs / n,
            "final_boresight_error_deg": final,
            "tail_limit": limit, "normalised_error_mean_band_95": [-mean_band, mean_band],
            "normalised_error_variance_band_95": list(variance_band), "calibrations": per_cal,
            "consistent": all(c["in_band"] and not c["beyond_tail"] for c in per_cal)}
