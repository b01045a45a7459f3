"""Terminating events of an ensemble: capture, leaving the domain, user conditions.

Every event is a *continuous* condition ``c(t, x, p)`` whose downcrossing (or upcrossing, or
either) stops the lane; the crossing time is located by a bracketed root find on the solver's
dense interpolant. A boolean condition would step straight over ``r = 0`` (the singular line
of pure pursuit), a real-valued one cannot.

- capture: ``domain(x, p) - r_capture`` (``r`` or ``R`` below the capture radius);
- left_domain: ``domain(x, p)`` (the model's own boundary) and, for state bounds
  ``lo <= x_i <= hi``, the conditions ``x_i - lo`` and ``hi - x_i``;
- user conditions: :class:`Condition` objects, any ``fn(t, x, p)``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .. import _status
from ..models import Model, ModelError, get_model

__all__ = [
    "TrajectoryStatus",
    "STATUS",
    "FAILURES",
    "FINISHED",
    "CAPTURED",
    "LEFT_DOMAIN",
    "EVENT",
    "MAX_STEPS",
    "FAILED",
    "status_name",
    "Condition",
    "condition",
]

class TrajectoryStatus(eqx.Enumeration):
    """How a trajectory (a lane of an ensemble) ended; results hold the code."""

    finished = "reached the end time"
    captured = "the distance fell to the capture radius"
    left_domain = "left the domain (the model's boundary or the given state bounds)"
    event = "a user condition crossed zero"
    max_steps = "the maximum number of solver steps was reached (raise max_steps)"
    failed = "the solver failed (non-finite state, step size or event root find)"


#: Per-lane status names, by integer code (``STATUS[code]``).
STATUS = _status.names(TrajectoryStatus)
FINISHED, CAPTURED, LEFT_DOMAIN, EVENT, MAX_STEPS, FAILED = _status.codes(TrajectoryStatus,
                                                                          *STATUS)
#: The statuses that ``throw=True`` raises on.
FAILURES = (MAX_STEPS, FAILED)


def status_name(code: int) -> str:
    """The name of a status code (``0 -> "finished"``).

    Arguments:
        code: an ensemble lane's status, an integer index into :data:`STATUS` (0 .. 5).

    Returns:
        the name: ``"finished"``, ``"captured"``, ``"left_domain"``, ``"event"``,
        ``"max_steps"`` or ``"failed"``.
    """
    return STATUS[int(code)]


def status_message(code: int) -> str:
    """What a status code means, as one line.

    Arguments:
        code: an ensemble lane's status, an integer index into :data:`STATUS` (0 .. 5).

    Returns:
        ``"name: explanation"`` (e.g. ``"finished: reached the end time"`` for ``0``).
    """
    return _status.message(TrajectoryStatus, code)


class Condition(eqx.Module):
    """A user event: the lane stops where ``fn(t, x, p)`` crosses zero.

    Arguments:
        fn: ``fn(t, x, p) -> scalar``, a pure JAX function of time, the state vector and the
            parameter dictionary (scheduled parameters already take their value at ``t``).
        name: a label for results (``"V=a*omega"``).
        direction: ``None`` for either crossing, ``True`` for upcrossings only (negative to
            positive), ``False`` for downcrossings only.
    """

    fn: Callable = eqx.field(static=True)
    name: str = eqx.field(static=True, default="event")
    direction: bool | None = eqx.field(static=True, default=None)


def condition(model: Model, spec, *, direction: bool | None = None, name: str | None = None):
    """A :class:`Condition` from text ``"EXPR=VALUE"`` or a callable ``fn(t, x, p)``.

    Arguments:
        model: the model whose state and parameter names the text may use.
        spec: ``"V=a*omega"``, ``"r=0.5"``, ``"r*cos(phi)=0.25"`` (the level expressions
            of the continuation engine, ``jaxpursuit.branch.parse_level``), a callable
            ``fn(t, x, p)`` or a :class:`Condition`.
        direction: see :class:`Condition`.
        name: the label (default: the text, or the function's name).

    Returns:
        a :class:`Condition`.
    """
    if isinstance(spec, Condition):
        return spec
    if callable(spec):
        return Condition(spec, name or getattr(spec, "__name__", "event"), direction)
    from ..branch import parse_level  # the one parser of level expressions

    level = parse_level(get_model(model), str(spec))
    return Condition(_LevelFn(level.fn), name or level.expr, direction)


class _LevelFn:
    """``(t, x, p) -> g(x, p)``, hashable by the wrapped level (no recompiles)."""

    def __init__(self, g):
        self.g = g

    def __call__(self, t, x, p):
        return self.g(x, p)

    def __hash__(self):
        return hash(self.g)

    def __eq__(self, other):
        return isinstance(other, _LevelFn) and other.g is self.g


def bounds_spec(model: Model, bounds: Mapping | None):
    """``{state: (lo, hi)}`` -> static state indices and float64 ``(lo, hi)`` arrays.

    ``None`` or an infinite entry leaves that side open.
    """
    if not bounds:
        return (), jnp.zeros((0,)), jnp.zeros((0,))
    idx, lo, hi = [], [], []
    for s, (a, b) in bounds.items():
        if s not in model.states:
            raise ModelError(
                f"bounds: unknown state {s!r} for model {model.name!r}; "
                f"its states are: {', '.join(model.states)}"
            )
        a = -np.inf if a is None else float(a)
        b = np.inf if b is None else float(b)
        if np.isnan(a) or np.isnan(b) or not a < b:
            raise ModelError(f"bounds for {s!r}: need lo < hi, got ({a}, {b})")
        idx.append(model.states.index(s))
        lo.append(a)
        hi.append(b)
    return tuple(idx), jnp.asarray(lo, jnp.float64), jnp.asarray(hi, jnp.float64)


class EventSpec(eqx.Module):
    """The static layout of the events of one ensemble (which conditions, in which order)."""

    capture: bool = eqx.field(static=True)
    domain: bool = eqx.field(static=True)
    bound_idx: tuple = eqx.field(static=True)
    user: tuple = eqx.field(static=True)

    def codes(self) -> tuple[tuple[int, int], ...]:
        """(status code, user index) for each condition, in the order of :meth:`functions`."""
        out = []
        if self.capture:
            out.append((CAPTURED, -1))
        if self.domain:
            out.append((LEFT_DOMAIN, -1))
        out += [(LEFT_DOMAIN, -1)] * (2 * len(self.bound_idx))
        out += [(EVENT, i) for i in range(len(self.user))]
        return tuple(out)

    def functions(self, model: Model, p_at: Callable):
        """The condition functions ``c(t, y, args, **kw)`` and their directions.

        ``args`` is the lane's ``(p, schedules, consts)``; ``p_at(args, t)`` gives the
        parameters at time ``t``.
        """
        fns, dirs = [], []
        if self.capture:
            fns.append(lambda t, y, args, **kw: model.domain(y, p_at(args, t)) - args[2]["r_c"])
            dirs.append(False)
        if self.domain:
            fns.append(lambda t, y, args, **kw: model.domain(y, p_at(args, t)))
            dirs.append(False)
        for j, i in enumerate(self.bound_idx):
            fns.append(lambda t, y, args, i=i, j=j, **kw: y[i] - args[2]["lo"][j])
            fns.append(lambda t, y, args, i=i, j=j, **kw: args[2]["hi"][j] - y[i])
            dirs += [False, False]
        for c in self.user:
            fns.append(
                lambda t, y, args, c=c, **kw: jnp.asarray(c.fn(t, y, p_at(args, t)), y.dtype)
            )
            dirs.append(c.direction)
        return tuple(fns), tuple(dirs)

    def start_status(self, model: Model, x0, p, consts):
        """The status of a lane that starts outside: captured or out of the domain at ``t0``
        (``-1``: starts inside, integrate)."""
        code = jnp.int32(-1)
        if self.bound_idx:
            xi = x0[jnp.asarray(self.bound_idx)]
            out = jnp.any((xi < consts["lo"]) | (xi > consts["hi"]))
            code = jnp.where(out, LEFT_DOMAIN, code)
        if self.capture:
            code = jnp.where(model.domain(x0, p) - consts["r_c"] <= 0, CAPTURED, code)
        if self.domain or self.capture:
            code = jnp.where(model.domain(x0, p) <= 0, LEFT_DOMAIN, code)
        return code


def make_spec(model: Model, r_capture, bounds_idx: Sequence[int], conditions) -> EventSpec:
    if r_capture is not None and model.domain is None:
        raise ModelError(
            f"model {model.name!r} has no domain function, so it has no distance to capture at;"
            " leave out r_capture (--until-capture), or stop with a condition instead"
        )
    return EventSpec(
        capture=r_capture is not None,
        domain=model.domain is not None and r_capture is None,
        bound_idx=tuple(bounds_idx),
        user=tuple(conditions),
    )
