"""The reachable-set sweep: points per second against a loop of single-branch calls,
jaxcont under ``jax.vmap`` and a scipy natural-parameter continuation (fsolve) on a subset.

    python -m benchmarks.bench_sweep [--sizes 64 256] [--quick] [--json PATH]

Grid: the paper's 3-D model (Table 1 aircraft), a in [20, 400] m x omega in [0.02, 0.3]
rad/s on log axes (every point engages: a omega < V_max); each branch runs from
eta = 0.05 C2/C1 of its own point to engagement with all events (focus/node change,
k = 1, the singular boundary refined onto r = 0). Every result is checked against the
closed form eta_min = rho S CD (a w)^2 / (2 Tm) before a time is reported.
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import jax.numpy as jnp
import numpy as np

import jaxpursuit as jp
from jaxpursuit import sweep
from jaxpursuit.sweeps import sweep_settings

from ._baselines import (
    JC_SETTINGS,
    JC_STEPS,
    closed,
    jaxcont,
    jc_args,
    jc_field,
    scipy_point,
    start_of,
    start_state,
)
from ._util import Disagreement, check_rel, machine, peak_rss_mib

CHUNK = 4096  # (AUTO-07p on the same grid, measured in the same run: bench_auto.py)


def grid(n):
    return {"a": np.geomspace(20.0, 400.0, n), "omega": np.geomspace(0.02, 0.3, n)}


def check(ds):
    ref = closed(ds["a"].values[:, None], ds["omega"].values[None, :])
    return check_rel(f"sweep {ds['a'].size}x{ds['omega'].size} eta_min vs the closed form",
                     ds["eta_min"].values, ref, 1e-8)


def run_sweep(n, chunk=CHUNK, settings=None, method="branch", workers=None):
    """The sweep of the n x n grid; ``workers``: chunks at once (default one per core)."""
    return sweep("paper3d", "eta", start_of, 1.0, grid(n), log=("a", "omega"), chunk=chunk,
                 progress=False, settings=settings, method=method, workers=workers)


def lockstep(ds, chunk):
    """Mean over chunks of (mean lane loop iterations / max lane loop iterations)."""
    it = ds["loop_iterations"].values.ravel().astype(float)
    c = min(chunk, it.size)
    effs = [it[i:i + c].mean() / it[i:i + c].max() for i in range(0, it.size, c)]
    return float(np.mean(effs)), float(np.min(effs))


def ours(n, chunk=CHUNK, repeats=3):
    """Our sweep of the n x n grid: first call (with compilation) and median of repeats."""
    t0 = time.perf_counter()
    ds = run_sweep(n, chunk)
    first = time.perf_counter() - t0
    err = check(ds)
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        ds = run_sweep(n, chunk)
        ts.append(time.perf_counter() - t0)
    check(ds)
    run = float(np.median(ts))
    pts = n * n
    eff, eff_min = lockstep(ds, chunk)
    it = ds["loop_iterations"].values
    return {"grid": n, "points": pts, "chunk": min(chunk, pts), "first_s": first,
            "compile_s": max(first - run, 0.0), "median_s": run, "times_s": ts,
            "points_per_s": pts / run, "us_per_point": run / pts * 1e6,
            "peak_rss_mib": peak_rss_mib(), "max_rel_err": err,
            "lockstep_mean_over_max": eff, "lockstep_worst_chunk": eff_min,
            "loop_iterations_mean": float(it.mean()), "loop_iterations_max": int(it.max())}


def ours_seeded(n, chunk=CHUNK, repeats=3):
    """The same sweep with ``method="seeded"``: its time, the share of located points and
    the largest relative difference from a branch per point (eta_min, focus/node)."""
    ref = run_sweep(n, chunk)
    t0 = time.perf_counter()
    ds = run_sweep(n, chunk, method="seeded")
    first = time.perf_counter() - t0
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        ds = run_sweep(n, chunk, method="seeded")
        ts.append(time.perf_counter() - t0)
    err = check(ds)
    diff = 0.0
    for v in ("eta_min", "eta_focus_node"):
        a, b = ref[v].values, ds[v].values
        if not np.array_equal(np.isnan(a), np.isnan(b)):
            raise Disagreement(f"seeded sweep {n}x{n}: {v} found at other points")
        fin = np.isfinite(a)
        diff = max(diff, float(np.max(np.abs(a[fin] - b[fin]) / np.abs(a[fin]))))
    if diff > 1e-10:
        raise Disagreement(f"seeded sweep {n}x{n}: differs from a branch per point by {diff}")
    run = float(np.median(ts))
    return {"grid": n, "points": n * n, "first_s": first, "median_s": run, "times_s": ts,
            "us_per_point": run / (n * n) * 1e6, "max_rel_err": err, "max_rel_diff": diff,
            "located": float(np.mean(ds["method"].values == 1))}


def subset_points(n_pts, n=64):
    g = grid(n)
    return [(a, w) for a in g["a"][::9] for w in g["omega"][::9]][:n_pts]


def loop_single(n_pts, jitted=True):
    """A Python loop of single-branch calls of the same engine: the jitted single branch
    of bench_branch (compiled once), or plain ``jaxpursuit.continuation`` calls."""
    pts = subset_points(n_pts)
    if jitted:
        from .bench_branch import single_fn

        fn = single_fn()
        single = lambda a, w: fn(jnp.float64(a), jnp.float64(w))
        name = "loop of jitted single-branch calls"
    else:
        prob = jp.ContinuationProblem("paper3d", "eta")
        settings = sweep_settings(5)  # the sweep's own

        def single(a, w):
            p = jp.paper3d.parameters(a=a, omega=w)
            return jp.continuation(prob, float(start_of(p)), 1.0,
                                   params={"a": a, "omega": w}, settings=settings)

        name = "loop of jaxpursuit.continuation calls"
    single(*pts[0])
    t0 = time.perf_counter()
    etas = [single(a, w).events_of("boundary")[0]["param"] for a, w in pts]
    us = (time.perf_counter() - t0) / len(pts) * 1e6
    err = check_rel(f"{name}: eta_min", etas, [closed(a, w) for a, w in pts], 1e-8)
    return {"name": name, "us_per_point": us, "subset": len(pts), "extrapolated": True,
            "max_rel_err": err}


def scipy_subset(n_pts):
    pts = subset_points(n_pts)
    t0 = time.perf_counter()
    etas = [scipy_point(a, w) for a, w in pts]
    us = (time.perf_counter() - t0) / len(pts) * 1e6
    err = check_rel("scipy fsolve continuation eta_min (subset)", etas,
                    [closed(a, w) for a, w in pts], 1e-6)
    return {"name": "scipy fsolve natural continuation", "us_per_point": us,
            "subset": len(pts), "extrapolated": True, "max_rel_err": err}


def jc_vmap(jc, n, repeats=3):
    """jaxcont's continuation() under jit(vmap) over the n x n grid (one batch), with its
    eigenvalue post-pass. Events cannot run under vmap (measured: NotImplementedError), so
    eta_min is the unrefined buffer maximum of eta (checked to 1e-3), and every lane must
    have passed the fold (turned back in eta) inside its JC_STEPS steps."""
    f = jc_field()
    st = jc.ContinuationPar(max_steps=JC_STEPS, **JC_SETTINGS)

    def one(eta0, u0, args):
        r = jc.continuation(jc.BifProblem(f, u0, eta0, args), jc.PseudoArclength(),
                            p_span=(eta0, 1.0), settings=st)
        b = r.branch
        pv = jnp.where(b.valid, b.params, -jnp.inf)
        i = jnp.argmax(pv)
        passed = i < r.stats["n_valid"] - 1
        return pv[i], passed, jnp.sum(jnp.abs(b.eigenvalues))

    g = grid(n)
    A, W = (x.ravel() for x in np.meshgrid(g["a"], g["omega"], indexing="ij"))
    args = jax.tree.map(lambda v: jnp.broadcast_to(v, A.shape), jc_args(A, W))
    eta0 = jnp.asarray(0.05 * closed(A, W))
    u0 = jnp.tile(jnp.asarray(start_state(1.0, 1.0)), (A.size, 1))
    fn = jax.jit(jax.vmap(one))
    t0 = time.perf_counter()
    jax.block_until_ready(fn(eta0, u0, args))
    first = time.perf_counter() - t0
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        eta, passed, _ = jax.block_until_ready(fn(eta0, u0, args))
        ts.append(time.perf_counter() - t0)
    eta = np.asarray(eta)
    if not bool(np.all(passed)):
        raise Disagreement(f"jaxcont: {int(np.sum(~np.asarray(passed)))} lanes did not reach "
                           f"the engagement fold in {JC_STEPS} steps")
    err = check_rel("jaxcont vmap eta_min (buffer max)", eta, closed(A, W), 1e-3)
    # with events (what our sweep does) jaxcont refuses to run under vmap: measured here
    try:
        def one_ev(eta0, u0, args):
            return jc.continuation(jc.BifProblem(f, u0, eta0, args), jc.PseudoArclength(),
                                   p_span=(eta0, 1.0), settings=st,
                                   events=[jc.Fold()]).branch.params
        jax.vmap(one_ev)(eta0[:2], u0[:2], jax.tree.map(lambda v: v[:2], args))
        events_msg = "events under vmap: supported"
    except NotImplementedError as e:
        events_msg = f"events under vmap: NotImplementedError ({str(e).split(':')[0]})"
    run = float(np.median(ts))
    return {"name": "jaxcont jit(vmap), no events", "grid": n, "points": A.size,
            "first_s": first, "compile_s": max(first - run, 0.0), "median_s": run,
            "times_s": ts, "us_per_point": run / A.size * 1e6, "max_rel_err": err,
            "extrapolated": False, "events_under_vmap": events_msg}


def run(quick=False, full=False, sizes=None):
    sizes = sizes or ([64] if quick else [64, 256, 1024] if full else [64, 256])
    rows, seeded = [], []
    for n in sizes:
        rows.append(ours(n, repeats=1 if n >= 1024 else 3))
        r = rows[-1]
        print(f"  sweep {n}x{n}: {r['median_s']:.3f} s, {r['us_per_point']:.1f} us/point, "
              f"compile ~{r['compile_s']:.1f} s, peak RSS {r['peak_rss_mib']:.0f} MiB",
              flush=True)
        if quick:  # (its coarse grid's and located points' programs: not in the smoke test;
            continue  # the default tests check the method against the branches)
        seeded.append(ours_seeded(n, repeats=1 if n >= 1024 else 3))
        s = seeded[-1]
        print(f"  sweep {n}x{n}, method='seeded': {s['median_s']:.3f} s, "
              f"{s['us_per_point']:.2f} us/point ({r['us_per_point'] / s['us_per_point']:.1f}x "
              f"the branch per point), {100 * s['located']:.1f} % located, same answers to "
              f"{s['max_rel_diff']:.1e}", flush=True)
    ref = rows[0]  # baselines compare against the 64 x 64 grid (one chunk of 4096)
    base = [loop_single(16 if quick else 40)]
    if not quick:  # (its own compilation: left out of the smoke test)
        base.append(loop_single(40, jitted=False))
    base.append(scipy_subset(4 if quick else 8))
    jc = jaxcont()
    if jc is not None:
        base.append(jc_vmap(jc, 64))
    for b in base:
        # the jaxcont batch is compared with our sweep of the same size when we ran one
        same = [r for r in rows if r["grid"] == b.get("grid")]
        us = same[0]["us_per_point"] if same else ref["us_per_point"]
        b["ours_us_per_point"] = us
        b["ratio"] = b["us_per_point"] / us
    return {"rows": rows, "seeded": seeded, "baselines": base}


def show(res):
    print(f"{'sweep':<12}{'run [s]':>9}{'points/s':>10}{'us/point':>10}{'compile [s]':>12}"
          f"{'RSS [MiB]':>10}{'lock-step':>10}")
    for r in res["rows"]:
        print(f"{r['grid']}x{r['grid']:<8}{r['median_s']:>9.3f}{r['points_per_s']:>10.0f}"
              f"{r['us_per_point']:>10.1f}{r['compile_s']:>12.1f}{r['peak_rss_mib']:>10.0f}"
              f"{r['lockstep_mean_over_max']:>10.2f}")
    for s in res.get("seeded", []):
        print(f"{s['grid']}x{s['grid']:<8}{s['median_s']:>9.3f}{s['points'] / s['median_s']:>10.0f}"
              f"{s['us_per_point']:>10.2f}  method='seeded', {100 * s['located']:.1f} % "
              f"located, max rel diff {s['max_rel_diff']:.1e}")
    print(f"{'baseline per point':<44}{'us/point':>10}{'ours':>8}{'x ours':>8}")
    for b in res["baselines"]:
        note = " (subset, extrapolated)" if b.get("extrapolated") else ""
        print(f"{b['name'] + note:<44}{b['us_per_point']:>10.1f}"
              f"{b['ours_us_per_point']:>8.1f}{b['ratio']:>8.1f}")
        if "events_under_vmap" in b:
            print(f"    jaxcont {b['events_under_vmap']}")


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=None)
    ap.add_argument("--quick", action="store_true", help="64x64 only, small baselines")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    print(f"# reachable-set sweep benchmark; {machine()}")
    res = run(args.quick, sizes=args.sizes)
    show(res)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=2)
    return res


if __name__ == "__main__":
    main()
