"""Batched continuation sweeps over parameter grids and the reachable engagement set.

For every point of a grid over model parameters (``a``, ``omega``, aircraft values, ...)
the equilibrium branch is continued in ``param`` (the throttle ``eta``) from ``start``
towards ``stop``; the compiled engine runs a whole chunk of grid points as one lock-step
batch. Per point: the minimal engaging throttle (the refined engagement event), whether
it is within the available thrust, the focus/node throttle, step counts and the status,
and optionally the equilibrium, eigenvalues and type at recorded throttles.
"""

from __future__ import annotations

import json
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..batch import ChunkStore, Grid, GridError, run_chunked
from ..branch import (
    STATUS,
    ContinuationProblem,
    Settings,
    continuation_batch,
    engagement_condition,
)
from ..branch._engine import K_BOUNDARY, K_LEVEL, K_TYPE
from ..models import ModelError, get_model
from ..stability import TYPES, classify

__all__ = ["sweep", "sweep_settings", "engagement_condition"]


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
    """
    return Settings(max_steps=64, max_events=int(max_events), ds=0.05, ds_max=0.1,
                    refine_tol=1e-11)


def sweep(model, param: str, start: float, stop: float, grid, *, params=None, log=(),
          record=None, engage: str | None = None, available: float = 1.0,
          chunk: int = 4096, out=None, resume: bool = False, progress=True,
          settings: Settings | None = None, through_singular: bool = False):
    """Continue ``param`` from ``start`` to ``stop`` at every point of ``grid``.

    Arguments:
        model: a model or its name.
        param: the continuation parameter (``"eta"``).
        start, stop: its range; each branch starts from the equilibrium at ``start``.
            ``start`` may be a function ``start(p)`` of the grid point's parameters (e.g.
            ``lambda p: 0.05 * jaxpursuit.constants(p)["eta_engage"]``).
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

    Returns:
        an ``xarray.Dataset`` with one coordinate per grid axis and the variables
        ``{param}_min``, ``feasible``, ``{param}_focus_node``, ``n_steps``, ``n_rejected``,
        ``loop_iterations``, ``status`` (and the recorded states when ``record`` is given).
        In a run on several processes (``jax.distributed``) only process 0 returns it and
        writes ``out``; the others return ``None``.
    """
    import xarray as xr

    model = get_model(model)
    model.check_name(param)
    grid = grid if isinstance(grid, Grid) else Grid(grid, log=log)
    fixed = dict(params or {})
    for name in grid.names:
        if name not in model.params:
            raise GridError(f"grid axis {name!r} is not a parameter of model {model.name!r}; "
                            f"its parameters are: {', '.join(model.params)}")
        if name == param:
            raise GridError(f"grid axis {name!r} is the continuation parameter; use "
                            "--record to sample it")
        if name in fixed:
            raise GridError(f"parameter {name!r} is both a grid axis and fixed with --set; "
                            "give one of them")
        model.check_value(name, grid.axes[name])
    if param in fixed:
        raise GridError(f"parameter {param!r} is the continuation parameter, not --set: give "
                        "its range with --from/--to (start=, stop=)")
    model.parameters(fixed)  # checks names and ranges
    rec = [] if record is None else [float(v) for v in np.atleast_1d(record)]
    kind, engage_expr = engagement_condition(model, engage)
    levels = list(model.levels)
    if kind == "level" and engage_expr not in levels:
        levels.insert(0, engage_expr)
    engage_idx = levels.index(engage_expr) if kind == "level" else -1
    rec_idx = [len(levels) + j for j in range(len(rec))]
    levels += [f"{param}={v!r}" for v in rec]
    # only the detectors whose events a sweep reports (the engagement level or boundary,
    # the focus/node change, the recorded values): each detector is a refinement loop that
    # costs compile time and lock-step iterations
    problem = ContinuationProblem(model, param, levels, through_singular,
                                  detect=("type", "levels"))
    # a sweep needs no diagram-sized buffers: memory traffic of the point buffers is a large
    # share of the cost (a lane that needs more is flagged max_steps, never silently cut).
    # It reports event values, not the curve between them, so its steps may be long
    # (ds_max 0.1; the angle and Newton step control still bound them) and its events are
    # refined to 1e-11 relative (AUTO-07p's engagement fold: 1e-10): on the paper's model
    # half the main-loop iterations and refinement iterations of the diagram defaults, the
    # same eta_min to 2e-16 and the focus/node throttle to 4e-12
    settings = settings or sweep_settings(4 + len(rec) + len(levels))
    settings.check()
    n = model.n
    start_fn = start if callable(start) else None
    start_f = float("nan") if start_fn else float(start)
    stop_f = float(stop)

    static = _Static(problem, kind, engage_idx, tuple(rec_idx), start_fn)
    fixed_a = {k: jnp.asarray(v, jnp.float64) for k, v in fixed.items()}
    start_a, stop_a = jnp.asarray(start_f, jnp.float64), jnp.asarray(stop_f, jnp.float64)

    def chunk_fn(vals):
        return _chunk(static, vals, fixed_a, start_a, stop_a, settings)

    meta = {"model": model.name, "param": param,
            "start": getattr(start_fn, "__qualname__", None) if start_fn else start_f,
            "stop": stop_f,
            "grid": grid.fingerprint(), "axes": list(grid.names), "fixed": fixed,
            "record": rec, "levels": levels, "engage": [kind, engage_expr], "chunk": chunk,
            "settings": repr(settings),
            "through_singular": through_singular}
    if out is not None:  # what the chunks depend on beyond the names: a resume must match it
        meta["model_fingerprint"] = model.fingerprint()
    store = ChunkStore(f"{out}.chunks", meta, resume) if out is not None else None
    pts = grid.points()
    res = run_chunked(chunk_fn, pts, chunk, store=store, progress=progress, jit=False)
    if res is None:  # one of several processes, not the first: process 0 writes the dataset
        return None

    shape, dims = grid.shape, grid.names
    pname = param
    coords = {k: (k, v, {"units": model.params[k].unit, "long_name": model.params[k].description,
                         "log": int(k in grid.log)}) for k, v in grid.axes.items()}
    eng = res["eng"].reshape(shape)
    status = res["status"].reshape(shape)
    # 1: engages within the available value; 0: does not (the branch reached the end of
    # [start, stop] without engaging, or engages above it); -1: unknown (branch failed)
    decided = np.isfinite(eng) | (status == STATUS.index("reached_end"))
    # the binding limit: 0 none, 1 thrust, 2 + j the j-th declared constraint (violated at
    # the engagement point), -1 unknown (the branch failed)
    cnames = list(model.constraints)
    binding = np.where(np.isfinite(eng) & (eng <= available), 0, 1)
    for j, cname in enumerate(cnames):
        mj = res[f"margin_{cname}"].reshape(shape)
        binding = np.where((binding == 0) & (mj < 0), 2 + j, binding)
    binding = np.where(decided, binding, -1)
    feasible = np.where(decided, binding == 0, -1)
    data = {
        f"{pname}_min": (dims, eng, {"units": model.params[param].unit, "long_name":
                         f"minimal {param} that engages ({kind}"
                         + (f" {engage_expr}" if engage_expr else "") + "); NaN: none in "
                         f"[{'start(p)' if start_fn else f'{start_f:g}'}, {stop_f:g}]"}),
        "feasible": (dims, feasible.astype(np.int8), {"long_name": f"{pname}_min <= "
                     f"available ({available:g})", "flag_values": "-1 0 1",
                     "flag_meanings": "unknown_branch_failed not_engageable engageable"}),
        "binding": (dims, binding.astype(np.int8), {
            "long_name": "the limit that binds", "flag_values": " ".join(
                str(v) for v in range(-1, 2 + len(cnames))),
            "flag_meanings": " ".join(["unknown_branch_failed", "none", "thrust"] + cnames)}),
        **{f"margin_{c}": (dims, res[f"margin_{c}"].reshape(shape), {
            "long_name": f"margin of constraint {c} at engagement (>= 0: satisfied)"})
           for c in cnames},
        f"{pname}_focus_node": (dims, res["focus_node"].reshape(shape),
                                {"units": model.params[param].unit,
                                 "long_name": f"{param} of the focus/node change"}),
        "n_steps": (dims, res["n_steps"].reshape(shape).astype(np.int32),
                    {"long_name": "continuation points on the branch"}),
        "n_rejected": (dims, res["n_rejected"].reshape(shape).astype(np.int32),
                       {"long_name": "rejected continuation steps"}),
        "loop_iterations": (dims, res["loop_iterations"].reshape(shape).astype(np.int32),
                            {"long_name": "main-loop iterations (lock-step cost)"}),
        "status": (dims, status.astype(np.int32),
                   {"long_name": "branch status", "flag_values": " ".join(
                       str(i) for i in range(len(STATUS))), "flag_meanings": " ".join(STATUS)}),
    }
    cds = dict(coords)
    if rec:
        rdim = f"{pname}_rec"
        cds[rdim] = (rdim, np.array(rec), {"units": model.params[param].unit,
                                           "long_name": f"recorded {param}"})
        cds["eig"] = ("eig", np.arange(n))
        X = res["rec_x"].reshape(shape + (len(rec), n))
        for j, s in enumerate(model.states):
            data[s] = (dims + (rdim,), X[..., j], {"units": model.state_units[j],
                                                   "long_name": f"equilibrium {s}"})
        for key, ln in (("rec_eig_re", "eigenvalue real part"),
                        ("rec_eig_im", "eigenvalue imaginary part")):
            data[key[4:]] = (dims + (rdim, "eig"), res[key].reshape(shape + (len(rec), n)),
                             {"long_name": ln})
        data["n_unstable"] = (dims + (rdim,), res["rec_n_unstable"].reshape(
            shape + (len(rec),)).astype(np.int32), {"long_name": "unstable eigenvalues"})
        data["type"] = (dims + (rdim,), res["rec_type"].reshape(shape + (len(rec),))
                        .astype(np.int32), {"long_name": "equilibrium type",
                                            "flag_meanings": ", ".join(TYPES)})
    from .. import __version__

    ds = xr.Dataset(data, coords=cds, attrs={
        "title": f"jaxpursuit sweep of {model.name} in {param}",
        "model": model.name, "model_description": model.description,
        "continuation_parameter": param, "stop": stop_f,
        "start": str(getattr(start_fn, "__qualname__", "function")) if start_fn else start_f,
        "available": available, "engage": f"{kind}" + (f":{engage_expr}" if engage_expr else ""),
        "fixed_parameters": json.dumps({k: model.parameters(fixed)[k].item()
                                        for k in model.params if k not in grid.names
                                        and k != param}),
        "parameter_units": json.dumps({k: v.unit for k, v in model.params.items()}),
        "jaxpursuit_version": __version__, "log_axes": ",".join(grid.log),
    })
    if out is not None:
        ds.to_netcdf(out, engine="scipy")
        store.remove()
    return ds


class _Static(eqx.Module):
    """What a compiled chunk depends on statically (one compilation per distinct value)."""

    problem: ContinuationProblem = eqx.field(static=True)
    kind: str = eqx.field(static=True)
    engage_idx: int = eqx.field(static=True)
    rec_idx: tuple = eqx.field(static=True)
    start_fn: object = eqx.field(static=True)


@eqx.filter_jit
def _chunk(static, vals, fixed, start, stop, settings):
    """One chunk of grid points: a batch of branches and the per-point quantities.
    Cached across calls: a second sweep of the same kind does not recompile."""
    problem, kind, engage_idx = static.problem, static.kind, static.engage_idx
    rec_idx, start_fn = static.rec_idx, static.start_fn
    model, param = problem.model, problem.param
    rec = rec_idx
    start_f, stop_f = start, stop
    s0 = jax.vmap(lambda v: start_fn(model.parameters({**fixed, **v})))(vals) \
        if start_fn else start_f
    B = continuation_batch(problem, s0, stop_f, params={**fixed, **vals}, settings=settings)
    ev = B.events
    if kind == "level":
        m_eng = (ev.kind == K_LEVEL) & (ev.level == engage_idx)
    else:
        m_eng = ev.kind == K_BOUNDARY
    eng, _ = _first(m_eng, ev.param)
    x_eng, _ = _first(m_eng, ev.x)
    fn, _ = _first(ev.kind == K_TYPE, ev.param)
    margins = {}
    for cname, cfn in model.constraints.items():
        def margin(v, x, e, cfn=cfn):
            q = model.parameters({**fixed, **v})
            q[param] = e
            return cfn(x, q)

        margins[f"margin_{cname}"] = jax.vmap(margin)(vals, x_eng, eng)
    res = {
        "eng": eng, "focus_node": fn, "n_steps": B.count, "status": B.status,
        "n_rejected": B.stats["rejected"], "loop_iterations": B.stats["loop_iterations"],
        **margins,
    }
    if rec:
        xs, lams = [], []
        for j in rec_idx:
            m = (ev.kind == K_LEVEL) & (ev.level == j)
            x, _ = _first(m, ev.x)
            lam, _ = _first(m, ev.eigvals, jnp.nan * (1 + 1j))
            xs.append(x)
            lams.append(lam)
        X = jnp.stack(xs, axis=1)  # (B, R, n)
        LAM = jnp.stack(lams, axis=1)
        nu, ty = jax.vmap(jax.vmap(classify))(LAM)
        res.update(rec_x=X, rec_eig_re=jnp.real(LAM), rec_eig_im=jnp.imag(LAM),
                   rec_n_unstable=nu, rec_type=ty)
    return res


_ = (math, ModelError)
