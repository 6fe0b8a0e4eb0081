"""Just enough CDR to count drops without decoding whole messages.

Every rate message of the graph (hga_msgs) begins with ``std_msgs/Header``
then ``uint64 sequence`` (incremented by one per message by its
publisher).  The recorder reads the stamp and the sequence straight from
the serialized bytes it writes to the bag, and counts gaps per topic.  It
also counts gaps in the DDS publication sequence numbers (per publisher),
which every topic has, including those without a ``sequence`` field.

Serialized ROS 2 messages start with a 4-byte encapsulation header; plain
CDR (XCDR1, what rmw_fastrtps sends) aligns 8-byte primitives to 8, plain
XCDR2 to 4.  Both byte orders are read.  Pure Python.
"""

from __future__ import annotations

import functools
import struct
from dataclasses import dataclass, field

from hga_pointing.bag.typestore import graph_typestore
from hga_pointing.errors import BagError

HEADER_TYPE = "std_msgs/msg/Header"

# encapsulation id -> (little endian, max alignment)
_ENCAPSULATIONS: dict[int, tuple[bool, int]] = {
    0x0000: (False, 8),  # CDR_BE (XCDR1)
    0x0001: (True, 8),   # CDR_LE (XCDR1)
    0x0006: (False, 4),  # CDR2_BE (plain XCDR2)
    0x0007: (True, 4),   # CDR2_LE (plain XCDR2)
    0x0008: (False, 4),  # D_CDR2_BE (final types carry no delimiter)
    0x0009: (True, 4),   # D_CDR2_LE
}
_ENCAPSULATION_BYTES = 4


class _Cursor:
    """Reads primitives from a CDR payload with the encapsulation's alignment rules."""

    def __init__(self, data: bytes | memoryview, what: str) -> None:
        if len(data) < _ENCAPSULATION_BYTES:
            raise BagError(f"{what}: {len(data)} bytes is shorter than the CDR encapsulation header")
        kind = (data[0] << 8) | data[1]
        if kind not in _ENCAPSULATIONS:
            raise BagError(f"{what}: unsupported CDR encapsulation 0x{kind:04x}")
        little, self._max_align = _ENCAPSULATIONS[kind]
        self._prefix = "<" if little else ">"
        self._data = memoryview(data)[_ENCAPSULATION_BYTES:]
        self._pos = 0
        self._what = what

    def _read(self, fmt: str, size: int) -> int:
        align = min(size, self._max_align)
        self._pos += (-self._pos) % align
        end = self._pos + size
        if end > len(self._data):
            raise BagError(f"{self._what}: truncated CDR (needs {end} payload bytes, has {len(self._data)})")
        (value,) = struct.unpack_from(self._prefix + fmt, self._data, self._pos)
        self._pos = end
        return int(value)

    def int32(self) -> int:
        return self._read("i", 4)

    def uint32(self) -> int:
        return self._read("I", 4)

    def uint64(self) -> int:
        return self._read("Q", 8)

    def uint8(self) -> int:
        return self._read("B", 1)

    def string(self) -> str:
        length = self.uint32()
        end = self._pos + length
        if length == 0 or end > len(self._data):
            raise BagError(f"{self._what}: bad CDR string length {length}")
        text = bytes(self._data[self._pos:end - 1]).decode("utf-8", errors="replace")
        self._pos = end
        return text


@dataclass(frozen=True)
class HeaderSequence:
    """The leading fields of a rate message."""

    stamp_ns: int
    frame_id: str
    sequence: int


@dataclass(frozen=True)
class StatusFields:
    """The fields of CalibrationStatus that drive the split policy."""

    stamp_ns: int
    sequence: int
    phase: int
    calibration_number: int


def _stamp_ns(cursor: _Cursor) -> int:
    sec = cursor.int32()
    nanosec = cursor.uint32()
    return sec * 1_000_000_000 + nanosec


def read_header_sequence(data: bytes | memoryview, what: str = "message") -> HeaderSequence:
    """Header stamp, frame_id and ``sequence`` from a serialized rate message.

    Args:
        data: the CDR bytes (with encapsulation header), as received.
        what: names the message in errors (e.g. the topic).

    Raises:
        BagError: if the bytes are too short or of an unknown encapsulation.
    """
    fast = _fast_header_sequence(data)
    if fast is not None:
        return fast
    cursor = _Cursor(data, what)
    stamp_ns = _stamp_ns(cursor)
    frame_id = cursor.string()
    return HeaderSequence(stamp_ns, frame_id, cursor.uint64())


_LE_STAMP = struct.Struct("<iII")
_LE_U64 = struct.Struct("<Q")


def _fast_header_sequence(data: bytes | memoryview) -> HeaderSequence | None:
    """The common case (little-endian XCDR1 from rmw_fastrtps) without a cursor; None otherwise."""
    if len(data) < 16 or data[0] != 0 or data[1] != 0x01:
        return None
    sec, nanosec, length = _LE_STAMP.unpack_from(data, _ENCAPSULATION_BYTES)
    end = 12 + length
    position = end + (-end) % 8
    if length == 0 or _ENCAPSULATION_BYTES + position + 8 > len(data):
        return None  # let the cursor report the problem
    frame_id = bytes(data[_ENCAPSULATION_BYTES + 12:_ENCAPSULATION_BYTES + end - 1]).decode("utf-8", "replace")
    (sequence,) = _LE_U64.unpack_from(data, _ENCAPSULATION_BYTES + position)
    return HeaderSequence(sec * 1_000_000_000 + nanosec, frame_id, sequence)


def read_status(data: bytes | memoryview, what: str = "/ground/calibration/status") -> StatusFields:
    """The split-policy fields of a serialized ``hga_msgs/msg/CalibrationStatus``.

    Raises:
        BagError: if the bytes are too short or of an unknown encapsulation.
    """
    cursor = _Cursor(data, what)
    stamp_ns = _stamp_ns(cursor)
    cursor.string()
    sequence = cursor.uint64()
    phase = cursor.uint8()
    return StatusFields(stamp_ns, sequence, phase, cursor.uint32())


@functools.lru_cache(maxsize=256)
def has_header_sequence(type_name: str) -> bool:
    """Whether a type begins with ``std_msgs/msg/Header header`` then ``uint64 sequence``.

    Unknown types answer False (no drop counting by sequence for them).
    """
    try:
        _, fields = graph_typestore().fielddefs[type_name]
    except KeyError:
        return False
    if len(fields) < 2:
        return False
    (name0, (_, type0)), (name1, (_, type1)) = fields[0], fields[1]
    return name0 == "header" and type0 == HEADER_TYPE and name1 == "sequence" and type1 == ("uint64", 0)


@functools.lru_cache(maxsize=256)
def has_header(type_name: str) -> bool:
    """Whether a type begins with a ``std_msgs/msg/Header`` (its stamp is readable)."""
    try:
        _, fields = graph_typestore().fielddefs[type_name]
    except KeyError:
        return False
    return bool(fields) and fields[0][1][1] == HEADER_TYPE


def read_stamp_ns(data: bytes | memoryview, what: str = "message") -> int:
    """Header stamp (ns) of a message that begins with ``std_msgs/Header``."""
    return _stamp_ns(_Cursor(data, what))


@dataclass
class SequenceGaps:
    """Counts messages missing from a stream of incrementing sequence numbers.

    A sequence at or below the last one is read as a publisher restart (it
    starts a new run; nothing is counted lost).  The first message of a run
    never counts as a gap: what was published before the subscriber joined
    was not lost by it.
    """

    last: int | None = None
    lost: int = 0
    gaps: int = 0
    restarts: int = 0

    def observe(self, sequence: int) -> int:
        """Feed one sequence number; return how many were lost just before it."""
        missing = 0
        if self.last is not None:
            if sequence <= self.last:
                self.restarts += 1
            elif sequence > self.last + 1:
                missing = sequence - self.last - 1
                self.lost += missing
                self.gaps += 1
        self.last = sequence
        return missing


@dataclass
class PublisherGaps:
    """:class:`SequenceGaps` per publisher (keyed by its DDS GID)."""

    streams: dict[bytes, SequenceGaps] = field(default_factory=dict)

    def observe(self, publisher_gid: bytes, sequence: int) -> int:
        stream = self.streams.get(publisher_gid)
        if stream is None:
            stream = self.streams[publisher_gid] = SequenceGaps()
        return stream.observe(sequence)

    @property
    def lost(self) -> int:
        return sum(s.lost for s in self.streams.values())
