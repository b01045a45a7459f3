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
- a turning pair ``(u, v)' = [[nu, -b], [b, nu]] (u, v)`` with ``nu = a - w^2``:
  multipliers ``exp((nu +- i b) T)``, a Neimark-Sacker point where ``nu = 0``, on the curve
  ``a = w^2``.

Cubic terms ``-(u^2 + v^2) (u, v)`` make both bifurcations nondegenerate; they do not
change the linearization at ``u = v = 0``, where the cycle lies.
"""

import math

import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit import curves, cycles

B = 0.3  # the turning rate of the Neimark-Sacker pair
W0 = 1.5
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


def _turning(s, p):
    x, y, u, v = s[0], s[1], s[2], s[3]
    w = p["w"]
    g = 1.0 - x * x - y * y
    nu = p["a"] - w * w
    q = u * u + v * v
    return jnp.stack([g * x - w * y, w * x + g * y, nu * u - B * v - q * u,
                      B * u + nu * v - q * v])


PARAMS = {"a": jp.Param(0.5), "w": jp.Param(W0)}
MOEBIUS = jp.Model("moebius_pd_curve", _moebius, ("x", "y", "u", "v"), PARAMS,
                   guess=(0.0, 0.0, 0.0, 0.0))
TURNING = jp.Model("turning_ns_curve", _turning, ("x", "y", "u", "v"), PARAMS,
                   guess=(0.0, 0.0, 0.0, 0.0))


def _shooting(model, a0):
    # rk8-compact: a curve differentiates the flow twice, where its compile dominates
    return cycles.shooting_model(model, "a", X0, params={"a": a0, "w": W0}, steps=32,
                                 method="rk8-compact")


def _curve(sm, kind, a0, a1):
    return curves.event_curve(sm, cycles.bifurcation_level(sm, kind), ("a", "w"), start=a0,
                              stop=a1, at={"a": a0, "w": W0},
                              x0=[*X0, 2 * math.pi / W0], range=(1.0, 2.0), throw=True)


def _multipliers(sm, c, i):
    u = jnp.asarray([c.values[s][i] for s in sm.states])
    q = sm.parameters({"a": c.values["a"][i], "w": c.values["w"][i]})
    return np.asarray(cycles.floquet(sm, u, q))


@pytest.mark.slow
def test_period_doubling_curve():
    """The period doublings of the Moebius pair over w in [1, 2]: a = 1/w to 1e-11, the
    period 2 pi / w to 1e-9, and a multiplier at -1 beside 1, exp(-4 pi / w) and
    -exp(-2 pi / w) along the curve."""
    sm = _shooting(MOEBIUS, 0.3)
    c = _curve(sm, "period_doubling", 0.3, 1.0)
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
def test_neimark_sacker_curve():
    """The Neimark-Sacker points of the turning pair over w in [1, 2]: a = w^2 to 1e-11,
    the period 2 pi / w to 1e-9, and the pair exp(+- i b T) on the unit circle."""
    sm = _shooting(TURNING, 2.0)
    c = _curve(sm, "neimark_sacker", 2.0, 2.5)
    assert c.status_names == ("reached_end", "reached_end")
    w, a = c.values["w"], c.values["a"]
    assert w.min() == pytest.approx(1.0, abs=1e-12) and w.max() == pytest.approx(2.0)
    np.testing.assert_allclose(a, w ** 2, atol=1e-11)
    np.testing.assert_allclose(c.values["period"], 2 * np.pi / w, rtol=1e-9)
    for i in (0, len(w) // 2, len(w) - 1):
        T = 2 * np.pi / w[i]
        mu = _multipliers(sm, c, i)
        pair = mu[np.abs(mu.imag) > 1e-3]
        np.testing.assert_allclose(np.sort(np.angle(pair)), [-B * T, B * T], atol=1e-8)
        np.testing.assert_allclose(np.abs(pair), 1.0, atol=1e-8)


def test_bifurcation_level_refusals():
    """A bifurcation level is refused, before any work, for an unknown kind, a model that is
    not a shooting model and a planar cycle; its name is the one a family's events carry."""
    sm = cycles.shooting_model(MOEBIUS, "a", X0, params={"a": 0.5, "w": W0}, steps=8)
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
