"""Defining conditions of codimension-one events and test functions of codimension two.

A refined event of a branch (a fold, a Hopf point, a level crossing or a touched level) is
a regular zero of ``G(x, p) = [f(x, p); g(x, p)]`` with one more unknown parameter than a
plain equilibrium: that system is what :mod:`jaxpursuit.curves` continues in a second
parameter, and what the implicit-function gradients differentiate. The scalar ``g`` is

- fold: ``det f_x`` (the minimally augmented test for the small state dimensions of this
  package: ``det f_x`` equals the bordered test function times a factor that does not
  vanish on a nondegenerate fold);
- Hopf: ``prod_{i<j} (lambda_i + lambda_j)``, the determinant of the bialternate product
  ``2 f_x (.) I`` (``tr f_x`` for n = 2, ``c0 - c1 c2`` of the characteristic polynomial
  for n = 3), polynomial in the entries of ``f_x``;
- level crossing: the level function itself;
- touched level (the level is reached at an extremum of the level function along the
  branch, e.g. ``k = 1`` of pure pursuit, reached exactly where the branch folds onto the
  singular line ``r = 0``): ``grad g . t`` with ``t`` the branch tangent from the signed
  cofactors of ``[f_x | f_p]`` (smooth and unnormalized, so regular where the touch is).

Codimension-two test functions along such curves (zeros refined as level events):

- on a fold curve: Bogdanov-Takens ``c_1`` (the coefficient of ``lambda`` in
  ``det(lambda I - f_x)``: a double zero eigenvalue), zero-Hopf (n >= 3: the other
  eigenvalues' pair sum, where their product is positive); the cusp is where the curve's
  projection onto the parameter plane stops (both parameter components of its tangent
  vanish), found as the curve's own fold and classified by its tangent;
- on a Hopf curve: Bogdanov-Takens ``omega^2 -> 0``, zero-Hopf (n >= 3: ``det f_x = 0``),
  generalized Hopf (the first Lyapunov coefficient ``l1 = 0``, Kuznetsov's formula with
  multilinear forms by nested forward-mode autodiff).
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp

from ..linalg import char_poly, cofactor_kernel, det, hopf_test

__all__ = ["EventSpec", "condition", "lyapunov1", "codim2_tests"]

KINDS = ("fold", "hopf", "level", "touch")


@dataclass(frozen=True)
class EventSpec:
    """What event a curve or a gradient follows (hashable: part of compiled programs).

    Arguments:
        kind: ``"fold"``, ``"hopf"``, ``"level"`` (a crossing) or ``"touch"`` (a level
            reached at its extremum along the branch).
        level: the level (a :class:`jaxpursuit.Level`) for ``level``/``touch``.
        branch: the parameter of the branch on which the event was found (the touch
            condition is an extremum along that branch).
        regular: use the model's desingularized field ``f_regular`` (events on the
            singular line ``r = 0``, where the original field is undefined).
    """

    kind: str
    level: object = None
    branch: str | None = None
    regular: bool = False

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"event kind must be one of {KINDS}, got {self.kind!r}")
        if self.kind in ("level", "touch") and self.level is None:
            raise ValueError(f"a {self.kind} event needs its level: give level= (a Level, "
                             "e.g. parse_level(model, 'k=1'))")
        if self.kind == "touch" and self.branch is None:
            raise ValueError("a touch event needs the branch parameter it is an extremum in: "
                             "give branch= (e.g. branch='eta')")

    @property
    def label(self) -> str:
        if self.kind == "level" and getattr(self.level, "name", None):
            return self.level.name
        if self.kind in ("level", "touch"):
            return f"level {self.level.expr}" + (" (touched)" if self.kind == "touch" else "")
        return self.kind


def field(model, spec: EventSpec):
    return model.f_regular if spec.regular else model.f


def branch_functions(F, level, q, param):
    """``(F(u), g(u))`` of ``u = (x, param)``: the field and the level function along the
    branch in ``param`` (the other parameters from ``q``)."""

    def with_param(u):
        qq = dict(q)
        qq[param] = u[-1]
        return qq

    def Fu(u):
        return jnp.asarray(F(u[:-1], with_param(u)), jnp.float64)

    def gu(u):
        return jnp.asarray(level.fn(u[:-1], with_param(u)), jnp.float64)

    return Fu, gu


def condition(model, spec: EventSpec, x, q):
    """The scalar defining condition ``g(x, q)`` of the event (zero on it)."""
    F = field(model, spec)
    if spec.kind in ("fold", "hopf"):
        J = jax.jacfwd(lambda z: jnp.asarray(F(z, q), jnp.float64))(x)
        return det(J) if spec.kind == "fold" else hopf_test(J)
    if spec.kind == "level":
        return jnp.asarray(spec.level.fn(x, q), jnp.float64)
    # touch: d g / ds along the branch in spec.branch, with the cofactor tangent
    b = spec.branch
    Fu, gu = branch_functions(F, spec.level, q, b)
    u = jnp.concatenate([x, jnp.asarray(q[b], jnp.float64)[None]])
    t = cofactor_kernel(jax.jacfwd(Fu)(u))
    return jax.jvp(gu, (u,), (t,))[1]


def _pair_sum_test(coeffs):
    """``prod_{i<j} (mu_i + mu_j)`` over the roots of the monic polynomial with the given
    coefficients (highest first), for degree <= 3; ``None`` beyond."""
    d = len(coeffs)
    if d == 2:
        return -coeffs[0]
    if d == 3:
        d2, d1, d0 = coeffs
        return d0 - d1 * d2
    return None


def omega2(J):
    """The squared Hopf frequency on a Hopf curve (negative at a neutral saddle)."""
    n = J.shape[-1]
    c = char_poly(J)
    if n == 2:
        return c[1]
    if n == 3:
        return c[1]  # (lambda + c2)(lambda^2 + c1) on the curve
    lam = jnp.linalg.eigvals(J)
    i = jnp.argmin(jnp.abs(jnp.real(lam)))
    return jnp.imag(lam[i]) ** 2


def _B(F, x, a, b):
    """``D^2 F(x)[a, b]`` (real vectors)."""
    return jax.jvp(lambda y: jax.jvp(F, (y,), (a,))[1], (x,), (b,))[1]


def _C(F, x, a, b, c):
    """``D^3 F(x)[a, b, c]`` (real vectors)."""
    return jax.jvp(lambda z: _B(F, z, a, b), (x,), (c,))[1]


def _Bc(F, x, u, v):
    """The complex-bilinear extension of ``B``."""
    ur, ui, vr, vi = jnp.real(u), jnp.imag(u), jnp.real(v), jnp.imag(v)
    re = _B(F, x, ur, vr) - _B(F, x, ui, vi)
    im = _B(F, x, ur, vi) + _B(F, x, ui, vr)
    return re + 1j * im


def _null_complex(A):
    """A kernel vector of a complex ``n x n`` matrix of rank ``n - 1`` (bordered solve)."""
    n = A.shape[0]
    b = jnp.arange(1, n + 1, dtype=jnp.float64) / n + 0.3
    c = jnp.cos(jnp.arange(n, dtype=jnp.float64) + 0.7)
    M = jnp.zeros((n + 1, n + 1), A.dtype).at[:n, :n].set(A).at[:n, n].set(b).at[n, :n].set(c)
    rhs = jnp.zeros(n + 1, A.dtype).at[n].set(1.0)
    return jnp.linalg.solve(M, rhs)[:n]


def lyapunov1(F, x):
    """The first Lyapunov coefficient of the Hopf point ``x`` of ``dx/dt = F(x)``
    (Kuznetsov, *Elements of Applied Bifurcation Theory*, Eq. 3.20): negative for a
    supercritical Hopf bifurcation; NaN where there is no pair ``+- i omega``.

    Arguments:
        F: the vector field ``F(x) -> (n,)`` at fixed parameters (a pure JAX function,
            differentiated three times).
        x: the Hopf point, shape ``(n,)`` (an equilibrium with eigenvalues ``+- i omega``).

    Returns:
        ``l1``, a float64 scalar (``< 0``: supercritical, ``> 0``: subcritical).
    """
    A = jax.jacfwd(F)(x)
    n = A.shape[0]
    w2 = omega2(A)
    w = jnp.sqrt(jnp.maximum(w2, 1e-300))
    eye = jnp.eye(n)
    q = _null_complex(A - 1j * w * eye)
    q = q / jnp.sqrt(jnp.sum(jnp.abs(q) ** 2))
    p = _null_complex(A.T + 1j * w * eye)
    p = p / jnp.conj(jnp.sum(jnp.conj(p) * q))
    a, b = jnp.real(q), jnp.imag(q)
    C = (_C(F, x, a, a, a) + _C(F, x, a, b, b)) + 1j * (_C(F, x, a, a, b) + _C(F, x, b, b, b))
    Bqqb = _B(F, x, a, a) + _B(F, x, b, b)  # B(q, conj q), real
    Bqq = _Bc(F, x, q, q)
    h11 = jnp.linalg.solve(A, Bqqb)
    h20 = jnp.linalg.solve(2j * w * eye - A, Bqq)
    val = (jnp.sum(jnp.conj(p) * C) - 2.0 * jnp.sum(jnp.conj(p) * _Bc(F, x, q, h11 + 0j))
           + jnp.sum(jnp.conj(p) * _Bc(F, x, jnp.conj(q), h20)))
    return jnp.where(w2 > 0, jnp.real(val) / (2.0 * w), jnp.nan)


def codim2_tests(model, spec: EventSpec):
    """``[(name, test(x, q), jac_test(x, q, J) or None)]``: the codimension-two test
    functions along a curve of the event ``spec`` (zeros are the codimension-two points);
    ``jac_test``, where given, is the same test from the Jacobian ``J = F_x`` of the
    event's field at the point, which the engine has there (a block of the curve's own
    Jacobian), so the field is not differentiated again. A level event's tests are its
    :attr:`~jaxpursuit.branch.Level.codim2`; a model that declares its own for the event's
    kind (:class:`~jaxpursuit.models.Model` ``codim2``) has those instead."""
    F = field(model, spec)
    n = model.n
    if spec.kind in ("level", "touch"):
        return [(lev.expr, lev.fn, lev.jac_fn) for lev in spec.level.codim2]
    if spec.kind in model.codim2:  # the model's own (e.g. a shooting residual's)
        return [(lev.expr, lev.fn, lev.jac_fn) for lev in model.codim2[spec.kind]]

    def jac(x, q):
        return jax.jacfwd(lambda z: jnp.asarray(F(z, q), jnp.float64))(x)

    def of_jac(test):  # a test of F_x: (test(x, q), jac_test(x, q, J))
        return (lambda x, q: test(jac(x, q))), (lambda x, q, J: test(J))

    tests = []
    if spec.kind == "fold" and n >= 2:
        # c_1: the coefficient of lambda (a second zero eigenvalue)
        tests.append(("bogdanov_takens", *of_jac(lambda J: char_poly(J)[-2])))
        if n >= 3 and _pair_sum_test((0.0,) * (n - 1)) is not None:
            tests.append(("zero_hopf", *of_jac(lambda J: _pair_sum_test(char_poly(J)[:-1]))))
    elif spec.kind == "hopf" and n >= 2:
        tests.append(("bogdanov_takens", *of_jac(omega2)))
        if n >= 3:
            tests.append(("zero_hopf", *of_jac(det)))
        tests.append(("generalized_hopf", lambda x, q: lyapunov1(
            lambda z: jnp.asarray(F(z, q), jnp.float64), x), None))
    return tests
