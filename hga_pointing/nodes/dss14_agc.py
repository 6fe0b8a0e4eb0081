"""dss14_agc: the DSS-14 AGC receiver emulator (ground).

Pairs the true geometry (/truth/attitude, /truth/aps) by stamp, steps
:class:`hga_pointing.sim.station.Dss14Station` once per truth sample with
the true spacecraft-Earth geometry of its 10-s bin (the true X- and S-band
levels through the receiver model, the step the offline campaign calls too;
the station sees the true signal, not the ground's navigation product) and
publishes the
samples on /ground/agc/x_band and /ground/agc/s_band.  Invalid samples (out of lock)
are published too, flagged.  The receivers restart after a gap in the truth
stream (the clock jumped over the cruise).  The hidden parameters of the
current pass go out on /truth/parameters (latched) for scoring only.
"""

from __future__ import annotations

import math

from hga_msgs.msg import AgcMeasurement, AttitudeTruth, GimbalTruth, TruthParameters
from hga_pointing import topics
from hga_pointing.errors import MeasurementError
from hga_pointing.nodes.common import LOCKSTEP_PARAM, SUBSCRIBER_DEPTH, HgaNode, qos_profile
from hga_pointing.nodes.convert import BAND_CODES, fill_header, parameters_message, stamp_s
from hga_pointing.nodes.process import run_node
from hga_pointing.nodes.world_params import WORLD_PARAMS, world_from_node
from hga_pointing.sim.station import STATION, Dss14Station


class Dss14AgcNode(HgaNode):
    def __init__(self) -> None:
        super().__init__("dss14_agc", "ground", (*WORLD_PARAMS, LOCKSTEP_PARAM))
        self.world = world_from_node(self)
        self.station = Dss14Station(self.world)
        self._pending: dict[float, dict] = {}
        self._last_t: float | None = None
        self._pubs = {
            "X": self.create_publisher(AgcMeasurement, topics.AGC_X.name,
                                       qos_profile(topics.AGC_X.qos, SUBSCRIBER_DEPTH)),
            "S": self.create_publisher(AgcMeasurement, topics.AGC_S.name, qos_profile(topics.AGC_S.qos)),
        }
        self._truth_pub = self.create_publisher(TruthParameters, topics.TRUTH_PARAMETERS.name,
                                                qos_profile(topics.TRUTH_PARAMETERS.qos))
        self.create_subscription(AttitudeTruth, topics.ATTITUDE_TRUTH.name, self._on_attitude,
                                 qos_profile(topics.ATTITUDE_TRUTH.qos, SUBSCRIBER_DEPTH))
        self.create_subscription(GimbalTruth, topics.GIMBAL_TRUTH.name, self._on_gimbal,
                                 qos_profile(topics.GIMBAL_TRUTH.qos, SUBSCRIBER_DEPTH))
        if self.param("lockstep"):
            # A step is done once its truth is in: the station answers each step by itself.
            self.join_lockstep()
        self.get_logger().info("waiting for /truth/attitude and /truth/aps")

    def _on_attitude(self, msg: AttitudeTruth) -> None:
        parts = self._pending.setdefault(stamp_s(msg.header), {"stamp": msg.header.stamp})
        parts["attitude"] = (msg.pitch_rad, msg.yaw_rad, msg.roll_rad)
        self._process()

    def _on_gimbal(self, msg: GimbalTruth) -> None:
        parts = self._pending.setdefault(stamp_s(msg.header), {"stamp": msg.header.stamp})
        parts["antenna"] = (msg.boom.antenna_rad, msg.dish.antenna_rad)
        self._process()

    def _process(self) -> None:
        complete = sorted(t for t, parts in self._pending.items() if "attitude" in parts and "antenna" in parts)
        for t in complete:
            parts = self._pending.pop(t)
            if self._last_t is None or t > self._last_t:
                self._step(t, parts["attitude"], parts["antenna"])
            if self.lockstep is not None:
                self.lockstep_answer(parts["stamp"])
        if complete:
            for t in [t for t in self._pending if t < complete[-1]]:
                del self._pending[t]

    def _step(self, t: float, attitude: tuple[float, float, float], antenna: tuple[float, float]) -> None:
        self._last_t = t
        try:
            step = self.station.step(t, attitude, antenna)
        except MeasurementError as exc:
            # A truth sample the model cannot evaluate (NaN angle): no level
            # this step; the receivers restart after the gap.
            self.health.reject(str(exc))
            return
        if step.pass_changed:
            self._publish_truth(t, step.calibration)
        for rec in step.samples:
            msg = AgcMeasurement(station=STATION, band=BAND_CODES[rec.band], signal_dbm=rec.signal_dbm,
                                 averaging_s=rec.averaging_s, quantisation_step_db=rec.quantisation_step_db,
                                 valid=rec.valid, invalid_reason=rec.invalid_reason)
            self._pubs[rec.band].publish(fill_header(msg, rec.time_s, "dss14", rec.sequence))
            self.note_sample(topics.AGC_X.name if rec.band == "X" else topics.AGC_S.name)
            self.mark_running(f"5-s averages from {rec.time_s:.1f} s")

    def _publish_truth(self, t: float, number: int | None) -> None:
        nav = self.station.nav
        z11_dbm = nav.predicted_x_level_dbm + self.station.z11_offset_dbm if nav else math.nan
        value = parameters_message(self.world.truth.z_si, z11_dbm)
        msg = TruthParameters(calibration_number=int(number or 0), value=value)
        self._truth_pub.publish(fill_header(msg, t, "truth", int(number or 0)))

    def fill_diagnostics(self, health) -> None:  # type: ignore[no-untyped-def]
        health.message = "waiting for the truth" if self._last_t is None else "sampling"
        st = self.station
        health.values.update({"samples_x": str(st.sequence["X"]), "samples_s": str(st.sequence["S"]),
                              "invalid_samples": str(st.invalid), "receiver_restarts": str(max(st.restarts, 0))})


def main() -> int:
    return run_node(Dss14AgcNode)


if __name__ == "__main__":
    raise SystemExit(main())
