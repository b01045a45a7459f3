"""A Neimark-Sacker (torus) bifurcation of cycles with closed-form multipliers.

The unit circle of ``z' = (1 - |z|^2) z + i w z`` (``z = x + i y``), times the transverse
linear rotation ``(u, v)' = [[nu, -b], [b, nu]] (u, v)`` at ``u = v = 0``: a cycle of
period ``T = 2 pi / w`` for every ``nu``, with the multipliers ``1``, ``exp(-2 T)``
(radial) and ``exp((nu +- i b) T)``. The complex pair crosses the unit circle at
``nu = 0`` with angle ``b T``.
"""

import math

import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit import cycles

pytestmark = pytest.mark.slow

W, B = 1.0, 0.3


def _f(s, p):
    x, y, u, v = s[0], s[1], s[2], s[3]
    g = 1.0 - x * x - y * y
    return jnp.stack([g * x - W * y, W * x + g * y, p["nu"] * u - B * v, B * u + p["nu"] * v])


MODEL = jp.Model("torus_ns", _f, ("x", "y", "u", "v"), {"nu": jp.Param(-0.2)},
                 guess=(0.0, 0.0, 0.0, 0.0))


def test_neimark_sacker_closed_form():
    T = 2 * math.pi / W
    g = cycles.CycleGuess("nu", -0.2, np.array([1.0, 0.0, 0.0, 0.0]), T)
    cb = cycles.continue_cycles(MODEL, "nu", g, 0.2, steps=200, method="rk8-compact",
                                settings=jp.Settings(ds=0.02, ds_max=0.05, max_steps=64))
    assert cb.param[-1] == pytest.approx(0.2, abs=1e-12)
    np.testing.assert_allclose(cb.period, T, atol=1e-10)
    # the multipliers, by decreasing modulus, against the closed form
    for nu, mu in zip(cb.param, cb.multipliers):
        want = sorted([1.0, math.exp(-2 * T), math.exp(nu * T), math.exp(nu * T)],
                      reverse=True)
        np.testing.assert_allclose(sorted(np.abs(mu), reverse=True), want, atol=1e-8)
    (ns,) = cb.neimark_sackers
    assert ns["converged"] and ns["param"] == pytest.approx(0.0, abs=1e-10)
    assert ns["angle"] == pytest.approx(B * T, abs=1e-8)
    assert np.all(cb.stable[cb.param < -1e-6]) and not np.any(cb.stable[cb.param > 1e-6])
    assert not cb.period_doublings
