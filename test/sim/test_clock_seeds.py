"""Tests of the mission clock (hga_pointing/sim/clock.py) and the seeded streams (hga_pointing/sim/seeds.py)."""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest

from hga_pointing.constants import SECONDS_PER_DAY
from hga_pointing.errors import CommandError
from hga_pointing.sim import seeds
from hga_pointing.sim.clock import MissionClock

# --- clock ------------------------------------------------------------------------------


def test_tick_advances_by_the_step_and_stops_at_the_end() -> None:
    clock = MissionClock(now_s=0.0, step_s=0.5, end_s=1.2)
    assert [clock.tick() for _ in range(4)] == [0.5, 1.0, 1.2, 1.2]
    assert clock.finished
    assert clock.days_from_launch == pytest.approx(1.2 / 86400.0, rel=1e-15)


def test_jump_to_a_later_day() -> None:
    clock = MissionClock(now_s=100.0, step_s=1.0, end_s=147.0 * SECONDS_PER_DAY)
    assert clock.jump_to_days(19.0) == 19.0 * 86400.0
    assert clock.days_from_launch == 19.0
    assert not clock.finished
    assert clock.jump_to_days(147.0) == 147.0 * 86400.0  # the end itself is allowed
    assert clock.finished


@pytest.mark.parametrize("days, message", [
    (float("nan"), r"jump_to: days_from_launch must be finite, got nan"),
    (float("inf"), r"must be finite, got inf"),
    (10.0, r"jump_to: target day 10\.000000 is not later than now \(10\.000000\)"),
    (5.0, r"target day 5\.000000 is not later than now \(10\.000000\)"),
    (20.5, r"jump_to: target day 20\.500000 is beyond the end \(20\.000000\)"),
])
def test_jump_refusals_leave_the_clock_unchanged(days: float, message: str) -> None:
    clock = MissionClock(now_s=10.0 * SECONDS_PER_DAY, step_s=1.0, end_s=20.0 * SECONDS_PER_DAY)
    with pytest.raises(CommandError, match=message):
        clock.jump_to_days(days)
    assert clock.now_s == 10.0 * SECONDS_PER_DAY


@pytest.mark.parametrize("now, step, end, message", [
    (0.0, 0.0, 10.0, r"mission clock: step_s must be > 0, got 0\.0"),
    (0.0, float("nan"), 10.0, r"step_s must be > 0, got nan"),
    (-1.0, 1.0, 10.0, r"mission clock: start must be >= 0 s \(launch\), got -1\.0"),
    (5.0, 1.0, 4.0, r"mission clock: end_s 4\.0 must be >= start 5\.0"),
    (0.0, 1.0, float("inf"), r"end_s inf must be >= start 0\.0"),
])
def test_construction_refusals(now: float, step: float, end: float, message: str) -> None:
    with pytest.raises(CommandError, match=message):
        MissionClock(now_s=now, step_s=step, end_s=end)


# --- seeds --------------------------------------------------------------------------------


def test_component_keys_are_stable_crc32() -> None:
    assert seeds.component_key("truth") == zlib.crc32(b"truth")
    assert seeds.component_key("monte_carlo") == zlib.crc32(b"monte_carlo")
    assert len({seeds.component_key(c) for c in seeds.COMPONENTS}) == len(seeds.COMPONENTS)
    with pytest.raises(KeyError, match=r"unknown random-stream component 'agc_k'; known: truth, attitude"):
        seeds.component_key("agc_k")


def test_generator_is_reproducible() -> None:
    a = seeds.generator(7, "attitude").normal(size=5)
    b = seeds.generator(7, "attitude").normal(size=5)
    np.testing.assert_array_equal(a, b)
    expected = np.random.default_rng(
        np.random.SeedSequence(entropy=7, spawn_key=(zlib.crc32(b"attitude"),))).normal(size=5)
    np.testing.assert_array_equal(a, expected)
    np.testing.assert_array_equal(seeds.generator(7, "truth", 4).normal(size=3),
                                  seeds.generator(7, "truth", 4).normal(size=3))


def test_streams_differ_per_seed_component_and_subkey() -> None:
    draws = {
        "base": seeds.generator(3, "agc_x", 0).normal(size=4000),
        "seed": seeds.generator(4, "agc_x", 0).normal(size=4000),
        "component": seeds.generator(3, "agc_s", 0).normal(size=4000),
        "subkey": seeds.generator(3, "agc_x", 1).normal(size=4000),
        "no subkey": seeds.generator(3, "agc_x").normal(size=4000),
    }
    names = list(draws)
    for i, first in enumerate(names):
        for second in names[i + 1:]:
            assert not np.array_equal(draws[first], draws[second]), (first, second)
            # independent: sample correlation of 4000 pairs within 4 sigma (1/sqrt(4000) = 0.016) of 0
            r = float(np.corrcoef(draws[first], draws[second])[0, 1])
            assert abs(r) < 4.0 / math.sqrt(4000.0), (first, second, r)
    # and each one is N(0, 1)
    for name, values in draws.items():
        assert abs(float(np.mean(values))) < 4.0 / math.sqrt(4000.0), name
        assert float(np.std(values)) == pytest.approx(1.0, abs=0.05), name


def test_one_component_does_not_shift_another() -> None:
    """Drawing more from one stream never changes another's numbers (per-component generators)."""
    lone = seeds.generator(0, "aps_dish").uniform(size=3)
    seeds.generator(0, "aps_boom").uniform(size=10_000)
    np.testing.assert_array_equal(seeds.generator(0, "aps_dish").uniform(size=3), lone)


def test_negative_seed_is_refused() -> None:
    with pytest.raises(ValueError, match=r"seed must be >= 0, got -1"):
        seeds.generator(-1, "truth")


# --- sim time seen through a lossy stream of stamps ---------------------------------------------

def test_elapsed_sim_time_counts_missed_stretches_but_not_jumps() -> None:
    """Stamps 1 s apart with holes up to 300 s (messages missed) all count; the jump does not."""
    from hga_pointing.sequencing.actions import SequencerConfig
    from hga_pointing.sim.clock import ElapsedSimTime

    seen = ElapsedSimTime(max_step_s=SequencerConfig(jump_threshold_s=600.0, lead_s=120.0).shortest_jump_s)
    assert seen.max_step_s == 480.0
    stamps = [1000.0, 1001.0, 1002.0, 1302.0, 1303.0]       # a 300 s hole: 303 s elapsed
    stamps += [1303.0 + 5 * 86400.0, 1304.0 + 5 * 86400.0]  # a five-day jump, then 1 s
    for stamp in stamps:
        seen.observe(stamp)
    assert seen.elapsed_s == pytest.approx(304.0, abs=1e-9)


def test_elapsed_sim_time_ignores_stamps_going_backwards_and_non_finite() -> None:
    from hga_pointing.sim.clock import ElapsedSimTime

    seen = ElapsedSimTime(max_step_s=480.0)
    for stamp in (10.0, 12.0, 11.0, math.nan, 13.0):
        seen.observe(stamp)
    assert seen.elapsed_s == pytest.approx(3.0, abs=1e-12)  # 10 -> 12 -> 13; 11 and NaN ignored
