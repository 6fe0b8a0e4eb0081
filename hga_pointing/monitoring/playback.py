"""A recorded bag as Foxglove channels and messages, and the pacing of its playback.

The bridge serves a bag instead of live topics when its ``bag`` parameter is
set.  Two layouts are read:

- a rosbag2 directory (``metadata.yaml`` plus storage files, MCAP or
  SQLite3), through the rosbags reader, in log-time order;
- an ``.mcap`` file, or a directory of ``.mcap`` files without
  ``metadata.yaml`` (a recording that did not close), record by record with
  the ``mcap`` stream reader, which keeps every complete chunk and stops at
  a torn end.

Each topic keeps the schema stored in the bag (``ros2msg`` text) when there
is one; otherwise the graph's own definition
(:func:`hga_pointing.monitoring.channels.graph_schema`).  Payloads are the
recorded CDR bytes, unchanged, with the recorded log time.  Pure Python.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from hga_pointing.errors import BagError
from hga_pointing.monitoring.channels import SCHEMA_ENCODING, TopicFilter, graph_schema

METADATA_FILE = "metadata.yaml"


@dataclass(frozen=True)
class BagChannel:
    """One topic of a bag, as the bridge advertises it."""

    topic: str
    type_name: str
    schema_text: str


@dataclass(frozen=True)
class BagMessage:
    """One recorded message: topic, log time (ns) and CDR payload."""

    topic: str
    log_time_ns: int
    payload: bytes


@dataclass
class BagSource:
    """The channels and messages of a recorded bag, filtered by topic.

    Args:
        path: a rosbag2 directory, an ``.mcap`` file, or a directory of them.
        topic_filter: allow/deny lists (the bridge's parameters).
        schema_lookup: fallback schema for a topic stored without one.

    Raises:
        BagError: when ``path`` is missing or is not a bag.
    """

    path: Path
    topic_filter: TopicFilter = field(default_factory=TopicFilter)
    schema_lookup: Callable[[str], str] = graph_schema
    channels: dict[str, BagChannel] = field(init=False, default_factory=dict)
    skipped: dict[str, str] = field(init=False, default_factory=dict)
    """Topics of the bag not served, with the reason."""

    def __post_init__(self) -> None:
        self.path = Path(self.path)
        if not self.path.exists():
            raise BagError(f"bag: {self.path} does not exist")
        if (self.path / METADATA_FILE).is_file():
            self._rosbag2 = True
            stored = self._rosbag2_channels()
        else:
            self._rosbag2 = False
            if not self._mcap_files():
                raise BagError(f"bag: {self.path} has neither {METADATA_FILE} nor .mcap files")
            stored = self._mcap_channels()
        for topic, (type_name, schema_text) in sorted(stored.items()):
            refusal = self.topic_filter.refusal(topic)
            if refusal is not None:
                self.skipped[topic] = refusal
                continue
            if not schema_text:
                try:
                    schema_text = self.schema_lookup(type_name)
                except BagError as exc:
                    self.skipped[topic] = f"no schema for {type_name}: {exc}"
                    continue
            self.channels[topic] = BagChannel(topic, type_name, schema_text)

    # -- rosbag2 directory ------------------------------------------------------
    def _rosbag2_channels(self) -> dict[str, tuple[str, str]]:
        from rosbags.interfaces import MessageDefinitionFormat
        from rosbags.rosbag2 import Reader

        stored: dict[str, tuple[str, str]] = {}
        try:
            with Reader(self.path) as reader:
                for connection in reader.connections:
                    msgdef = connection.msgdef
                    text = msgdef.data if msgdef.format is MessageDefinitionFormat.MSG else ""
                    stored[connection.topic] = (connection.msgtype, text)
        except Exception as exc:  # noqa: BLE001 - any reader failure means "not a readable bag"
            raise BagError(f"bag: cannot read {self.path}: {exc}") from exc
        return stored

    def _rosbag2_messages(self) -> Iterator[BagMessage]:
        from rosbags.rosbag2 import Reader

        with Reader(self.path) as reader:
            wanted = [c for c in reader.connections if c.topic in self.channels]
            if not wanted:  # rosbags reads an empty selection as "every connection"
                return
            for connection, log_time_ns, payload in reader.messages(connections=wanted):
                yield BagMessage(connection.topic, int(log_time_ns), bytes(payload))

    # -- bare MCAP ----------------------------------------------------------------
    def _mcap_files(self) -> list[Path]:
        if self.path.is_file():
            return [self.path] if self.path.suffix == ".mcap" else []
        return sorted(self.path.glob("*.mcap"))

    def _mcap_records(self) -> Iterator[object]:
        from mcap.exceptions import McapError
        from mcap.stream_reader import StreamReader

        for file_path in self._mcap_files():
            with file_path.open("rb") as stream:
                try:
                    yield from StreamReader(stream).records
                except (McapError, EOFError, ValueError, struct.error):
                    continue  # torn end of a recording that did not close: keep what came before

    def _mcap_channels(self) -> dict[str, tuple[str, str]]:
        from mcap.records import Channel, Schema

        schemas: dict[int, Schema] = {}
        stored: dict[str, tuple[str, str]] = {}
        for record in self._mcap_records():
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel) and record.topic not in stored:
                schema = schemas.get(record.schema_id)
                if schema is None:
                    continue
                text = schema.data.decode("utf-8") if schema.encoding == SCHEMA_ENCODING else ""
                stored[record.topic] = (schema.name, text)
        return stored

    def _mcap_messages(self) -> Iterator[BagMessage]:
        from mcap.records import Channel, Message

        topics: dict[int, str] = {}
        for record in self._mcap_records():
            if isinstance(record, Channel):
                topics[record.id] = record.topic
            elif isinstance(record, Message):
                topic = topics.get(record.channel_id)
                if topic in self.channels:
                    yield BagMessage(topic, int(record.log_time), bytes(record.data))

    def messages(self) -> Iterator[BagMessage]:
        """Every served message, in recorded order (log-time order for rosbag2)."""
        return self._rosbag2_messages() if self._rosbag2 else self._mcap_messages()


@dataclass
class PlaybackPacer:
    """When (wall time) to send each recorded message.

    Recorded log time advances ``rate`` times faster than wall time from the
    first message on: a message recorded ``d`` ns after the first is due
    ``d / rate`` ns after playback started.

    Args:
        rate: playback speed, recorded seconds per wall second (> 0).

    Raises:
        ValueError: for a rate that is not positive.
    """

    rate: float = 1.0
    _origin: tuple[int, float] | None = field(default=None, init=False)

    def __post_init__(self) -> None:
        if not self.rate > 0:
            raise ValueError(f"rate: playback rate must be > 0, got {self.rate}")

    def due_s(self, log_time_ns: int, wall_now_s: float) -> float:
        """Wall time at which the message logged at ``log_time_ns`` is due.

        The first call fixes the origin: that message is due at once.
        """
        if self._origin is None:
            self._origin = (log_time_ns, wall_now_s)
        first_log_ns, start_wall_s = self._origin
        return start_wall_s + (log_time_ns - first_log_ns) * 1e-9 / self.rate

    def restart(self) -> None:
        """Forget the origin (for looping)."""
        self._origin = None
