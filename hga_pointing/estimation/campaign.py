"""The offline campaign: the memo's whole schedule on the core alone.

The loop below steps the same model objects the emulator nodes wrap
(attitude control, APS, the DSS-14 station step, navigation) at the graph's
telemetry rate (1 s of sim time), feeds the same records to the same
:class:`~hga_pointing.estimation.ground_loop.GroundLoop` the calibration
node wraps, and scores the result against the hidden truth.  It is what ``hga-campaign --offline`` runs, what the Monte
Carlo runs repeat, and what the node graph's campaign is compared with.

Results per calibration (JSON keys, Table 3 units): ``number``, ``day``,
``estimate``/``sigma``/``truth`` (``z1``..``z11``), ``nees``,
``ellipse_3sigma_semimajor_arcmin``, ``boresight_error_deg``,
``worst_case_pointing_deg`` (``x``, ``s``) and more (see :func:`calibration_report`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hga_pointing import constants as memo
from hga_pointing.constants import ARCMIN, SECONDS_PER_DAY
from hga_pointing.errors import CommandError
from hga_pointing.estimation.accuracy import G_X, G_Y
from hga_pointing.estimation.ground import GroundSegment
from hga_pointing.estimation.ground_loop import TELEMETRY_PERIOD_S, GroundKnowledge, GroundLoop, PassClosed, PassOpened
from hga_pointing.estimation.information import pass_information
from hga_pointing.estimation.pass_types import PassResult, PassSettings
from hga_pointing.estimation.scoring import (
    accuracy_at,
    boresight_error,
    budget_at,
    knowledge_error_at,
    nees,
    truth_vector,
)
from hga_pointing.model.compensation import gimbal_compensation
from hga_pointing.model.error_model import PARAMETER_NAMES, covariance_to_table_units, to_table_units
from hga_pointing.model.pointing import Solution
from hga_pointing.model.trajectory import Trajectory
from hga_pointing.records import AttitudeRecord, GimbalRecord, NavRecord, on_the_wire, wire_time_s
from hga_pointing.sequencing.acquisition import AcquisitionResult
from hga_pointing.sequencing.actions import IssueCommand, RequestJump, SequencerConfig
from hga_pointing.sequencing.patterns import half_size_of
from hga_pointing.sim.clock import MissionClock, campaign_end_days, campaign_start_days
from hga_pointing.sim.lockstep import bin_start_due
from hga_pointing.sim.station import Dss14Station
from hga_pointing.sim.world import (
    NAVIGATION_PERIOD_S,
    Navigation,
    TruthSignal,
    WorldConfig,
    initial_gimbal_angles,
    make_aps,
    make_attitude,
)

STEP_S = TELEMETRY_PERIOD_S
"""Sim-time step of the loop = the telemetry period of the graph."""


def pass_settings(world: WorldConfig, sequencer: SequencerConfig | None = None) -> PassSettings:
    """The ground's reduction settings from the configuration (what the ground knows of it)."""
    return GroundKnowledge.of(world).pass_settings(sequencer)


def make_ground(world: WorldConfig, sequencer: SequencerConfig | None = None) -> GroundSegment:
    return GroundKnowledge.of(world).ground_segment(sequencer)


def _table(z_si: np.ndarray) -> dict[str, float]:
    values = to_table_units(z_si)
    return {name: float(v) for name, v in zip(PARAMETER_NAMES, values, strict=True)}


def calibration_report(world: WorldConfig, truth_signal: TruthSignal, result: PassResult,
                       nav: NavRecord, acquisition: AcquisitionResult | None = None) -> dict[str, Any]:
    """The per-calibration JSON record (residual error and budget filled later), with the
    calibration's Earth acquisition search if it flew one."""
    plan = result.plan
    truth = truth_vector(world, plan.number, nav)
    sigma = np.sqrt(np.diag(result.cov))
    acc = accuracy_at(world, nav, plan.solution, result.cov, result.mean)
    comp = gimbal_compensation(result.mean, world.mounting, nav.earth_unit_a_array, nav.beta_s_rad, plan.solution)
    err = boresight_error(world, truth_signal, nav, plan.solution, result.mean, result.gap_rad)
    return {
        "number": plan.number,
        "day": plan.day_from_launch,
        "solution": plan.solution.value,
        "pattern": plan.pattern,
        "half_size_deg": round(math.degrees(half_size_of(plan.pattern, plan.half_size_rad)), 9),  # on its grid
        "start_time_s": plan.start_time_s,
        "estimate": _table(result.mean),
        "sigma": _table(sigma),
        "truth": _table(truth),
        "nees": nees(result.mean, result.cov, truth),
        "covariance_table_units": covariance_to_table_units(result.cov).tolist(),
        "ellipse_1sigma_semimajor_arcmin": acc.ellipse_1sigma.semi_major_arcmin,
        "ellipse_1sigma_semiminor_arcmin": acc.ellipse_1sigma.semi_minor_arcmin,
        "ellipse_3sigma_semimajor_arcmin": acc.ellipse_3sigma.semi_major_arcmin,
        "sigma_dish_arcmin": acc.sigma_dish_arcmin,
        "sigma_cross_dish_arcmin": acc.sigma_cross_dish_arcmin,
        "compensation_boom_deg": math.degrees(comp.boom_rad),
        "compensation_dish_deg": math.degrees(comp.dish_rad),
        "boresight_error_deg": math.degrees(err.error_rad),
        "samples_used": result.samples_used,
        "samples_rejected": result.samples_rejected,
        "rejections": dict(result.rejections),
        "samples_per_point": {str(k): v for k, v in result.samples_per_point.items()},
        "mean_nis": result.mean_nis,
        "converged": result.converged,
        "degraded_points": list(result.degraded_points),
        "external_backlash_deg": {axis: math.degrees(b.value_rad) for axis, b in result.backlash.items()},
        "external_backlash_sigma_deg": {axis: math.degrees(b.sigma_rad) for axis, b in result.backlash.items()},
        "gap_deg": {"boom": math.degrees(result.gap_rad[0]), "dish": math.degrees(result.gap_rad[1])},
        "gap_sigma_deg": {"boom": math.degrees(result.gap_sigma_rad[0]), "dish": math.degrees(result.gap_sigma_rad[1])},
        "taught": None if result.prior_cov is None else pass_information(result.prior_cov, result.cov).to_json(),
        "contradiction": None if result.contradiction is None else result.contradiction.to_json(),
        "acquisition": None if acquisition is None else acquisition.to_json(),
    }


@dataclass
class CampaignRun:
    """Everything a campaign produced."""

    seed: int
    calibrations: list[dict[str, Any]]
    summary: dict[str, Any]
    wall_time_s: float
    sim_time_s: float
    results: list[PassResult] = field(default_factory=list, repr=False)

    def to_json(self) -> dict[str, Any]:
        return {"seed": self.seed, "calibrations": self.calibrations, "summary": self.summary,
                "wall_time_s": self.wall_time_s, "sim_time_s": self.sim_time_s}


def _nav_for_day(navigation: Navigation, day: float) -> NavRecord:
    return navigation.record(day * SECONDS_PER_DAY)


def finish_reports(world: WorldConfig, truth_signal: TruthSignal, navigation: Navigation,
                   reports: list[dict[str, Any]], results: list[PassResult]) -> dict[str, Any]:
    """Residual calibration error at the next calibration (Table 4 item 1), the
    budgets, the encounter ellipses and the comparison with the memo."""
    if not reports:
        return {}
    first = reports[0]
    nav_first = navigation.record(first["start_time_s"])
    sol_first = Solution(first["solution"])
    a_priori_error = boresight_error(world, truth_signal, nav_first, sol_first, None, (0.0, 0.0)).error_rad
    for k, (rep, res) in enumerate(zip(reports, results, strict=True)):
        backlash = res.gap_rad
        if k + 1 < len(reports):
            nxt = reports[k + 1]
            nav_next, sol_next, at = navigation.record(nxt["start_time_s"]), Solution(nxt["solution"]), nxt["number"]
        else:
            nav_next = _nav_for_day(navigation, memo.MERCURY_ENCOUNTER_DAY)
            sol_next, at = Solution(rep["solution"]), "mercury"
        residual = boresight_error(world, truth_signal, nav_next, sol_next, res.mean, backlash).error_rad
        rep["residual_calibration_error_deg"] = math.degrees(residual)
        rep["residual_evaluated_at"] = at
        nav_here = navigation.record(rep["start_time_s"])
        budget = budget_at(world, nav_here, Solution(rep["solution"]), residual, bool(res.backlash) or k > 2,
                           rep["number"] if rep["number"] in memo.MEMO_WORST_CASE_X_DEG else None)
        rep["worst_case_pointing_deg"] = {"x": budget.x_band.total_deg, "s": budget.s_band.total_deg}
        rep["worst_case_items_deg"] = {
            "x": dict(budget.x_band.items()), "s": dict(budget.s_band.items()),
        }
    prior_budget = budget_at(world, nav_first, sol_first, a_priori_error, False, "a_priori")
    acc_prior = accuracy_at(world, _nav_for_day(navigation, 0.0), Solution.PRIMARY, world.prior_cov)

    def last_before(day: float) -> dict[str, Any] | None:
        chosen = None
        for k, rep in enumerate(reports):
            if rep["day"] <= day:
                chosen = (k, rep)
        return None if chosen is None else {"index": chosen[0], **chosen[1]}

    encounters: dict[str, Any] = {}
    for name, day in (("venus", memo.VENUS_ENCOUNTER_DAY), ("mercury", memo.MERCURY_ENCOUNTER_DAY)):
        source = last_before(day)
        if source is None:
            continue
        res = results[source["index"]]
        nav_encounter = _nav_for_day(navigation, day)
        acc = accuracy_at(world, nav_encounter, Solution(source["solution"]), res.cov, res.mean)
        error_g = knowledge_error_at(world, nav_encounter, Solution(source["solution"]), res.mean,
                                     world.truth.z_si)
        encounters[name] = {
            "day": day, "from_calibration": source["number"],
            "ellipse_1sigma_semimajor_arcmin": acc.ellipse_1sigma.semi_major_arcmin,
            "ellipse_1sigma_semiminor_arcmin": acc.ellipse_1sigma.semi_minor_arcmin,
            "ellipse_3sigma_semimajor_arcmin": acc.ellipse_3sigma.semi_major_arcmin,
            "sigma_dish_arcmin": acc.sigma_dish_arcmin, "sigma_cross_dish_arcmin": acc.sigma_cross_dish_arcmin,
            "ellipse_orientation_deg": math.degrees(acc.ellipse_1sigma.orientation_rad),
            "covariance_g_rad2": acc.covariance_g_rad2.tolist(),
            # what the ellipse describes, for this truth: J (z^ - z) at the encounter (Fig. 10)
            "knowledge_error_dish_arcmin": float(error_g[G_Y]) / ARCMIN,
            "knowledge_error_cross_dish_arcmin": float(error_g[G_X]) / ARCMIN,
        }
    last = reports[-1]
    return {
        "a_priori": {
            "ellipse_3sigma_semimajor_arcmin": acc_prior.ellipse_3sigma.semi_major_arcmin,
            "ellipse_1sigma_semimajor_arcmin": acc_prior.ellipse_1sigma.semi_major_arcmin,
            "ellipse_1sigma_semiminor_arcmin": acc_prior.ellipse_1sigma.semi_minor_arcmin,
            "sigma_dish_arcmin": acc_prior.sigma_dish_arcmin,
            "sigma_cross_dish_arcmin": acc_prior.sigma_cross_dish_arcmin,
            "residual_calibration_error_deg": math.degrees(a_priori_error),
            "worst_case_pointing_deg": {"x": prior_budget.x_band.total_deg, "s": prior_budget.s_band.total_deg},
            "worst_case_items_deg": {"x": dict(prior_budget.x_band.items()), "s": dict(prior_budget.s_band.items())},
        },
        "encounters": encounters,
        "final": {
            "calibration": last["number"],
            "residual_calibration_error_deg": last["residual_calibration_error_deg"],
            "worst_case_pointing_deg": last["worst_case_pointing_deg"],
        },
        "memo": {
            "ellipse_3sigma_semimajor_arcmin": memo.MEMO_ELLIPSE_3SIGMA_SEMIMAJOR_ARCMIN,
            "residual_calibration_error_deg": {str(k): v for k, v in memo.MEMO_RESIDUAL_CALIBRATION_ERROR_DEG.items()},
            "worst_case_x_deg": {str(k): v for k, v in memo.MEMO_WORST_CASE_X_DEG.items()},
            "worst_case_s_deg": {str(k): v for k, v in memo.MEMO_WORST_CASE_S_DEG.items()},
        },
    }


ProgressFn = Callable[[str], None]


def run_offline(world: WorldConfig, sequencer_config: SequencerConfig | None = None,
                progress: ProgressFn | None = None, max_calibrations: int | None = None) -> CampaignRun:
    """Run the schedule on the core alone (see the module docstring).

    One step at sim time ``t`` is the node graph's lockstep step
    (:mod:`hga_pointing.sim.lockstep`): the ground loop ticks on the records
    stamped before ``t``; the navigation product of ``t``'s 10-s bin is made;
    the APS applies the goals of the previous tick and advances to ``t`` with
    the attitude control; the station steps on the truth of ``t``; the
    records of ``t`` go to the loop for its next tick, except those an injected
    downlink outage loses (:mod:`hga_pointing.sim.downlink`).  The next step
    is ``t + 1 s``, or the jump the tick asked for.
    """
    wall0 = time.perf_counter()
    seq_conf = sequencer_config or SequencerConfig()
    trajectory = Trajectory.default()
    navigation = Navigation(world, trajectory)
    scoring_navigation = Navigation(world, trajectory)
    truth_signal = TruthSignal(world)
    loop = GroundLoop(GroundKnowledge.of(world), seq_conf, max_calibrations)
    station = Dss14Station(world, truth_signal, Navigation(world, trajectory))
    downlink = world.downlink
    clock = MissionClock(
        now_s=campaign_start_days(loop.sequencer.window_start_s(0), seq_conf.lead_s) * SECONDS_PER_DAY,
        step_s=STEP_S, end_s=campaign_end_days(world.schedule.calibrations[-1].day_from_launch) * SECONDS_PER_DAY)
    boom0, dish0 = initial_gimbal_angles(world, scoring_navigation.record(0.0))
    # Both emulators start at launch (as the nodes do), whatever the first sim time.
    aps = make_aps(world, boom0, dish0, 0.0)
    attitude = make_attitude(world, 0.0)
    sequence = {"attitude": 0, "gimbal": 0}
    nav: NavRecord | None = None
    goals: list[IssueCommand] = []
    moving: list[str] = []
    reports: list[dict[str, Any]] = []
    sim_time = 0.0
    while not loop.done:
        t = clock.now_s
        jump_to: float | None = None
        sent: list[IssueCommand] = []
        for out in loop.tick(t):
            if isinstance(out, IssueCommand):
                sent.append(out)
            elif isinstance(out, RequestJump):
                jump_to = out.days_from_launch * SECONDS_PER_DAY
            elif isinstance(out, PassOpened) and progress:
                plan = out.plan
                progress(f"calibration {plan.number} ({plan.index} of {plan.total}), day {plan.day_from_launch:g}, "
                         f"{plan.solution.value}, {plan.pattern}")
            elif isinstance(out, PassClosed):
                start_nav = scoring_navigation.record(out.result.plan.start_time_s)
                reports.append(calibration_report(world, truth_signal, out.result, start_nav,
                                                  loop.acquisitions.get(out.result.plan.number)))
                if progress:
                    rep = reports[-1]
                    progress(f"  calibration {rep['number']} done: {rep['samples_used']} samples used, "
                             f"3-sigma ellipse {rep['ellipse_3sigma_semimajor_arcmin']:.1f} arcmin, "
                             f"boresight error {rep['boresight_error_deg']:.3f} deg, NEES {rep['nees']:.1f}")
        if nav is None or bin_start_due(t, nav.time_s, NAVIGATION_PERIOD_S):
            nav = navigation.record(t)
            loop.feed_nav(on_the_wire(nav))
        # The goals of the previous tick reach the APS now, in the order sent.
        for goal in goals:
            try:
                aps.command(goal.command)
            except CommandError as exc:
                loop.command_finished(goal.command.axis, False, str(exc))
            else:
                moving.append(goal.command.axis)
        goals = sent
        aps.advance_to(t)
        attitude.advance_to(t)
        for axis in [a for a in moving if not aps.axis(a).moving]:
            moving.remove(axis)
            loop.command_finished(axis, True)
        # What the nodes publish at t, as their readers get it (stamps to the nanosecond).
        stamp_s = wire_time_s(t)
        tm = attitude.attitude_telemetry(nav.beta_s_rad)
        truth_att = attitude.true_attitude(nav.beta_s_rad)
        # The station steps on the truth's stamp, as the dss14_agc node gets it.
        for record in station.step(stamp_s, (truth_att.pitch_rad, truth_att.yaw_rad, truth_att.roll_rad),
                                   aps.antenna_angles_rad()).samples:
            if record.band == "X":  # the calibration node hears the X band only
                loop.feed_agc(on_the_wire(record))
        sequence["attitude"] += 1
        sequence["gimbal"] += 1
        if downlink.delivers(stamp_s):  # numbered on board whether or not the ground hears it
            boom, dish = aps.boom, aps.dish
            loop.feed_attitude(AttitudeRecord(stamp_s, sequence["attitude"], tm.pitch_rad, tm.yaw_rad, tm.roll_rad))
            loop.feed_gimbal(GimbalRecord(stamp_s, sequence["gimbal"], boom.pot_angle_rad(), dish.pot_angle_rad(),
                                          boom.moving, dish.moving, boom.telemetered_target_rad,
                                          dish.telemetered_target_rad))
        if clock.finished:
            break  # the end of the mission window
        if not clock.advance(jump_to):
            sim_time += clock.now_s - t
    summary = finish_reports(world, truth_signal, scoring_navigation, reports, loop.ground.results)
    return CampaignRun(world.seed, reports, summary, time.perf_counter() - wall0, sim_time, list(loop.ground.results))
