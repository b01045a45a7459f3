"""The flow of ``dx/dt = f(x, p)`` by fixed-step 8th-order Runge-Kutta (Dormand-Prince
coefficients), written as a ``lax.scan`` so that ``jax.jacfwd`` differentiates it exactly
(the derivative of the discrete map, not an approximation of it)."""

from __future__ import annotations

import diffrax
import jax
import jax.numpy as jnp
import numpy as np

_TAB = diffrax.Dopri8.tableau
# the tableau as plain float64 arrays: a (stages x stages, strictly lower), b, c
_S = len(_TAB.c) + 1
_A = np.zeros((_S, _S))
for _i, _row in enumerate(_TAB.a_lower):
    _A[_i + 1, : len(_row)] = np.asarray(_row, np.float64)
_B = np.asarray(_TAB.b_sol, np.float64)
_C = np.concatenate([[0.0], np.asarray(_TAB.c, np.float64)])


def _rk_step(g, x, h):
    """One explicit RK step of ``dx/ds = g(x)`` with step ``h``. The stages are a
    ``fori_loop`` over the rows of the tableau (a small program to compile and to
    differentiate, whatever the number of stages)."""
    A = jnp.asarray(_A)

    def stage(i, ks):
        return ks.at[i].set(g(x + h * (A[i] @ ks)))

    ks = jax.lax.fori_loop(0, _S, stage, jnp.zeros((_S,) + x.shape, x.dtype))
    return x + h * (jnp.asarray(_B) @ ks)


def flow(f, x0, T, p, steps: int = 200, t0=0.0, t1=1.0, record: bool = False):
    """The state at time ``T`` from ``x0`` under ``dx/dt = f(x, p)``, integrated in the
    scaled time ``s in [t0, t1]`` (``dx/ds = T f(x, p)``) so that ``T`` enters as a
    smooth coefficient and is differentiated like the state.

    Arguments:
        f: the vector field ``f(x, p) -> (n,)``.
        x0: the initial state, shape ``(n,)``.
        T: the time span (any sign), a scalar.
        p: the parameter dictionary.
        steps: the number of fixed RK steps over ``[t0, t1]`` (static).
        t0, t1: the scaled-time interval (``0, 1`` for the whole span; a sub-interval for
            one segment of multiple shooting).
        record: also return the states after every step.

    Returns:
        the end state ``(n,)``; with ``record``, also the ``(steps + 1, n)`` states.
    """
    x0 = jnp.asarray(x0, jnp.float64)
    h = (t1 - t0) / steps

    def g(x):
        return T * jnp.asarray(f(x, p), jnp.float64)

    def body(x, _):
        y = _rk_step(g, x, h)
        return y, (y if record else None)

    xe, xs = jax.lax.scan(body, x0, None, length=steps)
    if record:
        return xe, jnp.concatenate([x0[None], xs], axis=0)
    return xe
