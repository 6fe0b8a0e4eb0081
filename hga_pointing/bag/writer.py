"""Writing a rosbag2 bag (metadata.yaml v9 + MCAP) that survives SIGKILL.

:class:`BagWriter` writes one bag: ``metadata.yaml`` (rosbag2 v9, written only when the bag is closed)
and MCAP splits ``<bag>_<n>.mcap`` (:mod:`hga_pointing.bag.split_file`), as ``ros2 bag info/play`` and
rosbags expect.  The flush bound: **a SIGKILL loses at most the messages received in the last 1.25 x
flush_period_s** (:func:`flush_loss_bound_s`; 0.625 s at the default 0.5 s; only a power loss needs
``fsync=True``), and a writer that opens an unclosed bag repairs its torn splits
(:mod:`hga_pointing.bag.recovery`) and continues.  Pure Python (no rclpy).

Design notes: docs/design.md, "bag/writer.py, bag/recovery.py, bag/recorder.py: crash-safe bags".
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from pathlib import Path

from hga_pointing.bag import format as fmt
from hga_pointing.bag import reader
from hga_pointing.bag.metadata import CUSTOM_REPAIRED, SplitFacts, bag_document, write_metadata
from hga_pointing.bag.recovery import repair_split
from hga_pointing.bag.split_file import COMPRESSIONS, DEFAULT_CHUNK_SIZE_BYTES, TopicSpec, _SplitFile
from hga_pointing.errors import BagError

DEFAULT_FLUSH_PERIOD_S = 0.5
"""A SIGKILL loses at most 1.25 x this much wall time of received messages."""
FLUSH_CHECKS_PER_PERIOD = 4
"""The recorder's timer checks the flush policy this often per flush period."""


def flush_loss_bound_s(flush_period_s: float) -> float:
    """The most wall time of received messages a SIGKILL can lose (see module docstring)."""
    return flush_period_s * (1.0 + 1.0 / FLUSH_CHECKS_PER_PERIOD)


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

    def write(self, topic: str, log_time_ns: int, data: bytes, publish_time_ns: int | None = None,
              waited_s: float = 0.0) -> None:
        """Append one message (CDR bytes as received).

        ``waited_s``: how long ago the message was received (it waited in its subscription's
        queue before it was handed over); its age for the flush counts from then, so the flush
        bound holds from its receipt.

        Raises:
            BagError: unknown topic, or the bag is not open.
        """
        self._require_open()
        if topic not in self._specs:
            raise BagError(f"{self.path}: topic {topic} was not added before writing")
        assert self._split is not None
        self._split.write(topic, log_time_ns, data, log_time_ns if publish_time_ns is None else publish_time_ns)
        received_s = self._clock() - max(0.0, waited_s)
        if self._unflushed == 0 or received_s < self._oldest_unflushed_s:
            self._oldest_unflushed_s = received_s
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
