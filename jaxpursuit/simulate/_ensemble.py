"""Ensembles: a batch of initial conditions and parameter values integrated by one compiled
lane-refilling loop of a diffrax Runge-Kutta solver (explicit, or Kvaerno for stiff
problems), with events, parameter schedules and per-lane status and statistics."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import _status
from .._compile import filter_jit
from ..batch import default_workers, run_chunked
from ..models import Model, ModelError, get_model
from ._events import (
    CAPTURED,
    EVENT,
    FAILED,
    FAILURES,
    LEFT_DOMAIN,
    EventSpec,
    TrajectoryStatus,
    bounds_spec,
    condition,
    make_spec,
)
from ._integrate import Stepper, solve_queue, stepper
from ._result import Ensemble
from ._schedule import Schedule, apply_schedules, has_knots, schedule_knots

__all__ = ["Ensemble", "ensemble", "SOLVERS", "get_solver", "default_workers", "default_lanes"]

#: Solvers by name (Runge-Kutta with an embedded error estimate and dense output; all
#: adaptive): explicit ones, and the Kvaerno ESDIRK solvers for stiff problems.
SOLVERS = {
    "tsit5": diffrax.Tsit5,
    "dopri5": diffrax.Dopri5,
    "dopri8": diffrax.Dopri8,
    "bosh3": diffrax.Bosh3,
    "kvaerno3": diffrax.Kvaerno3,
    "kvaerno4": diffrax.Kvaerno4,
    "kvaerno5": diffrax.Kvaerno5,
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


def default_lanes(chunk: int) -> int:
    """Lanes side by side for a chunk of ``chunk`` trajectories: enough to amortise each loop
    iteration, few enough that every lane runs several trajectories (so the tail, where the
    queue is empty and lanes idle, stays short). On a CPU 96-128 lanes were fastest for the
    paper's models (N = 10^4, 2 cores: 48 lanes 15-20 % slower, 625 lanes 10-25 % slower);
    an accelerator wants thousands."""
    cap = 128 if jax.default_backend() == "cpu" else 16384
    return int(max(1, min(chunk, cap, max(32, chunk // 4))))


def _p_at(args, t):
    p, sched, _ = args
    return apply_schedules(p, sched, t)


class _Config(eqx.Module):
    """Everything static about one compiled ensemble solve."""

    model: Model = eqx.field(static=True)
    stepper: Stepper
    events: EventSpec
    jump_names: tuple = eqx.field(static=True)
    max_steps: int = eqx.field(static=True)
    save: bool = eqx.field(static=True)
    sign: float = eqx.field(static=True)
    lanes: int = eqx.field(static=True)


@filter_jit
def _solve(cfg, q, q_batched, x0, consts, n_valid, t0, t1, save_ts, rtol, atol, root_tol):
    """One chunk: ``x0`` ``(C, n)``, ``q = (params, schedules)`` with the batched leaves of
    leading size ``C``; the first ``n_valid`` lanes are real (the rest is padding)."""
    model, sign = cfg.model, cfg.sign
    q_axes = jax.tree.map(lambda b: 0 if b else None, q_batched)

    def field(tau, y, q):
        return sign * model.f(y, apply_schedules(q[0], q[1], sign * tau))

    fns, dirs = cfg.events.functions(model, _p_at)
    conds = tuple(
        (lambda tau, y, q, fn=fn: fn(sign * tau, y, (q[0], q[1], consts))) for fn in fns)
    knots = None
    if cfg.jump_names:
        def knots(q):
            k = schedule_knots(q[1], cfg.jump_names)
            return jnp.where(jnp.isfinite(k), sign * k, jnp.inf)

    start = jax.vmap(
        lambda x, q: cfg.events.start_status(model, x, apply_schedules(q[0], q[1], t0), consts),
        in_axes=(0, q_axes))(x0, q)
    inside = start < 0
    out = solve_queue(
        cfg.stepper, field=field, conds=conds, dirs=dirs,
        codes=tuple(c for c, _ in cfg.events.codes()), x0=x0, p=q, p_batched=q_batched,
        n_valid=n_valid, inside=inside, tau0=sign * t0, tau1=sign * t1, knots=knots,
        save_taus=sign * save_ts, rtol=rtol, atol=atol, root_tol=root_tol,
        max_steps=cfg.max_steps, lanes=cfg.lanes, save=cfg.save)

    t_end = jnp.where(inside, sign * out["t"], t0)
    x_end = jnp.where(inside[:, None], out["x"], x0)
    status = jnp.where(inside, out["status"], start)
    status = jnp.where(jnp.all(jnp.isfinite(x_end), axis=1), status, FAILED).astype(jnp.int32)
    has_event = (status == CAPTURED) | (status == LEFT_DOMAIN) | (status == EVENT)
    user = jnp.asarray([u for _, u in cfg.events.codes()] or [-1], jnp.int32)
    which = out["event"]
    res = dict(
        t_final=t_end,
        x_final=x_end,
        status=status,
        event_t=jnp.where(has_event, t_end, jnp.nan),
        event_x=jnp.where(has_event[:, None], x_end, jnp.nan),
        event_index=jnp.where(inside & (status == EVENT), user[jnp.maximum(which, 0)],
                              -1).astype(jnp.int32),
        num_steps=jnp.where(inside, out["steps"], 0),
        num_accepted=jnp.where(inside, out["acc"], 0),
        num_rejected=jnp.where(inside, out["rej"], 0),
        work=out["iterations"] * cfg.lanes,
    )
    if cfg.save:
        res["ys"] = out["ys"].reshape(x0.shape[0], save_ts.shape[0], x0.shape[1])
    return res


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


def _check_settings(r_capture, rtol, atol, root_tol, t0, t1, max_steps) -> None:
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


def _check_schedules(model: Model, schedules, params) -> dict:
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
    return schedules


def _save_times(save_ts, t0, t1):
    """The save times as an array (``[t0]`` where only final states are asked), checked:
    finite, inside ``[t0, t1]``, ordered in the direction of integration."""
    if save_ts is None:
        return jnp.asarray([t0], jnp.float64)
    ts = jnp.asarray(save_ts, jnp.float64)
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
    return ts


def _run_lanes(cfg, x, q, consts, ts, scalars, chunk, workers, progress) -> dict:
    """Every lane through :func:`jaxpursuit.batch.run_chunked`: the lanes are the initial
    states ``x`` and every batched leaf of ``q = (params, schedules)``; the rest is shared
    by all lanes. A lane index tells each chunk how many of its lanes are real (the padding
    repeats the last one), so padded lanes are never integrated."""
    p, schedules = q
    q_batched = ({k: v.ndim == 1 for k, v in p.items()},
                 {k: jax.tree.map(lambda _, b=s.batched: b, s) for k, s in schedules.items()})
    leaves, tree = jax.tree.flatten(q)
    flags = jax.tree.leaves(q_batched)
    lanes_in = {"x": np.asarray(x), "lane": np.arange(x.shape[0])}
    lanes_in.update({f"q{i}": np.asarray(v) for i, (v, b) in enumerate(zip(leaves, flags)) if b})

    def solve_chunk(c):
        qc = jax.tree.unflatten(tree, [c[f"q{i}"] if b else v
                                       for i, (v, b) in enumerate(zip(leaves, flags))])
        n_valid = jnp.int32(c["lane"][-1] - c["lane"][0] + 1)
        out = _solve(cfg, qc, q_batched, jnp.asarray(c["x"]), consts, n_valid, *scalars[:2],
                     ts, *scalars[2:])
        # the chunk's lane-steps, on its first lane (never padding)
        out["work"] = jnp.zeros(c["x"].shape[0], jnp.int64).at[0].set(out["work"])
        return out

    out = run_chunked(solve_chunk, lanes_in, chunk, progress=progress,
                      label=f"ensemble {cfg.model.name}", jit=False, workers=workers,
                      unit="trajectories", local=True)
    return {k: jnp.asarray(v) for k, v in out.items()}


def _sizes(N: int, workers, chunk_size, lanes) -> tuple[int, int, int]:
    """``(workers, lanes per chunk, lanes integrated side by side)`` of an ensemble of
    ``N`` trajectories, checked: the defaults split the batch into one chunk per worker."""
    if workers is None:
        workers = default_workers()
    if int(workers) < 1:
        raise ModelError(f"workers must be >= 1, got {workers}")
    workers = int(workers)
    if chunk_size is None and workers > 1:
        chunk_size = -(-N // workers)
    chunk = N if not chunk_size else max(1, min(int(chunk_size), N))
    if lanes is None:
        lanes = default_lanes(chunk)
    if int(lanes) < 1:
        raise ModelError(f"lanes must be >= 1, got {lanes}")
    return workers, chunk, min(int(lanes), chunk)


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
    workers: int | None = None,
    root_tol: float = 1e-12,
    lanes: int | None = None,
    progress: bool = False,
    throw: bool = False,
) -> Ensemble:
    """Integrate a model from a batch of initial conditions (and parameter values) at once.

    One compiled loop of a diffrax Runge-Kutta solver (adaptive step, float64) over
    the whole batch: ``lanes`` trajectories advance side by side, and a lane whose trajectory
    has ended takes the next one from the queue (see :mod:`._integrate`). Each trajectory
    stops at ``t1`` or at its first event; every event is a continuous condition whose
    crossing is located by a bracketed root find on the solver's dense interpolant.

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
            domain (``domain <= 0``) stops the lane with status ``left_domain``.
        bounds: ``{state: (lo, hi)}``; leaving the box stops the lane (``left_domain``).
        conditions: user events: :class:`Condition` objects, ``"EXPR=VALUE"`` texts or
            callables ``fn(t, x, p)``; the first crossing stops the lane (``event``, with
            ``event_index`` telling which).
        rtol, atol: the step-size controller's tolerances (traced: no recompilation).
        solver: a diffrax solver or its name (default Tsit5; ``"dopri8"`` for tight
            tolerances; ``"kvaerno5"`` for stiff problems, such as long runs near
            engagement).
        max_steps: the most steps per lane (status ``max_steps`` beyond).
        chunk_size: solve at most this many lanes per call (the last chunk is padded so one
            compiled kernel serves all chunks); default: all at once, or ``N / workers``.
        workers: solve this many chunks at once in threads (one core each); default: the
            number of CPU cores on a CPU backend, 1 on an accelerator.
        root_tol: tolerance of the event-time root find.
        lanes: how many trajectories of a chunk are integrated side by side; a lane whose
            trajectory ends takes the next one of the chunk at once (default
            :func:`default_lanes`: a few hundred on a CPU, thousands on an accelerator).
        progress: report the finished trajectories on stderr after each chunk (a bar on a
            terminal; rates measured after the first chunk, which includes compilation).
        throw: raise :class:`jaxpursuit.StatusError`, naming the first failing lane, where
            a lane ended with ``max_steps`` or ``failed`` (:data:`FAILURES`); by default
            each lane keeps its status.

    Returns:
        an :class:`Ensemble` with save-time states, final states, per-lane status, event
        time and state, and step counts.
    """
    model = get_model(model)
    _check_settings(r_capture, rtol, atol, root_tol, t0, t1, max_steps)
    schedules = _check_schedules(model, schedules, params)
    p = model.parameters(params)
    x = _initial_states(model, x0)
    N = _batch_size(x, p, schedules)
    conds = tuple(condition(model, c) for c in conditions)
    idx, lo, hi = bounds_spec(model, bounds)
    spec = make_spec(model, r_capture, idx, conds)
    save = save_ts is not None
    ts = _save_times(save_ts, t0, t1)
    workers, chunk, lanes = _sizes(N, workers, chunk_size, lanes)
    cfg = _Config(
        model=model,
        stepper=stepper(get_solver(solver)),
        events=spec,
        jump_names=tuple(k for k, s in schedules.items() if has_knots(s)),
        max_steps=int(max_steps),
        save=save,
        sign=-1.0 if t1 < t0 else 1.0,
        lanes=lanes,
    )
    consts = {"r_c": jnp.float64(0.0 if r_capture is None else r_capture), "lo": lo, "hi": hi}
    x = jnp.broadcast_to(jnp.asarray(x), (N, model.n))
    scalars = tuple(jnp.float64(v) for v in (t0, t1, rtol, atol, root_tol))
    out = _run_lanes(cfg, x, (p, schedules), consts, ts, scalars, chunk, workers,
                     bool(progress))
    work = int(np.sum(np.asarray(out.pop("work"))))
    return Ensemble(
        ts=ts if save else jnp.zeros((0,)),
        ys=out["ys"] if save else jnp.zeros((N, 0, model.n)),
        t_final=out["t_final"],
        x_final=model.wrap(out["x_final"]),
        status=_status.check(TrajectoryStatus, out["status"], FAILURES,
                             "a trajectory of the ensemble", throw),
        event_t=out["event_t"],
        event_x=model.wrap(out["event_x"]),
        event_index=out["event_index"],
        num_steps=out["num_steps"],
        num_accepted=out["num_accepted"],
        num_rejected=out["num_rejected"],
        x0=x,
        params=p,
        work=work,
        states=model.states,
        time=model.time,
        model_name=model.name,
        condition_names=tuple(c.name for c in conds),
    )
