"""Time schedules of a parameter (throttle steps and ramps), as pure JAX functions of ``t``.

A schedule replaces one entry of the parameter dictionary inside the vector field:
``f(t, x, p) = model.f(x, p | {name: schedule(t)})``. Nothing about the model is special-cased,
so any parameter of any model can be scheduled. Each schedule also reports its knots, which the
integrator receives as ``jump_ts`` so that no step straddles a discontinuity or a kink.
"""

from __future__ import annotations

from collections.abc import Mapping

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

from ..models import Model, ModelError

__all__ = [
    "Schedule",
    "constant",
    "step",
    "ramp",
    "steps",
    "parse_schedule",
    "apply_schedules",
    "schedule_knots",
    "has_knots",
]


class Schedule(eqx.Module):
    """A piecewise-linear function of time with jumps at its knots.

    At knot ``i`` the value jumps from ``left[i]`` to ``right[i]`` (equal values: no jump);
    between knots ``i`` and ``i + 1`` it is linear from ``right[i]`` to ``left[i + 1]``;
    before the first knot it is ``left[0]`` and after the last ``right[-1]``. It is
    right-continuous: at a knot it takes the value after the jump.

    Arguments:
        ts: the knot times, increasing, shape ``(K,)`` (or ``(N, K)`` for a batch of
            schedules, one per lane of an ensemble).
        left: the value just before each knot, same shape as ``ts``.
        right: the value at and just after each knot, same shape as ``ts``.

    Use the constructors :func:`constant`, :func:`step`, :func:`ramp` and :func:`steps`.
    """

    ts: Array
    left: Array
    right: Array

    def __call__(self, t):
        """The value at time ``t`` (a scalar, traced or not)."""
        ts, left, right = self.ts, self.left, self.right
        K = ts.shape[-1]
        i = jnp.sum(ts <= t)  # knots at or before t (tiny K: compare-all is cheapest)
        j0 = jnp.clip(i - 1, 0, K - 1)
        j1 = jnp.clip(i, 0, K - 1)
        t0, t1 = ts[j0], ts[j1]
        v0, v1 = right[j0], left[j1]
        span = t1 - t0
        frac = jnp.where(span > 0, (t - t0) / jnp.where(span > 0, span, 1.0), 0.0)
        v = v0 + frac * (v1 - v0)
        return jnp.where(i == 0, left[0], jnp.where(i >= K, right[K - 1], v))

    @property
    def batched(self) -> bool:
        return self.ts.ndim == 2


def _arr(x) -> jnp.ndarray:
    return jnp.asarray(x, dtype=jnp.float64)


def _check_finite(what: str, *vals) -> None:
    for v in vals:
        a = np.asarray(v, dtype=float)
        if not np.all(np.isfinite(a)):
            raise ModelError(f"schedule {what}: values must be finite, got {a.tolist()}")


def constant(value) -> Schedule:
    """The constant schedule ``value`` (a step at ``t = -inf``, for uniform handling).

    Arguments:
        value: the constant value (scalar, or ``(N,)`` for one per lane).

    Returns:
        a :class:`Schedule` without finite knots.
    """
    _check_finite("constant", value)
    v = _arr(value)[..., None]
    return Schedule(jnp.full_like(v, -jnp.inf), v, v)


def step(t, value, before=0.0) -> Schedule:
    """A step from ``before`` to ``value`` at time ``t`` (the paper's Fig. 9: ``t = 10 s``;
    Fig. 10: ``t = 0``, where only ``value`` matters for a solve that starts at 0).

    Arguments:
        t: the time of the step.
        value: the value from ``t`` on.
        before: the value before ``t`` (default 0: throttle idle).

    Returns:
        a :class:`Schedule` with one knot.
    """
    _check_finite("step", t, value, before)
    t, value, before = jnp.broadcast_arrays(_arr(t), _arr(value), _arr(before))
    return Schedule(t[..., None], before[..., None], value[..., None])


def ramp(t0, t1, value, before=0.0) -> Schedule:
    """A linear ramp from ``before`` at ``t0`` to ``value`` at ``t1``, constant outside.

    Arguments:
        t0, t1: start and end of the ramp, ``t0 < t1``.
        value: the value reached at ``t1`` and kept after it.
        before: the value up to ``t0`` (default 0).

    Returns:
        a :class:`Schedule` with two knots (kinks, passed to the integrator as jump times).
    """
    _check_finite("ramp", t0, t1, value, before)
    if np.any(np.asarray(t1, float) <= np.asarray(t0, float)):
        raise ModelError(f"schedule ramp: t1 = {t1} must be after t0 = {t0}")
    t0, t1, value, before = jnp.broadcast_arrays(_arr(t0), _arr(t1), _arr(value), _arr(before))
    ts = jnp.stack([t0, t1], axis=-1)
    left = jnp.stack([before, value], axis=-1)
    return Schedule(ts, left, left)


def steps(times, values, before=0.0) -> Schedule:
    """Piecewise constant: ``values[i]`` from ``times[i]`` until the next time.

    Arguments:
        times: increasing times of the changes, shape ``(K,)``.
        values: the value taken at each time, shape ``(K,)``.
        before: the value before ``times[0]`` (default 0).

    Returns:
        a :class:`Schedule` with ``K`` jumps.
    """
    times = np.asarray(times, dtype=float)
    values = np.asarray(values, dtype=float)
    if times.ndim != 1 or times.shape != values.shape or times.size == 0:
        raise ModelError(
            f"schedule steps: need as many times as values (at least one), got "
            f"{times.shape} and {values.shape}"
        )
    if np.any(np.diff(times) <= 0):
        raise ModelError(f"schedule steps: times must increase, got {times.tolist()}")
    _check_finite("steps", times, values, before)
    left = np.concatenate([[float(before)], values[:-1]])
    return Schedule(_arr(times), _arr(left), _arr(values))


def _parse_number(kind: str, key: str, text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ModelError(f"schedule {kind!r}: {key}={text!r} is not a number") from None


def parse_schedule(text: str, model: Model, params: Mapping | None = None):
    """Parse a schedule given on the command line.

    Forms (``NAME`` is any parameter of the model, e.g. ``eta``):

    - ``step:t=10,NAME=0.66[,from=0]``: a step at ``t``;
    - ``ramp:t0=10,t1=30,NAME=0.66[,from=0]``: a linear ramp;
    - ``steps:NAME=0.5@0,0.6@10,0.66@20[,from=0]``: piecewise constant, ``value@time``;
    - ``const:NAME=0.65``: constant (the same as ``--set NAME=0.65``).

    ``from`` is the value before the first change; it defaults to ``params[NAME]`` where
    given, else 0 (throttle idle, the paper's start at the equilibrium ``(a, 0, 0)``).

    Arguments:
        text: the schedule text.
        model: the model whose parameter is scheduled (the name is checked).
        params: explicitly set parameter values (for the default of ``from``).

    Returns:
        ``(name, Schedule)``.
    """
    kind, sep, rest = text.partition(":")
    kind = kind.strip()
    if not sep or kind not in ("step", "ramp", "steps", "const"):
        raise ModelError(
            f"schedule {text!r}: expected one of 'step:t=T,NAME=V', 'ramp:t0=T0,t1=T1,NAME=V',"
            " 'steps:NAME=V1@T1,V2@T2', 'const:NAME=V'"
        )
    fields: dict[str, str] = {}
    name = None
    # split on commas, but the steps form has commas inside its value list
    for item in rest.split(","):
        item = item.strip()
        if not item:
            continue
        if "=" in item:
            key, val = (s.strip() for s in item.split("=", 1))
            fields[key] = val
            if key not in ("t", "t0", "t1", "from"):
                if name is not None:
                    raise ModelError(f"schedule {text!r}: two scheduled names {name!r}, {key!r}")
                name = key
        elif kind == "steps" and name is not None:
            fields[name] += "," + item
        else:
            raise ModelError(f"schedule {text!r}: expected KEY=VALUE, got {item!r}")
    if name is None:
        raise ModelError(f"schedule {text!r}: which parameter? e.g. '{kind}:...,eta=0.66'")
    model.check_name(name)
    given = dict(params or {})
    before = (
        _parse_number(kind, "from", fields["from"])
        if "from" in fields
        else float(given.get(name, 0.0))
    )

    def need(key):
        if key not in fields:
            raise ModelError(f"schedule {text!r}: missing {key}=...")
        return _parse_number(kind, key, fields[key])

    if kind == "const":
        sched = constant(need(name))
    elif kind == "step":
        sched = step(need("t"), need(name), before)
    elif kind == "ramp":
        sched = ramp(need("t0"), need("t1"), need(name), before)
    else:
        times, values = [], []
        for pair in fields[name].split(","):
            v, at, t = pair.partition("@")
            if not at:
                raise ModelError(f"schedule {text!r}: expected VALUE@TIME, got {pair!r}")
            values.append(_parse_number(kind, name, v))
            times.append(_parse_number(kind, "time", t))
        sched = steps(times, values, before)
    model.check_value(name, np.concatenate([np.asarray(sched.left), np.asarray(sched.right)]))
    return name, sched


def apply_schedules(p: dict, schedules: Mapping[str, Schedule] | None, t) -> dict:
    """``p`` with each scheduled entry replaced by its value at time ``t``."""
    if not schedules:
        return p
    q = dict(p)
    for name, s in schedules.items():
        q[name] = s(t)
    return q


def has_knots(s: Schedule) -> bool:
    """Whether a (concrete) schedule has finite knots, i.e. anything for ``jump_ts``."""
    return bool(np.any(np.isfinite(np.asarray(s.ts))))


def schedule_knots(schedules: Mapping[str, Schedule], names) -> jnp.ndarray | None:
    """The knot times of the named schedules (for one lane), for the integrator's
    ``jump_ts``; ``None`` when there are none."""
    ts = [jnp.ravel(schedules[n].ts) for n in names]
    return jnp.concatenate(ts) if ts else None
