"""Capture-time maps: the time to capture over a grid of parameters and/or initial states,
as an ``xarray.Dataset``.

The grid is solved in chunks of fixed size (the last one padded), so one compiled kernel
serves the whole map and memory stays bounded. This is a self-contained chunk loop; the
shared grid/chunk/checkpoint mechanism of the sweeps (``jaxpursuit.batch``) is meant to
replace it.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Mapping, Sequence

import numpy as np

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

    Returns:
        an ``xarray.Dataset`` with coordinates named after the grid axes and variables
        ``capture_time`` (NaN where there was no capture), ``status`` (codes; names in the
        attribute ``status_names``), ``num_steps`` and ``final_<state>`` for each state.
    """
    import xarray as xr

    model = get_model(model)
    if model.domain is None:
        raise ModelError(f"model {model.name!r} has no domain function: nothing to capture")
    if r_capture is None:
        raise ModelError("capture_time_map needs r_capture (the capture radius)")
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
                raise ModelError(f"grid axis {name!r} is also given in params")
        elif name in model.states:
            if name in x0:
                raise ModelError(f"grid axis {name!r} is also given in x0")
        else:
            raise ModelError(
                f"unknown grid axis {name!r} for model {model.name!r}: not a parameter "
                f"({', '.join(model.params)}) nor a state ({', '.join(model.states)})"
            )
    cols, shape = product_grid(grid)
    total = int(np.prod(shape))
    t1 = default_t1(model) if t1 is None else float(t1)
    chunk = max(1, min(int(chunk_size), total))
    model.parameters({**params, **{k: v for k, v in cols.items() if k in model.params}})

    out = {k: [] for k in ("t", "status", "steps", "x")}
    t_start = _time.perf_counter()
    for start in range(0, total, chunk):
        stop = min(start + chunk, total)
        n = stop - start
        # pad the last chunk (repeat its last point) so every chunk has the same shape
        idx = np.minimum(np.arange(start, start + chunk), stop - 1)
        p_chunk = dict(params)
        p_chunk.update({k: v[idx] for k, v in cols.items() if k in model.params})
        given = {s: np.full(chunk, float(x0[s])) for s in x0}
        given.update({s: v[idx] for s, v in cols.items() if s in model.states})
        missing = [s for s in model.states if s not in given]
        if missing:
            centre = centre_state(model, p_chunk)
            given.update({s: np.broadcast_to(np.asarray(centre[s], float), (chunk,))
                          for s in missing})
        e = ensemble(
            model, given, params=p_chunk, schedules=schedules, t0=t0, t1=t1,
            r_capture=r_capture, conditions=conditions, rtol=rtol, atol=atol, solver=solver,
            max_steps=max_steps,
        )
        status = np.asarray(e.status)[:n]
        out["t"].append(np.where(status == CAPTURED, np.asarray(e.event_t)[:n], np.nan))
        out["status"].append(status)
        out["steps"].append(np.asarray(e.num_steps)[:n])
        out["x"].append(np.asarray(e.x_final)[:n])
        if progress is not None:
            progress(stop, total, _time.perf_counter() - t_start)

    dims = tuple(grid)
    coords = {k: _axis(cols[k], shape, i) for i, k in enumerate(dims)}
    cat = {k: np.concatenate(v) for k, v in out.items()}
    data = {
        "capture_time": (dims, cat["t"].reshape(shape)),
        "status": (dims, cat["status"].reshape(shape).astype(np.int8)),
        "num_steps": (dims, cat["steps"].reshape(shape)),
    }
    for i, s in enumerate(model.states):
        data[f"final_{s}"] = (dims, cat["x"][:, i].reshape(shape))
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
        seconds=float(_time.perf_counter() - t_start),
    )
    return ds


def _axis(col: np.ndarray, shape: tuple, i: int) -> np.ndarray:
    """The values of axis ``i`` from a flattened ``ij`` meshgrid column."""
    return col.reshape(shape)[(0,) * i + (slice(None),) + (0,) * (len(shape) - i - 1)]
