"""Reading the messages of a closed MCAP split through its chunk index, fast.

:func:`mcap.reader.make_reader` builds a Python record object for every
record of every chunk it opens and orders them through a heap; on the
graph's bags that is about 11 µs a message, most of a bag tool's time.
Here the library still reads the summary and each ``Chunk`` record (its
framing, compression and CRC fields), and only the records inside a
decompressed chunk are walked directly: the MCAP record framing (opcode
``u8``, length ``u64``) and a Message record's fixed fields (``channel_id
u16, sequence u32, log_time u64, publish_time u64``, then the data) are
unpacked with :mod:`struct`, and only messages of the wanted channels and
log-time window are kept.

What comes out is what ``iter_messages(topics, starting_at, ending_before,
log_time_order=True)`` of the mcap library gives, in the same order: by log
time, ties in file order (a stable sort of the file order is exactly the
library's (log time, chunk offset, index) ordering, which is used here
too).  Every chunk read has
its uncompressed CRC checked when the writer stored one.  Chunks whose index
says they hold none of the wanted channels, or lie outside the window, are
not read at all.  A split with no chunk index is left to the library's
linear reader (the caller's fallback).
"""

from __future__ import annotations

import heapq
import io
import struct
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any, BinaryIO

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Chunk

_RECORD_PREFIX = struct.Struct("<BQ")
"""MCAP record framing: opcode, content length in bytes."""
_MESSAGE_FIELDS = struct.Struct("<HIQQ")
"""Message record: channel id, sequence, log time (ns), publish time (ns); the data follows."""
_MAGIC_AND_OPCODE_BYTES = 1 + 8
"""From a chunk index's ``chunk_start_offset`` to the Chunk record's content: opcode and length."""


class ChunkCrcError(ValueError):
    """A chunk's records do not match the CRC its writer stored."""


class NoChunkIndex(LookupError):
    """The split has no chunk index (the caller reads it linearly instead)."""


def chunk_records(chunk: Chunk) -> bytes:
    """The uncompressed records of a Chunk, its CRC checked (MCAP spec, "Chunk")."""
    if chunk.compression == "zstd":
        import zstandard

        data = zstandard.decompress(chunk.data, chunk.uncompressed_size)
    elif chunk.compression == "lz4":
        import lz4.frame

        data = lz4.frame.decompress(chunk.data)
    elif chunk.compression == "":
        data = chunk.data
    else:
        raise ValueError(f"chunk compression {chunk.compression!r} is not supported")
    if chunk.uncompressed_crc != 0 and zlib.crc32(data) != chunk.uncompressed_crc:
        raise ChunkCrcError(f"crc validation failed in Chunk, expected: {chunk.uncompressed_crc}, "
                            f"calculated: {zlib.crc32(data)}")
    return data


def indexed_messages(path: Path, topics: set[str] | None, start_ns: int | None,
                     stop_ns: int | None) -> Iterator[tuple[str, str, int, int, int, bytes]]:
    """``(topic, type name, log time ns, publish time ns, sequence, data)`` of a closed split.

    Only messages of ``topics`` (None: all) with log time in ``[start_ns,
    stop_ns)`` (None: unbounded), by log time, ties in file order.

    Raises:
        NoChunkIndex: the split has no chunk index.
        ChunkCrcError, ValueError, struct.error, EOFError: the split is damaged.
    """
    with Path(path).open("rb") as stream:
        yield from _read(stream, topics, start_ns, stop_ns)


def _read(stream: BinaryIO, topics: set[str] | None, start_ns: int | None,
          stop_ns: int | None) -> Iterator[tuple[str, str, int, int, int, bytes]]:
    summary = make_reader(stream).get_summary()
    if summary is None or not summary.chunk_indexes:
        if summary is not None and summary.statistics is not None and summary.statistics.message_count == 0:
            return  # an empty split
        raise NoChunkIndex(str(getattr(stream, "name", "split")))
    names: dict[int, tuple[str, str] | None] = {}
    for cid, channel in summary.channels.items():
        names[cid] = None
        if topics is None or channel.topic in topics:
            schema = summary.schemas.get(channel.schema_id)
            names[cid] = (channel.topic, schema.name if schema is not None else "")
    low = -1 if start_ns is None else start_ns
    high = 1 << 64 if stop_ns is None else stop_ns
    # The mcap library's log-time order: a heap of (time, chunk offset, index) holding the
    # chunks not read yet (index -1, keyed by their first log time) and the messages of those
    # read, so that a chunk is opened only when its messages are due, and what comes before a
    # damaged chunk has been yielded when the damage is found.
    heap: list[tuple[int, int, int, Any]] = []
    for index in summary.chunk_indexes:
        if index.message_end_time < low or index.message_start_time >= high:
            continue
        if index.message_index_offsets and not any(names.get(cid) for cid in index.message_index_offsets):
            continue
        heap.append((index.message_start_time, index.chunk_start_offset, -1, index))
    heapq.heapify(heap)
    while heap:
        _time, offset, position, item = heapq.heappop(heap)
        if position >= 0:
            topic, type_name = names[item[0]]  # type: ignore[misc]
            yield topic, type_name, _time, item[1], item[2], item[3]
            continue
        stream.seek(item.chunk_start_offset + _MAGIC_AND_OPCODE_BYTES, io.SEEK_SET)
        records = chunk_records(Chunk.read(ReadDataStream(stream)))
        for k, (log_time, cid, publish_time, sequence, data) in enumerate(
                _select(memoryview(records), names, low, high)):
            heapq.heappush(heap, (log_time, offset, k, (cid, publish_time, sequence, data)))


def _select(view: memoryview, names: dict[int, Any], low: int,
            high: int) -> list[tuple[int, int, int, int, bytes]]:
    """(log time, channel, publish time, sequence, data) of the wanted Message records of one
    chunk's records, in file order.

    ``names`` maps every channel of the summary to its (topic, type) when
    wanted, else None; a message of a channel the summary lacks is damage.
    """
    unpack_prefix, unpack_message = _RECORD_PREFIX.unpack_from, _MESSAGE_FIELDS.unpack_from
    prefix_bytes, fields_bytes = _RECORD_PREFIX.size, _MESSAGE_FIELDS.size
    message_opcode = int(Opcode.MESSAGE)
    out: list[tuple[int, int, int, int, bytes]] = []
    pos, end = 0, len(view)
    while pos < end:
        opcode, length = unpack_prefix(view, pos)
        pos += prefix_bytes
        if pos + length > end:
            raise EOFError(f"a record of {length} bytes runs past the end of its chunk")
        if opcode == message_opcode:
            cid, sequence, log_time, publish_time = unpack_message(view, pos)
            wanted = names.get(cid, False)
            if wanted is False:
                raise ValueError(f"a message of channel {cid}, which the summary does not list")
            if wanted is not None and low <= log_time < high:
                out.append((log_time, cid, publish_time, sequence, bytes(view[pos + fields_bytes: pos + length])))
        pos += length
    return out
