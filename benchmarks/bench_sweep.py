"""The reachable-set sweep: points per second against a loop of single-branch calls and
a scipy natural-parameter continuation (fsolve) on a subset.

    python -m benchmarks.bench_sweep [--sizes 64 256] [--quick]

Grid: the paper's 3-D model (Table 1 aircraft), a in [20, 400] m x omega in [0.02, 0.3]
rad/s on log axes (every point engages: a omega < V_max); each branch runs from
eta = 0.05 C2/C1 of its own point to engagement with all events (focus/node change,
k = 1, the singular boundary refined onto r = 0). Every result is checked against the
closed form eta_min = rho S CD (a w)^2 / (2 Tm) before a time is reported.
"""

from __future__ import annotations

import argparse
import json
import resource
import time

import numpy as np
from scipy.optimize import fsolve

import jaxpursuit as jp
from jaxpursuit import sweep

from ._util import machine

AUTO_US = 1300.0  # AUTO-07p on this machine, per grid point (issue #3)


def start_of(p):
    return 0.05 * jp.constants(p)["eta_engage"]


def closed(a, w):
    return 1.225 * 37.16 * 0.1423 * (a * w) ** 2 / (2 * 49817.6)


def grid(n):
    return {"a": np.geomspace(20.0, 400.0, n), "omega": np.geomspace(0.02, 0.3, n)}


def check(ds):
    ref = closed(ds["a"].values[:, None], ds["omega"].values[None, :])
    em = ds["eta_min"].values
    err = np.max(np.abs(em - ref) / ref)
    if not np.all(np.isfinite(em)) or err > 1e-8:
        raise SystemExit(f"FAIL: eta_min disagrees with the closed form (max rel err {err:.2e})")
    return err


def scipy_point(a, w, h=0.02):
    """Natural-parameter continuation in eta with fsolve, then bisection on the last step
    to locate the engagement (fsolve fails past r -> 0): the baseline a user writes."""
    p = {k: float(v) for k, v in jp.paper3d.parameters(a=a, omega=w).items()}
    C1 = p["Tm"] / (p["m"] * a * w**2)
    C2 = p["rho"] * a * p["S"] * p["CD"] / (2 * p["m"])
    eta_e_guess = None

    def f(x, eta):
        r, phi, k = x
        return [np.sin(phi) - k, np.cos(phi) / r - 1.0, eta * C1 - C2 * k * k]

    def solve(eta, x):
        sol, info, ier, _ = fsolve(f, x, args=(eta,), full_output=True, xtol=1e-12)
        ok = ier == 1 and sol[0] > 1e-9 and np.max(np.abs(f(sol, eta))) < 1e-10
        return sol, ok

    eta = 0.05 * C2 / C1
    k = np.sqrt(eta * C1 / C2)
    x = np.array([np.sqrt(1 - k * k), np.arcsin(k), k])
    step = h * C2 / C1
    while True:
        x_new, ok = solve(eta + step, x)
        if not ok:
            break
        eta, x = eta + step, x_new
    lo, hi = eta, eta + step
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        x_mid, ok = solve(mid, x)
        if ok:
            lo, x = mid, x_mid
        else:
            hi = mid
    eta_e_guess = lo
    return eta_e_guess


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[64, 256])
    ap.add_argument("--quick", action="store_true", help="16x16 and 32x32 only")
    ap.add_argument("--chunk", type=int, default=8192)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    sizes = [16, 32] if args.quick else args.sizes
    print(f"# reachable-set sweep benchmark; {machine()}")
    record = {"machine": machine(), "date": time.strftime("%Y-%m-%d"), "rows": []}
    for n in sizes:
        g = grid(n)
        t0 = time.perf_counter()
        ds = sweep("paper3d", "eta", start_of, 1.0, g, log=("a", "omega"), chunk=args.chunk,
                   progress=False)
        first = time.perf_counter() - t0
        t0 = time.perf_counter()
        ds = sweep("paper3d", "eta", start_of, 1.0, g, log=("a", "omega"), chunk=args.chunk,
                   progress=False)
        run = time.perf_counter() - t0
        err = check(ds)
        pts = n * n
        us = run / pts * 1e6
        it = ds["loop_iterations"].values
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(f"{n}x{n}: compile+first {first:.2f} s (compile ~{first - run:.2f} s), run "
              f"{run:.3f} s = {pts / run:.0f} points/s = {us:.1f} us/point; lock-step "
              f"mean/max loop iterations {it.mean() / it.max():.2f}; peak RSS {rss:.0f} MiB; "
              f"max rel err {err:.1e}; vs AUTO-07p {AUTO_US / us:.1f}x")
        record["rows"].append({"grid": n, "first_s": first, "run_s": run, "us_per_point": us,
                               "peak_rss_mib": rss, "max_rel_err": err,
                               "ratio_vs_auto": AUTO_US / us})

    # baseline 1: a Python loop of single-branch calls of the same engine
    g = grid(64)
    pts = [(a, w) for a in g["a"][::9] for w in g["omega"][::9]][:40]
    prob = jp.ContinuationProblem("paper3d", "eta")
    settings = jp.Settings(max_steps=192, max_events=6)

    def single(a, w):
        p = jp.paper3d.parameters(a=a, omega=w)
        return jp.continuation(prob, float(start_of(p)), 1.0, params={"a": a, "omega": w},
                               settings=settings)

    single(*pts[0])
    t0 = time.perf_counter()
    for a, w in pts:
        b = single(a, w)
        e = b.events_of("boundary")[0]["param"]
        assert abs(e - closed(a, w)) / closed(a, w) < 1e-8, (a, w, e)
    loop_us = (time.perf_counter() - t0) / len(pts) * 1e6
    # baseline 2: scipy fsolve natural continuation + bisection, on a subset
    sub = pts[:8]
    t0 = time.perf_counter()
    for a, w in sub:
        e = scipy_point(a, w)
        if abs(e - closed(a, w)) / closed(a, w) > 1e-6:
            raise SystemExit(f"FAIL: scipy baseline disagrees at {(a, w)}: {e}")
    scipy_us = (time.perf_counter() - t0) / len(sub) * 1e6
    us = record["rows"][-1]["us_per_point"]
    print(f"baselines per point: loop of single-branch calls {loop_us:.0f} us "
          f"({loop_us / us:.0f}x slower), scipy fsolve continuation {scipy_us:.0f} us "
          f"(subset of {len(sub)}, extrapolated; {scipy_us / us:.0f}x slower), AUTO-07p "
          f"{AUTO_US:.0f} us ({AUTO_US / us:.1f}x slower)")
    record.update(loop_us=loop_us, scipy_us=scipy_us, auto_us=AUTO_US)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(record, fh, indent=2)
    return record


if __name__ == "__main__":
    main()
