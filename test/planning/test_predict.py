"""The linearised prediction of a schedule (hga_pointing/planning/predict.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hga_pointing.config import Calibration, FlipFlopReset, Pattern, ResetPolicy, Schedule
from hga_pointing.constants import POSITION_MODE_RESOLUTION_RAD
from hga_pointing.estimation.campaign import make_ground, pass_settings
from hga_pointing.model.compensation import compensated_angles
from hga_pointing.model.pointing import Solution
from hga_pointing.planning.predict import (
    SchedulePredictor,
    nominal_sample_times,
    predict_schedule,
    uncompensated_offsets,
)
from hga_pointing.records import NavRecord
from hga_pointing.sequencing.legs import build_pattern
from hga_pointing.sim.world import Navigation, WorldConfig


@pytest.fixture(scope="module")
def memo_prediction(world: WorldConfig):  # type: ignore[no-untyped-def]
    return predict_schedule(world)


def test_no_kept_sample_touches_a_padded_slew_or_leaves_its_point(world: WorldConfig) -> None:
    settings = pass_settings(world)
    pattern = build_pattern("revised_backlash", 1.0, 0.5)
    start = 1000.0
    kept = nominal_sample_times(pattern, start, settings)
    conf = settings.transient
    windows = [(a - conf.pre_margin_s, b + conf.post_margin_s) for a, b in pattern.nominal_slew_windows(start)]
    slots = pattern.slot_start_times_s(start)
    for t, slot in kept:
        assert pattern.points[slot].index > 0
        assert slots[slot] <= t - conf.averaging_s and t <= slots[slot] + pattern.points[slot].dwell_s + 1e-9
        assert not any(a < t and t - conf.averaging_s < b for a, b in windows)
    per_point = {}
    for _, slot in kept:
        per_point[slot] = per_point.get(slot, 0) + 1
    # a 180-s slot holds 36 five-second averages; a slew and its 20-s margin cost a few of them
    assert all(20 <= n <= 36 for n in per_point.values()), per_point


def test_the_prediction_never_reads_the_truth(world: WorldConfig, memo_prediction) -> None:  # type: ignore[no-untyped-def]
    other = world.with_truth(dataclasses.replace(world.truth, z_si=world.truth.z_si + 1.0e-3))
    again = predict_schedule(other)
    for a, b in zip(memo_prediction.calibrations, again.calibrations, strict=True):
        np.testing.assert_array_equal(a.cov, b.cov)
    assert again.to_json() == memo_prediction.to_json()


def test_every_calibration_narrows_the_knowledge_and_the_ellipses_come_from_the_last_before(
        memo_prediction) -> None:  # type: ignore[no-untyped-def]
    cals = memo_prediction.calibrations
    assert [p.calibration.number for p in cals] == [1, 2, 4, 5, 7, 8, 9, 10, 11]
    for p in cals:
        assert np.trace(p.cov[:10, :10]) < np.trace(p.prior_cov[:10, :10])
        assert sum(p.samples_per_point.values()) > 200
    assert memo_prediction.encounters["venus"].from_calibration == 5
    assert memo_prediction.encounters["mercury"].from_calibration == 11
    # z9 (dish null) is the best-observed offset: memo Table 3 ends it near 0.07 mrad
    assert cals[-1].sigma_table["z9"] < 0.1
    for e in memo_prediction.encounters.values():
        assert 0.0 < e.ellipse_3sigma_semiminor_arcmin <= e.ellipse_3sigma_semimajor_arcmin


def test_a_predictor_reuses_a_shared_prefix_and_gives_what_a_fresh_one_gives(world: WorldConfig) -> None:
    cals = world.schedule.calibrations[:4]
    moved = (*cals[:3], dataclasses.replace(cals[3], day_from_launch=80.0))
    shared = SchedulePredictor(world)
    first = shared.predict(cals)
    assert shared.passes_predicted == 4
    second = shared.predict(moved)
    assert shared.passes_predicted == 5  # only the moved calibration is predicted again
    fresh = SchedulePredictor(world).predict(moved)
    assert second.to_json() == fresh.to_json()
    assert first.to_json() != second.to_json()


def test_a_late_calibration_in_the_secondary_solution_shrinks_the_mercury_ellipse(world: WorldConfig,
                                                                                   memo_prediction) -> None:  # type: ignore[no-untyped-def]
    extra = Calibration(12, 145.0, Solution.SECONDARY, Pattern.REVISED_BACKLASH)
    more = SchedulePredictor(world).predict((*world.schedule.calibrations, extra))
    assert more.encounters["mercury"].from_calibration == 12
    assert more.semimajor_3sigma_arcmin("mercury") < 0.9 * memo_prediction.semimajor_3sigma_arcmin("mercury")
    assert more.semimajor_3sigma_arcmin("venus") == memo_prediction.semimajor_3sigma_arcmin("venus")


def test_the_shipped_planned_schedule_is_predicted_under_one_arcminute_at_mercury(world: WorldConfig) -> None:
    """config/schedule_planned.yaml (hga-plan's output with config/plan.yaml): at most 10
    calibrations, each in a DSS-14 view period, and a predicted 3-sigma semi-major under 1'."""
    from hga_pointing.config import default_path, load_plan_constraints, load_schedule
    from hga_pointing.model.trajectory import Trajectory
    from hga_pointing.model.visibility import view_periods

    planned = load_schedule(default_path("schedule_planned.yaml"))
    constraints = load_plan_constraints()
    assert len(planned.calibrations) <= constraints.max_calibrations
    periods = view_periods(Trajectory.default(), 10.0, 150.0, constraints.min_elevation_deg)
    for c in planned.calibrations:
        assert any(p.holds(c.day_from_launch, 3600.0) for p in periods), c
        assert c.pattern in constraints.patterns
    assert planned.calibrations[0].pattern in constraints.first_patterns
    prediction = predict_schedule(world, planned)
    assert prediction.semimajor_3sigma_arcmin("mercury") <= 1.0


def test_the_half_size_is_flown_in_the_prediction_and_the_default_is_the_explicit_default(world: WorldConfig) -> None:
    """Table A1 with its revised passes at 0.5 deg predicts a different Mercury ellipse (the slopes
    sampled change); naming the default 0.75 deg predicts the very same bits as naming none."""
    from hga_pointing.sequencing.patterns import REVISED_HALF_SIZE_RAD

    def sized(half_size_rad: float) -> Schedule:
        return dataclasses.replace(world.schedule, calibrations=tuple(
            dataclasses.replace(c, half_size_rad=half_size_rad) if c.pattern is Pattern.REVISED_BACKLASH else c
            for c in world.schedule.calibrations))

    default = predict_schedule(world, world.schedule)
    explicit = predict_schedule(world, sized(REVISED_HALF_SIZE_RAD))
    assert explicit.semimajor_3sigma_arcmin("mercury") == default.semimajor_3sigma_arcmin("mercury")
    assert np.array_equal(explicit.calibrations[-1].cov, default.calibrations[-1].cov)
    small = predict_schedule(world, sized(4 * POSITION_MODE_RESOLUTION_RAD))
    assert abs(small.semimajor_3sigma_arcmin("mercury") / default.semimajor_3sigma_arcmin("mercury") - 1.0) > 0.1


def test_the_uncompensated_calibrations_are_those_the_sequencer_flies_from_the_nominal_angles(
        world: WorldConfig, memo_prediction) -> None:  # type: ignore[no-untyped-def]
    """The first calibration, and under ``compensation_only`` the first secondary one (8, on the
    flip-flop day), fly uncompensated (:func:`~hga_pointing.sequencing.legs.flown_direction`);
    under ``none`` only the first does."""
    flags = [p.compensated for p in memo_prediction.calibrations]
    assert flags == [False, True, True, True, True, False, True, True, True]
    keep = dataclasses.replace(world, models=dataclasses.replace(
        world.models, flip_flop_reset=FlipFlopReset(ResetPolicy.NONE, ())))
    assert [p.compensated for p in predict_schedule(keep).calibrations] == [False] + [True] * 8


def test_the_offsets_of_an_uncompensated_pattern_have_the_a_priori_spread_of_the_compensation(
        world: WorldConfig) -> None:
    """The offsets' weighted moments are the a priori mean (zero) and covariance of the
    compensated angles, checked against an independent unscented transform of the 10-D Table 3
    prior through :func:`compensated_angles` (the map is nearly linear at mrad scales: 2 %)."""
    settings = pass_settings(world)
    ground = make_ground(world)
    for cal in (world.schedule.calibrations[0], world.schedule.calibrations[5]):
        nav = Navigation(world).record(cal.time_from_launch_s)
        offsets = uncompensated_offsets(ground, nav, cal.solution, settings.mounting)
        weights = np.array([w for w, _, _ in offsets])
        d = np.array([(b, s) for _, b, s in offsets])
        assert weights.sum() == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(weights @ d, 0.0, atol=1e-12)
        nodes_cov = (weights[:, None] * d).T @ d

        def angles(z: np.ndarray, solution: Solution = cal.solution, nav: NavRecord = nav) -> np.ndarray:
            a = compensated_angles(z, settings.mounting, nav.earth_unit_a_array, nav.beta_s_rad, solution)
            return np.array([a.boom_rad, a.dish_rad])

        n = 10
        root = np.linalg.cholesky(n * ground.prior_cov[:n, :n])
        centre = angles(ground.prior_mean)
        spread = []
        for k in range(n):
            for sign in (1.0, -1.0):
                z = ground.prior_mean.copy()
                z[:n] += sign * root[:, k]
                spread.append(angles(z) - centre)
        unscented = np.array(spread).T @ np.array(spread) / (2 * n)
        np.testing.assert_allclose(np.sqrt(np.diag(nodes_cov)), np.sqrt(np.diag(unscented)), rtol=0.02)
        assert np.sqrt(nodes_cov[0, 0]) > np.radians(0.3)   # the spread is a large part of the beam


def test_an_uncompensated_pattern_loses_points_below_the_main_lobe_and_a_search_recentres_it(
        world: WorldConfig, memo_prediction) -> None:  # type: ignore[no-untyped-def]
    """At the a priori offsets some box points fall below the main lobe (the expected count is
    below the centred pattern's); a prior three times wider puts some set-up points outside the
    main lobe, where the ground searches and flies a centred pattern again."""
    first, second = memo_prediction.calibrations[:2]   # both the initial box; the second compensated
    assert second.compensated and sum(first.samples_per_point.values()) < sum(second.samples_per_point.values())
    assert 0.0 <= first.searched < 0.1
    wide = dataclasses.replace(world, prior_cov=world.prior_cov * 9.0)
    searched = SchedulePredictor(wide).predict(wide.schedule.calibrations[:1]).calibrations[0]
    assert searched.searched > 2.0 * first.searched
    assert sum(searched.samples_per_point.values()) > 0


def test_the_shipped_larger_pattern_plan_loads_and_flies_its_revised_passes_up_to_one_degree(
        world: WorldConfig) -> None:
    """config/schedule_planned_1deg.yaml (README, "Larger patterns") is a schedule hga-campaign
    flies: on the view-period grid, at most 10 calibrations, revised passes at 0.75 or 1.0 deg."""
    import math

    from hga_pointing.config import default_path, load_schedule

    larger = load_schedule(default_path("schedule_planned_1deg.yaml"))
    assert len(larger.calibrations) <= 10
    sizes = {round(math.degrees(c.half_size_rad), 9) for c in larger.calibrations
             if c.pattern is Pattern.REVISED_BACKLASH and c.half_size_rad is not None}
    assert sizes == {0.75, 1.0}
    assert predict_schedule(world, larger).semimajor_3sigma_arcmin("mercury") < 0.25
