"""The shipped Foxglove layout: up to date, and every path names a field the graph publishes."""

from __future__ import annotations

import json
import re

import pytest

pytest.importorskip("foxglove", reason="the layout is built with foxglove-sdk")

from hga_pointing import topics  # noqa: E402
from hga_pointing.bag.typestore import graph_typestore  # noqa: E402
from hga_pointing.monitoring.layout import LAYOUT_FILE, layout_text, main, message_paths  # noqa: E402

FIELD = re.compile(r"^([a-z_0-9]+)(?:\[(\d+)\])?$")


def resolve(path: str) -> str:
    """The ROS type at the end of a Foxglove message path; raises AssertionError naming what is missing."""
    topic = max((t for t in topics.TOPICS if path.startswith(t.name + ".")), key=lambda t: len(t.name), default=None)
    assert topic is not None, f"{path}: no documented topic"
    store = graph_typestore()
    type_name = topic.type_name
    for part in path[len(topic.name) + 1:].split("."):
        match = FIELD.match(part)
        assert match, f"{path}: {part!r} is not a field"
        fields = dict(store.fielddefs[type_name][1])
        assert match.group(1) in fields, f"{path}: {type_name} has no field {match.group(1)!r}"
        _kind, detail = fields[match.group(1)]
        if match.group(2) is not None:  # an array element: fixed-size arrays are (element, size)
            (_element_kind, element), size = detail
            assert size == 0 or int(match.group(2)) < size, f"{path}: index beyond {size}"
            detail = element
        type_name = detail if isinstance(detail, str) else detail[0]
    return type_name


def test_the_shipped_layout_is_what_the_module_builds() -> None:
    assert LAYOUT_FILE.read_text(encoding="utf-8") == layout_text()
    assert main(["--check"]) == 0


def test_every_path_names_a_published_field_and_none_is_truth() -> None:
    paths = message_paths()
    assert {resolve(p) for p in paths} == {"float64", "uint8"}
    assert not [p for p in paths if p.startswith("/truth/")]
    text = LAYOUT_FILE.read_text(encoding="utf-8")
    assert "/truth/" not in text
    for path in paths:
        assert json.dumps(path) in text, path


def test_the_layout_shows_the_agc_angles_estimate_status_and_diagnostics() -> None:
    layout = json.loads(LAYOUT_FILE.read_text(encoding="utf-8"))
    panels: list[dict] = []

    def walk(node: object) -> None:
        if isinstance(node, dict):
            if node.get("type") == "panel":
                panels.append(node)
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    walk(layout)
    kinds = sorted(p["panelType"] for p in panels)
    assert kinds == ["DiagnosticsSummary", "Plot", "Plot", "Plot", "Plot", "RawMessages", "StateTransitions"]
    plotted = {s["value"] for p in panels if p["panelType"] == "Plot" for s in p["config"]["paths"]}
    assert {f"{topics.AGC_X.name}.signal_dbm", f"{topics.AGC_S.name}.signal_dbm",
            f"{topics.ESTIMATE.name}.value.z1_to_z9_rad[6]", f"{topics.ESTIMATE.name}.sigma.z1_to_z9_rad[8]",
            f"{topics.GIMBAL_TELEMETRY.name}.boom.angle_rad",
            f"{topics.GIMBAL_TELEMETRY.name}.dish.angle_rad"} <= plotted
