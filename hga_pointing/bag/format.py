"""The on-disk conventions of the graph's bags, shared by the reader and the writer.

rosbag2's names for ``metadata.yaml`` (version 9) and its MCAP profile:
schema = ``ros2msg`` text named ``pkg/msg/Type``, channel metadata
``offered_qos_profiles`` (YAML) and ``topic_type_hash``, CDR messages, a
``rosbag2`` metadata record per split.  Also the offered QoS profiles as
rosbag2 records them (:class:`OfferedQos`) and the split files
``<bag>_<N>.mcap`` of a bag directory, so that
:mod:`hga_pointing.bag.writer` writes exactly what
:mod:`hga_pointing.bag.reader` reads.  Pure Python.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from hga_pointing.bag.yaml_text import load_yaml
from hga_pointing.errors import BagError

METADATA_FILE = "metadata.yaml"
METADATA_VERSION = 9
METADATA_ROOT_KEY = "rosbag2_bagfile_information"
STORAGE_ID = "mcap"
MCAP_PROFILE = "ros2"
MCAP_SUFFIX = ".mcap"
SERIALIZATION_FORMAT = "cdr"
SCHEMA_ENCODING = "ros2msg"
QOS_METADATA_KEY = "offered_qos_profiles"
HASH_METADATA_KEY = "topic_type_hash"
ROSBAG2_METADATA_RECORD = "rosbag2"
INFINITE_NS = 2**63 - 1
"""rmw's infinite duration (written as sec 9223372036, nsec 854775807)."""
NS_PER_S = 1_000_000_000

QOS_HISTORY = ("system_default", "keep_last", "keep_all", "unknown")
QOS_RELIABILITY = ("system_default", "reliable", "best_effort", "unknown", "best_available")
QOS_DURABILITY = ("system_default", "transient_local", "volatile", "unknown", "best_available")
QOS_LIVELINESS = ("system_default", "automatic", "manual_by_node", "manual_by_topic", "unknown",
                  "best_available")
_SPLIT_NUMBER = re.compile(r"_(\d+)\.mcap$")


# -- QoS as rosbag2 writes it -----------------------------------------------------------------------

@dataclass(frozen=True)
class OfferedQos:
    """One offered QoS profile of a publisher, as rosbag2 records it (v9 names).

    ``get_publishers_info_by_topic`` reports history ``unknown`` and depth 0:
    DDS does not tell a subscriber the writer's history.
    """

    history: str = "unknown"
    depth: int = 0
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = INFINITE_NS
    lifespan_ns: int = INFINITE_NS
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int = INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        for name, allowed in (("history", QOS_HISTORY), ("reliability", QOS_RELIABILITY),
                              ("durability", QOS_DURABILITY), ("liveliness", QOS_LIVELINESS)):
            if getattr(self, name) not in allowed:
                raise BagError(f"offered QoS: {name} must be one of {allowed}, got {getattr(self, name)!r}")
        if self.depth < 0:
            raise BagError(f"offered QoS: depth must be >= 0, got {self.depth}")

    @property
    def latched(self) -> bool:
        """Transient-local: late joiners get the last value."""
        return self.durability == "transient_local"

    def to_rosbag2(self) -> dict[str, Any]:
        """The mapping rosbag2 writes in metadata.yaml v9 (and, as YAML text, in MCAP)."""
        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": _duration(self.deadline_ns),
            "lifespan": _duration(self.lifespan_ns),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": _duration(self.liveliness_lease_duration_ns),
            "avoid_ros_namespace_conventions": self.avoid_ros_namespace_conventions,
        }

    @classmethod
    def from_rosbag2(cls, item: Any, where: str) -> OfferedQos:
        """Parse one profile (v9 names, or the integer enums of v4-v8)."""
        if not isinstance(item, dict):
            raise BagError(f"{where}: a QoS profile must be a mapping, got {item!r}")
        try:
            return cls(
                history=_policy_name(item["history"], QOS_HISTORY, f"{where}.history"),
                depth=int(item["depth"]),
                reliability=_policy_name(item["reliability"], QOS_RELIABILITY, f"{where}.reliability"),
                durability=_policy_name(item["durability"], QOS_DURABILITY, f"{where}.durability"),
                deadline_ns=_duration_ns(item["deadline"]),
                lifespan_ns=_duration_ns(item["lifespan"]),
                liveliness=_policy_name(item["liveliness"], QOS_LIVELINESS, f"{where}.liveliness"),
                liveliness_lease_duration_ns=_duration_ns(item["liveliness_lease_duration"]),
                avoid_ros_namespace_conventions=bool(item.get("avoid_ros_namespace_conventions", False)),
            )
        except KeyError as exc:
            raise BagError(f"{where}: QoS profile misses key {exc}") from None
        except (TypeError, ValueError) as exc:
            raise BagError(f"{where}: bad QoS profile ({exc})") from None


def _policy_name(value: Any, allowed: tuple[str, ...], where: str) -> str:
    """A policy name from v9 text or from the rmw integer enum of versions 4-8.

    The ``QOS_*`` tuples list the names in rmw enum order, so an integer
    indexes them.
    """
    if isinstance(value, bool):
        raise BagError(f"{where}: {value!r} is not a QoS policy")
    if isinstance(value, int):
        if not 0 <= value < len(allowed):
            raise BagError(f"{where}: {value} is not a QoS policy value")
        return allowed[value]
    name = str(value).lower()
    if name not in allowed:
        raise BagError(f"{where}: {value!r} is not one of {allowed}")
    return name


def _duration(time_ns: int) -> dict[str, int]:
    return {"sec": time_ns // NS_PER_S, "nsec": time_ns % NS_PER_S}


def _duration_ns(item: Any) -> int:
    return min(int(item["sec"]) * NS_PER_S + int(item["nsec"]), INFINITE_NS)


def qos_yaml(profiles: Sequence[OfferedQos]) -> str:
    """The YAML text rosbag2 stores in an MCAP channel's ``offered_qos_profiles``."""
    if not profiles:
        return ""
    return yaml.safe_dump([p.to_rosbag2() for p in profiles], sort_keys=False,
                          default_flow_style=False).strip()


def parse_qos(value: Any, where: str) -> tuple[OfferedQos, ...]:
    """Profiles from metadata.yaml (a list) or MCAP channel metadata (YAML text).

    Every channel of every split carries its text, mostly the same few: a text read once is
    looked up after (the profiles are frozen); one that does not parse is parsed again here, so
    that the error names where it is."""
    if value in (None, "", []):
        return ()
    if isinstance(value, str):
        try:
            return _qos_of_text(value)
        except BagError:
            pass
    return _parse_qos(value, where)


@functools.lru_cache(maxsize=256)
def _qos_of_text(text: str) -> tuple[OfferedQos, ...]:
    return _parse_qos(text, "offered_qos_profiles")


def _parse_qos(value: Any, where: str) -> tuple[OfferedQos, ...]:
    if isinstance(value, str):
        try:
            value = load_yaml(value)
        except yaml.YAMLError as exc:
            raise BagError(f"{where}: offered_qos_profiles is not YAML ({exc})") from None
    if not isinstance(value, list):
        raise BagError(f"{where}: offered_qos_profiles must be a list, got {type(value).__name__}")
    return tuple(OfferedQos.from_rosbag2(item, f"{where}[{i}]") for i, item in enumerate(value))


# -- split files -----------------------------------------------------------------------------------

def split_number(path: Path) -> int:
    """N of ``<bag>_<N>.mcap`` (-1 if the name has no number)."""
    match = _SPLIT_NUMBER.search(Path(path).name)
    return int(match.group(1)) if match else -1


def split_files(directory: Path) -> list[Path]:
    """The MCAP files of a bag directory, in split order."""
    return sorted(Path(directory).glob(f"*{MCAP_SUFFIX}"), key=lambda p: (split_number(p), p.name))
