"""Both formations on the study's eight conditions, beside the study's cells.

Runs ``--seeds`` trials per (formation, condition) on the study's field (4 m, 8 robots,
100 generated obstacles unless the condition says otherwise), appends one JSON line per
trial to ``--out`` (a rerun skips the trials already there, so an interrupted run resumes)
and prints M (SD) of alpha, rho and T, the trials with a robot fallen back, and the
study's M. Usage::

    python bench/formation_conditions.py --seeds 30 --out /tmp/conditions.jsonl
    python bench/formation_conditions.py --seeds 50 --conditions robots=4 robots=16
    python bench/formation_conditions.py --seeds 10 --set shape=tree
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
from pathlib import Path

from commsim import Scenario, run_trial

FORMATIONS = ("hybrid_formation", "centralized_formation")
CONDITIONS = {
    "obstacles=100": {}, "obstacles=200": {"obstacles": 200}, "obstacles=300": {"obstacles": 300},
    "failures=2": {"faults": {"ground": 2}}, "failures=4": {"faults": {"ground": 4}},
    "failures=6": {"faults": {"ground": 6}}, "robots=4": {"robots": 4},
    "robots=16": {"robots": 16},
}
STUDY_TABLE = Path("/work/shared/reference/study_tables.csv")


def study_cells(path: Path = STUDY_TABLE) -> dict[tuple[str, str], dict[str, float]]:
    """(condition, approach) -> the study's M of alpha, rho and T (empty if no file)."""
    if not path.exists():
        return {}
    with path.open() as f:
        return {(r["condition"], r["approach"]): {k: float(r[f"M_{k}"]) for k in
                                                 ("alpha", "rho", "T")}
                for r in csv.DictReader(f)}


def done(out: Path) -> dict[tuple, dict]:
    """Trials already in ``out``, keyed by (approach, condition, seed, options)."""
    rows = {}
    if out.exists():
        for line in out.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                rows[(r["approach"], r["condition"], r["seed"], r["options"])] = r
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--approach", nargs="*", default=list(FORMATIONS))
    ap.add_argument("--conditions", nargs="*", default=list(CONDITIONS))
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--set", action="append", default=[], metavar="OPTION=VALUE",
                    help="an approach option (JSON value), e.g. nudge_interrupts_turn=true")
    ap.add_argument("--out", default="results/formation_conditions.jsonl",
                    help="one JSON line per trial (its folder is made; results/ is ignored)")
    args = ap.parse_args()
    options = {}
    for item in args.set:
        key, _, value = item.partition("=")
        try:
            options[key] = json.loads(value)
        except json.JSONDecodeError:
            options[key] = value
    tag = json.dumps(options, sort_keys=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    rows = done(out)
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    for approach in args.approach:
        for cond in args.conditions:
            for seed in seeds:
                key = (approach, cond, seed, tag)
                if key in rows:
                    continue
                sc = Scenario.from_dict({"approach": approach, "seed": seed,
                                         "options": options, **CONDITIONS[cond]})
                s = run_trial(sc).summary
                rows[key] = {"approach": approach, "condition": cond, "seed": seed,
                             "options": tag, "alpha": s["alpha"], "rho": s["rho"],
                             "T": s["T"], "fallback_robots": s.get("fallback_robots", 0)}
                with out.open("a") as f:
                    f.write(json.dumps(rows[key]) + "\n")
    study = study_cells()
    print(f"options {tag}; seeds {seeds.start}-{seeds.stop - 1}")
    print(f"{'approach':22s} {'condition':14s} {'alpha':>15s} {'rho':>15s} {'T':>13s} "
          f"{'fb trials':>9s}  study (alpha, rho, T)")
    for approach in args.approach:
        for cond in args.conditions:
            rs = [rows[(approach, cond, s, tag)] for s in seeds]

            def ms(k, rs=rs):
                x = [r[k] for r in rs]
                sd = statistics.stdev(x) if len(x) > 1 else 0.0
                return f"{statistics.mean(x):7.2f} ({sd:5.2f})"

            fb = sum(1 for r in rs if r["fallback_robots"])
            ref = study.get((cond, approach))
            ref_s = f"{ref['alpha']:.2f}, {ref['rho']:.2f}, {ref['T']:.0f}" if ref else "-"
            print(f"{approach:22s} {cond:14s} {ms('alpha')} {ms('rho')} {ms('T')} "
                  f"{fb:6d}/{len(rs):<3d} {ref_s}")


if __name__ == "__main__":
    main()
