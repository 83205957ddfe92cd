"""The chunked evaluation engine of the sweeps: executors, checkpoints, progress."""
from __future__ import annotations

import json
import os
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path
from typing import Callable

import numpy as np
from tqdm import tqdm

__all__ = ["DEFAULT_CHUNK_SIZE"]

#: Configurations per chunk (one executor task, one checkpoint file).
DEFAULT_CHUNK_SIZE = 4096


def _scatter(values: dict, mask: np.ndarray) -> dict:
    """Margins of the masked points back onto the full grid, NaN elsewhere."""
    grids = {}
    for name in values:
        grids[name] = np.full(mask.shape, np.nan)
        grids[name][mask] = values[name]
    return grids


def _chunk_margins(margins: Callable, Q: np.ndarray, keys: tuple) -> dict:
    """One task: the margins ``keys`` of the rows of ``Q`` as float arrays of shape (len(Q),)."""
    if len(Q) == 0:
        return {name: np.empty(0) for name in keys}
    result = margins(Q)
    missing = [k for k in keys if k not in result]
    if missing:
        raise ValueError(f"margins callable returned no {', '.join(missing)} (needs {', '.join(keys)})")
    out = {name: np.asarray(result[name], dtype=float).reshape(-1) for name in keys}
    for name, value in out.items():
        if value.shape != (len(Q),):
            raise ValueError(f"margins callable returned {name} of {value.size} values for {len(Q)} rows")
    return out


def _run_chunks(fn, Q, chunk_size, executor, store, progress, keys) -> dict:
    """Evaluate ``fn`` on consecutive chunks of ``Q`` on ``executor``, resuming from ``store``.

    Finished chunks are stored as they arrive in this process (so a cluster's workers need
    no shared disk). If a chunk fails, the pending ones are cancelled, every chunk that
    still finishes is stored, and the first error is raised.
    """
    if len(Q) == 0:
        return _chunk_margins(fn, Q, keys)
    chunks = [Q[start:start + chunk_size] for start in range(0, len(Q), chunk_size)]
    done = {}
    for i, chunk in enumerate(chunks):
        stored = store.load(i, len(chunk), keys) if store else None
        if stored is not None:
            done[i] = stored
    bar = tqdm(total=len(chunks), initial=len(done), desc="sweep", unit="chunk") if progress else None
    own = executor is None
    executor = executor or ThreadPoolExecutor(max_workers=os.cpu_count())
    futures = {executor.submit(_chunk_margins, fn, chunk, keys): i
               for i, chunk in enumerate(chunks) if i not in done}
    errors, seen = [], set()

    def collect(future):
        if future in seen or future.cancelled():
            return
        seen.add(future)
        i = futures[future]
        if future.exception() is not None:
            errors.append(future.exception())
            for f in futures:
                f.cancel()
            return
        done[i] = future.result()
        if store:
            store.save(i, done[i])
        if bar:
            bar.update()

    try:
        for future in as_completed(futures):
            collect(future)
    finally:  # also on KeyboardInterrupt: keep what has finished
        for future in futures:
            future.cancel()
        if own:
            executor.shutdown(wait=True)
        for future in futures:
            if future.done():
                collect(future)
        if bar:
            bar.close()
    if errors:
        raise errors[0]
    return {name: np.concatenate([done[i][name] for i in range(len(chunks))]) for name in keys}


class _ChunkStore:
    """A directory of per-chunk ``.npz`` files, written atomically (rename)."""

    def __init__(self, directory: Path):
        self.directory = directory
        directory.mkdir(parents=True, exist_ok=True)

    def describe(self, **info) -> None:
        (self.directory / "sweep.json").write_text(json.dumps(info, indent=1))

    def _path(self, i: int) -> Path:
        return self.directory / f"chunk_{i:06d}.npz"

    def load(self, i: int, rows: int, keys: tuple) -> dict | None:
        """Chunk ``i`` if stored and complete (``rows`` values per margin), else ``None``."""
        try:
            with np.load(self._path(i), allow_pickle=False) as data:
                chunk = {name: data[name] for name in keys}
        except (OSError, KeyError, ValueError):
            return None
        return chunk if all(v.shape == (rows,) for v in chunk.values()) else None

    def save(self, i: int, chunk: dict) -> None:
        tmp = self.directory / f".chunk_{i:06d}.{os.getpid()}.tmp"
        with open(tmp, "wb") as fh:
            np.savez(fh, **chunk)
        os.replace(tmp, self._path(i))
