"""Recording a campaign: one bag per pass or cruise segment, and the campaign index.

:class:`CampaignRecorder` puts each message in the bag of its segment
(:mod:`hga_pointing.bag.passes` chooses it), keeps ``index.yaml`` current,
counts drops and repeats the latched topics at each new bag; a restarted
recorder first closes the bags a killed one left open
(:func:`hga_pointing.bag.recovery.finish_bag`).  Log time is sim time
(default) or wall time.  Pure Python (no rclpy).

Design notes: docs/design.md, "bag/writer.py, bag/recovery.py, bag/recorder.py: crash-safe bags".
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from hga_pointing.bag import cdr, passes, reader
from hga_pointing.bag import format as fmt
from hga_pointing.bag.metadata import CUSTOM_LOG_TIME_BASE, CUSTOM_REPEATED
from hga_pointing.bag.recovery import finish_bag
from hga_pointing.bag.split_file import DEFAULT_CHUNK_SIZE_BYTES, TopicSpec
from hga_pointing.bag.writer import DEFAULT_FLUSH_PERIOD_S, BagWriter, flush_loss_bound_s
from hga_pointing.errors import BagError

LOG_TIME_BASES = ("sim", "wall")

NOT_REPEATED = frozenset({passes.STATUS_TOPIC, "/rosout"})
"""Latched topics not repeated at a segment's start: the status that moves the
recording comes next (newer), and a log line is not state."""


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
               publisher_gid: bytes | None = None, publication_sequence: int | None = None,
               waited_s: float = 0.0) -> None:
        """Write one received message to the bag of its segment.

        Args:
            topic: an added topic.
            data: CDR bytes as received.
            log_time_ns: receive time on the chosen time base.
            publish_time_ns: the publisher's source timestamp (default: log time).
            publisher_gid, publication_sequence: from the rmw message info,
                for drop counting per publisher.
            waited_s: wall time since it was received (:meth:`BagWriter.write`).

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
        self.bag.write(topic, log_time_ns, data, publish_time_ns, waited_s)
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
