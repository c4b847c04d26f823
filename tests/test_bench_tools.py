"""The profiling tool in bench/ still runs against the code it profiles (it wraps the
approaches' camera objects and kernels, and broke once when a camera gained a method)."""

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
