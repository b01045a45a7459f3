"""The reachable engagement set of the real aircraft, drawn: ``eta_min`` over ``(a, omega)``
for the paper's drag and the drag polars side by side, with the closed-form limits of
:mod:`jaxpursuit.reachable.limits` (thrust, stall, structure), the points where a
constraint binds filled and hatched, and the paper's test point ``(100 m, 1 rad/s)``.

The sweeps themselves are :func:`jaxpursuit.reachable.aircraft.reachable_sets`.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..reachable import limits  # noqa: E402
from ..reachable.aircraft import PAPER_POINT  # noqa: E402
from . import style  # noqa: E402
from .maps import reachable_heatmap  # noqa: E402

__all__ = ["reachable_set_figure"]

_STYLES = {"thrust": (style.COLORS["black"], (0, (4, 2))),
           "stall": (style.COLORS["blue"], "-."),
           "structure": (style.COLORS["vermillion"], (0, (1, 1.5)))}


def _curve_label(lab: str) -> str:
    """A boundary label of :func:`jaxpursuit.reachable.limits.boundary_curves` with symbols."""
    return (lab.replace("eta_min", style.symbol("eta_min"))
            .replace("C_Lmax", "C$_\\mathregular{L,max}$").replace("C_L", style.symbol("C_L")))


@style.styled
def reachable_set_figure(datasets: dict, path=None, available: float = 1.0,
                         point=PAPER_POINT, n_curve: int = 400, title=None):
    """Panels of ``eta_min`` over ``(a, omega)`` (log axes), one per parameter set, with the
    closed-form thrust, stall and structural boundaries (``curves=`` of
    :func:`jaxpursuit.plot.maps.reachable_heatmap`), the constraint-bound points filled and
    hatched, and the paper's test point marked with its closed-form requirements; one
    legend under the panels.

    Arguments:
        datasets: set name -> dataset of :func:`reachable_sets`.
        path: write the figure there (``.png``, ``.pdf``, ``.svg`` by suffix).
        available: the throttle limit drawn.
        point: the ``(a, omega)`` point to mark (default the paper's ``(100 m, 1 rad/s)``).
        n_curve: points per boundary curve.
        title: the figure's title.

    Returns:
        the matplotlib figure.
    """
    names = list(datasets)
    w = style.TWO_COLUMN if len(names) > 1 else style.ONE_COLUMN
    fig, axes = plt.subplots(1, len(names), figsize=(w, 2.75), squeeze=False)
    handles = {}
    for ax, name in zip(axes[0], names):
        ds = datasets[name]
        A = np.geomspace(float(ds["a"].min()), float(ds["a"].max()), n_curve)
        curves = []
        for xs, ys, lab in limits.boundary_curves(A, name, available=available):
            ys = np.where(np.asarray(ys) > 0, ys, np.nan)
            if np.isfinite(ys).any():
                curves.append((xs, ys, _curve_label(lab)))
        reachable_heatmap(ds, None, x="a", y="omega", available=available,
                          curves=curves, ax=ax, title=f"{name} drag", products=False)
        # distinct styles per kind of limit
        lines = ax.get_lines()[-len(curves):] if curves else []
        for ln, (_, _, lab) in zip(lines, curves):
            color, ls = _STYLES.get(lab.split()[0], (style.COLORS["black"], "--"))
            ln.set_color(color)
            ln.set_linestyle(ls)
        leg = ax.get_legend()
        restyled = {ln.get_label(): ln for ln in lines}
        for h in leg.legend_handles:
            lab = h.get_label()
            key = "thrust" if lab.startswith("thrust") else lab.split(";")[0]
            text = (f"thrust limit ({style.symbol('eta_min')} = {available:g})"
                    if key == "thrust" else
                    key + ("; grid points circled" if ";" in lab else ""))
            if key not in handles:
                h = restyled.get(lab, h)
                handles[key] = (h, text)
        leg.remove()
        if point is not None:
            req = limits.steady_engagement(point[0], point[1], set_name=name)
            (mk,) = ax.plot([point[0]], [point[1]], marker="*", ms=9, color="w",
                            mec="k", mew=0.6, ls="none", zorder=6,
                            label=f"the paper's point a = {point[0]:g} m, "
                                  f"\u03c9 = {point[1]:g} rad/s")
            handles.setdefault("point", (mk, mk.get_label()))
            ax.annotate(f"\u2606 needs {style.symbol('eta_min')} = "
                        f"{float(req['eta_min']):.3g},\nn = {float(req['n_req']):.3g}, "
                        f"{style.symbol('C_L')} = {float(req['CL_req']):.3g}",
                        (0.97, 0.97), xycoords="axes fraction", ha="right", va="top",
                        fontsize=6.5, zorder=6)
        if ax is not axes[0][0]:
            ax.set_ylabel("")
    fig.suptitle(title or "Reachable engagement set of the Table 1 aircraft: "
                 f"{style.symbol('eta_min')} \u2264 {available:g} within stall and structure")
    fig.tight_layout(w_pad=0.6)
    style.legend_below(fig, [h for h, _ in handles.values()],
                       [t for _, t in handles.values()], ncol=2)
    if path:
        style.save(fig, path)
    return fig
