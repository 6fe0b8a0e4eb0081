"""Sequence gaps, restarts, duplicates and time going backwards are caught."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from hga_pointing.sequencing.streams import USABLE, StreamMonitor, Verdict


def test_in_order_stream_is_ok() -> None:
    mon = StreamMonitor("/x")
    assert [mon.check(i, float(i)) for i in range(1, 6)] == [Verdict.OK] * 5
    assert (mon.received, mon.lost, mon.gaps, mon.dropped) == (5, 0, 0, 0)


def test_gap_counts_lost_messages_and_names_the_stream() -> None:
    mon = StreamMonitor("/spacecraft/attitude/telemetry")
    mon.check(1, 1.0)
    assert mon.check(5, 5.0) is Verdict.GAP
    assert mon.lost == 3 and mon.gaps == 1
    assert mon.last_problem == "/spacecraft/attitude/telemetry: 3 message(s) lost before sequence 5"


def test_time_backwards_is_dropped_and_state_kept() -> None:
    mon = StreamMonitor("/x")
    mon.check(1, 10.0)
    assert mon.check(2, 9.5) is Verdict.TIME_BACKWARDS
    assert (mon.last_sequence, mon.last_time_s, mon.dropped) == (1, 10.0, 1)
    assert "time went backwards 10.000 -> 9.500 s" in mon.last_problem


def test_duplicate_and_reorder_are_dropped() -> None:
    mon = StreamMonitor("/x")
    mon.check(7, 7.0)
    assert mon.check(7, 7.0) is Verdict.DUPLICATE
    assert mon.check(5, 7.5) is Verdict.TIME_BACKWARDS
    assert mon.dropped == 2


def test_restart_is_usable_and_counted() -> None:
    mon = StreamMonitor("/x")
    mon.check(40, 40.0)
    assert mon.check(1, 41.0) is Verdict.RESTART
    assert mon.restarts == 1


def test_nan_stamp_is_dropped() -> None:
    mon = StreamMonitor("/x")
    assert mon.check(1, float("nan")) is Verdict.NOT_FINITE
    assert mon.received == 0


@given(st.lists(st.tuples(st.integers(0, 1000), st.floats(allow_nan=True, allow_infinity=True)), max_size=60))
def test_arbitrary_streams_never_crash_and_usable_times_never_decrease(samples: list[tuple[int, float]]) -> None:
    mon = StreamMonitor("/x")
    usable_times = []
    for sequence, time_s in samples:
        verdict = mon.check(sequence, time_s)
        if verdict in USABLE:
            usable_times.append(time_s)
        else:
            assert mon.last_problem
    non_restart = all(b >= a for a, b in zip(usable_times, usable_times[1:], strict=False)) or mon.restarts > 0
    assert non_restart
    assert mon.received + mon.dropped == len(samples)


def test_restart_whose_first_messages_were_lost_is_still_a_restart() -> None:
    # A restarted publisher numbers from 1 again; its first messages may be lost to discovery.
    mon = StreamMonitor("/spacecraft/aps/telemetry")
    mon.check(500, 500.0)
    assert mon.check(5, 503.0) is Verdict.RESTART
    assert mon.check(6, 504.0) is Verdict.OK
    assert mon.restarts == 1 and mon.dropped == 0
    assert mon.last_problem == "/spacecraft/aps/telemetry: publisher restarted (sequence 500 -> 5)"


def test_reorder_going_back_in_sequence_and_time_is_still_dropped() -> None:
    mon = StreamMonitor("/x")
    mon.check(10, 10.0)
    assert mon.check(8, 8.0) is Verdict.TIME_BACKWARDS
    assert mon.check(4, 10.0) is Verdict.TIME_BACKWARDS  # same stamp is not "later"
    assert mon.check(6, 11.0) is Verdict.TIME_BACKWARDS  # later, but back by a few only
    assert (mon.last_sequence, mon.restarts, mon.dropped) == (10, 0, 3)


@given(st.lists(st.tuples(st.integers(0, 1000), st.floats(allow_nan=True, allow_infinity=True)), max_size=40),
       st.lists(st.tuples(st.integers(0, 1000), st.floats(allow_nan=True, allow_infinity=True)), max_size=20))
def test_a_saved_monitor_goes_on_as_the_uninterrupted_one(head: list[tuple[int, float]],
                                                          tail: list[tuple[int, float]]) -> None:
    import json

    mon = StreamMonitor("/x")
    for sequence, time_s in head:
        mon.check(sequence, time_s)
    # NaN/inf stamps never become last_time_s (they are dropped), so the state is plain JSON
    restored = StreamMonitor.from_state_dict(json.loads(json.dumps(mon.to_state_dict(), allow_nan=False)))
    assert restored == mon and restored.problems == mon.problems
    assert [restored.check(*s) for s in tail] == [mon.check(*s) for s in tail]
    assert restored == mon and restored.problems == mon.problems
