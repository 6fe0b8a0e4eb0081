"""The calibration node's bookkeeping (hga_pointing/sequencing/shell_state.py) survives the state file."""

from __future__ import annotations

import json

import pytest

from hga_pointing.sequencing.shell_state import ShellState


def test_the_bookkeeping_comes_back_from_the_state_file_as_it_was() -> None:
    book = ShellState()
    first = book.new_token()
    book.goal_tokens["boom"] = first
    book.goals_out[first] = ["boom", book.goal_uuid(first), {"axis": 0, "mode": 1, "steps": 4}]
    book.results.append(("dish", 7, False, "out of range"))
    book.results_applied, book.sequence["estimate"] = 3, 12
    book.frontier["/ground/agc/x_band"] = 1_641_489_000_000_000
    again = ShellState.from_dict(json.loads(json.dumps(book.to_dict())))
    assert again == book
    # The same goal gets the same UUID in the restarted node; another token or campaign, another.
    assert again.goal_uuid(first) == book.goal_uuid(first)
    assert len({book.goal_uuid(1), book.goal_uuid(2), ShellState().goal_uuid(1)}) == 3
    assert again.new_token() == first + 1


def test_a_damaged_bookkeeping_is_refused() -> None:
    state = ShellState().to_dict()
    state["session"] = "not a uuid"
    with pytest.raises(ValueError):
        ShellState.from_dict(state)
    state = ShellState().to_dict()
    del state["frontier"]
    with pytest.raises(KeyError):
        ShellState.from_dict(state)


def test_an_abandoned_goal_is_kept_for_its_result_but_never_sent_again() -> None:
    book = ShellState()
    boom, dish = book.new_token(), book.new_token()
    book.goal_tokens.update({"boom": boom, "dish": dish})
    book.goals_out.update({boom: ["boom", book.goal_uuid(boom), {"axis": 0}],
                           dish: ["dish", book.goal_uuid(dish), {"axis": 1}]})
    book.abandon(("boom",))
    assert book.goal_tokens == {"dish": dish}
    assert book.goals_out[boom][2] is None and book.goals_out[dish][2] == {"axis": 1}
    assert ShellState.from_dict(json.loads(json.dumps(book.to_dict()))) == book
