"""mission_clock: the only publisher of /clock and /lockstep/step.

Lockstep (``lockstep`` true, the default): sim time (seconds since launch)
advances one ``step_s`` at a time, and a step goes out on /lockstep/step
only when every participant has answered the one before on /lockstep/ack
(:mod:`hga_pointing.sim.lockstep`); ``speedup`` caps the rate against the
wall clock (0: as fast as the graph runs).  The participants are the nodes
that answer; ``wait_for_nodes`` names those the first step waits for.  A
participant that stops answering holds the clock, shown as WARN on
/diagnostics with its name and the wall time waited, until it is back.
/clock carries each step's time for the tools that follow sim time.

Free-running (``lockstep`` false): sim time steps by ``step_s`` every
``step_s / speedup`` seconds of wall time; with ``wait_for_nodes`` it holds
at the start until each named node has a /clock subscription this clock has
matched (/clock is best effort: without the hold each node would first hear
it when its discovery of the clock completed, each at a different sim time).

Either way it jumps over the cruise on request (service
/mission_clock/jump_to; in lockstep the jump is the next step).  The
stepping logic is :class:`hga_pointing.sim.clock.MissionClock`.
"""

from __future__ import annotations

import math
import time

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rosgraph_msgs.msg import Clock as ClockMsg

from hga_msgs.msg import LockstepAck, LockstepStep
from hga_msgs.srv import JumpTo
from hga_pointing import topics
from hga_pointing.constants import SECONDS_PER_DAY
from hga_pointing.errors import CommandError
from hga_pointing.nodes.common import HgaNode, ParamSpec, qos_profile, stamp_from_s
from hga_pointing.nodes.process import run_node
from hga_pointing.records import stamp_ns
from hga_pointing.sim.clock import MissionClock
from hga_pointing.sim.lockstep import LockstepBarrier, Pace

PARAMS = (
    ParamSpec("start_days_from_launch", 0.0, "sim time at start, days from launch", 0.0, 400.0),
    ParamSpec("end_days_from_launch", 160.0, "the clock stops here, days from launch", 0.0, 400.0),
    ParamSpec("step_s", 1.0, "sim-time step per /clock message, s (<= shortest timer period)", 0.01, 10.0),
    ParamSpec("speedup", 0.0, "sim seconds per wall second (lockstep: the most, 0 = as fast as the graph runs; "
                              "free-running: the rate, > 0)", 0.0, 100000.0),
    ParamSpec("lockstep", True, "step only when every participant has answered the last step (false: free-running)",
              read_only=True),
    ParamSpec("wait_for_nodes", "", "comma-separated node names: sim time holds at the start until each "
                                    "has answered the first step (lockstep) or has a /clock subscription "
                                    "this clock has matched (free-running); empty: run at once"),
)
WAIT_WARN_S = 2.0
"""In lockstep, a participant that has not answered for this long (wall) turns the status WARN."""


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
        self._lockstep = bool(self.param("lockstep"))
        speedup = float(self.param("speedup"))
        if self._lockstep:
            self.events_executor_ok = True  # wall-time timers only
            self.barrier = LockstepBarrier(self._waiting_for)
            self._index = 1
            self._jump_to_s: float | None = None
            self._step_wall_s = time.monotonic()
            self._min_period_s = self.param("step_s") / speedup if speedup > 0.0 else 0.0
            self._pace = Pace(self._min_period_s)
            self._step_pub = self.create_publisher(LockstepStep, topics.LOCKSTEP_STEP.name,
                                                   qos_profile(topics.LOCKSTEP_STEP.qos))
            self.create_subscription(LockstepAck, topics.LOCKSTEP_ACK.name, self._on_ack,
                                     qos_profile(topics.LOCKSTEP_ACK.qos, 1000))
            if self._min_period_s > 0.0:
                self.create_timer(self._min_period_s, self._try_advance,
                                  clock=Clock(clock_type=ClockType.STEADY_TIME))
            # While it holds, /clock goes out again every second (it is best effort, and a
            # tool that subscribes then still learns the time).
            self.create_timer(1.0, self._republish_while_holding, clock=Clock(clock_type=ClockType.STEADY_TIME))
        else:
            if speedup <= 0.0:
                raise CommandError(f"speedup: free-running needs a rate > 0, got {speedup}")
            self.create_timer(self.param("step_s") / speedup, self._on_tick,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._publish()
        self.mark_running(f"/clock from {self.clock.now_s:.1f} s")
        mode = ("lockstep, " + (f"at most x{speedup:g}" if speedup > 0 else "as fast as the graph runs")
                if self._lockstep else f"free-running x{speedup:g}")
        self.get_logger().info(
            f"sim time from day {self.clock.days_from_launch:.3f} to day "
            f"{self.clock.end_s / SECONDS_PER_DAY:.3f}, step {self.clock.step_s} s, {mode}")

    def _publish(self) -> None:
        stamp = stamp_from_s(self.clock.now_s)
        self._pub.publish(ClockMsg(clock=stamp))
        if self._lockstep:
            totals = self.barrier.totals
            self._step_pub.publish(LockstepStep(stamp=stamp, index=self._index, time_s=self.clock.now_s,
                                                step_s=self.clock.step_s, channels=list(totals),
                                                sent=[int(n) for n in totals.values()]))

    # -- lockstep ----------------------------------------------------------------
    def _on_ack(self, msg: LockstepAck) -> None:
        self.barrier.answer(msg.node, msg.instance, stamp_ns(msg.stamp), dict(zip(msg.channels, msg.sent, strict=True)),
                            bool(msg.leaving))
        if math.isfinite(msg.jump_to_s):
            # The ground's jump comes with its answer, so it is never lost to discovery; the
            # next step takes it as the offline campaign does (MissionClock.advance).
            self._jump_to_s = float(msg.jump_to_s)
        self._try_advance()

    def _try_advance(self) -> None:
        if self.clock.finished or not self.barrier.complete(self._stamp_ns()):
            return
        now_wall = time.monotonic()
        if not self._pace.due(now_wall):
            return  # the speed cap: the timer comes back
        if self.clock.advance(self._jump_to_s):
            self._jumps += 1
            self.get_logger().info(f"jumped to day {self.clock.days_from_launch:.4f}")
        self._jump_to_s = None
        self._index += 1
        self._steps += 1
        self._step_wall_s = now_wall
        self._pace.stepped(now_wall)
        self._publish()

    def _republish_while_holding(self) -> None:
        if time.monotonic() - self._step_wall_s >= 1.0:
            self._pub.publish(ClockMsg(clock=stamp_from_s(self.clock.now_s)))

    def _stamp_ns(self) -> int:
        return stamp_ns(stamp_from_s(self.clock.now_s))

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
        if self._lockstep:
            return self._on_lockstep_jump(request, response)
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

    def _on_lockstep_jump(self, request: JumpTo.Request, response: JumpTo.Response) -> JumpTo.Response:
        """A user's jump in lockstep: the next step (the ground asks in its answer instead)."""
        target_s = float(request.days_from_launch) * SECONDS_PER_DAY
        problem = ("days_from_launch must be finite" if not math.isfinite(target_s) else
                   "not later than now" if target_s <= self.clock.now_s else
                   "beyond the end of the mission window" if target_s > self.clock.end_s else "")
        response.success = not problem
        if problem:
            response.reason = f"jump_to day {request.days_from_launch}: {problem}"
            self.health.reject(response.reason)
            self.get_logger().warning(response.reason)
        else:
            self._jump_to_s = target_s
        response.now_days_from_launch = self.clock.days_from_launch
        self._try_advance()
        return response

    def fill_diagnostics(self, health) -> None:  # type: ignore[no-untyped-def]
        if self._lockstep:
            self._lockstep_diagnostics(health)
        elif not self.clock.finished and not self._waiting_for:
            health.message = "running"
        health.values.update({
            "days_from_launch": f"{self.clock.days_from_launch:.6f}",
            "steps": str(self._steps),
            "jumps": str(self._jumps),
        })


    def _lockstep_diagnostics(self, health) -> None:  # type: ignore[no-untyped-def]
        waiting = self.barrier.waiting_for(self._stamp_ns())
        waited_s = time.monotonic() - self._step_wall_s
        health.level = DiagnosticStatus.OK
        if self.clock.finished:
            health.message = "end of mission window reached"
        elif not self.barrier.participants and not waiting:
            health.message = "lockstep: no participant yet (sim time holds until a node answers)"
        elif waiting and waited_s >= WAIT_WARN_S:
            health.level = DiagnosticStatus.WARN
            health.message = f"lockstep: waiting for {', '.join(waiting)} for {waited_s:.1f} s"
        else:
            health.message = "running (lockstep)"
        health.values.update({
            "lockstep": "true", "participants": ",".join(sorted(self.barrier.participants)),
            "waiting_for": ",".join(waiting), "waiting_wall_s": f"{waited_s:.1f}" if waiting else "0.0",
            "participant_restarts": str(self.barrier.restarts), "step_index": str(self._index),
        })


def main() -> int:
    return run_node(MissionClockNode)


if __name__ == "__main__":
    raise SystemExit(main())
