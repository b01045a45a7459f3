"""A model of your own, for the README's five-minute tour: the paper's pursuer with a
drag coefficient that rises with Mach number, CD(V) = CD0 (1 + cM (V / a_sound)^2).

Use it from the command line as ``--model docs/tour/dragrise.py:MODEL``. The engagement
throttle has a closed form to check against: at engagement V = a omega (k = 1), so
eta_min = rho S CD0 (1 + cM (a omega / a_sound)^2) (a omega)^2 / (2 Tm).
"""

import math

import jax
import jax.numpy as jnp

import jaxpursuit as jp

jax.config.update("jax_enable_x64", True)  # jaxpursuit computes in float64


def f_regular(x, p):
    """Rotating nondimensional frame (psi = omega t): r = R/a, phi, k = V/(a omega). The
    field with its singular rate multiplied by r, r phi' = cos(phi) - r (smooth at r = 0);
    singular=("phi",) below makes the model's field phi' = cos(phi) / r - 1 from it."""
    r, phi, k = x[0], x[1], x[2]
    aw = p["a"] * p["omega"]
    cd = p["CD0"] * (1.0 + p["cM"] * (k * aw / p["a_sound"]) ** 2)
    C1 = p["Tm"] / (p["m"] * p["a"] * p["omega"] ** 2)       # thrust, nondimensional
    C2 = p["rho"] * p["a"] * p["S"] * cd / (2.0 * p["m"])     # drag, nondimensional
    return jnp.stack([jnp.sin(phi) - k, jnp.cos(phi) - r, p["eta"] * C1 - C2 * k**2])


def equilibrium(p):
    """The closed-form equilibrium (a start point for continuation): k^2 solves the
    quadratic eta C1 = C2 (1 + cM (k a w / a_sound)^2) k^2; r = sqrt(1 - k^2), sin phi = k."""
    aw = p["a"] * p["omega"]
    C1 = p["Tm"] / (p["m"] * p["a"] * p["omega"] ** 2)
    C2 = p["rho"] * p["a"] * p["S"] * p["CD0"] / (2.0 * p["m"])
    beta = p["cM"] * (aw / p["a_sound"]) ** 2
    u = 2.0 * p["eta"] * C1 / (C2 + jnp.sqrt(C2**2 + 4.0 * C2 * beta * p["eta"] * C1))
    k = jnp.sqrt(u)
    return jnp.stack([jnp.sqrt(1.0 - u), jnp.arcsin(k), k])   # NaN past engagement (k > 1)


MODEL = jp.Model(
    "dragrise", None, ("r", "phi", "k"),
    {"eta": jp.Param(0.5, "-", "throttle T/Tm", lower=0.0),
     **jp.TABLE1,
     "CD0": jp.Param(0.1423, "-", "low-speed drag coefficient", lower=0.0),
     "cM": jp.Param(0.5, "-", "drag rise: CD = CD0 (1 + cM M^2)", lower=0.0),
     "a_sound": jp.Param(340.29, "m/s", "speed of sound", lower=0.0, lower_open=True)},
    domain=lambda x, p: x[0],          # pure pursuit is singular at r = 0 (engagement)
    f_regular=f_regular, singular=("phi",),  # the field: phi' = (cos(phi) - r) / r
    equilibrium=equilibrium,           # start points for continuation (else: guess)
    guess=(0.99, 0.01, 0.01),
    state_units=("-", "rad", "-"), time="psi",
    description="pure pursuit with Mach-dependent drag (README tour)",
    levels=("k=1",),                   # engagement: the speed ratio reaches 1
    periodic={"phi": 2 * math.pi},
)


def eta_min(a, omega, p=None):
    """The closed-form engagement throttle (for checking)."""
    p = {**MODEL.defaults(), **(p or {})}
    aw = a * omega
    cd = p["CD0"] * (1.0 + p["cM"] * (aw / p["a_sound"]) ** 2)
    return p["rho"] * p["S"] * cd * aw**2 / (2.0 * p["Tm"])
