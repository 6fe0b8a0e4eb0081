"""A recorded bag as Foxglove channels and messages, and the clock of its playback.

The bridge serves a bag instead of live topics when its ``bag`` parameter is
set.  Three layouts are read:

- a campaign directory (``hga-campaign``'s recorder: an index and one bag per
  pass or cruise segment), its segments in recording order, as one bag;
- an MCAP bag: a rosbag2 directory (``metadata.yaml`` and its splits), a
  directory of ``.mcap`` files without ``metadata.yaml`` (a recording that did
  not close), or one ``.mcap`` file, through
  :class:`hga_pointing.bag.reader.BagReader`, the reader ``hga-bag`` and the
  reduction use: splits merged in log-time order, and an unclosed or torn
  split read up to its damage;
- a rosbag2 directory in SQLite3 storage (``storage_identifier: sqlite3``,
  which our reader does not read), through the rosbags reader.

:class:`PlaybackClock` is where playback stands and when each message is
due, under the Foxglove app's playback controls (play, pause, seek, speed).

Each topic keeps the schema stored in the bag (``ros2msg`` text) when there
is one; otherwise the graph's own definition
(:func:`hga_pointing.monitoring.channels.graph_schema`).  Payloads are the
recorded CDR bytes, unchanged, with the recorded log time.  Pure Python.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from hga_pointing.bag import reader as bag_format
from hga_pointing.bag.format import METADATA_FILE, METADATA_ROOT_KEY
from hga_pointing.bag.yaml_text import load_yaml
from hga_pointing.errors import BagError
from hga_pointing.monitoring.channels import SCHEMA_ENCODING, TopicFilter, graph_schema

SQLITE3_STORAGE = "sqlite3"
"""The rosbag2 storage identifier of a bag read through rosbags."""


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
        self._segments: list[BagSource] = []
        if not self.path.exists():
            raise BagError(f"bag: {self.path} does not exist")
        if self.path.is_dir() and bag_format.is_campaign_dir(self.path):
            self._campaign_channels()
            return
        self._sqlite3 = self.path.is_dir() and _storage_identifier(self.path) == SQLITE3_STORAGE
        stored = self._sqlite3_channels() if self._sqlite3 else self._mcap_channels()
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

    # -- campaign directory -----------------------------------------------------
    def _campaign_channels(self) -> None:
        for entry in bag_format.list_passes(self.path):
            directory = bag_format.segment_dir(self.path, entry)
            if not directory.is_dir():
                continue
            segment = BagSource(directory, self.topic_filter, self.schema_lookup)
            self._segments.append(segment)
            self.skipped.update({t: r for t, r in segment.skipped.items() if t not in self.channels})
            for topic, channel in segment.channels.items():
                known = self.channels.setdefault(topic, channel)
                if known.type_name != channel.type_name:
                    raise BagError(f"bag: {self.path}: {topic} is {known.type_name} in one segment and "
                                   f"{channel.type_name} in {directory.name}")
        if not self._segments:
            raise BagError(f"bag: campaign {self.path} has no segment bags")

    # -- SQLite3 rosbag2 directory: rosbags -----------------------------------------
    def _sqlite3_channels(self) -> dict[str, tuple[str, str]]:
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

    def _sqlite3_messages(self, start_ns: int | None) -> Iterator[BagMessage]:
        from rosbags.rosbag2 import Reader

        with Reader(self.path) as reader:
            wanted = [c for c in reader.connections if c.topic in self.channels]
            if not wanted:  # rosbags reads an empty selection as "every connection"
                return
            for connection, log_time_ns, payload in reader.messages(connections=wanted, start=start_ns):
                yield BagMessage(connection.topic, int(log_time_ns), bytes(payload))

    # -- MCAP: the bag reader ----------------------------------------------------------
    def _reader(self) -> bag_format.BagReader:
        if self.path.is_dir() and not (self.path / METADATA_FILE).is_file() \
                and not bag_format.split_files(self.path):
            raise BagError(f"bag: {self.path} has neither {METADATA_FILE} nor .mcap files")
        try:
            return bag_format.BagReader(self.path, allow_unclosed=True)
        except BagError as exc:
            raise BagError(f"bag: cannot read {self.path}: {exc}") from None

    def _mcap_channels(self) -> dict[str, tuple[str, str]]:
        self._bag = self._reader()
        return {name: (topic.type_name, topic.schema_text if topic.schema_encoding == SCHEMA_ENCODING else "")
                for name, topic in self._bag.info.topics.items() if topic.type_name}

    def _mcap_messages(self, start_ns: int | None) -> Iterator[BagMessage]:
        if not self.channels:
            return
        for message in self._bag.messages(topics=self.channels, start_ns=start_ns):
            yield BagMessage(message.topic, message.log_time_ns, message.data)

    def messages(self, start_ns: int | None = None) -> Iterator[BagMessage]:
        """Every served message logged at ``start_ns`` or later, in recorded order.

        Log-time order for a rosbag2 directory; a campaign's segments one
        after the other, in the order they were recorded.
        """
        if self._segments:
            return (m for segment in self._segments for m in segment.messages(start_ns))
        return self._sqlite3_messages(start_ns) if self._sqlite3 else self._mcap_messages(start_ns)

    def time_range_ns(self) -> tuple[int, int]:
        """Log times of the first and the last served message ((0, 0) for none)."""
        if self._segments:
            ranges = [r for r in (segment.time_range_ns() for segment in self._segments) if r != (0, 0)]
            return (min(r[0] for r in ranges), max(r[1] for r in ranges)) if ranges else (0, 0)
        first = last = None
        for message in self.messages():
            first = message.log_time_ns if first is None else min(first, message.log_time_ns)
            last = message.log_time_ns if last is None else max(last, message.log_time_ns)
        return (first, last) if first is not None and last is not None else (0, 0)


def _storage_identifier(directory: Path) -> str:
    """The ``storage_identifier`` of a rosbag2 directory's metadata.yaml ("" without a readable one)."""
    try:
        document = load_yaml((directory / METADATA_FILE).read_text(encoding="utf-8"))
        return str(document[METADATA_ROOT_KEY]["storage_identifier"])
    except Exception:  # noqa: BLE001 - no metadata or not rosbag2's: the MCAP reader says what is wrong
        return ""


@dataclass
class PlaybackClock:
    """Where playback of a recording stands, and when (wall time) each message is due.

    While playing, recorded log time advances ``speed`` times faster than
    wall time from the last play, seek or speed change: a message logged
    ``d`` ns after the position then is due ``d / speed`` ns after that wall
    time.  Paused, nothing is due.  Seeks are clamped to the recording.

    Args:
        start_ns, end_ns: log times of the first and the last message.
        speed: playback speed, recorded seconds per wall second (> 0).

    Raises:
        ValueError: for a speed that is not positive or an empty range.
    """

    start_ns: int
    end_ns: int
    speed: float = 1.0
    playing: bool = False
    ended: bool = False
    _origin: tuple[int, float] | None = field(default=None, init=False)
    _position_ns: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        _check_speed(self.speed)
        if self.end_ns < self.start_ns:
            raise ValueError(f"playback range ends ({self.end_ns} ns) before it starts ({self.start_ns} ns)")
        self._position_ns = self.start_ns

    def position_ns(self, wall_now_s: float) -> int:
        """The playback time now: the recording's clock, as the app shows it."""
        if not self.playing or self._origin is None:
            return self._position_ns
        log_ns, wall_s = self._origin
        return min(self.end_ns, log_ns + int(round((wall_now_s - wall_s) * self.speed * 1e9)))

    def play(self, wall_now_s: float) -> None:
        if not self.playing:
            self._position_ns = self.position_ns(wall_now_s)
            self.playing = True
            self._origin = (self._position_ns, wall_now_s)

    def pause(self, wall_now_s: float) -> None:
        self._position_ns = self.position_ns(wall_now_s)
        self.playing = False
        self._origin = None

    def set_speed(self, speed: float, wall_now_s: float) -> None:
        _check_speed(speed)
        self._position_ns = self.position_ns(wall_now_s)
        self.speed = float(speed)
        if self.playing:
            self._origin = (self._position_ns, wall_now_s)

    def seek(self, time_ns: int, wall_now_s: float) -> int:
        """Move to ``time_ns`` (clamped to the recording); return where playback now stands."""
        self._position_ns = max(self.start_ns, min(self.end_ns, int(time_ns)))
        self.ended = False
        if self.playing:
            self._origin = (self._position_ns, wall_now_s)
        return self._position_ns

    def due_s(self, log_time_ns: int) -> float | None:
        """Wall time at which the message logged at ``log_time_ns`` is due (None while paused)."""
        if not self.playing or self._origin is None:
            return None
        origin_ns, wall_s = self._origin
        return wall_s + max(0, log_time_ns - origin_ns) * 1e-9 / self.speed

    def sent(self, log_time_ns: int) -> None:
        """A message was sent: playback stands at least at its log time."""
        self._position_ns = max(self._position_ns, log_time_ns)

    def end(self) -> None:
        """The last message was sent: playback stops at the end of the recording."""
        self._position_ns = self.end_ns
        self.playing = False
        self.ended = True
        self._origin = None


def _check_speed(speed: float) -> None:
    if not speed > 0:
        raise ValueError(f"rate: playback speed must be > 0, got {speed}")
