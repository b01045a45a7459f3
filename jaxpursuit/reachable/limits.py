"""Closed-form limits of the real aircraft's reachable set (``aero3d``), host side.

The steady engagement on the target's circle (``V = a omega``) needs the load factor
``n_req = sqrt(1 + (a omega^2 / g)^2)``, the lift coefficient ``C_L = n_req W / (q S)`` and
the thrust of the drag polar ``T_req = q S C_D0 + K (n_req W - q S C_L0)^2 / (q S)``; the
reachable set is bounded where ``T_req`` reaches the available thrust, ``C_L`` reaches
``C_Lmax`` (stall) or ``n_req`` reaches ``n_max`` (structure). These are the independent
closed forms the sweeps and the traced boundary are checked against
(docs/reference-values.md).
"""

from __future__ import annotations

import math

import numpy as np

from ..models.aero import UNLIMITED, aircraft_values

__all__ = [
    "steady_engagement",
    "thrust_boundary",
    "a_min",
    "omega_max",
    "stall_boundary",
    "stall_a_min",
    "structure_boundary",
    "boundary_curves",
]


def _np_p(p):
    return {k: np.asarray(v, dtype=float) for k, v in p.items()}


def steady_engagement(a, omega, p: dict | None = None, set_name: str = "F18-SA") -> dict:
    """The steady engagement on the target's circle (docs/reference-values.md): ``V = a w``,
    ``n_req = sqrt(1 + (a w^2/g)^2)``, ``CL_req = n_req W / (q S)``,
    ``T_req = q S C_D0 + K (n_req W - q S C_L0)^2 / (q S)``, ``eta_min = T_req / (tau Tm)``.

    Arguments:
        a, omega: the target's circle (arrays broadcast).
        p: parameter values (default: the set ``set_name``).

    Returns:
        dict of arrays: ``eta_min``, ``n_req``, ``CL_req``, ``T_req``, ``V``, ``q``.
    """
    p = _np_p(aircraft_values(set_name) if p is None else p)
    a, omega = np.asarray(a, float), np.asarray(omega, float)
    W = p["m"] * p["g"]
    V = a * omega
    q = 0.5 * p["rho"] * V**2
    n = np.sqrt(1.0 + (a * omega**2 / p["g"]) ** 2)
    qS = q * p["S"]
    T = qS * p["CD0"] + p["K"] * (n * W - qS * p["CL0"]) ** 2 / qS
    M = V / p["a_sound"]
    tau = 1.0 + p["TL1"] * M + p["TL2"] * M**2
    return {"eta_min": T / (tau * p["Tm"]), "n_req": n, "CL_req": n * W / qS, "T_req": T,
            "V": V, "q": q}


def _symmetric(p):
    if float(p["CL0"]) != 0.0 or float(p["TL1"]) != 0.0 or float(p["TL2"]) != 0.0:
        raise ValueError("this closed form is for a symmetric polar (CL0 = 0) and constant "
                         "thrust (TL1 = TL2 = 0); use the numeric boundary_curves()")


def thrust_boundary(a, p: dict | None = None, set_name: str = "textbook", available=1.0):
    """The sustained-turn thrust limit at fixed ``a``: the roots ``omega_lo <= omega_hi``
    of ``[rho a^2 S C_D0/2 + 2 K m^2/(rho S)] x^2 - eta Tm x + 2 K m^2 g^2/(rho a^2 S) = 0``
    (``x = omega^2``; symmetric polar, constant thrust). NaN where ``a < a_min``.

    Arguments:
        a: the target's circle radius (m; array).
        p: parameter values (name -> float or array; default: the set ``set_name``, see
            :func:`aircraft_values`).
        set_name: the parameter set used when ``p`` is not given (default ``"textbook"``).
        available: the throttle ``eta`` the pursuer has (``1``: full thrust).

    Returns:
        ``(omega_lo, omega_hi)`` arrays (rad/s), shaped like ``a``.

    Raises ``ValueError`` for a polar with ``CL0 != 0`` or a thrust lapse (use
    :func:`boundary_curves`).
    """
    p = _np_p(aircraft_values(set_name) if p is None else p)
    _symmetric(p)
    a = np.asarray(a, float)
    m, rho, S, g = p["m"], p["rho"], p["S"], p["g"]
    A = 0.5 * rho * a**2 * S * p["CD0"] + 2.0 * p["K"] * m**2 / (rho * S)
    B = -available * p["Tm"]
    C = 2.0 * p["K"] * m**2 * g**2 / (rho * a**2 * S)
    disc = B * B - 4.0 * A * C
    sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
    x_hi = (-B + sq) / (2.0 * A)
    x_lo = (2.0 * C) / (-B + sq)  # the small root without cancellation
    return np.sqrt(x_lo), np.sqrt(x_hi)


def a_min(p: dict | None = None, set_name: str = "textbook", available=1.0) -> float:
    """The smallest sustainable radius ``4 K (W/S) / (rho g sqrt(T_hat^2 - 4 K C_D0))``.

    Arguments:
        p: parameter values (name -> float or array; default: the set ``set_name``, see
            :func:`aircraft_values`).
        set_name: the parameter set used when ``p`` is not given (default ``"textbook"``).
        available: the throttle ``eta`` the pursuer has (``1``: full thrust).

    Returns:
        the radius ``a_min`` (m), a float (NaN when ``T_hat^2 < 4 K C_D0``). Symmetric polar
        and constant thrust only (else ``ValueError``).
    """
    p = _np_p(aircraft_values(set_name) if p is None else p)
    _symmetric(p)
    W = p["m"] * p["g"]
    T_hat = available * p["Tm"] / W
    return float(4.0 * p["K"] * (W / p["S"])
                 / (p["rho"] * p["g"] * np.sqrt(T_hat**2 - 4.0 * p["K"] * p["CD0"])))


def omega_max(p: dict | None = None, set_name: str = "textbook", available=1.0) -> float:
    """The largest sustained turn rate ``g sqrt((rho/(W/S)) (T_hat/(2K) - sqrt(C_D0/K)))``.

    Arguments:
        p: parameter values (name -> float or array; default: the set ``set_name``, see
            :func:`aircraft_values`).
        set_name: the parameter set used when ``p`` is not given (default ``"textbook"``).
        available: the throttle ``eta`` the pursuer has (``1``: full thrust).

    Returns:
        ``omega_max`` (rad/s), a float. Symmetric polar and constant thrust only (else
        ``ValueError``).
    """
    p = _np_p(aircraft_values(set_name) if p is None else p)
    _symmetric(p)
    W = p["m"] * p["g"]
    T_hat = available * p["Tm"] / W
    return float(p["g"] * np.sqrt(p["rho"] / (W / p["S"])
                                  * (T_hat / (2.0 * p["K"]) - np.sqrt(p["CD0"] / p["K"]))))


def stall_a_min(p: dict | None = None, set_name: str = "F18-SA") -> float:
    """The stall curve exists for ``a > 2 (W/S) / (rho g C_Lmax)`` (below it no turn rate
    lifts the weight at ``V = a w`` within ``C_Lmax``).

    Arguments:
        p: parameter values (name -> float or array; default: the set ``set_name``, see
            :func:`aircraft_values`).
        set_name: the parameter set used when ``p`` is not given (default ``"F18-SA"``).

    Returns:
        the smallest radius of the stall curve (m), a float.
    """
    p = _np_p(aircraft_values(set_name) if p is None else p)
    return float(2.0 * p["m"] * p["g"] / p["S"] / (p["rho"] * p["g"] * p["CLmax"]))


def stall_boundary(a, p: dict | None = None, set_name: str = "F18-SA"):
    """The stall limit ``omega_stall(a)``: the steady turn needs ``C_L <= C_Lmax`` iff
    ``omega >= [(rho a^2 S C_Lmax/(2W))^2 - a^2/g^2]^(-1/4)`` (independent of the polar);
    NaN for ``a <= 2 (W/S)/(rho g C_Lmax)``.

    Arguments:
        a: the target's circle radius (m; array).
        p: parameter values (name -> float or array; default: the set ``set_name``, see
            :func:`aircraft_values`).
        set_name: the parameter set used when ``p`` is not given (default ``"F18-SA"``).

    Returns:
        ``omega_stall`` (rad/s), an array shaped like ``a``.
    """
    p = _np_p(aircraft_values(set_name) if p is None else p)
    a = np.asarray(a, float)
    W = p["m"] * p["g"]
    beta = p["rho"] * a**2 * p["S"] * p["CLmax"] / (2.0 * W)
    d = beta**2 - a**2 / p["g"] ** 2
    return np.where(d > 0, np.abs(d) ** -0.25, np.nan)


def structure_boundary(a, p: dict | None = None, set_name: str = "F18-SA"):
    """The structural limit ``omega <= sqrt(g sqrt(n_max^2 - 1) / a)``.

    Arguments:
        a: the target's circle radius (m; array, positive).
        p: parameter values (name -> float or array; default: the set ``set_name``, see
            :func:`aircraft_values`).
        set_name: the parameter set used when ``p`` is not given (default ``"F18-SA"``).

    Returns:
        the largest turn rate the structure allows (rad/s), an array shaped like ``a``.
    """
    p = _np_p(aircraft_values(set_name) if p is None else p)
    a = np.asarray(a, float)
    return np.sqrt(p["g"] * np.sqrt(p["n_max"] ** 2 - 1.0) / a)


def _thrust_roots_numeric(a, p, available, w_lo=1e-4, w_hi=1e2, n=400):
    """``omega_lo, omega_hi`` with ``eta_min(a, omega) = available`` for any polar/lapse:
    a scan of the closed-form ``eta_min`` in ``omega`` and bisection of each crossing."""
    ws = np.geomspace(w_lo, w_hi, n)
    lo = np.full(np.shape(a), np.nan)
    hi = np.full(np.shape(a), np.nan)
    for i, ai in enumerate(np.atleast_1d(a)):
        e = steady_engagement(ai, ws, p)["eta_min"] - available
        s = np.nonzero(np.diff(np.sign(e)) != 0)[0]
        roots = []
        for j in s:
            x0, x1 = ws[j], ws[j + 1]
            for _ in range(100):
                xm = math.sqrt(x0 * x1)
                em = steady_engagement(ai, xm, p)["eta_min"] - available
                if (em > 0) == (e[j] > 0):
                    x0 = xm
                else:
                    x1 = xm
            roots.append(math.sqrt(x0 * x1))
        if len(roots) >= 2:
            lo.flat[i], hi.flat[i] = roots[0], roots[-1]
    return lo, hi


def boundary_curves(a, set_name: str = "F18-SA", p: dict | None = None, available=1.0):
    """The boundaries of the reachable set over ``a`` for drawing: ``(a, omega, label)``
    triples for the thrust limit (lower and upper branch), stall and structure.

    The thrust limit uses the quadratic closed form for a symmetric polar with constant
    thrust, else a bisection of the closed-form ``eta_min`` (``CL0 != 0`` or lapse).

    Arguments:
        a: radii of the target's circle (m; 1-D array).
        set_name: the parameter set used when ``p`` is not given (default ``"F18-SA"``).
        p: parameter values (name -> float; default: the set ``set_name``).
        available: the throttle ``eta`` the pursuer has (``1``: full thrust).

    Returns:
        a list of ``(a, omega, label)``: ``omega`` (rad/s, NaN where the limit does not
        exist) over ``a`` for the slow and fast side of the thrust limit, then stall and
        structure when ``CLmax`` / ``n_max`` are below :data:`UNLIMITED`.
    """
    p = aircraft_values(set_name) if p is None else dict(p)
    a = np.asarray(a, float)
    try:
        lo, hi = thrust_boundary(a, p, available=available)
    except ValueError:
        lo, hi = _thrust_roots_numeric(a, _np_p(p), available)
    curves = [(a, lo, "thrust (eta_min = 1), slow side"),
              (a, hi, "thrust (eta_min = 1), fast side")]
    if p["CLmax"] < UNLIMITED:
        curves.append((a, stall_boundary(a, p), "stall (C_L = C_Lmax)"))
    if p["n_max"] < UNLIMITED:
        curves.append((a, structure_boundary(a, p), f"structure (n = {p['n_max']:g})"))
    return curves
