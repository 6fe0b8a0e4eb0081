"""APS actuator emulation: boom and dish drive chains with backlash (memo Sections II, IV, V).

Each axis (:class:`ApsAxis`; both in :class:`Aps`) is a chain (Section II "APS", Fig. 2; Section V
"Backlash"): motor --[internal backlash 0.16 deg]--> output shaft --[structural backlash: boom 0.25 deg,
dish 0.10 deg]--> antenna, each stage a play operator (:func:`play_output`), with coarse and fine
potentiometers on the shaft (:func:`combine_pots`).  ``"cw"`` **increases** the shaft angle
(:data:`DIRECTION_SIGN`, as in ``hga_msgs/Slew.action``); Position Mode targets are shaft angles as the
pots see them (telemetry frame), on the 0.125 deg grid; Incremental Mode is open loop, so a reversal
loses the internal gap (the memo's extra steps, Fig. 5).  A refused command raises
:class:`~hga_pointing.errors.CommandError` ("<axis>: <reason>", e.g. ``"busy"``) and changes **no** state.
Time moves only by :meth:`ApsAxis.advance` / :meth:`ApsAxis.advance_to` (sim time).
One model in about 730 lines: :class:`ApsAxis`, one axis's state machine (two modes,
slews, both backlash stages, the pots), is half of it, and its parts do not stand alone.

Design notes: docs/design.md, "model/actuator.py: drive chains and command policy".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hga_pointing.constants import (
    ACTUATOR_BACKLASH_RAD,
    BOOM_MAX_RAD,
    BOOM_MIN_RAD,
    COARSE_POT_RESOLUTION_RAD,
    DEG,
    DISH_MAX_RAD,
    DISH_MIN_RAD,
    FINE_POT_RESOLUTION_RAD,
    INCREMENTAL_MAX_STEPS,
    INCREMENTAL_STEP_RAD,
    POSITION_MODE_RESOLUTION_RAD,
    SLEW_RATE_HIGH_RAD_PER_S,
    SLEW_RATE_LOW_RAD_PER_S,
    STRUCTURAL_BACKLASH_BOOM_RAD,
    STRUCTURAL_BACKLASH_DISH_RAD,
)
from hga_pointing.errors import CommandError, ConfigError, HgaError

AXES: tuple[str, ...] = ("boom", "dish")
"""The two APS actuators."""
MODES: tuple[str, ...] = ("position", "incremental")
"""Position Mode and Incremental Mode (Section II)."""
DIRECTION_SIGN: dict[str, int] = {"cw": 1, "ccw": -1}
"""cw increases the shaft angle, ccw decreases it."""
SLEW_RATES_RAD_PER_S: tuple[float, ...] = (SLEW_RATE_LOW_RAD_PER_S, SLEW_RATE_HIGH_RAD_PER_S)
"""The only two slew rates (Section II)."""

RANGE_RAD: dict[str, tuple[float, float]] = {
    "boom": (BOOM_MIN_RAD, BOOM_MAX_RAD),
    "dish": (DISH_MIN_RAD, DISH_MAX_RAD),
}
"""Output-shaft range per axis (Section II, Fig. 3)."""
STRUCTURAL_BACKLASH_RAD: dict[str, float] = {
    "boom": STRUCTURAL_BACKLASH_BOOM_RAD,
    "dish": STRUCTURAL_BACKLASH_DISH_RAD,
}
"""Actuator-external (structural) backlash per axis found in flight (Section V)."""

FINE_POT_SPAN_COUNTS = 250
"""The fine pot wraps every 250 counts of 0.04 deg = 10 deg (a choice: the memo
gives no span).  The coarse pot's +-1 deg error is well inside half a span, so
the combined angle is unambiguous."""
FINE_POT_SPAN_RAD = FINE_POT_SPAN_COUNTS * FINE_POT_RESOLUTION_RAD
"""Fine pot span, 10 deg."""

_RATE_RTOL = 1.0e-9
"""Relative tolerance when matching a requested slew rate to one of the two."""
_SIDE_TOL_RAD = 1.0e-12
"""Backlash offset within this of a gap edge counts as 'engaged'."""


def play_output(previous_output_rad: float, input_rad: float, gap_rad: float) -> float:
    """Play (backlash) operator: the new output for a new input.

    The output stays put while the input moves inside the gap and is dragged
    along once the gap is taken up, i.e. it is kept inside
    ``[input - gap/2, input + gap/2]``.  For monotone input between two
    evaluations this is exact, whatever the step size.

    Args:
        previous_output_rad: output before the input moved.
        input_rad: new input position.
        gap_rad: total free play (>= 0).

    Returns:
        The new output position.
    """
    half_gap = 0.5 * gap_rad
    return min(max(previous_output_rad, input_rad - half_gap), input_rad + half_gap)


def engaged_side(offset_rad: float, gap_rad: float) -> int:
    """Which side of a play element is engaged, from ``offset = output - input``.

    Returns:
        +1 if the gap was last taken up by positive (cw) motion (the output
        lags at ``-gap/2``), -1 if by negative motion (``+gap/2``), 0 if the
        output floats inside the gap.
    """
    half_gap = 0.5 * gap_rad
    if offset_rad <= -half_gap + _SIDE_TOL_RAD:
        return 1
    if offset_rad >= half_gap - _SIDE_TOL_RAD:
        return -1
    return 0


@dataclass
class PlayOperator:
    """A stateful play element (one backlash stage).

    Attributes:
        gap_rad: total free play.
        output_rad: current output position.
    """

    gap_rad: float
    output_rad: float

    def update(self, input_rad: float) -> float:
        """Move the input to ``input_rad``; return the new output."""
        self.output_rad = play_output(self.output_rad, input_rad, self.gap_rad)
        return self.output_rad


TIE_TOLERANCE_QUANTA = 1.0e-9
"""A value within this many quanta above or below a half quantum is a tie, and a tie rounds up.

The Position Mode grid (0.125 deg) and the fine pot (0.04 deg) are
commensurate: one target in eight (those ending in .5 deg) puts the pot
reading exactly on a fine-pot transition, and the initial box's 0.04 deg
Incremental steps and the 0.16 deg internal backlash keep it there.  The
same angle reached from the two sides (``motor -+ gap/2``) then differs by a
few 1e-14 quanta of floating-point residue, and without this tolerance that
residue, i.e. the approach side, decided the reading: a +-0.02 deg pot error
flipping with the side, which the pass sees as a 0.04 deg error of the
backlash gap and puts into z11 (about 5 sigma at calibration 2 in one
Monte Carlo draw in three)."""


def nearest_count(value: float, step: float) -> int:
    """The nearest whole number of ``step`` in ``value``; a tie (within
    :data:`TIE_TOLERANCE_QUANTA`) rounds up, however the value was computed."""
    return math.floor(value / step + 0.5 + TIE_TOLERANCE_QUANTA)


def quantise(value: float, step: float) -> float:
    """Round to the nearest multiple of ``step`` (ties up, see :func:`nearest_count`)."""
    return nearest_count(value, step) * step


@dataclass(frozen=True)
class ApsCommand:
    """One APS command for one actuator (Section II).

    Attributes:
        axis: ``"boom"`` or ``"dish"``.
        mode: ``"position"`` or ``"incremental"``.
        rate_rad_per_s: slew rate, one of :data:`SLEW_RATES_RAD_PER_S`.
        target_rad: Position Mode target, shaft angle as telemetered (pot frame).
        steps: Incremental Mode step count, 1..1023.
        direction: Incremental Mode direction, ``"cw"`` (+) or ``"ccw"`` (-).
    """

    axis: str
    mode: str
    rate_rad_per_s: float = SLEW_RATE_LOW_RAD_PER_S
    target_rad: float | None = None
    steps: int | None = None
    direction: str | None = None

    @classmethod
    def position(cls, axis: str, target_rad: float, rate_rad_per_s: float = SLEW_RATE_LOW_RAD_PER_S) -> ApsCommand:
        """A Position Mode command to ``target_rad`` (pot frame)."""
        return cls(axis=axis, mode="position", rate_rad_per_s=rate_rad_per_s, target_rad=target_rad)

    @classmethod
    def incremental(
        cls, axis: str, steps: int, direction: str, rate_rad_per_s: float = SLEW_RATE_LOW_RAD_PER_S
    ) -> ApsCommand:
        """An Incremental Mode command of ``steps`` x 0.04 deg in ``direction``."""
        return cls(axis=axis, mode="incremental", rate_rad_per_s=rate_rad_per_s, steps=steps, direction=direction)

    @property
    def mnemonic(self) -> str:
        """The memo's notation: ``"CWI 18"``, ``"CCWI 22"``, or ``"POS 123.250"`` (deg)."""
        if self.mode == "incremental":
            return f"{str(self.direction).upper()}I {self.steps}"
        target_deg = float("nan") if self.target_rad is None else self.target_rad / DEG
        return f"POS {target_deg:.3f}"


@dataclass(frozen=True)
class BacklashState:
    """Truth of both backlash stages of one axis.

    Attributes:
        internal_offset_rad: shaft - motor, in [-g_int/2, +g_int/2].
        structural_offset_rad: antenna - shaft, in [-g_str/2, +g_str/2].
        internal_side: +1 engaged by cw motion, -1 by ccw, 0 floating.
        structural_side: same for the structural stage.
    """

    internal_offset_rad: float
    structural_offset_rad: float
    internal_side: int
    structural_side: int


@dataclass(frozen=True)
class PotTelemetry:
    """Potentiometer telemetry of one axis (Section II), radians, pot frame.

    Attributes:
        coarse_rad: coarse pot, multiple of 2.0 deg.
        fine_rad: fine pot, multiple of 0.04 deg in [0, 10 deg).
        angle_rad: combined angle, multiple of 0.04 deg.
    """

    coarse_rad: float
    fine_rad: float
    angle_rad: float


@dataclass(frozen=True)
class AxisState:
    """A complete snapshot of an axis (for truth topics, tests and debugging)."""

    axis: str
    time_s: float
    motor_rad: float
    shaft_rad: float
    antenna_rad: float
    mode: str
    moving: bool
    commanded_target_rad: float | None
    motor_target_rad: float
    slew_start_time_s: float | None
    slew_end_time_s: float | None
    slew_start_motor_rad: float
    slew_direction: int
    slew_rate_rad_per_s: float
    position_slew: bool
    approach_side: int


def _check_axis(axis: object) -> str:
    if not isinstance(axis, str) or axis not in AXES:
        raise CommandError(f"{axis!r}: unknown axis {axis!r}; expected one of {AXES}")
    return axis


def _check_rate(axis: str, rate_rad_per_s: object) -> float:
    if isinstance(rate_rad_per_s, bool) or not isinstance(rate_rad_per_s, (int, float, np.floating, np.integer)):
        raise CommandError(f"{axis}: unknown rate {rate_rad_per_s!r}; expected 0.125 or 1.0 deg/s")
    rate = float(rate_rad_per_s)
    for known in SLEW_RATES_RAD_PER_S:
        if math.isfinite(rate) and abs(rate - known) <= _RATE_RTOL * known:
            return known
    raise CommandError(
        f"{axis}: unknown rate {rate!r} rad/s ({rate / DEG!r} deg/s); expected 0.125 or 1.0 deg/s"
    )


class ApsAxis:
    """One APS actuator (boom or dish): motor, two backlash stages, pots.

    Args:
        axis: ``"boom"`` or ``"dish"``.
        pot_null_offset_rad: pot null offset (true z7 for boom, z9 for dish):
            pot reading = shaft - null.
        initial_shaft_rad: true output-shaft angle at start.
        internal_backlash_rad: actuator-internal gap (default 0.16 deg).
        structural_backlash_rad: structural gap (default per axis, Section V).
        internal_offset_rad: initial shaft - motor, within +-gap/2.
        structural_offset_rad: initial antenna - shaft, within +-gap/2.
        start_time_s: initial sim time.

    Raises:
        ConfigError: an argument is not finite, a gap is negative, or an
            initial offset lies outside its gap.
    """

    def __init__(
        self,
        axis: str,
        *,
        pot_null_offset_rad: float = 0.0,
        initial_shaft_rad: float = 0.0,
        internal_backlash_rad: float = ACTUATOR_BACKLASH_RAD,
        structural_backlash_rad: float | None = None,
        internal_offset_rad: float = 0.0,
        structural_offset_rad: float = 0.0,
        start_time_s: float = 0.0,
    ) -> None:
        if axis not in AXES:
            raise ConfigError(f"ApsAxis: unknown axis {axis!r}; expected one of {AXES}")
        gap_str = STRUCTURAL_BACKLASH_RAD[axis] if structural_backlash_rad is None else structural_backlash_rad
        values = {
            "pot_null_offset_rad": pot_null_offset_rad,
            "initial_shaft_rad": initial_shaft_rad,
            "internal_backlash_rad": internal_backlash_rad,
            "structural_backlash_rad": gap_str,
            "internal_offset_rad": internal_offset_rad,
            "structural_offset_rad": structural_offset_rad,
            "start_time_s": start_time_s,
        }
        for name, value in values.items():
            if not math.isfinite(value):
                raise ConfigError(f"ApsAxis({axis}): {name} must be finite, got {value!r}")
        if internal_backlash_rad < 0.0 or gap_str < 0.0:
            raise ConfigError(f"ApsAxis({axis}): backlash gaps must be >= 0, got {internal_backlash_rad}, {gap_str}")
        if abs(internal_offset_rad) > 0.5 * internal_backlash_rad:
            raise ConfigError(
                f"ApsAxis({axis}): internal_offset_rad {internal_offset_rad} outside +-{0.5 * internal_backlash_rad}"
            )
        if abs(structural_offset_rad) > 0.5 * gap_str:
            raise ConfigError(
                f"ApsAxis({axis}): structural_offset_rad {structural_offset_rad} outside +-{0.5 * gap_str}"
            )
        self._axis = axis
        self._null_rad = float(pot_null_offset_rad)
        self._gap_int_rad = float(internal_backlash_rad)
        self._gap_str_rad = float(gap_str)
        self._time_s = float(start_time_s)
        self._shaft_rad = float(initial_shaft_rad)
        self._motor_rad = self._shaft_rad - float(internal_offset_rad)
        self._antenna_rad = self._shaft_rad + float(structural_offset_rad)
        self._mode = "idle"
        self._commanded_target_rad: float | None = None
        self._motor_target_rad = self._motor_rad
        self._slew_start_time_s: float | None = None
        self._slew_end_time_s: float | None = None
        self._slew_start_motor_rad = self._motor_rad
        self._slew_direction = 0
        self._slew_rate_rad_per_s = SLEW_RATE_LOW_RAD_PER_S
        self._position_target_shaft_rad: float | None = None
        self._moving = False
        self._approach_side = 0

    @classmethod
    def with_random_backlash(cls, axis: str, rng: np.random.Generator, **kwargs: float) -> ApsAxis:
        """An axis whose initial backlash offsets are drawn uniformly inside the gaps.

        Draws, in order: the internal offset, then the structural offset.
        """
        gap_int = kwargs.get("internal_backlash_rad", ACTUATOR_BACKLASH_RAD)
        gap_str = kwargs.get("structural_backlash_rad", STRUCTURAL_BACKLASH_RAD[axis])
        internal = float(rng.uniform(-0.5, 0.5)) * gap_int
        structural = float(rng.uniform(-0.5, 0.5)) * gap_str
        return cls(axis, internal_offset_rad=internal, structural_offset_rad=structural, **kwargs)

    # ----------------------------------------------------------------- getters
    @property
    def axis(self) -> str:
        """``"boom"`` or ``"dish"``."""
        return self._axis

    @property
    def time_s(self) -> float:
        """Current sim time of this axis."""
        return self._time_s

    @property
    def internal_backlash_rad(self) -> float:
        """Actuator-internal gap."""
        return self._gap_int_rad

    @property
    def structural_backlash_rad(self) -> float:
        """Structural (actuator-external) gap."""
        return self._gap_str_rad

    @property
    def pot_null_offset_rad(self) -> float:
        """Pot null offset (truth): pot = shaft - null."""
        return self._null_rad

    @property
    def motor_rad(self) -> float:
        """Truth: motor position, shaft units."""
        return self._motor_rad

    @property
    def shaft_rad(self) -> float:
        """Truth: output-shaft angle (what the pots are geared to)."""
        return self._shaft_rad

    @property
    def antenna_rad(self) -> float:
        """Truth: antenna angle after structural backlash (use for true geometry)."""
        return self._antenna_rad

    @property
    def moving(self) -> bool:
        """True while a slew runs."""
        return self._moving

    @property
    def mode(self) -> str:
        """Mode of the last accepted command: ``"idle"``, ``"position"``, ``"incremental"``."""
        return self._mode

    @property
    def commanded_target_rad(self) -> float | None:
        """Commanded target in the pot frame (telemetered).

        Position Mode: the quantised target.  Incremental Mode: the pot reading
        at command time plus steps x 0.04 deg in the commanded direction (what
        the command intends, ignoring backlash).  None before any command.
        """
        return self._commanded_target_rad

    @property
    def telemetered_target_rad(self) -> float:
        """:attr:`commanded_target_rad` as the telemetry carries it: NaN before any command."""
        target = self._commanded_target_rad
        return math.nan if target is None else float(target)

    @property
    def remaining_rad(self) -> float:
        """Motor travel left in the current slew (0 when idle)."""
        return abs(self._motor_target_rad - self._motor_rad) if self._moving else 0.0

    @property
    def slew_start_time_s(self) -> float | None:
        """Start of the current or last slew (None before the first)."""
        return self._slew_start_time_s

    @property
    def slew_end_time_s(self) -> float | None:
        """End of the current (predicted) or last slew (None before the first)."""
        return self._slew_end_time_s

    @property
    def approach_side(self) -> int:
        """+1 if the motor last moved cw, -1 if ccw, 0 before any motion."""
        return self._approach_side

    def backlash_state(self) -> BacklashState:
        """Truth of both backlash stages."""
        internal = self._shaft_rad - self._motor_rad
        structural = self._antenna_rad - self._shaft_rad
        return BacklashState(
            internal_offset_rad=internal,
            structural_offset_rad=structural,
            internal_side=engaged_side(internal, self._gap_int_rad),
            structural_side=engaged_side(structural, self._gap_str_rad),
        )

    def sensed_shaft_rad(self) -> float:
        """The analog pot reading (shaft - null), before quantisation: the servo's feedback."""
        return self._shaft_rad - self._null_rad

    def coarse_pot_rad(self) -> float:
        """Coarse pot telemetry: (shaft - null) rounded to 2.0 deg."""
        return quantise(self.sensed_shaft_rad(), COARSE_POT_RESOLUTION_RAD)

    def fine_pot_rad(self) -> float:
        """Fine pot telemetry: (shaft - null) rounded to 0.04 deg, wrapped into [0, 10 deg)."""
        counts = nearest_count(self.sensed_shaft_rad(), FINE_POT_RESOLUTION_RAD)
        return (counts % FINE_POT_SPAN_COUNTS) * FINE_POT_RESOLUTION_RAD

    def pot_angle_rad(self) -> float:
        """Combined pot angle: the coarse reading picks the fine pot's wrap."""
        return combine_pots(self.coarse_pot_rad(), self.fine_pot_rad())

    def telemetry(self) -> PotTelemetry:
        """All pot telemetry of this axis."""
        return PotTelemetry(self.coarse_pot_rad(), self.fine_pot_rad(), self.pot_angle_rad())

    def state(self) -> AxisState:
        """A frozen snapshot of every piece of state."""
        return AxisState(
            axis=self._axis,
            time_s=self._time_s,
            motor_rad=self._motor_rad,
            shaft_rad=self._shaft_rad,
            antenna_rad=self._antenna_rad,
            mode=self._mode,
            moving=self._moving,
            commanded_target_rad=self._commanded_target_rad,
            motor_target_rad=self._motor_target_rad,
            slew_start_time_s=self._slew_start_time_s,
            slew_end_time_s=self._slew_end_time_s,
            slew_start_motor_rad=self._slew_start_motor_rad,
            slew_direction=self._slew_direction,
            slew_rate_rad_per_s=self._slew_rate_rad_per_s,
            position_slew=self._position_target_shaft_rad is not None,
            approach_side=self._approach_side,
        )

    # ---------------------------------------------------------------- commands
    def command(self, cmd: ApsCommand) -> float:
        """Accept and start a command, or refuse it without changing state.

        Args:
            cmd: the command; ``cmd.axis`` must name this axis.

        Returns:
            The slew duration in seconds (motor travel / rate; 0 if no motion).

        Raises:
            CommandError: message ``"<axis>: <reason>: ..."``; see the module
                docstring for the refusal policy.
        """
        axis = _check_axis(cmd.axis)
        if axis != self._axis:
            raise CommandError(f"{axis}: command sent to the {self._axis} actuator")
        if cmd.mode not in MODES:
            raise CommandError(f"{axis}: unknown mode {cmd.mode!r}; expected one of {MODES}")
        rate = _check_rate(axis, cmd.rate_rad_per_s)
        if self._moving:
            raise CommandError(
                f"{axis}: busy: slew running until t={self._slew_end_time_s} s; {cmd.mnemonic} refused"
            )
        if cmd.mode == "position":
            return self._start_position(cmd, rate)
        return self._start_incremental(cmd, rate)

    def _check_in_range(self, sensed_rad: float, what: str, pad_rad: float = 0.0) -> None:
        low, high = RANGE_RAD[self._axis]
        if sensed_rad < low - pad_rad:
            raise CommandError(
                f"{self._axis}: out of range: {what} {sensed_rad / DEG:.4f} deg below limit {low / DEG:.4f} deg"
            )
        if sensed_rad > high + pad_rad:
            raise CommandError(
                f"{self._axis}: out of range: {what} {sensed_rad / DEG:.4f} deg above limit {high / DEG:.4f} deg"
            )

    def _start_position(self, cmd: ApsCommand, rate: float) -> float:
        axis = self._axis
        if cmd.steps is not None or cmd.direction is not None:
            raise CommandError(f"{axis}: position mode takes no steps/direction (got {cmd.steps!r}, {cmd.direction!r})")
        target = cmd.target_rad
        if isinstance(target, bool) or not isinstance(target, (int, float, np.floating, np.integer)):
            raise CommandError(f"{axis}: position target must be a number, got {target!r}")
        if not math.isfinite(float(target)):
            raise CommandError(f"{axis}: position target not finite: {target!r}")
        # Raw value first (also keeps huge values away from the quantiser),
        # then the value actually commanded after rounding to the grid.
        self._check_in_range(float(target), "position target", 0.5 * POSITION_MODE_RESOLUTION_RAD)
        target_q = quantise(float(target), POSITION_MODE_RESOLUTION_RAD)
        self._check_in_range(target_q, "position target")
        shaft_target = target_q + self._null_rad
        delta = shaft_target - self._shaft_rad
        direction = 0 if delta == 0.0 else (1 if delta > 0.0 else -1)
        motor_target = self._motor_rad if direction == 0 else shaft_target + direction * 0.5 * self._gap_int_rad
        self._mode = "position"
        self._commanded_target_rad = target_q
        return self._start_slew(motor_target, direction, rate, shaft_target if direction else None)

    def _start_incremental(self, cmd: ApsCommand, rate: float) -> float:
        axis = self._axis
        if cmd.target_rad is not None:
            raise CommandError(f"{axis}: incremental mode takes no target (got {cmd.target_rad!r})")
        steps = cmd.steps
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)):
            raise CommandError(f"{axis}: steps must be an integer 1..{INCREMENTAL_MAX_STEPS}, got {steps!r}")
        if not 1 <= int(steps) <= INCREMENTAL_MAX_STEPS:
            raise CommandError(f"{axis}: steps {int(steps)} outside 1..{INCREMENTAL_MAX_STEPS}")
        if not isinstance(cmd.direction, str) or cmd.direction not in DIRECTION_SIGN:
            raise CommandError(f"{axis}: unknown direction {cmd.direction!r}; expected 'cw' or 'ccw'")
        direction = DIRECTION_SIGN[cmd.direction]
        travel = int(steps) * INCREMENTAL_STEP_RAD
        motor_target = self._motor_rad + direction * travel
        shaft_end = play_output(self._shaft_rad, motor_target, self._gap_int_rad)
        self._check_in_range(shaft_end - self._null_rad, "incremental end point")
        self._mode = "incremental"
        self._commanded_target_rad = self.sensed_shaft_rad() + direction * travel
        return self._start_slew(motor_target, direction, rate, None)

    def _start_slew(self, motor_target: float, direction: int, rate: float, shaft_target: float | None) -> float:
        travel = abs(motor_target - self._motor_rad)
        duration = travel / rate
        self._slew_start_time_s = self._time_s
        self._slew_end_time_s = self._time_s + duration
        self._slew_start_motor_rad = self._motor_rad
        self._motor_target_rad = motor_target
        self._slew_direction = direction
        self._slew_rate_rad_per_s = rate
        self._position_target_shaft_rad = shaft_target
        self._moving = travel > 0.0
        if self._moving:
            self._approach_side = direction
        return duration

    # -------------------------------------------------------------------- time
    def advance(self, dt_s: float) -> None:
        """Move the clock on by ``dt_s`` >= 0 seconds."""
        if not math.isfinite(dt_s) or dt_s < 0.0:
            raise HgaError(f"{self._axis}: advance dt_s must be finite and >= 0, got {dt_s!r}")
        self.advance_to(self._time_s + dt_s)

    def advance_to(self, t_s: float) -> None:
        """Move the clock to ``t_s`` (not earlier than now); slews land exactly on target."""
        if not math.isfinite(t_s) or t_s < self._time_s:
            raise HgaError(f"{self._axis}: cannot advance to t={t_s!r} s from t={self._time_s} s")
        self._time_s = float(t_s)
        if not self._moving:
            return
        assert self._slew_start_time_s is not None and self._slew_end_time_s is not None
        if self._time_s >= self._slew_end_time_s:
            self._set_motor(self._motor_target_rad)
            if self._position_target_shaft_rad is not None:
                self._shaft_rad = self._position_target_shaft_rad
                self._antenna_rad = play_output(self._antenna_rad, self._shaft_rad, self._gap_str_rad)
            self._moving = False
            return
        elapsed = self._time_s - self._slew_start_time_s
        motor = self._slew_start_motor_rad + self._slew_direction * self._slew_rate_rad_per_s * elapsed
        if self._slew_direction > 0:
            motor = min(motor, self._motor_target_rad)
        else:
            motor = max(motor, self._motor_target_rad)
        self._set_motor(motor)

    def _set_motor(self, motor_rad: float) -> None:
        self._motor_rad = motor_rad
        self._shaft_rad = play_output(self._shaft_rad, motor_rad, self._gap_int_rad)
        self._antenna_rad = play_output(self._antenna_rad, self._shaft_rad, self._gap_str_rad)


def combine_pots(coarse_rad: float, fine_rad: float) -> float:
    """Combined angle: the fine reading, on the wrap the coarse reading selects.

    Valid while the coarse error is under half the fine span (5 deg); the
    coarse pot's own error is at most 1 deg.
    """
    wraps = math.floor((coarse_rad - fine_rad) / FINE_POT_SPAN_RAD + 0.5)
    counts = round((wraps * FINE_POT_SPAN_RAD + fine_rad) / FINE_POT_RESOLUTION_RAD)
    return counts * FINE_POT_RESOLUTION_RAD


class Aps:
    """Both actuators of the Articulation and Pointing Subsystem (Section II, Fig. 2).

    Args:
        boom: the boom axis (default: an :class:`ApsAxis` with defaults).
        dish: the dish axis.

    Raises:
        ConfigError: the axes are mislabelled or their clocks differ.
    """

    def __init__(self, boom: ApsAxis | None = None, dish: ApsAxis | None = None) -> None:
        self._boom = boom if boom is not None else ApsAxis("boom")
        self._dish = dish if dish is not None else ApsAxis("dish")
        if self._boom.axis != "boom" or self._dish.axis != "dish":
            raise ConfigError(f"Aps: axes must be boom and dish, got {self._boom.axis!r}, {self._dish.axis!r}")
        if self._boom.time_s != self._dish.time_s:
            raise ConfigError(f"Aps: axis clocks differ ({self._boom.time_s} s vs {self._dish.time_s} s)")

    @property
    def boom(self) -> ApsAxis:
        """The boom actuator."""
        return self._boom

    @property
    def dish(self) -> ApsAxis:
        """The dish actuator."""
        return self._dish

    @property
    def time_s(self) -> float:
        """Current sim time."""
        return self._boom.time_s

    @property
    def moving(self) -> bool:
        """True while either axis slews."""
        return self._boom.moving or self._dish.moving

    def axis(self, name: str) -> ApsAxis:
        """The axis called ``name``.

        Raises:
            CommandError: unknown axis name.
        """
        return self._boom if _check_axis(name) == "boom" else self._dish

    def command(self, cmd: ApsCommand) -> float:
        """Send ``cmd`` to its axis; returns the slew duration (see :meth:`ApsAxis.command`)."""
        return self.axis(cmd.axis).command(cmd)

    def advance(self, dt_s: float) -> None:
        """Advance both axes by ``dt_s``."""
        self.advance_to(self.time_s + dt_s)

    def advance_to(self, t_s: float) -> None:
        """Advance both axes to ``t_s``."""
        self._boom.advance_to(t_s)
        self._dish.advance_to(t_s)

    def antenna_angles_rad(self) -> tuple[float, float]:
        """Truth: (boom, dish) antenna angles, for the true geometry."""
        return self._boom.antenna_rad, self._dish.antenna_rad

    def pot_angles_rad(self) -> tuple[float, float]:
        """Telemetry: (boom, dish) combined pot angles."""
        return self._boom.pot_angle_rad(), self._dish.pot_angle_rad()


__all__ = [
    "AXES",
    "Aps",
    "ApsAxis",
    "ApsCommand",
    "AxisState",
    "BacklashState",
    "DIRECTION_SIGN",
    "FINE_POT_SPAN_COUNTS",
    "FINE_POT_SPAN_RAD",
    "MODES",
    "PlayOperator",
    "PotTelemetry",
    "RANGE_RAD",
    "SLEW_RATES_RAD_PER_S",
    "STRUCTURAL_BACKLASH_RAD",
    "combine_pots",
    "engaged_side",
    "play_output",
    "quantise",
]
