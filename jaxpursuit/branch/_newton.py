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


def newton(G, v0, tol, max_iter, jacobian: bool = False, chord=None):
    """Solve ``G(v) = 0`` for square ``G`` by Newton's method, or by the chord method.

    Arguments:
        G: ``R^m -> R^m``, a pure JAX function.
        v0: the starting guess, shape ``(m,)``.
        tol: converged when the Newton step satisfies ``|dv|_inf <= tol (1 + |v|_inf)``
            (the step is applied, so the result is accurate to about ``tol**2``).
        max_iter: at most this many iterations (a traced value).
        jacobian: also return ``G`` and its Jacobian at the returned ``v`` (static). They
            are evaluated by one more pass of the same loop body, so the compiled program
            holds one copy of the Jacobian, not a second one after the loop: the tangent
            of a continuation step, which needs ``G_v`` at the corrected point, costs no
            further compile.
        chord: a fixed matrix for every step (the chord method: ``v <- v - chord^-1 G(v)``,
            only ``G`` evaluated in the loop), in place of ``G_v`` at each iterate. It
            converges linearly, at the rate ``|chord^-1 (G_v - chord)|``, so it suits a
            ``G`` whose Jacobian costs many evaluations of ``G`` (a shooting residual,
            whose Jacobian is a flow with a tangent per unknown) and a ``chord`` taken
            near the root. After the step test passes the loop takes
            :data:`CHORD_EXTRA` more steps (the iterations returned are those up to the
            test), which bring the iterate within rounding of the root, so that ``G_v``
            there is the root's to rounding too. With ``jacobian`` the pass after the loop
            evaluates ``G`` and ``G_v`` at that iterate and applies one Newton step with
            them.

    Where the Jacobian is singular (the step is not finite) and the residual is already
    within the tolerance, the iterate is accepted as it is: at a branch point the bordered
    Jacobian of a continuation is singular, and a refinement can land on the point exactly.

    Returns:
        ``(v, converged, iterations)``, and with ``jacobian`` also ``(G(v), G_v(v))``. A
        non-finite iterate stops the iteration with ``converged = False``.
    """

    def update(v, it, g, J):
        dv, _ = solve_det(J, -g)
        at_root = jnp.max(jnp.abs(g)) <= tol * (1.0 + jnp.max(jnp.abs(v)))
        dv = jnp.where(at_root & ~jnp.all(jnp.isfinite(dv)), 0.0, dv)
        v_new = v + dv
        ok = jnp.all(jnp.isfinite(v_new))
        conv = ok & (jnp.max(jnp.abs(dv)) <= tol * (1.0 + jnp.max(jnp.abs(v_new))))
        v_new = jnp.where(ok, v_new, v)
        return v_new, it + 1, conv, ok

    zero, no, yes = jnp.zeros((), jnp.int32), jnp.zeros((), bool), jnp.ones((), bool)
    if chord is not None:
        return _chord(G, v0, max_iter, jacobian, chord, update, (zero, no, yes))
    if not jacobian:
        def cond(c):
            _, it, conv, ok = c
            return (it < max_iter) & ~conv & ok

        def body(c):
            v, it, _, _ = c
            g, J = value_and_jacobian(G, v)
            return update(v, it, g, J)

        v, it, conv, ok = lax.while_loop(cond, body, (v0, zero, no, yes))
        return v, conv & ok, it

    # the same iteration; the pass after the last update only evaluates G and G_v
    def cond_j(c):
        return ~c[5]

    def body_j(c):
        v, it, conv, ok, last, _, _, _ = c
        g, J = value_and_jacobian(G, v)
        v_n, it_n, conv_n, ok_n = update(v, it, g, J)
        v, it, conv, ok = (jnp.where(last, a, b) for a, b in
                           zip((v, it, conv, ok), (v_n, it_n, conv_n, ok_n)))
        stop = ~((it < max_iter) & ~conv & ok)
        return v, it, conv, ok, stop, last, g, J

    m = v0.shape[0]
    g0 = jnp.zeros((m,), jnp.float64)
    init = (v0, zero, no, yes, ~(zero < max_iter), no, g0, jnp.zeros((m, m), jnp.float64))
    v, it, conv, ok, _, _, g, J = lax.while_loop(cond_j, body_j, init)
    return v, conv & ok, it, g, J


#: Chord steps taken after the chord method's step test passes: each multiplies the error
#: by the contraction rate again, so that ``G_v`` after the loop, which a continuation
#: records (the monodromy matrix of a cycle), is taken at a point within rounding of the
#: root. With two, a family's multipliers were off those integrated at its stored cycles
#: by up to 2e-8 (a cycle with a multiplier of 36); with three, by 3e-9; without, 6e-7.
CHORD_EXTRA = 3


def _chord(G, v0, max_iter, jacobian, chord, update, init):
    """:func:`newton`'s chord method: the loop evaluates ``G`` only, and goes on for
    :data:`CHORD_EXTRA` steps after its step test passes; with ``jacobian``, one Newton
    step after it from ``G`` and ``G_v`` at the converged iterate."""
    zero, no, yes = init
    extra = jnp.asarray(CHORD_EXTRA, jnp.int32)

    def cond(c):
        _, it, conv, ok, more = c
        return ok & jnp.where(conv, more > 0, it < max_iter)

    def body(c):
        v, it, conv, ok, more = c
        v_n, it_n, conv_n, ok_n = update(v, it, G(v), chord)
        # the iterations counted are those up to the step test (the step control's)
        return (v_n, jnp.where(conv, it, it_n), conv | conv_n, ok_n,
                jnp.where(conv, more - 1, more))

    v, it, conv, ok, _ = lax.while_loop(cond, body, (v0, zero, no, yes, extra))
    if not jacobian:
        return v, conv & ok, it
    g, J = value_and_jacobian(G, v)
    dv, _ = solve_det(J, -g)
    polish = conv & ok & jnp.all(jnp.isfinite(dv))
    return jnp.where(polish, v + dv, v), conv & ok, it, g, J
