"""Random billiards (reference 5.1): rule set RW plus the loop-function reflection.

No messages are exchanged. The trial ends once the number of unvisited cells has not
changed for k3 = 500 recorded ticks (reference 7.5).
"""

from __future__ import annotations

from commsim.approach import Approach
from commsim.registry import register

from .boundary import reflect
from .placement import scatter
from .rules import RandomWalkRules

K3 = 500
"""Stagnation window (ticks) of the decentralised approaches' termination rule."""
EDGE_MARGIN = 0.05
"""Start positions are drawn in the field shrunk by this margin ([-1.95, 1.95]^2)."""
MIN_OBSTACLE = 0.06
MIN_ROBOT = 0.5


def scatter_in_field(app: Approach):
    """The random-walk and beacon start: uniform, 0.5 m apart, 6 cm from obstacles."""
    f = app.sim.field
    box = (-f.half_w + EDGE_MARGIN, f.half_w - EDGE_MARGIN,
           -f.half_h + EDGE_MARGIN, f.half_h - EDGE_MARGIN)
    return scatter(app.sim.scenario.robots, app.sim.rngs["placement"], box, app.sim.layout.xy,
                   MIN_OBSTACLE, MIN_ROBOT, centre_disc=not app.opts["fix_center_disc"])


@register
class RandomWalk(Approach):
    """Random billiards: every robot drives straight and turns away from what it senses."""

    name = "random_walk"
    summary = "random billiards, no communication (reference 5.1)"
    OPTIONS = {
        "fix_center_disc": False,  # True removes the start-placement bug (ref. 10.2 item 7)
        "stagnation_ticks": K3,
    }

    def place(self):
        """Uniform start with the original's empty centre disc unless fixed."""
        return scatter_in_field(self), None

    def setup(self) -> None:
        """One shared RW rule set."""
        self.rules = RandomWalkRules(len(self.sim.world.robots), self.sim.rngs["behaviour"])

    def control(self, tick: int) -> None:
        """Rule set RW for every live robot."""
        r = self.sim.world.robots
        prox = r.prox.tolist()
        failed = r.failed
        wheels = r.wheels
        for k in range(len(r)):
            if failed[k]:
                continue
            wheels[k] = self.rules.command(k, prox[k])
        self.rules.tick()

    def post_step(self, tick: int) -> None:
        """Reflection at the field edge."""
        r, f = self.sim.world.robots, self.sim.field
        reflect(r.pos, r.yaw, r.failed, f.half_w, f.half_h, self.sim.rngs["behaviour"])

    def finished(self, step: int) -> bool:
        """k3 recorded ticks without a newly visited cell."""
        return self.sim.recorder.stagnant_for() >= self.opts["stagnation_ticks"]
