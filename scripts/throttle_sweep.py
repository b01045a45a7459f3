"""Equilibria, stability and type over an (a, omega, eta) grid, sliced as the paper's
Figs. 7-8 for several target circles.

    python scripts/throttle_sweep.py [--out DIR] [--quick]

One batched sweep: for every circle (a, omega) the branch is continued in the throttle and
the equilibrium, its eigenvalues and its type are recorded at each throttle of the
(a, omega, eta) grid. The figure shows r, phi and k against eta for each circle, solid
where stable, with the focus/node throttle marked.
"""

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import jax  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import jaxpursuit as jp  # noqa: E402

jax.config.update("jax_enable_x64", True)  # jaxpursuit computes in float64


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/throttle_sweep")
    ap.add_argument("--quick", action="store_true", help="a small grid; checks one number")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    circles_a = np.array([100.0, 300.0, 1000.0])      # target circle radius [m]
    circles_w = np.array([0.3, 1.0]) if not args.quick else np.array([1.0])  # [rad/s]
    etas = np.linspace(0.02, 1.0, 12 if args.quick else 50)
    ds = jp.sweep("paper3d", "eta", 1e-6, 1.0, {"a": circles_a, "omega": circles_w},
                  record=etas, progress=not args.quick)
    ds.to_netcdf(out / "throttle_sweep.nc", engine="scipy")

    # check one number against the closed form: k = sqrt(eta C1 / C2) on the stable branch
    c = jp.constants(jp.paper3d.parameters(a=100.0, omega=1.0))
    j = int(np.argmin(np.abs(etas - 0.5)))
    k = float(ds["k"].sel(a=100.0, omega=1.0).isel(eta_rec=j))
    k_ref = float(np.sqrt(etas[j] * c["C1"] / c["C2"]))
    print(f"k at eta = {etas[j]:.4f}, (a, omega) = (100 m, 1 rad/s): {k:.12f} "
          f"(closed form {k_ref:.12f})")
    assert abs(k - k_ref) < 1e-10

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for a in circles_a:
        for w in circles_w:
            sl = ds.sel(a=a, omega=w)
            st = sl["n_unstable"].values == 0
            for ax, s in zip(axes, ("r", "phi", "k")):
                y = sl[s].values
                (ln,) = ax.plot(etas[st], y[st], "-", label=f"a={a:g} m, ω={w:g} rad/s")
                fn = float(sl["eta_focus_node"])
                if np.isfinite(fn):
                    ax.axvline(fn, color=ln.get_color(), lw=0.6, ls=":")
    for ax, s, u in zip(axes, ("r", "phi", "k"), ("-", "rad", "-")):
        ax.set_xlabel("eta [-]")
        ax.set_ylabel(f"{s} [{u}]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("stable equilibria against throttle (dotted: focus→node throttle)")
    fig.tight_layout()
    fig.savefig(out / "throttle_sweep.png", dpi=120)
    print(f"wrote {out}/throttle_sweep.nc, {out}/throttle_sweep.png")


if __name__ == "__main__":
    main()
