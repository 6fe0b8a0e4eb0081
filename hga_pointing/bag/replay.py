"""When each recorded message is published again: the replay timing schedule.

A message logged at bag time ``t`` (ns) is due ``compressed(t - t0) / rate``
seconds of wall time after the replay starts, where ``t0`` is the bag's
start plus ``start_offset_s`` and ``compressed`` shortens every gap between
consecutive messages longer than ``max_gap_s`` to ``max_gap_s`` (the mission
clock jumps over the cruise; replay should not wait for weeks).  Relative
timing inside a pass is therefore reproduced exactly, divided by ``rate``.

Selection: ``include``/``exclude`` are shell-style globs on topic names
(``/truth/*``); an empty include keeps every topic.  With ``publish_clock``
the replay publishes ``/clock`` from bag time itself, so the bag's own
``/clock`` is left out.  ``loop`` starts again after the last message; the
due times keep increasing across loops (bag time starts again).
:class:`ReadAhead` reads the first messages before the replay starts, so that
an as-fast-as-possible replay publishes instead of reading.  Pure Python.
"""

from __future__ import annotations

import fnmatch
import itertools
import math
import re
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Generic, NamedTuple, TypeVar

from hga_pointing import topics
from hga_pointing.errors import BagError

T = TypeVar("T")
NS_PER_S = 1_000_000_000
CLOCK_TOPIC = topics.CLOCK.name
DEFAULT_MAX_GAP_S = 10.0
"""Bag-time gaps longer than this are shortened to it (graph rates are >= 0.1 Hz sim)."""


def parse_topic_list(text: str) -> tuple[str, ...]:
    """Topic names or globs from a comma- or space-separated parameter string."""
    return tuple(item for item in re.split(r"[,\s]+", text.strip()) if item)


@dataclass(frozen=True)
class ReplayOptions:
    """What to replay and how fast.

    Attributes:
        rate: playback speed factor (2.0: twice as fast as recorded).
        start_offset_s: skip the first seconds of bag time.
        stop_offset_s: stop at this bag time after the bag start (0: the end).
        include: topic globs to replay (empty: all).
        exclude: topic globs never to replay.
        loop: start again after the last message.
        max_gap_s: bag-time gaps longer than this are shortened to it (0: keep all gaps).
        publish_clock: publish /clock from bag time (the bag's /clock is skipped).
    """

    rate: float = 1.0
    start_offset_s: float = 0.0
    stop_offset_s: float = 0.0
    include: tuple[str, ...] = ()
    exclude: tuple[str, ...] = ()
    loop: bool = False
    max_gap_s: float = DEFAULT_MAX_GAP_S
    publish_clock: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate) and self.rate > 0.0):
            raise BagError(f"replay: rate must be a finite number > 0, got {self.rate}")
        for name in ("start_offset_s", "stop_offset_s", "max_gap_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise BagError(f"replay: {name} must be finite and >= 0, got {value}")
        if self.stop_offset_s and self.stop_offset_s <= self.start_offset_s:
            raise BagError(f"replay: stop_offset_s {self.stop_offset_s} must be > start_offset_s "
                           f"{self.start_offset_s} (or 0 for the end of the bag)")

    def selects(self, topic: str) -> bool:
        """Whether a topic is replayed."""
        if self.publish_clock and topic == CLOCK_TOPIC:
            return False
        if self.include and not any(fnmatch.fnmatchcase(topic, glob) for glob in self.include):
            return False
        return not any(fnmatch.fnmatchcase(topic, glob) for glob in self.exclude)

    def window_ns(self, bag_start_ns: int) -> tuple[int, int | None]:
        """Bag-time window [start, stop] replayed (stop None: to the end)."""
        start = bag_start_ns + round(self.start_offset_s * NS_PER_S)
        stop = bag_start_ns + round(self.stop_offset_s * NS_PER_S) if self.stop_offset_s else None
        return start, stop


class Scheduled(NamedTuple, Generic[T]):
    """One message with its due time (a named tuple: one is made per message replayed).

    Attributes:
        due_s: wall seconds after the replay started.
        bag_time_ns: its log time in the bag.
        loop_index: 0 for the first pass through the bag.
        item: the message.
    """

    due_s: float
    bag_time_ns: int
    loop_index: int
    item: T


def compressed_delta_ns(delta_ns: int, max_gap_s: float) -> int:
    """A bag-time step after gap shortening (negative steps count as 0)."""
    if delta_ns <= 0:
        return 0
    if max_gap_s > 0.0:
        return min(delta_ns, round(max_gap_s * NS_PER_S))
    return delta_ns


def schedule(source: Callable[[], Iterable[T]], time_of: Callable[[T], int], options: ReplayOptions,
             bag_start_ns: int) -> Iterator[Scheduled[T]]:
    """Due times of every message to replay, in order (lazily; endless with ``loop``).

    Args:
        source: returns the bag's messages in log-time order, again for each loop.
        time_of: a message's log time, ns.
        options: selection and timing (:class:`ReplayOptions`); topic
            selection is the caller's (the source should only yield selected topics).
        bag_start_ns: the bag's start (offsets are from here).
    """
    window_start, window_stop = options.window_ns(bag_start_ns)
    # compressed_delta_ns, inlined: this loop runs once per message replayed (test_replay_schedule
    # checks the due times against compressed_delta_ns itself).
    max_gap_ns = round(options.max_gap_s * NS_PER_S) if options.max_gap_s > 0.0 else None
    rate = options.rate
    loop_start_s = 0.0
    loop_index = 0
    while True:
        elapsed_ns = 0
        previous_ns = window_start
        emitted = False
        for item in source():
            bag_time = time_of(item)
            if bag_time < window_start:
                continue
            if window_stop is not None and bag_time > window_stop:
                break
            if bag_time > previous_ns:
                step_ns = bag_time - previous_ns
                elapsed_ns += step_ns if max_gap_ns is None or step_ns < max_gap_ns else max_gap_ns
                previous_ns = bag_time
            emitted = True
            yield Scheduled(loop_start_s + elapsed_ns / NS_PER_S / rate, bag_time, loop_index, item)
        if not (options.loop and emitted):
            return
        loop_start_s += elapsed_ns / NS_PER_S / rate
        loop_index += 1


def clock_between(previous: Scheduled[T] | None, upcoming: Scheduled[T], wall_s: float, rate: float) -> int:
    """Bag time to publish on /clock at wall offset ``wall_s`` while waiting for ``upcoming``.

    Sim time advances at ``rate`` from the previous message's bag time and
    never passes the upcoming one's (a shortened gap jumps, as the live
    mission clock did).
    """
    if previous is None or previous.loop_index != upcoming.loop_index:
        return upcoming.bag_time_ns if wall_s >= upcoming.due_s else max(0, upcoming.bag_time_ns - round(
            max(0.0, upcoming.due_s - wall_s) * rate * NS_PER_S))
    if wall_s >= upcoming.due_s:
        return upcoming.bag_time_ns
    advanced = previous.bag_time_ns + round(max(0.0, wall_s - previous.due_s) * rate * NS_PER_S)
    return min(advanced, upcoming.bag_time_ns)


class ReadAhead(Generic[T]):
    """A message source whose first ``limit`` messages are read at construction.

    Calling it gives the messages in order, as ``source()`` would: the ones
    read ahead, then the rest read on demand.  A source that fits is kept
    whole and not read again by later calls (the loops of a looping replay);
    one that does not is read afresh by them.  If the source fails while
    read ahead (a damaged bag: :class:`~hga_pointing.errors.BagError`), the
    messages before the failure still come first and the failure is raised
    after them, where the plain source raises it.
    """

    def __init__(self, source: Callable[[], Iterable[T]], limit: int) -> None:
        self._source = source
        self._first = True
        self.failure: BagError | None = None
        """The source's failure while read ahead, raised after the messages before it."""
        self.messages: list[T] = []
        """The messages read ahead."""
        rest = iter(source())
        try:
            # One more than the limit tells whether the source ends inside it.
            self.messages.extend(itertools.islice(rest, limit + 1 if limit > 0 else 0))
        except BagError as exc:
            self.failure = exc
        self.whole = self.failure is not None or (0 < limit and len(self.messages) <= limit)
        """True when the whole source was read ahead (up to its failure, if any)."""
        self._rest: Iterator[T] | None = None if self.whole else rest

    def __call__(self) -> Iterator[T]:
        if self._first:
            self._first = False
            return self._first_pass()
        if self.whole and self.failure is None:
            return iter(self.messages)
        return iter(self._source())

    def _first_pass(self) -> Iterator[T]:
        yield from self.messages
        if self.failure is not None:
            raise self.failure
        if self._rest is not None:
            self.messages = []  # not kept: a later call reads the source afresh
            yield from self._rest
