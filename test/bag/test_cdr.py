"""Header stamp, sequence and status fields read straight from CDR bytes agree with a full decode."""

from __future__ import annotations

import struct

import pytest
from bag_factories import NS, agc_cdr, clock_cdr, status_cdr
from hypothesis import given
from hypothesis import strategies as st

from hga_pointing import topics
from hga_pointing.bag import cdr
from hga_pointing.bag.typestore import graph_typestore
from hga_pointing.errors import BagError


@given(sequence=st.integers(0, 2**64 - 1), stamp_ns=st.integers(0, 2**31 * NS - 1),
       frame=st.text(min_size=0, max_size=12))
def test_header_and_sequence_match_a_full_decode(sequence: int, stamp_ns: int, frame: str) -> None:
    store = graph_typestore()
    types = store.types
    stamp = types["builtin_interfaces/msg/Time"](sec=stamp_ns // NS, nanosec=stamp_ns % NS)
    message = types[topics.ATTITUDE_TELEMETRY.type_name](
        header=types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame), sequence=sequence, pitch_rad=0.1,
        yaw_rad=0.2, roll_rad=0.3, pitch_yaw_resolution_rad=0.0, roll_resolution_rad=0.0)
    data = bytes(store.serialize_cdr(message, topics.ATTITUDE_TELEMETRY.type_name))
    fields = cdr.read_header_sequence(data)
    assert (fields.stamp_ns, fields.frame_id, fields.sequence) == (stamp_ns, frame, sequence)
    assert cdr.read_stamp_ns(data) == stamp_ns
    big = bytes(store.serialize_cdr(message, topics.ATTITUDE_TELEMETRY.type_name, little_endian=False))
    assert cdr.read_header_sequence(big) == fields  # the cursor path (big endian)


def test_status_fields() -> None:
    fields = cdr.read_status(status_cdr(17, 42 * NS + 5, phase=3, calibration_number=7))
    assert (fields.stamp_ns, fields.sequence, fields.phase, fields.calibration_number) == (42 * NS + 5, 17, 3, 7)


def test_xcdr2_alignment_is_four() -> None:
    """Plain XCDR2 aligns 8-byte primitives to 4: the sequence follows the string without padding to 8."""
    frame = b"ab\x00"  # string ends at payload offset 15: both rules pad to 16
    payload = struct.pack("<iII", 5, 6, len(frame)) + frame + b"\x00" + struct.pack("<Q", 99)
    data = b"\x00\x07\x00\x00" + payload
    fields = cdr.read_header_sequence(data)
    assert (fields.stamp_ns, fields.frame_id, fields.sequence) == (5 * NS + 6, "ab", 99)
    frame5 = b"abcd\x00"  # offset 17 -> XCDR2 pads to 20, XCDR1 would pad to 24
    payload = struct.pack("<iII", 1, 2, len(frame5)) + frame5 + b"\x00" * 3 + struct.pack("<Q", 12345)
    assert cdr.read_header_sequence(b"\x00\x07\x00\x00" + payload).sequence == 12345


def test_short_or_unknown_bytes_are_refused_with_the_topic_named() -> None:
    with pytest.raises(BagError, match="/x: 2 bytes is shorter than the CDR encapsulation header"):
        cdr.read_header_sequence(b"\x00\x01", "/x")
    with pytest.raises(BagError, match="unsupported CDR encapsulation 0x0002"):
        cdr.read_header_sequence(b"\x00\x02\x00\x00" + b"\x00" * 20, "/x")
    with pytest.raises(BagError, match="/x: truncated CDR"):
        cdr.read_header_sequence(agc_cdr(1, NS)[:22], "/x")


def test_which_types_have_header_and_sequence() -> None:
    assert cdr.has_header_sequence(topics.AGC_X.type_name)
    assert cdr.has_header_sequence(topics.STATUS.type_name)
    assert not cdr.has_header_sequence(topics.DIAGNOSTICS.type_name)
    assert cdr.has_header(topics.DIAGNOSTICS.type_name)
    assert not cdr.has_header(topics.CLOCK.type_name) and not cdr.has_header_sequence("pkg/msg/Unknown")
    assert len(clock_cdr(NS)) > 4


def test_gap_counting_per_run_and_per_publisher() -> None:
    gaps = cdr.SequenceGaps()
    assert [gaps.observe(s) for s in (5, 6, 9, 10, 1, 2, 4)] == [0, 0, 2, 0, 0, 0, 1]
    assert (gaps.lost, gaps.gaps, gaps.restarts) == (3, 2, 1)
    per_publisher = cdr.PublisherGaps()
    for gid, sequence in ((b"a", 1), (b"b", 1), (b"a", 2), (b"b", 3), (b"a", 3)):
        per_publisher.observe(gid, sequence)
    assert per_publisher.lost == 1
