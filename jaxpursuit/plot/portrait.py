"""Phase portraits in the style of the paper's Fig. 5 (pplane): direction field, trajectories,
equilibria marked with their type. Drawing only; the numbers come from
:func:`jaxpursuit.simulate.portrait_data`."""

from __future__ import annotations

__all__ = ["phase_portrait"]

_MARKERS = {
    "stable node": ("o", "tab:green"),
    "stable focus": ("o", "tab:blue"),
    "unstable node": ("o", "tab:red"),
    "unstable focus": ("o", "tab:orange"),
    "saddle": ("X", "tab:purple"),
    "saddle-focus": ("X", "tab:pink"),
    "centre": ("D", "tab:cyan"),
}

_LABELS = {"phi": "\u03c6", "psi": "\u03c8", "eta": "\u03b7", "omega": "\u03c9"}


def _axis_label(name: str, unit: str) -> str:
    text = _LABELS.get(name, name)
    return f"{text} [{unit}]" if unit and unit != "-" else text


def phase_portrait(data, path=None, ax=None, title: str | None = None, dpi: int = 150):
    """Draw a :class:`~jaxpursuit.simulate.PortraitData`.

    Arguments:
        data: the portrait data.
        path: write the figure there (PNG, PDF, SVG by extension) when given.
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
        fig, ax = plt.subplots(figsize=(7.0, 5.6))
    else:
        fig = ax.figure
    if data.field is not None:
        X, Y, U, V = data.field
        ax.quiver(X, Y, 0.035 * U, 0.035 * V, color="0.6", angles="xy", scale_units="xy",
                  scale=1.0, pivot="mid", width=0.0025, headwidth=3.5, headlength=4, zorder=1)
    for y, d in zip(data.trajectories, data.directions):
        ax.plot(y[:, 0], y[:, 1], color="tab:blue",
                lw=0.9 if d > 0 else 0.6, alpha=0.9 if d > 0 else 0.5, zorder=2)
    ax.plot(data.starts[:, 0], data.starts[:, 1], ".", color="k", ms=2.5, zorder=3)
    i0, i1 = data.axis_index
    for e in data.equilibria:
        marker, color = _MARKERS.get(e["type"], ("s", "k"))
        x, y = e["x"][i0], e["x"][i1]
        ax.plot(x, y, marker, color=color, ms=9, mec="k", zorder=5,
                label=f"{e['type']} ({x:.3f}, {y:.3f})")
        ax.annotate(f"{e['type']}\n({x:.3f}, {y:.3f})", (x, y), xytext=(8, 8),
                    textcoords="offset points", fontsize=8, zorder=6,
                    bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="0.7", alpha=0.85))
    ax.set_xlim(*data.xlim)
    ax.set_ylim(*data.ylim)
    ax.set_xlabel(_axis_label(data.axes[0], data.units[0] if data.units else ""))
    ax.set_ylabel(_axis_label(data.axes[1], data.units[1] if data.units else ""))
    if title is None:
        shown = {k: v for k, v in data.params.items() if k in ("k", "eta", "a", "omega")}
        title = f"{data.model_name}: " + ", ".join(
            f"{_LABELS.get(k, k)} = {v:g}" for k, v in shown.items()
        )
    ax.set_title(title)
    if data.equilibria:
        ax.legend(loc="lower right", fontsize=8, framealpha=0.9)
    ax.grid(True, lw=0.3, alpha=0.5)
    if path is not None:
        fig.savefig(path, dpi=dpi, bbox_inches="tight")
    return fig

