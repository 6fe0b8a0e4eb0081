"""``hga-report``: the memo's figures and tables from a campaign JSON, a campaign bag
directory or one pass bag.

:func:`load_source` finds the numbers (the campaign JSON; for a bag, the
``campaign.json`` next to it, else the pass bag's final
``/ground/calibration/estimate``) and the pass bags (for Figs. 7-8);
:func:`write_report` draws every figure and writes ``report.md`` (and
``report.html``) that embeds them.  Geometry the JSON does not hold (Earth
track, accuracy between calibrations, ellipse orientations, Mercury
samples) is recomputed from the configuration (:class:`WorldConfig`).
"""

from __future__ import annotations

import html
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hga_pointing import topics
from hga_pointing.bag.reader import BagReader, is_campaign_dir, list_passes, segment_dir
from hga_pointing.constants import DEG, FLIP_FLOP_DAY, MERCURY_ENCOUNTER_DAY, SECONDS_PER_DAY, VENUS_ENCOUNTER_DAY
from hga_pointing.errors import HgaError
from hga_pointing.estimation.accuracy import calibration_accuracy, earth_pointed_chain
from hga_pointing.estimation.contradiction import Contradiction, verdict_from
from hga_pointing.estimation.information import pass_information
from hga_pointing.estimation.measurement import signal_map_dbm
from hga_pointing.model.earth_track import earth_track
from hga_pointing.model.error_model import PARAMETER_NAMES, from_table_units, to_table_units
from hga_pointing.model.pointing import Solution
from hga_pointing.model.trajectory import Trajectory
from hga_pointing.records import stamp_s
from hga_pointing.report import figures
from hga_pointing.report.mercury import THRESHOLDS_DEG, mercury_pointing
from hga_pointing.report.tables import (
    prior_check_markdown,
    table3_columns,
    table3_markdown,
    table4_columns,
    table4_markdown,
    taught_markdown,
)
from hga_pointing.report.traces import PassTrace, simulate_pass, trace_from_bag
from hga_pointing.sequencing.acquisition import result_from
from hga_pointing.sequencing.legs import build_pattern, expected_direction
from hga_pointing.sim.world import Navigation, WorldConfig

CAMPAIGN_JSON = "campaign.json"
REPORT_MD = "report.md"
REPORT_HTML = "report.html"
ACCURACY_STEP_DAYS = 1.0
"""Sampling of Fig. 10 between calibrations."""

FIGURE_FILES = {
    "fig3": "fig03_earth_track.png",
    "fig5": "fig05_initial_box_pattern.png",
    "fig6": "fig06_revised_pattern.png",
    "fig7": "fig07_backlash_hysteresis.png",
    "fig8": "fig08_agc_trace.png",
    "fig9": "fig09_compensation.png",
    "fig10": "fig10_accuracy.png",
    "fig11": "fig11_error_ellipses.png",
    "fig13": "fig13_mercury_pointing.png",
    "acquisition": "acquisition_search.png",
}
"""Figure key -> file name in the report folder."""


@dataclass
class ReportSource:
    """What a report is drawn from.

    Attributes:
        description: the SOURCE as given, for the report header.
        campaign: the campaign JSON (``calibrations``, ``summary``); may be
            partial for a lone pass bag (one calibration, no budget).
        pass_bags: pass bag directories (for Figs. 7-8), recording order.
    """

    description: str
    campaign: dict[str, Any]
    pass_bags: list[Path] = field(default_factory=list)


def calibration_from_pass_bag(bag_dir: Path) -> dict[str, Any]:
    """A minimal calibration record from a pass bag's last ``/ground/calibration/estimate``.

    Raises:
        HgaError: the bag has no estimate.
    """
    reader = BagReader(bag_dir, allow_unclosed=True)
    last, searches = None, {}
    for message in reader.messages([topics.ESTIMATE.name, topics.ACQUISITION.name]):
        decoded = reader.decode(message)
        if message.topic == topics.ACQUISITION.name:
            searches[int(decoded.calibration_number)] = result_from(decoded).to_json()
        else:
            last = decoded
    if last is None:
        raise HgaError(f"report: pass bag {bag_dir} has no {topics.ESTIMATE.name} message and no "
                       f"campaign.json beside it")

    def table(params: Any) -> dict[str, float]:
        si = np.array(list(params.z1_to_z9_rad) + [params.z10_per_rad, params.z11_dbm], dtype=float)
        return dict(zip(PARAMETER_NAMES, map(float, to_table_units(si)), strict=True))

    cov = np.array(last.covariance, dtype=float).reshape(11, 11)
    scale = from_table_units(np.ones(11))
    time_s = stamp_s(last.header)
    prior = getattr(last, "prior_covariance", None)  # absent from bags recorded before it was kept
    return {"number": int(last.calibration_number), "day": math.floor(time_s / SECONDS_PER_DAY),
            "estimate": table(last.value), "sigma": table(last.sigma), "truth": None,
            "covariance_table_units": (cov / np.outer(scale, scale)).tolist(),
            "samples_used": int(last.samples_used), "final": bool(last.final),
            "taught": None if prior is None else pass_information(np.array(prior, dtype=float).reshape(11, 11),
                                                                   cov).to_json(),
            "contradiction": _to_json_or_none(verdict_from(getattr(last, "prior_check", None))),
            "acquisition": searches.get(int(last.calibration_number))}


def _to_json_or_none(verdict: Contradiction | None) -> dict[str, Any] | None:
    return None if verdict is None else verdict.to_json()


def load_source(source: Path | str) -> ReportSource:
    """Read SOURCE: a campaign JSON file, a campaign bag directory, or one pass bag.

    Raises:
        HgaError: nothing usable at ``source``.
    """
    path = Path(source)
    if path.is_file():
        try:
            campaign = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise HgaError(f"report: {path} is not a campaign JSON ({exc})") from None
        if "calibrations" not in campaign:
            raise HgaError(f"report: {path} has no 'calibrations' key: not a campaign JSON")
        return ReportSource(str(path), campaign)
    if not path.is_dir():
        raise HgaError(f"report: no such file or directory: {path}")
    if is_campaign_dir(path):
        bags = [segment_dir(path, e) for e in list_passes(path, passes_only=True)]
        json_path = path / CAMPAIGN_JSON
        if not json_path.is_file():
            raise HgaError(f"report: campaign bag directory {path} has no {CAMPAIGN_JSON}")
        return ReportSource(str(path), load_source(json_path).campaign, [b for b in bags if b.is_dir()])
    json_path = path.parent / CAMPAIGN_JSON
    if json_path.is_file():
        campaign = load_source(json_path).campaign
    else:
        campaign = {"calibrations": [calibration_from_pass_bag(path)], "summary": {}}
    return ReportSource(str(path), campaign, [path])


# --- recomputed geometry ----------------------------------------------------------------------------

def covariance_si(calibration: dict[str, Any]) -> np.ndarray:
    """A calibration's 11x11 covariance in SI from its Table 3 units."""
    scale = from_table_units(np.ones(len(PARAMETER_NAMES)))
    return np.asarray(calibration["covariance_table_units"], dtype=float) * np.outer(scale, scale)


def estimate_si(calibration: dict[str, Any]) -> np.ndarray:
    """A calibration's estimate in SI."""
    return from_table_units(np.array([calibration["estimate"][n] for n in PARAMETER_NAMES], dtype=float))


def _solution_on(day: float) -> Solution:
    return Solution.SECONDARY if day >= FLIP_FLOP_DAY else Solution.PRIMARY


def _accuracy(world: WorldConfig, navigation: Navigation, day: float, solution: Solution,
              cov: np.ndarray) -> Any:
    nav = navigation.record(day * SECONDS_PER_DAY)
    chain, _ = earth_pointed_chain(world.mounting, nav.earth_unit_a_array, solution)
    return calibration_accuracy(chain, nav.beta_s_rad, nav.earth_unit_a_array, cov)


def accuracy_history(world: WorldConfig, navigation: Navigation, calibrations: list[dict[str, Any]],
                     end_day: float = MERCURY_ENCOUNTER_DAY) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fig. 10: (days, sigma_dish, sigma_cross_dish arcmin), each covariance held until the next calibration.

    Before the first calibration the a priori; at each calibration day two
    samples (before and after) so the drop is a vertical line.
    """
    periods: list[tuple[float, float, np.ndarray, Solution, Solution]] = []
    start, cov, solution = 0.0, world.prior_cov, Solution.PRIMARY
    for cal in calibrations:
        upcoming = Solution(cal.get("solution", _solution_on(float(cal["day"])).value))
        periods.append((start, float(cal["day"]), cov, solution, upcoming))
        start, cov, solution = float(cal["day"]), covariance_si(cal), upcoming
    end = max(end_day, start)
    periods.append((start, end, cov, solution, _solution_on(end)))
    days, dish, cross = [], [], []
    for first, last, cov_p, own, upcoming in periods:
        grid = np.unique(np.concatenate([np.arange(first, last, ACCURACY_STEP_DAYS), [last]]))
        for day in grid:
            # A calibration's own day uses its own solution; the last day of a period the next
            # calibration's (7 and 8 share day 111, before and after the flip-flop).
            if day == first:
                geometry = own
            elif day == last:
                geometry = upcoming
            else:
                geometry = _solution_on(float(day))
            acc = _accuracy(world, navigation, float(day), geometry, cov_p)
            days.append(float(day))
            dish.append(acc.sigma_dish_arcmin)
            cross.append(acc.sigma_cross_dish_arcmin)
    return np.array(days), np.array(dish), np.array(cross)


MAP_POINTS = 81
"""Grid points per axis of the signal map under an acquisition search."""


def acquisition_maps(world: WorldConfig, navigation: Navigation,
                     calibrations: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per calibration that searched for the Earth: its search record and the signal map its estimate
    predicts over the searched square (offsets from the expected direction, dB from the predicted level)."""
    out = []
    for cal in calibrations:
        search = cal.get("acquisition")
        if not search or "start_time_s" not in cal:
            continue
        nav = navigation.record(float(cal["start_time_s"]))
        probes = search["probes"]
        b0, d0 = search["expected_boom_deg"], search["expected_dish_deg"]
        half = max(max(abs(p["boom_deg"] - b0), abs(p["dish_deg"] - d0)) for p in probes) + 1.0
        offsets = np.linspace(-half, half, MAP_POINTS)
        boom, dish = np.meshgrid(offsets, offsets)
        level = signal_map_dbm(estimate_si(cal), world.mounting, nav.earth_unit_a_array, nav.beta_s_rad,
                               (boom + b0) * DEG, (dish + d0) * DEG)
        out.append({**search, "map_boom_deg": boom, "map_dish_deg": dish,
                    "map_db": level - search["predicted_level_dbm"]})
    return out


def _last_before(calibrations: list[dict[str, Any]], day: float) -> dict[str, Any] | None:
    chosen = None
    for cal in calibrations:
        if cal["day"] <= day and "covariance_table_units" in cal:
            chosen = cal
    return chosen


def _ellipses(world: WorldConfig, navigation: Navigation, campaign: dict[str, Any]) -> list[tuple]:
    summary = campaign.get("summary", {})
    out = []
    prior = _accuracy(world, navigation, 0.0, Solution.PRIMARY, world.prior_cov)
    sizes = summary.get("a_priori") or {"ellipse_1sigma_semimajor_arcmin": prior.ellipse_1sigma.semi_major_arcmin,
                                        "ellipse_1sigma_semiminor_arcmin": prior.ellipse_1sigma.semi_minor_arcmin}
    note = (f"1-sigma: {sizes['ellipse_1sigma_semimajor_arcmin']:.1f} x "
            f"{sizes['ellipse_1sigma_semiminor_arcmin']:.1f} arcmin (drawn at 0.1 sigma)")
    out.append(("III. one-tenth-sigma ellipse at launch", prior.covariance_g_rad2, 0.1, note))
    for roman, name, day in (("II", "venus", VENUS_ENCOUNTER_DAY), ("I", "mercury", MERCURY_ENCOUNTER_DAY)):
        cal = _last_before(campaign.get("calibrations", []), day)
        if cal is None:
            continue
        acc = _accuracy(world, navigation, day, _solution_on(day), covariance_si(cal))
        enc = summary.get("encounters", {}).get(name)
        sizes = enc if enc else {"ellipse_1sigma_semimajor_arcmin": acc.ellipse_1sigma.semi_major_arcmin,
                                 "ellipse_1sigma_semiminor_arcmin": acc.ellipse_1sigma.semi_minor_arcmin}
        note = (f"from calibration {cal['number']}; 1-sigma: {sizes['ellipse_1sigma_semimajor_arcmin']:.2f} x "
                f"{sizes['ellipse_1sigma_semiminor_arcmin']:.2f} arcmin")
        out.append((f"{roman}. one-sigma ellipse at {name.capitalize()} (day {day:g})", acc.covariance_g_rad2,
                    1.0, note))
    return out


# --- the report ---------------------------------------------------------------------------------

@dataclass
class ReportResult:
    """What :func:`write_report` wrote."""

    out_dir: Path
    markdown: Path
    html: Path | None
    figures: dict[str, Path]
    mercury_counts: dict[float, int] | None = None
    notes: list[str] = field(default_factory=list)


def _pick_trace(world: WorldConfig, source: ReportSource, navigation: Navigation,
                notes: list[str]) -> PassTrace | None:
    for bag in reversed(source.pass_bags):
        try:
            return trace_from_bag(world, bag, f"pass bag {bag.name}")
        except HgaError as exc:
            notes.append(f"Fig. 7/8: {exc}")
    cals = [c for c in source.campaign.get("calibrations", []) if "start_time_s" in c]
    revised = [c for c in cals if c.get("pattern") == "revised_backlash"]
    chosen = (revised or cals or [None])[-1]
    if chosen is None:
        return None
    notes.append(f"Figs. 7-8 are a pass flown on the models (no pass bag in the source): {chosen['number']}.")
    return simulate_pass(world, chosen, navigation)


def write_report(source: ReportSource, out_dir: Path | str, world: WorldConfig | None = None,
                 write_html: bool = True) -> ReportResult:
    """Draw every figure and write ``report.md`` (and ``report.html``) into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    world = world or WorldConfig.load()
    trajectory = Trajectory.default()
    navigation = Navigation(world, trajectory)
    campaign = source.campaign
    cals = list(campaign.get("calibrations", []))
    cal_days = [(int(c["number"]), float(c["day"])) for c in cals]
    notes: list[str] = []
    figs: dict[str, Path] = {}
    captions: dict[str, str] = {}

    days = np.arange(0.0, MERCURY_ENCOUNTER_DAY + 13.0, 0.5)
    figs["fig3"] = figures.fig3_earth_track(earth_track(trajectory, world.mounting, days), cal_days,
                                            out / FIGURE_FILES["fig3"])
    captions["fig3"] = ("Nominal Earth track in boom and dish (config/mission.yaml mounting, DE421 trajectory): "
                        "primary and secondary solutions, actuator limits, the flip-flop and the calibration days.")
    nav0 = navigation.record(float(cals[0]["start_time_s"]) if cals and "start_time_s" in cals[0] else 0.0)
    b0, d0, _ = expected_direction(world.mounting, nav0, Solution.PRIMARY, None)
    figs["fig5"] = figures.fig5_7_pattern(build_pattern("initial_box", b0, d0), out / FIGURE_FILES["fig5"],
                                          "Fig. 5 analogue: initial HGA calibration pattern (gimbal coordinates)")
    captions["fig5"] = "Initial box pattern (calibrations 1-2): points and Incremental Mode slews."
    figs["fig6"] = figures.fig5_7_pattern(build_pattern("revised_backlash", b0, d0), out / FIGURE_FILES["fig6"],
                                          "Fig. 6 analogue: calibration pattern revised for backlash")
    captions["fig6"] = ("Revised pattern (calibrations 3-11): pointing points approached clockwise, "
                        "backlash pairs 4/5 (boom) and 6/7 (dish).")
    trace = _pick_trace(world, source, navigation, notes)
    if trace is not None:
        z = world.truth.z_si
        lag = world.models.backlash
        figs["fig7"] = figures.fig7_hysteresis(trace, (float(z[6]), float(z[8])),
                                               (lag.structural_boom_rad, lag.structural_dish_rad),
                                               out / FIGURE_FILES["fig7"])
        captions["fig7"] = f"Structural backlash hysteresis, telemetry vs truth: {trace.label}."
        figs["fig8"] = figures.fig8_agc(trace, out / FIGURE_FILES["fig8"])
        captions["fig8"] = (f"X-band AGC of {trace.label}; rejected samples by reason and the slew windows "
                            "(transient rule of hga_pointing.sequencing.transients).")
    comp = [c for c in cals if "compensation_boom_deg" in c]
    if comp:
        figs["fig9"] = figures.fig9_compensation(comp, out / FIGURE_FILES["fig9"])
        captions["fig9"] = "Boom and dish compensation immediately after each calibration (campaign JSON)."
    with_cov = [c for c in cals if "covariance_table_units" in c]
    acc_days, dish, cross = accuracy_history(world, navigation, with_cov)
    figs["fig10"] = figures.fig10_accuracy(acc_days, dish, cross, cal_days, out / FIGURE_FILES["fig10"])
    captions["fig10"] = ("Calibration accuracy (1-sigma) in the dish and cross-dish directions; each calibration's "
                         "covariance is mapped at the day's geometry until the next calibration.")
    figs["fig11"] = figures.fig11_ellipses(_ellipses(world, navigation, campaign), out / FIGURE_FILES["fig11"])
    captions["fig11"] = ("Error ellipses: one-tenth-sigma at launch (as the memo scaled it), one-sigma at Venus "
                         "and Mercury from the last calibration before each.")
    searches = acquisition_maps(world, navigation, cals)
    if searches:
        figs["acquisition"] = figures.fig_acquisition(searches, out / FIGURE_FILES["acquisition"])
        captions["acquisition"] = (
            "Earth acquisition searches (no main lobe at the expected direction; hga_pointing.sequencing."
            "acquisition): each probe's mean level against the predicted boresight level, the search path, and "
            "the direction the pattern was re-centred on, over the signal the calibration's estimate predicts "
            "there (attitude at its null; grey bands of 3 dB, green: its -10 dB main-lobe edge).")
    last = _last_before(cals, MERCURY_ENCOUNTER_DAY)
    counts = None
    if last is not None:
        backlash = last.get("external_backlash_deg") or {}
        pointing = mercury_pointing(world, estimate_si(last), Solution(last.get("solution", "secondary")),
                                    (backlash.get("boom", 0.0) * DEG, backlash.get("dish", 0.0) * DEG),
                                    navigation=navigation)
        counts = pointing.counts
        figs["fig13"] = figures.fig13_mercury(pointing, f"pointed from calibration {last['number']}",
                                              out / FIGURE_FILES["fig13"])
        captions["fig13"] = ("Boresight pointing error at Mercury encounter, pointed with calibration "
                             f"{last['number']}'s estimate, true limit cycle and 0.125 deg command resolution: "
                             + ", ".join(f"{counts[t]} above {t} deg" for t in THRESHOLDS_DEG)
                             + " (memo: 6 above 0.5, none above 0.7).")
    md = _markdown(source, figs, captions, world, notes)
    md_path = out / REPORT_MD
    md_path.write_text(md)
    html_path = None
    if write_html:
        html_path = out / REPORT_HTML
        html_path.write_text(markdown_to_html(md))
    return ReportResult(out, md_path, html_path, figs, counts, notes)


def _markdown(source: ReportSource, figs: dict[str, Path], captions: dict[str, str], world: WorldConfig,
              notes: list[str]) -> str:
    campaign = source.campaign
    lines = ["# HGA pointing calibration report (TM 33-740 analogue)", "",
             f"Source: `{source.description}`" + (f", seed {campaign['seed']}" if "seed" in campaign else ""),
             f"Calibrations: {', '.join(str(c['number']) for c in campaign.get('calibrations', [])) or 'none'}", ""]
    lines += [f"- {n}" for n in notes]
    lines.append("")
    lines.append("## Figures\n")
    for key in FIGURE_FILES:
        if key in figs:
            lines.append(f"### {key.replace('fig', 'Fig. ')}\n")
            lines.append(f"![{key}]({figs[key].name})\n")
            lines.append(captions[key] + "\n")
    lines.append("## Tables\n")
    lines.append("Estimates in Table 3 units (mrad; z10 rad^-1; z11 dBm). The memo's a priori is "
                 "config/prior.yaml; its calibration columns are quoted in hga_pointing/report/memo_tables.py. "
                 "Differences are ours minus the memo's; truth is the simulation's hidden truth.\n")
    lines.append(table3_markdown(table3_columns(campaign, world.prior_mean, world.prior_cov)))
    for extra in (taught_markdown(campaign.get("calibrations", [])),
                  prior_check_markdown(campaign.get("calibrations", []))):
        if extra:
            lines.append(extra)
    t4 = table4_columns(campaign)
    if t4:
        lines.append(table4_markdown(t4))
    else:
        lines.append("Table 4: the source holds no worst-case budget (a lone pass bag).\n")
    return "\n".join(lines) + "\n"


def markdown_to_html(markdown: str) -> str:
    """A minimal HTML rendering of the report (headings, images, pipe tables, paragraphs)."""
    body: list[str] = []
    in_table = False
    for line in markdown.splitlines():
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if all(set(c) <= set("-:") for c in cells):
                continue
            if not in_table:
                body.append("<table border='1' cellspacing='0' cellpadding='3'>")
                in_table = True
                body.append("<tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in cells) + "</tr>")
            else:
                body.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in cells) + "</tr>")
            continue
        if in_table:
            body.append("</table>")
            in_table = False
        if line.startswith("#"):
            level = len(line) - len(line.lstrip("#"))
            body.append(f"<h{level}>{html.escape(line.lstrip('#').strip())}</h{level}>")
        elif line.startswith("![") and "](" in line:
            src = line.split("](", 1)[1].rstrip(")")
            body.append(f"<p><img src='{html.escape(src)}' style='max-width:100%'></p>")
        elif line.strip():
            body.append(f"<p>{html.escape(line)}</p>")
    if in_table:
        body.append("</table>")
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>HGA pointing calibration report</title>"
            "</head><body style='font-family:sans-serif'>\n" + "\n".join(body) + "\n</body></html>\n")
