"""Atomic text files: the old content or the new, and nothing left beside them."""

from __future__ import annotations

from pathlib import Path

from hga_pointing.files import write_text_atomic


def test_a_file_is_replaced_whole_and_leaves_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "state.json"
    assert write_text_atomic(target, "{\"a\": 1}") == target
    write_text_atomic(str(target), "{\"a\": 2}")
    assert target.read_text() == "{\"a\": 2}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["state.json"]
