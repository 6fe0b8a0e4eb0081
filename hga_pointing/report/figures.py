"""The memo's figures, redrawn from a campaign (matplotlib, Agg backend).

Each function draws one figure to a PNG file and returns its path.  Angles
are plotted in degrees, accuracies in arc-minutes (the memo's units).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Ellipse  # noqa: E402

from hga_pointing.constants import (  # noqa: E402
    ARCMIN,
    BOOM_MAX_RAD,
    BOOM_MIN_RAD,
    DISH_MAX_RAD,
    DISH_MIN_RAD,
    FLIP_FLOP_DAY,
    MEMO_ELLIPSE_3SIGMA_SEMIMAJOR_ARCMIN,
    MEMO_MERCURY_POINTING,
    MERCURY_ENCOUNTER_DAY,
    PRIMARY_DISH_LIMIT_RAD,
    VENUS_ENCOUNTER_DAY,
)
from hga_pointing.model.earth_track import EarthTrack  # noqa: E402
from hga_pointing.report.mercury import THRESHOLDS_DEG, MercuryPointing  # noqa: E402
from hga_pointing.report.traces import PassTrace  # noqa: E402
from hga_pointing.sequencing.patterns import CalibrationPattern  # noqa: E402

DPI = 100
FIGSIZE = (9.0, 5.5)


def _save(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def _deg(values: Any) -> np.ndarray:
    return np.degrees(np.asarray(values, dtype=float))


def fig3_earth_track(track: EarthTrack, calibration_days: list[tuple[int, float]], path: Path) -> Path:
    """Fig. 3: nominal Earth track in boom and dish, both solutions, limits, flip-flop, calibrations."""
    fig, (ax_b, ax_d) = plt.subplots(2, 1, figsize=(9.0, 7.5), sharex=True)
    days = track.days
    for ax, prim, sec, lo, hi, name in (
        (ax_b, track.primary_boom_rad, track.secondary_boom_rad, BOOM_MIN_RAD, BOOM_MAX_RAD, "boom"),
        (ax_d, track.primary_dish_rad, track.secondary_dish_rad, DISH_MIN_RAD, DISH_MAX_RAD, "dish"),
    ):
        ax.plot(days, _deg(prim), "C0-", label="primary solution (dish < 90 deg)")
        ax.plot(days, _deg(sec), "C1--", label="secondary solution (dish > 90 deg)")
        commanded = track.commanded_boom_rad if name == "boom" else track.commanded_dish_rad
        ax.plot(days, _deg(commanded), color="k", lw=3, alpha=0.25,
                label=f"commanded (flip-flop on day {track.flip_flop_day:g})")
        for limit in (lo, hi):
            ax.axhline(np.degrees(limit), color="r", lw=1.2, ls=":")
        ax.axhspan(np.degrees(lo), np.degrees(hi), color="g", alpha=0.04)
        ax.axvline(track.flip_flop_day, color="m", lw=1.5, label="flip-flop")
        for _number, day in calibration_days:
            ax.axvline(day, color="grey", lw=0.8, ls="--")
        ax.set_ylabel(f"{name} actuator angle (deg)")
        ax.grid(alpha=0.3)
    ax_d.axhline(np.degrees(PRIMARY_DISH_LIMIT_RAD), color="grey", lw=1, ls="-.")
    for number, day in calibration_days:
        ax_b.annotate(f"{number}", (day, 1.0), xycoords=("data", "axes fraction"), ha="center", va="bottom",
                      fontsize=8, color="grey")
    ax_b.plot([], [], color="r", ls=":", label="actuator limits")
    ax_b.plot([], [], color="grey", ls="--", lw=0.8, label="calibration days (numbers on top)")
    ax_b.legend(fontsize=7, loc="best")
    ax_d.set_xlabel("days from launch (3 Nov 1973)")
    ax_b.set_title("Fig. 3 analogue: nominal HGA Earth track in boom and dish", pad=14)
    return _save(fig, path)


def fig5_7_pattern(pattern: CalibrationPattern, path: Path, title: str) -> Path:
    """Figs. 5-6: a calibration pattern in gimbal coordinates (offsets from the expected Earth direction)."""
    fig, ax = plt.subplots(figsize=(7.0, 6.5))
    pts = [p for p in pattern.points if p.use != "setup"]
    boom = _deg([p.boom_offset_rad for p in pts])
    dish = _deg([p.dish_offset_rad for p in pts])
    ax.plot(boom, dish, "-", color="grey", lw=1, zorder=1, label="slew path")
    colours = {"pointing": "C0", "backlash": "C3"}
    for use, colour in colours.items():
        sel = [k for k, p in enumerate(pts) if p.use == use]
        ax.scatter(boom[sel], dish[sel], s=60, color=colour, zorder=2, label=f"{use} data")
    for k, p in enumerate(pts):
        ax.annotate(f"{p.index}: {p.label}", (boom[k], dish[k]), textcoords="offset points",
                    xytext=(6, 6 + 8 * (k % 2)), fontsize=7)
    ax.plot([0], [0], "k+", ms=14, label="expected Earth direction")
    ax.set_xlabel("boom offset from expected Earth direction (deg)")
    ax.set_ylabel("dish offset from expected Earth direction (deg)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8, loc="best")
    return _save(fig, path)


def last_motion_sign(angle_rad: np.ndarray) -> np.ndarray:
    """+1 after increasing (clockwise) motion, -1 after decreasing, 0 before any motion."""
    step = np.sign(np.diff(np.asarray(angle_rad, dtype=float), prepend=angle_rad[0] if len(angle_rad) else 0.0))
    out = np.zeros(step.size)
    last = 0.0
    for k, s in enumerate(step):
        last = s if s != 0 else last
        out[k] = last
    return out


def fig7_hysteresis(trace: PassTrace, pot_null_rad: tuple[float, float], structural_rad: tuple[float, float],
                    path: Path) -> Path:
    """Fig. 7: backlash hysteresis: true antenna minus telemetry against telemetry, by side of approach."""
    fig, axes = plt.subplots(1, 2, figsize=FIGSIZE)
    for ax, name, pot, ant, null, centre, gap in (
        (axes[0], "boom", trace.pot_boom_rad, trace.antenna_boom_rad, pot_null_rad[0], trace.centre_boom_rad,
         structural_rad[0]),
        (axes[1], "dish", trace.pot_dish_rad, trace.antenna_dish_rad, pot_null_rad[1], trace.centre_dish_rad,
         structural_rad[1]),
    ):
        if ant.size == 0:
            ax.text(0.5, 0.5, "no truth in this source", ha="center", transform=ax.transAxes)
            continue
        ref = centre if np.isfinite(centre) else float(np.median(pot))
        x = _deg(pot - ref)
        lag = _deg(ant - null - pot)
        side = last_motion_sign(ant)
        for value, colour, text in ((1.0, "C0", "after clockwise motion"), (-1.0, "C3", "after counter-clockwise"),
                                    (0.0, "grey", "before any motion")):
            sel = side == value
            if sel.any():
                ax.plot(x[sel], lag[sel], ".", color=colour, ms=4, label=f"{text} ({sel.sum()} s)")
        for sign in (-1.0, 1.0):
            ax.axhline(np.degrees(sign * gap / 2.0), color="k", ls="--", lw=0.8)
        ax.plot([], [], "k--", lw=0.8, label=f"+-half the structural backlash ({np.degrees(gap):.2f} deg)")
        ax.set_xlabel(f"{name} telemetry angle - pattern centre (deg)")
        ax.set_ylabel(f"{name}: true antenna - pot null - telemetry (deg)")
        ax.set_title(f"{name} axis")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"Fig. 7 analogue: backlash hysteresis, telemetry vs truth - {trace.label}", fontsize=10)
    return _save(fig, path)


def fig8_agc(trace: PassTrace, path: Path) -> Path:
    """Fig. 8: the X-band AGC trace of a pass, rejected samples and slew windows marked."""
    fig, ax = plt.subplots(figsize=(10.0, 5.5))
    t0 = trace.agc_time_s[0]
    minutes = (trace.agc_time_s - t0) / 60.0
    ok = trace.agc_valid
    ax.plot(minutes, trace.agc_dbm, "-", color="grey", lw=0.6, label="X-band AGC (5-s averages)")
    ax.plot(minutes[ok], trace.agc_dbm[ok], ".", color="C0", ms=4, label=f"accepted ({ok.sum()})")
    reasons = sorted({r for r in trace.agc_reasons if r})
    markers = ["x", "v", "s", "^", "d"]
    for k, reason in enumerate(reasons):
        sel = np.array([r == reason for r in trace.agc_reasons])
        ax.plot(minutes[sel], trace.agc_dbm[sel], markers[k % len(markers)], color=f"C{k + 1}", ms=5,
                label=f"rejected: {reason} ({sel.sum()})")
    for k, (start, stop) in enumerate(trace.slew_windows):
        ax.axvspan((start - t0) / 60.0, (stop - t0) / 60.0, color="orange", alpha=0.3,
                   label="slew (telemetry 'moving')" if k == 0 else None)
    ax.set_xlabel("minutes from the first sample")
    ax.set_ylabel("received X-band signal (dBm)")
    ax.set_title(f"Fig. 8 analogue: signal strength during a calibration - {trace.label}", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    return _save(fig, path)


def fig9_compensation(calibrations: list[dict[str, Any]], path: Path) -> Path:
    """Fig. 9: boom and dish compensation after each calibration."""
    fig, (ax_v, ax_t) = plt.subplots(1, 2, figsize=(11.0, 5.0))
    for k, cal in enumerate(calibrations):
        b, d = cal["compensation_boom_deg"], cal["compensation_dish_deg"]
        ax_v.annotate("", (b, d), (0.0, 0.0), arrowprops={"arrowstyle": "->", "color": f"C{k % 10}"})
        ax_v.plot([b], [d], "o", color=f"C{k % 10}", label=f"cal {cal['number']} (day {cal['day']:g}, "
                  f"{cal['solution']})")
    ax_v.axhline(0, color="k", lw=0.5)
    ax_v.axvline(0, color="k", lw=0.5)
    ax_v.set_xlabel("boom compensation (deg)")
    ax_v.set_ylabel("dish compensation (deg)")
    ax_v.set_title("direction and magnitude")
    ax_v.grid(alpha=0.3)
    ax_v.legend(fontsize=7)
    numbers = [str(c["number"]) for c in calibrations]
    x = np.arange(len(calibrations))
    ax_t.bar(x - 0.2, [c["compensation_boom_deg"] for c in calibrations], 0.4, label="boom")
    ax_t.bar(x + 0.2, [c["compensation_dish_deg"] for c in calibrations], 0.4, label="dish")
    ax_t.set_xticks(x, numbers)
    ax_t.axhline(0, color="k", lw=0.5)
    ax_t.set_xlabel("calibration number")
    ax_t.set_ylabel("gimbal angle compensation (deg)")
    ax_t.set_title("per calibration")
    ax_t.grid(alpha=0.3, axis="y")
    ax_t.legend(fontsize=8)
    fig.suptitle("Fig. 9 analogue: gimbal actuator angle correction from in-flight calibration")
    return _save(fig, path)


def fig10_accuracy(days: np.ndarray, sigma_dish_arcmin: np.ndarray, sigma_cross_arcmin: np.ndarray,
                   calibration_days: list[tuple[int, float]], path: Path) -> Path:
    """Fig. 10: calibration accuracy (1-sigma) in dish and cross-dish over mission time."""
    fig, ax = plt.subplots(figsize=FIGSIZE)
    ax.semilogy(days, sigma_dish_arcmin, "C0-", label="dish direction (1-sigma)")
    ax.semilogy(days, sigma_cross_arcmin, "C1-", label="cross-dish direction (1-sigma)")
    for number, day in calibration_days:
        ax.axvline(day, color="grey", lw=0.6, ls="--")
        ax.annotate(str(number), (day, 1.0), xycoords=("data", "axes fraction"), ha="center", va="bottom",
                    fontsize=8, color="grey")
    for day, name in ((VENUS_ENCOUNTER_DAY, "Venus"), (FLIP_FLOP_DAY, "flip-flop"),
                      (MERCURY_ENCOUNTER_DAY, "Mercury")):
        ax.axvline(day, color="m", lw=1.0, ls=":")
        ax.annotate(name, (day, 0.02), xycoords=("data", "axes fraction"), rotation=90, fontsize=8, color="m")
    ax.set_xlabel("days from launch")
    ax.set_ylabel("calibration accuracy, 1-sigma (arcmin)")
    ax.set_title("Fig. 10 analogue: time evolution of HGA pointing calibration accuracy", pad=14)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return _save(fig, path)


def ellipse_patch(cov_arcmin2: np.ndarray, n_sigma: float, **style: Any) -> Ellipse:
    """The n-sigma ellipse of a 2 x 2 (G x, G y) covariance in arcmin^2, centred on the origin."""
    values, vectors = np.linalg.eigh(np.asarray(cov_arcmin2, dtype=float))
    width, height = 2.0 * n_sigma * np.sqrt(np.maximum(values[::-1], 0.0))
    angle = float(np.degrees(np.arctan2(vectors[1, 1], vectors[0, 1])))
    return Ellipse((0.0, 0.0), width, height, angle=angle, fill=False, **style)


def antenna_frame_axes(ax: Any, lim: float, title: str) -> None:
    """Square cross-dish (G x) / dish (G y) axes in arcmin, +-lim, through the origin."""
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.axhline(0, color="k", lw=0.4)
    ax.axvline(0, color="k", lw=0.4)
    ax.set_xlabel("cross-dish (arcmin)")
    ax.set_ylabel("dish (arcmin)")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)


def fig11_ellipses(ellipses: list[tuple[str, np.ndarray, float, str]], path: Path) -> Path:
    """Fig. 11: error ellipses; each entry (label, 2x2 covariance in (G x, G y) rad^2, scale, note)."""
    fig, axes = plt.subplots(1, len(ellipses), figsize=(4.2 * len(ellipses), 4.6))
    axes = np.atleast_1d(axes)
    for ax, (label, cov, scale, note) in zip(axes, ellipses, strict=True):
        patch = ellipse_patch(np.asarray(cov) / ARCMIN**2, scale, color="C0", lw=2)
        ax.add_patch(patch)
        antenna_frame_axes(ax, 0.6 * max(patch.width, patch.height), label)
        ax.text(0.02, 0.02, note, transform=ax.transAxes, fontsize=7, va="bottom")
    memo = MEMO_ELLIPSE_3SIGMA_SEMIMAJOR_ARCMIN
    fig.suptitle("Fig. 11 analogue: HGA pointing calibration error ellipses (memo 3-sigma semi-major axes: "
                 f"{memo['a_priori']:g} arcmin a priori, {memo['venus']:g} at Venus, {memo['mercury']:g} at Mercury)",
                 fontsize=9)
    return _save(fig, path)


def fig13_mercury(pointing: MercuryPointing, label: str, path: Path) -> Path:
    """Fig. 13: boresight pointing error samples at Mercury encounter, 0.5 and 0.7 deg marks."""
    fig, (ax_s, ax_t) = plt.subplots(1, 2, figsize=(11.0, 5.2))
    ax_s.scatter(pointing.cross_dish_deg, pointing.dish_deg, s=14, color="C0",
                 label=f"{pointing.error_deg.size} samples")
    theta = np.linspace(0, 2 * np.pi, 200)
    counts = pointing.counts
    memo = {0.5: MEMO_MERCURY_POINTING["above_0p5_deg"], 0.7: MEMO_MERCURY_POINTING["above_0p7_deg"]}
    for k, mark in enumerate(THRESHOLDS_DEG):
        ax_s.plot(mark * np.cos(theta), mark * np.sin(theta), color=f"C{k + 1}", ls="--",
                  label=f"{mark} deg: {counts[mark]} above (memo {memo[mark]})")
        ax_t.axhline(mark, color=f"C{k + 1}", ls="--", label=f"{mark} deg: {counts[mark]} above (memo {memo[mark]})")
    ax_s.set_aspect("equal")
    ax_s.set_xlabel("cross-dish error (deg)")
    ax_s.set_ylabel("dish error (deg)")
    ax_s.grid(alpha=0.3)
    ax_s.legend(fontsize=7, loc="upper right")
    hours = (pointing.time_s - pointing.time_s[0]) / 3600.0
    ax_t.plot(hours, pointing.error_deg, "o-", ms=3, lw=0.6, label="boresight error")
    ax_t.set_xlabel("hours from the first sample (encounter day)")
    ax_t.set_ylabel("boresight pointing error (deg)")
    ax_t.set_ylim(0, max(0.8, float(pointing.error_deg.max()) * 1.1))
    ax_t.grid(alpha=0.3)
    ax_t.legend(fontsize=7)
    fig.suptitle(f"Fig. 13 analogue: HGA pointing error at Mercury encounter - {label}", fontsize=10)
    return _save(fig, path)


def fig_acquisition(searches: list[dict[str, Any]], path: Path) -> Path:
    """The Earth acquisition searches: each probe's mean level over the signal map of the
    calibration's estimate, the search path, the expected and the re-centred directions.

    ``searches``: per searched calibration, its campaign-JSON ``acquisition`` record plus
    ``map_boom_deg``, ``map_dish_deg`` (offsets from the expected direction) and ``map_db``
    (the estimate's predicted level relative to the search's predicted level, dB), drawn in grey
    bands of 3 dB down to -30 dB, its -10 dB main-lobe edge (Section II) in green.
    """
    n = len(searches)
    cols = min(n, 3)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 4.8 * rows), squeeze=False)
    levels = np.arange(-30.0, 0.1, 3.0)
    for ax, search in zip(axes.ravel(), searches, strict=False):
        b0, d0, predicted = search["expected_boom_deg"], search["expected_dish_deg"], search["predicted_level_dbm"]
        ax.contourf(search["map_boom_deg"], search["map_dish_deg"], np.clip(search["map_db"], -30.0, 0.0),
                             levels=levels, cmap="Greys_r", alpha=0.55)
        ax.contour(search["map_boom_deg"], search["map_dish_deg"], search["map_db"], levels=[-10.0], colors="C2",
                   linewidths=1.0)
        probes = search["probes"]
        boom = np.array([p["boom_deg"] - b0 for p in probes])
        dish = np.array([p["dish_deg"] - d0 for p in probes])
        rel = np.array([np.nan if p["level_dbm"] is None else p["level_dbm"] - predicted for p in probes])
        ax.plot(boom, dish, "-", color="C0", lw=0.6, alpha=0.7, label="search path")
        dots = ax.scatter(boom, dish, c=np.clip(np.nan_to_num(rel, nan=-40.0), -40.0, 0.0), cmap="viridis",
                          vmin=-40.0, vmax=0.0, s=22, edgecolors="k", linewidths=0.3, zorder=3)
        ax.plot([0], [0], "k+", ms=12, label="expected direction")
        ax.plot([search["centre_boom_deg"] - b0], [search["centre_dish_deg"] - d0], "*", color="C3", ms=14,
                label="re-centred" if search["found"] else "pattern flown here (not found)")
        ax.set_title(f"calibration {search['calibration']}: {len(probes) - 1} probes, "
                     f"{'found' if search['found'] else 'not found'}", fontsize=9)
        ax.set_xlabel("boom offset from expected (deg)")
        ax.set_ylabel("dish offset from expected (deg)")
        ax.set_aspect("equal", adjustable="box")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right", framealpha=0.8)
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    fig.colorbar(dots, ax=axes.ravel().tolist(), shrink=0.8, label="probe level - predicted level (dB)")
    fig.savefig(path, dpi=DPI, bbox_inches="tight")  # colour bars over several axes: no tight_layout
    plt.close(fig)
    return path
