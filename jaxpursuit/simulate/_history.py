"""Single time histories with derived quantities (``dV/dt``, scheduled parameters) and the
inertial-frame picture of a pursuit."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import _status, _tables
from .._compile import filter_jit
from ..models import Model, ModelError, get_model
from ._ensemble import ensemble
from ._events import FAILURES, STATUS, TrajectoryStatus, status_message
from ._schedule import Schedule, apply_schedules

__all__ = ["History", "simulate", "inertial_frame", "default_t1"]


def default_t1(model: Model) -> float:
    """A default end time: 300 s for real-time models, ``psi = 50`` otherwise.

    Arguments:
        model: a :class:`~jaxpursuit.models.Model`; its ``time`` (``"t"`` in seconds, or
            the paper's ``"psi" = omega t``) picks the default.

    Returns:
        the end time, a float in the model's time unit.
    """
    return 300.0 if model.time == "t" else 50.0


class History(eqx.Module):
    """One trajectory at its save times, up to where it stopped, with derivatives.

    Attributes:
        t: times, ``(S,)``; the last one is the stop time (``t1`` or the event time).
        x: states, ``(S, n)``.
        dxdt: the vector field at each point, ``(S, n)`` (``dV/dt`` is the acceleration).
        scheduled: name -> values of each scheduled parameter at ``t``.
        status: the status code (see :data:`STATUS`); ``status_name`` gives it as text.
        t_final, x_final: where the lane stopped; ``event_t`` is NaN without an event.
        num_steps: solver steps taken.
        states, time, model_name, condition_names, event_index, units: labels.
    """

    t: np.ndarray
    x: np.ndarray
    dxdt: np.ndarray
    scheduled: dict
    status: int
    t_final: float
    x_final: np.ndarray
    event_t: float
    event_index: int
    num_steps: int
    params: dict
    states: tuple = eqx.field(static=True)
    time: str = eqx.field(static=True, default="t")
    model_name: str = eqx.field(static=True, default="")
    condition_names: tuple = eqx.field(static=True, default=())
    units: tuple = eqx.field(static=True, default=())

    @property
    def status_name(self) -> str:
        return STATUS[int(self.status)]

    @property
    def message(self) -> str:
        return status_message(int(self.status))

    def derivative_names(self) -> list[str]:
        """``d<state>d<time>`` for each state: ``dRdt``, ``dphidt``, ``dVdt``."""
        return [f"d{s}d{self.time}" for s in self.states]

    def columns(self) -> dict[str, np.ndarray]:
        """Named columns: the time, each state, each derivative, each scheduled parameter."""
        cols = {self.time: self.t}
        cols.update({s: self.x[:, i] for i, s in enumerate(self.states)})
        cols.update({d: self.dxdt[:, i] for i, d in enumerate(self.derivative_names())})
        cols.update({k: np.asarray(v) for k, v in self.scheduled.items()})
        return cols

    def rows(self) -> list[dict]:
        """One dict per saved point, for CSV."""
        cols = self.columns()
        return [{k: float(v[i]) for k, v in cols.items()} for i in range(len(self.t))]

    def to_csv(self, path) -> None:
        """Write :meth:`rows` as CSV."""
        _tables.write_csv(path, self.rows())

    def to_xarray(self):
        """The history as an ``xarray.Dataset`` over time (the model's time name): every
        column of :meth:`columns`; ``attrs``: ``model``, ``status``, ``message``,
        ``t_final``, ``event_t``, ``num_steps`` and the scalar parameters."""
        cols = self.columns()
        t = cols.pop(self.time)
        attrs = {"model": self.model_name, "status": self.status_name,
                 "message": self.message, "t_final": float(self.t_final),
                 "event_t": float(self.event_t), "num_steps": int(self.num_steps)}
        attrs.update({k: float(v) for k, v in self.params.items() if np.ndim(v) == 0})
        return _tables.dataset({k: ((self.time,), v) for k, v in cols.items()},
                               coords={self.time: t}, attrs=attrs)

    def value_at(self, name: str, t: float) -> float:
        """A column linearly interpolated at time ``t`` (for quick looks; use dense
        ``save_ts`` or :func:`ensemble` at the exact time for accurate values)."""
        cols = self.columns()
        if name not in cols:
            raise ModelError(f"unknown column {name!r}; columns: {', '.join(cols)}")
        return float(np.interp(t, self.t, cols[name]))


@filter_jit
def _derivatives(model, p, schedules, ts, xs):
    def one(t, x):
        q = apply_schedules(p, schedules, t)
        return jnp.asarray(model.f(x, q)), {k: q[k] for k in schedules}

    return jax.vmap(one)(ts, xs)


def simulate(
    model: Model | str,
    x0,
    *,
    t1: float | None = None,
    t0: float = 0.0,
    params: Mapping | None = None,
    schedules: Mapping[str, Schedule] | None = None,
    r_capture: float | None = None,
    conditions: Sequence = (),
    n_save: int = 1001,
    save_ts: Sequence[float] | None = None,
    rtol: float = 1e-10,
    atol: float = 1e-10,
    solver=None,
    max_steps: int = 65536,
    throw: bool = False,
) -> History:
    """The time history of one trajectory (e.g. the paper's throttle-step engagements).

    Arguments:
        model: a model or its name.
        x0: the initial state (sequence or state name -> value).
        t1: the end time (default: :func:`default_t1`).
        t0: the start time.
        params: parameter values (defaults from the model).
        schedules: name -> :class:`Schedule` (e.g. ``{"eta": step(10.0, 0.66)}``).
        r_capture: stop at capture (domain function at or below this radius).
        conditions: user stop conditions (see :func:`ensemble`).
        n_save: number of equally spaced save times in ``[t0, t1]`` (ignored with save_ts).
        save_ts: explicit save times.
        rtol, atol, solver, max_steps: integration settings (see :func:`ensemble`).
        throw: raise :class:`jaxpursuit.StatusError` where the trajectory ended with
            ``max_steps`` or ``failed``, instead of returning it with that status.

    Returns:
        a :class:`History`: the saved points up to the stop time, the stop point appended,
        derivatives and scheduled parameter values at each point.
    """
    model = get_model(model)
    t1 = default_t1(model) if t1 is None else float(t1)
    if save_ts is None:
        if int(n_save) < 2:
            raise ModelError(f"n_save must be >= 2, got {n_save}")
        save_ts = np.linspace(t0, t1, int(n_save))
    if isinstance(x0, Mapping):
        x0 = {k: np.asarray(v, float) for k, v in x0.items()}
    e = ensemble(
        model, x0, t0=t0, t1=t1, params=params, schedules=schedules, save_ts=save_ts,
        r_capture=r_capture, conditions=conditions, rtol=rtol, atol=atol, solver=solver,
        max_steps=max_steps,
    )
    if len(e) != 1:
        raise ModelError(f"simulate integrates one trajectory; got a batch of {len(e)}: give "
                         "one initial state and scalar parameters, or use ensemble() for a batch")
    _status.check(TrajectoryStatus, e.status[0], FAILURES, "the trajectory", throw)
    ts = np.asarray(e.ts)
    ys = np.asarray(e.ys[0])
    tf, xf = float(e.t_final[0]), np.asarray(e.x_final[0])
    fwd = t1 >= t0
    keep = np.all(np.isfinite(ys), axis=1) & ((ts < tf) if fwd else (ts > tf))
    if keep.any():  # the history stays continuous in its periodic states, like ys
        xf = np.asarray(model.continue_from(xf, ys[np.flatnonzero(keep)[-1]]))
    # evaluate on the fixed-shape grid (save times + stop point): one compile per shape
    t_all = np.concatenate([ts, [tf]])
    x_all = np.concatenate([np.where(np.isfinite(ys), ys, xf), xf[None, :]], axis=0)
    sel = np.concatenate([np.flatnonzero(keep), [len(ts)]])
    p = {k: jnp.asarray(v) for k, v in e.params.items()}
    sched = dict(schedules or {})
    dx, sv = _derivatives(model, p, sched, jnp.asarray(t_all), jnp.asarray(x_all))
    return History(
        t=t_all[sel],
        x=x_all[sel],
        dxdt=np.asarray(dx)[sel],
        scheduled={k: np.asarray(v)[sel] for k, v in sv.items()},
        status=int(e.status[0]),
        t_final=tf,
        x_final=xf,
        event_t=float(e.event_t[0]),
        event_index=int(e.event_index[0]),
        num_steps=int(e.num_steps[0]),
        params={k: np.asarray(v) for k, v in e.params.items()},
        states=model.states,
        time=model.time,
        model_name=model.name,
        condition_names=e.condition_names,
        units=model.state_units,
    )


def inertial_frame(model: Model | str, t, x, params: Mapping | None = None) -> dict:
    """Positions of target and pursuer in the inertial frame, centre of the circle at 0.

    The target is at ``a (cos psi, sin psi)``; the line of sight from pursuer to target has
    the angle ``gamma = psi + phi``, so the pursuer is at ``T - R (cos gamma, sin gamma)``
    (paper Fig. 2). For rotating-frame models ``psi = t`` and lengths are in units of ``a``
    (``R = r``, ``a = 1``); for real-time models ``psi = omega t`` and lengths are in metres.

    Arguments:
        model: a pursuit model with states ``r`` or ``R`` and ``phi``.
        t: times, ``(S,)`` (or the values of ``psi`` for rotating-frame models).
        x: states, ``(S, n)``.
        params: parameter values (``a``, ``omega`` for real-time models).

    Returns:
        a dict with ``target`` and ``pursuer`` (each ``(S, 2)``) and ``psi``.
    """
    model = get_model(model)
    names = model.states
    if "phi" not in names or not ({"r", "R"} & set(names)):
        raise ModelError(f"model {model.name!r}: inertial_frame needs states r or R, and phi")
    p = model.parameters(params)
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    dist = x[:, names.index("R" if "R" in names else "r")]
    phi = x[:, names.index("phi")]
    if model.time == "t":
        psi = float(p["omega"]) * t
        a = float(p["a"])
    else:
        psi, a = t, 1.0
    if "r" in names and "R" not in names:
        R = dist * a
    else:
        R = dist
    target = a * np.stack([np.cos(psi), np.sin(psi)], axis=1)
    gamma = psi + phi
    pursuer = target - R[:, None] * np.stack([np.cos(gamma), np.sin(gamma)], axis=1)
    return {"psi": psi, "target": target, "pursuer": pursuer}
