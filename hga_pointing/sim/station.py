"""DSS-14 on the true signal: the one step function of the AGC emulation.

Each step takes the true state at one instant (attitude, antenna angles)
and the true spacecraft-Earth geometry of its 10-s bin (the station sees the
true signal, not the ground's navigation product), forms the true X- and S-band levels (Eqs. 1-2
and 6 with the hidden z, :class:`~hga_pointing.sim.world.TruthSignal`) with
the current pass's hidden z11 offset, and runs them through the receivers
(:class:`~hga_pointing.model.agc.AgcReceiver`: 5-s averages, lag and
overshoot, noise, scale factor, quantisation).  The receivers restart after
a gap in the truth stream (the clock jumped over the cruise), each restart
drawing its own noise stream.  An average that overlaps an injected
downlink outage (:mod:`hga_pointing.sim.downlink`) is numbered but not
delivered.  The ``dss14_agc`` node and the offline campaign both call
:meth:`Dss14Station.step`, once per truth sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from hga_pointing.errors import HgaError, MeasurementError
from hga_pointing.model.agc import AgcReceiver
from hga_pointing.records import AgcRecord, NavRecord
from hga_pointing.sim.lockstep import bin_start_due
from hga_pointing.sim.world import (
    NAVIGATION_PERIOD_S,
    Navigation,
    TruthSignal,
    WorldConfig,
    make_agc_receivers,
    true_z11_offset_dbm,
    z11_calibration_at,
)

GAP_FACTOR = 2.5
"""A truth gap longer than this many receiver steps restarts the receivers."""
STATION = "DSS-14"


@dataclass
class StationStep:
    """What one step produced: the finished 5-s samples, and the calibration whose
    z11 offset the signal carries from now on when it changed (``pass_changed``)."""

    samples: list[AgcRecord] = field(default_factory=list)
    pass_changed: bool = False
    calibration: int | None = None
    restarted: bool = False


class Dss14Station:
    """The station's X- and S-band receivers on the true signal."""

    def __init__(self, world: WorldConfig, truth: TruthSignal | None = None,
                 navigation: Navigation | None = None) -> None:
        self.world = world
        self.truth = truth or TruthSignal(world)
        self.navigation = navigation or Navigation(world)
        self.nav: NavRecord | None = None
        """The geometry of the current 10-s bin."""
        self.step_s = world.agc_config.step_s
        self.receivers: dict[str, AgcReceiver] | None = None
        self.restarts = -1
        self.last_t: float | None = None
        self.calibration: int | None = None
        self.z11_offset_dbm = 0.0
        self.sequence = {"X": 0, "S": 0}
        self.invalid = 0
        self.downlink = world.downlink
        self.lost_in_outage = 0
        """Averages not delivered because they overlap a downlink outage."""

    def step(self, t: float, attitude: tuple[float, float, float], antenna: tuple[float, float]) -> StationStep:
        """One truth sample at sim time ``t`` (its stamp): true attitude (pitch, yaw,
        roll) and antenna angles (boom, dish), rad.

        Raises:
            MeasurementError: the model cannot evaluate this truth (a NaN angle):
                no level this step, and the receivers restart at the next one.
        """
        out = StationStep()
        if self.nav is None or bin_start_due(t, self.nav.time_s, NAVIGATION_PERIOD_S):
            self.nav = self.navigation.record(t)
        nav = self.nav
        if self.receivers is None or self.last_t is None or t - self.last_t > GAP_FACTOR * self.step_s:
            self.restarts += 1
            self.receivers = make_agc_receivers(self.world, t, self.restarts)
            out.restarted = True
        self.last_t = t
        number = z11_calibration_at(self.world.schedule, t)
        if number != self.calibration:
            self.calibration = number
            self.z11_offset_dbm = true_z11_offset_dbm(self.world, number) if number is not None else 0.0
            out.pass_changed = True
        out.calibration = number
        try:
            levels = self.truth.levels_dbm(nav, self.z11_offset_dbm, attitude, antenna[0], antenna[1])
            for level in levels.values():
                if math.isnan(level) or level == math.inf:
                    raise MeasurementError(f"true level {level!r} dBm")
        except HgaError as exc:
            self.last_t = None
            raise MeasurementError(f"truth at t={t:.3f} s skipped: {exc}") from exc
        for band, receiver in self.receivers.items():
            sample = receiver.step(levels[band])
            if sample is None:
                continue
            self.sequence[band] += 1
            if not self.downlink.delivers(sample.time_s, receiver.config.averaging_s):
                self.lost_in_outage += 1
                continue
            if not sample.valid:
                self.invalid += 1
            out.samples.append(AgcRecord(sample.time_s, self.sequence[band], band, sample.signal_dbm,
                                         receiver.config.averaging_s, sample.quantisation_step_db,
                                         sample.valid, sample.reason))
        return out
