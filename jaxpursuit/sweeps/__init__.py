"""Batched continuation sweeps over parameter grids and the reachable engagement set.

For every point of a grid over model parameters (``a``, ``omega``, aircraft values, ...)
the equilibrium branch is continued in ``param`` (the throttle ``eta``) from ``start``
towards ``stop``; the compiled engine runs a whole chunk of grid points as one lock-step
batch. Per point: the minimal engaging throttle (the refined engagement event), whether
it is within the available thrust, the focus/node throttle, step counts and the status,
and optionally the equilibrium, eigenvalues and type at recorded throttles.
"""

from __future__ import annotations

import hashlib
import math
import numbers

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._compile import filter_jit
from ..batch import ChunkStore, Grid, GridError, grid_workers, run_chunked
from ..branch import (
    K_BOUNDARY,
    K_LEVEL,
    K_TYPE,
    STATUS,
    ContinuationProblem,
    Settings,
    continuation_batch,
    engagement_condition,
)
from ..models import ModelError, get_model
from ._dataset import SweepPlan, dataset
from ._methods import Branches, Seeded, as_method, located_chunk, outputs, seeded_run

__all__ = ["sweep", "sweep_settings", "engagement_condition", "Branches", "Seeded"]


def _first(mask, values, fill=jnp.nan):
    """Per lane: ``values`` at the first True of ``mask`` along the last event axis."""
    has = jnp.any(mask, axis=-1)
    i = jnp.argmax(mask, axis=-1)
    v = jnp.take_along_axis(values, i.reshape(i.shape + (1,) * (values.ndim - i.ndim)),
                            axis=i.ndim)
    v = v.reshape(v.shape[: i.ndim] + v.shape[i.ndim + 1:])
    return jnp.where(has.reshape(has.shape + (1,) * (v.ndim - has.ndim)), v, fill), has


def sweep_settings(max_events: int = 5) -> Settings:
    """The continuation settings a sweep uses by default.

    Arguments:
        max_events: event slots per branch (a sweep of the paper's model without recorded
            values needs 5).

    Returns:
        ``Settings(max_steps=64, ds=0.05, ds_max=0.1, refine_tol=1e-11, max_events=...)``:
        long steps (a sweep reports event values, not the curve between them; the angle
        and Newton step control still bound every step) and events refined to 1e-11
        relative (AUTO-07p refines the engagement fold to 1e-10).

    A sweep needs no diagram-sized buffers: memory traffic of the point buffers is a large
    share of the cost (a lane that needs more is flagged ``max_steps``, never silently
    cut). On the paper's model these settings take half the main-loop and refinement
    iterations of the diagram defaults, with the same ``eta_min`` to 2e-16 and the
    focus/node throttle to 4e-12.
    """
    return Settings(max_steps=64, max_events=int(max_events), ds=0.05, ds_max=0.1,
                    refine_tol=1e-11)


_START = "__start__"  # the per-lane start values among a chunk's inputs


def _start_values(model, start, fixed: dict, pts: dict, shape: tuple):
    """A sweep's ``start`` as ``(None, value)`` for one number, else ``(values over the
    grid points, label)``: an expression in parameter and derived names, an array of the
    grid's shape, or a function ``start(p)`` evaluated once over all points (one vmapped
    trace, not compiled into the chunk program, which takes the values as data)."""
    if isinstance(start, str):
        try:
            return None, float(start)
        except ValueError:
            pass
    elif isinstance(start, numbers.Real) or (np.ndim(start) == 0 and not callable(start)):
        return None, float(start)
    size = int(np.prod(shape))
    if callable(start):
        label = getattr(start, "__qualname__", "function")

        def one(v):
            return jnp.asarray(start(model.parameters({**fixed, **v})), jnp.float64)

        try:
            vals = jax.vmap(one)({k: jnp.asarray(v, jnp.float64) for k, v in pts.items()})
        except Exception as e:
            raise GridError(f"start({label}) could not be evaluated at the grid points "
                            f"({type(e).__name__}: {e}); it must map a parameter dict to a "
                            "scalar with jax.numpy operations") from e
        if vals.shape != (size,):
            raise GridError(f"start({label}) must return a scalar per grid point, got shape "
                            f"{vals.shape[1:]}")
    elif isinstance(start, str):
        label = start.strip()
        vals = _start_expr(model, label, fixed, pts)
    else:
        label = "array"
        vals = np.asarray(start, np.float64)
        if vals.shape not in (tuple(shape), (size,)):
            raise GridError(f"an array start must have the grid's shape {tuple(shape)}, got "
                            f"{vals.shape}")
    vals = np.asarray(vals, np.float64)
    # an expression of fixed parameters only is one value: every point starts there
    vals = np.full(size, float(vals)) if vals.size == 1 else vals.reshape(size).copy()
    return vals, label


def _start_expr(model, text: str, fixed: dict, pts: dict):
    """An expression start (``"0.05*eta_engage"``) over the grid points: Python arithmetic
    in the model's parameter names and its derived constants."""
    from ..branch._levels import _FUNCS, _compile_side

    p = model.parameters({**fixed, **pts})
    env = dict(p)
    env.update(model.derived_values(p))
    code = _compile_side(text, set(env), text)
    return np.asarray(eval(code, {"__builtins__": {}}, {**_FUNCS, **env}), np.float64)


def _restart_below(static, res, pts, starts, stop, fixed_a, settings, chunk, factor, lower,
                   lanes, workers):
    """Lanes that could not start (no equilibrium at the start value: with ``start <
    stop`` the answer may lie below it, e.g. a pursuer already faster than a slow target)
    are continued once more from ``start * factor``; their results replace the failed
    ones in ``res`` (in place). Returns the start value each lane used."""
    if not factor:
        return starts
    failed = np.flatnonzero(res["status"] == STATUS.index("start_failed"))
    lo = starts[failed] * factor
    ok = (starts[failed] < stop) & (lo > lower)
    failed, lo = failed[ok], lo[ok]
    if len(failed) == 0:
        return starts

    def again(vals):
        vals = dict(vals)
        s0 = vals.pop(_START)
        return _chunk(static, vals, fixed_a, s0, jnp.asarray(stop, jnp.float64), settings)

    # padded to ``lanes`` (the sweep's chunk, or its grid where smaller; repeating the
    # last lane): one compiled program for every restart of the sweep, whatever the
    # number of failed lanes
    redo = run_chunked(again, {**{k: v[failed] for k, v in pts.items()}, _START: lo},
                       min(chunk, lanes), progress=False, jit=False, fixed=True,
                       workers=workers)
    for k, v in redo.items():
        res[k][failed] = v
    starts = starts.copy()
    starts[failed] = lo
    return starts


def _check_seeded(resume: bool):
    """The seeded method runs in one process without checkpoints: refuse the others."""
    from ..batch import _distributed

    if resume or _distributed.process_count() > 1:
        raise GridError("method='seeded' runs in one process and keeps no checkpoints "
                        "(its phases take seconds where the branches take minutes): "
                        "drop resume (--resume), or use method='branch' (--method "
                        "branch) for a resumable or multi-process run")


def sweep(model, param: str, start, stop: float, grid, *, params=None, log=(),
          record=None, engage: str | None = None, available: float = 1.0,
          chunk: int = 4096, out=None, resume: bool = False, progress=True,
          settings: Settings | None = None, through_singular: bool = False,
          restart: float | None = 1e-3, method="branch", workers: int | None = None):
    """Continue ``param`` from ``start`` to ``stop`` at every point of ``grid``.

    Arguments:
        model: a model or its name.
        param: the continuation parameter (``"eta"``).
        start, stop: its range; each branch starts from the equilibrium at ``start``.
            ``start`` may depend on the grid point: an expression in parameter names and
            the model's derived constants (``"0.05*eta_engage"``), an array of the grid's
            shape, or a function ``start(p)`` of the point's parameters (e.g. ``lambda p:
            0.05 * jaxpursuit.constants(p)["eta_engage"]``). All three are evaluated once
            over the grid and passed to the compiled chunk program as data, so a new
            function object (or expression, or array) does not recompile it.
        grid: name -> values for any number of model parameters, or a :class:`Grid`.
        params: fixed values of other parameters.
        log: grid axes that are logarithmic (checked positive; used by the heatmap).
        record: values of ``param`` at which to record the equilibrium, eigenvalues and
            type (refined level events, not interpolation).
        engage: the engagement event (see :func:`engagement_condition`).
        available: the largest ``param`` the pursuer has (``eta = 1``: full thrust).
        chunk: grid points per compiled batch (memory bound; the last is padded).
        out: netCDF path; finished chunks are checkpointed in ``OUT.chunks/``.
        resume: continue a killed run from its checkpoints.
        progress: a line per chunk on stderr (or a callable, see
            :func:`jaxpursuit.batch.run_chunked`).
        settings: continuation :class:`Settings` (default: ``max_steps=64, ds=0.05,
            ds_max=0.1, refine_tol=1e-11``, enough event slots for the levels and recorded
            values: long steps, events refined to 1e-11 relative).
        restart: a grid point whose branch cannot start (no equilibrium at ``start`` —
            with ``start < stop`` its answer may lie below the start, as for a target so
            slow that the pursuer outruns it at the start throttle) is continued once
            more from ``start * restart`` (``None``: no second try). The start each point
            used is the variable ``{param}_start``.
        method: ``"branch"`` (:class:`Branches`: a branch per grid point, the reference)
            or ``"seeded"`` / ``Seeded(stride=...)`` (branches on a coarse grid, every
            other point's events located from its cell's corners with a certificate, and
            a branch wherever that fails; the same answers to the refinement tolerance,
            see :mod:`jaxpursuit.sweeps._methods`). The variable ``method`` says which
            each point got.
        workers: chunks computed at once, in threads (default
            :func:`jaxpursuit.batch.grid_workers`: the CPU cores on a CPU backend, 1 on an
            accelerator and in each process of a multi-process run); the answers do not
            depend on it, bit for bit.

    Returns:
        an ``xarray.Dataset`` with one coordinate per grid axis and the variables
        ``{param}_min``, ``feasible``, ``{param}_focus_node``, ``n_steps``, ``n_rejected``,
        ``loop_iterations``, ``status`` (and the recorded states when ``record`` is given).
        In a run on several processes (``jax.distributed``) only process 0 returns it and
        writes ``out``; the others return ``None``.
    """
    model = get_model(model)
    model.check_name(param)
    workers = grid_workers(workers)
    method = as_method(method)
    grid = grid if isinstance(grid, Grid) else Grid(grid, log=log)
    fixed = dict(params or {})
    grid.check_parameters(model, param, fixed, "--record (record=)")
    rec = [] if record is None else [float(v) for v in np.atleast_1d(record)]
    seeded = isinstance(method, Seeded) and any(L > method.stride + 1 for L in grid.shape)
    if seeded:
        _check_seeded(resume)
    kind, engage_expr = engagement_condition(model, engage)
    levels, engage_idx, rec_idx = _sweep_levels(model, param, kind, engage_expr, rec)
    # only the detectors whose events a sweep reports (the engagement level or boundary,
    # the focus/node change, the recorded values): each detector is a refinement loop that
    # costs compile time and lock-step iterations
    problem = ContinuationProblem(model, param, levels, through_singular,
                                  detect=("type", "levels"))
    settings = settings or sweep_settings(4 + len(rec) + len(levels))
    settings.check()
    pts = grid.points()
    start_vals, start_label = _start_values(model, start, fixed, pts, grid.shape)
    per_lane = start_vals is not None
    start_f = float("nan") if per_lane else start_label
    stop_f = float(stop)

    static = _Static(problem, kind, engage_idx, tuple(rec_idx))
    fixed_a = {k: jnp.asarray(v, jnp.float64) for k, v in fixed.items()}
    start_a, stop_a = jnp.asarray(start_f, jnp.float64), jnp.asarray(stop_f, jnp.float64)

    def chunk_fn(vals):
        vals = dict(vals)
        s0 = vals.pop(_START) if per_lane else start_a
        return _chunk(static, vals, fixed_a, s0, stop_a, settings)

    inputs = {**pts, _START: start_vals} if per_lane else pts
    plan = SweepPlan(model, param, grid, fixed, rec, kind, engage_expr, float(available),
                     str(start_label) if per_lane else start_f, stop_f)
    starts = start_vals if per_lane else np.full(grid.size, start_f)
    if seeded:
        store, stride = None, method.stride

        def restart_fn(r, lanes):
            return _restart_below(static, r, {k: v[lanes] for k, v in pts.items()},
                                  starts[lanes], stop_f, fixed_a, settings, chunk, restart,
                                  model.params[param].lower, grid.size, workers)

        def located_fn(vals):
            vals = dict(vals)
            s0 = vals.pop(_START) if per_lane else start_a
            return located_chunk(static, vals, fixed_a, s0, stop_a, settings)

        res, starts, how = seeded_run(method, model, chunk_fn, located_fn, inputs, starts,
                                      grid.shape, chunk, progress, restart_fn, rec, workers)
    else:
        store = None if out is None else ChunkStore(
            f"{out}.chunks", _store_meta(plan, levels, chunk, settings, through_singular,
                                         start_vals), resume)
        res = run_chunked(chunk_fn, inputs, chunk, store=store, progress=progress, jit=False,
                          workers=workers)
        if res is None:  # one of several processes, not the first: process 0 writes it
            return None
        starts = _restart_below(static, res, pts, starts, stop_f, fixed_a, settings,
                                chunk, restart, model.params[param].lower, grid.size,
                                workers)
        how = np.zeros(grid.size, np.int8)
        stride = 1

    ds = dataset(plan, res, how, starts, "seeded" if seeded else "branch", stride)
    if out is not None:
        ds.to_netcdf(out, engine="scipy")
        if store is not None:
            store.remove()
    return ds


def _store_meta(plan: SweepPlan, levels, chunk, settings, through_singular, start_vals):
    """What a sweep's chunks depend on: a resume must match it (the model's fingerprint
    included; a per-point start by the hash of its values, not by a function's name)."""
    start = ({"start": plan.start, "sha256": hashlib.sha256(start_vals.tobytes()).hexdigest()}
             if plan.per_lane else plan.start)
    return {"model": plan.model.name, "param": plan.param, "start": start, "stop": plan.stop,
            "grid": plan.grid.fingerprint(), "axes": list(plan.grid.names),
            "fixed": plan.fixed, "record": plan.rec, "levels": levels,
            "engage": [plan.kind, plan.engage_expr], "chunk": chunk,
            "settings": repr(settings), "through_singular": through_singular,
            "model_fingerprint": plan.model.fingerprint()}


def _sweep_levels(model, param: str, kind: str, engage_expr, rec: list):
    """The level events of a sweep's branches: the model's levels with the engagement
    level first where it is one, then one level per recorded value. Returns ``(levels,
    index of the engagement level or -1, indices of the recorded values)``."""
    levels = list(model.levels)
    if kind == "level" and engage_expr not in levels:
        levels.insert(0, engage_expr)
    engage_idx = levels.index(engage_expr) if kind == "level" else -1
    rec_idx = [len(levels) + j for j in range(len(rec))]
    levels += [f"{param}={v!r}" for v in rec]
    return levels, engage_idx, rec_idx


def _end_point(B):
    """The last point of each lane's branch (NaN where it has none)."""
    last = jnp.maximum(B.count - 1, 0)[:, None]
    has = B.count > 0
    end = jnp.take_along_axis(B.param, last, axis=1)[:, 0]
    x = jnp.take_along_axis(B.x, last[:, :, None], axis=1)[:, 0]
    return {"end": jnp.where(has, end, jnp.nan), "x_end": jnp.where(has[:, None], x, jnp.nan)}


class _Static(eqx.Module):
    """What a compiled chunk depends on statically (one compilation per distinct value)."""

    problem: ContinuationProblem = eqx.field(static=True)
    kind: str = eqx.field(static=True)
    engage_idx: int = eqx.field(static=True)
    rec_idx: tuple = eqx.field(static=True)


@filter_jit
def _chunk(static, vals, fixed, start, stop, settings):
    """One chunk of grid points: a batch of branches and the per-point quantities.
    ``start`` is one number (a scalar) or the lanes' own (an array). Cached across calls by
    what it computes (the problem, the events reported, the shapes): a second sweep of the
    same kind does not recompile, whatever its start values."""
    problem, kind, engage_idx = static.problem, static.kind, static.engage_idx
    rec_idx = static.rec_idx
    B = continuation_batch(problem, start, stop, params={**fixed, **vals}, settings=settings)
    ev = B.events
    if kind == "level":
        m_eng = (ev.kind == K_LEVEL) & (ev.level == engage_idx)
    else:
        m_eng = ev.kind == K_BOUNDARY
    eng, _ = _first(m_eng, ev.param)
    x_eng, _ = _first(m_eng, ev.x)
    m_type = ev.kind == K_TYPE
    fn, has_fn = _first(m_type, ev.param)
    x_fn, _ = _first(m_type, ev.x)
    fn_conv, _ = _first(m_type, ev.converged, False)
    X = LAM = None
    if rec_idx:
        xs, lams = [], []
        for j in rec_idx:
            m = (ev.kind == K_LEVEL) & (ev.level == j)
            x, _ = _first(m, ev.x)
            lam, _ = _first(m, ev.eigvals, jnp.nan * (1 + 1j))
            xs.append(x)
            lams.append(lam)
        X = jnp.stack(xs, axis=1)  # (B, R, n)
        LAM = jnp.stack(lams, axis=1)
    res = outputs(static, fixed, vals, eng, x_eng, fn,
                  jnp.where(has_fn, fn_conv.astype(jnp.int8), -1), x_fn, X, LAM)
    res.update(n_steps=B.count, status=B.status, n_rejected=B.stats["rejected"],
               loop_iterations=B.stats["loop_iterations"],
               n_type=jnp.sum(m_type, axis=-1).astype(jnp.int32),
               eng_at_end=_first(m_eng, ev.step)[0] == B.count - 1, **_end_point(B))
    return res


_ = (math, ModelError)
