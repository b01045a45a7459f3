"""Stiff cycles by shooting with the implicit Kvaerno5 flow.

Oracle: the Hopf normal form ``z' = (mu + i w) z - |z|^2 z`` beside a fast decaying
direction ``u' = -lam u`` (``lam = 1e4``), all three mixed by a fixed rotation ``Q``: the
cycles have radius ``sqrt(mu)``, period ``2 pi / w`` and multipliers ``1``,
``exp(-4 pi mu / w)`` and ``exp(-lam T)`` (zero to double precision). With ``T = pi`` an
explicit step of the flow is stable only below ``|h lam| ~ 5``, i.e. beyond 6000 steps
per period; the implicit flow takes 400.
"""

import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit import cycles

W, LAM = 2.0, 1e4
Q = np.linalg.qr(np.array([[1.0, 0.4, -0.3], [0.2, 1.0, 0.5], [-0.6, 0.1, 1.0]]))[0]


def _f(v, p):
    q = jnp.asarray(Q)
    x, y, u = q.T @ v
    c = p["mu"] - x * x - y * y
    return q @ jnp.stack([c * x - p["w"] * y, p["w"] * x + c * y, -p["lam"] * u])


MODEL = jp.Model("stiff_hopf", _f, ("v1", "v2", "v3"),
                 {"mu": jp.Param(0.0), "w": jp.Param(W), "lam": jp.Param(LAM)},
                 guess=(0.0, 0.0, 0.0))


@pytest.mark.slow
def test_stiff_hopf_cycles_with_the_implicit_flow():
    params = {"w": W, "lam": LAM}
    g = cycles.from_hopf(MODEL, "mu", (0.0, (0.0, 0.0, 0.0)), params=params, step=0.05)
    cb = cycles.continue_cycles(MODEL, "mu", g, 0.3, steps=400, method="kvaerno5",
                                period_doubling=False, neimark_sacker=False)
    assert cb.branch.message.startswith("reached_end") and len(cb.param) >= 5
    mu = cb.param
    np.testing.assert_allclose(np.linalg.norm(cb.x0, axis=1), np.sqrt(mu), atol=1e-8)
    np.testing.assert_allclose(cb.period, 2 * np.pi / W, atol=1e-8)
    mult = np.sort(np.abs(cb.multipliers), axis=1)  # (exp(-lam T), exp(-4 pi mu / w), 1)
    np.testing.assert_allclose(mult[:, 1], np.exp(-4 * np.pi * mu / W), atol=1e-8)
    assert np.all(mult[:, 0] < 1e-10) and np.all(cb.trivial_error < 1e-8)
    assert cb.stable.all()
    # the explicit flow with the same steps is unstable there: the family cannot start
    # (rk8-compact: the same steps as rk8, in the smaller program)
    rk8 = cycles.continue_cycles(MODEL, "mu", g, 0.3, steps=400, method="rk8-compact",
                                 period_doubling=False, neimark_sacker=False)
    assert rk8.branch.message.startswith("nonfinite") and len(rk8.param) == 0


@pytest.mark.slow
def test_first_cycle_from_a_stiff_orbit():
    """From a point off the cycle, the implicit flow settles on the orbit of radius
    sqrt(mu) (the radial offset decays like exp(-2 mu t): 2e-9 after the transient of 40)
    and finds the period 2 pi / w by its first return; the explicit flow with the same
    steps (h lam = 500) escapes and is refused with that reason."""
    params, mu = {"w": W, "lam": LAM}, 0.25
    x = Q @ np.array([0.2, 0.1, 0.3])
    g = cycles.from_orbit(MODEL, "mu", mu, x, params=params, transient=40.0, span=5.0,
                          steps_per_unit=20, method="kvaerno5")
    assert g.period == pytest.approx(2 * np.pi / W, abs=1e-6)
    assert np.linalg.norm(g.x) == pytest.approx(np.sqrt(mu), abs=1e-6)
    with pytest.raises(jp.ModelError, match="not finite"):
        cycles.from_orbit(MODEL, "mu", mu, x, params=params, transient=40.0, span=5.0,
                          steps_per_unit=20)
