"""A user-defined model end to end: a pursuer whose thrust follows the throttle with a
first-order lag, taken through continuation, a sweep and an ensemble.

    python scripts/custom_model.py [--out DIR] [--quick]

States (rotating, nondimensional frame): r = R/a, phi, k = V/(a omega) and the thrust
fraction tau, with tau' = (eta - tau) / T_lag (T_lag in units of 1/omega). The steady
states are the paper's with tau = eta, so the engagement throttle is still C2/C1: the
script checks that, then sweeps a small (a, omega) grid and integrates an ensemble of
pursuits from the pond centre.
"""

import argparse
import math
import pathlib

import jax
import jax.numpy as jnp
import numpy as np

import jaxpursuit as jp
from jaxpursuit import simulate as sim
from jaxpursuit.plot import bifurcation_diagram

jax.config.update("jax_enable_x64", True)  # jaxpursuit computes in float64


def f(x, p):
    """The vector field: any pure JAX function of the state vector and parameter dict."""
    r, phi, k, tau = x
    c = jp.constants(p)  # C1 = Tm/(m a w^2), C2 = rho a S CD/(2m) of the paper
    return jnp.stack([jnp.sin(phi) - k, jnp.cos(phi) / r - 1.0,
                      tau * c["C1"] - c["C2"] * k**2, (p["eta"] - tau) / p["T_lag"]])


def f_regular(x, p):
    """The same zero set with the singular component multiplied by r (smooth at r = 0)."""
    r, phi, k, tau = x
    c = jp.constants(p)
    return jnp.stack([jnp.sin(phi) - k, jnp.cos(phi) - r,
                      tau * c["C1"] - c["C2"] * k**2, (p["eta"] - tau) / p["T_lag"]])


def equilibrium(p):
    c = jp.constants(p)
    k = jnp.sqrt(p["eta"] * c["C1"] / c["C2"])
    return jnp.stack([jnp.sqrt(1 - k**2), jnp.arcsin(k), k, p["eta"]])


MODEL = jp.register(jp.Model(
    "thrust_lag", f, ("r", "phi", "k", "tau"),
    {"eta": jp.Param(0.5, "-", "throttle", lower=0.0),
     "T_lag": jp.Param(2.0, "1/omega", "thrust time constant", lower=0.0, lower_open=True),
     **jp.TABLE1},
    domain=lambda x, p: x[0], f_regular=f_regular, equilibrium=equilibrium,
    guess=(0.7, 0.7, 0.7, 0.5), state_units=("-", "rad", "-", "-"), time="psi",
    description="paper3d with a first-order thrust lag", levels=("k=1",),
    periodic={"phi": 2 * math.pi},
))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/custom_model")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    # 1. continuation in the throttle, Table 1 aircraft, a = 100 m, omega = 1 rad/s
    b = jp.continuation(MODEL, 0.3, 1.0, param="eta")
    eng = b.events_of("boundary")[0]["param"]
    print(f"{b.message}\n  engagement at eta = {eng:.12f} (C2/C1 = 0.650135524393)")
    assert abs(eng - 0.6501355243929856) < 1e-10
    if not args.quick:
        bifurcation_diagram(b, model=MODEL, path=out / "branch.png", states=["r", "k", "tau"])

    # 2. a sweep over target circles: eta_min = rho S CD (a w)^2 / (2 Tm) as for paper3d
    n = 4 if args.quick else 32
    ds = jp.sweep(MODEL, "eta", 1e-6, 1.0, {"a": np.geomspace(50, 1000, n),
                                             "omega": np.geomspace(0.05, 1.5, n)},
                  log=("a", "omega"), progress=not args.quick)
    ref = 1.225 * 37.16 * 0.1423 * (ds.a.values[:, None] * ds.omega.values[None, :]) ** 2 \
        / (2 * 49817.6)
    ok = np.isfinite(ds.eta_min.values)
    err = np.max(np.abs(ds.eta_min.values[ok] - ref[ok]) / ref[ok])
    print(f"  sweep: {ok.sum()} engageable circles of {ok.size}, max rel error {err:.1e}")
    assert err < 1e-8

    # 3. an ensemble of pursuits from the pond centre at three throttles
    etas = np.array([0.5, 0.7, 0.9])
    e = sim.ensemble(MODEL, np.tile([1.0, 0.0, 0.0, 0.0], (3, 1)), params={"eta": etas},
                     t1=400.0, r_capture=0.01)
    print("  ensemble:", dict(zip(etas.tolist(), e.status_names)), "capture psi:",
          np.round(np.asarray(e.event_t), 3))
    assert list(e.status_names[1:]) == ["captured", "captured"]
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
