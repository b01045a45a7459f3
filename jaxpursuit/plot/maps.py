"""Heatmaps of sweep datasets: the reachable engagement set."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap, LogNorm, Normalize  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

__all__ = ["reachable_heatmap"]


def reachable_heatmap(ds, path=None, x="a", y="omega", var=None, log=None, title=None,
                      available=None, curves=None, ax=None):
    """``{param}_min`` over two grid axes, the ``= available`` boundary drawn, infeasible
    and failed points visibly distinct.

    Arguments:
        ds: a dataset from :func:`jaxpursuit.sweep` (other axes must be length 1).
        path: write a PNG there.
        x, y: the grid axes on the horizontal and vertical axis.
        var: the variable (default ``{param}_min``).
        log: log scale on both axes (default: the dataset's log axes).
        title: figure title.
        available: the thrust limit to draw (default: the dataset's ``available``).
        curves: optional list of ``(x_values, y_values, label)`` drawn over the map
            (e.g. a traced boundary or a closed form).
        ax: draw into these axes.

    Returns:
        the matplotlib figure.
    """
    param = ds.attrs.get("continuation_parameter", "eta")
    var = var or f"{param}_min"
    avail = float(ds.attrs.get("available", 1.0) if available is None else available)
    da = ds[var].squeeze(drop=True).transpose(y, x)
    st = ds["status"].squeeze(drop=True).transpose(y, x).values
    X, Y = ds[x].values, ds[y].values
    Z = da.values
    logs = ds.attrs.get("log_axes", "").split(",")
    logx = (x in logs) if log is None else log
    logy = (y in logs) if log is None else log
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.4, 4.8))
    else:
        fig = ax.figure
    ok = np.isfinite(Z)
    feas = ok & (Z <= avail)
    failed = ~ok & ~np.isin(st, (1, 2))  # not reached_end / max_steps: a real failure
    Zf = np.where(feas, Z, np.nan)
    zmin = np.nanmin(Zf) if np.any(feas) else avail
    norm = (LogNorm(vmin=max(zmin, avail * 1e-6), vmax=avail) if zmin < 0.02 * avail
            else Normalize(vmin=0.0, vmax=avail))
    mesh = ax.pcolormesh(X, Y, Zf, shading="nearest", cmap="viridis", norm=norm)
    cb = fig.colorbar(mesh, ax=ax)
    cb.set_label(f"{var} [{ds[var].attrs.get('units', '-')}]")
    over = np.where(ok & ~feas, 1.0, np.where(~ok & ~failed, 1.0, np.nan))
    ax.pcolormesh(X, Y, over, shading="nearest", cmap=ListedColormap(["0.82"]), vmin=0, vmax=1)
    ax.pcolormesh(X, Y, np.where(failed, 1.0, np.nan), shading="nearest",
                  cmap=ListedColormap(["tab:red"]), vmin=0, vmax=1)
    # the boundary: engaged within the available value vs not engaged (or above it)
    field = np.where(ok, Z, np.where(failed, np.nan, 2.0 * avail))
    if np.nanmin(field) <= avail < np.nanmax(field):
        ax.contour(X, Y, field, levels=[avail], colors="w", linewidths=1.8)
    handles = [Patch(color="0.82", label=f"not engageable ({var} > {avail:g})"),
               plt.Line2D([], [], color="w", lw=1.8, label=f"{var} = {avail:g}")]
    if failed.any():
        handles.append(Patch(color="tab:red", label="branch failed (see status)"))
    for cx, cy, lab in curves or []:
        (ln,) = ax.plot(cx, cy, "--", color="tab:orange", lw=1.4, label=lab)
        handles.append(ln)
    if logx:
        ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    ax.set_xlim(X.min(), X.max())
    ax.set_ylim(Y.min(), Y.max())
    ax.set_xlabel(f"{x} [{ds[x].attrs.get('units', '-')}]")
    ax.set_ylabel(f"{y} [{ds[y].attrs.get('units', '-')}]")
    leg = ax.legend(handles=handles, loc="lower left", fontsize=8, framealpha=0.85)
    leg.get_frame().set_facecolor("0.35")
    for t in leg.get_texts():
        t.set_color("w")
    ax.set_title(title or f"reachable engagement set: {ds.attrs.get('model', '')}")
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=130)
        plt.close(fig)
    return fig
