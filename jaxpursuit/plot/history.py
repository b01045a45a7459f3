"""Time histories (the paper's Figs. 9-10) and capture-time heatmaps. Drawing only; the
numbers come from :func:`jaxpursuit.simulate.simulate` and
:func:`jaxpursuit.simulate.capture_time_map`."""

from __future__ import annotations

import numpy as np

from . import style

__all__ = ["history_plot", "capture_map_plot"]


def _label(name: str) -> str:
    return style.symbol(name)


def _figure(nrows, ncols, size):
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt.subplots(nrows, ncols, figsize=size, sharex=True, squeeze=False)


@style.styled
def history_plot(history, path=None, title: str | None = None, dpi: int = style.DPI):
    """Panels of a :class:`~jaxpursuit.simulate.History` against time: each scheduled
    parameter (the throttle step), each state, and the rate of the last state (``dV/dt``,
    the pursuer's acceleration). The stop time of an event is marked.

    Arguments:
        history: the history.
        path: write the figure there when given (``.png``, ``.pdf``, ``.svg`` by suffix).
        title: the figure title (default: model and status).
        dpi: resolution of the written file.

    Returns:
        the matplotlib ``Figure``.
    """
    cols = history.columns()
    tname = history.time
    names = list(history.scheduled) + list(history.states) + [history.derivative_names()[-1]]
    n = len(names)
    ncols = 2 if n > 3 else 1
    nrows = -(-n // ncols)
    width = style.TWO_COLUMN if ncols == 2 else style.ONE_COLUMN
    fig, axes = _figure(nrows, ncols, (width, 1.45 * nrows + 0.7))
    t = cols[tname]
    units = dict(zip(history.states, history.units))
    for i, name in enumerate(names):
        ax = axes[i // ncols][i % ncols]
        ax.plot(t, cols[name], lw=1.2, color=style.COLORS["blue"] if name in history.states
                else style.COLORS["vermillion"])
        ax.set_ylabel(style.label(name, units.get(name, "")))
        ax.grid(True)
        if np.isfinite(history.event_t):
            ax.axvline(history.event_t, color="k", ls="--", lw=0.8)
    for j in range(n, nrows * ncols):
        axes[j // ncols][j % ncols].set_visible(False)
    unit_t = "s" if tname == "t" else "-"
    for ax in axes[-1]:
        ax.set_xlabel(style.label(tname, unit_t))
    if nrows * ncols > n and ncols == 2:
        axes[-2][1].tick_params(labelbottom=True)
        axes[-2][1].set_xlabel(style.label(tname, unit_t))
    if title is None:
        ev = history.status_name
        if np.isfinite(history.event_t):
            ev += f" at {_label(tname)} = {history.event_t:.6g}"
        title = f"{history.model_name}: {ev}"
    fig.suptitle(style.wrap(title, fig))
    fig.tight_layout()
    if path is not None:
        style.save(fig, path, dpi=dpi, close=False)
    return fig


@style.styled
def capture_map_plot(ds, x: str | None = None, y: str | None = None, var: str = "capture_time",
                     path=None, ax=None, sel: dict | None = None, log: bool = False,
                     dpi: int = style.DPI):
    """A heatmap of a capture-time map (:func:`~jaxpursuit.simulate.capture_time_map`).

    Arguments:
        ds: the Dataset.
        x, y: the axes to plot (default: the first dimension, and the next one not in
            ``sel``); with no ``y`` left the map is drawn as a curve over ``x``.
        var: the variable (``capture_time``, ``num_steps``, ``status`` ...).
        path: write the figure there when given (``.png``, ``.pdf``, ``.svg`` by suffix).
        ax: draw into these axes (default: a new figure).
        sel: values of the other dimensions (nearest grid point is taken).
        log: logarithmic colour scale.
        dpi: resolution of the written file.

    Returns:
        the matplotlib ``Figure``.
    """
    da = ds[var]
    dims = list(da.dims)
    x = x or dims[0]
    if x not in dims or (y is not None and y not in dims):
        raise ValueError(f"capture_map_plot: axes must be among {dims}, got x={x!r}, y={y!r}")
    sel = dict(sel or {})
    if y is None:
        free = [d for d in dims if d != x and d not in sel]
        y = free[0] if free else None
    rest = [d for d in dims if d not in (x, y)]
    missing = [d for d in rest if d not in sel]
    if missing:
        raise ValueError(f"capture_map_plot: give sel= values for the dimension(s) {missing}")
    if rest:
        da = da.sel({d: sel[d] for d in rest}, method="nearest")
    if ax is None:
        fig, axs = _figure(1, 1, (style.ONE_COLUMN, 2.8))
        ax = axs[0][0]
    else:
        fig = ax.figure
    label = da.attrs.get("long_name", var)
    if y is None:
        ax.plot(da[x].values, da.values, "o-", ms=3)
        ax.set_xlabel(_label(x))
        ax.set_ylabel(label)
        if log:
            ax.set_yscale("log")
    else:
        import matplotlib.colors as mcolors

        vals = da.transpose(y, x).values
        finite = vals[np.isfinite(vals)]
        norm = None
        if log and finite.size and finite.min() > 0:
            norm = mcolors.LogNorm(vmin=finite.min(), vmax=finite.max())
        mesh = ax.pcolormesh(da[x].values, da[y].values, vals, shading="nearest", norm=norm,
                             cmap="viridis")
        ax.set_facecolor("0.85")  # NaN (no capture) shows grey
        fig.colorbar(mesh, ax=ax, label=label)
        ax.set_xlabel(_label(x))
        ax.set_ylabel(_label(y))
    fixed = ", ".join(f"{_label(d)} = {float(da[d]):g}" for d in rest)
    ax.set_title(f"{ds.attrs.get('model', '')} {var}" + (f" ({fixed})" if fixed else ""))
    if path is not None:
        style.save(fig, path, dpi=dpi, close=False)
    return fig
