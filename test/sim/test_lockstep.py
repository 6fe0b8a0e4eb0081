"""Lockstep time's two sides (hga_pointing/sim/lockstep.py): a participant's gate and the clock's barrier."""

from __future__ import annotations

import json
import math

import pytest

from hga_pointing.sim.clock import MissionClock
from hga_pointing.sim.lockstep import (
    COUNTED,
    SETTLING,
    SLEW_GOAL,
    UNMATCHED,
    LockstepBarrier,
    Pace,
    Step,
    StepGate,
    bin_start_due,
    channel_state,
)

TM = "/spacecraft/aps/telemetry"


def test_a_step_runs_only_once_every_message_sent_before_it_has_arrived() -> None:
    gate = StepGate([TM, SLEW_GOAL])
    assert gate.announce(Step(1, 100.0, {}))
    assert gate.ready()
    assert gate.take().time_s == 100.0
    # Step 2 announces 1 telemetry message and 2 goals sent during step 1.
    assert gate.announce(Step(2, 101.0, {TM: 1, SLEW_GOAL: 2}))
    assert not gate.ready() and gate.missing() == {TM: 1, SLEW_GOAL: 2}
    gate.receive(TM)
    gate.receive(SLEW_GOAL)
    assert gate.missing() == {SLEW_GOAL: 1}
    gate.receive("/not/consumed")
    assert not gate.ready()
    gate.receive(SLEW_GOAL)
    assert gate.ready()
    step = gate.take()
    # While it runs, what was due is still known (the APS applies that many goals).
    assert step.index == 2 and gate.due(SLEW_GOAL) == 2 and gate.current == step
    # A step seen again (the latched topic redelivered) does not run twice.
    assert not gate.announce(Step(2, 101.0, {TM: 1, SLEW_GOAL: 2}))
    assert gate.steps == 2


def test_a_node_that_joins_late_starts_even_with_the_graph() -> None:
    gate = StepGate([TM])
    gate.receive(TM)  # one message that arrived before its first step
    assert gate.announce(Step(40, 140.0, {TM: 39}))
    assert gate.ready()  # it cannot wait for the 38 messages sent before it started
    gate.take()
    gate.announce(Step(41, 141.0, {TM: 40}))
    assert gate.missing() == {TM: 1}
    gate.receive(TM)
    assert gate.ready()


def test_the_clock_waits_for_every_participant() -> None:
    barrier = LockstepBarrier(required=["aps_emulator", "calibration"])
    assert not barrier.complete(1)  # nobody yet
    barrier.answer("/aps_emulator", "a", 1, {TM: 1})
    assert barrier.waiting_for(1) == ["calibration"]
    assert not barrier.complete(1)
    barrier.answer("/calibration", "c", 1, {SLEW_GOAL: 1})
    assert barrier.waiting_for(1) == []
    assert barrier.complete(1)
    assert barrier.totals == {TM: 1, SLEW_GOAL: 1}
    # Counts grow by what each node sent since its last answer.
    barrier.answer("/aps_emulator", "a", 2, {TM: 2})
    assert barrier.totals[TM] == 2 and barrier.waiting_for(2) == ["calibration"]


def test_a_restarted_participant_counts_afresh_and_a_leaving_one_is_not_waited_for() -> None:
    barrier = LockstepBarrier()
    barrier.answer("aps_emulator", "first", 5, {TM: 100})
    barrier.answer("aps_emulator", "second", 6, {TM: 1})  # restarted: its counter began at 0
    assert barrier.totals[TM] == 101 and barrier.restarts == 1
    barrier.answer("navigation", "n", 6, {})
    barrier.answer("navigation", "n", 0, {}, leaving=True)
    assert barrier.waiting_for(7) == ["aps_emulator"]
    assert list(barrier.participants) == ["aps_emulator"]


@pytest.mark.parametrize(("jump", "expected", "jumped"), [
    (None, 101.0, False), (100.5, 101.0, False), (101.0, 101.0, False), (5000.0, 5000.0, True),
    (math.nan, 101.0, False), (1e9, 9000.0, True)])
def test_the_next_step_is_a_jump_only_beyond_the_next_second(jump: float | None, expected: float,
                                                            jumped: bool) -> None:
    clock = MissionClock(now_s=100.0, step_s=1.0, end_s=9000.0)
    assert clock.advance(jump) is jumped
    assert clock.now_s == expected


def test_a_binned_product_is_due_at_the_first_step_of_each_bin_whenever_the_node_started() -> None:
    starts = [95.0, 96.0, 99.5, 100.0, 101.0, 109.9, 110.2, 5000.3]
    due = [t for k, t in enumerate(starts) if bin_start_due(t, starts[k - 1] if k else None, 10.0)]
    assert due == [95.0, 100.0, 110.2, 5000.3]


def test_a_step_can_give_up_on_messages_that_never_come() -> None:
    gate = StepGate([TM])
    gate.announce(Step(1, 1.0, {}))
    gate.take()
    gate.announce(Step(2, 2.0, {TM: 3}))
    gate.receive(TM)
    assert gate.forgive() == {TM: 2}
    assert gate.ready() and gate.forgiven == {TM: 2}
    gate.take()
    gate.announce(Step(3, 3.0, {TM: 4}))
    assert gate.missing() == {TM: 1}  # the next message is waited for again


def test_a_channel_not_yet_matched_is_not_waited_for_and_is_counted_once_it_is() -> None:
    gate = StepGate([TM])
    gate.announce(Step(1, 1.0, {}))
    gate.take()
    # The node's reader has not matched the sender yet: 5 messages it will never get.
    assert gate.announce(Step(2, 2.0, {TM: 5}), uncounted=[TM])
    assert gate.ready()
    gate.take()
    # Matched for long enough now: the next message sent is waited for.
    gate.announce(Step(3, 3.0, {TM: 6}))
    assert gate.missing() == {TM: 1}
    gate.receive(TM)
    assert gate.ready()


def test_a_message_of_the_step_that_arrives_before_the_step_is_not_counted_as_sent_before_it() -> None:
    """The navigation product of a jump's step reached a late-joining ground before the step
    itself; counted as one sent before the step, it left the ground waiting, at the next
    product, for a message that was never missing (the graph stood 30 s wall)."""
    gate = StepGate([TM])
    gate.announce(Step(1, 9.0, {TM: 3}))
    gate.take()
    gate.receive(TM, stamp_s=10.0)  # the sender ran step 10 s first: its message overtakes the step
    # The step's time is a float, the stamp whole nanoseconds: they are the same time.
    assert gate.announce(Step(2, 10.0 + 4e-10, {TM: 3}), uncounted=[TM])
    gate.take()
    # Counted from now on: the message stamped 10 s is the one the next step announces.
    gate.announce(Step(3, 11.0, {TM: 4}))
    assert gate.ready()
    gate.take()
    gate.announce(Step(4, 12.0, {TM: 5}))
    assert gate.missing() == {TM: 1}
    gate.receive(TM, stamp_s=11.0)
    assert gate.ready()


def test_an_early_message_is_told_from_the_stamps_not_from_the_order_of_arrival() -> None:
    gate = StepGate([TM])
    gate.receive(TM, stamp_s=4.0)  # sent before the node's first step: counted before it
    gate.receive(TM, stamp_s=5.0)  # sent in the first step itself
    gate.announce(Step(7, 5.0, {TM: 40}))
    gate.take()
    gate.announce(Step(8, 6.0, {TM: 41}))
    assert gate.ready()  # the message stamped 5 s is the one step 8 announces
    gate.take()
    gate.announce(Step(9, 7.0, {TM: 42}))
    assert gate.missing() == {TM: 1}


def test_forgiving_some_channels_leaves_the_others_waited_for() -> None:
    """A writer that has not matched this node yet: its messages are given up, and only
    theirs; the next step waits for its messages again."""
    nav = "/ground/navigation"
    gate = StepGate([TM, nav])
    gate.announce(Step(1, 1.0, {}))
    gate.take()
    gate.announce(Step(2, 2.0, {TM: 1, nav: 1}))
    assert gate.forgive([TM]) == {TM: 1}
    assert gate.missing() == {nav: 1} and gate.forgiven == {TM: 1}
    gate.receive(nav)
    assert gate.ready()
    gate.take()
    gate.announce(Step(3, 3.0, {TM: 2, nav: 1}))
    assert gate.missing() == {TM: 1}


def test_a_topic_is_counted_once_its_writer_has_matched_this_reader_too() -> None:
    settle, writer = 0.5, 1.0

    def state(matched: float | None, heard: float | None, now: float = 10.0) -> str:
        return channel_state(matched, heard, now, settle, writer)

    assert state(None, None) == UNMATCHED  # no writer matched
    assert state(None, 9.0) == UNMATCHED  # heard once, but the writer has gone
    assert state(9.8, 9.9) == SETTLING  # matched 0.2 s ago: a step waits
    # Matched long enough on the reader's side, nothing heard since: the writer may not have
    # matched this reader yet; a step waits, until the writer's side must have matched too.
    assert state(9.3, None) == SETTLING
    assert state(9.3, 9.2) == SETTLING  # heard from the writer before this match
    assert state(9.0, None) == COUNTED
    assert state(9.3, 9.3) == state(9.3, 9.9) == COUNTED  # heard since: the writer has matched
    # A writer known to be behind (a step waited for its messages, none came) is not waited for.
    assert channel_state(9.0, None, 10.0, settle, writer, writer_behind=True) == UNMATCHED


def _paced_steps(due, stepped, period: float, lag_s: float, seconds: float) -> int:  # noqa: ANN001
    """Steps a capped clock sends in ``seconds``: the answers to a step come ``lag_s`` after it, and
    the clock sends the next one when they come, if due, or else at the first check of its timer
    that finds it due; the timer's checks jitter by +-0.3 of a period about the period's multiples."""
    sent, steps, k = 0.0, 1, 0
    stepped(sent)
    while True:
        answered = sent + lag_s
        if due(answered):
            sent = answered
        else:
            while True:
                k += 1
                check = k * period + (0.3 if k % 2 else -0.3) * period
                if check >= answered and due(check):
                    break
            sent = check
        if sent > seconds:
            return steps
        stepped(sent)
        steps += 1


def test_the_speed_cap_keeps_its_average_rate_when_its_timer_jitters() -> None:
    """Capped at 60 steps per wall second, a graph that answers in a fifth of a period runs at 60:
    the steps follow an ideal schedule.  Spacing each step a period from the last one, a timer check
    that comes a little early finds it not due and the step waits a whole period more (a 60x
    campaign ran at 39x that way)."""
    period = 1.0 / 60.0
    pace = Pace(period)
    assert _paced_steps(pace.due, pace.stepped, period, 0.2 * period, 10.0) / 10.0 == pytest.approx(60.0, rel=0.02)
    last = [0.0]
    from_the_last = _paced_steps(lambda now: now - last[0] >= period, lambda now: last.__setitem__(0, now),
                                 period, 0.2 * period, 10.0)
    assert from_the_last / 10.0 < 45.0


def test_the_speed_cap_never_bursts_more_than_its_slack_after_a_hold() -> None:
    pace = Pace(0.01, slack_s=0.1)
    pace.stepped(0.0)
    assert not pace.due(0.005) and pace.due(0.01)
    pace.stepped(5.0)  # the graph held for 5 s
    burst = 0
    now = 5.0
    while pace.due(now):
        pace.stepped(now)
        burst += 1
    assert burst == 10  # 0.1 s of slack at 100 steps/s, then one step per period again
    assert not pace.due(now) and pace.due(now + 0.01)
    assert Pace(0.0).due(0.0)


def _run_steps(gate: StepGate, stream: list[tuple[str, object]]) -> list[tuple[int, dict[str, int]]]:
    """Feed ``stream`` (("recv", channel) or ("step", Step)) to ``gate``; the steps run, with what was due."""
    ran = []
    for kind, item in stream:
        if kind == "recv":
            gate.receive(str(item))
        else:
            assert isinstance(item, Step)
            gate.announce(item)
        while gate.ready():
            step = gate.take()
            ran.append((step.index, {c: gate.due(c) for c in gate.received}))
    return ran


STREAM: list[tuple[str, object]] = [
    ("step", Step(1, 100.0, {})), ("recv", TM), ("recv", TM),
    ("step", Step(2, 101.0, {TM: 2, SLEW_GOAL: 1})), ("recv", SLEW_GOAL), ("recv", TM),
    ("step", Step(3, 102.0, {TM: 3, SLEW_GOAL: 1})), ("recv", TM), ("recv", SLEW_GOAL),
    ("step", Step(4, 103.0, {TM: 4, SLEW_GOAL: 2})), ("recv", TM),
    ("step", Step(5, 104.0, {TM: 5, SLEW_GOAL: 2})),
]


@pytest.mark.parametrize("cut", range(1, len(STREAM)))
def test_a_gate_restored_from_its_state_runs_the_rest_as_the_uninterrupted_one(cut: int) -> None:
    whole = StepGate([TM, SLEW_GOAL])
    expected = _run_steps(whole, STREAM)
    assert [index for index, _ in expected] == [1, 2, 3, 4, 5]
    first = StepGate([TM, SLEW_GOAL])
    before = _run_steps(first, STREAM[:cut])
    # The state goes through JSON, as in the state file; a step pending at the cut is announced again.
    second = StepGate([TM, SLEW_GOAL])
    second.restore(json.loads(json.dumps(first.to_state())))
    assert second.pending is None and second.received == first.received
    pending = first.pending
    rest = ([("step", pending)] if pending is not None else []) + STREAM[cut:]
    assert before + _run_steps(second, rest) == expected


def test_the_last_step_run_reopened_is_announced_again_and_runs_at_once() -> None:
    gate = StepGate([TM])
    _run_steps(gate, STREAM[:3])
    gate.announce(Step(2, 101.0, {TM: 2}))
    assert gate.take().index == 2
    restored = StepGate([TM])
    restored.restore(gate.to_state())
    assert not restored.announce(Step(2, 101.0, {TM: 2}))  # as the node that ran it: already run
    restored.reopen_last()
    assert restored.announce(Step(2, 101.0, {TM: 2})) and restored.ready()
    assert restored.take().index == 2 and restored.steps == gate.steps + 1
