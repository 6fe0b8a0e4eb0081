"""``plan.yaml``: the constraints and objective of the calibration planner (``hga-plan``)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from hga_pointing.config.paths import PLAN_FILE, default_path
from hga_pointing.config.schedule import (
    HALF_SIZE_GRID_RAD,
    HALF_SIZE_MAX_DEG,
    SCHEDULE_MAX_DAY,
    Pattern,
    half_size_on_grid,
)
from hga_pointing.config.yaml_reading import (
    _boolean,
    _check_keys,
    _choice,
    _describe,
    _integer,
    _mapping,
    _number,
    _top_level,
    _Where,
)
from hga_pointing.constants import DEG

OBJECTIVES = ("mercury", "venus", "weighted")
"""What the planner minimises: the 3-sigma semi-major at Mercury, at Venus, or their weighted sum."""
MAX_PLAN_CALIBRATIONS = 30
"""The most calibrations a plan may ask for."""


@dataclass(frozen=True)
class PlanConstraints:
    """What a plan must respect, and what it minimises (days from launch).

    Attributes:
        max_calibrations: at most this many calibrations.
        min_spacing_days: between two calibration days (the flip-flop pair exempt).
        first_day, last_day: the days a calibration may be placed on.
        min_elevation_deg: DSS-14 elevation limit over the whole pass.
        flip_flop_pair: one calibration in each solution on the flip-flop day.
        patterns: the patterns a calibration may fly.
        first_patterns: the patterns the first calibration may fly.  It points
            uncompensated, off the Earth by the a-priori error of Table 3 (a degree or
            more), and the prediction, made at the ground's mean, does not see the
            points that such an error moves off the beam and the level screens then
            drop; the memo flew its initial box pattern there (Section IV).
        half_sizes_rad: pattern -> the half-sizes it may fly (on its grid:
            :data:`~hga_pointing.config.schedule.HALF_SIZE_GRID_RAD`); a pattern not
            named flies its default size only.
        objective: ``mercury``, ``venus`` or ``weighted``.
        weight_venus, weight_mercury: the weights of ``weighted``.
        day_steps: the moves of one calibration tried per sweep, days.
        max_sweeps: coordinate-descent sweeps at most.
        insertion_stride_days: one more calibration is tried every this many days.
    """

    max_calibrations: int
    min_spacing_days: float
    first_day: float
    last_day: float
    min_elevation_deg: float
    flip_flop_pair: bool
    patterns: tuple[Pattern, ...]
    first_patterns: tuple[Pattern, ...]
    objective: str
    weight_venus: float
    weight_mercury: float
    day_steps: tuple[int, ...]
    max_sweeps: int
    insertion_stride_days: int
    half_sizes_rad: Mapping[Pattern, tuple[float, ...]] = field(default_factory=dict)


def load_plan_constraints(path: Path | str | None = None) -> PlanConstraints:
    """Read ``plan.yaml`` (default: the shipped one).

    Raises:
        ConfigError: naming the file and the key, for anything missing, unknown,
            out of range or inconsistent (``first_day`` after ``last_day``).
    """
    plan_path = Path(path) if path is not None else default_path(PLAN_FILE)
    doc, where = _top_level(plan_path)
    _check_keys(doc, where, ("max_calibrations", "min_spacing_days", "first_day", "last_day", "min_elevation_deg",
                             "flip_flop_pair", "patterns", "first_patterns", "objective", "weights", "search"),
                ("half_sizes_deg",))
    count = _integer(doc["max_calibrations"], where.child("max_calibrations"), minimum=1)
    if count > MAX_PLAN_CALIBRATIONS:
        raise where.child("max_calibrations").error(f"must be <= {MAX_PLAN_CALIBRATIONS}, got {count}")
    first = _number(doc["first_day"], where.child("first_day"), minimum=0.0, maximum=SCHEDULE_MAX_DAY)
    last = _number(doc["last_day"], where.child("last_day"), minimum=0.0, maximum=SCHEDULE_MAX_DAY)
    if last <= first:
        raise where.child("last_day").error(f"must come after first_day ({first:g}), got {last:g}")
    patterns = _patterns(doc["patterns"], where.child("patterns"))
    first_patterns = _patterns(doc["first_patterns"], where.child("first_patterns"))
    outside = [p.value for p in first_patterns if p not in patterns]
    if outside:
        raise where.child("first_patterns").error(f"must be among patterns {[p.value for p in patterns]}, "
                                                  f"got {outside}")
    half_sizes = _half_sizes(doc.get("half_sizes_deg", {}), where.child("half_sizes_deg"), patterns)
    weights = _mapping(doc["weights"], where.child("weights"))
    _check_keys(weights, where.child("weights"), ("venus", "mercury"))
    search = _mapping(doc["search"], where.child("search"))
    _check_keys(search, where.child("search"), ("day_steps", "max_sweeps", "insertion_stride_days"))
    steps_node = search["day_steps"]
    if not isinstance(steps_node, list) or not steps_node:
        raise where.child("search").child("day_steps").error(f"must be a non-empty list, got {_describe(steps_node)}")
    steps = tuple(_integer(v, where.child("search").child("day_steps").item(k), minimum=1)
                  for k, v in enumerate(steps_node))
    return PlanConstraints(
        max_calibrations=count,
        min_spacing_days=_number(doc["min_spacing_days"], where.child("min_spacing_days"), minimum=0.0,
                                 maximum=SCHEDULE_MAX_DAY),
        first_day=first, last_day=last,
        min_elevation_deg=_number(doc["min_elevation_deg"], where.child("min_elevation_deg"), minimum=-5.0,
                                  maximum=89.0),
        flip_flop_pair=_boolean(doc["flip_flop_pair"], where.child("flip_flop_pair")),
        patterns=patterns,
        first_patterns=first_patterns,
        objective=_choice(doc["objective"], where.child("objective"), OBJECTIVES),
        weight_venus=_number(weights["venus"], where.child("weights").child("venus"), minimum=0.0),
        weight_mercury=_number(weights["mercury"], where.child("weights").child("mercury"), minimum=0.0),
        day_steps=steps,
        max_sweeps=_integer(search["max_sweeps"], where.child("search").child("max_sweeps"), minimum=0),
        insertion_stride_days=_integer(search["insertion_stride_days"],
                                       where.child("search").child("insertion_stride_days"), minimum=1),
        half_sizes_rad=half_sizes,
    )


def _patterns(node: object, where: _Where) -> tuple[Pattern, ...]:
    """A non-empty list of pattern names."""
    if not isinstance(node, list) or not node:
        raise where.error(f"must be a non-empty list, got {_describe(node)}")
    return tuple(Pattern(_choice(p, where.item(k), (x.value for x in Pattern))) for k, p in enumerate(node))


def _half_sizes(node: object, where: _Where, patterns: tuple[Pattern, ...]) -> dict[Pattern, tuple[float, ...]]:
    """pattern name -> a non-empty list of half-sizes, deg, each on the pattern's grid."""
    entry = _mapping(node, where)
    _check_keys(entry, where, (), [p.value for p in patterns])
    out: dict[Pattern, tuple[float, ...]] = {}
    for name, sizes in entry.items():
        pattern = Pattern(name)
        if not isinstance(sizes, list) or not sizes:
            raise where.child(name).error(f"must be a non-empty list, got {_describe(sizes)}")
        values = []
        for k, value in enumerate(sizes):
            deg = _number(value, where.child(name).item(k), minimum=0.0, maximum=HALF_SIZE_MAX_DEG)
            rad = half_size_on_grid(pattern, deg)
            if rad is None:
                raise where.child(name).item(k).error(
                    f"must be a positive multiple of {HALF_SIZE_GRID_RAD[pattern] / DEG:g} deg, got {deg:g}")
            values.append(rad)
        out[pattern] = tuple(sorted(set(values)))
    return out
