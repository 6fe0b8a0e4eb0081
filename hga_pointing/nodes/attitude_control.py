"""attitude_control: the spacecraft's attitude-control emulator.

The cold-gas limit cycle (:class:`hga_pointing.model.attitude.AttitudeControl`)
advanced to the sim time every ``period_s``; publishes the celestial-sensor
telemetry (nulls z1..z3 and quantisation in it) on
/spacecraft/attitude/telemetry, except inside an injected downlink outage
(:mod:`hga_pointing.sim.downlink`), and the true angles on /truth/attitude.
beta_s (the Canopus cone angle in the roll-null coupling of Eq. 7) comes
from the true trajectory, as the real sensors would see it.
"""

from __future__ import annotations

from hga_msgs.msg import AttitudeTelemetry, AttitudeTruth
from hga_pointing import topics
from hga_pointing.constants import PITCH_YAW_TELEMETRY_RESOLUTION_RAD, ROLL_TELEMETRY_RESOLUTION_RAD
from hga_pointing.nodes.common import LOCKSTEP_PARAM, HgaNode, ParamSpec, qos_profile
from hga_pointing.nodes.convert import fill_header
from hga_pointing.nodes.process import run_node
from hga_pointing.nodes.world_params import WORLD_PARAMS, world_from_node
from hga_pointing.records import wire_time_s
from hga_pointing.sim.lockstep import bin_start_due
from hga_pointing.sim.world import NAVIGATION_PERIOD_S, Navigation, make_attitude

PARAMS = (
    *WORLD_PARAMS,
    LOCKSTEP_PARAM,
    ParamSpec("period_s", 1.0, "telemetry period, s of sim time (free-running; in lockstep one per step)", 0.1, 60.0),
)


class AttitudeControlNode(HgaNode):
    def __init__(self) -> None:
        super().__init__("attitude_control", "spacecraft", PARAMS)
        self.world = world_from_node(self)
        self.navigation = Navigation(self.world)
        self.downlink = self.world.downlink
        self.attitude = None
        self._nav = None
        self._sequence = 0
        self._tm_pub = self.create_publisher(AttitudeTelemetry, topics.ATTITUDE_TELEMETRY.name,
                                             qos_profile(topics.ATTITUDE_TELEMETRY.qos))
        self._truth_pub = self.create_publisher(AttitudeTruth, topics.ATTITUDE_TRUTH.name,
                                                qos_profile(topics.ATTITUDE_TRUTH.qos))
        if self.param("lockstep"):
            self.join_lockstep(on_step=self._on_tick)
            self.get_logger().info("waiting for /lockstep/step")
        else:
            self.ticker = self.create_sim_ticker(self.param("period_s"), self._on_tick)
            self.get_logger().info("waiting for /clock")

    def _on_tick(self, now: float) -> None:
        if self.attitude is None:
            # Created at launch and propagated exactly, so the limit cycle at
            # any sim time is the same whenever the node starts.
            self.attitude = make_attitude(self.world, 0.0)
            self.mark_running(f"limit cycle and telemetry from {now:.1f} s")
        if self._nav is None or bin_start_due(now, self._nav.time_s, NAVIGATION_PERIOD_S):
            self._nav = self.navigation.record(now)
        self.attitude.advance_to(now)
        beta_s = self._nav.beta_s_rad
        tm = self.attitude.attitude_telemetry(beta_s)
        true = self.attitude.true_attitude(beta_s)
        rates = self.attitude.true_rates_rad_per_s()
        self._sequence += 1
        if self.downlink.delivers(wire_time_s(now)):  # numbered on board whether or not the ground hears it
            self._tm_pub.publish(fill_header(AttitudeTelemetry(
                pitch_rad=tm.pitch_rad, yaw_rad=tm.yaw_rad, roll_rad=tm.roll_rad,
                pitch_yaw_resolution_rad=PITCH_YAW_TELEMETRY_RESOLUTION_RAD,
                roll_resolution_rad=ROLL_TELEMETRY_RESOLUTION_RAD), now, "spacecraft_x", self._sequence))
            self.note_sample(topics.ATTITUDE_TELEMETRY.name)
        self._truth_pub.publish(fill_header(AttitudeTruth(
            pitch_rad=true.pitch_rad, yaw_rad=true.yaw_rad, roll_rad=true.roll_rad,
            pitch_rate_rad_per_s=rates[0], yaw_rate_rad_per_s=rates[1], roll_rate_rad_per_s=rates[2],
            jet_firings=self.attitude.firings), now, "spacecraft_x", self._sequence))

    def fill_diagnostics(self, health) -> None:  # type: ignore[no-untyped-def]
        if self.attitude is None:
            health.message = "waiting for /clock"
            return
        health.message = "limit cycling"
        health.values.update({"sequence": str(self._sequence), "jet_firings": str(self.attitude.firings),
                              "sim_time_s": f"{self.attitude.time_s:.1f}"})


def main() -> int:
    return run_node(AttitudeControlNode)


if __name__ == "__main__":
    raise SystemExit(main())
