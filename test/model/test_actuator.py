"""Tests of the APS actuator emulation (hga_pointing/model/actuator.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hga_pointing.constants import (
    ACTUATOR_BACKLASH_RAD,
    BOOM_MAX_RAD,
    COARSE_POT_RESOLUTION_RAD,
    DEG,
    DISH_MAX_RAD,
    DISH_MIN_RAD,
    FINE_POT_RESOLUTION_RAD,
    INCREMENTAL_STEP_RAD,
    POSITION_MODE_RESOLUTION_RAD,
    REVERSAL_EXTRA_STEPS,
    SLEW_RATE_HIGH_RAD_PER_S,
    SLEW_RATE_LOW_RAD_PER_S,
    STRUCTURAL_BACKLASH_BOOM_RAD,
    STRUCTURAL_BACKLASH_DISH_RAD,
)
from hga_pointing.errors import CommandError, ConfigError, HgaError
from hga_pointing.model.actuator import (
    FINE_POT_SPAN_RAD,
    Aps,
    ApsAxis,
    ApsCommand,
    PlayOperator,
    combine_pots,
    play_output,
)

TIGHT = 1.0e-12
"""Absolute tolerance on angles (rad) where the model is exact."""

GAPS = {
    "boom": (ACTUATOR_BACKLASH_RAD, STRUCTURAL_BACKLASH_BOOM_RAD),
    "dish": (ACTUATOR_BACKLASH_RAD, STRUCTURAL_BACKLASH_DISH_RAD),
}


def run(axis: ApsAxis, cmd: ApsCommand) -> float:
    """Issue ``cmd`` and advance until it ends; return the duration."""
    duration = axis.command(cmd)
    axis.advance(duration)
    assert not axis.moving
    return duration


# --------------------------------------------------------------- play operator
def test_play_operator_follows_only_after_gap_taken_up() -> None:
    gap = 0.2
    play = PlayOperator(gap_rad=gap, output_rad=0.0)
    assert play.update(0.05) == 0.0  # inside the gap: output stays
    assert play.update(0.3) == pytest.approx(0.2, abs=TIGHT)  # dragged, lags by gap/2
    assert play.update(0.2) == pytest.approx(0.2, abs=TIGHT)  # reversal: free again
    assert play.update(-0.5) == pytest.approx(-0.4, abs=TIGHT)  # leads by gap/2 going down
    assert play_output(1.0, 1.0, 0.0) == 1.0


@pytest.mark.parametrize("name", ["boom", "dish"])
def test_hysteresis_loop_widths_equal_stated_backlash(name: str) -> None:
    """Antenna-vs-motor loop width = internal + structural (0.41 deg boom, 0.26 deg dish)."""
    axis = ApsAxis(name, initial_shaft_rad=50.0 * DEG)
    run(axis, ApsCommand.incremental(name, 50, "cw"))
    up = (axis.motor_rad - axis.shaft_rad, axis.shaft_rad - axis.antenna_rad, axis.motor_rad - axis.antenna_rad)
    run(axis, ApsCommand.incremental(name, 100, "ccw"))
    down = (axis.motor_rad - axis.shaft_rad, axis.shaft_rad - axis.antenna_rad, axis.motor_rad - axis.antenna_rad)
    g_int, g_str = GAPS[name]
    assert up[0] - down[0] == pytest.approx(g_int, abs=TIGHT)
    assert up[1] - down[1] == pytest.approx(g_str, abs=TIGHT)
    assert up[2] - down[2] == pytest.approx(g_int + g_str, abs=TIGHT)
    # lag of half the gap behind the direction of motion
    assert up[2] == pytest.approx(0.5 * (g_int + g_str), abs=TIGHT)
    assert down[2] == pytest.approx(-0.5 * (g_int + g_str), abs=TIGHT)
    state = axis.backlash_state()
    assert (state.internal_side, state.structural_side) == (-1, -1)


def test_total_boom_loop_is_0p41_deg() -> None:
    assert sum(GAPS["boom"]) == pytest.approx(0.41 * DEG, abs=TIGHT)
    assert sum(GAPS["dish"]) == pytest.approx(0.26 * DEG, abs=TIGHT)


# ------------------------------------------------------------ Incremental Mode
def test_incremental_steps_are_quantised_to_0p04_deg() -> None:
    axis = ApsAxis("boom", initial_shaft_rad=20.0 * DEG, internal_offset_rad=-0.5 * ACTUATOR_BACKLASH_RAD)
    start_motor, start_shaft = axis.motor_rad, axis.shaft_rad
    for steps in (1, 7, 18):
        run(axis, ApsCommand.incremental("boom", steps, "cw"))
    assert axis.motor_rad - start_motor == pytest.approx(26 * INCREMENTAL_STEP_RAD, abs=TIGHT)
    assert axis.shaft_rad - start_shaft == pytest.approx(26 * INCREMENTAL_STEP_RAD, abs=TIGHT)
    assert axis.commanded_target_rad == pytest.approx(start_shaft + 26 * INCREMENTAL_STEP_RAD, abs=TIGHT)


def test_four_extra_steps_at_reversal_give_intended_shaft_motion() -> None:
    """Fig. 5: after a reversal, CCWI 18+4 moves the shaft exactly 18 steps."""
    axis = ApsAxis("dish", initial_shaft_rad=40.0 * DEG)
    run(axis, ApsCommand.incremental("dish", 18, "cw"))  # engage the cw side
    before = axis.shaft_rad
    run(axis, ApsCommand.incremental("dish", 18 + REVERSAL_EXTRA_STEPS, "ccw"))
    assert before - axis.shaft_rad == pytest.approx(18 * INCREMENTAL_STEP_RAD, abs=TIGHT)
    # without the extra steps the shaft comes up 4 steps short
    before = axis.shaft_rad
    run(axis, ApsCommand.incremental("dish", 18, "cw"))
    assert axis.shaft_rad - before == pytest.approx(14 * INCREMENTAL_STEP_RAD, abs=TIGHT)
    assert REVERSAL_EXTRA_STEPS * INCREMENTAL_STEP_RAD == pytest.approx(ACTUATOR_BACKLASH_RAD, abs=TIGHT)


# --------------------------------------------------------------- Position Mode
@pytest.mark.parametrize("side", [-1.0, 0.0, 1.0])
@pytest.mark.parametrize("null_deg", [0.0, 1.3, -2.05])
def test_position_mode_lands_on_quantised_target_as_the_pot_sees_it(side: float, null_deg: float) -> None:
    axis = ApsAxis(
        "boom",
        pot_null_offset_rad=null_deg * DEG,
        initial_shaft_rad=30.0 * DEG,
        internal_offset_rad=0.5 * side * ACTUATOR_BACKLASH_RAD,
    )
    for requested_deg, expected_deg in ((31.06, 31.0), (31.07, 31.125), (29.9, 29.875)):
        run(axis, ApsCommand.position("boom", requested_deg * DEG))
        assert axis.commanded_target_rad == pytest.approx(expected_deg * DEG, abs=TIGHT)
        assert axis.sensed_shaft_rad() == pytest.approx(expected_deg * DEG, abs=TIGHT)
        assert axis.shaft_rad == pytest.approx((expected_deg + null_deg) * DEG, abs=TIGHT)
        quanta = axis.commanded_target_rad / POSITION_MODE_RESOLUTION_RAD
        assert quanta == pytest.approx(round(quanta), abs=1e-9)


def test_position_target_rounding_into_range_is_accepted() -> None:
    axis = ApsAxis("boom", initial_shaft_rad=254.0 * DEG)
    run(axis, ApsCommand.position("boom", 255.05 * DEG))
    assert axis.commanded_target_rad == pytest.approx(BOOM_MAX_RAD, abs=TIGHT)
    with pytest.raises(CommandError, match="above limit 255.0000 deg"):
        axis.command(ApsCommand.position("boom", 255.07 * DEG))


def test_position_mode_takes_up_internal_backlash_automatically() -> None:
    """Coming from the other side, the motor travels the extra 0.16 deg; the shaft does not."""
    axis = ApsAxis("boom", initial_shaft_rad=30.0 * DEG, internal_offset_rad=0.5 * ACTUATOR_BACKLASH_RAD)
    duration = axis.command(ApsCommand.position("boom", 31.0 * DEG))
    assert duration == pytest.approx((1.0 * DEG + ACTUATOR_BACKLASH_RAD) / SLEW_RATE_LOW_RAD_PER_S, rel=1e-12)


# ------------------------------------------------------------------ slew timing
@pytest.mark.parametrize("rate", [SLEW_RATE_LOW_RAD_PER_S, SLEW_RATE_HIGH_RAD_PER_S])
def test_slew_duration_is_angle_over_rate(rate: float) -> None:
    axis = ApsAxis("boom", initial_shaft_rad=10.0 * DEG, internal_offset_rad=-0.5 * ACTUATOR_BACKLASH_RAD)
    duration = axis.command(ApsCommand.incremental("boom", 25, "cw", rate))
    assert duration == pytest.approx(25 * INCREMENTAL_STEP_RAD / rate, rel=1e-12)
    assert axis.slew_end_time_s == pytest.approx(duration, rel=1e-12)
    axis.advance_to(duration * (1.0 - 1e-9))
    assert axis.moving
    axis.advance_to(duration)
    assert not axis.moving
    assert axis.remaining_rad == 0.0


def test_coarse_time_step_lands_exactly_without_overshoot() -> None:
    axis = ApsAxis("dish", initial_shaft_rad=10.0 * DEG, internal_offset_rad=-0.5 * ACTUATOR_BACKLASH_RAD)
    axis.command(ApsCommand.incremental("dish", 18, "cw"))  # 5.76 s
    axis.advance(2.0)
    mid = axis.motor_rad
    assert mid == pytest.approx(10.0 * DEG + 0.5 * ACTUATOR_BACKLASH_RAD + 2.0 * SLEW_RATE_LOW_RAD_PER_S, abs=TIGHT)
    axis.advance(100.0)  # far past the end
    end = 10.0 * DEG + 0.5 * ACTUATOR_BACKLASH_RAD + 18 * INCREMENTAL_STEP_RAD
    assert axis.motor_rad == pytest.approx(end, abs=TIGHT)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(min_value=0.0, max_value=3.0), min_size=1, max_size=40))
def test_result_does_not_depend_on_time_chopping(steps_s: list[float]) -> None:
    chopped = ApsAxis("boom", initial_shaft_rad=60.0 * DEG, internal_offset_rad=0.0, structural_offset_rad=0.0)
    whole = ApsAxis("boom", initial_shaft_rad=60.0 * DEG, internal_offset_rad=0.0, structural_offset_rad=0.0)
    for axis in (chopped, whole):
        axis.command(ApsCommand.incremental("boom", 40, "ccw"))
    for dt in steps_s:
        chopped.advance(dt)
    whole.advance_to(chopped.time_s)
    assert chopped.motor_rad == pytest.approx(whole.motor_rad, abs=TIGHT)
    assert chopped.shaft_rad == pytest.approx(whole.shaft_rad, abs=TIGHT)
    assert chopped.antenna_rad == pytest.approx(whole.antenna_rad, abs=TIGHT)


def test_time_cannot_go_backwards() -> None:
    axis = ApsAxis("boom", start_time_s=10.0)
    with pytest.raises(HgaError, match="cannot advance"):
        axis.advance_to(9.0)
    with pytest.raises(HgaError, match="dt_s"):
        axis.advance(float("nan"))


# ------------------------------------------------------------- refused commands
def _busy_axis() -> ApsAxis:
    axis = ApsAxis("boom", initial_shaft_rad=100.0 * DEG)
    axis.command(ApsCommand.incremental("boom", 100, "cw"))
    axis.advance(1.0)
    return axis


REFUSALS = [
    (ApsCommand.position("boom", float("nan")), "not finite"),
    (ApsCommand.position("boom", float("inf")), "not finite"),
    (ApsCommand.position("boom", -float("inf")), "not finite"),
    (ApsCommand.position("boom", 256.0 * DEG), "out of range.*256.0000 deg.*limit 255.0000 deg"),
    (ApsCommand.position("boom", -1.0 * DEG), "out of range.*-1.0000 deg.*limit 0.0000 deg"),
    (ApsCommand.incremental("boom", 0, "cw"), "outside 1..1023"),
    (ApsCommand.incremental("boom", 1024, "cw"), "outside 1..1023"),
    (ApsCommand.incremental("boom", -3, "ccw"), "outside 1..1023"),
    (ApsCommand(axis="boom", mode="incremental", steps=2.5, direction="cw"), "integer"),  # type: ignore[arg-type]
    (ApsCommand(axis="boom", mode="incremental", steps=True, direction="cw"), "integer"),
    (ApsCommand.incremental("boom", 10, "up"), "unknown direction"),
    (ApsCommand(axis="boom", mode="track", target_rad=1.0), "unknown mode"),
    (ApsCommand.position("mast", 1.0), "unknown axis"),
    (ApsCommand.position("dish", 1.0), "sent to the boom"),
    (ApsCommand.position("boom", 1.0, 0.5 * DEG), "unknown rate"),
    (ApsCommand.position("boom", 1.0, float("nan")), "unknown rate"),
    (ApsCommand(axis="boom", mode="position", target_rad=1.0, steps=3), "no steps"),
    (ApsCommand(axis="boom", mode="incremental", target_rad=1.0, steps=3, direction="cw"), "no target"),
    (ApsCommand.incremental("boom", 1023, "cw"), "out of range.*incremental end point.*limit 255.0000 deg"),
]


@pytest.mark.parametrize(("cmd", "reason"), REFUSALS)
def test_invalid_commands_are_refused_and_change_nothing(cmd: ApsCommand, reason: str) -> None:
    axis = ApsAxis("boom", initial_shaft_rad=240.0 * DEG)
    before = axis.state()
    with pytest.raises(CommandError, match=reason):
        axis.command(cmd)
    assert axis.state() == before
    assert cmd.axis in ("boom", "dish", "mast")


def test_command_while_slewing_is_refused_busy() -> None:
    axis = _busy_axis()
    before = axis.state()
    with pytest.raises(CommandError, match="boom: busy"):
        axis.command(ApsCommand.position("boom", 101.0 * DEG))
    assert axis.state() == before


def test_dish_range_limits_named_in_message() -> None:
    axis = ApsAxis("dish", initial_shaft_rad=0.0)
    with pytest.raises(CommandError, match=r"dish: out of range: position target -4.6000 deg below limit -4.5000"):
        axis.command(ApsCommand.position("dish", -4.6 * DEG))
    run(axis, ApsCommand.position("dish", DISH_MIN_RAD))
    run(axis, ApsCommand.position("dish", DISH_MAX_RAD))
    assert axis.sensed_shaft_rad() == pytest.approx(DISH_MAX_RAD, abs=TIGHT)


@settings(max_examples=200, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True))
def test_any_float_target_is_either_accepted_in_range_or_refused_unchanged(target: float) -> None:
    axis = ApsAxis("boom", initial_shaft_rad=100.0 * DEG, internal_offset_rad=0.03 * DEG)
    before = axis.state()
    try:
        axis.command(ApsCommand.position("boom", target))
    except CommandError as err:
        assert str(err).startswith("boom: ")
        assert axis.state() == before
        return
    assert math.isfinite(target)
    assert axis.commanded_target_rad is not None
    assert 0.0 <= axis.commanded_target_rad <= BOOM_MAX_RAD


@settings(max_examples=200, deadline=None)
@given(st.integers(min_value=-5000, max_value=5000), st.sampled_from(["cw", "ccw"]), st.floats(0.0, 255.0))
def test_any_step_count_is_either_accepted_or_refused_unchanged(steps: int, direction: str, start_deg: float) -> None:
    axis = ApsAxis("boom", initial_shaft_rad=start_deg * DEG)
    before = axis.state()
    try:
        axis.command(ApsCommand.incremental("boom", steps, direction))
    except CommandError as err:
        assert str(err).startswith("boom: ")
        assert axis.state() == before
        return
    assert 1 <= steps <= 1023
    axis.advance(1.0e4)
    assert 0.0 <= axis.sensed_shaft_rad() <= BOOM_MAX_RAD


def test_axes_are_independent_in_aps() -> None:
    aps = Aps(ApsAxis("boom", initial_shaft_rad=100.0 * DEG), ApsAxis("dish", initial_shaft_rad=40.0 * DEG))
    aps.command(ApsCommand.incremental("boom", 50, "cw"))
    aps.advance(1.0)
    aps.command(ApsCommand.incremental("dish", 10, "ccw"))  # accepted while the boom slews
    with pytest.raises(CommandError, match="boom: busy"):
        aps.command(ApsCommand.position("boom", 90.0 * DEG))
    aps.advance(100.0)
    assert not aps.moving
    boom, dish = aps.antenna_angles_rad()
    assert boom == aps.boom.antenna_rad and dish == aps.dish.antenna_rad


def test_config_errors() -> None:
    with pytest.raises(ConfigError, match="unknown axis"):
        ApsAxis("mast")
    with pytest.raises(ConfigError, match="internal_offset_rad"):
        ApsAxis("boom", internal_offset_rad=ACTUATOR_BACKLASH_RAD)
    with pytest.raises(ConfigError, match="finite"):
        ApsAxis("dish", initial_shaft_rad=float("nan"))


def test_random_backlash_is_deterministic_and_inside_gaps() -> None:
    a = ApsAxis.with_random_backlash("boom", np.random.default_rng(7))
    b = ApsAxis.with_random_backlash("boom", np.random.default_rng(7))
    assert a.state() == b.state()
    state = a.backlash_state()
    assert abs(state.internal_offset_rad) <= 0.5 * ACTUATOR_BACKLASH_RAD
    assert abs(state.structural_offset_rad) <= 0.5 * STRUCTURAL_BACKLASH_BOOM_RAD


# ---------------------------------------------------------------------- pots
@settings(max_examples=300, deadline=None)
@given(st.floats(min_value=-4.0, max_value=258.0), st.floats(min_value=-3.0, max_value=3.0))
def test_pot_telemetry_quantisation_and_wrap(shaft_deg: float, null_deg: float) -> None:
    axis = ApsAxis("boom", initial_shaft_rad=shaft_deg * DEG, pot_null_offset_rad=null_deg * DEG)
    sensed = (shaft_deg - null_deg) * DEG
    tele = axis.telemetry()
    fine_counts = tele.fine_rad / FINE_POT_RESOLUTION_RAD
    coarse_counts = tele.coarse_rad / COARSE_POT_RESOLUTION_RAD
    assert fine_counts == pytest.approx(round(fine_counts), abs=1e-9)
    assert coarse_counts == pytest.approx(round(coarse_counts), abs=1e-9)
    assert 0.0 <= tele.fine_rad < FINE_POT_SPAN_RAD
    assert abs(tele.coarse_rad - sensed) <= 0.5 * COARSE_POT_RESOLUTION_RAD + TIGHT
    assert abs(tele.angle_rad - sensed) <= 0.5 * FINE_POT_RESOLUTION_RAD + TIGHT
    quanta = axis.sensed_shaft_rad() / FINE_POT_RESOLUTION_RAD
    tie = abs(quanta - math.floor(quanta) - 0.5) < 1e-9  # e.g. 1.9 deg: 47.5 quanta, read as 48
    nearest = (math.floor(quanta) + 1 if tie else round(quanta)) * FINE_POT_RESOLUTION_RAD
    assert tele.angle_rad == pytest.approx(nearest, abs=TIGHT)


def test_combine_pots_resolves_wrap_near_span_edges() -> None:
    assert combine_pots(10.0 * DEG, 9.96 * DEG) == pytest.approx(9.96 * DEG, abs=TIGHT)
    assert combine_pots(10.0 * DEG, 0.04 * DEG) == pytest.approx(10.04 * DEG, abs=TIGHT)
    assert combine_pots(0.0, 9.96 * DEG) == pytest.approx(-0.04 * DEG, abs=TIGHT)


# ------------------------------------------------------------ pot readings at a tie
@settings(max_examples=60, deadline=None)
@given(st.integers(8 * 20, 8 * 60), st.integers(1, 24))
def test_the_fine_pot_reads_the_exact_angle_whichever_side_it_came_from(target_eighths: int, steps: int) -> None:
    """A Position target on the 0.125 deg grid, then Incremental 0.04 deg steps: the shaft sits at an
    exact multiple of 1/200 deg, and one target in eight puts it exactly on a fine-pot transition.
    Reached from below (cw side engaged, ``steps`` cw) and from above (a target 1 deg higher, ccw
    side engaged, 25 - ``steps`` ccw), the same angle must read the same: the exact angle rounded,
    ties up, not whatever the floating-point residue of the approach side makes of the tie."""
    from fractions import Fraction

    exact_deg = Fraction(target_eighths, 8) + Fraction(steps, 25)  # 0.04 deg = 1/25 deg
    counts = math.floor(exact_deg * 25 + Fraction(1, 2))
    expected = (counts % round(FINE_POT_SPAN_RAD / FINE_POT_RESOLUTION_RAD)) * FINE_POT_RESOLUTION_RAD
    for start_deg, target_deg, direction, n in ((10.0, target_eighths / 8.0, "cw", steps),
                                                (80.0, target_eighths / 8.0 + 1.0, "ccw", 25 - steps)):
        axis = ApsAxis("dish", initial_shaft_rad=start_deg * DEG)
        run(axis, ApsCommand.position("dish", target_deg * DEG))
        run(axis, ApsCommand.incremental("dish", n, direction))
        assert axis.sensed_shaft_rad() == pytest.approx(float(exact_deg) * DEG, abs=TIGHT)
        assert axis.fine_pot_rad() == pytest.approx(expected, abs=TIGHT), (direction, float(exact_deg))
