"""Per-input rate and age for /diagnostics, and stream counters."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hga_pointing.monitoring.health import NEVER, SampleRate, stream_values
from hga_pointing.sequencing.streams import StreamMonitor


def test_steady_stream_reads_its_rate_and_age() -> None:
    tracker = SampleRate(window_s=10.0)
    for k in range(7):
        tracker.note(100.0 + 0.5 * k)  # 2 Hz
    assert tracker.rate_hz(103.25) == pytest.approx(2.0, abs=1e-12)
    assert tracker.age_s(103.25) == pytest.approx(0.25, abs=1e-12)
    assert tracker.values("/ground/agc/x_band", 103.25) == {
        "/ground/agc/x_band.rate_wall_hz": "2.000",
        "/ground/agc/x_band.last_sample_age_s": "0.250",
        "/ground/agc/x_band.count": "7",
    }


def test_rate_forgets_arrivals_older_than_the_window() -> None:
    tracker = SampleRate(window_s=2.0)
    for k in range(10):
        tracker.note(float(k) * 0.1)  # 10 Hz for 1 s
    assert tracker.rate_hz(0.9) == pytest.approx(10.0, rel=1e-9)
    assert tracker.rate_hz(5.0) == 0.0  # all arrivals left the window
    assert tracker.count == 10


def test_no_sample_yet_reads_never_and_stale_only_when_asked() -> None:
    quiet = SampleRate()
    assert quiet.values("x", 5.0)["x.last_sample_age_s"] == NEVER
    assert quiet.rate_hz(5.0) == 0.0
    assert not quiet.is_stale(5.0) and quiet.staleness("x", 5.0) == ""
    watched = SampleRate(stale_after_s=3.0)
    assert watched.staleness("/ground/agc/x_band", 1.0) == "no /ground/agc/x_band yet"
    watched.note(10.0)
    assert not watched.is_stale(12.5)
    assert watched.staleness("/ground/agc/x_band", 14.0) == "no /ground/agc/x_band for 4.0 s"


@given(st.lists(st.floats(0.0, 100.0), min_size=2, max_size=50))
def test_rate_is_never_negative_and_age_never_negative(times: list[float]) -> None:
    tracker = SampleRate(window_s=1000.0)
    for t in sorted(times):
        tracker.note(t)
    now = max(times)
    assert tracker.rate_hz(now) >= 0.0
    assert tracker.age_s(now) == 0.0


def test_stream_values_report_gaps_and_the_last_problem() -> None:
    monitor = StreamMonitor("/ground/agc/x_band")
    for sequence, time_s in [(1, 5.0), (2, 10.0), (5, 25.0), (5, 25.0)]:
        monitor.check(sequence, time_s)
    assert stream_values("agc_x", monitor) == {
        "agc_x.received": "3", "agc_x.lost": "2", "agc_x.gaps": "1", "agc_x.restarts": "0",
        "agc_x.dropped": "1", "agc_x.last_problem": "/ground/agc/x_band: sequence 5 repeated",
    }
    assert "clean.last_problem" not in stream_values("clean", StreamMonitor("clean"))
