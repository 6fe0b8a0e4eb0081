"""The attitude between its telemetry quanta: limit-cycle angles recovered from where the
quantised telemetry changes value (Section III, "telemetry data resolution error").

The celestial sensors telemeter pitch and yaw to 0.02 deg and roll to 0.03 deg.  Under the
limit cycle the attitude drifts slowly and smoothly (a parabola between jet firings), so
the rounding error of consecutive 1-s records is not white: it is a sawtooth, nearly the
same for the 35-70 s the attitude takes to cross one quantum.  Weighted as white noise of
q^2/12 per sample, as the memo's error model does, it is over-trusted, and the Monte Carlo
shows it: with the quantisation removed the per-parameter bias goes.

Where the telemetry changes value the true angle crosses the boundary between the two
quanta, at a time within the record gap.  Two successive crossings in the same direction
give the drift rate, and the angle at any record after them (before the next change) is the
last boundary plus the rate times the time since it, to the record's own quantum.  That
angle is known to a few microradians, against q/sqrt(12) = 100 microradians.  The quantised
value stands, with its q/sqrt(12), where no such pair exists (the start of the data, a
reversal, a gap), where the line would leave the record's quantum, and within a quantum and a
half of the extremes the telemetry has reached: the dead band's edges lie at or beyond them,
and a jet firing there reverses the drift before any crossing can show it.

Measured on the limit cycle of config/models.yaml (6 x 8,000 s, pitch): with the extremes
guard 14-23 % of the records keep their quantised value, and the recovered ones have
(error / sigma) of rms 0.98, largest 2.5; without it, rms 2.6 and up to 49 at firings.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import islice

from hga_pointing.constants import QUANTISATION_SIGMA


@dataclass(frozen=True)
class Crossing:
    """The telemetered angle changed value: the true angle crossed ``boundary_rad`` at about
    ``time_s`` (the middle of the record gap), going ``direction`` (+1 up, -1 down)."""

    time_s: float
    boundary_rad: float
    direction: int
    gap_s: float


def crossings(times_s: Sequence[float], values_rad: Sequence[float], quantum_rad: float) -> list[Crossing]:
    """Every change of value by one quantum between consecutive records.

    A change by more than one quantum is not a crossing the drift can make between two 1-s
    records (a gap in the data, a jump): it breaks the chain, as an entry with direction 0.
    """
    found: list[Crossing] = []
    for t0, t1, v0, v1 in zip(times_s, islice(times_s, 1, None), values_rad, islice(values_rad, 1, None), strict=False):
        step = (v1 - v0) / quantum_rad
        if -0.5 < step < 0.5:  # abs(step) < 0.5; a NaN step is kept, as a break (direction 0)
            continue
        direction = (1 if step > 0 else -1) if abs(abs(step) - 1.0) < 1e-6 else 0
        found.append(Crossing(0.5 * (t1 + t0), 0.5 * (v1 + v0), direction, t1 - t0))
    return found


def dequantised(times_s: Sequence[float], values_rad: Sequence[float], quantum_rad: float,
                at: Sequence[int], accel_rad_per_s2: float,
                extremes_rad: tuple[float, float] | None = None) -> list[tuple[float, float]]:
    """The angle and its 1-sigma at records ``at`` (indices into the records), from the
    records given (the caller passes those up to the sample's window; a crossing counts for
    a record only if it lies before it).

    The angle at record k, after the last two crossings c1, c2 before it, both in one
    direction and one quantum apart, is b2 + r (t_k - t2) with r = (b2 - b1) / (t2 - t1).
    Its error, with each crossing time uniform within its record gap and the drift's
    curvature at most ``accel_bound_rad_per_s2``: r^2 ((1 + u)^2 sigma_t2^2 + u^2 sigma_t1^2)
    plus (a (t_k - t1)(t_k - t2) / 2)^2, u = (t_k - t2) / (t2 - t1).  Otherwise, or if that
    angle leaves the record's quantum, the record's own value and q / sqrt(12).
    """
    out: list[tuple[float, float]] = []
    fallback_sigma = quantum_rad * QUANTISATION_SIGMA
    chain = crossings(times_s, values_rad, quantum_rad)

    def inside(value: float) -> bool:
        # The jets fire at the dead band's edges, the extremes the telemetry has reached: a
        # firing reverses the drift unseen, so the line is not followed within a quantum of them.
        if extremes_rad is None:
            return True
        return extremes_rad[0] + 1.5 * quantum_rad <= value <= extremes_rad[1] - 1.5 * quantum_rad
    for k in at:
        value, time = values_rad[k], times_s[k]
        before = [c for c in chain if c.time_s < time]
        result = (value, fallback_sigma)
        if len(before) >= 2:
            c1, c2 = before[-2], before[-1]
            adjacent = abs(abs(c2.boundary_rad - c1.boundary_rad) / quantum_rad - 1.0) < 1e-6
            if c1.direction == c2.direction != 0 and adjacent and c2.time_s > c1.time_s and inside(value):
                rate = (c2.boundary_rad - c1.boundary_rad) / (c2.time_s - c1.time_s)
                estimate = c2.boundary_rad + rate * (time - c2.time_s)
                if abs(estimate - value) <= 0.5 * quantum_rad:
                    u = (time - c2.time_s) / (c2.time_s - c1.time_s)
                    timing = rate**2 * ((1.0 + u) ** 2 * (c2.gap_s * QUANTISATION_SIGMA) ** 2
                                        + u**2 * (c1.gap_s * QUANTISATION_SIGMA) ** 2)
                    curvature = 0.5 * abs(accel_rad_per_s2) * (time - c1.time_s) * (time - c2.time_s)
                    result = (estimate, math.sqrt(timing + curvature**2))
        out.append(result)
    return out


__all__ = ["Crossing", "crossings", "dequantised"]
