"""aps_emulator: the spacecraft's Articulation and Pointing Subsystem.

Serves the ``Slew`` action on /spacecraft/aps/slew for Position and
Incremental mode commands at the two slew rates, on the two-stage backlash
actuator model (:mod:`hga_pointing.model.actuator`), and publishes the pot
telemetry on /spacecraft/aps/telemetry and the true drive chain on
/truth/aps every ``period_s`` of sim time.

Command policy: a goal is always accepted, then executed or ABORTED with
``success=false`` and the reason (an action rejection carries no reason):
out of range, more than 1023 steps, unknown mode, axis, direction or rate,
NaN/inf, or a slew already running on that axis ("busy": no queueing; the
other axis is independent).  A refused goal never moves the antenna.
"""

from __future__ import annotations

from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.task import Future

from hga_msgs.action import Slew
from hga_msgs.msg import GimbalAxisTelemetry, GimbalAxisTruth, GimbalTelemetry, GimbalTruth
from hga_pointing import topics
from hga_pointing.errors import CommandError
from hga_pointing.model.actuator import ApsAxis
from hga_pointing.nodes.common import HgaNode, ParamSpec, qos_profile, run_node
from hga_pointing.nodes.convert import command_from_goal, fill_header
from hga_pointing.nodes.world_params import WORLD_PARAMS, world_from_node
from hga_pointing.sim.world import Navigation, initial_gimbal_angles, make_aps

PARAMS = (
    *WORLD_PARAMS,
    ParamSpec("period_s", 1.0, "telemetry period, s of sim time", 0.1, 60.0),
)
RESULT_TIMEOUT_S = 400 * 86400
"""Keep finished goals' results for the whole mission (sim seconds)."""
MODE_CODE = {"idle": GimbalAxisTelemetry.MODE_IDLE, "position": GimbalAxisTelemetry.MODE_POSITION,
             "incremental": GimbalAxisTelemetry.MODE_INCREMENTAL}


def _axis_telemetry(axis: ApsAxis) -> GimbalAxisTelemetry:
    tm = axis.telemetry()
    target = axis.commanded_target_rad
    return GimbalAxisTelemetry(coarse_rad=tm.coarse_rad, fine_rad=tm.fine_rad, angle_rad=tm.angle_rad,
                               mode=MODE_CODE.get(axis.mode, GimbalAxisTelemetry.MODE_IDLE), moving=axis.moving,
                               target_rad=float("nan") if target is None else float(target))


def _axis_truth(axis: ApsAxis) -> GimbalAxisTruth:
    state = axis.backlash_state()
    return GimbalAxisTruth(motor_rad=axis.motor_rad, shaft_rad=axis.shaft_rad, antenna_rad=axis.antenna_rad,
                           internal_backlash_offset_rad=state.internal_offset_rad,
                           structural_backlash_offset_rad=state.structural_offset_rad,
                           approach_side=int(axis.approach_side))


class ApsEmulatorNode(HgaNode):
    def __init__(self) -> None:
        super().__init__("aps_emulator", "spacecraft", PARAMS)
        world = world_from_node(self)
        boom0, dish0 = _launch_angles(world)
        # Created at launch, so the actuator state never depends on when the node starts.
        self.aps = make_aps(world, boom0, dish0, 0.0)
        self._sequence = 0
        self._accepted = 0
        self._rejected = 0
        self._waiting: dict[str, Future] = {}
        self._tm_pub = self.create_publisher(GimbalTelemetry, topics.GIMBAL_TELEMETRY.name,
                                             qos_profile(topics.GIMBAL_TELEMETRY.qos))
        self._truth_pub = self.create_publisher(GimbalTruth, topics.GIMBAL_TRUTH.name,
                                                qos_profile(topics.GIMBAL_TRUTH.qos))
        self._server = ActionServer(self, Slew, topics.SLEW_ACTION, execute_callback=self._execute,
                                    goal_callback=lambda _goal: GoalResponse.ACCEPT,
                                    cancel_callback=lambda _handle: CancelResponse.REJECT,
                                    # Results expire on the node's clock, which is sim time
                                    # running hundreds of times faster than wall time.
                                    result_timeout=RESULT_TIMEOUT_S)
        self.ticker = self.create_sim_ticker(self.param("period_s"), self._on_tick)
        self.get_logger().info("waiting for /clock; Slew action on " + topics.SLEW_ACTION)

    def _advance(self) -> float:
        """The model's time: the last sim-time tick (commands start there)."""
        return self.aps.time_s

    def _on_tick(self, now: float) -> None:
        if now > self.aps.time_s:
            self.aps.advance_to(now)
        for name, future in list(self._waiting.items()):
            if not self.aps.axis(name).moving and not future.done():
                future.set_result(now)
                del self._waiting[name]
        self._sequence += 1
        tm = GimbalTelemetry(boom=_axis_telemetry(self.aps.boom), dish=_axis_telemetry(self.aps.dish),
                             commands_accepted=self._accepted, commands_rejected=self._rejected)
        self._tm_pub.publish(fill_header(tm, now, "hga", self._sequence))
        truth = GimbalTruth(boom=_axis_truth(self.aps.boom), dish=_axis_truth(self.aps.dish))
        self._truth_pub.publish(fill_header(truth, now, "hga", self._sequence))
        self.note_sample(topics.GIMBAL_TELEMETRY.name)

    async def _execute(self, goal_handle):  # type: ignore[no-untyped-def]
        goal = goal_handle.request
        start = self._advance()
        result = Slew.Result()
        try:
            command = command_from_goal(int(goal.axis), int(goal.mode), goal.target_rad, int(goal.steps),
                                        int(goal.direction), goal.rate_rad_per_s)
            self.aps.command(command)
        except CommandError as exc:
            self._rejected += 1
            reason = str(exc)
            self.health.reject(reason)
            self.get_logger().warning(f"Slew refused: {reason}")
            goal_handle.abort()
            result.success = False
            result.reason = reason
            axis = {0: self.aps.boom, 1: self.aps.dish}.get(int(goal.axis))
            result.final_angle_rad = axis.pot_angle_rad() if axis is not None else float("nan")
            return result
        self._accepted += 1
        axis = self.aps.axis(command.axis)
        done = Future()
        self._waiting[command.axis] = done
        end = await done
        result.success = True
        result.final_angle_rad = axis.pot_angle_rad()
        result.duration_s = float(end - start)
        goal_handle.succeed()
        return result

    def fill_diagnostics(self, health) -> None:  # type: ignore[no-untyped-def]
        health.message = "slewing" if self.aps.moving else "idle"
        health.values.update({
            "commands_accepted": str(self._accepted), "commands_rejected": str(self._rejected),
            "boom_deg": f"{self.aps.boom.pot_angle_rad() * 57.29577951308232:.3f}",
            "dish_deg": f"{self.aps.dish.pot_angle_rad() * 57.29577951308232:.3f}",
            "sequence": str(self._sequence),
        })


def _launch_angles(world) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    return initial_gimbal_angles(world, Navigation(world).record(0.0))


def main() -> int:
    return run_node(ApsEmulatorNode)


if __name__ == "__main__":
    raise SystemExit(main())
