"""Reading the graph's bags, including bags whose recorder never closed them.

A bag is a rosbag2 directory (``metadata.yaml`` version 9 plus one or more
MCAP split files ``<bag>_<N>.mcap``) or a single ``.mcap`` file, in the
on-disk conventions of :mod:`hga_pointing.bag.format` (the rosbag2 MCAP
profile), which :mod:`hga_pointing.bag.writer` writes too.

Closed or not:

- A closed split ends with the MCAP summary and footer; it is read through
  its chunk index (:mod:`hga_pointing.bag.indexed`, the mcap library's
  records with the chunks' contents walked directly, for speed).
- An unclosed split (the recorder was killed) or a truncated one has no
  footer; :class:`mcap.stream_reader.StreamReader` reads it record by record
  up to the first incomplete or corrupt record.  Everything before the
  damage is returned; the damage is reported with its byte offset.
- A bag is closed when ``metadata.yaml`` exists, lists every split, and every
  split is closed and undamaged.  :class:`BagReader` refuses an unclosed bag
  with a :class:`~hga_pointing.errors.BagError` saying so, unless
  ``allow_unclosed=True``; :attr:`BagInfo.problems` always lists why.

Decoding uses the schemas stored in the bag (so an old bag decodes with its
own definitions): when a schema equals the graph's definition
(:func:`hga_pointing.bag.typestore.graph_typestore`) that store decodes it,
else a store built from the bag's schema text.  Pure Python; about 700 lines
for one job (the split scan, the metadata and the reader it rests on).
"""

from __future__ import annotations

import heapq
import struct
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Footer, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from hga_pointing.bag import passes
from hga_pointing.bag.format import (
    HASH_METADATA_KEY,
    MCAP_SUFFIX,
    METADATA_FILE,
    METADATA_ROOT_KEY,
    METADATA_VERSION,
    NS_PER_S,
    QOS_METADATA_KEY,
    SCHEMA_ENCODING,
    SERIALIZATION_FORMAT,
    STORAGE_ID,
    OfferedQos,
    parse_qos,
    split_files,
)
from hga_pointing.bag.indexed import NoChunkIndex, indexed_messages
from hga_pointing.bag.typestore import graph_typestore
from hga_pointing.bag.yaml_text import load_yaml
from hga_pointing.errors import BagError

# -- what a bag holds -------------------------------------------------------------------------------

@dataclass(frozen=True)
class ChannelInfo:
    """One topic of one split: its type, schema, offered QoS and type hash."""

    topic: str
    type_name: str
    schema_encoding: str
    schema_text: str
    offered_qos: tuple[OfferedQos, ...]
    type_hash: str
    message_encoding: str = SERIALIZATION_FORMAT


@dataclass(frozen=True)
class BagMessage:
    """One recorded message: raw CDR plus where and when.

    Attributes:
        topic: topic name.
        type_name: ``pkg/msg/Type`` ("" if the bag has no schema for it).
        log_time_ns: receive time on the recorder's clock (the bag's time).
        publish_time_ns: the publisher's source timestamp (DDS wall time).
        sequence: per-channel counter written by the recorder.
        data: the CDR bytes as received.
    """

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes


@dataclass
class SplitInfo:
    """One MCAP file of a bag."""

    path: Path
    closed: bool
    message_count: int
    counts: dict[str, int]
    start_ns: int
    end_ns: int
    size_bytes: int
    readable_bytes: int
    damage: str = ""

    @property
    def intact(self) -> bool:
        return self.closed and not self.damage


@dataclass
class TopicInfo:
    """One topic of a bag."""

    name: str
    type_name: str
    message_count: int
    offered_qos: tuple[OfferedQos, ...]
    type_hash: str
    schema_encoding: str
    schema_text: str

    @property
    def latched(self) -> bool:
        return bool(self.offered_qos) and all(p.latched for p in self.offered_qos)


@dataclass
class BagInfo:
    """What a bag holds and whether it is whole."""

    path: Path
    closed: bool
    has_metadata: bool
    topics: dict[str, TopicInfo]
    splits: list[SplitInfo]
    message_count: int
    start_ns: int
    end_ns: int
    custom_data: dict[str, str] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)

    @property
    def duration_s(self) -> float:
        return max(0, self.end_ns - self.start_ns) / NS_PER_S if self.message_count else 0.0

    def counts(self) -> dict[str, int]:
        """Messages per topic."""
        return {name: t.message_count for name, t in self.topics.items()}


# -- one split ---------------------------------------------------------------------------------------

@dataclass
class SplitScan:
    """A split read record by record (for unclosed or damaged files)."""

    path: Path
    channels: dict[int, ChannelInfo]
    messages: list[BagMessage]
    closed: bool
    size_bytes: int
    readable_bytes: int
    damage: str

    def info(self) -> SplitInfo:
        counts: dict[str, int] = {}
        for message in self.messages:
            counts[message.topic] = counts.get(message.topic, 0) + 1
        times = [m.log_time_ns for m in self.messages]
        return SplitInfo(self.path, self.closed, len(self.messages), counts, min(times, default=0),
                         max(times, default=0), self.size_bytes, self.readable_bytes, self.damage)


def _channel_info(channel: Channel, schema: Schema | None, where: str) -> ChannelInfo:
    metadata = dict(channel.metadata)
    if schema is None:
        type_name, encoding, text = "", "", ""
    else:
        type_name, encoding = schema.name, schema.encoding
        text = bytes(schema.data).decode("utf-8", errors="replace")
    return ChannelInfo(
        topic=channel.topic,
        type_name=type_name,
        schema_encoding=encoding,
        schema_text=text,
        offered_qos=parse_qos(metadata.get(QOS_METADATA_KEY, ""), f"{where}: channel {channel.topic}"),
        type_hash=metadata.get(HASH_METADATA_KEY, ""),
        message_encoding=channel.message_encoding,
    )


def scan_split(path: Path) -> SplitScan:
    """Read a split record by record, up to its end or its first damage.

    Never raises for damage: a torn record, a bad chunk CRC or a missing
    footer end the scan, and :attr:`SplitScan.damage` says what and where.

    Raises:
        BagError: if the file cannot be opened or is not MCAP at all.
    """
    path = Path(path)
    size = path.stat().st_size
    schemas: dict[int, Schema] = {}
    channels: dict[int, ChannelInfo] = {}
    messages: list[BagMessage] = []
    closed = False
    readable = 0
    damage = ""

    def take(record: Any) -> None:
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = _channel_info(record, schemas.get(record.schema_id), str(path))
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            if channel is None:
                raise BagError(f"message on unknown channel {record.channel_id}")
            messages.append(BagMessage(channel.topic, channel.type_name, record.log_time,
                                       record.publish_time, record.sequence, bytes(record.data)))

    with path.open("rb") as stream:
        if size < 8 or stream.read(8) != b"\x89MCAP0\r\n":
            raise BagError(f"{path}: not an MCAP file (bad magic: the file is empty or of another format)")
        stream.seek(0)
        records = StreamReader(stream, emit_chunks=True, validate_crcs=True).records
        while True:
            try:
                record = next(records)
            except StopIteration:
                break
            except (McapError, ValueError, struct.error, OSError, EOFError) as exc:
                damage = _damage_message(path, readable, size, exc)
                break
            try:
                if isinstance(record, Chunk):
                    for inner in breakup_chunk(record, validate_crc=True):
                        take(inner)
                else:
                    take(record)
            except (McapError, ValueError, struct.error, BagError) as exc:
                damage = f"{path.name}: damaged at byte {readable} of {size} ({type(exc).__name__}: {exc})"
                break
            readable = stream.tell()
            if isinstance(record, Footer):
                closed = True
    if not closed and not damage:
        damage = f"{path.name}: no footer (the file ends at byte {size} without the MCAP summary)"
    return SplitScan(path, channels, messages, closed and not damage, size, readable if not closed else size,
                     damage)


def _damage_message(path: Path, readable: int, size: int, exc: Exception) -> str:
    """Say where a scan stopped: a clean end without footer, a torn record, or corruption."""
    if readable >= size:
        return (f"{path.name}: not closed: ends at byte {size} after its last complete record, "
                f"without the MCAP summary and footer")
    if isinstance(exc, (EndOfFile, struct.error, EOFError)):
        return (f"{path.name}: truncated at byte {readable} of {size}: the record there is incomplete "
                f"(not closed, or cut short)")
    return f"{path.name}: damaged at byte {readable} of {size} ({type(exc).__name__}: {exc})"


def split_summary(path: Path) -> tuple[SplitInfo, dict[int, ChannelInfo]] | None:
    """Counts and channels of a closed split from its summary, or None if it has none.

    A split whose footer or summary cannot be read returns None (scan it).
    """
    path = Path(path)
    try:
        with path.open("rb") as stream:
            summary = make_reader(stream).get_summary()
    except (McapError, ValueError, struct.error, OSError, EOFError):
        return None
    if summary is None or summary.statistics is None:
        return None
    channels = {cid: _channel_info(ch, summary.schemas.get(ch.schema_id), str(path))
                for cid, ch in summary.channels.items()}
    stats = summary.statistics
    counts: dict[str, int] = {}
    for cid, count in stats.channel_message_counts.items():
        topic = channels[cid].topic if cid in channels else f"<channel {cid}>"
        counts[topic] = counts.get(topic, 0) + count
    size = path.stat().st_size
    info = SplitInfo(path, True, stats.message_count, counts,
                     stats.message_start_time if stats.message_count else 0,
                     stats.message_end_time if stats.message_count else 0, size, size)
    return info, channels


# -- metadata.yaml -------------------------------------------------------------------------------------

@dataclass
class BagMetadata:
    """What metadata.yaml says (only what the readers use)."""

    version: int
    relative_file_paths: list[str]
    topics: dict[str, tuple[str, int, tuple[OfferedQos, ...], str]]  # name -> (type, count, qos, hash)
    message_count: int
    custom_data: dict[str, str]


def load_metadata(directory: Path) -> BagMetadata:
    """Parse ``<bag>/metadata.yaml``.

    Raises:
        BagError: if it is not YAML or misses rosbag2 keys (the message names them).
    """
    path = Path(directory) / METADATA_FILE
    try:
        document = load_yaml(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise BagError(f"{path}: not valid YAML ({exc})") from None
    if not isinstance(document, dict) or not isinstance(document.get(METADATA_ROOT_KEY), dict):
        raise BagError(f"{path}: missing top-level mapping {METADATA_ROOT_KEY!r}")
    body = document[METADATA_ROOT_KEY]
    try:
        version = int(body["version"])
        if version > METADATA_VERSION:
            raise BagError(f"{path}: version {version} is newer than {METADATA_VERSION}, which this tool reads")
        if body["storage_identifier"] != STORAGE_ID:
            raise BagError(f"{path}: storage_identifier is {body['storage_identifier']!r}, "
                           f"this tool reads {STORAGE_ID!r} bags only")
        topics: dict[str, tuple[str, int, tuple[OfferedQos, ...], str]] = {}
        for i, item in enumerate(body.get("topics_with_message_count") or []):
            meta = item["topic_metadata"]
            where = f"{path}: topics_with_message_count[{i}]"
            if meta.get("serialization_format", SERIALIZATION_FORMAT) != SERIALIZATION_FORMAT:
                raise BagError(f"{where}: serialization_format {meta['serialization_format']!r} is not cdr")
            topics[str(meta["name"])] = (str(meta["type"]), int(item["message_count"]),
                                         parse_qos(meta.get("offered_qos_profiles"), where),
                                         str(meta.get("type_description_hash", "")))
        custom = body.get("custom_data") or {}
        return BagMetadata(version, [str(p) for p in body.get("relative_file_paths") or []], topics,
                           int(body["message_count"]), {str(k): str(v) for k, v in custom.items()})
    except KeyError as exc:
        raise BagError(f"{path}: missing key {exc}") from None
    except (TypeError, ValueError, AttributeError) as exc:
        raise BagError(f"{path}: malformed ({exc})") from None


# -- a whole bag -----------------------------------------------------------------------------------------

class BagReader:
    """Open a bag directory or a single .mcap file.

    Args:
        path: the bag directory (with or without metadata.yaml) or an .mcap file.
        allow_unclosed: read an unclosed or damaged bag up to its damage
            instead of refusing it.

    Raises:
        BagError: no bag at ``path``; a campaign directory (use
            :func:`list_passes`); or, unless ``allow_unclosed``, a bag that was
            not closed or is damaged (the message says which file, where, and
            how much is readable).
    """

    def __init__(self, path: Path | str, *, allow_unclosed: bool = False) -> None:
        self.path = Path(path)
        self._scans: dict[Path, SplitScan] = {}
        self._decoders: dict[str, Callable[[bytes], Any]] = {}
        self.info = self._inspect()
        if not self.info.closed and not allow_unclosed:
            raise BagError(not_closed_message(self.info))

    # -- inspection ------------------------------------------------------------
    def _inspect(self) -> BagInfo:
        if self.path.is_file():
            return self._inspect_files([self.path], metadata=None, listed=None)
        if not self.path.is_dir():
            raise BagError(f"{self.path}: no such bag (neither a directory nor an .mcap file)")
        files = split_files(self.path)
        if not files:
            if passes.index_path(self.path).is_file():
                raise BagError(f"{self.path}: is a campaign directory (it has {passes.INDEX_FILE}), not a bag: "
                               f"open one of its passes (list_passes or 'hga-bag info {self.path}')")
            raise BagError(f"{self.path}: no {MCAP_SUFFIX} files: not a bag")
        metadata = load_metadata(self.path) if (self.path / METADATA_FILE).is_file() else None
        listed = None if metadata is None else [self.path / Path(p).name for p in metadata.relative_file_paths]
        return self._inspect_files(files, metadata, listed)

    def _split(self, path: Path) -> tuple[SplitInfo, dict[int, ChannelInfo]]:
        summary = split_summary(path)
        if summary is not None:
            return summary
        scan = self._scans[path] = scan_split(path)
        return scan.info(), scan.channels

    def _inspect_files(self, files: list[Path], metadata: BagMetadata | None,
                       listed: list[Path] | None) -> BagInfo:
        problems: list[str] = []
        splits: list[SplitInfo] = []
        topics: dict[str, TopicInfo] = {}
        for path in files:
            info, channels = self._split(path)
            splits.append(info)
            if info.damage:
                problems.append(info.damage)
            for channel in channels.values():
                self._merge_channel(topics, channel, problems)
            for topic, count in info.counts.items():
                if topic in topics:
                    topics[topic].message_count += count
        complete = True
        if self.path.is_dir():
            metadata_problems, complete = self._metadata_problems(metadata, listed, files, topics)
            problems[:0] = metadata_problems
        self._schema_problems(topics, problems)
        count = sum(s.message_count for s in splits)
        with_messages = [s for s in splits if s.message_count]
        closed = complete and all(s.intact for s in splits)
        return BagInfo(
            path=self.path, closed=closed, has_metadata=metadata is not None, topics=topics, splits=splits,
            message_count=count,
            start_ns=min((s.start_ns for s in with_messages), default=0),
            end_ns=max((s.end_ns for s in with_messages), default=0),
            custom_data=dict(metadata.custom_data) if metadata else {}, problems=problems)

    @staticmethod
    def _merge_channel(topics: dict[str, TopicInfo], channel: ChannelInfo, problems: list[str]) -> None:
        known = topics.get(channel.topic)
        if known is None:
            topics[channel.topic] = TopicInfo(channel.topic, channel.type_name, 0, channel.offered_qos,
                                              channel.type_hash, channel.schema_encoding, channel.schema_text)
        elif known.type_name != channel.type_name:
            problems.append(f"topic {channel.topic}: type {channel.type_name} in one split, "
                            f"{known.type_name} in another")

    def _metadata_problems(self, metadata: BagMetadata | None, listed: list[Path] | None, files: list[Path],
                           topics: dict[str, TopicInfo]) -> tuple[list[str], bool]:
        """Problems of metadata.yaml, and whether it describes every split (the bag was closed)."""
        if metadata is None or listed is None:
            return [f"no metadata.yaml in {self.path}: the recorder did not close this bag "
                    f"(it was stopped without closing, e.g. by SIGKILL, or is still recording)"], False
        found: list[str] = []
        missing = [p.name for p in listed if not p.is_file()]
        if missing:
            found.append(f"metadata.yaml lists split(s) that are missing: {', '.join(missing)}")
        extra = [p.name for p in files if p not in listed]
        if extra:
            found.append(f"split(s) not listed in metadata.yaml: {', '.join(extra)} (a recording "
                         f"after the last close was not closed)")
        for name, (type_name, count, _qos, type_hash) in metadata.topics.items():
            topic = topics.get(name)
            if topic is None:
                if count:
                    found.append(f"metadata.yaml: topic {name} has {count} messages but no split holds it")
                continue
            if topic.type_name != type_name:
                found.append(f"metadata.yaml: topic {name} is {type_name}, the split says {topic.type_name}")
            if type_hash and topic.type_hash and type_hash != topic.type_hash:
                found.append(f"metadata.yaml: topic {name} hash {type_hash} differs from the split's "
                             f"{topic.type_hash}")
            if not extra and not missing and count != topic.message_count:
                found.append(f"metadata.yaml: topic {name} says {count} messages, the splits hold "
                             f"{topic.message_count}")
        return found, not missing and not extra

    @staticmethod
    def _schema_problems(topics: dict[str, TopicInfo], problems: list[str]) -> None:
        for topic in topics.values():
            if not topic.type_name or not topic.schema_text:
                problems.append(f"topic {topic.name}: no schema in the bag (unknown type): it can be "
                                f"replayed as bytes but not decoded")
            elif topic.schema_encoding != SCHEMA_ENCODING:
                problems.append(f"topic {topic.name}: schema encoding {topic.schema_encoding!r} is not "
                                f"{SCHEMA_ENCODING!r}")

    # -- messages ------------------------------------------------------------------
    def messages(self, topics: Iterable[str] | None = None, start_ns: int | None = None,
                 stop_ns: int | None = None) -> Iterator[BagMessage]:
        """Every message (of ``topics``, in [start_ns, stop_ns)), in log-time order.

        Splits are merged by log time; messages with equal log times keep
        their order within a split.  Unclosed splits yield what is readable.
        """
        wanted = None if topics is None else set(topics)
        sources = [self._split_messages(s.path, wanted, start_ns, stop_ns) for s in self.info.splits]
        yield from heapq.merge(*sources, key=lambda m: m.log_time_ns)

    def _split_messages(self, path: Path, wanted: set[str] | None, start_ns: int | None,
                        stop_ns: int | None) -> Iterator[BagMessage]:
        def keep(topic: str, log_time: int) -> bool:
            return ((wanted is None or topic in wanted) and (start_ns is None or log_time >= start_ns)
                    and (stop_ns is None or log_time < stop_ns))

        if path in self._scans:
            selected = [m for m in self._scans[path].messages if keep(m.topic, m.log_time_ns)]
            yield from sorted(selected, key=lambda m: m.log_time_ns)
            return
        last_ns: int | None = None
        try:
            for topic, type_name, last_ns, publish_time, sequence, data in indexed_messages(
                    path, wanted, start_ns, stop_ns):
                yield BagMessage(topic, type_name, last_ns, publish_time, sequence, data)
            return
        except NoChunkIndex:
            pass  # no index to read it by: the library's reader below reads it linearly
        except (McapError, ValueError, struct.error, EOFError) as exc:
            after = "" if last_ns is None else f" after log time {last_ns} ns"
            raise BagError(f"{path}: damaged{after} ({type(exc).__name__}: {exc}); the messages before "
                           f"the damage were read; 'hga-bag recover' keeps them") from None
        with path.open("rb") as stream:
            reader = make_reader(stream, validate_crcs=True)
            records = reader.iter_messages(topics=None if wanted is None else sorted(wanted),
                                           starting_at=start_ns, ending_before=stop_ns, log_time_order=True)
            last_ns: int | None = None
            while True:
                try:
                    schema, channel, record = next(records)
                except StopIteration:
                    return
                except (McapError, ValueError, struct.error, EOFError) as exc:
                    after = "" if last_ns is None else f" after log time {last_ns} ns"
                    raise BagError(f"{path}: damaged{after} ({type(exc).__name__}: {exc}); the messages before "
                                   f"the damage were read; 'hga-bag recover' keeps them") from None
                last_ns = record.log_time
                yield BagMessage(channel.topic, schema.name if schema else "", record.log_time,
                                 record.publish_time, record.sequence, bytes(record.data))

    # -- decoding --------------------------------------------------------------------
    def decode(self, message: BagMessage) -> Any:
        """The message as a rosbags dataclass, decoded with the bag's own schema.

        Raises:
            BagError: unknown type (no schema in the bag), a schema that does
                not parse or contradicts the standard types, or CDR bytes that do
                not fit the schema; the message names the topic and log time.
        """
        decoder = self._decoders.get(message.topic)
        if decoder is None:
            decoder = self._decoders[message.topic] = self._make_decoder(message.topic)
        try:
            return decoder(message.data)
        except BagError:
            raise
        except Exception as exc:  # noqa: BLE001 - rosbags raises several kinds on bad CDR
            raise BagError(f"{self.path}: {message.topic} at log time {message.log_time_ns} ns: the CDR "
                           f"bytes do not fit the schema of {message.type_name} ({type(exc).__name__}: "
                           f"{exc})") from None

    def _make_decoder(self, topic_name: str) -> Callable[[bytes], Any]:
        topic = self.info.topics.get(topic_name)
        if topic is None or not topic.type_name or not topic.schema_text:
            raise BagError(f"{self.path}: topic {topic_name} has no schema in the bag (unknown type): "
                           f"cannot decode it")
        if topic.schema_encoding != SCHEMA_ENCODING:
            raise BagError(f"{self.path}: topic {topic_name}: schema encoding {topic.schema_encoding!r} "
                           f"is not {SCHEMA_ENCODING!r}")
        store = store_for_schema(topic.type_name, topic.schema_text, f"{self.path}: topic {topic_name}")
        type_name = topic.type_name
        return lambda data: store.deserialize_cdr(data, type_name)

    def check(self) -> list[str]:
        """Read and decode every message; return every problem found (empty: whole).

        Also compares each topic's stored type hash with the hash of its
        stored schema (a mismatch means the schema does not describe the type
        the publisher used) and the per-topic counts with the summaries.
        """
        problems = list(self.info.problems)
        decoded: dict[str, int] = {}
        failed: set[str] = set()
        for topic in self.info.topics.values():
            problems.extend(_hash_problems(self.path, topic))
        try:
            for message in self.messages():
                if message.topic in failed:
                    continue
                try:
                    self.decode(message)
                except BagError as exc:
                    problems.append(str(exc))
                    failed.add(message.topic)
                    continue
                decoded[message.topic] = decoded.get(message.topic, 0) + 1
        except BagError as exc:
            problems.append(str(exc))
        except (McapError, ValueError, OSError) as exc:
            problems.append(f"{self.path}: reading failed part-way ({type(exc).__name__}: {exc})")
        for name, topic in self.info.topics.items():
            if name not in failed and decoded.get(name, 0) != topic.message_count:
                problems.append(f"topic {name}: {decoded.get(name, 0)} messages decoded, the summary "
                                f"says {topic.message_count}")
        return problems


def _hash_problems(path: Path, topic: TopicInfo) -> list[str]:
    if not topic.type_hash or not topic.schema_text or topic.schema_encoding != SCHEMA_ENCODING:
        return []
    try:
        store = store_for_schema(topic.type_name, topic.schema_text, f"{path}: topic {topic.name}")
        computed = store.hash_rihs01(topic.type_name)
    except BagError as exc:
        return [str(exc)]
    if computed != topic.type_hash:
        return [f"{path}: topic {topic.name}: wrong schema: the stored schema of {topic.type_name} hashes to "
                f"{computed}, the publisher's type hash is {topic.type_hash}"]
    return []


def not_closed_message(info: BagInfo) -> str:
    """The error for an unclosed or damaged bag: which file, where, how much is readable."""
    readable = sum(s.message_count for s in info.splits)
    details = "; ".join(info.problems) or "a split has no footer"
    return (f"bag {info.path} was not closed or is damaged: {details}. {readable} messages are readable "
            f"before the damage; read them with allow_unclosed=True, or write a closed copy with "
            f"'hga-bag recover {info.path} OUT'")


def store_for_schema(type_name: str, schema_text: str, where: str) -> Typestore:
    """A typestore that decodes ``type_name`` exactly as the schema text defines it.

    The graph's store is used when the schema equals its definition; else a
    fresh Kilted store with the schema's types registered.

    Raises:
        BagError: if the schema does not parse, or redefines a standard type
            differently ("wrong schema").
    """
    graph = graph_typestore()
    try:
        if graph.generate_msgdef(type_name, ros_version=2)[0] == schema_text:
            return graph
    except Exception:  # noqa: BLE001 - not a graph type: build from the schema
        pass
    store = get_typestore(Stores.ROS2_KILTED)
    try:
        store.register(types_from_schema(type_name, schema_text))
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - rosbags raises TypesysError and parser errors
        raise BagError(f"{where}: wrong schema for {type_name}: {exc}") from None
    return store


def types_from_schema(type_name: str, schema_text: str) -> dict[str, Any]:
    """The types of a ros2msg schema (the main type, then ``MSG: pkg/Name`` sections), by rosbags.

    Raises:
        BagError: if the schema does not parse (the type named, and the parser's reason).
    """
    try:
        return dict(get_types_from_msg(schema_text, type_name))
    except Exception as exc:  # noqa: BLE001 - the parser raises its own error kinds
        raise BagError(f"schema of {type_name}: cannot parse it ({exc})") from None


# -- campaigns -------------------------------------------------------------------------------------------

def is_campaign_dir(path: Path) -> bool:
    return passes.index_path(Path(path)).is_file()


def list_passes(campaign_dir: Path | str, *, passes_only: bool = False) -> list[passes.SegmentEntry]:
    """The segments of a campaign from its index, in recording order.

    Raises:
        BagError: if the directory has no index or it is malformed.
    """
    index = passes.load_index(Path(campaign_dir))
    return index.passes() if passes_only else list(index.segments)


def segment_dir(campaign_dir: Path | str, entry: passes.SegmentEntry) -> Path:
    """The bag directory of one index entry."""
    return Path(campaign_dir) / entry.name


def read_all(path: Path | str, *, allow_unclosed: bool = False) -> list[BagMessage]:
    """Every message of a bag, in log-time order (small bags and tests)."""
    return list(BagReader(path, allow_unclosed=allow_unclosed).messages())

