"""The functions of one branch computation: the continued field, its tangent, the
Newton corrector and the per-point tests, closed over the parameters. The corrector,
tangent and point tests are jitted with the problem static, so that their many call sites
(main loop, end point, every refinement loop) share one trace."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp

from .._compile import jit
from ..linalg import cofactor_kernel, complex_pairs, eigvals, hopf_test, pair_test, solve_det
from ..stability import classify
from ._newton import newton, value_and_jacobian
from ._problem import ContinuationProblem
from ._result import Settings


class _Ctx:
    """The functions of one branch computation (closed over the parameters)."""

    def __init__(self, prob: ContinuationProblem, p: dict, settings: Settings):
        self.prob, self.p, self.s = prob, p, settings
        m = prob.model
        self.n = m.n
        self.field = m.f_regular if prob.through_singular else m.f

    def q(self, lam):
        q = dict(self.p)
        q[self.prob.param] = lam
        return q

    def F(self, u, regular=False):
        """The continued field (``regular``: the desingularized one; may be traced)."""
        m = self.prob.model
        x, q = u[: self.n], self.q(u[self.n])
        if isinstance(regular, bool):
            fld = m.f_regular if regular else self.field
            return jnp.asarray(fld(x, q), jnp.float64)
        a = jnp.asarray(m.f_regular(x, q), jnp.float64)
        b = jnp.asarray(self.field(x, q), jnp.float64)
        return jnp.where(regular, a, b)

    def domain(self, u):
        m = self.prob.model
        if m.domain is None:
            return jnp.ones((), jnp.float64)
        return jnp.asarray(m.domain(u[: self.n], self.q(u[self.n])), jnp.float64)

    def tangent(self, u, border, regular=False):
        """Unit tangent oriented along ``border``; ``F_u``; and the BP test det([F_u; t])
        (jitted with the problem static, like :meth:`correct`)."""
        if isinstance(regular, bool):
            return _tangent_s(self.prob, regular, self.p, self.s, u, border)
        return _tangent_t(self.prob, self.p, self.s, u, border, regular)

    def _tangent(self, u, border, regular):
        _, A = value_and_jacobian(lambda v: self.F(v, regular), u)
        t, bp = self.orient(A, border)
        return t, A, bp

    def orient(self, A, border):
        """The unit tangent of the branch with Jacobian ``A = F_u`` (``n x (n+1)``),
        oriented along ``border``, and the BP test det([F_u; t]) scaled by ``t.border``."""
        M = jnp.concatenate([A, border[None, :]], axis=0)
        e = jnp.zeros(self.n + 1).at[self.n].set(1.0)
        tt, d = solve_det(M, e)
        nrm = jnp.sqrt(jnp.sum(tt * tt))
        t = tt / nrm
        c = jnp.dot(border, t)
        t = jnp.where(c < 0, -t, t)
        bp = jnp.where(d == 0, 0.0, d / jnp.abs(c))  # exactly singular: no tangent, test 0
        return t, bp

    def jac_orig(self, u, A):
        if not self.prob.through_singular:
            return A[:, : self.n]
        m = self.prob.model
        return jax.jacfwd(m.f)(u[: self.n], self.q(u[self.n]))

    def type_test(self, J, lam=None, pairs=None):
        """The type-change test and its rounding-error bound ``err`` (:func:`pair_test`):
        its sign changes only where a complex pair turns real. ``n <= 3``: shifted by
        ``err``, so that it is negative only where the pair is certain (a double real
        eigenvalue, the test zero to rounding, counts as real: no event where two real
        eigenvalues meet). ``n > 3``: relative to ``pairs`` complex pairs (the count on
        the complex side of a bracket)."""
        val, err = pair_test(J, lam, pairs, self.s.hyperbolic_rtol)
        if self.n <= 3:
            val = val + err
        return val, err

    def type_column(self, J, lam):
        """The per-point type column: the test itself for ``n <= 3`` (one pair at most: its
        sign is the count), the number of complex pairs for ``n > 3``."""
        if self.n <= 3:
            return self.type_test(J, lam)[0]
        return complex_pairs(lam, self.s.hyperbolic_rtol).astype(jnp.float64)

    def point(self, u, t, A, bp):
        """Eigenvalues, stability and the test vector at a branch point (jitted with the
        problem static, like :meth:`correct`)."""
        return _point(self.prob, self.p, self.s, u, t, A, bp)

    def _point(self, u, t, A, bp):
        dom = self.domain(u)
        levs = self.levels(u, A)
        dlevs = [jnp.asarray(g, jnp.float64) for g in self.level_slopes(u, t)]
        if not self.prob.spectral:  # no detector needs eigenvalues (curves)
            nan = jnp.full((), jnp.nan)
            tests = jnp.stack([t[self.n], bp, nan, nan, dom, nan] + levs + dlevs)
            lam = jnp.full((self.n,), jnp.nan * (1 + 1j))
            return lam, jnp.int32(-1), jnp.int32(8), tests
        J = self.jac_orig(u, A)
        lam = eigvals(J)
        # on (and numerically at) the singular line the original Jacobian is meaningless
        lam = jnp.where(jnp.abs(dom) < self.s.boundary, jnp.nan * (1 + 1j), lam)
        nu, ty = classify(lam, self.s.hyperbolic_rtol)
        re = jnp.real(lam)
        crit = re[jnp.argmin(jnp.abs(re))]  # real part closest to zero: stability crossings
        tests = jnp.stack([t[self.n], bp, hopf_test(J, lam), self.type_column(J, lam), dom, crit]
                          + levs + dlevs)
        return lam, nu, ty, tests

    def record(self, u, A):
        """The problem's recorded values at the point ``u`` (``A = F_u`` there), shape
        ``(k,)``; ``(0,)`` without a ``record``."""
        rec = self.prob.record
        if rec is None:
            return jnp.zeros((0,), jnp.float64)
        x, q = u[: self.n], self.q(u[self.n])
        return jnp.asarray(rec(x, q, self.jac_orig(u, A)), jnp.float64).reshape(-1)

    def levels(self, u, A):
        """The level functions at ``u``, a list; those with a ``jac_fn`` from the
        Jacobian of the field there, taken from ``A`` (the continued field's, at ``u``)."""
        x, q = u[: self.n], self.q(u[self.n])
        J = None
        if any(lev.jac_fn is not None for lev in self.prob.levels):
            J = self.jac_orig(u, A)
        return [jnp.asarray(lev.fn(x, q) if lev.jac_fn is None else lev.jac_fn(x, q, J),
                            jnp.float64) for lev in self.prob.levels]

    def level_slopes(self, u, t):
        """Derivatives of the level functions along ``t`` (NaN for crossing-only levels)."""
        return [
            jax.jvp(lambda v, lev=lev: lev.fn(v[: self.n], self.q(v[self.n])), (u,), (t,))[1]
            if lev.touch else jnp.full((), jnp.nan)
            for lev in self.prob.levels
        ]

    def correct(self, u0, t0, s, guess, regular=False, jacobian=False, chord=None):
        """Newton onto the branch on the hyperplane ``t0.(u - u0) = s``: ``(v, converged,
        iterations)``, and with ``jacobian`` (static) also ``F_u`` at ``v``, from the same
        loop (see :func:`newton`); with ``chord`` (``F_u`` at a nearby point, ``n x
        (n+1)``), the chord method with the bordered matrix ``[chord; t0]``.

        A jitted function of explicit arguments (the problem static), so that its many
        call sites (main loop, end point, every refinement loop) share one trace."""
        if isinstance(regular, bool):
            return _correct_s(self.prob, regular, jacobian, self.p, self.s, u0, t0, s, guess,
                              chord)
        return _correct_t(self.prob, jacobian, self.p, self.s, u0, t0, s, guess, regular,
                          chord)

    def _correct(self, u0, t0, s, guess, regular, jacobian, chord=None):
        def G(v):
            return jnp.concatenate([self.F(v, regular), jnp.dot(t0, v - u0)[None] - s])

        if chord is not None:
            chord = jnp.concatenate([chord, t0[None, :]], axis=0)
        out = newton(G, guess, self.s.newton_tol, self.s.max_newton, jacobian, chord)
        return out[:3] + (out[4][: self.n],) if jacobian else out


@functools.partial(jit, static_argnums=(0,))
def _point(prob, p, st, u, t, A, bp):
    return _Ctx(prob, p, st)._point(u, t, A, bp)


@functools.partial(jit, static_argnums=(0, 1, 2))
def _correct_s(prob, regular, jacobian, p, st, u0, t0, s, guess, chord=None):
    return _Ctx(prob, p, st)._correct(u0, t0, s, guess, regular, jacobian, chord)


@functools.partial(jit, static_argnums=(0, 1))
def _correct_t(prob, jacobian, p, st, u0, t0, s, guess, regular, chord=None):
    return _Ctx(prob, p, st)._correct(u0, t0, s, guess, regular, jacobian, chord)


@functools.partial(jit, static_argnums=(0, 1))
def _tangent_s(prob, regular, p, st, u, border):
    return _Ctx(prob, p, st)._tangent(u, border, regular)


@functools.partial(jit, static_argnums=(0,))
def _tangent_t(prob, p, st, u, border, regular):
    return _Ctx(prob, p, st)._tangent(u, border, regular)


def _null_vector(A):
    """The unit kernel of an ``n x (n+1)`` matrix (signed cofactors: works at folds)."""
    v = cofactor_kernel(A)
    return v / jnp.sqrt(jnp.sum(v * v))

