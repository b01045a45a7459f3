"""Scaling of the sweep: cost against grid size (doubling), chunk size, chunks in threads
(one per core, the default, against one at a time) and the number of devices (1 vs 2
forced host devices), and the lock-step overhead per chunk.

    python -m benchmarks.bench_scaling [--quick]

The device run is a subprocess with ``XLA_FLAGS=--xla_force_host_platform_device_count=2``
(the flag must be set before jax starts); on this 2-core machine the two host devices
share the same two cores. Every sweep is checked against the closed-form eta_min.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from ._util import Disagreement, machine

ROOT = Path(__file__).resolve().parent.parent


def _timed_sweep(n, chunk, repeats, workers=None):
    from .bench_sweep import check, lockstep, run_sweep

    t0 = time.perf_counter()
    ds = run_sweep(n, chunk, workers=workers)
    first = time.perf_counter() - t0
    check(ds)
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        ds = run_sweep(n, chunk, workers=workers)
        ts.append(time.perf_counter() - t0)
    err = check(ds)
    eff, worst = lockstep(ds, chunk)
    run = float(np.median(ts))
    return {"grid": n, "points": n * n, "chunk": min(chunk, n * n), "first_s": first,
            "median_s": run, "times_s": ts, "us_per_point": run / (n * n) * 1e6,
            "lockstep_mean_over_max": eff, "lockstep_worst_chunk": worst, "max_rel_err": err}


def devices_child(n, chunk, repeats):
    """Run in the subprocess: one sweep on all (forced) host devices; prints JSON."""
    import jax

    row = _timed_sweep(n, chunk, repeats)
    row["devices"] = len(jax.devices())
    print("JSON:" + json.dumps(row), flush=True)


def devices_run(n, chunk, repeats, count):
    env = dict(os.environ)
    env["XLA_FLAGS"] = (env.get("XLA_FLAGS", "") +
                        f" --xla_force_host_platform_device_count={count}").strip()
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    cmd = [sys.executable, "-m", "benchmarks.bench_scaling", "--child", str(n), str(chunk),
           str(repeats)]
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=ROOT)
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("JSON:")]
    if p.returncode != 0 or not lines:
        tail = (p.stdout + p.stderr)[-2000:]
        if p.returncode == 2 and "FAIL" in tail:
            raise Disagreement(f"{count}-device sweep: {tail.strip().splitlines()[-1]}")
        raise RuntimeError(f"{count}-device subprocess failed (rc {p.returncode}):\n{tail}")
    return json.loads(lines[-1][5:])


def run(quick=False, full=False):
    # grid doubling at a fixed chunk (cost should be linear in points once chunks are full)
    # (quick: the sweep benchmark's chunk of 4096, compiled already, on grids that fill
    # whole chunks, so no other program is compiled; no chunk-size scan)
    chunk = 4096 if quick else 1024
    sizes = [64, 128] if quick else [32, 64, 128, 256, 512] if full else [32, 64, 128, 256]
    doubling = []
    for n in sizes:
        doubling.append(_timed_sweep(n, chunk, 1 if n >= 512 else 3))
        r = doubling[-1]
        print(f"  grid {n}x{n} chunk {chunk}: {r['median_s']:.3f} s, "
              f"{r['us_per_point']:.1f} us/point", flush=True)
    # chunk size at a fixed grid (each chunk size is its own compilation)
    n_c = sizes[-1] if quick else 128
    chunks = [4096] if quick else [256, 1024, 4096, 16384]
    by_chunk = []
    for c in chunks:
        if c == chunk:
            by_chunk.append(next(r for r in doubling if r["grid"] == n_c))
            continue
        by_chunk.append(_timed_sweep(n_c, c, 3))
        r = by_chunk[-1]
        print(f"  grid {n_c}x{n_c} chunk {c}: {r['median_s']:.3f} s (first {r['first_s']:.1f} "
              f"s)", flush=True)
    # threads: the same grid and chunk one chunk at a time (the same compiled program)
    one = next(r for r in doubling if r["grid"] == n_c)
    single = _timed_sweep(n_c, chunk, 3, workers=1)
    from jaxpursuit.batch import default_workers

    threads = {"grid": n_c, "chunk": chunk, "workers": default_workers(),
               "threads_s": one["median_s"], "one_thread_s": single["median_s"],
               "speedup": single["median_s"] / one["median_s"]}
    print(f"  grid {n_c}x{n_c} chunk {chunk}: {threads['workers']} chunks at once "
          f"{one['median_s']:.3f} s, one at a time {single['median_s']:.3f} s", flush=True)
    # devices: 1 (this process, same grid and chunk) vs 2 forced host devices (subprocess)
    if quick:  # a fresh process compiling the sharded program: most of this member's time
        return {"doubling": doubling, "chunk": by_chunk, "threads": threads, "devices": {
            "grid": n_c, "chunk": chunk, "one_device_s": one["median_s"],
            "skipped": "not in --quick (the slow tests check the two-device sweep bit for bit)"}}
    two = devices_run(n_c, chunk, 3, 2)
    if two["devices"] != 2:
        raise RuntimeError(f"forced 2 host devices, got {two['devices']}")
    dev = {"grid": n_c, "chunk": chunk, "one_device_s": one["median_s"],
           "two_devices_s": two["median_s"], "two_devices_first_s": two["first_s"],
           "speedup": one["median_s"] / two["median_s"], "cores": os.cpu_count()}
    return {"doubling": doubling, "chunk": by_chunk, "threads": threads, "devices": dev}


def show(res):
    label = f"grid (chunk {res['devices']['chunk']})"
    print(f"{label:<20}{'points':>9}{'run [s]':>9}{'us/point':>10}"
          f"{'x prev':>8}{'lock-step mean/max (worst chunk)':>34}")
    prev = None
    for r in res["doubling"]:
        x = "" if prev is None else f"{r['median_s'] / prev:.2f}"
        prev = r["median_s"]
        print(f"{r['grid']}x{r['grid']:<16}{r['points']:>9}{r['median_s']:>9.3f}"
              f"{r['us_per_point']:>10.1f}{x:>8}"
              f"{r['lockstep_mean_over_max']:>20.2f} ({r['lockstep_worst_chunk']:.2f})")
    n = res["devices"]["grid"]
    print(f"{f'chunk ({n}x{n} grid)':<20}{'run [s]':>9}{'us/point':>10}{'first call [s]':>16}")
    for r in res["chunk"]:
        print(f"{r['chunk']:<20}{r['median_s']:>9.3f}{r['us_per_point']:>10.1f}"
              f"{r['first_s']:>16.1f}")
    t = res.get("threads")
    if t:
        print(f"threads ({n}x{n}, chunk {t['chunk']}): {t['workers']} chunks at once "
              f"{t['threads_s']:.3f} s, one at a time {t['one_thread_s']:.3f} s -> speedup "
              f"{t['speedup']:.2f}")
    d = res["devices"]
    if d.get("skipped"):
        print(f"devices: {d['skipped']}")
        return
    print(f"devices ({n}x{n}, chunk {d['chunk']}): 1 device {d['one_device_s']:.3f} s, 2 forced "
          f"host devices {d['two_devices_s']:.3f} s -> speedup {d['speedup']:.2f} on "
          f"{d['cores']} cores")


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--child", nargs=3, type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        devices_child(*args.child)
        return
    print(f"# sweep scaling benchmark; {machine()}")
    show(run(args.quick))


if __name__ == "__main__":
    main()
