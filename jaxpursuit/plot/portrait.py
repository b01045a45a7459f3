"""Phase portraits in the style of the paper's Fig. 5 (pplane): direction field, trajectories,
equilibria marked with their type. Drawing only; the numbers come from
:func:`jaxpursuit.simulate.portrait_data`."""

from __future__ import annotations

from . import style

__all__ = ["phase_portrait"]

_C = style.COLORS
_MARKERS = {
    "stable node": ("o", _C["green"]),
    "stable focus": ("o", _C["orange"]),
    "unstable node": ("s", _C["vermillion"]),
    "unstable focus": ("s", _C["purple"]),
    "saddle": ("X", _C["black"]),
    "saddle-focus": ("X", _C["purple"]),
    "centre": ("D", _C["sky"]),
}


def _break_jumps(y, xspan: float, yspan: float):
    """The trajectory with a NaN row wherever it jumps by more than half the window in
    either axis (a periodic state wrapped by a full period), so no line crosses the plot
    at the wrap."""
    import numpy as np

    y = np.asarray(y, float)
    if len(y) < 2:
        return y
    d = np.abs(np.diff(y, axis=0))
    jump = np.nonzero((d[:, 0] > 0.5 * xspan) | (d[:, 1] > 0.5 * yspan))[0]
    return np.insert(y, jump + 1, np.nan, axis=0) if jump.size else y


def _axis_label(name: str, unit: str) -> str:
    return style.label(name, unit)


@style.styled
def phase_portrait(data, path=None, ax=None, title: str | None = None, dpi: int = style.DPI):
    """Draw a :class:`~jaxpursuit.simulate.PortraitData`.

    Arguments:
        data: the portrait data.
        path: write the figure there (PNG, PDF, SVG by suffix) when given.
        ax: draw into this matplotlib axes (default: a new figure).
        title: the title (default: the model and its non-default-looking parameters).
        dpi: resolution of the written file.

    Returns:
        the matplotlib ``Figure``.
    """
    import matplotlib

    if ax is None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig = None
    if ax is None:
        fig, ax = plt.subplots(figsize=(style.ONE_COLUMN, 3.0))
    else:
        fig = ax.figure
    if data.field is not None:
        X, Y, U, V = data.field
        ax.quiver(X, Y, 0.035 * U, 0.035 * V, color="0.55", angles="xy", scale_units="xy",
                  scale=1.0, pivot="mid", width=0.003, headwidth=3.5, headlength=4, zorder=1)
    xspan = abs(data.xlim[1] - data.xlim[0])
    yspan = abs(data.ylim[1] - data.ylim[0])
    for y, d in zip(data.trajectories, data.directions):
        y = _break_jumps(y, xspan, yspan)
        ax.plot(y[:, 0], y[:, 1], color=_C["blue"],
                lw=0.6 if d > 0 else 0.45, alpha=0.9 if d > 0 else 0.5, zorder=2)
    ax.plot(data.starts[:, 0], data.starts[:, 1], ".", color="k", ms=1.8, zorder=3)
    i0, i1 = data.axis_index
    for e in data.equilibria:
        marker, color = _MARKERS.get(e["type"], ("s", "k"))
        x, y = e["x"][i0], e["x"][i1]
        names = ", ".join(style.symbol(a) for a in data.axes)
        ax.plot(x, y, marker, color=color, ms=7, mec="k", mew=0.8, zorder=5,
                label=f"{e['type']} ({names}) = ({x:.3f}, {y:.3f})")
    ax.set_xlim(*data.xlim)
    ax.set_ylim(*data.ylim)
    ax.set_xlabel(_axis_label(data.axes[0], data.units[0] if data.units else ""))
    ax.set_ylabel(_axis_label(data.axes[1], data.units[1] if data.units else ""))
    if title is None:
        shown = {k: v for k, v in data.params.items() if k in ("k", "eta", "a", "omega")}
        title = f"{data.model_name}: " + ", ".join(
            f"{style.symbol(k)} = {v:g}" for k, v in shown.items()
        )
    ax.set_title(style.wrap(title, fig, style.RC["axes.titlesize"]))
    ax.grid(True)
    if data.equilibria:  # under the axes: the trajectories fill the whole window
        style.legend_below(fig, ax.get_legend_handles_labels()[0], ncol=1, ax=ax)
    if path is not None:
        style.save(fig, path, dpi=dpi, close=False)
    return fig

