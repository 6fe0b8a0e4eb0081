"""A calibration schedule that minimises the predicted encounter ellipse, under the plan's constraints.

The decision variables are the calibration days, the pattern of each and its
half-size (among ``half_sizes_deg``), and how many calibrations there are (up to
``max_calibrations``).  The first calibration flies one of ``first_patterns``.  What a day allows
follows from the mission:

- the gimbal solution: primary before the flip-flop day, secondary after it
  (Section II), and with ``flip_flop_pair`` one calibration in each on the
  flip-flop day itself, as Table A1 flew calibrations 7 and 8; the pair stays
  on that day;
- the time of day: the whole pass (set-up and pattern) inside the DSS-14 view
  period that rises on that day, centred on it
  (:mod:`hga_pointing.model.visibility`); a day with no such period is not a
  candidate;
- the spacing: at least ``min_spacing_days`` between calibration days.

The search is a coordinate descent from the memo's schedule, moved onto view
periods.  Each sweep takes every movable calibration in turn (last first), tries
it at each allowed day step either way and with each allowed pattern, and keeps
the best move if it lowers the objective; then, while a calibration may still be
added, it tries one more every ``insertion_stride_days`` and keeps the best.  The sweeps
stop when one changes nothing, or after ``max_sweeps``.  Every
evaluation is :class:`~hga_pointing.planning.predict.SchedulePredictor`'s
linearised filter, which repredicts only the calibrations after the one that
moved; the candidates of a step are scored side by side on the engine.  The
result is a local optimum, and the search says how many schedules and passes it
evaluated.
"""

from __future__ import annotations

import math
import time
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

from hga_pointing.config import Calibration, MissionEvents, Pattern, PlanConstraints, Schedule
from hga_pointing.engine import Engine, Session
from hga_pointing.errors import HgaError
from hga_pointing.model.pointing import Solution
from hga_pointing.model.trajectory import Trajectory
from hga_pointing.model.visibility import ViewPeriod, view_periods
from hga_pointing.planning.predict import SchedulePrediction, SchedulePredictor
from hga_pointing.sequencing.actions import SequencerConfig
from hga_pointing.sequencing.legs import build_pattern
from hga_pointing.sequencing.patterns import half_size_of
from hga_pointing.sim.world import WorldConfig

DAY_DECIMALS = 5
"""Calibration times are written to 1e-5 day (0.9 s)."""
IMPROVEMENT_ARCMIN = 1.0e-4
"""A move must lower the objective by more than this to be kept."""
SETUP_MARGIN_S = 600.0
"""Time kept free before the pattern inside the view period, s (the set-up slews, acquisition)."""


@dataclass(frozen=True)
class Slot:
    """One planned calibration: its day (whole days from launch), pattern, solution and the
    pattern's half-size (None: the pattern's default)."""

    day: int
    pattern: Pattern
    solution: Solution
    movable: bool = True
    half_size_rad: float | None = None


def objective_arcmin(prediction: SchedulePrediction, constraints: PlanConstraints) -> float:
    """The plan's objective: a 3-sigma semi-major, or the weighted sum of both (arcmin)."""
    if constraints.objective == "mercury":
        return prediction.semimajor_3sigma_arcmin("mercury")
    if constraints.objective == "venus":
        return prediction.semimajor_3sigma_arcmin("venus")
    return (constraints.weight_venus * prediction.semimajor_3sigma_arcmin("venus")
            + constraints.weight_mercury * prediction.semimajor_3sigma_arcmin("mercury"))


@dataclass(frozen=True)
class PlanResult:
    """The optimised schedule and what the search did."""

    schedule: Schedule
    prediction: SchedulePrediction
    objective_arcmin: float
    start_objective_arcmin: float
    schedules_evaluated: int
    passes_predicted: int
    sweeps: int
    wall_time_s: float
    binding: tuple[str, ...]
    """The constraints the optimum presses against (a day at first_day/last_day, two days at the
    minimum spacing, all calibrations used)."""


PlannerInputs = tuple[str, WorldConfig, SequencerConfig | None, MissionEvents, PlanConstraints]
"""What every evaluation of one planner shares: its token, world, sequencer settings, events, constraints."""
_PREDICTORS: dict[str, SchedulePredictor] = {}
"""This process's predictor per planner token: a worker keeps the prefixes it predicted between batches."""


def score_schedule(shared: PlannerInputs, calibrations: tuple[Calibration, ...]) -> tuple[float, int]:
    """The objective of one candidate schedule, and the passes it had to predict (run on the engine)."""
    token, world, sequencer, events, constraints = shared
    predictor = _PREDICTORS.get(token)
    if predictor is None:
        _PREDICTORS.clear()  # one planner at a time in a process
        predictor = _PREDICTORS[token] = SchedulePredictor(world, sequencer, events)
    before = predictor.passes_predicted
    value = objective_arcmin(predictor.predict(calibrations), constraints)
    return value, predictor.passes_predicted - before


class Planner:
    """Coordinate descent over calibration days and patterns (see the module docstring).

    The candidates of one step (every move of one calibration, or every insertion)
    are scored as one batch on ``session`` (:class:`~hga_pointing.engine.Session`:
    this process, a LocalCluster or a cluster), each worker keeping the prefixes it
    has predicted.
    """

    def __init__(self, world: WorldConfig, constraints: PlanConstraints, predictor: SchedulePredictor | None = None,
                 trajectory: Trajectory | None = None, progress: Callable[[str], None] | None = None,
                 session: Session | None = None) -> None:
        self.world = world
        self.constraints = constraints
        self.events = world.schedule.events
        self.predictor = predictor or SchedulePredictor(world, events=self.events)
        self.trajectory = trajectory or Trajectory.default()
        self.progress = progress
        self.session = session or Session(Engine(None, 1))
        self.evaluated = 0
        self.passes_predicted = 0
        self._token = uuid.uuid4().hex
        _PREDICTORS.clear()
        _PREDICTORS[self._token] = self.predictor
        self._inputs: PlannerInputs = (self._token, world, self.predictor.sequencer, self.events, constraints)
        periods = view_periods(self.trajectory, constraints.first_day - 1.0, constraints.last_day + 2.0,
                               constraints.min_elevation_deg)
        self._periods: dict[int, ViewPeriod] = {}
        for period in periods:
            day = math.floor(period.rise_day)
            if constraints.first_day <= day <= constraints.last_day and day not in self._periods:
                self._periods[day] = period
        self._duration_s: dict[tuple[Pattern, float | None], float] = {}

    # --- patterns and their sizes ----------------------------------------------------
    def half_sizes(self, pattern: Pattern) -> tuple[float, ...]:
        """The half-sizes ``pattern`` may fly (rad): the plan's, or its default alone."""
        return self.constraints.half_sizes_rad.get(pattern) or (half_size_of(pattern.value, None),)

    def sized(self, slot: Slot, pattern: Pattern | None = None) -> Slot:
        """``slot`` flying ``pattern`` (default: its own) at the allowed half-size nearest its
        current one, or the pattern's default when it has none."""
        pattern = pattern or slot.pattern
        target = half_size_of(pattern.value, slot.half_size_rad if pattern is slot.pattern else None)
        return replace(slot, pattern=pattern, half_size_rad=min(self.half_sizes(pattern),
                                                                key=lambda h: (abs(h - target), h)))

    def duration_s(self, pattern: Pattern, half_size_rad: float | None) -> float:
        """The pass's length: the pattern and the set-up margin, s."""
        key = (pattern, half_size_rad)
        if key not in self._duration_s:
            self._duration_s[key] = build_pattern(pattern.value, 1.0, 0.5, self.predictor.sequencer,
                                                  half_size_rad).duration_s + SETUP_MARGIN_S
        return self._duration_s[key]

    # --- days and times ---------------------------------------------------------
    def start_day(self, day: int, pattern: Pattern, half_size_rad: float | None = None) -> float | None:
        """The calibration time on ``day``: its pass centred in the view period rising that day."""
        period = self._periods.get(day)
        if period is None:
            return None
        duration = self.duration_s(pattern, half_size_rad)
        start = 0.5 * (period.rise_day + period.set_day) - 0.5 * duration / 86400.0
        return round(start, DAY_DECIMALS) if period.holds(start, duration) else None

    def solution_on(self, day: int) -> Solution | None:
        """The solution a calibration on ``day`` flies (None on the flip-flop day: the pair's)."""
        flip = self.events.flip_flop_day
        if day < flip:
            return Solution.PRIMARY
        if day > flip:
            return Solution.SECONDARY
        return None

    def feasible(self, slots: Sequence[Slot]) -> bool:
        """Days in range and order, spaced, each with a view period that holds its pass, the first
        calibration flying one of ``first_patterns``, and every half-size allowed."""
        c = self.constraints
        if len(slots) > c.max_calibrations:
            return False
        for k, slot in enumerate(slots):
            if slot.half_size_rad is not None and slot.half_size_rad not in self.half_sizes(slot.pattern):
                return False
            if not c.first_day <= slot.day <= c.last_day or \
                    self.start_day(slot.day, slot.pattern, slot.half_size_rad) is None:
                return False
            if k == 0 and slot.pattern not in c.first_patterns:
                return False
            if k and slot.day < slots[k - 1].day:
                return False
            if k and not (slot.day == slots[k - 1].day and not slot.movable and not slots[k - 1].movable) \
                    and slot.day - slots[k - 1].day < c.min_spacing_days:
                return False
            expected = self.solution_on(slot.day)
            if expected is not None and slot.solution is not expected:
                return False
        return True

    def schedule(self, slots: Sequence[Slot]) -> Schedule:
        cals = []
        for number, slot in enumerate(slots, start=1):
            start = self.start_day(slot.day, slot.pattern, slot.half_size_rad)
            assert start is not None
            cals.append(Calibration(number, start, slot.solution, slot.pattern, slot.half_size_rad))
        return Schedule(tuple(cals), self.events)

    def evaluate_all(self, candidates: Sequence[Sequence[Slot]]) -> list[float]:
        """The objective of every candidate, as one batch on the session.

        Raises:
            HgaError: a candidate's prediction failed (with the worker's error).
        """
        if not candidates:
            return []
        outcomes = self.session.run_all(score_schedule, [self.schedule(c).calibrations for c in candidates],
                                        shared=self._inputs, label="candidates", progress=False)
        failed = [o for o in outcomes if not o.ok]
        if failed:
            raise HgaError(f"hga-plan: predicting a candidate schedule failed: {failed[0].error}\n"
                           f"{failed[0].traceback}")
        self.evaluated += len(outcomes)
        self.passes_predicted += sum(o.value[1] for o in outcomes)
        return [float(o.value[0]) for o in outcomes]

    def evaluate(self, slots: Sequence[Slot]) -> float:
        return self.evaluate_all([slots])[0]

    def _best(self, candidates: list[list[Slot]]) -> tuple[float, list[Slot]] | None:
        values = self.evaluate_all(candidates)
        if not values:
            return None
        k = min(range(len(values)), key=values.__getitem__)
        return values[k], candidates[k]

    # --- the starting schedule -----------------------------------------------------
    def from_schedule(self, schedule: Schedule) -> list[Slot]:
        """``schedule``'s calibrations on the nearest days that allow them (pattern kept when allowed)."""
        slots: list[Slot] = []
        pair_day = int(self.events.flip_flop_day) if self.constraints.flip_flop_pair else None
        for cal in schedule.calibrations:
            day = math.floor(cal.day_from_launch)   # the day whose view period holds it (its output's days)
            pattern = cal.pattern if cal.pattern in self.constraints.patterns else self.constraints.patterns[-1]
            size = self.sized(Slot(day, cal.pattern, cal.solution, half_size_rad=cal.half_size_rad), pattern)
            if day == pair_day:
                slots.append(replace(size, movable=False))
                continue
            for delta in sorted(range(-20, 21), key=abs):
                candidate = day + delta
                solution = self.solution_on(candidate)
                if candidate != pair_day and solution is not None and \
                        self.start_day(candidate, pattern, size.half_size_rad) is not None:
                    slots.append(replace(size, day=candidate, solution=solution))
                    break
        if pair_day is not None and not any(not s.movable for s in slots):
            pattern = self.constraints.patterns[-1]
            slots += [self.sized(Slot(pair_day, pattern, Solution.PRIMARY, False)),
                      self.sized(Slot(pair_day, pattern, Solution.SECONDARY, False))]
        slots.sort(key=lambda s: (s.day, s.solution is Solution.SECONDARY))
        while len(slots) > self.constraints.max_calibrations:
            slots.remove(next(s for s in slots if s.movable))
        if slots and slots[0].pattern not in self.constraints.first_patterns:
            slots[0] = self.sized(slots[0], self.constraints.first_patterns[0])
        return self._repair(slots)

    def _repair(self, slots: list[Slot]) -> list[Slot]:
        """Push days apart (later ones later) until the spacing holds; drop what no longer fits."""
        out: list[Slot] = []
        for slot in slots:
            if out and slot.movable:
                day = slot.day
                while day <= self.constraints.last_day and not self.feasible([*out, replace(slot, day=day)]):
                    day += 1
                if day > self.constraints.last_day:
                    continue
                slot = replace(slot, day=day, solution=self.solution_on(day) or slot.solution)
            out.append(slot)
        return out

    # --- the search ---------------------------------------------------------------
    def _moves(self, slots: list[Slot], k: int) -> list[list[Slot]]:
        slot = slots[k]
        moves = []
        for step in self.constraints.day_steps:
            for sign in (1, -1):
                day = slot.day + sign * step
                solution = self.solution_on(day)
                if solution is None:
                    continue
                moved = replace(slot, day=day, solution=solution)
                candidate = sorted([*slots[:k], moved, *slots[k + 1:]],
                                   key=lambda s: (s.day, s.solution is Solution.SECONDARY))
                if self.feasible(candidate):
                    moves.append(candidate)
        for pattern in self.constraints.patterns:
            if pattern is not slot.pattern:
                candidate = [*slots[:k], self.sized(slot, pattern), *slots[k + 1:]]
                if self.feasible(candidate):
                    moves.append(candidate)
        for size in self.half_sizes(slot.pattern):
            if size != slot.half_size_rad:
                candidate = [*slots[:k], replace(slot, half_size_rad=size), *slots[k + 1:]]
                if self.feasible(candidate):
                    moves.append(candidate)
        return moves

    def _insertions(self, slots: list[Slot]) -> list[list[Slot]]:
        if len(slots) >= self.constraints.max_calibrations:
            return []
        out = []
        for day in sorted(self._periods)[::self.constraints.insertion_stride_days]:
            solution = self.solution_on(day)
            if solution is None:
                continue
            for pattern in self.constraints.patterns:
                candidate = sorted([*slots, self.sized(Slot(day, pattern, solution))],
                                   key=lambda s: (s.day, s.solution is Solution.SECONDARY))
                if self.feasible(candidate):
                    out.append(candidate)
        return out

    def optimise(self, start: Schedule | None = None) -> PlanResult:
        """The best schedule the descent reaches from ``start`` (default: the world's)."""
        wall0 = time.perf_counter()
        slots = self.from_schedule(start or self.world.schedule)
        best = self.evaluate(slots)
        first = best
        sweeps = 0
        while sweeps < self.constraints.max_sweeps:
            sweeps += 1
            improved = False
            for k in reversed(range(len(slots))):
                if not slots[k].movable:
                    continue
                found = self._best(self._moves(slots, k))
                if found is not None and found[0] < best - IMPROVEMENT_ARCMIN:
                    best, slots = found
                    improved = True
            found = self._best(self._insertions(slots))
            if found is not None and found[0] < best - IMPROVEMENT_ARCMIN:
                best, slots = found
                improved = True
            if self.progress:
                self.progress(f"sweep {sweeps}: {len(slots)} calibrations, {self.constraints.objective} "
                              f"{best:.3f} arcmin ({self.evaluated} schedules)")
            if not improved:
                break
        schedule = self.schedule(slots)
        prediction = self.predictor.predict(schedule.calibrations)
        return PlanResult(schedule, prediction, best, first, self.evaluated, self.passes_predicted, sweeps,
                          time.perf_counter() - wall0, self.binding(slots))

    def binding(self, slots: Sequence[Slot]) -> tuple[str, ...]:
        """The constraints the schedule presses against."""
        c = self.constraints
        found = []
        if len(slots) >= c.max_calibrations:
            found.append(f"max_calibrations ({c.max_calibrations})")
        if slots and slots[-1].day >= c.last_day:
            found.append(f"last_day ({c.last_day:g})")
        if slots and slots[0].day <= c.first_day:
            found.append(f"first_day ({c.first_day:g})")
        tight = [f"{a.day}-{b.day}" for a, b in zip(slots, slots[1:], strict=False)
                 if a.movable and b.day - a.day <= c.min_spacing_days]
        if tight:
            found.append(f"min_spacing_days ({c.min_spacing_days:g}: days {', '.join(tight)})")
        return tuple(found)
