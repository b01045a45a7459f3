"""The test functions of cycle bifurcations, as levels of the shooting model.

Each is a function of the monodromy matrix ``M`` of the cycle ``(x0, T)``: zero at a
period doubling (``det(M + I)``, a multiplier at ``-1``) or at a Neimark-Sacker point (two
nontrivial multipliers with product 1). A family watches them as level events;
:func:`bifurcation_level` hands one to :func:`jaxpursuit.curves.event_curve`, which
continues its zero in two parameters like any level of a model (a fold of cycles is the
engine's own fold, and needs no level).
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from ..branch import Level
from ..linalg import char_poly, compound2
from ..models import Model, ModelError
from ._shooting import monodromy, monodromy_of_jacobian

__all__ = ["bifurcation_level", "fold_tests", "BIFURCATIONS"]


def _monodromy_level(sm: Model, expr: str, of_m, codim2=()):
    """A level ``of_m(M)`` of the monodromy ``M``: from the shooting residual's Jacobian
    where the engine has it (each point, each refinement step), else integrated."""
    def g(u, p):
        return of_m(monodromy(sm, u, p))

    def g_jac(u, p, J):
        return of_m(monodromy_of_jacobian(sm, J))

    g.__name__ = expr
    return Level(expr, g, touch=False, jac_fn=g_jac, codim2=tuple(codim2))


def _pd_level(sm: Model):
    """The period-doubling test ``det(M + I)``; along a curve of period doublings, the
    fold-flip (:func:`_fold_flip_of_flip`) and the 1:2 resonance (:func:`_flip_flip`)."""
    n = sm.shooting["n"]
    return _monodromy_level(sm, "det(M+I)", lambda M: jnp.linalg.det(M + jnp.eye(n)),
                            (_fold_flip_of_flip(sm), _flip_flip(sm)))


def _principal_minor_sum(A):
    """The sum of the principal minors of order ``n - 1`` of ``A`` (the trace of its
    adjugate, ``e_{n-1}`` of its eigenvalues), by determinants: defined where ``A`` is
    singular, as ``I - M`` of a cycle always is."""
    n = A.shape[0]
    rest = [jnp.asarray([j for j in range(n) if j != i]) for i in range(n)]
    return sum(jnp.linalg.det(A[k[:, None], k[None, :]]) for k in rest)


def _fold_flip_of_flip(sm: Model):
    """Along a curve of period doublings, the fold-flip: another multiplier reaches
    ``+1``. With ``p(l) = det(l I - M) = (l - 1)(l + 1) q(l)`` there (the trivial
    multiplier and the flip's), ``p'(1) = 2 q(1)``, zero exactly where a multiplier other
    than the trivial one is 1; ``p'(1)`` is the sum of the principal minors of
    ``I - M`` of order ``n - 1``, polynomial in ``M``."""
    n = sm.shooting["n"]
    return _monodromy_level(sm, "fold_flip", lambda M: _principal_minor_sum(jnp.eye(n) - M))


def _flip_flip(sm: Model):
    """Along a curve of period doublings, the 1:2 resonance: a second multiplier reaches
    ``-1``, where the curve meets a curve of Neimark-Sacker points (the pair at ``-1``).
    With ``p(l) = det(l I - M) = (l - 1)(l + 1) q(l)`` there, ``p'(-1) = -2 q(-1)``, zero
    exactly where another multiplier is ``-1``; ``p'(-1)`` is the sum of the principal
    minors of ``-I - M`` of order ``n - 1``."""
    n = sm.shooting["n"]
    return _monodromy_level(sm, "resonance_1:2",
                            lambda M: _principal_minor_sum(-jnp.eye(n) - M))


NS_EXPR = "mu_i mu_j = 1"


def _ns_level(sm: Model, smooth: bool = False):
    """The Neimark-Sacker test: the product of ``mu_i mu_j - 1`` over the pairs of
    nontrivial multipliers, zero where two of them have product 1 (a complex pair on the
    unit circle, or a real pair ``mu, 1/mu``: a neutral saddle cycle, told apart after
    refinement). For three states it is ``det M - 1`` (the trivial multiplier is 1).

    Beyond three states the product comes from the eigenvalues, whose derivatives do not
    exist where two of them meet (the pair at a 1:1 or 1:2 resonance). A curve, whose
    Newton steps differentiate its condition, takes ``smooth``: ``det(C - I)`` with ``C``
    the second compound of ``M`` (:func:`jaxpursuit.linalg.compound2`), polynomial in
    ``M``. It is the same product times ``prod (mu_j - 1)`` over the nontrivial
    multipliers, a factor that vanishes only at a fold or branch point of cycles, so a
    family keeps the product itself: there it would add sign changes at the folds."""
    n = sm.shooting["n"]

    def ns(M):
        if n == 3:
            return jnp.linalg.det(M) - 1.0
        if smooth:
            C = compound2(M)
            return jnp.linalg.det(C - jnp.eye(C.shape[0]))
        mu = jnp.linalg.eigvals(M)
        keep = jnp.arange(n) != jnp.argmin(jnp.abs(mu - 1.0))
        i, j = jnp.triu_indices(n, 1)
        f = jnp.where(keep[i] & keep[j], mu[i] * mu[j] - 1.0, 1.0)
        return jnp.real(jnp.prod(f))
    fold = (_fold_of_ns(sm),) if n >= 4 else ()
    return _monodromy_level(sm, NS_EXPR, ns, _resonance_levels(sm) + fold)


def _fold_of_ns(sm: Model):
    """Along a curve of Neimark-Sacker points (four or more states), the
    fold-Neimark-Sacker point: another multiplier reaches ``+1``, where the curve meets a
    curve of folds of cycles. With ``p(l) = det(l I - M) = (l - 1)(l^2 - 2 cos(theta) l + 1)
    q(l)`` there, ``p'(1) = (2 - 2 cos theta) q(1)``, zero where a multiplier other than
    the trivial one is 1, and at the 1:1 resonance (``theta = 0``, where the pair itself
    reaches 1: told apart after the curve, which keeps a zero only where the pair is
    complex); ``p'(1)`` is the sum of the principal minors of ``I - M`` of order
    ``n - 1``."""
    n = sm.shooting["n"]
    return _monodromy_level(sm, FOLD_NS, lambda M: _principal_minor_sum(jnp.eye(n) - M))


#: The strong resonances along a curve of Neimark-Sacker points: the pair
#: ``exp(+- i theta)`` at ``theta = 2 pi / k``, where ``2 cos theta`` is ``2`` (1:1),
#: ``-2`` (1:2), ``-1`` (1:3) or ``0`` (1:4).
RESONANCES = (("resonance_1:1", 2.0), ("resonance_1:2", -2.0), ("resonance_1:3", -1.0),
              ("resonance_1:4", 0.0))


def _pair_sum(n: int):
    """``mu + conj(mu)`` of the Neimark-Sacker pair, a function of ``M``: ``tr M - 1`` for
    three states (the trivial multiplier is 1); beyond, the sum of the two nontrivial
    multipliers whose product is nearest 1."""
    def s3(M):
        return jnp.trace(M) - 1.0

    def sn(M):
        mu = jnp.linalg.eigvals(M)
        keep = jnp.arange(n) != jnp.argmin(jnp.abs(mu - 1.0))
        i, j = jnp.triu_indices(n, 1)
        gap = jnp.where(keep[i] & keep[j], jnp.abs(mu[i] * mu[j] - 1.0), jnp.inf)
        k = jnp.argmin(gap)
        return jnp.real(mu[i[k]] + mu[j[k]])
    return s3 if n == 3 else sn


def _resonance_levels(sm: Model) -> tuple:
    """The strong resonances 1:1 to 1:4 as levels: where the Neimark-Sacker pair's sum
    ``2 cos theta`` reaches :data:`RESONANCES`' values (at 1:1 and 1:2 the pair turns
    real, and the curve goes on as a curve of neutral saddle cycles)."""
    pair = _pair_sum(sm.shooting["n"])
    return tuple(_monodromy_level(sm, name, lambda M, v=v: pair(M) - v)
                 for name, v in RESONANCES)


def _deflate_unit(coeffs, times: int):
    """The quotient of the monic polynomial ``l^d + coeffs[0] l^(d-1) + ... + coeffs[-1]``
    divided by ``(l - 1)`` ``times`` times (synthetic division, the remainder dropped), as
    its coefficients (highest first, without the leading 1)."""
    c = list(coeffs)
    for _ in range(times):
        q, acc = [], 1.0
        for a in c[:-1]:
            acc = a + acc
            q.append(acc)
        c = q
    return c


def _unit_product_pairs(coeffs):
    """``prod_{i<j} (nu_i nu_j - 1)`` over the roots of the monic polynomial with these
    coefficients (highest first), polynomial in them: ``det(C - I)`` with ``C`` the second
    compound of its companion matrix. Degree two: ``coeffs[-1] - 1``."""
    d = len(coeffs)
    if d == 2:
        return coeffs[-1] - 1.0
    comp = jnp.zeros((d, d)).at[0].set(-jnp.stack(coeffs)).at[1:, :-1].set(jnp.eye(d - 1))
    C = compound2(comp)
    return jnp.linalg.det(C - jnp.eye(C.shape[0]))


def _fold_ns(M):
    """Along a curve of folds of cycles, the fold-Neimark-Sacker test: the multipliers
    other than the double ``+1`` of the fold are the roots of ``q(l) = det(l I - M) /
    (l - 1)^2``, and the product of ``nu_i nu_j - 1`` over their pairs is zero where two of
    them have product one: a complex pair on the unit circle (a torus is born beside the
    fold), or a real pair ``nu, 1/nu`` (a neutral saddle cycle, told apart after the
    curve). Off the curve the division leaves a remainder, which is dropped: the test is
    polynomial in ``M`` there too."""
    return _unit_product_pairs(_deflate_unit(char_poly(M), 2))


def fold_tests(sm: Model) -> tuple:
    """Along a curve of folds of cycles: ``fold_flip``, where another multiplier reaches
    ``-1`` (``det(M + I)``; the fold meets a period doubling), for three or more states (in
    the plane the nontrivial multiplier is the fold's ``+1``); and
    ``fold_neimark_sacker``, where two of the other multipliers have product one
    (:func:`_fold_ns`), for four or more. The curve's cusp, where its projection onto the
    parameter plane stops, is its own turning point."""
    n = sm.shooting["n"]
    if n < 3:
        return ()
    out = (_monodromy_level(sm, "fold_flip", lambda M: jnp.linalg.det(M + jnp.eye(n))),)
    if n >= 4:
        out += (_monodromy_level(sm, FOLD_NS, _fold_ns),)
    return out


#: The name of the fold-Neimark-Sacker point along a curve of folds of cycles.
FOLD_NS = "fold_neimark_sacker"


PERIOD_EXPR = "period=max_period"


def _period_level(max_period: float):
    def g(u, p):
        return u[-1] - max_period
    g.__name__ = PERIOD_EXPR
    return Level(PERIOD_EXPR, g, touch=False)


def _cycle_levels(sm: Model, levels, period_doubling, neimark_sacker, max_period=None):
    """The user's levels, then the period-doubling and Neimark-Sacker tests (each by
    default for three or more states: in the plane the one nontrivial multiplier is
    ``exp(int div f dt) > 0``)."""
    n = sm.shooting["n"]
    pd = n >= 3 if period_doubling is None else period_doubling
    ns = n >= 3 if neimark_sacker is None else neimark_sacker
    return (tuple(levels) + ((_pd_level(sm),) if pd else ())
            + ((_ns_level(sm),) if ns and n >= 3 else ())
            + ((_period_level(float(max_period)),) if max_period is not None else ()))


#: The cycle bifurcations :func:`bifurcation_level` gives a test function of.
BIFURCATIONS = ("period_doubling", "neimark_sacker")


def bifurcation_level(sm: Model, kind: str) -> Level:
    """The test function of a cycle bifurcation on the shooting model ``sm``, as a level:
    an event of ``sm``'s branches where it crosses zero, and a condition that
    :func:`jaxpursuit.curves.event_curve` continues in two parameters (the curve of
    period doublings or of Neimark-Sacker points, with the cycle, its period and the free
    parameter as unknowns).

    Arguments:
        sm: a shooting model (:func:`jaxpursuit.cycles.shooting_model`).
        kind: ``"period_doubling"`` (``det(M + I)``) or ``"neimark_sacker"`` (the product
            of ``mu_i mu_j - 1`` over pairs of nontrivial multipliers; ``det M - 1`` for
            three states, and beyond, smooth where multipliers meet, the determinant of
            ``C - I`` with ``C`` the second compound of ``M``), for three or more states.
            Along a curve of period doublings the fold-flip (``fold_flip``) and the 1:2
            resonance (``resonance_1:2``), and along a curve of Neimark-Sacker points the
            strong resonances 1:1 to 1:4 (``resonance_1:k``) and, for four or more states,
            the fold-Neimark-Sacker point (``fold_neimark_sacker``), are reported as its
            events (the level's ``codim2``).

    Returns:
        a :class:`jaxpursuit.Level` named as the events of a family name it
        (``"det(M+I)"``, ``"mu_i mu_j = 1"``). Raises :class:`jaxpursuit.ModelError` for
        another kind, a model that is not a shooting model, or a planar one (whose one
        nontrivial multiplier is positive and has no partner).
    """
    info = getattr(sm, "shooting", None)
    if info is None:
        raise ModelError(f"model {getattr(sm, 'name', sm)!r} is not a shooting model; build "
                         "one with jaxpursuit.cycles.shooting_model(model, param, x_ref)")
    if kind not in BIFURCATIONS:
        raise ModelError(f"kind must be one of {', '.join(BIFURCATIONS)}, got {kind!r} (a "
                         "fold of cycles is the curve event 'fold')")
    if info["n"] < 3:
        raise ModelError(f"a planar cycle has one nontrivial multiplier, exp(int div f dt) > "
                         f"0: no {kind.replace('_', '-')} in {info['n']} states")
    # one level object per model and kind: a curve's augmented model and compiled program
    # are kept for the level they were made for, so a second curve reuses them
    made = sm.__dict__.setdefault("_bifurcation_levels", {})
    if kind not in made:
        lev = _pd_level(sm) if kind == "period_doubling" else _ns_level(sm, smooth=True)
        made[kind] = dataclasses.replace(lev, name=kind)
    return made[kind]
