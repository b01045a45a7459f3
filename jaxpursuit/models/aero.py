"""Real aerodynamics for the paper's pursuer: drag polar, load factor, stall and structure.

The aircraft of the paper's Table 1 is the F/A-18 model of Sinha & Ananthkrishnan's
flight-dynamics text (in SI). The paper gives it a constant drag coefficient; here the drag
follows the polar ``C_D = C_D0 + K (C_L - C_L0)^2`` with the lift coefficient of the turn
the pursuer flies, ``C_L = n W / (q S)``. In the paper's variables (``psi = omega t``,
``r = R/a``, ``k = V/(a omega)``) the groups are

- ``G = a omega^2 / g`` (the target's centripetal acceleration in g),
- ``P = rho (a omega)^2 S / (2 W)`` (dynamic pressure at ``V = a omega`` over wing loading),
- ``T_hat = Tm / W`` (thrust to weight),

and the speed equation is ``k' = (eta tau T_hat - D/W) / G`` with
``D/W = sigma(k) [k^2 P C_D0 + K (n - k^2 P C_L0)^2 / (k^2 P)]``, ``sigma`` a smooth sign
(drag opposes motion) and ``tau`` the thrust lapse. Pure pursuit turns at the line-of-sight
rate, so ``n = sqrt(1 + (G k cos(phi) / r)^2)``.

Model ``aero3d`` (registered here), parameter sets ``F18-SA`` (default), ``textbook`` and
``paper`` (the paper's model exactly). The closed forms of the steady engagement and of the
boundaries of its reachable set are in :mod:`jaxpursuit.reachable.limits`.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
from jax import lax

from ._base import Model, ModelError, Param, positive
from .paper import TABLE1

__all__ = [
    "UNLIMITED",
    "AIRCRAFT",
    "PARAMETER_SETS",
    "groups",
    "thrust_lapse",
    "load_factor",
    "lift_coefficient",
    "drag_over_weight",
    "speed_rate",
    "aero3d",
    "aero_constants",
    "aircraft_values",
]

#: "No limit": parameter values must be finite, so an absent limit is this large number.
UNLIMITED = 1e12

#: The pursuer and target: Table 1 (mass, thrust, wing area, air, gravity) and the
#: aerodynamics beyond the paper. Defaults are the ``F18-SA`` set on the circle
#: ``(1000 m, 0.1 rad/s)``.
AIRCRAFT = {
    **{k: v for k, v in TABLE1.items() if k != "CD"},
    # the paper's (100 m, 1 rad/s) is a 10.2 g turn no real polar can fly; the default
    # circle has the same a*omega (so the same paper-drag eta_e) and a 1.43 g turn
    "a": positive(1000.0, "m", "radius of the target's circle"),
    "omega": positive(0.1, "rad/s", "angular speed of the target"),
    "CD0": Param(0.138611, "-", "zero-lift (parasitic) drag coefficient", lower=0.0),
    "K": Param(0.251544, "-", "induced-drag factor of the polar", lower=0.0),
    "CL0": Param(0.714616, "-", "lift coefficient of minimum drag"),
    "CLmax": positive(2.21525, "-", "maximum lift coefficient (stall)"),
    "n_max": Param(7.5, "-", "structural load-factor limit", lower=1.0),
    "TL1": Param(0.0, "-", "thrust lapse: tau = 1 + TL1 M + TL2 M^2 (M = V/a_sound)"),
    "TL2": Param(0.0, "-", "thrust lapse, quadratic coefficient"),
    "a_sound": positive(340.29, "m/s", "speed of sound (Mach number of the lapse)"),
    "odd": Param(1.0, "-", "drag law: 1 opposes motion (smooth k|k|), 0 the paper's k^2",
                 lower=0.0, upper=1.0),
    "eps_k": positive(1e-6, "-", "smoothing width of the sign of k in the drag law"),
}

_LIMITS = {"TL1": 0.0, "TL2": 0.0, "odd": 1.0}
#: The named aircraft (docs/reference-values.md, "Real aerodynamics"); "paper" has no induced
#: drag, no limits and the paper's even drag law, so it is the paper's Eq. 13 exactly.
PARAMETER_SETS = {
    "F18-SA": {"CD0": 0.138611, "K": 0.251544, "CL0": 0.714616, "CLmax": 2.21525,
               "n_max": 7.5, **_LIMITS},
    "textbook": {"CD0": 0.102259, "K": 0.113670, "CL0": 0.0, "CLmax": 2.21525, "n_max": 7.5,
                 **_LIMITS},
    "paper": {"CD0": 0.1423, "K": 0.0, "CL0": 0.0, "CLmax": UNLIMITED, "n_max": UNLIMITED,
              "TL1": 0.0, "TL2": 0.0, "odd": 0.0},
}

_ETA = Param(0.5, "-", "throttle T/Tm (thrust along the heading; < 0: reverse thrust)")


# --- the aircraft as functions of (k, n) -----------------------------------------------------
def groups(p) -> dict:
    """The nondimensional groups ``G = a w^2/g``, ``P = rho (a w)^2 S/(2W)``,
    ``T_hat = Tm/W`` and the weight ``W = m g``.

    Arguments:
        p: parameter values (name -> float or array) with at least ``m`` (kg), ``g``
            (m/s^2), ``a`` (m), ``omega`` (rad/s), ``rho`` (kg/m^3), ``S`` (m^2) and ``Tm`` (N).

    Returns:
        dict with ``G``, ``P``, ``T_hat`` (nondimensional) and ``W`` (N), broadcast like ``p``.
    """
    W = p["m"] * p["g"]
    aw = p["a"] * p["omega"]
    return {"G": aw * p["omega"] / p["g"], "P": p["rho"] * aw**2 * p["S"] / (2.0 * W),
            "T_hat": p["Tm"] / W, "W": W}


def thrust_lapse(k, p):
    """``tau = 1 + TL1 M + TL2 M^2``, ``M = |V| / a_sound`` (exactly 1 without lapse).

    Arguments:
        k: speed ratio ``V / (a omega)`` (array; ``|k|`` is smoothed by ``eps_k``).
        p: parameter values of ``aero3d`` (name -> float or array; e.g.
            :func:`aircraft_values` plus ``eta``).

    Returns:
        the thrust lapse ``tau`` (array like ``k``).
    """
    M = p["a"] * p["omega"] * jnp.sqrt(k * k + p["eps_k"] ** 2) / p["a_sound"]
    return 1.0 + p["TL1"] * M + p["TL2"] * M * M


def load_factor(k, turn, p):
    """``n = sqrt(1 + (G k turn)^2)`` for a turn at ``turn`` times the target's rate.

    Arguments:
        k: speed ratio ``V / (a omega)``.
        turn: the pursuer's turn rate over ``omega`` (``cos(phi) / r`` in pure pursuit,
            ``1`` on the target's circle).
        p: parameter values of ``aero3d`` (name -> float or array; e.g.
            :func:`aircraft_values` plus ``eta``).

    Returns:
        the load factor ``n`` (lift over weight, >= 1).
    """
    G = p["a"] * p["omega"] ** 2 / p["g"]
    return jnp.sqrt(1.0 + (G * k * turn) ** 2)


def lift_coefficient(k, n, p):
    """``C_L = n W / (q S) = n / (k^2 P)``.

    Arguments:
        k: speed ratio ``V / (a omega)`` (non-zero).
        n: load factor (see :func:`load_factor`).
        p: parameter values of ``aero3d`` (name -> float or array; e.g.
            :func:`aircraft_values` plus ``eta``).

    Returns:
        the lift coefficient ``C_L`` of that flight condition.
    """
    return n / (k * k * groups(p)["P"])


def _smooth_sign(k, p):
    # odd = 1: k / sqrt(k^2 + eps^2); odd = 0: 1 (the paper's drag, even in k)
    s = k / jnp.sqrt(k * k + p["eps_k"] ** 2)
    return p["odd"] * s + (1.0 - p["odd"])


def drag_over_weight(k, n, p):
    """``D/W = sigma(k) [k^2 P C_D0 + K (n - k^2 P C_L0)^2 / (k^2 P)]`` (signed: opposes
    motion where ``odd = 1``). Exactly ``k^2 P C_D0`` when ``K = 0``.

    Arguments:
        k: speed ratio ``V / (a omega)`` (non-zero where ``K > 0``).
        n: load factor (see :func:`load_factor`).
        p: parameter values of ``aero3d`` (name -> float or array; e.g.
            :func:`aircraft_values` plus ``eta``).

    Returns:
        the drag over weight ``D/W`` (nondimensional, signed).
    """
    P = groups(p)["P"]
    q = k * k * P  # q S / W
    K = p["K"]
    has_k = K > 0
    induced = jnp.where(has_k, K * (n - q * p["CL0"]) ** 2 / jnp.where(has_k, q, 1.0), 0.0)
    return _smooth_sign(k, p) * (q * p["CD0"] + induced)


def speed_rate(k, n, p):
    """``dk/dpsi = (eta tau T_hat - D/W) / G`` at load factor ``n``.

    Arguments:
        k: speed ratio ``V / (a omega)``.
        n: load factor (see :func:`load_factor`).
        p: parameter values of ``aero3d`` (name -> float or array; e.g.
            :func:`aircraft_values` plus ``eta``). ``eta`` is the throttle.

    Returns:
        ``dk/dpsi``, the rate of the speed ratio in the paper's time ``psi = omega t``.
    """
    g = groups(p)
    return (p["eta"] * thrust_lapse(k, p) * g["T_hat"] - drag_over_weight(k, n, p)) / g["G"]


def _first_root(h, lo=1e-8, hi=1.0, n_grid=97, n_bisect=64):
    """The first root of ``h`` in ``[lo, hi]`` (traceable: fixed log grid, then bisection
    of the first sign change). NaN when ``h`` keeps its sign on the grid."""
    ks = jnp.geomspace(lo, hi, n_grid)
    pos = h(ks) > 0
    change = pos != pos[0]
    i = jnp.maximum(jnp.argmax(change), 1)
    a, b = ks[i - 1], ks[i]

    def body(_, ab):
        a, b = ab
        m = 0.5 * (a + b)
        same = (h(m) > 0) == pos[0]
        return jnp.where(same, m, a), jnp.where(same, b, m)

    a, b = lax.fori_loop(0, n_bisect, body, (a, b))
    return jnp.where(jnp.any(change), 0.5 * (a + b), jnp.nan)


def _steady_k(p):
    """The slowest steady speed ratio at throttle ``eta`` (turn at the target's rate):
    the back side of the drag curve where there is one. Continued downwards in ``eta`` it
    reaches the engagement ``k = 1`` whenever ``eta_min <= eta``."""
    return _first_root(lambda k: -speed_rate(k, load_factor(k, 1.0, p), p))


def _eq3d(p):
    k = _steady_k(p)
    return jnp.stack([jnp.sqrt(1.0 - k * k), jnp.arcsin(k), k])


def aero_constants(p) -> dict:
    """Derived values: the groups, the paper's ``C1 = T_hat/G`` and ``C2 = P C_D0/G``, and
    the steady engagement (``eta_min``, ``n_req``, ``CL_req``) from the closed form.

    Arguments:
        p: parameter values of ``aero3d`` (name -> float or array; e.g.
            :func:`aircraft_values` plus ``eta``).

    Returns:
        dict with ``G``, ``P``, ``T_hat``, ``C1``, ``C2``, ``n_req``, ``CL_req`` and
        ``eta_min`` (the ``derived`` values of model ``aero3d``).
    """
    g = groups(p)
    n = load_factor(1.0, 1.0, p)
    return {"G": g["G"], "P": g["P"], "T_hat": g["T_hat"], "C1": g["T_hat"] / g["G"],
            "C2": g["P"] * p["CD0"] / g["G"], "n_req": n,
            "CL_req": lift_coefficient(1.0, n, p),
            "eta_min": drag_over_weight(1.0, n, p) / (thrust_lapse(1.0, p) * g["T_hat"])}


# --- aero3d: pure pursuit with the drag polar ------------------------------------------------
def _f(x, p):
    r, phi, k = x[0], x[1], x[2]
    turn = jnp.cos(phi) / r  # the line-of-sight rate over omega: pure pursuit turns at it
    return jnp.stack([jnp.sin(phi) - k, turn - 1.0, speed_rate(k, load_factor(k, turn, p), p)])


def _f_regular(x, p):
    # the phi component times r; the turn rate elsewhere takes its value on the zero set of
    # that component (cos(phi) = r: turn = 1, the target's own rate). Same zero set for
    # r != 0, smooth across r = 0, where the pursuer flies the target's circle:
    # n = sqrt(1 + G^2 k^2), at engagement n_req = sqrt(1 + (a w^2/g)^2).
    r, phi, k = x[0], x[1], x[2]
    return jnp.stack([jnp.sin(phi) - k, jnp.cos(phi) - r,
                      speed_rate(k, load_factor(k, 1.0, p), p)])


def _stall(x, p):
    """``C_Lmax - C_L`` of the steady turn at speed ratio ``k`` (the turn of every
    equilibrium and of the engagement point)."""
    k = x[2]
    return p["CLmax"] - lift_coefficient(k, load_factor(k, 1.0, p), p)


def _structure(x, p):
    """``n_max - n`` of the steady turn at speed ratio ``k``."""
    return p["n_max"] - load_factor(x[2], 1.0, p)


aero3d = Model(
    "aero3d",
    _f,
    ("r", "phi", "k"),
    {"eta": _ETA, **AIRCRAFT},
    domain=lambda x, p: x[0],
    f_regular=_f_regular,
    equilibrium=_eq3d,
    guess=(0.7, 0.7, 0.7),
    state_units=("-", "rad", "-"),
    time="psi",
    description="pure pursuit with the drag polar CD0 + K (CL - CL0)^2 and the load factor "
    "of the turn; sets F18-SA (default), textbook, paper (= paper3d)",
    derived=aero_constants,
    levels=("k=1",),
    periodic={"phi": 2 * math.pi},
    constraints={"stall": _stall, "structure": _structure},
    parameter_sets=PARAMETER_SETS,
    check=False,  # its shapes are checked by the tests
)


# --- closed forms (numpy, host side) ---------------------------------------------------------
def aircraft_values(set_name: str = "F18-SA", **overrides) -> dict:
    """The parameter values of a named set (plus overrides) as plain floats.

    Arguments:
        set_name: a key of :data:`PARAMETER_SETS` (``"F18-SA"``, ``"textbook"``, ``"paper"``).
        overrides: parameter name -> value, applied after the set (e.g. ``a=500.0``).

    Returns:
        dict name -> float for every parameter of ``aero3d`` (``eta`` at its default 0.5).
    """
    if set_name not in PARAMETER_SETS:
        raise ModelError(f"unknown parameter set {set_name!r} of aero3d; choose one of "
                         f"{', '.join(PARAMETER_SETS)}")
    p = {k: v.default for k, v in aero3d.params.items()}
    p.update(PARAMETER_SETS[set_name])
    p.update(overrides)
    return {k: float(v) for k, v in p.items()}


def _register():
    from . import register

    register(aero3d)


_register()
