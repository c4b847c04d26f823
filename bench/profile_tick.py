"""Where a tick's microseconds go, per approach: ``python bench/profile_tick.py APPROACH``.

One trial at the study's size (8 robots, 100 obstacles by default) runs with its tick
stages, its network calls, its camera calls and every Python-to-numba call wrapped in
timers, after a warm-up trial (so nothing is compiled while timing). Each timer keeps
its exclusive time (its children's time taken out) and the calibrated cost of the timer
itself is subtracted, so the rows add up to the measured wall time of the trial:

- ``simpy + tick loop``: everything outside the stages (the simpy event, the loop body);
- ``physics``, ``network ...``, ``controller ...``, ``recorder``, ``termination``: the
  Python around each stage's compiled calls;
- ``camera``: the Python of the camera (its compiled part is a ``numba`` row);
- ``numba dispatch``: the fixed cost of entering compiled code (argument typing and
  unboxing), measured with a do-nothing kernel of the same arguments for each kernel;
- ``numba <kernel>``: the rest of each kernel's time, the compiled work itself.

Timing perturbs what it times; the rows are a guide to where the cost is, and a trial
run without the timers is printed beside them (``unwrapped``). The clock is this thread's
CPU time by default (``--clock cpu``): on a shared machine wall time also counts the
time other processes hold the core. Usage::

    python bench/profile_tick.py random_walk
    python bench/profile_tick.py hybrid_formation --robots 16 --max-ticks 4000
    python bench/profile_tick.py beacons --cprofile     # the plain cProfile view too
"""

from __future__ import annotations

import argparse
import collections
import cProfile
import os
import pstats
import sys
import time

import numba
from numba.core.registry import CPUDispatcher

from commsim import Scenario
from commsim.engine.simulation import Simulation

_now = time.perf_counter_ns


class Timers:
    """Exclusive time and call counts per label, with a stack for nesting."""

    def __init__(self, cost: float = 0.0):
        self.cost = cost
        """Nanoseconds a timer adds to the time of whatever encloses it."""
        self.excl = collections.Counter()
        self.calls = collections.Counter()
        self.top_overhead = 0.0
        self.stack: list[list] = []  # [label, start, child time]

    def wrap(self, label: str, fn):
        stack, excl, calls, cost = self.stack, self.excl, self.calls, self.cost

        def timed(*args, **kwargs):
            frame = [label, _now(), 0]
            stack.append(frame)
            try:
                return fn(*args, **kwargs)
            finally:
                dt = _now() - frame[1]
                stack.pop()
                excl[label] += dt - frame[2]
                calls[label] += 1
                if stack:
                    stack[-1][2] += dt + cost
                else:
                    self.top_overhead += cost
        timed.__wrapped__ = fn
        return timed


def timer_cost(reps: int = 200_000) -> float:
    """Nanoseconds a timer adds to its caller's measured time per wrapped call."""
    t = Timers()
    outer = t.wrap("outer", lambda f: [f() for _ in range(reps)])
    inner = t.wrap("inner", lambda: None)
    bare = _now()
    [(lambda: None)() for _ in range(reps)]
    bare = _now() - bare
    outer(inner)
    return max(t.excl["outer"] - bare, 0) / reps


def noop_kernel(nargs: int):
    """A compiled do-nothing function of ``nargs`` arguments."""
    names = ", ".join(f"a{k}" for k in range(nargs))
    scope: dict = {}
    exec(f"def noop({names}):\n    return 0\n", scope)
    return numba.njit(scope["noop"])


def dispatch_cost(args, reps: int = 20_000) -> float:
    """Nanoseconds to call a do-nothing kernel with ``args`` (typing and unboxing)."""
    fn = noop_kernel(len(args))
    fn(*args)
    t0 = _now()
    for _ in range(reps):
        fn(*args)
    return (_now() - t0) / reps


def wrap_kernels(timers: Timers) -> dict[str, tuple]:
    """Replace every numba kernel reachable from commsim modules by a timed wrapper.

    Compiled callers keep their direct binding (they were compiled in the warm-up), so
    only Python-to-numba calls go through a wrapper. Returns kernel name -> first args.
    """
    first_args: dict[str, tuple] = {}
    wrappers: dict[int, object] = {}
    for name, mod in list(sys.modules.items()):
        if not name.startswith("commsim") or mod is None:
            continue
        for attr, value in list(vars(mod).items()):
            if not isinstance(value, CPUDispatcher):
                continue
            if id(value) not in wrappers:
                label = f"numba {value.py_func.__name__}"
                inner = timers.wrap(label, value)

                def recorder(*args, _inner=inner, _label=label):
                    first_args.setdefault(_label, args)
                    return _inner(*args)
                wrappers[id(value)] = recorder
            setattr(mod, attr, wrappers[id(value)])
    return first_args


def wrap_stages(sim: Simulation, timers: Timers) -> None:
    """Time the tick's stages and the controller's network and camera calls."""
    net, world, app, rec = sim.network, sim.world, sim.approach, sim.recorder
    for obj, attr, label in (
            (world, "step", "physics"), (world, "move", "physics"), (world, "sense", "physics"),
            (net, "deliver", "network deliver"), (net, "end_tick", "network end_tick"),
            (net, "send", "network send"), (net, "send_many", "network send"),
            (net, "inbox", "network inbox"),
            (app, "control", "controller"), (app, "post_step", "controller post_step"),
            (app, "finished", "termination"), (rec, "record", "recorder")):
        if hasattr(obj, attr):
            setattr(obj, attr, timers.wrap(label, getattr(obj, attr)))
    for attr, value in list(vars(app).items()):  # camera objects held by the approach
        if callable(value) and type(value).__module__ == "commsim.physics.camera":
            setattr(app, attr, _Timed(value, timers.wrap("camera", value)))


class _Timed:
    """A camera object whose calls are timed; its other attributes (``sightings``, the
    buffers) are the object's own."""

    def __init__(self, obj, timed):
        self._obj, self._timed = obj, timed

    def __call__(self, *args, **kwargs):
        return self._timed(*args, **kwargs)

    def __getattr__(self, name):
        return getattr(self._obj, name)


def scenario(args, seed: int) -> Scenario:
    return Scenario(approach=args.approach, robots=args.robots, obstacles=args.obstacles,
                    seed=seed, max_ticks=args.max_ticks)


def unwrapped_rate(args) -> float:
    sim = Simulation(scenario(args, args.seed))
    t0 = _now()
    sim.run()
    return sim.tick / ((_now() - t0) / 1e9)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("approach")
    ap.add_argument("--robots", type=int, default=8)
    ap.add_argument("--obstacles", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--max-ticks", type=int, default=3000)
    ap.add_argument("--cprofile", action="store_true", help="also print a cProfile top 25")
    ap.add_argument("--clock", choices=("cpu", "wall"), default="cpu",
                    help="this thread's CPU time (default) or wall time")
    args = ap.parse_args()
    global _now
    _now = time.thread_time_ns if args.clock == "cpu" else time.perf_counter_ns

    Simulation(scenario(args, 0)).run()  # warm-up: compile or load every kernel
    rate = unwrapped_rate(args)

    cost = timer_cost()
    timers = Timers(cost)
    first_args = wrap_kernels(timers)
    sim = Simulation(scenario(args, args.seed))
    wrap_stages(sim, timers)
    t0 = _now()
    sim.run()
    wall = _now() - t0
    ticks = sim.tick

    rows = dict(timers.excl)
    total_calls = sum(timers.calls.values())
    dispatch = 0.0
    for label, args_ in first_args.items():
        d = dispatch_cost(args_) * timers.calls[label]
        d = min(d, rows[label])
        rows[label] -= d
        dispatch += d
    rows["numba dispatch"] = dispatch
    rows["simpy + tick loop"] = max(wall - sum(timers.excl.values()) - timers.top_overhead, 0)
    load = os.getloadavg()
    print(f"{args.approach}: {args.robots} robots, {args.obstacles} obstacles, {ticks} ticks; "
          f"{args.clock} clock; load {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print(f"unwrapped: {rate:,.0f} ticks/s = {1e6 / rate:.1f} us/tick; "
          f"timed run {wall / 1e3 / ticks:.1f} us/tick ({cost:.0f} ns per timer, "
          f"{total_calls / ticks:.1f} timed calls per tick, subtracted)")
    print(f"{'where':34s} {'us/tick':>9s} {'share':>7s} {'calls/tick':>11s}")
    measured = sum(rows.values())
    for label, ns in sorted(rows.items(), key=lambda kv: -kv[1]):
        per = ns / 1e3 / ticks
        print(f"{label:34s} {per:9.2f} {ns / measured:7.1%} "
              f"{timers.calls.get(label, 0) / ticks:11.2f}")
    print(f"{'sum':34s} {measured / 1e3 / ticks:9.2f}")

    if args.cprofile:
        sim = Simulation(scenario(args, args.seed))
        prof = cProfile.Profile()
        prof.enable()
        sim.run()
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(25)


if __name__ == "__main__":
    main()
