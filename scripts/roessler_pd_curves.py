"""The first two period doublings of the Roessler system, continued in two parameters.

    python scripts/roessler_pd_curves.py [--out DIR]

``x' = -y - z``, ``y' = x + a y``, ``z' = b + z (x - c)`` at ``b = 0.2``. From a simulated
orbit at ``(a, c) = (0.2, 2.5)`` the script finds the cycle, continues it in ``c`` to its
first period doubling, switches onto the doubled cycles and continues them to theirs.
Each period doubling is then continued in ``(c, a)`` over ``a`` in ``[0.1, 0.3]``
(:func:`jaxpursuit.cycles.event_curve`, on each family's own shooting problem), with the
levels ``a = 0.15`` and ``a = 0.25``
watched along each curve. The check is a second method: at those two values of ``a`` the
period doubling is located again on one-parameter families in ``c`` (the Illinois
refinement of the family's test function, not the curve's defining system), and the two
must agree to 1e-10. The figure shows both curves in the parameter plane and the period
along them.
"""

import argparse
import pathlib

import jax
import numpy as np

import jaxpursuit as jp
from jaxpursuit import cycles
from jaxpursuit.plot import style

jax.config.update("jax_enable_x64", True)  # jaxpursuit computes in float64


def _roessler(x, p):
    import jax.numpy as jnp

    return jnp.stack([-x[1] - x[2], x[0] + p["a"] * x[1], p["b"] + x[2] * (x[0] - p["c"])])


MODEL = jp.Model("roessler", _roessler, ("x", "y", "z"),
                 {"a": jp.Param(0.2), "b": jp.Param(0.2), "c": jp.Param(2.5)},
                 guess=(0.0, 0.0, 0.0))
ST = jp.Settings(ds=0.02, ds_max=0.05, max_steps=200)
STEPS = 300  # RK8 steps per period of the period-1 cycle (twice that once doubled)
CHECK_A = (0.15, 0.25)
METHOD = "rk8-compact"  # the curves differentiate the flow twice


def doublings():
    """The period-1 family from the orbit and its first period doubling, the doubled
    family (two shooting segments, one per turn) and its first period doubling."""
    g = cycles.from_orbit(MODEL, "c", 2.5, [1.0, 1.0, 0.0], transient=200.0, span=20.0)
    cb = cycles.continue_cycles(MODEL, "c", g, 4.5, settings=ST, steps=STEPS, method=METHOD)
    cb2 = cycles.continue_cycles(MODEL, "c", cb.period_doublings[0], 4.5, settings=ST,
                                 method=METHOD)
    out = [(cb, cb.period_doublings[0]), (cb2, cb2.period_doublings[0])]
    for k, (_, pd) in enumerate(out, 1):
        print(f"  period doubling {k} at a = 0.2: c = {pd['param']:.10f}, period "
              f"{list(pd['state'].values())[-1]:.10f}")
    return out


def curve(family, pd):
    """The period doubling ``pd`` of ``family`` continued in ``(c, a)`` over ``a`` in
    [0.1, 0.3] (on the family's own shooting problem: its section and segments)."""
    return cycles.event_curve(family, pd, "a", (0.1, 0.3),
                              levels=tuple(f"a={a}" for a in CHECK_A), throw=True)


def _at(cur, a):
    (e,) = [e for e in cur.events if e["kind"] == f"a={a}"]
    return e


def family_check(k, cur, first):
    """The curve's points at a = 0.15 and 0.25 against the period doubling located on the
    one-parameter family in c there, from an orbit of that a below the first doubling
    (``first``: the first curve)."""
    for a in CHECK_A:
        e = _at(cur, a)
        g = cycles.from_orbit(MODEL, "c", _at(first, a)["c"] - 0.3, [1.0, 1.0, 0.0],
                              params={"a": a, "b": 0.2}, transient=200.0, span=20.0)
        fam = cycles.continue_cycles(MODEL, "c", g, e["c"] + 0.3, settings=ST, steps=STEPS,
                                     method=METHOD)
        pd = fam.period_doublings[0]
        if k == 2:
            fam = cycles.continue_cycles(MODEL, "c", pd, e["c"] + 0.3, settings=ST,
                                         method=METHOD)
            pd = fam.period_doublings[0]
        err = abs(pd["param"] - e["c"])
        print(f"  curve {k} at a = {a}: c = {e['c']:.12f}; on the family in c: "
              f"{pd['param']:.12f} (difference {err:.1e})")
        assert err < 1e-10, err


@style.styled
def figure(path, curves_):
    import matplotlib.pyplot as plt

    C = style.COLORS
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(style.TWO_COLUMN, 3.0))
    for k, (cur, color) in enumerate(zip(curves_, (C["blue"], C["vermillion"])), 1):
        a, c = cur.values["a"], cur.values["c"]
        o = np.argsort(a)
        ax.plot(a[o], c[o], color=color, lw=1.3, label=f"period doubling {k}")
        bx.plot(a[o], cur.values["period"][o], color=color, lw=1.3)
        chk = [e for e in cur.events if e["kind"].startswith("a=")]
        ax.plot([e["a"] for e in chk], [e["c"] for e in chk], "o", color=color, ms=4,
                mfc="none", ls="none",
                label="located on a family in c" if k == 1 else None)
    ax.set_xlabel("a")
    ax.set_ylabel("c")
    ax.set_title("(a) period doublings in (a, c), b = 0.2", fontsize="medium")
    bx.set_xlabel("a")
    bx.set_ylabel("period of the cycle that doubles")
    bx.set_title("(b) the period along each curve", fontsize="medium")
    style.legend_below(fig, ax.get_legend_handles_labels()[0], ncol=3)
    style.save(fig, path)
    print(f"wrote {path}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="docs/figures", help="folder for the figure")
    args = ap.parse_args()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    curves_ = []
    for k, (family, pd) in enumerate(doublings(), 1):
        cur = curve(family, pd)
        a = cur.values["a"]
        print(f"  curve {k}: {len(a)} points, a from {a.min():g} to {a.max():g}, "
              f"{cur.status_names}")
        family_check(k, cur, curves_[0] if curves_ else cur)
        curves_.append(cur)
    figure(out / "roessler_pd_curves.png", curves_)


if __name__ == "__main__":
    main()
