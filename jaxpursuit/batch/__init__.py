"""Grids over parameters, chunking, device sharding and the chunk checkpoint store.

One mechanism under continuation sweeps, cycle sweeps, capture maps, ensembles and the
aircraft's engagement points: a function of a chunk of lanes (a dict of arrays whose first
axis is the lanes) is run over all lanes of a grid, chunk by chunk, each chunk padded to
the same size (one compilation), spread over the local devices and, on a CPU, over threads
(one core each), and written to a checkpoint directory as soon as it is done, so a killed
run resumes where it stopped.

Several processes (``jax.distributed``, see :mod:`jaxpursuit.batch._distributed` and
:mod:`jaxpursuit.batch.launch`) share one run: each takes groups of chunks from the
coordinator's counter, computes them with the single-process program on its local devices
and writes them into the shared store; after a barrier process 0 gathers the chunks from
the store. No array crosses a process, so the result is the single-process one bit for bit.
"""

from __future__ import annotations

import hashlib
import math
import os
import time
from collections.abc import Callable, Mapping
from concurrent.futures import ThreadPoolExecutor
from contextlib import nullcontext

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

__all__ = ["Grid", "parse_axis", "ChunkStore", "run_chunked", "default_workers", "grid_workers",
           "GridError", "IncompleteRun", "initialize", "is_main_process", "missing_chunks",
           "StoreError", "StoreLocked", "CorruptChunk", "break_lock"]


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

    def check_parameters(self, model, param: str, fixed: dict, sample: str) -> None:
        """For a run that continues ``param`` of ``model`` at every grid point: every axis
        a parameter of the model, neither ``param`` nor one of the ``fixed`` ones, its
        values in range; ``param`` not fixed; the fixed values valid. ``sample`` names
        the way to sample ``param`` instead (``"--record (record=)"``). Raises
        :class:`GridError` (or the model's ``ModelError``) before any work."""
        for name in self.names:
            if name not in model.params:
                raise GridError(f"grid axis {name!r} is not a parameter of model "
                                f"{model.name!r}; its parameters are: "
                                f"{', '.join(model.params)}")
            if name == param:
                raise GridError(f"grid axis {name!r} is the continuation parameter; use "
                                f"{sample} to sample it")
            if name in fixed:
                raise GridError(f"parameter {name!r} is both a grid axis and fixed with "
                                "--set; give one of them")
            model.check_value(name, self.axes[name])
        if param in fixed:
            raise GridError(f"parameter {param!r} is the continuation parameter, not --set: "
                            "give its range with --from/--to (start=, stop=)")
        model.parameters(fixed)  # checks names and ranges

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


def default_workers() -> int:
    """Chunks computed at once on one device: the usable CPU cores on a CPU backend (XLA
    runs one compiled call of these loops on one core), 1 on an accelerator."""
    if jax.default_backend() != "cpu":
        return 1
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def grid_workers(workers: int | None = None) -> int:
    """The ``workers`` of a grid run (sweeps, cycle sweeps): as given (a whole number >= 1),
    or by default :func:`default_workers` in a single process and 1 in each process of a
    multi-process run (local processes already share the cores; on the CPU hosts of a
    cluster give it explicitly). The answers do not depend on it."""
    if workers is None:
        return default_workers() if _dist.process_count() == 1 else 1
    if not isinstance(workers, (int, np.integer)) or workers < 1:
        raise GridError(f"workers must be a whole number >= 1, got {workers!r}")
    return int(workers)


def run_chunked(fn: Callable, inputs: Mapping[str, np.ndarray], chunk: int,
                store: ChunkStore | None = None, progress: bool | Callable = True,
                label: str = "sweep", jit: bool = True, workers: int = 1,
                unit: str = "points", local: bool = False,
                fixed: bool = False) -> dict[str, np.ndarray] | None:
    """Run ``fn`` over all lanes of ``inputs`` in chunks of ``chunk`` lanes.

    The lanes are cut into chunks of ``chunk`` lanes (the last padded with copies of its
    last lane, so every call has one shape). With ``D`` local devices, ``D`` chunks run at
    once, one per device (each the same single-device program, dispatched asynchronously),
    and ``workers`` chunks at once on each device, in threads (a compiled call releases
    the GIL; on a CPU backend each thread keeps one core busy). Every chunk is computed
    exactly as it would be alone, so results do not depend on the device or worker count
    (bit for bit), and checkpoints are per chunk, so a run may resume on another number of
    devices or processes.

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
        fn: ``fn(dict of (chunk, ...) arrays) -> dict of (chunk, ...) arrays``; it must
            treat lanes independently. Jitted once.
        inputs: name -> array whose first axis is the lanes (the same length ``N`` for
            all).
        chunk: lanes per chunk (memory bound).
        store: a :class:`ChunkStore` to checkpoint into and resume from.
        progress: print a line per group of chunks to stderr, or a callable
            ``(i, n, done, total, seconds)`` (it may raise to stop the run); with several
            processes each reports its own groups (``i`` counts them, ``done`` is the
            lanes this process has taken, ``n`` and ``total`` are the whole run's).
        label: the prefix of the progress lines.
        jit: compile ``fn`` (``False`` for a function that compiles its own kernels).
        workers: chunks computed at once on each device, in threads (see
            :func:`default_workers`); each holds its chunk's memory.
        unit: what a lane is called in the progress lines.
        fixed: every call has ``chunk`` lanes, also when there are fewer in all (padded):
            one compiled program for runs of any size; by default a run of ``N < chunk``
            lanes is one chunk of ``N``.
        local: compute every chunk in this process, also when it is one of several (for
            a step inside a larger run: an ensemble of one chunk of a capture map).

    Returns:
        name -> array over all lanes, in input order (``None`` on processes other than 0).
    """
    names = list(inputs)
    N = len(next(iter(inputs.values())))
    if chunk < 1:
        raise GridError(f"--chunk must be at least 1, got {chunk}")
    if int(workers) < 1:
        raise GridError(f"workers must be at least 1, got {workers}")
    if N == 0:
        raise GridError("the grid has no points: give every axis at least one value")
    nproc, rank = (1, 0) if local else (_dist.process_count(), _dist.process_index())
    if nproc > 1 and store is None:
        raise GridError(f"a run on {nproc} processes needs a checkpoint store that all of "
                        "them see (give out=... / --out on a shared file system)")
    devices, ndev = _devices()
    c = int(chunk) if fixed else min(int(chunk), N)
    n_chunks = int(math.ceil(N / c))
    per_group = ndev * max(1, min(int(workers), n_chunks))
    n_groups = int(math.ceil(n_chunks / per_group))
    # the inputs are valid: only now is the store created (locked, its chunks verified)
    parts = _open_store(store, n_chunks, N, c, nproc, rank) if store is not None else {}
    try:
        with ThreadPoolExecutor(per_group) if per_group > 1 else nullcontext() as pool:
            return _run(fn, inputs, names, N, c, n_chunks, n_groups, per_group, devices,
                        pool, store, parts, progress, label, unit, jit, nproc, rank)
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


def _compute(jfn, inputs, names, N, c, todo, devices, pool):
    """The chunks ``todo``: one call each, chunk ``j`` of the group on local device
    ``j % D``, all of them at once (asynchronous dispatch, and ``pool``'s threads where
    there are several workers). The last chunk is padded by repeating its last lane; the
    results come back without the padding, as NumPy arrays, in the order of ``todo``."""
    def one(j, i):
        idx = np.minimum(np.arange(i * c, (i + 1) * c), min((i + 1) * c, N) - 1)
        args = {k: np.asarray(inputs[k])[idx] for k in names}
        if devices is not None:
            args = jax.device_put(args, devices[j % len(devices)])
        return jfn(args)

    def fetch(i, res):
        res = {k: np.asarray(v) for k, v in jax.block_until_ready(res).items()}
        return {k: v[: min((i + 1) * c, N) - i * c] for k, v in res.items()}

    if pool is None:
        pending = [(i, one(j, i)) for j, i in enumerate(todo)]
        return [fetch(i, res) for i, res in pending]
    return list(pool.map(lambda ji: fetch(ji[1], one(*ji)), enumerate(todo)))


def _run(fn, inputs, names, N, c, n_chunks, n_groups, per_group, devices, pool, store,
         parts, progress, label, unit, jit, nproc, rank):
    claim = _dist.claimer(n_chunks, per_group, nproc, rank)
    keep = rank == 0 or store is None  # only process 0 returns the lanes
    if not keep:
        parts = {}
    tag = label if nproc == 1 else f"{label} p{rank}/{nproc}"
    jfn = _jit(fn) if jit else fn
    t0 = time.perf_counter()
    # the first group includes the compilation: rates are measured after it
    bar = Progress(tag, N, unit=unit, enabled=bool(progress) and not callable(progress))
    g = done = 0
    while (ids := claim()) is not None:
        real = [i for i in ids if i < n_chunks]
        todo = [i for i in real if i not in parts and (store is None or not store.has(i))]
        for i, out in zip(todo, _compute(jfn, inputs, names, N, c, todo, devices, pool)):
            if store is not None:
                store.save(i, out)
            if keep:
                parts[i] = out
        done = done + sum(min((i + 1) * c, N) - i * c for i in real) if nproc > 1 \
            else min((g + 1) * per_group * c, N)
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
