"""Ensembles: ``jax.vmap`` over ``diffrax.diffeqsolve`` for a batch of initial conditions and
parameter values, with events, parameter schedules and per-lane status and statistics."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jaxtyping import Array

from ..models import Model, ModelError, get_model
from ._events import (
    CAPTURED,
    EVENT,
    FAILED,
    FINISHED,
    LEFT_DOMAIN,
    MAX_STEPS,
    STATUS,
    EventSpec,
    bounds_spec,
    condition,
    make_spec,
)
from ._schedule import Schedule, apply_schedules, has_knots, schedule_knots

__all__ = ["Ensemble", "ensemble", "SOLVERS", "get_solver"]

#: Solvers by name (explicit Runge-Kutta with dense output; all adaptive).
SOLVERS = {
    "tsit5": diffrax.Tsit5,
    "dopri5": diffrax.Dopri5,
    "dopri8": diffrax.Dopri8,
    "bosh3": diffrax.Bosh3,
}


def get_solver(solver) -> diffrax.AbstractSolver:
    """A diffrax solver from a name (``"tsit5"``, ``"dopri8"``, ...) or a solver object.

    Arguments:
        solver: a key of :data:`SOLVERS` (case-insensitive), a ``diffrax.AbstractSolver``
            instance (returned as it is), or ``None`` (``Tsit5``).

    Returns:
        a ``diffrax.AbstractSolver``. Raises :class:`~jaxpursuit.models.ModelError` for an
        unknown name.
    """
    if solver is None:
        return diffrax.Tsit5()
    if isinstance(solver, str):
        try:
            return SOLVERS[solver.lower()]()
        except KeyError:
            raise ModelError(
                f"unknown solver {solver!r}; available: {', '.join(SOLVERS)}"
            ) from None
    if not isinstance(solver, diffrax.AbstractSolver):
        raise ModelError(f"solver must be a name ({', '.join(SOLVERS)}) or a diffrax solver "
                         f"instance such as diffrax.Tsit5(), got {solver!r}")
    return solver


class Ensemble(eqx.Module):
    """The result of :func:`ensemble`: one lane per initial condition / parameter set.

    Attributes:
        ts: the save times, shape ``(S,)`` (``S = 0`` when only final states were asked).
        ys: the states at ``ts``, shape ``(N, S, n)``; NaN after the lane stopped.
        t_final: the time at which each lane stopped (``t1``, or its event time), ``(N,)``.
        x_final: the state there, ``(N, n)``.
        status: per-lane status code, ``(N,)``; names in :data:`STATUS`
            (``finished, captured, left domain, event, max steps, failed``).
        event_t, event_x: time and state of the terminating event; NaN where none.
        event_index: which user :class:`Condition` stopped the lane (``-1``: none).
        num_steps, num_accepted, num_rejected: per-lane solver step counts.
        x0: the initial states, ``(N, n)``.
        params: the parameter dictionary; batched entries have shape ``(N,)``.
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

    def state(self, name: str) -> Array:
        """The saved values of one state by name, shape ``(N, S)``."""
        if name not in self.states:
            raise ModelError(f"unknown state {name!r}; the states are: {', '.join(self.states)}")
        return self.ys[..., self.states.index(name)]

    def lane_efficiency(self) -> float:
        """Mean over max of the per-lane step counts: the share of the batch's work that was
        useful (1 = every lane needed as many steps as the slowest)."""
        steps = np.asarray(self.num_steps, dtype=float)
        return float(steps.mean() / max(steps.max(), 1.0))


def _p_at(args, t):
    p, sched, _ = args
    return apply_schedules(p, sched, t)


class _Config(eqx.Module):
    """Everything static about one compiled ensemble solve."""

    model: Model = eqx.field(static=True)
    solver: diffrax.AbstractSolver
    events: EventSpec
    jump_names: tuple = eqx.field(static=True)
    max_steps: int = eqx.field(static=True)
    save: bool = eqx.field(static=True)


def _lane(cfg: _Config, x0, p, sched, consts, t0, t1, save_ts, rtol, atol, root_tol):
    model = cfg.model

    args = (p, sched, consts)
    start = cfg.events.start_status(model, x0, _p_at(args, t0), consts)
    inside = start < 0

    def vf(t, y, args):
        # a lane that starts outside (captured or out of the domain) is frozen: a zero field
        # lets the controller cross [t0, t1] in a few growing steps
        return jnp.where(inside, model.f(y, _p_at(args, t)), 0.0)

    controller = diffrax.PIDController(rtol=rtol, atol=atol)
    jumps = schedule_knots(sched, cfg.jump_names)
    if jumps is not None:
        controller = diffrax.ClipStepSizeController(controller, jump_ts=jumps)

    fns, dirs = cfg.events.functions(model, _p_at)
    event = None
    if fns:
        event = diffrax.Event(fns, optx.Newton(rtol=root_tol, atol=root_tol), dirs)
    subs = [diffrax.SubSaveAt(t1=True)]
    if cfg.save:
        subs.append(diffrax.SubSaveAt(ts=save_ts))
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(vf),
        cfg.solver,
        t0,
        t1,
        None,
        x0,
        args=args,
        saveat=diffrax.SaveAt(subs=tuple(subs)),
        stepsize_controller=controller,
        event=event,
        max_steps=cfg.max_steps,
        throw=False,
    )
    t_end = jnp.where(inside, sol.ts[0][-1], t0)
    x_end = jnp.where(inside, sol.ys[0][-1], x0)
    res = sol.result
    codes = cfg.events.codes()
    if codes:
        mask = jnp.stack(sol.event_mask)
        which = jnp.argmax(mask)
        ev_code = jnp.asarray([c for c, _ in codes], jnp.int32)[which]
        ev_user = jnp.asarray([u for _, u in codes], jnp.int32)[which]
    else:
        ev_code, ev_user = jnp.int32(FAILED), jnp.int32(-1)
    occurred = res == diffrax.RESULTS.event_occurred
    max_steps = res == diffrax.RESULTS.max_steps_reached
    status = jnp.where(
        res == diffrax.RESULTS.successful,
        FINISHED,
        jnp.where(occurred, ev_code, jnp.where(max_steps, MAX_STEPS, FAILED)),
    )
    status = jnp.where(jnp.all(jnp.isfinite(x_end)), status, FAILED)
    status = jnp.where(inside, status, start).astype(jnp.int32)
    has_event = (status == CAPTURED) | (status == LEFT_DOMAIN) | (status == EVENT)
    nan_x = jnp.full_like(x_end, jnp.nan)
    out = dict(
        t_final=t_end,
        x_final=x_end,
        status=status,
        event_t=jnp.where(has_event, t_end, jnp.nan),
        event_x=jnp.where(has_event, x_end, nan_x),
        event_index=jnp.where(inside & (status == EVENT), ev_user, -1).astype(jnp.int32),
        num_steps=sol.stats["num_steps"].astype(jnp.int32),
        num_accepted=sol.stats["num_accepted_steps"].astype(jnp.int32),
        num_rejected=sol.stats["num_rejected_steps"].astype(jnp.int32),
    )
    if cfg.save:
        ys = jnp.where(jnp.isfinite(sol.ys[1]), sol.ys[1], jnp.nan)
        # a frozen lane (started outside) has its start state at t0 and NaN after it
        frozen = jnp.where((save_ts == t0)[:, None], x0[None, :], jnp.nan)
        out["ys"] = jnp.where(inside, ys, frozen)
    return out


@eqx.filter_jit
def _solve(cfg, axes, x0, p, sched, consts, t0, t1, save_ts, rtol, atol, root_tol):
    def lane(x0, p, sched):
        return _lane(cfg, x0, p, sched, consts, t0, t1, save_ts, rtol, atol, root_tol)

    return jax.vmap(lane, in_axes=axes)(x0, p, sched)


# ---- input handling ------------------------------------------------------------------------
def _initial_states(model: Model, x0) -> np.ndarray:
    if isinstance(x0, Mapping):
        x = np.asarray(model.state_vector(x0))  # names checked, values broadcast
    else:
        x = np.asarray(x0, dtype=float)
    if x.ndim == 1:
        x = x[None, :]
    if x.ndim != 2 or x.shape[1] != model.n:
        raise ModelError(
            f"initial states of model {model.name!r} must have shape (N, {model.n}) for the "
            f"states {model.states}, got {x.shape}"
        )
    if x.shape[0] == 0:
        raise ModelError("empty ensemble: no initial states given; give x0 with at least one "
                         "row (shape (N, n), N >= 1)")
    if not np.all(np.isfinite(x)):
        raise ModelError("initial states must be finite: x0 has NaN or infinite entries")
    return x


def _batch_size(x: np.ndarray, p: dict, schedules: Mapping) -> int:
    sizes = {"initial states": x.shape[0]} if x.shape[0] != 1 else {}
    for k, v in p.items():
        if v.ndim > 1:
            raise ModelError(f"parameter {k!r}: give a scalar or a 1-D batch, got shape {v.shape}")
        if v.ndim == 1:
            if v.shape[0] == 0:
                raise ModelError(f"parameter {k!r}: empty batch; give a scalar or at least one "
                                 "value")
            sizes[f"parameter {k!r}"] = v.shape[0]
    for k, s in schedules.items():
        if s.batched:
            sizes[f"schedule of {k!r}"] = s.ts.shape[0]
    distinct = set(sizes.values())
    if len(distinct) > 1:
        raise ModelError(
            "batch sizes differ: " + ", ".join(f"{k} has {v}" for k, v in sizes.items())
            + "; give every batched input the same length N (or a scalar, shared by all lanes)"
        )
    return distinct.pop() if distinct else 1


def _pad(a, n: int, axis_batched: bool):
    if not axis_batched or a.shape[0] == n:
        return a
    reps = n - a.shape[0]
    return jnp.concatenate([a, jnp.repeat(a[-1:], reps, axis=0)], axis=0)


def ensemble(
    model: Model | str,
    x0,
    *,
    t1: float,
    t0: float = 0.0,
    params: Mapping | None = None,
    schedules: Mapping[str, Schedule] | None = None,
    save_ts: Sequence[float] | None = None,
    r_capture: float | None = None,
    bounds: Mapping | None = None,
    conditions: Sequence = (),
    rtol: float = 1e-8,
    atol: float = 1e-10,
    solver=None,
    max_steps: int = 16384,
    chunk_size: int | None = None,
    workers: int = 1,
    root_tol: float = 1e-12,
) -> Ensemble:
    """Integrate a model from a batch of initial conditions (and parameter values) at once.

    One compiled ``jax.vmap`` over ``diffrax.diffeqsolve`` (adaptive step, float64). Each
    lane stops at ``t1`` or at its first event; every event is a continuous condition whose
    crossing is refined by a Newton root find on the dense interpolant.

    Arguments:
        model: a :class:`~jaxpursuit.models.Model` or the name of a registered one.
        x0: initial states: an array ``(N, n)`` or ``(n,)``, or a mapping state name ->
            scalar or ``(N,)`` array; see :func:`grid_states` and :func:`random_states`.
        t1: the end time (in the model's time: ``psi`` or seconds); ``t1 < t0`` integrates
            backwards.
        t0: the start time.
        params: parameter values (name -> scalar, or ``(N,)`` array for a batch); defaults
            from the model; unknown names and values out of range raise ``ModelError``.
        schedules: name -> :class:`Schedule`: those parameters follow a function of time
            (e.g. a throttle step); its knots are passed to the step-size controller as
            ``jump_ts``, so no step straddles a jump.
        save_ts: times at which to save the states (shared by all lanes); default: only
            the final state.
        r_capture: stop a lane with status ``captured`` where the model's domain function
            (``r`` or ``R``) falls to ``r_capture`` (``>= 0``). Without it, leaving the
            domain (``domain <= 0``) stops the lane with status ``left domain``.
        bounds: ``{state: (lo, hi)}``; leaving the box stops the lane (``left domain``).
        conditions: user events: :class:`Condition` objects, ``"EXPR=VALUE"`` texts or
            callables ``fn(t, x, p)``; the first crossing stops the lane (``event``, with
            ``event_index`` telling which).
        rtol, atol: the step-size controller's tolerances (traced: no recompilation).
        solver: a diffrax solver or its name (default Tsit5; ``"dopri8"`` for tight
            tolerances).
        max_steps: the most steps per lane (status ``max steps`` beyond).
        chunk_size: solve at most this many lanes per call (the last chunk is padded so one
            compiled kernel serves all chunks); default: all at once, or ``N / workers``.
        workers: solve this many chunks at once in threads (one core each; the default 1
            keeps to one core).
        root_tol: tolerance of the event-time root find.

    Returns:
        an :class:`Ensemble` with save-time states, final states, per-lane status, event
        time and state, and step counts.
    """
    model = get_model(model)
    if r_capture is not None:
        rc = float(r_capture)
        if not (np.isfinite(rc) and rc >= 0):
            raise ModelError(f"r_capture (the capture radius) must be finite and >= 0, got {rc}")
    for name, v in (("rtol", rtol), ("atol", atol), ("root_tol", root_tol)):
        if not (np.isfinite(v) and v > 0):
            raise ModelError(f"{name} must be a positive number, got {v}")
    for name, v in (("t0", t0), ("t1", t1)):
        if not np.isfinite(float(v)):
            raise ModelError(f"{name} must be finite, got {v}")
    if int(max_steps) < 1:
        raise ModelError(f"max_steps must be >= 1, got {max_steps}")
    schedules = dict(schedules or {})
    for k, s in schedules.items():
        model.check_name(k)
        if not isinstance(s, Schedule):
            raise ModelError(f"schedule for {k!r} must be a Schedule (see step(), ramp())")
        if not (s.ts.shape == s.left.shape == s.right.shape and s.ts.ndim in (1, 2)
                and s.ts.shape[-1] >= 1):
            raise ModelError(
                f"schedule for {k!r}: ts, left and right need one shape (K,) or (N, K), got "
                f"{s.ts.shape}, {s.left.shape}, {s.right.shape}"
            )
        model.check_value(k, np.concatenate([np.ravel(s.left), np.ravel(s.right)]))
        if params and k in params:
            raise ModelError(f"parameter {k!r} is both set and scheduled; give one of them")
    p = model.parameters(params)
    x = _initial_states(model, x0)
    N = _batch_size(x, p, schedules)
    conds = tuple(condition(model, c) for c in conditions)
    idx, lo, hi = bounds_spec(model, bounds)
    spec = make_spec(model, r_capture, idx, conds)
    save = save_ts is not None
    ts = jnp.asarray(save_ts if save else [t0], jnp.float64)
    if save:
        tsn = np.asarray(ts)
        if tsn.ndim != 1 or tsn.size == 0 or not np.all(np.isfinite(tsn)):
            raise ModelError("save_ts must be a non-empty 1-D sequence of finite times")
        lo_t, hi_t = min(t0, t1), max(t0, t1)
        if tsn.min() < lo_t or tsn.max() > hi_t:
            raise ModelError(f"save_ts must lie in [{lo_t:g}, {hi_t:g}] (between t0 and t1)")
        step_sign = np.sign(t1 - t0) or 1.0
        if np.any(np.diff(tsn) * step_sign < 0):
            raise ModelError("save_ts must be ordered in the direction of integration "
                             "(increasing when t1 > t0, decreasing when t1 < t0)")
    cfg = _Config(
        model=model,
        solver=get_solver(solver),
        events=spec,
        jump_names=tuple(k for k, s in schedules.items() if has_knots(s)),
        max_steps=int(max_steps),
        save=save,
    )
    consts = {"r_c": jnp.float64(0.0 if r_capture is None else r_capture), "lo": lo, "hi": hi}
    x = jnp.asarray(x)
    p_axes = {k: 0 if v.ndim == 1 else None for k, v in p.items()}
    s_axes = {k: 0 if s.batched else None for k, s in schedules.items()}
    # initial states are batched unless one state is shared by a batch of parameters
    xb = x.shape[0] > 1 or not (any(v == 0 for v in p_axes.values()) or any(s_axes.values()))
    x_in = x if xb else x[0]
    axes = (0 if xb else None, p_axes, s_axes)
    scal = [jnp.float64(v) for v in (t0, t1, rtol, atol, root_tol)]
    t0_, t1_, rtol_, atol_, rt_ = scal

    if workers is None or int(workers) < 1:
        raise ModelError(f"workers must be >= 1, got {workers}")
    workers = int(workers)
    if chunk_size is None and workers > 1:
        chunk_size = -(-N // workers)
    chunk = N if not chunk_size else max(1, min(int(chunk_size), N))

    def solve_chunk(start):
        stop = min(start + chunk, N)

        def take(a, batched):
            return _pad(a[start:stop], chunk, True) if batched else a

        xc = take(x_in, xb)
        pc = {k: take(v, p_axes[k] == 0) for k, v in p.items()}
        sc = {k: jax.tree.map(lambda a, b=s_axes[k] == 0: take(a, b), s)
              for k, s in schedules.items()}
        out = _solve(cfg, axes, xc, pc, sc, consts, t0_, t1_, ts, rtol_, atol_, rt_)
        out = jax.block_until_ready(out)
        return jax.tree.map(lambda a: a[: stop - start], out)

    starts = range(0, N, chunk)
    if workers > 1 and len(starts) > 1:
        # XLA runs one vmapped solve on one core; chunks in threads use the others (the
        # compiled call releases the GIL)
        with ThreadPoolExecutor(min(workers, len(starts))) as pool:
            parts = list(pool.map(solve_chunk, starts))
    else:
        parts = [solve_chunk(s) for s in starts]
    out = parts[0] if len(parts) == 1 else jax.tree.map(lambda *a: jnp.concatenate(a), *parts)
    x_full = jnp.broadcast_to(x, (N, model.n)) if x.shape[0] == 1 else x
    return Ensemble(
        ts=ts if save else jnp.zeros((0,)),
        ys=out["ys"] if save else jnp.zeros((N, 0, model.n)),
        t_final=out["t_final"],
        x_final=out["x_final"],
        status=out["status"],
        event_t=out["event_t"],
        event_x=out["event_x"],
        event_index=out["event_index"],
        num_steps=out["num_steps"],
        num_accepted=out["num_accepted"],
        num_rejected=out["num_rejected"],
        x0=x_full,
        params=p,
        states=model.states,
        time=model.time,
        model_name=model.name,
        condition_names=tuple(c.name for c in conds),
    )
