"""The tools in bench/ still run against the code they probe (the profiler wraps the
approaches' camera objects and kernels, and broke once when a camera gained a method)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"


@pytest.mark.parametrize("approach", ["hybrid_formation", "centralized_formation"])
def test_profile_tick_runs_and_accounts_for_the_tick(approach):
    out = subprocess.run([sys.executable, str(BENCH / "profile_tick.py"), approach,
                          "--max-ticks", "30"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    lines = out.stdout.splitlines()
    assert lines[0].startswith(f"{approach}: 8 robots")
    assert any(line.startswith("controller ") for line in lines)
    assert any(line.startswith("camera ") or line.startswith("numba _detect_all")
               for line in lines)
    assert lines[-1].startswith("sum ")


def test_the_start_probe_samples_the_wait_until_the_line_leaves():
    out = subprocess.run([sys.executable, str(BENCH / "formation_start.py"), "--robots", "32",
                          "--seed", "3", "--shape", "tree", "--every", "250"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    rows = [json.loads(line) for line in out.stdout.splitlines()]
    assert rows[0]["tick"] == 0 and rows[0]["left"] is None
    assert set(rows[0]["not_assembled"]) == {"free_slot", "far", "branch"}
    assert [r["tick"] for r in rows] == [250 * k for k in range(len(rows))]
    assert rows[-1]["left"] is not None  # it stops once the line has left
    assert all(r["left"] is None for r in rows[:-1])
