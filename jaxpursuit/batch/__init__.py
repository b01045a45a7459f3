"""Grids over parameters, chunking, device sharding and the chunk checkpoint store.

One mechanism under both continuation sweeps and ensembles: a function of a chunk of
lanes (a dict of 1-D arrays of equal length) is run over all lanes of a grid, chunk by
chunk, each chunk padded to the same size (one compilation), sharded over the available
devices, and written to a checkpoint directory as soon as it is done, so a killed run
resumes where it stopped.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import pathlib
import sys
import tempfile
import time
from collections.abc import Callable, Mapping

import jax
import numpy as np

__all__ = ["Grid", "parse_axis", "ChunkStore", "run_chunked", "GridError"]


class GridError(ValueError):
    """A bad grid: an empty axis, a non-positive value on a log axis, an unknown name."""


def parse_axis(text: str, log: bool = False) -> tuple[str, np.ndarray]:
    """``"a=LO:HI:N"`` (N points, linear or logarithmic) or ``"a=v1,v2,v3"``."""
    if "=" not in text:
        raise GridError(f"grid axis {text!r} must be NAME=LO:HI:N or NAME=V1,V2,...")
    name, spec = (s.strip() for s in text.split("=", 1))
    try:
        if ":" in spec:
            lo, hi, n = spec.split(":")
            lo, hi, n = float(lo), float(hi), int(n)
            if n < 1:
                raise GridError(f"grid axis {name!r} has {n} points; give N >= 1")
            if log:
                if lo <= 0 or hi <= 0:
                    raise GridError(f"grid axis {name!r} is logarithmic but its range "
                                    f"[{lo:g}, {hi:g}] is not positive")
                vals = np.geomspace(lo, hi, n)
            else:
                vals = np.linspace(lo, hi, n)
        else:
            vals = np.array([float(v) for v in spec.split(",") if v.strip()])
    except ValueError as e:
        if isinstance(e, GridError):
            raise
        raise GridError(f"cannot parse grid axis {text!r}: {e}") from None
    return name, vals


class Grid:
    """A regular grid: named 1-D axes, flattened in C order (the last axis fastest).

    Arguments:
        axes: name -> 1-D values (at least one point each).
        log: names of axes that are logarithmic (values must be positive).
    """

    def __init__(self, axes: Mapping[str, np.ndarray], log=()):
        if not axes:
            raise GridError("the grid has no axes: give at least one (e.g. --grid a=50:500:32)")
        self.axes = {}
        for name, vals in axes.items():
            v = np.atleast_1d(np.asarray(vals, dtype=np.float64))
            if v.ndim != 1 or v.size == 0:
                raise GridError(f"grid axis {name!r} is empty")
            if not np.all(np.isfinite(v)):
                raise GridError(f"grid axis {name!r} has non-finite values")
            if name in log and np.any(v <= 0):
                raise GridError(f"grid axis {name!r} is logarithmic but has non-positive "
                                f"values (min {v.min():g})")
            self.axes[name] = v
        unknown_log = set(log) - set(self.axes)
        if unknown_log:
            raise GridError(f"--log names {sorted(unknown_log)} that are not grid axes")
        self.log = tuple(log)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(v.size for v in self.axes.values())

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    def points(self) -> dict[str, np.ndarray]:
        mesh = np.meshgrid(*self.axes.values(), indexing="ij")
        return {k: m.ravel() for k, m in zip(self.axes, mesh)}

    def fingerprint(self) -> str:
        h = hashlib.sha256()
        for k, v in self.axes.items():
            h.update(k.encode())
            h.update(np.ascontiguousarray(v).tobytes())
        return h.hexdigest()[:16]


class ChunkStore:
    """Finished chunks on disk: ``DIR/meta.json`` and one ``chunk_NNNNNN.npz`` per chunk,
    each written atomically (temporary file, then rename), so a killed run loses at most
    the chunk in flight.

    Arguments:
        path: the directory.
        meta: what identifies the run (grid fingerprint, model, settings, chunk size); a
            resume with different ``meta`` is refused.
        resume: continue an existing directory; without it an existing directory is an
            error (so a half-finished sweep is never overwritten by accident).
    """

    def __init__(self, path, meta: dict, resume: bool):
        self.path = pathlib.Path(path)
        self.meta = json.loads(json.dumps(meta, sort_keys=True, default=str))
        mfile = self.path / "meta.json"
        if self.path.exists() and any(self.path.iterdir()):
            if not resume:
                raise GridError(f"checkpoint directory {self.path} exists from an unfinished "
                                "run: pass --resume to continue it, or delete it")
            old = json.loads(mfile.read_text()) if mfile.exists() else None
            if old != self.meta:
                raise GridError(f"checkpoint directory {self.path} belongs to a different "
                                "sweep (grid, model, settings or chunk size differ); use "
                                "another --out or delete it")
        else:
            self.path.mkdir(parents=True, exist_ok=True)
            self._atomic_write(mfile, json.dumps(self.meta, sort_keys=True).encode())

    def _file(self, i: int) -> pathlib.Path:
        return self.path / f"chunk_{i:06d}.npz"

    def has(self, i: int) -> bool:
        return self._file(i).exists()

    def load(self, i: int) -> dict:
        with np.load(self._file(i)) as z:
            return {k: z[k] for k in z.files}

    def save(self, i: int, data: dict) -> None:
        fd, tmp = tempfile.mkstemp(dir=self.path, suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **data)
        os.replace(tmp, self._file(i))

    def _atomic_write(self, path, blob: bytes) -> None:
        fd, tmp = tempfile.mkstemp(dir=self.path, suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            fh.write(blob)
        os.replace(tmp, path)

    def remove(self) -> None:
        for f in self.path.iterdir():
            f.unlink()
        self.path.rmdir()


def _sharding():
    devs = jax.devices()
    if len(devs) == 1:
        return None, 1
    mesh = jax.sharding.Mesh(np.array(devs), ("lanes",))
    return jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("lanes")), len(devs)


def run_chunked(fn: Callable, inputs: Mapping[str, np.ndarray], chunk: int,
                store: ChunkStore | None = None, progress: bool | Callable = True,
                label: str = "sweep", jit: bool = True) -> dict[str, np.ndarray]:
    """Run ``fn`` over all lanes of ``inputs`` in chunks of ``chunk`` lanes.

    The lanes are cut into chunks of ``chunk`` lanes (the last padded with copies of its
    last lane, so every call has one shape). With ``D`` devices, ``D`` chunks run at once,
    one per device (``jax.sharding``): each device computes exactly the chunk a single
    device would, so results do not depend on the device count, and checkpoints are per
    chunk, so a run may resume on another number of devices.

    Arguments:
        fn: ``fn(dict of (chunk,) arrays) -> dict of (chunk, ...) arrays``; it must treat
            lanes independently. Jitted once.
        inputs: name -> 1-D array, all of the same length (the lanes).
        chunk: lanes per chunk (memory bound).
        store: a :class:`ChunkStore` to checkpoint into and resume from.
        progress: print a line per group of chunks to stderr, or a callable
            ``(i, n, done, total, seconds)`` (it may raise to stop the run).
        label: the prefix of the progress lines.
        jit: compile ``fn`` (``False`` for a function that compiles its own kernels).

    Returns:
        name -> array over all lanes, in input order.
    """
    names = list(inputs)
    N = len(next(iter(inputs.values())))
    if chunk < 1:
        raise GridError(f"--chunk must be at least 1, got {chunk}")
    if N == 0:
        raise GridError("the grid has no points")
    sharding, ndev = _sharding()
    c = min(int(chunk), N)
    n_chunks = int(math.ceil(N / c))
    n_groups = int(math.ceil(n_chunks / ndev))
    jfn = jax.jit(fn) if jit else fn
    parts: list = [None] * n_chunks
    t0 = time.perf_counter()
    for g in range(n_groups):
        ids = list(range(g * ndev, (g + 1) * ndev))
        real = [i for i in ids if i < n_chunks]
        if store is not None and all(store.has(i) for i in real):
            for i in real:
                parts[i] = store.load(i)
        else:
            # lane indices of each chunk; chunks past the end repeat the last lane
            idx = np.concatenate([np.minimum(np.arange(i * c, (i + 1) * c),
                                             min((i + 1) * c, N) - 1) if i < n_chunks
                                  else np.full(c, N - 1) for i in ids])
            args = {k: np.asarray(inputs[k])[idx] for k in names}
            if sharding is not None:
                args = {k: jax.device_put(v, sharding) for k, v in args.items()}
            res = jax.block_until_ready(jfn(args))
            res = {k: np.asarray(v) for k, v in res.items()}
            for j, i in enumerate(real):
                hi = min((i + 1) * c, N)
                out = {k: v[j * c: j * c + hi - i * c] for k, v in res.items()}
                if store is not None:
                    store.save(i, out)
                parts[i] = out
        done = min((g + 1) * ndev * c, N)
        el = time.perf_counter() - t0
        if callable(progress):
            progress(g, n_groups, done, N, el)
        elif progress:
            rate = done / el if el > 0 else float("inf")
            eta = (N - done) / rate if rate > 0 else 0.0
            print(f"[{label}] chunk {g + 1}/{n_groups}: {done}/{N} points, {el:.1f} s "
                  f"({rate:.0f} points/s), ETA {eta:.0f} s", file=sys.stderr, flush=True)
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
