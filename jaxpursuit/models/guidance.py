"""Other guidance laws in the paper's rotating frame: deviated pursuit and proportional
navigation (kinematic: the speed ratio ``k`` is a parameter, as in ``paper2d``).

- ``deviated``: the pursuer flies at a constant lead angle ``delta`` off the line of sight,
  ``r' = sin(phi) - k cos(delta)``, ``phi' = (cos(phi) - k sin(delta)) / r - 1``.
  Equilibria ``r = -k sin(delta) +- sqrt(1 - k^2 cos^2(delta))`` with
  ``det J = (r + k sin(delta)) / r`` and ``tr J = -k cos(delta) / r``; they meet in a
  saddle-node at ``k cos(delta) = 1``, beyond which the pursuer captures from everywhere.
  ``delta = 0`` is the paper's pure pursuit.
- ``pronav``: proportional navigation ``chi_dot = N gamma_dot``, with the look angle
  ``eps = chi - gamma`` as a state: ``r' = sin(phi) - k cos(eps)``, ``phi' = lam - 1``,
  ``eps' = (N - 1) lam``, ``lam = (cos(phi) - k sin(eps)) / r``. No rotating-frame
  equilibria for ``N != 1`` (ensembles and capture maps only); it intercepts even with
  ``k < 1`` (e.g. ``k = 0.8, N = 3``).
"""

from __future__ import annotations

import math

import jax.numpy as jnp

from ._base import Model, Param

__all__ = ["deviated", "pronav", "deviated_equilibria"]


def deviated_equilibria(k, delta):
    """Both equilibria ``(r, phi)`` of deviated pursuit (``+`` root first); NaN where
    ``k cos(delta) > 1``.

    Arguments:
        k: speed ratio ``V / (a omega)`` (float or array).
        delta: the lead angle of the heading off the line of sight (rad; broadcasts with
            ``k``).

    Returns:
        ``((r_plus, phi_plus), (r_minus, phi_minus))``: ``r = R/a`` and ``phi`` (rad) of the
        two roots ``r = -k sin(delta) +- sqrt(1 - k^2 cos^2(delta))``.
    """
    c, s = k * jnp.cos(delta), k * jnp.sin(delta)
    sq = jnp.sqrt(1.0 - c * c)
    out = []
    for r in (-s + sq, -s - sq):
        out.append((r, jnp.arctan2(c, r + s)))
    return tuple(out)


def _f_dev_regular(x, p):
    r, phi = x[0], x[1]
    k, d = p["k"], p["delta"]
    return jnp.stack([jnp.sin(phi) - k * jnp.cos(d), jnp.cos(phi) - k * jnp.sin(d) - r])


def _eq_dev(p):
    (r, phi), _ = deviated_equilibria(p["k"], p["delta"])
    return jnp.stack([r, phi])


deviated = Model(
    "deviated",
    None,
    ("r", "phi"),
    {"k": Param(0.5, "-", "speed ratio V/(a omega)"),
     "delta": Param(-0.3, "rad", "lead angle of the heading off the line of sight",
                    lower=-math.pi, upper=math.pi)},
    domain=lambda x, p: x[0],
    f_regular=_f_dev_regular,
    singular=("phi",),
    equilibrium=_eq_dev,
    guess=(0.9, 0.4),
    state_units=("-", "rad"),
    time="psi",
    description="deviated pursuit with constant lead angle delta, rotating frame (saddle-node "
    "at k cos(delta) = 1)",
    levels=("k*cos(delta)=1",),
    periodic={"phi": 2 * math.pi},
    check=False,  # its shapes are checked by the tests
)


def _f_pn_regular(x, p):
    r, phi, eps = x[0], x[1], x[2]
    k = p["k"]
    rl = jnp.cos(phi) - k * jnp.sin(eps)  # r times the line-of-sight rate
    return jnp.stack([jnp.sin(phi) - k * jnp.cos(eps), rl - r, (p["N"] - 1.0) * rl])


pronav = Model(
    "pronav",
    None,
    ("r", "phi", "eps"),
    {"k": Param(0.8, "-", "speed ratio V/(a omega)"),
     "N": Param(3.0, "-", "navigation constant: chi_dot = N gamma_dot")},
    domain=lambda x, p: x[0],
    f_regular=_f_pn_regular,
    singular=("phi", "eps"),
    guess=(1.0, 0.0, 0.0),
    state_units=("-", "rad", "rad"),
    time="psi",
    description="proportional navigation chi_dot = N gamma_dot, rotating frame, look angle "
    "eps = chi - gamma (no equilibria for N != 1: ensembles and capture maps)",
    periodic={"phi": 2 * math.pi, "eps": 2 * math.pi},
    check=False,  # its shapes are checked by the tests
)


def _register():
    from . import register

    register(deviated)
    register(pronav)


_register()
