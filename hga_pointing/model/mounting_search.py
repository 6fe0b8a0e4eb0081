"""Choose the HGA clock alpha and cone beta (Table 1) from the memo's Fig. 3 story.

The memo never prints alpha and beta, only what they implied (Section II, Table A1): which of the
primary and secondary (boom, dish) solutions was usable when, and which was in use at each calibration.
:func:`score_mounting` scores one mounting against those statements (:class:`PatternScore`) and
:func:`search_mounting` searches for the best (:class:`SearchResult`): a coarse grid over all clock
(0..360) and cone (0..180) angles, then a fine grid around the best coarse cells; a candidate must
satisfy every statement on a 0.25-day grid (days 0..150), and among those the search maximises
``objective_deg = margin_deg - SHORTFALL_WEIGHT_DEG_PER_DAY * shortfall_days``.
Run ``python -m hga_pointing.cli.mounting`` to print the result, and add ``--write`` to store it in
``config/mission.yaml`` (``hga:`` section).

Design notes: docs/design.md, "model/mounting_search.py: choosing the HGA mounting".
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hga_pointing.constants import (
    DEG,
    DISH_MIN_RAD,
    FLIP_FLOP_DAY,
    PRIMARY_ONLY_UNTIL_DAY,
    SECONDARY_ONLY_FROM_DAY,
)
from hga_pointing.errors import ConfigError
from hga_pointing.model.earth_track import nominal_angles, range_margin_rad
from hga_pointing.model.frames import HgaMounting
from hga_pointing.model.pointing import a_to_n
from hga_pointing.model.trajectory import Trajectory

PRIMARY_CALIBRATION_DAYS = (19.0, 35.0, 62.0, 73.0, 111.0)
"""Table A1: calibrations 1, 2, 4, 5, 7 on the primary solution (days from launch)."""
SECONDARY_CALIBRATION_DAYS = (111.0, 119.0, 129.0, 137.0, 147.0)
"""Table A1: calibrations 8, 9, 10, 11 and the Mercury encounter on the secondary."""
SECONDARY_ONLY_UNTIL_DAY = 150.0
"""The secondary-only span is checked from day 135 to this day."""
DAY_STEP = 0.25
"""Sampling of the mission for the pattern checks, days."""
SHORTFALL_WEIGHT_DEG_PER_DAY = 1.0
"""Objective: 1 deg of range margin is worth 1 day of the both-usable window."""
COARSE_STEP_DEG = 1.0
FINE_STEP_DEG = 0.05
FINE_HALF_WIDTH_STEPS = 1.5
"""The fine grid spans +-1.5 coarse steps around each refined coarse cell."""
CANDIDATES_REFINED = 5
DECIMALS = 2
"""The chosen angles are rounded to 0.01 deg before being re-checked and stored."""


@dataclass(frozen=True)
class PatternScore:
    """How well one mounting reproduces the Section II / Table A1 pattern.

    Attributes:
        feasible: every statement holds on the sampled days.
        violations: which statements fail (empty when feasible).
        first_secondary_day: first day the secondary is reachable.
        last_primary_day: last day the primary is reachable.
        shortfall_days: loss of the (75, 135) both-usable window.
        margin_rad: smallest dish margin (all days) / in-use margin (calibrations).
        objective_deg: margin_deg - weight * shortfall_days (-inf if infeasible).
    """

    feasible: bool
    violations: tuple[str, ...]
    first_secondary_day: float
    last_primary_day: float
    shortfall_days: float
    margin_rad: float
    objective_deg: float


def mission_days(day_step: float = DAY_STEP) -> NDArray[np.float64]:
    """Days 0..150 on a grid that contains every calibration day exactly."""
    count = int(round(SECONDARY_ONLY_UNTIL_DAY / day_step))
    return np.linspace(0.0, count * day_step, count + 1)


def _indices(days: NDArray[np.float64], wanted: Sequence[float]) -> NDArray[np.intp]:
    index = np.searchsorted(days, np.asarray(wanted) - 1.0e-9, side="left")
    index = np.clip(index, 0, days.size - 1)
    if not np.allclose(days[index], wanted, atol=1.0e-9):
        raise ConfigError(f"day_step: the day grid must contain the days {tuple(wanted)}")
    return index


def _crossing_days(days: NDArray[np.float64], margin: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per column of ``margin`` (n_days, m): first day it becomes >= 0 (interpolated)."""
    inside = margin >= 0.0
    has = inside.any(axis=0)
    first = np.argmax(inside, axis=0)
    prev = np.maximum(first - 1, 0)
    cols = np.arange(margin.shape[1])
    m0 = margin[prev, cols]
    m1 = margin[first, cols]
    with np.errstate(divide="ignore", invalid="ignore"):
        fraction = np.where(first > 0, -m0 / (m1 - m0), 0.0)
    crossing = days[prev] + fraction * (days[first] - days[prev])
    return np.where(has, crossing, np.nan)


@dataclass(frozen=True)
class _GridScores:
    feasible: NDArray[np.bool_]
    first_secondary_day: NDArray[np.float64]
    last_primary_day: NDArray[np.float64]
    shortfall_days: NDArray[np.float64]
    margin_rad: NDArray[np.float64]
    objective_deg: NDArray[np.float64]
    checks: dict[str, NDArray[np.bool_]]


def _score_arrays(
    days: NDArray[np.float64],
    earth_unit_a: NDArray[np.float64],
    mountings: Sequence[HgaMounting],
    shortfall_weight_deg_per_day: float,
) -> _GridScores:
    """Score many mountings at once: arrays are (n_days, m)."""
    matrices = np.stack([a_to_n(mounting) for mounting in mountings])  # (m, 3, 3)
    direction_n = np.einsum("mij,dj->dmi", matrices, earth_unit_a)  # (n_days, m, 3)
    shape = direction_n.shape[:2]
    angles = nominal_angles(direction_n.reshape(-1, 3))
    boom_p = angles.primary_boom_rad.reshape(shape)
    dish_p = angles.primary_dish_rad.reshape(shape)
    margin_p = range_margin_rad(boom_p, dish_p)
    margin_s = range_margin_rad(
        angles.secondary_boom_rad.reshape(shape), angles.secondary_dish_rad.reshape(shape)
    )
    early = days <= PRIMARY_ONLY_UNTIL_DAY
    late = (days >= SECONDARY_ONLY_FROM_DAY) & (days <= SECONDARY_ONLY_UNTIL_DAY)
    flip = _indices(days, [FLIP_FLOP_DAY])[0]
    cal_p = _indices(days, PRIMARY_CALIBRATION_DAYS)
    cal_s = _indices(days, SECONDARY_CALIBRATION_DAYS)
    checks = {
        "primary reachable to day 75": np.all(margin_p[early] >= 0.0, axis=0),
        "secondary out of range to day 75": np.all(margin_s[early] < 0.0, axis=0),
        "both reachable on day 111": (margin_p[flip] >= 0.0) & (margin_s[flip] >= 0.0),
        "secondary reachable from day 135": np.all(margin_s[late] >= 0.0, axis=0),
        "primary out of range from day 135": np.all(margin_p[late] < 0.0, axis=0),
        "primary reachable on its calibration days": np.all(margin_p[cal_p] >= 0.0, axis=0),
        "secondary reachable on its calibration days": np.all(margin_s[cal_s] >= 0.0, axis=0),
    }
    feasible = np.logical_and.reduce(list(checks.values()))
    first_secondary = _crossing_days(days, margin_s)
    last_primary = _crossing_days(days[::-1], margin_p[::-1])
    shortfall = (first_secondary - PRIMARY_ONLY_UNTIL_DAY) + (SECONDARY_ONLY_FROM_DAY - last_primary)
    margin = np.minimum.reduce(
        [
            np.min(dish_p - DISH_MIN_RAD, axis=0),
            np.min(margin_p[cal_p], axis=0),
            np.min(margin_s[cal_s], axis=0),
        ]
    )
    objective = np.where(
        feasible, margin / DEG - shortfall_weight_deg_per_day * shortfall, -np.inf
    )
    return _GridScores(feasible, first_secondary, last_primary, shortfall, margin, objective, checks)


def score_mounting(
    mounting: HgaMounting,
    trajectory: Trajectory | None = None,
    day_step: float = DAY_STEP,
    shortfall_weight_deg_per_day: float = SHORTFALL_WEIGHT_DEG_PER_DAY,
) -> PatternScore:
    """Check one mounting against the Section II / Table A1 pattern."""
    days = mission_days(day_step)
    unit_a = (trajectory or Trajectory.default()).states(days).earth_unit_a
    grid = _score_arrays(days, unit_a, [mounting], shortfall_weight_deg_per_day)
    violations = tuple(name for name, ok in grid.checks.items() if not bool(ok[0]))
    return PatternScore(
        feasible=bool(grid.feasible[0]),
        violations=violations,
        first_secondary_day=float(grid.first_secondary_day[0]),
        last_primary_day=float(grid.last_primary_day[0]),
        shortfall_days=float(grid.shortfall_days[0]),
        margin_rad=float(grid.margin_rad[0]),
        objective_deg=float(grid.objective_deg[0]),
    )


@dataclass(frozen=True)
class SearchResult:
    """The chosen mounting, its score and how many coarse cells were feasible."""

    mounting: HgaMounting
    score: PatternScore
    feasible_coarse_cells: int


def _grid_mountings(clocks_deg: NDArray[np.float64], cones_deg: NDArray[np.float64]) -> list[HgaMounting]:
    return [HgaMounting(c * DEG, k * DEG) for c in clocks_deg for k in cones_deg]


def objective_grid(
    days: NDArray[np.float64],
    unit_a: NDArray[np.float64],
    clocks_deg: NDArray[np.float64],
    cones_deg: NDArray[np.float64],
    weight: float = SHORTFALL_WEIGHT_DEG_PER_DAY,
) -> NDArray[np.float64]:
    """Objective (deg, -inf where infeasible) over a clock x cone grid, one clock row at a time."""
    objective = np.empty((clocks_deg.size, cones_deg.size))
    for row, clock in enumerate(clocks_deg):
        scores = _score_arrays(days, unit_a, _grid_mountings(np.array([clock]), cones_deg), weight)
        objective[row] = scores.objective_deg
    return objective


def search_mounting(
    trajectory: Trajectory | None = None,
    coarse_step_deg: float = COARSE_STEP_DEG,
    fine_step_deg: float = FINE_STEP_DEG,
    day_step: float = DAY_STEP,
    shortfall_weight_deg_per_day: float = SHORTFALL_WEIGHT_DEG_PER_DAY,
) -> SearchResult:
    """Grid-then-refine search for the clock/cone that best fits the memo (see module doc).

    Raises:
        ConfigError: if no coarse cell satisfies the pattern, or ``day_step``
            does not put every calibration day on the grid.
    """
    days = mission_days(day_step)
    unit_a = (trajectory or Trajectory.default()).states(days).earth_unit_a
    clocks = np.arange(0.0, 360.0, coarse_step_deg)
    cones = np.arange(0.0, 180.0 + 0.5 * coarse_step_deg, coarse_step_deg)
    coarse = objective_grid(days, unit_a, clocks, cones, shortfall_weight_deg_per_day)
    feasible_cells = int(np.isfinite(coarse).sum())
    if feasible_cells == 0:
        raise ConfigError("search_mounting: no clock/cone on the coarse grid satisfies the pattern")
    order = np.argsort(coarse, axis=None)[::-1][:CANDIDATES_REFINED]
    best: tuple[float, float, float] = (-np.inf, 0.0, 0.0)
    half_width = FINE_HALF_WIDTH_STEPS * coarse_step_deg
    offsets = fine_step_deg * np.arange(-np.floor(half_width / fine_step_deg),
                                        np.floor(half_width / fine_step_deg) + 1)
    for flat in order:
        row, col = np.unravel_index(flat, coarse.shape)
        # ndarray.round, which is what np.round calls (numpy's stubs give np.round here a float16 result).
        fine_clocks = (clocks[row] + offsets).round(DECIMALS)
        fine_cones = np.clip(cones[col] + offsets, 0.0, 180.0).round(DECIMALS)
        fine = objective_grid(days, unit_a, fine_clocks, fine_cones, shortfall_weight_deg_per_day)
        i, j = np.unravel_index(int(np.argmax(fine)), fine.shape)
        if fine[i, j] > best[0]:
            best = (float(fine[i, j]), float(fine_clocks[i]), float(fine_cones[j]))
    clock_deg = float(np.mod(best[1], 360.0))
    mounting = HgaMounting(round(clock_deg, DECIMALS) * DEG, round(best[2], DECIMALS) * DEG)
    score = score_mounting(mounting, trajectory, day_step, shortfall_weight_deg_per_day)
    return SearchResult(mounting=mounting, score=score, feasible_coarse_cells=feasible_cells)
