"""Cycles that close only modulo an angle's period (rotations), found from a simulated
orbit with their winding and continued, against closed forms and a second method.

- ``theta' = w - cos(theta)``, ``y' = -y + sin(theta)``: for ``w > 1`` the angle turns once
  per period ``T = 2 pi / sqrt(w^2 - 1)``; the multipliers are ``1`` (the circle's
  direction) and ``exp(-T)`` (the Jacobian is triangular).
- ``pronav`` (proportional navigation ``chi' = N gamma'``): along any orbit
  ``eps - (N - 1) (phi + psi)`` is constant (the inertial heading ``chi - N gamma`` is), so
  a cycle on which ``eps`` makes ``n`` turns and ``phi`` none has the period
  ``2 pi n / (N - 1)``; the model is reversible under ``(r, phi, eps) -> (r, -phi,
  pi - eps)``, so its symmetric cycles are neutral (every multiplier on the unit circle).
"""

import math

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import jaxpursuit as jp
from jaxpursuit import cycles

pytestmark = pytest.mark.slow


def _rotation(x, p):
    return jnp.stack([p["w"] - jnp.cos(x[0]), -x[1] + jnp.sin(x[0])])


ROT = jp.Model("rotation", _rotation, ("theta", "y"), {"w": jp.Param(2.0)},
               periodic={"theta": 2 * math.pi}, guess=(0.0, 0.0))


def test_rotation_from_orbit_and_continued():
    """from_orbit finds the rotation (one turn of theta) and its period; the family over
    w in [1.5, 2] has the closed-form period and multipliers to 1e-9, with two shooting
    segments (the turn added to the last segment's match only)."""
    g = cycles.from_orbit(ROT, "w", 2.0, [0.0, 0.0], transient=30.0, span=20.0)
    assert g.winding == {"theta": 1}
    assert -math.pi < g.x[0] <= math.pi  # the start point is wrapped
    assert g.period == pytest.approx(2 * math.pi / math.sqrt(3.0), abs=1e-6)
    cb = cycles.continue_cycles(ROT, "w", g, 1.5, segments=2, method="rk8-compact",
                                settings=jp.Settings(ds=0.05, ds_max=0.1, max_steps=40))
    assert cb.status == "reached_end"
    T = 2 * np.pi / np.sqrt(cb.param ** 2 - 1)
    np.testing.assert_allclose(cb.period, T, rtol=1e-9)
    mu = np.sort(np.abs(cb.multipliers), axis=1)
    np.testing.assert_allclose(mu[:, 0], np.exp(-T), rtol=1e-9)
    assert np.all(cb.trivial_error < 1e-9) and cb.stable.all()
    assert not cb.neutral.any()
    # over one period theta gains one turn
    np.testing.assert_allclose(cb.state_max[:, 0] - cb.state_min[:, 0], 2 * np.pi,
                               atol=0.05)


def test_winding_is_checked():
    """A winding of a state that is not periodic, or of a fraction of a turn, is refused
    before any work."""
    g = cycles.CycleGuess("w", 2.0, np.array([0.0, 0.0]), 3.6, {}, winding={"y": 1})
    with pytest.raises(jp.ModelError, match="not a periodic state"):
        cycles.continue_cycles(ROT, "w", g, 1.5)
    g = cycles.CycleGuess("w", 2.0, np.array([0.0, 0.0]), 3.6, {}, winding={"theta": 0.5})
    with pytest.raises(jp.ModelError, match="whole turns"):
        cycles.continue_cycles(ROT, "w", g, 1.5)


def _pronav(t, x, k, N):
    r, phi, eps = x
    rl = np.cos(phi) - k * np.sin(eps)
    return [np.sin(phi) - k * np.cos(eps), rl / r - 1.0, (N - 1.0) * rl / r]


def test_pronav_slow_pursuer_circles_on_a_neutral_cycle():
    """A pursuer with N = 2 and half the target's speed, started at the pond centre, never
    captures: its orbit is a cycle of period 2 pi (eps turns once), neutral (every
    multiplier on the unit circle, to 1e-8), for every k in [0.5, 0.6]; DOP853 from the
    cycle's point comes back to it after one period (to 1e-9)."""
    g = cycles.from_orbit("pronav", "k", 0.5, {"r": 1.0, "phi": 0.0, "eps": 0.0},
                          params={"N": 2.0}, span=50.0)
    assert g.winding == {"eps": 1}
    cb = cycles.continue_cycles("pronav", "k", g, 0.6, method="rk8-compact",  # smaller program
                                settings=jp.Settings(ds=0.02, ds_max=0.05, max_steps=12))
    assert cb.status == "reached_end" and cb.param[-1] == pytest.approx(0.6, abs=1e-12)
    np.testing.assert_allclose(cb.period, 2 * np.pi, rtol=1e-10)
    np.testing.assert_allclose(np.abs(cb.multipliers), 1.0, atol=1e-8)
    assert cb.neutral.all() and not cb.stable.any()
    for i in (0, len(cb.param) - 1):
        s = solve_ivp(_pronav, (0.0, cb.period[i]), cb.x0[i], args=(cb.param[i], 2.0),
                      method="DOP853", rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(s.y[:, -1] - cb.x0[i], [0.0, 0.0, 2 * np.pi], atol=1e-9)
    assert np.all(cb.state_min[:, 0] > 0.3)  # r stays away from capture
