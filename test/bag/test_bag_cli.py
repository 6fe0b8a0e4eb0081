"""hga-bag info / check / recover on whole, unclosed and campaign directories."""

from __future__ import annotations

from pathlib import Path

import pytest
from bag_factories import DAY_NS, NS, agc_cdr, status_cdr

from hga_pointing import topics
from hga_pointing.bag.recorder import CampaignRecorder
from hga_pointing.bag.split_file import TopicSpec
from hga_pointing.bag.writer import BagWriter
from hga_pointing.cli.bag import EXIT_ERROR, EXIT_OK, EXIT_PROBLEMS, format_time, main

START_NS = 19 * DAY_NS


def agc_bag(directory: Path, spec: TopicSpec, count: int, close: bool) -> Path:
    writer = BagWriter(directory).open()
    writer.add_topic(spec)
    for sequence in range(1, count + 1):
        writer.write(spec.name, START_NS + sequence * NS, agc_cdr(sequence, START_NS + sequence * NS))
    writer.flush()
    writer.close() if close else writer.abandon()
    return directory


def test_check_passes_a_whole_bag(tmp_path: Path, agc_spec: TopicSpec, capsys: pytest.CaptureFixture[str]) -> None:
    bag = agc_bag(tmp_path / "b", agc_spec, 8, close=True)
    assert main(["check", str(bag)]) == EXIT_OK
    assert "ok (8 messages, 1 topics decoded)" in capsys.readouterr().out
    assert main(["info", str(bag)]) == EXIT_OK
    out = capsys.readouterr().out
    assert "[closed]" in out and "/ground/agc/x_band" in out and "reliable/volatile" in out


def test_tools_say_an_unclosed_bag_was_not_closed(tmp_path: Path, agc_spec: TopicSpec,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    bag = agc_bag(tmp_path / "b", agc_spec, 8, close=False)
    assert main(["check", str(bag)]) == EXIT_PROBLEMS
    err = capsys.readouterr().err
    assert "DAMAGED or NOT CLOSED" in err and "the recorder did not close this bag" in err
    assert main(["info", str(bag)]) == EXIT_OK
    captured = capsys.readouterr()
    assert "[NOT CLOSED]" in captured.out and "8 messages are readable before the damage" in captured.out
    assert "NOT CLOSED" in captured.err
    assert main(["recover", str(bag), str(tmp_path / "fixed")]) == EXIT_OK
    assert "wrote" in capsys.readouterr().out
    assert main(["check", str(tmp_path / "fixed")]) == EXIT_OK


def test_campaign_directory_lists_its_passes(tmp_path: Path, agc_spec: TopicSpec, status_spec: TopicSpec,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    recorder = CampaignRecorder(tmp_path / "mvm73", "mvm73")
    recorder.add_topic(agc_spec)
    recorder.add_topic(status_spec)
    recorder.record(topics.STATUS.name, status_cdr(1, START_NS, 3, 4), START_NS)
    recorder.record(agc_spec.name, agc_cdr(1, START_NS + NS), START_NS + NS)
    recorder.close()
    assert main(["info", str(tmp_path / "mvm73")]) == EXIT_OK
    out = capsys.readouterr().out
    assert "cal04_day019" in out and "pass" in out and "closed" in out
    assert main(["check", str(tmp_path / "mvm73")]) == EXIT_OK


def test_no_bag_is_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", str(tmp_path / "none")]) == EXIT_ERROR
    assert "no such bag" in capsys.readouterr().err


def test_times_for_people() -> None:
    assert format_time(START_NS, "sim") == "day 19.00000 (1641600.000 s)"
    assert format_time(1_700_000_000 * NS, "wall").startswith("2023-11-14T22:13:20")
