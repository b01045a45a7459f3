"""Two-parameter curves: the curve in its parameter plane with its special points."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import style  # noqa: E402

__all__ = ["curve_plot"]

_C = style.COLORS
#: The marker and colour of each codimension-two point; any other event of a curve is a
#: level reached (a constraint that starts to bind: a corner of the reachable set).
_MARK = {"cusp": ("v", _C["vermillion"]), "bogdanov_takens": ("s", _C["purple"]),
         "zero_hopf": ("D", _C["orange"]), "generalized_hopf": ("^", _C["green"]),
         "turning_point": ("o", "0.4"), "branch_point": ("x", "k"),
         # of cycles (jaxpursuit.cycles.event_curve)
         "fold_flip": ("P", _C["vermillion"]), "fold_neimark_sacker": ("h", _C["green"]),
         "resonance_1:1": ("<", "k"), "resonance_1:2": (">", "k"),
         "resonance_1:3": ("d", "k"), "resonance_1:4": ("p", "k")}


@style.styled
def curve_plot(curves, path=None, log=None, title=None, ax=None, units=None):
    """Curves (:class:`jaxpursuit.curves.Curve`) in their parameter plane, codimension-two
    points and limit changes marked.

    Arguments:
        curves: a curve or a list of curves in the same plane.
        path: write the figure there (``.png``, ``.pdf``, ``.svg`` by suffix).
        log: log axes (default: where every value is positive and spans a decade).
        title: the title.
        ax: draw into these axes.
        units: optional name -> unit for the axis labels.

    Returns:
        the matplotlib figure.
    """
    curves = curves if isinstance(curves, (list, tuple)) else [curves]
    p1, p2 = curves[0].params
    if ax is None:
        fig, ax = plt.subplots(figsize=(style.ONE_COLUMN, 2.8))
    else:
        fig = ax.figure
    seen = set()
    for c in curves:
        lab = c.event + (f" ({c.limit})" if c.limit else "")
        on = c.extra_columns.get("on_boundary")
        if on is None:
            ax.plot(c.values[p1], c.values[p2], "-", lw=1.3, label=lab)
        else:  # a segment of the reachable set's boundary: solid where it bounds the set
            (ln,) = ax.plot(c.values[p1], np.where(on == 1, c.values[p2], np.nan), "-", lw=1.5,
                            label=c.limit)
            ax.plot(c.values[p1], np.where(on == 1, np.nan, c.values[p2]), ":", lw=1.0,
                    color=ln.get_color())
        for e in c.events:
            m, col = _MARK.get(e["kind"], ("*", _C["sky"]))
            name = (e["kind"].replace("_", " ") if e["kind"] in _MARK
                    else "limit changes (corner)")
            ax.plot(e[p1], e[p2], m, color=col, ms=6, mfc="none" if m != "x" else None,
                    mew=1.2, label=None if name in seen else name)
            seen.add(name)
    for name, setter in ((p1, ax.set_xscale), (p2, ax.set_yscale)):
        v = np.concatenate([c.values[name] for c in curves])
        lg = (np.all(v > 0) and v.max() / v.min() > 10) if log is None else log
        if lg:
            setter("log")
    u = units or {}
    ax.set_xlabel(style.label(p1, u.get(p1)))
    ax.set_ylabel(style.label(p2, u.get(p2)))
    ax.grid(True, which="both")
    ax.set_title(style.wrap(title or f"{curves[0].model}: two-parameter curves", fig,
                            style.RC["axes.titlesize"]))
    fig.tight_layout()
    h, lab = ax.get_legend_handles_labels()
    style.legend_below(fig, h, lab, ncol=2, ax=ax)
    if path:
        style.save(fig, path)
    return fig
