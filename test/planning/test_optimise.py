"""The schedule optimiser (hga_pointing/planning/optimise.py) and hga-plan (hga_pointing/cli/plan.py)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from hga_pointing.cli.plan import main
from hga_pointing.config import Pattern, PlanConstraints, load_plan_constraints, load_schedule
from hga_pointing.constants import DEG, POSITION_MODE_RESOLUTION_RAD
from hga_pointing.errors import ConfigError
from hga_pointing.model.pointing import Solution
from hga_pointing.planning.optimise import Planner, Slot
from hga_pointing.sim.world import WorldConfig

SMALL = PlanConstraints(max_calibrations=4, min_spacing_days=4.0, first_day=15.0, last_day=146.0,
                        min_elevation_deg=10.0, flip_flop_pair=False, patterns=(Pattern.REVISED_BACKLASH,),
                        first_patterns=(Pattern.REVISED_BACKLASH,),
                        objective="mercury", weight_venus=1.0, weight_mercury=1.0, day_steps=(16,), max_sweeps=2,
                        insertion_stride_days=10)


def three_calibrations(world: WorldConfig) -> WorldConfig:
    cals = tuple(c for c in world.schedule.calibrations if c.number in (2, 9, 11))
    return dataclasses.replace(world, schedule=dataclasses.replace(world.schedule, calibrations=cals))


def test_the_planner_keeps_every_constraint_and_never_ends_worse_than_it_starts(world: WorldConfig) -> None:
    planner = Planner(three_calibrations(world), SMALL)
    result = planner.optimise()
    assert result.objective_arcmin <= result.start_objective_arcmin
    assert result.objective_arcmin == pytest.approx(result.prediction.semimajor_3sigma_arcmin("mercury"), rel=1e-12)
    cals = result.schedule.calibrations
    assert 3 <= len(cals) <= SMALL.max_calibrations
    days = [c.day_from_launch for c in cals]
    assert days == sorted(days)
    assert all(b - a >= SMALL.min_spacing_days - 1.0 for a, b in zip(days, days[1:], strict=False))
    for c in cals:
        whole_day = int(c.day_from_launch)
        period = planner._periods[whole_day]  # noqa: SLF001 - the view period the planner placed it in
        assert period.holds(c.day_from_launch, planner.duration_s(c.pattern, c.half_size_rad))
        assert c.solution is (Solution.PRIMARY if whole_day < world.schedule.events.flip_flop_day
                              else Solution.SECONDARY)
        assert c.pattern is Pattern.REVISED_BACKLASH
    assert result.schedules_evaluated > 3 and result.passes_predicted >= len(cals)


def test_infeasible_slots_are_refused(world: WorldConfig) -> None:
    planner = Planner(world, dataclasses.replace(SMALL, flip_flop_pair=True))
    day = next(d for d in sorted(planner._periods) if d > 120)  # noqa: SLF001
    ok = [Slot(day, Pattern.REVISED_BACKLASH, Solution.SECONDARY)]
    assert planner.feasible(ok)
    assert not planner.feasible([Slot(day, Pattern.REVISED_BACKLASH, Solution.PRIMARY)])  # after the flip-flop
    assert not planner.feasible(ok + [Slot(day + 2, Pattern.REVISED_BACKLASH, Solution.SECONDARY)])  # spacing
    assert not planner.feasible([Slot(200, Pattern.REVISED_BACKLASH, Solution.SECONDARY)])  # after last_day
    flip = int(world.schedule.events.flip_flop_day)
    pair = [Slot(flip, Pattern.REVISED_BACKLASH, Solution.PRIMARY, False),
            Slot(flip, Pattern.REVISED_BACKLASH, Solution.SECONDARY, False)]
    assert planner.feasible(pair)  # the flip-flop pair shares its day
    both = dataclasses.replace(SMALL, patterns=(Pattern.INITIAL_BOX, Pattern.REVISED_BACKLASH),
                               first_patterns=(Pattern.INITIAL_BOX,))
    guarded = Planner(world, both)
    early = next(d for d in sorted(guarded._periods) if d > 30)  # noqa: SLF001
    first_box = [Slot(early, Pattern.INITIAL_BOX, Solution.PRIMARY), Slot(day, Pattern.REVISED_BACKLASH,
                                                                          Solution.SECONDARY)]
    assert guarded.feasible(first_box)
    assert not guarded.feasible([dataclasses.replace(first_box[0], pattern=Pattern.REVISED_BACKLASH), first_box[1]])
    assert not guarded.feasible(first_box[1:])  # the revised pattern may not come first either
    revised_first = dataclasses.replace(world.schedule, calibrations=world.schedule.calibrations[2:])
    start = guarded.from_schedule(revised_first)
    assert start[0].pattern is Pattern.INITIAL_BOX and guarded.feasible(start)


def test_the_planner_moves_half_sizes_on_the_allowed_grid_only(world: WorldConfig) -> None:
    """Half-sizes are decision variables: every slot flies an allowed one, a move to another
    allowed one is a candidate, an off-list one is refused; the schedule carries them."""
    sizes = (5 * POSITION_MODE_RESOLUTION_RAD, 6 * POSITION_MODE_RESOLUTION_RAD, 7 * POSITION_MODE_RESOLUTION_RAD)
    sized = dataclasses.replace(SMALL, max_calibrations=3, max_sweeps=1,
                                half_sizes_rad={Pattern.REVISED_BACKLASH: sizes})
    planner = Planner(three_calibrations(world), sized)
    slots = planner.from_schedule(three_calibrations(world).schedule)
    assert all(s.half_size_rad == 6 * POSITION_MODE_RESOLUTION_RAD for s in slots)  # nearest the default 0.75 deg
    moves = planner._moves(slots, len(slots) - 1)  # noqa: SLF001
    assert {m[-1].half_size_rad for m in moves if m[-1].day == slots[-1].day} == set(sizes) - {slots[-1].half_size_rad}
    assert not planner.feasible([*slots[:-1], dataclasses.replace(slots[-1], half_size_rad=0.9 * DEG)])
    result = planner.optimise()
    assert all(c.half_size_rad in sizes for c in result.schedule.calibrations)
    assert result.objective_arcmin <= result.start_objective_arcmin


def test_hga_plan_writes_a_schedule_that_hga_campaign_loads_unchanged(tmp_path: Path) -> None:
    schedule = tmp_path / "start.yaml"
    schedule.write_text("""calibrations:
  - {number: 1, day_from_launch: 35, solution: primary, pattern: initial_box}
  - {number: 2, day_from_launch: 129, solution: secondary, pattern: revised_backlash}
events: {launch: 0, venus: 94, flip_flop: 111, mercury: 147}
""")
    plan = tmp_path / "plan.yaml"
    plan.write_text("""max_calibrations: 3
min_spacing_days: 4.0
first_day: 15
last_day: 146
min_elevation_deg: 10.0
flip_flop_pair: false
patterns: [revised_backlash]
first_patterns: [revised_backlash]
objective: weighted
weights: {venus: 0.5, mercury: 1.0}
search: {day_steps: [16], max_sweeps: 1, insertion_stride_days: 20}
""")
    out, js = tmp_path / "planned.yaml", tmp_path / "plan.json"
    assert main(["--schedule", str(schedule), "--plan", str(plan), "--out", str(out), "--json", str(js),
                 "--quiet"]) == 0
    loaded = load_schedule(out)
    result = json.loads(js.read_text())
    assert [c["number"] for c in result["optimised"]["calibrations"]] == [c.number for c in loaded.calibrations]
    assert [round(c["day"], 5) for c in result["optimised"]["calibrations"]] == [
        c.day_from_launch for c in loaded.calibrations]
    assert loaded.events.flip_flop_day == 111.0
    assert result["objective_arcmin"] <= result["start_objective_arcmin"]
    expected = 0.5 * result["optimised"]["encounters"]["venus"]["ellipse_3sigma_semimajor_arcmin"] + \
        result["optimised"]["encounters"]["mercury"]["ellipse_3sigma_semimajor_arcmin"]
    assert result["objective_arcmin"] == pytest.approx(expected, rel=1e-12)


def test_a_plan_file_with_a_bad_value_is_refused_naming_file_and_key(tmp_path: Path) -> None:
    text = Path(__file__).resolve().parents[2].joinpath("config", "plan.yaml").read_text()
    assert load_plan_constraints().objective == "mercury"
    bad = tmp_path / "plan.yaml"
    bad.write_text(text.replace("objective: mercury", "objective: jupiter"))
    with pytest.raises(ConfigError, match=r"plan\.yaml: objective: must be one of mercury \| venus \| weighted"):
        load_plan_constraints(bad)
    bad.write_text(text.replace("last_day: 146", "last_day: 10"))
    with pytest.raises(ConfigError, match=r"last_day: must come after first_day \(15\), got 10"):
        load_plan_constraints(bad)
    assert main(["--plan", str(bad), "--out", str(tmp_path / "x.yaml"), "--quiet"]) == 2
    bad.write_text(text.replace("revised_backlash: [0.75]", "revised_backlash: [0.55]"))
    with pytest.raises(ConfigError, match=r"half_sizes_deg\.revised_backlash\[0\]: must be a positive multiple of "
                                          r"0\.125 deg, got 0\.55"):
        load_plan_constraints(bad)
    bad.write_text(text.replace("revised_backlash: [0.75]", "spiral: [0.75]"))
    with pytest.raises(ConfigError, match=r"half_sizes_deg\.spiral: unknown key"):
        load_plan_constraints(bad)
    bad.write_text(text.replace("patterns: [initial_box, revised_backlash]", "patterns: [revised_backlash]"))
    with pytest.raises(ConfigError, match=r"first_patterns: must be among patterns \['revised_backlash'\], "
                                          r"got \['initial_box'\]"):
        load_plan_constraints(bad)


def test_a_local_cluster_scores_the_candidates_as_this_process_does(world: WorldConfig) -> None:
    """The same search on a 2-worker LocalCluster: the same schedule, objective and count of
    schedules scored (the workers' cached prefixes change where a pass is predicted, not its result)."""
    from hga_pointing.engine import Engine, Session

    small = dataclasses.replace(SMALL, max_calibrations=3, max_sweeps=1)
    alone = Planner(three_calibrations(world), small).optimise()
    with Session(Engine(None, 2)) as session:
        cluster = Planner(three_calibrations(world), small, session=session).optimise()
    assert cluster.schedule == alone.schedule
    assert cluster.objective_arcmin == alone.objective_arcmin
    assert cluster.schedules_evaluated == alone.schedules_evaluated


def test_a_planned_schedule_given_as_the_start_is_the_start_unchanged(world: WorldConfig) -> None:
    """hga-plan's own output (days inside their view periods, the flip-flop pair at day 111.5) read
    back as a start keeps every calibration where it is: the start is predicted as given."""
    planned = load_schedule(Path(__file__).parents[2] / "config" / "schedule_planned.yaml")
    planner = Planner(world, load_plan_constraints())
    slots = planner.from_schedule(planned)
    again = planner.schedule(slots).calibrations
    assert [(c.day_from_launch, c.solution, c.pattern, c.half_size_rad) for c in again] == \
        [(c.day_from_launch, c.solution, c.pattern, c.half_size_rad) for c in planned.calibrations]
    assert [s.movable for s in slots].count(False) == 2   # the flip-flop pair
