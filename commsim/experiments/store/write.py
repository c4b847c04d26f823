"""Writing a results folder: the manifest, chunk files while a sweep runs, and the
consolidated tables at its end, every file atomically."""

from __future__ import annotations

import json
import os
import re
import time
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from commsim.atomic import write_json, write_with
from commsim.config.errors import ConfigError
from commsim.experiments.store.format import (
    LOCK,
    MANIFEST,
    PARTS,
    PROVENANCE,
    PROVENANCE_KEYS,
    TABLES,
    part_table,
)
from commsim.experiments.store.lock import FolderLock
from commsim.experiments.store.read import (
    _all_sources,
    _merge_series,
    _merge_summaries,
    _part_files,
    _read_manifest,
    load_summaries,
    read_manifest_file,
)

__all__ = ["PartWriter", "ResultStore", "write_table_atomic"]


def write_table_atomic(table: pa.Table, path: str | Path) -> Path:
    """Write a Parquet file atomically (:mod:`commsim.atomic`).

    Parameters
    ----------
    table : pyarrow.Table
        The table, with its schema metadata.
    path : str or Path
        The target file; replaced only once the new file is complete and synced.

    Returns
    -------
    Path
        The file written.
    """
    return write_with(path, "wb", lambda fh: pq.write_table(table, fh))


class ResultStore:
    """The writer side of a results folder, used by :func:`commsim.experiments.run.run_sweep`.

    Parameters
    ----------
    root : str or Path
        The results folder; created by :meth:`lock` if it does not exist.
    """

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self._seq = 0

    @property
    def parts(self) -> Path:
        """Folder of the chunk files."""
        return self.root / PARTS

    def existing_manifest(self) -> dict | None:
        """The manifest already in the folder, or None for a new or empty folder.

        Returns
        -------
        dict or None
            The checked manifest (:func:`~commsim.experiments.store.read.read_manifest_file`).

        Raises
        ------
        ConfigError
            If the folder holds files but is not a results folder.
        """
        if self.root.exists() and not self.root.is_dir():
            raise ConfigError("out", f"{self.root} exists and is a file, not a folder")
        if os.path.lexists(self.root / MANIFEST):
            return read_manifest_file(self.root / MANIFEST)
        if self.root.exists() and any(p.name != LOCK and not (p.name == PARTS and p.is_dir()
                                                              and not any(p.iterdir()))
                                      for p in self.root.iterdir()):
            raise ConfigError("out", f"{self.root} exists and is not a commsim results folder")
        return None

    def lock(self) -> None:
        """Claim the folder for this process (see :class:`FolderLock`).

        If the lock cannot be taken (another sweep holds it, or the disk is full), a
        folder this call created is removed again.
        """
        created = not self.root.exists()
        self.root.mkdir(parents=True, exist_ok=True)
        self._lock = FolderLock(self.root)
        try:
            self._lock.acquire()
        except BaseException:
            self._lock = None
            if created:
                _remove_empty(self.root)
            raise
        self._remove_leftovers()

    def _remove_leftovers(self) -> None:
        """Delete the temporary files of atomic writes that a killed sweep left behind
        (hidden names ``.<target>.<8 random characters>[suffix]``); only the lock's
        owner does this, so no write in progress is touched."""
        for folder in (self.root, self.parts):
            if not folder.is_dir():
                continue
            for path in folder.iterdir():
                if path.is_file() and _TEMPORARY.match(path.name):
                    path.unlink(missing_ok=True)

    def check_lock(self) -> None:
        """Raise if this process locked the folder and the lock was taken from it.

        Raises
        ------
        ConfigError
            Naming ``out``: another sweep took the folder over (this one was stopped or
            hung for longer than the stale timeout); nothing more is written.
        """
        lock = getattr(self, "_lock", None)
        if lock is not None and not lock.check():
            raise ConfigError("out", f"lost the lock of {self.root}: another sweep took it "
                                     "over while this one was stopped; nothing more is "
                                     "written here")

    def unlock(self) -> None:
        """Release the lock taken by :meth:`lock`."""
        if getattr(self, "_lock", None) is not None:
            self._lock.release()
            self._lock = None

    def write_manifest(self, manifest: dict) -> None:
        """Create the folder if needed and write the manifest atomically.

        Parameters
        ----------
        manifest : dict
            JSON-able content of ``manifest.json``.
        """
        self.check_lock()
        self.parts.mkdir(parents=True, exist_ok=True)
        write_json(self.root / MANIFEST, manifest)

    def completed(self, retry_failed: bool = False) -> set[str]:
        """trial_ids that already have a row (only ``ok`` rows with ``retry_failed``).

        Parameters
        ----------
        retry_failed : bool
            Leave failed trials out, so that they run again; default False.

        Returns
        -------
        set of str
        """
        if not (self.root / MANIFEST).is_file():
            return set()
        df = load_summaries(self.root)
        if retry_failed:
            df = df[df["status"] == "ok"]
        return set(df["trial_id"])

    def write_part(self, records: list[dict]) -> Path | None:
        """Write finished trials as one chunk file (atomically); None if no records.

        Parameters
        ----------
        records : list of dict
            Store records, as :func:`~commsim.experiments.store.format.part_table` takes
            them.

        Returns
        -------
        Path or None
            The part file written.

        Raises
        ------
        ConfigError
            Naming ``out``, if another sweep took the folder's lock over.
        """
        if not records:
            return None
        self.check_lock()
        self._seq += 1
        name = f"{time.time_ns():020d}-{os.getpid()}-{self._seq:06d}.parquet"
        return write_table_atomic(part_table(records), self.parts / name)

    def consolidate(self) -> None:
        """Merge the consolidated tables and the parts into the tables, then drop parts.

        Each table is replaced atomically, summaries last; a crash in between leaves
        duplicates that the loaders resolve, never a loss. With no part file to merge,
        nothing is rewritten.

        Raises
        ------
        ConfigError
            Naming ``out``, if another sweep took the folder's lock over.
        """
        self.check_lock()
        if not _part_files(self.root) and (self.root / "summaries.parquet").is_file():
            return
        manifest = _read_manifest(self.root)
        sources = _all_sources(self.root)
        summaries = _merge_summaries(sources["summaries"], manifest)
        order = summaries["trial_id"].tolist()
        provenance = json.dumps({k: manifest.get(k) for k in PROVENANCE_KEYS})
        for kind in TABLES[:-1]:
            t = _merge_series(sources[kind], order)
            if t is not None:
                t = t.replace_schema_metadata({**(t.schema.metadata or {}),
                                               PROVENANCE: provenance})
                write_table_atomic(t, self.root / f"{kind}.parquet")
        table = pa.Table.from_pandas(summaries, preserve_index=False)
        table = table.replace_schema_metadata({"condition_keys": json.dumps(
            manifest.get("condition_keys", [])), PROVENANCE: provenance})
        write_table_atomic(table, self.root / "summaries.parquet")
        for part in _part_files(self.root):
            part.unlink(missing_ok=True)


_TEMPORARY = re.compile(r"^\.(manifest\.json|[^/]+\.parquet)\.[a-z0-9_]{8}(\.json|\.parquet)?$")
"""The temporary name :func:`commsim.atomic.atomic_path` gives a store file."""


def _remove_empty(folder: Path) -> None:
    """Remove ``folder`` and its empty subfolders; anything with a file in it stays."""
    for sub in sorted(folder.rglob("*"), key=lambda p: len(p.parts), reverse=True):
        if sub.is_dir():
            try:
                sub.rmdir()
            except OSError:
                pass
    try:
        folder.rmdir()
    except OSError:
        pass


class PartWriter:
    """Buffers finished trials and writes them as chunk files.

    A chunk is written once ``chunk_trials`` trials are buffered or the oldest has
    waited ``flush_seconds``; a ``kill -9`` loses at most the trials in flight and
    those buffered.

    Parameters
    ----------
    store : ResultStore
        Where the chunks go.
    chunk_trials : int
        Trials per chunk; default 8 (values below 1 count as 1).
    flush_seconds : float
        Longest time a finished trial waits in the buffer, in seconds; default 1.0.
    """

    def __init__(self, store: ResultStore, chunk_trials: int = 8, flush_seconds: float = 1.0):
        self.store = store
        self.chunk_trials = max(1, int(chunk_trials))
        self.flush_seconds = float(flush_seconds)
        self._buf: list[dict[str, Any]] = []
        self._since = 0.0

    def add(self, record: dict) -> None:
        """Buffer one finished trial, flushing when due.

        Parameters
        ----------
        record : dict
            A store record: ``row`` (the summary row) and ``series``.
        """
        if not self._buf:
            self._since = time.monotonic()
        self._buf.append(record)
        self.maybe_flush()

    def maybe_flush(self) -> None:
        """Flush if the buffer is full or old enough."""
        if self._buf and (len(self._buf) >= self.chunk_trials
                          or time.monotonic() - self._since >= self.flush_seconds):
            self.flush()

    def flush(self) -> None:
        """Write the buffered trials now.

        They stay buffered until the part is written, so that the flush after an
        interrupted one (Ctrl-C during the write) still stores them; a part written twice
        is read once.
        """
        self.store.write_part(self._buf)
        self._buf = []
