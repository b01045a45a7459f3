"""Shared timing helpers for the benchmarks."""

import platform
import statistics
import time

import jax


def block(x):
    return jax.block_until_ready(x)


def median_time(fn, repeats=5):
    """Median wall time of ``fn()`` over ``repeats`` runs (after one warm-up call)."""
    block(fn())
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        block(fn())
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def first_call_time(fn):
    t0 = time.perf_counter()
    block(fn())
    return time.perf_counter() - t0


def machine():
    import os

    return (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
            f"jax {jax.__version__}, backend {jax.default_backend()}")
