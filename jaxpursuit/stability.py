"""The one stability classifier: eigenvalues -> number unstable and equilibrium type."""

from __future__ import annotations

import jax.numpy as jnp

__all__ = ["TYPES", "type_name", "classify"]

#: Equilibrium types, by integer code.
TYPES = (
    "stable node",
    "stable focus",
    "unstable node",
    "unstable focus",
    "saddle",
    "saddle-focus",
    "centre",
    "non-hyperbolic",
    "undefined",
)
STABLE_NODE, STABLE_FOCUS, UNSTABLE_NODE, UNSTABLE_FOCUS, SADDLE, SADDLE_FOCUS = range(6)
CENTRE, NON_HYPERBOLIC, UNDEFINED = 6, 7, 8


def type_name(code: int) -> str:
    """Name of an equilibrium type code (as returned by :func:`classify`).

    Arguments:
        code: an integer index into :data:`TYPES`, ``0 .. len(TYPES) - 1``.

    Returns:
        the type's name, e.g. ``"stable focus"`` for ``1``.
    """
    return TYPES[int(code)]


def classify(lam, rtol: float = 1e-10):
    """Stability of an equilibrium from its eigenvalues.

    Arguments:
        lam: complex eigenvalues, shape ``(n,)``; NaN entries mean "undefined" (for
            instance exactly on the singular line ``r = 0`` of pure pursuit).
        rtol: a real part below ``rtol * (1 + max |lambda|)`` counts as zero.

    Returns:
        ``(n_unstable, type_code)``: the number of eigenvalues with positive real part and
        an index into :data:`TYPES`.
    """
    re, im = jnp.real(lam), jnp.imag(lam)
    finite = jnp.all(jnp.isfinite(re) & jnp.isfinite(im))
    scale = 1.0 + jnp.max(jnp.abs(jnp.where(jnp.isfinite(lam), lam, 0.0)))
    tol = rtol * scale
    pos = re > tol
    neg = re < -tol
    zero = ~(pos | neg)
    cplx = jnp.abs(im) > tol
    n_unst = jnp.sum(pos).astype(jnp.int32)
    any_c = jnp.any(cplx)
    all_neg, all_pos = jnp.all(neg), jnp.all(pos)
    centre = jnp.any(zero & cplx) & ~jnp.any(zero & ~cplx)
    code = jnp.where(
        all_neg,
        jnp.where(any_c, STABLE_FOCUS, STABLE_NODE),
        jnp.where(
            all_pos,
            jnp.where(any_c, UNSTABLE_FOCUS, UNSTABLE_NODE),
            jnp.where(
                jnp.any(zero),
                jnp.where(centre, CENTRE, NON_HYPERBOLIC),
                jnp.where(any_c, SADDLE_FOCUS, SADDLE),
            ),
        ),
    )
    code = jnp.where(finite, code, UNDEFINED).astype(jnp.int32)
    n_unst = jnp.where(finite, n_unst, -1)
    return n_unst, code
