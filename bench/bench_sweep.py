"""A 40-trial random-walk sweep with 1 worker (in-process) and with 2 (process pool).

Run: ``python bench/bench_sweep.py [--max-ticks N]``. Prints both wall times and their
ratio (target <= 0.6 on 2 free cores). Each timing runs in a fresh interpreter, so both
include imports and numba cache loading, as a user's ``commsim sweep`` would.
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time

CHILD = """
import json, sys, time
t0 = time.perf_counter()
from commsim.sweep import SweepConfig, run_sweep
cfg = SweepConfig(name="bench", base={"approach": "random_walk", "max_ticks": %(ticks)d},
                  axes={"robots": [4, 8, 12, 16]}, conditions=[], replicates=10,
                  out=%(out)r)
run_sweep(cfg, workers=%(workers)d, progress=False)
print(json.dumps({"wall_s": time.perf_counter() - t0}))
"""


def timed(workers: int, ticks: int) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        code = CHILD % {"ticks": ticks, "out": f"{tmp}/r", "workers": workers}
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                             text=True).stdout
        json.loads(out.strip().splitlines()[-1])
        return time.perf_counter() - t0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--max-ticks", type=int, default=4000)
    args = p.parse_args()
    one = timed(1, args.max_ticks)
    two = timed(2, args.max_ticks)
    print(f"40 trials, random_walk, max_ticks {args.max_ticks}")
    print(f"1 worker : {one:6.2f} s")
    print(f"2 workers: {two:6.2f} s")
    print(f"ratio    : {two / one:6.2f}  (target <= 0.6)")


if __name__ == "__main__":
    main()
