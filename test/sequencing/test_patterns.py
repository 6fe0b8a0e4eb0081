"""Tests of the calibration patterns (hga_pointing/sequencing/patterns.py)."""

from __future__ import annotations

import numpy as np
import pytest

from hga_pointing.constants import (
    ACTUATOR_BACKLASH_RAD,
    CALIBRATION_DURATION_S,
    DEG,
    INCREMENTAL_STEP_RAD,
    POSITION_MODE_RESOLUTION_RAD,
    REVERSAL_EXTRA_STEPS,
    SLEW_CENTRE_SPACING_S,
    STRUCTURAL_BACKLASH_BOOM_RAD,
    STRUCTURAL_BACKLASH_DISH_RAD,
)
from hga_pointing.errors import ConfigError
from hga_pointing.model.actuator import Aps, ApsAxis, AxisState, BacklashState
from hga_pointing.sequencing.patterns import (
    CalibrationPattern,
    initial_box_pattern,
    revised_backlash_pattern,
    shortened,
)

TIGHT = 1.0e-12
EXPECTED_BOOM = 123.43 * DEG
EXPECTED_DISH = 61.07 * DEG


def execute(
    pattern: CalibrationPattern, aps: Aps
) -> list[tuple[AxisState, AxisState, BacklashState, BacklashState]]:
    """Run the pattern's timed commands on ``aps``; state of both axes at the end of every slot."""
    commands = list(pattern.timed_commands(aps.time_s))
    slot_ends = [start + p.dwell_s
                 for start, p in zip(pattern.slot_start_times_s(aps.time_s), pattern.points, strict=False)]
    out = []
    for end in slot_ends:
        while commands and commands[0].time_s < end:
            cmd = commands.pop(0)
            aps.advance_to(cmd.time_s)
            aps.command(cmd.command)  # never busy, never out of range
        aps.advance_to(end)
        assert not aps.moving
        out.append((aps.boom.state(), aps.dish.state(), aps.boom.backlash_state(), aps.dish.backlash_state()))
    return out


def random_aps(seed: int, null_boom: float = 0.0, null_dish: float = 0.0) -> Aps:
    rng = np.random.default_rng(seed)
    boom = ApsAxis.with_random_backlash("boom", rng, initial_shaft_rad=118.0 * DEG, pot_null_offset_rad=null_boom)
    dish = ApsAxis.with_random_backlash("dish", rng, initial_shaft_rad=66.0 * DEG, pot_null_offset_rad=null_dish)
    return Aps(boom, dish)


# ------------------------------------------------------------------ initial box
def test_initial_box_has_ten_incremental_slews_with_reversal_steps() -> None:
    pattern = initial_box_pattern(EXPECTED_BOOM, EXPECTED_DISH)
    box = [p for p in pattern.points if p.index >= 2]
    assert len(box) == 10
    mnemonics = [(p.commands[0].command.axis, p.commands[0].command.mnemonic) for p in box]
    assert mnemonics == [
        ("boom", "CWI 18"), ("dish", "CWI 18"), ("boom", "CCWI 22"), ("boom", "CCWI 18"), ("dish", "CCWI 22"),
        ("dish", "CCWI 18"), ("boom", "CWI 22"), ("boom", "CWI 18"), ("dish", "CWI 22"), ("boom", "CCWI 22"),
    ]
    assert 18 * INCREMENTAL_STEP_RAD == pytest.approx(0.72 * DEG, abs=TIGHT)
    assert all(len(p.commands) == 1 and p.commands[0].command.mode == "incremental" for p in box)
    # the box visits the 3x3 grid of half-size 0.72 deg around the centre, and returns to it
    h = 18 * INCREMENTAL_STEP_RAD
    grid = {
        (round((p.boom_offset_rad + EXPECTED_BOOM - pattern.centre_boom_rad) / h),
         round((p.dish_offset_rad + EXPECTED_DISH - pattern.centre_dish_rad) / h))
        for p in pattern.points if p.use == "pointing"
    }
    assert grid == {(b, d) for b in (-1, 0, 1) for d in (-1, 0, 1)}
    assert box[-1].boom_offset_rad == pytest.approx(pattern.points[2].boom_offset_rad, abs=TIGHT)
    assert [p.use for p in pattern.points[:2]] == ["setup", "setup"]


def test_initial_box_shaft_lands_on_intended_angles_through_internal_backlash() -> None:
    """The four extra steps take out exactly the 0.16 deg internal backlash (Fig. 5)."""
    pattern = initial_box_pattern(EXPECTED_BOOM, EXPECTED_DISH)
    aps = random_aps(3, null_boom=0.9 * DEG, null_dish=-1.4 * DEG)
    states = execute(pattern, aps)
    for point, (boom, dish, _, _) in zip(pattern.points, states, strict=False):
        if point.use == "setup" and point.label == "acquire":
            continue
        boom_cmd, dish_cmd = pattern.commanded_angles_rad(point)
        assert boom.shaft_rad - aps.boom.pot_null_offset_rad == pytest.approx(boom_cmd, abs=1e-11)
        assert dish.shaft_rad - aps.dish.pot_null_offset_rad == pytest.approx(dish_cmd, abs=1e-11)


def test_initial_box_leaves_structural_backlash_uncompensated() -> None:
    """After a reversal the antenna sits on the other side of the structural gap (calibrations 1-2)."""
    pattern = initial_box_pattern(EXPECTED_BOOM, EXPECTED_DISH)
    states = execute(pattern, random_aps(4))
    for point, (_, _, boom_bl, dish_bl) in zip(pattern.points, states, strict=False):
        if point.label == "acquire":
            continue
        assert boom_bl.structural_side == point.boom_side
        assert dish_bl.structural_side == point.dish_side
    sides = {p.boom_side for p in pattern.points if p.use == "pointing"}
    assert sides == {-1, 1}


# -------------------------------------------------------------- revised pattern
def test_revised_pattern_uses_and_pairs() -> None:
    pattern = revised_backlash_pattern(EXPECTED_BOOM, EXPECTED_DISH)
    measured = [p for p in pattern.points if p.use != "setup"]
    assert [p.index for p in measured] == list(range(1, 10))
    assert [p.index for p in pattern.pointing_points()] == [1, 2, 3, 5, 7, 8, 9]
    assert [p.index for p in pattern.backlash_points()] == [4, 5, 6, 7]
    by_index = {p.index: p for p in measured}
    for ccw, cw, axis in ((4, 5, "boom"), (6, 7, "dish")):
        a, b = by_index[ccw], by_index[cw]
        assert a.backlash_axis == b.backlash_axis == axis
        assert a.boom_offset_rad == pytest.approx(b.boom_offset_rad, abs=TIGHT)
        assert a.dish_offset_rad == pytest.approx(b.dish_offset_rad, abs=TIGHT)
        sides_a = {"boom": a.boom_side, "dish": a.dish_side}
        sides_b = {"boom": b.boom_side, "dish": b.dish_side}
        assert sides_a[axis] == -1 and sides_b[axis] == 1
        other = "dish" if axis == "boom" else "boom"
        assert sides_a[other] == sides_b[other] == 1
    assert all(p.boom_side == p.dish_side == 1 for p in pattern.pointing_points())
    assert all(c.command.mode == "position" for p in measured for c in p.commands)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_revised_pattern_keeps_pointing_data_on_one_side_of_hysteresis(seed: int) -> None:
    """Fig. 7: at 1, 2, 3, 5, 7, 8, 9 both backlash stages of both axes are engaged cw."""
    pattern = revised_backlash_pattern(EXPECTED_BOOM, EXPECTED_DISH)
    aps = random_aps(seed, null_boom=0.4 * DEG, null_dish=-0.2 * DEG)
    states = dict()
    for point, state in zip(pattern.points, execute(pattern, aps), strict=False):
        if point.use != "setup":
            states[point.index] = state
    for index in (1, 2, 3, 5, 7, 8, 9):
        _, _, boom_bl, dish_bl = states[index]
        assert (boom_bl.internal_side, boom_bl.structural_side) == (1, 1)
        assert (dish_bl.internal_side, dish_bl.structural_side) == (1, 1)
    # backlash pairs: same shaft angle, antenna differs by exactly the structural gap
    boom4, _, _, _ = states[4]
    boom5, _, _, _ = states[5]
    assert boom4.shaft_rad == pytest.approx(boom5.shaft_rad, abs=TIGHT)
    assert boom4.antenna_rad - boom5.antenna_rad == pytest.approx(STRUCTURAL_BACKLASH_BOOM_RAD, abs=TIGHT)
    _, dish6, _, _ = states[6]
    _, dish7, _, _ = states[7]
    assert dish6.shaft_rad == pytest.approx(dish7.shaft_rad, abs=TIGHT)
    assert dish6.antenna_rad - dish7.antenna_rad == pytest.approx(STRUCTURAL_BACKLASH_DISH_RAD, abs=TIGHT)
    # Position Mode: the shaft is on the commanded grid point whatever the internal backlash
    for index, (boom, dish, _, _) in states.items():
        point = next(p for p in pattern.points if p.index == index)
        boom_cmd, dish_cmd = pattern.commanded_angles_rad(point)
        assert boom.commanded_target_rad == pytest.approx(boom_cmd, abs=1e-11)
        assert dish.commanded_target_rad == pytest.approx(dish_cmd, abs=1e-11)


# ------------------------------------------------------------ timing and scale
@pytest.mark.parametrize("builder", [initial_box_pattern, revised_backlash_pattern])
def test_slots_on_three_minute_centres_and_about_forty_minutes(builder) -> None:
    pattern = builder(EXPECTED_BOOM, EXPECTED_DISH)
    starts = np.array(pattern.slot_start_times_s(1000.0))
    np.testing.assert_allclose(np.diff(starts), SLEW_CENTRE_SPACING_S, atol=TIGHT)
    assert pattern.duration_s == pytest.approx(CALIBRATION_DURATION_S, rel=0.2)
    assert all(p.commands_end_s <= 15.0 for p in pattern.points)  # slews leave ~2.5 min of each slot
    windows = pattern.nominal_slew_windows(1000.0)
    assert all(start >= 1000.0 and stop >= start for start, stop in windows)


def test_nominal_durations_bound_the_real_slews() -> None:
    pattern = revised_backlash_pattern(EXPECTED_BOOM, EXPECTED_DISH)
    aps = random_aps(9)
    for cmd in pattern.timed_commands(0.0):
        aps.advance_to(cmd.time_s)
        duration = aps.command(cmd.command)
        if cmd.nominal_end_s is not None:
            assert cmd.time_s + duration <= cmd.nominal_end_s + TIGHT


def test_scale_option_and_grid_checks() -> None:
    small = revised_backlash_pattern(EXPECTED_BOOM, EXPECTED_DISH, half_size_rad=0.5 * DEG)
    point3 = next(p for p in small.points if p.index == 3)
    assert point3.boom_offset_rad + EXPECTED_BOOM - small.centre_boom_rad == pytest.approx(0.5 * DEG, abs=TIGHT)
    box = initial_box_pattern(EXPECTED_BOOM, EXPECTED_DISH, half_size_rad=10 * INCREMENTAL_STEP_RAD)
    assert box.points[3].commands[0].command.steps == 10
    reversal = next(p for p in box.points if p.index == 4)
    assert reversal.commands[0].command.steps == 10 + REVERSAL_EXTRA_STEPS
    with pytest.raises(ConfigError, match="half_size_rad"):
        revised_backlash_pattern(EXPECTED_BOOM, EXPECTED_DISH, half_size_rad=0.6 * DEG)
    with pytest.raises(ConfigError, match="half_size_rad"):
        initial_box_pattern(EXPECTED_BOOM, EXPECTED_DISH, half_size_rad=0.7 * DEG)
    with pytest.raises(ConfigError, match="dish angle .* outside"):
        revised_backlash_pattern(EXPECTED_BOOM, -4.0 * DEG)
    with pytest.raises(ConfigError, match="finite"):
        initial_box_pattern(float("nan"), EXPECTED_DISH)
    assert small.centre_boom_rad / POSITION_MODE_RESOLUTION_RAD == pytest.approx(
        round(small.centre_boom_rad / POSITION_MODE_RESOLUTION_RAD), abs=1e-9
    )
    assert ACTUATOR_BACKLASH_RAD < 0.5 * DEG


def test_shortened_variant() -> None:
    full = revised_backlash_pattern(EXPECTED_BOOM, EXPECTED_DISH)
    short = shortened(full, n_points=5, dwell_s=30.0)
    assert [p.index for p in short.points if p.use != "setup"] == [1, 2, 3, 4, 5]
    assert short.duration_s == pytest.approx(7 * 30.0)
    execute(short, random_aps(5))  # still executable: no busy refusals
    with pytest.raises(ConfigError, match="after the dwell"):
        shortened(full, n_points=9, dwell_s=5.0)
