"""Running a sweep: the trials not yet in its results folder, on a backend, stored as
they finish (:func:`run_sweep`). A sweep can be interrupted and resumed; finished trials
are never lost or run twice.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import importlib.util
import logging
import os
from pathlib import Path
from typing import Any

import numpy as np

from commsim.config.errors import ConfigError
from commsim.config.scenario import load_toml
from commsim.experiments.backends import dask_client, run_dask, run_pool, run_serial
from commsim.experiments.config import SweepConfig, check_count, normalized
from commsim.experiments.plan import Trial, canonical_json, condition_keys, expand, submission_order
from commsim.experiments.progress import Progress
from commsim.experiments.provenance import provenance
from commsim.experiments.store import PartWriter, ResultStore, load_summaries

__all__ = ["SweepInterrupted", "require_dask", "run_sweep"]

log = logging.getLogger(__name__)

class SweepInterrupted(KeyboardInterrupt):
    """A sweep stopped by an interrupt: the trials finished before it are stored, the ones
    running were dropped, and ``resume=True`` runs the rest.

    A :class:`KeyboardInterrupt`, so that code which stops on Ctrl-C stops on it too.

    Parameters
    ----------
    written : int
        Trials of the sweep stored in its results folder (earlier runs' included).
    total : int
        Trials of the sweep.
    folder : Path
        The results folder.
    """

    def __init__(self, written: int, total: int, folder: Path):
        super().__init__(f"{written} of {total} trials written to {folder}")
        self.written, self.total, self.folder = written, total, folder


def _scalar(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, list | tuple | dict):
        return canonical_json(value)
    return value


def _record(trial: Trial, outcome: dict[str, Any]) -> dict[str, Any]:
    """A store record: the flat summary row plus the series."""
    row: dict[str, Any] = {"trial_id": trial.trial_id, "condition_id": trial.condition_id,
                           "replicate": trial.replicate, "seed": trial.seed}
    row.update({k: _scalar(v) for k, v in trial.condition.items()})
    s = trial.scenario
    summary = outcome.get("summary") or {"approach": s.approach, "robots": s.robots,
                                         "obstacles": s.obstacles}
    for key, value in summary.items():
        row.setdefault(key, _scalar(value))  # condition values win over echoes
    row["status"], row["error"] = outcome["status"], outcome["error"]
    return {"row": row, "series": outcome.get("series")}


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def _new_manifest(config: SweepConfig, trials: list[Trial]) -> dict[str, Any]:
    conditions, seen = [], set()
    for t in trials:
        if t.condition_id not in seen:
            seen.add(t.condition_id)
            conditions.append({"condition_id": t.condition_id,
                               "condition": {k: _scalar(v) for k, v in t.condition.items()}})
    prov = provenance()
    return {"name": config.name, "config": config.to_dict(), "identity": config.identity(),
            "base_scenario": _resolved_base(trials),
            "versions": {**prov["versions"], "platform": prov["platform"]},
            "git": prov["git"], "command": prov["command"],
            "started": _now(), "finished": None,
            "status": "running", "condition_keys": condition_keys(config),
            "conditions": conditions, "trials": len(trials), "runs": []}


def _resolved_base(trials: list[Trial]) -> dict[str, Any] | None:
    """The first trial's scenario, every field given (the conditions change some)."""
    if not trials:
        return None
    data = trials[0].scenario.to_dict()
    data.pop("seed")  # derived per trial
    return data


def require_dask(field: str = "scheduler") -> None:
    """Raise a ConfigError naming ``field`` if Dask's distributed scheduler is missing.

    Parameters
    ----------
    field : str
        The input that asked for Dask (``scheduler``, ``--scheduler``).

    Raises
    ------
    ConfigError
        Naming ``field``, with the install command, if ``distributed`` is not installed.
    """
    if importlib.util.find_spec("distributed") is None:
        raise ConfigError(field, "needs Dask, which is not installed: "
                                 "pip install 'commsim[dask]'")


def _differences(a: dict, b: dict) -> list[str]:
    return sorted(k for k in set(a) | set(b)
                  if canonical_json(a.get(k)) != canonical_json(b.get(k)))


def _open_store(store: ResultStore, config: SweepConfig, trials: list[Trial],
                resume: bool) -> dict[str, Any]:
    """Check the folder against the config and return the manifest to write."""
    old = store.existing_manifest()
    manifest = _new_manifest(config, trials)
    if old is None:
        return manifest
    if not resume:
        raise ConfigError("out", f"{store.root} already holds results of sweep "
                                 f"{old.get('name')!r}; pass --resume to continue it or "
                                 "choose another --out")
    identity = old.get("identity", {}) if isinstance(old.get("identity"), dict) else {}
    _check_inputs(store, identity.get("input_files"), config.identity().get("input_files"))
    diff = _differences(identity, config.identity())
    if diff:
        raise ConfigError("out", f"{store.root} holds results of a different sweep config "
                                 f"(differs in: {', '.join(diff)}); choose another --out")
    manifest["started"], manifest["runs"] = old.get("started"), old.get("runs", [])
    return manifest


def _check_inputs(store: ResultStore, old: Any, new: Any) -> None:
    """Refuse to resume when an input file's content changed (naming the file)."""
    if not isinstance(old, dict) or not isinstance(new, dict):
        return
    for where, now in new.items():
        was = old.get(where)
        if isinstance(was, dict) and was.get("sha256") != now["sha256"]:
            raise ConfigError(where, f"{now['path']} changed since the trials in {store.root} "
                                     f"were run (sha256 {str(was.get('sha256'))[:12]}... now "
                                     f"{now['sha256'][:12]}...); restore it or choose another "
                                     "--out")


def run_sweep(config: SweepConfig | str | Path, workers: int | None = None, scheduler=None,
              resume: bool = False, progress: bool = True, out: str | Path | None = None,
              *, retry_failed: bool = False, chunk_trials: int = 8,
              flush_seconds: float = 1.0) -> Path:
    """Run every trial of a sweep not yet in its results folder; return the folder.

    Parameters
    ----------
    config : SweepConfig, str or Path
        A :class:`SweepConfig` or the path of a sweep TOML file.
    workers : int, optional
        Local processes (default ``os.cpu_count()``); 1 runs serially in-process. With
        ``scheduler="local"``, the number of Dask workers.
    scheduler : str or distributed.Client, optional
        None for the local pool; a Dask scheduler address, a ``distributed.Client``, or
        ``"local"`` for a throw-away ``LocalCluster``.
    resume : bool
        Continue an existing results folder of the same config, running only the trials
        it lacks. Without it (the default) an existing results folder is an error.
    progress : bool
        Show progress on stderr (done, failed, remaining, ETA): a bar on a terminal, a
        line every few seconds otherwise (:class:`~commsim.experiments.progress.Progress`).
        Default True.
    out : str or Path, optional
        Results folder (default ``config.out``).
    retry_failed : bool
        With ``resume``, run the failed trials again too (their new row replaces the old).
    chunk_trials : int
        Finished trials are written as a part file every ``chunk_trials`` trials (default
        8, at least 1) ...
    flush_seconds : float
        ... or every ``flush_seconds`` seconds (default 1.0), whichever comes first.

    Returns
    -------
    Path
        The results folder: ``manifest.json`` and the consolidated tables
        (:mod:`commsim.experiments.store`). A trial that raised is stored with status
        ``failed`` and its traceback, not re-raised.

    Raises
    ------
    ConfigError
        Naming the field, for an invalid config (``axes.robots``, ``chunk_trials``...), a
        results folder of another sweep or config (``out``), an input file changed since
        the folder's trials ran, a folder locked by a running sweep, or a Dask scheduler
        asked for without Dask installed (``scheduler``); nothing is written then.
    SweepInterrupted
        On Ctrl-C (a :class:`KeyboardInterrupt` in this process), after the queued
        trials are cancelled, the pool's workers ended with their running trials, the
        finished trials stored and the run recorded in the manifest (``interrupted``);
        ``resume=True`` runs the rest.

    Examples
    --------
    Two trials of 20 ticks each, serially, into a temporary folder:

    >>> import tempfile
    >>> from commsim.experiments.store import load_summaries
    >>> cfg = SweepConfig(name="tiny", base={"max_ticks": 20}, axes={"robots": [2, 4]},
    ...                   conditions=[], replicates=1, out="results/tiny")
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     folder = run_sweep(cfg, workers=1, progress=False, out=f"{tmp}/tiny")
    ...     again = run_sweep(cfg, workers=1, progress=False, out=folder, resume=True)
    ...     print(sorted(p.name for p in folder.glob("*.*")))
    ...     print(len(load_summaries(again)))
    ['alpha.parquet', 'cell_time.parquet', 'events.parquet', 'manifest.json', 'rho.parquet',
     'summaries.parquet']
    2
    """
    if not isinstance(config, SweepConfig):
        config = SweepConfig.from_dict(load_toml(config))
    check_count(chunk_trials, "chunk_trials")
    if out is not None:
        config = dataclasses.replace(config, out=str(out))
    config = normalized(config)
    trials = expand(config)
    store = ResultStore(config.out)
    manifest = _open_store(store, config, trials, resume)
    workers = workers or os.cpu_count() or 1
    if isinstance(scheduler, str):  # a Client object means Dask is there
        require_dask()
    client, closers = dask_client(scheduler, workers) if scheduler is not None else (None, [])
    try:
        store.lock()
        store.write_manifest(manifest)
        done = store.completed(retry_failed=retry_failed)
        todo = [t for t in trials if t.trial_id not in done]
        if done:
            log.info("%s: %d of %d trials already in %s, running %d", config.name,
                     len(trials) - len(todo), len(trials), store.root, len(todo))
        run = {"started": _now(), "workers": workers, "scheduler": _describe(scheduler),
               "resumed": bool(resume), "skipped": len(trials) - len(todo),
               "command": manifest["command"], "commsim": manifest["versions"]["commsim"],
               "git": manifest["git"]}
        counts = {"ok": 0, "failed": 0}
        try:
            _execute(todo, config, store, workers, client, progress, chunk_trials,
                     flush_seconds, counts)
        except KeyboardInterrupt as exc:
            run["interrupted"] = True
            written = _finish_manifest(store, manifest, run, counts, len(trials))
            raise SweepInterrupted(written, len(trials), store.root) from exc
        store.consolidate()
        _finish_manifest(store, manifest, run, counts, len(trials))
    finally:
        store.unlock()
        for c in closers:
            c.close()
    return store.root


def _describe(scheduler) -> str | None:
    return scheduler if scheduler is None or isinstance(scheduler, str) else "client"


def _execute(todo, config, store, workers, client, progress, chunk_trials,
              flush_seconds, counts: dict[str, int]) -> None:
    """Run ``todo`` on its backend and store the outcomes, counting them into ``counts``
    (ok, failed) as they are added, so that an interrupted caller knows them too."""
    if not todo:
        return
    plugins = tuple(config.plugins)
    tick = max(0.05, min(flush_seconds, 1.0))
    jobs = submission_order(todo)
    if client is not None:
        outcomes = run_dask(jobs, plugins, client, tick)
    elif workers == 1:
        outcomes = run_serial(jobs, plugins)
    else:
        outcomes = run_pool(jobs, plugins, workers, tick)
    writer = PartWriter(store, chunk_trials, flush_seconds)
    try:
        with Progress(len(todo), config.name, progress) as bar:
            for item in outcomes:
                if item is not None:
                    trial, outcome = item
                    writer.add(_record(trial, outcome))
                    counts[outcome["status"]] += 1
                    bar.update(failed=outcome["status"] != "ok")
                    if outcome["status"] != "ok":
                        log.debug("trial %s failed: %s", trial.trial_id,
                                  outcome["error"].strip().splitlines()[-1:])
                else:
                    bar.refresh()
                writer.maybe_flush()
    finally:
        try:
            outcomes.close()  # stop the workers first (an interrupt: at once)
        finally:
            writer.flush()  # finished trials survive an interrupt


def _finish_manifest(store, manifest, run, counts, total) -> int:
    """Add ``run`` to the manifest and set its totals; return the trials stored."""
    summ = load_summaries(store.root)
    run.update(finished=_now(), ok=counts["ok"], failed=counts["failed"])
    manifest["runs"].append(run)
    ok = int((summ["status"] == "ok").sum())
    manifest.update(finished=_now(), ok=ok, failed=int(len(summ) - ok),
                    status="complete" if len(summ) >= total else "incomplete")
    store.write_manifest(manifest)
    return len(summ)
