"""The boundary of the reachable engagement set as curves in two parameters.

:func:`boundary` follows the engagement event with the throttle held at its available value
(or a declared constraint where it starts to bind); :func:`reachable_boundary` goes on
from every corner where another limit takes over, until the boundary is closed or leaves
the range. Both are event curves of :mod:`jaxpursuit.curves` (branches of the augmented
system).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .._compile import jit
from ..curves import CurveError, curve_settings, default_range, event_curve, limit_curve
from ..models import get_model

__all__ = ["boundary", "reachable_boundary"]


def boundary(model, params=("a", "omega"), *, param="eta", engage=None, start=None, stop=None,
             available=1.0, at=None, range=None, settings=None):
    """The engagement boundary of the reachable set as a curve in ``params``: where the
    minimal engaging ``param`` (the throttle) equals ``available``, or where a declared
    constraint starts to bind at engagement.

    Arguments:
        model: a model or its name.
        params: the plane of the curve (default ``("a", "omega")``).
        param: the branch parameter whose minimal engaging value is bounded (``eta``).
        engage: the engagement event (default: the model's, see
            :func:`jaxpursuit.branch.engagement_condition`).
        start, stop: the branch range on which engagement is located (default
            ``1e-3 * available`` to ``10 * available``: the start point may lie outside
            the reachable set, the boundary is then approached from there).
        available: the largest value of ``param`` (full thrust: 1).
        at: the other parameters and the start point of the curve.
        range: ``(lo, hi)`` of ``params[1]`` along the curve.
        settings: continuation :class:`~jaxpursuit.branch.Settings` of the curve (default
            :func:`jaxpursuit.curves.curve_settings`).

    Returns:
        a :class:`jaxpursuit.curves.Curve` (``limit``: ``thrust`` or the binding constraint).
    """
    model = get_model(model)
    if param in params:
        raise CurveError(f"{param!r} is the bounded parameter; the curve's parameters must be "
                         "two others")
    start = 1e-3 * available if start is None else start
    stop = min(10.0 * available, model.params[param].upper) if stop is None else stop
    return event_curve(model, engage, params, branch=param, start=start, stop=stop, at=at,
                       hold=available, range=range, settings=settings)


def _on_boundary(model, cur, branch, hold, tol=1e-9):
    """Per point of a limit curve: whether every other limit holds there (the point is on
    the boundary of the reachable set, not beyond a corner)."""
    q = {k: jnp.asarray(v, jnp.float64) for k, v in model.parameters(cur.base).items()}
    n = cur.n_points
    cols = {k: jnp.asarray(v) for k, v in cur.values.items() if k in model.params}
    X = jnp.asarray(np.stack([cur.values[s] for s in model.states], axis=1))

    def one(x, pv):
        qq = dict(q)
        qq.update(pv)
        ms = [jnp.asarray(fn(x, qq), jnp.float64) for c, fn in model.constraints.items()
              if c != cur.limit]
        m = jnp.min(jnp.stack(ms)) if ms else jnp.inf
        return (m >= -tol) & (qq[branch] <= hold * (1 + tol) + tol)

    if n == 0:
        return np.zeros(0, bool)
    return np.asarray(jit(jax.vmap(one))(X, cols))


def reachable_boundary(model, params=("a", "omega"), *, param="eta", engage=None, start=None,
                       stop=None, available=1.0, at=None, range=None, settings=None,
                       max_segments=8):
    """The whole boundary of the reachable engagement set in ``params``: the curve of
    :func:`boundary`, then from every corner (where another limit starts to bind) the curve
    of that limit, until no new corner is met.

    Arguments:
        model: a model or its name.
        params: the plane of the curves (default ``("a", "omega")``).
        param: the branch parameter whose minimal engaging value is bounded (``eta``).
        engage: the engagement event (default: the model's, see
            :func:`jaxpursuit.branch.engagement_condition`).
        start, stop: the branch range on which engagement is located (as in
            :func:`boundary`: default ``1e-3 * available`` to ``10 * available``).
        available: the largest value of ``param`` (full thrust: 1).
        at: the other parameters and the start point of the first curve.
        range: ``(lo, hi)`` of ``params[1]`` along the curves (default: a range around the
            start value).
        settings: continuation :class:`~jaxpursuit.branch.Settings` of each curve (default
            :func:`jaxpursuit.curves.curve_settings`).
        max_segments: at most this many curves in all (the first included).

    Returns:
        a list of :class:`jaxpursuit.curves.Curve` segments; each has ``limit`` and, in
        ``extra_columns``, ``on_boundary`` (1 where every other limit holds: the part that
        bounds the set).
    """
    model = get_model(model)
    first = boundary(model, params, param=param, engage=engage, start=start, stop=stop,
                     available=available, at=at, range=range, settings=settings)
    p1, p2 = params
    fixed_all = {k: float(v) for k, v in model.parameters(at or {}).items()}
    spec = first.spec  # the event as located for the first curve
    lo, hi = range if range is not None else default_range(model, p2, fixed_all[p2])
    settings = settings or curve_settings()
    segs = [first]
    hold_name = f"{param}={available!r}"
    queue = [(first, e) for e in first.events]
    while queue and len(segs) < max_segments:
        seg, e = queue.pop(0)
        if e["kind"] in model.constraints and e["kind"] != seg.limit:
            new = e["kind"]
        elif e["kind"] == hold_name and seg.limit != "thrust":
            new = "thrust"
        else:
            continue
        if any(s.limit == new and any(all(abs(f[k] - e[k]) <= 1e-7 * abs(e[k]) for k in params)
                                      for f in s.events) for s in segs):
            continue  # that limit's curve through this corner is traced already
        if not lo < e[p2] < hi:
            continue
        x = np.array([e["state"][s] for s in model.states])
        vals = {p1: e[p1], param: e.get(param, available)}
        try:
            cur = limit_curve(model, spec, new, params, param, available, x, vals,
                               fixed_all, e[p2], lo, hi, settings)
        except Exception as err:  # a corner that cannot be continued: reported, not fatal
            seg.events.append({**e, "kind": f"{e['kind']} (not continued: {err})"})
            continue
        segs.append(cur)
        queue += [(cur, ev) for ev in cur.events]
    for s in segs:
        s.extra_columns["on_boundary"] = _on_boundary(model, s, param, available).astype(int)
    return segs
