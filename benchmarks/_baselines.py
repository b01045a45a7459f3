"""The work every benchmark shares, and the baselines it is measured against.

The branch: the paper's 3-D model (Table 1 aircraft) continued in ``eta`` from
``0.05 C2/C1`` of its own circle to engagement, where ``r -> 0``; engagement is at
``eta_min = rho S CD (a w)^2 / (2 Tm)`` (closed form, ``constants(p)["eta_engage"]``),
which every benchmark checks before it reports a time.

Baselines:

- ``scipy_point``: natural-parameter continuation in ``eta`` with ``fsolve`` plus bisection
  of the last step onto the engagement (fsolve fails past ``r -> 0``): what a user writes.
- ``jaxcont`` (PyPI): pseudo-arclength continuation of the desingularized field
  (``model.f_regular``, same zero set for ``r > 0``), on which the engagement is a regular
  fold in ``eta`` that its ``Fold()`` event refines. ``jaxcont`` has no stop at the
  singular line, so its branch runs a fixed number of steps (``JC_STEPS``, the smallest
  power of two that passes the fold on every benchmarked circle) and turns back in ``eta``.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import fsolve

import jaxpursuit as jp

JC_STEPS = 64
JC_SETTINGS = dict(ds=0.01, ds_min=1e-9, ds_max=0.05, newton_tol=1e-10)


def start_of(p):
    return 0.05 * jp.constants(p)["eta_engage"]


def closed(a, w):
    """eta_min = rho S CD (a w)^2 / (2 Tm) for the Table 1 aircraft."""
    return 1.225 * 37.16 * 0.1423 * (a * w) ** 2 / (2 * 49817.6)


def start_state(a, w):
    """The closed-form equilibrium at eta = 0.05 C2/C1: k = sqrt(0.05), phi = asin k,
    r = cos phi."""
    k = np.sqrt(0.05)
    return np.array([np.sqrt(1 - k * k), np.arcsin(k), k])


def scipy_point(a, w, h=0.02):
    """Natural-parameter continuation in eta with fsolve, then bisection on the last step
    to locate the engagement (fsolve fails past r -> 0): the baseline a user writes.
    Returns eta_min."""
    p = {k: float(v) for k, v in jp.paper3d.parameters(a=a, omega=w).items()}
    C1 = p["Tm"] / (p["m"] * a * w**2)
    C2 = p["rho"] * a * p["S"] * p["CD"] / (2 * p["m"])

    def f(x, eta):
        r, phi, k = x
        return [np.sin(phi) - k, np.cos(phi) / r - 1.0, eta * C1 - C2 * k * k]

    def solve(eta, x):
        sol, info, ier, _ = fsolve(f, x, args=(eta,), full_output=True, xtol=1e-12)
        ok = ier == 1 and sol[0] > 1e-9 and np.max(np.abs(f(sol, eta))) < 1e-10
        return sol, ok

    eta = 0.05 * C2 / C1
    k = np.sqrt(eta * C1 / C2)
    x = np.array([np.sqrt(1 - k * k), np.arcsin(k), k])
    step = h * C2 / C1
    while True:
        x_new, ok = solve(eta + step, x)
        if not ok:
            break
        eta, x = eta + step, x_new
    lo, hi = eta, eta + step
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        x_mid, ok = solve(mid, x)
        if ok:
            lo, x = mid, x_mid
        else:
            hi = mid
    return lo


def jaxcont():
    """The ``jaxcont`` module, or None (with a printed note) when it is not installed."""
    try:
        import jaxcont as jc
    except ImportError:
        print("  jaxcont not installed (pip install -e '.[bench]'): its baseline is skipped")
        return None
    return jc


def jc_field():
    m = jp.get_model("paper3d")

    def f(u, eta, args):
        q = dict(args)
        q["eta"] = eta
        return m.f_regular(u, q)

    return f


def jc_args(a, w):
    import jax.numpy as jnp

    return {k: jnp.asarray(v) for k, v in jp.paper3d.parameters(a=a, omega=w).items()}
