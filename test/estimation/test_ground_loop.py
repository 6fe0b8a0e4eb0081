"""Tests of the ground's calibration loop (hga_pointing/estimation/ground_loop.py).

The offline campaign drives one :class:`GroundLoop`; a recording subclass
captures every call it makes (inputs, ticks, Slew results), so the same
calls can be replayed into other loops: one built from a world with another
truth (the ground never sees it), and one saved and restored mid-pass (the
calibration node's restart).
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any

import numpy as np
import pytest

from hga_pointing.config import Truth
from hga_pointing.estimation import campaign
from hga_pointing.estimation.ground_loop import EstimateOut, GroundKnowledge, GroundLoop, PassClosed
from hga_pointing.model.error_model import N_PARAMS
from hga_pointing.records import StatusRecord
from hga_pointing.sequencing.actions import Phase, SequencerConfig
from hga_pointing.sim.world import WorldConfig

SHORT = SequencerConfig(shortened_points=4, shortened_dwell_s=120.0)


class RecordingLoop(GroundLoop):
    """A GroundLoop that keeps every call made to it, in order."""

    calls: list[tuple[str, tuple[Any, ...]]]

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.calls = []
        self.outputs: list[Any] = []

    def feed_nav(self, record):  # type: ignore[no-untyped-def]
        self.calls.append(("feed_nav", (record,)))
        return super().feed_nav(record)

    def feed_attitude(self, record):  # type: ignore[no-untyped-def]
        self.calls.append(("feed_attitude", (record,)))
        super().feed_attitude(record)

    def feed_gimbal(self, record, wall_s=None):  # type: ignore[no-untyped-def]
        self.calls.append(("feed_gimbal", (record,)))
        super().feed_gimbal(record, wall_s)

    def feed_agc(self, record, wall_s=None):  # type: ignore[no-untyped-def]
        self.calls.append(("feed_agc", (record,)))
        super().feed_agc(record, wall_s)

    def command_finished(self, axis, success, reason=""):  # type: ignore[no-untyped-def]
        self.calls.append(("command_finished", (axis, success, reason)))
        super().command_finished(axis, success, reason)

    def tick(self, now_s, **kwargs):  # type: ignore[no-untyped-def]
        self.calls.append(("tick", (now_s,)))
        out = super().tick(now_s, **kwargs)
        self.outputs.extend(out)
        return out


def _replay(loop: GroundLoop, calls: list[tuple[str, tuple[Any, ...]]]) -> list[Any]:
    outputs: list[Any] = []
    for name, args in calls:
        result = getattr(loop, name)(*args)
        if name == "tick":
            outputs.extend(result)
    return outputs


@pytest.fixture(scope="module")
def recorded(world: WorldConfig) -> tuple[campaign.CampaignRun, RecordingLoop]:
    """Two shortened calibrations of the offline campaign, every loop call recorded."""
    made: list[RecordingLoop] = []

    def factory(*args: Any, **kwargs: Any) -> RecordingLoop:
        made.append(RecordingLoop(*args, **kwargs))
        return made[-1]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(campaign, "GroundLoop", factory)
        run = campaign.run_offline(world, SHORT, max_calibrations=2)
    return run, made[0]


def _finals(outputs: list[Any]) -> list[PassClosed]:
    return [o for o in outputs if isinstance(o, PassClosed)]


def test_the_ground_knows_no_truth(world: WorldConfig) -> None:
    knowledge = GroundKnowledge.of(world)
    assert {f.name for f in dataclasses.fields(knowledge)} == {"mounting", "prior_mean", "prior_cov", "schedule",
                                                                "models"}
    other = world.with_truth(Truth(np.full(N_PARAMS, 1e-3), {}, 1.0)).with_seed(99)
    assert GroundKnowledge.of(other).mounting == knowledge.mounting
    assert GroundKnowledge.of(other).schedule == knowledge.schedule


def test_the_campaign_reports_what_the_loop_closed(recorded: tuple[campaign.CampaignRun, RecordingLoop]) -> None:
    run, loop = recorded
    closed = _finals(loop.outputs)
    assert [c.result.plan.number for c in closed] == [c["number"] for c in run.calibrations] == [1, 2]
    for c, rep in zip(closed, run.calibrations, strict=True):
        assert c.inputs_complete
        assert c.result.samples_used == rep["samples_used"] >= 3 * SHORT.shortened_points
    # One status per tick, each the sequencer's, numbered from 1.
    statuses = [o for o in loop.outputs if isinstance(o, StatusRecord)]
    assert len(statuses) == sum(1 for name, _ in loop.calls if name == "tick")
    assert [s.sequence for s in statuses] == list(range(1, len(statuses) + 1))
    # Every pass publishes its prior (no samples), live estimates, and one final estimate.
    estimates = [o for o in loop.outputs if isinstance(o, EstimateOut)]
    for number in (1, 2):
        mine = [e for e in estimates if e.calibration_number == number]
        assert mine[0].samples_used == 0 and not mine[0].final
        assert [e.final for e in mine].count(True) == 1 and mine[-1].final
        assert len(mine) >= 2 + SHORT.shortened_points - 1


def test_the_same_inputs_give_the_same_answer_whatever_the_truth(
        world: WorldConfig, recorded: tuple[campaign.CampaignRun, RecordingLoop]) -> None:
    _, loop = recorded
    other = world.with_truth(Truth(np.zeros(N_PARAMS), {}, 1.0))
    replayed = _finals(_replay(GroundLoop(GroundKnowledge.of(other), SHORT, 2), loop.calls))
    for a, b in zip(_finals(loop.outputs), replayed, strict=True):
        assert np.array_equal(a.result.mean, b.result.mean)
        assert np.array_equal(a.result.cov, b.result.cov)


Calls = list[tuple[str, tuple[Any, ...]]]


def _restored_at(world: WorldConfig, calls: Calls, cut: int) -> tuple[GroundLoop, GroundLoop, list[Any]]:
    """A loop given the calls up to ``cut`` (a tick), saved as the node saves it (JSON), restored in
    a new loop and given the calls after it: the two loops, and the second one's outputs."""
    first = GroundLoop(GroundKnowledge.of(world), SHORT, 2)
    _replay(first, calls[:cut + 1])
    state = json.loads(json.dumps(first.to_state_dict(calls[cut][1][0])))
    second = GroundLoop(GroundKnowledge.of(world), SHORT, 2)
    second.restore(state)
    return first, second, _replay(second, calls[cut + 1:])


@pytest.mark.parametrize("fraction", [0.15, 0.5, 0.8])
def test_a_loop_saved_and_restored_mid_campaign_continues(
        world: WorldConfig, recorded: tuple[campaign.CampaignRun, RecordingLoop], fraction: float) -> None:
    """The node's restart: the state file written at a tick, read by a new loop, which is
    then given the inputs from there on: it gives the uninterrupted answer to the last bit,
    cut in a pattern or between two calibrations."""
    _, loop = recorded
    ticks = [k for k, (name, _) in enumerate(loop.calls) if name == "tick"]
    cut = ticks[int(fraction * len(ticks))]
    first, second, outputs = _restored_at(world, loop.calls, cut)
    finals = _finals(outputs)
    straight = _finals(loop.outputs)
    done_before = first.ground.calibrations_done
    assert [c.result.plan.number for c in finals] == [c.result.plan.number for c in straight[done_before:]]
    assert second.ground.calibrations_done == 2
    for a, b in zip(straight[done_before:], finals, strict=True):
        # The state holds every accepted and pending sample: nothing differs.
        assert a.result.samples_used == b.result.samples_used
        assert np.array_equal(a.result.mean, b.result.mean)
        assert np.array_equal(a.result.cov, b.result.cov)


def test_a_restart_while_waiting_for_a_pass_changes_no_bit(
        world: WorldConfig, recorded: tuple[campaign.CampaignRun, RecordingLoop]) -> None:
    """Cut in WAITING, up to the tick before each pass opens: the state holds the navigation
    product in effect and the last gimbal telemetry, so the restored loop opens the pass at
    the same tick with the same product and ends on the uninterrupted answers exactly."""
    _, loop = recorded
    probe = GroundLoop(GroundKnowledge.of(world), SHORT, 2)
    waiting: list[int] = []
    opened: list[int] = []
    for k, (name, args) in enumerate(loop.calls):
        getattr(probe, name)(*args)
        if name == "tick":
            if probe.sequencer.phase is Phase.WAITING:
                waiting.append(k)
            elif waiting and (not opened or opened[-1] < waiting[-1]):
                opened.append(waiting[-1])  # the last WAITING tick before this calibration began
    assert len(opened) == 2 and probe.nav is not None
    cuts = sorted({*opened, *[k for k in waiting if k < opened[0]][-3:], *waiting[:: max(1, len(waiting) // 4)]})
    straight = _finals(loop.outputs)
    for cut in cuts:
        _, second, outputs = _restored_at(world, loop.calls, cut)
        finals = _finals(outputs)
        done_before = len(straight) - len(finals)
        assert [c.result.plan.number for c in finals] == [c.result.plan.number for c in straight[done_before:]], cut
        for a, b in zip(straight[done_before:], finals, strict=True):
            assert (a.result.samples_used, a.result.samples_rejected) == \
                (b.result.samples_used, b.result.samples_rejected), cut
            assert np.array_equal(a.result.mean, b.result.mean), cut
            assert np.array_equal(a.result.cov, b.result.cov), cut


def test_a_restart_anywhere_in_a_pattern_or_its_reduction_changes_no_bit(
        world: WorldConfig, recorded: tuple[campaign.CampaignRun, RecordingLoop]) -> None:
    """Lockstep's restart of the calibration node: no sim time passes while it is down, so cut at
    any tick of the pattern or the reduction, the restored loop ends on the uninterrupted answer
    exactly.  (A restart during the set-up slews or the acquisition search starts the calibration
    again, by design: the backlash state is re-established, Fig. 7.)"""
    _, loop = recorded
    probe = GroundLoop(GroundKnowledge.of(world), SHORT, 2)
    cuts = []
    for k, (name, args) in enumerate(loop.calls):
        getattr(probe, name)(*args)
        if (name == "tick" and probe.ground.calibrations_done == 0
                and probe.sequencer.phase in (Phase.PATTERN, Phase.REDUCING)):
            cuts.append(k)
    assert len(cuts) > 500  # the pattern of calibration 1, and the ticks it waits for its last inputs
    straight = _finals(loop.outputs)
    for cut in cuts[:: len(cuts) // 8]:
        _, _, outputs = _restored_at(world, loop.calls, cut)
        finals = _finals(outputs)
        assert [c.result.plan.number for c in finals] == [c.result.plan.number for c in straight]
        for a, b in zip(straight, finals, strict=True):
            assert (a.result.samples_used, a.result.samples_rejected) == \
                (b.result.samples_used, b.result.samples_rejected), cut
            assert np.array_equal(a.result.mean, b.result.mean), cut
            assert np.array_equal(a.result.cov, b.result.cov), cut
