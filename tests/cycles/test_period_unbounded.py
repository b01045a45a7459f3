"""Families whose period grows without bound, and what they end at.

A saddle-node on the cycle, with the period in closed form: on the unit circle of
``r' = r (1 - r^2)``, ``theta' = mu - cos(theta)`` the cycle exists for ``mu > 1`` with
period ``2 pi / sqrt(mu^2 - 1)``; at ``mu = 1`` a saddle-node appears on it and the period
is infinite.

A homoclinic orbit: ``x' = y``, ``y' = x - x^3 + eps y (mu - x^2)``. The cycles born at the
Hopf point ``mu = 1`` of the centre ``(1, 0)`` grow until they touch the saddle at the
origin, whose eigenvalues are ``(eps mu +- sqrt(eps^2 mu^2 + 4)) / 2``. Melnikov's integral
along the unperturbed homoclinic loop ``x = sqrt(2) sech t`` puts the loop at
``mu = 4/5`` to first order in ``eps``; the system is unchanged under ``(t, y, eps) ->
(-t, -y, -eps)``, so the correction is of order ``eps^2``."""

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


def test_period_grows_to_max_period(capsys):
    T = lambda mu: 2 * math.pi / math.sqrt(mu * mu - 1)  # noqa: E731
    g = cycles.CycleGuess("mu", 2.0, np.array([0.0, 1.0]), T(2.0))
    cb = cycles.continue_cycles(MODEL, "mu", g, 0.5, steps=400, max_period=40.0,
                                method="rk8-compact",  # rk8's steps in the smaller program
                                settings=jp.Settings(ds=0.02, ds_max=1.0, max_steps=200))
    assert cb.status == "period_unbounded"
    np.testing.assert_allclose(cb.period, [T(m) for m in cb.param], rtol=1e-8)
    # the end is where the period is 40: mu = sqrt(1 + (2 pi / 40)^2)
    assert cb.period[-1] == pytest.approx(40.0, rel=1e-10)
    assert cb.param[-1] == pytest.approx(math.sqrt(1 + (2 * math.pi / 40) ** 2), rel=1e-9)
    assert np.all(np.diff(cb.period) > 0) and np.all(cb.stable)
    # no equilibrium on the orbit yet: the bottleneck of the saddle-node about to appear
    end = cb.unbounded_end
    assert end["kind"] == "saddle_node" and "equilibrium" not in end
    assert end["slowest_point"] == pytest.approx([1.0, 0.0], abs=1e-2)
    # the slowest speed on the circle is mu - 1, at theta = 0
    assert end["min_speed"] == pytest.approx(cb.param[-1] - 1.0, rel=1e-2)
    from jaxpursuit.cli.cycles import _summary

    _summary(cb, "mu", "family 1")
    assert "at a saddle-node appearing on the cycle" in capsys.readouterr().out
    with pytest.raises(jp.ModelError, match="max_period"):
        cycles.continue_cycles(MODEL, "mu", g, 0.5, max_period=1.0)


def _homoclinic(s, p):
    x, y = s[0], s[1]
    return jnp.stack([y, x - x ** 3 + p["eps"] * y * (p["mu"] - x * x)])


HOMOCLINIC = jp.Model("homoclinic_loop", _homoclinic, ("x", "y"),
                      {"mu": jp.Param(1.2), "eps": jp.Param(0.2)}, guess=(1.0, 0.0))


def test_homoclinic_end(capsys):
    """The cycles from the Hopf point grow into the homoclinic loop of the saddle at the
    origin: the family ends at max_period with the end told as homoclinic, the saddle and
    its eigenvalues in closed form, near Melnikov's mu = 4/5."""
    eps = 0.2
    eq = jp.continuation(HOMOCLINIC, 1.2, 0.5, param="mu", x0=(1.0, 0.0))
    (h,) = eq.events_of("hopf")
    assert h["param"] == pytest.approx(1.0, abs=1e-10)
    g = cycles.from_hopf(HOMOCLINIC, "mu", h)
    cb = cycles.continue_cycles(HOMOCLINIC, "mu", g, 0.5, steps=200, segments=4,
                                max_period=20.0, method="rk8-compact",
                                settings=jp.Settings(ds=0.01, ds_max=0.1, max_steps=400))
    assert cb.status == "period_unbounded"
    assert cb.period[-1] == pytest.approx(20.0, rel=1e-10)
    mu = cb.param[-1]
    assert mu == pytest.approx(0.8, abs=2e-3)
    end = cb.unbounded_end
    assert end["kind"] == "homoclinic" and end["type"] == "saddle"
    np.testing.assert_allclose(end["equilibrium"], [0.0, 0.0], atol=1e-12)
    lam = sorted(z[0] for z in end["eigenvalues"])
    root = math.sqrt((eps * mu) ** 2 + 4)
    assert lam == pytest.approx([(eps * mu - root) / 2, (eps * mu + root) / 2], rel=1e-10)
    assert end["distance"] < 1e-2  # the orbit passes that close to the saddle
    from jaxpursuit.cli.cycles import _summary

    _summary(cb, "mu", "family 1")
    assert "at a homoclinic orbit to the saddle at 0, 0" in capsys.readouterr().out
