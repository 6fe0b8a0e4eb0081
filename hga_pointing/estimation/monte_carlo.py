"""Monte Carlo campaigns: truths drawn from the Table 3 prior, flown offline, spread over an engine.

Run ``i`` of a campaign seeded ``s`` draws its truth from ``(s, "monte_carlo", i)``
(:func:`draw_truth`) and flies the schedule with the world seeded ``1000 s + i``,
so its outcome depends on ``(s, i)`` alone: not on the engine, the number of
workers, or the order in which they finish (:mod:`hga_pointing.engine`).
:func:`run_monte_carlo` returns the same results whether the runs go through a
loop in this process, a LocalCluster or a remote Dask cluster; only its
``engine`` and ``timing`` objects say how they went.

What it aggregates:

- the mean NEES per calibration against its two-sided chi-square band (11 dof);
- per run, (estimate - truth) / sigma per parameter, the contradiction flags and
  the Earth-acquisition searches;
- at each encounter (Venus, Mercury), the knowledge error of the last calibration
  before it mapped into the antenna frame (memo Section V, Fig. 10: J (z^ - z) with
  J the 2 x 11 pointing sensitivity at the encounter geometry), beside the
  ellipse that calibration predicted.  The RMS of that scatter is the number a
  predicted sigma is checked against.

A run that raised is listed under ``failed_runs`` with its error and traceback;
the aggregates are over the runs that completed, and say how many those are.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from hga_pointing.config import Truth
from hga_pointing.constants import ARCMIN
from hga_pointing.engine import Engine, resolve_engine, run_all
from hga_pointing.estimation.accuracy import accuracy_from_covariance
from hga_pointing.estimation.campaign import run_offline
from hga_pointing.model.error_model import N_PARAMS, PARAMETER_NAMES, Z11
from hga_pointing.sequencing.actions import SequencerConfig
from hga_pointing.sim import seeds
from hga_pointing.sim.world import WorldConfig

ENCOUNTERS = ("venus", "mercury")


def draw_truth(world: WorldConfig, run: int) -> Truth:
    """A truth drawn from the prior (z1..z10), z11 offsets N(0, 1 dBm) per calibration."""
    rng = seeds.generator(world.seed, "monte_carlo", run)
    z = rng.multivariate_normal(world.prior_mean, world.prior_cov)
    z[Z11] = 0.0
    offsets = {c.number: float(rng.normal(0.0, 1.0)) for c in world.schedule.calibrations}
    return Truth(z, offsets, 1.0)


def run_seed(world: WorldConfig, run: int) -> int:
    """The world seed of Monte Carlo run ``run`` of a campaign seeded ``world.seed``."""
    return world.seed * 1000 + run


MonteCarloInputs = tuple[WorldConfig, SequencerConfig | None, bool, int | None]
"""What every run of one Monte Carlo shares: world, sequencer settings, draw the truth, max calibrations."""


def monte_carlo_run(shared: MonteCarloInputs, run: int) -> dict[str, Any]:
    """One Monte Carlo campaign: its truth drawn for ``run`` (or the world's own), flown offline."""
    world, seq_conf, draw, max_calibrations = shared
    w = world.with_seed(run_seed(world, run))
    if draw:
        w = w.with_truth(draw_truth(world, run))
    result = run_offline(w, seq_conf, None, max_calibrations)
    encounters = (result.summary or {}).get("encounters", {})
    return {"run": run, "nees": [c["nees"] for c in result.calibrations],
            "normalised_error": [[(c["estimate"][k] - c["truth"][k]) / c["sigma"][k] for k in PARAMETER_NAMES]
                                 for c in result.calibrations],
            "contradicted": [bool((c.get("contradiction") or {}).get("contradicted")) for c in result.calibrations],
            "searched": [c.get("acquisition") is not None for c in result.calibrations],
            "acquired": [bool((c.get("acquisition") or {}).get("found")) for c in result.calibrations],
            "numbers": [c["number"] for c in result.calibrations],
            "final_boresight_error_deg": (result.calibrations[-1]["boresight_error_deg"]
                                          if result.calibrations else None),
            "encounters": {name: {key: encounters[name][key] for key in (
                "from_calibration", "knowledge_error_dish_arcmin", "knowledge_error_cross_dish_arcmin",
                "sigma_dish_arcmin", "sigma_cross_dish_arcmin", "covariance_g_rad2",
                "ellipse_3sigma_semimajor_arcmin")}
                for name in ENCOUNTERS if name in encounters},
            "wall_time_s": result.wall_time_s}


def nees_band(runs: int, dof: int = N_PARAMS, confidence: float = 0.95) -> tuple[float, float]:
    """The two-sided chi-square band of the mean NEES over ``runs`` runs."""
    from scipy import stats  # imported here: scipy.stats costs a third of hga-reduce's start-up

    lo = stats.chi2.ppf((1.0 - confidence) / 2.0, dof * runs) / runs
    hi = stats.chi2.ppf(1.0 - (1.0 - confidence) / 2.0, dof * runs) / runs
    return float(lo), float(hi)


def encounter_errors(outcomes: list[dict[str, Any]], name: str) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """The runs' (G x, G y) knowledge errors at encounter ``name`` (n x 2, rad), the mean of the
    covariances they reported (2 x 2, rad^2) and the calibrations they came from."""
    rows = [o["encounters"][name] for o in outcomes if name in o.get("encounters", {})]
    errors = np.array([[r["knowledge_error_cross_dish_arcmin"], r["knowledge_error_dish_arcmin"]]
                       for r in rows]).reshape(-1, 2) * ARCMIN
    mean_cov = (np.mean([np.asarray(r["covariance_g_rad2"], dtype=float) for r in rows], axis=0) if rows
                else np.zeros((2, 2)))
    return errors, mean_cov, [r["from_calibration"] for r in rows]


def encounter_scatter(outcomes: list[dict[str, Any]]) -> dict[str, Any]:
    """Predicted ellipse beside the Monte Carlo scatter of the knowledge error, per encounter.

    ``predicted``: the mean over runs of the 2 x 2 (G x, G y) covariance each run's
    filter reported, and its sigmas and 3-sigma semi-major.  ``monte_carlo``: the
    RMS per axis of the runs' mapped errors J (z^ - z) about zero (the truth is
    the reference, so a bias counts), and the 3-sigma semi-major of their second
    moment matrix.  ``rms_over_predicted``: their ratios, 1 for an honest filter
    (the standard error of an RMS of n normal errors is about 1 / sqrt(2 n)).
    """
    out: dict[str, Any] = {}
    for name in ENCOUNTERS:
        errors, mean_cov, sources = encounter_errors(outcomes, name)
        if not sources:
            continue
        predicted = accuracy_from_covariance(mean_cov)
        scatter = accuracy_from_covariance(errors.T @ errors / len(sources))
        out[name] = {
            "runs": len(sources),
            "from_calibrations": sorted(set(sources)),
            "predicted": {"sigma_dish_arcmin": predicted.sigma_dish_arcmin,
                          "sigma_cross_dish_arcmin": predicted.sigma_cross_dish_arcmin,
                          "ellipse_3sigma_semimajor_arcmin": predicted.ellipse_3sigma.semi_major_arcmin},
            "monte_carlo": {"rms_dish_arcmin": scatter.sigma_dish_arcmin,
                            "rms_cross_dish_arcmin": scatter.sigma_cross_dish_arcmin,
                            "mean_dish_arcmin": float(errors[:, 1].mean()) / ARCMIN,
                            "mean_cross_dish_arcmin": float(errors[:, 0].mean()) / ARCMIN,
                            "ellipse_3sigma_semimajor_arcmin": scatter.ellipse_3sigma.semi_major_arcmin},
            "rms_over_predicted": {
                "dish": scatter.sigma_dish_rad / predicted.sigma_dish_rad,
                "cross_dish": scatter.sigma_cross_dish_rad / predicted.sigma_cross_dish_rad,
                "ellipse_3sigma_semimajor": (scatter.ellipse_3sigma.semi_major_rad
                                             / predicted.ellipse_3sigma.semi_major_rad)},
            "standard_error_of_ratio": 1.0 / math.sqrt(2.0 * len(sources)),
        }
    return out


def run_monte_carlo(world: WorldConfig, runs: int, sequencer_config: SequencerConfig | None = None,
                    draw_from_prior: bool = True, workers: int | None = None, scheduler: str | None = None,
                    progress: bool | None = None, engine: Engine | None = None,
                    max_calibrations: int | None = None) -> dict[str, Any]:
    """``runs`` campaigns on an engine (default: a LocalCluster of the usable cores; ``workers=1``:
    this process; ``scheduler``: that Dask cluster); mean NEES per calibration with its band and
    the encounter scatter.

    Everything but ``engine`` and ``timing`` depends on ``world`` (its seed included), ``runs``,
    ``sequencer_config`` and ``draw_from_prior`` alone.
    """
    engine = engine or resolve_engine(scheduler, workers)
    wall0 = time.perf_counter()
    shared: MonteCarloInputs = (world, sequencer_config, draw_from_prior, max_calibrations)
    outcomes = run_all(monte_carlo_run, list(range(runs)), engine, shared=shared, label="Monte Carlo",
                       progress=progress)
    done = [o.value for o in outcomes if o.ok]
    failed = [{"run": o.index, "error": o.error, "traceback": o.traceback} for o in outcomes if not o.ok]
    per_cal = []
    if done:
        numbers = done[0]["numbers"]
        nees_matrix = np.array([o["nees"] for o in done], dtype=float)
        lo, hi = nees_band(len(done))
        for k, number in enumerate(numbers):
            mean_nees = float(np.mean(nees_matrix[:, k]))
            per_cal.append({"number": number, "mean_nees": mean_nees,
                            "median_nees": float(np.median(nees_matrix[:, k])),
                            "band_95": [lo, hi], "in_band": bool(lo <= mean_nees <= hi)})
    return {"seed": world.seed, "runs": runs, "runs_completed": len(done), "failed_runs": failed,
            "draw_from_prior": draw_from_prior, "max_calibrations": max_calibrations,
            "calibrations": per_cal,
            "encounters": encounter_scatter(done),
            "final_boresight_error_deg": [o["final_boresight_error_deg"] for o in done],
            "runs_contradicted": sum(1 for o in done if any(o["contradicted"])),
            "searches": sum(sum(o["searched"]) for o in done),
            "searches_found": sum(sum(o["acquired"]) for o in done),
            "runs_searched": sum(1 for o in done if any(o["searched"])),
            "nees_per_run": [{"run": o["run"], "nees": o["nees"], "normalised_error": o["normalised_error"],
                              "contradicted": o["contradicted"], "searched": o["searched"],
                              "acquired": o["acquired"], "encounters": o["encounters"]} for o in done],
            "engine": engine.describe(),
            "timing": {"wall_time_s": time.perf_counter() - wall0,
                       "campaign_wall_time_s": [o["wall_time_s"] for o in done]}}
