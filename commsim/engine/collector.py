"""The garbage collector during a trial: fewer, smaller collections.

A trial allocates many short-lived objects per tick (messages, their payloads, the lists a
controller builds), most of them freed at once by reference counting. CPython's cyclic
collector still counts them: with its default thresholds it runs a young collection every
700 allocations and, every so often, a full one that walks every object of the process
(numba's and numpy's included, some 130,000 of them). At 512 robots that is about a tenth
of a trial's time, spent finding no garbage.

:func:`trial_collector` freezes the objects that exist before the trial (they are never
scanned while it runs) and raises the young threshold to :data:`YOUNG_THRESHOLD`, then
restores both. Results do not depend on it: nothing in a trial reads the collector.

Examples
--------
>>> import gc
>>> before = gc.get_threshold()
>>> with trial_collector():
...     gc.get_threshold()[0] >= YOUNG_THRESHOLD
True
>>> gc.get_threshold() == before
True
"""

from __future__ import annotations

import gc
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["YOUNG_THRESHOLD", "trial_collector"]

YOUNG_THRESHOLD = 10_000
"""Allocations between young collections during a trial (CPython's default: 700)."""

_lock = threading.Lock()
_active = 0
_saved: tuple[int, ...] = ()


@contextmanager
def trial_collector() -> Iterator[None]:
    """Run the body with the pre-existing objects frozen and a higher young threshold.

    Nested or concurrent uses (trials in threads) share one setting: the first to enter
    sets it, the last to leave restores the thresholds it found and unfreezes.

    Yields
    ------
    None
    """
    global _active, _saved
    with _lock:
        if not _active:
            _saved = gc.get_threshold()
            gc.freeze()
            gc.set_threshold(max(_saved[0], YOUNG_THRESHOLD), *_saved[1:])
        _active += 1
    try:
        yield
    finally:
        with _lock:
            _active -= 1
            if not _active:
                gc.set_threshold(*_saved)
                gc.unfreeze()
