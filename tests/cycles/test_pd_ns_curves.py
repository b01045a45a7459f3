"""Period doublings and Neimark-Sacker points of cycles continued in two parameters: the
test function of :func:`jaxpursuit.cycles.bifurcation_level` is a level of the shooting
model, and :func:`jaxpursuit.curves.event_curve` follows its zero.

Two models with closed-form multipliers:

- ``quintic_flip.py``: the cycles of a quintic Hopf normal form beside a half-twisted
  (Moebius) pair, which double on the line ``b = 55/32 - mu/2``; that line meets the fold
  of cycles ``mu = -b^2/4`` at the fold-flip ``(mu, b) = (-25/16, 5/2)``;
- the unit circle ``z' = (1 - |z|^2) z + i w z`` (period ``2 pi / w``, radial multiplier
  ``exp(-4 pi / w)``) beside a half-twisted pair that turns into a real one: in the frame
  turning at half the orbit's rate, ``(u, v)' = A (u, v)`` with ``A = [[nu, 1], [c, nu]]``,
  ``nu = a - w^2``, ``c = k (w - 3/2)``. The multipliers ``-exp((nu +- sqrt(c)) T)`` are a
  complex pair on the unit circle where ``nu = 0`` and ``c < 0``: a Neimark-Sacker point
  on the curve ``a = w^2``, at the angle ``pi - sqrt(-c) T``. It reaches the strong
  resonances 1:4 and 1:3 where ``sqrt(-c) T`` is ``pi/2`` and ``pi/3`` (the roots of
  ``w^2 + 2.88 w - 4.32`` and ``w^2 + 6.48 w - 9.72`` for ``k = 0.18``), and 1:2 at
  ``w = 3/2``, where the pair meets at ``-1`` (a Jordan block) and turns into the real pair
  ``-exp(+- sqrt(c) T)`` of a neutral saddle cycle.

Cubic terms ``-(u^2 + v^2) (u, v)`` make both bifurcations nondegenerate; they do not
change the linearization at ``u = v = 0``, where the cycle lies.
"""

import math

import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit import curves, cycles
from tests.cycles.quintic_flip import MODEL as QUINTIC
from tests.cycles.quintic_torus import BETA
from tests.cycles.quintic_torus import MODEL as QTORUS

X0 = np.array([1.0, 0.0, 0.0, 0.0])


K, W_R2 = 0.18, 1.5  # the pair's c = K (w - W_R2)


def _twisted(s, p):
    x, y, u, v = s[0], s[1], s[2], s[3]
    w = p["w"]
    g = 1.0 - x * x - y * y
    nu = p["a"] - w * w
    c = K * (w - W_R2)
    # A = nu I + (1 + c)/2 [[0, 1], [1, 0]] - (1 - c)/2 J, turned by half the orbit's angle
    # (the symmetric part becomes [[-y, x], [x, y]] on the unit circle)
    h, e = (1.0 - c) / 2, (1.0 + c) / 2
    q = u * u + v * v
    du = -w / 2 * v + nu * u + h * v + e * (-y * u + x * v) - q * u
    dv = w / 2 * u + nu * v - h * u + e * (x * u + y * v) - q * v
    return jnp.stack([g * x - w * y, w * x + g * y, du, dv])


PARAMS = {"a": jp.Param(0.5), "w": jp.Param(1.5)}
TWISTED = jp.Model("twisted_ns_curve", _twisted, ("x", "y", "u", "v"), PARAMS,
                   guess=(0.0, 0.0, 0.0, 0.0))


def _shooting(model, a0, w0):
    # rk8-compact: a curve differentiates the flow twice, where its compile dominates
    return cycles.shooting_model(model, "a", X0, params={"a": a0, "w": w0}, steps=32,
                                 method="rk8-compact")


def _curve(sm, kind, a0, a1, w0):
    """The curve of ``kind`` in (a, w) over w in [1, 2], from the event located on the
    family in ``a`` from ``a0`` to ``a1`` at ``w = w0``."""
    return curves.event_curve(sm, cycles.bifurcation_level(sm, kind), ("a", "w"), start=a0,
                              stop=a1, at={"a": a0, "w": w0},
                              x0=[*X0, 2 * math.pi / w0], range=(1.0, 2.0), throw=True)


def _multipliers(sm, c, i, names=("a", "w"), fixed=None):
    """The multipliers at the curve's ``i``-th point (its parameters ``names``)."""
    u = jnp.asarray([c.values[s][i] for s in sm.states])
    q = sm.parameters({**(fixed or {}), **{k: c.values[k][i] for k in names}})
    return np.asarray(cycles.floquet(sm, u, q))


def _outer_family(model, mu0, b0, stop, **kw):
    """The family in b at mu = mu0 (w = 2, period pi) of a quintic model's outer cycle
    |z|^2 = (b + sqrt(b^2 + 4 mu)) / 2, from b0 to stop; and its first point."""
    rho0 = (b0 + math.sqrt(b0 * b0 + 4 * mu0)) / 2
    x0 = np.array([math.sqrt(rho0), 0.0, 0.0, 0.0])
    g = cycles.CycleGuess("b", b0, x0, math.pi, {"mu": mu0, "w": 2.0})
    return cycles.continue_cycles(model, "b", g, stop, steps=32, method="rk8-compact",
                                  **kw), x0


@pytest.mark.slow
def test_period_doubling_curve_from_a_family_and_its_fold_flip():
    """The family in b at mu = -6/5 doubles at b = 55/32 + 3/5; that period doubling
    continued over mu in [-1.7, -0.5] (cycles.event_curve, on the family's shooting
    problem) is the line b = 55/32 - mu/2 to 1e-11, on the outer cycles and, past the fold
    of cycles where it turns back in mu, on the inner ones. The fold-flip is at
    (mu, b) = (-25/16, 5/2) to 1e-9; the period is pi to 1e-9 and the multipliers 1,
    exp(2 rho (b - 2 rho) T), -exp(-T) and -1 to 1e-8 along the curve."""
    b0, mu0 = 2.2, -1.2
    cb, x0 = _outer_family(QUINTIC, mu0, b0, 2.8, neimark_sacker=False)
    (pd,) = cb.period_doublings
    assert pd["converged"] and pd["param"] == pytest.approx(55 / 32 + 0.6, abs=1e-10)
    c = cycles.event_curve(cb, pd, "mu", (-1.7, -0.5), throw=True)
    assert c.status_names == ("reached_end", "reached_end") and c.event == "period_doubling"
    mu, b = c.values["mu"], c.values["b"]
    # the curve turns back at the fold of cycles (its points do not fall on it exactly)
    assert -25 / 16 - 1e-12 < mu.min() < -25 / 16 + 1e-2 and mu.max() == pytest.approx(-0.5)
    np.testing.assert_allclose(b, 55 / 32 - mu / 2, atol=1e-11)
    np.testing.assert_allclose(c.values["period"], np.pi, rtol=1e-9)
    rho = c.values["x"] ** 2 + c.values["y"] ** 2
    disc = np.sqrt(np.maximum(b * b + 4 * mu, 0.0))
    root = np.where(rho > b / 2, (b + disc) / 2, (b - disc) / 2)
    np.testing.assert_allclose(rho, root, atol=1e-9)
    assert np.any(rho > b / 2 + 0.1) and np.any(rho < b / 2 - 0.1)   # both sides of the fold
    (ff,) = [e for e in c.events if e["kind"] == "fold_flip"]
    assert not [e for e in c.events if e["kind"] == "resonance_1:2"]  # the flip is simple
    assert ff["converged"] and ff["mu"] == pytest.approx(-25 / 16, abs=1e-9)
    assert ff["b"] == pytest.approx(2.5, abs=1e-9)
    # the curve ran on the family's own shooting model, with one level object per kind:
    # a second curve of the model reuses its compiled program instead of tracing anew
    setup = pd["cycle"]
    assert cycles.cached_shooting_model(QUINTIC, "b", setup["x_ref"], setup["v_ref"], 32, 1,
                                        "rk8-compact") is cb.model
    assert (cycles.bifurcation_level(cb.model, "period_doubling")
            is cycles.bifurcation_level(cb.model, "period_doubling"))
    # the family's section: through x0, normal to the flow there
    sm = cycles.shooting_model(QUINTIC, "b", x0, params={"mu": mu0, "w": 2.0, "b": b0},
                               steps=32, method="rk8-compact")
    T = math.pi
    for i in (0, len(mu) // 3, len(mu) - 1):
        want = sorted([1.0, math.exp(2 * rho[i] * (b[i] - 2 * rho[i]) * T), -math.exp(-T),
                       -1.0])
        mult = _multipliers(sm, c, i, ("b", "mu"), {"w": 2.0})
        np.testing.assert_allclose(np.sort(mult.real), want, atol=1e-8)


@pytest.mark.slow
def test_neimark_sacker_curve_from_a_family_through_its_fold_neimark_sacker_point():
    """Beside the turning pair of quintic_torus.py, the family in b at mu = -3/5 loses
    stability to a torus at b = 3/2 - mu/2 = 9/5; that Neimark-Sacker point continued over
    mu in [-1.2, -0.3] is the line b = 3/2 - mu/2 to 1e-11, on the outer cycles and, past
    the fold of cycles mu = -b^2/4 where it turns back in mu, on the inner ones. There,
    at (mu, b) = (-1, 2), the radial multiplier reaches 1: the fold-Neimark-Sacker point,
    found from this side to 1e-9, with the pair's angle beta T = 0.8 pi to 1e-8 (the point
    the fold curve finds from its side), beside the curve's turning point and a branch
    point, where the fold curve crosses it."""
    mu0 = -0.6
    cb, _ = _outer_family(QTORUS, mu0, 2.0, 1.6, period_doubling=False)
    (ns,) = cb.neimark_sackers
    assert ns["converged"] and ns["param"] == pytest.approx(1.5 - mu0 / 2, abs=1e-10)
    c = cycles.event_curve(cb, ns, "mu", (-1.2, -0.3), throw=True)
    assert c.status_names == ("reached_end", "reached_end") and c.event == "neimark_sacker"
    mu, b = c.values["mu"], c.values["b"]
    assert -1 - 1e-12 < mu.min() < -1 + 1e-2 and mu.max() == pytest.approx(-0.3)
    np.testing.assert_allclose(b, 1.5 - mu / 2, atol=1e-11)
    np.testing.assert_allclose(c.values["period"], np.pi, rtol=1e-9)
    rho = c.values["x"] ** 2 + c.values["y"] ** 2
    assert np.any(rho > b / 2 + 0.1) and np.any(rho < b / 2 - 0.1)   # both sides of the fold
    # there the curve turns back in mu, and the fold curve, on which the condition
    # det(C - I) vanishes too, crosses it: a branch point of the curve's defining system
    kinds = sorted(e["kind"] for e in c.events)
    assert kinds == ["branch_point", "fold_neimark_sacker", "turning_point"], c.summary()
    for e in c.events:
        assert e["converged"] and e["mu"] == pytest.approx(-1.0, abs=1e-9)
        assert e["b"] == pytest.approx(2.0, abs=1e-9)
    (fns,) = [e for e in c.events if e["kind"] == "fold_neimark_sacker"]
    assert fns["angle"] == pytest.approx(BETA * math.pi, abs=1e-8)


@pytest.mark.slow
def test_neimark_sacker_curve_and_its_strong_resonances():
    """The Neimark-Sacker points of the twisted pair over w in [1, 2]: a = w^2 to 1e-11, the
    period 2 pi / w to 1e-9; the strong resonances 1:4, 1:3 and 1:2 at their closed-form
    w to 1e-9; the pair -exp(+- sqrt(c) T) to 1e-8 (on the unit circle before 1:2, a real
    pair with product 1 after it)."""
    sm = _shooting(TWISTED, 1.3, 1.25)
    c = _curve(sm, "neimark_sacker", 1.3, 2.0, 1.25)
    assert c.status_names == ("reached_end", "reached_end") and c.event == "neimark_sacker"
    w, a = c.values["w"], c.values["a"]
    assert w.min() == pytest.approx(1.0, abs=1e-12) and w.max() == pytest.approx(2.0)
    np.testing.assert_allclose(a, w ** 2, atol=1e-11)
    np.testing.assert_allclose(c.values["period"], 2 * np.pi / w, rtol=1e-9)
    want = {"resonance_1:4": (-2.88 + math.sqrt(2.88 ** 2 + 4 * 4.32)) / 2,
            "resonance_1:3": (-6.48 + math.sqrt(6.48 ** 2 + 4 * 9.72)) / 2,
            "resonance_1:2": W_R2}
    assert sorted(e["kind"] for e in c.events) == sorted(want)
    for e in c.events:
        assert e["converged"] and e["w"] == pytest.approx(want[e["kind"]], abs=1e-9)
        assert e["a"] == pytest.approx(e["w"] ** 2, abs=1e-9)
    for i in (int(np.argmin(np.abs(w - x))) for x in (1.0, 1.2, 1.4, 1.7, 2.0)):
        T = 2 * np.pi / w[i]
        mu = _multipliers(sm, c, i)
        pair = mu[np.argsort(np.abs(mu - 1.0))[1:]]                 # without the trivial 1
        pair = pair[np.abs(pair - math.exp(-2 * T)) > 1e-6]          # and the radial one
        root = np.sqrt(complex(K * (w[i] - W_R2))) * T
        np.testing.assert_allclose(np.sort_complex(pair),
                                   np.sort_complex(-np.exp([root, -root])), atol=1e-8)


@pytest.mark.slow
def test_period_doubling_curve_through_the_one_to_two_resonance():
    """Where c > 0 the twisted pair is real, -exp((nu +- sqrt(c)) T), and it doubles where
    nu = -sqrt(c) or nu = +sqrt(c): the curve of period doublings a = w^2 -+ sqrt(c) over
    w in [1.5, 2], one curve that turns back in w at c = 0, (w, a) = (3/2, 9/4). There
    the second multiplier of the pair reaches -1 too: the 1:2 resonance, where this curve
    meets the curve of Neimark-Sacker points a = w^2 (w < 3/2). Continued from the family
    in a at w = 7/4: both halves ((a - w^2)^2 = c) to 1e-11, the resonance at the closed
    form to 1e-9 (also the curve's turning point in w), the multipliers -1 and
    -exp(-+2 sqrt(c) T) to 1e-8."""
    sm = _shooting(TWISTED, 2.6, 1.75)
    c = _curve(sm, "period_doubling", 2.6, 3.0, 1.75)
    assert c.status_names == ("reached_end", "reached_end")
    w, a = c.values["w"], c.values["a"]
    root = np.sqrt(np.maximum(K * (w - W_R2), 0.0))
    assert w.min() == pytest.approx(W_R2, abs=1e-6) and w.max() == pytest.approx(2.0)
    # (a - w^2)^2 = c: the square root itself is ill-conditioned at the turning point
    np.testing.assert_allclose((a - w ** 2) ** 2, K * (w - W_R2), atol=1e-11)
    assert np.any(a - w ** 2 < -0.2) and np.any(a - w ** 2 > 0.2)   # both halves
    (r2,) = [e for e in c.events if e["kind"] == "resonance_1:2"]
    assert r2["converged"] and r2["w"] == pytest.approx(W_R2, abs=1e-9)
    assert r2["a"] == pytest.approx(W_R2 ** 2, abs=1e-9)
    assert {e["kind"] for e in c.events} == {"resonance_1:2", "turning_point"}
    for i in (0, int(np.argmin(w)) // 2, len(w) - 1):
        T = 2 * np.pi / w[i]
        mu = _multipliers(sm, c, i)
        pair = np.sort(mu.real[np.abs(mu.real - math.exp(-2 * T)) > 1e-6])[:-1]  # no 1
        other = -math.exp(2 * np.sign(a[i] - w[i] ** 2) * root[i] * T)
        np.testing.assert_allclose(pair, np.sort([-1.0, other]), atol=1e-8)


def test_bifurcation_level_refusals():
    """A bifurcation level is refused, before any work, for an unknown kind, a model that is
    not a shooting model and a planar cycle; its name is the one a family's events carry."""
    sm = cycles.shooting_model(QUINTIC, "b", X0, steps=8)
    lev = cycles.bifurcation_level(sm, "period_doubling")
    assert (lev.expr, lev.name) == ("det(M+I)", "period_doubling")
    with pytest.raises(jp.ModelError, match="must be one of period_doubling, neimark_sacker"):
        cycles.bifurcation_level(sm, "fold")
    with pytest.raises(jp.ModelError, match="not a shooting model"):
        cycles.bifurcation_level(QUINTIC, "period_doubling")
    planar = jp.Model("planar_hopf_level", lambda s, p: jnp.stack(
        [s[0] - s[1] - s[0] ** 3, s[0] + s[1] - s[1] ** 3]), ("x", "y"), {"m": jp.Param(0.0)})
    psm = cycles.shooting_model(planar, "m", np.array([1.0, 0.0]), steps=8)
    with pytest.raises(jp.ModelError, match="no neimark-sacker in 2 states"):
        cycles.bifurcation_level(psm, "neimark_sacker")
    with pytest.raises(curves.CurveError, match="or a Level, got 3"):
        curves.parse_event(sm, 3)
