"""Batches of initial conditions and parameter grids for ensembles."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..models import Model, ModelError, get_model

__all__ = ["grid_states", "random_states", "centre_state", "product_grid", "axis_values"]


def axis_values(name: str, spec) -> np.ndarray:
    """The values of one grid axis: ``(lo, hi, n)`` (``n`` points, ends included) or an
    explicit 1-D sequence. Empty or non-finite axes raise ``ModelError`` naming the axis.

    Arguments:
        name: the axis name (used in error messages).
        spec: a tuple ``(lo, hi, n)`` with integer ``n >= 1`` (``np.linspace(lo, hi, n)``),
            or a scalar or 1-D sequence of values.

    Returns:
        the axis values, a 1-D float64 array.
    """
    if isinstance(spec, tuple) and len(spec) == 3 and float(spec[2]).is_integer():
        lo, hi, n = float(spec[0]), float(spec[1]), int(spec[2])
        if n < 1:
            raise ModelError(f"empty grid: axis {name!r} has {n} points; give (lo, hi, n) with "
                             "n >= 1")
        vals = np.linspace(lo, hi, n)
    else:
        vals = np.atleast_1d(np.asarray(spec, dtype=float))
        if vals.ndim != 1:
            raise ModelError(f"grid axis {name!r} must be 1-D, got shape {vals.shape}")
    if vals.size == 0:
        raise ModelError(f"empty grid: axis {name!r} has no values; give at least one")
    if not np.all(np.isfinite(vals)):
        raise ModelError(f"grid axis {name!r} has non-finite values: give finite numbers only")
    return vals


def _fixed_values(model: Model, fixed: Mapping | None, varied) -> dict:
    fixed = dict(fixed or {})
    for s in list(fixed) + list(varied):
        if s not in model.states:
            raise ModelError(
                f"unknown state {s!r} for model {model.name!r}; "
                f"its states are: {', '.join(model.states)}"
            )
    both = set(fixed) & set(varied)
    if both:
        raise ModelError(f"state(s) {sorted(both)} are both fixed and varied; give each state "
                         "either a grid axis or a fixed value")
    missing = [s for s in model.states if s not in fixed and s not in varied]
    if missing:
        raise ModelError(
            f"no value for state(s) {missing} of model {model.name!r}: vary them or fix them"
        )
    return {s: float(v) for s, v in fixed.items()}


def grid_states(model: Model | str, axes: Mapping, fixed: Mapping | None = None) -> np.ndarray:
    """A regular grid of initial states (the Cartesian product of the axes).

    Arguments:
        model: the model (or its name).
        axes: state name -> ``(lo, hi, n)`` or an explicit 1-D sequence of values.
        fixed: state name -> value for the states that are not varied.

    Returns:
        an array ``(N, n)`` with ``N`` the product of the axis lengths, the first axis
        varying slowest (``numpy.meshgrid(..., indexing="ij")`` order).
    """
    model = get_model(model)
    if not axes:
        raise ModelError("empty grid: no state axes given")
    vals = {s: axis_values(s, v) for s, v in axes.items()}
    fixed_v = _fixed_values(model, fixed, vals)
    mesh = np.meshgrid(*vals.values(), indexing="ij")
    cols = dict(zip(vals, (m.ravel() for m in mesh)))
    N = mesh[0].size
    return np.stack([cols[s] if s in cols else np.full(N, fixed_v[s]) for s in model.states], 1)


def random_states(
    model: Model | str, ranges: Mapping, n: int, *, seed: int = 0, fixed: Mapping | None = None
) -> np.ndarray:
    """``n`` initial states drawn uniformly from a box, reproducibly.

    Arguments:
        model: the model (or its name).
        ranges: state name -> ``(lo, hi)``.
        n: the number of samples (``>= 1``).
        seed: the seed of ``numpy.random.default_rng``.
        fixed: state name -> value for the states not sampled.

    Returns:
        an array ``(n, model.n)``.
    """
    model = get_model(model)
    if int(n) < 1:
        raise ModelError(f"random_states: need n >= 1 samples, got {n}")
    if not ranges:
        raise ModelError("random_states: no state ranges given; give ranges= state name -> "
                         "(lo, hi), e.g. {'r': (0.1, 2.0)}")
    fixed_v = _fixed_values(model, fixed, ranges)
    rng = np.random.default_rng(seed)
    cols = {}
    for s, (lo, hi) in ranges.items():
        lo, hi = float(lo), float(hi)
        if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
            raise ModelError(f"random_states: range of {s!r} must be finite with lo <= hi")
        cols[s] = rng.uniform(lo, hi, int(n))
    return np.stack(
        [cols[s] if s in cols else np.full(int(n), fixed_v[s]) for s in model.states], 1
    )


_CENTRE = {"r": 1.0, "phi": 0.0, "k": 0.0, "V": 0.0}


def centre_state(model: Model | str, params: Mapping | None = None) -> dict:
    """The pursuer at the pond centre, at rest, for the pursuit models: ``r = 1`` (or
    ``R = a``), ``phi = 0``, ``k = 0`` (or ``V = 0``).

    Arguments:
        model: a model whose states are among ``r``/``R``, ``phi``, ``k``/``V``.
        params: parameter values (``a`` for ``R = a``); defaults from the model.

    Returns:
        a mapping state name -> value (scalar, or an array where ``params["a"]`` is one).
    """
    model = get_model(model)
    out = {}
    for s in model.states:
        if s == "R":
            if "a" not in model.params:
                raise ModelError(f"model {model.name!r}: R = a needs a parameter 'a'")
            p = model.parameters({"a": params["a"]} if params and "a" in params else None)
            out[s] = np.asarray(p["a"])
        elif s in _CENTRE:
            out[s] = _CENTRE[s]
        else:
            raise ModelError(
                f"model {model.name!r}: no pond-centre value for state {s!r}; give x0 explicitly"
            )
    return out


def product_grid(axes: Mapping) -> tuple[dict, tuple[int, ...]]:
    """The Cartesian product of named axes, flattened.

    Arguments:
        axes: name -> ``(lo, hi, n)`` or a 1-D sequence.

    Returns:
        ``(columns, shape)``: name -> flat array of length ``prod(shape)`` (first axis
        slowest), and the grid shape.
    """
    from ..batch import Grid

    if not axes:
        raise ModelError("empty grid: no axes given")
    grid = Grid({k: axis_values(k, v) for k, v in axes.items()})  # the one grid mechanism
    return grid.points(), grid.shape
