"""The reachable engagement set of the Table 1 aircraft over (a, omega): the paper's drag and
the real drag polar side by side.

    python scripts/reachable_set.py [--out DIR] [--quick] [--n 48]

The paper's drag (constant C_D) makes the minimal engaging throttle depend on a*omega only,
eta_min = (a omega / V_max)^2; with the drag polar C_D = C_D0 + K (C_L - C_L0)^2 and the
load factor of the turn the reachable set is a band of the (a, omega) plane, bounded by the
sustained-turn thrust limit and by stall. One sweep per parameter set of ``aero3d``
(``paper``, ``textbook``, ``F18-SA``), all three through one compiled kernel; each grid
point's branch is continued in the throttle and its engagement refined onto r = 0.

Every grid point's binding limit (none / thrust / stall / structure) is compared with the
closed forms; ``--quick`` (CI) sweeps F18-SA on an 8 x 16 grid through (1000 m, 0.1 rad/s)
(the grid of tests/models, so a test session compiles the kernel once) and checks eta_min
there against the reference value of docs/reference-values.md (0.68683838).

To study your own aircraft, change the parameter set (``jaxpursuit.models.aero``'s
PARAMETER_SETS, or ``params=`` of ``reachable_sets``) or the grid below.
"""

import argparse
import pathlib

import jax
import numpy as np

from jaxpursuit.models import aero
from jaxpursuit.plot.aero import reachable_set_figure
from jaxpursuit.reachable import limits
from jaxpursuit.reachable.aircraft import reachable_sets

jax.config.update("jax_enable_x64", True)  # jaxpursuit computes in float64

# docs/reference-values.md: eta_min at (1000 m, 0.1 rad/s), F18-SA
ORACLE_F18_1000 = 0.68683838


def closed_form_labels(set_name, a, w, available=1.0):
    """The binding limit from the closed forms: 0 none, 1 thrust, 2 stall, 3 structure."""
    e = limits.steady_engagement(a, w, set_name=set_name)
    p = aero.aircraft_values(set_name)
    return np.where(e["eta_min"] > available, 1,
                    np.where(e["CL_req"] > p["CLmax"], 2,
                             np.where(e["n_req"] > p["n_max"], 3, 0)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/reachable_set")
    ap.add_argument("--quick", action="store_true", help="F18-SA on 8 x 16 points; one check")
    ap.add_argument("--n", type=int, default=48, help="grid points per axis")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.quick:
        a = 1000.0 * 10 ** (np.arange(-3, 5) * 0.2)  # through a = 1000 m
        w = 0.1 * 10 ** (np.arange(-10, 6) * 0.07)  # through omega = 0.1 rad/s
        sets = ("F18-SA",)
    else:
        a, w = np.geomspace(50.0, 2e4, args.n), np.geomspace(3e-3, 3.0, args.n)
        sets = ("paper", "textbook", "F18-SA")
    # 128 grid points per compiled batch: all sets (and the tests) share one kernel
    datasets = reachable_sets(a, w, sets=sets, out_dir=out, chunk=128,
                              progress=not args.quick)
    A, W = np.meshgrid(a, w, indexing="ij")
    for name, ds in datasets.items():
        b = ds["binding"].values
        agree = np.mean(b == closed_form_labels(name, A, W))
        em = ds["eta_min"].values
        ref = limits.steady_engagement(A, W, set_name=name)["eta_min"]
        ok = np.isfinite(em)
        err = np.max(np.abs(em[ok] / ref[ok] - 1)) if ok.any() else float("nan")
        print(f"{name:>8}: {np.sum(b == 0)} of {b.size} points engageable, "
              f"{np.sum(b == 2)} stall-limited, {np.sum(b == 3)} structure-limited; "
              f"binding limit = closed form at {100 * agree:.1f}% of the points; "
              f"eta_min within {err:.1e} of the closed form")
    if args.quick:
        got = float(datasets["F18-SA"]["eta_min"].sel(a=1000.0, omega=0.1))
        print(f"F18-SA eta_min at (1000 m, 0.1 rad/s) = {got:.8f} "
              f"(reference {ORACLE_F18_1000:.8f})")
        assert abs(got / ORACLE_F18_1000 - 1) < 1e-8
    else:
        p = aero.aircraft_values("textbook")
        print(f"textbook closed forms: a_min = {limits.a_min(p):.2f} m, "
              f"omega_max = {limits.omega_max(p):.5f} rad/s, stall curve for a > "
              f"{limits.stall_a_min(p):.1f} m")
    png = out / "reachable_set.png"
    reachable_set_figure(datasets, png)
    print(f"wrote {png} and {', '.join(f'reachable_{s}.nc' for s in datasets)} in {out}")


if __name__ == "__main__":
    main()
