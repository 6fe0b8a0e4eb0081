"""The installed ``campaign.launch.py``, run against stand-ins of launch and launch_ros.

launch and launch_ros are not on PyPI, so this environment cannot run
``ros2 launch``.  The stand-ins take the arguments the real classes take
(``DeclareLaunchArgument(name, *, default_value, description)``,
``OpaqueFunction(*, function)`` calling ``function(context)``,
``LaunchConfiguration(name).perform(context)``, ``Node(*, package,
executable, name, parameters, output)``) and refuse anything else, so the
test checks the launch file's wiring: its arguments, and that it starts the
processes hga-campaign starts with the same options, with the same
parameters.
"""

from __future__ import annotations

import importlib.util
import sys
import types
from pathlib import Path
from typing import Any

import pytest

from hga_pointing.cli.campaign import build_parser, load_world
from hga_pointing.cli.orchestrator import LAUNCH_ARGUMENTS, graph_processes

LAUNCH_FILE = Path(__file__).resolve().parents[1] / "launch" / "campaign.launch.py"


class LaunchDescription:
    def __init__(self, initial_entities: list[Any]) -> None:
        self.entities = list(initial_entities)


class DeclareLaunchArgument:
    def __init__(self, name: str, *, default_value: str, description: str) -> None:
        self.name, self.default_value, self.description = name, default_value, description


class OpaqueFunction:
    def __init__(self, *, function: Any) -> None:
        assert callable(function)
        self.function = function


class LaunchConfiguration:
    def __init__(self, variable_name: str) -> None:
        self.name = variable_name

    def perform(self, context: dict[str, str]) -> str:
        return context[self.name]


class Node:
    def __init__(self, *, package: str, executable: str, name: str, parameters: list[dict[str, Any]],
                 output: str) -> None:
        assert all(isinstance(p, dict) for p in parameters)
        self.package, self.executable, self.name, self.parameters, self.output = (package, executable, name,
                                                                                  parameters, output)


@pytest.fixture
def launch_module(monkeypatch: pytest.MonkeyPatch) -> types.ModuleType:
    stubs = {"launch": {"LaunchDescription": LaunchDescription},
             "launch.actions": {"DeclareLaunchArgument": DeclareLaunchArgument, "OpaqueFunction": OpaqueFunction},
             "launch.substitutions": {"LaunchConfiguration": LaunchConfiguration},
             "launch_ros": {}, "launch_ros.actions": {"Node": Node}}
    for name, attributes in stubs.items():
        module = types.ModuleType(name)
        module.__dict__.update(attributes)
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location("campaign_launch", LAUNCH_FILE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_launch_file_declares_the_campaign_options(launch_module: types.ModuleType) -> None:
    description = launch_module.generate_launch_description()
    declared = [e for e in description.entities if isinstance(e, DeclareLaunchArgument)]
    assert [(d.name, d.default_value) for d in declared] == [(n, d) for n, d, _ in LAUNCH_ARGUMENTS]
    assert {d.name for d in declared} >= {"speedup", "seed", "truth", "schedule", "bags"}
    assert all(d.description for d in declared)
    assert isinstance(description.entities[-1], OpaqueFunction)


def test_the_launch_file_starts_what_hga_campaign_starts(launch_module: types.ModuleType, tmp_path: Path) -> None:
    context = {name: default for name, default, _ in LAUNCH_ARGUMENTS}
    context.update(speedup="120.0", seed="7", bags=str(tmp_path), name="launched", max_calibrations="2")
    description = launch_module.generate_launch_description()
    nodes = description.entities[-1].function(context)
    args = build_parser().parse_args(["--seed", "7", "--speedup", "120", "--bags", str(tmp_path),
                                      "--name", "launched", "--max-calibrations", "2"])
    expected = graph_processes(args, load_world(args), tmp_path / "launched")
    assert [(n.package, n.executable, n.name, n.output) for n in nodes] == [
        ("hga_pointing", p.executable, p.executable, "screen") for p in expected]
    assert [n.parameters for n in nodes] == [[p.parameters] for p in expected]
    clock = next(n for n in nodes if n.executable == "mission_clock").parameters[0]
    assert clock["speedup"] == 120.0
    assert next(n for n in nodes if n.executable == "calibration").parameters[0]["max_calibrations"] == 2
    assert (tmp_path / "launched").is_dir()
