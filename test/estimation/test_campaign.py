"""Tests of the offline campaign (hga_pointing/estimation/campaign.py).

One full default campaign (seed 0, the memo's schedule with full-length
patterns) runs once for the module; determinism and seeds are checked on
two-calibration campaigns with shortened patterns (6 points, 150-s dwell).
"""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

import numpy as np
import pytest
from scipy import stats

from hga_pointing.constants import INCREMENTAL_STEP_RAD
from hga_pointing.estimation import campaign
from hga_pointing.estimation.campaign import finish_reports, run_offline
from hga_pointing.model.error_model import N_PARAMS, PARAMETER_NAMES, to_table_units
from hga_pointing.records import StatusRecord
from hga_pointing.sequencing.actions import Phase, SequencerConfig
from hga_pointing.sim.world import Navigation, TruthSignal, WorldConfig

SHORT = SequencerConfig(shortened_points=6, shortened_dwell_s=150.0)
PARAMETERS = [f"z{k}" for k in range(1, 12)]
CALIBRATION_KEYS = {"number", "day", "estimate", "sigma", "truth", "nees", "ellipse_3sigma_semimajor_arcmin",
                    "boresight_error_deg", "worst_case_pointing_deg", "taught"}
NEES_999 = float(stats.chi2.ppf(0.999, N_PARAMS))
"""chi-square(11) 99.9% point, 31.26."""


@pytest.fixture(scope="module")
def full_run(world: WorldConfig) -> dict[str, Any]:
    """The default campaign, seed 0 (about 12 s)."""
    return run_offline(world).to_json()


def short_run(world: WorldConfig, seed: int) -> dict[str, Any]:
    run = run_offline(world.with_seed(seed), SHORT, max_calibrations=2)
    payload = run.to_json()
    payload.pop("wall_time_s")
    return payload


@pytest.fixture(scope="module")
def short_seed_0(world: WorldConfig) -> dict[str, Any]:
    return short_run(world, 0)


# --- determinism ------------------------------------------------------------------------------


def test_same_seed_gives_identical_numbers(world: WorldConfig, short_seed_0: dict[str, Any]) -> None:
    again = short_run(world, 0)
    assert json.dumps(again, sort_keys=True) == json.dumps(short_seed_0, sort_keys=True)
    assert [c["number"] for c in again["calibrations"]] == [1, 2]


def test_another_seed_gives_other_numbers(world: WorldConfig, short_seed_0: dict[str, Any]) -> None:
    other = short_run(world, 1)
    assert other["seed"] == 1
    assert [c["number"] for c in other["calibrations"]] == [1, 2]
    for a, b in zip(short_seed_0["calibrations"], other["calibrations"], strict=True):
        assert a["truth"]["z4"] == b["truth"]["z4"]  # same truth file
        assert a["estimate"]["z4"] != b["estimate"]["z4"]  # other noise, limit cycle, backlash states
        assert a["nees"] != b["nees"]


def test_short_campaign_reports(short_seed_0: dict[str, Any]) -> None:
    for cal in short_seed_0["calibrations"]:
        assert CALIBRATION_KEYS <= set(cal)
        assert cal["samples_used"] > 30 and cal["converged"]
    assert short_seed_0["calibrations"][-1]["residual_evaluated_at"] == "mercury"
    assert short_seed_0["calibrations"][0]["residual_evaluated_at"] == 2


def test_a_campaign_flies_and_reports_the_half_size_its_schedule_names(world: WorldConfig,
                                                                      short_seed_0: dict[str, Any]) -> None:
    """Calibration 1's box at 15 Incremental steps (0.60 deg) in place of Fig. 5's 18: reported,
    and a different pass (other slopes sampled), from the same seed."""
    first = dataclasses.replace(world.schedule.calibrations[0], half_size_rad=15 * INCREMENTAL_STEP_RAD)
    smaller = dataclasses.replace(world, schedule=dataclasses.replace(
        world.schedule, calibrations=(first, *world.schedule.calibrations[1:])))
    run = run_offline(smaller.with_seed(0), SHORT, max_calibrations=1).to_json()
    assert run["calibrations"][0]["half_size_deg"] == pytest.approx(0.60, abs=1e-12)
    assert short_seed_0["calibrations"][0]["half_size_deg"] == pytest.approx(0.72, abs=1e-12)
    assert run["calibrations"][0]["estimate"] != short_seed_0["calibrations"][0]["estimate"]


# --- the memo's must-show results (default campaign) ---------------------------------------------


def test_every_calibration_of_the_schedule_ran(full_run: dict[str, Any]) -> None:
    cals = full_run["calibrations"]
    assert [c["number"] for c in cals] == [1, 2, 4, 5, 7, 8, 9, 10, 11]
    assert [c["day"] for c in cals] == [19.0, 35.0, 62.0, 73.0, 111.0, 111.0, 119.0, 129.0, 137.0]
    assert [c["solution"] for c in cals] == ["primary"] * 5 + ["secondary"] * 4
    for cal in cals:
        assert cal["converged"] and cal["samples_used"] >= 100 and cal["degraded_points"] == []


def test_every_json_key_is_there(full_run: dict[str, Any]) -> None:
    for cal in full_run["calibrations"]:
        assert CALIBRATION_KEYS <= set(cal), CALIBRATION_KEYS - set(cal)
        for key in ("estimate", "sigma", "truth"):
            assert list(cal[key]) == PARAMETERS
        assert set(cal["worst_case_pointing_deg"]) == {"x", "s"}
        assert all(math.isfinite(v) for v in (cal["nees"], cal["ellipse_3sigma_semimajor_arcmin"],
                                              cal["boresight_error_deg"], *cal["worst_case_pointing_deg"].values()))
    assert {"a_priori", "encounters", "final", "memo"} <= set(full_run["summary"])
    assert set(full_run["summary"]["encounters"]) == {"venus", "mercury"}


def test_what_each_calibration_taught(full_run: dict[str, Any], world: WorldConfig) -> None:
    """Measured against the prior each pass started from; Table 3 shows z1 to z3 barely
    improving, and the box pattern cannot see z10 (about 0.05 dB per rad^-1 of k2)."""
    cals = full_run["calibrations"]
    prior_sigma = to_table_units(np.sqrt(np.diag(world.prior_cov)))
    first = cals[0]["taught"]
    for k, name in enumerate(PARAMETER_NAMES):  # the first pass starts from the Table 3 prior
        assert first["sigma_ratio"][name] == pytest.approx(cals[0]["sigma"][name] / prior_sigma[k], rel=1e-9)
    for cal in cals:
        taught = cal["taught"]
        assert {"z3", "z10"} <= set(taught["unobserved"]), (cal["number"], taught["unobserved"])
        assert "z11" not in taught["unobserved"] and taught["sigma_ratio"]["z11"] < 0.1
        assert all(r <= 1.0 + 1e-9 for r in taught["sigma_ratio"].values()), cal["number"]  # data never add doubt
        assert taught["joint_information_bits"] > 3.0, cal["number"]
        assert taught["unobserved"] == [n for n in PARAMETER_NAMES if taught["sigma_ratio"][n] > 0.9]


def test_final_estimates_lie_within_3_sigma_of_truth(full_run: dict[str, Any]) -> None:
    final = full_run["calibrations"][-1]
    for name in ("z4", "z5", "z6", "z7", "z8", "z9", "z10"):
        error = final["estimate"][name] - final["truth"][name]
        assert abs(error) < 3.0 * final["sigma"][name], (name, error, final["sigma"][name])


def test_nees_of_every_calibration_below_the_chi_square_999_point(full_run: dict[str, Any]) -> None:
    assert NEES_999 == pytest.approx(31.264, abs=1e-3)
    for cal in full_run["calibrations"]:
        assert 0.0 < cal["nees"] < NEES_999, (cal["number"], cal["nees"])


def test_error_ellipse_shrinks_from_a_priori_to_mercury(full_run: dict[str, Any]) -> None:
    summary = full_run["summary"]
    a_priori = summary["a_priori"]["ellipse_3sigma_semimajor_arcmin"]
    mercury = summary["encounters"]["mercury"]
    assert a_priori > 100.0  # memo Fig. 11: 141 arcmin
    assert mercury["from_calibration"] == 11 and mercury["day"] == 147.0
    assert mercury["ellipse_3sigma_semimajor_arcmin"] < 10.0
    assert summary["encounters"]["venus"]["from_calibration"] == 5


def test_worst_case_pointing_and_residual_error_at_the_end(full_run: dict[str, Any]) -> None:
    last = full_run["calibrations"][-1]
    summary = full_run["summary"]
    assert last["worst_case_pointing_deg"]["x"] < 1.0  # memo Table 4: 0.87 deg
    assert summary["final"]["worst_case_pointing_deg"] == last["worst_case_pointing_deg"]
    assert summary["a_priori"]["worst_case_pointing_deg"]["x"] > last["worst_case_pointing_deg"]["x"]
    assert summary["a_priori"]["residual_calibration_error_deg"] > 0.5
    assert summary["final"]["residual_calibration_error_deg"] < 0.1  # memo: 0.07 deg
    assert last["residual_evaluated_at"] == "mercury"


def test_external_backlash_found_with_the_revised_pattern(full_run: dict[str, Any], world: WorldConfig) -> None:
    cals = {c["number"]: c for c in full_run["calibrations"]}
    assert cals[1]["external_backlash_deg"] == {} and cals[2]["external_backlash_deg"] == {}
    boom_true = math.degrees(world.models.backlash.structural_boom_rad)
    dish_true = math.degrees(world.models.backlash.structural_dish_rad)
    for number in (4, 5, 9, 10, 11):
        found = cals[number]["external_backlash_deg"]
        sigma = cals[number]["external_backlash_sigma_deg"]
        assert abs(found["boom"] - boom_true) < 4.0 * sigma["boom"] + 0.01, (number, found, sigma)
        assert abs(found["dish"] - dish_true) < 4.0 * sigma["dish"] + 0.01, (number, found, sigma)


def test_finish_reports_of_nothing_is_empty(world: WorldConfig) -> None:
    assert finish_reports(world, TruthSignal(world), Navigation(world), [], []) == {}


# --- a downlink outage injected in sim time ---------------------------------------------

OUTAGE_AFTER_S, OUTAGE_S = 700.0, 200.0
"""Seven minutes into the shortened calibration 1, for 200 s: the link watch (30 s) declares the
loss, the pattern's commands of point 4 fall due inside it, so the recovery re-establishes the
backlash state and the pattern resumes at a later slot."""


class _WatchedLoop(campaign.GroundLoop):
    """The campaign's own ground loop, with every status and AGC record it saw kept for the test."""

    last: _WatchedLoop | None = None

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.statuses: list[Any] = []
        self.agc_times: list[float] = []
        self.gimbal_times: list[float] = []
        _WatchedLoop.last = self

    def tick(self, now_s: float, **kwargs: Any) -> list[Any]:
        out = super().tick(now_s, **kwargs)
        self.statuses += [o for o in out if isinstance(o, StatusRecord)]
        return out

    def feed_agc(self, record: Any) -> None:
        self.agc_times.append(record.time_s)
        super().feed_agc(record)

    def feed_gimbal(self, record: Any) -> None:
        self.gimbal_times.append(record.time_s)
        super().feed_gimbal(record)


def outage_world(world: WorldConfig) -> WorldConfig:
    import dataclasses

    from hga_pointing.config import DownlinkOutage, Faults

    start = world.schedule.calibrations[0].time_from_launch_s + OUTAGE_AFTER_S
    return dataclasses.replace(world.with_seed(3), faults=Faults((DownlinkOutage(start, start + OUTAGE_S),)))


def test_a_downlink_outage_pauses_degrades_and_resumes_the_pattern(world: WorldConfig,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(campaign, "GroundLoop", _WatchedLoop)
    faulty = outage_world(world)
    (outage,) = faulty.faults.downlink_outages
    run = run_offline(faulty, SHORT, max_calibrations=1)
    loop = _WatchedLoop.last
    assert loop is not None
    averaging_s = world.agc_config.averaging_s
    # Nothing the window holds reaches the ground; everything else does.
    assert not [t for t in loop.gimbal_times if outage.start_s <= t < outage.end_s]
    assert not [t for t in loop.agc_times if t > outage.start_s and t - averaging_s < outage.end_s]
    assert max(t for t in loop.gimbal_times if t < outage.start_s) == outage.start_s - 1.0
    assert min(t for t in loop.gimbal_times if t > outage.start_s) == outage.end_s
    # The link watch pauses the pattern once both streams have been silent for its timeout ...
    timeout_s = SHORT.link_timeout_s
    paused = [s for s in loop.statuses if s.phase == Phase.PAUSED]
    assert paused and all(s.message.startswith("link lost") for s in paused)
    assert outage.start_s + timeout_s < paused[0].time_s <= outage.start_s + timeout_s + 3.0
    assert outage.end_s <= paused[-1].time_s < outage.end_s + 2.0
    # ... recovers from the commands it could not send, and flies the pattern's last point.
    after = [s for s in loop.statuses if s.time_s > paused[-1].time_s]
    assert any("recovering from link outage" in s.message for s in after)
    resumed = [s for s in after if "pattern resumed at slot" in s.message]
    assert resumed and resumed[0].phase == Phase.PATTERN
    report = run.calibrations[0]
    slot_of = {s.point_index: s.time_s for s in reversed(loop.statuses) if s.phase == Phase.PATTERN}
    overlapped = [p for p in sorted(slot_of) if p and slot_of[p] < outage.end_s
                  and slot_of[p] + SHORT.shortened_dwell_s > outage.start_s]
    assert overlapped and set(overlapped) <= set(report["degraded_points"])
    assert resumed[0].point_index not in report["degraded_points"]
    assert report["samples_used"] > 30
    assert str(resumed[0].point_index) in report["samples_per_point"]


def test_the_same_outage_gives_the_same_campaign(world: WorldConfig) -> None:
    first = run_offline(outage_world(world), SHORT, max_calibrations=1).to_json()
    second = run_offline(outage_world(world), SHORT, max_calibrations=1).to_json()
    plain = run_offline(world.with_seed(3), SHORT, max_calibrations=1).to_json()
    for payload in (first, second, plain):
        payload.pop("wall_time_s")
    assert first == second
    assert first["calibrations"][0]["samples_used"] < plain["calibrations"][0]["samples_used"]


def test_hga_plan_predicts_the_encounter_ellipses_the_offline_campaign_reports(world: WorldConfig) -> None:
    """The planner's linearised filter on Table A1, from the prior alone, against what the flown
    campaign reports where the prediction is made: the truth at the prior mean, the reported
    ellipse averaged over two noise seeds.  Within 10 % at Venus and at Mercury.

    A single run is not a fair yardstick.  The reported covariance is evaluated at the run's own
    estimate, so at the prior mean the noise alone moves a run's ellipse by several per cent
    (seeds 0 and 1: Venus 0.92 and 1.02 of the prediction, Mercury 1.02 and 1.06), and a truth
    away from the prior mean changes the geometry (the shipped truth puts the first box on the
    beam's slope: Venus 0.87 of the prediction).  The spread over truths is the Monte Carlo's."""
    from hga_pointing.planning.predict import predict_schedule

    predicted = predict_schedule(world)
    at_mean = dataclasses.replace(world.truth, z_si=world.prior_mean.copy(),
                                  z11_offset_dbm={c.number: 0.0 for c in world.schedule.calibrations})
    runs = [run_offline(world.with_seed(seed).with_truth(at_mean)).summary for seed in (0, 1)]
    for name in ("venus", "mercury"):
        reported = [run["encounters"][name] for run in runs]
        assert all(predicted.encounters[name].from_calibration == r["from_calibration"] for r in reported)
        mean = float(np.mean([r["ellipse_3sigma_semimajor_arcmin"] for r in reported]))
        ratio = predicted.semimajor_3sigma_arcmin(name) / mean
        assert abs(ratio - 1.0) < 0.10, (name, ratio)
