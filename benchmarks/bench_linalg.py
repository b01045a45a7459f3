"""Batched small linear algebra: LAPACK (jnp.linalg) under vmap vs the unrolled forms.

    python -m benchmarks.bench_linalg [--batch N]

Checks agreement before printing ratios.
"""

import argparse

import jax
import jax.numpy as jnp
import numpy as np

from jaxpursuit.linalg import eigvals, solve_det

from ._util import machine, median_time


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=65536)
    args = ap.parse_args(argv)
    N = args.batch
    rng = np.random.default_rng(0)
    print(f"# batched small linear algebra, batch {N}; {machine()}")
    print(f"{'operation':<34}{'jnp.linalg [ms]':>16}{'unrolled [ms]':>15}{'ratio':>8}")
    for n in (3, 4):
        A = jnp.asarray(rng.normal(size=(N, n, n)))
        b = jnp.asarray(rng.normal(size=(N, n)))
        lap = jax.jit(jax.vmap(jnp.linalg.solve))
        unr = jax.jit(jax.vmap(lambda A, b: solve_det(A, b)[0]))
        assert np.allclose(np.asarray(lap(A, b)), np.asarray(unr(A, b)), rtol=1e-8, atol=1e-8)
        t1, t2 = median_time(lambda: lap(A, b)), median_time(lambda: unr(A, b))
        print(f"{f'solve {n}x{n}':<34}{t1 * 1e3:>16.2f}{t2 * 1e3:>15.2f}{t1 / t2:>8.1f}")
    for n in (2, 3):
        A = jnp.asarray(rng.normal(size=(N, n, n)))
        lap = jax.jit(jax.vmap(jnp.linalg.eigvals))
        unr = jax.jit(jax.vmap(eigvals))
        x, y = np.sort_complex(np.asarray(lap(A))), np.sort_complex(np.asarray(unr(A)))
        assert np.max(np.abs(x - y)) < 1e-7
        t1, t2 = median_time(lambda: lap(A)), median_time(lambda: unr(A))
        print(f"{f'eigvals {n}x{n}':<34}{t1 * 1e3:>16.2f}{t2 * 1e3:>15.2f}{t1 / t2:>8.1f}")


if __name__ == "__main__":
    main()
