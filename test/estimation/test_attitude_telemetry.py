"""The attitude recovered between telemetry quanta (estimation/attitude_telemetry.py)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from hga_pointing.constants import PITCH_YAW_TELEMETRY_RESOLUTION_RAD, QUANTISATION_SIGMA
from hga_pointing.estimation.attitude_telemetry import crossings, dequantised
from hga_pointing.model.actuator import quantise

Q = PITCH_YAW_TELEMETRY_RESOLUTION_RAD
BOUND = math.sqrt(3.0) * math.sqrt(2.0)
"""Largest |error| / sigma of the two-crossing line when the drift is straight, to first order
in the crossing-time errors (the estimated rate taken as the true one): each crossing time is
uniform in its gap (at most sqrt(3) sigma), the two combine as |1 + u| + |u| against
sqrt((1 + u)^2 + u^2), at most sqrt(2) times.  :func:`line_bound` is the exact bound."""


def line_bound(time_s: float, c1, c2, true_crossing_s: float, true_period_s: float) -> float:  # noqa: ANN001
    """Largest |error| / sigma of the two-crossing line at ``time_s`` when the drift is straight.

    With the true crossing times T1, T2 (D = T2 - T1, one quantum's drift time), the estimated
    ones t1 = T1 + e1, t2 = T2 + e2 (d = t2 - t1) and r^ = q / d, the line's error is exactly
    r^ (U (e1 - e2) - e2) with U = (t - T2) / D, and its sigma r^ g sqrt((1 + u)^2 + u^2) / sqrt(12)
    with u = (t - t2) / d.  Each e is uniform within its record gap g (|e| <= g / 2), so the
    ratio is at most sqrt(3) (|U| + |1 + U|) / sqrt((1 + u)^2 + u^2): sqrt(6) far out when
    U = u, a little more when the estimated rate r^ is below the true one (d > D)."""
    u = (time_s - c2.time_s) / (c2.time_s - c1.time_s)
    big_u = (time_s - true_crossing_s) / true_period_s
    return math.sqrt(3.0) * (abs(big_u) + abs(1.0 + big_u)) / math.sqrt((1.0 + u) ** 2 + u**2)


def telemetry(truth: np.ndarray) -> list[float]:
    return [quantise(float(x), Q) for x in truth]


@settings(max_examples=60, deadline=None)
@given(rate_urad_per_s=st.floats(3.0, 40.0), sign=st.sampled_from([-1.0, 1.0]),
       phase=st.floats(0.0, 1.0), t0=st.floats(0.0, 1.0))
# Where the estimated rate is below the true one the error passes sqrt(6) sigma (2.4505 here).
@example(rate_urad_per_s=26.828125, sign=1.0, phase=0.375, t0=0.0)
def test_a_straight_drift_is_recovered_within_its_sigma_far_below_the_quantum(
        rate_urad_per_s: float, sign: float, phase: float, t0: float) -> None:
    times = np.arange(0.0, 600.0) + t0
    truth = sign * rate_urad_per_s * 1e-6 * times + phase * Q
    values = telemetry(truth)
    result = dequantised(list(times), values, Q, list(range(len(times))), 0.0)
    recovered = [k for k, (_, s) in enumerate(result) if s < Q * QUANTISATION_SIGMA]
    # The records after the first two crossings are recovered (but for one that the line
    # puts a rounding's width outside its quantum, at a crossing).
    chain = crossings(list(times), values, Q)
    assert len(chain) >= 3
    after = [k for k in range(len(times)) if times[k] > chain[1].time_s]
    assert set(recovered) <= set(after)
    assert len(recovered) >= len(after) - len(chain)
    rate = sign * rate_urad_per_s * 1e-6
    for k in recovered:
        angle, sigma = result[k]
        c1, c2 = [c for c in chain if c.time_s < times[k]][-2:]
        true_crossing_s = (c2.boundary_rad - phase * Q) / rate
        bound = line_bound(float(times[k]), c1, c2, true_crossing_s, Q / abs(rate))
        assert abs(angle - truth[k]) <= bound * sigma + 1e-12
        # The rate times one record gap, against q / sqrt(12) = 100 microradians.
        assert sigma <= 3.0 * rate_urad_per_s * 1e-6
    for k in set(range(len(times))) - set(recovered):
        assert result[k] == (values[k], Q * QUANTISATION_SIGMA)


def test_a_reversal_inside_a_quantum_is_held_to_the_quantum_and_then_recovered() -> None:
    """A jet firing reverses the drift at once (the dead band).  The causal line of the last two
    crossings cannot see it until the angle leaves the record's quantum, so for up to one
    quantum's crossing time its error is the telemetry's own size, not its sigma: the limit of
    a causal recovery, which the error model does not cover."""
    times = np.arange(0.0, 600.0)
    truth = 10e-6 * np.where(times < 300.0, times, 600.0 - times) + 0.3 * Q
    values = telemetry(truth)
    result = dequantised(list(times), values, Q, list(range(len(times))), 0.0)
    down = [c for c in crossings(list(times), values, Q) if c.direction < 0]
    for k, (angle, sigma) in enumerate(result):
        assert abs(angle - values[k]) <= 0.5 * Q + 1e-15
        if sigma >= Q * QUANTISATION_SIGMA:
            assert angle == values[k]
        elif times[k] < 300.0 or times[k] > down[1].time_s:
            assert abs(angle - truth[k]) <= BOUND * sigma + 1e-12, times[k]
    # Between the first two downward crossings the chain has turned: the telemetered value stands.
    turned = [k for k in range(len(times)) if down[0].time_s < times[k] < down[1].time_s]
    assert turned and all(result[k] == (values[k], Q * QUANTISATION_SIGMA) for k in turned)


def test_a_curved_drift_stays_within_the_curvature_term() -> None:
    accel = 0.004e-6
    times = np.arange(0.0, 900.0)
    truth = 2e-6 * times + 0.5 * accel * times**2
    values = telemetry(truth)
    result = dequantised(list(times), values, Q, list(range(len(times))), accel)
    recovered = [k for k, (_, s) in enumerate(result) if s < Q * QUANTISATION_SIGMA]
    assert len(recovered) > 600
    for k in recovered:
        angle, sigma = result[k]
        assert abs(angle - truth[k]) <= BOUND * sigma + 1e-12


def test_a_jump_of_two_quanta_breaks_the_chain() -> None:
    times = [float(t) for t in range(200)]
    values = telemetry(np.array(times) * 10e-6)
    values[120:] = [v + 2 * Q for v in values[120:]]
    chain = crossings(times, values, Q)
    broken = [c for c in chain if c.direction == 0]
    assert len(broken) == 1 and broken[0].time_s == 119.5
    result = dequantised(times, values, Q, list(range(120, 200)), 0.0)
    # Until two crossings after the break, the telemetered value stands.
    after = [c for c in chain if c.time_s > 119.5]
    for k, (angle, sigma) in zip(range(120, 200), result, strict=True):
        if len(after) < 2 or times[k] <= after[1].time_s:
            assert (angle, sigma) == (values[k], Q * QUANTISATION_SIGMA)


def test_a_records_angle_does_not_depend_on_later_records() -> None:
    times = [float(t) for t in range(300)]
    values = telemetry(np.array(times) * 7e-6 + 0.1 * Q)
    whole = dequantised(times, values, Q, [150], 0.0)
    cut = dequantised(times[:151], values[:151], Q, [150], 0.0)
    assert whole == cut
