"""Offline reduction of recorded passes: the estimator re-run on a bag, no DDS.

Feeds the recorded telemetry, AGC, navigation and sequencer status of each
calibration pass to the same :class:`~hga_pointing.estimation.pipeline.CalibrationPass`
the calibration node ran, starting from the prior the node published at the
start of the pass (the first ``CalibrationEstimate`` of the calibration with
no samples used) and with the external backlash it knew then.  Because the
pass decides from message contents, never arrival order, the result equals
the live estimate recorded in the bag.

Pure Python: messages come as ``(topic, decoded message)`` pairs (rosbags
dataclasses or rclpy messages, same field names).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hga_pointing import topics
from hga_pointing.errors import BagError
from hga_pointing.estimation.pipeline import CalibrationPass, PassResult, PassSettings
from hga_pointing.nodes.convert import agc_record, attitude_record, gimbal_record, nav_record, status_record
from hga_pointing.sequencing.sequencer import CalibrationPlan
from hga_pointing.sim.world import WorldConfig


def _vector(params: Any) -> NDArray[np.float64]:
    return np.array([*params.z1_to_z9_rad, params.z10_per_rad, params.z11_dbm], dtype=float)


def _stamp(header: Any) -> float:
    return float(header.stamp.sec) + float(header.stamp.nanosec) * 1e-9


@dataclass
class ReducedPass:
    """One calibration re-reduced, beside what the live node recorded."""

    number: int
    result: PassResult
    recorded_mean: NDArray[np.float64] | None
    recorded_cov: NDArray[np.float64] | None
    recorded_samples_used: int | None
    messages: int

    @property
    def max_difference_sigma(self) -> float:
        """Largest |reduced - recorded| over the parameters, in recorded 1-sigma (NaN if none recorded)."""
        if self.recorded_mean is None or self.recorded_cov is None:
            return math.nan
        sigma = np.sqrt(np.maximum(np.diag(self.recorded_cov), 1e-300))
        return float(np.max(np.abs(self.result.mean - self.recorded_mean) / sigma))


@dataclass
class _Open:
    calibration: CalibrationPass
    messages: int = 0
    recorded: Any = None


@dataclass
class BagReduction:
    """Reduces every pass found in a stream of recorded messages."""

    world: WorldConfig
    settings: PassSettings
    passes: dict[int, _Open] = field(default_factory=dict)
    done: list[ReducedPass] = field(default_factory=list)
    nav: Any = None
    count: int = 0

    def _plan(self, number: int, start_s: float) -> CalibrationPlan:
        cal = self.world.schedule.calibration(number)
        return CalibrationPlan(number=cal.number, index=self.world.schedule.numbers.index(number) + 1,
                               total=len(self.world.schedule.calibrations), day_from_launch=cal.day_from_launch,
                               solution=cal.solution, pattern=cal.pattern.value, start_time_s=start_s,
                               expected_boom_rad=math.nan, expected_dish_rad=math.nan, compensated=True)

    def feed(self, topic: str, msg: Any) -> None:
        """One recorded message."""
        self.count += 1
        if topic == topics.ESTIMATE.name:
            self._on_estimate(msg)
            return
        if topic == topics.NAVIGATION.name:
            self.nav = nav_record(msg)
            for open_pass in self.passes.values():
                open_pass.calibration.on_nav(self.nav)
            return
        record = None
        if topic == topics.ATTITUDE_TELEMETRY.name:
            record, method = attitude_record(msg), "on_attitude"
        elif topic == topics.GIMBAL_TELEMETRY.name:
            record, method = gimbal_record(msg), "on_gimbal"
        elif topic == topics.AGC_X.name:
            record, method = agc_record(msg), "on_agc"
        elif topic == topics.STATUS.name:
            record, method = status_record(msg), "on_status"
        if record is None:
            return
        for open_pass in self.passes.values():
            open_pass.messages += 1
            getattr(open_pass.calibration, method)(record)

    def _on_estimate(self, msg: Any) -> None:
        number = int(msg.calibration_number)
        if number == 0:
            return
        if not msg.final and int(msg.samples_used) == 0 and number not in self.passes and \
                number not in {d.number for d in self.done}:
            prior_mean = _vector(msg.value)
            prior_cov = np.array(msg.covariance, dtype=float).reshape(11, 11)
            backlash = (float(msg.external_backlash_boom_rad), float(msg.external_backlash_dish_rad))
            calibration = CalibrationPass(self._plan(number, _stamp(msg.header)), prior_mean, prior_cov,
                                          self.settings, backlash)
            if self.nav is not None:
                calibration.on_nav(self.nav)
            self.passes[number] = _Open(calibration)
        elif msg.final and number in self.passes:
            # Samples stamped before the end may still follow in log time: the
            # pass closes at the end of the stream, cut at the end stamp.
            self.passes[number].recorded = msg
            self.passes[number].calibration.end(_stamp(msg.header))

    def _close(self, number: int) -> None:
        open_pass = self.passes.pop(number)
        result = open_pass.calibration.finish()
        rec = open_pass.recorded
        self.done.append(ReducedPass(
            number=number, result=result,
            recorded_mean=None if rec is None else _vector(rec.value),
            recorded_cov=None if rec is None else np.array(rec.covariance, dtype=float).reshape(11, 11),
            recorded_samples_used=None if rec is None else int(rec.samples_used),
            messages=open_pass.messages))

    def finish(self) -> list[ReducedPass]:
        """Close every pass (those cut short too, with what the bag holds)."""
        for number in list(self.passes):
            self._close(number)
        if not self.done:
            raise BagError("no calibration pass found: the bag holds no CalibrationEstimate that opens a pass "
                           f"on {topics.ESTIMATE.name}")
        return sorted(self.done, key=lambda d: self.world.schedule.numbers.index(d.number))


def reduce_messages(world: WorldConfig, settings: PassSettings,
                    messages: Iterable[tuple[str, Any]]) -> list[ReducedPass]:
    """Reduce every pass in ``messages`` (``(topic, decoded)`` in log-time order)."""
    reduction = BagReduction(world, settings)
    for topic, msg in messages:
        reduction.feed(topic, msg)
    return reduction.finish()
