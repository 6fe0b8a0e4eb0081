"""The Foxglove layout shipped for the graph and its bags: ``config/foxglove/hga_pointing.json``.

Built with foxglove-sdk's layout types, so the file is what this module
writes and a test checks that they agree and that every message path names
a field the graph publishes.  Panels (all values SI on the wire, as in the
message definitions):

- AGC signal strength, X and S band (dBm), the memo's Fig. 8 trace;
- boom and dish angles from the APS telemetry (rad), with the commanded targets;
- the live z7 and z9 estimates (rad) and their 1-sigma (rad), the two
  parameters the memo's Table 3 watches most closely;
- the calibration phase as state transitions, the latest status, and
  ``/diagnostics``.

Ground truth (``/truth/...``) appears in no panel.

``python -m hga_pointing.monitoring.layout [--check] [PATH]`` writes the file
(or checks that it is up to date, exit 1 when not).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from hga_pointing import topics

LAYOUT_FILE = Path(__file__).resolve().parents[2] / "config" / "foxglove" / "hga_pointing.json"
Z7, Z9 = 6, 8
"""Indices of z7 and z9 in ``ErrorParameters.z1_to_z9_rad``."""


def message_paths() -> list[str]:
    """Every topic-and-field path the layout plots or shows."""
    return [path for _, path in _series()]


def _series() -> list[tuple[str, str]]:
    x, s = topics.AGC_X.name, topics.AGC_S.name
    aps, estimate = topics.GIMBAL_TELEMETRY.name, topics.ESTIMATE.name
    return [
        ("X-band AGC (dBm)", f"{x}.signal_dbm"),
        ("S-band AGC (dBm)", f"{s}.signal_dbm"),
        ("boom (rad)", f"{aps}.boom.angle_rad"),
        ("boom target (rad)", f"{aps}.boom.target_rad"),
        ("dish (rad)", f"{aps}.dish.angle_rad"),
        ("dish target (rad)", f"{aps}.dish.target_rad"),
        ("z7 (rad)", f"{estimate}.value.z1_to_z9_rad[{Z7}]"),
        ("z9 (rad)", f"{estimate}.value.z1_to_z9_rad[{Z9}]"),
        ("sigma z7 (rad)", f"{estimate}.sigma.z1_to_z9_rad[{Z7}]"),
        ("sigma z9 (rad)", f"{estimate}.sigma.z1_to_z9_rad[{Z9}]"),
        ("phase", f"{topics.STATUS.name}.phase"),
    ]


def build_layout() -> Any:
    """The layout as foxglove-sdk objects."""
    from foxglove import layouts as fl

    label_of = {path: label for label, path in _series()}

    def plot(title: str, paths: list[str]) -> Any:
        series = [fl.PlotSeries(value=path, label=label_of[path], enabled=True, timestamp_method="receiveTime")
                  for path in paths]
        return fl.PlotPanel(title=title, config=fl.PlotConfig(paths=series, show_legend=True, is_synced=True))

    by_label = {label: path for label, path in _series()}
    agc = plot("AGC signal strength (dBm)", [by_label["X-band AGC (dBm)"], by_label["S-band AGC (dBm)"]])
    angles = plot("Boom and dish angles (rad)", [by_label[k] for k in ("boom (rad)", "boom target (rad)",
                                                                        "dish (rad)", "dish target (rad)")])
    values = plot("z7, z9 estimate (rad)", [by_label["z7 (rad)"], by_label["z9 (rad)"]])
    sigmas = plot("z7, z9 1-sigma (rad)", [by_label["sigma z7 (rad)"], by_label["sigma z9 (rad)"]])
    phase = fl.StateTransitionsPanel(title="Calibration phase", config=fl.StateTransitionsConfig(
        paths=[fl.StateTransitionsSeries(value=by_label["phase"], label="phase", timestamp_method="receiveTime")],
        is_synced=True))
    status = fl.RawMessagesPanel(title="Calibration status",
                                 config=fl.RawMessagesConfig(topic_path=topics.STATUS.name))
    diagnostics = fl.DiagnosticsSummaryPanel(title="Diagnostics")

    def column(*panels: Any) -> Any:
        return fl.SplitContainer(direction="column", items=[fl.SplitItem(content=p) for p in panels])

    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=2, content=column(agc, angles, phase)),
        fl.SplitItem(proportion=1.5, content=column(values, sigmas)),
        fl.SplitItem(proportion=1, content=column(status, diagnostics)),
    ]))


def layout_text() -> str:
    """The layout file's text (JSON, indented, newline at the end)."""
    return json.dumps(json.loads(build_layout().to_json()), indent=2, sort_keys=True) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Write (or check) the shipped Foxglove layout.")
    parser.add_argument("path", nargs="?", type=Path, default=LAYOUT_FILE)
    parser.add_argument("--check", action="store_true", help="exit 1 if the file differs from what is built")
    args = parser.parse_args(argv)
    text = layout_text()
    if args.check:
        current = args.path.read_text(encoding="utf-8") if args.path.is_file() else ""
        if current != text:
            print(f"{args.path}: out of date; run python -m hga_pointing.monitoring.layout", file=sys.stderr)
            return 1
        return 0
    args.path.parent.mkdir(parents=True, exist_ok=True)
    args.path.write_text(text, encoding="utf-8")
    print(f"wrote {args.path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
