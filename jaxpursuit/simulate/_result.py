"""The result of an ensemble: :class:`Ensemble`, the lanes' save-time states, final
states, statuses, events and step counts, with their names and tables."""

from __future__ import annotations

import equinox as eqx
import numpy as np
from jaxtyping import Array

from .. import _tables
from ..models import ModelError
from ._events import STATUS

__all__ = ["Ensemble"]


class Ensemble(eqx.Module):
    """The result of :func:`ensemble`: one lane per initial condition / parameter set.

    Attributes:
        ts: the save times, shape ``(S,)`` (``S = 0`` when only final states were asked).
        ys: the states at ``ts``, shape ``(N, S, n)``; NaN after the lane stopped.
        t_final: the time at which each lane stopped (``t1``, or its event time), ``(N,)``.
        x_final: the state there, ``(N, n)``; periodic states (``phi``) wrapped into
            ``(-P/2, P/2]`` of their period (``ys`` stays continuous in time).
        status: per-lane status code, ``(N,)``; names in :data:`STATUS`
            (``finished, captured, left_domain, event, max_steps, failed``).
        event_t, event_x: time and state of the terminating event (periodic states
            wrapped as in ``x_final``); NaN where none.
        event_index: which user :class:`Condition` stopped the lane (``-1``: none).
        num_steps, num_accepted, num_rejected: per-lane solver step counts.
        x0: the initial states, ``(N, n)``.
        params: the parameter dictionary; batched entries have shape ``(N,)``.
        work: lane-steps the integrator ran (loop iterations times lanes, all chunks).
        states, time, model_name, condition_names: labels.
    """

    ts: Array
    ys: Array
    t_final: Array
    x_final: Array
    status: Array
    event_t: Array
    event_x: Array
    event_index: Array
    num_steps: Array
    num_accepted: Array
    num_rejected: Array
    x0: Array
    params: dict
    states: tuple = eqx.field(static=True)
    time: str = eqx.field(static=True, default="t")
    model_name: str = eqx.field(static=True, default="")
    condition_names: tuple = eqx.field(static=True, default=())
    work: int = eqx.field(static=True, default=0)

    def __len__(self) -> int:
        return int(self.status.shape[0])

    @property
    def status_names(self) -> list[str]:
        """The status of each lane as text."""
        return [STATUS[int(c)] for c in np.asarray(self.status)]

    def counts(self) -> dict[str, int]:
        """How many lanes ended with each status (only the statuses that occur)."""
        codes, n = np.unique(np.asarray(self.status), return_counts=True)
        return {STATUS[int(c)]: int(k) for c, k in zip(codes, n)}

    def to_xarray(self):
        """The ensemble as an ``xarray.Dataset`` over ``lane`` (and the save times, named
        after the model's time): each state at the save times, ``<state>_final``,
        ``<state>_0`` (initial), ``t_final``, ``status`` (code; ``status_name`` the
        name), ``event_t``, ``event_index``, ``num_steps`` and the batched parameters
        (``attrs``: the scalar ones, ``model`` and the status vocabulary)."""
        ys, xf, x0 = (np.asarray(a) for a in (self.ys, self.x_final, self.x0))
        v = {s: (("lane", self.time), ys[:, :, j]) for j, s in enumerate(self.states)}
        v.update({f"{s}_final": (("lane",), xf[:, j]) for j, s in enumerate(self.states)})
        v.update({f"{s}_0": (("lane",), x0[:, j]) for j, s in enumerate(self.states)})
        v.update(t_final=(("lane",), self.t_final), status=(("lane",), self.status),
                 status_name=(("lane",), np.array(self.status_names, str)),
                 event_t=(("lane",), self.event_t), event_index=(("lane",), self.event_index),
                 num_steps=(("lane",), self.num_steps))
        attrs = {"model": self.model_name,
                 "status_names": ", ".join(f"{i}: {s}" for i, s in enumerate(STATUS))}
        for k, a in self.params.items():
            if np.ndim(a) == 1:
                v[k] = (("lane",), a)
            else:
                attrs[k] = float(a)
        return _tables.dataset(v, coords={self.time: self.ts, "lane": np.arange(len(self))},
                               attrs=attrs)

    def state(self, name: str) -> Array:
        """The saved values of one state by name, shape ``(N, S)``."""
        if name not in self.states:
            raise ModelError(f"unknown state {name!r}; the states are: {', '.join(self.states)}")
        return self.ys[..., self.states.index(name)]

    def lane_efficiency(self) -> float:
        """The share of the integrator's lane-steps that advanced a trajectory: solver steps
        of all trajectories over loop iterations times lanes (1 = no lane ever idled)."""
        steps = float(np.sum(np.asarray(self.num_steps, dtype=float)))
        return steps / self.work if self.work else 1.0
