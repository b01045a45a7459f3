"""Bifurcation diagrams with periodic orbits: the equilibrium branch and, over it, the
cycle families as the maximum and minimum of a state, with their special points."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from . import style
from .diagram import bifurcation_diagram

__all__ = ["cycle_diagram"]

C = style.COLORS
#: one colour per cycle family (the equilibria keep black and the unstable-count colours)
FAMILY_COLORS = (C["green"], C["sky"], C["orange"])
#: cycle families: stable solid, unstable dotted; folds of cycles and period doublings
CYCLE_STYLE = {
    "stable": dict(ls="-", lw=1.3),
    "unstable": dict(ls=(0, (1.2, 1.4)), lw=1.3),
    "fold": dict(marker="s", color=C["vermillion"], code="LPC", label="fold of cycles"),
    "period_doubling": dict(marker="h", color=C["yellow"], code="PD", label="period doubling"),
    "neimark_sacker": dict(marker="p", color=C["purple"], code="NS",
                           label="Neimark-Sacker (torus)"),
    "branch_point": dict(marker="^", color=C["blue"], code="BPC",
                         label="branch point of cycles"),
}


def _runs(flags):
    """Runs of equal ``flags`` (overlapping by one point so the lines join)."""
    out, i0 = [], 0
    for i in range(1, len(flags) + 1):
        if i == len(flags) or flags[i] != flags[i0]:
            out.append((i0, min(i + 1, len(flags)), bool(flags[i0])))
            i0 = i
    return out


def cycle_diagram(equilibria, cycles, state: str, model=None, path=None, title=None,
                  names=None):
    """One panel: the equilibrium branch (as :func:`bifurcation_diagram`, with its unstable
    counts and events) and each cycle family as two curves, the maximum and the minimum of
    ``state`` over the orbit, one colour per family, stable solid and unstable dotted,
    with folds of cycles (LPC)
    period doublings (PD) and Neimark-Sacker points (NS) marked on the maximum curve.

    Arguments:
        equilibria: a :class:`jaxpursuit.Branch` of equilibria (or a list of them), or
            ``None`` for the cycles alone.
        cycles: a :class:`jaxpursuit.cycles.CycleBranch` or a list of them.
        state: the state plotted.
        model: the model, for units in the labels.
        path: write the figure there (``.png``, ``.pdf``, ``.svg``).
        title: figure title.
        names: the families' names in the legend (default ``cycles 1``, ``cycles 2``, ...).

    Returns:
        the matplotlib figure.
    """
    if not isinstance(cycles, (list, tuple)):
        cycles = [cycles]
    if equilibria is not None:
        fig = bifurcation_diagram(equilibria, model=model, states=[state], title=title)
        ax = fig.axes[0]
    else:
        fig, ax = plt.subplots(figsize=(style.ONE_COLUMN, 2.7))
        pn = cycles[0].branch.param_name
        units = dict(zip(model.states, model.state_units)) if model is not None else {}
        punit = model.params[pn].unit if model is not None and pn in model.params else None
        ax.set_xlabel(style.label(pn, punit))
        ax.set_ylabel(style.label(state, units.get(state)))
        ax.grid(True)
        if title:
            fig.suptitle(style.wrap(title, fig))
    old = fig.legends[0] if fig.legends else None
    handles = list(old.legend_handles) if old is not None else []
    for h, t in zip(handles, old.get_texts() if old is not None else []):
        h.set_label(t.get_text())
    if old is not None:
        old.remove()
    present = set()
    names = list(names or [f"cycles {i + 1}" for i in range(len(cycles))])
    for f, cb in enumerate(cycles):
        color = FAMILY_COLORS[f % len(FAMILY_COLORS)]
        j = cb.model.base_model.states.index(state)
        P = np.asarray(cb.param)
        if len(P):
            handles.append(plt.Line2D([], [], color=color, lw=1.3,
                                      label=f"{names[f]}: max and min of {state}"))
        for i0, i1, stable in _runs(np.asarray(cb.stable)):
            sty = CYCLE_STYLE["stable" if stable else "unstable"]
            present.add("stable" if stable else "unstable")
            for Y in (cb.state_max[:, j], cb.state_min[:, j]):
                ax.plot(P[i0:i1], Y[i0:i1], color=color, ls=sty["ls"], lw=sty["lw"], zorder=3)
        for kind, evs in (("fold", cb.folds), ("period_doubling", cb.period_doublings),
                          ("neimark_sacker", cb.neimark_sackers),
                          ("branch_point", cb.branch_points)):
            for e in evs:
                i = int(np.argmin(np.abs(P - e["param"])))
                st = CYCLE_STYLE[kind]
                ax.plot(e["param"], cb.state_max[i, j], ls="none", marker=st["marker"],
                        color=st["color"], mec="k", mew=0.5, ms=6, zorder=5)
                present.add(kind)
    labels = {"stable": "stable cycles", "unstable": "unstable cycles"}
    # solid is stable as on the equilibria: said only where dotted (unstable) cycles show
    for k in ("stable", "unstable") if "unstable" in present else ():
        if k in present:
            s = CYCLE_STYLE[k]
            handles.append(plt.Line2D([], [], color=C["black"], ls=s["ls"], lw=s["lw"],
                                      label=labels[k]))
    for k in ("fold", "period_doubling", "neimark_sacker", "branch_point"):
        if k in present:
            s = CYCLE_STYLE[k]
            handles.append(plt.Line2D([], [], ls="none", marker=s["marker"], color=s["color"],
                                      mec="k", mew=0.5, ms=6, label=f"{s['code']}: {s['label']}"))
    ax.relim()
    ax.autoscale_view()
    style.legend_below(fig, handles, ncol=2)
    if path:
        style.save(fig, path)
    return fig
