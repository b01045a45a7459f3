"""One branch of the paper's 3-D model, and a vmapped grid of them.

    python -m benchmarks.bench_branch [--grid N]

The branch: eta from 0.05 C2/C1 to engagement (r -> 0) with all events, for the Table 1
aircraft; the grid: N x N circles (a, omega) on log axes, each from 0.05 of its own
engagement throttle.
"""

import argparse

import jax
import jax.numpy as jnp
import numpy as np

import jaxpursuit as jp

from ._util import first_call_time, machine, median_time


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--grid", type=int, default=64)
    args = ap.parse_args(argv)
    print(f"# continuation benchmark; {machine()}")
    prob = jp.ContinuationProblem("paper3d", "eta")
    settings = jp.Settings(max_steps=256, max_events=8)

    def branch(a, w):
        p = jp.paper3d.parameters(a=a, omega=w)
        eta_e = jp.constants(p)["eta_engage"]
        return jp.continuation(prob, 0.05 * eta_e, 1.0, params={"a": a, "omega": w},
                               settings=settings)

    single = jax.jit(branch)
    a0, w0 = jnp.float64(100.0), jnp.float64(1.0)
    tc = first_call_time(lambda: single(a0, w0))
    ts = median_time(lambda: single(a0, w0), repeats=20)
    b = single(a0, w0)
    bnd = b.events_of("boundary")[0]["param"]
    assert abs(bnd - 0.6501355243929856) < 1e-10, bnd
    print(f"single branch: {int(b.count)} points, compile {tc:.2f} s, run {ts * 1e3:.2f} ms")

    N = args.grid
    A, W = np.meshgrid(np.geomspace(20, 2000, N), np.geomspace(0.01, 2.0, N), indexing="ij")
    A, W = jnp.asarray(A.ravel()), jnp.asarray(W.ravel())
    keep = np.asarray(A * W) < 120.0  # engageable circles (a w < V_max)
    A, W = A[keep], W[keep]
    grid = jax.jit(jax.vmap(branch))
    tc = first_call_time(lambda: grid(A, W))
    tg = median_time(lambda: grid(A, W), repeats=3)
    B = grid(A, W)
    eta = np.asarray(B.param)[np.arange(len(A)), np.asarray(B.count) - 1]
    ref = np.asarray(jp.constants(jp.paper3d.parameters(a=A, omega=W))["eta_engage"])
    err = np.max(np.abs(eta - ref) / ref)
    assert err < 1e-8, err
    steps = np.asarray(B.stats["loop_iterations"])
    print(f"grid {len(A)} branches: compile+first {tc:.2f} s, run {tg:.3f} s, "
          f"{tg / len(A) * 1e6:.1f} us/branch ({len(A) / tg:.0f} branches/s); lock-step "
          f"efficiency mean/max steps = {steps.mean() / steps.max():.2f}; max rel err of "
          f"eta_engage {err:.1e}")
    us = tg / len(A) * 1e6
    print(f"AUTO-07p reference (issue #3): 1300 us/point -> ratio {1300 / us:.1f}x")


if __name__ == "__main__":
    main()
