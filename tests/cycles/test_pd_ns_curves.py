"""Period doublings and Neimark-Sacker points of cycles continued in two parameters: the
test function of :func:`jaxpursuit.cycles.bifurcation_level` is a level of the shooting
model, and :func:`jaxpursuit.curves.event_curve` follows its zero.

Both models are the unit circle ``z' = (1 - |z|^2) z + i w z`` (period ``2 pi / w``,
radial multiplier ``exp(-4 pi / w)``) with a transverse pair ``(u, v)`` whose multipliers
are known in closed form:

- a half-twisted (Moebius) pair: ``(u, v)`` turns at half the orbit's rate, and in that
  turning frame decays at rates ``alpha = a w - 1`` and ``-1``
  (``(u, v)' = (w/2) J (u, v) + (alpha - 1)/2 (u, v) + (alpha + 1)/2 R(x, y) (u, v)``,
  ``R(x, y) = [[x, y], [y, -x]]`` the reflection through the line at half the orbit's
  angle). After one period the frame has turned by ``pi``, so the multipliers are
  ``-exp(alpha T)`` and ``-exp(-T)``: a period doubling where ``alpha = 0``, on the curve
  ``a = 1 / w``;
- a half-twisted pair that turns into a real one: in the frame turning at half the orbit's
  rate, ``(u, v)' = A (u, v)`` with ``A = [[nu, 1], [c, nu]]``, ``nu = a - w^2``,
  ``c = k (w - 3/2)``. The multipliers ``-exp((nu +- sqrt(c)) T)`` are a complex pair on
  the unit circle where ``nu = 0`` and ``c < 0``: a Neimark-Sacker point on the curve
  ``a = w^2``, at the angle ``pi - sqrt(-c) T``. It reaches the strong resonances 1:4 and
  1:3 where ``sqrt(-c) T`` is ``pi/2`` and ``pi/3`` (the roots of ``w^2 + 2.88 w - 4.32``
  and ``w^2 + 6.48 w - 9.72`` for ``k = 0.18``), and 1:2 at ``w = 3/2``, where the pair
  meets at ``-1`` (a Jordan block) and turns into the real pair ``-exp(+- sqrt(c) T)``
  of a neutral saddle cycle.

Cubic terms ``-(u^2 + v^2) (u, v)`` make both bifurcations nondegenerate; they do not
change the linearization at ``u = v = 0``, where the cycle lies.
"""

import math

import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit import curves, cycles

X0 = np.array([1.0, 0.0, 0.0, 0.0])


def _moebius(s, p):
    x, y, u, v = s[0], s[1], s[2], s[3]
    w = p["w"]
    g = 1.0 - x * x - y * y
    alpha = p["a"] * w - 1.0
    c, d = (alpha - 1.0) / 2, (alpha + 1.0) / 2
    q = u * u + v * v
    du = -w / 2 * v + c * u + d * (x * u + y * v) - q * u
    dv = w / 2 * u + c * v + d * (y * u - x * v) - q * v
    return jnp.stack([g * x - w * y, w * x + g * y, du, dv])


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
MOEBIUS = jp.Model("moebius_pd_curve", _moebius, ("x", "y", "u", "v"), PARAMS,
                   guess=(0.0, 0.0, 0.0, 0.0))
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


def _multipliers(sm, c, i):
    u = jnp.asarray([c.values[s][i] for s in sm.states])
    q = sm.parameters({"a": c.values["a"][i], "w": c.values["w"][i]})
    return np.asarray(cycles.floquet(sm, u, q))


@pytest.mark.slow
def test_period_doubling_curve_from_a_family():
    """The family in a at w = 3/2 doubles at a = 1/w = 2/3; that period doubling
    continued over w in [1, 2] (cycles.event_curve, on the family's shooting problem) is
    a = 1/w to 1e-11, with the period 2 pi / w to 1e-9 and a multiplier at -1 beside 1,
    exp(-4 pi / w) and -exp(-2 pi / w) along the curve."""
    g = cycles.CycleGuess("a", 0.3, X0, 2 * math.pi / 1.5, {"w": 1.5})
    cb = cycles.continue_cycles(MOEBIUS, "a", g, 1.0, steps=32, method="rk8-compact",
                                neimark_sacker=False)
    (pd,) = cb.period_doublings
    assert pd["converged"] and pd["param"] == pytest.approx(2 / 3, abs=1e-10)
    c = cycles.event_curve(cb, pd, "w", (1.0, 2.0), throw=True)
    sm = _shooting(MOEBIUS, 0.3, 1.5)  # the family's section: through X0, normal to the flow
    assert c.status_names == ("reached_end", "reached_end")
    w, a = c.values["w"], c.values["a"]
    assert w.min() == pytest.approx(1.0, abs=1e-12) and w.max() == pytest.approx(2.0)
    np.testing.assert_allclose(a, 1 / w, atol=1e-11)
    np.testing.assert_allclose(c.values["period"], 2 * np.pi / w, rtol=1e-9)
    np.testing.assert_allclose(np.abs(c.values["u"]) + np.abs(c.values["v"]), 0, atol=1e-12)
    for i in (0, len(w) // 2, len(w) - 1):
        T = 2 * np.pi / w[i]
        mu = np.sort(_multipliers(sm, c, i).real)
        np.testing.assert_allclose(mu, sorted([-1.0, -math.exp(-T), math.exp(-2 * T), 1.0]),
                                   atol=1e-8)


@pytest.mark.slow
def test_neimark_sacker_curve_and_its_strong_resonances():
    """The Neimark-Sacker points of the twisted pair over w in [1, 2]: a = w^2 to 1e-11, the
    period 2 pi / w to 1e-9; the strong resonances 1:4, 1:3 and 1:2 at their closed-form
    w to 1e-9; the pair -exp(+- sqrt(c) T) to 1e-8 (on the unit circle before 1:2, a real
    pair with product 1 after it)."""
    sm = _shooting(TWISTED, 1.3, 1.25)
    c = _curve(sm, "neimark_sacker", 1.3, 2.0, 1.25)
    assert c.status_names == ("reached_end", "reached_end")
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


def test_bifurcation_level_refusals():
    """A bifurcation level is refused, before any work, for an unknown kind, a model that is
    not a shooting model and a planar cycle; its name is the one a family's events carry."""
    sm = cycles.shooting_model(MOEBIUS, "a", X0, params={"a": 0.5, "w": 1.5}, steps=8)
    assert cycles.bifurcation_level(sm, "period_doubling").expr == "det(M+I)"
    with pytest.raises(jp.ModelError, match="must be one of period_doubling, neimark_sacker"):
        cycles.bifurcation_level(sm, "fold")
    with pytest.raises(jp.ModelError, match="not a shooting model"):
        cycles.bifurcation_level(MOEBIUS, "period_doubling")
    planar = jp.Model("planar_hopf_level", lambda s, p: jnp.stack(
        [s[0] - s[1] - s[0] ** 3, s[0] + s[1] - s[1] ** 3]), ("x", "y"), {"m": jp.Param(0.0)})
    psm = cycles.shooting_model(planar, "m", np.array([1.0, 0.0]), steps=8)
    with pytest.raises(jp.ModelError, match="no neimark-sacker in 2 states"):
        cycles.bifurcation_level(psm, "neimark_sacker")
    with pytest.raises(curves.CurveError, match="or a Level, got 3"):
        curves.parse_event(sm, 3)
