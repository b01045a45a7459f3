"""Grids over parameters, chunking, device sharding and the chunk checkpoint store.

One mechanism under both continuation sweeps and ensembles: a function of a chunk of
lanes (a dict of 1-D arrays of equal length) is run over all lanes of a grid, chunk by
chunk, each chunk padded to the same size (one compilation), sharded over the available
devices, and written to a checkpoint directory as soon as it is done, so a killed run
resumes where it stopped.

Several processes (``jax.distributed``, see :mod:`jaxpursuit.batch._distributed` and
:mod:`jaxpursuit.batch.launch`) share one run: each takes groups of chunks from the
coordinator's counter, computes them with the single-process program on its local devices
and writes them into the shared store; after a barrier process 0 gathers the chunks from
the store. No array crosses a process, so the result is the single-process one bit for bit.
"""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Callable, Mapping

import jax
import numpy as np

from .._compile import jit as _jit
from .._progress import Progress
from . import _distributed as _dist
from ._distributed import IncompleteRun, initialize, is_main_process
from ._store import (
    ChunkStore,
    CorruptChunk,
    GridError,
    StoreError,
    StoreLocked,
    break_lock,
    missing_chunks,
)

__all__ = ["Grid", "parse_axis", "ChunkStore", "run_chunked", "GridError", "IncompleteRun",
           "initialize", "is_main_process", "missing_chunks", "StoreError", "StoreLocked",
           "CorruptChunk", "break_lock"]


def parse_axis(text: str, log: bool = False) -> tuple[str, np.ndarray]:
    """``"a=LO:HI:N"`` (N points, linear or logarithmic) or ``"a=v1,v2,v3"``.

    Arguments:
        text: one ``--grid`` item, ``NAME=LO:HI:N`` (``N >= 1`` points from ``LO`` to
            ``HI``, both included) or ``NAME=V1,V2,...`` (the values as given).
        log: space ``LO:HI:N`` logarithmically (``np.geomspace``; ``LO``, ``HI`` > 0).

    Returns:
        ``(name, values)``: the axis name and a 1-D float64 array. Raises
        :class:`GridError` for text that does not parse.
    """
    if "=" not in text:
        raise GridError(f"grid axis {text!r} must be NAME=LO:HI:N or NAME=V1,V2,... "
                        "(e.g. a=50:500:32 or eta=0.2,0.5,0.8)")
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
        raise GridError(f"cannot parse grid axis {text!r}: {e}; give NAME=LO:HI:N (numbers, "
                        "N an integer) or NAME=V1,V2,...") from None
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
                raise GridError(f"grid axis {name!r} is empty: give it at least one value")
            if not np.all(np.isfinite(v)):
                raise GridError(f"grid axis {name!r} has non-finite values: give finite "
                                "numbers only")
            if name in log and np.any(v <= 0):
                raise GridError(f"grid axis {name!r} is logarithmic but has non-positive "
                                f"values (min {v.min():g})")
            self.axes[name] = v
        unknown_log = set(log) - set(self.axes)
        if unknown_log:
            raise GridError(f"--log names {sorted(unknown_log)} that are not grid axes; the "
                            f"grid axes are: {', '.join(self.axes)}")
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


def _devices():
    """This process's devices (chunks never span processes or devices): ``(devices or
    None for one, count)``."""
    devs = jax.local_devices()
    if len(devs) == 1:
        return None, 1
    return devs, len(devs)


def _ranges(ids: list[int]) -> str:
    """``[1, 2, 3, 7]`` -> ``"1-3, 7"``."""
    out, j = [], 0
    while j < len(ids):
        k = j
        while k + 1 < len(ids) and ids[k + 1] == ids[k] + 1:
            k += 1
        out.append(f"{ids[j]}" if k == j else f"{ids[j]}-{ids[k]}")
        j = k + 1
    return ", ".join(out)


def run_chunked(fn: Callable, inputs: Mapping[str, np.ndarray], chunk: int,
                store: ChunkStore | None = None, progress: bool | Callable = True,
                label: str = "sweep", jit: bool = True) -> dict[str, np.ndarray] | None:
    """Run ``fn`` over all lanes of ``inputs`` in chunks of ``chunk`` lanes.

    The lanes are cut into chunks of ``chunk`` lanes (the last padded with copies of its
    last lane, so every call has one shape). With ``D`` local devices, ``D`` chunks run at
    once, one per device (each the same single-device program, dispatched asynchronously):
    each device computes exactly the chunk a single device would, so results do not depend
    on the device count (bit for bit), and checkpoints are
    per chunk, so a run may resume on another number of devices or processes.

    Several processes (``jax.distributed`` initialized, see
    :mod:`jaxpursuit.batch._distributed`): every process calls this with the same
    arguments; groups of ``D`` chunks are handed out by the coordinator's atomic counter,
    each process computes its groups on its own devices and saves them into ``store``
    (required, on a file system all processes see); then all meet at a barrier, process 0
    loads every chunk and returns the result, the other processes return ``None``. A
    process that dies loses only its group in flight: the others stop (JAX's heartbeat, or
    the barrier timeout) with :class:`IncompleteRun`, and a resumed run on any number of
    processes computes only the missing chunks.

    Arguments:
        fn: ``fn(dict of (chunk,) arrays) -> dict of (chunk, ...) arrays``; it must treat
            lanes independently. Jitted once.
        inputs: name -> 1-D array, all of the same length (the lanes).
        chunk: lanes per chunk (memory bound).
        store: a :class:`ChunkStore` to checkpoint into and resume from.
        progress: print a line per group of chunks to stderr, or a callable
            ``(i, n, done, total, seconds)`` (it may raise to stop the run); with several
            processes each reports its own groups (``i`` counts them, ``done`` is the
            lanes this process has taken, ``n`` and ``total`` are the whole run's).
        label: the prefix of the progress lines.
        jit: compile ``fn`` (``False`` for a function that compiles its own kernels).

    Returns:
        name -> array over all lanes, in input order (``None`` on processes other than 0).
    """
    names = list(inputs)
    N = len(next(iter(inputs.values())))
    if chunk < 1:
        raise GridError(f"--chunk must be at least 1, got {chunk}")
    if N == 0:
        raise GridError("the grid has no points: give every axis at least one value")
    nproc, rank = _dist.process_count(), _dist.process_index()
    if nproc > 1 and store is None:
        raise GridError(f"a run on {nproc} processes needs a checkpoint store that all of "
                        "them see (give out=... / --out on a shared file system)")
    devices, ndev = _devices()
    c = min(int(chunk), N)
    n_chunks = int(math.ceil(N / c))
    n_groups = int(math.ceil(n_chunks / ndev))
    # the inputs are valid: only now is the store created (locked, its chunks verified)
    parts = _open_store(store, n_chunks, N, c, nproc, rank) if store is not None else {}
    try:
        return _run(fn, inputs, names, N, c, n_chunks, n_groups, devices, ndev, store,
                    parts, progress, label, jit, nproc, rank)
    except BaseException:
        if store is not None and rank == 0:
            store.abort()  # the lock back; no directory left when it holds no chunk
        raise
    finally:
        if store is not None:
            store.end_run()


def _open_store(store: ChunkStore, n_chunks: int, N: int, c: int, nproc: int,
                rank: int) -> dict:
    """Process 0 opens the store (:meth:`ChunkStore.begin`), the others wait for its
    verdict. Returns the verified chunks already on disk (process 0; ``{}`` elsewhere)."""
    if nproc == 1:
        return store.begin(n_chunks, N, c)
    key = _dist.next_key("begin")
    if rank == 0:
        try:
            done = store.begin(n_chunks, N, c)
        except BaseException as e:
            _dist.publish(key, f"{e}" or type(e).__name__)
            raise
        _dist.publish(key, "")
        return done
    store._plan = (n_chunks, N, c)
    err = _dist.wait_for(key)
    if err:
        raise StoreError(err)
    return {}


def _run(fn, inputs, names, N, c, n_chunks, n_groups, devices, ndev, store, parts,
         progress, label, jit, nproc, rank):
    claim = _dist.claimer(n_chunks, ndev, nproc, rank)
    keep = rank == 0 or store is None  # only process 0 returns the lanes
    if not keep:
        parts = {}
    tag = label if nproc == 1 else f"{label} p{rank}/{nproc}"
    jfn = _jit(fn) if jit else fn
    t0 = time.perf_counter()
    # the first group includes the compilation: rates are measured after it
    bar = Progress(tag, N, enabled=bool(progress) and not callable(progress))
    g = done = 0
    while (ids := claim()) is not None:
        real = [i for i in ids if i < n_chunks]
        todo = [i for i in real if i not in parts and (store is None or not store.has(i))]
        if todo:
            # one chunk per local device, each the same single-device program (dispatched
            # asynchronously, so the devices run at once): a chunk's result does not depend
            # on the device count, bit for bit. The last chunk is padded by repeating its
            # last lane.
            pending = []
            for j, i in enumerate(todo):
                idx = np.minimum(np.arange(i * c, (i + 1) * c), min((i + 1) * c, N) - 1)
                args = {k: np.asarray(inputs[k])[idx] for k in names}
                if devices is not None:
                    args = jax.device_put(args, devices[j % len(devices)])
                pending.append((i, jfn(args)))
            for i, res in pending:
                res = {k: np.asarray(v) for k, v in jax.block_until_ready(res).items()}
                hi = min((i + 1) * c, N)
                out = {k: v[: hi - i * c] for k, v in res.items()}
                if store is not None:
                    store.save(i, out)
                if keep:
                    parts[i] = out
        done = done + sum(min((i + 1) * c, N) - i * c for i in real) if nproc > 1 \
            else min((g + 1) * ndev * c, N)
        el = time.perf_counter() - t0
        if callable(progress):
            progress(g, n_groups, done, N, el)
        elif progress:
            taken = min((ids[-1] + 1) * c, N)  # all lanes up to this group are taken
            bar.update(done, f"chunk {g + 1}/{n_groups}"
                       + ("" if nproc == 1 else f", {taken}/{N} taken by all processes"))
        g += 1
    bar.close()
    if nproc > 1:
        try:
            _dist.barrier(_dist.next_key("done"))
        except Exception as e:
            miss = store.missing(n_chunks)
            raise IncompleteRun(
                f"[{tag}] not all processes finished "
                f"({(str(e).splitlines() or [type(e).__name__])[0]}); "
                f"{len(miss)} of {n_chunks} chunks missing ({_ranges(miss)}); the others "
                f"are in {store.path}: rerun with --resume (resume=True) on any number of "
                "processes to compute only these", miss) from None
        if rank != 0:
            return None
    if store is not None:
        miss, bad = [], []
        for i in range(n_chunks):
            if i in parts:
                continue
            if not store.has(i):
                miss.append(i)
                continue
            try:
                parts[i] = store.load(i)
            except CorruptChunk as e:  # damaged after it was written: named, recomputed
                store.discard(i)
                bad.append(f"{e}; deleted")
                miss.append(i)
        if miss:
            raise IncompleteRun(f"[{tag}] chunks {_ranges(miss)} are missing from "
                                f"{store.path}" + (f" ({'; '.join(bad)})" if bad else "")
                                + ": rerun with --resume (resume=True) to compute only "
                                "these", miss)
    return {k: np.concatenate([parts[i][k] for i in range(n_chunks)]) for k in parts[0]}
