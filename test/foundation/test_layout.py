"""The colcon install space has the layout a normal ROS 2 install expects."""

from __future__ import annotations

import ast
import os
from pathlib import Path

import pytest

ament_index = pytest.importorskip("ament_index_python.packages", reason="needs the colcon-built environment")
REPO = Path(__file__).resolve().parents[2]


def _console_scripts() -> list[str]:
    """Names from setup.py's CONSOLE_SCRIPTS dict, read without running setup()."""
    tree = ast.parse((REPO / "setup.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "CONSOLE_SCRIPTS":
            return [ast.literal_eval(k) for k in node.value.keys]  # type: ignore[attr-defined]
    raise AssertionError("setup.py has no CONSOLE_SCRIPTS")


def test_ament_index_knows_both_packages() -> None:
    packages = ament_index.get_packages_with_prefixes()
    assert "hga_pointing" in packages
    assert "hga_msgs" in packages


def test_share_holds_package_xml_and_config() -> None:
    share = Path(ament_index.get_package_share_directory("hga_pointing"))
    assert (share / "package.xml").is_file()
    config = REPO / "config"
    shipped = sorted(str(p.relative_to(config)) for p in config.rglob("*") if p.suffix in (".yaml", ".xml", ".json"))
    installed = sorted(str(p.relative_to(share / "config")) for p in (share / "config").rglob("*") if p.is_file())
    assert "foxglove/hga_pointing.json" in shipped  # the Foxglove layout, in its own directory
    assert shipped and installed == shipped


def test_every_executable_is_where_ros2_run_looks() -> None:
    prefix = Path(ament_index.get_package_prefix("hga_pointing"))
    exe_dir = prefix / "lib" / "hga_pointing"
    assert exe_dir.is_dir()
    for name in _console_scripts():
        exe = exe_dir / name
        assert exe.is_file() and os.access(exe, os.X_OK), name


def test_hga_msgs_share_has_the_interface_definitions() -> None:
    share = Path(ament_index.get_package_share_directory("hga_msgs"))
    for kind, suffix in (("msg", ".msg"), ("srv", ".srv"), ("action", ".action")):
        shipped = sorted(p.name for p in (REPO / "hga_msgs" / kind).glob(f"*{suffix}"))
        assert sorted(p.name for p in (share / kind).glob(f"*{suffix}")) == shipped
