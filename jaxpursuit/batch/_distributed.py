"""Several processes (and hosts) on JAX's own distributed runtime.

Processes find each other with :func:`jax.distributed.initialize`; its coordination service
(process 0) gives the key-value store, the atomic counter and the barriers used here.
Computation never crosses a process: each process runs the single-process program on its
local devices. A process joins the cluster with :func:`initialize` (the first thing a
script does; the command line calls it itself), which reads the environment:

- ``JAXPURSUIT_COORDINATOR=HOST:PORT``, ``JAXPURSUIT_NUM_PROCESSES=N``,
  ``JAXPURSUIT_PROCESS_ID=I``: an explicit cluster (``jaxpursuit sweep --processes N`` sets
  them for its local workers);
- ``JAXPURSUIT_DISTRIBUTED=auto`` (or ``slurm``, ``ompi``, ``mpi4py``): JAX's own cluster
  detection (Slurm, Open MPI, ...);
- ``JAXPURSUIT_HEARTBEAT_TIMEOUT`` (s, JAX's default 100): a process silent that long is
  dead, and JAX then stops the others;
- ``JAXPURSUIT_BARRIER_TIMEOUT`` (s, default 3600): how long a finished process waits for
  the others at the end of a run before it reports the missing chunks.

A script that calls :func:`jax.distributed.initialize` itself needs none of these. The
key-value store, counter and barriers of JAX's coordination service have no public name in
JAX, so :func:`_client` takes the client from ``jax._src.distributed``: the package's one
use of a private JAX module for a feature (the other, in :mod:`jaxpursuit._compile`, has a
public fallback).
"""

from __future__ import annotations

import itertools
import os

import jax

__all__ = ["initialize", "process_count", "process_index", "is_main_process",
           "IncompleteRun"]

ENV_COORD = "JAXPURSUIT_COORDINATOR"
ENV_N = "JAXPURSUIT_NUM_PROCESSES"
ENV_ID = "JAXPURSUIT_PROCESS_ID"
ENV_AUTO = "JAXPURSUIT_DISTRIBUTED"
_seq = itertools.count()


class IncompleteRun(RuntimeError):
    """A multi-process run ended with chunks missing (a process died or timed out); the
    finished chunks are in the store, and a run with ``resume=True`` computes the rest.

    Arguments:
        message: what happened and what to do (shown by ``str()``).
        missing: the indices of the missing chunks (kept as ``.missing``).
    """

    def __init__(self, message: str, missing: list[int]):
        super().__init__(message)
        self.missing = missing


def initialize() -> bool:
    """Join the cluster described by the environment, if any (idempotent).

    Reads ``JAXPURSUIT_COORDINATOR`` / ``JAXPURSUIT_NUM_PROCESSES`` /
    ``JAXPURSUIT_PROCESS_ID``, or ``JAXPURSUIT_DISTRIBUTED`` (see the module docstring), and
    calls :func:`jax.distributed.initialize` accordingly. Call it before any JAX
    computation: a script run on several processes starts with it (without those variables
    it does nothing, so the same script runs on one process unchanged).

    Returns:
        whether this process runs as one of several (``True`` also when the JAX
        distributed runtime was already initialized). Raises ``RuntimeError`` if the
        variables are set but JAX already computed something in this process.
    """
    if jax.distributed.is_initialized():
        return True
    coord, auto = os.environ.get(ENV_COORD), os.environ.get(ENV_AUTO, "").strip().lower()
    if not coord and auto in ("", "0", "off", "no"):
        return False
    kw = {}
    if os.environ.get("JAXPURSUIT_HEARTBEAT_TIMEOUT"):
        kw["heartbeat_timeout_seconds"] = int(float(os.environ["JAXPURSUIT_HEARTBEAT_TIMEOUT"]))
    if coord:
        try:
            n, i = int(os.environ[ENV_N]), int(os.environ[ENV_ID])
        except (KeyError, ValueError):
            raise RuntimeError(f"{ENV_COORD} needs integer {ENV_N} and {ENV_ID}: set both "
                               f"(e.g. {ENV_N}=2 {ENV_ID}=0), or unset {ENV_COORD}") from None
        args, kw = (coord, n, i), dict(kw, cluster_detection_method="deactivate")
    else:
        method = None if auto in ("1", "auto", "yes", "on") else auto
        args, kw = (), dict(kw, cluster_detection_method=method)
    try:
        jax.distributed.initialize(*args, **kw)
    except RuntimeError as e:
        if "must be called before" not in str(e):  # not JAX's "too late": as raised
            raise
        raise RuntimeError(
            f"{ENV_COORD if coord else ENV_AUTO} is set, so this process is one of several, "
            "but it joined too late: call jaxpursuit.batch.initialize() at the start of the "
            f"script, before any JAX computation ({e})") from e
    return True


def process_count() -> int:
    """The number of processes of this run (joins the cluster first, :func:`initialize`).

    Returns:
        ``jax.process_count()``, ``1`` in a single-process run.
    """
    initialize()
    return jax.process_count()


def process_index() -> int:
    """This process's index (joins the cluster first, :func:`initialize`).

    Returns:
        ``jax.process_index()``, ``0 .. process_count() - 1`` (``0`` in a single-process run).
    """
    initialize()
    return jax.process_index()


def is_main_process() -> bool:
    """Process 0: the one that writes datasets (``True`` in a single-process run).

    Returns:
        whether :func:`process_index` is 0.
    """
    return process_index() == 0


def barrier_timeout_ms() -> int:
    return int(float(os.environ.get("JAXPURSUIT_BARRIER_TIMEOUT", 3600)) * 1000)


def _client():
    from jax._src import distributed

    c = distributed.global_state.client
    if c is None:
        raise RuntimeError("the JAX distributed runtime is not initialized: set "
                           f"{ENV_COORD} (or {ENV_AUTO}) and call jaxpursuit.batch.initialize() "
                           "first, or call jax.distributed.initialize()")
    return c


def next_key(what: str) -> str:
    """A key of the coordination service for the next collective step. All processes run
    the same sequence of stores and runs (as they run the same script), so the n-th key is
    the same on all of them."""
    return f"jaxpursuit/{next(_seq)}/{what}"


def publish(key: str, value: str) -> None:
    _client().key_value_set(key, value)


def wait_for(key: str) -> str:
    return _client().blocking_key_value_get(key, barrier_timeout_ms())


def barrier(key: str) -> None:
    _client().wait_at_barrier(key, barrier_timeout_ms())


def claimer(n_chunks: int, per_group: int, nproc: int, rank: int):
    """``claim() -> list of chunk ids`` (``per_group`` of them, ids past the end included)
    or ``None`` when all chunks are taken. One process: groups in order. Several: each
    group is taken from the coordination service's atomic counter, so a faster process
    takes more groups (balanced also on a resume, where the missing chunks are anywhere);
    a jaxlib without the counter falls back to round-robin groups (group g to g % P)."""
    n_groups = -(-n_chunks // per_group)
    if nproc == 1:
        it = iter(range(n_groups))
    else:
        client = _client()
        key = next_key("next_group")
        if hasattr(client, "key_value_increment"):
            def shared():
                while True:
                    g = client.key_value_increment(key, 1) - 1
                    if g >= n_groups:
                        return
                    yield g
            it = shared()
        else:  # pragma: no cover - old jaxlib
            it = iter(range(rank, n_groups, nproc))

    def claim():
        g = next(it, None)
        return None if g is None else list(range(g * per_group, (g + 1) * per_group))

    return claim
