"""The one Newton method of jaxpursuit (square systems, small dense Jacobians by autodiff)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import lax

from ..linalg import solve_det

__all__ = ["newton", "value_and_jacobian"]


def value_and_jacobian(G, v):
    """``(G(v), dG/dv)`` with one primal evaluation (forward mode)."""
    def both(w):
        g = G(w)
        return g, g  # the value as the auxiliary output: one evaluation, not two

    jac, val = jax.jacfwd(both, has_aux=True)(v)
    return val, jac


def residual_small(g, J, v, tol):
    """Whether the residual ``g = G(v)`` is small on the scale of each equation near ``v``:
    ``|g_i| <= sqrt(tol) (1 + sum_j |J_ij| |v_j|)``. Newton's step test is relative to
    ``|v|_inf``, so at a far-away iterate (a state of size 1e26, where no equilibrium is) a
    step of order one passes it while the residual is of order one; a start point from
    nowhere near the branch is checked with this too."""
    scale = 1.0 + jnp.abs(J) @ jnp.abs(v)
    return jnp.all(jnp.abs(g) <= jnp.sqrt(tol) * scale)


def newton(G, v0, tol, max_iter):
    """Solve ``G(v) = 0`` for square ``G`` by Newton's method.

    Arguments:
        G: ``R^m -> R^m``, a pure JAX function.
        v0: the starting guess, shape ``(m,)``.
        tol: converged when the Newton step satisfies ``|dv|_inf <= tol (1 + |v|_inf)``
            (the step is applied, so the result is accurate to about ``tol**2``).
        max_iter: at most this many iterations (a traced value).

    Where the Jacobian is singular (the step is not finite) and the residual is already
    within the tolerance, the iterate is accepted as it is: at a branch point the bordered
    Jacobian of a continuation is singular, and a refinement can land on the point exactly.

    Returns:
        ``(v, converged, iterations)``. A non-finite iterate stops the iteration with
        ``converged = False``.
    """

    def cond(c):
        _, it, conv, ok = c
        return (it < max_iter) & ~conv & ok

    def body(c):
        v, it, _, _ = c
        g, J = value_and_jacobian(G, v)
        dv, _ = solve_det(J, -g)
        at_root = jnp.max(jnp.abs(g)) <= tol * (1.0 + jnp.max(jnp.abs(v)))
        dv = jnp.where(at_root & ~jnp.all(jnp.isfinite(dv)), 0.0, dv)
        v_new = v + dv
        ok = jnp.all(jnp.isfinite(v_new))
        conv = ok & (jnp.max(jnp.abs(dv)) <= tol * (1.0 + jnp.max(jnp.abs(v_new))))
        v_new = jnp.where(ok, v_new, v)
        return v_new, it + 1, conv, ok

    v, it, conv, ok = lax.while_loop(
        cond, body, (v0, jnp.zeros((), jnp.int32), jnp.zeros((), bool), jnp.ones((), bool))
    )
    return v, conv & ok, it
