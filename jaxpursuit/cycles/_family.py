"""A family of cycles: :func:`continue_cycles` continues the shooting model from a first
cycle (or switches onto the doubled family at a period doubling) and :func:`describe`
reads each point as an orbit: period, state range, Floquet multipliers, stability, and the
cycle bifurcations refined on the way (folds, period doublings, Neimark-Sacker points)."""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np

from .. import _status
from .._compile import jit
from ..branch import (
    STATUS,
    ContinuationProblem,
    Settings,
    continuation,
    continuation_batch,
)
from ..models import Model, ModelError, get_model
from ._end import classify_end
from ._flow import check_method, flow
from ._levels import NS_EXPR, PERIOD_EXPR, _cycle_levels
from ._result import CYCLE_FAILURES, CycleBranch, CycleStatus
from ._shooting import (
    _DETECT,
    _info,
    _unpack,
    cached_shooting_model,
    check_winding,
    floquet,
    monodromy_of_jacobian,
    section_params,
    segments_product,
)
from ._start import CycleGuess

__all__ = ["continue_cycles", "describe", "cycle_settings"]


def cycle_settings(**overrides) -> Settings:
    """The default settings of a family of cycles: :class:`jaxpursuit.Settings` with the
    chord corrector (``corrector="chord"``), since a shooting residual's Jacobian is a
    flow with a tangent per unknown and costs several of its evaluations, and
    ``easy_newton=5``: a step grows where the chord converged in five iterations, as
    Newton's does in three (about as many cycles per family as Newton's steps give).
    ``overrides`` are further fields (``ds=...``).

    Returns:
        :class:`jaxpursuit.Settings`.
    """
    return Settings(**{"corrector": "chord", "easy_newton": 5, **overrides})


#: A cycle is neutral where every nontrivial multiplier is this close to the unit circle
#: (the accuracy the multipliers are computed to): an elliptic cycle of a conservative or
#: reversible system, neither attracting nor repelling to first order.
NEUTRAL_TOL = 1e-8


def continue_cycles(model, param: str, guess: CycleGuess, stop, *, settings=None,
                    steps: int = 200, segments: int = 1, method: str = "rk8", direction=1,
                    period_doubling: bool | None = None, levels=(), bounds=None,
                    neimark_sacker: bool | None = None,
                    max_period: float | None = None, throw: bool = False) -> CycleBranch:
    """Continue the family of cycles through ``guess`` in ``param`` towards ``stop``.

    The start ``(x0, T)`` is corrected by Newton at ``guess.value``; the section is fixed
    through ``guess.x`` normal to the flow there, for the whole branch.

    Arguments:
        model: the model (object or name).
        param: the continued parameter.
        guess: a :class:`CycleGuess` (from :func:`from_hopf`, :func:`from_orbit`, or a
            point and period known otherwise); a list of them (a batch of families, one
            compiled program for all: each with its own start, section and parameters,
            which must name the same parameters; a list of :class:`CycleBranch` is
            returned, and a family that fails has its status while the others finish);
            or a cycle bifurcation to switch at (``steps``, ``segments`` and ``method``
            are then the event's family's; ``direction`` as for a branch point in
            :func:`jaxpursuit.continuation`): a branch point of cycles (an entry of
            :attr:`CycleBranch.branch_points`), and the branch is the other family
            through it; or a period doubling (an entry of
            :attr:`CycleBranch.period_doublings`), and the branch is the family of cycles
            of twice the period born there (twice the steps and segments).
        stop: the parameter value where the branch ends.
        settings: :class:`jaxpursuit.Settings` for the engine (default
            :func:`cycle_settings`, with the chord corrector).
        steps: RK steps per period (see :func:`shooting_model`).
        segments: shooting segments.
        method: the flow's integrator, ``"rk8"``, ``"rk8-compact"`` or ``"kvaerno5"``
            for stiff cycles (see :func:`shooting_model`; a period-doubling start keeps
            the event's).
        direction: as in :func:`jaxpursuit.continuation`.
        period_doubling: watch the level ``det(M + I)`` (a multiplier crossing -1);
            default: for models of three or more states (in the plane the multipliers are
            ``1`` and ``exp(int div f dt) > 0``, so none can cross -1).
        levels: further levels ``g(u, p)`` of the shooting model's state.
        neimark_sacker: watch the product of ``mu_i mu_j - 1`` over the nontrivial
            multipliers (a complex pair crossing the unit circle: a torus is born);
            default: for three or more states.
        bounds: ``(lo, hi)`` parameter interval, as in :func:`jaxpursuit.continuation`
            (for a family that turns back at a fold).
        max_period: end the family where its period reaches this value (refined), with
            the status ``period_unbounded``: the approach to a homoclinic orbit or to a
            saddle-node on the cycle, where the period grows without bound.
        throw: raise :class:`jaxpursuit.StatusError` where a family ended in one of the
            engine's failures (:data:`jaxpursuit.branch.FAILURES`) or with
            ``period_vanished`` (:data:`CYCLE_FAILURES`), instead of returning it with
            that status.

    Returns:
        a :class:`CycleBranch` (a list of them for a list of guesses).
    """
    model = get_model(model)
    check_method(method)
    if isinstance(guess, dict):
        out = [_switch(model, param, guess, stop, settings, direction, period_doubling,
                       levels, bounds, neimark_sacker, max_period)]
    else:
        out = _continue_batch(model, param, list(guess) if isinstance(guess, (list, tuple))
                              else [guess], stop, settings, steps, segments, method,
                              direction, period_doubling, levels, bounds, neimark_sacker,
                              max_period)
    codes = np.asarray([_status.code(CycleStatus, c.status) for c in out])
    what = "the family of cycles" if len(out) == 1 else "a family of the batch"
    _status.check(CycleStatus, codes if isinstance(guess, (list, tuple)) else codes[0],
                  CYCLE_FAILURES, what, throw)
    return out if isinstance(guess, (list, tuple)) else out[0]


def describe(sm: Model, b, params=None, max_period=None) -> CycleBranch:
    """Period, state range and Floquet multipliers of every cycle of a branch of ``sm``.

    Arguments:
        sm: a model from :func:`shooting_model`.
        b: a :class:`jaxpursuit.Branch` of ``sm`` (single, not batched).
        params: the parameters other than the continued one (the section's among them,
            where they are not ``sm``'s defaults).
        max_period: where the branch's level ``period = max_period`` was reached, the
            family ends there (status ``period_unbounded``).

    Returns:
        a :class:`CycleBranch`.
    """
    return _describe_lanes(sm, [b], [dict(params or {})], max_period)[0]


def _lane_points(b, max_period, n):
    """A lane's cycles (parameter values ``P``, shooting states ``U``, monodromy matrices
    ``M`` as the engine recorded them, NaN where it did not), status and events; where
    the period reached ``max_period``, the family ends at that refined point."""
    cnt = int(b.count)
    status = STATUS[int(b.status)]
    if status == "boundary":  # the shooting model's domain is the period
        status = "period_vanished"
    ev = b.event_list()
    ends = [e for e in ev if e["kind"] == "level" and e.get("expr") == PERIOD_EXPR]
    if max_period is not None and ends:
        cnt = min(cnt, int(ends[0]["step"]) + 1)
        status = "period_unbounded"
    P = np.asarray(b.param)[:cnt]
    U = np.asarray(b.x)[:cnt]
    R = np.asarray(b.record)[:cnt]
    M = R.reshape(cnt, n, n) if R.shape[-1] == n * n else np.full((cnt, n, n), np.nan)
    if status == "period_unbounded":  # the refined end, where the period is max_period
        P = np.append(P, ends[0]["param"])
        U = np.vstack([U, np.asarray(list(ends[0]["state"].values()))[None]])
        M = np.concatenate([M, np.full((1, n, n), np.nan)])
        ev = [e for e in ev if e["step"] < cnt]  # the events up to the end
    return P, U, M, status, ev


def _monodromy_record(sm: Model):
    """The :class:`ContinuationProblem` ``record`` of a shooting model: each cycle's
    monodromy matrix (``n * n`` values), from the Jacobian of the residual the engine has
    at the point, so that :func:`describe` integrates no tangents."""
    def record(u, p, J):
        return monodromy_of_jacobian(sm, J).reshape(-1)

    return record


@functools.partial(jit, static_argnums=(0, 1, 2))
def _orbits(sm, name, tangents, U, P, Q):
    """Per cycle (leading axis): period and the state minimum and maximum over the
    integration grid (``Q`` the base model's other parameters per cycle); with
    ``tangents`` (static) also the monodromy matrix, from the same integration."""
    n, m, k = _info(sm)
    base = sm.base_model

    def one(u, value, q):
        p = base.parameters({**q, name: value})
        xs, T = _unpack(u, n, m)

        def segment(y):  # its end (differentiated: the segment's Jacobian) and its orbit
            return flow(base.f, y, T / m, p, k, record=True, method=sm.shooting["method"])

        if tangents:  # the orbit and the monodromy from one integration with its tangents
            Js, trajs = jax.vmap(jax.jacfwd(segment, has_aux=True))(xs)
        else:
            trajs = jax.vmap(lambda y: segment(y)[1])(xs)
        flat = trajs.reshape(-1, n)
        M = segments_product(Js) if tangents else jnp.zeros((0,))
        return T, flat.min(0), flat.max(0), M

    return jax.vmap(one)(U, P, Q)


def _orbits_padded(sm, name, tangents, U, P, Q):
    """:func:`_orbits` of the cycles ``U, P, Q`` (host arrays), padded to a power of two,
    so that batches of other sizes share the compiled program."""
    total = len(P)
    N = max(8, 1 << (total - 1).bit_length())
    pad = N - total
    P = np.concatenate([P, np.repeat(P[-1:], pad)])
    U = np.vstack([U, np.repeat(U[-1:], pad, 0)])
    Q = {k: np.concatenate([v, np.repeat(v[-1:], pad)]) for k, v in Q.items()}
    return [np.asarray(a)[:total] for a in _orbits(sm, name, tangents, jnp.asarray(U),
                                                   jnp.asarray(P), Q)]


def _describe_lanes(sm: Model, lanes, params, max_period) -> list:
    """:func:`describe` of several branches of ``sm`` (``params``: each one's parameters
    other than the continued one), their cycles' orbits computed in one batch; the
    monodromy matrices the engine recorded are taken as they are, the others integrated
    (a branch without the record, the refined end of an unbounded period)."""
    n, _, _ = _info(sm)
    base = sm.base_model
    name = lanes[0].param_name
    xs_names, vs_names = sm.shooting["section"]
    pts = [_lane_points(b, max_period, n) for b in lanes]
    sizes = [len(P) for P, _, _, _, _ in pts]
    total = sum(sizes)
    if total:
        P = np.concatenate([P for P, _, _, _, _ in pts])
        U = np.concatenate([U for _, U, _, _, _ in pts])
        M = np.concatenate([M for _, _, M, _, _ in pts])
        keys = [k for k in base.params if k != name]
        Q = {k: np.concatenate([np.full(sz, float(q.get(k, base.params[k].default)))
                                for sz, q in zip(sizes, params)]) for k in keys}
        T, lo, hi, _ = _orbits_padded(sm, name, False, U, P, Q)
        miss = np.flatnonzero(~np.all(np.isfinite(M), axis=(1, 2)))
        if miss.size:
            M[miss] = _orbits_padded(sm, name, True, U[miss], P[miss],
                                     {k: v[miss] for k, v in Q.items()})[3]
    out, at = [], 0
    for b, q, (P_l, U_l, _, status, ev), sz in zip(lanes, params, pts, sizes):
        sl = slice(at, at + sz)
        at += sz
        if sz:
            T_l, lo_l, hi_l, M_l = T[sl], lo[sl], hi[sl], M[sl]
        else:
            T_l, lo_l, hi_l, M_l = (np.zeros(0), np.zeros((0, n)), np.zeros((0, n)),
                                    np.zeros((0, n, n)))
        base_q = {k: float(v) for k, v in q.items() if k in base.params}
        x_ref = [float(q.get(k, sm.params[k].default)) for k in xs_names]
        v_ref = [float(q.get(k, sm.params[k].default)) for k in vs_names]
        out.append(_assemble(sm, b, base_q, P_l, U_l, status, ev, T_l, lo_l, hi_l, M_l,
                             x_ref, v_ref))
    return out


def _multipliers(M):
    """Per monodromy matrix of ``M`` (``(count, n, n)``): the multipliers by decreasing
    modulus, the trivial one's distance from 1, stability and neutrality (the other
    multipliers inside the unit circle; all within :data:`NEUTRAL_TOL` of it)."""
    cnt, n = M.shape[0], M.shape[-1]
    if not cnt:
        return (np.zeros((0, n), complex), np.zeros(0), np.zeros(0, bool),
                np.zeros(0, bool))
    mu = np.linalg.eigvals(M)
    mu = np.take_along_axis(mu, np.argsort(-np.abs(mu), axis=1, kind="stable"), axis=1)
    j = np.argmin(np.abs(mu - 1.0), axis=1)
    err = np.abs(mu[np.arange(cnt), j] - 1.0)
    others = np.abs(mu)[np.arange(n)[None, :] != j[:, None]].reshape(cnt, n - 1)
    neutral = (n > 1) & np.all(np.abs(others - 1.0) < NEUTRAL_TOL, axis=1)
    stable = np.all(others < 1.0, axis=1) & ~neutral
    return mu, err, stable, neutral


def _assemble(sm, b, params, P, U, status, ev, T, lo, hi, M, x_ref, v_ref) -> CycleBranch:
    """A lane's :class:`CycleBranch` from its cycles and their orbits: the multipliers,
    stability and the cycle bifurcations among its events."""
    n, _, _ = _info(sm)
    base = sm.base_model
    name = b.param_name
    cnt = len(P)
    mult, err, stable, neutral = _multipliers(M.reshape(cnt, n, n))
    shoot = sm.shooting
    setup = {"x_ref": list(x_ref), "v_ref": list(v_ref),
             "steps": int(shoot["steps"]), "segments": int(shoot["segments"]),
             "method": shoot["method"], "params": dict(params),
             "winding": dict(shoot["winding"])}
    pds = [{**e, "cycle": setup} for e in ev
           if e["kind"] == "level" and e.get("expr") == "det(M+I)"]
    bps = [{**e, "cycle": setup} for e in ev if e["kind"] == "branch_point"]
    nss = []
    for e in ev:
        if e["kind"] != "level" or e.get("expr") != NS_EXPR:
            continue
        p_e = base.parameters({**params, name: e["param"]})
        mu = floquet(sm, np.asarray(list(e["state"].values())), p_e)
        pair = mu[(np.abs(mu.imag) > 1e-8) & (np.abs(np.abs(mu) - 1.0) < 1e-6)]
        if pair.size:  # else a neutral saddle cycle (a real pair mu, 1/mu)
            nss.append({**e, "kind": "neimark_sacker", "cycle": setup,
                        "angle": float(np.abs(np.angle(pair[0]))),
                        "multipliers": [[float(z.real), float(z.imag)] for z in mu]})
    end = None
    if status == "period_unbounded" and cnt:
        end = classify_end(base, U[-1, :n], float(T[-1]), {**params, name: float(P[-1])},
                           int(shoot["steps"]) * int(shoot["segments"]), shoot["method"])
    return CycleBranch(b, sm, P, U[:, :n], T, lo, hi, mult, err, stable,
                       [{**e, "cycle": setup} for e in ev if e["kind"] == "fold"], pds, nss,
                       status, bps, neutral,
                       end)


#: Shooting problems kept for reuse: (model, param, steps, segments, method, levels,
#: period doubling, Neimark-Sacker, max_period) -> (shooting model, problem). The section
#: is a parameter, so a later family of the same model and settings is the same problem,
#: and its compiled programs are reused in the process.
_PROBLEMS: dict = {}
_PROBLEMS_MAX = 32


def _problem(model, param, x_ref, v_ref, steps, segments, method, levels, period_doubling,
             neimark_sacker, max_period, winding=None):
    """The shooting model (its section's defaults through ``x_ref``) and the continuation
    problem of a family, the same objects for the same model and settings."""
    winding = dict(winding or {})
    key = (model, param, steps, segments, method, tuple(levels), period_doubling,
           neimark_sacker, max_period, tuple(sorted(winding.items())))
    try:
        hit = _PROBLEMS.get(key)
    except TypeError:  # levels that cannot be hashed: a problem of its own
        key, hit = None, None
    if hit is not None:
        return hit
    sm = cached_shooting_model(model, param, x_ref, v_ref, steps, segments, method, winding)
    lv = _cycle_levels(sm, levels, period_doubling, neimark_sacker, max_period)
    out = sm, ContinuationProblem(sm, param, levels=lv, detect=_DETECT,
                                  record=_monodromy_record(sm))
    if key is not None:
        if len(_PROBLEMS) >= _PROBLEMS_MAX:
            _PROBLEMS.pop(next(iter(_PROBLEMS)))
        _PROBLEMS[key] = out
    return out


def _start_state(model, guess: CycleGuess, steps, segments, method):
    """The shooting state ``(x0 ..., T)`` of a first cycle (with ``segments`` points
    along its orbit)."""
    p0 = model.parameters({**guess.params, guess.param: guess.value})
    x = jnp.asarray(guess.x, jnp.float64)
    if segments == 1:
        pts = x[None]
    else:
        _, traj = flow(model.f, x, guess.period, p0, steps, record=True, method=method)
        pts = traj[:: max(1, steps // segments)][:segments]
    return np.concatenate([np.asarray(pts).reshape(-1), [float(guess.period)]])


def _continue_batch(model, param, guesses, stop, settings, steps, segments, method,
                    direction, period_doubling, levels, bounds, neimark_sacker,
                    max_period) -> list:
    """A batch of cycle families (:func:`continue_cycles` with a list of guesses): one
    shooting model whose section is a parameter, so the lanes run in lock-step in one
    program (:func:`jaxpursuit.continuation_batch`)."""
    if not guesses or not all(isinstance(g, CycleGuess) for g in guesses):
        raise ModelError("a batch of cycle families needs a non-empty list of CycleGuess")
    keys = {k for k in guesses[0].params if k != param}
    for i, g in enumerate(guesses):
        if g.param != param:
            raise ModelError(f"guess {i} is for {g.param!r}, not {param!r}")
        if {k for k in g.params if k != param} != keys:
            raise ModelError(f"guess {i} names the parameters {sorted(g.params)}, guess 0 "
                             f"{sorted(keys)}: give every guess the same parameters")
        if np.shape(g.x) != (model.n,):
            raise ModelError(f"guess {i}: x has shape {np.shape(g.x)}, expected ({model.n},)")
        if check_winding(model, g.winding) != check_winding(model, guesses[0].winding):
            raise ModelError(f"guess {i} winds {g.winding}, guess 0 {guesses[0].winding}: "
                             "the families of a batch must make the same turns")
    if max_period is not None and not (math.isfinite(max_period) and max_period > max(
            g.period for g in guesses)):
        raise ModelError(f"max_period = {max_period} must be a finite period above the "
                         f"first cycle's ({max(g.period for g in guesses):g}, the largest)")
    others = [{k: float(g.params[k]) for k in keys} for g in guesses]
    U0 = np.stack([_start_state(model, g, steps, segments, method) for g in guesses])
    X = np.stack([np.asarray(g.x, float) for g in guesses])
    V = np.stack([np.asarray(model.f(jnp.asarray(x), model.parameters(
        {**q, param: g.value})), float) for x, q, g in zip(X, others, guesses)])
    bad = [i for i, v in enumerate(V) if not np.linalg.norm(v) > 0]
    if bad:
        raise ModelError(f"guess {bad[0]}: the flow vanishes at its point (an equilibrium),"
                         " so it fixes no section; give a point on the orbit")
    sm, prob = _problem(model, param, X[0], V[0], steps, segments, method, levels,
                        period_doubling, neimark_sacker, max_period, guesses[0].winding)
    sec = section_params(sm, X, V)
    settings = settings or cycle_settings()
    sec = {k: np.asarray(v) for k, v in sec.items()}
    if len(guesses) == 1:
        # one family: the one-branch program, whose compile (LLVM level 0) is most of
        # the wait; a batch's program is optimised for its run
        lanes = [jax.device_get(continuation(
            prob, guesses[0].value, stop, params={**others[0], **{k: v[0] for k, v in
                                                                 sec.items()}},
            x0=U0[0], settings=settings, direction=direction, bounds=bounds))]
    else:
        lane_params = {k: np.array([q[k] for q in others]) for k in keys}
        lane_params.update(sec)
        B = continuation_batch(prob, np.array([g.value for g in guesses]), stop,
                               params=lane_params, x0=U0, settings=settings,
                               direction=direction, bounds=bounds)
        B = jax.device_get(B)  # the lanes sliced on the host: one transfer, not one a field
        lanes = [jax.tree.map(lambda z, i=i: z[i], B) for i in range(len(guesses))]
    per_lane = [{**q, **{k: float(v[i]) for k, v in sec.items()}} for i, q in enumerate(others)]
    return _describe_lanes(sm, lanes, per_lane, max_period)


def _switch(model, param, event: dict, stop, settings, direction, period_doubling, levels,
            bounds, neimark_sacker, max_period) -> CycleBranch:
    """The other family of cycles through a cycle bifurcation of a family: at a branch
    point of cycles (an entry of :attr:`CycleBranch.branch_points`), the other branch of
    the same shooting residual; at a period doubling, the family of doubled-period cycles.

    The cycle run twice is a solution of the shooting residual of period ``2 T`` for every
    parameter, and at the period doubling that family crosses the doubled cycles' family
    in a simple branch point (the multiplier -1 of the ``T`` cycle is the multiplier ``+1``
    of the ``2 T`` one). Either way the equilibrium engine's branch switching (the tangent
    of the other branch from the kernel, the algebraic branching equation) follows the
    other branch."""
    setup = event.get("cycle")
    if not setup or event.get("param_name", param) != param:
        raise ModelError("a switch must start at an event of CycleBranch.branch_points or "
                         "CycleBranch.period_doublings of a family in " + repr(param))
    n, m, k = model.n, int(setup["segments"]), int(setup["steps"])
    others = {kk: v for kk, v in setup["params"].items() if kk != param}
    u = np.asarray(list(event["state"].values()), float)
    if u.shape != (n * m + 1,):
        raise ModelError(f"the event's state has {u.size} values, expected {n * m + 1}")
    x_ref, v_ref = np.asarray(setup["x_ref"], float), np.asarray(setup["v_ref"], float)
    method = setup.get("method", "rk8")
    winding = dict(setup.get("winding", {}))
    if event.get("kind") == "branch_point":
        sm, prob = _problem(model, param, x_ref, v_ref, k, m, method, levels,
                            period_doubling, neimark_sacker, max_period, winding)
        start = event
    else:
        xs, T = u[: n * m], u[n * m]
        sm, prob = _problem(model, param, x_ref, v_ref, 2 * m * k, 2 * m, method, levels,
                            period_doubling, neimark_sacker, max_period,
                            {q: 2 * w for q, w in winding.items()})
        d = np.asarray(event["direction"], float)  # (xs, T, p) of the T cycles
        d2 = np.concatenate([d[: n * m], d[: n * m], [2.0 * d[n * m]], [d[n * m + 1]]])
        # the second turn of the orbit run twice: its points shifted by one period's turns
        turn = np.tile([winding.get(q, 0) * model.periodic.get(q, 0.0)
                        for q in model.states], m)
        start = {"kind": "branch_point", "param": float(event["param"]), "param_name": param,
                 "state": dict(zip(sm.states, (float(z) for z in
                                               np.concatenate([xs, xs + turn, [2.0 * T]])))),
                 "direction": list(d2 / np.linalg.norm(d2))}
    sec = {kk: float(v) for kk, v in section_params(sm, x_ref, v_ref).items()}
    b = continuation(prob, start, stop, params={**others, **sec},
                     settings=settings or cycle_settings(), direction=direction,
                     bounds=bounds)
    return _describe_lanes(sm, [b], [{**others, **sec}], max_period)[0]
