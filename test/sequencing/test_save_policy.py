"""The calibration node's save policy: what is saved at once, what waits, and the CPU bound."""

from __future__ import annotations

import pytest

from hga_pointing.sequencing.save_policy import SavePolicy


def _saved(policy: SavePolicy, wall_s: float, cost_s: float = 0.001, seq: object = "s0", samples: object = 0,
           inputs: object = 0) -> None:
    assert policy.due(seq, samples, inputs, wall_s)
    policy.saved(seq, samples, inputs, wall_s, cost_s)


def test_first_state_is_saved_and_an_unchanged_one_never_is() -> None:
    policy = SavePolicy()
    _saved(policy, 0.0)
    assert not policy.due("s0", 0, 0, 1.0e6)


def test_a_sequencer_change_is_saved_at_once_whatever_the_last_save_cost() -> None:
    policy = SavePolicy()
    _saved(policy, 0.0, cost_s=5.0)
    assert policy.due("s1", 0, 0, 0.001)


@pytest.mark.parametrize(("samples", "inputs", "period_s"), [(1, 0, 0.1), (0, 7, 0.5), (1, 7, 0.1)])
def test_samples_wait_their_period_and_inputs_alone_theirs(samples: int, inputs: int, period_s: float) -> None:
    policy = SavePolicy(sample_period_s=0.1, inputs_period_s=0.5, cpu_share=0.1)
    _saved(policy, 10.0, cost_s=0.001)
    assert not policy.due("s0", samples, inputs, 10.0 + 0.99 * period_s)
    assert policy.due("s0", samples, inputs, 10.0 + 1.01 * period_s)


def test_an_expensive_save_stretches_the_periods_to_the_cpu_share() -> None:
    """A save of 0.2 s with a 10 % share: the next one for samples waits 2 s, not 0.1 s."""
    policy = SavePolicy(sample_period_s=0.1, inputs_period_s=0.5, cpu_share=0.1)
    _saved(policy, 0.0, cost_s=0.2)
    assert not policy.due("s0", 1, 1, 1.99)
    assert policy.due("s0", 1, 1, 2.01)


def test_saving_whenever_due_stays_within_the_cpu_share() -> None:
    """Samples change at every 10-ms call; each save costs 30 ms: at most 10 % of wall time saving."""
    policy = SavePolicy(sample_period_s=0.1, inputs_period_s=0.5, cpu_share=0.1)
    wall_s, busy_s, saves = 0.0, 0.0, 0
    for k in range(10_000):
        if policy.due("s0", k, k, wall_s):
            policy.saved("s0", k, k, wall_s, 0.03)
            busy_s += 0.03
            wall_s += 0.03
            saves += 1
        wall_s += 0.01
    assert saves > 10
    assert busy_s / wall_s <= 0.1 + 1e-9
