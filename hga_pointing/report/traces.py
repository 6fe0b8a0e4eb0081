"""One calibration pass as time series, for Figs. 7 and 8: from a pass bag, or simulated.

A :class:`PassTrace` holds the X-band AGC samples with the ground's transient
decisions (memo Section IV, Fig. 8: "signal strength data immediately before
and after a transient was removed") and the gimbal telemetry with, where
known, the true antenna angle (Fig. 7: the backlash hysteresis, telemetry
versus truth).

- :func:`trace_from_bag` reads ``/ground/agc/x_band``,
  ``/spacecraft/aps/telemetry`` and ``/truth/aps`` of a pass bag; the slew
  windows come from the telemetry's ``moving`` flags, as the ground sees them.
- :func:`simulate_pass` flies a calibration's pattern on the emulator models
  (APS with both backlash stages, attitude limit cycle, DSS-14 AGC) at the
  calibration's geometry, for a source without bags.

Both apply :func:`hga_pointing.sequencing.transients.reject_transients` with
the configured settings, so the marked windows are the ground's rule.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hga_pointing import topics
from hga_pointing.bag.reader import BagReader
from hga_pointing.config.schedule import Pattern, half_size_on_grid
from hga_pointing.errors import CommandError, HgaError
from hga_pointing.model.error_model import PARAMETER_NAMES, from_table_units
from hga_pointing.model.pointing import Solution
from hga_pointing.records import stamp_s
from hga_pointing.sequencing.legs import build_pattern, expected_direction
from hga_pointing.sequencing.transients import SlewWindow, reject_transients
from hga_pointing.sim.world import (
    Navigation,
    TruthSignal,
    WorldConfig,
    make_agc_receivers,
    make_aps,
    make_attitude,
    true_z11_offset_dbm,
)

FloatArray = NDArray[np.float64]
SIM_STEP_S = 1.0
"""Step of the simulated pass (the graph's telemetry period)."""


@dataclass
class PassTrace:
    """A calibration pass as time series (times in s from launch, angles in rad).

    Attributes:
        label: what the trace is ("calibration 5 (bag ...)").
        simulated: True when flown on the models rather than read from a bag.
        agc_time_s, agc_dbm: X-band samples (end of each 5-s window).
        agc_reasons: "" where accepted, else why rejected (receiver or transient rule).
        slew_windows: (start, stop) of every slew seen in the telemetry.
        gimbal_time_s, pot_boom_rad, pot_dish_rad: telemetered angles.
        antenna_boom_rad, antenna_dish_rad: true antenna angles (empty if unknown).
        gimbal_moving: telemetered ``moving`` flag (either axis) per gimbal sample.
        centre_boom_rad, centre_dish_rad: the pattern centre (pot frame), NaN if unknown.
    """

    label: str
    simulated: bool
    agc_time_s: FloatArray
    agc_dbm: FloatArray
    agc_reasons: tuple[str, ...]
    slew_windows: list[SlewWindow]
    gimbal_time_s: FloatArray
    pot_boom_rad: FloatArray
    pot_dish_rad: FloatArray
    antenna_boom_rad: FloatArray = field(default_factory=lambda: np.zeros(0))
    antenna_dish_rad: FloatArray = field(default_factory=lambda: np.zeros(0))
    gimbal_moving: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    centre_boom_rad: float = float("nan")
    centre_dish_rad: float = float("nan")

    @property
    def agc_valid(self) -> NDArray[np.bool_]:
        """Accepted samples."""
        return np.array([not r for r in self.agc_reasons], dtype=bool)


def slew_windows_from_moving(times_s: FloatArray, moving: NDArray[np.bool_]) -> list[SlewWindow]:
    """(start, stop) of each run of ``moving``: from the last still sample to the first still one."""
    windows: list[SlewWindow] = []
    start: float | None = None
    last_still: float | None = None
    for t, mov in zip(times_s, moving, strict=True):
        if mov and start is None:
            start = last_still if last_still is not None else float(t)
        elif not mov:
            if start is not None:
                windows.append((start, float(t)))
                start = None
            last_still = float(t)
    if start is not None:
        windows.append((start, float(times_s[-1])))
    return windows


GAP_S = 120.0
"""A pause longer than this between AGC samples splits a bag's trace (a clock jump)."""


def longest_run(times_s: list[float], gap_s: float = GAP_S) -> tuple[float, float]:
    """(first, last) time of the longest run of ascending ``times_s`` without a gap above ``gap_s``.

    A pass bag opens when the calibration is announced, possibly before the
    clock jumps to its window; the pattern is the long run.
    """
    best = (times_s[0], times_s[0])
    start = times_s[0]
    for before, after in zip(times_s, times_s[1:], strict=False):
        if after - before > gap_s:
            start = after
        if after - start > best[1] - best[0]:
            best = (start, after)
    return best


def _rejected_reasons(world: WorldConfig, times: FloatArray, values: FloatArray, windows: list[SlewWindow],
                      valid: list[bool], reasons: list[str]) -> tuple[str, ...]:
    if times.size == 0:
        return ()
    result = reject_transients(times, values, windows, world.transient_config, valid, reasons)
    return result.reasons


def trace_from_bag(world: WorldConfig, bag_dir: Path | str, label: str | None = None) -> PassTrace:
    """The AGC and gimbal series of one pass bag (unclosed bags are read up to their damage).

    Raises:
        HgaError: the bag holds no X-band AGC samples.
    """
    reader = BagReader(bag_dir, allow_unclosed=True)
    agc: list[tuple[float, float, bool, str]] = []
    gimbal: list[tuple[float, float, float, bool]] = []
    truth: list[tuple[float, float, float]] = []
    wanted = [topics.AGC_X.name, topics.GIMBAL_TELEMETRY.name, topics.GIMBAL_TRUTH.name]
    for message in reader.messages(wanted):
        msg = reader.decode(message)
        t = stamp_s(msg.header)
        if message.topic == topics.AGC_X.name:
            agc.append((t, float(msg.signal_dbm), bool(msg.valid), str(msg.invalid_reason)))
        elif message.topic == topics.GIMBAL_TELEMETRY.name:
            gimbal.append((t, float(msg.boom.angle_rad), float(msg.dish.angle_rad),
                           bool(msg.boom.moving or msg.dish.moving)))
        else:
            truth.append((t, float(msg.boom.antenna_rad), float(msg.dish.antenna_rad)))
    if not agc:
        raise HgaError(f"report: bag {bag_dir} has no {topics.AGC_X.name} samples to plot (Fig. 8)")
    agc.sort()
    first, last = longest_run([a[0] for a in agc])
    agc = [a for a in agc if first <= a[0] <= last]
    gimbal = sorted(g for g in gimbal if first - GAP_S <= g[0] <= last)
    truth = [x for x in truth if first - GAP_S <= x[0] <= last]
    g_t = np.array([g[0] for g in gimbal])
    windows = slew_windows_from_moving(g_t, np.array([g[3] for g in gimbal], dtype=bool)) if gimbal else []
    times = np.array([a[0] for a in agc])
    values = np.array([a[1] for a in agc])
    reasons = _rejected_reasons(world, times, values, windows, [a[2] for a in agc], [a[3] for a in agc])
    trace = PassTrace(label or f"bag {Path(bag_dir).name}", False, times, values, reasons, windows, g_t,
                      np.array([g[1] for g in gimbal]), np.array([g[2] for g in gimbal]),
                      gimbal_moving=np.array([g[3] for g in gimbal], dtype=bool))
    if truth and gimbal:
        truth.sort()
        tt = np.array([x[0] for x in truth])
        trace.antenna_boom_rad = np.interp(g_t, tt, [x[1] for x in truth])
        trace.antenna_dish_rad = np.interp(g_t, tt, [x[2] for x in truth])
    return trace


def simulate_pass(world: WorldConfig, calibration: dict[str, Any], navigation: Navigation | None = None,
                  use_estimate: bool = False) -> PassTrace:
    """Fly one calibration's pattern on the emulator models (memo Section IV).

    The pattern is centred on the nominal Earth direction of the
    calibration's solution at its start time (or on the compensated one
    from the calibration's own estimate with ``use_estimate``), the APS
    starts there with seeded backlash states, and the commands are issued
    at their slot times; a refused command is skipped.

    Args:
        world: configuration and truth.
        calibration: one campaign JSON calibration record (``number``,
            ``solution``, ``pattern``, ``start_time_s``; ``estimate`` if used).
            The full pattern is flown (a campaign run with shortened
            patterns records only their name).
        navigation: reuse a navigation (trajectory) object.
        use_estimate: centre the pattern on the compensated direction.
    """
    navigation = navigation or Navigation(world)
    t0 = float(calibration["start_time_s"])
    nav = navigation.record(t0)
    solution = Solution(calibration["solution"])
    estimate = None
    if use_estimate:
        estimate = from_table_units(np.array([calibration["estimate"][n] for n in PARAMETER_NAMES]))
    boom_e, dish_e, _ = expected_direction(world.mounting, nav, solution, estimate)
    half_size_deg = calibration.get("half_size_deg")
    pattern = build_pattern(calibration["pattern"], boom_e, dish_e,
                            half_size_rad=None if half_size_deg is None
                            else half_size_on_grid(Pattern(calibration["pattern"]), float(half_size_deg)))
    z = world.truth.z_si
    # Start with the true shaft where the pots read the expected direction.
    aps = make_aps(world, boom_e + float(z[6]), dish_e + float(z[8]), t0)
    attitude = make_attitude(world, t0)
    receivers = make_agc_receivers(world, t0, int(calibration["number"]))
    receiver = receivers["X"]
    truth_signal = TruthSignal(world)
    offset = true_z11_offset_dbm(world, int(calibration["number"]))
    commands = list(pattern.timed_commands(t0))
    end = t0 + pattern.duration_s
    agc_t: list[float] = []
    agc_v: list[float] = []
    agc_ok: list[bool] = []
    agc_why: list[str] = []
    g_t: list[float] = []
    pots: list[tuple[float, float]] = []
    ants: list[tuple[float, float]] = []
    moving: list[bool] = []
    t = t0
    while t <= end:
        while commands and commands[0].time_s <= t:
            try:
                aps.command(commands.pop(0).command)
            except CommandError:
                pass
        aps.advance_to(t)
        attitude.advance_to(t)
        if t - nav.time_s >= 10.0:
            nav = navigation.record(t)
        att = attitude.true_attitude(nav.beta_s_rad)
        boom_a, dish_a = aps.antenna_angles_rad()
        level = truth_signal.levels_dbm(nav, offset, (att.pitch_rad, att.yaw_rad, att.roll_rad), boom_a, dish_a)
        sample = receiver.step(level["X"])
        if sample is not None:
            agc_t.append(sample.time_s)
            agc_v.append(sample.signal_dbm)
            agc_ok.append(sample.valid)
            agc_why.append(sample.reason)
        g_t.append(t)
        pots.append(aps.pot_angles_rad())
        ants.append((boom_a, dish_a))
        moving.append(aps.moving)
        t += SIM_STEP_S
    times = np.array(g_t)
    moving_flags = np.array(moving, dtype=bool)
    windows = slew_windows_from_moving(times, moving_flags)
    agc_times = np.array(agc_t)
    agc_values = np.array(agc_v)
    reasons = _rejected_reasons(world, agc_times, agc_values, windows, agc_ok, agc_why)
    pot = np.array(pots)
    ant = np.array(ants)
    return PassTrace(
        f"calibration {calibration['number']} (simulated on the models, day {calibration['day']:g}, "
        f"{calibration['pattern']})", True, agc_times, agc_values, reasons, windows, times,
        pot[:, 0], pot[:, 1], ant[:, 0], ant[:, 1], moving_flags, pattern.centre_boom_rad, pattern.centre_dish_rad,
    )
