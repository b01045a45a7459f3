"""Ensemble throughput: trajectories per second of ``jaxpursuit.simulate.ensemble`` (one
compiled ``jax.vmap`` over ``diffrax.diffeqsolve``) against a ``scipy.integrate.solve_ivp``
loop (on a subset, extrapolated) and, when installed, a compiled per-trajectory baseline
(``numbalsoda`` DOP853 in a numba ``prange`` loop).

Cases: the 2-D model at k = 0.5 / 0.95 to psi = 50, the 3-D model at
eta = 0.6 / 0.7 to psi = 300, all with the capture event, rtol 1e-8, 200 save points.
Before any ratio is printed, final states of a subset are checked against solve_ivp; a
disagreement prints FAIL and the script exits with status 2. numbalsoda does not build on
the development machine: its ImportError is reported as "not installable here".

    python -m benchmarks.bench_ensemble --quick          # small, seconds
    python -m benchmarks.bench_ensemble                  # N = 1e3, 1e4 (minutes)
    python -m benchmarks.bench_ensemble --sizes 1000 10000 100000 --workers 1
    python -m benchmarks.bench_ensemble --matched --cases 2d-k0.5 3d-eta0.6   # same accuracy

Both sides use all cores by default: the ensemble one thread per core
(``simulate.default_workers``), numbalsoda a numba ``prange`` loop. numbalsoda needs a
Fortran compiler to build (``apt-get install gfortran``, then ``pip install numba
numbalsoda``).

(``python -m benchmarks`` runs it as part of the suite.)
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

# numba's OpenMP threads spin after a parallel loop (OMP_WAIT_POLICY active by default) and
# took both cores from whatever ran next: the ensemble measured right after a numbalsoda
# run was 3-4x slower. Passive waiting leaves numbalsoda's own time unchanged.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np

from jaxpursuit import simulate as sim
from jaxpursuit.models import constants, get_model

#: Timed runs per measurement (the best is reported, for every method alike).
REPEATS = 3

CASES = {
    "2d-k0.5": dict(model="paper2d", params={"k": 0.5}, t1=50.0,
                    ranges={"r": (0.2, 2.0), "phi": (-math.pi, math.pi)}, r_capture=1e-6),
    "2d-k0.95": dict(model="paper2d", params={"k": 0.95}, t1=50.0,
                     ranges={"r": (0.2, 2.0), "phi": (-math.pi, math.pi)}, r_capture=1e-6),
    "3d-eta0.7": dict(model="paper3d", params={"eta": 0.7}, t1=300.0,
                      ranges={"r": (0.2, 2.0), "phi": (-math.pi, math.pi), "k": (0.0, 0.8)},
                      r_capture=1e-3),
    "3d-eta0.6": dict(model="paper3d", params={"eta": 0.6}, t1=300.0,
                      ranges={"r": (0.2, 2.0), "phi": (-math.pi, math.pi), "k": (0.0, 0.8)},
                      r_capture=1e-3),
}


def scipy_rhs(case):
    """The field written out in NumPy (independent of the package's JAX code)."""
    if case["model"] == "paper2d":
        k = case["params"]["k"]

        def f(t, x):
            return [math.sin(x[1]) - k, math.cos(x[1]) / x[0] - 1.0]
    else:
        c = {k: float(v) for k, v in constants(get_model("paper3d").parameters()).items()}
        eta = case["params"]["eta"]

        def f(t, x):
            return [math.sin(x[1]) - x[2], math.cos(x[1]) / x[0] - 1.0,
                    eta * c["C1"] - c["C2"] * x[2] ** 2]
    return f


def run_scipy(case, x0, ts, rtol, atol):
    from scipy.integrate import solve_ivp

    f = scipy_rhs(case)
    rc = case["r_capture"]

    def capture(t, x):
        return x[0] - rc

    capture.terminal = True
    capture.direction = -1
    finals, captured = [], []
    t = time.perf_counter()
    for x in x0:
        sol = solve_ivp(f, (0.0, case["t1"]), x, method="DOP853", rtol=rtol, atol=atol,
                        t_eval=ts, events=[capture])
        finals.append(sol.y[:, -1] if sol.status != 1 else sol.y_events[0][0])
        captured.append(sol.status == 1)
    return (time.perf_counter() - t) / len(x0), np.array(finals), np.array(captured)


def run_numbalsoda(case, x0, ts, rtol, atol):
    """numbalsoda DOP853 in a numba prange loop (no events: the capture lanes are compared
    only where they did not capture). Returns None when numbalsoda is not installed."""
    try:
        import numba as nb
        from numbalsoda import dop853, lsoda_sig
    except ImportError:
        return None
    if case["model"] == "paper2d":
        k = case["params"]["k"]

        @nb.cfunc(lsoda_sig)
        def rhs(t, u, du, p):
            du[0] = math.sin(u[1]) - k
            du[1] = math.cos(u[1]) / u[0] - 1.0
    else:
        c = {kk: float(v) for kk, v in constants(get_model("paper3d").parameters()).items()}
        a1, c2 = case["params"]["eta"] * c["C1"], c["C2"]

        @nb.cfunc(lsoda_sig)
        def rhs(t, u, du, p):
            du[0] = math.sin(u[1]) - u[2]
            du[1] = math.cos(u[1]) / u[0] - 1.0
            du[2] = a1 - c2 * u[2] ** 2

    ptr = rhs.address

    @nb.njit(parallel=True)
    def loop(x0, ts, out):
        for i in nb.prange(x0.shape[0]):
            usol, _ = dop853(ptr, x0[i], ts, rtol=rtol, atol=atol)
            out[i] = usol[-1]

    out = np.empty_like(x0)
    loop(x0[:2], ts, out[:2])  # compile
    best = np.inf
    for _ in range(REPEATS):  # best of REPEATS, as for the ensemble
        t = time.perf_counter()
        loop(x0, ts, out)
        best = min(best, time.perf_counter() - t)
    return best / len(x0), out


def wrap_angles(d, model):
    m = get_model(model)
    i = m.states.index("phi")
    d = d.copy()
    d[..., i] = np.remainder(d[..., i] + math.pi, 2 * math.pi) - math.pi
    return d


def numbalsoda_note():
    """None when numbalsoda imports, else why not (it does not build on this machine)."""
    try:
        import numbalsoda  # noqa: F401
    except ImportError as e:
        return f"numbalsoda not installable here ({type(e).__name__}: {e}); baseline skipped"
    try:
        import numba  # noqa: F401
    except ImportError as e:
        return f"numbalsoda not installable here ({type(e).__name__}: {e}); baseline skipped"
    return None


def bench_case(name, case, sizes, subset, rtol, atol, n_save, solver, workers, agree_tol):
    if workers is None:
        workers = sim.default_workers()
    """Rows (one per ensemble size) of one case; raises Disagreement when the final states
    disagree with solve_ivp (or numbalsoda) before any ratio is reported."""
    import jax

    from ._util import Disagreement

    ts = np.linspace(0.0, case["t1"], n_save)
    print(f"\n== {name}: {case['model']} {case['params']}, to {case['t1']:g}, rtol {rtol:g}, "
          f"{n_save} save points, capture at r = {case['r_capture']:g}, solver {solver}, "
          f"workers {workers}")
    rows = []
    nb_note = numbalsoda_note()
    for N in sizes:
        x0 = sim.random_states(case["model"], case["ranges"], N, seed=0)
        kw = dict(params=case["params"], t1=case["t1"], save_ts=ts, r_capture=case["r_capture"],
                  rtol=rtol, atol=atol, solver=solver, workers=workers)
        t = time.perf_counter()
        e = sim.ensemble(case["model"], x0, **kw)
        jax.block_until_ready(e.x_final)
        first = time.perf_counter() - t
        run = np.inf
        for _ in range(REPEATS):  # best of REPEATS: the machine is shared
            t = time.perf_counter()
            e = sim.ensemble(case["model"], x0, **kw)
            jax.block_until_ready(e.x_final)
            run = min(run, time.perf_counter() - t)
        per = run / N
        steps = np.asarray(e.num_steps)
        print(f"N = {N:>7}: jax {per * 1e6:8.1f} us/traj ({N / run:9.0f} traj/s), compile "
              f"{first - run:5.1f} s, steps mean {steps.mean():.0f} max {steps.max()}, lane "
              f"efficiency {e.lane_efficiency():.2f}, {e.counts()}")
        # agreement on a subset, then the baselines
        idx = np.linspace(0, N - 1, min(subset, N)).astype(int)
        t_sp, fin_sp, cap_sp = run_scipy(case, x0[idx], ts, rtol, atol)
        cap_jx = np.asarray(e.status)[idx] == sim.STATUS.index("captured")
        xf = np.asarray(e.x_final)[idx]
        diff = np.abs(wrap_angles(xf - fin_sp, case["model"]))
        err = float(np.max(diff)) if len(diff) else 0.0
        same = bool(np.all(cap_sp == cap_jx))
        if not same or not err < agree_tol:
            raise Disagreement(f"ensemble {name}, N = {N}: final states disagree with "
                               f"solve_ivp on {len(idx)} lanes: max |diff| {err:.2e} "
                               f"(tolerance {agree_tol:g}), same capture status {same}")
        print(f"  agrees with solve_ivp DOP853 on {len(idx)} lanes (max |diff| {err:.1e}); "
              f"solve_ivp {t_sp * 1e6:9.0f} us/traj -> jax is {t_sp / per:7.1f}x faster")
        row = {"case": name, "model": case["model"], "params": case["params"], "N": N,
               "first_s": first, "compile_s": max(first - run, 0.0), "run_s": run,
               "us_per_traj": per * 1e6, "traj_per_s": N / run,
               "steps_mean": float(steps.mean()), "steps_max": int(steps.max()),
               "lane_efficiency": float(e.lane_efficiency()), "counts": e.counts(),
               "scipy_us_per_traj": t_sp * 1e6, "scipy_subset": len(idx),
               "scipy_max_abs_diff": err, "ratio_vs_scipy": t_sp / per,
               "numbalsoda": nb_note}
        rows.append(row)
        if nb_note is not None:
            if N == sizes[0]:
                print(f"  {nb_note}")
            continue
        t_nb, fin_nb = run_numbalsoda(case, x0, ts, rtol, atol)
        free = np.asarray(e.status) == sim.STATUS.index("finished")
        d_nb = np.abs(wrap_angles(np.asarray(e.x_final)[free] - fin_nb[free], case["model"]))
        err_nb = float(np.max(d_nb)) if d_nb.size else 0.0
        if not err_nb < agree_tol:
            raise Disagreement(f"ensemble {name}, N = {N}: numbalsoda disagrees "
                               f"(max |diff| {err_nb:.2e})")
        print(f"  numbalsoda {t_nb * 1e6:8.1f} us/traj (agrees, {free.sum()} uncaptured lanes) "
              f"-> jax is {t_nb / per:5.2f}x as fast as numbalsoda")
        row.update(numbalsoda_us_per_traj=t_nb * 1e6, ratio_vs_numbalsoda=t_nb / per,
                   numbalsoda_max_abs_diff=err_nb)
    return rows


def accuracy_matched(name, N=10000, subset=60):
    """Per-trajectory time against the error actually reached (final states of a subset
    against solve_ivp DOP853 at rtol 1e-13), for the ensemble (Tsit5, Dopri8) and
    numbalsoda at several tolerances: the comparison at the same accuracy.
    Returns rows (method, rtol, us per trajectory, max error); numbalsoda rows only when
    it is installed."""
    import jax
    from scipy.integrate import solve_ivp

    case = CASES[name]
    x0 = sim.random_states(case["model"], case["ranges"], N, seed=0)
    ts = np.linspace(0.0, case["t1"], 200)
    f = scipy_rhs(case)
    sub = np.linspace(0, N - 1, subset).astype(int)
    ref = np.array([solve_ivp(f, (0.0, case["t1"]), x0[i], method="DOP853", rtol=1e-13,
                              atol=1e-14).y[:, -1] for i in sub])

    def err(xf):
        return float(np.abs(wrap_angles(np.asarray(xf)[sub] - ref, case["model"])).max())

    rows = []
    for solver, rtol in (("tsit5", 1e-8), ("tsit5", 1e-6), ("dopri8", 1e-8), ("dopri8", 1e-6)):
        kw = dict(params=case["params"], t1=case["t1"], save_ts=ts,
                  r_capture=case["r_capture"], rtol=rtol, atol=rtol * 1e-2, solver=solver)
        e = sim.ensemble(case["model"], x0, **kw)
        jax.block_until_ready(e.x_final)
        best = np.inf
        for _ in range(REPEATS):
            t = time.perf_counter()
            e = sim.ensemble(case["model"], x0, **kw)
            jax.block_until_ready(e.x_final)
            best = min(best, time.perf_counter() - t)
        rows.append((f"jaxpursuit {solver}", rtol, best / N * 1e6, err(e.x_final)))
    if numbalsoda_note() is None:
        for rtol in (1e-8, 1e-9, 1e-10, 1e-11):
            t_nb, out = run_numbalsoda(case, x0, ts, rtol, rtol * 1e-2)
            rows.append(("numbalsoda DOP853", rtol, t_nb * 1e6, err(out)))
    print(f"\n== {name}, N = {N}: time per trajectory against the error reached "
          f"(max |final state - solve_ivp rtol 1e-13| on {subset} lanes)")
    for m, rtol, us, e_ in rows:
        print(f"  {m:<20} rtol {rtol:<7g} {us:8.1f} us/traj   max error {e_:.1e}")
    return rows


def run(quick=False, full=False, rtol=1e-8, atol=1e-10, n_save=200, solver="tsit5",
        workers=None, agree=1e-5):
    """The suite's ensemble benchmark: quick N = 1000 on two cases; default N = 1e3, 1e4
    on all four; full adds N = 1e5 on the two main cases."""
    main_cases = ["2d-k0.5", "3d-eta0.7"]
    plan = ([(c, [1000]) for c in main_cases] if quick else
            [(c, [1000, 10000, 100000] if (full and c in main_cases) else [1000, 10000])
             for c in CASES])
    subset = 8 if quick else 50
    rows = []
    for name, sizes in plan:
        rows += bench_case(name, CASES[name], sizes, subset, rtol, atol, n_save, solver,
                           workers, agree)
    return {"rows": rows, "numbalsoda": numbalsoda_note() or "installed",
            "settings": {"rtol": rtol, "atol": atol, "n_save": n_save, "solver": solver,
                         "workers": workers, "agree_abs": agree}}


def show(res):
    print(f"{'ensemble':<12}{'N':>8}{'us/traj':>10}{'traj/s':>10}{'compile [s]':>12}"
          f"{'solve_ivp us':>14}{'x solve_ivp':>12}{'max |diff|':>11}{'lanes':>7}")
    for r in res["rows"]:
        print(f"{r['case']:<12}{r['N']:>8}{r['us_per_traj']:>10.1f}{r['traj_per_s']:>10.0f}"
              f"{r['compile_s']:>12.1f}{r['scipy_us_per_traj']:>14.0f}"
              f"{r['ratio_vs_scipy']:>12.1f}{r['scipy_max_abs_diff']:>11.1e}"
              f"{r['lane_efficiency']:>7.2f}")
    print(f"numbalsoda: {res['numbalsoda']}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="small sizes and two cases")
    ap.add_argument("--sizes", type=int, nargs="+", help="ensemble sizes (default 1000 10000)")
    ap.add_argument("--cases", nargs="+", choices=list(CASES), help="default: all")
    ap.add_argument("--subset", type=int, help="lanes for solve_ivp (default 50; quick 8)")
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--atol", type=float, default=1e-10)
    ap.add_argument("--n-save", type=int, default=200)
    ap.add_argument("--solver", default="tsit5")
    ap.add_argument("--workers", type=int, default=None,
                    help="threads, one chunk of the ensemble each (default: one per core)")
    ap.add_argument("--matched", action="store_true",
                    help="instead: time against the error reached, at several tolerances")
    ap.add_argument("--agree", type=float, default=1e-5,
                    help="largest allowed |final state difference| vs solve_ivp (1e-5)")
    args = ap.parse_args(argv)
    sizes = args.sizes or ([256] if args.quick else [1000, 10000])
    cases = args.cases or (["2d-k0.5", "3d-eta0.7"] if args.quick else list(CASES))
    subset = args.subset or (8 if args.quick else 50)
    print(f"jaxpursuit ensemble benchmark; cpu count {os.cpu_count()}")
    if args.matched:
        for name in cases:
            accuracy_matched(name, N=sizes[-1] if args.sizes else 10000)
        return 0
    for name in cases:
        bench_case(name, CASES[name], sizes, subset, args.rtol, args.atol, args.n_save,
                   args.solver, args.workers, args.agree)
    return 0


if __name__ == "__main__":
    sys.exit(main())
