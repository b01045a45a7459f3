"""The numbers behind a phase portrait: direction field, an ensemble of trajectories forwards
and backwards in time, and the equilibria in the window with their stability type.

Equilibria come from the continuation engine's Newton (``jaxpursuit.branch.find_equilibrium``)
and their type from the one classifier, :func:`jaxpursuit.stability.classify`, applied to
``linalg.eigvals(model.jacobian(x, p))``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from .. import linalg
from .._compile import jit
from ..models import Model, ModelError, get_model
from ..stability import TYPES, classify
from ._ensemble import ensemble
from ._initial import grid_states

__all__ = ["PortraitData", "portrait_data", "equilibria", "default_window"]


@dataclass(frozen=True)
class PortraitData:
    """Everything a phase-portrait figure shows (drawn by
    :func:`jaxpursuit.plot.portrait.phase_portrait`).

    Attributes:
        model_name, axes: the model and the two plotted states.
        xlim, ylim: the window.
        params: the parameter values (floats).
        field: ``(X, Y, U, V)`` direction field on a grid (2-state models), else ``None``;
            ``(U / dx, V / dy)`` is a unit vector, ``dx, dy`` the window's widths.
        trajectories: list of ``(S_i, 2)`` arrays (the valid part of each lane).
        directions: ``+1`` (forward) or ``-1`` (backward in time) per trajectory.
        starts: ``(M, 2)`` the start points.
        equilibria: list of dicts ``x`` (all states), ``type`` (text), ``n_unstable``,
            ``eigvals`` (complex list).
        units: the unit of each plotted state.
        axis_index: the indices of the plotted states in the state vector.
    """

    model_name: str
    axes: tuple
    xlim: tuple
    ylim: tuple
    params: dict
    field: tuple | None
    trajectories: list
    directions: list
    starts: np.ndarray
    equilibria: list
    units: tuple = ()
    axis_index: tuple = (0, 1)
    time: str = "t"
    status_counts: dict = field(default_factory=dict)


def default_window(model: Model, name: str, p: Mapping) -> tuple[float, float]:
    """A default plotting range for a state: ``r`` in ``(0, 2]`` (``R`` in ``(0, 2a]``),
    ``phi`` in ``[-pi, pi]``, ``k`` in ``[0, 1.5]`` (``V`` up to ``1.5 a omega``).

    Arguments:
        model: a :class:`~jaxpursuit.models.Model`.
        name: one of its states.
        p: its parameter values (``a`` and ``omega`` are used for ``R`` and ``V``).

    Returns:
        ``(lo, hi)`` in the state's unit; other states get their guess +- 1.
    """
    if name == "r":
        return (0.0, 2.0)
    if name == "R":
        return (0.0, 2.0 * float(p["a"]))
    if name == "phi":
        return (-math.pi, math.pi)
    if name == "k":
        return (0.0, 1.5)
    if name == "V" and "a" in p and "omega" in p:
        return (0.0, 1.5 * float(p["a"]) * float(p["omega"]))
    g = model.guess[model.states.index(name)]
    return (g - 1.0, g + 1.0)


def equilibria(model: Model | str, params: Mapping | None = None, guesses=None, tol=1e-12):
    """Equilibria found by Newton from the model's closed form and from ``guesses``,
    deduplicated (angles modulo their period), each with its stability type.

    Arguments:
        model: the model (or its name).
        params: parameter values.
        guesses: optional ``(M, n)`` starting points.
        tol: Newton tolerance.

    Returns:
        a list of dicts ``x``, ``type``, ``type_code``, ``n_unstable``, ``eigvals``; only
        converged, finite points inside the model's domain.
    """
    from ..branch import find_equilibrium  # the one Newton of the package

    model = get_model(model)
    p = model.parameters(params)
    x_cf, ok_cf = find_equilibrium(model, p, tol=tol)
    xs, oks = [np.asarray(x_cf)[None]], [np.asarray(ok_cf)[None]]
    if guesses is not None:
        g = jnp.asarray(guesses, jnp.float64)
        xg, okg = jit(jax.vmap(lambda x0: find_equilibrium(model, p, x0, tol=tol)))(g)
        xs.append(np.asarray(xg))
        oks.append(np.asarray(okg))
    xs = np.concatenate(xs)
    oks = np.concatenate(oks)
    out: list[dict] = []
    period = np.array([model.periodic.get(s, 0.0) for s in model.states])
    for x, ok in zip(xs, oks):
        if not ok or not np.all(np.isfinite(x)):
            continue
        if model.domain is not None and not float(model.domain(jnp.asarray(x), p)) > 0:
            continue
        dup = False
        for e in out:
            d = x - e["x"]
            d = np.where(period > 0, np.remainder(d + period / 2, np.where(period > 0, period, 1))
                         - period / 2, d)
            if np.max(np.abs(d)) < 1e-7 * (1 + np.max(np.abs(x))):
                dup = True
                break
        if dup:
            continue
        lam = linalg.eigvals(model.jacobian(jnp.asarray(x), p))
        n_unst, code = classify(lam)
        out.append(
            dict(
                x=np.asarray(x),
                type=TYPES[int(code)],
                type_code=int(code),
                n_unstable=int(n_unst),
                eigvals=[complex(v) for v in np.asarray(lam)],
            )
        )
    return out


def _wrap_into(x, lo, hi, period):
    """Shift an angle by whole periods into ``[lo, hi]`` where possible."""
    if period <= 0:
        return x
    k = np.floor((x - lo) / period)
    y = x - k * period
    return y if lo <= y <= hi else x


def portrait_data(
    model: Model | str,
    params: Mapping | None = None,
    *,
    axes: tuple[str, str] | None = None,
    xlim: tuple[float, float] | None = None,
    ylim: tuple[float, float] | None = None,
    fixed: Mapping | None = None,
    n_field: int = 21,
    n_starts: tuple[int, int] = (9, 7),
    t_span: float | None = None,
    n_save: int = 1000,
    both_directions: bool = True,
    rtol: float = 1e-8,
    atol: float = 1e-10,
) -> PortraitData:
    """Compute a phase portrait: direction field, trajectories, typed equilibria.

    Arguments:
        model: the model (or its name); a 2-state model gets a direction field, a larger
            one is shown projected on ``axes`` with the other states starting at ``fixed``.
        params: parameter values.
        axes: the two plotted states (default: the first two).
        xlim, ylim: the window (default: :func:`default_window`).
        fixed: start values of the states not plotted (models with more than 2 states).
        n_field: arrows per side of the direction field.
        n_starts: start points per side (a regular grid inside the window).
        t_span: integration time each way (default 30 in the model's time unit: psi, or
            ``30/omega`` seconds).
        n_save: points saved per trajectory.
        both_directions: also integrate backwards in time from each start (as pplane does).
        rtol, atol: tolerances.

    Returns:
        a :class:`PortraitData`.
    """
    model = get_model(model)
    p = model.parameters(params)
    axes = tuple(axes or model.states[:2])
    if len(axes) != 2 or any(a not in model.states for a in axes) or axes[0] == axes[1]:
        raise ModelError(
            f"portrait axes must be two different states of {model.name!r} "
            f"({', '.join(model.states)}), got {axes}"
        )
    xlim = tuple(map(float, xlim or default_window(model, axes[0], p)))
    ylim = tuple(map(float, ylim or default_window(model, axes[1], p)))
    for name, lim in ((axes[0], xlim), (axes[1], ylim)):
        if not (np.isfinite(lim).all() and lim[0] < lim[1]):
            raise ModelError(f"portrait window for {name!r} must be finite with lo < hi: {lim}")
    others = [s for s in model.states if s not in axes]
    fixed = dict(fixed or {})
    for s in others:
        if s not in fixed:
            fixed[s] = 0.0 if s in ("k", "V") else model.guess[model.states.index(s)]
    if t_span is None:
        t_span = 30.0 / float(p["omega"]) if model.time == "t" and "omega" in p else 30.0
    ix, iy = model.states.index(axes[0]), model.states.index(axes[1])

    starts = grid_states(
        model, {axes[0]: _inner(xlim, n_starts[0]), axes[1]: _inner(ylim, n_starts[1])}, fixed
    )
    mx, my = 0.02 * (xlim[1] - xlim[0]), 0.02 * (ylim[1] - ylim[0])
    bounds = {axes[0]: (xlim[0] - mx, xlim[1] + mx), axes[1]: (ylim[0] - my, ylim[1] + my)}
    scale = float(p["a"]) if model.time == "t" and "a" in p and "R" in model.states else 1.0
    r_c = 1e-3 * scale if model.domain is not None else None
    if r_c is not None and axes[0] in ("r", "R") and xlim[0] <= 0:
        bounds[axes[0]] = (-np.inf, xlim[1] + mx)  # r = 0 is the capture event, not a bound
    trajs, dirs, counts = _trajectories(model, starts, params, t_span, n_save, bounds, r_c,
                                        rtol, atol, both_directions, ix, iy)
    fld = _direction_field(model, p, xlim, ylim, n_field, ix, iy) if model.n == 2 else None

    guesses = grid_states(
        model, {axes[0]: _inner(xlim, 5), axes[1]: _inner(ylim, 5)}, fixed
    )
    eqs = []
    per = model.periodic
    for e in equilibria(model, params, guesses):
        x = e["x"].copy()
        x[ix] = _wrap_into(x[ix], *xlim, per.get(axes[0], 0.0))
        x[iy] = _wrap_into(x[iy], *ylim, per.get(axes[1], 0.0))
        if xlim[0] <= x[ix] <= xlim[1] and ylim[0] <= x[iy] <= ylim[1]:
            eqs.append({**e, "x": x})
    return PortraitData(
        model_name=model.name,
        axes=axes,
        xlim=xlim,
        ylim=ylim,
        params={k: float(v) for k, v in p.items()},
        field=fld,
        trajectories=trajs,
        directions=dirs,
        starts=starts[:, [ix, iy]],
        equilibria=eqs,
        units=(model.state_units[ix], model.state_units[iy]),
        axis_index=(ix, iy),
        time=model.time,
        status_counts=counts,
    )


def _inner(lim, n):
    """``n`` points strictly inside the window ``lim``, as ``(lo, hi, n)`` of a grid."""
    h = (lim[1] - lim[0]) / n
    return (lim[0] + h / 2, lim[1] - h / 2, n)


def _trajectories(model, starts, params, t_span, n_save, bounds, r_c, rtol, atol,
                  both_directions, ix, iy):
    """The portrait's trajectories from ``starts``, forwards (and backwards) in time, each
    projected on the two axes and continued to its last state; with the direction of each
    and the ensembles' status counts."""
    trajs, dirs, counts = [], [], {}
    for sign in (1.0, -1.0) if both_directions else (1.0,):
        ts = np.linspace(0.0, sign * t_span, n_save)
        e = ensemble(
            model, starts, params=params, t1=sign * t_span, save_ts=ts, bounds=bounds,
            r_capture=r_c, rtol=rtol, atol=atol,
        )
        for k, v in e.counts().items():
            counts[k] = counts.get(k, 0) + v
        ys = np.asarray(e.ys)
        xf = np.asarray(e.x_final)
        for lane in range(len(e)):
            y = ys[lane][np.all(np.isfinite(ys[lane]), axis=1)]
            end = xf[lane] if len(y) == 0 else np.asarray(model.continue_from(xf[lane], y[-1]))
            y = np.concatenate([y, end[None]], axis=0)[:, [ix, iy]]
            if len(y) > 1:
                trajs.append(y)
                dirs.append(int(sign))
    return trajs, dirs, counts


def _direction_field(model, p, xlim, ylim, n_field, ix, iy):
    """Unit arrows (relative to the window) of a 2-state field on an ``n_field`` grid."""
    gx = np.linspace(*_inner(xlim, n_field))
    gy = np.linspace(*_inner(ylim, n_field))
    X, Y = np.meshgrid(gx, gy)
    pts = np.zeros((X.size, 2))
    pts[:, ix], pts[:, iy] = X.ravel(), Y.ravel()
    F = np.asarray(jit(jax.vmap(lambda x: model.f(x, p)))(jnp.asarray(pts)))
    wx, wy = xlim[1] - xlim[0], ylim[1] - ylim[0]
    U, V = F[:, ix].reshape(X.shape) / wx, F[:, iy].reshape(X.shape) / wy
    with np.errstate(invalid="ignore", divide="ignore"):
        norm = np.hypot(U, V)
        ok = np.isfinite(norm) & (norm > 0)
        U = np.where(ok, U / np.where(ok, norm, 1.0), np.nan) * wx
        V = np.where(ok, V / np.where(ok, norm, 1.0), np.nan) * wy
    return X, Y, U, V  # data units; unit length relative to the window
