"""Mission configuration: where the HGA mounting angles live, ``config/mission.yaml``.

The HGA clock alpha and cone beta (Table 1) stayed constant for the whole
flight (Section III).  The memo does not print them; the project chooses them
with :mod:`hga_pointing.model.mounting_search` so that the nominal Earth
track obeys Section II / Fig. 3, and keeps them in the ``hga:`` section of
``config/mission.yaml``::

    hga:
      clock_alpha_deg: <value>
      cone_beta_deg: <value>

The one reader of the file is :func:`hga_pointing.config.load_mission` (the
strict loader every other configuration file goes through: duplicated keys,
types and ranges refused, naming the file and key), and the file is found
with :func:`hga_pointing.config.default_path`.  This module only names the
section and keys, which the writer in ``hga_pointing.cli.mounting`` shares.
"""

from __future__ import annotations

MISSION_YAML_NAME = "mission.yaml"
HGA_SECTION = "hga"
CLOCK_KEY = "clock_alpha_deg"
CONE_KEY = "cone_beta_deg"
