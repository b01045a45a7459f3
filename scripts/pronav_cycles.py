"""A slow pursuer on proportional navigation circles the target forever: neutral cycles.

    python scripts/pronav_cycles.py [--out DIR]

``pronav`` (``chi' = N gamma'``, speed ratio ``k``) in the target's rotating frame has no
steady states for ``N != 1``. Started at the pond centre heading at the target, it captures
when it is fast enough (``k >= 0.75`` at ``N >= 3``) and never does otherwise. The script
shows why: the motion it falls into is a cycle (or a torus about one) on which the look
angle ``eps`` winds, found from the simulated orbit by :func:`jaxpursuit.cycles.from_orbit`
(angles compared modulo 2 pi) and continued in ``k``. Two checks against closed forms:
``eps - (N - 1) (phi + psi)`` is constant along every orbit, so a cycle on which ``eps``
turns ``n`` times and ``phi`` not at all has the period ``2 pi n / (N - 1)``; the model is
reversible, so the cycles are neutral (every multiplier on the unit circle).
"""

import argparse
import pathlib

import jax
import numpy as np

from jaxpursuit import Settings, cycles
from jaxpursuit import simulate as sim
from jaxpursuit.plot import style

jax.config.update("jax_enable_x64", True)  # jaxpursuit computes in float64

CENTRE = {"r": 1.0, "phi": 0.0, "eps": 0.0}


def capture_scan():
    """From the pond centre: which (k, N) capture within psi = 2000."""
    ks, Ns = np.linspace(0.1, 0.95, 18), np.array([1.5, 2.0, 3.0, 4.0, 5.0])
    K, N = (a.ravel() for a in np.meshgrid(ks, Ns, indexing="ij"))
    x0 = {s: np.full(K.size, v) for s, v in CENTRE.items()}
    e = sim.ensemble("pronav", x0, t1=2000.0, params={"k": K, "N": N}, r_capture=1e-4,
                     rtol=1e-10, atol=1e-12, max_steps=200000)
    cap = np.array([s == "captured" for s in e.status_names])
    for n in Ns:
        hit = K[(N == n) & cap]
        print(f"  N = {n:g}: captures for k >= {hit.min():.3f}" if hit.size
              else f"  N = {n:g}: no capture for k <= {ks.max():.2f}")
    return K, N, cap


def cycle_from_centre(k, N, steps, span):
    """The cycle the pursuer started at the pond centre is on, and its family in k."""
    g = cycles.from_orbit("pronav", "k", k, CENTRE, params={"N": N}, span=span)
    cb = cycles.continue_cycles("pronav", "k", g, k + 0.1, steps=steps,
                                settings=Settings(ds=0.02, ds_max=0.05, max_steps=12))
    n = g.winding.get("eps", 0) - (N - 1) * g.winding.get("phi", 0)
    T = 2 * np.pi * n / (N - 1)
    err = float(np.max(np.abs(cb.period - T)))
    mod = float(np.max(np.abs(np.abs(cb.multipliers) - 1.0)))
    print(f"  N = {N:g}, k = {k:g} to {cb.param[-1]:.3g}: {cb.status}; eps turns "
          f"{g.winding.get('eps', 0)} times, period {cb.period[0]:.10f} = 2 pi {n:g}/{N - 1:g} "
          f"(to {err:.1e}); every multiplier on the unit circle to {mod:.1e}; "
          f"r in [{cb.state_min[0, 0]:.4f}, {cb.state_max[0, 0]:.4f}]")
    assert cb.status == "reached_end" and err < 1e-8 and mod < 1e-8 and cb.neutral.all()
    return cb


def orbit(cb, N, samples=1500):
    """One period of the first cycle, saved at ``samples`` points."""
    ts = np.linspace(0.0, cb.period[0], samples)
    e = sim.ensemble("pronav", cb.x0[:1], t1=float(cb.period[0]), save_ts=ts,
                     params={"k": float(cb.param[0]), "N": N}, rtol=1e-12, atol=1e-12,
                     max_steps=100000)
    return ts, np.asarray(e.ys[0])


@style.styled
def figure(path, runs):
    """(a) the pursuer's path in the inertial frame over one period of the N = 2 cycle;
    (b) the range over one period of each cycle."""
    import matplotlib.pyplot as plt

    C = style.COLORS
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(style.TWO_COLUMN, 3.0),
                                 gridspec_kw={"width_ratios": [1, 1.6]})
    (ts, xs, label, _), colors = runs[0], (C["blue"], C["vermillion"])
    fr = sim.inertial_frame("pronav", ts, xs, {})
    th = np.linspace(0, 2 * np.pi, 200)
    ax.plot(np.cos(th), np.sin(th), color=C["grey"], lw=1.0, label="target's circle")
    ax.plot(*fr["pursuer"].T, color=colors[0], lw=1.3, label="pursuer, one period")
    ax.plot(*fr["pursuer"][0], "o", color=colors[0], ms=4, ls="none",
            label="pursuer at psi = 0 (the pond centre)")
    ax.plot(*fr["target"][0], "s", color=C["black"], ms=4, ls="none",
            label="target at psi = 0")
    ax.set_aspect("equal")
    ax.set_xlabel("x / a")
    ax.set_ylabel("y / a")
    ax.set_title(f"(a) {label}", fontsize="medium")
    for (t, x, lab, _), c in zip(runs, colors):
        bx.plot(t / (2 * np.pi), x[:, 0], color=c, lw=1.1, label=lab)
    bx.set_xlabel("psi / 2 pi (target laps)")
    bx.set_ylabel("range r = R / a")
    bx.set_title("(b) the range over one period of each cycle", fontsize="medium")
    bx.set_ylim(bottom=0)
    handles = ax.get_legend_handles_labels()[0] + bx.get_legend_handles_labels()[0]
    style.legend_below(fig, handles, ncol=2)
    style.save(fig, path)
    print(f"wrote {path}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="docs/figures", help="folder for the figure")
    args = ap.parse_args()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print("from the pond centre, heading at the target (psi up to 2000):")
    capture_scan()
    print("the cycles the non-capturing pursuers are on:")
    runs = []
    for k, N, steps, span in ((0.5, 2.0, 200, 50.0), (0.3, 4.0, 2000, 200.0)):
        cb = cycle_from_centre(k, N, steps, span)
        ts, xs = orbit(cb, N)
        runs.append((ts, xs, f"N = {N:g}, k = {k:g}", cb))
        if N == 2.0:  # the inertial path: a circle of radius k a / 2, flown twice a lap
            P = sim.inertial_frame("pronav", ts, xs, {})["pursuer"]
            c = 0.5 * (P.min(0) + P.max(0))
            dev = float(np.max(np.abs(np.linalg.norm(P - c, axis=1) - k / 2)))
            print(f"  N = 2: the pursuer flies a circle of radius k a / 2 = {k / 2:g} a "
                  f"about ({c[0]:.3g}, {c[1]:.3g}) a, to {dev:.1e}")
            assert dev < 1e-6, dev
    figure(out / "pronav_cycles.png", runs)


if __name__ == "__main__":
    main()
