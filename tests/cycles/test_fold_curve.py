"""A fold of cycles continued in two parameters: the shooting model is a model like any
other, so :func:`jaxpursuit.curves.event_curve` follows the fold of its branch (a fold of
cycles) as a curve. On ``z' = (mu + i w) z + b |z|^2 z - |z|^4 z`` the cycles are
``|z|^2 = (b +- sqrt(b^2 + 4 mu)) / 2``, which meet in a fold at ``mu = -b^2/4``."""

import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit import curves, cycles

pytestmark = pytest.mark.slow


def _f(x, p):
    r2 = x[0] ** 2 + x[1] ** 2
    c = p["mu"] + p["b"] * r2 - r2 * r2
    return jnp.stack([c * x[0] - p["w"] * x[1], p["w"] * x[0] + c * x[1]])


MODEL = jp.Model("hopf_nf5_fold_curve", _f, ("x", "y"),
                 {"mu": jp.Param(0.0), "w": jp.Param(2.0), "b": jp.Param(2.0)})


def test_fold_of_cycles_as_a_curve():
    """The fold of cycles in (mu, b) over b in [1, 3]: mu = -b^2/4 to 1e-12, both halves
    reaching the ends of the range; the period along it is 2 pi / w."""
    b0, w = 2.0, 2.0
    mu0 = -b0 ** 2 / 8  # the inner cycle of the family, below the fold in |mu|
    x0 = np.array([np.sqrt((b0 - np.sqrt(b0 ** 2 + 4 * mu0)) / 2), 0.0])
    # rk8-compact: the curve differentiates the flow twice, where its compile dominates
    sm = cycles.shooting_model(MODEL, "mu", x0, params={"mu": mu0, "w": w, "b": b0},
                               steps=24, method="rk8-compact")
    c = curves.event_curve(sm, "fold", ("mu", "b"), start=mu0, stop=-2.0,
                           at={"b": b0, "w": w}, x0=list(x0) + [2 * np.pi / w],
                           range=(1.0, 3.0), throw=True)
    assert c.status_names == ("reached_end", "reached_end")
    b, mu = c.values["b"], c.values["mu"]
    assert b.min() == pytest.approx(1.0, abs=1e-12) and b.max() == pytest.approx(3.0)
    np.testing.assert_allclose(mu, -b ** 2 / 4, atol=1e-12)
    np.testing.assert_allclose(c.values["period"], 2 * np.pi / w, rtol=1e-10)
