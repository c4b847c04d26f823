"""What keeps a hybrid formation at the start: its state every ``--every`` ticks of the wait.

For one trial of ``hybrid_formation`` on a field at the baseline density (8 robots and 100
obstacles per 16 m^2), prints one JSON line per sample from the end of the warm-up until
the line leaves (or its wait is over):

* ``not_assembled``: UAVs whose own state keeps their sub-tree unassembled, by reason:
  ``free_slot`` (a robot slot nobody holds), ``far`` (a held robot further than
  ``ASSEMBLED_REACH`` from its slot), ``branch`` (a UAV branch without its UAV);
* ``free_slots``, ``spares`` (robot children with neither slot nor hand-off),
  ``handoffs`` (robots on their way to another UAV), ``no_parent`` (robots in no tree,
  walking at random), the five largest ``far`` distances (m);
* ``left``: the tick the line left the start, once it has.

The tool reads a normal :class:`~commsim.engine.simulation.Simulation` from an observer;
nothing in the engine or the approaches knows about it. Usage::

    python bench/formation_start.py --robots 512 --seed 1 --shape tree --every 1000
"""

from __future__ import annotations

import argparse
import json
import math

from formation_losses import scenario

from commsim.engine.simulation import Simulation
from commsim.topologies.gene import ROBOT
from commsim.topologies.sons.slots import ASSEMBLED_REACH


class _Left(Exception):
    """The line has left the start: the question is answered."""


def sample(app) -> dict:
    """The start state of ``app`` (a :class:`HybridFormation`) now."""
    sons = app.sons
    reasons = {"free_slot": 0, "far": 0, "branch": 0}
    far, free, spares, handoffs = [], 0, 0, 0
    for u, st in sons.uav.items():
        slots = sons.slots(u)
        n_free = sons.free_robot_slots(u)
        worst = 0.0
        for ch in st.children.values():
            if ch.kind != ROBOT:
                continue
            if ch.key is None:
                spares += ch.handoff is None
                handoffs += ch.handoff is not None
            elif ch.key in slots:
                tx, ty = slots[ch.key][1]
                worst = max(worst, math.hypot(ch.pose[0] - tx, ch.pose[1] - ty))
        free += n_free
        reasons["free_slot"] += n_free > 0
        reasons["branch"] += sons._free_uav_branches(u) > 0
        if worst > ASSEMBLED_REACH:
            reasons["far"] += 1
            far.append(round(worst, 2))
    return {"not_assembled": reasons, "free_slots": free, "spares": spares,
            "handoffs": handoffs,
            "no_parent": sum(1 for r in sons.robot.values() if r.parent is None),
            "far_max": sorted(far)[-5:], "left": app.left_at}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=128)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--shape", default="caterpillar", choices=("caterpillar", "tree"))
    ap.add_argument("--every", type=int, default=500, help="ticks between samples")
    a = ap.parse_args()
    sim = Simulation(scenario("hybrid_formation", a.robots, a.seed, {"shape": a.shape}))
    app = sim.approach

    def observe(s: Simulation) -> None:
        if s.tick < s.warmup or (s.tick - s.warmup) % a.every:
            return
        print(json.dumps({"tick": s.tick - s.warmup, **sample(app)}), flush=True)
        if app.left_at is not None or s.tick > app.wait_until:
            raise _Left

    sim.observers.append(observe)
    try:
        sim.run()
    except _Left:
        pass


if __name__ == "__main__":
    main()
