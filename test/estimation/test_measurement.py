"""Tests of the observation equation (Section III) and its Jacobian (Eq. 13)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from hga_pointing.errors import MeasurementError
from hga_pointing.estimation.measurement import (
    MEASUREMENT_NOISE_SIGMA_DB,
    Observation,
    expected_signal_dbm,
    expected_signal_dbm_batch,
    geometry,
    jacobian,
    jacobian_batch,
    jacobian_from_geometry,
    screen_sample,
    signal_and_jacobian,
    signal_from_geometry,
)
from hga_pointing.model.error_model import Z10, Z11, cone_angle_from_earth
from hga_pointing.model.frames import HgaMounting, frame_chain
from hga_pointing.model.pattern import signal_dbm
from hga_pointing.records import AgcRecord

MOUNTING = HgaMounting(clock_alpha_rad=np.radians(30.0), cone_beta_rad=np.radians(100.0))
K2_TABLE3_PER_RAD = 90.899
"""Table 3 a priori z10 (not in constants.py; see the helper's report)."""
BETA_S_RAD = np.radians(95.0)


def observation_near_boresight(
    boom_deg: float,
    dish_deg: float,
    offset_x_rad: float,
    offset_y_rad: float,
    attitude_rad: tuple[float, float, float] = (0.0, 0.0, 0.0),
    signal: float = -130.0,
) -> Observation:
    """An observation whose error-free Earth direction in G is (ox, oy, 1) normalised."""
    boom, dish = math.radians(boom_deg), math.radians(dish_deg)
    chain = frame_chain(MOUNTING, boom, dish, *attitude_rad)
    direction_g = np.array([offset_x_rad, offset_y_rad, 1.0])
    earth_a = chain.t50.T @ (direction_g / np.linalg.norm(direction_g))
    return Observation(0.0, signal, boom, dish, *attitude_rad, tuple(earth_a), BETA_S_RAD)


def random_case(rng: np.random.Generator, offset_deg: float, z_geometric_rad: float) -> tuple[np.ndarray, Observation]:
    """A random geometry with the Earth ``offset_deg`` off the telemetered boresight."""
    angle = rng.uniform(0.0, 2.0 * math.pi)
    offset = math.tan(math.radians(offset_deg))
    obs = observation_near_boresight(
        rng.uniform(10.0, 240.0),
        rng.uniform(0.0, 170.0),
        offset * math.cos(angle),
        offset * math.sin(angle),
        tuple(rng.uniform(-1.0, 1.0, 3) * math.radians(0.25)),
    )
    z = np.concatenate([rng.normal(0.0, z_geometric_rad, 9), [K2_TABLE3_PER_RAD + rng.normal(0.0, 0.01), 0.0]])
    return z, obs


def central_difference_jacobian(z: np.ndarray, obs: Observation) -> np.ndarray:
    """4th-order central differences of expected_signal_dbm in every parameter."""
    steps = np.array([1e-5] * 9 + [1e-3, 1e-3])
    out = np.empty(11)
    for i, step in enumerate(steps):
        def at(delta: float, index: int = i) -> float:
            shifted = z.copy()
            shifted[index] += delta
            return expected_signal_dbm(shifted, obs, MOUNTING)

        out[i] = (-at(2 * step) + 8 * at(step) - 8 * at(-step) + at(-2 * step)) / (12 * step)
    return out


def assert_jacobians_agree(analytic: np.ndarray, numeric: np.ndarray) -> None:
    """Pass if each component agrees to 1e-6 relative OR 1e-9 dB per SI unit absolute."""
    error = np.abs(analytic - numeric)
    allowed = np.maximum(1e-6 * np.abs(analytic), 1e-9)
    assert np.all(error <= allowed), f"errors {error} allowed {allowed}"


def test_noise_sigma_combines_antenna_and_model_residual() -> None:
    assert MEASUREMENT_NOISE_SIGMA_DB == pytest.approx(math.sqrt(0.14**2 + 0.1**2), rel=1e-15)


@pytest.mark.parametrize("offset_deg", [0.05, 0.3, 0.9, 1.6])
def test_analytic_jacobian_matches_finite_differences(offset_deg: float) -> None:
    """At 10 random geometries per offset, z ~ 2 mrad; z11 = 0 to keep FD rounding small.

    (dS/dz11 = 1 and the other columns do not depend on z11.)
    """
    rng = np.random.default_rng(int(offset_deg * 1000))
    for _ in range(10):
        z, obs = random_case(rng, offset_deg, 2e-3 if offset_deg > 0.1 else 1e-4)
        assert_jacobians_agree(jacobian(z, obs, MOUNTING), central_difference_jacobian(z, obs))


def test_jacobian_is_finite_and_flat_exactly_on_boresight() -> None:
    obs = observation_near_boresight(120.0, 40.0, 0.0, 0.0)
    z = np.zeros(11)
    z[Z10] = K2_TABLE3_PER_RAD
    grad = jacobian(z, obs, MOUNTING)
    assert np.all(np.isfinite(grad))
    # theta is ~1e-16 from rounding in T50, so the slopes vanish to that order.
    np.testing.assert_allclose(grad[:Z10], 0.0, atol=1e-9)
    assert abs(grad[Z10]) < 1e-20
    assert grad[Z11] == 1.0


def test_expected_signal_agrees_with_error_model_and_pattern() -> None:
    rng = np.random.default_rng(7)
    for _ in range(20):
        z, obs = random_case(rng, 0.8, 3e-3)
        z[Z11] = -130.0
        chain = frame_chain(MOUNTING, obs.boom_rad, obs.dish_rad, obs.pitch_rad, obs.yaw_rad, obs.roll_rad)
        theta = cone_angle_from_earth(chain, z, obs.beta_s_rad, np.asarray(obs.earth_unit_a))
        reference = float(signal_dbm(theta, z[Z10], z[Z11]))
        assert expected_signal_dbm(z, obs, MOUNTING) == pytest.approx(reference, abs=1e-11)


def test_batch_equals_scalar_and_fast_path_equals_array_path() -> None:
    rng = np.random.default_rng(11)
    cases = [random_case(rng, rng.uniform(0.0, 2.0), 3e-3) for _ in range(50)]
    z = cases[0][0]
    observations = [obs for _, obs in cases]
    scalar_signal = np.array([expected_signal_dbm(z, obs, MOUNTING) for obs in observations])
    scalar_jacobian = np.array([jacobian(z, obs, MOUNTING) for obs in observations])
    np.testing.assert_allclose(expected_signal_dbm_batch(z, observations, MOUNTING), scalar_signal, rtol=0, atol=1e-11)
    np.testing.assert_allclose(jacobian_batch(z, observations, MOUNTING), scalar_jacobian, rtol=1e-11, atol=1e-9)
    for obs in observations:
        geom = geometry(obs, MOUNTING)
        fast_signal, fast_jacobian = signal_and_jacobian(z, geom)
        assert fast_signal == pytest.approx(float(signal_from_geometry(z, geom)), abs=1e-12)
        np.testing.assert_allclose(fast_jacobian, jacobian_from_geometry(z, geom), rtol=1e-12, atol=1e-9)
    assert expected_signal_dbm_batch(z, [], MOUNTING).shape == (0,)


def test_backlash_offsets_shift_the_telemetered_angles() -> None:
    obs = observation_near_boresight(120.0, 40.0, 0.004, -0.002)
    corrected = dataclasses.replace(obs, backlash_offset_boom_rad=2e-3, backlash_offset_dish_rad=-1e-3)
    shifted = dataclasses.replace(obs, boom_rad=obs.boom_rad + 2e-3, dish_rad=obs.dish_rad - 1e-3)
    z = np.zeros(11)
    z[Z10] = K2_TABLE3_PER_RAD
    assert expected_signal_dbm(z, corrected, MOUNTING) == pytest.approx(
        expected_signal_dbm(z, shifted, MOUNTING), abs=1e-12
    )
    assert expected_signal_dbm(z, corrected, MOUNTING) != expected_signal_dbm(z, obs, MOUNTING)


geometric_z = st.lists(st.floats(-0.02, 0.02, allow_nan=False), min_size=9, max_size=9)


@settings(max_examples=100, deadline=None)
@given(
    z_geometric=geometric_z,
    k2=st.floats(30.0, 120.0),
    level=st.floats(-160.0, -100.0),
    boom_deg=st.floats(0.0, 255.0),
    dish_deg=st.floats(-4.5, 184.5),
    offset_x=st.floats(-0.05, 0.05),
    offset_y=st.floats(-0.05, 0.05),
)
def test_signal_never_exceeds_boresight_level(
    z_geometric: list[float], k2: float, level: float, boom_deg: float, dish_deg: float,
    offset_x: float, offset_y: float,
) -> None:
    obs = observation_near_boresight(boom_deg, dish_deg, offset_x, offset_y)
    z = np.array([*z_geometric, k2, level])
    assert expected_signal_dbm(z, obs, MOUNTING) <= level


@settings(max_examples=100, deadline=None)
@given(
    boom_deg=st.floats(0.0, 255.0),
    dish_deg=st.floats(-4.5, 184.5),
    offset_x=st.floats(-0.025, 0.025),
    offset_y=st.floats(-0.025, 0.025),
)
def test_signal_is_even_in_theta(boom_deg: float, dish_deg: float, offset_x: float, offset_y: float) -> None:
    """Mirroring the Earth through the boresight (theta -> -theta) leaves S unchanged.

    Main lobe (offsets up to 0.025 rad, about -10 dB); 1e-10 dB, the rounding of
    the two frame chains times the pattern slope.
    """
    z = np.zeros(11)
    z[Z10], z[Z11] = K2_TABLE3_PER_RAD, -130.0
    one_side = observation_near_boresight(boom_deg, dish_deg, offset_x, offset_y)
    other_side = observation_near_boresight(boom_deg, dish_deg, -offset_x, -offset_y)
    assert expected_signal_dbm(z, one_side, MOUNTING) == pytest.approx(
        expected_signal_dbm(z, other_side, MOUNTING), abs=1e-10
    )


def test_observation_stores_a_normalised_tuple_and_is_frozen() -> None:
    obs = Observation(0.0, -130.0, 1.0, 0.5, 0.0, 0.0, 0.0, np.array([0.0, 0.6, 0.8]), BETA_S_RAD)
    assert obs.earth_unit_a == (0.0, 0.6, 0.8)
    with pytest.raises(dataclasses.FrozenInstanceError):
        obs.signal_dbm = 0.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"signal_dbm": math.nan}, "signal_dbm is not finite"),
        ({"boom_rad": math.inf}, "boom_rad is not finite"),
        ({"earth_unit_a": (0.0, 0.0, 2.0)}, "earth_unit_a has norm 2"),
        ({"earth_unit_a": (0.0, 1.0)}, "earth_unit_a must be 3 finite numbers"),
        ({"beta_s_rad": 0.0}, "cot\\(beta_s\\) diverge"),
    ],
)
def test_observation_refuses_bad_fields(changes: dict, message: str) -> None:
    fields = {
        "time_s": 5.0, "signal_dbm": -130.0, "boom_rad": 1.0, "dish_rad": 0.5, "pitch_rad": 0.0,
        "yaw_rad": 0.0, "roll_rad": 0.0, "earth_unit_a": (0.0, 0.0, 1.0), "beta_s_rad": BETA_S_RAD,
    }
    fields.update(changes)
    with pytest.raises(MeasurementError, match=message):
        Observation(**fields)


def test_bad_parameter_vector_is_refused() -> None:
    obs = observation_near_boresight(120.0, 40.0, 0.0, 0.0)
    with pytest.raises(MeasurementError, match="shape \\(11,\\)"):
        expected_signal_dbm(np.zeros(9), obs, MOUNTING)


def test_screen_sample_flags_what_no_pointing_can_give_and_keeps_earlier_verdicts() -> None:
    sigma = 0.172
    ok = AgcRecord(5.0, 1, "X", -150.0, 5.0, 0.05, True)
    assert screen_sample(ok, expected_boresight_dbm=-150.0, noise_sigma_db=sigma) is ok
    for value in (float("nan"), float("inf")):
        flagged = screen_sample(dataclasses.replace(ok, signal_dbm=value), -150.0, sigma)
        assert (flagged.valid, flagged.invalid_reason) == (False, "not finite")
    # 5 sigma plus half a quantum above the boresight level is the most a sample may read
    edge = -150.0 + 5.0 * sigma + 0.5 * 0.05
    assert screen_sample(dataclasses.replace(ok, signal_dbm=edge), -150.0, sigma).valid
    high = screen_sample(dataclasses.replace(ok, signal_dbm=edge + 1e-9), -150.0, sigma)
    assert (high.valid, high.invalid_reason) == (False, "above boresight level")
    assert screen_sample(dataclasses.replace(ok, signal_dbm=edge + 1e-9), -150.0, sigma, k_sigma=10.0).valid
    assert screen_sample(dataclasses.replace(ok, signal_dbm=edge + 100.0), math.inf, sigma).valid  # no level check
    locked_out = dataclasses.replace(ok, signal_dbm=-200.0, valid=False, invalid_reason="out of lock")
    assert screen_sample(locked_out, -150.0, sigma) is locked_out
    with pytest.raises(MeasurementError, match="expected_boresight_dbm"):
        screen_sample(ok, float("nan"), sigma)


@settings(max_examples=200, deadline=None)
@given(null_deg=st.floats(-3.0, 3.0), start_deg=st.floats(-4.0, 184.0), target_deg=st.floats(-2.0, 182.0),
       internal_offset=st.floats(-0.5, 0.5),
       legs=st.lists(st.tuples(st.integers(1, 30), st.sampled_from(["cw", "ccw"])), max_size=6))
def test_the_pot_frame_angle_is_the_reading_less_its_targets_rounding(
        null_deg: float, start_deg: float, target_deg: float, internal_offset: float,
        legs: list[tuple[int, str]]) -> None:
    """A Position Mode slew, then Incremental legs as the initial box flies them (four extra steps
    at each reversal, Fig. 5): at rest after every command the reading less the rounding of the
    telemetered target is the analog pot-frame angle (shaft - null), whatever the null and start."""
    from hga_pointing.constants import FINE_POT_RESOLUTION_RAD, REVERSAL_EXTRA_STEPS
    from hga_pointing.estimation.measurement import pot_frame_angle
    from hga_pointing.model.actuator import ApsAxis, ApsCommand, CommandError

    assume(abs(target_deg - start_deg) > 0.2)  # the approach moves, so its side of the gears is engaged
    axis = ApsAxis("dish", pot_null_offset_rad=math.radians(null_deg),
                   initial_shaft_rad=math.radians(start_deg + null_deg),
                   internal_offset_rad=internal_offset * math.radians(0.16))
    commands = [ApsCommand.position("dish", math.radians(target_deg))]
    last = None
    for steps, direction in legs:
        extra = REVERSAL_EXTRA_STEPS if last is not None and direction != last else 0
        commands.append(ApsCommand.incremental("dish", steps + extra, direction))
        last = direction
    for command in commands:
        try:
            duration = axis.command(command)
        except CommandError:
            return  # out of range: the rest is not flown
        axis.advance_to(axis.time_s + duration + 1.0)
        reading = axis.pot_angle_rad()
        sensed = axis.sensed_shaft_rad()
        assert abs(reading - sensed) <= 0.5 * FINE_POT_RESOLUTION_RAD + 1e-12
        angle = pot_frame_angle([reading] * 5, [axis.telemetered_target_rad] * 5)
        assert angle == pytest.approx(sensed, abs=1e-12)


def test_pot_frame_angle_needs_one_telemetered_target() -> None:
    """The reading less the target's rounding; no angle without one finite target in the window."""
    from hga_pointing.constants import FINE_POT_RESOLUTION_RAD, POSITION_MODE_RESOLUTION_RAD
    from hga_pointing.estimation.measurement import pot_frame_angle

    target = 13 * POSITION_MODE_RESOLUTION_RAD            # 1.625 deg reads 1.64 deg
    reading = 41 * FINE_POT_RESOLUTION_RAD
    assert pot_frame_angle([reading] * 3, [target] * 3) == pytest.approx(target, abs=1e-15)
    assert pot_frame_angle([reading - 4 * FINE_POT_RESOLUTION_RAD] * 3, [target] * 3) == pytest.approx(
        target - 4 * FINE_POT_RESOLUTION_RAD, abs=1e-15)
    assert pot_frame_angle([reading] * 3, [math.nan] * 3) is None
    assert pot_frame_angle([reading] * 3, [target, target, target + POSITION_MODE_RESOLUTION_RAD]) is None
    assert pot_frame_angle([], []) is None


unit_component = st.floats(-1.0, 1.0, allow_nan=False) | st.sampled_from([0.0, -0.0])


@settings(max_examples=200, deadline=None)
@given(st.tuples(unit_component, unit_component, unit_component), st.floats(1.0 - 1.0e-7, 1.0 + 1.0e-7))
def test_the_earth_vector_is_normalised_as_numpy_does_it_once_or_copied(raw: tuple[float, float, float],
                                                                         scale: float) -> None:
    """Each copy normalises again, looked up by the three floats' bytes: the stored tuple is, bit
    for bit, what numpy's division by the norm gives, -0.0 kept apart from 0.0."""
    assume(math.sqrt(sum(v * v for v in raw)) > 0.5)
    earth = tuple(float(v) for v in np.asarray(raw) / np.linalg.norm(raw) * scale)
    obs = Observation(1.0, -130.0, 0.5, 0.4, 0.0, 0.0, 0.0, earth, BETA_S_RAD)
    vector = np.asarray(earth)
    expected = vector / float(np.linalg.norm(vector))
    assert [math.copysign(1.0, v) for v in obs.earth_unit_a] == [math.copysign(1.0, v) for v in expected]
    assert obs.earth_unit_a == tuple(float(v) for v in expected)
    copy = dataclasses.replace(obs, extra_variance_db2=0.5)
    again = np.asarray(obs.earth_unit_a) / float(np.linalg.norm(obs.earth_unit_a))
    assert copy.earth_unit_a == tuple(float(v) for v in again)
    assert [math.copysign(1.0, v) for v in copy.earth_unit_a] == [math.copysign(1.0, v) for v in again]
    assert dataclasses.replace(obs, earth_unit_a=np.asarray(earth)).earth_unit_a == obs.earth_unit_a
