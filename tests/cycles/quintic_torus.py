"""A fold of cycles that meets a Neimark-Sacker point, with closed forms for both (a model
file for the command line, imported by the tests as well).

``z' = (mu + i w) z + b |z|^2 z - |z|^4 z`` has the cycles ``|z|^2 = rho``,
``rho = (b +- sqrt(b^2 + 4 mu)) / 2``, of period ``T = 2 pi / w``, which meet in a fold at
``mu = -b^2/4``. Beside them a pair ``(u, v)`` turns at the rate ``beta`` and grows at the
rate ``alpha = b + mu/2 - 3/2``: its multipliers are ``exp((alpha +- i beta) T)``, a
complex pair on the unit circle (angle ``beta T``) on the line ``b = 3/2 - mu/2``, which
meets the fold at the fold-Neimark-Sacker point ``(mu, b) = (-1, 2)``. Cubic terms
``-(u^2 + v^2) (u, v)`` leave the linearization at ``u = v = 0``, where the cycles lie,
as it is.
"""

import jax.numpy as jnp

import jaxpursuit as jp

BETA = 0.8  # with w = 2 the pair's angle at the point is 0.8 pi: no strong resonance


def f(s, p):
    x, y, u, v = s[0], s[1], s[2], s[3]
    r2 = x * x + y * y
    c = p["mu"] + p["b"] * r2 - r2 * r2
    w, alpha, q = p["w"], p["b"] + p["mu"] / 2 - 1.5, u * u + v * v
    return jnp.stack([c * x - w * y, w * x + c * y,
                      alpha * u - BETA * v - q * u, BETA * u + alpha * v - q * v])


MODEL = jp.Model("quintic_fold_torus", f, ("x", "y", "u", "v"),
                 {"mu": jp.Param(0.0), "w": jp.Param(2.0), "b": jp.Param(2.0)},
                 guess=(1.0, 0.0, 0.0, 0.0))
