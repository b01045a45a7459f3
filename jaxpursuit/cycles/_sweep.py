"""Sweeps of cycle quantities over a grid of parameters: at every grid point a family of
cycles is continued, and what a bifurcation study reads off it is kept — the period and
state range of the cycle at given values of the continued parameter, the first fold of
cycles and the first period doubling. The families run through the grid machinery of
equilibrium sweeps (:func:`jaxpursuit.batch.run_chunked`): chunks of lanes in one compiled
program, checkpoints, resume, several devices."""

from __future__ import annotations

import hashlib
import math

import jax
import jax.numpy as jnp
import numpy as np

from ..batch import ChunkStore, Grid, grid_workers, run_chunked
from ..branch import EVENT_KINDS, STATUS, Settings, continuation_batch
from ..models import ModelError, get_model
from ._flow import check_method, flow
from ._shooting import _unpack, section_params
from ._start import CycleGuess

__all__ = ["sweep_cycles"]

_FOLD, _LEVEL = EVENT_KINDS.index("fold"), EVENT_KINDS.index("level")


def _first(ev, mask):
    """Per lane: the index of the first event where ``mask`` holds (and whether any)."""
    valid = mask & (jnp.arange(ev.kind.shape[-1]) < ev.count[..., None])
    return jnp.argmax(valid, axis=-1), jnp.any(valid, axis=-1)


def _first_param(ev, mask):
    """Per lane: the parameter of the first event where ``mask`` holds, NaN where none."""
    j, has = _first(ev, mask)
    return jnp.where(has, jnp.take_along_axis(ev.param, j[:, None], 1)[:, 0], jnp.nan)


def _cycle_at(model, param, value, ev, level, base_p, segments, k_seg, method):
    """Per lane: the period and the state range over the orbit of the cycle recorded by
    the level event ``level`` (``param = value``); NaN where the family does not reach it."""
    j, has = _first(ev, (ev.kind == _LEVEL) & (ev.level == level))
    u = jnp.take_along_axis(ev.x, j[:, None, None], 1)[:, 0]
    n = model.n

    def orbit(u, p):
        xs, T = _unpack(u, n, segments)
        pp = model.parameters({**p, param: value})
        tr = jax.vmap(lambda y: flow(model.f, y, T / segments, pp, k_seg,
                                     record=True, method=method)[1])(xs)
        tr = tr.reshape(-1, n)
        return T, tr.min(0), tr.max(0)

    T, mn, mx = jax.vmap(orbit)(u, base_p)
    return (jnp.where(has, T, jnp.nan), jnp.where(has[:, None], mn, jnp.nan),
            jnp.where(has[:, None], mx, jnp.nan))


def _check(model, param, method, grid, log, params, at, guess):
    """The arguments of :func:`sweep_cycles` checked before any work: returns the grid,
    the fixed parameters and the recorded values of ``param``."""
    model.check_name(param)
    check_method(method)
    grid = grid if isinstance(grid, Grid) else Grid(grid, log=log)
    fixed = {k: float(v) for k, v in (params or {}).items()}
    grid.check_parameters(model, param, fixed, "at=")
    at = [float(v) for v in np.atleast_1d(np.asarray(at, float))]
    if not all(math.isfinite(v) for v in at):
        raise ModelError(f"at = {at}: give finite values of {param!r}")
    if not callable(guess):
        raise ModelError("guess must be a function of a grid point's parameters returning "
                         "a CycleGuess (e.g. lambda p: cycles.from_hopf(...))")
    return grid, fixed, at


def sweep_cycles(model, param: str, guess, stop, grid, *, at=(), params=None, log=(),
                 steps: int = 200, segments: int = 1, method: str = "rk8",
                 period_doubling: bool | None = None, bounds=None,
                 settings: Settings | None = None, chunk: int = 256, out=None,
                 resume: bool = False, progress=True, workers: int | None = None):
    """At every point of ``grid``, the family of cycles from ``guess(point)`` continued in
    ``param`` towards ``stop``, and its quantities as a dataset over the grid.

    Arguments:
        model: a model or its name.
        param: the continued parameter.
        guess: ``guess(p) -> CycleGuess``, the first cycle of the family at the grid point
            whose parameters are ``p`` (every parameter of the model, floats: defaults,
            ``params``, the point's grid values); it is called once per grid point before
            any family runs (a closed form, or :func:`from_hopf` / :func:`from_orbit`).
            Where it raises, the point is ``start_failed``; the count and the first
            failure are the dataset's attributes ``guess_failed`` and
            ``guess_first_failure``.
        stop: where each family ends (as in :func:`continue_cycles`).
        grid: name -> values of other parameters, or a :class:`jaxpursuit.batch.Grid`.
        at: values of ``param`` at which to record the cycle (refined level events): its
            period and the minimum and maximum of every state over the orbit.
        params: fixed values of the remaining parameters.
        log: logarithmic grid axes (as in :func:`jaxpursuit.sweep`).
        steps, segments, method, period_doubling, bounds: as in :func:`continue_cycles`
            (``period_doubling`` by default for three or more states).
        settings: the engine's :class:`jaxpursuit.Settings` (default
            :func:`jaxpursuit.cycles.cycle_settings`, with the chord corrector).
        chunk: families per compiled batch.
        out: netCDF path; finished chunks are checkpointed in ``OUT.chunks/``.
        resume: continue a killed run from its checkpoints.
        progress: a line per chunk on stderr (or a callable, see
            :func:`jaxpursuit.batch.run_chunked`).
        workers: chunks computed at once, in threads (default
            :func:`jaxpursuit.batch.grid_workers`); the answers do not depend on it.

    Returns:
        an ``xarray.Dataset`` over the grid with ``status`` (the engine's status of each
        family), ``n_cycles``, ``fold`` (the first fold of cycles, NaN where none),
        ``period_doubling`` (the first, NaN where none or not watched) and, for each
        value ``v`` of ``at`` (the ``at`` coordinate), ``period``, ``<state>_min`` and
        ``<state>_max`` of the cycle at ``param = v`` (NaN where the family does not
        reach ``v``). A grid point whose guess fails, or whose family cannot start, has
        its status and NaN values; the others are computed.
    """
    from ._family import _problem, cycle_settings
    from ._levels import _cycle_levels

    model = get_model(model)
    grid, fixed, at = _check(model, param, method, grid, log, params, at, guess)
    workers = grid_workers(workers)
    nn = model.n * segments + 1
    pts = grid.points()
    defaults = {k: float(v) for k, v in model.parameters(fixed).items()}
    ok, starts, U0, X, V, first_error, winding = _first_cycles(
        model, param, guess, pts, defaults, steps, segments, method)
    fill = int(np.argmax(ok))  # failed points run a copy of a good one and are masked
    starts[~ok], U0[~ok], X[~ok], V[~ok] = starts[fill], U0[fill], X[fill], V[fill]
    levels = tuple(f"{param}={v!r}" for v in at)
    sm, prob = _problem(model, param, X[fill], V[fill], steps, segments, method, levels,
                        period_doubling, False, None, winding)
    pd_on = len(_cycle_levels(sm, (), period_doubling, False)) > 0
    sec = {k: np.asarray(v) for k, v in section_params(sm, X, V).items()}
    settings = settings or cycle_settings()
    settings.check()
    k_seg = sm.shooting["steps"]
    stop_a = jnp.asarray(float(stop), jnp.float64)
    lo_hi = None if bounds is None else tuple(float(b) for b in bounds)
    names_u = [f"_u{j}" for j in range(nn)]

    def chunk_fn(vals):
        x0 = jnp.stack([vals[k] for k in names_u], axis=-1)
        q = {k: vals[k] for k in list(grid.names) + list(sec)}
        q.update({k: jnp.full(x0.shape[:1], v) for k, v in fixed.items()})
        b = continuation_batch(prob, vals["_start"], stop_a, params=q, x0=x0,
                               settings=settings, bounds=lo_hi)
        ev = b.events
        out = {"status": b.status, "n_cycles": b.count,
               "fold": _first_param(ev, ev.kind == _FOLD)}
        if pd_on:
            out["period_doubling"] = _first_param(
                ev, (ev.kind == _LEVEL) & (ev.level == len(at)))
        base_p = {k: v for k, v in q.items() if k in model.params}
        for a, v in enumerate(at):
            out[f"period@{a}"], out[f"min@{a}"], out[f"max@{a}"] = _cycle_at(
                model, param, v, ev, a, base_p, segments, k_seg, method)
        return out

    inputs = {**{k: v for k, v in pts.items()}, **sec, "_start": starts,
              **{k: U0[:, j] for j, k in enumerate(names_u)}}
    meta = {"kind": "cycles", "model": model.name, "param": param, "stop": float(stop),
            "grid": grid.fingerprint(), "axes": list(grid.names), "fixed": fixed, "at": at,
            "steps": steps, "segments": segments, "method": method, "bounds": lo_hi,
            "period_doubling": pd_on, "winding": winding, "chunk": chunk,
            "settings": repr(settings),
            "starts": hashlib.sha256(np.ascontiguousarray(U0).tobytes()
                                     + starts.tobytes()).hexdigest()}
    if out is not None:
        meta["model_fingerprint"] = model.fingerprint()
    store = ChunkStore(f"{out}.chunks", meta, resume) if out is not None else None
    res = run_chunked(chunk_fn, inputs, chunk, store=store, progress=progress,
                      label="cycles", jit=True,
                      workers=workers)
    if res is None:  # one of several processes, not the first
        return None
    ds = _dataset(model, param, stop, grid, at, res, ok, pd_on, first_error,
                  {"steps": steps, "segments": segments, "method": method})
    if out is not None:
        ds.to_netcdf(out)
    return ds


def _first_cycles(model, param, guess, pts, defaults, steps, segments, method):
    """The first cycle of every grid point's family, host side, before any family runs.
    Returns ``(ok, start values, start states of the shooting model, points on the
    orbits, the field there, the first failure's text, the winding)``; a point whose
    guess fails (or winds otherwise than the first good one: one shooting model serves
    the grid) is flagged in ``ok`` and the others go on."""
    from ._family import _start_state
    from ._shooting import check_winding

    winding = None

    n, nn = model.n, model.n * segments + 1
    N = len(next(iter(pts.values())))
    ok = np.ones(N, bool)
    starts, U0 = np.zeros(N), np.zeros((N, nn))
    X, V = np.zeros((N, n)), np.zeros((N, n))
    first_error = None
    for i in range(N):
        p = {**defaults, **{k: float(v[i]) for k, v in pts.items()}}
        try:
            g = guess(p)
            if not isinstance(g, CycleGuess) or g.param != param:
                raise ModelError(f"guess returned {type(g).__name__}, not a CycleGuess in "
                                 f"{param!r}")
            pv = model.parameters({**p, param: g.value})
            x = np.asarray(g.x, float)
            v = np.asarray(model.f(jnp.asarray(x), pv), float)
            if x.shape != (n,) or not np.linalg.norm(v) > 0:
                raise ModelError("the guess's point is not on an orbit")
            w = check_winding(model, g.winding)
            if winding is not None and w != winding:
                raise ModelError(f"the guess winds {w}, the first good point's {winding}: "
                                 "every family of a sweep makes the same turns")
            U0[i] = _start_state(model, CycleGuess(param, g.value, x, g.period, p),
                                 steps, segments, method)
            starts[i], X[i], V[i] = g.value, x, v
            winding = w
        except Exception as e:  # this point has no first cycle; reported, the others run
            ok[i] = False
            first_error = first_error or (
                f"{type(e).__name__}: {e} (at {', '.join(f'{k} = {p[k]:g}' for k in pts)})")
    if not ok.any():
        raise ModelError(f"no grid point has a first cycle: guess failed everywhere; the "
                         f"first failure: {first_error}")
    return ok, starts, U0, X, V, first_error, winding


def _dataset(model, param, stop, grid, at, res, ok, pd_on, first_error, shooting):
    """The dataset over the grid from the families' per-lane results (points without a
    first cycle: status ``start_failed``, NaN values)."""
    import xarray as xr

    shape, dims = grid.shape, tuple(grid.names)
    status = res["status"].astype(np.int32)
    status[~ok] = STATUS.index("start_failed")
    n_cyc = np.where(ok, res["n_cycles"], 0)

    def grid_of(a, extra=()):
        a = np.array(a, float)
        a[~ok] = np.nan
        return a.reshape(shape + extra)

    coords = {k: (k, v, {"units": model.params[k].unit}) for k, v in grid.axes.items()}
    data = {"status": (dims, status.reshape(shape),
                       {"meaning": "index into jaxpursuit.STATUS: " + ", ".join(STATUS)}),
            "n_cycles": (dims, n_cyc.reshape(shape)),
            "fold": (dims, grid_of(res["fold"]),
                     {"long_name": f"first fold of cycles ({param})"})}
    if pd_on:
        data["period_doubling"] = (dims, grid_of(res["period_doubling"]),
                                   {"long_name": f"first period doubling ({param})"})
    if at:
        coords["at"] = ("at", np.asarray(at), {"long_name": f"{param} of the recorded cycle"})
        data["period"] = (dims + ("at",), np.stack(
            [grid_of(res[f"period@{a}"]) for a in range(len(at))], axis=-1))
        for s_i, s in enumerate(model.states):
            for w in ("min", "max"):
                data[f"{s}_{w}"] = (dims + ("at",), np.stack(
                    [grid_of(res[f"{w}@{a}"][:, s_i]) for a in range(len(at))], axis=-1))
    attrs = {"model": model.name, "param": param, "stop": float(stop), **shooting,
             "guess_failed": int((~ok).sum())}
    if first_error:
        attrs["guess_first_failure"] = first_error
    return xr.Dataset(data, coords=coords, attrs=attrs)
