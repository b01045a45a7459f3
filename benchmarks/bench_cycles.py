"""Cycle families side by side with AUTO-07p, measured in one run.

    python -m benchmarks --only cycles [--full] [--auto-src PATH]
    python -m benchmarks.bench_cycles [--families 100] [--rounds 3] [--steps 24] [--json P]

The model is the Hopf normal form with a decaying third state (``benchmarks/
_auto07p_cycles.py``: cycles ``r = sqrt(mu)`` in ``z = 0``, period ``2 pi / w``, Floquet
multipliers ``(1, exp(-4 pi mu / w), exp(-2 pi / w))``). A batch of families, one per
``w`` in ``[1.5, 3]``, each continued in ``mu`` from its exact first cycle at ``mu = 0.05``
to ``mu = 1`` with steps of at most 0.01 (126 points per family on both sides):

- ours: ``jaxpursuit.cycles.continue_cycles`` with the list of guesses (one compiled
  batch; single shooting with ``--steps`` RK8 steps per period, the period-doubling and
  Neimark-Sacker tests on, multipliers of every cycle; its default chord corrector, and
  the same batch with Newton's, the baseline of the chord); and one family alone (the
  one-branch program);
- AUTO-07p: one run per family (orthogonal collocation, NTST = 20, NCOL = 4, Floquet
  multipliers at every point, ``ISP = 2``), all runs in one process.

Compiled (ours) and linked (AUTO) before the timed rounds, which are interleaved (the
order rotating). Every round checks every family's last cycle against the closed form
(period and radius, 1e-9; ours also every cycle's multipliers) before a time counts. The
default ``--steps 24`` gives ours about the accuracy of AUTO's mesh (period to 2e-11
against AUTO's 3e-11). Not in ``--quick`` (its compile alone is about 20 s); 100 families
by default, 1000 with ``--full``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import numpy as np

from . import _auto07p as auto
from . import _auto07p_cycles as auto_cycles
from ._util import Disagreement, machine

MU0, MU1 = 0.05, 1.0
FORMS = ("ours_batch", "ours_batch_newton", "ours_single", "auto")
LABELS = {"ours_batch": "jaxpursuit, the families as one batch",
          "ours_batch_newton": "the same with Newton's corrector",
          "ours_single": "jaxpursuit, one family at a time",
          "auto": "AUTO-07p, one run per family (1 process)"}


def model():
    import jax.numpy as jnp

    import jaxpursuit as jp

    def f(x, p):
        c = p["mu"] - x[0] ** 2 - x[1] ** 2
        return jnp.stack([c * x[0] - p["w"] * x[1], p["w"] * x[0] + c * x[1], -x[2]])

    return jp.Model("hopf3", f, ("x", "y", "z"), {"mu": jp.Param(0.0), "w": jp.Param(2.0)})


def _guesses(ws):
    from jaxpursuit import cycles

    return [cycles.CycleGuess("mu", MU0, np.array([np.sqrt(MU0), 0.0, 0.0]), 2 * np.pi / w,
                              {"w": float(w)}) for w in ws]


def _check(what, ws, mu_end, period, radius, tol=1e-9):
    ws = np.asarray(ws)
    err = max(float(np.max(np.abs(np.asarray(mu_end) - MU1))),
              float(np.max(np.abs(np.asarray(period) - 2 * np.pi / ws))),
              float(np.max(np.abs(np.asarray(radius) - np.sqrt(MU1)))))
    if not err <= tol:
        raise Disagreement(f"{what}: the last cycles disagree with the closed form by {err:.1e}")
    return err


def _ours(m, ws, steps, batch, corrector="chord"):
    from jaxpursuit import cycles

    st = cycles.cycle_settings(ds=0.01, ds_max=0.01, corrector=corrector)
    gs = _guesses(ws)
    c0, t0 = os.times(), time.perf_counter()
    if batch:
        cbs = cycles.continue_cycles(m, "mu", gs, MU1, steps=steps, settings=st)
    else:
        cbs = [cycles.continue_cycles(m, "mu", g, MU1, steps=steps, settings=st) for g in gs]
    wall, c1 = time.perf_counter() - t0, os.times()
    bad = [cb.status for cb in cbs if cb.status != "reached_end"]
    if bad:
        raise Disagreement(f"ours: {len(bad)} families did not reach the end ({bad[0]})")
    err = _check("ours", ws, [cb.param[-1] for cb in cbs], [cb.period[-1] for cb in cbs],
                 [np.hypot(*cb.x0[-1, :2]) for cb in cbs])
    for cb, w in zip(cbs, ws):  # every cycle's multipliers, by modulus
        ref = np.sort(np.stack([np.ones_like(cb.param), np.exp(-4 * np.pi * cb.param / w),
                                np.full_like(cb.param, np.exp(-2 * np.pi / w))], 1), 1)
        e = float(np.max(np.abs(np.sort(np.abs(cb.multipliers), 1) - ref)))
        if not e <= 1e-9:
            raise Disagreement(f"ours: multipliers off the closed form by {e:.1e}")
        err = max(err, e)
    return {"wall_s": wall, "cpu_s": (c1.user - c0.user) + (c1.system - c0.system),
            "max_err": err, "points_mean": float(np.mean([len(cb.param) for cb in cbs]))}


def _auto(exe, ws, st):
    try:
        r = auto_cycles.families(exe, MU0, MU1, ws, st)
    except RuntimeError as e:
        raise Disagreement(f"AUTO-07p cycles: {e}") from e
    err = _check("AUTO-07p", ws, r["mu_end"], r["period_end"], r["radius_end"])
    return {"wall_s": r["wall_s"], "cpu_s": r["cpu_s"], "max_err": err,
            "points_mean": float(np.mean(r["steps"]))}


def run(quick=False, full=False, families=None, rounds=None, steps=24, auto_src=None):
    if quick:
        return {"skipped": "not in --quick (its compile alone is about 20 s)", "rows": []}
    n = families or (1000 if full else 100)
    rounds = rounds or 3
    ws = np.linspace(1.5, 3.0, n)
    try:
        tree = auto.locate(auto_src, log=lambda msg: print(msg, flush=True))
        exe = auto_cycles.build(tree)
        missing = None
    except auto.Unavailable as e:
        exe, missing = None, str(e)
    st = auto_cycles.CycleSettings()
    m = model()
    t0 = time.perf_counter()
    _ours(m, ws, steps, True)  # compile the batch (and the orbits' program)
    first = time.perf_counter() - t0
    _ours(m, ws, steps, True, "newton")
    t0 = time.perf_counter()
    _ours(m, ws[:2], steps, False)  # compile the one-family program
    first_single = time.perf_counter() - t0
    if exe is not None:
        auto_cycles.families(exe, MU0, MU1, ws[:2], st)  # warm the executable
    forms = [f for f in FORMS if f != "auto" or exe is not None]
    samples = {f: [] for f in forms}
    load = [round(os.getloadavg()[0], 2)]
    for k in range(rounds):
        for f in forms[k % len(forms):] + forms[:k % len(forms)]:
            samples[f].append(_auto(exe, ws, st) if f == "auto" else _ours(
                m, ws, steps, f != "ours_single", "newton" if f.endswith("newton") else "chord"))
        load.append(round(os.getloadavg()[0], 2))
    rows = []
    for f in forms:
        s = samples[f]
        wall = statistics.median(x["wall_s"] for x in s)
        cpu = statistics.median(x["cpu_s"] for x in s)
        rows.append({"form": f, "name": LABELS[f], "families": n, "wall_s": wall,
                     "cpu_s": cpu, "times_s": [x["wall_s"] for x in s],
                     "ms_per_family": wall / n * 1e3, "cpu_ms_per_family": cpu / n * 1e3,
                     "points_mean": s[0]["points_mean"],
                     "us_per_point": wall / n / s[0]["points_mean"] * 1e6,
                     "max_err": max(x["max_err"] for x in s)})
    base = {r["form"]: r for r in rows}.get("auto")
    for r in rows:
        r["auto_over_this"] = (base["ms_per_family"] / r["ms_per_family"]) if base else None
        r["auto_over_this_cpu"] = (base["cpu_ms_per_family"] / r["cpu_ms_per_family"]
                                   if base else None)
    return {"families": n, "rounds": rounds, "steps_per_period": steps,
            "auto_settings": st.describe(), "auto_missing": missing,
            "ours_first_call_s": first, "ours_single_first_call_s": first_single,
            "load_avg_1min": load, "rows": rows}


def show(res):
    if res.get("skipped"):
        print(f"  cycles: {res['skipped']}")
        return
    if res.get("auto_missing"):
        print(f"AUTO-07p rows missing: {res['auto_missing']}")
    print(f"  {res['families']} families, {res['rounds']} interleaved rounds, load "
          f"{res['load_avg_1min']}; ours: {res['steps_per_period']} RK8 steps per period")
    print(f"  {'method':<46}{'ms/family':>10}{'us/point':>10}{'AUTO/this':>10}"
          f"{'CPU AUTO/this':>14}{'points':>8}{'max err':>10}")
    for r in res["rows"]:
        ratio = "" if r["auto_over_this"] is None else f"{r['auto_over_this']:.2f}"
        cr = "" if r["auto_over_this_cpu"] is None else f"{r['auto_over_this_cpu']:.2f}"
        print(f"  {r['name']:<46}{r['ms_per_family']:>10.1f}{r['us_per_point']:>10.0f}"
              f"{ratio:>10}{cr:>14}{r['points_mean']:>8.0f}{r['max_err']:>10.1e}")


def markdown(res):
    """The lines of RESULTS.md's cycles table for a record of :func:`run`."""
    if res.get("skipped"):
        return [f"Cycles: {res['skipped']}.", ""]
    L = []
    if res.get("auto_missing"):
        L += [f"AUTO-07p rows missing: {res['auto_missing']}", ""]
    L += ["| method | per family (wall) | per point | AUTO / this (wall) | AUTO / this (CPU) "
          "| points per family | max error vs closed form |", "|---|---|---|---|---|---|---|"]
    for r in res["rows"]:
        ratio = "" if r["auto_over_this"] is None else f"{r['auto_over_this']:.2f}"
        cr = "" if r["auto_over_this_cpu"] is None else f"{r['auto_over_this_cpu']:.2f}"
        L.append(f"| {r['name']} | {r['ms_per_family']:.1f} ms | {r['us_per_point']:.0f} us "
                 f"| {ratio} | {cr} | {r['points_mean']:.0f} | {r['max_err']:.1e} |")
    L += ["", f"{res['families']} families, medians of {res['rounds']} interleaved rounds "
          f"(1-minute load {res['load_avg_1min']}); ours {res['steps_per_period']} RK8 "
          f"steps per period; AUTO-07p: {res['auto_settings']}. First calls (ours, with "
          f"compilation): the batch {res['ours_first_call_s']:.1f} s, two single families "
          f"{res['ours_single_first_call_s']:.1f} s.", ""]
    return L


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--families", type=int, default=None)
    ap.add_argument("--rounds", type=int, default=None)
    ap.add_argument("--steps", type=int, default=24, help="our RK8 steps per period")
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--auto-src", default=None, help="AUTO-07p source (tarball or tree)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    print(f"# cycle families side by side with AUTO-07p; {machine()}")
    res = run(False, args.full, args.families, args.rounds, args.steps, args.auto_src)
    show(res)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=2)
    return res


if __name__ == "__main__":
    main()
