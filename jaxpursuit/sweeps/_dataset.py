"""The dataset of a sweep: the per-lane results of its chunks, read as variables over the
grid (``{param}_min``, feasibility, the binding limit, margins, the focus/node throttle,
costs, statuses, how each point was found, the recorded equilibria), with units, flag
meanings and the attributes that say what was computed."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from ..batch import Grid
from ..branch import STATUS
from ..stability import TYPES

__all__ = ["SweepPlan", "dataset"]


@dataclass(frozen=True)
class SweepPlan:
    """What a sweep computes, as its dataset names it.

    Attributes:
        model, param: the model and the continued parameter.
        grid: the :class:`~jaxpursuit.batch.Grid` of the other parameters.
        fixed: the parameters set to one value.
        rec: the recorded values of ``param``.
        kind, engage_expr: the engagement event (``"level"``/``"boundary"``, its level).
        available: the largest available value of ``param`` (feasibility).
        start: the start value (a float), or the label of per-point starts (a string).
        stop: the end value.
    """

    model: object
    param: str
    grid: Grid
    fixed: dict
    rec: list
    kind: str
    engage_expr: str | None
    available: float
    start: float | str
    stop: float

    @property
    def per_lane(self) -> bool:
        return isinstance(self.start, str)


def _flags(res, plan: SweepPlan, shape):
    """``(feasible, binding)``: 1 engages within the available value, 0 does not (the
    branch reached the end of [start, stop] without engaging, or engages above it), -1
    unknown (the branch failed); the binding limit 0 none, 1 thrust, 2 + j the j-th
    declared constraint (violated at the engagement point), -1 unknown."""
    eng = res["eng"].reshape(shape)
    status = res["status"].reshape(shape)
    decided = np.isfinite(eng) | (status == STATUS.index("reached_end"))
    binding = np.where(np.isfinite(eng) & (eng <= plan.available), 0, 1)
    for j, cname in enumerate(plan.model.constraints):
        mj = res[f"margin_{cname}"].reshape(shape)
        binding = np.where((binding == 0) & (mj < 0), 2 + j, binding)
    binding = np.where(decided, binding, -1)
    return np.where(decided, binding == 0, -1), binding


def _variables(plan: SweepPlan, res, how, starts) -> dict:
    """The variables over the grid (those of the recorded values apart)."""
    model, param, shape, dims = plan.model, plan.param, plan.grid.shape, plan.grid.names
    unit = model.params[param].unit
    cnames = list(model.constraints)
    feasible, binding = _flags(res, plan, shape)
    since = "start(p)" if plan.per_lane else f"{plan.start:g}"
    engage = plan.kind + (f" {plan.engage_expr}" if plan.engage_expr else "")

    def over(key, dtype=None):
        v = res[key].reshape(shape)
        return v if dtype is None else v.astype(dtype)

    return {
        f"{param}_min": (dims, over("eng"), {
            "units": unit, "long_name": f"minimal {param} that engages ({engage}); NaN: "
            f"none in [{since}, {plan.stop:g}]"}),
        "feasible": (dims, feasible.astype(np.int8), {
            "long_name": f"{param}_min <= available ({plan.available:g})",
            "flag_values": "-1 0 1",
            "flag_meanings": "unknown_branch_failed not_engageable engageable"}),
        "binding": (dims, binding.astype(np.int8), {
            "long_name": "the limit that binds", "flag_values": " ".join(
                str(v) for v in range(-1, 2 + len(cnames))),
            "flag_meanings": " ".join(["unknown_branch_failed", "none", "thrust"] + cnames)}),
        **{f"margin_{c}": (dims, over(f"margin_{c}"), {
            "long_name": f"margin of constraint {c} at engagement (>= 0: satisfied)"})
           for c in cnames},
        f"{param}_focus_node": (dims, over("focus_node"), {
            "units": unit, "long_name": f"{param} of the focus/node change"}),
        f"{param}_focus_node_converged": (dims, over("focus_node_converged", np.int8), {
            "long_name": f"{param}_focus_node located to the refinement tolerance",
            "flag_values": "-1 0 1", "flag_meanings": "no_change not_converged converged"}),
        "n_steps": (dims, over("n_steps", np.int32),
                    {"long_name": "continuation points on the branch"}),
        "n_rejected": (dims, over("n_rejected", np.int32),
                       {"long_name": "rejected continuation steps"}),
        "loop_iterations": (dims, over("loop_iterations", np.int32),
                            {"long_name": "main-loop iterations (lock-step cost)"}),
        "status": (dims, over("status", np.int32), {
            "long_name": "branch status", "flag_values": " ".join(
                str(i) for i in range(len(STATUS))), "flag_meanings": " ".join(STATUS)}),
        "method": (dims, how.reshape(shape), {
            "long_name": "how the point's answers were found", "flag_values": "0 1 2",
            "flag_meanings": "branch located_from_neighbours branch_certificate_failed"}),
        f"{param}_start": (dims, starts.reshape(shape), {
            "units": unit, "long_name": f"{param} the branch started from "
            f"(lower than the start where none existed there, see restart)"}),
    }


def _recorded(plan: SweepPlan, res, coords: dict) -> dict:
    """The equilibria at the recorded values: states, eigenvalues, unstable count and
    type over the grid and the recorded values (their coordinates added to ``coords``)."""
    model, param, rec = plan.model, plan.param, plan.rec
    shape, dims, n = plan.grid.shape, plan.grid.names, model.n
    rdim = f"{param}_rec"
    coords[rdim] = (rdim, np.array(rec), {"units": model.params[param].unit,
                                          "long_name": f"recorded {param}"})
    coords["eig"] = ("eig", np.arange(n))
    data = {}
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
    return data


def dataset(plan: SweepPlan, res: dict, how, starts, method: str, stride: int):
    """The ``xarray.Dataset`` of a sweep from its per-lane results ``res`` (grid order),
    the method of each point (``how``), the start each used and the method's name and
    stride."""
    import xarray as xr

    from .._version import __version__

    model, param, grid = plan.model, plan.param, plan.grid
    coords = {k: (k, v, {"units": model.params[k].unit,
                         "long_name": model.params[k].description,
                         "log": int(k in grid.log)}) for k, v in grid.axes.items()}
    data = _variables(plan, res, how, starts)
    if plan.rec:
        data.update(_recorded(plan, res, coords))
    fixed = model.parameters(plan.fixed)
    return xr.Dataset(data, coords=coords, attrs={
        "title": f"jaxpursuit sweep of {model.name} in {param}",
        "model": model.name, "model_description": model.description,
        "continuation_parameter": param, "stop": plan.stop,
        "start": plan.start,
        "available": plan.available,
        "engage": plan.kind + (f":{plan.engage_expr}" if plan.engage_expr else ""),
        "fixed_parameters": json.dumps({k: fixed[k].item() for k in model.params
                                        if k not in grid.names and k != param}),
        "parameter_units": json.dumps({k: v.unit for k, v in model.params.items()}),
        "jaxpursuit_version": __version__, "log_axes": ",".join(grid.log),
        "method": method, "seeded_stride": stride,
    })
