"""Compiled pseudo-arclength continuation of equilibria, with stability and events.

The one verb is :func:`continuation`; the whole branch (predictor, corrector, step control,
stability, event detection and refinement) is a single jitted JAX computation, so
``jax.vmap`` over start points and parameters gives a batch of branches in one kernel.
"""

from __future__ import annotations

import functools
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.custom_batching import custom_vmap

from .. import _status
from .._compile import filter_jit
from ..models import Model, ModelError, get_model
from ._detectors import (
    DETECTORS,
    K_BOUNDARY,
    K_BP,
    K_FOLD,
    K_HOPF,
    K_LEVEL,
    K_STAB,
    K_TYPE,
    Boundary,
    BranchPoint,
    Detector,
    Fold,
    Hopf,
    LevelCrossing,
    LevelTouch,
    StabilityChange,
    TypeChange,
)
from ._engine import run_batch
from ._levels import Level, engagement_condition, parse_level
from ._located import locate_events
from ._newton import newton, residual_small, value_and_jacobian
from ._problem import ContinuationProblem
from ._result import (
    EVENT_KINDS,
    FAILURES,
    MAX_STEPS,
    NOT_RUN,
    START_FAILED,
    STATUS,
    Branch,
    BranchStatus,
    Events,
    Settings,
    status_message,
)
from ._switch import switch_point

__all__ = [
    "continuation",
    "continuation_batch",
    "ContinuationProblem",
    "Settings",
    "Branch",
    "Events",
    "Level",
    "parse_level",
    "engagement_condition",
    "BranchStatus",
    "STATUS",
    "FAILURES",
    "MAX_STEPS",
    "START_FAILED",
    "EVENT_KINDS",
    "DETECTORS",
    "Detector",
    "Fold",
    "Hopf",
    "BranchPoint",
    "StabilityChange",
    "TypeChange",
    "Boundary",
    "LevelCrossing",
    "LevelTouch",
    "K_FOLD",
    "K_HOPF",
    "K_BP",
    "K_STAB",
    "K_TYPE",
    "K_LEVEL",
    "K_BOUNDARY",
    "newton",
    "locate_events",
    "status_message",
    "start_state",
    "find_equilibrium",
]


def _concrete(x) -> bool:
    return not isinstance(x, jax.core.Tracer)


def start_state(model: Model, p: dict, param: str | None = None, start=None):
    """A first guess of the equilibrium at ``p`` (with ``p[param] = start``): the model's
    closed form where it exists and is finite, else the model's default guess.

    Arguments:
        model: a :class:`Model` (not a name).
        p: its parameter values (name -> value, e.g. ``model.parameters(...)``).
        param: the continuation parameter, if ``start`` overrides its value.
        start: the value of ``param`` at which to guess (default: ``p[param]``).

    Returns:
        the guess, a float64 array of shape ``(model.n,)`` (it is not refined: see
        :func:`find_equilibrium`).
    """
    q = dict(p)
    if param is not None and start is not None:
        q[param] = jnp.asarray(start, jnp.float64)
    guess = jnp.asarray(model.guess, jnp.float64)
    if model.equilibrium is None:
        return guess
    x = jnp.asarray(model.equilibrium(q), jnp.float64)
    return jnp.where(jnp.all(jnp.isfinite(x)), x, guess)


def find_equilibrium(model, params=None, x0=None, tol=1e-12, max_iter=50):
    """Newton on ``f(x, p) = 0`` from ``x0`` (default: :func:`start_state`).

    Arguments:
        model: a model or its name.
        params: parameter values (name -> value; the rest take their defaults).
        x0: the starting state: a sequence of ``model.n`` values, or a dict state name ->
            value (default: the model's closed form or guess, :func:`start_state`).
        tol: converged when the Newton step is below ``tol (1 + |x|_inf)`` and the
            residual is small on the scale of each equation there (``residual_small``).
        max_iter: at most this many Newton iterations.

    Returns:
        ``(x, converged)``: the state, shape ``(model.n,)``, and a boolean (check it:
        ``x`` is the last iterate either way).
    """
    model = get_model(model)
    p = model.parameters(params)
    x0 = start_state(model, p) if x0 is None else model.state_vector(x0)
    def F(x):
        return jnp.asarray(model.f(x, p))

    x, conv, _ = newton(F, x0, tol, max_iter)
    g, J = value_and_jacobian(F, x)
    return x, conv & residual_small(g, J, x, tol)


def _lanes(problem: ContinuationProblem, both: bool):
    """The batched branch computation (every argument with a leading lane axis ``B``):
    ``run_batch``, and with ``both`` the two directions as one batch of ``2 B`` lanes,
    stitched."""

    def run(st, x0, p, start, stop, d, lo, hi):
        if not both:
            return run_batch(problem, st, x0, p, start, stop, d, lo, hi)
        B = x0.shape[0]
        cat = lambda z: jnp.concatenate([z, z])  # noqa: E731
        out = run_batch(problem, jax.tree.map(cat, st), cat(x0), jax.tree.map(cat, p),
                        cat(start), cat(stop), jnp.concatenate([d, -d]), cat(lo), cat(hi))
        fwd = jax.tree.map(lambda z: z[:B], out)
        bwd = jax.tree.map(lambda z: z[B:], out)
        return jax.vmap(_stitch)(bwd, fwd)

    return run


@functools.lru_cache(maxsize=64)
def _runner(problem: ContinuationProblem, max_steps: int, max_events: int, both: bool):
    """:func:`_lanes` with a vmap rule: ``jax.vmap`` (nested or not) of a continuation
    flattens into one lock-step batch."""
    run = custom_vmap(_lanes(problem, both))

    @run.def_vmap
    def _rule(axis_size, in_batched, st, x0, p, start, stop, d, lo, hi):
        args = (st, x0, p, start, stop, d, lo, hi)
        B = start.shape[-1]

        def flat(a, batched):
            a = a if batched else jnp.broadcast_to(a, (axis_size,) + a.shape)
            return a.reshape((axis_size * B,) + a.shape[2:])

        out = run(*jax.tree.map(flat, args, tuple(in_batched)))
        out = jax.tree.map(lambda z: z.reshape((axis_size, B) + z.shape[1:]), out)
        return out, jax.tree.map(lambda _: True, out)

    return run


@filter_jit(small=True)
def _run(problem, settings, start, stop, given, x0, direction, bounds, both):
    x0, p, start, stop, dir_sign, lo, hi = _lane_args(problem, start, stop, given, x0,
                                                      direction, bounds)
    run = _runner(problem, settings.max_steps, settings.max_events, both)
    one = lambda z: jnp.asarray(z)[None]  # noqa: E731
    out = run(jax.tree.map(one, settings), one(x0), jax.tree.map(one, p), one(start),
              one(stop), one(dir_sign), one(lo), one(hi))
    return jax.tree.map(lambda z: z[0], out)


def _stitch(bwd: Branch, fwd: Branch) -> Branch:
    """Backward branch reversed (without its start point), then the forward branch."""
    S = fwd.param.shape[0]
    j = jnp.arange(2 * S)
    nb = jnp.maximum(bwd.count - 1, 0)
    from_b = j < nb
    ib = jnp.clip(nb - j, 0, S - 1)
    jf = jnp.clip(j - nb, 0, S - 1)

    def pick(a, b):
        fill = jnp.where(from_b.reshape((-1,) + (1,) * (a.ndim - 1)), b[ib], a[jf])
        return fill

    ev_b, ev_f = bwd.events, fwd.events
    E = ev_f.kind.shape[0]
    # backward events in along-branch order, step indices of the stitched branch
    rb = jnp.where(jnp.arange(E) < ev_b.count, ev_b.count - 1 - jnp.arange(E), jnp.arange(E))
    ev_b = jax.tree.map(lambda z: z[rb] if z.ndim else z, ev_b)
    ev_b = eqx.tree_at(lambda e: e.step, ev_b, jnp.maximum(nb - 1 - ev_b.step, 0))
    ev_f = eqx.tree_at(lambda e: e.step, ev_f, ev_f.step + nb)
    order = jnp.argsort(jnp.concatenate([jnp.arange(E) >= ev_b.count, jnp.arange(E) >= ev_f.count]),
                        stable=True)
    events = jax.tree.map(lambda x, y: jnp.concatenate([x, y])[order] if x.ndim else x + y,
                          ev_b, ev_f)
    count = nb + fwd.count
    valid = j < count
    return Branch(
        param=jnp.where(valid, pick(fwd.param, bwd.param), jnp.nan),
        x=jnp.where(valid[:, None], pick(fwd.x, bwd.x), jnp.nan),
        eigvals=jnp.where(valid[:, None], pick(fwd.eigvals, bwd.eigvals), jnp.nan + 0j),
        n_unstable=jnp.where(valid, pick(fwd.n_unstable, bwd.n_unstable), -1),
        type=jnp.where(valid, pick(fwd.type, bwd.type), 8),
        record=jnp.where(valid[:, None], pick(fwd.record, bwd.record), jnp.nan),
        count=count, status=fwd.status, status_backward=bwd.status, events=events,
        stats={k: fwd.stats[k] + bwd.stats[k] for k in fwd.stats},
        states=fwd.states, param_name=fwd.param_name, level_exprs=fwd.level_exprs,
    )


def continuation(
    problem: ContinuationProblem | Model | str,
    start,
    stop,
    *,
    params: dict | None = None,
    x0=None,
    settings: Settings | None = None,
    direction: int | str = 1,
    param: str | None = None,
    levels=None,
    through_singular: bool = False,
    bounds=None,
    throw: bool = False,
) -> Branch:
    """Continue a branch of equilibria in one parameter, from ``start`` towards ``stop``.

    Arguments:
        problem: a :class:`ContinuationProblem`, or a model (object or name) together with
            ``param`` (and optionally ``levels`` and ``through_singular``).
        start: the parameter value at the start point; or a ``branch_point`` event of a
            branch of the same problem (a dict from :meth:`Branch.event_list`): the branch
            then starts on the other branch through that point (branch switching: its
            tangent from the algebraic branching equation, a first point at distance
            ``settings.ds`` along it). ``direction=1`` takes the half that heads for
            ``stop`` (where the new branch is perpendicular to the parameter axis, as at a
            pitchfork, the half where its largest state component grows), ``-1`` the other
            half, ``"both"`` the whole branch through the point; ``bounds`` default to
            the interval centred on the branch point that reaches ``stop``.
        stop: the branch ends where the parameter leaves ``[min(start, stop),
            max(start, stop)]``; the end point is refined onto that value exactly.
        params: values of the other parameters (name -> value); defaults from the model.
            Concrete values are checked (clear error naming the parameter); under
            ``jax.vmap`` they may be traced.
        x0: a guess of the start state (sequence or name -> value); default: the model's
            closed-form equilibrium, else its default guess. It is corrected by Newton.
        settings: :class:`Settings` (tolerances and step bounds are traced values).
        direction: ``+1`` towards ``stop``, ``-1`` away from it, ``"both"`` for the two
            halves stitched into one branch (backward half first, reversed).
        bounds: ``(lo, hi)``: the branch ends where the parameter leaves this interval
            instead of ``[min(start, stop), max(start, stop)]`` (``stop`` then only sets
            the initial direction); a curve that turns back may use the whole interval.
        throw: raise :class:`jaxpursuit.StatusError` (under ``jit``: an equinox runtime
            error) where a direction ended in one of :data:`FAILURES` (``max_steps``,
            ``step_collapse``, ``nonfinite``, ``start_failed``), instead of returning the
            branch with that status.

    Returns:
        a :class:`Branch` with fixed-size buffers, ``count`` valid points, a status, the
        refined events and stats. Vmappable over ``start``, ``stop``, ``x0`` and the
        entries of ``params``.
    """
    problem, settings, both = _setup(problem, param, levels, through_singular, settings,
                                     direction)
    if isinstance(start, dict):
        return _checked(_switched(problem, settings, start, stop, params, x0, direction,
                                  bounds), throw)
    given = _check_args(problem, start, stop, params, bounds)
    # the lane's set-up (start state, bounds) is compiled with the branch, as in
    # continuation_batch: no op-by-op work per call
    f64 = lambda z: jnp.asarray(z, jnp.float64)  # noqa: E731
    x0 = None if x0 is None else problem.model.state_vector(x0)
    bounds = None if bounds is None else tuple(f64(b) for b in bounds)
    return _checked(_run(problem, settings, f64(start), f64(stop),
                         {k: f64(v) for k, v in given.items()}, x0, direction, bounds, both),
                    throw)


def _checked(b: Branch, throw: bool, what: str = "the branch") -> Branch:
    """``b``, or :class:`StatusError` where ``throw`` and a direction of it failed."""
    if not throw:
        return b
    b = _status.check(BranchStatus, b.status, FAILURES, what, True, token=b)
    return _status.check(BranchStatus, b.status_backward, FAILURES, what + " (backward half)",
                         True, token=b)


def _switched(problem, settings, event, stop, params, x0, direction, bounds):
    """:func:`continuation` from a branch point onto the other branch through it."""
    if x0 is not None:
        raise ModelError("give either a branch-point event as start or x0, not both")
    if np.ndim(stop) != 0 or not math.isfinite(float(stop)):
        raise ModelError(f"stop = {stop!r} must be a finite number when starting from an event")
    stop = float(stop)
    lam = float(event.get("param", math.nan))
    if not math.isfinite(lam):
        raise ModelError("the event has no finite 'param': take it from Branch.event_list()")
    if abs(float(stop) - lam) <= 2 * float(settings.ds):
        raise ModelError(f"stop = {stop} is within 2 ds of the branch point's {problem.param} "
                         f"= {lam:g}: give the value the new branch should reach")
    given = _check_args(problem, lam, stop, params, None)
    p = problem.model.parameters(given)
    value, x, eng, _ = switch_point(problem, p, settings, event, stop, direction)
    if bounds is None:  # both sides of the branch point, as far as stop is from it
        d = abs(float(stop) - lam)
        bounds = (lam - d, lam + d)
    lo, hi = (float(b) for b in bounds)
    if not lo <= value <= hi:
        raise ModelError(f"bounds ({lo:g}, {hi:g}) must contain the branch point's "
                         f"neighbourhood ({problem.param} = {value:g})")
    f64 = lambda z: jnp.asarray(z, jnp.float64)  # noqa: E731
    return _run(problem, settings, f64(value), f64(stop), {k: f64(v) for k, v in given.items()},
                f64(x), eng, (f64(lo), f64(hi)), eng == "both")


def continuation_batch(
    problem: ContinuationProblem | Model | str,
    start,
    stop,
    *,
    params: dict | None = None,
    x0=None,
    settings: Settings | None = None,
    direction: int | str = 1,
    param: str | None = None,
    levels=None,
    through_singular: bool = False,
    bounds=None,
    throw: bool = False,
) -> Branch:
    """A batch of branches: :func:`continuation` over a leading lane axis.

    The same branches as ``jax.vmap`` of :func:`continuation` (the same lock-step batch),
    traced once instead of twice (a ``vmap`` of a jitted function traces it for one lane
    first): what sweeps use, where compile time counts.

    Arguments:
        problem, direction, param, levels, through_singular: as for
            :func:`continuation` (the same for every lane).
        settings: :class:`Settings`, shared, or with array fields of shape ``(B,)``
            (per-lane tolerances and steps; the static fields are shared).
        start, stop: the parameter range of each lane: arrays of shape ``(B,)`` or scalars.
        params: name -> value, each of shape ``(B,)`` or a scalar (shared).
        x0: start guesses, an array of shape ``(B, model.n)`` or ``(model.n,)`` (default:
            the model's closed form or guess per lane).
        bounds: ``(lo, hi)``, each of shape ``(B,)`` or a scalar.
        throw: raise :class:`jaxpursuit.StatusError`, naming the first failing lane, where
            any lane ended in one of :data:`FAILURES`; by default every lane keeps its
            status and the others finish.

    Returns:
        a :class:`Branch` whose arrays have the leading lane axis ``B``.
    """
    problem, settings, both = _setup(problem, param, levels, through_singular, settings,
                                     direction)
    given = _check_args(problem, start, stop, params, bounds)
    lanes = {"start": start, "stop": stop, **{f"p:{k}": v for k, v in given.items()}}
    if bounds is not None:
        lanes.update(lo=bounds[0], hi=bounds[1])
    if x0 is not None:
        lanes["x0"] = x0
    lanes = {k: jnp.asarray(v, jnp.float64) for k, v in lanes.items()}
    shapes = {k: v.shape[:1] for k, v in lanes.items() if v.ndim > (1 if k == "x0" else 0)}
    sizes = {sh[0] for sh in shapes.values()}
    if len(sizes) != 1:
        raise ModelError("continuation_batch needs at least one array argument, and all "
                         f"array arguments with the same leading lane axis; got {shapes}")
    (B,) = sizes
    for z in jax.tree.leaves(settings):
        if jnp.ndim(z) not in (0, 1) or (jnp.ndim(z) == 1 and jnp.shape(z)[0] != B):
            raise ModelError(f"settings fields must be scalars or have the lane axis ({B},); "
                             f"got shape {jnp.shape(z)}")
    axes = tuple(sorted((k, 0 if k in shapes else None) for k in lanes))
    return _checked(_run_lanes(problem, settings, lanes, axes, direction, both), throw,
                    "a branch of the batch")


@filter_jit
def _run_lanes(problem, settings, lanes, axes, direction, both):
    axes = dict(axes)
    B = next(lanes[k].shape[0] for k, a in axes.items() if a == 0)

    def lane(a):
        q = {k[2:]: v for k, v in a.items() if k.startswith("p:")}
        b = (a["lo"], a["hi"]) if "lo" in a else None
        return _lane_args(problem, a["start"], a["stop"], q, a.get("x0"), direction, b)

    x0, p, start, stop, dir_sign, lo, hi = jax.vmap(lane, in_axes=(axes,))(lanes)
    st = jax.tree.map(lambda z: jnp.broadcast_to(jnp.asarray(z), (B,)), settings)
    return _lanes(problem, both)(st, x0, p, start, stop, dir_sign, lo, hi)


def _setup(problem, param, levels, through_singular, settings, direction):
    if not isinstance(problem, ContinuationProblem):
        if param is None:
            raise ModelError("give param= (the continuation parameter) with a model")
        problem = ContinuationProblem(problem, param, levels, through_singular)
    settings = Settings() if settings is None else settings
    settings.check()
    if direction not in (1, -1, "both"):
        raise ValueError(f"direction must be 1, -1 or 'both', got {direction!r}")
    return problem, settings, direction == "both"


def _check_args(problem, start, stop, params, bounds):
    """The checks of concrete arguments (scalars or arrays); returns the given params."""
    model = problem.model
    given = dict(params or {})
    if problem.param in given:
        raise ModelError(
            f"parameter {problem.param!r} is the continuation parameter: give it as start/stop,"
            " not in params"
        )
    for name, v in (("start", start), ("stop", stop)):
        if _concrete(v) and not np.all(np.isfinite(np.asarray(v, dtype=float))):
            raise ModelError(f"{name} = {v} must be a finite value of {problem.param!r}")
    if _concrete(start):
        model.check_value(problem.param, start)
    if bounds is not None:
        lo, hi = bounds
        if _concrete(lo) and _concrete(hi) and _concrete(start) and not np.all(
                (np.asarray(lo) <= np.asarray(start)) & (np.asarray(start) <= np.asarray(hi))):
            raise ModelError(f"bounds ({np.min(lo):g}, {np.max(hi):g}) must contain start = "
                             f"{np.min(start):g}" + ("" if np.ndim(start) == 0 else " ..."))
    model.parameters(given)  # names and ranges of concrete values
    return given


def _lane_args(problem, start, stop, given, x0, direction, bounds):
    """One lane's arguments of the branch computation (may be traced)."""
    model = problem.model
    p = model.parameters(given)
    start = jnp.asarray(start, jnp.float64)
    stop = jnp.asarray(stop, jnp.float64)
    if x0 is None:
        x0 = start_state(model, p, problem.param, start)
    else:
        x0 = model.state_vector(x0)
    dir_sign = jnp.float64(1.0 if direction == "both" else float(direction))
    if bounds is None:
        lo, hi = jnp.minimum(start, stop), jnp.maximum(start, stop)
    else:
        lo, hi = (jnp.asarray(b, jnp.float64) for b in bounds)
    return x0, p, start, stop, dir_sign, lo, hi


_ = (math, NOT_RUN)
