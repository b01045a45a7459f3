"""A family whose period grows without bound, with the period in closed form: on the
unit circle of ``r' = r (1 - r^2)``, ``theta' = mu - cos(theta)`` the cycle exists for
``mu > 1`` with period ``2 pi / sqrt(mu^2 - 1)``; at ``mu = 1`` a saddle-node appears on
it and the period is infinite."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit import cycles

pytestmark = pytest.mark.slow


def _f(s, p):
    x, y = s[0], s[1]
    r = jnp.sqrt(x * x + y * y)
    g = 1.0 - r * r
    w = p["mu"] - x / r  # theta' = mu - cos(theta)
    return jnp.stack([g * x - w * y, g * y + w * x])


MODEL = jp.Model("snic", _f, ("x", "y"), {"mu": jp.Param(2.0)}, guess=(0.0, 1.0))


def test_period_grows_to_max_period():
    T = lambda mu: 2 * math.pi / math.sqrt(mu * mu - 1)  # noqa: E731
    g = cycles.CycleGuess("mu", 2.0, np.array([0.0, 1.0]), T(2.0))
    cb = cycles.continue_cycles(MODEL, "mu", g, 0.5, steps=400, max_period=40.0,
                                settings=jp.Settings(ds=0.02, ds_max=1.0, max_steps=200))
    assert cb.status == "period_unbounded"
    np.testing.assert_allclose(cb.period, [T(m) for m in cb.param], rtol=1e-8)
    # the end is where the period is 40: mu = sqrt(1 + (2 pi / 40)^2)
    assert cb.period[-1] == pytest.approx(40.0, rel=1e-10)
    assert cb.param[-1] == pytest.approx(math.sqrt(1 + (2 * math.pi / 40) ** 2), rel=1e-9)
    assert np.all(np.diff(cb.period) > 0) and np.all(cb.stable)
    with pytest.raises(jp.ModelError, match="max_period"):
        cycles.continue_cycles(MODEL, "mu", g, 0.5, max_period=1.0)
