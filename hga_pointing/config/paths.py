"""Where the configuration files are, and their names.

The files live in ``config/`` (source tree) or ``share/hga_pointing/config``
(colcon install); :func:`default_config_dir` finds them.
"""

from __future__ import annotations

from pathlib import Path

from hga_pointing.errors import ConfigError
from hga_pointing.model.mission import MISSION_YAML_NAME

PACKAGE_NAME = "hga_pointing"

PRIOR_FILE = "prior.yaml"
TRUTH_FILE = "truth.yaml"
SCHEDULE_FILE = "schedule.yaml"
MODELS_FILE = "models.yaml"
MISSION_FILE = MISSION_YAML_NAME
FAULTS_FILE = "faults.yaml"
PLAN_FILE = "plan.yaml"


def default_config_dir() -> Path:
    """The directory of the shipped configuration files.

    The source tree's ``<repo>/config`` (next to the package) if it holds
    ``prior.yaml``; else, when ``ament_index_python`` is importable, the
    installed ``share/hga_pointing/config``.

    Raises:
        ConfigError: neither is found.
    """
    source = Path(__file__).resolve().parents[2] / "config"
    if (source / PRIOR_FILE).is_file():
        return source
    installed = installed_config_dir()
    if installed is not None:
        return installed
    raise ConfigError(
        f"{source}: configuration directory not found (no {PRIOR_FILE} there, "
        "and no installed share/hga_pointing/config)"
    )


def installed_config_dir() -> Path | None:
    """``share/hga_pointing/config`` of the colcon install, if there is one."""
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:
        return None
    try:
        share = Path(get_package_share_directory(PACKAGE_NAME))
    except Exception:  # PackageNotFoundError, or no AMENT_PREFIX_PATH
        return None
    candidate = share / "config"
    return candidate if (candidate / PRIOR_FILE).is_file() else None


def default_path(file_name: str) -> Path:
    """``default_config_dir() / file_name``, e.g. ``default_path("prior.yaml")``."""
    return default_config_dir() / file_name
