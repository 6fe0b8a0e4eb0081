"""Writing rosbag2 bags (metadata.yaml v9 + MCAP) that survive SIGKILL.

:class:`BagWriter` writes one bag: ``metadata.yaml`` (rosbag2 v9, written only when the bag is closed)
and MCAP splits ``<bag>_<n>.mcap`` (profile ros2, ros2msg schemas, offered QoS and type hash in the
channel metadata, CDR messages as received), as ``ros2 bag info/play`` and rosbags expect.  The flush
bound: **a SIGKILL loses at most the messages received in the last 1.25 x flush_period_s**
(:func:`flush_loss_bound_s`; 0.625 s at the default 0.5 s; only a power loss needs ``fsync=True``), and
a writer that opens an unclosed bag repairs its torn splits and continues.  :class:`CampaignRecorder`
puts each message in its pass or cruise bag, keeps ``index.yaml`` current, counts drops and repeats
the latched topics at each new bag; :func:`finish_bag` closes an unclosed bag.  Log time is sim time
(default) or wall time.  Pure Python (no rclpy).

Design notes: docs/design.md, "bag/writer.py: crash-safe bags".
"""

from __future__ import annotations

import os
import shutil
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import yaml
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from hga_pointing.bag import cdr, passes, reader
from hga_pointing.bag import format as fmt
from hga_pointing.bag.typestore import graph_typestore, rihs01_hash, ros2msg_schema
from hga_pointing.errors import BagError
from hga_pointing.files import write_text_atomic

ROS_DISTRO = "kilted"
DEFAULT_FLUSH_PERIOD_S = 0.5
"""A SIGKILL loses at most 1.25 x this much wall time of received messages."""
FLUSH_CHECKS_PER_PERIOD = 4
"""The recorder's timer checks the flush policy this often per flush period."""
DEFAULT_CHUNK_SIZE_BYTES = 512 * 1024
LOG_TIME_BASES = ("sim", "wall")
COMPRESSIONS = {"none": CompressionType.NONE, "zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}

NOT_REPEATED = frozenset({passes.STATUS_TOPIC, "/rosout"})
"""Latched topics not repeated at a segment's start: the status that moves the
recording comes next (newer), and a log line is not state."""

CUSTOM_LOG_TIME_BASE = "hga_log_time_base"
CUSTOM_REPAIRED = "hga_repaired_splits"
CUSTOM_REPEATED = "hga_repeated_latched"
CUSTOM_RECOVERED_FROM = "hga_recovered_from"


def flush_loss_bound_s(flush_period_s: float) -> float:
    """The most wall time of received messages a SIGKILL can lose (see module docstring)."""
    return flush_period_s * (1.0 + 1.0 / FLUSH_CHECKS_PER_PERIOD)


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
        """Write the ``rosbag2`` metadata record (``bag_body``: see :func:`bag_document`) and finish the file."""
        self._mcap.add_metadata(fmt.ROSBAG2_METADATA_RECORD, rosbag2_record(bag_body))
        self._mcap.finish()
        self._stream.flush()
        if fsync:
            os.fsync(self._stream.fileno())
        self._stream.close()

    def abandon(self) -> None:
        """Close the file without finishing it (what a killed process leaves, minus the unflushed chunk)."""
        self._stream.close()


# -- metadata.yaml and the rosbag2 record -----------------------------------------------------------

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


# -- repair and recovery --------------------------------------------------------------------------------

def rewrite_split(scan: reader.SplitScan, destination: Path, custom_data: Mapping[str, str],
                  name: str | None = None, compression: str = "none") -> int:
    """Write the readable part of a scanned split as a closed MCAP file; return its message count.

    Its ``rosbag2`` record describes the rewritten split as a bag of its own
    (file ``name``, default the destination's), with ``custom_data``.
    """
    split = _SplitFile(destination, DEFAULT_CHUNK_SIZE_BYTES, compression)
    try:
        by_topic = {c.topic: c for c in scan.channels.values()}
        for channel in by_topic.values():
            split.add_topic(TopicSpec(channel.topic, channel.type_name, channel.offered_qos, channel.type_hash,
                                      channel.schema_text))
        for message in scan.messages:
            split.write(message.topic, message.log_time_ns, message.data, message.publish_time_ns)
        split.close(bag_document([split.facts(name)], custom_data), fsync=True)
    except BaseException:
        split.abandon()
        destination.unlink(missing_ok=True)
        raise
    return split.message_count


def repair_split(path: Path) -> str:
    """Make an unclosed or torn split whole, in place; return a note ("" if it was whole).

    The readable records are rewritten to ``<split>.recovering`` and that
    file atomically replaces the split, so a crash during repair loses
    nothing: the torn file stays until the repaired one is complete.
    """
    path = Path(path)
    if reader.split_summary(path) is not None:
        return ""
    scan = reader.scan_split(path)
    if scan.closed:
        return ""
    tmp = path.with_name(f"{path.name}.recovering")
    tmp.unlink(missing_ok=True)
    count = rewrite_split(scan, tmp, {CUSTOM_REPAIRED: f"{path.name}: {scan.damage}"}, name=path.name)
    os.replace(tmp, path)
    return f"{count} messages kept; {scan.damage}"


def finish_bag(directory: Path | str) -> list[str]:
    """Close a bag its recorder left unclosed, in place: repair the splits, write metadata.yaml.

    Returns the repair notes (empty if every split was whole).  A bag that
    already has metadata.yaml and whole splits is left as it is.
    """
    directory = Path(directory)
    notes = [note for note in (repair_split(p) for p in fmt.split_files(directory)) if note]
    metadata_path = directory / fmt.METADATA_FILE
    if notes or not metadata_path.is_file():
        custom = reader.load_metadata(directory).custom_data if metadata_path.is_file() else {}
        if notes:
            custom[CUSTOM_REPAIRED] = "; ".join(filter(None, [custom.get(CUSTOM_REPAIRED, ""), *notes]))
        write_metadata(directory, custom)
    return notes


@dataclass
class RecoveryReport:
    """What :func:`recover_bag` wrote."""

    destination: Path
    message_count: int
    notes: list[str]


def recover_bag(source: Path | str, destination: Path | str) -> RecoveryReport:
    """Write a closed copy of everything readable in a bag (dir or .mcap) to a new directory.

    Raises:
        BagError: if ``destination`` exists, or ``source`` is not a bag.
    """
    source, destination = Path(source), Path(destination)
    if destination.exists():
        raise BagError(f"{destination}: exists already; recover writes a new bag directory")
    bag = reader.BagReader(source, allow_unclosed=True)
    destination.mkdir(parents=True)
    notes: list[str] = []
    total = 0
    for number, split in enumerate(bag.info.splits):
        target = destination / f"{destination.name}_{number}{fmt.MCAP_SUFFIX}"
        if split.intact:
            shutil.copyfile(split.path, target)
            total += split.message_count
            continue
        scan = reader.scan_split(split.path)
        count = rewrite_split(scan, target, {CUSTOM_RECOVERED_FROM: f"{split.path}: {scan.damage}"})
        total += count
        notes.append(f"{count} messages kept; {scan.damage}")
    custom = dict(bag.info.custom_data)
    custom[CUSTOM_RECOVERED_FROM] = f"{source}: " + ("; ".join(notes) or "all splits were whole")
    write_metadata(destination, custom)
    return RecoveryReport(destination, total, notes)


# -- a bag being written ---------------------------------------------------------------------------------

class BagWriter:
    """A rosbag2 directory being recorded, split by size, flushed by age.

    Args:
        directory: the bag directory; created, or continued if it exists
            (torn splits are repaired, a new split is started).
        chunk_size_bytes: MCAP chunk size (a chunk is also closed at each flush).
        flush_period_s: flush once the oldest unflushed message is this old.
        max_split_bytes: start a new split when the current one exceeds this (0: never).
        compression: chunk compression, "none", "zstd" or "lz4".
        custom_data: rosbag2 custom_data to write (merged with what the bag had).
        fsync: also fsync at each flush (only matters for power loss).
        clock: monotonic seconds (injected by tests).
    """

    def __init__(self, directory: Path | str, *, chunk_size_bytes: int = DEFAULT_CHUNK_SIZE_BYTES,
                 flush_period_s: float = DEFAULT_FLUSH_PERIOD_S, max_split_bytes: int = 0,
                 compression: str = "none", custom_data: Mapping[str, str] | None = None, fsync: bool = False,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if compression not in COMPRESSIONS:
            raise BagError(f"compression must be one of {sorted(COMPRESSIONS)}, got {compression!r}")
        if not flush_period_s > 0.0:
            raise BagError(f"flush_period_s must be > 0, got {flush_period_s}")
        if chunk_size_bytes <= 0 or max_split_bytes < 0:
            raise BagError(f"chunk_size_bytes must be > 0 and max_split_bytes >= 0, got "
                           f"{chunk_size_bytes} and {max_split_bytes}")
        self.path = Path(directory)
        self.chunk_size_bytes = chunk_size_bytes
        self.flush_period_s = flush_period_s
        self.max_split_bytes = max_split_bytes
        self.compression = compression
        self.fsync = fsync
        self._clock = clock
        self.custom_data: dict[str, str] = dict(custom_data or {})
        self._specs: dict[str, TopicSpec] = {}
        self._earlier_qos: dict[str, tuple[str, tuple[fmt.OfferedQos, ...], str]] = {}
        self._earlier_counts: dict[str, int] = {}
        self._split: _SplitFile | None = None
        self._next_split = 0
        self._unflushed = 0
        self._oldest_unflushed_s = 0.0
        self.last_flush_wall_s = 0.0
        self.flushes = 0
        self.repairs: list[str] = []
        self.closed = False

    # -- lifecycle ---------------------------------------------------------------------
    def open(self) -> BagWriter:
        """Create or continue the bag and start a new split; return self.

        Raises:
            BagError: if the directory holds a file that cannot be repaired.
        """
        self.path.mkdir(parents=True, exist_ok=True)
        for split_path in fmt.split_files(self.path):
            note = repair_split(split_path)
            if note:
                self.repairs.append(note)
        metadata_path = self.path / fmt.METADATA_FILE
        if metadata_path.is_file():
            previous = reader.load_metadata(self.path).custom_data
            self.custom_data = {**previous, **self.custom_data}
            metadata_path.unlink()
        for split_path in fmt.split_files(self.path):
            self._note_earlier_split(split_path)
        if self.repairs:
            earlier = self.custom_data.get(CUSTOM_REPAIRED, "")
            self.custom_data[CUSTOM_REPAIRED] = "; ".join(filter(None, [earlier, *self.repairs]))
        numbers = [fmt.split_number(p) for p in fmt.split_files(self.path)]
        self._next_split = max(numbers, default=-1) + 1
        self._start_split()
        return self

    def _note_earlier_split(self, split_path: Path) -> None:
        summary = reader.split_summary(split_path)
        if summary is None:
            raise BagError(f"{split_path}: could not be repaired")
        info, channels = summary
        for channel in channels.values():
            self._earlier_qos.setdefault(channel.topic, (channel.type_name, channel.offered_qos, channel.type_hash))
        for topic, count in info.counts.items():
            self._earlier_counts[topic] = self._earlier_counts.get(topic, 0) + count

    def _start_split(self) -> None:
        path = self.path / f"{self.path.name}_{self._next_split}{fmt.MCAP_SUFFIX}"
        self._next_split += 1
        self._split = _SplitFile(path, self.chunk_size_bytes, self.compression)
        for spec in self._specs.values():
            self._split.add_topic(spec)
        self._unflushed = 0

    def _close_split(self) -> None:
        if self._split is None:
            return
        earlier = [SplitFacts.of_closed_split(path) for path in fmt.split_files(self.path)
                   if path != self._split.path]
        self._split.close(bag_document([*earlier, self._split.facts()], self.custom_data), self.fsync)
        self._earlier_counts = self.counts()
        self._split = None

    def split(self) -> None:
        """Close the current split and start the next one."""
        self._require_open()
        self._close_split()
        self._start_split()
        self.last_flush_wall_s = time.time()

    def close(self) -> Path:
        """Close the split and write metadata.yaml; return its path."""
        if self.closed:
            return self.path / fmt.METADATA_FILE
        self._require_open()
        self._close_split()
        self.closed = True
        return write_metadata(self.path, self.custom_data)

    def abandon(self) -> None:
        """Stop without closing (tests: what SIGKILL leaves after the last flush)."""
        if self._split is not None:
            self._split.abandon()
            self._split = None
        self.closed = True

    def _require_open(self) -> None:
        if self._split is None or self.closed:
            raise BagError(f"{self.path}: bag is not open for writing")

    # -- topics and messages -------------------------------------------------------------
    def add_topic(self, spec: TopicSpec) -> TopicSpec:
        """Register a topic (in this and every later split); return the spec used.

        A topic already recorded in earlier splits keeps the offered QoS it
        had there (readers match splits by topic, type and QoS).

        Raises:
            BagError: if earlier splits recorded the topic with another type.
        """
        self._require_open()
        earlier = self._earlier_qos.get(spec.name)
        if earlier is not None:
            type_name, qos, type_hash = earlier
            if type_name != spec.type_name or (type_hash and type_hash != spec.type_hash):
                raise BagError(f"{self.path}: topic {spec.name} was recorded as {type_name} ({type_hash}) in "
                               f"earlier splits, now offered as {spec.type_name} ({spec.type_hash})")
            spec = TopicSpec(spec.name, spec.type_name, qos, spec.type_hash, spec.schema_text)
        self._specs[spec.name] = spec
        assert self._split is not None
        self._split.add_topic(spec)
        return spec

    @property
    def topics(self) -> dict[str, TopicSpec]:
        return dict(self._specs)

    def write(self, topic: str, log_time_ns: int, data: bytes, publish_time_ns: int | None = None) -> None:
        """Append one message (CDR bytes as received).

        Raises:
            BagError: unknown topic, or the bag is not open.
        """
        self._require_open()
        if topic not in self._specs:
            raise BagError(f"{self.path}: topic {topic} was not added before writing")
        assert self._split is not None
        self._split.write(topic, log_time_ns, data, log_time_ns if publish_time_ns is None else publish_time_ns)
        if self._unflushed == 0:
            self._oldest_unflushed_s = self._clock()
        self._unflushed += 1
        self.flush_if_due()

    def flush_if_due(self) -> bool:
        """Flush if the oldest unflushed message is ``flush_period_s`` old; True if it flushed."""
        if self._unflushed and self._clock() - self._oldest_unflushed_s >= self.flush_period_s:
            self.flush()
            return True
        return False

    def flush(self) -> None:
        """Put every message written so far on disk (safe from SIGKILL); split if over size."""
        self._require_open()
        assert self._split is not None
        self._split.flush(self.fsync)
        self._unflushed = 0
        self.flushes += 1
        self.last_flush_wall_s = time.time()
        if self.max_split_bytes and self._split.size_bytes() >= self.max_split_bytes:
            self.split()

    @property
    def unflushed(self) -> int:
        """Messages in memory only (a SIGKILL now would lose them)."""
        return self._unflushed

    @property
    def split_path(self) -> Path | None:
        return None if self._split is None else self._split.path

    def counts(self) -> dict[str, int]:
        """Messages per topic in the whole bag (earlier splits included)."""
        totals = dict(self._earlier_counts)
        if self._split is not None:
            for topic, count in self._split.counts.items():
                totals[topic] = totals.get(topic, 0) + count
        return totals


# -- the campaign recorder ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class RecorderOptions:
    """How :class:`CampaignRecorder` writes (the recorder node's parameters)."""

    flush_period_s: float = DEFAULT_FLUSH_PERIOD_S
    chunk_size_bytes: int = DEFAULT_CHUNK_SIZE_BYTES
    max_split_bytes: int = 0
    compression: str = "none"
    repeat_latched: bool = True
    log_time_base: str = "sim"
    index_period_s: float = 2.0
    fsync: bool = False
    max_open_segments: int = 2
    segment_idle_close_s: float = 10.0

    def __post_init__(self) -> None:
        if self.log_time_base not in LOG_TIME_BASES:
            raise BagError(f"log_time_base must be one of {LOG_TIME_BASES}, got {self.log_time_base!r}")
        if not self.index_period_s > 0.0:
            raise BagError(f"index_period_s must be > 0, got {self.index_period_s}")
        if self.max_open_segments < 1 or not self.segment_idle_close_s > 0.0:
            raise BagError(f"max_open_segments must be >= 1 and segment_idle_close_s > 0, got "
                           f"{self.max_open_segments} and {self.segment_idle_close_s}")


DEFAULT_RECORDER_OPTIONS = RecorderOptions()
"""The recorder node's parameter defaults (frozen: safe to share as a default argument)."""


@dataclass
class TopicStats:
    """What the recorder saw on one topic (reported on /diagnostics)."""

    received: int = 0
    bytes: int = 0
    by_sequence: cdr.PublisherGaps = field(default_factory=cdr.PublisherGaps)
    by_publisher: cdr.PublisherGaps = field(default_factory=cdr.PublisherGaps)
    malformed: int = 0

    @property
    def lost(self) -> int:
        """Messages missing by the ``sequence`` field, per publisher (0 for types without it)."""
        return self.by_sequence.lost

    @property
    def lost_dds(self) -> int:
        """Messages missing by the DDS publication sequence numbers, per publisher."""
        return self.by_publisher.lost


@dataclass
class _OpenSegment:
    bag: BagWriter
    entry: passes.SegmentEntry
    last_used_s: float


class CampaignRecorder:
    """Records a campaign into one bag per segment, with the campaign index.

    The bag of a segment the recording leaves stays open (flushed) for
    ``segment_idle_close_s`` or until more than ``max_open_segments`` are
    open, so that a status flapping between two segments neither closes and
    reopens bags nor multiplies split files.

    Args:
        campaign_dir: ``<output_dir>/<campaign>``; an existing index is
            continued (a restarted recorder).
        campaign: the campaign's name (written in the index).
        options: see :class:`RecorderOptions`.
        clock: monotonic seconds (tests inject it).

    Raises:
        BagError: if the existing index uses another log time base.
    """

    def __init__(self, campaign_dir: Path | str, campaign: str, options: RecorderOptions = DEFAULT_RECORDER_OPTIONS,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.campaign_dir = Path(campaign_dir)
        self.options = options
        self._clock = clock
        if passes.index_path(self.campaign_dir).is_file():
            self.index = passes.load_index(self.campaign_dir)
            if self.index.log_time_base != options.log_time_base:
                raise BagError(f"{passes.index_path(self.campaign_dir)}: the campaign was recorded with log "
                               f"time base {self.index.log_time_base!r}, this recorder uses "
                               f"{options.log_time_base!r}")
        else:
            self.index = passes.CampaignIndex(campaign, options.log_time_base)
        self.policy = self.index.restored_policy()
        self.repairs = self._finish_unclosed()
        self.specs: dict[str, TopicSpec] = {}
        self.stats: dict[str, TopicStats] = {}
        self._latched: dict[str, tuple[bytes, int]] = {}
        self._open: dict[tuple[passes.SegmentKind, int], _OpenSegment] = {}
        self.bag: BagWriter | None = None
        self.entry: passes.SegmentEntry | None = None
        self._last_sim_ns = 0
        self._last_log_ns = 0
        self._last_index_s = clock()
        self.closed = False

    def _finish_unclosed(self) -> list[str]:
        """Close the bags a killed recorder left open (a restarted recorder does this first)."""
        notes: list[str] = []
        for entry in self.index.segments:
            directory = self.campaign_dir / entry.name
            if entry.closed or not fmt.split_files(directory):
                continue
            notes += [f"{entry.name}: {note}" for note in finish_bag(directory)]
            entry.topics = reader.BagReader(directory).info.counts()
            entry.message_count = sum(entry.topics.values())
            entry.closed = True
        if notes:
            passes.save_index(self.campaign_dir, self.index)
        return notes

    # -- topics --------------------------------------------------------------------------
    def add_topic(self, spec: TopicSpec) -> None:
        """Start recording a topic (it is added to the current and every later segment)."""
        self.specs[spec.name] = spec
        self.stats.setdefault(spec.name, TopicStats())
        for segment in self._open.values():
            segment.bag.add_topic(spec)

    # -- messages --------------------------------------------------------------------------
    def record(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None,
               publisher_gid: bytes | None = None, publication_sequence: int | None = None) -> None:
        """Write one received message to the bag of its segment.

        Args:
            topic: an added topic.
            data: CDR bytes as received.
            log_time_ns: receive time on the chosen time base.
            publish_time_ns: the publisher's source timestamp (default: log time).
            publisher_gid, publication_sequence: from the rmw message info,
                for drop counting per publisher.

        Raises:
            BagError: topic not added, or the recorder is closed.
        """
        if self.closed:
            raise BagError(f"{self.campaign_dir}: recorder is closed")
        spec = self.specs.get(topic)
        if spec is None:
            raise BagError(f"topic {topic} was not added to the recorder")
        self._count(topic, spec, data, publisher_gid, publication_sequence)
        if log_time_ns == 0 and self.options.log_time_base == "sim":
            log_time_ns = max(self._last_log_ns, self._last_sim_ns)  # the clock is not running yet
        self._last_log_ns = max(self._last_log_ns, log_time_ns)
        if topic == passes.STATUS_TOPIC and spec.type_name == passes.STATUS_TYPE:
            self._follow_status(data, log_time_ns)
        if self.bag is None:
            self._switch(self.policy.initial(self._days(log_time_ns)), log_time_ns)
        assert self.bag is not None
        self.bag.write(topic, log_time_ns, data, publish_time_ns)
        self._note_in_entry(log_time_ns)
        if self.options.repeat_latched and spec.latched:
            self._latched[topic] = (data, log_time_ns if publish_time_ns is None else publish_time_ns)

    def _count(self, topic: str, spec: TopicSpec, data: bytes, gid: bytes | None, dds_sequence: int | None) -> None:
        stats = self.stats[topic]
        stats.received += 1
        stats.bytes += len(data)
        if gid is not None and dds_sequence is not None:
            stats.by_publisher.observe(gid, dds_sequence)
        if cdr.has_header(spec.type_name):
            try:
                if cdr.has_header_sequence(spec.type_name):
                    fields = cdr.read_header_sequence(data, topic)
                    stats.by_sequence.observe(gid or b"", fields.sequence)
                    stamp_ns = fields.stamp_ns
                else:
                    stamp_ns = cdr.read_stamp_ns(data, topic)
                self._last_sim_ns = max(self._last_sim_ns, stamp_ns)
            except BagError:
                stats.malformed += 1

    def _days(self, log_time_ns: int) -> float:
        """Sim days of 'now': the log time on the sim base, else the newest header stamp."""
        sim_ns = log_time_ns if self.options.log_time_base == "sim" else self._last_sim_ns
        return passes.days_from_ns(sim_ns)

    def _follow_status(self, data: bytes, log_time_ns: int) -> None:
        try:
            status = cdr.read_status(data)
            segment = self.policy.on_status(status.phase, status.calibration_number,
                                            passes.days_from_ns(status.stamp_ns))
        except BagError:
            self.stats[passes.STATUS_TOPIC].malformed += 1
            return
        if segment is not None:
            self._switch(segment, log_time_ns)

    def _switch(self, segment: passes.Segment, log_time_ns: int) -> None:
        """Move the recording to a segment: an open bag, or a bag opened (or continued) now."""
        if self.bag is not None:
            self.bag.flush()  # what the recording leaves is on disk at once (the flush bound holds)
        current = self._open.get(segment.key)
        if current is not None:
            current.entry.closed = False
            self.bag, self.entry = current.bag, current.entry
            current.last_used_s = self._clock()
            return
        entry = self.index.find(segment.key)
        if entry is None:
            entry = passes.SegmentEntry.opened(segment)
            entry.start_log_time_ns = entry.end_log_time_ns = log_time_ns
        else:
            entry.sessions += 1
            entry.closed = False
        custom = {CUSTOM_LOG_TIME_BASE: self.options.log_time_base}
        bag = BagWriter(self.campaign_dir / entry.name, chunk_size_bytes=self.options.chunk_size_bytes,
                        flush_period_s=self.options.flush_period_s, max_split_bytes=self.options.max_split_bytes,
                        compression=self.options.compression, custom_data=custom, fsync=self.options.fsync,
                        clock=self._clock).open()
        for spec in self.specs.values():
            bag.add_topic(spec)
        self._open[segment.key] = _OpenSegment(bag, entry, self._clock())
        self.bag, self.entry = bag, entry
        self.index.upsert(entry)
        self._repeat_latched(log_time_ns)
        while len(self._open) > self.options.max_open_segments:
            oldest = min((k for k, v in self._open.items() if v.bag is not bag),
                         key=lambda k: self._open[k].last_used_s)
            self._close_segment(oldest)
        self._save_index()

    def _repeat_latched(self, log_time_ns: int) -> None:
        """Write the last value of every latched topic first, so the bag stands alone."""
        assert self.bag is not None and self.entry is not None
        for topic, (data, publish_time_ns) in self._latched.items():
            if topic in NOT_REPEATED:
                continue
            self.bag.write(topic, log_time_ns, data, publish_time_ns)
            self.entry.repeated_latched[topic] = self.entry.repeated_latched.get(topic, 0) + 1
        if self.entry.repeated_latched:
            self.bag.custom_data[CUSTOM_REPEATED] = ",".join(
                f"{t}={n}" for t, n in sorted(self.entry.repeated_latched.items()))

    def _note_in_entry(self, log_time_ns: int) -> None:
        assert self.entry is not None and self.bag is not None
        entry = self.entry
        entry.start_log_time_ns = min(entry.start_log_time_ns, log_time_ns)
        entry.end_log_time_ns = max(entry.end_log_time_ns, log_time_ns)
        entry.end_days_from_launch = max(entry.end_days_from_launch, self._days(log_time_ns))

    # -- time-driven work -------------------------------------------------------------------
    def tick(self) -> None:
        """Flush if due, close idle segments, refresh the index now and then.

        Call it every ``flush_period_s / 4`` (the flush bound counts on it).
        """
        if self.closed:
            return
        now = self._clock()
        if self.bag is not None:
            self.bag.flush_if_due()
            current = self._open.get((self.entry.kind, self.entry.calibration_number)) if self.entry else None
            if current is not None:
                current.last_used_s = now
        for key in [k for k, v in self._open.items()
                    if v.bag is not self.bag and now - v.last_used_s >= self.options.segment_idle_close_s]:
            self._close_segment(key)
        if now - self._last_index_s >= self.options.index_period_s:
            self._save_index()

    def _save_index(self) -> None:
        for segment in self._open.values():
            segment.entry.topics = segment.bag.counts()
            segment.entry.message_count = sum(segment.entry.topics.values())
        passes.save_index(self.campaign_dir, self.index)
        self._last_index_s = self._clock()

    def _close_segment(self, key: tuple[passes.SegmentKind, int]) -> None:
        segment = self._open.pop(key)
        segment.entry.topics = segment.bag.counts()
        segment.entry.message_count = sum(segment.entry.topics.values())
        segment.bag.close()
        segment.entry.closed = True
        if segment.bag is self.bag:
            self.bag, self.entry = None, None
        self._save_index()

    @property
    def open_segments(self) -> list[str]:
        """Names of the segments whose bags are open."""
        return [segment.entry.name for segment in self._open.values()]

    def close(self) -> None:
        """Close every open bag (metadata.yaml) and write the final index."""
        if self.closed:
            return
        for key in list(self._open):
            self._close_segment(key)
        passes.save_index(self.campaign_dir, self.index)
        self.closed = True

    # -- reporting -----------------------------------------------------------------------------
    def diagnostics(self) -> dict[str, str]:
        """Key/values for /diagnostics: per topic received/lost/bytes, totals, flush state."""
        values: dict[str, str] = {}
        for name, stats in sorted(self.stats.items()):
            values[f"topic {name}"] = (f"received={stats.received} lost={stats.lost} lost_dds={stats.lost_dds} "
                                       f"bytes={stats.bytes} malformed={stats.malformed}")
        values["topics"] = str(len(self.specs))
        values["received"] = str(sum(s.received for s in self.stats.values()))
        values["lost"] = str(self.total_lost())
        values["bytes"] = str(sum(s.bytes for s in self.stats.values()))
        values["segment"] = self.entry.name if self.entry else ""
        values["split"] = str(self.bag.split_path) if self.bag and self.bag.split_path else ""
        values["unflushed"] = str(self.bag.unflushed if self.bag else 0)
        values["last_flush_wall_s"] = f"{self.bag.last_flush_wall_s:.3f}" if self.bag else ""
        values["flush_loss_bound_s"] = f"{flush_loss_bound_s(self.options.flush_period_s):.3f}"
        values["log_time_base"] = self.options.log_time_base
        if self.repairs:
            values["repaired"] = "; ".join(self.repairs)
        return values

    def total_lost(self) -> int:
        """Messages lost over every topic (per topic the larger of the two gap counts)."""
        return sum(max(s.lost, s.lost_dds) for s in self.stats.values())
