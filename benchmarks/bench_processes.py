"""Scaling of a sweep from 1 to 2 processes, and a cost model for N hosts.

    python -m benchmarks.bench_processes [--n 256] [--chunk 4096] [--json FILE]

Runs ``jaxpursuit sweep`` on the paper's 3-D model (an ``n x n`` grid of ``(a, omega)``,
every point continued to engagement) as fresh command-line processes, persistent
compilation cache off, in three layouts of this machine's cores:

- 1 process, 1 device (the baseline);
- 1 process, 2 devices (``XLA_FLAGS=--xla_force_host_platform_device_count=2``: chunks
  sharded in-process);
- 2 processes, 1 device each (``--processes 2``: JAX distributed runtime, loopback).

Per layout: the wall time of the whole command (start, compile, all chunks, the barrier,
the gather and the netCDF), the compile time (each process's first group minus one steady
group, the largest over processes), the compiled throughput (points / the longest
process's time after its compile) and the overall points/s. All layouts must give the same
dataset (checked bit for bit against the baseline; the 2-device layout to 1e-13, as in the
sweep tests). :func:`run` returns a dict; :func:`main` prints a table.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

LINE = re.compile(r"^\[sweep(?: p(\d+)/\d+)?\] chunk (\d+)/\d+: (\d+)(?:/\d+ points| points "
                  r"here)[^,]*(?:, \d+/\d+ taken)?, ([\d.]+) s")
LAYOUTS = (("1 process, 1 device", 1, 1), ("1 process, 2 devices", 1, 2),
           ("2 processes, 1 device each", 2, 1))


def _sweep_cmd(n: int, chunk: int, out: str, procs: int) -> list[str]:
    cmd = [sys.executable, "-m", "jaxpursuit.cli", "sweep", "--model", "paper3d", "--param",
           "eta", "--from", "1e-5", "--to", "1", "--grid", f"a=20:400:{n}", "--grid",
           f"omega=0.02:0.3:{n}", "--log", "a,omega", "--chunk", str(chunk), "--out", out]
    return cmd + (["--processes", str(procs)] if procs > 1 else [])


def _one(n: int, chunk: int, procs: int, devices: int, workdir: str) -> dict:
    out = os.path.join(workdir, f"p{procs}d{devices}.nc")
    env = dict(os.environ, JAXPURSUIT_CACHE="off")
    env.pop("XLA_FLAGS", None)
    if devices > 1:
        env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={devices}"
    t0 = time.perf_counter()
    r = subprocess.run(_sweep_cmd(n, chunk, out, procs), env=env, capture_output=True,
                       text=True, timeout=3600)
    wall = time.perf_counter() - t0
    if r.returncode:
        raise RuntimeError(f"sweep failed ({r.returncode}):\n{r.stderr[-3000:]}")
    per: dict[int, list] = {}
    for line in r.stderr.splitlines():
        line = re.sub(r"^\[p\d+\] ", "", line)
        m = LINE.match(line)
        if m:
            per.setdefault(int(m.group(1) or 0), []).append((int(m.group(3)),
                                                              float(m.group(4))))
    compile_s, span = 0.0, 0.0
    groups = {}
    for p, rows in per.items():
        done, el = np.array(rows).T
        groups[p] = len(rows)
        step = np.median(np.diff(el)) if len(el) > 1 else 0.0
        c = el[0] - step  # first group = compile + one group
        compile_s, span = max(compile_s, c), max(span, el[-1] - c)
    N = n * n
    return {"layout": f"{procs}x{devices}", "processes": procs, "devices_per_process": devices,
            "points": N, "wall_s": wall, "compile_s": compile_s, "compute_s": span,
            "points_per_s_compiled": N / span if span > 0 else float("nan"),
            "points_per_s_overall": N / wall, "groups_per_process": groups,
            "nc_bytes": os.path.getsize(out), "out": out}


def _gather_cost(n_points: int, chunk: int, nc_bytes: int) -> dict:
    """Process 0's gather: load every chunk of a store of ``n_points`` (as many bytes per
    point as the sweep's dataset) from the local disk."""
    from jaxpursuit.batch import ChunkStore

    per_point = max(8, nc_bytes // n_points)
    nvar = max(1, per_point // 8)
    with tempfile.TemporaryDirectory() as d:
        st = ChunkStore(pathlib.Path(d) / "s", {"bench": 1}, resume=False)
        n_chunks = -(-n_points // chunk)
        data = {f"v{j}": np.random.default_rng(j).random(chunk) for j in range(nvar)}
        t0 = time.perf_counter()
        for i in range(n_chunks):
            st.save(i, data)
        t_save = (time.perf_counter() - t0) / n_chunks
        t0 = time.perf_counter()
        for i in range(n_chunks):
            st.load(i)
        t_load = time.perf_counter() - t0
    return {"bytes_per_point": per_point, "save_s_per_chunk": t_save,
            "load_all_s": t_load, "chunks": n_chunks}


def _same(a_path: str, b_path: str, exact: bool) -> bool:
    import xarray as xr

    a, b = xr.load_dataset(a_path, engine="scipy"), xr.load_dataset(b_path, engine="scipy")
    for k in a.data_vars:
        x, y = a[k].values, b[k].values
        if exact or not np.issubdtype(x.dtype, np.floating):
            if not np.array_equal(x, y, equal_nan=True):
                return False
        elif not (np.array_equal(np.isnan(x), np.isnan(y))
                  and np.allclose(x[~np.isnan(x)], y[~np.isnan(y)], rtol=1e-13, atol=1e-15)):
            return False
    return True


def run(n: int = 256, chunk: int = 4096) -> dict:
    """Measure the three layouts on an ``n x n`` grid; returns the record (a dict)."""
    import jax

    rows = []
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as d:
        for name, procs, devs in LAYOUTS:
            r = _one(n, chunk, procs, devs, d)
            r["name"] = name
            rows.append(r)
        base = rows[0]["out"]
        for r in rows:
            r["same_as_1_process"] = _same(base, r["out"], exact=r["devices_per_process"] == 1)
            r.pop("out")
    for r in rows:
        r["speedup_wall"] = rows[0]["wall_s"] / r["wall_s"]
        r["speedup_compiled"] = r["points_per_s_compiled"] / rows[0]["points_per_s_compiled"]
    gather = _gather_cost(n * n, chunk, rows[0]["nc_bytes"])
    return {"benchmark": "processes", "grid": f"{n} x {n}", "chunk": chunk,
            "cpu_cores": os.cpu_count(), "jax": jax.__version__, "layouts": rows,
            "load_average_before_after": [load_before[0], os.getloadavg()[0]],
            "gather": gather, "model": cost_model(rows[0], gather)}


def cost_model(base: dict, gather: dict) -> dict:
    """``T(G points, P processes) = t_start + t_compile + G / (P r) + t_gather(G)``:
    compile once per process (in parallel: it does not grow with P); no array crosses a
    process; per group of chunks one counter RPC to the coordinator and one atomic file
    write; one barrier; process 0 reads every chunk and writes the dataset."""
    r = base["points_per_s_compiled"]
    fixed = base["wall_s"] - base["compute_s"]
    per_point_gather = gather["load_all_s"] / base["points"]
    return {"rate_per_process_points_per_s": r, "fixed_s": fixed,
            "gather_s_per_point": per_point_gather,
            "formula": "T = fixed + G/(P*r) + G*gather_s_per_point",
            "examples": {f"G=1e6,P={P}": fixed + 1e6 / (P * r) + 1e6 * per_point_gather
                         for P in (1, 4, 16, 64)}}


def _table(res: dict) -> str:
    out = [f"grid {res['grid']}, chunk {res['chunk']}, {res['cpu_cores']} cores, "
           f"jax {res['jax']}, load average {res['load_average_before_after'][0]:.1f} before, "
           f"{res['load_average_before_after'][1]:.1f} after (other work on the machine "
           "slows every layout)", "",
           "| layout | wall (all) | compile | compiled run | points/s compiled | "
           "points/s overall | speed-up wall / compiled | same data |",
           "|---|---|---|---|---|---|---|---|"]
    for r in res["layouts"]:
        out.append(f"| {r['name']} | {r['wall_s']:.1f} s | {r['compile_s']:.1f} s | "
                   f"{r['compute_s']:.2f} s | {r['points_per_s_compiled']:.0f} | "
                   f"{r['points_per_s_overall']:.0f} | {r['speedup_wall']:.2f}x / "
                   f"{r['speedup_compiled']:.2f}x | {r['same_as_1_process']} |")
    g, m = res["gather"], res["model"]
    out += ["", f"gather on process 0: {g['bytes_per_point']} bytes/point, "
            f"{g['load_all_s']:.3f} s to load {g['chunks']} chunks; one chunk write "
            f"{1e3 * g['save_s_per_chunk']:.1f} ms",
            f"model: {m['formula']} with r = {m['rate_per_process_points_per_s']:.0f} "
            f"points/s, fixed = {m['fixed_s']:.1f} s: "
            + ", ".join(f"{k}: {v:.0f} s" for k, v in m["examples"].items())]
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=256, help="grid points per axis (256)")
    ap.add_argument("--chunk", type=int, default=4096)
    ap.add_argument("--json", help="write the record here")
    a = ap.parse_args(argv)
    res = run(a.n, a.chunk)
    print(_table(res))
    if a.json:
        pathlib.Path(a.json).write_text(json.dumps(res, indent=2) + "\n")
    ok = all(r["same_as_1_process"] for r in res["layouts"])
    if not ok:
        print("FAIL: a layout gave a different dataset")
    return 0 if ok else 2


if __name__ == "__main__":
    sys.exit(main())
