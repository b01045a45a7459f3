"""Capture-time maps: the time to capture over a grid of parameters and/or initial states,
as an ``xarray.Dataset``.

The grid runs through the same chunk / device / checkpoint mechanism as the continuation
sweeps (:func:`jaxpursuit.batch.run_chunked`): chunks of fixed size (the last one padded),
so one compiled kernel serves the whole map and memory stays bounded, and with ``out=``
each finished chunk is checkpointed so a killed map resumes.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from ..batch import run_chunked
from ..models import Model, ModelError, get_model
from ._ensemble import ensemble
from ._events import CAPTURED, STATUS
from ._history import default_t1
from ._initial import centre_state, product_grid
from ._schedule import Schedule

__all__ = ["capture_time_map"]


def capture_time_map(
    model: Model | str,
    grid: Mapping,
    *,
    r_capture: float,
    params: Mapping | None = None,
    x0: Mapping | None = None,
    schedules: Mapping[str, Schedule] | None = None,
    t1: float | None = None,
    t0: float = 0.0,
    conditions: Sequence = (),
    rtol: float = 1e-8,
    atol: float = 1e-10,
    solver=None,
    max_steps: int = 16384,
    chunk_size: int = 2048,
    progress: Callable[[int, int, float], None] | None = None,
    out=None,
    resume: bool = False,
):
    """Capture time over a grid of parameters and/or initial states.

    Arguments:
        model: a model (or its name) with a domain function (``r`` or ``R``).
        grid: axis name -> ``(lo, hi, n)`` or a 1-D sequence; a name is a parameter (e.g.
            ``eta``, ``a``, ``omega``) or a state (a grid of initial conditions). The
            Cartesian product is solved; the first axis varies slowest.
        r_capture: the capture radius (in the model's length unit: ``r`` or metres).
        params: the other parameters (defaults from the model).
        x0: the initial states not on the grid (state -> value); default: the pond centre
            (:func:`centre_state`: ``R = a`` per grid point, ``phi = 0``, ``V = 0``).
        schedules: parameter schedules (e.g. a throttle step); a scheduled parameter
            cannot also be a grid axis.
        t1: the end time (default :func:`default_t1`); lanes not captured by then get NaN.
        t0: the start time.
        conditions: extra stop conditions (a lane they stop is not captured).
        rtol, atol, solver, max_steps: integration settings (see :func:`ensemble`).
        chunk_size: lanes per compiled call.
        progress: ``progress(done, total, seconds)`` after each chunk.
        out: netCDF path to write; finished chunks are checkpointed in ``OUT.chunks/``.
        resume: continue a killed map from its checkpoints.

    Returns:
        an ``xarray.Dataset`` with coordinates named after the grid axes and variables
        ``capture_time`` (NaN where there was no capture), ``status`` (codes; names in the
        attribute ``status_names``), ``num_steps`` and ``final_<state>`` for each state.
        On several processes (``jax.distributed``; ``out`` required) only process 0
        returns it and writes ``out``; the others return ``None``.
    """
    model = get_model(model)
    schedules, params, x0 = _check(model, grid, r_capture, schedules, params, x0)
    cols, shape = product_grid(grid)
    total = int(np.prod(shape))
    t1 = default_t1(model) if t1 is None else float(t1)
    chunk = max(1, min(int(chunk_size), total))
    model.parameters({**params, **{k: v for k, v in cols.items() if k in model.params}})

    def solve_chunk(lanes):
        chunk = len(next(iter(lanes.values())))
        p_chunk = dict(params)
        p_chunk.update({k: v for k, v in lanes.items() if k in model.params})
        given = {s: np.full(chunk, float(x0[s])) for s in x0}
        given.update({s: v for s, v in lanes.items() if s in model.states})
        missing = [s for s in model.states if s not in given]
        if missing:
            centre = centre_state(model, p_chunk)
            given.update({s: np.broadcast_to(np.asarray(centre[s], float), (chunk,))
                          for s in missing})
        lanes_ds = ensemble(
            model, given, params=p_chunk, schedules=schedules, t0=t0, t1=t1,
            r_capture=r_capture, conditions=conditions, rtol=rtol, atol=atol, solver=solver,
            max_steps=max_steps,
        ).to_xarray()
        return {k: lanes_ds[k].values for k in _lane_variables(model)}

    t_start = _time.perf_counter()
    store = None
    if out is not None:
        settings = {"params": params, "x0": x0, "schedules": schedules, "r_capture": r_capture,
                    "t0": t0, "t1": t1, "rtol": rtol, "atol": atol, "chunk": chunk,
                    "max_steps": max_steps, "solver": solver, "conditions": conditions}
        store = _store(model, out, cols, settings, resume)

    def report(i, n, done, total_, seconds):
        if progress is not None:
            progress(done, total_, seconds)

    cat = run_chunked(solve_chunk, {k: np.asarray(v, float) for k, v in cols.items()}, chunk,
                      store=store, progress=report, label="capture map", jit=False)
    if cat is None:  # one of several processes, not the first: process 0 writes the dataset
        return None

    ds = _dataset(model, tuple(grid), cols, shape, cat, r_capture, t0, t1, rtol, atol,
                  _time.perf_counter() - t_start)
    if out is not None:
        ds.to_netcdf(out, engine="scipy")
        store.remove()
    return ds


def _axis(col: np.ndarray, shape: tuple, i: int) -> np.ndarray:
    """The values of axis ``i`` from a flattened ``ij`` meshgrid column."""
    return col.reshape(shape)[(0,) * i + (slice(None),) + (0,) * (len(shape) - i - 1)]


def _check(model, grid, r_capture, schedules, params, x0):
    """The inputs checked before any work; returns ``(schedules, params, x0)`` as dicts."""
    if model.domain is None:
        raise ModelError(f"model {model.name!r} has no domain function: nothing to capture; "
                         "use a model with a distance (domain=), e.g. paper3d_rt")
    if r_capture is None:
        raise ModelError("capture_time_map needs r_capture (the capture radius): give "
                         "r_capture=, e.g. r_capture=1.0 (R <= 1 m for a real-time model)")
    if not grid:
        raise ModelError("empty grid: give at least one axis")
    schedules = dict(schedules or {})
    params = dict(params or {})
    x0 = dict(x0 or {})
    for name in grid:
        if name in model.params:
            if name in schedules:
                raise ModelError(f"grid axis {name!r} is also scheduled; give one of them")
            if name in params:
                raise ModelError(f"grid axis {name!r} is also given in params; give one of them")
        elif name in model.states:
            if name in x0:
                raise ModelError(f"grid axis {name!r} is also given in x0; give one of them")
        else:
            raise ModelError(
                f"unknown grid axis {name!r} for model {model.name!r}: not a parameter "
                f"({', '.join(model.params)}) nor a state ({', '.join(model.states)})"
            )
    return schedules, params, x0


def _store(model, out, cols, st: dict, resume: bool):
    """The checkpoint store of a map written to ``out``: a resume must match the grid, the
    model and the integration settings ``st``."""
    from ..batch import ChunkStore
    from ..batch._meta import describe

    meta = {"kind": "capture_time_map", "model": model.name, "grid": {
        k: np.asarray(v).tolist() for k, v in cols.items()}, "params": st["params"],
        "x0": st["x0"], "schedules": repr(st["schedules"]), "r_capture": st["r_capture"],
        "t0": st["t0"], "t1": st["t1"], "rtol": st["rtol"], "atol": st["atol"],
        "chunk": st["chunk"], "max_steps": st["max_steps"],
        "variables": list(_lane_variables(model))}
    meta.update(model_fingerprint=model.fingerprint(), solver=describe(st["solver"]),
                conditions=[describe(c) for c in st["conditions"]],
                schedules=describe(st["schedules"]))
    return ChunkStore(f"{out}.chunks", meta, resume)


def _lane_variables(model) -> tuple:
    """The variables of an ensemble's dataset (:meth:`Ensemble.to_xarray`, one value per
    lane) that a capture map keeps."""
    return ("status", "event_t", "num_steps") + tuple(f"{s}_final" for s in model.states)


def _dataset(model, dims, cols, shape, cat, r_capture, t0, t1, rtol, atol, seconds):
    """The map's dataset from its lanes' ensemble variables (:func:`_lane_variables`, in
    grid order): the capture time (the event time of a captured lane), the status, the
    steps and the final states, over the grid."""
    import xarray as xr

    coords = {k: _axis(cols[k], shape, i) for i, k in enumerate(dims)}
    status = cat["status"]
    data = {
        "capture_time": (dims, np.where(status == CAPTURED, cat["event_t"], np.nan)
                         .reshape(shape)),
        "status": (dims, status.reshape(shape).astype(np.int8)),
        "num_steps": (dims, cat["num_steps"].reshape(shape).astype(np.int32)),
    }
    for s in model.states:
        data[f"final_{s}"] = (dims, cat[f"{s}_final"].reshape(shape))
    ds = xr.Dataset(data, coords=coords)
    ds["capture_time"].attrs.update(
        units="s" if model.time == "t" else "-",
        long_name=f"capture time ({model.time}); NaN: no capture by t1",
    )
    ds.attrs.update(
        model=model.name,
        r_capture=float(r_capture),
        t0=float(t0),
        t1=float(t1),
        rtol=float(rtol),
        atol=float(atol),
        status_names=", ".join(f"{i}: {s}" for i, s in enumerate(STATUS)),
        seconds=float(seconds),
    )
    return ds
