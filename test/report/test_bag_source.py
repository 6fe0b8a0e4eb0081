"""hga-report on a pass bag: a synthetic pass bag written with the project's BagWriter.

The bag holds a pass flown on the models (:func:`simulate_pass`): X-band AGC,
gimbal telemetry, gimbal truth and a final estimate.  Read back, the Fig. 8
trace must be the simulated one sample for sample (same transient rule, slew
windows from the same moving flags), and a lone pass bag's Table 3 column
must be its estimate message.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hga_pointing import topics
from hga_pointing.bag.split_file import TopicSpec
from hga_pointing.bag.typestore import graph_typestore
from hga_pointing.bag.writer import BagWriter
from hga_pointing.model.error_model import PARAMETER_NAMES, to_table_units
from hga_pointing.report.build import calibration_from_pass_bag, load_source
from hga_pointing.report.traces import PassTrace, simulate_pass, trace_from_bag
from hga_pointing.sim.world import WorldConfig

NS = 1_000_000_000
CALIBRATION = {"number": 4, "day": 62.0, "solution": "primary", "pattern": "revised_backlash",
               "start_time_s": 62.0 * 86400.0}


def _types() -> Any:
    return graph_typestore().types


def _header(time_s: float) -> Any:
    ns = int(round(time_s * NS))
    types = _types()
    return types["std_msgs/msg/Header"](stamp=types["builtin_interfaces/msg/Time"](sec=ns // NS, nanosec=ns % NS),
                                        frame_id="test")


def _cdr(message: Any, type_name: str) -> bytes:
    return bytes(graph_typestore().serialize_cdr(message, type_name))


def _gimbal(k: int, t: float, boom: float, dish: float, moving: bool) -> bytes:
    types = _types()
    axis = types["hga_msgs/msg/GimbalAxisTelemetry"]
    msg = types[topics.GIMBAL_TELEMETRY.type_name](
        header=_header(t), sequence=k,
        boom=axis(coarse_rad=boom, fine_rad=boom, angle_rad=boom, mode=1, moving=moving, target_rad=boom),
        dish=axis(coarse_rad=dish, fine_rad=dish, angle_rad=dish, mode=1, moving=moving, target_rad=dish),
        commands_accepted=0, commands_rejected=0)
    return _cdr(msg, topics.GIMBAL_TELEMETRY.type_name)


def _truth(k: int, t: float, boom: float, dish: float) -> bytes:
    types = _types()
    axis = types["hga_msgs/msg/GimbalAxisTruth"]

    def one(angle: float) -> Any:
        return axis(motor_rad=angle, shaft_rad=angle, antenna_rad=angle, internal_backlash_offset_rad=0.0,
                    structural_backlash_offset_rad=0.0, approach_side=0)

    msg = types[topics.GIMBAL_TRUTH.type_name](header=_header(t), sequence=k, boom=one(boom), dish=one(dish))
    return _cdr(msg, topics.GIMBAL_TRUTH.type_name)


def _agc(k: int, t: float, dbm: float, valid: bool, reason: str) -> bytes:
    msg = _types()[topics.AGC_X.type_name](header=_header(t), sequence=k, station="DSS-14", band=1, signal_dbm=dbm,
                                           averaging_s=5.0, quantisation_step_db=0.1, valid=valid,
                                           invalid_reason=reason)
    return _cdr(msg, topics.AGC_X.type_name)


def _estimate(t: float, z_si: np.ndarray, sigma_si: np.ndarray) -> bytes:
    types = _types()
    params = types["hga_msgs/msg/ErrorParameters"]

    def p(v: np.ndarray) -> Any:
        return params(z1_to_z9_rad=np.array(v[:9], dtype=np.float64), z10_per_rad=float(v[9]), z11_dbm=float(v[10]))

    msg = types[topics.ESTIMATE.type_name](
        header=_header(t), sequence=1, calibration_number=CALIBRATION["number"], final=True, value=p(z_si),
        sigma=p(sigma_si), covariance=np.diag(sigma_si ** 2).ravel().astype(np.float64),
        prior_covariance=np.diag((2.0 * sigma_si) ** 2).ravel().astype(np.float64), samples_used=100,
        samples_rejected=5, samples_used_total=100, mean_nis=1.0, last_innovation_db=0.0,
        external_backlash_boom_rad=0.0, external_backlash_dish_rad=0.0,
        external_backlash_boom_sigma_rad=math.nan, external_backlash_dish_sigma_rad=math.nan,
        degraded_points=np.array([2, 3], dtype=np.uint32),
        prior_check=types["hga_msgs/msg/PriorCheck"](
            contradicted=True, reasons=["shift chi2 30.0 on 4 observed directions, p = 4e-06"], parameters=["z6"],
            whitened_shift=np.arange(11, dtype=np.float64), shift_chi2=30.0, shift_dof=4, shift_p_value=4.0e-6,
            gated=0, pointing_samples=100, above_level=0, misplaced=0, no_main_lobe=0, inflation=16.0))
    return _cdr(msg, topics.ESTIMATE.type_name)


@pytest.fixture(scope="module")
def simulated(world: WorldConfig) -> PassTrace:
    return simulate_pass(world, CALIBRATION)


@pytest.fixture(scope="module")
def estimate_si() -> tuple[np.ndarray, np.ndarray]:
    z = np.array([1e-3, 2e-3, -1e-4, 4e-3, 3e-3, 1.8e-3, 15e-3, 2.5e-3, 5.5e-3, 90.9, -131.25])
    sigma = np.array([1.5e-3, 1.5e-3, 3e-4, 1e-3, 1.8e-3, 2.8e-3, 3.7e-3, 3.3e-3, 1.2e-3, 0.01, 0.03])
    return z, sigma


@pytest.fixture(scope="module")
def pass_bag(tmp_path_factory: pytest.TempPathFactory, simulated: PassTrace,
             estimate_si: tuple[np.ndarray, np.ndarray]) -> Path:
    directory = tmp_path_factory.mktemp("lone") / "cal04_day062"
    writer = BagWriter(directory).open()
    for topic in (topics.AGC_X, topics.GIMBAL_TELEMETRY, topics.GIMBAL_TRUTH, topics.ESTIMATE):
        writer.add_topic(TopicSpec.create(topic.name, topic.type_name))
    moving = simulated.gimbal_moving
    for k, t in enumerate(simulated.gimbal_time_s):
        ns = int(round(t * NS))
        writer.write(topics.GIMBAL_TELEMETRY.name, ns, _gimbal(k, t, simulated.pot_boom_rad[k],
                                                               simulated.pot_dish_rad[k], bool(moving[k])))
        writer.write(topics.GIMBAL_TRUTH.name, ns, _truth(k, t, simulated.antenna_boom_rad[k],
                                                          simulated.antenna_dish_rad[k]))
    for k, (t, dbm) in enumerate(zip(simulated.agc_time_s, simulated.agc_dbm, strict=True)):
        writer.write(topics.AGC_X.name, int(round(t * NS)), _agc(k, t, dbm, True, ""))
    end = float(simulated.gimbal_time_s[-1])
    writer.write(topics.ESTIMATE.name, int(round(end * NS)), _estimate(end, *estimate_si))
    writer.close()
    return directory


def test_bag_trace_is_the_recorded_pass(world: WorldConfig, pass_bag: Path, simulated: PassTrace) -> None:
    trace = trace_from_bag(world, pass_bag)
    np.testing.assert_allclose(trace.agc_time_s, simulated.agc_time_s, atol=1e-9)
    np.testing.assert_array_equal(trace.agc_dbm, simulated.agc_dbm)
    np.testing.assert_allclose(np.array(trace.slew_windows), np.array(simulated.slew_windows), atol=1e-9)
    # The simulated receiver flagged nothing invalid here, so the rejections are the transient rule's.
    assert trace.agc_reasons == simulated.agc_reasons
    assert {"slew"} <= set(trace.agc_reasons) and trace.agc_valid.sum() > 0.7 * trace.agc_dbm.size
    np.testing.assert_allclose(trace.antenna_boom_rad, simulated.antenna_boom_rad, atol=1e-12)
    np.testing.assert_array_equal(trace.gimbal_moving, simulated.gimbal_moving)


def test_lone_pass_bag_table3_is_its_estimate(pass_bag: Path, estimate_si: tuple[np.ndarray, np.ndarray]) -> None:
    source = load_source(pass_bag)
    assert source.pass_bags == [pass_bag]
    (cal,) = source.campaign["calibrations"]
    assert cal["number"] == CALIBRATION["number"] and cal["day"] == 62
    z, sigma = estimate_si
    for k, name in enumerate(PARAMETER_NAMES):
        assert cal["estimate"][name] == pytest.approx(float(to_table_units(z)[k]), rel=1e-12)
        assert cal["sigma"][name] == pytest.approx(float(to_table_units(sigma)[k]), rel=1e-12)
    np.testing.assert_allclose(np.sqrt(np.diag(cal["covariance_table_units"])), to_table_units(sigma), rtol=1e-12)
    assert calibration_from_pass_bag(pass_bag)["final"] is True
    # The pass halved every sigma of the prior it started from: one bit per parameter.
    taught = cal["taught"]
    assert taught["sigma_ratio"] == pytest.approx({name: 0.5 for name in PARAMETER_NAMES}, rel=1e-12)
    assert taught["joint_information_bits"] == pytest.approx(len(PARAMETER_NAMES), rel=1e-12)
    # The verdict on the prior, as the estimate message carried it.
    verdict = cal["contradiction"]
    assert verdict["contradicted"] is True and verdict["parameters"] == ["z6"] and verdict["inflation"] == 16.0
    assert verdict["whitened_shift"]["z11"] == 10.0 and verdict["shift_dof"] == 4
    assert verdict["summary"].startswith("data contradict the prior: shift chi2 30.0 on 4 observed directions")
