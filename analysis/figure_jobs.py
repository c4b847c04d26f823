"""A report's figures drawn and written in worker processes while the report goes on.

Drawing and writing the figures is most of the time a report takes (seaborn and
matplotlib, one core). :class:`FigureJobs` hands each figure, as the function that draws
it and its arguments, to a small process pool and answers at once with the file it will
be: the report's blocks only name the files, and :meth:`FigureJobs.wait` makes sure they
are all written before anything reads them. The files are those one process would write
(the same drawing code on the same data); with one worker, or where processes cannot be
forked, every figure is drawn in this process as it is submitted.

Examples
--------
>>> import tempfile, pathlib
>>> from commsim.analysis.figures import new_figure
>>> with tempfile.TemporaryDirectory() as tmp, FigureJobs(1) as jobs:
...     path, preview = jobs.submit(new_figure, (2.0, 1.0), {}, pathlib.Path(tmp) / "empty")
...     jobs.wait()
...     path.name, path.exists(), preview
('empty.png', True, None)
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
from collections.abc import Callable
from pathlib import Path

from . import figures

__all__ = ["FigureJobs"]


def _draw_and_save(draw: Callable, args: tuple, kwargs: dict, stem: Path, fmt: str,
                   dpi: int | None) -> tuple[Path, Path | None]:
    fig = draw(*args, **kwargs)
    path = figures.save(fig, stem, fmt=fmt, dpi=dpi)
    preview = figures.save(fig, stem.with_name(f"{stem.name}.preview"), fmt="png",
                           dpi=dpi) if fmt == "pdf" else None
    return path, preview


class FigureJobs:
    """Figures drawn by ``workers`` processes (forked: they share this process's imports).

    Parameters
    ----------
    workers : int
        Processes; 1 (or a platform without ``fork``) draws each figure in this process
        when it is submitted.

    Notes
    -----
    Use it as a context manager: leaving it waits for the figures still being drawn
    and shuts the pool down, also when the report failed.
    """

    def __init__(self, workers: int = 1):
        self.workers = max(1, int(workers))
        self._pool = None
        self._pending: list[tuple[cf.Future, Path, Path | None]] = []
        if self.workers > 1 and "fork" in multiprocessing.get_all_start_methods():
            self._pool = cf.ProcessPoolExecutor(self.workers,
                                                mp_context=multiprocessing.get_context("fork"))

    def __enter__(self) -> FigureJobs:
        return self

    def __exit__(self, *exc) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=exc[0] is not None)
            self._pool = None

    def submit(self, draw: Callable, args: tuple, kwargs: dict, stem: Path,
               fmt: str = "png", dpi: int | None = None) -> tuple[Path, Path | None]:
        """Draw ``draw(*args, **kwargs)`` and write it to ``stem`` with ``fmt``.

        Parameters
        ----------
        draw : callable
            A module-level function returning a matplotlib Figure (it is pickled by name).
        args, kwargs : tuple, dict
            Its arguments (pickled to the worker).
        stem : Path
            The file without its format suffix (:func:`~.figures.save`).
        fmt : {"png", "pdf", "svg"}
            File format; a PDF also gets a PNG preview beside it.
        dpi : int, optional
            Resolution of raster output.

        Returns
        -------
        path : Path
            The figure file (written once :meth:`wait` returns).
        preview : Path or None
            Its PNG preview for a PDF, else None.
        """
        path = figures.figure_path(stem, fmt)
        preview = figures.figure_path(stem.with_name(f"{stem.name}.preview"), "png") \
            if fmt == "pdf" else None
        if self._pool is None:
            _draw_and_save(draw, args, kwargs, stem, fmt, dpi)
        else:
            self._pending.append((self._pool.submit(_draw_and_save, draw, args, kwargs, stem,
                                                    fmt, dpi), path, preview))
        return path, preview

    def wait(self) -> None:
        """Return once every submitted figure is written.

        Raises
        ------
        Exception
            The first error a figure raised while being drawn or written.
        RuntimeError
            If a worker wrote a figure under another name than it announced (a bug).
        """
        pending, self._pending = self._pending, []
        for future, path, preview in pending:
            got = future.result()
            if got != (path, preview):
                raise RuntimeError(f"figure written as {got}, announced as {(path, preview)}")
