"""The figures of ``jaxpursuit reproduce``.

Bifurcation diagrams, phase portraits, the full time history of Fig. 9(a) and the reachable
map are drawn by the package's own plotting functions
(:func:`jaxpursuit.plot.bifurcation_diagram`, :func:`jaxpursuit.plot.portrait.phase_portrait`,
:func:`jaxpursuit.plot.history.history_plot`, :func:`jaxpursuit.plot.maps.reachable_heatmap`);
here they only get titles, reference lines and unit labels. Figs. 9(b) and 10 need panels
``history_plot`` has no option for (two histories overlaid, a log distance axis, a chosen
subset of panels), so they are drawn here from :meth:`History.columns`.
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import _paper  # noqa: E402

__all__ = ["fig5", "fig6", "fig7", "fig8", "fig9a", "fig9b", "fig10", "reachable_map"]

DPI = 130
_REF = dict(color="0.35", ls=":", lw=1.0)


def _save(fig, path) -> None:
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)


def fig5(portrait: dict, path, panel: str) -> None:
    """Fig. 5(a)/(b): the phase portrait with its equilibrium marked and typed."""
    from jaxpursuit.plot.portrait import phase_portrait

    k = portrait["k"]
    kind = "k < 2/\u221a5: stable focus" if k < 2 / math.sqrt(5) else "k > 2/\u221a5: stable node"
    paper = [p for p in _paper.FIG5 if p[0] == k][0]
    title = (f"Fig. 5({panel}): 2-D model in real time, k = {k:g} ({kind})\n"
             f"a = 1 m, \u03c9 = 1 rad/s; paper: ({paper[1]:.3f} m, {paper[2]:.3f} rad)")
    fig = phase_portrait(portrait["data"], title=title)
    fig.axes[0].set_xlabel("R [m]  (= r, since a = 1 m)")
    _save(fig, path)


def _diagram(branches, path, **kw) -> None:
    from jaxpursuit.plot import bifurcation_diagram

    _save(bifurcation_diagram(branches, **kw), path)


def fig6(branch, path) -> None:
    """Fig. 6: all equilibria of the 2-D model against ``k`` (through ``r = 0``)."""
    import jaxpursuit as jp

    _diagram(branch, path, model=jp.paper2d,
             title="Fig. 6: 2-D model (Eq. 3, 5), equilibria against the speed ratio k")


def fig7(branches, path) -> None:
    """Fig. 7: the 3-D model's equilibria, ``r`` and ``phi`` against the state ``k``
    (all four branches: both halves of the curve)."""
    import jaxpursuit as jp

    _diagram(list(branches), path, model=jp.paper3d, x_name="k", states=["r", "phi"],
             title="Fig. 7: 3-D model (Eq. 13, Table 1), equilibria against k")


def fig8(branch, path) -> None:
    """Fig. 8: the ``k > 0`` half of the 3-D model's equilibria against ``eta``.

    The ``k < 0`` half has the same ``r(eta)`` and ``-k(eta)``: drawn together, two unstable
    branches would lie on top of each other (two offset dash patterns read as a solid
    line), so it is left to Fig. 7."""
    import jaxpursuit as jp

    _diagram(branch, path, model=jp.paper3d, states=["r", "phi", "k"],
             title="Fig. 8: 3-D model (Eq. 13, Table 1: a = 100 m, \u03c9 = 1 rad/s), k > 0 "
                   "branches against the throttle eta")


def _aw(h) -> float:
    return float(h.params["a"]) * float(h.params["omega"])


def fig9a(h, eta_engage: float, path) -> None:
    """Fig. 9(a): the whole history of the step beyond engagement (history_plot)."""
    from jaxpursuit.plot.history import history_plot

    t_step = _paper.STEP_TIME_FIG9
    title = (f"Fig. 9(a): throttle step \u03b7 = 0 \u2192 {_paper.ETA_FIG9:g} at t = {t_step:g} s "
             f"(engagement needs \u03b7 \u2265 C2/C1 = {eta_engage:.6f}); start at the centre "
             f"at rest\ncapture R = 1 m at t = {h.event_t:.3f} s "
             f"({h.event_t - t_step:.4f} s after the step; dashed line)")
    fig = history_plot(h, title=title)
    for ax in fig.axes:
        lab = ax.get_ylabel()
        if lab == "dVdt":
            ax.set_ylabel("dV/dt [m/s\u00b2]")
        elif lab == "\u03b7":
            ax.set_ylabel("throttle \u03b7 [-]")
        elif lab.startswith("V "):
            ax.axhline(_aw(h), **_REF, label=f"a\u03c9 = {_aw(h):g} m/s")
            ax.legend(loc="lower right", fontsize=8)
        elif lab.startswith("\u03c6"):
            ax.axhline(math.pi / 2, **_REF, label="\u03c0/2")
            ax.legend(loc="lower right", fontsize=8)
    _save(fig, path)


def _time_axes(nrows, ncols, size):
    fig, axes = plt.subplots(nrows, ncols, figsize=size, sharex=True, squeeze=False)
    for ax in axes.ravel():
        ax.grid(True, lw=0.3, alpha=0.6)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    return fig, axes.ravel()


def fig9b(h, path) -> None:
    """Fig. 9(b): distance (log axis, to see the capture radius) and acceleration."""
    c = h.columns()
    t_step = _paper.STEP_TIME_FIG9
    fig, (ax_r, ax_a) = _time_axes(2, 1, (7.0, 5.6))
    ax_r.semilogy(c["t"], c["R"], color="tab:blue", lw=1.4, label="R(t)")
    ax_r.axhline(1.0, **_REF, label="capture radius 1 m")
    ax_a.plot(c["t"], c["dVdt"], color="tab:red", lw=1.4, label="dV/dt")
    for ax in (ax_r, ax_a):
        ax.axvline(t_step, color="0.6", lw=0.8)
        ax.axvline(h.event_t, color="k", ls="--", lw=0.8)
    ax_r.set_ylabel("R [m] (log)")
    ax_a.set_ylabel("dV/dt [m/s\u00b2]")
    ax_r.legend(loc="lower left", fontsize=8)
    peak = float(np.max(c["dVdt"]))
    ax_a.annotate(f"peak {peak:.3f} m/s\u00b2 = \u03b7 Tm/m at the step", (t_step, peak),
                  xytext=(60, -4), textcoords="offset points", fontsize=8, va="center",
                  arrowprops=dict(arrowstyle="->", color="0.4", lw=0.8))
    fig.suptitle(f"Fig. 9(b): distance and acceleration, step to \u03b7 = {_paper.ETA_FIG9:g} "
                 f"at t = {t_step:g} s (grey)\ncapture R = 1 m at t = {h.event_t:.3f} s "
                 "(dashed)", fontsize=10)
    fig.tight_layout()
    _save(fig, path)


def fig10(h, h_paper, r_star: float | None, eta_engage: float, path) -> None:
    """Fig. 10: step to exactly ``eta = C2/C1`` at ``t = 0``, beside the paper's 0.65."""
    c, cp = h.columns(), h_paper.columns()
    fig, axes = _time_axes(2, 2, (11.0, 6.4))
    ax_r, ax_p, ax_v, ax_a = axes
    lab_e = f"\u03b7 = C2/C1 = {eta_engage:.7f}"
    lab_p = f"\u03b7 = {_paper.ETA_FIG10_PAPER:g} (the paper's value, below C2/C1)"
    for cols, color, lab in ((c, "tab:blue", lab_e), (cp, "tab:orange", lab_p)):
        ax_r.semilogy(cols["t"], cols["R"], color=color, lw=1.4, label=lab)
        ax_p.plot(cols["t"], cols["phi"], color=color, lw=1.2)
        ax_v.plot(cols["t"], cols["V"], color=color, lw=1.2)
        ax_a.plot(cols["t"], cols["dVdt"], color=color, lw=1.2)
    if r_star is not None:
        ax_r.axhline(r_star, color="tab:orange", ls=":", lw=1.0,
                     label=f"R* = a\u221a(1 \u2212 \u03b7/\u03b7e) = {r_star:.4f} m "
                           f"(equilibrium at \u03b7 = {_paper.ETA_FIG10_PAPER:g})")
    ax_p.axhline(math.pi / 2, **_REF, label="\u03c0/2")
    ax_v.axhline(_aw(h), **_REF, label=f"a\u03c9 = {_aw(h):g} m/s")
    ax_r.set_ylabel("R [m] (log)")
    ax_p.set_ylabel("\u03c6 [rad]")
    ax_v.set_ylabel("V [m/s]")
    ax_a.set_ylabel("dV/dt [m/s\u00b2]")
    ax_a.set_yscale("log")
    ax_r.legend(loc="upper right", fontsize=8)
    ax_p.legend(loc="lower right", fontsize=8)
    ax_a.annotate("V and dV/dt do not depend on R:\nthe two curves coincide", (0.97, 0.95),
                  xycoords="axes fraction", ha="right", va="top", fontsize=8)
    ax_v.legend(loc="lower right", fontsize=8)
    fig.suptitle("Fig. 10: throttle step at t = 0 from the centre at rest: exactly at the "
                 "engagement throttle R \u2192 0 only asymptotically (blue);\nat the paper's "
                 "printed \u03b7 = 0.65 < C2/C1 the distance tends to R* > 0 (orange)",
                 fontsize=10)
    fig.tight_layout()
    _save(fig, path)


def reachable_map(ds, v_max: float, path) -> None:
    """The reachable engagement set over ``(a, omega)`` (reachable_heatmap), with the
    Table 1 case and the closed-form boundary ``a omega = V_max`` marked."""
    from jaxpursuit.plot.maps import reachable_heatmap

    title = ("Reachable engagement set of the Table 1 aircraft (paper model)\n"
             "minimal engaging throttle \u03b7_min over (a, \u03c9); grey: needs more than "
             "full thrust")
    fig = reachable_heatmap(ds, None, x="a", y="omega", log=True, title=title)
    if fig is None:  # a heatmap that only writes files
        reachable_heatmap(ds, path, x="a", y="omega", log=True, title=title)
        return
    ax = fig.axes[0]
    a = np.asarray(ds["a"].values, float)
    ax.plot(a, v_max / a, color="k", ls=(0, (1, 2)), lw=1.0)
    a_lab = 10 ** (0.45 * np.log10(a.min()) + 0.55 * np.log10(a.max()))
    ax.annotate(f"a\u03c9 = V_max = {v_max:.2f} m/s\n(closed form, dotted)",
                (a_lab, v_max / a_lab), xytext=(0.62, 0.80), textcoords="axes fraction",
                fontsize=8, ha="left", arrowprops=dict(arrowstyle="->", color="k", lw=0.8))
    ax.plot([100.0], [1.0], marker="*", ms=12, color="tab:red", mec="k", ls="none")
    ax.annotate("Table 1: a = 100 m, \u03c9 = 1 rad/s", (100.0, 1.0), xytext=(8, 6),
                textcoords="offset points", fontsize=8, color="w",
                bbox=dict(boxstyle="round,pad=0.2", fc="0.3", ec="none", alpha=0.8))
    _save(fig, path)
