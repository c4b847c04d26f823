"""Where trials run: in-process, on a local process pool that survives dying workers,
or on a Dask cluster. Every backend yields ``(trial, outcome)`` pairs, and ``None`` when
nothing finished within a tick so that the caller can flush its writes.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import signal
import sys
import time
import traceback
from concurrent.futures.process import BrokenProcessPool
from typing import Any

import numpy as np

from commsim.config.errors import ConfigError
from commsim.config.scenario import Scenario
from commsim.experiments.config import import_plugins

__all__ = ["DIED", "GRACE", "dask_client", "execute_trial", "prepare_kernels", "run_dask",
           "run_pool", "run_serial", "stop_pool"]

GRACE = 2.0
"""Seconds a pool worker is given to end after SIGTERM when a sweep stops early, before it
is killed."""

def execute_trial(scenario: dict, plugins: tuple[str, ...] = ()) -> dict[str, Any]:
    """Run one trial (in a worker) and return its compact outcome; never raises.

    The outcome holds the summary and the compact series only (alpha as float32,
    cell time as int32), never the world.

    Parameters
    ----------
    scenario : dict
        The trial's scenario as :meth:`Scenario.to_dict` gives it (it pickles cheaply).
    plugins : tuple of str
        Plugin modules to import first; default none.

    Returns
    -------
    dict
        ``status`` (``ok`` or ``failed``) and ``error`` (the traceback text of a failure,
        else empty); an ok trial adds ``summary`` (the summary row) and ``series`` (laid
        out as :data:`commsim.experiments.store.SERIES_SCHEMA`).
    """
    from commsim.engine.runner import run_trial

    try:
        import_plugins(plugins)
        result = run_trial(Scenario.from_dict(scenario))
    except Exception:  # a failing trial is a result, not the end of the sweep
        return {"status": "failed", "error": traceback.format_exc()}
    return {"status": "ok", "error": "", "summary": dict(result.summary),
            "series": _series(result)}


def _series(result) -> dict[str, dict[str, Any]]:
    """The compact series of a trial, laid out as
    :data:`commsim.experiments.store.SERIES_SCHEMA`."""
    cells = np.asarray(result.cell_time, dtype=np.int32)
    return {"alpha": {"alpha": np.asarray(result.alpha, dtype=np.float32)},
            "rho": {"step": np.array([s for s, _ in result.rho], dtype=np.int32),
                    "rho": np.array([r for _, r in result.rho], dtype=np.float64)},
            "events": {"step": np.array([s for s, _ in result.events], dtype=np.int32),
                       "label": [str(label) for _, label in result.events]},
            "cell_time": {"rows": cells.shape[0], "cols": cells.shape[1],
                          "cells": cells.ravel()}}


def _failure(exc_text: str) -> dict[str, Any]:
    return {"status": "failed", "error": exc_text}


def _mp_context():
    """The platform's default start method (fork on Linux, spawn on macOS and Windows).

    Workers import :mod:`commsim` themselves under spawn, so approaches registered
    only in the parent process are not seen there: list them as ``plugins``.
    """
    return multiprocessing.get_context()


def run_serial(jobs, plugins):
    """Outcomes of ``jobs`` run one after another in this process.

    Parameters
    ----------
    jobs : iterable of Trial
        The trials, in submission order.
    plugins : tuple of str
        Plugin modules each worker imports first
        (:func:`~commsim.experiments.config.import_plugins`).

    Yields
    ------
    (Trial, dict)
        Each trial with its :func:`execute_trial` outcome, in order.
    """
    for trial in jobs:
        yield trial, execute_trial(trial.scenario.to_dict(), plugins)


def _result_of(future) -> dict[str, Any]:
    try:
        return future.result()
    except Exception:  # the worker died or the task could not be run
        return _failure(traceback.format_exc())


DIED = ("the worker process died while running this trial (a crash, a signal or out of "
        "memory); the other trials went on")
"""The ``error`` of a trial that killed its worker process."""


_PREPARED: set[str] = set()


def prepare_kernels(jobs, plugins=()) -> float:
    """Compile (or load) the kernels of the approaches in ``jobs`` in this process, by a
    short trial of each at the study's size; returns the seconds it took.

    Run before a pool starts, so that its workers find the kernels compiled (forked
    workers inherit them, spawned ones load them from the cache) instead of every worker
    compiling the same kernels at once. Only a warm-up: a scenario that fails here is
    left to fail, or not, in its trial.

    Parameters
    ----------
    jobs : iterable of Trial
        The trials, in submission order.
    plugins : tuple of str
        Plugin modules each worker imports first
        (:func:`~commsim.experiments.config.import_plugins`).

    Returns
    -------
    float
        Wall time in seconds; about 0 for approaches prepared before in this process.
    """
    import time

    from commsim.engine.simulation import Simulation

    start = time.perf_counter()
    import_plugins(plugins)
    for trial in jobs:
        s = trial.scenario
        if s.approach in _PREPARED:
            continue
        _PREPARED.add(s.approach)
        try:
            Simulation(Scenario(approach=s.approach, seed=0, max_ticks=2,
                                options=dict(s.options))).run()
        except Exception:  # the trial itself reports what is wrong
            pass
    return time.perf_counter() - start


def run_pool(jobs, plugins, workers: int, tick: float):
    """Outcomes from a process pool that survives workers dying.

    The kernels are prepared first in this process (:func:`prepare_kernels`).

    A dead worker breaks the whole pool, and the unfinished trials come back. The first
    ``2 * width + 1`` of them in submission order hold the culprit (work is handed out
    in order): they are rerun one at a time, so only the trial that kills its worker
    again becomes a failure row; the rest go on in a fresh pool.

    Parameters
    ----------
    jobs : iterable of Trial
        The trials, in submission order.
    plugins : tuple of str
        Plugin modules each worker imports first
        (:func:`~commsim.experiments.config.import_plugins`).
    workers : int
        Pool size (at most one process per trial is started).
    tick : float
        Seconds to wait for a result before yielding None.

    Yields
    ------
    (Trial, dict) or None
        A finished trial with its outcome (:data:`DIED` as the error of one that killed
        its worker), in completion order; None when nothing finished within a tick.
        Closed early, or interrupted, it ends the workers and their running trials
        (:func:`stop_pool`).
    """
    queue = list(jobs)
    prepare_kernels(queue, plugins)
    while queue:
        unfinished = yield from _pool_round(queue, plugins, workers, tick)
        suspects, queue = unfinished[:2 * workers + 1], unfinished[2 * workers + 1:]
        while suspects:
            again = yield from _pool_round(suspects, plugins, 1, tick)
            if again:  # one worker runs in order: the first unfinished one killed it
                yield again[0], _failure(DIED)
            suspects = again[1:]


def _leave_interrupts_to_the_parent(parent: int) -> None:
    """A pool worker's initializer: ignore SIGINT, end at once on SIGTERM, and (on Linux)
    die with the parent.

    Ctrl-C on a terminal reaches every process of the group; the parent alone decides
    what happens then (:func:`stop_pool`). A forked worker would also inherit any
    SIGTERM handler of the parent, and must not run it. A parent killed outright
    (``kill -9``) cannot stop its workers, so the kernel is asked to kill them then
    (``PR_SET_PDEATHSIG``); without it they would wait for work forever.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # no prctl here: the workers are left to linger
        return
    if os.getppid() != parent:  # the parent died before the request
        os._exit(1)


def stop_pool(pool: cf.ProcessPoolExecutor, grace: float = GRACE) -> None:
    """Cancel a pool's queued trials and end its workers, running trials and all.

    Each worker gets SIGTERM, and SIGKILL if it is still there ``grace`` seconds later
    (or at once on a second Ctrl-C). What they were running is lost; nothing of it was
    written.

    Parameters
    ----------
    pool : concurrent.futures.ProcessPoolExecutor
        The pool; it is shut down.
    grace : float
        Seconds to wait for the workers after SIGTERM; default :data:`GRACE`.
    """
    # shutdown() forgets the processes, so take them first (Python 3.14 has
    # terminate_workers() for this)
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        p.terminate()
    deadline = time.monotonic() + grace
    try:
        for p in processes:
            p.join(max(0.0, deadline - time.monotonic()))
    except KeyboardInterrupt:  # pressed again: do not wait
        pass
    finally:
        for p in processes:
            if p.is_alive():
                p.kill()
                p.join()


def _pool_round(jobs, plugins, workers: int, tick: float):
    """Run ``jobs`` in one pool; return the unfinished ones (in order) if it broke.

    Left early (an interrupt, or the caller closing the generator), it stops the pool's
    workers (:func:`stop_pool`) instead of letting them finish their trials.
    """
    pool = cf.ProcessPoolExecutor(max_workers=min(workers, len(jobs)),
                                  mp_context=_mp_context(),
                                  initializer=_leave_interrupts_to_the_parent,
                                  initargs=(os.getpid(),))
    order = [pool.submit(execute_trial, t.scenario.to_dict(), plugins) for t in jobs]
    futures = dict(zip(order, jobs, strict=True))
    pending, broken = set(order), set()
    finished = False
    try:
        while pending:
            done, pending = cf.wait(pending, timeout=tick, return_when=cf.FIRST_COMPLETED)
            if not done:
                yield None
            for f in done:
                if isinstance(f.exception(), BrokenProcessPool):
                    broken.add(f)
                else:
                    yield futures[f], _result_of(f)
        finished = True
    finally:
        if finished:
            pool.shutdown(wait=True)
        else:
            stop_pool(pool)
    return [futures[f] for f in order if f in broken]


def dask_client(scheduler, workers: int | None):
    """(client, things to close) for an address, ``"local"`` or a Client object.

    Connecting happens before anything is written: an unreachable scheduler is a
    ConfigError naming ``scheduler``.

    Parameters
    ----------
    scheduler : str or distributed.Client
        A scheduler address (``tcp://host:8786``), ``"local"`` for a throw-away
        ``LocalCluster`` of single-threaded worker processes, or a connected client.
    workers : int or None
        Workers of a local cluster (default ``os.cpu_count()``); ignored otherwise.

    Returns
    -------
    (distributed.Client, list)
        The client, and what the caller must close when done (nothing for a client it
        passed in).

    Raises
    ------
    ConfigError
        Naming ``scheduler``, if it is not an address, ``"local"`` or a client, or the
        scheduler cannot be reached.
    """
    import logging

    from distributed import Client, LocalCluster

    if isinstance(scheduler, Client):
        return scheduler, []
    if scheduler == "local":
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                               processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR)
        client = Client(cluster)
        return client, [client, cluster]
    if not isinstance(scheduler, str) or not scheduler:
        raise ConfigError("scheduler", f"must be an address, 'local' or a Client "
                                       f"(got {scheduler!r})")
    try:
        client = Client(scheduler)
    except (OSError, ValueError, TypeError) as exc:
        raise ConfigError("scheduler", f"cannot connect to {scheduler}: {exc}") from None
    return client, [client]


def run_dask(jobs, plugins, client, tick: float):
    """Outcomes of ``jobs`` submitted to a Dask ``client``, as they finish.

    Parameters
    ----------
    jobs : iterable of Trial
        The trials, in submission order.
    plugins : tuple of str
        Plugin modules each worker imports first
        (:func:`~commsim.experiments.config.import_plugins`).
    client : distributed.Client
        A connected client (:func:`dask_client`).
    tick : float
        Seconds to wait for a result before yielding None.

    Yields
    ------
    (Trial, dict) or None
        As :func:`run_pool`; trials still pending when the generator is closed or
        interrupted are cancelled. A trial already running on a worker cannot be stopped
        there: it runs to its end and its result is dropped (closing a ``"local"``
        cluster ends its workers).
    """
    from distributed import wait

    futures = {client.submit(execute_trial, t.scenario.to_dict(), plugins, pure=False): t
               for t in jobs}
    pending = set(futures)
    try:
        while pending:
            try:
                wait(list(pending), timeout=tick, return_when="FIRST_COMPLETED")
            except TimeoutError:
                yield None
                continue
            done = {f for f in pending if f.done()}
            pending -= done
            for f in done:
                yield futures.pop(f), _result_of(f)
    finally:
        if pending:
            client.cancel(list(pending))
