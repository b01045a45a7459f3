"""AUTO-07p side by side: our sweep and AUTO-07p on the same grid, measured in one run.

    python -m benchmarks --only auto [--quick | --full] [--auto-src PATH]
    python -m benchmarks.bench_auto [--sizes 64] [--rounds 3] [--auto-src PATH] [--json P]

The grid is the sweep benchmark's (the paper's 3-D model, Table 1 aircraft, a in
[20, 400] m x omega in [0.02, 0.3] rad/s, log axes): 16 x 16 with ``--quick``, 64 x 64 by
default, 64 x 64 and 256 x 256 with ``--full``. Per grid, in interleaved rounds (the
order rotating from round to round, so that neither side always runs first; 5 rounds, 3
with ``--full``, 2 with ``--quick``):

- ours: ``jaxpursuit.sweep`` with the sweep's own settings (compiled before the first
  round; the timed call is the compiled run), every lane to engagement with all events;
  and the same with ``method="seeded"`` (branches on every 8th point along each axis,
  the other points' events located from their cells' corners, same answers), and that
  one chunk at a time (``workers=1``: what the threads, one chunk per core, give);
- AUTO-07p, one branch per grid point (``eta`` from ``0.05 C2/C1`` to the fold; one
  process, and the same split over one process per core);
- AUTO-07p, its idiomatic route to the same map: per omega row the fold at the first
  ``a``, then the fold continued in (``a``, ``eta``) with a user point at every grid ``a``.

Each round checks every answer against the closed form ``eta_min = C2 / C1`` at every
grid point (1e-8 relative; AUTO writes 11 digits) before a time counts (an AUTO form
whose answers disagree prints ``FAIL: ...``, is reported as failed without a ratio, and
the other forms run on; ``--forms`` times only the named forms); the table
reports medians over the rounds and the ratio AUTO / ours per grid point (> 1: ours is
faster), by wall time and by CPU time (ours uses every core, one chunk per core in
threads; one AUTO process uses one core). How AUTO-07p is found or built, and the AUTO
model and constants: ``benchmarks/_auto07p.py``. Without AUTO-07p (no source given, no
gfortran) the benchmark prints ``AUTO-07p rows missing: <reason>`` and returns without
rows.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import numpy as np

from . import _auto07p as auto
from ._util import Disagreement, check_rel, machine

FORMS = ("ours", "ours_seeded", "ours_seeded_1", "auto_point", "auto_point_cores",
         "auto_fold")
LABELS = {
    "ours": "jaxpursuit.sweep (compiled run)",
    "ours_seeded": "jaxpursuit.sweep, method='seeded' (compiled run)",
    "ours_seeded_1": "the same, one chunk at a time (workers=1)",
    "auto_point": "AUTO-07p, one branch per point (1 process)",
    "auto_point_cores": "AUTO-07p, one branch per point ({p} processes)",
    "auto_fold": "AUTO-07p, fold locus per omega row (2 processes)",
}


def _ours(n, method="branch", workers=None):
    from .bench_sweep import check, run_sweep

    c0, t0 = os.times(), time.perf_counter()
    ds = run_sweep(n, method=method, workers=workers)
    wall, c1 = time.perf_counter() - t0, os.times()
    err = check(ds)
    how = ds["method"].values
    return {"wall_s": wall, "cpu_s": (c1.user - c0.user) + (c1.system - c0.system),
            "max_rel_err": err,
            "steps_mean": float(ds["loop_iterations"].values[how != 1].mean()),
            "located": float(np.mean(how == 1))}


def _auto(form, exe, g, st, cores):
    try:
        if form == "auto_fold":
            r = auto.fold_per_row(exe, g["a"], g["omega"], st)
            steps = float(np.mean(r["steps_locus"]))
        else:
            r = auto.branch_per_point(exe, g["a"], g["omega"], st,
                                      processes=cores if form == "auto_point_cores" else 1)
            steps = float(np.mean(r["steps"]))
    except RuntimeError as e:  # a run that failed or missed a point: no ratio for it
        raise Disagreement(f"{LABELS[form].format(p=cores)}: {e}") from e
    ref = auto.closed(g["a"][:, None], g["omega"][None, :])
    n = len(g["a"])
    err = check_rel(f"{LABELS[form].format(p=cores)} {n}x{n}: eta_min vs the closed form",
                    r["eta"], ref, 1e-8)
    return {"wall_s": r["wall_s"], "cpu_s": r["cpu_s"], "max_rel_err": err,
            "steps_mean": steps, "processes": r["processes"]}


def one_grid(n, exe, rounds, st, cores, forms=FORMS):
    from .bench_sweep import check, grid, run_sweep

    g = grid(n)
    first = first_seeded = None
    if "ours" in forms:
        t0 = time.perf_counter()
        check(run_sweep(n))  # compile (or find compiled) before the timed rounds
        first = time.perf_counter() - t0
    t0 = time.perf_counter()
    check(run_sweep(n, method="seeded"))
    first_seeded = time.perf_counter() - t0
    auto.branch_per_point(exe, g["a"][:4], g["omega"][:4], st)  # warm the executable
    forms = [f for f in FORMS if f in forms and (f != "auto_point_cores" or cores > 1)]
    samples = {f: [] for f in forms}
    failed = {}  # an AUTO form whose answers disagree: reported, no ratio, the rest runs
    load = [round(os.getloadavg()[0], 2)]
    for k in range(rounds):
        order = forms[k % len(forms):] + forms[:k % len(forms)]
        for f in order:
            if f in failed:
                continue
            if f.startswith("auto"):
                try:
                    samples[f].append(_auto(f, exe, g, st, cores))
                except Disagreement as e:  # (it printed the FAIL line)
                    failed[f] = e.msg
                continue
            samples[f].append(_ours(n) if f == "ours" else
                              _ours(n, "seeded", 1 if f == "ours_seeded_1" else None))
        load.append(round(os.getloadavg()[0], 2))
    if failed:
        print("  (no ratio for: " + ", ".join(failed) + ")", flush=True)
    forms = [f for f in forms if f not in failed]
    pts = n * n
    rows = []
    for f in forms:
        s = samples[f]
        wall = statistics.median(x["wall_s"] for x in s)
        cpu = statistics.median(x["cpu_s"] for x in s)
        rows.append({"form": f, "name": LABELS[f].format(p=cores), "grid": n,
                     "points": pts, "wall_s": wall, "cpu_s": cpu,
                     "times_s": [x["wall_s"] for x in s],
                     "us_per_point": wall / pts * 1e6, "cpu_us_per_point": cpu / pts * 1e6,
                     "max_rel_err": max(x["max_rel_err"] for x in s),
                     "steps_mean": s[0]["steps_mean"], "located": s[0].get("located"),
                     "processes": s[0].get("processes")})
    by = {r["form"]: r for r in rows}
    ours, seeded = by.get("ours", by["ours_seeded"]), by["ours_seeded"]
    for r in rows:
        r["ratio"] = r["us_per_point"] / ours["us_per_point"]
        r["cpu_ratio"] = r["cpu_us_per_point"] / ours["cpu_us_per_point"]
        r["ratio_seeded"] = r["us_per_point"] / seeded["us_per_point"]
        r["cpu_ratio_seeded"] = r["cpu_us_per_point"] / seeded["cpu_us_per_point"]
    return {"grid": n, "rounds": rounds, "ours_first_call_s": first,
            "seeded_first_call_s": first_seeded, "load_avg_1min": load, "rows": rows,
            "failed": failed}


def run(quick=False, full=False, sizes=None, rounds=None, auto_src=None, forms=FORMS):
    sizes = sizes or ([16] if quick else [64, 256] if full else [64])
    rounds = rounds or (2 if quick else 3 if full else 5)
    try:
        tree = auto.locate(auto_src, log=lambda m: print(m, flush=True))
        exe = auto.model_exe(tree)
    except auto.Unavailable as e:
        return {"missing": str(e), "grids": []}
    st = auto.Settings()
    cores = os.cpu_count() or 1
    print(f"  AUTO-07p: {tree}; {st.describe()}", flush=True)
    grids = []
    for n in sizes:
        grids.append(one_grid(n, exe, rounds, st, cores, forms))
        print(f"  {n}x{n}: " + ", ".join(f"{x['name']} {x['us_per_point']:.1f} us/point"
                                        for x in grids[-1]["rows"]), flush=True)
    return {"auto_tree": str(tree), "settings": st.describe(), "cores": cores,
            "processes_of_ours": "one (XLA's threads on every core)",
            "grids": grids}


def show(res):
    if res.get("missing"):
        print(f"AUTO-07p rows missing: {res['missing']}")
        return
    for g in res["grids"]:
        print(f"  {g['grid']}x{g['grid']}, {g['rounds']} interleaved rounds, load "
              f"{g['load_avg_1min']}")
        print(f"  {'method':<50}{'us/point':>10}{'x ours':>8}{'x seeded':>9}"
              f"{'CPU us/pt':>11}{'x ours':>8}{'x seeded':>9}{'steps':>7}{'max rel err':>13}")
        for r in g["rows"]:
            print(f"  {r['name']:<50}{r['us_per_point']:>10.1f}{r['ratio']:>8.2f}"
                  f"{r['ratio_seeded']:>9.2f}{r['cpu_us_per_point']:>11.1f}"
                  f"{r['cpu_ratio']:>8.2f}{r['cpu_ratio_seeded']:>9.2f}"
                  f"{r['steps_mean']:>7.0f}{r['max_rel_err']:>13.1e}")


def markdown(res):
    """The lines of RESULTS.md's AUTO-07p table for a record of :func:`run`."""
    if res.get("missing"):
        return [f"AUTO-07p rows missing: {res['missing']}", ""]
    L = ["| grid | method | per point (wall) | x ours | x seeded | per point (CPU) | "
         "x ours (CPU) | x seeded (CPU) | steps | max rel err of eta_min |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for g in res["grids"]:
        for r in g["rows"]:
            L.append(f"| {g['grid']} x {g['grid']} | {r['name']} | "
                     f"{r['us_per_point']:.1f} us | {r['ratio']:.2f} | "
                     f"{r['ratio_seeded']:.2f} | {r['cpu_us_per_point']:.1f} us | "
                     f"{r['cpu_ratio']:.2f} | {r['cpu_ratio_seeded']:.2f} | "
                     f"{r['steps_mean']:.0f} | {r['max_rel_err']:.1e} |")
    for g in res["grids"]:
        for f, why in g.get("failed", {}).items():
            L.append(f"| {g['grid']} x {g['grid']} | {LABELS[f].format(p=res['cores'])} | "
                     f"failed: {why} | | | | | | | |")
    L += ["", f"AUTO-07p settings: {res['settings']}. Medians over interleaved rounds "
          "(1-minute load average per round: " + "; ".join(
              f"{g['grid']}^2 {g['load_avg_1min']}" for g in res["grids"]) + "). Steps: "
          "our mean lock-step loop iterations per lane; AUTO's mean steps per branch "
          "(fold locus: per row).", ""]
    return L


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=None)
    ap.add_argument("--rounds", type=int, default=None)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--auto-src", default=None, help="AUTO-07p source (tarball or tree)")
    ap.add_argument("--forms", nargs="+", choices=FORMS, default=list(FORMS),
                    help="the forms to time (the seeded method is always timed: the "
                         "ratios are to it)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    print(f"# AUTO-07p side by side; {machine()}")
    res = run(args.quick, args.full, args.sizes, args.rounds, args.auto_src,
              tuple(set(args.forms) | {"ours_seeded"}))
    show(res)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=2)
    return res


if __name__ == "__main__":
    main()
