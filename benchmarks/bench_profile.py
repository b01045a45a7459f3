"""Where the sweep's time goes: shares of Jacobians, linear solves, eigenvalues and event
refinement in one chunk of the 64 x 64 sweep (4096 lanes, one compiled batch).

    python -m benchmarks.bench_profile

Method (an estimate, stated as such in the output):

- event and end-point refinement: ablation. The same compiled sweep (``refine_iters`` is
  a traced setting: no recompilation) with ``refine_iters = 2`` instead of 60; the time
  saved is the refinement share (it includes the Newton corrections inside refinement).
- Jacobians, linear solves, eigenvalues: the component functions the engine calls
  (``value_and_jacobian`` of the bordered system, ``linalg.solve_det``, ``linalg.eigvals``
  with the focus/node and Hopf tests), each timed as ``jit(vmap(...))`` at the same batch
  (4096 lanes), times the lock-step call counts of the main loop: the chunk's largest
  ``loop_iterations`` (every lane runs until the slowest stops) x the Newton iterations
  per step of a single branch (all branches of this grid have the same shape in
  ``(r, phi, k)``; a lower bound of the lock-step count), plus one tangent (Jacobian of
  ``F`` + solve) and one eigenvalue computation per step.
- the rest (step control, buffer writes, loop and vmap bookkeeping, the start point, the
  chunk's outputs) is the remainder.
"""

from __future__ import annotations

import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import jaxpursuit as jp
from jaxpursuit.branch._newton import value_and_jacobian
from jaxpursuit.linalg import discriminant, eigvals, hopf_test, solve_det
from jaxpursuit.sweeps import sweep_settings

from ._baselines import start_of
from ._util import Disagreement, machine, timings

N_GRID = 64


def _sweep_time(settings, repeats):
    from .bench_sweep import check, grid

    def run():
        return jp.sweep("paper3d", "eta", start_of, 1.0, grid(N_GRID), log=("a", "omega"),
                        chunk=N_GRID * N_GRID, progress=False, settings=settings)

    ds = run()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        ds = run()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), ds, check


def run(quick=False):
    repeats = 3 if quick else 5
    sweep_st = sweep_settings(5)  # the sweep's default for paper3d
    t_full, ds, check = _sweep_time(sweep_st, repeats)
    check(ds)
    t_noref, ds_noref, _ = _sweep_time(
        eqx.tree_at(lambda q: q.refine_iters, sweep_settings(5), jnp.int32(2)), repeats)
    L = int(ds["loop_iterations"].values.max())
    # Newton iterations per main-loop iteration, from one branch of the same problem
    from .bench_branch import single_fn

    b = single_fn()(jnp.float64(100.0), jnp.float64(1.0))
    n_newton = float(b.stats["newton_iterations"]) / float(b.stats["loop_iterations"])

    # component functions at the chunk's batch size
    from .bench_sweep import grid

    g = grid(N_GRID)
    A, W = (x.ravel() for x in np.meshgrid(g["a"], g["omega"], indexing="ij"))
    B = A.size
    m = jp.get_model("paper3d")
    P = jax.tree.map(lambda v: jnp.broadcast_to(jnp.asarray(v), (B,)),
                     dict(jp.paper3d.parameters(a=A, omega=W)))
    c = jp.constants(P)
    k = 0.7
    U = jnp.stack([jnp.full(B, np.sqrt(1 - k * k)), jnp.full(B, np.arcsin(k)), jnp.full(B, k),
                   k * k * c["C2"] / c["C1"]], axis=1)
    T0 = jnp.tile(jnp.array([0.5, 0.5, 0.5, 0.5]), (B, 1))

    def F(u, q):
        q = dict(q)
        q["eta"] = u[3]
        return jnp.asarray(m.f(u[:3], q), jnp.float64)

    def jac_G(u, t0, q):
        G = lambda v: jnp.concatenate([F(v, q), jnp.dot(t0, v - u)[None] - 0.01])
        return value_and_jacobian(G, u + 1e-3 * t0)

    def jac_F(u, q):
        return value_and_jacobian(lambda v: F(v, q), u)

    def solve(J, g):
        return solve_det(J, -g)

    def eig_tests(J):
        lam = eigvals(J)
        return lam, discriminant(J, lam), hopf_test(J, lam)

    fG = jax.jit(jax.vmap(jac_G))
    fF = jax.jit(jax.vmap(jac_F))
    fS = jax.jit(jax.vmap(solve))
    fE = jax.jit(jax.vmap(eig_tests))
    gv, J4 = fG(U, T0, P)
    _, J34 = fF(U, P)
    J3 = J34[:, :, :3]
    if not np.all(np.isfinite(np.asarray(J4))):
        raise Disagreement("profile: non-finite Jacobians at the sample points")
    reps = 20
    t_jG = timings(lambda: fG(U, T0, P), reps)["median_s"]
    t_jF = timings(lambda: fF(U, P), reps)["median_s"]
    t_s = timings(lambda: fS(J4, gv), reps)["median_s"]
    t_e = timings(lambda: fE(J3), reps)["median_s"]
    # per lock-step main-loop iteration: n_newton x (Jacobian of G + solve), one tangent
    # (Jacobian of F + solve of the bordered 4 x 4), one eigenvalue computation + tests
    n_calls = n_newton  # (a lower bound of the lock-step count: the max over lanes)
    parts = {
        "jacobians": L * (n_calls * t_jG + t_jF),
        "linear_solves": L * (n_calls + 1) * t_s,
        "eigenvalues_and_tests": L * t_e,
        "event_and_end_refinement": t_full - t_noref,
    }
    parts["other"] = t_full - sum(parts.values())
    shares = {k: v / t_full for k, v in parts.items()}
    return {"grid": N_GRID, "batch": B, "t_full_s": t_full, "t_refine_iters_2_s": t_noref,
            "main_loop_iterations_max": L, "newton_per_step": n_newton,
            "component_s": {"jacobian_bordered": t_jG, "jacobian_F": t_jF, "solve_4x4": t_s,
                            "eigvals_3x3_tests": t_e},
            "parts_s": parts, "shares": shares,
            "method": "ablation (refinement) + component timing x lock-step counts (estimate)"}


def show(res):
    print(f"where the time goes: {res['grid']}x{res['grid']} sweep, one chunk of "
          f"{res['batch']} lanes, {res['t_full_s']:.3f} s; {res['main_loop_iterations_max']} "
          f"lock-step main-loop iterations x {res['newton_per_step']:.2f} Newton iterations per "
          f"step (single branch)")
    cs = res["component_s"]
    print("  per batched call [ms]: " + ", ".join(f"{k} {v * 1e3:.3f}" for k, v in cs.items()))
    for k, v in res["parts_s"].items():
        print(f"  {k:<28}{v:>8.3f} s{res['shares'][k] * 100:>7.1f} %")
    print(f"  ({res['method']})")


def main(argv=None):
    print(f"# sweep profile; {machine()}")
    show(run())


if __name__ == "__main__":
    main()
