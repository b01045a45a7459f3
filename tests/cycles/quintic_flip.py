"""A fold of cycles that meets a period doubling, with closed forms for both (a model file
for the command line, imported by the tests as well).

``z' = (mu + i w) z + b |z|^2 z - |z|^4 z`` has the cycles ``|z|^2 = rho``,
``rho = (b +- sqrt(b^2 + 4 mu)) / 2``, of period ``T = 2 pi / w``, with the radial
multiplier ``exp(2 rho (b - 2 rho) T)``; they meet in a fold at ``mu = -b^2/4``. Beside it
a half-twisted pair ``(u, v)`` turns at half the orbit's angle (its frame read off
``z / |z|``) and, in that frame, decays at the rates ``alpha = b + mu/2 - 55/32`` and
``-1``: after one period the frame has turned by ``pi``, so its multipliers are
``-exp(alpha T)`` and ``-exp(-T)``, and the cycles double on the line
``b = 55/32 - mu/2``. The two curves meet at the fold-flip ``(mu, b) = (-25/16, 5/2)``.
Cubic terms ``-(u^2 + v^2) (u, v)`` make the doubling nondegenerate; they do not change
the linearization at ``u = v = 0``, where the cycles lie.
"""

import jax.numpy as jnp

import jaxpursuit as jp


def f(s, p):
    x, y, u, v = s[0], s[1], s[2], s[3]
    r2 = x * x + y * y
    c = p["mu"] + p["b"] * r2 - r2 * r2
    w, alpha = p["w"], p["b"] + p["mu"] / 2 - 55 / 32
    cx, cy = x / jnp.sqrt(r2), y / jnp.sqrt(r2)  # the orbit's angle, for the half turn
    h, d, q = (alpha - 1.0) / 2, (alpha + 1.0) / 2, u * u + v * v
    return jnp.stack([c * x - w * y, w * x + c * y,
                      -w / 2 * v + h * u + d * (cx * u + cy * v) - q * u,
                      w / 2 * u + h * v + d * (cy * u - cx * v) - q * v])


MODEL = jp.Model("quintic_fold_flip", f, ("x", "y", "u", "v"),
                 {"mu": jp.Param(0.0), "w": jp.Param(2.0), "b": jp.Param(2.0)},
                 guess=(1.0, 0.0, 0.0, 0.0))
