"""dss14_agc: the DSS-14 AGC receiver emulator (ground).

From the true geometry (/truth/attitude, /truth/aps) and the navigation
product it computes the true received X- and S-band levels
(:class:`hga_pointing.sim.world.TruthSignal`, Eqs. 1-2 and 6 with the hidden
z) once per truth sample, runs them through the receiver model (5-s
averages, lag and overshoot, noise, scale factor, quantisation;
:class:`hga_pointing.model.agc.AgcReceiver`) and publishes the samples on
/ground/agc/x_band and /ground/agc/s_band.  Invalid samples (out of lock)
are published too, flagged.  The receivers restart after a gap in the truth
stream (the clock jumped over the cruise).  The hidden parameters of the
current pass go out on /truth/parameters (latched) for scoring only.
"""

from __future__ import annotations

import math

from hga_msgs.msg import AgcMeasurement, AttitudeTruth, ErrorParameters, GimbalTruth, Navigation, TruthParameters
from hga_pointing import topics
from hga_pointing.errors import HgaError, MeasurementError
from hga_pointing.model.error_model import Z10
from hga_pointing.nodes.common import SUBSCRIBER_DEPTH, HgaNode, qos_profile, run_node
from hga_pointing.nodes.convert import BAND_CODES, fill_header, nav_record, stamp_s
from hga_pointing.nodes.world_params import WORLD_PARAMS, world_from_node
from hga_pointing.sim.world import TruthSignal, make_agc_receivers, true_z11_offset_dbm, z11_calibration_at

GAP_FACTOR = 2.5
"""A truth gap longer than this many steps restarts the receivers."""


class Dss14AgcNode(HgaNode):
    def __init__(self) -> None:
        super().__init__("dss14_agc", "ground", WORLD_PARAMS)
        self.world = world_from_node(self)
        self.truth = TruthSignal(self.world)
        self.step_s = self.world.agc_config.step_s
        self.receivers = None
        self.restarts = -1
        self._nav = None
        self._pending: dict[float, dict] = {}
        self._last_t: float | None = None
        self._sequence = {"X": 0, "S": 0}
        self._z11_number: int | None = None
        self._z11_offset = 0.0
        self._invalid = 0
        self._pubs = {
            "X": self.create_publisher(AgcMeasurement, topics.AGC_X.name, qos_profile(topics.AGC_X.qos, SUBSCRIBER_DEPTH)),
            "S": self.create_publisher(AgcMeasurement, topics.AGC_S.name, qos_profile(topics.AGC_S.qos)),
        }
        self._truth_pub = self.create_publisher(TruthParameters, topics.TRUTH_PARAMETERS.name,
                                                qos_profile(topics.TRUTH_PARAMETERS.qos))
        self.create_subscription(AttitudeTruth, topics.ATTITUDE_TRUTH.name, self._on_attitude,
                                 qos_profile(topics.ATTITUDE_TRUTH.qos, SUBSCRIBER_DEPTH))
        self.create_subscription(GimbalTruth, topics.GIMBAL_TRUTH.name, self._on_gimbal,
                                 qos_profile(topics.GIMBAL_TRUTH.qos, SUBSCRIBER_DEPTH))
        self.create_subscription(Navigation, topics.NAVIGATION.name, self._on_nav, qos_profile(topics.NAVIGATION.qos))
        self.get_logger().info("waiting for /truth/attitude, /truth/aps and /ground/navigation")

    def _on_nav(self, msg: Navigation) -> None:
        record = nav_record(msg)
        problem = record.problem()
        if problem:
            # Keep the last good product; the message stays in the bag.
            self.health.reject(problem)
            self.get_logger().warning(f"ignored: {problem}")
            return
        self._nav = record

    def _on_attitude(self, msg: AttitudeTruth) -> None:
        self._pending.setdefault(stamp_s(msg.header), {})["attitude"] = (msg.pitch_rad, msg.yaw_rad, msg.roll_rad)
        self._process()

    def _on_gimbal(self, msg: GimbalTruth) -> None:
        self._pending.setdefault(stamp_s(msg.header), {})["antenna"] = (msg.boom.antenna_rad, msg.dish.antenna_rad)
        self._process()

    def _process(self) -> None:
        if self._nav is None:
            return
        complete = sorted(t for t, parts in self._pending.items() if len(parts) == 2)
        for t in complete:
            parts = self._pending.pop(t)
            if self._last_t is not None and t <= self._last_t:
                continue
            self._step(t, parts["attitude"], parts["antenna"])
        if complete:
            for t in [t for t in self._pending if t < complete[-1]]:
                del self._pending[t]

    def _step(self, t: float, attitude: tuple[float, float, float], antenna: tuple[float, float]) -> None:
        if self.receivers is None or self._last_t is None or t - self._last_t > GAP_FACTOR * self.step_s:
            self.restarts += 1
            self.receivers = make_agc_receivers(self.world, t, self.restarts)
        self._last_t = t
        number = z11_calibration_at(self.world.schedule, t)
        if number != self._z11_number:
            self._z11_number = number
            self._z11_offset = true_z11_offset_dbm(self.world, number) if number is not None else 0.0
            self._publish_truth(t, number)
        try:
            levels = self.truth.levels_dbm(self._nav, self._z11_offset, attitude, antenna[0], antenna[1])
            for level in levels.values():
                if math.isnan(level) or level == math.inf:
                    raise MeasurementError(f"true level {level!r} dBm")
        except HgaError as exc:
            # A truth sample the model cannot evaluate (NaN angle): no level
            # this step; the receivers restart after the gap.
            self.health.reject(f"truth at t={t:.3f} s skipped: {exc}")
            self._last_t = None
            return
        for band, receiver in self.receivers.items():
            sample = receiver.step(levels[band])
            if sample is None:
                continue
            self._sequence[band] += 1
            msg = AgcMeasurement(station="DSS-14", band=BAND_CODES[band], signal_dbm=sample.signal_dbm,
                                 averaging_s=receiver.config.averaging_s,
                                 quantisation_step_db=sample.quantisation_step_db, valid=sample.valid,
                                 invalid_reason=sample.reason)
            if not sample.valid:
                self._invalid += 1
            self._pubs[band].publish(fill_header(msg, sample.time_s, "dss14", self._sequence[band]))
            self.note_sample(topics.AGC_X.name if band == "X" else topics.AGC_S.name)
            self.mark_running(f"5-s averages from {sample.time_s:.1f} s")

    def _publish_truth(self, t: float, number: int | None) -> None:
        z = self.world.truth.z_si
        value = ErrorParameters(z10_per_rad=float(z[Z10]))
        value.z1_to_z9_rad = [float(v) for v in z[:9]]
        value.z11_dbm = float(self._nav.predicted_x_level_dbm + self._z11_offset) if self._nav else math.nan
        msg = TruthParameters(calibration_number=int(number or 0), value=value)
        self._truth_pub.publish(fill_header(msg, t, "truth", int(number or 0)))

    def fill_diagnostics(self, health) -> None:  # type: ignore[no-untyped-def]
        health.message = "waiting for truth and navigation" if self._last_t is None else "sampling"
        health.values.update({"samples_x": str(self._sequence["X"]), "samples_s": str(self._sequence["S"]),
                              "invalid_samples": str(self._invalid), "receiver_restarts": str(max(self.restarts, 0))})


def main() -> int:
    return run_node(Dss14AgcNode)


if __name__ == "__main__":
    raise SystemExit(main())
