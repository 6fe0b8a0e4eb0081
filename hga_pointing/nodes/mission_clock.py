"""mission_clock: the only publisher of /clock.

Steps sim time (seconds since launch) by ``step_s`` every ``step_s /
speedup`` seconds of wall time, and jumps over the cruise on request
(service /mission_clock/jump_to).  The stepping logic is
:class:`hga_pointing.sim.clock.MissionClock`.

With ``wait_for_nodes`` it holds sim time at the start, publishing it, until
each named node subscribes to /clock and this clock has matched them all:
/clock is best effort, and without the hold every node would first hear it
when its discovery of the clock completed, a second or two of wall time
(minutes of sim time at a high speed-up) late, each at a different sim time.
"""

from __future__ import annotations

from rosgraph_msgs.msg import Clock as ClockMsg
from rclpy.clock import Clock, ClockType

from hga_msgs.srv import JumpTo
from hga_pointing import topics
from hga_pointing.errors import CommandError
from hga_pointing.nodes.common import HgaNode, ParamSpec, qos_profile, run_node, stamp_from_s
from hga_pointing.sim.clock import SECONDS_PER_DAY, MissionClock

PARAMS = (
    ParamSpec("start_days_from_launch", 0.0, "sim time at start, days from launch", 0.0, 400.0),
    ParamSpec("end_days_from_launch", 160.0, "the clock stops here, days from launch", 0.0, 400.0),
    ParamSpec("step_s", 1.0, "sim-time step per /clock message, s (<= shortest timer period)", 0.01, 10.0),
    ParamSpec("speedup", 360.0, "sim seconds per wall second", 0.1, 100000.0),
    ParamSpec("wait_for_nodes", "", "comma-separated node names: sim time holds at the start until each "
                                    "has a /clock subscription this clock has matched (empty: run at once)"),
)


class MissionClockNode(HgaNode):
    def __init__(self) -> None:
        super().__init__("mission_clock", "infrastructure", PARAMS, use_sim_time=False)
        self.clock = MissionClock(
            now_s=self.param("start_days_from_launch") * SECONDS_PER_DAY,
            step_s=self.param("step_s"),
            end_s=self.param("end_days_from_launch") * SECONDS_PER_DAY,
        )
        self._pub = self.create_publisher(ClockMsg, topics.CLOCK.name, qos_profile(topics.CLOCK.qos))
        self.create_service(JumpTo, topics.JUMP_SERVICE, self._on_jump)
        self._steps = 0
        self._jumps = 0
        self._waiting_for = [n.strip() for n in str(self.param("wait_for_nodes")).split(",") if n.strip()]
        period = self.param("step_s") / self.param("speedup")
        self.create_timer(period, self._on_tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._publish()
        self.mark_running(f"/clock from {self.clock.now_s:.1f} s")
        self.get_logger().info(
            f"sim time from day {self.clock.days_from_launch:.3f} to day "
            f"{self.clock.end_s / SECONDS_PER_DAY:.3f}, step {self.clock.step_s} s, x{self.param('speedup')}")

    def _publish(self) -> None:
        self._pub.publish(ClockMsg(clock=stamp_from_s(self.clock.now_s)))

    def _holding(self) -> bool:
        """True while a node of ``wait_for_nodes`` cannot hear /clock yet (sim time holds)."""
        if not self._waiting_for:
            return False
        listening = {info.node_name for info in self.get_subscriptions_info_by_topic(topics.CLOCK.name)}
        missing = [n for n in self._waiting_for if n not in listening]
        if not missing and self._pub.get_subscription_count() >= len(self._waiting_for):
            self.get_logger().info(f"{len(self._waiting_for)} node(s) hear /clock: sim time runs from "
                                   f"{self.clock.now_s:.1f} s")
            self._waiting_for = []
            return False
        self.health.message = ("holding sim time at the start for "
                               + (", ".join(missing) if missing else "the /clock match of every node"))
        return True

    def _on_tick(self) -> None:
        if self._holding():
            self._publish()
            return
        if self.clock.finished:
            self.health.message = "end of mission window reached"
            self._publish()
            return
        self.clock.tick()
        self._steps += 1
        self._publish()

    def _on_jump(self, request: JumpTo.Request, response: JumpTo.Response) -> JumpTo.Response:
        try:
            self.clock.jump_to_days(request.days_from_launch)
        except CommandError as exc:
            response.success = False
            response.reason = str(exc)
            self.health.reject(str(exc))
            self.get_logger().warning(str(exc))
        else:
            response.success = True
            self._jumps += 1
            self._publish()
            self.get_logger().info(f"jumped to day {self.clock.days_from_launch:.4f}")
        response.now_days_from_launch = self.clock.days_from_launch
        return response

    def fill_diagnostics(self, health) -> None:  # type: ignore[no-untyped-def]
        if not self.clock.finished and not self._waiting_for:
            health.message = "running"
        health.values.update({
            "days_from_launch": f"{self.clock.days_from_launch:.6f}",
            "steps": str(self._steps),
            "jumps": str(self._jumps),
        })


def main() -> int:
    return run_node(MissionClockNode)


if __name__ == "__main__":
    raise SystemExit(main())
