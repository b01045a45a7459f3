"""The figures of ``jaxpursuit reproduce``.

Bifurcation diagrams, phase portraits, the full time history of Fig. 9(a) and the reachable
map are drawn by the package's own plotting functions
(:func:`jaxpursuit.plot.bifurcation_diagram`, :func:`jaxpursuit.plot.portrait.phase_portrait`,
:func:`jaxpursuit.plot.history.history_plot`, :func:`jaxpursuit.plot.maps.reachable_heatmap`);
here they only get titles, reference lines and unit labels. Figs. 9(b) and 10 need panels
``history_plot`` has no option for (two histories overlaid, a log distance axis, a chosen
subset of panels), so they are drawn here from :meth:`History.columns`. Every figure uses
the shared style of :mod:`jaxpursuit.plot.style` (journal sizes, colour-blind-safe
colours, symbols with units, legends outside the data, reference lines labelled where
they are drawn); the suffix of a path picks the format (``.png``, ``.pdf``, ``.svg``).
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..plot import style  # noqa: E402
from . import _paper  # noqa: E402

__all__ = ["fig5", "fig6", "fig7", "fig8", "fig9a", "fig9b", "fig10", "reachable_map"]

DPI = style.DPI
_REF = dict(color="0.35", ls=":", lw=0.9)
_BLUE, _ORANGE = style.COLORS["blue"], style.COLORS["orange"]

#: The Hopf test function vanishes at the ``k = 0`` equilibria of the 2-D model, but there
#: the field is conservative (integrable): the eigenvalues are a purely imaginary pair
#: and the equilibrium is a degenerate centre surrounded by closed orbits, not a Hopf
#: bifurcation (no limit cycle is born).
CENTRE_STYLE = {"hopf": {"code": "C", "marker": "D",
                         "label": "degenerate centre at k = 0 (conservative field:\nthe "
                                  "Hopf test passes, no limit cycle is born)"}}


def _save(fig, path) -> None:
    style.save(fig, path, dpi=DPI)


def _ref_line(ax, y, text, color="0.35", where=0.02, va="bottom"):
    """A horizontal reference line labelled at its left end (instead of a legend over the
    data)."""
    ax.axhline(y, **{**_REF, "color": color})
    ax.annotate(text, (where, y), xycoords=("axes fraction", "data"), xytext=(0, 2 if
                va == "bottom" else -2), textcoords="offset points", fontsize=6.5,
                color=color, va=va, ha="left")


@style.styled
def fig5(portrait: dict, path, panel: str) -> None:
    """Fig. 5(a)/(b): the phase portrait with its equilibrium marked and typed."""
    from jaxpursuit.plot.portrait import phase_portrait

    k = portrait["k"]
    kind = "k < 2/\u221a5: stable focus" if k < 2 / math.sqrt(5) else "k > 2/\u221a5: stable node"
    paper = [p for p in _paper.FIG5 if p[0] == k][0]
    title = (f"Fig. 5({panel}): 2-D model in real time, k = {k:g} ({kind}); "
             f"a = 1 m, \u03c9 = 1 rad/s; paper: ({paper[1]:.3f} m, {paper[2]:.3f} rad)")
    fig = phase_portrait(portrait["data"], title=title)
    fig.axes[0].set_xlabel("R [m]  (= r, since a = 1 m)")
    _save(fig, path)


def _diagram(branches, path, **kw) -> None:
    from jaxpursuit.plot import bifurcation_diagram

    _save(bifurcation_diagram(branches, **kw), path)


def fig6(branch, path) -> None:
    """Fig. 6: all equilibria of the 2-D model against ``k`` (through ``r = 0``); the
    ``k = 0`` points are labelled as the degenerate centres they are
    (:data:`CENTRE_STYLE`)."""
    import jaxpursuit as jp

    _diagram(branch, path, model=jp.paper2d, event_style=CENTRE_STYLE,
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
                   "branches against the throttle \u03b7")


def _aw(h) -> float:
    return float(h.params["a"]) * float(h.params["omega"])


@style.styled
def fig9a(h, eta_engage: float, path) -> None:
    """Fig. 9(a): the whole history of the step beyond engagement (history_plot)."""
    from jaxpursuit.plot.history import history_plot

    t_step = _paper.STEP_TIME_FIG9
    title = (f"Fig. 9(a): throttle step \u03b7 = 0 \u2192 {_paper.ETA_FIG9:g} at t = {t_step:g} s "
             f"(engagement needs \u03b7 \u2265 C2/C1 = {eta_engage:.6f}); start at the centre "
             f"at rest; capture R = 1 m at t = {h.event_t:.3f} s "
             f"({h.event_t - t_step:.4f} s after the step; dashed line)")
    fig = history_plot(h, title=title)
    for ax in fig.axes:
        lab = ax.get_ylabel()
        if lab.startswith("dV/dt"):
            ax.set_ylabel("dV/dt [m/s\u00b2]")
        elif lab == "\u03b7":
            ax.set_ylabel("throttle \u03b7")
        elif lab.startswith("V "):
            _ref_line(ax, _aw(h), f"a\u03c9 = {_aw(h):g} m/s", where=0.2, va="top")
        elif lab.startswith("\u03c6"):
            _ref_line(ax, math.pi / 2, "\u03c0/2", where=0.2, va="top")
    _save(fig, path)


def _time_axes(nrows, ncols, size):
    fig, axes = plt.subplots(nrows, ncols, figsize=size, sharex=True, squeeze=False)
    for ax in axes.ravel():
        ax.grid(True)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    return fig, axes.ravel()


@style.styled
def fig9b(h, path) -> None:
    """Fig. 9(b): distance (log axis, to see the capture radius) and acceleration."""
    c = h.columns()
    t_step = _paper.STEP_TIME_FIG9
    fig, (ax_r, ax_a) = _time_axes(2, 1, (style.ONE_COLUMN, 3.6))
    ax_r.semilogy(c["t"], c["R"], color=_BLUE, lw=1.2)
    _ref_line(ax_r, 1.0, "capture radius 1 m", where=0.03)
    ax_a.plot(c["t"], c["dVdt"], color=style.COLORS["vermillion"], lw=1.2)
    for ax in (ax_r, ax_a):
        ax.axvline(t_step, color="0.6", lw=0.8)
        ax.axvline(h.event_t, color="k", ls="--", lw=0.8)
    ax_r.set_ylabel("R [m]")
    ax_a.set_ylabel("dV/dt [m/s\u00b2]")
    peak = float(np.max(c["dVdt"]))
    ax_a.annotate(f"peak {peak:.3f} m/s\u00b2\n= \u03b7 Tm/m at the step", (t_step, peak),
                  xytext=(28, -14), textcoords="offset points", fontsize=6.5, va="center",
                  arrowprops=dict(arrowstyle="->", color="0.4", lw=0.7))
    fig.suptitle(style.wrap(f"Fig. 9(b): distance and acceleration, step to \u03b7 = "
                            f"{_paper.ETA_FIG9:g} at t = {t_step:g} s (grey); capture R = 1 m "
                            f"at t = {h.event_t:.3f} s (dashed)", fig))
    fig.tight_layout()
    _save(fig, path)


@style.styled
def fig10(h, h_paper, r_star: float | None, eta_engage: float, path) -> None:
    """Fig. 10: step to exactly ``eta = C2/C1`` at ``t = 0``, beside the paper's 0.65."""
    c, cp = h.columns(), h_paper.columns()
    fig, axes = _time_axes(2, 2, (style.TWO_COLUMN, 4.0))
    ax_r, ax_p, ax_v, ax_a = axes
    lab_e = f"\u03b7 = C2/C1 = {eta_engage:.7f}"
    lab_p = f"\u03b7 = {_paper.ETA_FIG10_PAPER:g} (the paper's value, below C2/C1)"
    lines = []
    for cols, color, lab, ls in ((c, _BLUE, lab_e, "-"), (cp, _ORANGE, lab_p, (0, (4, 2)))):
        (ln,) = ax_r.semilogy(cols["t"], cols["R"], color=color, lw=1.2, ls=ls, label=lab)
        lines.append(ln)
        ax_p.plot(cols["t"], cols["phi"], color=color, lw=1.2, ls=ls)
        ax_v.plot(cols["t"], cols["V"], color=color, lw=1.2, ls=ls)
        ax_a.plot(cols["t"], cols["dVdt"], color=color, lw=1.2, ls=ls)
    if r_star is not None:
        _ref_line(ax_r, r_star, f"R* = a\u221a(1 \u2212 \u03b7/\u03b7e) = {r_star:.4f} m\n"
                  f"(equilibrium at \u03b7 = {_paper.ETA_FIG10_PAPER:g})", color=_ORANGE,
                  where=0.03, va="top")
    _ref_line(ax_p, math.pi / 2, "\u03c0/2", where=0.08, va="top")
    _ref_line(ax_v, _aw(h), f"a\u03c9 = {_aw(h):g} m/s", where=0.08, va="top")
    ax_r.set_ylabel("R [m]")
    ax_p.set_ylabel("\u03c6 [rad]")
    ax_v.set_ylabel("V [m/s]")
    ax_a.set_ylabel("dV/dt [m/s\u00b2]")
    ax_a.set_yscale("log")
    ax_a.annotate("V and dV/dt do not depend on R:\nthe two curves coincide", (0.97, 0.95),
                  xycoords="axes fraction", ha="right", va="top", fontsize=6.5)
    fig.suptitle(style.wrap("Fig. 10: throttle step at t = 0 from the centre at rest: exactly "
                            "at the engagement throttle R \u2192 0 only asymptotically (solid); "
                            "at the paper's printed \u03b7 = 0.65 < C2/C1 the distance tends "
                            "to R* > 0 (dashed)", fig))
    fig.tight_layout()
    style.legend_below(fig, lines, ncol=2)
    _save(fig, path)


@style.styled
def reachable_map(ds, v_max: float, path) -> None:
    """The reachable engagement set over ``(a, omega)`` (reachable_heatmap), with the
    closed-form boundary ``a omega = V_max`` drawn as its curve and the Table 1 case
    marked."""
    from jaxpursuit.plot.maps import reachable_heatmap

    title = ("Reachable set of the Table 1 aircraft (paper model):\nthe least "
             "engaging throttle \u03b7$_\\mathregular{min}$")
    a = np.geomspace(float(ds["a"].min()), float(ds["a"].max()), 200)
    fig = reachable_heatmap(ds, None, x="a", y="omega", log=True, title=title,
                            curves=[(a, v_max / a, "closed-form boundary")])
    ax = fig.axes[0]
    leg = ax.get_legend()
    handles = list(leg.legend_handles)
    leg.remove()
    (mk,) = ax.plot([100.0], [1.0], marker="*", ms=9, color="w", mec="k", mew=0.6,
                    ls="none", zorder=6, label="Table 1: a = 100 m, \u03c9 = 1 rad/s")
    style.legend_below(fig, handles + [mk], ncol=1, ax=ax, pad=0.03)
    _save(fig, path)
