"""An interrupted sweep (Ctrl-C, SIGTERM) stops its workers at once, keeps the trials it
finished, says so in one line, and ``--resume`` runs the rest; a killed one (``kill -9``)
takes its workers with it (Linux)."""

import os
import re
import shlex
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest

from commsim.experiments import run as run_module
from commsim.experiments.config import SweepConfig
from commsim.experiments.progress import Progress
from commsim.experiments.run import SweepInterrupted, run_sweep
from commsim.experiments.store import load_manifest, load_summaries

SLOW_WALK = '''
"""The random walk, slowed by a sleep every tick after the first trial of a process (the
first trial of each worker is quick, so that one is written before the slow ones run)."""
import os
import time

from commsim.behaviors.random_walk import RandomWalk
from commsim.engine.registry import register

_TRIALS = {}


@register
class SlowWalk(RandomWalk):
    name = "slow_walk"
    summary = "test only: the random walk, slowed down"

    def setup(self):
        pid = os.getpid()
        _TRIALS[pid] = _TRIALS.get(pid, 0) + 1
        self.pause = float(os.environ.get("SLOW_WALK_SLEEP", "0")) if _TRIALS[pid] > 1 else 0
        return super().setup()

    def post_step(self, tick):
        time.sleep(self.pause)
        super().post_step(tick)
'''
TRIALS = 6
MESSAGE = re.compile(r"^commsim: interrupted: (\d+) of 6 trials written to (.+); "
                     r"resume with: (commsim sweep .* --resume)$", re.MULTILINE)


def _default_sigint() -> None:
    """In the sweep's process before exec: Ctrl-C as on a terminal's foreground job.

    A shell without job control starts background commands with SIGINT ignored, and an
    ignored signal stays ignored across exec, so a suite run as ``cmd &`` would give the
    sweep a SIGINT it cannot receive."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def descendants(pid: int) -> list[int]:
    """The pids of a process's children and their children."""
    try:
        import psutil
    except ImportError:
        found = []
        for task in Path(f"/proc/{pid}/task").iterdir():
            for child in map(int, (task / "children").read_text().split()):
                found += [child, *descendants(child)]
        return found
    return [p.pid for p in psutil.Process(pid).children(recursive=True)]


def alive(pid: int) -> bool:
    """The process exists and is not a zombie (its state in /proc)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads process states in /proc")
@pytest.mark.parametrize("how", ["SIGINT to the group", "SIGTERM", "SIGKILL"])
def test_an_interrupted_pool_sweep_stops_its_workers_and_resumes(tmp_path, how):
    plugin = tmp_path / "slow_walk.py"
    plugin.write_text(SLOW_WALK)
    out = tmp_path / "out"
    cfg = tmp_path / "slow.toml"
    cfg.write_text(textwrap.dedent(f"""
        name = "slow"
        replicates = {TRIALS}
        out = "{out}"
        plugins = ["{plugin}"]
        [base]
        approach = "slow_walk"
        robots = 4
        max_ticks = 400
        """))
    # 400 ticks of 50 ms: a slow trial takes 20 s, longer than the exit is given below
    env = dict(os.environ, SLOW_WALK_SLEEP="0.05")
    proc = subprocess.Popen([sys.executable, "-m", "commsim", "sweep", str(cfg),
                             "--workers", "2", "--chunk-trials", "1", "--no-progress"],
                            cwd=tmp_path, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            if [p for p in (out / "parts").glob("*.parquet") if not p.name.startswith(".")]:
                break
            time.sleep(0.02)
        assert proc.poll() is None, proc.stderr.read()
        workers = descendants(proc.pid)
        assert len(workers) >= 2
        if how == "SIGINT to the group":  # what Ctrl-C on a terminal does
            os.killpg(proc.pid, signal.SIGINT)
        else:
            os.kill(proc.pid, getattr(signal, how))
        status = proc.wait(timeout=15)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    err = proc.stderr.read()
    assert status == {"SIGTERM": 143, "SIGKILL": -9}.get(how, 130), err
    assert "Traceback" not in err, err
    found = MESSAGE.search(err)
    said = [line for line in err.splitlines() if "interrupted" in line]
    if how != "SIGKILL":  # one line (a fresh kernel cache adds the compiling note before it)
        assert found and said == [found.group(0)], err
    else:  # a killed sweep says nothing
        assert said == [], err
    for pid in workers:  # ended (and reaped), even when the parent was killed outright
        end = time.monotonic() + 5
        while alive(pid) and time.monotonic() < end:
            time.sleep(0.05)
        assert not alive(pid), f"worker {pid} still runs"

    kept = load_summaries(out)
    assert 1 <= len(kept) < TRIALS and kept["trial_id"].is_unique
    if how == "SIGKILL":
        assert load_manifest(out)["status"] == "running"
        again = ["commsim", "sweep", str(cfg), "--resume"]
    else:
        assert int(found.group(1)) == len(kept) and Path(found.group(2)) == out
        manifest = load_manifest(out)
        assert manifest["status"] == "incomplete" and manifest["runs"][-1]["interrupted"]
        again = shlex.split(found.group(3))  # the command the message gives
    resumed = subprocess.run([sys.executable, "-m", *again], cwd=tmp_path,
                             env=dict(os.environ, SLOW_WALK_SLEEP="0"),
                             capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    every = load_summaries(out)
    assert len(every) == TRIALS and every["trial_id"].is_unique
    before = every.set_index("trial_id").loc[kept["trial_id"]].reset_index()
    pd.testing.assert_frame_equal(kept, before[kept.columns])  # kept, not run again
    assert load_manifest(out)["status"] == "complete"


class _CtrlCAfterFirst(Progress):
    """A progress bar whose first update is where Ctrl-C lands in the parent."""

    def update(self, n: int = 1, failed: bool = False) -> None:
        super().update(n, failed)
        raise KeyboardInterrupt


def _config(out) -> SweepConfig:
    return SweepConfig.from_dict({
        "name": "ctrl-c", "replicates": 4, "out": str(out),
        "base": {"approach": "random_walk", "max_ticks": 1500, "obstacles": 60},
        "axes": {"robots": [4, 8]}})


@pytest.mark.parametrize("backend", ["serial", "pool", "dask"])
def test_ctrl_c_in_the_parent_keeps_what_finished_on_every_backend(tmp_path, monkeypatch,
                                                                   backend):
    import multiprocessing

    cfg = _config(tmp_path / "x")
    ref = load_summaries(run_sweep(cfg, workers=1, progress=False, out=tmp_path / "ref"))
    out = tmp_path / backend
    options = {"serial": {"workers": 1}, "pool": {"workers": 2}}.get(backend)
    client = None
    if backend == "dask":
        distributed = pytest.importorskip("distributed")
        client = distributed.Client(processes=False, n_workers=1, threads_per_worker=1,
                                    dashboard_address=None)
        options = {"scheduler": client}
    try:
        monkeypatch.setattr(run_module, "Progress", _CtrlCAfterFirst)
        with pytest.raises(SweepInterrupted) as stop:
            run_sweep(cfg, progress=False, out=out, **options)
        monkeypatch.undo()
        assert (stop.value.written, stop.value.total, stop.value.folder) == (1, 8, out)
        assert multiprocessing.active_children() == []  # the pool's workers are gone
        if client is not None:  # nothing left queued or running on the cluster
            def busy(dask_scheduler):
                return [k for k, ts in dask_scheduler.tasks.items()
                        if ts.state in ("queued", "processing", "waiting", "no-worker")]
            end = time.monotonic() + 15
            while client.run_on_scheduler(busy) and time.monotonic() < end:
                time.sleep(0.05)
            assert client.run_on_scheduler(busy) == []
        kept = load_summaries(out)
        assert len(kept) == 1 and load_manifest(out)["runs"][-1]["interrupted"]
        run_sweep(cfg, progress=False, out=out, resume=True, **options)
    finally:
        if client is not None:
            client.close()
    every = load_summaries(out)
    pd.testing.assert_frame_equal(every.drop(columns="wall_s"), ref.drop(columns="wall_s"))
