"""Scale: ticks per second and cost per robot-tick at N = 8, 64, 512 on scaled fields.

Each (approach, N) runs in a fresh child process, so that its peak RSS
(``resource.getrusage``) is its own: the child loads the compiled kernels, times a bare
simpy tick loop (the same-process baseline, as ``bench_engine.py``), then runs
``--repeats`` trials of ``--ticks`` ticks in all, warm-up included (the centralized
formation's first 1000 ticks are unrecorded; random_walk has none), and reports the
median wall-clock and CPU (``time.process_time``) rates. Fields keep the baseline density
(8 robots and 100 obstacles per 16 m^2, ``bench_engine.scaled_side``). The machine is
shared: compare the CPU figures and the ratios, not the wall-clock ones. Usage::

    python bench/bench_scale.py                                   # 8, 64, 512; 1500 ticks
    python bench/bench_scale.py --robots 8 512 --ticks 3000 --repeats 5
    python bench/bench_scale.py --full --approach centralized_formation --robots 512
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

from bench_engine import bare_simpy_ticks_per_second, load, scaled_side

from commsim import Scenario
from commsim.engine import registry
from commsim.engine.simulation import Simulation

APPROACHES = ("random_walk", "centralized_formation", "predetermined")
ROBOTS = (8, 64, 512)


def scenario(approach: str, robots: int, seed: int, ticks: int | None) -> Scenario:
    """The scaled-field scenario; ``ticks`` in all (warm-up included), None: to the end."""
    side = scaled_side(robots)
    warmup = registry.get(approach).warmup_ticks
    max_ticks = 10 ** 6 if ticks is None else ticks - warmup
    if max_ticks < 1:
        raise SystemExit(f"--ticks must exceed the {warmup}-tick warm-up of {approach}")
    return Scenario(approach=approach, robots=robots, obstacles=round(100 * side * side / 16),
                    seed=seed, max_ticks=max_ticks, field_width=side, field_height=side)


def one(approach: str, robots: int, ticks: int | None, repeats: int) -> dict:
    """Child process: warm the kernels, time the baseline, run the repeats."""
    Simulation(scenario("random_walk", 8, 0, 20)).run()  # load the compiled kernels
    base = bare_simpy_ticks_per_second()
    runs = []
    for rep in range(repeats):
        sim = Simulation(scenario(approach, robots, rep, ticks))
        w0, c0 = time.perf_counter(), time.process_time()
        res = sim.run()
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        runs.append({"ticks": sim.tick, "recorded": res.summary["T"], "wall": wall, "cpu": cpu,
                     "alpha": res.summary["alpha"], "msgs": res.summary["msgs_sent"]})
    return {"approach": approach, "robots": robots, "side": scaled_side(robots),
            "base": base, "runs": runs,
            "rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def summarise(r: dict) -> dict:
    """Medians over the repeats (rates per run, then the median)."""
    runs = r["runs"]
    wall = statistics.median(x["ticks"] / x["wall"] for x in runs)
    cpu = statistics.median(x["ticks"] / x["cpu"] for x in runs)
    n = r["robots"]
    return {**r, "tps": wall, "cpu_tps": cpu, "us_rt": 1e6 / (wall * n),
            "cpu_us_rt": 1e6 / (cpu * n), "ticks": statistics.median(x["ticks"] for x in runs),
            "recorded": statistics.median(x["recorded"] for x in runs),
            "msgs_per_tick": statistics.median(x["msgs"] / x["ticks"] for x in runs)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--approach", nargs="*", default=list(APPROACHES))
    ap.add_argument("--robots", type=int, nargs="*", default=list(ROBOTS))
    ap.add_argument("--ticks", type=int, default=1500, help="ticks per run, warm-up included")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--full", action="store_true", help="run each trial to its end instead")
    ap.add_argument("--one", nargs=2, metavar=("APPROACH", "N"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    ticks = None if args.full else args.ticks
    if args.one:
        print(json.dumps(one(args.one[0], int(args.one[1]), ticks, args.repeats)))
        return
    print(f"scale, {'whole trials' if args.full else f'{args.ticks} ticks'}, median of "
          f"{args.repeats}; {load()} at the start", flush=True)
    rows = []
    for name in args.approach:
        for n in args.robots:
            cmd = [sys.executable, str(Path(__file__)), "--one", name, str(n),
                   "--ticks", str(args.ticks), "--repeats", str(args.repeats)]
            if args.full:
                cmd.append("--full")
            out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
            rows.append(summarise(json.loads(out.splitlines()[-1])))
            r = rows[-1]
            print(f"{name:22s} N={n:4d} {r['side']:6.2f} m  ticks {r['ticks']:6.0f} "
                  f"(recorded {r['recorded']:6.0f})  {r['tps']:8,.0f} t/s wall "
                  f"{r['cpu_tps']:8,.0f} t/s CPU  {r['us_rt']:7.2f} us/robot-tick wall "
                  f"{r['cpu_us_rt']:7.2f} CPU  msgs/tick {r['msgs_per_tick']:7.1f}  "
                  f"bare simpy {r['base']:,.0f} t/s  peak RSS {r['rss_mib']:6.0f} MiB",
                  flush=True)
    print()
    print(f"{load()} at the end")
    print(f"{'approach':22s} {'N':>4s} {'ticks/s':>9s} {'CPU t/s':>9s} {'us/r-t':>7s} "
          f"{'CPU us/r-t':>10s} {'vs bare':>8s} {'RSS MiB':>8s}")
    for r in rows:
        print(f"{r['approach']:22s} {r['robots']:4d} {r['tps']:9,.0f} {r['cpu_tps']:9,.0f} "
              f"{r['us_rt']:7.2f} {r['cpu_us_rt']:10.2f} {r['tps'] / r['base']:8.5f} "
              f"{r['rss_mib']:8.0f}")
    for name in args.approach:
        by_n = {r["robots"]: r for r in rows if r["approach"] == name}
        if 8 in by_n and 512 in by_n:
            w = by_n[512]["us_rt"] / by_n[8]["us_rt"]
            c = by_n[512]["cpu_us_rt"] / by_n[8]["cpu_us_rt"]
            print(f"{name}: cost per robot-tick at 512 / at 8 = {w:.2f} wall, {c:.2f} CPU")


if __name__ == "__main__":
    main()
