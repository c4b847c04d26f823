"""Formations at any size: the star, the SoNS caterpillar and the balanced tree from 4 to 512.

Runs ``--seeds`` trials per (N, shape) with the default network on fields that keep the
baseline density (8 robots and 100 obstacles per 16 m^2; 4 and 16 robots on the study's
4 m field), appends one JSON line per trial to ``--out`` (a rerun skips the trials already
there, so an interrupted run resumes), and prints per N and shape: α mean (min), ρ, the
robots fallen back to the random walk per trial, the tree depth, the most hops from the
brain to a robot, the most messages one node sent in a tick, the mean age of the orders
robots acted on, T, and ticks per second of wall time (the machine is shared: read the
ticks/s as an indication, ``bench/bench_scale.py`` is the speed benchmark). The largest
sizes run first, on ``--workers`` processes. Usage::

    python bench/formation_scale.py --robots 32 64 128 --seeds 1 2 3 4 5 --out /tmp/scale.jsonl
    python bench/formation_scale.py --robots 512 --shapes tree --seeds 1 --workers 1
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from formation_losses import field_for

from commsim import Scenario, run_trial

SHAPES = {"star": ("centralized_formation", {}),
          "caterpillar": ("hybrid_formation", {}),
          "tree": ("hybrid_formation", {"shape": "tree"})}
"""Shape name -> (approach, options)."""
KEEP = ("alpha", "rho", "T", "finished", "ticks", "wall_s", "fallback_robots", "tree_depth",
        "hops_max", "msgs_node_tick_max", "order_age_mean", "queue_peak", "latency_mean")


def one(robots: int, shape: str, seed: int) -> dict:
    """One trial's summary, reduced to :data:`KEEP`, with its key."""
    approach, options = SHAPES[shape]
    side, obstacles = field_for(robots)
    sc = Scenario(approach=approach, robots=robots, obstacles=obstacles, seed=seed,
                  field_width=side, field_height=side, options=options)
    s = run_trial(sc).summary
    return {"robots": robots, "shape": shape, "seed": seed, **{k: s.get(k) for k in KEEP}}


def table(rows: list[dict]) -> str:
    """The results table, one line per (N, shape)."""
    head = (f"{'N':>4} {'shape':<12} {'n':>2} {'alpha mean (min)':>17} {'rho':>7} "
            f"{'fallen back per trial':<24} {'depth':>5} {'hops':>4} {'msgs/node':>9} "
            f"{'order age':>9} {'T':>7} {'ticks/s':>8}")
    out = [head, "-" * len(head)]
    keys = sorted({(r["robots"], list(SHAPES).index(r["shape"])) for r in rows})
    for n, si in keys:
        shape = list(SHAPES)[si]
        g = sorted((r for r in rows if r["robots"] == n and r["shape"] == shape),
                   key=lambda r: r["seed"])
        a = [r["alpha"] for r in g]
        fb = ",".join(str(int(r["fallback_robots"] or 0)) for r in g)
        cut = sum(not r["finished"] for r in g)

        def med(k, rows=g):
            vals = [r[k] for r in rows if r.get(k) is not None and r[k] >= 0]
            return statistics.median(vals) if vals else float("nan")

        rate = sum(r["ticks"] for r in g) / max(sum(r["wall_s"] for r in g), 1e-9)
        fin = [r["T"] for r in g if r["finished"]]
        t = f"{statistics.mean(fin):7.0f}" if fin else "    n/a"
        out.append(f"{n:>4} {shape:<12} {len(g):>2} {statistics.mean(a):8.2f} ({min(a):6.2f}) "
                   f"{statistics.mean(r['rho'] for r in g):7.2f} {fb[:24]:<24} "
                   f"{med('tree_depth'):5.0f} {med('hops_max'):4.0f} "
                   f"{med('msgs_node_tick_max'):9.0f} {med('order_age_mean'):9.2f} {t} "
                   f"{rate:8.0f}" + (f"  ({cut} censored)" if cut else ""))
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", type=int, nargs="+", default=[4, 16, 32, 64, 128])
    ap.add_argument("--shapes", nargs="+", choices=list(SHAPES), default=list(SHAPES))
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("/tmp/formation_scale.jsonl"))
    args = ap.parse_args(argv)
    rows = []
    if args.out.exists():
        rows = [json.loads(line) for line in args.out.read_text().splitlines() if line]
    done = {(r["robots"], r["shape"], r["seed"]) for r in rows}
    todo = [(n, sh, s) for n in sorted(args.robots, reverse=True) for sh in args.shapes
            for s in args.seeds if (n, sh, s) not in done]
    print(f"{len(todo)} trials to run, {len(done)} already in {args.out}; "
          f"load {' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    with ProcessPoolExecutor(args.workers) as pool, args.out.open("a") as f:
        futures = {pool.submit(one, *job): job for job in todo}
        for fut in as_completed(futures):
            r = fut.result()
            f.write(json.dumps(r) + "\n")
            f.flush()
            rows.append(r)
            print(f"  N={r['robots']} {r['shape']} seed {r['seed']}: alpha {r['alpha']:.2f}, "
                  f"fallen back {r['fallback_robots']}, {r['ticks']} ticks in "
                  f"{r['wall_s']:.0f} s", flush=True)
    wanted = [r for r in rows if r["robots"] in args.robots and r["shape"] in args.shapes
              and r["seed"] in args.seeds]
    print(table(wanted))
    print(f"load {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
