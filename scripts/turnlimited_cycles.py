"""A turn-limited pursuer that circles instead of closing in: stable cycles from a Hopf point.

    python scripts/turnlimited_cycles.py [--out DIR]

``turnlimited`` (feedback-only steering, ``Kg = 0.2066 1/s``) chases a target on a circle of
``a = 2000 m`` at ``omega = 0.05 rad/s``. Its branch of steady states in the throttle has a
supercritical Hopf point at ``eta = 0.97944``, where the other eigenvalues are stable. The
script finds it, continues the cycles born there (stable down to a Neimark-Sacker point),
checks one stable cycle by integrating it with the ensemble integrator (another method than
the shooting's RK8 steps), shows that a pursuer started on it never captures while one
started at the pond centre (at the same speed, heading at the target) does, and draws
both. At ``Kg = 0.1452`` the same circle has a subcritical Hopf point: its unstable
cycles turn back at a fold of cycles into stable ones (printed and checked, no figure).
"""

import argparse
import pathlib

import jax
import jax.numpy as jnp
import numpy as np

import jaxpursuit as jp
from jaxpursuit import curves, cycles
from jaxpursuit import simulate as sim
from jaxpursuit.plot import cycle_diagram, style
from jaxpursuit.plot.history import history_plot

jax.config.update("jax_enable_x64", True)  # jaxpursuit computes in float64

PARAMS = {"a": 2000.0, "omega": 0.05, "ff": 0.0, "Kg": 0.2066}


def supercritical_hopf(m, b):
    """The Hopf points at reachable throttle (eta <= 1) whose other eigenvalues are stable
    and whose first Lyapunov coefficient is negative: stable cycles are born there."""
    out = []
    for h in b.events_of("hopf"):
        lam = np.array([complex(*z) for z in h["eigenvalues"]])
        others = np.delete(lam, np.argsort(np.abs(lam.real))[:2])
        if h["param"] > 1.0 or np.any(others.real >= 0):
            continue
        q = m.parameters({**PARAMS, "eta": h["param"]})
        x = jnp.asarray([h["state"][s] for s in m.states])
        l1 = float(curves.lyapunov1(lambda z, q=q: m.f(z, q), x))
        if l1 < 0:
            out.append((h, l1))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/turnlimited_cycles")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    m = jp.get_model("turnlimited")

    eq = jp.continuation(m, 0.66, 3.0, param="eta", params=PARAMS, direction="both",
                         bounds=(0.0, 3.0), settings=jp.Settings(max_steps=512), throw=True)
    (h, l1), = supercritical_hopf(m, eq)
    print(f"supercritical Hopf at eta = {h['param']:.8f}, first Lyapunov coefficient {l1:.4g}")
    g = cycles.from_hopf(m, "eta", h, params=PARAMS, step=1e-4)
    cb = cycles.continue_cycles(m, "eta", g, 0.97, steps=400, bounds=(0.97, 1.0),
                                settings=jp.Settings(max_steps=128, ds=1e-4, ds_max=0.01))
    ns = [e["param"] for e in cb.neimark_sackers]
    stable = np.flatnonzero(cb.stable)
    print(f"{len(cb.param)} cycles over eta in [{cb.param.min():.6f}, {cb.param.max():.6f}] "
          f"({cb.status}); stable: {len(stable)}, down to the Neimark-Sacker point at eta = "
          + ", ".join(f"{v:.6f}" for v in ns))

    # one stable cycle, integrated by the ensemble integrator (tsit5, rtol 1e-12): it
    # returns to its start after one period, stays uncaptured, in the same range of r
    i = stable[len(stable) // 2]
    eta, T, x0 = float(cb.param[i]), float(cb.period[i]), cb.x0[i]
    p = {**PARAMS, "eta": eta}
    one = sim.ensemble(m, x0, t1=T, params=p, rtol=1e-12, atol=1e-12, throw=True)
    gap = float(np.max(np.abs(np.asarray(one.x_final[0]) - x0)))
    n_per = 20
    on = sim.simulate(m, x0, t1=n_per * T, params=p, r_capture=1e-3, n_save=4001, rtol=1e-10)
    # the pond centre, at the cycle's speed, heading at the target
    centre = {"r": 1.0, "phi": 0.0, "k": float(np.mean(x0[2])), "eps": 0.0}
    off = sim.simulate(m, centre, t1=n_per * T, params=p, r_capture=1e-3, n_save=4001,
                       rtol=1e-10)
    r_on = on.x[:, 0]
    print(f"cycle at eta = {eta:.6f}: period {T:.6f} (psi; {T / PARAMS['omega']:.1f} s), "
          f"multipliers |mu| = {', '.join(f'{abs(z):.6f}' for z in cb.multipliers[i])}")
    print(f"integrated over one period it returns to its start within {gap:.1e}; over "
          f"{n_per} periods it is {on.status_name} with r in [{r_on.min():.6f}, "
          f"{r_on.max():.6f}] (the cycle: [{cb.state_min[i, 0]:.6f}, {cb.state_max[i, 0]:.6f}])")
    print(f"from the pond centre (k = {centre['k']:.4f}, heading at the target) at the same "
          f"throttle: {off.status_name} at psi = "
          f"{off.t_final:.3f} ({off.t_final / PARAMS['omega']:.1f} s)")
    assert gap < 1e-6 and on.status_name == "finished" and off.status_name == "captured"
    assert abs(r_on.min() - cb.state_min[i, 0]) < 1e-3
    assert abs(r_on.max() - cb.state_max[i, 0]) < 1e-3

    # the steady states through the Hopf point, resolved finely over the window (other
    # branches of steady states pass the same r there, at other look angles), and the
    # cycles' range of r, as in every cycle diagram of the package
    lo, hi = 0.9765, 0.9815
    near = jp.continuation(m, h["param"], hi, param="eta", params=PARAMS, x0=h["state"],
                           direction="both", bounds=(lo, hi), throw=True,
                           settings=jp.Settings(ds=1e-4, ds_max=2e-4))
    title = "turnlimited, feedback only, Kg = 0.2066 1/s, a = 2000 m, omega = 0.05 rad/s"
    fig = cycle_diagram(near, cb, "r", model=m, title=title,
                        names=["cycles born at the Hopf point"])
    fig.axes[0].axvline(eta, color=style.COLORS["orange"], lw=0.8)
    style.save(fig, out / "turnlimited_cycles.png")
    history_plot(on, path=out / "turnlimited_circling.png",
                 title=f"turnlimited at eta = {eta:.6f}, started on the stable cycle: "
                 f"{n_per} periods ({n_per * T / PARAMS['omega']:.0f} s) without capture")
    print(f"wrote {out / 'turnlimited_cycles.png'}, {out / 'turnlimited_circling.png'}")
    subcritical(m)


def subcritical(m):
    """The subcritical Hopf point of the same circle at ``Kg = 0.1452``: its unstable cycles
    (started a step of 1e-6 from the point: the normal-form radius grows fast with the
    step) turn back at a fold of cycles and come back as stable cycles below the Hopf
    point."""
    p = {**PARAMS, "Kg": 0.1452}
    eq = jp.continuation(m, 0.66, 3.0, param="eta", params=p, direction="both",
                         bounds=(0.0, 3.0), settings=jp.Settings(max_steps=512), throw=True)
    h = min(eq.events_of("hopf"), key=lambda e: abs(e["param"] - 0.97749))
    x = jnp.asarray([h["state"][s] for s in m.states])
    q = m.parameters({**p, "eta": h["param"]})
    l1 = float(curves.lyapunov1(lambda z: m.f(z, q), x))
    g = cycles.from_hopf(m, "eta", h, params=p, step=1e-6)
    cb = cycles.continue_cycles(m, "eta", g, 1.0, steps=400, bounds=(0.97, 1.0),
                                settings=jp.Settings(max_steps=300, ds=1e-5, ds_max=0.002))
    (fold,) = cb.folds
    i_fold = int(np.argmax(cb.param))
    print(f"Kg = 0.1452: subcritical Hopf at eta = {h['param']:.6f} (l1 = {l1:.3g}); its "
          f"cycles are unstable up to a fold of cycles at eta = {fold['param']:.7f} "
          f"(period {list(fold['state'].values())[-1]:.4f}), then stable down to eta = "
          f"{cb.param[-1]:.6f} ({len(cb.param)} cycles, {cb.status})")
    assert l1 > 0 and fold["converged"] and fold["param"] > h["param"]
    assert not cb.stable[: i_fold - 2].any() and cb.stable[i_fold + 2:].all()
    assert np.any(cb.stable & (cb.param < h["param"]))  # stable cycles below the Hopf point


if __name__ == "__main__":
    main()
