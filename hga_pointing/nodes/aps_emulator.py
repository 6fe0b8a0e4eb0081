"""aps_emulator: the spacecraft's Articulation and Pointing Subsystem (memo Section II).

Serves the ``Slew`` action on /spacecraft/aps/slew for Position and
Incremental mode commands at the two slew rates, on the two-stage backlash
actuator model (:mod:`hga_pointing.model.actuator`), and publishes the pot
telemetry on /spacecraft/aps/telemetry (except inside an injected downlink
outage, :mod:`hga_pointing.sim.downlink`) and the true drive chain on
/truth/aps every ``period_s`` of sim time.  A refused goal (out of range,
busy, malformed) is ABORTED with its reason and never moves the antenna; a
restarted emulator resumes from ``state_file`` (the antenna has not moved).

Design notes: docs/design.md, "nodes/aps_emulator.py: the APS node, its command policy and its restarts".
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.task import Future

from hga_msgs.action import Slew
from hga_msgs.msg import GimbalAxisTelemetry, GimbalAxisTruth, GimbalTelemetry, GimbalTruth
from hga_pointing import topics
from hga_pointing.errors import CommandError
from hga_pointing.files import write_text_atomic
from hga_pointing.model.actuator import Aps, ApsAxis
from hga_pointing.nodes.common import LOCKSTEP_PARAM, HgaNode, ParamSpec, qos_profile
from hga_pointing.nodes.convert import command_from_goal, fill_header
from hga_pointing.nodes.process import run_node
from hga_pointing.nodes.world_params import WORLD_PARAMS, world_from_node
from hga_pointing.records import wire_time_s
from hga_pointing.sim.lockstep import SLEW_GOAL, SLEW_RESULT
from hga_pointing.sim.world import Navigation, initial_gimbal_angles, make_aps

PARAMS = (
    *WORLD_PARAMS,
    LOCKSTEP_PARAM,
    ParamSpec("period_s", 1.0, "telemetry period, s of sim time (free-running; in lockstep one per step)", 0.1, 60.0),
    ParamSpec("state_file", "", "where the APS keeps the physical state of its axes, so that a restart "
                                "resumes there (empty: a restart boots at the launch angles)"),
)
STATE_VERSION = 1
RESULT_TIMEOUT_S = 400 * 86400
"""Keep finished goals' results for the whole mission (sim seconds)."""
MODE_CODE = {"idle": GimbalAxisTelemetry.MODE_IDLE, "position": GimbalAxisTelemetry.MODE_POSITION,
             "incremental": GimbalAxisTelemetry.MODE_INCREMENTAL}


def _axis_telemetry(axis: ApsAxis) -> GimbalAxisTelemetry:
    tm = axis.telemetry()
    return GimbalAxisTelemetry(coarse_rad=tm.coarse_rad, fine_rad=tm.fine_rad, angle_rad=tm.angle_rad,
                               mode=MODE_CODE.get(axis.mode, GimbalAxisTelemetry.MODE_IDLE), moving=axis.moving,
                               target_rad=axis.telemetered_target_rad)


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
        self._world = world
        self.downlink = world.downlink
        self._state_path = Path(self.param("state_file")) if self.param("state_file") else None
        saved = _read_state(self._state_path)
        self.boots = 1 + (int(saved.get("boots", 0)) if saved else 0)
        self.boot_time_s: float | None = None
        if saved is not None:
            self.aps = aps_from_state(world, saved)
            self.boot = f"warm: restored from {self._state_path}"
        else:
            self.aps = _launch_aps(world)
            self.boot = "cold: launch angles"
            if self._state_path is not None and self._state_path.is_file():
                self.boot = f"cold: launch angles ({self._state_path} unreadable or of another version)"
                self.get_logger().warning(f"{self._state_path}: not an APS state this version reads; booting cold")
        self._saved_marker: tuple[float, ...] | None = None
        self._sequence = 0
        self._accepted = 0
        self._rejected = 0
        self._waiting: dict[str, Future] = {}
        self._queued: list[tuple[Any, Future, int]] = []
        """Goals waiting for the next step: (goal, its outcome, the steps run when it came)."""
        self._applied = 0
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
        if self.param("lockstep"):
            self.join_lockstep(consumes=(SLEW_GOAL,), on_step=self._on_tick)
            self.get_logger().info("waiting for /lockstep/step; Slew action on " + topics.SLEW_ACTION)
        else:
            self.ticker = self.create_sim_ticker(self.param("period_s"), self._on_tick)
            self.get_logger().info("waiting for /clock; Slew action on " + topics.SLEW_ACTION)

    def _advance(self) -> float:
        """The model's time: the last sim-time tick (commands start there)."""
        return self.aps.time_s

    def _on_tick(self, now: float) -> None:
        """One step at ``now``: the goals received since the last step take effect
        (from the model's time, the last step), the axes move to ``now``, the
        telemetry goes out and the slews that have ended return their results."""
        if self.boot_time_s is None:
            self._boot(now)
        self._apply_goals()
        if now > self.aps.time_s:
            self.aps.advance_to(now)
        self._save()
        for name, future in list(self._waiting.items()):
            if not self.aps.axis(name).moving and not future.done():
                self._finish(future, (True, "", now))
                del self._waiting[name]
        self._sequence += 1
        if self.downlink.delivers(wire_time_s(now)):  # numbered on board whether or not the ground hears it
            tm = GimbalTelemetry(boom=_axis_telemetry(self.aps.boom), dish=_axis_telemetry(self.aps.dish),
                                 commands_accepted=self._accepted, commands_rejected=self._rejected)
            self._tm_pub.publish(fill_header(tm, now, "hga", self._sequence))
            self.note_sample(topics.GIMBAL_TELEMETRY.name)
        truth = GimbalTruth(boom=_axis_truth(self.aps.boom), dish=_axis_truth(self.aps.dish))
        self._truth_pub.publish(fill_header(truth, now, "hga", self._sequence))
        self.mark_running(f"telemetry from {now:.1f} s")

    def _apply_goals(self, count: int | None = None) -> None:
        """The first ``count`` queued goals, in the order received; by default, in
        lockstep those the ground sent before this step (the step announces how
        many), else all."""
        if count is None:
            gate = self.lockstep
            if gate is None:
                count = len(self._queued)
            else:
                # A goal from outside lockstep (a user's own commander) is counted by no
                # step: it takes effect once it has waited one whole step.
                stale = next((k for k, (_, _, step) in enumerate(self._queued) if step >= gate.steps - 1),
                             len(self._queued))
                count = max(gate.due(SLEW_GOAL) - self._applied, stale, 0)
        for goal, future, _ in self._queued[:count]:
            self._applied += 1
            try:
                command = command_from_goal(int(goal.axis), int(goal.mode), goal.target_rad, int(goal.steps),
                                            int(goal.direction), goal.rate_rad_per_s)
                self.aps.command(command)
            except CommandError as exc:
                self._rejected += 1
                reason = str(exc)
                self.health.reject(reason)
                self.get_logger().warning(f"Slew refused: {reason}")
                self._finish(future, (False, reason, self.aps.time_s))
                continue
            self._accepted += 1
            self._waiting[command.axis] = future
        del self._queued[:count]

    def _finish(self, future: Future, outcome: tuple[bool, str, float]) -> None:
        future.set_result(outcome)
        self.lockstep_sent(SLEW_RESULT)

    async def _execute(self, goal_handle):  # type: ignore[no-untyped-def]
        """A goal waits for the next step (commands take effect at a step, as the
        offline campaign applies them), then for the end of its slew."""
        goal = goal_handle.request
        start = self._advance()
        done = Future()
        self._queued.append((goal, done, self.lockstep.steps if self.lockstep is not None else 0))
        self.lockstep_received(SLEW_GOAL)
        success, reason, end = await done
        result = Slew.Result()
        axis = {0: self.aps.boom, 1: self.aps.dish}.get(int(goal.axis))
        result.final_angle_rad = axis.pot_angle_rad() if axis is not None else float("nan")
        if not success:
            goal_handle.abort()
            result.success = False
            result.reason = reason
            return result
        result.success = True
        result.duration_s = float(end - start)
        goal_handle.succeed()
        return result

    def _boot(self, now: float) -> None:
        """First tick after start: report the boot (and refuse a state file from the future)."""
        if self.aps.time_s > now + float(self.param("period_s")):
            self.get_logger().warning(
                f"{self._state_path} holds the APS state at {self.aps.time_s:.1f} s, after the clock "
                f"({now:.1f} s): another campaign's file; booting cold at the launch angles")
            self.aps = _launch_aps(self._world)
            self.boot = "cold: launch angles (state file from a later sim time ignored)"
        self.boot_time_s = now
        boom, dish = (math.degrees(a.pot_angle_rad()) for a in (self.aps.boom, self.aps.dish))
        self.get_logger().info(f"boot {self.boots} at {now:.1f} s, {self.boot}: boom {boom:.3f} deg, "
                               f"dish {dish:.3f} deg (telemetry sequence starts at 1)")

    def _save(self) -> None:
        if self._state_path is None:
            return
        state = aps_state(self.aps, self.boots)
        marker = tuple(v for axis in ("boom", "dish") for v in state["axes"][axis].values())
        if marker == self._saved_marker:
            return
        self._saved_marker = marker
        self._state_path.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(self._state_path, json.dumps(state))

    def fill_diagnostics(self, health) -> None:  # type: ignore[no-untyped-def]
        health.message = ("slewing" if self.aps.moving else "idle") + f" (boot {self.boots}, {self.boot.split(':')[0]})"
        health.values.update({
            "boot": self.boot, "boots": str(self.boots),
            "boot_time_s": "" if self.boot_time_s is None else f"{self.boot_time_s:.1f}",
            "commands_accepted": str(self._accepted), "commands_rejected": str(self._rejected),
            "boom_deg": f"{self.aps.boom.pot_angle_rad() * 57.29577951308232:.3f}",
            "dish_deg": f"{self.aps.dish.pot_angle_rad() * 57.29577951308232:.3f}",
            "sequence": str(self._sequence),
        })


def _launch_angles(world) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    return initial_gimbal_angles(world, Navigation(world).record(0.0))


def _launch_aps(world) -> Aps:  # type: ignore[no-untyped-def]
    boom0, dish0 = _launch_angles(world)
    # Created at launch, so the actuator state never depends on when the node starts.
    return make_aps(world, boom0, dish0, 0.0)


def aps_state(aps: Aps, boots: int) -> dict[str, Any]:
    """The physical state of both axes (JSON-able): what survives a reboot of the electronics."""
    return {"version": STATE_VERSION, "boots": int(boots), "time_s": aps.time_s,
            "axes": {axis.axis: {"motor_rad": axis.motor_rad, "shaft_rad": axis.shaft_rad,
                                 "antenna_rad": axis.antenna_rad} for axis in (aps.boom, aps.dish)}}


def aps_from_state(world, state: dict[str, Any]) -> Aps:  # type: ignore[no-untyped-def]
    """Both axes at a saved physical state, idle (a slew that was running has stopped)."""
    b = world.models.backlash
    axes = {}
    for axis, null, internal_gap, structural_gap in (
        ("boom", world.truth.z_si[6], b.internal_rad, b.structural_boom_rad),
        ("dish", world.truth.z_si[8], b.internal_rad, b.structural_dish_rad),
    ):
        saved = state["axes"][axis]
        shaft = float(saved["shaft_rad"])
        # Engaged exactly on a side, the offsets sit on +-gap/2 (clamped against rounding).
        internal = min(max(shaft - float(saved["motor_rad"]), -0.5 * internal_gap), 0.5 * internal_gap)
        structural = min(max(float(saved["antenna_rad"]) - shaft, -0.5 * structural_gap), 0.5 * structural_gap)
        axes[axis] = ApsAxis(axis, pot_null_offset_rad=float(null), initial_shaft_rad=shaft,
                             internal_backlash_rad=internal_gap, structural_backlash_rad=structural_gap,
                             internal_offset_rad=internal, structural_offset_rad=structural,
                             start_time_s=float(state["time_s"]))
    return Aps(axes["boom"], axes["dish"])


def _read_state(path: Path | None) -> dict[str, Any] | None:
    """The saved state, or None (no file, or one this version cannot read: cold boot)."""
    if path is None or not path.is_file():
        return None
    try:
        state = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(state, dict) or state.get("version") != STATE_VERSION:
        return None
    return state


def main() -> int:
    return run_node(ApsEmulatorNode)


if __name__ == "__main__":
    raise SystemExit(main())
