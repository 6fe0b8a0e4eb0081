"""The stair-step HGA pointing profile and its errors (memo Section V, Table 4, Fig. 12).

"The actuator command profile is a 'stairstep' approximation of a piecewise linear fit to the true Earth
pointing direction as a function of time in boom and dish coordinates" (Section V).  The two errors of
Fig. 12: the **profile approximation error** (true track vs the fit, :func:`fit_piecewise_linear`,
:func:`profile_approximation_error`) and the **command update error** (fit vs the stair step commanded,
:func:`stair_step_by_interval`, :func:`stair_step_by_step_size`, :func:`command_update_error`), both as
boresight angles (``pointing.boresight_in_n``; for small offsets sqrt((d_boom cos dish)^2 + d_dish^2)).
The memo's two strategies (Table 4, lines 4-5) are :data:`CRUISE_S_BAND` and
:data:`X_BAND_STATION_RISE` (:func:`cruise_profile`, :func:`station_pass_error`, :func:`strategy_report`).

Design notes: docs/design.md, "model/profile.py: the stair-step profile".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hga_pointing.constants import POSITION_MODE_RESOLUTION_RAD, SECONDS_PER_DAY
from hga_pointing.errors import ConfigError
from hga_pointing.model.earth_track import EarthTrack

FloatArray = NDArray[np.float64]


def boresight_in_n_array(boom_rad: ArrayLike, dish_rad: ArrayLike) -> FloatArray:
    """Vectorised ``pointing.boresight_in_n``: (n, 3) boresights in frame N.

    n = (sin D, -sin B cos D, cos B cos D), the closed form in ``pointing``'s
    module docstring (the tests check it against ``boresight_in_n``).
    """
    boom = np.asarray(boom_rad, dtype=float)
    dish = np.asarray(dish_rad, dtype=float)
    return np.stack(
        [np.sin(dish), -np.sin(boom) * np.cos(dish), np.cos(boom) * np.cos(dish)], axis=-1
    )


def boresight_angle_rad(
    boom_a_rad: ArrayLike, dish_a_rad: ArrayLike, boom_b_rad: ArrayLike, dish_b_rad: ArrayLike
) -> FloatArray:
    """Angle between the boresights of two (boom, dish) pairs, rad (atan2 form, exact near 0)."""
    first = boresight_in_n_array(boom_a_rad, dish_a_rad)
    second = boresight_in_n_array(boom_b_rad, dish_b_rad)
    cross = np.linalg.norm(np.cross(first, second), axis=-1)
    dot = np.sum(first * second, axis=-1)
    angle: FloatArray = np.arctan2(cross, dot)
    return angle


@dataclass(frozen=True)
class PiecewiseLinearProfile:
    """A continuous piecewise-linear boom/dish profile versus time (Fig. 12)."""

    knot_days: FloatArray
    boom_knots_rad: FloatArray
    dish_knots_rad: FloatArray

    @property
    def n_segments(self) -> int:
        """Number of line segments."""
        return int(self.knot_days.size - 1)

    def evaluate(self, days: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """(boom, dish) of the fit at ``days`` (linear between knots, held outside)."""
        day_arr = np.asarray(days, dtype=float)
        return (
            np.interp(day_arr, self.knot_days, self.boom_knots_rad),
            np.interp(day_arr, self.knot_days, self.dish_knots_rad),
        )


def _hat_basis(days: FloatArray, knot_days: FloatArray) -> FloatArray:
    """(n_days, n_knots) matrix of the piecewise-linear 'hat' functions."""
    identity = np.eye(knot_days.size)
    return np.stack([np.interp(days, knot_days, row) for row in identity], axis=1)


def knot_days_for(
    start_day: float, end_day: float, n_segments: int, fixed_knot_days: tuple[float, ...] = ()
) -> FloatArray:
    """Equally spaced knots, each fixed day (inside the span) moved onto its nearest interior knot.

    A fixed knot lets the fit bend exactly where the track does (the Venus
    flyby turns the spacecraft velocity, so the Earth track has a kink there).
    The number of segments never changes: a fixed day outside the span, or
    with no interior knot left to move, is ignored.

    Raises:
        ConfigError: if moving knots would put them out of order.
    """
    knots = np.linspace(start_day, end_day, n_segments + 1)
    taken: set[int] = set()
    for fixed in sorted(fixed_knot_days):
        free = [i for i in range(1, knots.size - 1) if i not in taken]
        if not (start_day < fixed < end_day) or not free:
            continue
        nearest = min(free, key=lambda i: abs(knots[i] - fixed))
        knots[nearest] = fixed
        taken.add(nearest)
    if np.any(np.diff(knots) <= 0.0):
        raise ConfigError(f"knot_days_for: fixed knots {fixed_knot_days} leave knots out of order")
    return knots


def fit_piecewise_linear(
    days: ArrayLike,
    boom_rad: ArrayLike,
    dish_rad: ArrayLike,
    n_segments: int,
    fixed_knot_days: tuple[float, ...] = (),
) -> PiecewiseLinearProfile:
    """Least-squares continuous piecewise-linear fit (Section V, Fig. 12).

    Knots are equally spaced over ``days`` (see :func:`knot_days_for` for
    ``fixed_knot_days``); the knot values minimise the squared boom and dish
    residuals over the samples.

    Args:
        days: sample times of the true track (n,), increasing, spanning the fit.
        boom_rad, dish_rad: true track (continuous over ``days``: one solution).
        n_segments: number of line segments, >= 1.
        fixed_knot_days: days that must be knots (e.g. the Venus flyby).

    Raises:
        ConfigError: ``n_segments`` < 1, or fewer samples than knots.
    """
    day_arr = np.asarray(days, dtype=float)
    if n_segments < 1:
        raise ConfigError(f"fit_piecewise_linear: n_segments must be >= 1, got {n_segments}")
    if day_arr.size < n_segments + 1:
        raise ConfigError(
            f"fit_piecewise_linear: {day_arr.size} samples cannot fit {n_segments} segments"
        )
    knots = knot_days_for(float(day_arr[0]), float(day_arr[-1]), n_segments, fixed_knot_days)
    basis = _hat_basis(day_arr, knots)
    targets = np.stack([np.asarray(boom_rad, dtype=float), np.asarray(dish_rad, dtype=float)], axis=1)
    coefficients, *_ = np.linalg.lstsq(basis, targets, rcond=None)
    return PiecewiseLinearProfile(knots, coefficients[:, 0].copy(), coefficients[:, 1].copy())


@dataclass(frozen=True)
class StairStepCommands:
    """Held boom/dish commands: ``boom_rad[k]`` from ``command_days[k]`` to the next."""

    command_days: FloatArray
    boom_rad: FloatArray
    dish_rad: FloatArray

    def evaluate(self, days: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """The command in force at ``days`` (the first command before its start)."""
        index = np.searchsorted(self.command_days, np.asarray(days, dtype=float), side="right") - 1
        index = np.clip(index, 0, self.command_days.size - 1)
        return self.boom_rad[index], self.dish_rad[index]

    def max_step_rad(self) -> tuple[float, float]:
        """Largest commanded step (boom, dish) between consecutive commands."""
        if self.command_days.size < 2:
            return 0.0, 0.0
        return float(np.max(np.abs(np.diff(self.boom_rad)))), float(np.max(np.abs(np.diff(self.dish_rad))))


def quantise(angle_rad: ArrayLike, resolution_rad: float) -> FloatArray:
    """Round to the nearest multiple of ``resolution_rad`` (0: unchanged)."""
    angle = np.asarray(angle_rad, dtype=float)
    if resolution_rad == 0.0:
        return angle.copy()
    return np.round(angle / resolution_rad) * resolution_rad


def _check_resolution(resolution_rad: float) -> None:
    if not (np.isfinite(resolution_rad) and resolution_rad >= 0.0):
        raise ConfigError(f"resolution_rad must be finite and >= 0, got {resolution_rad!r}")


def stair_step_by_interval(
    profile: PiecewiseLinearProfile,
    start_day: float,
    end_day: float,
    update_interval_s: float,
    resolution_rad: float = POSITION_MODE_RESOLUTION_RAD,
) -> StairStepCommands:
    """Commands every ``update_interval_s``, each the fit at its interval's centre (Fig. 12).

    Raises:
        ConfigError: non-positive interval, end before start, bad resolution.
    """
    if not (np.isfinite(update_interval_s) and update_interval_s > 0.0):
        raise ConfigError(f"update_interval_s must be > 0, got {update_interval_s!r}")
    if not end_day > start_day:
        raise ConfigError(f"end_day ({end_day}) must be after start_day ({start_day})")
    _check_resolution(resolution_rad)
    interval_day = update_interval_s / SECONDS_PER_DAY
    count = int(np.ceil((end_day - start_day) / interval_day - 1.0e-9))
    command_days = start_day + interval_day * np.arange(count, dtype=np.float64)
    centre_days = np.minimum(command_days + 0.5 * interval_day, end_day)
    boom, dish = profile.evaluate(centre_days)
    return StairStepCommands(command_days, quantise(boom, resolution_rad), quantise(dish, resolution_rad))


def stair_step_by_step_size(
    profile: PiecewiseLinearProfile,
    days: ArrayLike,
    step_rad: float,
    resolution_rad: float = POSITION_MODE_RESOLUTION_RAD,
) -> StairStepCommands:
    """Each axis steps by ``step_rad`` whenever the fit has moved that far.

    The stair is the fit rounded to a grid of ``step_rad`` (so a ramp is
    followed within +-step/2), sampled at ``days``; a command is recorded
    where either axis changes.

    Raises:
        ConfigError: ``step_rad`` below the resolution or not a whole multiple of it.
    """
    _check_resolution(resolution_rad)
    if not (np.isfinite(step_rad) and step_rad > 0.0 and step_rad >= resolution_rad):
        raise ConfigError(f"step_rad must be >= resolution_rad ({resolution_rad}), got {step_rad!r}")
    if resolution_rad > 0.0:
        ratio = step_rad / resolution_rad
        if abs(ratio - round(ratio)) > 1.0e-9:
            raise ConfigError(f"step_rad {step_rad!r} is not a whole multiple of resolution_rad")
    day_arr = np.asarray(days, dtype=float)
    boom, dish = profile.evaluate(day_arr)
    boom_cmd = quantise(boom, step_rad)
    dish_cmd = quantise(dish, step_rad)
    change = np.ones(day_arr.size, dtype=bool)
    change[1:] = (np.diff(boom_cmd) != 0.0) | (np.diff(dish_cmd) != 0.0)
    return StairStepCommands(day_arr[change], boom_cmd[change], dish_cmd[change])


@dataclass(frozen=True)
class PointingErrorSummary:
    """Largest error over a time span: boresight angle and per-axis, rad."""

    max_boresight_rad: float
    max_boom_rad: float
    max_dish_rad: float
    day_of_max: float

    @property
    def max_boresight_deg(self) -> float:
        """The boresight error in degrees (the memo's unit, Table 4)."""
        return float(np.degrees(self.max_boresight_rad))


def _summary(days: FloatArray, boom_a: FloatArray, dish_a: FloatArray,
             boom_b: FloatArray, dish_b: FloatArray) -> PointingErrorSummary:
    angle = boresight_angle_rad(boom_a, dish_a, boom_b, dish_b)
    worst = int(np.argmax(angle))
    return PointingErrorSummary(
        max_boresight_rad=float(angle[worst]),
        max_boom_rad=float(np.max(np.abs(boom_a - boom_b))),
        max_dish_rad=float(np.max(np.abs(dish_a - dish_b))),
        day_of_max=float(days[worst]),
    )


def profile_approximation_error(
    days: ArrayLike, boom_true_rad: ArrayLike, dish_true_rad: ArrayLike, profile: PiecewiseLinearProfile
) -> PointingErrorSummary:
    """True Earth track vs piecewise-linear fit, max over ``days`` (Table 4, Fig. 12)."""
    day_arr = np.asarray(days, dtype=float)
    boom_fit, dish_fit = profile.evaluate(day_arr)
    return _summary(day_arr, np.asarray(boom_true_rad, dtype=float), np.asarray(dish_true_rad, dtype=float),
                    boom_fit, dish_fit)


def command_update_error(
    days: ArrayLike, profile: PiecewiseLinearProfile, commands: StairStepCommands
) -> PointingErrorSummary:
    """Piecewise-linear fit vs stair-step commands, max over ``days`` (Table 4, Fig. 12)."""
    day_arr = np.asarray(days, dtype=float)
    boom_fit, dish_fit = profile.evaluate(day_arr)
    boom_cmd, dish_cmd = commands.evaluate(day_arr)
    return _summary(day_arr, boom_fit, dish_fit, boom_cmd, dish_cmd)


# --- The memo's two strategies ------------------------------------------------


@dataclass(frozen=True)
class CruiseStrategy:
    """S-band cruise profile: few segments per solution phase, large updates.

    Attributes:
        primary_segments: line segments before the flip-flop (primary pair).
        secondary_segments: line segments from the flip-flop on (secondary pair).
        update_interval_s: time between stair-step commands.
        resolution_rad: command quantisation (Position mode; 0 turns it off).
    """

    primary_segments: int
    secondary_segments: int
    update_interval_s: float
    resolution_rad: float = POSITION_MODE_RESOLUTION_RAD


@dataclass(frozen=True)
class StationPassStrategy:
    """X-band: re-optimised at DSN station rise and updated during the pass.

    Attributes:
        pass_duration_s: DSS-14 view period (an assumption: the memo gives none).
        updates_per_pass: updates after the rise command ("once or twice").
        resolution_rad: command quantisation (Position mode; 0 turns it off).
    """

    pass_duration_s: float
    updates_per_pass: int
    resolution_rad: float = POSITION_MODE_RESOLUTION_RAD


CRUISE_S_BAND = CruiseStrategy(
    primary_segments=5, secondary_segments=3, update_interval_s=0.4 * SECONDS_PER_DAY
)
"""Section V cruise profile: 5 + 3 segments (a knot at the Venus flyby), a command
every 9.6 h in Position mode.  Tuned to the memo's ~0.9 deg approximation error and
its 0.87 / 0.37 deg largest boom / dish steps (0.47 deg update error)."""
X_BAND_STATION_RISE = StationPassStrategy(pass_duration_s=8.0 * 3600.0, updates_per_pass=2)
"""Section V X-band: optimised at station rise, updated twice in an 8 h pass (the pass
length is this project's assumption), tuned to the memo's 0.12 deg combined error."""


@dataclass(frozen=True)
class CruiseProfileResult:
    """The cruise profile of one solution phase and its two errors."""

    profile: PiecewiseLinearProfile
    commands: StairStepCommands
    approximation: PointingErrorSummary
    update: PointingErrorSummary


def half_step_error_rad(commands: StairStepCommands) -> float:
    """The memo's accounting of the update error: RSS of half the largest steps.

    "The commanded step size ... ranged as large as 0.87 in boom and 0.37 deg
    in dish. This contributed 0.47 deg error" (Section V): sqrt(0.435^2 +
    0.185^2) = 0.47.
    """
    boom_step, dish_step = commands.max_step_rad()
    return float(np.hypot(0.5 * boom_step, 0.5 * dish_step))


def _phases(track: EarthTrack) -> list[NDArray[np.bool_]]:
    secondary = track.commanded_is_secondary
    return [mask for mask in (~secondary, secondary) if np.count_nonzero(mask) >= 2]


def cruise_profile(
    track: EarthTrack,
    strategy: CruiseStrategy = CRUISE_S_BAND,
    fixed_knot_days: tuple[float, ...] = (),
) -> list[CruiseProfileResult]:
    """Fit and stair-step the commanded track, one result per solution phase (Section V).

    Args:
        track: a densely sampled Earth track (the fit uses its samples).
        strategy: segments per phase, update interval, quantisation.
        fixed_knot_days: days that must be knots (the Venus flyby).
    """
    segments = (strategy.primary_segments, strategy.secondary_segments)
    results = []
    for mask in _phases(track):
        days = track.days[mask]
        n_segments = segments[1] if bool(track.commanded_is_secondary[mask][0]) else segments[0]
        boom = np.unwrap(track.commanded_boom_rad[mask])
        dish = track.commanded_dish_rad[mask]
        profile = fit_piecewise_linear(days, boom, dish, n_segments, fixed_knot_days)
        commands = stair_step_by_interval(
            profile, float(days[0]), float(days[-1]), strategy.update_interval_s, strategy.resolution_rad
        )
        results.append(
            CruiseProfileResult(
                profile=profile,
                commands=commands,
                approximation=profile_approximation_error(days, boom, dish, profile),
                update=command_update_error(days, profile, commands),
            )
        )
    return results


def station_pass_error(
    track: EarthTrack, pass_start_day: float, strategy: StationPassStrategy = X_BAND_STATION_RISE
) -> PointingErrorSummary:
    """Combined profile + update error over one DSN pass (Section V, X-band).

    At station rise the pointing is re-optimised from the true track: the
    pass is split into ``updates_per_pass + 1`` equal holds, each commanded at
    the true track's value at its centre (quantised).  The error is the true
    track vs the held command over the pass, using the track's samples.

    Raises:
        ConfigError: bad strategy values, or a pass that spans the flip-flop
            or has fewer than two track samples.
    """
    if strategy.updates_per_pass < 0 or not strategy.pass_duration_s > 0.0:
        raise ConfigError(f"StationPassStrategy: bad values {strategy!r}")
    _check_resolution(strategy.resolution_rad)
    pass_days = strategy.pass_duration_s / SECONDS_PER_DAY
    end_day = pass_start_day + pass_days
    mask = (track.days >= pass_start_day) & (track.days <= end_day)
    if np.count_nonzero(mask) < 2:
        raise ConfigError(f"station_pass_error: fewer than 2 track samples in pass at day {pass_start_day}")
    if pass_start_day < track.flip_flop_day < end_day:
        raise ConfigError(f"station_pass_error: pass at day {pass_start_day} spans the flip-flop")
    days = track.days[mask]
    boom = np.unwrap(track.commanded_boom_rad[mask])
    dish = track.commanded_dish_rad[mask]
    holds = strategy.updates_per_pass + 1
    command_days = pass_start_day + pass_days * np.arange(holds) / holds
    centres = command_days + 0.5 * pass_days / holds
    commands = StairStepCommands(
        command_days,
        quantise(np.interp(centres, days, boom), strategy.resolution_rad),
        quantise(np.interp(centres, days, dish), strategy.resolution_rad),
    )
    boom_cmd, dish_cmd = commands.evaluate(days)
    return _summary(days, boom, dish, boom_cmd, dish_cmd)


def station_pass_worst(
    track: EarthTrack, strategy: StationPassStrategy = X_BAND_STATION_RISE, pass_spacing_days: float = 1.0
) -> PointingErrorSummary:
    """Worst :func:`station_pass_error` over daily passes through the track (skipping the flip-flop)."""
    pass_days = strategy.pass_duration_s / SECONDS_PER_DAY
    starts = np.arange(track.days[0], track.days[-1] - pass_days, pass_spacing_days)
    starts = starts[~((starts < track.flip_flop_day) & (starts + pass_days > track.flip_flop_day))]
    if starts.size == 0:
        raise ConfigError(f"station_pass_worst: the track is shorter than one pass ({pass_days:.3f} days)")
    summaries = [station_pass_error(track, float(start), strategy) for start in starts]
    return max(summaries, key=lambda summary: summary.max_boresight_rad)


@dataclass(frozen=True)
class StrategyReport:
    """The numbers of both strategies over the mission, degrees (for Table 4 comparison).

    Attributes:
        cruise_approximation_deg: worst profile approximation error, per phase.
        cruise_update_deg: worst measured command update error, per phase.
        cruise_half_step_deg: the memo's accounting (half the largest steps), per phase.
        cruise_max_step_deg: largest (boom, dish) step, per phase.
        x_band_combined_deg: worst combined error over daily station passes.
    """

    cruise_approximation_deg: tuple[float, ...]
    cruise_update_deg: tuple[float, ...]
    cruise_half_step_deg: tuple[float, ...]
    cruise_max_step_deg: tuple[tuple[float, float], ...]
    x_band_combined_deg: float


def strategy_report(
    track: EarthTrack,
    cruise: CruiseStrategy = CRUISE_S_BAND,
    x_band: StationPassStrategy = X_BAND_STATION_RISE,
    fixed_knot_days: tuple[float, ...] = (),
) -> StrategyReport:
    """Run both strategies on a dense track and return their worst errors in degrees."""
    to_deg = 180.0 / np.pi
    phases = cruise_profile(track, cruise, fixed_knot_days)
    worst_pass = station_pass_worst(track, x_band)
    return StrategyReport(
        cruise_approximation_deg=tuple(p.approximation.max_boresight_rad * to_deg for p in phases),
        cruise_update_deg=tuple(p.update.max_boresight_rad * to_deg for p in phases),
        cruise_half_step_deg=tuple(half_step_error_rad(p.commands) * to_deg for p in phases),
        cruise_max_step_deg=tuple(
            (p.commands.max_step_rad()[0] * to_deg, p.commands.max_step_rad()[1] * to_deg) for p in phases
        ),
        x_band_combined_deg=worst_pass.max_boresight_rad * to_deg,
    )
