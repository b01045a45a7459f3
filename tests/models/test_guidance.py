"""Deviated pursuit and proportional navigation against docs/reference-values.md."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import jaxpursuit as jp
import jaxpursuit.models.guidance as guidance
from jaxpursuit import simulate as sim


@pytest.mark.parametrize("k, delta", [(0.5, -0.3), (0.9, 0.4), (1.02, -0.2), (0.7, 1.2)])
def test_deviated_equilibria_closed_forms(k, delta):
    """r = -k sin d +- sqrt(1 - k^2 cos^2 d), det J = (r + k sin d)/r, tr J = -k cos d/r."""
    p = guidance.deviated.parameters(k=k, delta=delta)
    for r, phi in guidance.deviated_equilibria(k, delta):
        r, phi = float(r), float(phi)
        if abs(r) < 1e-9:
            continue
        x = jnp.array([r, phi])
        assert np.max(np.abs(np.asarray(guidance.deviated.f(x, p)))) < 1e-14
        J = np.asarray(jax.jacfwd(guidance.deviated.f)(x, p))
        assert np.linalg.det(J) == pytest.approx((r + k * math.sin(delta)) / r, rel=1e-12)
        assert np.trace(J) == pytest.approx(-k * math.cos(delta) / r, rel=1e-12)
    # delta = 0 is the paper's pure pursuit
    q = jp.paper2d.parameters(k=k)
    x = jnp.array([0.6, 0.7])
    np.testing.assert_allclose(np.asarray(guidance.deviated.f(x, guidance.deviated.parameters(
        k=k, delta=0.0))), np.asarray(jp.paper2d.f(x, q)), rtol=1e-15)


@pytest.mark.slow
def test_capture_and_proportional_navigation():
    """Deviated pursuit captures from the pond centre iff k cos(delta) > 1; PN with
    N = 3 intercepts at k = 0.8 (pure pursuit, N = 1, does not)."""
    e = sim.ensemble("pronav", {"r": 1.0, "phi": 0.0, "eps": 0.0},
                     params={"k": np.array([0.8, 0.8]), "N": np.array([3.0, 1.0])}, t1=30.0,
                     r_capture=1e-6, rtol=1e-10, atol=1e-12, solver="dopri8")
    assert e.status_names == ["captured", "finished"]

    def f(t, x):
        r, phi, eps = x
        lam = (math.cos(phi) - 0.8 * math.sin(eps)) / r
        return [math.sin(phi) - 0.8 * math.cos(eps), lam - 1, 2.0 * lam]

    hit = lambda t, x: x[0] - 1e-6  # noqa: E731
    hit.terminal = True
    ref = solve_ivp(f, (0, 30), [1.0, 0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-12,
                    events=hit)
    assert float(e.event_t[0]) == pytest.approx(ref.t_events[0][0], abs=1e-7)
    # with N = 1 the look angle stays 0 and the 2-D model's k < 1 orbit is reached
    assert float(e.x_final[1, 0]) == pytest.approx(math.sqrt(1 - 0.64), abs=1e-6)
    d = sim.ensemble("deviated", {"r": 1.0, "phi": 0.0},
                     params={"k": np.array([1.1, 1.1]), "delta": np.array([-0.3, -0.5])},
                     t1=60.0, r_capture=1e-6, rtol=1e-10, atol=1e-12)
    # k cos(delta) = 1.051 > 1 captures; 0.965 < 1 settles on the equilibrium
    assert d.status_names == ["captured", "finished"]
    (r_p, _), _ = guidance.deviated_equilibria(1.1, -0.5)
    assert float(d.x_final[1, 0]) == pytest.approx(float(r_p), abs=1e-6)


@pytest.mark.slow
def test_deviated_saddle_node_by_continuation():
    b = jp.continuation("deviated", 0.3, 3.0, param="k", params={"delta": -0.3})
    folds = b.events_of("fold")
    assert folds and folds[0]["param"] == pytest.approx(1 / math.cos(0.3), rel=1e-10)
    lev = b.events_of("level")
    assert lev and lev[0]["param"] == pytest.approx(1 / math.cos(0.3), rel=1e-10)
    assert lev[0]["state"]["r"] == pytest.approx(math.tan(0.3), rel=1e-9)


def test_new_models_are_registered(capsys):
    from jaxpursuit.cli import main

    for name in ("aero3d", "turnlimited", "deviated", "pronav"):
        assert jp.get_model(name).name == name
    assert main(["models"]) == 0
    out = capsys.readouterr().out
    for text in ("aero3d", "turnlimited", "set textbook", "constraints (margin >= 0): stall",
                 "pronav", "delta"):
        assert text in out
