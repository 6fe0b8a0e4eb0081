"""When the calibration node saves its state file (pure; the node only asks).

Three kinds of change, three urgencies:

* the sequencer's state (schedule position, commands in flight): at once,
  so that a restarted node neither repeats nor forgets a command;
* new samples (accepted, rejected or processed): at most every
  ``sample_period_s`` of wall time;
* only the open pass's input buffers: at most every ``inputs_period_s``.

Both periods stretch so that saving takes at most ``cpu_share`` of the
node's wall time: after a save that took d seconds the next one for samples
or inputs waits at least d / cpu_share.  The state grows while a node lags a
fast clock, and at 360x the X-band AGC alone arrives 72 times a wall second;
saving on every sample then cost more CPU than the estimator and the node
fell ever further behind.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

SAVE_PERIOD_WALL_S = 0.5
"""Wall seconds between two saves of the open pass's input buffers alone."""
SAMPLE_SAVE_PERIOD_WALL_S = 0.1
"""Wall seconds between two saves for new samples."""
SAVE_CPU_SHARE = 0.1
"""At most this share of the node's wall time goes into saving."""


@dataclass
class SavePolicy:
    """Decides whether a save is due, and remembers what the last one held."""

    sample_period_s: float = SAMPLE_SAVE_PERIOD_WALL_S
    inputs_period_s: float = SAVE_PERIOD_WALL_S
    cpu_share: float = SAVE_CPU_SHARE
    _sequencer: Any = field(default=None, init=False)
    _samples: Any = field(default=None, init=False)
    _inputs: Any = field(default=None, init=False)
    _saved_wall_s: float = field(default=-math.inf, init=False)
    _cost_s: float = field(default=0.0, init=False)

    def due(self, sequencer: Any, samples: Any, inputs: Any, wall_s: float) -> bool:
        """True if a state with these markers, at wall time ``wall_s``, is to be saved now."""
        if sequencer != self._sequencer:
            return True
        since_s = wall_s - self._saved_wall_s
        backoff_s = self._cost_s / self.cpu_share
        if samples != self._samples:
            return since_s >= max(self.sample_period_s, backoff_s)
        if inputs != self._inputs:
            return since_s >= max(self.inputs_period_s, backoff_s)
        return False

    def saved(self, sequencer: Any, samples: Any, inputs: Any, wall_s: float, cost_s: float) -> None:
        """A save of these markers started at ``wall_s`` and took ``cost_s`` seconds."""
        self._sequencer, self._samples, self._inputs = sequencer, samples, inputs
        self._saved_wall_s, self._cost_s = float(wall_s), float(cost_s)
