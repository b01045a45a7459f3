"""Shared helpers for the benchmarks: timing, agreement checks, machine description."""

from __future__ import annotations

import os
import platform
import resource
import statistics
import time

import jax


class Disagreement(SystemExit):
    """Raised when a result and its baseline disagree: the suite stops with status 2."""

    def __init__(self, msg):
        print(f"FAIL: {msg}", flush=True)
        super().__init__(2)
        self.msg = msg


def block(x):
    return jax.block_until_ready(x)


def median_time(fn, repeats=5, warm=True):
    """Median wall time of ``fn()`` over ``repeats`` runs (after one warm-up call)."""
    return timings(fn, repeats, warm)["median_s"]


def timings(fn, repeats=5, warm=True):
    """``{"median_s", "times_s"}`` of ``fn()`` over ``repeats`` runs (after a warm-up)."""
    if warm:
        block(fn())
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        block(fn())
        ts.append(time.perf_counter() - t0)
    return {"median_s": statistics.median(ts), "times_s": ts}


def first_call_time(fn):
    t0 = time.perf_counter()
    block(fn())
    return time.perf_counter() - t0


def peak_rss_mib():
    """Peak resident set size of this process so far (MiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def check_rel(name, got, ref, rtol):
    """Fail loudly unless ``got`` agrees with ``ref`` to ``rtol`` (relative, elementwise);
    returns the largest relative error."""
    import numpy as np

    got, ref = np.asarray(got, float), np.asarray(ref, float)
    if got.shape != ref.shape or not np.all(np.isfinite(got)):
        raise Disagreement(f"{name}: non-finite or mis-shaped result ({got.shape} vs "
                           f"{ref.shape}, {np.sum(~np.isfinite(got))} non-finite)")
    err = float(np.max(np.abs(got - ref) / np.abs(ref))) if got.size else 0.0
    if not err <= rtol:
        raise Disagreement(f"{name}: max relative error {err:.3e} > tolerance {rtol:g}")
    return err


def machine():
    return (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
            f"jax {jax.__version__}, backend {jax.default_backend()}")


def versions():
    """Versions of the packages the benchmarks touch (None: not installed)."""
    from importlib import metadata

    out = {"python": platform.python_version()}
    for pkg in ("jaxpursuit", "jax", "jaxlib", "diffrax", "equinox", "numpy", "scipy",
                "jaxcont", "numbalsoda", "numba"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = None
    return out


def machine_info():
    info = {"processor": platform.processor() or platform.machine(),
            "cores": os.cpu_count(), "platform": platform.platform(),
            "backend": jax.default_backend(), "devices": len(jax.devices())}
    try:
        with open("/proc/meminfo") as fh:
            kb = int(fh.readline().split()[1])
        info["memory_gib"] = round(kb / 2**20, 1)
    except (OSError, ValueError, IndexError):
        pass
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        info["load_avg_at_start"] = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        pass
    return info
