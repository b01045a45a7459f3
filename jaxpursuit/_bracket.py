"""The one bracketed root iteration of jaxpursuit (Illinois regula falsi), shared by the
continuation engine's event refinement (candidates Newton-corrected onto a branch) and the
ensemble integrator's event location (on a step's dense interpolant)."""

from __future__ import annotations

import jax.numpy as jnp

__all__ = ["secant_point", "illinois_update"]


def secant_point(lo, hi, f_lo, f_hi):
    """The secant (regula falsi) point of the bracket ``[lo, hi]`` and whether it lies
    strictly inside; where it does not, the midpoint is returned.

    Returns:
        ``(x, ok)``: the next point and ``ok`` (the secant point was used).
    """
    denom = f_hi - f_lo
    x = (lo * f_hi - hi * f_lo) / jnp.where(denom == 0, 1.0, denom)
    ok = (denom != 0) & (x > lo) & (x < hi) & jnp.isfinite(x)
    return jnp.where(ok, x, 0.5 * (lo + hi)), ok


def illinois_update(lo, hi, f_lo, f_hi, side, x, f_x):
    """Replace the end of ``[lo, hi]`` on ``f_x``'s side by ``x``; when the same end moves
    twice in a row, halve the value kept at the other end (Illinois: superlinear, never
    stuck at one end like plain regula falsi).

    Arguments:
        lo, hi, f_lo, f_hi: the bracket and the test values at its ends (opposite signs).
        side: which end moved last (``-1`` lo, ``+1`` hi, ``0`` none yet).
        x, f_x: the new point and its test value.

    Returns:
        ``(lo, hi, f_lo, f_hi, side)`` of the new bracket.
    """
    lo_side = (f_x < 0) == (f_lo < 0)
    f_hi_new = jnp.where(lo_side, jnp.where(side < 0, 0.5 * f_hi, f_hi), f_x)
    f_lo_new = jnp.where(lo_side, f_x, jnp.where(side > 0, 0.5 * f_lo, f_lo))
    return (jnp.where(lo_side, x, lo), jnp.where(lo_side, hi, x), f_lo_new, f_hi_new,
            jnp.where(lo_side, -1, 1).astype(jnp.int32))
