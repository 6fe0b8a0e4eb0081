"""``mission.yaml``: the HGA mounting (its keys are named in :mod:`hga_pointing.model.mission`)."""

from __future__ import annotations

from pathlib import Path

from hga_pointing.config.paths import MISSION_FILE, default_path
from hga_pointing.config.yaml_reading import _mapping, _number, _top_level
from hga_pointing.constants import DEG
from hga_pointing.model.frames import HgaMounting
from hga_pointing.model.mission import CLOCK_KEY, CONE_KEY, HGA_SECTION


def load_mission(path: Path | str | None = None) -> HgaMounting:
    """Read the HGA mounting (``hga.clock_alpha_deg``, ``hga.cone_beta_deg``) of ``mission.yaml``.

    The one reader of the file (:mod:`hga_pointing.model.mission` names its
    keys; other sections may be added); it checks only the ``hga`` section (both keys required,
    numbers, clock in [-360, 360] deg, cone in [0, 180] deg), and refuses
    malformed YAML and duplicated keys.

    Raises:
        ConfigError: naming the file and key.
    """
    mission_path = Path(path) if path is not None else default_path(MISSION_FILE)
    doc, where = _top_level(mission_path)
    if HGA_SECTION not in doc:
        raise where.child(HGA_SECTION).error("missing required key")
    hga_where = where.child(HGA_SECTION)
    hga = _mapping(doc[HGA_SECTION], hga_where)
    for key in (CLOCK_KEY, CONE_KEY):
        if key not in hga:
            raise hga_where.child(key).error("missing required key")
    clock_deg = _number(hga[CLOCK_KEY], hga_where.child(CLOCK_KEY), minimum=-360.0, maximum=360.0)
    cone_deg = _number(hga[CONE_KEY], hga_where.child(CONE_KEY), minimum=0.0, maximum=180.0)
    return HgaMounting(clock_alpha_rad=clock_deg * DEG, cone_beta_rad=cone_deg * DEG)
