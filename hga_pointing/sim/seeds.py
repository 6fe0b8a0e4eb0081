"""One seed, one campaign: independent random streams per component.

Every component (truth draw, attitude limit cycle, each actuator, the AGC
receiver per band, ...) draws from its own Generator derived from the
campaign seed and a fixed component key, so the offline campaign and the
node graph (where each component lives in its own process) draw the same
numbers for the same seed (developer rule 6).
"""

from __future__ import annotations

import zlib

import numpy as np

COMPONENTS = (
    "truth", "attitude", "aps_boom", "aps_dish", "agc_x", "agc_s", "monte_carlo",
)


def component_key(component: str) -> int:
    """A stable integer key for a component name (CRC-32 of the name)."""
    if component not in COMPONENTS:
        raise KeyError(f"unknown random-stream component {component!r}; known: {', '.join(COMPONENTS)}")
    return zlib.crc32(component.encode("ascii"))


def generator(seed: int, component: str, *extra: int) -> np.random.Generator:
    """The Generator of ``component`` for campaign ``seed`` (and optional sub-keys,
    e.g. the calibration number)."""
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    return np.random.default_rng(np.random.SeedSequence(entropy=seed, spawn_key=(component_key(component), *extra)))
