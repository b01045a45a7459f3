"""Does a traced boundary agree with a sweep's grid? (Crossings against feasibility flips.)"""

from __future__ import annotations

import numpy as np

__all__ = ["boundary_agreement", "boundary_for_sweep"]


def _crossings(cx, cy, y0, logx, logy):
    """x where the polyline (cx, cy) crosses the horizontal line y = y0."""
    X = np.log(cx) if logx else np.asarray(cx, float)
    Y = (np.log(cy) if logy else np.asarray(cy, float)) - (np.log(y0) if logy else y0)
    out = []
    for i in range(len(Y) - 1):
        if not (np.isfinite(Y[i]) and np.isfinite(Y[i + 1])):
            continue
        if Y[i] == 0 or (Y[i] < 0) != (Y[i + 1] < 0):
            t = Y[i] / (Y[i] - Y[i + 1]) if Y[i] != Y[i + 1] else 0.0
            out.append(X[i] + t * (X[i + 1] - X[i]))
    out = np.array(out)
    return np.exp(out) if logx else out


def boundary_agreement(ds, curves, x="a", y="omega"):
    """Compare a sweep's ``feasible`` flags with traced boundary curves, row by row of the
    grid: every flip of ``feasible`` between neighbouring points along ``x`` must have a
    traced crossing between them, and every crossing inside the grid a flip (for the parts
    of the curves that bound the set, ``on_boundary``).

    Arguments:
        ds: a sweep dataset over (at least) the axes ``x`` and ``y``.
        curves: :class:`jaxpursuit.curves.Curve` objects in the plane ``(x, y)``.
        x, y: the grid axes.

    Returns:
        a dict: ``flips`` (feasibility flips on the grid), ``bracketed`` (flips with a
        crossing between the two points), ``crossings`` (curve crossings inside the grid),
        ``matched`` (crossings at a flip), ``agree`` (all flips bracketed, all crossings
        matched).
    """
    feas = ds["feasible"].squeeze(drop=True).transpose(x, y).values
    X, Y = ds[x].values, ds[y].values
    logs = ds.attrs.get("log_axes", "").split(",")
    logx, logy = x in logs, y in logs
    flips = bracketed = crossings = matched = 0
    for j, y0 in enumerate(Y):
        xs = []
        for c in curves:
            on = c.extra_columns.get("on_boundary")
            cy = np.asarray(c.values[y], float)
            if on is not None:
                cy = np.where(on == 1, cy, np.nan)
            xs.append(_crossings(c.values[x], cy, y0, logx, logy))
        xs = np.concatenate(xs) if xs else np.zeros(0)
        col = feas[:, j]
        for i in range(len(X) - 1):
            if col[i] < 0 or col[i + 1] < 0:
                continue
            between = np.any((xs > min(X[i], X[i + 1])) & (xs < max(X[i], X[i + 1])))
            if col[i] != col[i + 1]:
                flips += 1
                bracketed += int(between)
        for xc in xs:
            if not X.min() < xc < X.max():
                continue
            crossings += 1
            i = int(np.searchsorted(X, xc)) - 1
            if col[i] >= 0 and col[i + 1] >= 0 and col[i] != col[i + 1]:
                matched += 1
    return {"flips": flips, "bracketed": bracketed, "crossings": crossings,
            "matched": matched, "agree": flips == bracketed and crossings == matched}


def boundary_for_sweep(ds, model, x="a", y="omega", engage=None, all_limits=None):
    """Trace the engagement boundary over a sweep's grid: started from the feasible grid
    point with the median minimal throttle, over the range of ``y``.

    Arguments:
        ds: a sweep dataset (its attributes give the parameter, the fixed values and the
            available throttle).
        model: the model (object or name).
        x, y: the grid axes of the plane.
        engage: the engagement event (default: the sweep's).
        all_limits: follow every limit from corner to corner (default: where the model
            declares constraints).

    Returns:
        a list of :class:`jaxpursuit.curves.Curve` (segments of the boundary).
    """
    import json

    from ..models import get_model
    from .boundary import boundary, reachable_boundary

    model = get_model(model)
    param = ds.attrs.get("continuation_parameter", "eta")
    avail = float(ds.attrs.get("available", 1.0))
    var = f"{param}_min"
    sub = ds.squeeze(drop=True)
    feas = sub["feasible"].transpose(x, y).values
    em = sub[var].transpose(x, y).values
    ok = np.argwhere((feas == 1) & np.isfinite(em))
    if len(ok) == 0:
        raise ValueError("no grid point engages: nothing to start the boundary from")
    vals = em[tuple(ok.T)]
    i, j = ok[np.argsort(vals)[len(vals) // 2]]
    at = dict(json.loads(ds.attrs.get("fixed_parameters", "{}")))
    at.pop(param, None)
    at.update({x: float(ds[x].values[i]), y: float(ds[y].values[j])})
    Y = ds[y].values
    span = (float(Y.min()), float(Y.max()))
    pad = (span[0] / 1.5, span[1] * 1.5) if span[0] > 0 else (span[0] - 1.0, span[1] + 1.0)
    start = ds.attrs.get("start")
    stop = float(ds.attrs.get("stop", avail))
    start = float(start) if isinstance(start, (int, float, np.floating)) else None
    engage = engage or (ds.attrs.get("engage") or None)
    if engage and engage.startswith("boundary"):
        engage = "boundary"
    follow = bool(model.constraints) if all_limits is None else all_limits
    kw = dict(param=param, engage=engage, start=start, stop=stop, available=avail, at=at,
              range=pad)
    if follow:
        return reachable_boundary(model, (x, y), **kw)
    return [boundary(model, (x, y), **kw)]
