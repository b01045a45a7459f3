"""One branch of the paper's 3-D model, against jaxcont and a scipy fsolve continuation.

    python -m benchmarks.bench_branch [--quick]

The branch: eta from 0.05 C2/C1 to engagement (r -> 0) with all events, for the Table 1
aircraft on the circle a = 100 m, omega = 1 rad/s. Each result's eta_min is checked
against the closed form before a time is reported.
"""

from __future__ import annotations

import argparse

import jax
import jax.numpy as jnp

import jaxpursuit as jp

from ._baselines import JC_SETTINGS, JC_STEPS, closed, jaxcont, jc_args, jc_field, scipy_point
from ._baselines import start_state as x_start
from ._util import check_rel, first_call_time, machine, timings

A0, W0 = 100.0, 1.0


_SINGLE = []


def single_fn():
    """The jitted single branch ``(a, w) -> Branch`` (compiled once per process, shared
    with the sweep's loop baseline and the profile)."""
    if not _SINGLE:
        prob = jp.ContinuationProblem("paper3d", "eta")
        settings = jp.Settings(max_steps=256, max_events=8)

        def branch(a, w):
            p = jp.paper3d.parameters(a=a, omega=w)
            eta_e = jp.constants(p)["eta_engage"]
            return jp.continuation(prob, 0.05 * eta_e, 1.0, params={"a": a, "omega": w},
                                   settings=settings)

        _SINGLE.append(jax.jit(branch))
    return _SINGLE[0]


def ours(repeats):
    single = single_fn()
    a0, w0 = jnp.float64(A0), jnp.float64(W0)
    first = first_call_time(lambda: single(a0, w0))
    t = timings(lambda: single(a0, w0), repeats)
    b = single(a0, w0)
    eta = b.events_of("boundary")[0]["param"]
    err = check_rel("jaxpursuit single branch eta_min", eta, closed(A0, W0), 1e-10)
    kinds = sorted({e["kind"] for e in b.event_list()})
    return {"name": "jaxpursuit (jit)", "first_s": first, "compile_s": first - t["median_s"],
            **t, "points": int(b.count), "eta_min": float(eta), "rel_err": err,
            "events": kinds, "newton_iterations": int(b.stats["newton_iterations"]),
            "loop_iterations": int(b.stats["loop_iterations"])}


def jc_single(jc, repeats):
    """jaxcont as documented: continuation() with Fold() and Hopf() events (its event
    detection runs eagerly, so the call is not jitted as a whole)."""
    f = jc_field()
    eta0 = 0.05 * closed(A0, W0)
    prob = jc.BifProblem(f, jnp.asarray(x_start(A0, W0)), jnp.float64(eta0), jc_args(A0, W0))
    st = jc.ContinuationPar(max_steps=JC_STEPS, **JC_SETTINGS)

    def run():
        return jc.continuation(prob, jc.PseudoArclength(), p_span=(eta0, 1.0), settings=st,
                               events=[jc.Fold(), jc.Hopf()])

    first = first_call_time(lambda: run().branch.params)
    t = timings(lambda: run().branch.params, repeats, warm=False)
    folds = [e for e in run().events if e.kind == "fold"]
    if not folds:
        from ._util import Disagreement

        raise Disagreement("jaxcont found no fold (the engagement) on the branch")
    eta = min(folds, key=lambda e: abs(e.p - closed(A0, W0))).p
    err = check_rel("jaxcont single branch eta_min (Fold event)", eta, closed(A0, W0), 1e-8)
    return {"name": "jaxcont (events, as documented)", "first_s": first,
            "compile_s": first - t["median_s"], **t, "points": JC_STEPS + 1,
            "eta_min": float(eta), "rel_err": err}


def jc_single_jit(jc, repeats):
    """jaxcont's engine alone, jitted (no events: they are not traceable); eta_min is the
    buffer maximum, unrefined (checked to 1e-3)."""
    f = jc_field()
    eta0 = 0.05 * closed(A0, W0)
    st = jc.ContinuationPar(max_steps=JC_STEPS, **JC_SETTINGS)

    @jax.jit
    def run(eta0, u0, args):
        r = jc.continuation(jc.BifProblem(f, u0, eta0, args), jc.PseudoArclength(),
                            p_span=(eta0, 1.0), settings=st)
        eta = jnp.max(jnp.where(r.branch.valid, r.branch.params, -jnp.inf))
        return eta, r.branch.eigenvalues  # (the eigenvalue post-pass is part of the work)

    args = (jnp.float64(eta0), jnp.asarray(x_start(A0, W0)), jc_args(A0, W0))
    first = first_call_time(lambda: run(*args))
    t = timings(lambda: run(*args), repeats)
    eta = float(run(*args)[0])
    err = check_rel("jaxcont jit branch eta_min (buffer max)", eta, closed(A0, W0), 1e-3)
    return {"name": "jaxcont (jit, no events)", "first_s": first,
            "compile_s": first - t["median_s"], **t, "points": JC_STEPS + 1,
            "eta_min": eta, "rel_err": err}


def sp_single(repeats):
    t = timings(lambda: scipy_point(A0, W0), repeats, warm=False)
    eta = scipy_point(A0, W0)
    err = check_rel("scipy fsolve continuation eta_min", eta, closed(A0, W0), 1e-6)
    return {"name": "scipy fsolve natural continuation", "first_s": None, "compile_s": None,
            **t, "eta_min": eta, "rel_err": err}


def run(quick=False):
    repeats = 3 if quick else 10
    rows = [ours(repeats * 2)]
    jc = jaxcont()
    if jc is not None:
        # (jaxcont's eager event detection takes seconds per call: fewer repeats in quick)
        rows += [jc_single(jc, 1 if quick else repeats), jc_single_jit(jc, repeats)]
    rows.append(sp_single(repeats))
    base = rows[0]["median_s"]
    for r in rows:
        r["ratio"] = r["median_s"] / base  # their time / ours (> 1: we are faster)
    return {"circle": {"a": A0, "omega": W0}, "eta_min_closed_form": closed(A0, W0),
            "rows": rows, "jaxcont_installed": jc is not None}


def show(res):
    print(f"{'single branch (a=100, omega=1)':<38}{'run [ms]':>10}{'compile [s]':>12}"
          f"{'x ours':>9}{'rel err':>10}")
    for r in res["rows"]:
        c = "" if r["compile_s"] is None else f"{r['compile_s']:.2f}"
        print(f"{r['name']:<38}{r['median_s'] * 1e3:>10.2f}{c:>12}{r['ratio']:>9.1f}"
              f"{r['rel_err']:>10.1e}")


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    print(f"# single-branch benchmark; {machine()}")
    show(run(args.quick))


if __name__ == "__main__":
    main()
