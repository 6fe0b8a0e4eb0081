"""``faults.yaml``: faults injected in sim time (downlink outages), hidden from the ground."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from hga_pointing.config.paths import FAULTS_FILE, default_path
from hga_pointing.config.schedule import SCHEDULE_MAX_DAY
from hga_pointing.config.yaml_reading import _check_keys, _describe, _mapping, _number, _top_level
from hga_pointing.constants import SECONDS_PER_DAY


@dataclass(frozen=True)
class DownlinkOutage:
    """A window of sim time in which the ground hears nothing of the spacecraft.

    The spacecraft goes on (attitude control, the APS, the truth); its
    telemetry and the station's AGC averages of the window are lost.

    Attributes:
        start_s: sim time the outage begins, s from launch.
        end_s: sim time it ends (exclusive), s from launch.
    """

    start_s: float
    end_s: float


@dataclass(frozen=True)
class Faults:
    """Faults injected in sim time (``config/faults.yaml``): hidden from the ground.

    Attributes:
        downlink_outages: non-overlapping outages, in time order.
    """

    downlink_outages: tuple[DownlinkOutage, ...] = ()


MAX_OUTAGE_S = 86400.0
"""Longest downlink outage accepted, s (a day: longer is not a calibration fault)."""


def load_faults(path: Path | str | None = None) -> Faults:
    """Read the injected faults: ``downlink_outages``, a list of
    ``{start_days_from_launch, duration_s}``, in time order and not overlapping.

    Raises:
        ConfigError: see :mod:`hga_pointing.config`; also outages out of order or overlapping.
    """
    faults_path = Path(path) if path is not None else default_path(FAULTS_FILE)
    doc, where = _top_level(faults_path)
    _check_keys(doc, where, ("downlink_outages",))
    node, list_where = doc["downlink_outages"], where.child("downlink_outages")
    if not isinstance(node, list):
        raise list_where.error(f"must be a list (empty for none), got {_describe(node)}")
    outages: list[DownlinkOutage] = []
    for index, entry in enumerate(node):
        item = list_where.item(index)
        _check_keys(_mapping(entry, item), item, ("start_days_from_launch", "duration_s"))
        start_days = _number(entry["start_days_from_launch"], item.child("start_days_from_launch"),
                             minimum=0.0, maximum=SCHEDULE_MAX_DAY)
        duration_s = _number(entry["duration_s"], item.child("duration_s"), minimum=0.0, maximum=MAX_OUTAGE_S,
                             exclusive_minimum=True)
        start_s = start_days * SECONDS_PER_DAY
        if outages and start_s < outages[-1].end_s:
            raise item.child("start_days_from_launch").error(
                f"must not begin before the previous outage ends (day {outages[-1].end_s / SECONDS_PER_DAY:g}), "
                f"got {start_days:g}")
        outages.append(DownlinkOutage(start_s, start_s + duration_s))
    return Faults(tuple(outages))
