"""The saved state of a calibration pass, for a node restarted mid-pass.

:func:`pass_state_dict` is what a :class:`~hga_pointing.estimation.pipeline.CalibrationPass` saves
(JSON-able): its accepted and screened-out samples, the AGC samples not yet decided, the transient
rejector, the stream monitors, the telemetry of its pairing window and its counters.
:func:`restore_pass` continues a pass from it, or from a state saved before the rejector was, so a
restarted node reads the state files an earlier one wrote.  Both read and set the pass's own
attributes: this module is the pass's persistence, kept beside it.
"""

from __future__ import annotations

import math
from collections import Counter, deque
from typing import TYPE_CHECKING, Any

from hga_pointing.estimation.measurement import Observation
from hga_pointing.estimation.pass_types import PointSample, ScreenedSample
from hga_pointing.records import AgcRecord, AttitudeRecord, GimbalRecord, NavRecord, StatusRecord, flat_dict
from hga_pointing.sequencing.streams import StreamMonitor
from hga_pointing.sequencing.transients import TransientRejector

if TYPE_CHECKING:
    from hga_pointing.estimation.pipeline import CalibrationPass


def _point_sample(state: dict[str, Any]) -> PointSample:
    observation = state["observation"]
    return PointSample(int(state["point_index"]), int(state["boom_side"]), int(state["dish_side"]),
                       Observation(**{**observation, "earth_unit_a": tuple(observation["earth_unit_a"])}))


def pass_state_dict(calibration: CalibrationPass) -> dict[str, Any]:
    """The accepted samples, the samples not yet decided, the transient
    rejector and the counters (JSON-able), for a restarted node.

    A pass restored from it (:func:`restore_pass`) and fed the rest of the
    stream decides every sample exactly as this pass would have: the
    rejector's own state (the last usable level, a jump's rejection or
    settling, the open slew) is saved, not rebuilt.
    """
    last = calibration.last_agc_time_s
    return {
        "samples": [{"point_index": s.point_index, "boom_side": s.boom_side, "dish_side": s.dish_side,
                     "observation": flat_dict(s.observation)} for s in calibration.samples],
        "screened_out": [{"point_index": c.sample.point_index, "boom_side": c.sample.boom_side,
                          "dish_side": c.sample.dish_side, "observation": flat_dict(c.sample.observation),
                          "quantisation_step_db": c.quantisation_step_db, "reason": c.reason}
                         for c in calibration.screened_out],
        "rejections": dict(calibration.rejections),
        "processed_agc": calibration.processed_agc,
        "last_processed_agc_s": last if math.isfinite(last) else None,
        "awaiting_agc": [flat_dict(calibration._awaiting[t]) for t in sorted(calibration._awaiting)],
        "pending_agc": [flat_dict(r) for r in calibration._agc_pending],
        "rejector": calibration.rejector.to_state_dict(),
        "was_moving": calibration._was_moving, "last_still_s": calibration._last_still_s,
        "monitors": {name: monitor.to_state_dict() for name, monitor in calibration.monitors.items()},
        "attitude": [flat_dict(r) for r in calibration._attitude],
        "attitude_extremes": [None if e is None else list(e) for e in calibration._attitude_extremes],
        "gimbal": [flat_dict(r) for r in calibration._gimbal],
        "status": [flat_dict(r) for r in calibration._status],
        "nav": [{**flat_dict(r), "earth_unit_a": list(r.earth_unit_a)} for r in calibration._nav_history],
        "backlash_rad": dict(calibration.backlash_rad),
        "gap_prior_rad": list(calibration.gap_prior_rad),
        "gap_prior_sigma_rad": list(calibration.gap_prior_sigma_rad),
    }


def restore_pass(calibration: CalibrationPass, state: dict[str, Any]) -> None:
    """Continue from a saved state: accepted samples are neither lost nor counted twice."""
    calibration.samples = [_point_sample(s) for s in state["samples"]]
    calibration.screened_out = [
        ScreenedSample(_point_sample(s), float(s["quantisation_step_db"]), str(s["reason"]))
        for s in state.get("screened_out", [])]
    calibration.rejections = Counter({k: int(v) for k, v in state["rejections"].items()})
    exact = "rejector" in state
    if exact:
        last = state["last_processed_agc_s"]
        calibration.processed_agc = int(state["processed_agc"])
        calibration.rejector = TransientRejector.from_state_dict(state["rejector"], calibration.settings.transient)
        calibration._awaiting = {float(r["time_s"]): AgcRecord(**r) for r in state["awaiting_agc"]}
        calibration._agc_pending = deque(AgcRecord(**r) for r in state["pending_agc"])
        calibration._was_moving, calibration._last_still_s = state["was_moving"], state["last_still_s"]
    else:
        # A state saved before the rejector was (``undecided_agc``, ``last_agc_time_s``):
        # the undecided samples are decided again by a fresh rejector, which can
        # decide one or two near the restart differently.
        last = state.get("last_agc_time_s")
        calibration._agc_pending = deque(AgcRecord(**r) for r in state.get("undecided_agc", []))
    calibration.last_agc_time_s = -math.inf if last is None else float(last)
    calibration.backlash_rad = {k: float(v) for k, v in state["backlash_rad"].items()}
    if "gap_prior_rad" in state:
        calibration.gap_prior_rad = (float(state["gap_prior_rad"][0]), float(state["gap_prior_rad"][1]))
        calibration.gap_prior_sigma_rad = (float(state["gap_prior_sigma_rad"][0]),
                                           float(state["gap_prior_sigma_rad"][1]))
        calibration.backlash_sigma_rad = {"boom": calibration.gap_prior_sigma_rad[0],
                                          "dish": calibration.gap_prior_sigma_rad[1]}
    # The telemetry of the last HISTORY_S, for pairing; the slew windows it shows.
    calibration._attitude = deque(AttitudeRecord(**r) for r in state.get("attitude", []))
    calibration._attitude_extremes = [None if e is None else (float(e[0]), float(e[1]))
                                      for e in state.get("attitude_extremes", [None, None, None])]
    calibration._status = deque(StatusRecord(**r) for r in state.get("status", []))
    calibration._nav_history = deque((NavRecord(**{**r, "earth_unit_a": tuple(r["earth_unit_a"])})
                                      for r in state.get("nav", [])), maxlen=calibration._nav_history.maxlen)
    calibration._nav = calibration._nav_history[-1] if calibration._nav_history else calibration._nav
    for raw in state.get("gimbal", []):
        rec = GimbalRecord(**raw)
        if not exact:
            calibration._slew_edges(rec)  # the saved rejector already holds these slews
        calibration._gimbal.append(rec)
    if exact:
        calibration.monitors = {name: StreamMonitor.from_state_dict(m) for name, m in state["monitors"].items()}
        return
    for name, stream in (("attitude", calibration._attitude), ("gimbal", calibration._gimbal),
                         ("status", calibration._status), ("nav", calibration._nav_history)):
        if stream:
            calibration.monitors[name].last_sequence = stream[-1].sequence
            calibration.monitors[name].last_time_s = stream[-1].time_s


__all__ = [
    "pass_state_dict",
    "restore_pass",
]
