"""The flow of ``dx/dt = f(x, p)`` by a fixed-step Runge-Kutta method, written as a
``lax.scan`` so that ``jax.jacfwd`` differentiates it exactly (the derivative of the
discrete map, not an approximation of it).

Three methods (:data:`METHODS`): ``"rk8"``, explicit 8th order (Dormand-Prince
coefficients), its stages written out as one straight-line program; ``"rk8-compact"``, the
same steps with the stages as a loop over the tableau's rows, one stage in the program
instead of thirteen, which runs about three times slower: for a flow differentiated twice
(the curves of cycle bifurcations of :mod:`jaxpursuit.curves` on a shooting model), where
the compile is most of the wait; and ``"kvaerno5"``, the implicit (ESDIRK, L-stable)
5th-order Kvaerno tableau for stiff cycles, whose step is bounded by accuracy, not by the
fastest decay rate. Its implicit stages are solved by a fixed number of simplified Newton
iterations with the Jacobian at the step's start, so the discrete map stays one
straight-line program that forward-mode autodiff differentiates like the explicit one."""

from __future__ import annotations

import diffrax
import jax
import jax.numpy as jnp
import numpy as np

from ..models import ModelError

_TAB = diffrax.Dopri8.tableau
# the tableau as plain float64 arrays: a (stages x stages, strictly lower), b, c
_S = len(_TAB.c) + 1
_A = np.zeros((_S, _S))
for _i, _row in enumerate(_TAB.a_lower):
    _A[_i + 1, : len(_row)] = np.asarray(_row, np.float64)
_B = np.asarray(_TAB.b_sol, np.float64)
_C = np.concatenate([[0.0], np.asarray(_TAB.c, np.float64)])

_KV = diffrax.Kvaerno5.tableau
_KS = len(_KV.c) + 1
_KA = np.zeros((_KS, _KS))  # the strictly lower part; the diagonal is _GAMMA
for _i, _row in enumerate(_KV.a_lower):
    _KA[_i + 1, : len(_row)] = np.asarray(_row, np.float64)
_KB = np.asarray(_KV.b_sol, np.float64)
_GAMMA = float(_KV.a_diagonal[1])
#: Simplified Newton iterations per implicit stage (fixed, so that the map is smooth).
NEWTON_ITERS = 8

#: The fixed-step methods of :func:`flow`.
METHODS = ("rk8", "rk8-compact", "kvaerno5")


def check_method(method) -> str:
    """``method`` if it is one of :data:`METHODS`, else a ``ModelError`` naming them."""
    if method not in METHODS:
        raise ModelError(f"unknown flow method {method!r}; use one of {', '.join(METHODS)} "
                         "(kvaerno5 for stiff cycles, rk8-compact for a shorter compile)")
    return method


def _rk_step(g, x, h):
    """One explicit RK step of ``dx/ds = g(x)`` with step ``h``, the stages written out
    with the tableau's nonzero coefficients as constants: a straight-line program that
    XLA fuses, where a loop over the tableau's rows would run each stage as separate
    small kernels (the cost of a short flow is their launches, not their arithmetic)."""
    ks = []
    for i in range(_S):
        inc = None
        for j in range(i):
            if _A[i, j] != 0.0:
                term = float(_A[i, j]) * ks[j]
                inc = term if inc is None else inc + term
        ks.append(g(x if inc is None else x + h * inc))
    out = None
    for j in range(_S):
        if _B[j] != 0.0:
            term = float(_B[j]) * ks[j]
            out = term if out is None else out + term
    return x + h * out


def _rk_step_compact(g, x, h):
    """:func:`_rk_step` with the stages as a ``fori_loop`` over the rows of the tableau:
    one stage in the program, whatever the number of stages."""
    A = jnp.asarray(_A)

    def stage(i, ks):
        return ks.at[i].set(g(x + h * (A[i] @ ks)))

    ks = jax.lax.fori_loop(0, _S, stage, jnp.zeros((_S,) + x.shape, x.dtype))
    return x + h * (jnp.asarray(_B) @ ks)


def _esdirk_step(g, x, h):
    """One Kvaerno5 step of ``dx/ds = g(x)``: the first stage explicit, each later stage
    ``k_i = g(x + h (sum_j a_ij k_j + gamma k_i))`` by :data:`NEWTON_ITERS` simplified Newton
    iterations with ``I - gamma h J(x)``, started from the previous stage."""
    A = jnp.asarray(_KA)
    J = jax.jacfwd(g)(x)
    Minv = jnp.linalg.inv(jnp.eye(x.shape[0], dtype=x.dtype) - _GAMMA * h * J)

    def stage(i, ks):
        base = x + h * (A[i] @ ks)

        def newton(_, k):
            return k - Minv @ (k - g(base + _GAMMA * h * k))

        return ks.at[i].set(jax.lax.fori_loop(0, NEWTON_ITERS, newton, ks[i - 1]))

    ks = jnp.zeros((_KS,) + x.shape, x.dtype).at[0].set(g(x))
    ks = jax.lax.fori_loop(1, _KS, stage, ks)
    return x + h * (jnp.asarray(_KB) @ ks)


def flow(f, x0, T, p, steps: int = 200, t0=0.0, t1=1.0, record: bool = False,
         method: str = "rk8"):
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
        method: ``"rk8"`` (explicit, the default), ``"rk8-compact"`` (the same, a smaller
            program) or ``"kvaerno5"`` (implicit, for stiff problems); static.

    Returns:
        the end state ``(n,)``; with ``record``, also the ``(steps + 1, n)`` states.
    """
    x0 = jnp.asarray(x0, jnp.float64)
    h = (t1 - t0) / steps

    def g(x):
        return T * jnp.asarray(f(x, p), jnp.float64)

    step = {"rk8": _rk_step, "rk8-compact": _rk_step_compact,
            "kvaerno5": _esdirk_step}[check_method(method)]

    def body(x, _):
        y = step(g, x, h)
        return y, (y if record else None)

    xe, xs = jax.lax.scan(body, x0, None, length=steps)
    if record:
        return xe, jnp.concatenate([x0[None], xs], axis=0)
    return xe
