"""A bag's ``metadata.yaml`` (rosbag2 v9) and each split's ``rosbag2`` MCAP metadata record.

Both are built from the splits themselves (:class:`SplitFacts`), never kept
up to date while recording: ``metadata.yaml`` is written when a bag is
closed, so its absence marks an unclosed bag.  Also the ``custom_data`` keys
this package writes.  Pure Python (no rclpy).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from hga_pointing.bag import format as fmt
from hga_pointing.bag import reader
from hga_pointing.errors import BagError
from hga_pointing.files import write_text_atomic

ROS_DISTRO = "kilted"

CUSTOM_LOG_TIME_BASE = "hga_log_time_base"
CUSTOM_REPAIRED = "hga_repaired_splits"
CUSTOM_REPEATED = "hga_repeated_latched"
CUSTOM_RECOVERED_FROM = "hga_recovered_from"


@dataclass(frozen=True)
class SplitFacts:
    """What one split contributes to a bag's metadata: its file entry and its topics."""

    name: str
    message_count: int
    counts: Mapping[str, int]
    start_ns: int
    end_ns: int
    topics: tuple[dict[str, Any], ...]
    """``topic_metadata`` mappings, in channel order."""

    @classmethod
    def of_closed_split(cls, path: Path) -> SplitFacts:
        """Read a closed split's summary.

        Raises:
            BagError: if the split is not closed (repair it first).
        """
        summary = reader.split_summary(path)
        if summary is None:
            raise BagError(f"{path}: split is not closed: cannot write metadata.yaml before repairing it")
        info, channels = summary
        topics = tuple(_topic_metadata(c.topic, c.type_name, c.message_encoding, c.offered_qos, c.type_hash)
                       for c in channels.values())
        return cls(path.name, info.message_count, info.counts, info.start_ns, info.end_ns, topics)


def _topic_metadata(name: str, type_name: str, encoding: str, offered_qos: Sequence[fmt.OfferedQos],
                    type_hash: str) -> dict[str, Any]:
    return {"name": name, "type": type_name, "serialization_format": encoding,
            "offered_qos_profiles": [q.to_rosbag2() for q in offered_qos], "type_description_hash": type_hash}


def bag_document(splits: Sequence[SplitFacts], custom_data: Mapping[str, str]) -> dict[str, Any]:
    """The rosbag2 v9 bag metadata (the body under ``rosbag2_bagfile_information``) of these splits.

    The same mapping is ``metadata.yaml``'s body and, as YAML text, the
    ``serialized_metadata`` of each split's ``rosbag2`` MCAP metadata record,
    which rosbag2's MCAP storage plugin decodes as a whole bag metadata
    document when it opens a file.
    """
    topics: dict[str, dict[str, Any]] = {}
    counts: dict[str, int] = {}
    files: list[dict[str, Any]] = []
    for split in splits:
        for meta in split.topics:
            topics.setdefault(meta["name"], meta)
        for topic, count in split.counts.items():
            counts[topic] = counts.get(topic, 0) + count
        files.append({"path": split.name,
                      "starting_time": {"nanoseconds_since_epoch": split.start_ns},
                      "duration": {"nanoseconds": max(0, split.end_ns - split.start_ns)},
                      "message_count": split.message_count})
    with_messages = [f for f in files if f["message_count"]]
    start = min((f["starting_time"]["nanoseconds_since_epoch"] for f in with_messages), default=0)
    end = max((f["starting_time"]["nanoseconds_since_epoch"] + f["duration"]["nanoseconds"]
               for f in with_messages), default=0)
    return {
        "version": fmt.METADATA_VERSION,
        "storage_identifier": fmt.STORAGE_ID,
        "duration": {"nanoseconds": max(0, end - start)},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(counts.values()),
        "topics_with_message_count": [{"topic_metadata": meta, "message_count": counts.get(name, 0)}
                                      for name, meta in topics.items()],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f["path"] for f in files],
        "files": files,
        "custom_data": {str(k): str(v) for k, v in custom_data.items()},
        "ros_distro": ROS_DISTRO,
    }


def rosbag2_record(bag_body: Mapping[str, Any]) -> dict[str, str]:
    """The entries of a split's ``rosbag2`` MCAP metadata record.

    ``serialized_metadata`` is the bag document as YAML (what rosbag2 writes
    and decodes); ``ROS_DISTRO`` is the entry earlier rosbag2 releases read.
    """
    return {"serialized_metadata": yaml.safe_dump(dict(bag_body), sort_keys=False, default_flow_style=False),
            "ROS_DISTRO": ROS_DISTRO}


def metadata_document(directory: Path, custom_data: Mapping[str, str]) -> dict[str, Any]:
    """The rosbag2 v9 metadata of a bag directory, built from its closed splits.

    Raises:
        BagError: if a split is not closed (repair it first).
    """
    splits = [SplitFacts.of_closed_split(path) for path in fmt.split_files(Path(directory))]
    return {fmt.METADATA_ROOT_KEY: bag_document(splits, custom_data)}


def write_metadata(directory: Path, custom_data: Mapping[str, str]) -> Path:
    """Write ``metadata.yaml`` atomically from the splits (see :func:`metadata_document`)."""
    document = metadata_document(directory, custom_data)
    path = Path(directory) / fmt.METADATA_FILE
    return write_text_atomic(path, yaml.safe_dump(document, sort_keys=False, default_flow_style=False))
