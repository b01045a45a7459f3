"""How the reachable set moves with maximum thrust and drag coefficient.

    python scripts/design_tradeoff.py [--out DIR] [--quick] [--a 300] [--omega 0.4]

A grid over aircraft parameters (Tm, CD) for one target circle: the minimal engaging
throttle eta_min(Tm, CD) and whether the circle can be engaged at all (eta_min <= 1).
With the paper's drag model eta_min = rho S CD (a omega)^2 / (2 Tm): the script checks
that and prints the elasticities d ln eta_min / d ln Tm = -1, d ln eta_min / d ln CD = +1
estimated from the grid, and the same elasticities exactly by the implicit function
theorem (jaxpursuit.curves.sensitivity) at a mid design.
"""

import argparse
import pathlib

import jax
import numpy as np

import jaxpursuit as jp
from jaxpursuit.plot.maps import reachable_heatmap

jax.config.update("jax_enable_x64", True)  # jaxpursuit computes in float64


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/design_tradeoff")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--a", type=float, default=300.0, help="target circle radius [m]")
    ap.add_argument("--omega", type=float, default=0.4, help="target angular speed [rad/s]")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    n = 8 if args.quick else 48
    Tm = np.geomspace(20e3, 150e3, n)       # maximum thrust [N]
    CD = np.geomspace(0.05, 0.4, n)         # drag coefficient [-]
    ds = jp.sweep("paper3d", "eta", 1e-6, 1.0, {"Tm": Tm, "CD": CD},
                  params={"a": args.a, "omega": args.omega}, log=("Tm", "CD"),
                  progress=not args.quick)
    ds.to_netcdf(out / "design_tradeoff.nc", engine="scipy")
    em = ds["eta_min"].values
    ref = 1.225 * 37.16 * CD[None, :] * (args.a * args.omega) ** 2 / (2 * Tm[:, None])
    ok = np.isfinite(em)
    err = np.max(np.abs(em[ok] - ref[ok]) / ref[ok])
    print(f"eta_min against the closed form: max relative error {err:.1e} "
          f"over {ok.sum()} engageable designs")
    assert err < 1e-8
    le = np.log(em)
    dT = np.nanmedian(np.diff(le, axis=0) / np.diff(np.log(Tm))[:, None])
    dC = np.nanmedian(np.diff(le, axis=1) / np.diff(np.log(CD))[None, :])
    print(f"elasticities from the grid: d ln eta_min/d ln Tm = {dT:.6f}, "
          f"d ln eta_min/d ln CD = {dC:.6f}")
    # the same elasticities exactly, by the implicit function theorem at the refined
    # engagement (jaxpursuit.curves.sensitivity: no grid, one small solve), for a mid design
    from jaxpursuit.curves import sensitivity

    mid = {"a": args.a, "omega": args.omega, "Tm": float(Tm[n // 2]), "CD": float(CD[n // 2])}
    S = sensitivity("paper3d", mid, ["Tm", "CD", "m", "S"])
    el = {r["name"]: r["elasticity"] for r in S["rows"]}
    print("elasticities by the implicit function theorem at Tm = {Tm:.0f} N, CD = {CD:.3f}: "
          .format(**mid) + ", ".join(f"{k} {v:+.10f}" for k, v in el.items()))
    assert abs(el["Tm"] + 1) < 1e-10 and abs(el["CD"] - 1) < 1e-10 and abs(el["m"]) < 1e-10
    reachable_heatmap(ds, out / "design_tradeoff.png", x="Tm", y="CD",
                      title=f"throttle to engage the circle a={args.a:g} m, "
                      f"ω={args.omega:g} rad/s")
    print(f"wrote {out}/design_tradeoff.nc, {out}/design_tradeoff.png")


if __name__ == "__main__":
    main()
