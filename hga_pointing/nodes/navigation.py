"""navigation: the ground's orbit-determination product on /ground/navigation.

Publishes the spacecraft-Earth direction in frame A, beta_s, ranges and the
predicted X-band boresight level (the z11 prior centre) every ``period_s`` of
sim time, latched (reliable + transient_local) so late joiners get it.  The
numbers come from :class:`hga_pointing.sim.world.Navigation` (DE421 + patched
conics), the same object the offline campaign uses.
"""

from __future__ import annotations

from hga_msgs.msg import Navigation as NavigationMsg
from hga_pointing import topics
from hga_pointing.nodes.common import LOCKSTEP_PARAM, HgaNode, ParamSpec, qos_profile
from hga_pointing.nodes.convert import nav_message
from hga_pointing.nodes.process import run_node
from hga_pointing.nodes.world_params import WORLD_PARAMS, world_from_node
from hga_pointing.sim.lockstep import bin_start_due
from hga_pointing.sim.world import NAVIGATION_PERIOD_S, Navigation

PARAMS = (
    *WORLD_PARAMS,
    LOCKSTEP_PARAM,
    ParamSpec("period_s", NAVIGATION_PERIOD_S, "publication period, s of sim time (one product per bin of this "
                                               "length, at its first step)", 1.0, 3600.0),
)


class NavigationNode(HgaNode):
    def __init__(self) -> None:
        super().__init__("navigation", "ground", PARAMS)
        self.navigation = Navigation(world_from_node(self))
        self._pub = self.create_publisher(NavigationMsg, topics.NAVIGATION.name, qos_profile(topics.NAVIGATION.qos))
        self._last = None
        if self.param("lockstep"):
            self.join_lockstep(on_step=self._on_step)
            self.get_logger().info("waiting for /lockstep/step to publish the navigation product")
        else:
            self.ticker = self.create_sim_ticker(self.param("period_s"), self._on_tick, max_catch_up_s=600.0)
            self.get_logger().info("waiting for /clock to publish the navigation product")

    def _on_step(self, now: float) -> None:
        if self._last is None or bin_start_due(now, self._last.time_s, float(self.param("period_s"))):
            self._on_tick(now)

    def _on_tick(self, now: float) -> None:
        self._last = self.navigation.record(now)
        self._pub.publish(nav_message(self._last))
        self.mark_running(f"navigation product from {now:.1f} s")
        self.note_sample(topics.NAVIGATION.name)

    def fill_diagnostics(self, health) -> None:  # type: ignore[no-untyped-def]
        if self._last is None:
            health.message = "waiting for /clock"
            return
        health.message = "publishing"
        health.values.update({
            "days_from_launch": f"{self._last.days_from_launch:.5f}",
            "earth_range_m": f"{self._last.earth_range_m:.6e}",
            "beta_s_deg": f"{self._last.beta_s_rad * 57.29577951308232:.3f}",
            "sequence": str(self._last.sequence),
        })


def main() -> int:
    return run_node(NavigationNode)


if __name__ == "__main__":
    raise SystemExit(main())
