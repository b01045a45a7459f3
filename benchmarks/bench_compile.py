"""What the package's XLA compiler options (``jaxpursuit._compile.COMPILER_OPTIONS``) cost
and save: compile time and run time of the same programs with them and with XLA's
defaults, each in a fresh process without the persistent cache, in interleaved rounds.

    python -m benchmarks.bench_compile [--quick]

Cases: one branch of the paper's 3-D model (eta 0.3 to 1, all events), one branch of the
aircraft model (the textbook polar, eta 2 to 0.01), and the paper model's 128 x 128
reachable-set sweep (one chunk). Each process reports the backend compile time (JAX's
``/jax/core/compile/backend_compile_duration`` events), the tracing time, the first call
(tracing, compiling and running) and a second call (running only), and a checksum of the
answer; the two settings must give the same answer to 1e-12 (relative) or the benchmark
fails.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np

from ._util import Disagreement

CHILD = r"""
import collections, json, sys, time
import jax.monitoring as mon
acc = collections.defaultdict(float)
mon.register_event_duration_secs_listener(lambda e, d, **k: acc.__setitem__(e, acc[e] + d))
import numpy as np
import jaxpursuit as jp
from jaxpursuit._compile import COMPILER_OPTIONS
case = sys.argv[1]
if case == "branch paper3d":
    def go():
        b = jp.continuation("paper3d", 0.3, 1.0, param="eta")
        return float(np.nansum(np.asarray(b.param))) + float(np.nansum(np.asarray(b.x)))
elif case == "branch aero3d":
    from jaxpursuit.models import aero
    p = {**aero.aircraft_values("textbook"), "a": 1000.0, "omega": 0.05}
    p.pop("eta", None)
    def go():
        b = jp.continuation("aero3d", 2.0, 0.01, param="eta", params=p)
        return float(np.nansum(np.asarray(b.param))) + float(np.nansum(np.asarray(b.x)))
else:
    A, W = np.geomspace(20, 2500, 128), np.geomspace(0.02, 2.5, 128)
    def go():
        ds = jp.sweep("paper3d", "eta", 1e-5, 1.0, {"a": A, "omega": W}, log=("a", "omega"),
                      chunk=128 * 128, progress=False)
        return float(np.nansum(ds["eta_min"].values))
t = time.perf_counter(); v = go(); first = time.perf_counter() - t
t = time.perf_counter(); v2 = go(); second = time.perf_counter() - t
print(json.dumps({"options": COMPILER_OPTIONS, "first_s": first, "run_s": second,
                  "compile_s": acc["/jax/core/compile/backend_compile_duration"],
                  "trace_s": acc["/jax/core/compile/jaxpr_trace_duration"],
                  "lower_s": acc["/jax/core/compile/jaxpr_to_mlir_module_duration"],
                  "checksum": v, "repeatable": v == v2}))
"""

CASES = ("branch paper3d", "branch aero3d", "sweep paper3d 128x128")


def _child(case, xla_defaults):
    env = dict(os.environ, JAXPURSUIT_CACHE="off",
               JAXPURSUIT_XLA_DEFAULTS="1" if xla_defaults else "0")
    out = subprocess.run([sys.executable, "-c", CHILD, case], env=env, capture_output=True,
                         text=True, check=False)
    if out.returncode:
        raise Disagreement(f"compile benchmark {case!r} failed: {out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def run(quick=False):
    cases = CASES[:1] if quick else CASES
    rounds = 1 if quick else 3
    rows = []
    for case in cases:
        got = {"package": [], "xla_defaults": []}
        for _ in range(rounds):  # interleaved: both settings see the same machine load
            got["xla_defaults"].append(_child(case, True))
            got["package"].append(_child(case, False))
        ref = got["xla_defaults"][0]["checksum"]
        for r in got["package"] + got["xla_defaults"]:
            if not np.isclose(r["checksum"], ref, rtol=1e-12, atol=0):
                raise Disagreement(f"{case}: answers differ between compiler options "
                                   f"({r['checksum']!r} vs {ref!r})")

        def med(key, which):
            return float(np.median([r[key] for r in got[which]]))

        row = {"case": case, "rounds": rounds, "options": got["package"][0]["options"]}
        for key in ("compile_s", "trace_s", "first_s", "run_s"):
            row[key] = {w: med(key, w) for w in got}
        row["compile_ratio"] = row["compile_s"]["xla_defaults"] / row["compile_s"]["package"]
        row["first_ratio"] = row["first_s"]["xla_defaults"] / row["first_s"]["package"]
        row["run_ratio"] = row["run_s"]["xla_defaults"] / row["run_s"]["package"]
        rows.append(row)
        print(f"  {case}: backend compile {row['compile_s']['xla_defaults']:.2f} s -> "
              f"{row['compile_s']['package']:.2f} s, first call "
              f"{row['first_s']['xla_defaults']:.2f} s -> {row['first_s']['package']:.2f} s, "
              f"run {row['run_s']['xla_defaults']:.3f} s -> {row['run_s']['package']:.3f} s",
              flush=True)
    return {"rows": rows}


def markdown(res):
    L = ["| case | backend compile: XLA defaults / package | first call | run (second "
         "call) | compile x | first call x | run x |", "|---|---|---|---|---|---|---|"]
    for r in res["rows"]:
        c, f, u = r["compile_s"], r["first_s"], r["run_s"]
        L.append(f"| {r['case']} | {c['xla_defaults']:.2f} s / {c['package']:.2f} s | "
                 f"{f['xla_defaults']:.2f} s / {f['package']:.2f} s | "
                 f"{u['xla_defaults']:.3f} s / {u['package']:.3f} s | "
                 f"{r['compile_ratio']:.2f} | {r['first_ratio']:.2f} | {r['run_ratio']:.2f} |")
    return L


def show(res):
    print("\n".join(markdown(res)))


if __name__ == "__main__":
    show(run(quick="--quick" in sys.argv))
