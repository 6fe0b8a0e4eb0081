"""The ground node's journal (hga_pointing/sequencing/journal.py): numbered, cut-off tolerant, refused when damaged."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hga_pointing.errors import HgaError
from hga_pointing.sequencing.journal import Journal, read_journal

ENTRY = st.dictionaries(st.sampled_from(["in", "step", "goal", "t", "why"]),
                        st.one_of(st.integers(-10**6, 10**6), st.text(max_size=20), st.booleans()), max_size=4)


@settings(max_examples=60, deadline=None)
@given(entries=st.lists(ENTRY, max_size=30), saved=st.integers(0, 30), cut=st.integers(0, 40))
def test_what_was_written_after_the_saved_serial_is_read_back_in_order(tmp_path_factory: pytest.TempPathFactory,
                                                                      entries: list[dict[str, object]], saved: int,
                                                                      cut: int) -> None:
    path = tmp_path_factory.mktemp("journal") / "state.json.journal"
    journal = Journal(path)
    serials = [journal.append(e) for e in entries]
    assert serials == list(range(1, len(entries) + 1))
    read, last, note = read_journal(path, saved)
    assert [{k: v for k, v in r.items() if k != "n"} for r in read] == entries[saved:]
    assert last == max(len(entries), saved) and note == ""
    # A kill in the middle of the last write: that entry did not happen, the others did.
    if entries and cut:
        data = path.read_bytes()
        path.write_bytes(data[:-1 - (cut % max(1, len(data.splitlines()[-1])))])
        read, last, note = read_journal(path, 0)
        assert [r["n"] for r in read] == serials[:-1] and "cut off" in note
    journal.close()


def test_the_journal_empties_after_a_save_and_numbers_on(tmp_path: Path) -> None:
    path = tmp_path / "j"
    journal = Journal(path)
    journal.append({"a": 1})
    journal.append({"a": 2})
    journal.clear()
    assert journal.append({"a": 3}) == 3
    assert read_journal(path, 2)[0] == [{"n": 3, "a": 3}]
    journal.close()
    # A node that continues from serial 3 numbers on from there, in the same file.
    again = Journal(path, 3)
    again.append({"a": 4})
    again.close()
    assert [e["a"] for e in read_journal(path, 0)[0]] == [3, 4]


def test_a_damaged_line_is_refused_with_its_number(tmp_path: Path) -> None:
    path = tmp_path / "j"
    path.write_bytes(b'{"n": 1, "a": 1}\nnot json\n{"n": 3}\n')
    with pytest.raises(HgaError, match=r"j, line 2: not a journal entry"):
        read_journal(path, 0)
    assert read_journal(tmp_path / "missing", 5) == ([], 5, "")
