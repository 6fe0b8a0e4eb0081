"""Session-wide test set-up.

- The repository root goes on sys.path, so core unit tests import the
  source tree directly (fast, no install needed).
- DDS stays on loopback and each test session gets its own ROS_DOMAIN_ID,
  inherited by every node process a test starts (developer rule 3).
"""

from __future__ import annotations

import os
import random
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("FASTDDS_DEFAULT_PROFILES_FILE", str(REPO_ROOT / "config" / "fastdds_loopback.xml"))
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
# Fast DDS supports domain ids up to 232; keep clear of 0 (the default) and
# pick one per session so that two sessions side by side never cross-talk.
os.environ["ROS_DOMAIN_ID"] = os.environ.get(
    "HGA_TEST_DOMAIN_ID", str(random.SystemRandom().randint(11, 199))
)


@pytest.fixture(scope="session")
def world():  # type: ignore[no-untyped-def]
    """The shipped configuration with seed 0 (a frozen WorldConfig: safe to share)."""
    from hga_pointing.sim.world import WorldConfig

    return WorldConfig.load(seed=0)
