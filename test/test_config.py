"""Tests of hga_pointing.config: the shipped files load, and every malformed input is refused.

Each refusal must raise ConfigError naming the file and the key path.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.stats import chi2

from hga_pointing import config
from hga_pointing.config import (
    DownlinkOutage,
    Faults,
    Pattern,
    ResetPolicy,
    default_config_dir,
    load_faults,
    load_mission,
    load_models,
    load_prior,
    load_schedule,
    load_truth,
)
from hga_pointing.constants import (
    ACTUATOR_BACKLASH_RAD,
    AGC_AVERAGING_S,
    AGC_TRANSIENT_MAX_S,
    ANTENNA_NOISE_DB,
    DEG,
    FLIP_FLOP_DAY,
    INCREMENTAL_STEP_RAD,
    LIMIT_CYCLE_DEADBAND_RAD,
    MERCURY_ENCOUNTER_DAY,
    PATTERN_MODEL_RESIDUAL_DB,
    POSITION_MODE_RESOLUTION_RAD,
    STRUCTURAL_BACKLASH_BOOM_RAD,
    STRUCTURAL_BACKLASH_DISH_RAD,
    VENUS_ENCOUNTER_DAY,
    Z11_PRIOR_VARIANCE_DBM2,
)
from hga_pointing.errors import ConfigError
from hga_pointing.model.error_model import PARAMETERS, from_table_units
from hga_pointing.model.pointing import Solution

CONFIG_DIR = default_config_dir()

# Table 3, "A Priori" columns: (initial value, 1-sigma) in Table 3 units.
TABLE_3_A_PRIORI = [
    (0.0, 1.5), (0.0, 1.5), (0.0, 0.3), (0.0, 3.1), (0.0, 6.6), (0.0, 3.1),
    (0.0, 13.1), (0.0, 3.5), (0.0, 3.1), (90.899, 0.010), (0.0, 1.0),
]
# Table A1 (calibration, day from launch, solution).
TABLE_A1 = [
    (1, 19, "primary"), (2, 35, "primary"), (4, 62, "primary"), (5, 73, "primary"),
    (7, 111, "primary"), (8, 111, "secondary"), (9, 119, "secondary"),
    (10, 129, "secondary"), (11, 137, "secondary"),
]


def shipped(name: str) -> dict:
    """The shipped file's document, for tests to mutate."""
    return yaml.safe_load((CONFIG_DIR / name).read_text(encoding="utf-8"))


def write(tmp_path: Path, name: str, document: object) -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    return path


def refusal(path: Path, key: str, detail: str) -> str:
    """Regex matching '<path>: <key>: <detail>'."""
    return f"{re.escape(str(path))}: {re.escape(key)}: {detail}"


# --- shipped files ---------------------------------------------------------------


def test_default_config_dir_is_the_source_tree_config() -> None:
    assert CONFIG_DIR == Path(config.__file__).resolve().parents[2] / "config"
    assert (CONFIG_DIR / "prior.yaml").is_file()


def test_prior_matches_table_3_exactly() -> None:
    mean_si, cov_si = load_prior()
    expected_mean = from_table_units(np.array([v for v, _ in TABLE_3_A_PRIORI]))
    expected_sigma = from_table_units(np.array([s for _, s in TABLE_3_A_PRIORI]))
    assert mean_si.shape == (11,) and cov_si.shape == (11, 11)
    np.testing.assert_array_equal(mean_si, expected_mean)
    np.testing.assert_allclose(np.sqrt(np.diag(cov_si)), expected_sigma, rtol=1e-15, atol=0.0)
    np.testing.assert_array_equal(cov_si - np.diag(np.diag(cov_si)), np.zeros((11, 11)))
    assert cov_si[10, 10] == Z11_PRIOR_VARIANCE_DBM2


def test_prior_correlation_builds_the_covariance(tmp_path: Path) -> None:
    document = shipped("prior.yaml")
    correlation = np.eye(11)
    correlation[0, 3] = correlation[3, 0] = 0.5
    document["correlation"] = correlation.tolist()
    _, cov_si = load_prior(write(tmp_path, "prior.yaml", document))
    assert cov_si[0, 3] == pytest.approx(0.5 * 1.5e-3 * 3.1e-3, rel=1e-12)
    np.testing.assert_allclose(cov_si, cov_si.T, rtol=0.0, atol=0.0)


def test_truth_is_plausible_under_the_prior() -> None:
    truth = load_truth()
    mean_si, cov_si = load_prior()
    deviation = (truth.z_si - mean_si)[:10]
    sigma = np.sqrt(np.diag(cov_si))[:10]
    assert np.all(np.abs(deviation / sigma) <= 2.5)
    chi_square = float(deviation @ np.linalg.solve(cov_si[:10, :10], deviation))
    assert chi_square < chi2.ppf(0.99, df=10)
    assert truth.z_si[10] == 0.0


def test_truth_offsets_from_file_and_drawn_from_the_seed() -> None:
    truth = load_truth()
    assert truth.z11_offset_for(1) == 0.3
    np.testing.assert_array_equal(truth.z_for_calibration(1)[:10], truth.z_si[:10])
    assert truth.z_for_calibration(1)[10] == 0.3
    first = truth.z11_offset_for(3, np.random.default_rng(7))
    second = truth.z11_offset_for(3, np.random.default_rng(7))
    assert first == second
    with pytest.raises(ConfigError, match=r"z11_offset_dbm\.3: not in the file"):
        truth.z11_offset_for(3)
    filled = truth.with_offsets_drawn([1, 3, 6], np.random.default_rng(7))
    assert filled.z11_offset_dbm[1] == 0.3
    assert filled.z11_offset_dbm[3] == pytest.approx(first, abs=0.0)


def test_truth_missing_keys_take_the_shipped_values(tmp_path: Path) -> None:
    path = write(tmp_path, "truth.yaml", {"z7_mrad": 30.0})
    truth = load_truth(path)
    default = load_truth()
    assert truth.z_si[6] == pytest.approx(0.030, abs=1e-15)
    np.testing.assert_array_equal(np.delete(truth.z_si, 6), np.delete(default.z_si, 6))
    assert truth.z11_offset_dbm == default.z11_offset_dbm


def test_schedule_is_table_a1() -> None:
    schedule = load_schedule()
    rows = [(c.number, c.day_from_launch, c.solution.value) for c in schedule.calibrations]
    assert rows == [(n, float(d), s) for n, d, s in TABLE_A1]
    patterns = {c.number: c.pattern for c in schedule.calibrations}
    assert patterns[1] is patterns[2] is Pattern.INITIAL_BOX
    assert all(patterns[n] is Pattern.REVISED_BACKLASH for n in (4, 5, 7, 8, 9, 10, 11))
    assert schedule.events.launch_day == 0.0
    assert schedule.events.venus_day == VENUS_ENCOUNTER_DAY
    assert schedule.events.flip_flop_day == FLIP_FLOP_DAY
    assert schedule.events.mercury_day == MERCURY_ENCOUNTER_DAY
    assert schedule.calibration(8).solution is Solution.SECONDARY
    assert schedule.calibration(11).time_from_launch_s == 137 * 86400.0
    with pytest.raises(ConfigError, match="no calibration number 3"):
        schedule.calibration(3)


def test_models_carry_the_memo_numbers() -> None:
    models = load_models()
    assert models.measurement_noise.antenna_noise_db == ANTENNA_NOISE_DB
    assert models.measurement_noise.pattern_residual_db == PATTERN_MODEL_RESIDUAL_DB
    assert models.agc.averaging_s == AGC_AVERAGING_S
    assert models.transient_rejection.post_margin_s == 2.0 * AGC_TRANSIENT_MAX_S
    assert models.limit_cycle.jet_rate_rad_per_s.roll == pytest.approx(10.0e-6, rel=1e-15)
    assert models.limit_cycle.deadband_rad == pytest.approx(LIMIT_CYCLE_DEADBAND_RAD, rel=1e-15)
    assert models.backlash.internal_rad == pytest.approx(ACTUATOR_BACKLASH_RAD, rel=1e-15)
    assert models.backlash.structural_boom_rad == pytest.approx(STRUCTURAL_BACKLASH_BOOM_RAD, rel=1e-15)
    assert models.backlash.structural_dish_rad == pytest.approx(STRUCTURAL_BACKLASH_DISH_RAD, rel=1e-15)
    # Table 4: S residual = X residual + 0.22 deg.
    assert math.degrees(models.boresight.s_band_separation_rad) == pytest.approx(0.22, abs=0.005)
    assert models.filter.gate_sigma == 5.0
    assert models.flip_flop_reset.policy is ResetPolicy.COMPENSATION_ONLY
    assert models.flip_flop_reset.covariance_indices == (3, 4, 5, 6, 7, 8)


def test_mission_loads_clock_and_cone(tmp_path: Path) -> None:
    path = write(tmp_path, "mission.yaml", {"hga": {"clock_alpha_deg": 30, "cone_beta_deg": 100.0},
                                            "other_section": {"kept": True}})
    mounting = load_mission(path)
    assert mounting.clock_alpha_rad == pytest.approx(30 * DEG, rel=1e-15)
    assert mounting.cone_beta_rad == pytest.approx(100 * DEG, rel=1e-15)
    if (CONFIG_DIR / "mission.yaml").is_file():
        load_mission()


# --- refusals: YAML, keys, types ----------------------------------------------------


def test_malformed_yaml(tmp_path: Path) -> None:
    path = tmp_path / "prior.yaml"
    path.write_text("z1_mrad: {value: 0.0, sigma: [1.5\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=f"{re.escape(str(path))}: malformed YAML"):
        load_prior(path)


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "absent.yaml"
    with pytest.raises(ConfigError, match=f"{re.escape(str(path))}: cannot read"):
        load_schedule(path)


def test_duplicated_yaml_key(tmp_path: Path) -> None:
    text = (CONFIG_DIR / "prior.yaml").read_text(encoding="utf-8") + "\nz4_mrad: {value: 1.0, sigma: 3.1}\n"
    path = tmp_path / "prior.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError, match=f"{re.escape(str(path))}: malformed YAML.*duplicated key 'z4_mrad'"):
        load_prior(path)


def test_top_level_must_be_a_mapping(tmp_path: Path) -> None:
    path = write(tmp_path, "models.yaml", [1, 2])
    with pytest.raises(ConfigError, match=refusal(path, "<top level>", "must be a mapping")):
        load_models(path)


@pytest.mark.parametrize(
    ("mutate", "key", "detail"),
    [
        (lambda d: d.update(z12_mrad={"value": 0.0, "sigma": 1.0}), "z12_mrad", "unknown key"),
        (lambda d: d.pop("z5_mrad"), "z5_mrad", "missing required key"),
        (lambda d: d["z4_mrad"].update(sigma=-1), "z4_mrad.sigma", "must be > 0, got -1"),
        (lambda d: d["z4_mrad"].update(sigma=0), "z4_mrad.sigma", "must be > 0, got 0"),
        (lambda d: d["z2_mrad"].update(value=True), "z2_mrad.value", "must be a number, got bool"),
        (lambda d: d["z2_mrad"].update(value="1.0"), "z2_mrad.value", "must be a number, got str"),
        (lambda d: d["z2_mrad"].update(value=float("nan")), "z2_mrad.value", "must be finite"),
        (lambda d: d["z7_mrad"].update(value=250.0), "z7_mrad.value", "must be <= 100"),
        (lambda d: d["z10_per_rad"].update(value=-90.0), "z10_per_rad.value", "must be > 0"),
        (lambda d: d["z11_dbm"].update(offset=1.0), "z11_dbm.offset", "unknown key"),
        (lambda d: d["z11_dbm"].pop("sigma"), "z11_dbm.sigma", "missing required key"),
        (lambda d: d.update(z3_mrad=0.3), "z3_mrad", "must be a mapping"),
    ],
)
def test_prior_refusals(tmp_path: Path, mutate, key: str, detail: str) -> None:
    document = shipped("prior.yaml")
    mutate(document)
    path = write(tmp_path, "prior.yaml", document)
    with pytest.raises(ConfigError, match=refusal(path, key, detail)):
        load_prior(path)


def test_int_is_fine_for_a_float(tmp_path: Path) -> None:
    document = shipped("prior.yaml")
    document["z7_mrad"] = {"value": 1, "sigma": 13}
    mean_si, cov_si = load_prior(write(tmp_path, "prior.yaml", document))
    assert mean_si[6] == pytest.approx(1e-3, abs=1e-18)
    assert cov_si[6, 6] == pytest.approx(13e-3**2, rel=1e-12)


def _correlation_with(entries: dict[tuple[int, int], float]) -> list[list[float]]:
    matrix = np.eye(11)
    for (i, j), value in entries.items():
        matrix[i, j] = value
    return matrix.tolist()


@pytest.mark.parametrize(
    ("correlation", "key", "detail"),
    [
        (_correlation_with({(0, 1): 0.3, (1, 0): 0.2}), "correlation[0][1]", "not symmetric"),
        (_correlation_with({(0, 1): 0.99, (1, 0): 0.99, (0, 2): 0.99, (2, 0): 0.99,
                            (1, 2): -0.99, (2, 1): -0.99}), "correlation", "not positive definite"),
        (_correlation_with({(4, 4): 0.9}), "correlation[4][4]", "diagonal must be 1"),
        (_correlation_with({(0, 1): 1.5, (1, 0): 1.5}), "correlation[0][1]", "must be <= 1"),
        (np.eye(10).tolist(), "correlation", "must be a list of 11 rows"),
        ([[1.0] * 11] + np.eye(11)[1:, :10].tolist(), "correlation[1]", "must be a list of 11 numbers"),
    ],
)
def test_correlation_refusals(tmp_path: Path, correlation: list, key: str, detail: str) -> None:
    document = shipped("prior.yaml")
    document["correlation"] = correlation
    path = write(tmp_path, "prior.yaml", document)
    with pytest.raises(ConfigError, match=refusal(path, key, detail)):
        load_prior(path)


@pytest.mark.parametrize(
    ("document", "key", "detail"),
    [
        ({"z13_mrad": 1.0}, "z13_mrad", "unknown key"),
        ({"z1_mrad": False}, "z1_mrad", "must be a number, got bool"),
        ({"z10_per_rad": 0.0}, "z10_per_rad", "must be > 0"),
        ({"z11_offset_dbm": {1: "loud"}}, "z11_offset_dbm.1", "must be a number"),
        ({"z11_offset_dbm": {0: 0.1}}, "z11_offset_dbm.0", "must be >= 1"),
        ({"z11_offset_dbm": {"one": 0.1}}, "z11_offset_dbm.one", "must be an integer"),
        ({"z11_offset_dbm": [0.1]}, "z11_offset_dbm", "must be a mapping"),
        ({"z11_offset_sigma_dbm": -1.0}, "z11_offset_sigma_dbm", "must be > 0"),
    ],
)
def test_truth_refusals(tmp_path: Path, document: dict, key: str, detail: str) -> None:
    path = write(tmp_path, "truth.yaml", document)
    with pytest.raises(ConfigError, match=refusal(path, key, detail)):
        load_truth(path)


def _calibration(number: int, day: float, solution: str = "primary", pattern: str = "revised_backlash") -> dict:
    return {"number": number, "day_from_launch": day, "solution": solution, "pattern": pattern}


@pytest.mark.parametrize(
    ("mutate", "key", "detail"),
    [
        (lambda d: d["calibrations"].append(_calibration(5, 140, "secondary")), "calibrations[9].number",
         "duplicated calibration number 5"),
        (lambda d: d["calibrations"].insert(2, _calibration(3, 10)), "calibrations[2].day_from_launch",
         "days must be non-decreasing"),
        (lambda d: d["calibrations"][0].update(solution="tertiary"), "calibrations[0].solution",
         "must be one of primary | secondary"),
        (lambda d: d["calibrations"][0].update(solution="secondary"), "calibrations[0].solution",
         "only the primary solution is possible before day 75"),
        (lambda d: d["calibrations"][8].update(solution="primary"), "calibrations[8].solution",
         "only the secondary solution is possible after day 135"),
        (lambda d: d["calibrations"][1].update(pattern="circle"), "calibrations[1].pattern", "must be one of"),
        (lambda d: d["calibrations"][1].update(day_from_launch=-3), "calibrations[1].day_from_launch",
         "must be >= 0"),
        (lambda d: d["calibrations"][1].update(number=2.0), "calibrations[1].number", "must be an integer"),
        (lambda d: d["calibrations"][1].update(number=True), "calibrations[1].number", "must be an integer"),
        (lambda d: d["calibrations"][1].pop("pattern"), "calibrations[1].pattern", "missing required key"),
        (lambda d: d["calibrations"][1].update(station="DSS-14"), "calibrations[1].station", "unknown key"),
        (lambda d: d["calibrations"][0].update(half_size_deg=0.75), "calibrations[0].half_size_deg",
         r"must be a positive multiple of 0.04 deg for initial_box, got 0.75"),
        (lambda d: d["calibrations"][2].update(half_size_deg=0.7), "calibrations[2].half_size_deg",
         r"must be a positive multiple of 0.125 deg for revised_backlash, got 0.7"),
        (lambda d: d["calibrations"][2].update(half_size_deg=2.0), "calibrations[2].half_size_deg",
         r"must be <= 1.8"),
        (lambda d: d.update(calibrations=[]), "calibrations", "must be a non-empty list"),
        (lambda d: d["events"].pop("venus"), "events.venus", "missing required key"),
        (lambda d: d["events"].update(jupiter=600), "events.jupiter", "unknown key"),
        (lambda d: d["events"].update(launch=3), "events.launch", r"must be 0 \(days count from launch\), got 3"),
        (lambda d: d["events"].update(flip_flop=40), "events.flip_flop", "must lie between day 75 and day 135"),
        (lambda d: d["events"].update(mercury=90), "events.mercury", "must come after venus"),
    ],
)
def test_schedule_refusals(tmp_path: Path, mutate, key: str, detail: str) -> None:
    document = shipped("schedule.yaml")
    mutate(document)
    path = write(tmp_path, "schedule.yaml", document)
    with pytest.raises(ConfigError, match=refusal(path, key, detail)):
        load_schedule(path)


@pytest.mark.parametrize(
    ("mutate", "key", "detail"),
    [
        (lambda d: d.pop("agc"), "agc", "missing required key"),
        (lambda d: d.update(thermal={}), "thermal", "unknown key"),
        (lambda d: d["agc"].pop("delay_s"), "agc.delay_s", "missing required key"),
        (lambda d: d["agc"].update(averaging_s=0), "agc.averaging_s", "must be > 0, got 0"),
        (lambda d: d["agc"].update(damping_ratio=1.5), "agc.damping_ratio", "must be <= 1"),
        (lambda d: d["agc"].update(threshold_dbm=20.0), "agc.threshold_dbm", "must be <= 0"),
        (lambda d: d["transient_rejection"].update(post_samples=-1), "transient_rejection.post_samples",
         "must be >= 0"),
        (lambda d: d["measurement_noise"].update(antenna_noise_db=-0.14),
         "measurement_noise.antenna_noise_db", "must be >= 0"),
        (lambda d: d["limit_cycle"].update(deadband_deg=True), "limit_cycle.deadband_deg",
         "must be a number, got bool"),
        (lambda d: d["limit_cycle"]["jet_rate_urad_per_s"].update(roll=0.0),
         "limit_cycle.jet_rate_urad_per_s.roll", "must be > 0"),
        (lambda d: d["limit_cycle"]["jet_rate_urad_per_s"].pop("yaw"),
         "limit_cycle.jet_rate_urad_per_s.yaw", "missing required key"),
        (lambda d: d["limit_cycle"]["disturbance_urad_per_s2"].update(pitch=-50.0),
         "limit_cycle.disturbance_urad_per_s2.pitch", "must be >= -10"),
        (lambda d: d["backlash"].update(internal_deg=-0.16), "backlash.internal_deg", "must be >= 0"),
        (lambda d: d["backlash"].update(structural_boom_deg=25.0), "backlash.structural_boom_deg", "must be <= 5"),
        (lambda d: d["boresight"].update(s_band_offset_x_mrad=500.0), "boresight.s_band_offset_x_mrad",
         "must be <= 50"),
        (lambda d: d["filter"].update(gate_sigma=-5.0), "filter.gate_sigma", "must be > 0"),
        (lambda d: d["filter"].update(iterations=2.5), "filter.iterations", "must be an integer"),
        (lambda d: d["filter"].update(iterations=0), "filter.iterations", "must be >= 1"),
        (lambda d: d["flip_flop_reset"].update(policy="some"), "flip_flop_reset.policy",
         "must be one of none | compensation_only | covariance | all"),
        (lambda d: d["flip_flop_reset"].update(covariance_parameters=["z4", "z99"]),
         "flip_flop_reset.covariance_parameters[1]", "must be one of z1"),
        (lambda d: d["flip_flop_reset"].update(covariance_parameters=["z4", "z4"]),
         "flip_flop_reset.covariance_parameters[1]", "duplicated parameter z4"),
        (lambda d: d["flip_flop_reset"].update(policy="covariance", covariance_parameters=[]),
         "flip_flop_reset.covariance_parameters", "must name at least one parameter"),
        (lambda d: d["budget"].update(map_gimbal_terms_to_geometry="yes"),
         "budget.map_gimbal_terms_to_geometry", "must be true or false"),
        (lambda d: d["budget"].update(structural_backlash_remaining_dish=1.2),
         "budget.structural_backlash_remaining_dish", "must be <= 1"),
        (lambda d: d["link"].update(x_band_constant_dbm=float("inf")), "link.x_band_constant_dbm", "must be finite"),
        (lambda d: d["profile"].update(x_band_updates_per_pass=0), "profile.x_band_updates_per_pass",
         "must be >= 1"),
    ],
)
def test_models_refusals(tmp_path: Path, mutate, key: str, detail: str) -> None:
    document = shipped("models.yaml")
    mutate(document)
    path = write(tmp_path, "models.yaml", document)
    with pytest.raises(ConfigError, match=refusal(path, key, detail)):
        load_models(path)


@pytest.mark.parametrize(
    ("document", "key", "detail"),
    [
        ({"other": 1}, "hga", "missing required key"),
        ({"hga": {"clock_alpha_deg": 30.0}}, "hga.cone_beta_deg", "missing required key"),
        ({"hga": {"clock_alpha_deg": "30", "cone_beta_deg": 100.0}}, "hga.clock_alpha_deg", "must be a number"),
        ({"hga": {"clock_alpha_deg": 30.0, "cone_beta_deg": 200.0}}, "hga.cone_beta_deg", "must be <= 180"),
        ({"hga": {"clock_alpha_deg": True, "cone_beta_deg": 100.0}}, "hga.clock_alpha_deg", "must be a number"),
        ({"hga": {"clock_alpha_deg": 30.0, "cone_beta_deg": float("inf")}}, "hga.cone_beta_deg", "must be finite"),
        ({"hga": {"clock_alpha_deg": 400.0, "cone_beta_deg": 100.0}}, "hga.clock_alpha_deg", "must be <= 360"),
        ({"hga": [1, 2]}, "hga", "must be a mapping"),
    ],
)
def test_mission_refusals(tmp_path: Path, document: dict, key: str, detail: str) -> None:
    path = write(tmp_path, "mission.yaml", document)
    with pytest.raises(ConfigError, match=refusal(path, key, detail)):
        load_mission(path)


def test_models_parameter_names_match_the_error_model() -> None:
    assert [p.name for p in PARAMETERS] == [f"z{i}" for i in range(1, 12)]
    assert config.PRIOR_KEYS[-2:] == ("z10_per_rad", "z11_dbm")


# --- faults.yaml -----------------------------------------------------------------


def test_shipped_faults_inject_nothing() -> None:
    assert load_faults() == Faults(())


def test_faults_load_outages_in_si(tmp_path: Path) -> None:
    path = write(tmp_path, "faults.yaml", {"downlink_outages": [
        {"start_days_from_launch": 19.5, "duration_s": 300}, {"start_days_from_launch": 20, "duration_s": 60.0}]})
    faults = load_faults(path)
    assert faults.downlink_outages == (DownlinkOutage(19.5 * 86400.0, 19.5 * 86400.0 + 300.0),
                                       DownlinkOutage(20 * 86400.0, 20 * 86400.0 + 60.0))


@pytest.mark.parametrize(
    ("outages", "key", "detail"),
    [
        ("none", "downlink_outages", "must be a list"),
        ([{"start_days_from_launch": 19.0}], "downlink_outages[0].duration_s", "missing required key"),
        ([{"start_days_from_launch": 19.0, "duration_s": 0.0}], "downlink_outages[0].duration_s", "must be > 0"),
        ([{"start_days_from_launch": -1.0, "duration_s": 5.0}], "downlink_outages[0].start_days_from_launch",
         "must be >= 0"),
        ([{"start_days_from_launch": 19.0, "duration_s": 5.0, "band": "X"}], "downlink_outages[0].band",
         "unknown key"),
        ([{"start_days_from_launch": 19.0, "duration_s": 86400.0}, {"start_days_from_launch": 19.5, "duration_s": 5}],
         "downlink_outages[1].start_days_from_launch", "must not begin before the previous outage ends"),
    ],
)
def test_faults_refusals(tmp_path: Path, outages: object, key: str, detail: str) -> None:
    path = write(tmp_path, "faults.yaml", {"downlink_outages": outages})
    with pytest.raises(ConfigError, match=refusal(path, key, detail)):
        load_faults(path)


def test_a_schedule_row_may_name_its_pattern_half_size_on_the_pattern_grid(tmp_path: Path) -> None:
    document = shipped("schedule.yaml")
    document["calibrations"][0]["half_size_deg"] = 0.6
    document["calibrations"][2]["half_size_deg"] = 0.875
    schedule = load_schedule(write(tmp_path, "schedule.yaml", document))
    assert schedule.calibrations[0].half_size_rad == 15 * INCREMENTAL_STEP_RAD
    assert schedule.calibrations[2].half_size_rad == 7 * POSITION_MODE_RESOLUTION_RAD
    assert schedule.calibrations[1].half_size_rad is None  # the pattern's default
