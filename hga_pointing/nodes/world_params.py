"""The parameters every emulator and ground node shares: which configuration
files describe the world, and the campaign seed (developer rule 6)."""

from __future__ import annotations

from typing import Any

from hga_pointing.nodes.common import ParamSpec
from hga_pointing.sim.world import WorldConfig

WORLD_PARAMS = (
    ParamSpec("seed", 0, "campaign seed: one seed reproduces a campaign", 0, 2**31 - 1),
    ParamSpec("truth_file", "", "truth YAML (empty: config/truth.yaml)"),
    ParamSpec("schedule_file", "", "schedule YAML (empty: config/schedule.yaml)"),
    ParamSpec("prior_file", "", "a priori YAML (empty: config/prior.yaml)"),
    ParamSpec("models_file", "", "model settings YAML (empty: config/models.yaml)"),
    ParamSpec("mission_file", "", "mission YAML (empty: config/mission.yaml)"),
    ParamSpec("faults_file", "", "injected faults YAML (empty: config/faults.yaml, none)"),
)


def world_from_node(node: Any) -> WorldConfig:
    """Load the world from a node's parameters; errors name the file and key."""
    def path(name: str) -> str | None:
        value = node.param(name)
        return value or None

    return WorldConfig.load(seed=int(node.param("seed")), truth=path("truth_file"), schedule=path("schedule_file"),
                            prior=path("prior_file"), models=path("models_file"), mission=path("mission_file"),
                            faults=path("faults_file"))
