"""One MCAP split file being written, and the topics it is written from.

A split is written in rosbag2's MCAP profile (:mod:`hga_pointing.bag.format`):
profile ros2, ros2msg schemas, the offered QoS and type hash in the channel
metadata, CDR messages as received, and on close a ``rosbag2`` metadata
record.  :class:`TopicSpec` is a topic to record, checked against the graph's
typestore.  Pure Python (no rclpy).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from hga_pointing.bag import format as fmt
from hga_pointing.bag.metadata import SplitFacts, _topic_metadata, rosbag2_record
from hga_pointing.bag.typestore import graph_typestore, rihs01_hash, ros2msg_schema
from hga_pointing.errors import BagError

DEFAULT_CHUNK_SIZE_BYTES = 512 * 1024
COMPRESSIONS = {"none": CompressionType.NONE, "zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}


def _library() -> str:
    def ver(name: str) -> str:
        try:
            return version(name)
        except PackageNotFoundError:
            return "unknown"
    return f"hga_pointing {ver('hga_pointing')} (mcap {ver('mcap')})"


# -- topics ------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class TopicSpec:
    """A topic to record: name, type, the publishers' offered QoS, type hash.

    Build with :meth:`create`, which checks the type and the hash.
    """

    name: str
    type_name: str
    offered_qos: tuple[fmt.OfferedQos, ...]
    type_hash: str
    schema_text: str

    @classmethod
    def create(cls, name: str, type_name: str, offered_qos: Sequence[fmt.OfferedQos] = (),
               live_type_hash: str | None = None) -> TopicSpec:
        """Check and build a topic spec.

        Args:
            name: absolute topic name.
            type_name: ``pkg/msg/Type``.
            offered_qos: the publishers' offered profiles (duplicates are merged).
            live_type_hash: the hash rclpy reports for the live topic; must
                equal the hash of the schema that will be written.

        Raises:
            BagError: relative name, a type the graph's typestore does not
                know (unknown type), or a live hash that differs from the
                schema's (wrong schema).
        """
        if not name.startswith("/"):
            raise BagError(f"topic {name!r}: must be an absolute name (start with '/')")
        if type_name not in graph_typestore().fielddefs:
            raise BagError(f"topic {name}: unknown message type {type_name!r} (not in the graph's typestore)")
        schema_text = ros2msg_schema(type_name)
        type_hash = rihs01_hash(type_name)
        if live_type_hash and live_type_hash != type_hash:
            raise BagError(f"topic {name}: wrong schema: the live type hash of {type_name} is "
                           f"{live_type_hash}, the schema this recorder would write hashes to {type_hash}")
        unique = tuple(dict.fromkeys(offered_qos))
        return cls(name, type_name, unique, type_hash, schema_text)

    @property
    def latched(self) -> bool:
        return bool(self.offered_qos) and all(p.latched for p in self.offered_qos)


# -- one split file ---------------------------------------------------------------------------------

class _SplitFile:
    """One MCAP file being written."""

    def __init__(self, path: Path, chunk_size_bytes: int, compression: str) -> None:
        self.path = path
        self._stream = path.open("xb")
        self._mcap = McapWriter(self._stream, chunk_size=chunk_size_bytes, compression=COMPRESSIONS[compression])
        self._mcap.start(profile=fmt.MCAP_PROFILE, library=_library())
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._specs_in_order: list[TopicSpec] = []
        self._sequence: dict[int, int] = {}
        self.counts: dict[str, int] = {}
        self.start_ns = 0
        self.end_ns = 0
        self.message_count = 0

    def add_topic(self, spec: TopicSpec) -> None:
        if spec.name in self._channels:
            return
        schema_id = self._schemas.get(spec.type_name)
        if schema_id is None:
            schema_id = self._mcap.register_schema(spec.type_name, fmt.SCHEMA_ENCODING,
                                                   spec.schema_text.encode("utf-8"))
            self._schemas[spec.type_name] = schema_id
        metadata = {fmt.QOS_METADATA_KEY: fmt.qos_yaml(spec.offered_qos), fmt.HASH_METADATA_KEY: spec.type_hash}
        channel_id = self._mcap.register_channel(spec.name, fmt.SERIALIZATION_FORMAT, schema_id, metadata)
        self._channels[spec.name] = channel_id
        self._specs_in_order.append(spec)
        self._sequence[channel_id] = 0
        self.counts.setdefault(spec.name, 0)

    def write(self, topic: str, log_time_ns: int, data: bytes, publish_time_ns: int) -> None:
        channel_id = self._channels[topic]
        self._sequence[channel_id] += 1
        self._mcap.add_message(channel_id, log_time=log_time_ns, data=data, publish_time=publish_time_ns,
                               sequence=self._sequence[channel_id] & 0xFFFFFFFF)
        if self.message_count == 0:
            self.start_ns = self.end_ns = log_time_ns
        else:
            self.start_ns = min(self.start_ns, log_time_ns)
            self.end_ns = max(self.end_ns, log_time_ns)
        self.message_count += 1
        self.counts[topic] += 1

    def flush(self, fsync: bool) -> None:
        self._mcap.flush()
        if fsync:
            os.fsync(self._stream.fileno())

    def size_bytes(self) -> int:
        return self._stream.tell()

    def facts(self, name: str | None = None) -> SplitFacts:
        """What this split holds so far, for its ``rosbag2`` metadata record."""
        topics = tuple(_topic_metadata(spec.name, spec.type_name, fmt.SERIALIZATION_FORMAT, spec.offered_qos,
                                       spec.type_hash) for spec in self._specs_in_order)
        return SplitFacts(name or self.path.name, self.message_count, dict(self.counts), self.start_ns,
                          self.end_ns, topics)

    def close(self, bag_body: Mapping[str, Any], fsync: bool) -> None:
        """Write the ``rosbag2`` metadata record and finish the file.

        ``bag_body``: see :func:`hga_pointing.bag.metadata.bag_document`.
        """
        self._mcap.add_metadata(fmt.ROSBAG2_METADATA_RECORD, rosbag2_record(bag_body))
        self._mcap.finish()
        self._stream.flush()
        if fsync:
            os.fsync(self._stream.fileno())
        self._stream.close()

    def abandon(self) -> None:
        """Close the file without finishing it (what a killed process leaves, minus the unflushed chunk)."""
        self._stream.close()
