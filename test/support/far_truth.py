"""Truths far outside the Table 3 prior, along the memo's own late estimates (tests only).

The memo's calibration-11 estimates of z1..z9 (Table 3) lie 7-12 sigma outside its
a priori.  Scaled so that the nominal pointing misses the Earth by a chosen angle at
calibration 1, they give the campaigns that the Earth acquisition search and the
prior check exist for.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from hga_pointing.config import TRUTH_GEOMETRIC_KEYS
from hga_pointing.constants import MRAD, SECONDS_PER_DAY
from hga_pointing.estimation.scoring import boresight_error
from hga_pointing.model.error_model import to_table_units
from hga_pointing.model.pointing import Solution
from hga_pointing.model.trajectory import Trajectory
from hga_pointing.sim.world import Navigation, TruthSignal, WorldConfig

MEMO_CAL11_MRAD = np.array([10.4, 18.2, 0.1, 10.4, 3.3, 11.1, 35.6, 9.8, 30.0])
"""Table 3, calibration 11: z1..z9, mrad."""


def nominal_miss_deg(world: WorldConfig) -> float:
    """How far the nominal (uncompensated) pointing misses the Earth at calibration 1, deg."""
    nav = Navigation(world, Trajectory.default()).record(
        world.schedule.calibrations[0].day_from_launch * SECONDS_PER_DAY)
    return math.degrees(boresight_error(world, TruthSignal(world), nav, Solution.PRIMARY, None, (0.0, 0.0)).error_rad)


def memo_direction_truth(world: WorldConfig, miss_deg: float) -> WorldConfig:
    """``world`` with z1..z9 along the memo's calibration-11 estimates, scaled to miss by ``miss_deg``."""
    def scaled(scale: float) -> WorldConfig:
        z = world.truth.z_si.copy()
        z[:9] = MEMO_CAL11_MRAD * MRAD * scale
        return world.with_truth(replace(world.truth, z_si=z))

    low, high = 0.0, 3.0
    for _ in range(40):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if nominal_miss_deg(scaled(middle)) < miss_deg else (low, middle)
    flown = scaled(low)
    if abs(nominal_miss_deg(flown) - miss_deg) > 1e-6:
        raise AssertionError(f"no scale of the memo's direction misses by {miss_deg} deg")
    return flown


def write_truth_yaml(world: WorldConfig, path: Path) -> Path:
    """The geometric part of ``world``'s truth as a truth file (Table 3 units), over the shipped one."""
    values = to_table_units(world.truth.z_si)
    path.write_text("".join(f"{key}: {float(v)!r}\n" for key, v in zip(TRUTH_GEOMETRIC_KEYS, values, strict=False)))
    return path
