"""Heatmaps of sweep datasets: the reachable engagement set.

The map is drawn on a grid finer than the sweep's: inside the grid the continuous fields
(``{param}_min`` and the constraint margins) are interpolated bilinearly in the axes'
coordinates (logarithmic where the axis is), which keeps limits where those fields are
finite on both sides as smooth lines instead of cell steps; where a neighbour is undefined
(no engagement in the throttle range, a failed branch) each fine cell shows the state of
the nearest grid point, as a cell-by-cell map would. No contour is drawn through undefined
cells: a boundary is drawn only as a given curve (a traced boundary or a closed form), or,
without one, as the level line of the finite values.
"""

from __future__ import annotations

import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap, LogNorm, Normalize  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from . import style  # noqa: E402

__all__ = ["reachable_heatmap", "CONSTRAINT_FILL"]

C = style.COLORS

#: Fill colour and hatch of the points where thrust suffices but a constraint binds.
CONSTRAINT_FILL = {"stall": (C["sky"], "////"), "structure": (C["purple"], "\\\\\\\\")}
_OTHER_FILL = [(C["yellow"], "xxxx"), (C["green"], "...")]
_CURVE_STYLES = [(C["black"], (0, (4, 2)), 1.3), (C["vermillion"], (0, (1, 1.5)), 1.3),
                 (C["blue"], "-.", 1.1), (C["black"], "-", 0.9)]


def _index_coords(v, log):
    """Grid values as coordinates in which the grid is (nearly) uniform."""
    v = np.asarray(v, float)
    return np.log10(v) if log else v


def _refine(v, log, factor):
    """Fine cell edges covering the grid's cells and the fine centres as fractional grid
    indices (``-0.5 .. n - 0.5``)."""
    n = len(v)
    u_edges = np.linspace(-0.5, n - 0.5, n * factor + 1)
    u_mid = 0.5 * (u_edges[1:] + u_edges[:-1])
    c = _index_coords(v, log)
    idx = np.arange(n)
    if n > 1:
        lo = c[0] - 0.5 * (c[1] - c[0])
        hi = c[-1] + 0.5 * (c[-1] - c[-2])
        edges = np.interp(u_edges, np.concatenate([[-0.5], idx, [n - 0.5]]),
                          np.concatenate([[lo], c, [hi]]))
    else:
        edges = c[0] + np.array([-0.5, 0.5])
    return (10 ** edges if log else edges), u_mid


def _interp(F, uy, ux):
    """Bilinear interpolation of ``F[y, x]`` at fractional indices (clamped to the grid in
    the outer half cells), NaN where a corner is NaN; and the nearest grid value."""
    ny, nx = F.shape
    Uy, Ux = np.meshgrid(np.clip(uy, 0, ny - 1), np.clip(ux, 0, nx - 1), indexing="ij")
    near = F[np.rint(Uy).astype(int), np.rint(Ux).astype(int)]
    y0 = np.clip(np.floor(Uy).astype(int), 0, max(ny - 2, 0))
    x0 = np.clip(np.floor(Ux).astype(int), 0, max(nx - 2, 0))
    y1, x1 = np.minimum(y0 + 1, ny - 1), np.minimum(x0 + 1, nx - 1)
    ty, tx = np.clip(Uy - y0, 0, 1), np.clip(Ux - x0, 0, 1)
    lin = ((1 - ty) * (1 - tx) * F[y0, x0] + (1 - ty) * tx * F[y0, x1]
           + ty * (1 - tx) * F[y1, x0] + ty * tx * F[y1, x1])
    return lin, near


def _extend(G, fill, floor):
    """One layer of values beyond the defined cells of ``G``: each cell in ``fill`` next to
    a defined one gets the linear extrapolation along that direction (the mean over the
    directions available), at least ``floor``. So the level ``floor`` of the interpolated
    field is crossed between the two grid points that bracket it, not half a cell away."""
    out = G.copy()
    ny, nx = G.shape
    acc = np.zeros_like(G)
    cnt = np.zeros_like(G)
    for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        for j in range(ny):
            for i in range(nx):
                if not fill[j, i]:
                    continue
                j1, i1, j2, i2 = j + dy, i + dx, j + 2 * dy, i + 2 * dx
                if not (0 <= j1 < ny and 0 <= i1 < nx) or not np.isfinite(G[j1, i1]):
                    continue
                g1 = G[j1, i1]
                slope = (g1 - G[j2, i2]) if (0 <= j2 < ny and 0 <= i2 < nx
                                            and np.isfinite(G[j2, i2])) else 0.0
                acc[j, i] += g1 + max(slope, 0.0)
                cnt[j, i] += 1
    has = cnt > 0
    out[has] = np.maximum(acc[has] / cnt[has], floor)
    return out


def _product_constant(cx, cy, rtol=1e-6):
    """The value of ``x * y`` when it is constant along the curve, else None."""
    p = np.asarray(cx, float) * np.asarray(cy, float)
    p = p[np.isfinite(p)]
    if p.size < 2 or not np.all(p > 0):
        return None
    return float(np.median(p)) if np.ptp(p) <= rtol * np.median(p) else None


def _product_unit(ux, uy):
    parts = [u for u in (ux, uy) if u and u != "-"]
    text = "\u00b7".join(parts).replace("\u00b7rad/", "/").replace("rad\u00b7", "")
    return text.replace("m\u00b7rad/s", "m/s")


@style.styled
def reachable_heatmap(ds, path=None, x="a", y="omega", var=None, log=None, title=None,
                      available=None, curves=None, ax=None, factor=6, products=True):
    """``{param}_min`` over two grid axes; not engageable, constraint-bound and failed
    points visibly distinct, given boundary curves drawn over the map, the legend under
    the axes.

    Arguments:
        ds: a dataset from :func:`jaxpursuit.sweep` (other axes must be length 1).
        path: write the figure there (``.png``, ``.pdf``, ``.svg`` by suffix).
        x, y: the grid axes on the horizontal and vertical axis.
        var: the variable (default ``{param}_min``).
        log: log scale on both axes (default: the dataset's log axes).
        title: figure title (default: the model and its description).
        available: the thrust limit (default: the dataset's ``available``).
        curves: optional list of ``(x_values, y_values, label)`` drawn over the map
            (a traced boundary, a closed form). A curve on which ``x * y`` is constant is
            labelled with that value (``aω = 124 m/s``).
        ax: draw into these axes.
        factor: fine cells per grid cell and axis (1: one cell per grid point).
        products: label a curve on which ``x * y`` is constant with that value.

    Returns:
        the matplotlib figure.
    """
    param = ds.attrs.get("continuation_parameter", "eta")
    var = var or f"{param}_min"
    avail = float(ds.attrs.get("available", 1.0) if available is None else available)
    Z = ds[var].squeeze(drop=True).transpose(y, x).values.astype(float)
    st = ds["status"].squeeze(drop=True).transpose(y, x).values
    margins = {v[len("margin_"):]: ds[v].squeeze(drop=True).transpose(y, x).values
               .astype(float) for v in ds.data_vars if str(v).startswith("margin_")}
    X, Y = ds[x].values, ds[y].values
    logs = ds.attrs.get("log_axes", "").split(",")
    logx = (x in logs) if log is None else log
    logy = (y in logs) if log is None else log
    if ax is None:
        fig, ax = plt.subplots(figsize=(style.ONE_COLUMN, 2.9))
    else:
        fig = ax.figure
    ok = np.isfinite(Z)
    failed = ~ok & ~np.isin(st, (1, 2))  # not reached_end / max_steps: a real failure
    feas_grid = ok & (Z <= avail)
    for m in margins.values():
        feas_grid &= ~(m < 0)
    Xe, Ye, zf, binding, norm = _fine_cells(Z, failed, feas_grid, margins, X, Y, logx,
                                            logy, avail, factor)
    mesh = ax.pcolormesh(Xe, Ye, np.where(binding == 0, zf, np.nan), cmap="viridis",
                         norm=norm, rasterized=True, zorder=1)
    ax.pcolormesh(Xe, Ye, np.where(binding == 1, 1.0, np.nan), rasterized=True, zorder=1,
                  cmap=ListedColormap([C["grey"]]), vmin=0, vmax=1)
    cb = fig.colorbar(mesh, ax=ax, pad=0.03, fraction=0.06)
    cb.set_label(style.label(var, ds[var].attrs.get("units")))
    cb.ax.tick_params(labelsize=6.5)
    sv = style.symbol(var)
    handles = [Patch(facecolor=C["grey"], edgecolor="none",
                     label=f"not engageable: {sv} > {avail:g}")]
    handles += _constraint_regions(ax, ds, x, y, X, Y, Xe, Ye, logx, logy, margins, binding)
    if failed.any():
        ax.pcolormesh(Xe, Ye, np.where(binding == -1, 1.0, np.nan), rasterized=True,
                      cmap=ListedColormap([C["vermillion"]]), vmin=0, vmax=1, zorder=1)
        handles.append(Patch(facecolor=C["vermillion"], edgecolor="none",
                             label=f"branch failed ({int(failed.sum())} points; see status)"))
    ux_, uy_ = ds[x].attrs.get("units", ""), ds[y].attrs.get("units", "")
    for j, (cx, cy, lab) in enumerate(curves or []):
        color, ls, lw = _CURVE_STYLES[min(j, len(_CURVE_STYLES) - 1)]
        text = str(lab)
        if text.startswith("traced: "):
            text = f"traced boundary ({text[len('traced: '):]})"
        prod = _product_constant(cx, cy) if products else None
        if prod is not None:
            text += f": {style.symbol(x)}{style.symbol(y)} = {prod:.5g} " \
                    f"{_product_unit(ux_, uy_)}".rstrip()
        (ln,) = ax.plot(cx, cy, ls=ls, color=color, lw=lw, label=text, zorder=3)
        handles.append(ln)
    if not curves:
        # the level line where the grid values are finite on both sides (no interpolation
        # into undefined cells)
        if np.nanmin(Z, initial=np.inf) <= avail < np.nanmax(Z, initial=-np.inf):
            ax.contour(X, Y, Z, levels=[avail], colors="k", linewidths=1.0, zorder=3)
            handles.append(plt.Line2D([], [], color="k", lw=1.0,
                                      label=f"{sv} = {avail:g} (between grid points)"))
    if logx:
        ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    ax.set_xlim(Xe.min(), Xe.max())
    ax.set_ylim(Ye.min(), Ye.max())
    ax.set_xlabel(style.label(x, ux_))
    ax.set_ylabel(style.label(y, uy_))
    if title is None:
        model = ds.attrs.get("model", "")
        desc = re.sub(r"\b(eta|omega|phi|psi|rho)\b", lambda m: style.GREEK[m.group(1)],
                      str(ds.attrs.get("model_description", "")))
        title = f"reachable engagement set: {model}" + (f"\n({desc})" if desc else "")
    ax.set_title(style.wrap(title, fig, style.RC["axes.titlesize"]))
    style.legend_below(fig, handles, ncol=1, ax=ax, pad=0.03)
    if path:
        style.save(fig, path)
    return fig


def _fine_cells(Z, failed, feas_grid, margins, X, Y, logx, logy, avail, factor):
    """The map on ``factor`` fine cells per grid cell and axis: the continuous fields
    interpolated, the nearest grid point's flags elsewhere. Returns the fine cell edges,
    the value, the binding label of each cell (0 engageable, 1 thrust, 2 + j the j-th
    constraint, -1 failed) and the colour normalisation."""
    ok = np.isfinite(Z)
    zmin = np.nanmin(np.where(feas_grid, Z, np.nan)) if feas_grid.any() else avail
    use_log = zmin < 0.02 * avail
    norm = (LogNorm(vmin=max(zmin, avail * 1e-6), vmax=avail) if use_log
            else Normalize(vmin=0.0, vmax=avail))
    # fine grid: interpolate the continuous fields, nearest grid point elsewhere
    f = max(1, int(factor))
    Xe, ux = _refine(X, logx, f)
    Ye, uy = _refine(Y, logy, f)
    G = np.log10(np.where(Z > 0, Z, np.nan)) if use_log else Z
    # no engagement in the throttle range (not a failure) means above the limit: extend
    # the field one cell into those points, at least at the limit
    floor = np.log10(avail) if use_log else avail
    G_ext = _extend(G, ~ok & ~failed, floor + 1e-9 * max(1.0, abs(floor)))
    g_lin = _interp(G_ext, uy, ux)[0]
    g_near = _interp(G, uy, ux)[1]
    zf = np.where(np.isfinite(g_lin), g_lin, g_near)
    zf = 10 ** zf if use_log else zf
    fail_f = _interp(failed.astype(float), uy, ux)[1] > 0.5
    bound = {}
    for c, m in margins.items():
        m_lin, m_near = _interp(m, uy, ux)
        bound[c] = np.where(np.isfinite(m_lin), m_lin, m_near) < 0
    thrust_ok = np.isfinite(zf) & (zf <= avail)
    binding = np.zeros(zf.shape, int)       # 0 engageable, 1 thrust, 2.. constraints
    binding[~thrust_ok] = 1
    for i, c in enumerate(margins):
        binding[(binding == 0) & bound[c]] = 2 + i
    binding[fail_f] = -1
    return Xe, Ye, zf, binding, norm


def _constraint_regions(ax, ds, x, y, X, Y, Xe, Ye, logx, logy, margins, binding) -> list:
    """Fill and hatch the cells each constraint binds (a thin strip's grid points circled
    too); returns their legend handles."""
    handles = []
    xc = 10 ** (0.5 * (np.log10(Xe[1:]) + np.log10(Xe[:-1]))) if logx else \
        0.5 * (Xe[1:] + Xe[:-1])
    yc = 10 ** (0.5 * (np.log10(Ye[1:]) + np.log10(Ye[:-1]))) if logy else \
        0.5 * (Ye[1:] + Ye[:-1])
    fills = iter(_OTHER_FILL)
    for i, c in enumerate(margins):
        mask = binding == 2 + i
        if not mask.any():
            continue
        color, hatch = CONSTRAINT_FILL.get(c) or next(fills, (C["yellow"], "xx"))
        ax.pcolormesh(Xe, Ye, np.where(mask, 1.0, np.nan), rasterized=True, zorder=1,
                      cmap=ListedColormap([color]), vmin=0, vmax=1, alpha=0.75)
        with matplotlib.rc_context({"hatch.color": "0.15", "hatch.linewidth": 0.5}):
            ax.contourf(xc, yc, mask.astype(float), levels=[0.5, 1.5], colors="none",
                        hatches=[hatch], zorder=1.5)
        label = f"{c}-limited (thrust suffices)"
        if mask.mean() < 0.01:  # a thin strip: mark its grid points too, to be seen
            gy, gx = np.nonzero(ds["binding"].squeeze(drop=True).transpose(y, x).values
                                == 2 + i) if "binding" in ds else ((), ())
            if len(gx):
                ax.plot(X[gx], Y[gy], ls="none", marker="o", ms=2.6, mfc=color, mec="k",
                        mew=0.4, zorder=4)
                label += f"; its {len(gx)} grid point" + ("s" if len(gx) > 1 else "") + \
                    " circled"
        handles.append(Patch(facecolor=color, edgecolor="0.15", hatch=hatch, lw=0.0,
                             alpha=0.85, label=label))
    return handles
