"""Environment guards shared by every entry point that touches DDS.

Developer rule 3: DDS stays on loopback unless the user decided otherwise.
Every executable calls :func:`ensure_loopback_dds` before ``rclpy.init`` so
that a node started by hand (``ros2 run``, a script, a test) never sends a
packet off the machine, even without ``scripts/env.sh``.
"""

from __future__ import annotations

import os
from pathlib import Path

LOOPBACK_PROFILE_NAME = "fastdds_loopback.xml"


def loopback_profile_path() -> Path | None:
    """The project's Fast DDS loopback profile, from the source tree or the install."""
    here = Path(__file__).resolve()
    candidates = [here.parents[1] / "config" / LOOPBACK_PROFILE_NAME]
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.append(Path(get_package_share_directory("hga_pointing")) / "config" / LOOPBACK_PROFILE_NAME)
    except Exception:  # noqa: BLE001 - not installed through colcon: source tree only
        pass
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    return None


def ensure_loopback_dds(environ: dict[str, str] | None = None) -> dict[str, str]:
    """Set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and the loopback profile unless set.

    Args:
        environ: the mapping to update (default: ``os.environ``).

    Returns:
        The same mapping, for chaining into ``subprocess`` calls.
    """
    env = os.environ if environ is None else environ
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if "FASTDDS_DEFAULT_PROFILES_FILE" not in env:
        profile = loopback_profile_path()
        if profile is not None:
            env["FASTDDS_DEFAULT_PROFILES_FILE"] = str(profile)
    return env  # type: ignore[return-value]
