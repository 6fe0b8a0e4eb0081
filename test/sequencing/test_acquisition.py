"""Tests of the Earth acquisition search (hga_pointing/sequencing/acquisition.py, Sections II and IV).

The search is driven on a synthetic sky: the level at a pair of shaft angles is
Eq. (1)'s pattern about a hidden true direction, the cone angle taken as the
Euclidean distance in (boom, dish) (a shaft rotation moves the boresight at
most by its own angle, so this is the search's worst case).  The sequencer
tests fly the real sequencer with a test APS that lands every slew a second
after it was commanded and an AGC that reports that sky every 5 s.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hga_pointing.config import AcquisitionSettings, load_mission, load_models, load_schedule
from hga_pointing.constants import DEG, POSITION_MODE_RESOLUTION_RAD
from hga_pointing.errors import ConfigError
from hga_pointing.model.actuator import ApsCommand
from hga_pointing.model.pattern import relative_gain_db
from hga_pointing.model.pointing import Solution
from hga_pointing.records import GimbalRecord, NavRecord
from hga_pointing.sequencing.acquisition import (
    AcquisitionResult,
    AcquisitionSearch,
    Probe,
    check_settings,
    in_main_lobe,
    main_lobe_threshold_dbm,
    parabola_vertex,
    search_offsets,
)
from hga_pointing.sequencing.actions import (
    AcquisitionFinished,
    IssueCommand,
    Notice,
    PatternStarted,
    Phase,
    SequencerConfig,
)
from hga_pointing.sequencing.legs import expected_direction
from hga_pointing.sequencing.sequencer import CalibrationSequencer
from hga_pointing.sim.world import Navigation, WorldConfig

SETTINGS = load_models().acquisition
K2_PER_RAD = 90.899
LEVEL_DBM = -120.0
SIGMA_DB = 1.0
EXPECTED = (100.0 * DEG, 20.0 * DEG)


def sky(true_boom: float, true_dish: float, level_dbm: float = LEVEL_DBM):
    def level(boom: float, dish: float) -> float:
        theta = math.hypot(boom - true_boom, dish - true_dish)
        return level_dbm + float(relative_gain_db(theta, K2_PER_RAD))
    return level


def run_search(level, settings_: AcquisitionSettings = SETTINGS, expected=EXPECTED) -> AcquisitionSearch:
    """Fly a search to its end on ``level``: 5 samples in each dwell, as a 5-s AGC gives."""
    setup = Probe(expected[0], expected[1], level(*expected), 5, "setup", False)
    search = AcquisitionSearch(settings_, 1, expected[0], expected[1], LEVEL_DBM, SIGMA_DB, 0.0, setup)
    t = 0.0
    while True:
        target = search.next_target()
        if target is None:
            return search
        t += 10.0
        search.arrive(t)
        for k in range(1, 9):
            search.note(t + 5.0 * k, level(*target))
        t += settings_.dwell_s + 1.0
        assert search.ready(t)
        search.conclude(t)
        if search.done:
            return search


# --- the pieces -------------------------------------------------------------------------

def test_the_shipped_settings_are_flyable_and_bad_ones_are_named() -> None:
    assert check_settings(SETTINGS) is SETTINGS
    with pytest.raises(ConfigError, match="step_deg must be a positive multiple of 0.25 deg"):
        check_settings(replace(SETTINGS, step_rad=0.3 * DEG))
    with pytest.raises(ConfigError, match="extent_deg"):
        check_settings(replace(SETTINGS, extent_rad=0.5 * DEG))
    with pytest.raises(ConfigError, match="dwell_s"):
        check_settings(replace(SETTINGS, dwell_s=10.0))


def test_the_lattice_goes_out_ring_by_ring_nearest_first() -> None:
    offsets = search_offsets(SETTINGS)
    n = 7
    assert len(offsets) == (2 * n + 1) ** 2 - 1 and len(set(offsets)) == len(offsets)
    rings = [max(abs(i), abs(j)) for i, j in offsets]
    assert rings == sorted(rings)
    assert set(offsets[:4]) == {(1, 0), (0, 1), (-1, 0), (0, -1)}  # the axis neighbours before the diagonals
    assert set(offsets[4:8]) == {(1, 1), (-1, 1), (-1, -1), (1, -1)}


def test_the_threshold_is_the_main_lobe_edge_below_the_prediction() -> None:
    assert main_lobe_threshold_dbm(SETTINGS, LEVEL_DBM, SIGMA_DB) == pytest.approx(LEVEL_DBM - 10.0 - 2.0 * SIGMA_DB)
    assert in_main_lobe(SETTINGS, [-125.0, -126.0, math.nan], LEVEL_DBM, SIGMA_DB) is True
    assert in_main_lobe(SETTINGS, [-140.0, -139.0], LEVEL_DBM, SIGMA_DB) is False
    assert in_main_lobe(SETTINGS, [-125.0, math.nan], LEVEL_DBM, SIGMA_DB) is None  # one finite sample: no verdict


@given(st.floats(-1.0, 1.0), st.floats(0.05, 5.0), st.floats(-130.0, -110.0))
def test_the_vertex_of_a_parabola_is_found_exactly(vertex_fraction: float, curvature: float, peak: float) -> None:
    h = 0.5 * DEG
    x0 = vertex_fraction * h

    def f(x: float) -> float:
        return peak - curvature * ((x - x0) / h) ** 2

    assert parabola_vertex(f(-h), f(0.0), f(h), h) == pytest.approx(x0, abs=1e-12 * DEG + 1e-9 * h)


def test_a_vertex_without_a_peak_goes_to_the_better_side() -> None:
    h = 0.5 * DEG
    assert parabola_vertex(-120.0, -125.0, -121.0, h) == -h  # convex: the better side
    assert parabola_vertex(-120.0, -121.0, -130.0, h) == pytest.approx(-0.625 * h)  # a peak beyond -h/2
    assert parabola_vertex(-125.0, -121.0, math.nan, h) == 0.0


# --- the search on a synthetic sky ----------------------------------------------------------

@settings(max_examples=25, deadline=None)
@given(st.floats(-6.0, 6.0), st.floats(-6.0, 6.0))
def test_the_search_finds_any_direction_within_its_extent_and_re_centres_on_it(db_deg: float, dd_deg: float) -> None:
    truth = (EXPECTED[0] + db_deg * DEG, EXPECTED[1] + dd_deg * DEG)
    search = run_search(sky(*truth))
    result = search.result
    assert result is not None and result.found
    miss = math.hypot(result.centre_boom_rad - truth[0], result.centre_dish_rad - truth[1])
    # The climb ends on the best half-step probe; the vertex is then within the grid's rounding.
    assert miss < 0.25 * DEG
    for angle in (result.centre_boom_rad, result.centre_dish_rad):
        assert abs(angle / POSITION_MODE_RESOLUTION_RAD - round(angle / POSITION_MODE_RESOLUTION_RAD)) < 1e-9


def test_a_side_lobe_that_passes_the_threshold_is_climbed_and_left() -> None:
    """A true level 4 dB above the prediction lifts the first side lobe (-13.3 dB) above the
    main-lobe threshold; its best is still far below a main lobe's, so the search goes on."""
    truth = (EXPECTED[0] + 4.2 * DEG, EXPECTED[1])
    search = run_search(sky(*truth, level_dbm=LEVEL_DBM + 4.0))
    assert search.result is not None and search.result.found
    refined_far = [p for p in search.result.probes
                   if p.stage == "refine" and math.hypot(p.boom_rad - truth[0], p.dish_rad - truth[1]) > 2.0 * DEG]
    assert refined_far, "the side lobe was never taken for a main lobe: the test does not test the confirmation"
    assert math.hypot(search.result.centre_boom_rad - truth[0], search.result.centre_dish_rad - truth[1]) < 0.25 * DEG


def test_an_empty_sky_exhausts_the_lattice_and_keeps_the_expected_direction() -> None:
    search = run_search(lambda boom, dish: -170.0)
    result = search.result
    assert result is not None and not result.found
    assert (result.centre_boom_rad, result.centre_dish_rad) == EXPECTED
    assert len(result.probes) == 1 + search.lattice_size == (2 * 7 + 1) ** 2
    assert "no main lobe" in result.summary()


def test_probes_outside_the_actuator_range_are_left_out() -> None:
    near_edge = (100.0 * DEG, -3.5 * DEG)  # the dish stops at -4.5 deg
    search = AcquisitionSearch(SETTINGS, 1, *near_edge, LEVEL_DBM, SIGMA_DB, 0.0,
                               Probe(*near_edge, -170.0, 5, "setup", False))
    assert search.lattice_size == 15 * (7 + 1 + 1) - 1  # dish offsets -1 .. +7 only, the centre left out
    while (target := search.next_target()) is not None:
        assert target[1] >= -4.5 * DEG
        search.arrive(0.0)
        search.conclude(100.0)


def test_a_spoiled_probe_is_flown_again() -> None:
    search = AcquisitionSearch(SETTINGS, 1, *EXPECTED, LEVEL_DBM, SIGMA_DB, 0.0,
                               Probe(*EXPECTED, -170.0, 5, "setup", False))
    first = search.next_target()
    search.arrive(10.0)
    search.again()
    assert search.target is None and search.next_target() == first


def test_a_result_survives_json() -> None:
    search = run_search(sky(EXPECTED[0] + 2.0 * DEG, EXPECTED[1] - 1.5 * DEG))
    assert search.result is not None
    back = AcquisitionResult.from_json(search.result.to_json())
    assert back.to_json() == search.result.to_json()


# --- in the sequencer -------------------------------------------------------------------------

SCHEDULE = load_schedule()
MOUNTING = load_mission()
FIRST_START_S = SCHEDULE.calibrations[0].time_from_launch_s
SHORT = SequencerConfig(shortened_points=2, shortened_dwell_s=60.0)


@pytest.fixture(scope="module")
def nav_first() -> NavRecord:
    return Navigation(WorldConfig.load(seed=0)).record(FIRST_START_S)


class Craft:
    """The sequencer's APS and AGC: slews land after 1 s, the AGC reports ``level`` every 5 s."""

    def __init__(self, seq: CalibrationSequencer, nav: NavRecord, level, start: tuple[float, float]) -> None:
        self.seq, self.nav, self.level = seq, nav, level
        self.angle = {"boom": start[0], "dish": start[1]}
        self.slewing: dict[str, tuple[float, ApsCommand]] = {}
        self.sequence = 0
        self.actions: list[tuple[float, object]] = []

    def fly(self, t_from: float, t_to: float, until=None) -> float:
        t = t_from
        while t <= t_to:
            for axis, (end, cmd) in list(self.slewing.items()):
                if end <= t:
                    del self.slewing[axis]
                    self.angle[axis] = float(cmd.target_rad) if cmd.mode == "position" else self.angle[axis] + (
                        (1.0 if cmd.direction == "cw" else -1.0) * int(cmd.steps) * 0.04 * DEG)
                    self.seq.command_finished(axis, True)
            if t % 5.0 == 0.0 and not self.slewing:
                self.seq.note_agc(t - 0.5, self.level(self.angle["boom"], self.angle["dish"]))
            self.sequence += 1
            gimbal = GimbalRecord(t, self.sequence, self.angle["boom"], self.angle["dish"],
                                  "boom" in self.slewing, "dish" in self.slewing)
            for action in self.seq.tick(t, self.nav, gimbal, None):
                self.actions.append((t, action))
                if isinstance(action, IssueCommand):
                    self.slewing[action.command.axis] = (t + 1.0, action.command)
            if until is not None and until(self.seq):
                return t
            t += 1.0
        return t


def _sequencer() -> CalibrationSequencer:
    return CalibrationSequencer(SCHEDULE, MOUNTING, SHORT, True, acquisition=SETTINGS)


def _start(nav: NavRecord, offset_deg: tuple[float, float]) -> tuple[CalibrationSequencer, Craft, tuple[float, float]]:
    seq = _sequencer()
    boom, dish, _ = expected_direction(MOUNTING, nav, Solution.PRIMARY, None)
    truth = (boom + offset_deg[0] * DEG, dish + offset_deg[1] * DEG)
    craft = Craft(seq, nav, sky(*truth), (boom, dish))
    craft.fly(FIRST_START_S, FIRST_START_S + 2.0)
    seq.expect_level(LEVEL_DBM, SIGMA_DB)  # what the ground loop does when the pass opens
    return seq, craft, truth


def test_in_the_main_lobe_the_pattern_goes_on_untouched(nav_first: NavRecord) -> None:
    seq, craft, _ = _start(nav_first, (0.3, -0.2))
    craft.fly(FIRST_START_S + 3.0, FIRST_START_S + 200.0)  # past the acquire slot, into point 2
    assert not any(isinstance(a, AcquisitionFinished) for _, a in craft.actions)
    assert seq.phase is Phase.PATTERN and seq.point_index(FIRST_START_S + 200.0) == 2
    assert sum(isinstance(a, PatternStarted) for _, a in craft.actions) == 1


def test_off_the_main_lobe_it_searches_re_centres_and_flies_the_pattern_there(nav_first: NavRecord) -> None:
    seq, craft, truth = _start(nav_first, (3.0, -2.0))
    expected = (seq.plan.expected_boom_rad, seq.plan.expected_dish_rad)
    end = craft.fly(FIRST_START_S + 3.0, FIRST_START_S + 20000.0, until=lambda s: s.phase is Phase.ACQUIRING)
    status = seq.status(end, 1)
    assert status.phase == int(Phase.ACQUIRING) and status.point_index == 0
    warned = [a for _, a in craft.actions if isinstance(a, Notice) and a.warning]
    assert any("no main lobe at the expected direction" in a.message for a in warned)
    assert seq.to_state_dict()["phase"] == int(Phase.ACQUIRING)
    craft.fly(end + 1.0, end + 20000.0, until=lambda s: s.phase is Phase.PATTERN)
    finished = [a for _, a in craft.actions if isinstance(a, AcquisitionFinished)]
    assert len(finished) == 1 and finished[0].result.found
    result = finished[0].result
    assert (result.expected_boom_rad, result.expected_dish_rad) == expected
    assert math.hypot(result.centre_boom_rad - truth[0], result.centre_dish_rad - truth[1]) < 0.25 * DEG
    # The pattern is flown about the re-centred direction.
    assert (seq.plan.expected_boom_rad, seq.plan.expected_dish_rad) == (result.centre_boom_rad,
                                                                        result.centre_dish_rad)
    assert seq.pattern is not None and seq.pattern.centre_boom_rad == pytest.approx(result.centre_boom_rad)
    started = [t for t, a in craft.actions if isinstance(a, PatternStarted)]
    assert len(started) == 2 and started[1] > result.ended_s - 1.0
    # Every probe was flown in Position Mode at the high rate, both axes, within the ranges.
    probes = [a for _, a in craft.actions if isinstance(a, IssueCommand) and a.purpose == "acquisition"]
    assert len(probes) == 2 * (len(result.probes) - 1)
    assert {(a.command.mode, a.command.rate_rad_per_s) for a in probes} == {("position", 1.0 * DEG)}


def test_a_restart_in_the_acquire_slot_keeps_its_levels_and_judges_the_set_up_point_alike(
        nav_first: NavRecord) -> None:
    """The set-up point is judged at the end of the pattern's first slot on the levels of that
    slot: a node restarted within it (state saved and restored) must still have them."""
    seq, craft, _ = _start(nav_first, (3.0, -2.0))
    craft.fly(FIRST_START_S + 3.0, FIRST_START_S + 20000.0, until=lambda s: s.phase is Phase.PATTERN)
    assert seq._slots is not None and seq.pattern_start_s is not None
    judged_at = seq._slots.starts_s[1]
    saved_at = craft.fly(seq.pattern_start_s, judged_at - 3.0)  # 2 s before the judging: its levels noted
    restored = _sequencer()
    restored.restore(json.loads(json.dumps(seq.to_state_dict())), saved_at)
    again = Craft(restored, nav_first, craft.level, (craft.angle["boom"], craft.angle["dish"]))
    again.sequence = craft.sequence  # the same APS, its telemetry numbered on
    for who in (craft, again):
        who.fly(saved_at + 1.0, saved_at + 20000.0, until=lambda s: s.phase is Phase.ACQUIRING)
    assert seq.phase is restored.phase is Phase.ACQUIRING  # both found no main lobe, and search


def test_without_the_predicted_level_or_when_disabled_it_never_searches(nav_first: NavRecord) -> None:
    boom, dish, _ = expected_direction(MOUNTING, nav_first, Solution.PRIMARY, None)
    disabled = CalibrationSequencer(SCHEDULE, MOUNTING, SHORT, True, acquisition=replace(SETTINGS, enabled=False))
    for seq, level_known in ((_sequencer(), False), (disabled, True)):
        craft = Craft(seq, nav_first, sky(boom + 4.0 * DEG, dish), (boom, dish))
        craft.fly(FIRST_START_S, FIRST_START_S + 2.0)
        if level_known:
            seq.expect_level(LEVEL_DBM, SIGMA_DB)
        craft.fly(FIRST_START_S + 3.0, FIRST_START_S + 200.0)
        assert not any(isinstance(a, AcquisitionFinished) for _, a in craft.actions)
        assert seq.phase is Phase.PATTERN


def test_a_restart_during_the_search_starts_the_calibration_again(nav_first: NavRecord) -> None:
    seq, craft, _ = _start(nav_first, (3.0, 0.0))
    end = craft.fly(FIRST_START_S + 3.0, FIRST_START_S + 20000.0, until=lambda s: s.phase is Phase.ACQUIRING)
    state = seq.to_state_dict()
    again = _sequencer()
    again.restore(state, end)
    assert again.phase is Phase.WAITING and again.plan is None
    assert state["level"] == [LEVEL_DBM, SIGMA_DB]
