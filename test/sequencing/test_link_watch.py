"""Link-loss detection (hga_pointing/sequencing/link.py; README, "Reliability: bad input and faults")."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hga_pointing.errors import ConfigError, MeasurementError
from hga_pointing.sequencing.link import (
    AGC_STREAM,
    CLOCK_JUMP_S,
    GIMBAL_STREAM,
    LinkLost,
    LinkRestored,
    LinkWatch,
)


def flowing(watch: LinkWatch, until_s: float, start_s: float = 0.0) -> None:
    """Both streams deliver every second (AGC every 5 s) and the watch is asked every second."""
    t = start_s
    while t <= until_s:
        watch.note(GIMBAL_STREAM, t)
        if t % 5.0 == 0.0:
            watch.note(AGC_STREAM, t)
        assert watch.update(t) is None
        t += 1.0


@pytest.mark.parametrize("timeout_s", [4.9, 600.5, math.nan])
def test_timeout_outside_its_range_is_refused_naming_it(timeout_s: float) -> None:
    with pytest.raises(ConfigError, match=r"link_timeout_s: .* outside \[5.0, 600.0\] s"):
        LinkWatch(timeout_s)


def test_bad_arrivals_are_refused_naming_the_stream() -> None:
    watch = LinkWatch()
    with pytest.raises(MeasurementError, match="unknown stream '/spacecraft/attitude/telemetry'"):
        watch.note("/spacecraft/attitude/telemetry", 1.0)
    with pytest.raises(MeasurementError, match="arrival time of /ground/agc/x_band is not finite"):
        watch.note(AGC_STREAM, math.inf)


def test_nothing_is_lost_before_the_first_sample_ever() -> None:
    watch = LinkWatch(30.0)
    for t in range(0, 2000, 7):
        assert watch.update(float(t)) is None
    assert not watch.armed and watch.state == "ok"


def test_lost_only_when_both_streams_are_silent_for_more_than_the_timeout() -> None:
    watch = LinkWatch(30.0)
    flowing(watch, 100.0)
    # the AGC alone goes quiet: the gimbal telemetry keeps the link up
    for t in range(101, 200):
        watch.note(GIMBAL_STREAM, float(t))
        assert watch.update(float(t)) is None
    # now both: silent since 199 (gimbal) and 100 (AGC)
    assert watch.update(229.0) is None  # 30 s: not more than the timeout
    event = watch.update(230.0)
    assert isinstance(event, LinkLost)
    assert (event.outage.start_s, event.outage.detected_s) == (199.0, 230.0)
    assert event.outage.silent_since == ((GIMBAL_STREAM, 199.0), (AGC_STREAM, 100.0))
    assert event.message == ("link lost: no /spacecraft/aps/telemetry since 199.0 s, "
                             "no /ground/agc/x_band since 100.0 s")
    assert watch.lost and watch.state == "lost" and watch.current == event.outage
    assert watch.update(260.0) is None  # declared once


def test_restored_by_the_first_sample_of_either_stream() -> None:
    watch = LinkWatch(30.0)
    flowing(watch, 100.0)
    assert isinstance(watch.update(131.0), LinkLost)
    watch.note(AGC_STREAM, 150.0)
    event = watch.update(150.0)
    assert isinstance(event, LinkRestored)
    assert event.outage.end_s == 150.0 and event.outage.duration_s == 50.0
    assert event.message == "link restored after 50 s (silent since 100.0 s)"
    assert watch.state == "ok" and len(watch.outages) == 1
    flowing(watch, 300.0, 151.0)
    assert isinstance(watch.update(331.0), LinkLost)
    assert len(watch.outages) == 2


def test_wall_guard_and_lagging_ticks_keep_a_busy_node_from_declaring_a_loss() -> None:
    watch = LinkWatch(30.0, min_wall_s=2.0)
    watch.note(GIMBAL_STREAM, 100.0, wall_s=10.0)
    # 60 s of sim passed in 1 s of wall time (a stall at 60x): not an outage
    assert watch.update(160.0, wall_s=11.0) is None
    # a tick delivered while catching up with the clock is not judged
    assert watch.update(161.0, wall_s=13.0, lagging=True) is None
    # inactive (not in a phase that pauses) is not judged either
    assert watch.update(162.0, wall_s=13.0, active=False) is None
    assert isinstance(watch.update(163.0, wall_s=12.5), LinkLost)


def test_a_clock_jump_restarts_the_silence_count() -> None:
    watch = LinkWatch(30.0)
    flowing(watch, 100.0)
    jump_to = 100.0 + 10 * 86400.0
    assert CLOCK_JUMP_S < jump_to - 100.0
    assert watch.update(jump_to) is None  # over the cruise: nothing could arrive
    assert watch.update(jump_to + 30.0) is None
    assert isinstance(watch.update(jump_to + 31.0), LinkLost)
    assert watch.current is not None and watch.current.start_s == jump_to


def test_state_round_trip_keeps_outages_and_recounts_the_silence() -> None:
    watch = LinkWatch(30.0)
    flowing(watch, 100.0)
    assert isinstance(watch.update(131.0), LinkLost)
    saved = json.loads(json.dumps(watch.to_state_dict()))
    again = LinkWatch(30.0)
    again.restore(saved)
    assert again.lost and again.current == watch.current
    assert again.update(500.0) is None  # still lost: nothing arrived
    again.note(GIMBAL_STREAM, 501.0)
    restored = again.update(501.0)
    assert isinstance(restored, LinkRestored) and restored.outage.duration_s == 401.0
    # a watch saved while fine counts the silence from the first tick after the restore
    fine = LinkWatch(30.0)
    flowing(fine, 100.0)
    later = LinkWatch(30.0)
    later.restore(json.loads(json.dumps(fine.to_state_dict())))
    assert later.update(1000.0) is None and later.update(1030.0) is None
    assert isinstance(later.update(1031.0), LinkLost)
    # one that had never heard anything stays unarmed (the offline campaign)
    never = LinkWatch(30.0)
    never.restore(LinkWatch(30.0).to_state_dict())
    assert never.update(10.0) is None and never.update(1000.0) is None and not never.armed


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(0.0, 3.0), st.booleans(), st.booleans()), min_size=1, max_size=120))
def test_declared_losses_and_restorations_follow_the_arrivals(steps: list[tuple[float, bool, bool]]) -> None:
    """Random ticks and arrivals: a loss only after > timeout of silence, a restoration at the first arrival."""
    watch = LinkWatch(5.0)
    t = 0.0
    newest = -math.inf
    heard_since_loss = False
    for dt, gimbal, agc in steps:
        t += 10.0 * dt
        if gimbal:
            watch.note(GIMBAL_STREAM, t)
        if agc:
            watch.note(AGC_STREAM, t)
        arrived = gimbal or agc
        was_lost = watch.lost
        heard_since_loss = heard_since_loss or (was_lost and arrived)
        event = watch.update(t)
        if arrived:
            newest = t
        if isinstance(event, LinkLost):
            assert not was_lost and t - newest > 5.0 and event.outage.start_s == newest
            heard_since_loss = False
        elif isinstance(event, LinkRestored):
            assert was_lost and heard_since_loss
            heard_since_loss = False
        else:
            assert not (was_lost and heard_since_loss)
            if not watch.lost and watch.armed:
                assert t - newest <= 5.0
