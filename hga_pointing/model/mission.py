"""Mission configuration: the HGA mounting angles from ``config/mission.yaml``.

The HGA clock alpha and cone beta (Table 1) stayed constant for the whole
flight (Section III).  The memo does not print them; the project chooses them
with :mod:`hga_pointing.model.mounting_search` so that the nominal Earth
track obeys Section II / Fig. 3, and keeps them in the ``hga:`` section of
``config/mission.yaml``::

    hga:
      clock_alpha_deg: <value>
      cone_beta_deg: <value>

Where the file is found (:data:`DEFAULT_MISSION_YAML`): the source tree's
``<repo>/config/mission.yaml`` next to the package if it exists, else the
installed ``share/hga_pointing/config/mission.yaml`` (located with
``ament_index_python`` when that is importable), else the source-tree path
(so that the error message names it).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from hga_pointing.constants import DEG
from hga_pointing.errors import ConfigError
from hga_pointing.model.frames import HgaMounting

PACKAGE_NAME = "hga_pointing"
MISSION_YAML_NAME = "mission.yaml"
HGA_SECTION = "hga"
CLOCK_KEY = "clock_alpha_deg"
CONE_KEY = "cone_beta_deg"

SOURCE_MISSION_YAML = Path(__file__).resolve().parents[2] / "config" / MISSION_YAML_NAME
"""``<repo>/config/mission.yaml`` for a source checkout."""


def _installed_mission_yaml() -> Path | None:
    """``share/hga_pointing/config/mission.yaml`` of an installed package, if any."""
    from hga_pointing.config import installed_config_dir

    directory = installed_config_dir()
    candidate = None if directory is None else directory / MISSION_YAML_NAME
    return candidate if candidate is not None and candidate.is_file() else None


def find_mission_yaml() -> Path:
    """Resolve the mission file: source tree first, then the installed share."""
    if SOURCE_MISSION_YAML.is_file():
        return SOURCE_MISSION_YAML
    installed = _installed_mission_yaml()
    return installed if installed is not None else SOURCE_MISSION_YAML


DEFAULT_MISSION_YAML = find_mission_yaml()
"""The mission file used when no path is given (resolved at import)."""


def _angle_deg(section: Mapping[str, Any], key: str, source: str) -> float:
    if key not in section:
        raise ConfigError(f"{source}: missing key '{HGA_SECTION}.{key}'")
    value = section[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{source}: '{HGA_SECTION}.{key}' must be a number of degrees, got {value!r}")
    if not math.isfinite(float(value)):
        raise ConfigError(f"{source}: '{HGA_SECTION}.{key}' must be finite, got {value!r}")
    return float(value)


def mounting_from_mapping(mapping: Mapping[str, Any], source: str = "mission config") -> HgaMounting:
    """Build :class:`HgaMounting` from a parsed mission mapping (the ``hga:`` section).

    Args:
        mapping: the whole parsed file (with an ``hga`` key) or the section itself.
        source: file name or other label for error messages.

    Returns:
        The mounting in radians.

    Raises:
        ConfigError: a key is missing, not a number, not finite, or the cone
            angle is outside [0, 180] deg.
    """
    if not isinstance(mapping, Mapping):
        raise ConfigError(f"{source}: expected a mapping, got {type(mapping).__name__}")
    section = mapping.get(HGA_SECTION, mapping)
    if not isinstance(section, Mapping):
        raise ConfigError(f"{source}: '{HGA_SECTION}' must be a mapping, got {section!r}")
    clock_deg = _angle_deg(section, CLOCK_KEY, source)
    cone_deg = _angle_deg(section, CONE_KEY, source)
    if not 0.0 <= cone_deg <= 180.0:
        raise ConfigError(f"{source}: '{HGA_SECTION}.{CONE_KEY}' must be in [0, 180] deg, got {cone_deg}")
    return HgaMounting(clock_alpha_rad=clock_deg * DEG, cone_beta_rad=cone_deg * DEG)


def load_mounting(path: Path | str | None = None) -> HgaMounting:
    """Read the HGA mounting from a mission YAML file (default :data:`DEFAULT_MISSION_YAML`).

    Raises:
        ConfigError: the file is missing, is not YAML, or its ``hga`` section is bad.
    """
    mission_path = Path(path) if path is not None else DEFAULT_MISSION_YAML
    try:
        text = mission_path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{mission_path}: cannot read mission file ({exc.strerror})") from exc
    try:
        parsed = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{mission_path}: not valid YAML ({exc})") from exc
    if not isinstance(parsed, Mapping) or HGA_SECTION not in parsed:
        raise ConfigError(f"{mission_path}: missing section '{HGA_SECTION}'")
    return mounting_from_mapping(parsed, source=str(mission_path))
