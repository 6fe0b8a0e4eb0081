"""Offline reduction of recorded passes: the estimator re-run on a bag, no DDS.

Feeds the recorded telemetry, AGC, navigation and sequencer status of each
calibration pass to the same :class:`~hga_pointing.estimation.pipeline.CalibrationPass`
the calibration node ran, from the prior the node published at the start of
the pass and with the external backlash it knew then, so that with the same
records the result equals the live estimate to the last bit.  Messages come
as ``(topic, decoded message)`` pairs (rosbags dataclasses or rclpy
messages, same field names).

Design notes: docs/design.md, "estimation/reduction.py: the same answer from a bag".
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hga_pointing import topics
from hga_pointing.errors import BagError, HgaError
from hga_pointing.estimation.pass_types import PassResult, PassSettings
from hga_pointing.estimation.pipeline import CalibrationPass
from hga_pointing.records import agc_record, attitude_record, gimbal_record, nav_record, stamp_s, status_record
from hga_pointing.sequencing.actions import CalibrationPlan, Phase
from hga_pointing.sim.world import WorldConfig

BACKLOG_S = 600.0
"""Sim seconds of recent inputs kept for a pass that opens after inputs stamped
from its start have arrived (the streams lead the sequencer's tick by up to
tens of seconds on a loaded machine at 60x)."""
LATE_START_S = 2.0
"""A pass whose first recorded status is stamped later than this after its start
lacks the beginning of the pass (the node publishes its status every second)."""
CALIBRATION_NODE = "calibration"
"""Name of the node whose /diagnostics carry the live gap counts."""

KINDS = ("nav", "status", "attitude", "gimbal", "agc")
"""Input streams of a pass, in the order a backlog is fed to a new pass."""
_MONITOR = {"nav": "nav", "status": "status", "attitude": "attitude", "gimbal": "gimbal", "agc": "agc_x"}
# The record's type follows from its kind (the first element), which mypy cannot narrow on: Any.
_RECORD: dict[str, tuple[str, Callable[[Any], Any]]] = {
    topics.NAVIGATION.name: ("nav", nav_record), topics.STATUS.name: ("status", status_record),
    topics.ATTITUDE_TELEMETRY.name: ("attitude", attitude_record),
    topics.GIMBAL_TELEMETRY.name: ("gimbal", gimbal_record), topics.AGC_X.name: ("agc", agc_record),
}


def _vector(params: Any) -> NDArray[np.float64]:
    return np.array([*params.z1_to_z9_rad, params.z10_per_rad, params.z11_dbm], dtype=float)


class PassInputs:
    """Routes input records to the open pass, identically live and from a bag.

    Every record goes through :meth:`feed` with the pass open at that moment
    (None between passes).  The last ``backlog_s`` of each stream is kept; the
    first time a pass is fed, it first gets the kept records it has not seen
    (its own filters drop those stamped before its start), so a pass gets
    every record stamped from its start on, whether it arrived before the
    pass opened or after.

    Args:
        backlog_s: sim seconds of each stream kept, counted back from its newest stamp.
    """

    def __init__(self, backlog_s: float = BACKLOG_S) -> None:
        self.backlog_s = float(backlog_s)
        self._recent: dict[str, deque[Any]] = {kind: deque() for kind in KINDS}
        self._primed: CalibrationPass | None = None
        self._newest_s: dict[str, float] = {}

    def feed(self, calibration: CalibrationPass | None, kind: str, record: Any) -> None:
        """One input record of stream ``kind`` (one of :data:`KINDS`)."""
        recent = self._recent[kind]
        recent.append(record)
        self._newest_s[kind] = max(self._newest_s.get(kind, -math.inf), record.time_s)
        while recent[0].time_s < record.time_s - self.backlog_s:
            recent.popleft()
        if calibration is None:
            return
        if calibration is not self._primed:
            self.prime(calibration)
            return
        _deliver(calibration, kind, record)

    def newest_s(self, kinds: Iterable[str] = ("nav", "attitude", "gimbal", "agc")) -> float:
        """The newest stamp every one of ``kinds`` has reached (-inf until each has a record):
        it grows while every stream is alive, however far behind the clock."""
        return min((self._newest_s.get(kind, -math.inf) for kind in kinds), default=-math.inf)

    def prime(self, calibration: CalibrationPass) -> None:
        """Give a newly opened pass the kept records newer than what it has seen."""
        self._primed = calibration
        for kind in KINDS:
            monitor = calibration.monitors[_MONITOR[kind]]
            for record in self._recent[kind]:
                if kind != "nav" and monitor.last_time_s is not None and record.time_s <= monitor.last_time_s:
                    continue  # seen already (the tick's status)
                # (Navigation older than the product the pass opened with fills its history.)
                _deliver(calibration, kind, record)


def _deliver(calibration: CalibrationPass, kind: str, record: Any) -> None:
    """Hand one record of stream ``kind`` to the pass's input for that stream."""
    if kind == "nav":
        calibration.on_nav(record)
    elif kind == "status":
        calibration.on_status(record)
    elif kind == "attitude":
        calibration.on_attitude(record)
    elif kind == "gimbal":
        calibration.on_gimbal(record)
    elif kind == "agc":
        calibration.on_agc(record)
    else:
        raise HgaError(f"no pass input for records of kind {kind!r}; expected one of {KINDS}")


@dataclass
class ReducedPass:
    """One calibration re-reduced, beside what the live node recorded.

    Attributes:
        complete: every input up to the end of the pass was in the bag.
        bag_lost: messages missing from the bag by sequence number, per stream.
        live_lost: the live node's own count (its last /diagnostics in the pass).
        late_start_s: how long after the start of the pass the bag's first status
            of it is stamped, when more than :data:`LATE_START_S` (the recorder
            subscribed late: the node had its status from the start), else 0.
    """

    number: int
    result: PassResult
    recorded_mean: NDArray[np.float64] | None
    recorded_cov: NDArray[np.float64] | None
    recorded_samples_used: int | None
    messages: int
    recorded_samples_rejected: int | None = None
    end_s: float | None = None
    complete: bool = True
    bag_lost: dict[str, int] = field(default_factory=dict)
    live_lost: dict[str, int] = field(default_factory=dict)
    late_start_s: float = 0.0

    @property
    def max_difference_sigma(self) -> float:
        """Largest |reduced - recorded| over the parameters, in recorded 1-sigma (NaN if none recorded)."""
        if self.recorded_mean is None or self.recorded_cov is None:
            return math.nan
        sigma = np.sqrt(np.maximum(np.diag(self.recorded_cov), 1e-300))
        return float(np.max(np.abs(self.result.mean - self.recorded_mean) / sigma))

    @property
    def max_relative_difference(self) -> float:
        """Largest |reduced - recorded| over the mean and covariance entries, relative to
        the recorded entry (mean entries: to the larger of |value| and 1-sigma; NaN if none recorded)."""
        if self.recorded_mean is None or self.recorded_cov is None:
            return math.nan
        sigma = np.sqrt(np.maximum(np.diag(self.recorded_cov), 0.0))
        mean_scale = np.maximum(np.abs(self.recorded_mean), sigma)
        cov_scale = np.sqrt(np.outer(np.diag(self.recorded_cov), np.diag(self.recorded_cov)))
        with np.errstate(divide="ignore", invalid="ignore"):
            mean_rel = np.where(mean_scale > 0, np.abs(self.result.mean - self.recorded_mean) / mean_scale, 0.0)
            cov_rel = np.where(cov_scale > 0, np.abs(self.result.cov - self.recorded_cov) / cov_scale, 0.0)
        return float(max(np.max(mean_rel), np.max(cov_rel)))


@dataclass
class _Open:
    calibration: CalibrationPass
    messages: int = 0
    recorded: Any = None
    live_lost: dict[str, int] = field(default_factory=dict)


@dataclass
class BagReduction:
    """Reduces every pass found in a stream of recorded messages (log-time order).

    Args:
        world: the configuration the campaign ran with.
        settings: the ground's reduction settings.
        ends: end stamp of each calibration (:func:`pass_ends` of the bag), when
            known beforehand: AGC samples after it are then never fed.
        only: reduce these calibrations only (None: every one).
    """

    world: WorldConfig
    settings: PassSettings
    ends: Mapping[int, float] = field(default_factory=dict)
    only: frozenset[int] | None = None
    inputs: PassInputs = field(default_factory=PassInputs)
    current: _Open | None = None
    done: list[ReducedPass] = field(default_factory=list)
    nav: Any = None
    last_agc_s: float | None = None
    count: int = 0
    status_stamps: dict[int, list[float]] = field(default_factory=dict)

    def _plan(self, number: int, start_s: float) -> CalibrationPlan:
        cal = self.world.schedule.calibration(number)
        return CalibrationPlan(number=cal.number, index=self.world.schedule.numbers.index(number) + 1,
                               total=len(self.world.schedule.calibrations), day_from_launch=cal.day_from_launch,
                               solution=cal.solution, pattern=cal.pattern.value, start_time_s=start_s,
                               expected_boom_rad=math.nan, expected_dish_rad=math.nan, compensated=True,
                               half_size_rad=cal.half_size_rad)

    def feed(self, topic: str, msg: Any) -> None:
        """One recorded message."""
        self.count += 1
        if topic == topics.ESTIMATE.name:
            self._on_estimate(msg)
            return
        if topic == topics.DIAGNOSTICS.name:
            self._on_diagnostics(msg)
            return
        if topic not in _RECORD:
            return
        kind, convert = _RECORD[topic]
        record = convert(msg)
        if kind == "nav":
            self.nav = record
        elif kind == "agc":
            self.last_agc_s = record.time_s
        elif kind == "status" and record.calibration_number not in {d.number for d in self.done}:
            self.status_stamps.setdefault(record.calibration_number, []).append(record.time_s)
        calibration = self.current.calibration if self.current is not None else None
        if (kind == "status" and calibration is not None and calibration.end_s is None
                and record.calibration_number == calibration.plan.number and record.phase == int(Phase.REDUCING)):
            # The node ends the pass at the tick that publishes its first REDUCING status.
            calibration.end(record.time_s)
        self.inputs.feed(calibration, kind, record)
        if self.current is not None:
            self.current.messages += 1
            if self.current.calibration.complete(self.last_agc_s):
                self._close()

    def _on_estimate(self, msg: Any) -> None:
        number = int(msg.calibration_number)
        if number == 0:
            return
        seen = {d.number for d in self.done} | ({self.current.calibration.plan.number} if self.current else set())
        if not msg.final and int(msg.samples_used) == 0 and number not in seen:
            if self.only is not None and number not in self.only:
                return
            if self.current is not None:
                self._close()  # the node gave up waiting for its inputs (or the bag lacks them)
            prior_mean = _vector(msg.value)
            prior_cov = np.array(msg.covariance, dtype=float).reshape(11, 11)
            backlash = (float(msg.external_backlash_boom_rad), float(msg.external_backlash_dish_rad))
            calibration = CalibrationPass(self._plan(number, stamp_s(msg.header)), prior_mean, prior_cov,
                                          self.settings, backlash, _gap_sigma(msg))
            if number in self.ends:
                calibration.end(self.ends[number])
            if self.nav is not None:
                calibration.on_nav(self.nav)
            self.inputs.prime(calibration)
            self.current = _Open(calibration)
        elif msg.final and self.current is not None and number == self.current.calibration.plan.number:
            self.current.recorded = msg
            if self.current.calibration.end_s is None:
                self.current.calibration.end(stamp_s(msg.header))
            if self.current.calibration.complete(self.last_agc_s):
                self._close()
        elif msg.final:
            for reduced in self.done:
                if reduced.number == number and reduced.recorded_mean is None:
                    _attach_recorded(reduced, msg)

    def _on_diagnostics(self, msg: Any) -> None:
        if self.current is None:
            return
        for status in msg.status:
            if str(status.name).rsplit("/", 1)[-1] != CALIBRATION_NODE:
                continue
            for item in status.values:
                if str(item.key).endswith(".lost") and str(item.value).isdigit():
                    stream = str(item.key)[: -len(".lost")]
                    # The counts only grow during a pass (they restart with the next one).
                    self.current.live_lost[stream] = max(self.current.live_lost.get(stream, 0), int(item.value))

    def _close(self) -> None:
        assert self.current is not None
        open_pass, self.current = self.current, None
        calibration = open_pass.calibration
        complete = calibration.complete(self.last_agc_s)
        number = calibration.plan.number
        first_status_s = min((t for t in self.status_stamps.pop(number, []) if t >= calibration.start_s),
                             default=math.inf)
        late_start_s = first_status_s - calibration.start_s
        result = calibration.finish()
        reduced = ReducedPass(
            number=calibration.plan.number, result=result, recorded_mean=None, recorded_cov=None,
            recorded_samples_used=None, messages=open_pass.messages, end_s=calibration.end_s, complete=complete,
            bag_lost={name: monitor.lost for name, monitor in calibration.monitors.items() if monitor.lost},
            live_lost={name: lost for name, lost in open_pass.live_lost.items() if lost},
            late_start_s=late_start_s if late_start_s > LATE_START_S else 0.0)
        if open_pass.recorded is not None:
            _attach_recorded(reduced, open_pass.recorded)
        self.done.append(reduced)

    @property
    def all_done(self) -> bool:
        """Every calibration of ``only`` is reduced and its recorded estimate read (never with ``only`` None)."""
        return self.only is not None and self.only <= {d.number for d in self.done if d.recorded_mean is not None}

    def finish(self) -> list[ReducedPass]:
        """Close the open pass (one cut short too, with what the bag holds)."""
        if self.current is not None:
            self._close()
        if not self.done:
            raise BagError("no calibration pass found: the bag holds no CalibrationEstimate that opens a pass "
                           f"on {topics.ESTIMATE.name}")
        return sorted(self.done, key=lambda d: self.world.schedule.numbers.index(d.number))


def _gap_sigma(msg: Any) -> tuple[float, float] | None:
    """The ground's backlash 1-sigma a prior estimate carries (None: never estimated,
    or a bag recorded before the field existed)."""
    sigma = (float(getattr(msg, "external_backlash_boom_sigma_rad", math.nan)),
             float(getattr(msg, "external_backlash_dish_sigma_rad", math.nan)))
    return None if any(math.isnan(v) for v in sigma) else sigma


def _attach_recorded(reduced: ReducedPass, msg: Any) -> None:
    reduced.recorded_mean = _vector(msg.value)
    reduced.recorded_cov = np.array(msg.covariance, dtype=float).reshape(11, 11)
    reduced.recorded_samples_used = int(msg.samples_used)
    reduced.recorded_samples_rejected = int(msg.samples_rejected)


def needs_decoding(topic: str, data: bytes) -> bool:
    """False for a recorded message :meth:`BagReduction.feed` would ignore whatever its content:
    a /diagnostics array whose CDR bytes do not contain the calibration node's name carries no
    status of that node.  (Decoding a diagnostics array costs ten telemetry messages.)"""
    return topic != topics.DIAGNOSTICS.name or CALIBRATION_NODE.encode() in data


def pass_ends(estimates: Iterable[Any]) -> dict[int, float]:
    """End stamp of every calibration with a final ``CalibrationEstimate`` among ``estimates``."""
    return {int(msg.calibration_number): stamp_s(msg.header) for msg in estimates
            if msg.final and int(msg.calibration_number) != 0}


def reduce_messages(world: WorldConfig, settings: PassSettings, messages: Iterable[tuple[str, Any]],
                    ends: Mapping[int, float] | None = None, only: Iterable[int] | None = None) -> list[ReducedPass]:
    """Reduce every pass in ``messages`` (``(topic, decoded)`` in log-time order).

    Args:
        ends: the passes' end stamps (:func:`pass_ends`); without them each pass
            ends at its first REDUCING status or its final estimate.
        only: reduce these calibrations only, and stop reading once they are done.
    """
    reduction = BagReduction(world, settings, dict(ends or {}), None if only is None else frozenset(only))
    for topic, msg in messages:
        reduction.feed(topic, msg)
        if reduction.all_done:
            break
    return reduction.finish()
