"""Tests of the emulated world (hga_pointing/sim/world.py)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hga_pointing.config import Truth
from hga_pointing.constants import DEG, SECONDS_PER_DAY
from hga_pointing.errors import ConfigError
from hga_pointing.estimation.measurement import Observation, expected_signal_dbm
from hga_pointing.model.attitude import null_offsets_rad
from hga_pointing.model.compensation import compensated_angles
from hga_pointing.model.error_model import Z11
from hga_pointing.model.pointing import Solution, direction_in_n, nominal_solutions
from hga_pointing.sim import seeds
from hga_pointing.sim.world import (
    Z11_PASS_MARGIN_S,
    Navigation,
    TruthSignal,
    WorldConfig,
    initial_gimbal_angles,
    make_agc_receivers,
    make_aps,
    make_attitude,
    true_z11_offset_dbm,
    z11_calibration_at,
    z11_pass_number,
)


@pytest.fixture(scope="module")
def navigation(world: WorldConfig) -> Navigation:
    return Navigation(world)


def test_load_reads_every_shipped_file(world: WorldConfig) -> None:
    assert world.schedule.numbers == (1, 2, 4, 5, 7, 8, 9, 10, 11)
    assert world.truth.z_si[6] == pytest.approx(15.0e-3, rel=1e-12)  # z7 = 15.0 mrad
    assert world.prior_mean[9] == pytest.approx(90.899, rel=1e-12)
    assert math.sqrt(world.prior_cov[6, 6]) == pytest.approx(13.1e-3, rel=1e-12)
    assert world.noise_sigma_db == pytest.approx(math.hypot(0.14, 0.1), rel=1e-12)
    assert set(world.sources) == {"truth", "schedule", "prior", "models", "mission", "faults"}
    assert world.faults.downlink_outages == ()  # the shipped faults.yaml injects none
    assert all(Path(p).name == f"{k}.yaml" for k, p in world.sources.items())


def test_load_names_the_broken_file(tmp_path: Path) -> None:
    broken = tmp_path / "truth.yaml"
    broken.write_text("z4_mrad: [1,\n")
    with pytest.raises(ConfigError, match=r"truth\.yaml: malformed YAML"):
        WorldConfig.load(truth=broken)
    unknown = tmp_path / "other.yaml"
    unknown.write_text("z42_mrad: 1.0\n")
    with pytest.raises(ConfigError, match=r"other\.yaml: z42_mrad: unknown key"):
        WorldConfig.load(truth=unknown)


def test_with_seed_and_with_truth_copy(world: WorldConfig) -> None:
    other = world.with_seed(17)
    assert other.seed == 17 and world.seed == 0 and other.truth is world.truth
    drawn = Truth(np.zeros(11), {1: 0.5}, 1.0)
    replaced = world.with_truth(drawn)
    assert replaced.truth is drawn and replaced.sources["truth"] == "drawn"
    assert world.sources["truth"] != "drawn"


def test_navigation_record(world: WorldConfig) -> None:
    navigation = Navigation(world)
    first = navigation.record(19.0 * SECONDS_PER_DAY)
    second = navigation.record(19.0 * SECONDS_PER_DAY + 10.0)
    assert (first.sequence, second.sequence) == (1, 2)
    assert first.days_from_launch == pytest.approx(19.0, abs=1e-12)
    assert np.linalg.norm(first.earth_unit_a_array) == pytest.approx(1.0, abs=1e-12)
    assert first.predicted_x_level_dbm == pytest.approx(float(world.link.predicted_x_dbm(first.earth_range_m)),
                                                        abs=1e-12)
    # the range grows through the cruise: the predicted level falls
    late = navigation.record(137.0 * SECONDS_PER_DAY)
    assert late.earth_range_m > first.earth_range_m
    assert late.predicted_x_level_dbm < first.predicted_x_level_dbm


@pytest.mark.parametrize("day, boom_off_deg, dish_off_deg", [(19.0, 0.0, 0.0), (62.0, 0.6, -0.4), (119.0, -0.9, 0.7)])
def test_truth_signal_is_the_observation_equation_at_the_true_z(world: WorldConfig, navigation: Navigation,
                                                               day: float, boom_off_deg: float,
                                                               dish_off_deg: float) -> None:
    nav = navigation.record(day * SECONDS_PER_DAY)
    truth = TruthSignal(world)
    z = np.array(world.truth.z_si, dtype=float)
    solution = Solution.PRIMARY if day < 111.0 else Solution.SECONDARY
    aim = compensated_angles(z, world.mounting, nav.earth_unit_a_array, nav.beta_s_rad, solution)
    boom_antenna = aim.boom_rad + z[6] + boom_off_deg * DEG  # antenna angle = pot frame + null
    dish_antenna = aim.dish_rad + z[8] + dish_off_deg * DEG
    offsets = null_offsets_rad(z, nav.beta_s_rad)
    limit_cycle = np.array([1.1e-3, -0.7e-3, 0.4e-3])
    true_attitude = tuple(float(v) for v in limit_cycle + offsets)
    z11_offset = -0.6
    levels = truth.levels_dbm(nav, z11_offset, true_attitude, boom_antenna, dish_antenna)
    obs = Observation(nav.time_s, 0.0, boom_antenna - z[6], dish_antenna - z[8], *(float(v) for v in limit_cycle),
                      earth_unit_a=nav.earth_unit_a, beta_s_rad=nav.beta_s_rad)
    z[Z11] = float(world.link.predicted_x_dbm(nav.earth_range_m)) + z11_offset
    assert levels["X"] == pytest.approx(expected_signal_dbm(z, obs, world.mounting), abs=1e-9)
    if boom_off_deg == 0.0:
        # on the modelled boresight the level is the link level (to the limit-cycle's effect, < 0.05 dB)
        assert levels["X"] == pytest.approx(z[Z11], abs=0.05)
    assert levels["S"] < float(world.link.predicted_s_dbm(nav.earth_range_m)) + z11_offset + 1e-9


def test_z11_calibration_at_picks_the_station_pass(world: WorldConfig) -> None:
    schedule = world.schedule
    day = SECONDS_PER_DAY
    assert z11_calibration_at(schedule, 0.0) is None
    assert z11_calibration_at(schedule, 19.0 * day - Z11_PASS_MARGIN_S - 1.0) is None
    assert z11_calibration_at(schedule, 19.0 * day - Z11_PASS_MARGIN_S + 1.0) == 1
    assert z11_calibration_at(schedule, 19.0 * day) == 1
    assert z11_calibration_at(schedule, 34.0 * day) == 1
    assert z11_calibration_at(schedule, 35.0 * day) == 2
    assert z11_calibration_at(schedule, 111.0 * day) == 7  # 7 and 8 share the pass
    assert z11_calibration_at(schedule, 111.0 * day + 5000.0) == 7
    assert z11_calibration_at(schedule, 119.0 * day) == 9
    assert z11_calibration_at(schedule, 147.0 * day) == 11
    assert [z11_pass_number(schedule, n) for n in schedule.numbers] == [1, 2, 4, 5, 7, 7, 9, 10, 11]
    with pytest.raises(ConfigError, match="no calibration number 3"):
        z11_pass_number(schedule, 3)


def test_true_z11_offset_from_the_file_or_drawn(world: WorldConfig) -> None:
    assert true_z11_offset_dbm(world, 1) == 0.3
    assert true_z11_offset_dbm(world, 10) == 1.2
    bare = world.with_truth(Truth(world.truth.z_si, {}, 1.0))
    drawn = true_z11_offset_dbm(bare, 4)
    assert drawn == true_z11_offset_dbm(bare, 4)  # the truth stream keyed by calibration number
    assert drawn == float(seeds.generator(0, "truth", 4).normal(0.0, 1.0))
    assert drawn != true_z11_offset_dbm(bare, 5)
    assert true_z11_offset_dbm(bare.with_seed(1), 4) != drawn


def test_initial_gimbal_angles_are_the_nominal_primary(world: WorldConfig, navigation: Navigation) -> None:
    nav = navigation.record(0.0)
    primary, _ = nominal_solutions(direction_in_n(world.mounting, nav.earth_unit_a_array))
    assert initial_gimbal_angles(world, nav) == (primary.boom_rad, primary.dish_rad)


def test_emulators_are_seeded_per_component(world: WorldConfig) -> None:
    def aps_state(w: WorldConfig):
        aps = make_aps(w, 1.5, 0.4, 0.0)
        return aps.boom.backlash_state(), aps.dish.backlash_state(), aps.pot_angles_rad()

    assert aps_state(world) == aps_state(world.with_seed(0))
    assert aps_state(world) != aps_state(world.with_seed(1))
    boom, dish, pots = aps_state(world)
    assert boom != dish  # independent streams per axis
    # pots read shaft - null (z7, z9), to the 0.04 deg fine-pot resolution
    assert pots[0] == pytest.approx(1.5 - world.truth.z_si[6], abs=0.021 * DEG)
    assert pots[1] == pytest.approx(0.4 - world.truth.z_si[8], abs=0.021 * DEG)

    def attitude_after(w: WorldConfig):
        attitude = make_attitude(w, 0.0)
        attitude.advance_to(600.0)
        return attitude.limit_cycle_angles()

    assert attitude_after(world) == attitude_after(world.with_seed(0))
    assert attitude_after(world) != attitude_after(world.with_seed(2))


def test_agc_receivers_restart_with_their_own_noise(world: WorldConfig) -> None:
    def samples(restart: int, band: str) -> list[float]:
        receiver = make_agc_receivers(world, 100.0, restart)[band]
        out = [receiver.step(-130.0) for _ in range(60)]
        return [s.signal_dbm for s in out if s is not None]

    first = samples(0, "X")
    assert len(first) == 60 // round(world.models.agc.averaging_s / world.models.agc.step_s)
    assert first == samples(0, "X")
    assert first != samples(1, "X")
    assert first != samples(0, "S")
    receivers = make_agc_receivers(world, 100.0, 0)
    assert set(receivers) == {"X", "S"}
    assert receivers["X"].time_s == 100.0
