"""The fast indexed read gives exactly what the mcap library's indexed read gives."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as McapWriter

from hga_pointing.bag.indexed import ChunkCrcError, NoChunkIndex, indexed_messages

TOPICS = ("/a", "/b", "/c")
COMPRESSIONS = {"none": CompressionType.NONE, "lz4": CompressionType.LZ4, "zstd": CompressionType.ZSTD}


def write_split(path: Path, messages: list[tuple[int, int, bytes]], chunk_size: int, compression: str,
                *, index: bool = True) -> None:
    """An MCAP file of (topic index, log time, data) in the given (not time-sorted) order."""
    with path.open("wb") as stream:
        writer = McapWriter(stream, chunk_size=chunk_size, compression=COMPRESSIONS[compression],
                            index_types=IndexType.ALL if index else IndexType.NONE)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema("pkg/msg/T", "ros2msg", b"int32 x")
        channels = [writer.register_channel(t, "cdr", schema) for t in TOPICS]
        for k, (topic, log_time, data) in enumerate(messages):
            writer.add_message(channels[topic], log_time, data, publish_time=log_time + 7, sequence=k)
        writer.finish()


def library_read(path: Path, topics: set[str] | None, start: int | None, stop: int | None) -> list[tuple]:
    with path.open("rb") as stream:
        return [(c.topic, s.name if s else "", m.log_time, m.publish_time, m.sequence, bytes(m.data))
                for s, c, m in make_reader(stream, validate_crcs=True).iter_messages(
                    topics=None if topics is None else sorted(topics), starting_at=start, ending_before=stop,
                    log_time_order=True)]


messages_strategy = st.lists(st.tuples(st.integers(0, 2), st.integers(0, 40), st.binary(min_size=0, max_size=40)),
                             min_size=0, max_size=120)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(messages=messages_strategy, chunk_size=st.sampled_from([64, 300, 1 << 20]),
       compression=st.sampled_from(sorted(COMPRESSIONS)),
       topics=st.none() | st.sets(st.sampled_from(TOPICS)),
       window=st.none() | st.tuples(st.integers(-1, 41), st.integers(0, 45)))
def test_same_messages_in_the_same_order_as_the_library(tmp_path: Path, messages: list, chunk_size: int,
                                                        compression: str, topics: set[str] | None,
                                                        window: tuple[int, int] | None) -> None:
    # Log times repeat and go back and forth across chunks: the order of ties is the file order.
    path = tmp_path / "s_0.mcap"
    write_split(path, messages, chunk_size, compression)
    start, stop = (None, None) if window is None else (window[0], max(window))
    assert list(indexed_messages(path, topics, start, stop)) == library_read(path, topics, start, stop)


def test_a_damaged_chunk_comes_after_everything_before_it(tmp_path: Path) -> None:
    path = tmp_path / "d_0.mcap"
    write_split(path, [(0, t, bytes([t]) * 8) for t in range(50)], 100, "none")
    with path.open("rb") as stream:
        chunks = sorted(make_reader(stream).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    middle = chunks[len(chunks) // 2]
    data = bytearray(path.read_bytes())
    data[middle.chunk_start_offset + middle.chunk_length - 3] ^= 0xFF
    path.write_bytes(bytes(data))
    read = []
    with pytest.raises(ChunkCrcError, match="crc validation failed in Chunk"):
        for message in indexed_messages(path, None, None, None):
            read.append(message[2])
    assert read == list(range(middle.message_start_time))


def test_a_split_without_a_chunk_index_is_left_to_the_linear_reader(tmp_path: Path) -> None:
    path = tmp_path / "n_0.mcap"
    write_split(path, [(0, 1, b"x")], 64, "none", index=False)
    with pytest.raises(NoChunkIndex):
        list(indexed_messages(path, None, None, None))
    with io.BytesIO(path.read_bytes()) as stream:
        assert [m.log_time for _, _, m in make_reader(stream).iter_messages()] == [1]
