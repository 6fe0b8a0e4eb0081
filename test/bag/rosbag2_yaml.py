"""A strict stand-in for rosbag2's YAML decoder of bag metadata, for tests.

rosbag2 (``rosbag2_storage``: ``yaml.hpp``, ``qos.cpp``) decodes a bag
metadata document with yaml-cpp: every scalar is text, ``node[key].as<T>()``
on a missing key throws ``invalid node; first invalid key: "<key>"``, and a
text that does not parse as ``T`` throws a bad conversion.  Its MCAP storage
plugin applies that decoder to the ``serialized_metadata`` entry of each
file's ``rosbag2`` metadata record, and ``ros2 bag info/play`` read
``metadata.yaml`` with it.  This module reads YAML the same way (PyYAML's
``BaseLoader`` keeps every scalar as text) and asks for the same keys with
the same types, version by version, so a document it accepts is one those
tools accept.
"""

from __future__ import annotations

import re
from typing import Any

import yaml

_INT = re.compile(r"^[-+]?[0-9]+$")
_UINT = re.compile(r"^\+?[0-9]+$")
_BOOLS = {"true", "false", "yes", "no", "on", "off", "y", "n", "True", "False", "TRUE", "FALSE"}
HISTORY = {"system_default", "keep_last", "keep_all", "unknown"}
RELIABILITY = {"system_default", "reliable", "best_effort", "unknown", "best_available"}
DURABILITY = {"system_default", "transient_local", "volatile", "unknown", "best_available"}
LIVELINESS = {"system_default", "automatic", "manual_by_topic", "unknown", "best_available"}


class DecodeError(ValueError):
    """What yaml-cpp would throw, with the path of the node."""


def _get(node: Any, key: str, where: str) -> Any:
    if not isinstance(node, dict) or key not in node:
        raise DecodeError(f'{where}: invalid node; first invalid key: "{key}"')
    return node[key]


def _text(node: Any, key: str, where: str) -> str:
    value = _get(node, key, where)
    if not isinstance(value, str):
        raise DecodeError(f"{where}.{key}: bad conversion: a {type(value).__name__} is not a scalar")
    return value


def _int(node: Any, key: str, where: str, unsigned: bool = False) -> int:
    value = _text(node, key, where)
    if not (_UINT if unsigned else _INT).match(value):
        raise DecodeError(f"{where}.{key}: bad conversion: {value!r} is not an {'u' if unsigned else ''}int")
    return int(value)


def _seq(node: Any, key: str, where: str) -> list[Any]:
    value = _get(node, key, where)
    if not isinstance(value, list):
        raise DecodeError(f"{where}.{key}: bad conversion: not a sequence")
    return value


def _time(node: Any, key: str, where: str) -> tuple[int, int]:
    value = _get(node, key, where)
    return _int(value, "sec", f"{where}.{key}", True), _int(value, "nsec", f"{where}.{key}", True)


def _policy(node: Any, key: str, allowed: set[str], where: str) -> str:
    value = _text(node, key, where)
    if value not in allowed:  # rmw's *_from_str gives "unknown" for an unknown name: refuse it here
        raise DecodeError(f"{where}.{key}: {value!r} is not one of {sorted(allowed)}")
    return value


def decode_qos(node: Any, version: int, where: str) -> dict[str, Any]:
    """``convert<Rosbag2QoS>::decode``."""
    history_text = _text(node, "history", where)
    history = history_text if not _INT.match(history_text) else int(history_text)
    if isinstance(history, str):
        _policy(node, "history", HISTORY, where)
    if version <= 8:
        reliability, durability, liveliness = (_int(node, k, where) for k in ("reliability", "durability",
                                                                              "liveliness"))
    else:
        reliability = _policy(node, "reliability", RELIABILITY, where)
        durability = _policy(node, "durability", DURABILITY, where)
        liveliness = _policy(node, "liveliness", LIVELINESS, where)
    depth = _int(node, "depth", where) if history in ("keep_last", 1) else None
    avoid = _text(node, "avoid_ros_namespace_conventions", where)
    if avoid not in _BOOLS:
        raise DecodeError(f"{where}.avoid_ros_namespace_conventions: bad conversion: {avoid!r} is not a bool")
    return {"history": history, "depth": depth, "reliability": reliability, "durability": durability,
            "liveliness": liveliness, "deadline": _time(node, "deadline", where),
            "lifespan": _time(node, "lifespan", where),
            "liveliness_lease_duration": _time(node, "liveliness_lease_duration", where)}


def decode_topic(node: Any, version: int, where: str) -> dict[str, Any]:
    """``convert<TopicMetadata>::decode``: v9 holds the QoS profiles as a sequence, v4-v8 as YAML text."""
    topic = {"name": _text(node, "name", where), "type": _text(node, "type", where),
             "serialization_format": _text(node, "serialization_format", where)}
    if version >= 9:
        topic["offered_qos_profiles"] = [decode_qos(q, version, f"{where}.offered_qos_profiles[{i}]")
                                         for i, q in enumerate(_seq(node, "offered_qos_profiles", where))]
    elif version >= 4:
        text = _text(node, "offered_qos_profiles", where)
        profiles = yaml.load(text, Loader=yaml.BaseLoader) if text else []
        topic["offered_qos_profiles"] = [decode_qos(q, version, f"{where}.offered_qos_profiles[{i}]")
                                         for i, q in enumerate(profiles or [])]
    if version >= 7:
        topic["type_description_hash"] = _text(node, "type_description_hash", where)
    return topic


def decode_bag_metadata(node: Any, where: str = "bag metadata") -> dict[str, Any]:
    """``convert<BagMetadata>::decode`` of a parsed document (the body, without the root key)."""
    version = _int(node, "version", where)
    out: dict[str, Any] = {
        "version": version,
        "storage_identifier": _text(node, "storage_identifier", where),
        "duration_ns": _int(_get(node, "duration", where), "nanoseconds", f"{where}.duration", True),
        "starting_time_ns": _int(_get(node, "starting_time", where), "nanoseconds_since_epoch",
                                 f"{where}.starting_time", True),
        "message_count": _int(node, "message_count", where, True),
        "topics": [],
    }
    for i, item in enumerate(_seq(node, "topics_with_message_count", where)):
        at = f"{where}.topics_with_message_count[{i}]"
        out["topics"].append((decode_topic(_get(item, "topic_metadata", at), version, f"{at}.topic_metadata"),
                              _int(item, "message_count", at, True)))
    out["relative_file_paths"] = [_text({"p": p}, "p", f"{where}.relative_file_paths")
                                  for p in _seq(node, "relative_file_paths", where)]
    if version >= 3:
        out["compression"] = (_text(node, "compression_format", where), _text(node, "compression_mode", where))
    if version >= 5:
        out["files"] = []
        for i, item in enumerate(_seq(node, "files", where)):
            at = f"{where}.files[{i}]"
            out["files"].append({
                "path": _text(item, "path", at),
                "starting_time_ns": _int(_get(item, "starting_time", at), "nanoseconds_since_epoch",
                                         f"{at}.starting_time", True),
                "duration_ns": _int(_get(item, "duration", at), "nanoseconds", f"{at}.duration", True),
                "message_count": _int(item, "message_count", at, True)})
    if version >= 6:
        custom = _get(node, "custom_data", where)
        if custom in ("", None):  # yaml-cpp iterates an empty/null node as an empty map
            custom = {}
        if not isinstance(custom, dict) or not all(isinstance(v, str) for v in custom.values()):
            raise DecodeError(f"{where}.custom_data: bad conversion: not a map of text to text")
        out["custom_data"] = dict(custom)
    if version >= 8:
        out["ros_distro"] = _text(node, "ros_distro", where)
    return out


def decode_text(text: str, where: str) -> dict[str, Any]:
    """Parse YAML text as yaml-cpp does (scalars as text) and decode it."""
    return decode_bag_metadata(yaml.load(text, Loader=yaml.BaseLoader), where)
