"""Derivatives of refined event locations by the implicit function theorem.

An event of a branch in ``param`` (the minimal engaging throttle, a fold, a level
crossing) is a regular zero ``y* = (x*, param*)`` of ``G(y, theta) = [f; g]`` (the
defining system of :mod:`jaxpursuit.curves._conditions`), so
``dy*/dtheta = -G_y^{-1} G_theta``: one small linear solve at the refined point, never a
derivative through the continuation loop. :func:`event_location` is a JAX function of the
parameters with that derivative as its ``custom_jvp``, so ``jax.grad``, ``jax.jacfwd`` and
``jax.vmap`` over grids work on it.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from .._compile import jit
from ..branch import (
    K_BOUNDARY,
    K_FOLD,
    K_HOPF,
    K_LEVEL,
    ContinuationProblem,
    Settings,
    continuation,
    newton,
)
from ..linalg import solve
from ..models import get_model
from ._conditions import EventSpec, condition, field

__all__ = ["event_location", "sensitivity"]


def defining_system(model, spec: EventSpec, param: str):
    """``G(y, q)`` with ``y = (x, param)``: zero exactly at the event."""
    F = field(model, spec)

    def G(y, q):
        qq = dict(q)
        qq[param] = y[-1]
        x = y[:-1]
        return jnp.concatenate([jnp.asarray(F(x, qq), jnp.float64),
                                jnp.asarray(condition(model, spec, x, qq), jnp.float64)[None]])

    return G


@functools.lru_cache(maxsize=64)
def _locator(model, spec: EventSpec, param: str, max_steps: int):
    levels = list(model.levels)
    lev_idx = -1
    if spec.kind in ("level", "touch") and spec.level.expr != "boundary":
        exprs = [getattr(lv, "expr", lv) for lv in levels]
        if spec.level.expr not in exprs:
            levels.append(spec.level)
            exprs.append(spec.level.expr)
        lev_idx = exprs.index(spec.level.expr)
    prob = ContinuationProblem(model, param, levels)
    G = defining_system(model, spec, param)
    settings = Settings(max_steps=max_steps, max_events=16)
    if spec.kind == "fold":
        kind = K_FOLD
    elif spec.kind == "hopf":
        kind = K_HOPF
    elif lev_idx < 0:
        kind = K_BOUNDARY
    else:
        kind = K_LEVEL

    def full(q, y):
        qq = dict(q)
        qq[param] = y[-1]
        return qq

    @jax.custom_jvp
    def locate(q, start, stop):
        b = continuation(prob, start, stop, params=q, settings=settings)
        ev = b.events
        m = ev.kind == kind
        if kind == K_LEVEL:
            m = m & (ev.level == lev_idx)
        found = jnp.any(m)
        i = jnp.argmax(m)
        y0 = jnp.concatenate([ev.x[i], ev.param[i][None]])
        y0 = jnp.where(found, y0, jnp.concatenate([b.x[0], b.param[0][None]]))
        y, conv, _ = newton(lambda y: G(y, full(q, y)), y0, 1e-13, 30)
        return jnp.where(found & conv, y, jnp.nan)

    @locate.defjvp
    def _jvp(primals, tangents):
        q, start, stop = primals
        dq = tangents[0]
        y = locate(q, start, stop)
        Gy = jax.jacfwd(lambda v: G(v, full(q, v)))(y)
        _, Gq_dq = jax.jvp(lambda qq: G(y, full(qq, y)), (q,), (dq,))
        return y, -solve(Gy, Gq_dq)

    return locate


def event_location(model, spec: EventSpec, param: str, params, start, stop, *,
                   max_steps: int = 256):
    """``(value, x)``: the event ``spec`` on the branch in ``param`` from ``start`` to
    ``stop``, refined onto its defining system; differentiable in ``params`` by the
    implicit function theorem (``jax.grad``/``jacfwd``), vmappable.

    Arguments:
        model: a model or its name.
        spec: the event (from :func:`jaxpursuit.curves.locate_event`, which resolves a
            level into a crossing or a touch and picks the field).
        param: the branch parameter.
        params: name -> value of every other parameter (defaults filled in).
        start, stop: the branch range.

    Returns:
        ``(value, x)`` (NaN where the branch has no such event).
    """
    model = get_model(model)
    q = model.parameters({k: v for k, v in dict(params).items() if k != param})
    q.pop(param)
    y = _locator(model, spec, param, max_steps)(q, jnp.asarray(start, jnp.float64),
                                                jnp.asarray(stop, jnp.float64))
    return y[-1], y[:-1]


@functools.lru_cache(maxsize=32)
def _value_and_grad(model, spec, param):
    """One compiled program for the value, the gradient and the finite differences."""

    def value_of(q, start, stop):
        return event_location(model, spec, param, q, start, stop)[0]

    return jit(jax.value_and_grad(value_of))


def _default_range(model, engage, param, fixed, available, ps):
    """``(start, stop, spec)`` of the first default branch range on which the event is
    found: up from a small throttle, else down from twice the available one."""
    from ._curve import CurveError, locate_event

    up = (1e-3 * available, min(10.0 * available, ps.upper))
    down = (min(2.0 * available, ps.upper), 1e-3 * available)
    try:
        return (*up, locate_event(model, engage, param, *up, fixed)[0])
    except CurveError as first:
        try:
            return (*down, locate_event(model, engage, param, *down, fixed)[0])
        except CurveError:
            raise first from None


def sensitivity(model, at=None, wrt=None, *, param="eta", engage=None, start=None, stop=None,
                available=1.0, fd_step=1e-5):
    """Derivatives of the minimal engaging ``param`` (or another event) with respect to
    model parameters, by the implicit function theorem, checked by central differences.

    Arguments:
        model: a model or its name.
        at: the parameter values of the point.
        wrt: the parameters to differentiate by (default: all but ``param``).
        param: the branch parameter (``eta``).
        engage: the event (default: the model's engagement condition).
        start, stop: the branch range. Default: up from ``1e-3 * available`` to ``10 *
            available`` (within the parameter's range); where that branch has no such
            event, down from ``2 * available`` to ``1e-3 * available`` (the back-side start
            of a pursuer with induced drag, whose branch exists at high throttle only).
        fd_step: relative step of the finite-difference check.

    Returns:
        a dict: ``value`` (the event's ``param``), ``event`` (its label), and ``rows``:
        per parameter ``name``, ``value``, ``derivative``, ``elasticity``
        (``p / value * derivative``) and ``finite_difference``.
    """
    from ._curve import locate_event

    model = get_model(model)
    at = dict(at or {})
    ps = model.params[param]
    p = model.parameters(at)
    fixed = {k: float(v) for k, v in p.items() if k != param}
    if start is None and stop is None:
        start, stop, spec = _default_range(model, engage, param, fixed, available, ps)
    else:
        start = 1e-3 * available if start is None else start
        stop = min(10.0 * available, ps.upper) if stop is None else stop
        spec, _, _ = locate_event(model, engage, param, start, stop, fixed)
    wrt = [k for k in model.params if k != param] if wrt is None else list(wrt)
    for k in wrt:
        model.check_name(k)
        if k == param:
            raise ValueError(f"{param!r} is the event's own parameter; differentiate by others")

    vg = _value_and_grad(model, spec, param)
    lims = (jnp.float64(start), jnp.float64(stop))
    val = lambda q: vg(q, *lims)[0]  # noqa: E731
    q0 = {k: jnp.float64(v) for k, v in fixed.items()}
    value, grads = vg(q0, *lims)
    value = float(value)
    rows = []
    for k in wrt:
        h = fd_step * max(abs(fixed[k]), 1e-8)
        up = dict(q0)
        dn = dict(q0)
        up[k] = q0[k] + h
        dn[k] = q0[k] - h
        fd = (float(val(up)) - float(val(dn))) / (2 * h)
        d = float(grads[k])
        rows.append({"name": k, "value": fixed[k], "derivative": d,
                     "elasticity": fixed[k] / value * d if value != 0 else np.nan,
                     "finite_difference": fd})
    return {"value": value, "param": param, "event": spec.label, "rows": rows,
            "at": {k: fixed[k] for k in model.params if k != param}}
