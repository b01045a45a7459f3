"""Pure pursuit with a turn-rate-limited heading: the look angle as a state.

The pursuer's heading ``chi`` no longer equals the line-of-sight angle ``gamma``: the look
angle ``eps = chi - gamma`` is a state, and the pursuer turns at a rate it can fly,
``u_hat = chi_dot / omega``, saturated smoothly at the turn rate its wing and structure
allow at the current speed. In the paper's rotating frame (docs/reference-values.md):

- ``r' = sin(phi) - k cos(eps)``, ``phi' = lam - 1``, ``eps' = u_hat - lam``, with the
  line-of-sight rate ``lam = gamma_dot / omega = (cos(phi) - k sin(eps)) / r``;
- ``k' = (eta tau T_hat - D/W) / G`` with ``n = sqrt(1 + (G k u_hat)^2)`` (:mod:`.aero`);
- turn law ``u_hat = W tanh((ff lam - kappa sin(eps)) / W)``: ``ff = 1`` the line-of-sight
  rate feed-forward law (default), ``ff = 0`` feedback only; ``kappa = Kg / omega``;
- turn-rate limit ``W(k) = sqrt(n_lim^2 - 1) / (G k)``, ``n_lim`` a smooth minimum of
  ``n_max`` and ``k^2 P C_Lmax`` (structure and stall).

With ``W -> inf`` (``CLmax = n_max = UNLIMITED``) and ``eps(0) = 0`` it is the pure pursuit
of :mod:`.aero` (and with the ``paper`` set the paper's Eq. 13). Its steady states are
deviated-pursuit equilibria with ``sin(eps*) = (ff - W artanh(1/W)) / kappa``: the pursuer
trails the target, at ``r = 2 |sin(eps*)|`` when ``k = 1``, and captures only beyond the
saddle-node ``k cos(eps*) = 1`` -- engagement is capture within a radius (ensembles:
``r_capture``; sweeps: ``engage="level:k*cos(eps)=1"``, the default), not an ``r = 0``
equilibrium.
"""

from __future__ import annotations

import math

import jax.numpy as jnp

from ._base import Model, Param, positive
from .aero import (
    _ETA,
    AIRCRAFT,
    PARAMETER_SETS,
    _first_root,
    aero_constants,
    groups,
    lift_coefficient,
    load_factor,
    speed_rate,
)

__all__ = ["turnlimited", "turn_rate_limit", "turn_command", "steady_look_angle"]

_TURN = {
    "Kg": positive(1.0, "1/s", "look-angle feedback gain (kappa = Kg/omega)"),
    "ff": Param(1.0, "-", "turn law: 1 line-of-sight-rate feed-forward, 0 feedback only",
                lower=0.0, upper=1.0),
    "q_min": Param(20.0, "-", "sharpness of the smooth minimum of n_max and k^2 P CLmax",
                   lower=1.0),
    "eps_h": positive(1e-6, "-", "smoothing of the positive part of n_lim^2 - 1"),
}


def turn_rate_limit(k, p):
    """``W(k) = sqrt(n_lim^2 - 1) / (G |k|)``: the largest turn rate over ``omega`` at
    speed ratio ``k``, with ``n_lim = (n_max^-q + (k^2 P C_Lmax)^-q)^(-1/q)`` (a smooth
    minimum, below the true one by at most ``2^(-1/q)``) and a smooth positive part of
    ``n_lim^2 - 1`` (no turn at all below 1 g of available lift).

    Arguments:
        k: speed ratio ``V / (a omega)`` (array; ``|k|`` is smoothed by ``eps_k``).
        p: parameter values of ``turnlimited`` (name -> float or array): the aircraft of
            :mod:`.aero` plus ``Kg``, ``ff``, ``q_min``, ``eps_h``.

    Returns:
        ``W``, the turn-rate limit over ``omega`` (array like ``k``, > 0).
    """
    g = groups(p)
    qn = p["q_min"]
    lift = k * k * g["P"] * p["CLmax"]
    # the p-norm minimum, scaled by the smaller value so that it never overflows
    lo = jnp.minimum(p["n_max"], lift)
    n_lim = lo * ((lo / p["n_max"]) ** qn + (lo / lift) ** qn) ** (-1.0 / qn)
    h = n_lim * n_lim - 1.0
    h_pos = 0.5 * (h + jnp.sqrt(h * h + p["eps_h"] ** 2))
    return jnp.sqrt(h_pos) / (g["G"] * jnp.sqrt(k * k + p["eps_k"] ** 2))


def turn_command(lam, eps, k, p):
    """``u_hat = W tanh((ff lam - kappa sin(eps)) / W)`` (turn rate over ``omega``).

    Arguments:
        lam: the line-of-sight rate over ``omega``.
        eps: the look angle ``chi - gamma`` (rad).
        k: speed ratio ``V / (a omega)`` (sets the limit ``W``, :func:`turn_rate_limit`).
        p: parameter values of ``turnlimited`` (name -> float or array): the aircraft of
            :mod:`.aero` plus ``Kg``, ``ff``, ``q_min``, ``eps_h``.

    Returns:
        ``u_hat``, the commanded turn rate over ``omega``, within ``(-W, W)``.
    """
    W = turn_rate_limit(k, p)
    kappa = p["Kg"] / p["omega"]
    return W * jnp.tanh((p["ff"] * lam - kappa * jnp.sin(eps)) / W)


def steady_look_angle(k, p):
    """``sin(eps*) = (ff - W artanh(1/W)) / kappa`` at speed ratio ``k`` (NaN where the
    pursuer cannot turn at the target's rate, ``W <= 1``).

    Arguments:
        k: speed ratio ``V / (a omega)``.
        p: parameter values of ``turnlimited`` (name -> float or array): the aircraft of
            :mod:`.aero` plus ``Kg``, ``ff``, ``q_min``, ``eps_h``.

    Returns:
        ``sin(eps*)`` of the deviated-pursuit equilibrium (array like ``k``; take
        ``arcsin`` for the angle in rad).
    """
    W = turn_rate_limit(k, p)
    kappa = p["Kg"] / p["omega"]
    return (p["ff"] - W * jnp.arctanh(1.0 / W)) / kappa


def _los_rate(x):
    r, phi, k, eps = x[0], x[1], x[2], x[3]
    return (jnp.cos(phi) - k * jnp.sin(eps)) / r


def _f(x, p):
    phi, k, eps = x[1], x[2], x[3]
    lam = _los_rate(x)
    u = turn_command(lam, eps, k, p)
    return jnp.stack([jnp.sin(phi) - k * jnp.cos(eps), lam - 1.0,
                      speed_rate(k, load_factor(k, u, p), p), u - lam])


def _f_regular(x, p):
    # the phi component times r; elsewhere the line-of-sight rate takes its value on the
    # zero set of that component (lam = 1), as in aero3d: same zero set for r != 0
    r, phi, k, eps = x[0], x[1], x[2], x[3]
    u = turn_command(1.0, eps, k, p)
    return jnp.stack([jnp.sin(phi) - k * jnp.cos(eps), jnp.cos(phi) - k * jnp.sin(eps) - r,
                      speed_rate(k, load_factor(k, u, p), p), u - 1.0])


def _eq(p):
    # the fastest steady speed ratio at this throttle (k up to 2: equilibria exist up to
    # k = 1/cos(eps*) > 1), then the trailing deviated-pursuit equilibrium
    rate = lambda k: speed_rate(k, load_factor(k, 1.0, p), p)  # noqa: E731
    k = _first_root(rate, lo=2.0, hi=1e-3)
    k = jnp.where(rate(2.0) < 0, k, jnp.nan)  # else the fastest steady speed is above 2
    s = steady_look_angle(k, p)
    eps = jnp.arcsin(s)
    c = k * jnp.cos(eps)
    r = -k * s + jnp.sqrt(1.0 - c * c)
    phi = jnp.arctan2(c, r + k * s)
    return jnp.stack([r, phi, k, eps])


def _stall(x, p):
    k = x[2]
    return p["CLmax"] - lift_coefficient(k, load_factor(k, 1.0, p), p)


def _structure(x, p):
    return p["n_max"] - load_factor(x[2], 1.0, p)


turnlimited = Model(
    "turnlimited",
    _f,
    ("r", "phi", "k", "eps"),
    {"eta": _ETA, **AIRCRAFT, **_TURN},
    domain=lambda x, p: x[0],
    f_regular=_f_regular,
    equilibrium=_eq,
    guess=(0.5, 1.0, 0.9, -0.01),
    state_units=("-", "rad", "-", "rad"),
    time="psi",
    description="pursuit with a turn-rate-limited heading (look angle eps a state, smooth "
    "saturated turn law, limit from stall and structure) and the drag polar; engagement is "
    "capture (the saddle-node k cos(eps) = 1)",
    derived=aero_constants,
    levels=("k*cos(eps)=1", "k=1"),
    periodic={"phi": 2 * math.pi, "eps": 2 * math.pi},
    constraints={"stall": _stall, "structure": _structure},
    parameter_sets=PARAMETER_SETS,
    check=False,  # its shapes are checked by the tests
)


def _register():
    from . import register

    register(turnlimited)


_register()
