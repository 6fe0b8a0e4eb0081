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
    book.frontier["/ground/agc/x_band"] = [1_641_489_000_000_000, 17]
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


def test_a_message_handed_over_again_or_resent_is_taken_once_and_a_stale_one_goes_on_to_the_checks() -> None:
    book, agc = ShellState(), "/ground/agc/x_band"
    assert not book.taken_already(agc, 100, 1)
    assert book.taken_already(agc, 100, 1)  # the same message again (a latched topic's last one)
    assert not book.taken_already(agc, 200, 2)
    # Stale or repeated sequences are new messages: the stream monitors judge them, not this.
    assert not book.taken_already(agc, 150, 9) and not book.taken_already(agc, 300, 2)
    assert book.frontier[agc] == [300, 2]
    # Resent to a restarted node (or held while it recovers): taken already unless newer.
    assert book.taken_already(agc, 300, 2, resent=True) and book.taken_already(agc, 250, 3, resent=True)
    assert not book.taken_already(agc, 400, 4, resent=True)
