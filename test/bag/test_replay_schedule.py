"""The replay timing schedule: rate, offsets, selection, gap shortening, loop, /clock between messages."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hga_pointing.bag.replay import (
    ReadAhead,
    ReplayOptions,
    Scheduled,
    clock_between,
    compressed_delta_ns,
    parse_topic_list,
    schedule,
)
from hga_pointing.errors import BagError

NS = 1_000_000_000
START = 19 * 86400 * NS


def times_s(items: list[Scheduled[int]]) -> list[float]:
    return [round(item.due_s, 9) for item in items]


def run(bag_times_ns: list[int], options: ReplayOptions, limit: int = 1000) -> list[Scheduled[int]]:
    out = []
    for item in schedule(lambda: iter(bag_times_ns), lambda t: t, options, bag_times_ns[0] if bag_times_ns else 0):
        out.append(item)
        if len(out) >= limit:
            break
    return out


def test_rate_divides_relative_times() -> None:
    bag = [START, START + NS, START + 3 * NS, START + 3 * NS + NS // 2]
    assert times_s(run(bag, ReplayOptions(rate=1.0))) == [0.0, 1.0, 3.0, 3.5]
    assert times_s(run(bag, ReplayOptions(rate=2.0))) == [0.0, 0.5, 1.5, 1.75]
    assert times_s(run(bag, ReplayOptions(rate=0.5))) == [0.0, 2.0, 6.0, 7.0]


def test_offsets_select_a_window_measured_from_the_bag_start() -> None:
    bag = [START + i * NS for i in range(10)]
    chosen = run(bag, ReplayOptions(start_offset_s=2.5, stop_offset_s=6.0))
    assert [item.bag_time_ns for item in chosen] == [START + i * NS for i in (3, 4, 5, 6)]
    assert times_s(chosen) == [0.5, 1.5, 2.5, 3.5]  # the first is due at its distance from the window start


def test_long_gaps_are_shortened() -> None:
    bag = [START, START + NS, START + NS + 86400 * 30 * NS, START + 2 * NS + 86400 * 30 * NS]
    assert times_s(run(bag, ReplayOptions(max_gap_s=10.0))) == [0.0, 1.0, 11.0, 12.0]
    assert times_s(run(bag, ReplayOptions(max_gap_s=0.0)))[2] == pytest.approx(1.0 + 86400 * 30, abs=1e-6)
    assert compressed_delta_ns(-5, 10.0) == 0


def test_loop_keeps_due_times_increasing() -> None:
    bag = [START, START + NS, START + 2 * NS]
    looped = run(bag, ReplayOptions(loop=True), limit=7)
    assert times_s(looped) == [0.0, 1.0, 2.0, 2.0, 3.0, 4.0, 4.0]
    assert [i.loop_index for i in looped] == [0, 0, 0, 1, 1, 1, 2]
    assert run([], ReplayOptions(loop=True)) == []  # an empty bag does not spin


def test_selection_globs_and_clock() -> None:
    options = ReplayOptions(include=("/ground/*", "/clock"), exclude=("/ground/agc/s_band",))
    assert options.selects("/ground/agc/x_band") and options.selects("/clock")
    assert not options.selects("/ground/agc/s_band") and not options.selects("/truth/aps")
    assert ReplayOptions().selects("/truth/aps")
    assert not ReplayOptions(publish_clock=True).selects("/clock")  # the replay publishes its own
    assert parse_topic_list(" /a, /b  /c,, ") == ("/a", "/b", "/c")
    assert parse_topic_list("") == ()


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"rate": 0.0}, "rate must be a finite number > 0"),
    ({"rate": float("inf")}, "rate must be a finite number > 0"),
    ({"start_offset_s": -1.0}, "start_offset_s must be finite and >= 0"),
    ({"max_gap_s": float("nan")}, "max_gap_s must be finite and >= 0"),
    ({"start_offset_s": 5.0, "stop_offset_s": 2.0}, "stop_offset_s 2.0 must be > start_offset_s 5.0"),
])
def test_bad_options_are_refused(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(BagError, match=match):
        ReplayOptions(**kwargs)  # type: ignore[arg-type]


def test_clock_between_messages_advances_at_rate_and_never_passes_the_next() -> None:
    previous = Scheduled(1.0, START, 0, 0)
    upcoming = Scheduled(2.0, START + 4 * NS, 0, 0)  # gap of 4 s bag time, 1 s wall: rate 2 + shortened gap
    assert clock_between(previous, upcoming, 1.5, 2.0) == START + NS
    assert clock_between(previous, upcoming, 1.999, 2.0) == START + 1_998_000_000
    assert clock_between(previous, upcoming, 2.5, 2.0) == START + 4 * NS
    first = Scheduled(0.5, START, 0, 0)
    assert clock_between(None, first, 0.0, 1.0) == START - NS // 2


@given(st.lists(st.integers(0, 50 * NS), min_size=1, max_size=40), st.floats(0.01, 100.0),
       st.floats(0.0, 20.0))
def test_schedule_invariants(steps: list[int], rate: float, max_gap_s: float) -> None:
    """Due times never decrease; each step is the (shortened) bag step divided by the rate."""
    bag = [START]
    for step in steps:
        bag.append(bag[-1] + step)
    items = run(bag, ReplayOptions(rate=rate, max_gap_s=max_gap_s))
    assert [i.bag_time_ns for i in items] == bag
    for (a, b), step in zip(zip(items, items[1:], strict=False), steps, strict=False):
        expected = compressed_delta_ns(step, max_gap_s) / NS / rate
        assert b.due_s - a.due_s == pytest.approx(expected, rel=1e-9, abs=1e-9)
        assert b.due_s >= a.due_s


class CountedSource:
    """A bag's message source that counts its reads and may fail after ``fail_after`` messages."""

    def __init__(self, messages: list[int], fail_after: int | None = None) -> None:
        self.messages, self.fail_after, self.reads = messages, fail_after, 0

    def __call__(self):  # noqa: ANN204 - a generator
        self.reads += 1
        for k, message in enumerate(self.messages):
            if k == self.fail_after:
                raise BagError(f"damaged after message {k}")
            yield message


@given(st.integers(0, 40), st.integers(0, 50), st.integers(1, 3))
def test_read_ahead_gives_the_source_s_messages_in_order_on_every_call(count: int, limit: int, calls: int) -> None:
    source = CountedSource(list(range(count)))
    ahead = ReadAhead(source, limit)
    assert ahead.messages[:limit] == list(range(min(count, limit)))
    for _ in range(calls):
        assert list(ahead()) == list(range(count))
    fits = 0 < limit and count <= limit
    assert ahead.whole is fits
    # A source that fits is read once; one that does not is read again by every later call.
    assert source.reads == (1 if fits else calls)


def test_a_source_that_ends_at_the_limit_is_whole_and_one_past_it_is_not() -> None:
    assert ReadAhead(CountedSource([1, 2, 3]), 3).whole
    longer = ReadAhead(CountedSource([1, 2, 3, 4]), 3)
    assert not longer.whole and list(longer()) == [1, 2, 3, 4]


@pytest.mark.parametrize("fail_after", [0, 2, 5, 8])
def test_a_source_that_fails_gives_what_came_before_then_raises_as_without_read_ahead(fail_after: int) -> None:
    """Damage inside the read-ahead (fail_after < 4) or after it: the same messages, then the same error."""
    plain, got = [], []
    with pytest.raises(BagError, match=f"after message {fail_after}"):
        plain.extend(CountedSource(list(range(10)), fail_after)())
    ahead = ReadAhead(CountedSource(list(range(10)), fail_after), 4)
    with pytest.raises(BagError, match=f"after message {fail_after}"):
        got.extend(ahead())
    assert got == plain == list(range(fail_after))
    assert ahead.failure is not None if fail_after <= 4 else ahead.failure is None
