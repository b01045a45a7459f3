"""Settings, statuses and the ``Branch`` result of a continuation."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import _status, _tables
from .._compile import require_x64
from ..stability import TYPES

__all__ = ["Settings", "CORRECTORS", "BranchStatus", "STATUS", "FAILURES", "status_message",
           "EVENT_KINDS", "Branch", "Events"]


def _f64(x):
    require_x64()  # the clear error, not JAX's warning and a float32 value
    return jnp.asarray(x, dtype=jnp.float64)


def _i32(x):
    return jnp.asarray(x, dtype=jnp.int32)


#: The correctors of :class:`Settings`.
CORRECTORS = ("newton", "chord")


class Settings(eqx.Module):
    """Continuation settings. Every field but ``max_steps``, ``max_events`` and
    ``corrector`` is a traced value: changing it does not recompile.

    Arguments:
        ds: initial pseudo-arclength step.
        ds_min, ds_max: step bounds; a step that must shrink below ``ds_min`` stops the
            branch with status ``step_collapse``.
        max_steps: size of the point buffers (static: it fixes array shapes).
        max_events: size of the event buffer (static).
        newton_tol: Newton stops when its step is below ``newton_tol (1 + |u|)``.
        max_newton: Newton iterations per corrector call.
        corrector: the main loop's corrector (static). ``"newton"``: the Jacobian at every
            iterate. ``"chord"``: the bordered Jacobian of the last accepted point (which
            the engine has, from its tangent) for every iterate, only the field evaluated
            in the loop (three more steps after its step test, to rounding), then one
            Newton step with the Jacobian at the converged point (which the tangent needs
            anyway), so a step costs one Jacobian instead of two or three. For fields
            whose Jacobian costs far more than the field: a shooting residual (a family
            of cycles, :func:`jaxpursuit.cycles.continue_cycles` uses it by default). It
            converges linearly, so it needs more iterations than Newton's; give it a
            larger ``easy_newton`` (five iterations for three of Newton's) and, where the
            steps are long, ``max_newton``. The start, the end point and the events are
            refined by Newton either way.
        easy_newton: a step that converged in at most this many iterations grows by
            ``grow``; a failed one shrinks by ``shrink``.
        max_angle: largest accepted angle (radians) between consecutive tangents.
        boundary: the branch stops where the model's domain function drops below this
            (the singular line ``r = 0``), unless continuing through it.
        refine_tol: event refinement stops when its bracket is below this (relative).
        refine_iters: at most this many secant/bisection iterations per event.
        hyperbolic_rtol: a real part below ``rtol (1 + max|lambda|)`` counts as zero.
        touch_tol: a level function whose extremum along the branch (or whose value at a
            refined end point) is within ``touch_tol`` of zero is reported as reached.
    """

    ds: jax.Array = eqx.field(default=0.01, converter=_f64)
    ds_min: jax.Array = eqx.field(default=1e-9, converter=_f64)
    ds_max: jax.Array = eqx.field(default=0.05, converter=_f64)
    max_steps: int = eqx.field(default=512, static=True)
    max_events: int = eqx.field(default=16, static=True)
    newton_tol: jax.Array = eqx.field(default=1e-10, converter=_f64)
    max_newton: jax.Array = eqx.field(default=10, converter=_i32)
    easy_newton: jax.Array = eqx.field(default=3, converter=_i32)
    grow: jax.Array = eqx.field(default=1.5, converter=_f64)
    shrink: jax.Array = eqx.field(default=0.5, converter=_f64)
    max_angle: jax.Array = eqx.field(default=0.25, converter=_f64)
    boundary: jax.Array = eqx.field(default=1e-6, converter=_f64)
    refine_tol: jax.Array = eqx.field(default=1e-14, converter=_f64)
    refine_iters: jax.Array = eqx.field(default=60, converter=_i32)
    hyperbolic_rtol: jax.Array = eqx.field(default=1e-10, converter=_f64)
    touch_tol: jax.Array = eqx.field(default=1e-7, converter=_f64)
    corrector: str = eqx.field(default="newton", static=True)

    def check(self) -> None:
        """Raise ``ValueError`` naming the setting if a concrete value is out of range."""
        def val(name):
            v = getattr(self, name)
            return None if isinstance(v, jax.core.Tracer) else float(np.max(np.asarray(v)))

        rules = {
            "ds": (0, None), "ds_min": (0, None), "ds_max": (0, None), "newton_tol": (0, None),
            "max_newton": (1, None), "easy_newton": (0, None), "grow": (1, None),
            "shrink": (0, 1), "max_angle": (0, 3.1416), "boundary": (0, None),
            "refine_tol": (0, None), "refine_iters": (1, None),
            "hyperbolic_rtol": (0, None), "touch_tol": (0, None),
        }
        for name, (lo, hi) in rules.items():
            v = val(name)
            if v is None:
                continue
            if not np.isfinite(v) or v <= lo or (hi is not None and v > hi):
                rng = f"({lo}, {hi if hi is not None else 'inf'}" + ("]" if hi else ")")
                raise ValueError(f"setting {name!r} = {v} is outside the allowed range {rng}")
        lo_, hi_ = val("ds_min"), val("ds_max")
        if lo_ is not None and hi_ is not None and lo_ > hi_:
            raise ValueError(f"setting ds_min = {lo_} exceeds ds_max = {hi_}; lower ds_min or "
                             "raise ds_max")
        if self.max_steps < 3:
            raise ValueError(f"setting max_steps = {self.max_steps} must be at least 3")
        if self.max_events < 1:
            raise ValueError(f"setting max_events = {self.max_events} must be at least 1")
        if self.corrector not in CORRECTORS:
            raise ValueError(f"setting corrector = {self.corrector!r} is not one of "
                             f"{', '.join(CORRECTORS)}")


class BranchStatus(eqx.Enumeration):
    """How a branch (or one direction of it) ended. :attr:`Branch.status` holds the code."""

    not_run = "this direction was not run"
    reached_end = "reached the end value of the continuation parameter"
    max_steps = "used all max_steps points (raise max_steps)"
    step_collapse = ("the step size fell below ds_min: Newton did not converge (a sharp turn, "
                     "or the branch ends)")
    boundary = ("reached the singular boundary of the model's domain (its domain function, "
                "e.g. r, went to 0; for pure pursuit that is engagement)")
    nonfinite = "the vector field or its Jacobian became non-finite"
    closed_loop = "the branch returned to its start point (a closed curve)"
    start_failed = ("the start point is not an equilibrium: Newton did not converge from the "
                    "guess (give another start state, or check that an equilibrium exists at "
                    "this parameter)")


#: Branch status names, by integer code (``STATUS[code]``, ``STATUS.index(name)``).
STATUS = _status.names(BranchStatus)
NOT_RUN, REACHED_END, MAX_STEPS, STEP_COLLAPSE, BOUNDARY, NONFINITE, CLOSED_LOOP, START_FAILED = (
    _status.codes(BranchStatus, *STATUS)
)
#: The statuses that ``throw=True`` raises on: the branch did not end where it should have.
FAILURES = (MAX_STEPS, STEP_COLLAPSE, NONFINITE, START_FAILED)


def status_message(code: int) -> str:
    """What a branch status code means, as one line.

    Arguments:
        code: an integer index into :data:`STATUS`, ``0 .. len(STATUS) - 1`` (a
            :attr:`Branch.status` or ``status_backward``).

    Returns:
        ``"name: explanation"``, e.g. ``"max_steps: used all max_steps points (raise
        max_steps)"``.
    """
    return _status.message(BranchStatus, code)


#: Event kinds, by integer code (0 = empty slot).
EVENT_KINDS = (
    "none",
    "fold",
    "hopf",
    "branch_point",
    "stability_change",
    "type_change",
    "level",
    "boundary",
)


class Events(eqx.Module):
    """Refined special points of a branch, in fixed-size buffers (``count`` valid).

    ``kind`` indexes :data:`EVENT_KINDS`; ``bracket`` holds the parameter values of the two
    branch points that bracketed the event (``event_list`` gives them in increasing
    order); ``level`` is the index of the level expression
    for ``level`` events (else -1); ``converged`` says whether the refinement converged.
    """

    kind: jax.Array
    param: jax.Array
    x: jax.Array
    eigvals: jax.Array
    bracket: jax.Array
    converged: jax.Array
    level: jax.Array
    step: jax.Array
    count: jax.Array


class Branch(eqx.Module):
    """A continuation branch: fixed-size buffers padded to ``max_steps`` (``count`` valid).

    Fields: ``param`` (the continued parameter), ``x`` (states), ``eigvals`` (of the
    original field's Jacobian, NaN where undefined), ``n_unstable`` (-1 where undefined),
    ``type`` (index into :data:`jaxpursuit.stability.TYPES`), ``count``, ``status``
    (index into :data:`STATUS`, for the requested direction), ``status_backward`` (the
    other direction, when both were run), ``events`` (:class:`Events`), ``stats``
    (``steps``, ``rejected``, ``newton_iterations``, ``refine_iterations``), and
    ``record``, the values of the problem's ``record`` at every point (``max_steps x k``;
    ``k = 0`` without one).
    """

    param: jax.Array
    x: jax.Array
    eigvals: jax.Array
    n_unstable: jax.Array
    type: jax.Array
    count: jax.Array
    status: jax.Array
    status_backward: jax.Array
    events: Events
    stats: dict
    record: jax.Array
    states: tuple = eqx.field(static=True)
    param_name: str = eqx.field(static=True)
    level_exprs: tuple = eqx.field(static=True)

    # -- host-side views (single branch, not batched) ----------------------------------
    def _np(self, a):
        return np.asarray(a)[: int(self.count)]

    @property
    def message(self) -> str:
        msg = status_message(int(self.status))
        if int(self.status_backward) != NOT_RUN:
            msg += f"; backward: {status_message(int(self.status_backward))}"
        return msg

    def rows(self) -> list[dict]:
        """One dict per valid point: parameter, states, eigenvalues, n_unstable, type."""
        if np.ndim(self.count) != 0:
            raise ValueError("rows() is for a single branch; index a batched Branch first")
        P, X, L = self._np(self.param), self._np(self.x), self._np(self.eigvals)
        NU, TY = self._np(self.n_unstable), self._np(self.type)
        out = []
        for i in range(len(P)):
            row = {self.param_name: float(P[i])}
            row.update({s: float(X[i, j]) for j, s in enumerate(self.states)})
            for j in range(L.shape[1]):
                row[f"eig{j}_re"] = float(L[i, j].real)
                row[f"eig{j}_im"] = float(L[i, j].imag)
            row["n_unstable"] = int(NU[i])
            row["type"] = TYPES[int(TY[i])]
            out.append(row)
        return out

    def event_list(self) -> list[dict]:
        """The valid events as JSON-ready dicts (``kind``, ``param``, ``state``, ...)."""
        if np.ndim(self.count) != 0:
            raise ValueError("event_list() is for a single branch; index a batched Branch first")
        e = self.events
        n = int(e.count)
        U = np.concatenate([self._np(self.x), self._np(self.param)[:, None]], axis=1)
        out = []
        for i in range(n):
            kind = EVENT_KINDS[int(e.kind[i])]
            lam = np.asarray(e.eigvals[i])
            d = {
                "kind": kind,
                "param": float(e.param[i]),
                "param_name": self.param_name,
                "state": {s: float(e.x[i, j]) for j, s in enumerate(self.states)},
                "eigenvalues": [[float(z.real), float(z.imag)] for z in lam],
                "bracket": sorted([float(e.bracket[i, 0]), float(e.bracket[i, 1])]),
                "converged": bool(e.converged[i]),
                "step": int(e.step[i]),
            }
            if kind == "level":
                d["expr"] = self.level_exprs[int(e.level[i])]
            # the unit chord of the bracketing points, (states..., param): the branch's
            # direction through the event (branch switching tells the branches apart by it)
            j = min(max(int(e.step[i]), 0), len(U) - 2)
            if j >= 0:
                c = U[j + 1] - U[j]
                norm = float(np.linalg.norm(c))
                if norm > 0 and np.all(np.isfinite(c)):
                    d["direction"] = [float(z) for z in c / norm]
            out.append(d)
        return out

    def events_of(self, kind: str) -> list[dict]:
        return [e for e in self.event_list() if e["kind"] == kind]

    def to_csv(self, path) -> None:
        """Write :meth:`rows` as CSV (one line per point, floats at full precision)."""
        _tables.write_csv(path, self.rows())

    def to_xarray(self):
        """The branch as an ``xarray.Dataset``.

        Over ``point``: the parameter (a coordinate), each state, ``eigenvalues``
        (``point, eig``; complex), ``n_unstable`` and ``type`` (the name). Over ``event``:
        ``event_kind``, ``event_param``, ``event_state`` (``event, state``),
        ``event_converged``. ``attrs``: ``param``, ``status``, ``status_backward`` (names)
        and ``message``.
        """
        if np.ndim(self.count) != 0:
            raise ValueError("to_xarray() is for a single branch; index a batched Branch "
                             "first")
        X = self._np(self.x)
        ev = self.event_list()
        n, ns = len(ev), len(self.states)
        variables = {s: (("point",), X[:, j]) for j, s in enumerate(self.states)}
        variables.update(
            eigenvalues=(("point", "eig"), self._np(self.eigvals)),
            n_unstable=(("point",), self._np(self.n_unstable)),
            type=(("point",), np.array([TYPES[int(t)] for t in self._np(self.type)], str)),
            event_kind=(("event",), np.array([e["kind"] for e in ev], str)),
            event_param=(("event",), np.array([e["param"] for e in ev], float)),
            event_state=(("event", "state"), np.array(
                [[e["state"][s] for s in self.states] for e in ev], float).reshape(n, ns)),
            event_converged=(("event",), np.array([e["converged"] for e in ev], bool)),
        )
        return _tables.dataset(
            variables, coords={self.param_name: ("point", self._np(self.param)),
                               "state": list(self.states)},
            attrs={"param": self.param_name, "status": STATUS[int(self.status)],
                   "status_backward": STATUS[int(self.status_backward)],
                   "message": self.message})
