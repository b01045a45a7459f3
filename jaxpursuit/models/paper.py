"""The models of Shekhawat & Sinha's circular-pursuit paper (Eq. 3, 5, 13, real-time forms).

Rotating, nondimensional frame: ``psi = omega t``, ``r = R/a``, ``k = V/(a omega)``,
``phi = angle OTP``. The real-time forms use ``R`` [m], ``phi`` [rad], ``V`` [m/s], time [s].
"""

from __future__ import annotations

import math

import jax.numpy as jnp

from ._base import Model, Param, positive

__all__ = ["paper2d", "paper3d", "paper2d_rt", "paper3d_rt", "TABLE1", "constants"]

#: The aircraft and target of the paper's Table 1 (SI units).
TABLE1 = {
    "a": positive(100.0, "m", "radius of the target's circle"),
    "omega": positive(1.0, "rad/s", "angular speed of the target"),
    "m": positive(15118.35, "kg", "pursuer mass"),
    "Tm": positive(49817.6, "N", "maximum available thrust"),
    "S": positive(37.16, "m^2", "wing planform area"),
    "CD": Param(0.1423, "-", "drag coefficient", lower=0.0),
    "rho": positive(1.225, "kg/m^3", "air density"),
    "g": positive(9.81, "m/s^2", "gravitational acceleration"),
}

_ETA = Param(0.5, "-", "throttle T/Tm", lower=0.0)


def constants(p=None) -> dict:
    """The paper's ``C1 = Tm/(m a w^2)``, ``C2 = rho a S CD/(2m)`` and derived values.

    Arguments:
        p: parameter values (name -> float or array) among ``Tm`` (N), ``m`` (kg), ``a``
            (m), ``omega`` (rad/s), ``rho`` (kg/m^3), ``S`` (m^2) and ``CD``; a name not
            given takes its :data:`TABLE1` default (``constants()`` is Table 1's). A
            ``model.parameters(...)`` of ``paper3d`` works too.

    Returns:
        dict with ``C1``, ``C2``, ``eta_engage = C2/C1`` (the throttle of the steady
        engagement), ``eta_focus_node = 0.8 C2/C1`` (the focus-node transition) and
        ``V_max = sqrt(2 Tm / (rho S CD))`` (m/s): Python floats when every input is a
        scalar, else arrays broadcast like ``p``.
    """
    p = {**{k: spec.default for k, spec in TABLE1.items()}, **(p or {})}
    C1 = p["Tm"] / (p["m"] * p["a"] * p["omega"] ** 2)
    C2 = p["rho"] * p["a"] * p["S"] * p["CD"] / (2.0 * p["m"])
    V_max = (2.0 * p["Tm"] / (p["rho"] * p["S"] * p["CD"])) ** 0.5
    out = {"C1": C1, "C2": C2, "eta_engage": C2 / C1, "eta_focus_node": 0.8 * C2 / C1,
           "V_max": V_max}
    if all(isinstance(v, (int, float)) for v in p.values()):
        return {k: float(v) for k, v in out.items()}
    return out


# --- 2-D kinematic model (Eq. 3 & 5) -------------------------------------------------------
def _f2d_regular(x, p):
    r, phi = x[0], x[1]
    return jnp.stack([jnp.sin(phi) - p["k"], jnp.cos(phi) - r])


def _eq2d(p):
    k = p["k"]
    return jnp.stack([jnp.sqrt(1.0 - k**2), jnp.arcsin(k)])


paper2d = Model(
    "paper2d",
    None,
    ("r", "phi"),
    {"k": Param(0.5, "-", "speed ratio V/(a omega)")},
    domain=lambda x, p: x[0],
    f_regular=_f2d_regular,
    singular=("phi",),
    equilibrium=_eq2d,
    guess=(0.9, 0.5),
    state_units=("-", "rad"),
    time="psi",
    description="pure pursuit of a target on a circle, rotating frame (paper Eq. 3 & 5)",
    levels=("k=1",),
    periodic={"phi": 2 * math.pi},
    check=False,  # its shapes are checked by the tests
)


# --- 3-D model with speed dynamics (Eq. 13) ------------------------------------------------
def _f3d_regular(x, p):
    r, phi, k = x[0], x[1], x[2]
    c = constants(p)
    return jnp.stack([jnp.sin(phi) - k, jnp.cos(phi) - r, p["eta"] * c["C1"] - c["C2"] * k**2])


def _eq3d(p):
    c = constants(p)
    k = jnp.sqrt(p["eta"] * c["C1"] / c["C2"])
    return jnp.stack([jnp.sqrt(1.0 - k**2), jnp.arcsin(k), k])


paper3d = Model(
    "paper3d",
    None,
    ("r", "phi", "k"),
    {"eta": _ETA, **TABLE1},
    domain=lambda x, p: x[0],
    f_regular=_f3d_regular,
    singular=("phi",),
    equilibrium=_eq3d,
    guess=(0.7, 0.7, 0.7),
    state_units=("-", "rad", "-"),
    time="psi",
    description="pure pursuit with speed dynamics m dV/dt = eta Tm - D, rotating frame (Eq. 13)",
    derived=constants,
    levels=("k=1",),
    periodic={"phi": 2 * math.pi},
    check=False,  # its shapes are checked by the tests
)


# --- real-time (dimensional) forms ---------------------------------------------------------
def _f2d_rt_regular(x, p):
    R, phi = x[0], x[1]
    aw = p["a"] * p["omega"]
    return jnp.stack([aw * jnp.sin(phi) - p["k"] * aw, aw * jnp.cos(phi) - p["omega"] * R])


def _eq2d_rt(p):
    k = p["k"]
    return jnp.stack([p["a"] * jnp.sqrt(1.0 - k**2), jnp.arcsin(k)])


paper2d_rt = Model(
    "paper2d_rt",
    None,
    ("R", "phi"),
    {"k": Param(0.5, "-", "speed ratio V/(a omega)"), "a": TABLE1["a"], "omega": TABLE1["omega"]},
    domain=lambda x, p: x[0],
    f_regular=_f2d_rt_regular,
    singular=("phi",),
    equilibrium=_eq2d_rt,
    guess=(90.0, 0.5),
    state_units=("m", "rad"),
    time="t",
    description="paper2d in real time: dR/dt = a w sin(phi) - V, dphi/dt = a w cos(phi)/R - w",
    levels=("k=1",),
    periodic={"phi": 2 * math.pi},
    check=False,  # its shapes are checked by the tests
)


def _f3d_rt_regular(x, p):
    R, phi, V = x[0], x[1], x[2]
    aw = p["a"] * p["omega"]
    drag = 0.5 * p["rho"] * V**2 * p["S"] * p["CD"]
    return jnp.stack(
        [
            aw * jnp.sin(phi) - V,
            aw * jnp.cos(phi) - p["omega"] * R,
            (p["eta"] * p["Tm"] - drag) / p["m"],
        ]
    )


def _eq3d_rt(p):
    c = constants(p)
    k = jnp.sqrt(p["eta"] * c["C1"] / c["C2"])
    return jnp.stack([p["a"] * jnp.sqrt(1.0 - k**2), jnp.arcsin(k), k * p["a"] * p["omega"]])


paper3d_rt = Model(
    "paper3d_rt",
    None,
    ("R", "phi", "V"),
    {"eta": _ETA, **TABLE1},
    domain=lambda x, p: x[0],
    f_regular=_f3d_rt_regular,
    singular=("phi",),
    equilibrium=_eq3d_rt,
    guess=(70.0, 0.7, 70.0),
    state_units=("m", "rad", "m/s"),
    time="t",
    description="paper3d in real time: states R [m], phi [rad], V [m/s]; time in s",
    derived=constants,
    levels=("V=a*omega",),
    periodic={"phi": 2 * math.pi},
    check=False,  # its shapes are checked by the tests
)
