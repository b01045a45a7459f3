"""A cycle from a simulated orbit, its period doubling, and the switch onto the doubled
cycles: the Roessler system (a = b = 0.2), checked against a second method (an
independent adaptive integration, scipy's DOP853, that settles on the attractor)."""

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import jaxpursuit as jp
from jaxpursuit import cycles

pytestmark = pytest.mark.slow


def _roessler(x, p):
    return jnp.stack([-x[1] - x[2], x[0] + p["a"] * x[1], p["b"] + x[2] * (x[0] - p["c"])])


ROESSLER = jp.Model("roessler_pd", _roessler, ("x", "y", "z"),
                    {"a": jp.Param(0.2), "b": jp.Param(0.2), "c": jp.Param(2.5)},
                    guess=(0.0, 0.0, 0.0))
ST = jp.Settings(ds=0.02, ds_max=0.05, max_steps=128)


def _attractor_return(c, x_sec, T_guess):
    """Where and when the attractor at ``c`` comes back to the section through
    ``x_sec`` (normal to the flow there), by DOP853 from a generic point after a long
    transient."""
    def f(t, y):
        return [-y[1] - y[2], y[0] + 0.2 * y[1], 0.2 + y[2] * (y[0] - c)]

    y = solve_ivp(f, (0, 800), [1.0, 1.0, 0.0], method="DOP853", rtol=1e-12,
                  atol=1e-12).y[:, -1]
    v = np.asarray(f(0, x_sec))
    v /= np.linalg.norm(v)

    def sec(t, z):
        return (np.asarray(z) - x_sec) @ v

    sec.direction = 1.0
    r = solve_ivp(f, (0, 4.5 * T_guess), y, method="DOP853", rtol=1e-12, atol=1e-12,
                  events=sec)
    t_ev, y_ev = r.t_events[0], r.y_events[0]
    near = np.linalg.norm(y_ev - x_sec, axis=1) < 0.1
    return t_ev[near], y_ev[near]


@pytest.fixture(scope="module")
def period_one():
    g = cycles.from_orbit(ROESSLER, "c", 2.5, [1.0, 1.0, 0.0], transient=200.0, span=20.0)
    # rk8-compact: rk8's steps in the smaller program (the doubled family inherits it)
    return g, cycles.continue_cycles(ROESSLER, "c", g, 3.2, settings=ST, steps=300,
                                     method="rk8-compact")


def test_from_orbit_period(period_one):
    """The period of the orbit found from returns to the section is the period of the
    corrected cycle (Newton) to 1e-4: the orbit after the transient is that close to the
    cycle."""
    g, cb = period_one
    assert cb.param[0] == 2.5
    assert g.period == pytest.approx(cb.period[0], abs=1e-4)
    assert np.linalg.norm(g.x - cb.x0[0]) < 1e-4


def test_period_doubling_point(period_one):
    """One period doubling on [2.5, 3.2]; there a multiplier is -1 (to 1e-8) and the
    others are the trivial 1 and a small one."""
    _, cb = period_one
    assert jp.STATUS[int(cb.branch.status)] == "reached_end"
    assert np.all(cb.trivial_error < 1e-8)
    (pd,) = cb.period_doublings
    assert pd["converged"] and 2.82 < pd["param"] < 2.84
    u = np.asarray(list(pd["state"].values()))
    mu = cycles.floquet(cb.model, u, ROESSLER.parameters({"c": pd["param"]}))
    assert np.min(np.abs(mu + 1.0)) < 1e-8
    assert np.min(np.abs(mu - 1.0)) < 1e-8
    # stable before the doubling, unstable after
    assert np.all(cb.stable[cb.param < pd["param"] - 1e-3])
    assert not np.any(cb.stable[cb.param > pd["param"] + 1e-3])


def test_switch_onto_doubled_cycles(period_one):
    """From the period doubling onto the cycles of twice the period: at c = 3.2 the
    doubled cycle is the attractor that an independent integration settles on (same
    return point and return time), and it is stable."""
    _, cb = period_one
    (pd,) = cb.period_doublings
    T_pd = list(pd["state"].values())[-1]
    cb2 = cycles.continue_cycles(ROESSLER, "c", pd, 3.2, settings=ST)
    assert cb2.param[-1] == pytest.approx(3.2, abs=1e-12)
    assert np.all(cb2.trivial_error < 1e-8)
    # born at the doubling with twice its period, on the side c > c_PD
    assert np.all(cb2.param >= pd["param"] - 1e-9)
    assert abs(cb2.period[0] - 2 * T_pd) < 1e-2
    assert np.all(cb2.stable[cb2.param > pd["param"] + 1e-2])
    # no longer the period-one cycle run twice: it is far from it
    assert np.linalg.norm(cb2.x0[-1] - cb.x0[-1]) > 0.1
    t, y = _attractor_return(3.2, cb2.x0[-1], cb2.period[-1])
    assert len(t) >= 3
    np.testing.assert_allclose(np.diff(t), cb2.period[-1], atol=1e-7)
    np.testing.assert_allclose(y, np.broadcast_to(cb2.x0[-1], y.shape), atol=1e-7)
