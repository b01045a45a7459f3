"""What a family of cycles whose period grows without bound ends at: a homoclinic orbit
(the cycle passes ever closer to a saddle equilibrium) or a saddle-node on the cycle (an
equilibrium is about to appear on it, and the orbit crawls through its bottleneck).

Both end a family with the status ``period_unbounded`` (:func:`continue_cycles` with
``max_period``). Told apart on the last cycle of the family, where its period is
``max_period``:

1. the orbit is integrated over one period and its slowest point found (the smallest
   ``|f|`` on the integration grid): near the end of either kind the orbit spends most of
   its period there;
2. Newton on ``f(x) = 0`` from that point. A **homoclinic** end has an equilibrium on the
   orbit: Newton converges to it within :data:`NEAR` of the orbit's diameter, and it is
   hyperbolic with eigenvalues on both sides of the imaginary axis (a saddle, or a
   saddle-focus in three or more dimensions). A **saddle-node** end has none before the
   saddle-node appears (the family ends before it, at ``max_period``): Newton does not
   converge near the orbit; or, at the saddle-node itself, the equilibrium has a real
   eigenvalue within :data:`ZERO` (relative) of zero. The type of the equilibrium is
   :func:`jaxpursuit.stability.classify`'s (``saddle``, ``saddle-focus``,
   ``non-hyperbolic``, ...).

The result is a dict (:attr:`CycleBranch.unbounded_end`): ``kind`` (``"homoclinic"``,
``"saddle_node"`` or ``"unclassified"``: an equilibrium on the orbit that is neither), the
slowest point and its speed, and where an equilibrium was found its state, eigenvalues
and distance from the slowest point.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from .._compile import jit
from ..branch import find_equilibrium
from ..stability import NON_HYPERBOLIC, SADDLE, SADDLE_FOCUS, classify, type_name
from ._flow import flow

__all__ = ["classify_end", "NEAR", "ZERO"]

#: An equilibrium is on the orbit when it lies within this fraction of the orbit's
#: diameter from the orbit's slowest point.
NEAR = 0.05
#: A real part counts as zero (a saddle-node) below this fraction of ``1 + max |lambda|``
#: (the ``rtol`` of :func:`jaxpursuit.stability.classify`).
ZERO = 1e-3


@functools.partial(jit, static_argnums=(0, 1, 2))
def _slowest(f, steps, method, x0, T, p):
    """The orbit's point of smallest speed on the integration grid, its speed and the
    orbit's diameter (the largest state range)."""
    _, traj = flow(f, x0, T, p, steps, record=True, method=method)
    speed = jnp.sqrt(jnp.sum(jax.vmap(lambda x: jnp.asarray(f(x, p)) ** 2)(traj), axis=1))
    i = jnp.argmin(speed)
    return traj[i], speed[i], jnp.max(traj.max(0) - traj.min(0))


def classify_end(model, x0, period, params, steps: int, method: str = "rk8") -> dict:
    """The kind of end of a family whose period grows without bound, from its last cycle.

    Arguments:
        model: the :class:`jaxpursuit.Model` of the cycles.
        x0: a point of the last cycle, ``(n,)``.
        period: its period.
        params: the full parameter dict of the model at the last cycle.
        steps: RK steps over the period (the family's).
        method: the family's flow method.

    Returns:
        the dict described in :mod:`jaxpursuit.cycles._end`.
    """
    p = model.parameters(params)
    x_s, v_s, diam = (np.asarray(z) for z in _slowest(
        model.f, int(steps), method, jnp.asarray(x0, jnp.float64), float(period), p))
    out = {"slowest_point": [float(z) for z in x_s], "min_speed": float(v_s)}
    x_e, conv = find_equilibrium(model, params, x0=x_s)
    x_e = np.asarray(x_e)
    dist = float(np.linalg.norm(x_e - x_s))
    if not (bool(conv) and np.all(np.isfinite(x_e)) and dist <= NEAR * float(diam)):
        return {"kind": "saddle_node", **out}
    lam = np.linalg.eigvals(np.asarray(jax.jacfwd(lambda x: jnp.asarray(model.f(x, p)))(
        jnp.asarray(x_e))))
    _, code = classify(jnp.asarray(lam), ZERO)  # real parts below ZERO (relative) are zero
    code = int(code)
    out.update(equilibrium=[float(z) for z in x_e], distance=dist, type=type_name(code),
               eigenvalues=[[float(z.real), float(z.imag)] for z in lam])
    kind = {SADDLE: "homoclinic", SADDLE_FOCUS: "homoclinic",
            NON_HYPERBOLIC: "saddle_node"}.get(code, "unclassified")
    return {"kind": kind, **out}
