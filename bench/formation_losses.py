"""Why formation robots fall back: every departure from the formation, with its cause.

For one or more trials of ``hybrid_formation`` (or ``centralized_formation``) this records,
per robot, every tick it leaves its parent after the warm-up, which rule fired and the
state around it:

* ``cause``: ``dismissed`` (the parent did not see it for 3 ticks and sent
  ``lost_dismiss``), ``silence`` (it heard nothing from its parent for 3 ticks),
  ``handoff`` (it changed parent on an ``assign``), ``never`` (no parent at the end of the
  warm-up);
* where: tick, position, the robot's body offset from its parent UAV against the camera
  footprint, whether it was inside the footprint;
* the parent's hop depth below the brain, whether the robot held a slot (``slot``) or was
  a spare without one, its distance to that slot, the age of the last drive it acted on
  (ticks since the drive was sent), the brain's phase (travel, hover, shift).

The tool instruments a normal :class:`~commsim.engine.simulation.Simulation` from the
outside (it wraps the SoNS robot step and adds an observer); nothing in the engine or the
approaches knows about it. Usage::

    python bench/formation_losses.py --robots 32 --seeds 1 2
    python bench/formation_losses.py --robots 4 8 16 32 64 128 --seeds 1 2 3 --json out.json
    python bench/formation_losses.py --approach centralized_formation --robots 128

Fields keep the baseline density (8 robots and 100 obstacles per 16 m^2); 4 and 16 robots
stay on the study's 4 m field.
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import sys
import time

from commsim import Scenario
from commsim.engine.simulation import Simulation

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from bench_engine import scaled_side  # noqa: E402


def field_for(robots: int) -> tuple[float, int]:
    """Field side and obstacle count at the baseline density (4 m up to 16 robots)."""
    side = 4.0 if robots <= 16 else scaled_side(robots)
    return side, round(100 * side * side / 16)


def scenario(approach: str, robots: int, seed: int, options: dict | None = None) -> Scenario:
    """The baseline-density scenario of ``robots`` robots."""
    side, obstacles = field_for(robots)
    return Scenario(approach=approach, robots=robots, obstacles=obstacles, seed=seed,
                    field_width=side, field_height=side, options=options or {})


def _peek_target(sons, u: str, r: str):
    """``sons.target_of(u, r)`` without its side effect: a spare's hold is fixed the first
    time its target is asked for, so a probe that asked first would move it (the traced
    run would differ from the unprobed one). A spare not yet held has no target here."""
    ch = sons.uav[u].children[r]
    if ch.key is None and ch.handoff is None and ch.hold is None:
        return None
    return sons.target_of(u, r)


def _depths(sons) -> dict[str, int]:
    """UAV -> hop depth below its root (0 for a root)."""
    out = {}
    for u in sons.uav:
        d, v, seen = 0, u, set()
        while sons.uav[v].parent is not None and v not in seen:
            seen.add(v)
            v = sons.uav[v].parent
            d += 1
        out[u] = d
    return out


HISTORY = 150
"""Ticks of per-robot history kept to classify a departure."""


class HybridProbe:
    """Records departures of robots from a running hybrid formation."""

    def __init__(self, sim: Simulation):
        self.sim = sim
        app = sim.approach
        self.app = app
        self.sons = app.sons
        self.events: list[dict] = []
        self.last_drive: dict[str, int] = {}
        self.fallen_ticks: collections.Counter = collections.Counter()
        self.snapshots: list[dict] = []
        self.history = {r: collections.deque(maxlen=HISTORY) for r in self.sons.robot}
        self.pending: dict[str, dict] = {}
        from commsim.physics.camera import BEACON_CAMERA
        self.half_x, self.half_y, self.disc = BEACON_CAMERA.footprint(0.3)
        inner_step, inner_send = self.sons.robot_step, self.sons._send

        def send(a, b, kind, payload=None):
            if kind == "lost_dismiss" and b in self.sons.robot and a in self.sons.uav:
                self.pending[b] = self._state(b, a)
            inner_send(a, b, kind, payload)

        def robot_step(r, inbox):
            before = self.sons.robot[r].parent
            for m in inbox:
                if m.kind == "drive" and m.sender == before:
                    self.last_drive[r] = m.sent
            info = self.pending.pop(r, None)
            if info is None and before is not None:
                info = self._state(r, before)
            inner_step(r, inbox)
            after = self.sons.robot[r].parent
            if before is not None and after != before and sim.tick > app.warmup_ticks:
                kinds = {m.kind for m in inbox if m.sender == before}
                cause = ("handoff" if after is not None else
                         "dismissed" if "lost_dismiss" in kinds else "silence")
                info.update(cause=cause, new_parent=after, why=self._why(r, info, cause))
                self.events.append(info)

        self.sons._send = send
        self.sons.robot_step = robot_step
        sim.observers.append(self._observe)
        self.reflected: dict[str, int] = {}
        import commsim.behaviors.hybrid_formation as hf
        inner_reflect = hf.__dict__.setdefault("_unprobed_reflect", hf.reflect)

        def reflect(pos, yaw, skip, *a, **kw):
            before = yaw.copy()
            n = inner_reflect(pos, yaw, skip, *a, **kw)
            if n:
                for k in (before != yaw).nonzero()[0].tolist():
                    self.reflected[f"r{k}"] = sim.tick
            return n

        hf.reflect = reflect

    def _brain_phase(self) -> str:
        b = self.sons.main_brain()
        if b is None:
            return "none"
        return self.app.sweeps[self.app.unodes.index(b)].phase

    def _body(self, k: int, a: int) -> tuple[float, float]:
        w = self.sim.world
        rx, ry = w.robots.pos[k].tolist()
        ux, uy = w.uavs.pos[a].tolist()
        yaw = float(w.uavs.yaw[a])
        c, s = math.cos(yaw), math.sin(yaw)
        return c * (rx - ux) + s * (ry - uy), -s * (rx - ux) + c * (ry - uy)

    def _state(self, r: str, parent: str) -> dict:
        sim, sons = self.sim, self.sons
        k, a = int(r[1:]), int(parent[1:])
        rx, ry = sim.world.robots.pos[k].tolist()
        bx, by = self._body(k, a)
        inside = (abs(bx) + 0.014 <= self.half_x and abs(by) + 0.014 <= self.half_y
                  and bx * bx + by * by <= self.disc ** 2)
        ch = sons.uav[parent].children.get(r)
        key = ch.key if ch is not None else None
        target = _peek_target(sons, parent, r) if ch is not None else None
        slot_d = math.hypot(target[0] - bx, target[1] - by) if target is not None else None
        return {"robot": r, "tick": sim.tick, "step": sim.tick - self.app.warmup_ticks,
                "x": round(rx, 3), "y": round(ry, 3), "parent": parent,
                "depth": _depths(sons)[parent],
                "body": (round(bx, 3), round(by, 3)), "in_footprint": bool(inside),
                "slot": None if key is None else str(key),
                "handoff": None if ch is None else ch.handoff,
                "slot_dist": None if slot_d is None else round(slot_d, 3),
                "drive_age": sim.tick - self.last_drive.get(r, -10 ** 6),
                "phase": self._brain_phase(),
                "prox_max": round(float(sim.world.robots.prox[k].max()), 3)}

    def _why(self, r: str, info: dict, cause: str) -> str:
        """A first classification of what took the robot out of its parent's view."""
        if cause == "handoff":
            return "handoff"
        root = info["parent"]
        while self.sons.uav[root].parent is not None:
            root = self.sons.uav[root].parent
        if root != self.sons.main_brain():
            return "minor_tree"
        if self.sim.tick - self.reflected.get(r, -10 ** 6) <= 100:
            return "reflected"
        hist = list(self.history[r])[-100:]
        if not hist:
            return "unknown"
        if info.get("in_footprint"):
            return "occluded"
        spare = sum(1 for h in hist if h["state"] == "spare")
        hand = sum(1 for h in hist if h["state"] == "handoff")
        if spare > len(hist) / 2:
            return "spare_left_behind"
        if hand > len(hist) / 2:
            return "handoff_left_behind"
        d = [h["slot_dist"] for h in hist if h["slot_dist"] is not None]
        if d and d[-1] > d[0] + 0.2:
            return "fell_behind_slotted"
        return "other"

    def snapshot(self) -> dict:
        """Counts of robots by state, and each UAV's distance to its slot by depth."""
        sons = self.sons
        counts = collections.Counter(self._robot_state(r)[0] for r in sons.robot)
        lag: dict[int, float] = {}
        depth = _depths(sons)
        for u, st in sons.uav.items():
            if st.parent is None:
                continue
            ch = sons.uav[st.parent].children.get(u)
            t = sons.target_of(st.parent, u) if ch is not None else None
            if t is None:
                continue
            e = math.hypot(t[0] - ch.pose[0], t[1] - ch.pose[1])
            lag[depth[u]] = max(lag.get(depth[u], 0.0), round(e, 3))
        return {"tick": self.sim.tick, **counts, "brains": len(sons.brains()),
                "uav_lag_by_depth": dict(sorted(lag.items()))}

    def _robot_state(self, r: str) -> tuple[str, float | None]:
        sons = self.sons
        p = sons.robot[r].parent
        if p is None:
            return "free", None
        ch = sons.uav[p].children.get(r)
        if ch is None:
            return "unknown", None
        if ch.key is None:
            return ("handoff" if ch.handoff is not None else "spare"), None
        t = sons.target_of(p, r)
        if t is None:
            return "slotted", None
        bx, by = self._body(int(r[1:]), int(p[1:]))
        return "slotted", math.hypot(t[0] - bx, t[1] - by)

    def _observe(self, sim: Simulation) -> None:
        if sim.tick % 100 == 0:
            self.snapshots.append(self.snapshot())
        f = sim.field
        pos = sim.world.robots.pos.tolist()
        for r, hist in self.history.items():
            state, d = self._robot_state(r)
            x, y = pos[int(r[1:])]
            hist.append({"state": state, "slot_dist": d,
                         "outside": abs(x) > f.half_w or abs(y) > f.half_h})
        if sim.tick == self.app.warmup_ticks:
            for r, st in self.sons.robot.items():
                if st.parent is None:
                    k = int(r[1:])
                    x, y = sim.world.robots.pos[k].tolist()
                    self.events.append({"robot": r, "tick": sim.tick, "step": 0, "cause": "never",
                                        "why": "never", "x": round(x, 3), "y": round(y, 3)})
        if sim.tick > self.app.warmup_ticks:
            for r, st in self.sons.robot.items():
                if st.parent is None and not sim.world.robots.failed[int(r[1:])]:
                    self.fallen_ticks[r] += 1

    def summary(self) -> dict:
        """Extra facts at the end: tree depth, fallen-back ticks and the snapshots."""
        depth = _depths(self.sons)
        return {"max_depth": max(depth.values()) if depth else 0,
                "fallen_ticks": dict(self.fallen_ticks), "snapshots": self.snapshots}


class CentralProbe:
    """Departures of robots from the centralized formation (dismissed or silent)."""

    def __init__(self, sim: Simulation):
        self.sim = sim
        app = self.app = sim.approach
        self.events: list[dict] = []
        self.fallen_ticks: collections.Counter = collections.Counter()
        inner = app._leave

        def leave(k):
            r = app.nodes[k]
            x, y = sim.world.robots.pos[k].tolist()
            if sim.tick > app.warmup_ticks:
                self.events.append({"robot": r, "tick": sim.tick,
                                    "step": sim.tick - app.warmup_ticks,
                                    "cause": "dismissed" if app.slot_of[k] < 0 else "silence",
                                    "x": round(x, 3), "y": round(y, 3), "depth": 0,
                                    "phase": app.sweep.phase})
            inner(k)

        app._leave = leave
        sim.observers.append(self._observe)

    def _observe(self, sim):
        if sim.tick > self.app.warmup_ticks:
            for k in range(self.app.n):
                if self.app.parent[k] is None and not sim.world.robots.failed[k]:
                    self.fallen_ticks[self.app.nodes[k]] += 1

    def summary(self) -> dict:
        """Robot-ticks fallen back."""
        return {"max_depth": 0, "fallen_ticks": dict(self.fallen_ticks)}


def run(approach: str, robots: int, seed: int, options: dict | None = None) -> dict:
    """One trial with its departures."""
    sim = Simulation(scenario(approach, robots, seed, options))
    probe = (HybridProbe if approach == "hybrid_formation" else CentralProbe)(sim)
    t0 = time.perf_counter()
    res = sim.run()
    s = res.summary
    return {"approach": approach, "robots": robots, "seed": seed, "alpha": s["alpha"],
            "rho": s["rho"], "T": s["T"], "ticks": sim.tick,
            "tps": sim.tick / (time.perf_counter() - t0),
            "fallback_robots": s.get("fallback_robots"), "events": probe.events,
            "start_wait": (getattr(sim.approach, "left_at", None) or sim.warmup) - sim.warmup,
            **probe.summary()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--approach", default="hybrid_formation")
    ap.add_argument("--robots", type=int, nargs="*", default=[4, 8, 16, 32, 64, 128])
    ap.add_argument("--seeds", type=int, nargs="*", default=[1, 2])
    ap.add_argument("--set", action="append", default=[], metavar="OPTION=VALUE",
                    help="an approach option, e.g. shape=tree (JSON values)")
    ap.add_argument("--json", help="write every trial's record here")
    ap.add_argument("--snapshots", action="store_true", help="print the state every 100 ticks")
    ap.add_argument("--quiet", action="store_true", help="only the per-trial lines")
    args = ap.parse_args()
    options = {}
    for item in args.set:
        key, _, value = item.partition("=")
        try:
            options[key] = json.loads(value)
        except json.JSONDecodeError:
            options[key] = value
    out = []
    for n in args.robots:
        for seed in args.seeds:
            t = run(args.approach, n, seed, options)
            out.append(t)
            causes = collections.Counter(e.get("why", e["cause"]) for e in t["events"])
            print(f"N={n:4d} seed={seed:3d} alpha={t['alpha']:6.2f} rho={t['rho']:7.2f} "
                  f"T={t['T']:6d} fallen={t['fallback_robots']} depth={t['max_depth']} "
                  f"wait={t['start_wait']} "
                  f"{t['tps']:6.0f} t/s causes={dict(causes)}", flush=True)
            if args.snapshots:
                for snap in t.get("snapshots", []):
                    print("    snap", snap)
            if not args.quiet:
                for e in t["events"]:
                    print("   ", {k: v for k, v in e.items() if k != "robot"} | {"r": e["robot"]})
    if args.json:
        from commsim.atomic import write_json
        write_json(args.json, out)


if __name__ == "__main__":
    main()
