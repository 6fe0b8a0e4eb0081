"""The split policy: which bag a message belongs to, directory names, the campaign index."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hga_pointing.bag import passes
from hga_pointing.bag.passes import (
    CampaignIndex,
    PassPolicy,
    Segment,
    SegmentEntry,
    SegmentKind,
    in_pass_phases,
    known_phases,
    load_index,
    save_index,
    segment_for_status,
)
from hga_pointing.bag.typestore import graph_typestore
from hga_pointing.errors import BagError

STATUS = graph_typestore().types["hga_msgs/msg/CalibrationStatus"]


def test_phases_come_from_the_message_definition() -> None:
    assert known_phases() == frozenset(range(8))
    assert in_pass_phases() == {STATUS.PHASE_SETUP, STATUS.PHASE_ACQUIRING, STATUS.PHASE_PATTERN,
                                STATUS.PHASE_REDUCING, STATUS.PHASE_PAUSED}
    assert STATUS.PHASE_IDLE not in in_pass_phases() and STATUS.PHASE_DONE not in in_pass_phases()


@pytest.mark.parametrize(("segment", "name"), [
    (Segment(SegmentKind.PASS, 4, 31.7), "cal04_day031"),
    (Segment(SegmentKind.PASS, 12, 140.01), "cal12_day140"),
    (Segment(SegmentKind.CRUISE, 4, 33.2), "cruise_day033_after_cal04"),
    (Segment(SegmentKind.CRUISE, 0, 0.0), "cruise_start"),
    (Segment(SegmentKind.CRUISE, 0, float("nan")), "cruise_start"),
])
def test_directory_names_say_pass_and_day(segment: Segment, name: str) -> None:
    assert segment.name == name


def test_status_places_the_recording() -> None:
    assert segment_for_status(STATUS.PHASE_PATTERN, 5, 40.5, 4) == Segment(SegmentKind.PASS, 5, 40.5)
    assert segment_for_status(STATUS.PHASE_IDLE, 5, 41.0, 5) == Segment(SegmentKind.CRUISE, 5, 41.0)
    # waiting for calibration 6's window is still the cruise after calibration 5
    assert segment_for_status(STATUS.PHASE_WAITING, 6, 42.0, 5) == Segment(SegmentKind.CRUISE, 5, 42.0)
    assert segment_for_status(STATUS.PHASE_DONE, 0, 160.0, 12).key == (SegmentKind.CRUISE, 12)


def test_bad_statuses_are_refused_with_the_field_named() -> None:
    with pytest.raises(BagError, match="phase 9 is not a CalibrationStatus phase"):
        segment_for_status(9, 1, 0.0, 0)
    with pytest.raises(BagError, match="calibration_number is 0"):
        segment_for_status(STATUS.PHASE_SETUP, 0, 0.0, 0)


def test_policy_moves_only_when_the_key_changes() -> None:
    policy = PassPolicy()
    assert policy.initial(2.0) == Segment(SegmentKind.CRUISE, 0, 2.0)
    assert policy.on_status(STATUS.PHASE_IDLE, 0, 2.5) is None
    assert policy.on_status(STATUS.PHASE_SETUP, 1, 19.1) == Segment(SegmentKind.PASS, 1, 19.1)
    assert policy.on_status(STATUS.PHASE_PATTERN, 1, 19.2) is None  # same pass, start day kept
    assert policy.current == Segment(SegmentKind.PASS, 1, 19.1)
    assert policy.on_status(STATUS.PHASE_PAUSED, 1, 19.3) is None
    assert policy.on_status(STATUS.PHASE_IDLE, 1, 19.4) == Segment(SegmentKind.CRUISE, 1, 19.4)
    assert policy.on_status(STATUS.PHASE_WAITING, 2, 24.0) is None  # the window of 2 not yet open: cruise
    assert policy.on_status(STATUS.PHASE_SETUP, 2, 35.0) == Segment(SegmentKind.PASS, 2, 35.0)


@given(st.lists(st.tuples(st.sampled_from(sorted(known_phases())), st.integers(1, 40)), min_size=1, max_size=60))
def test_policy_invariants(statuses: list[tuple[int, int]]) -> None:
    """Consecutive segments differ; a pass segment carries its status's number; a cruise the last pass."""
    policy = PassPolicy()
    previous = policy.initial(0.0)
    last_pass = 0
    for day, (phase, number) in enumerate(statuses):
        moved = policy.on_status(phase, number, float(day))
        if phase in in_pass_phases():
            last_pass = number
            expected_key = (SegmentKind.PASS, number)
        else:
            expected_key = (SegmentKind.CRUISE, last_pass)
        assert policy.current is not None and policy.current.key == expected_key
        if moved is not None:
            assert moved.key != previous.key
            previous = moved
        else:
            assert policy.current.key == previous.key


def test_index_round_trip_and_restore(tmp_path: Path) -> None:
    index = CampaignIndex("mvm73", "sim")
    cruise = SegmentEntry.opened(Segment(SegmentKind.CRUISE, 0, 0.0))
    cruise.closed = True
    first = SegmentEntry.opened(Segment(SegmentKind.PASS, 1, 19.25))
    first.topics = {"/ground/agc/x_band": 120}
    first.message_count = 120
    first.repeated_latched = {"/ground/navigation": 1}
    index.upsert(cruise)
    index.upsert(first)
    save_index(tmp_path, index)
    loaded = load_index(tmp_path)
    assert loaded == index
    assert loaded.find((SegmentKind.PASS, 1)) == first and loaded.by_name("cal01_day019") == first
    assert [e.name for e in loaded.passes()] == ["cal01_day019"]
    policy = loaded.restored_policy()
    assert policy.current == Segment(SegmentKind.PASS, 1, 19.25) and policy.last_pass_number == 1
    assert not (tmp_path / ".index.yaml.tmp").exists()


def test_upsert_replaces_by_name() -> None:
    index = CampaignIndex("c", "sim")
    entry = SegmentEntry.opened(Segment(SegmentKind.PASS, 2, 24.0))
    index.upsert(entry)
    index.upsert(passes.with_closed(entry, True))
    assert len(index.segments) == 1 and index.segments[0].closed


@pytest.mark.parametrize(("text", "match"), [
    ("nope: 1\n", "missing top-level key 'hga_campaign_index'"),
    ("hga_campaign_index: {version: 2}\n", "version is 2"),
    ("hga_campaign_index: {version: 1, segments: [{name: a, kind: orbit}]}\n",
     r"segments\[0\].kind: must be 'pass' or 'cruise'"),
    ("hga_campaign_index: {version: 1, segments: [{name: a, kind: pass}]}\n", r"segments\[0\]: missing key"),
    ("hga_campaign_index: [\n", "not valid YAML"),
])
def test_malformed_index_names_file_and_key(tmp_path: Path, text: str, match: str) -> None:
    (tmp_path / "index.yaml").write_text(text)
    with pytest.raises(BagError, match=match):
        load_index(tmp_path)


def test_missing_index_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="no campaign index here"):
        load_index(tmp_path)


def test_days_from_ns() -> None:
    assert passes.days_from_ns(19 * 86400 * 1_000_000_000) == pytest.approx(19.0, abs=1e-12)
