"""The report of a Monte Carlo (``hga-campaign --monte-carlo N --json``): the predicted encounter
ellipses beside the scatter of the runs' knowledge errors (memo Section V, Figs. 10-11), and the
filter's consistency (mean NEES per calibration against its band).

At each encounter, each run's last calibration before it reported a covariance mapped into the
antenna frame (J P J^T) and, for its truth, the mapped error J (z^ - z).  The figure draws every
run's error as a point, the mean reported 3-sigma ellipse, and the 3-sigma ellipse of the
points' second moment; the table sets the RMS per axis against the predicted sigma.  When the
source comes with an ``hga-plan --json`` prediction (``--plan``), its ellipse is drawn and tabled
too.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from hga_pointing.constants import ARCMIN
from hga_pointing.estimation.monte_carlo import encounter_errors
from hga_pointing.report.figures import _save, antenna_frame_axes, ellipse_patch, plt

FIGURE = "monte_carlo_encounters.png"
ENCOUNTERS = ("venus", "mercury")


def is_monte_carlo(document: dict[str, Any]) -> bool:
    """A JSON that ``hga-campaign --monte-carlo`` wrote."""
    return isinstance(document.get("monte_carlo"), dict)


def encounter_figure(mc: dict[str, Any], plan: dict[str, Any] | None, path: Path) -> Path | None:
    """Each encounter's run errors with the reported, scatter and (given) planned 3-sigma ellipses."""
    names = [n for n in ENCOUNTERS if n in mc.get("encounters", {})]
    if not names:
        return None
    fig, axes = plt.subplots(1, len(names), figsize=(5.0 * len(names), 5.0))
    axes = np.atleast_1d(axes)
    for ax, name in zip(axes, names, strict=True):
        errors_rad, cov_rad2, _ = encounter_errors(mc.get("nees_per_run", []), name)
        errors, cov = errors_rad / ARCMIN, cov_rad2 / ARCMIN**2
        moment = errors.T @ errors / len(errors)
        ax.plot(errors[:, 0], errors[:, 1], ".", color="0.4", ms=3, label=f"{len(errors)} runs: J (z^ - z)")
        ax.add_patch(ellipse_patch(cov, 3.0, color="C0", lw=2, label="reported 3-sigma (mean)"))
        ax.add_patch(ellipse_patch(moment, 3.0, color="C3", lw=1.5, ls="--", label="scatter 3-sigma"))
        drawn = [cov, moment]
        encounter = (plan or {}).get("encounters", {}).get(name)
        if encounter is not None:
            planned = np.asarray(encounter["covariance_g_rad2"], dtype=float) / ARCMIN**2
            ax.add_patch(ellipse_patch(planned, 3.0, color="C2", lw=1.5, ls=":", label="hga-plan 3-sigma"))
            drawn.append(planned)
        # every ellipse drawn and every run's point inside the axes
        lim = 1.15 * max(max(3.0 * float(np.sqrt(np.max(np.linalg.eigvalsh(c)))) for c in drawn),
                         float(np.max(np.abs(errors))) if errors.size else 0.0)
        antenna_frame_axes(ax, lim, f"{name.capitalize()}: from calibration(s) "
                                    f"{mc['encounters'][name]['from_calibrations']}")
        ax.legend(fontsize=7, loc="upper right")
    fig.suptitle("Monte Carlo knowledge error at the encounters beside the predicted ellipse (Figs. 10-11)",
                 fontsize=9)
    return _save(fig, path)


def encounter_table(mc: dict[str, Any], plan: dict[str, Any] | None) -> str:
    """Predicted sigma (reported mean, and hga-plan's) against the Monte Carlo RMS, per encounter,
    with the RMS over each prediction."""
    lines = ["| encounter | runs | axis | hga-plan sigma | reported sigma (mean) | Monte Carlo RMS | RMS / hga-plan "
             "| RMS / reported | standard error |", "|---|---|---|---|---|---|---|---|---|"]

    def row(name: str, enc: dict[str, Any], axis: str, planned: float | None, reported: float, rms: float,
            ratio: float) -> str:
        over_plan = "-" if not planned else f"{rms / planned:.3f}"
        return (f"| {name} | {enc['runs']} | {axis} | {'-' if planned is None else f'{planned:.3f}'} | "
                f"{reported:.3f} | {rms:.3f} | {over_plan} | {ratio:.3f} | {enc['standard_error_of_ratio']:.3f} |")

    for name in ENCOUNTERS:
        enc = mc.get("encounters", {}).get(name)
        if enc is None:
            continue
        planned = (plan or {}).get("encounters", {}).get(name, {})
        for axis, key in (("dish", "dish"), ("cross-dish", "cross_dish")):
            lines.append(row(name, enc, axis, planned.get(f"sigma_{key}_arcmin"),
                             enc["predicted"][f"sigma_{key}_arcmin"], enc["monte_carlo"][f"rms_{key}_arcmin"],
                             enc["rms_over_predicted"][key]))
        lines.append(row(name, enc, "3-sigma semi-major", planned.get("ellipse_3sigma_semimajor_arcmin"),
                         enc["predicted"]["ellipse_3sigma_semimajor_arcmin"],
                         enc["monte_carlo"]["ellipse_3sigma_semimajor_arcmin"],
                         enc["rms_over_predicted"]["ellipse_3sigma_semimajor"]))
    return "\n".join(lines) + "\n"


def nees_table(mc: dict[str, Any]) -> str:
    cals = mc.get("calibrations", [])
    if not cals:
        return "No run completed: no NEES.\n"
    lo, hi = cals[0]["band_95"]
    return ("| calibration | " + " | ".join(str(c["number"]) for c in cals) + " |\n|---|"
            + "---|" * len(cals) + f"\n| mean NEES (95 % band [{lo:.2f}, {hi:.2f}]) | "
            + " | ".join(f"{c['mean_nees']:.2f}" + ("" if c["in_band"] else " (out)") for c in cals) + " |\n")


def write_monte_carlo_report(document: dict[str, Any], source: str, out_dir: Path,
                             plan: dict[str, Any] | None = None) -> tuple[Path, dict[str, Path]]:
    """``report.md`` and the encounter figure of a Monte Carlo JSON (``plan``: an ``hga-plan --json``
    prediction's ``optimised`` or ``given`` object)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    mc = document["monte_carlo"]
    figs: dict[str, Path] = {}
    figure = encounter_figure(mc, plan, out_dir / FIGURE)
    if figure is not None:
        figs["encounters"] = figure
    failed = mc.get("failed_runs", [])
    lines = ["# Monte Carlo report (TM 33-740 analogue)", "",
             f"Source: `{source}`, seed {mc['seed']}: {mc['runs_completed']} of {mc['runs']} runs completed"
             + (", truths drawn from the Table 3 prior" if mc.get("draw_from_prior") else ", one truth"), ""]
    lines += [f"- run {f['run']} failed: {f['error']}" for f in failed]
    lines += ["", "## Encounters", "",
              "Each run's last calibration before the encounter maps its covariance (reported) and, for the "
              "run's truth, its error J (z^ - z) into the antenna frame; the RMS of those errors against the "
              "reported sigma is 1 for an honest filter, within the standard error 1/sqrt(2 n).", ""]
    if figure is not None:
        lines += [f"![encounters]({figure.name})", ""]
    lines.append(encounter_table(mc, plan))
    lines += ["## Filter consistency", "", nees_table(mc)]
    md = out_dir / "report.md"
    md.write_text("\n".join(lines) + "\n")
    return md, figs
