"""What an injected downlink outage lets through (hga_pointing/sim/downlink.py)."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from hga_pointing.config import DownlinkOutage
from hga_pointing.sim.downlink import Downlink

OUTAGE = Downlink((DownlinkOutage(100.0, 160.0),))


def test_an_instant_is_lost_inside_the_window_only() -> None:
    assert OUTAGE.delivers(99.999)
    assert not OUTAGE.delivers(100.0)  # the window holds its start
    assert not OUTAGE.delivers(159.999)
    assert OUTAGE.delivers(160.0)  # and not its end


def test_an_average_is_lost_when_its_span_overlaps_the_window() -> None:
    # A 5-s average stamped t covers (t - 5, t].
    assert OUTAGE.delivers(99.0, 5.0)
    assert not OUTAGE.delivers(100.0, 5.0)
    assert not OUTAGE.delivers(164.0, 5.0)  # (159, 164] holds 159.5, still in the window
    assert OUTAGE.delivers(165.0, 5.0)  # (160, 165] does not


def test_no_outage_delivers_everything() -> None:
    assert Downlink().delivers(0.0) and Downlink().delivers(1e9, 5.0)


def _outages(draw_starts: list[float], draw_lengths: list[float]) -> tuple[DownlinkOutage, ...]:
    outages, t = [], 0.0
    for gap, length in zip(draw_starts, draw_lengths, strict=False):
        start = t + gap
        outages.append(DownlinkOutage(start, start + length))
        t = start + length
    return tuple(outages)


@given(st.lists(st.floats(0.0, 50.0), min_size=0, max_size=6), st.lists(st.floats(0.5, 50.0), min_size=6, max_size=6),
       st.floats(-10.0, 400.0), st.sampled_from([0.0, 1.0, 5.0]))
def test_delivered_exactly_when_the_span_misses_every_outage(gaps, lengths, time_s, span_s) -> None:
    outages = _outages(gaps, lengths)
    if span_s == 0.0:
        hit = any(o.start_s <= time_s < o.end_s for o in outages)
    else:
        hit = any(o.start_s <= time_s and o.end_s > time_s - span_s for o in outages)
    assert Downlink(outages).delivers(time_s, span_s) is (not hit)
