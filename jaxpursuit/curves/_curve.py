"""Two-parameter curves of events, and the engagement boundary of the reachable set."""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np

from .. import _status
from .._compile import jit
from ..branch import (
    EVENT_KINDS,
    FAILURES,
    BranchStatus,
    ContinuationProblem,
    Level,
    Settings,
    continuation,
    engagement_condition,
    parse_level,
)
from ..linalg import cofactor_kernel
from ..models import get_model
from ._augmented import LIMIT, augmented_model, coord_name, is_log
from ._conditions import EventSpec, branch_functions, lyapunov1, omega2
from ._conditions import field as event_field
from ._result import Curve

__all__ = ["CurveError", "locate_event", "event_curve", "limit_curve", "curve_problem",
           "parse_event", "default_range"]

#: the detectors a curve runs: its own turning points (and cusps), branch points, and the
#: level events (codimension-two tests, limits, user levels); no spectra of the augmented
#: Jacobian
CURVE_DETECTORS = frozenset({"fold", "branch_point", "levels"})


class CurveError(ValueError):
    """The event to continue was not found, or a curve could not be started."""


def curve_settings() -> Settings:
    """Default settings of a curve (steps in log coordinates for positive parameters).

    Returns:
        :class:`~jaxpursuit.branch.Settings` with ``max_steps=256``, ``max_events=16``,
        ``ds=0.01``, ``ds_max=0.05`` (the rest at their defaults).
    """
    return Settings(max_steps=256, max_events=16, ds=0.01, ds_max=0.05)


def parse_event(model, text):
    """``(kind, level)`` from ``"fold"``, ``"hopf"``, ``"boundary"``, ``"level:EXPR=V"`` or
    a :class:`~jaxpursuit.branch.Level`; ``None`` is the model's engagement condition (its
    first level, else the boundary).

    Arguments:
        model: a :class:`~jaxpursuit.models.Model`.
        text: ``"fold"``, ``"hopf"``, ``"boundary"`` (the singular line, for a model with
            ``domain`` and ``f_regular``), ``"level:EXPR=VALUE"`` (e.g. ``"level:k=1"``), a
            :class:`~jaxpursuit.branch.Level` (any test function ``g(x, p)`` of the
            model's states and parameters, such as a cycle's period-doubling test from
            :func:`jaxpursuit.cycles.bifurcation_level`), or ``None``.

    Returns:
        ``(kind, level)``: ``kind`` is ``"fold"``, ``"hopf"``, ``"boundary"`` or
        ``"level"``; ``level`` is a :class:`~jaxpursuit.branch.Level` (``None`` for fold
        and hopf). Raises :class:`CurveError` for other text.
    """
    if isinstance(text, Level):
        return "level", text
    if text is None:
        kind, expr = engagement_condition(model, None)
        text = "boundary" if kind == "boundary" else f"level:{expr}"
    if text in ("fold", "hopf"):
        return text, None
    if text == "boundary":
        if model.domain is None or model.f_regular is None:
            raise CurveError(f"model {model.name!r} has no singular boundary with a "
                             "desingularized field; choose fold, hopf or level:EXPR=VALUE")
        return "boundary", Level("boundary", model.domain)
    if isinstance(text, str) and text.startswith("level:"):
        return "level", parse_level(model, text[len("level:"):])
    raise CurveError(f"event must be fold, hopf, boundary, level:EXPR=VALUE (e.g. "
                     f"level:k=1) or a Level, got {text!r}")


def curve_problem(model, spec: EventSpec, frees, cont, logs=None, extra=(), levels=(),
                  switch=()):
    """The :class:`ContinuationProblem` whose branches are curves of ``spec``: unknowns the
    states and ``frees`` (one per condition: the event's and each of ``extra``), continued
    in ``cont``. Vmappable like any branch (a batch of curves is one lock-step batch).

    Arguments:
        model: a model or its name.
        spec: the :class:`EventSpec` to follow.
        frees: parameter names that become unknowns, one per condition (``1 + len(extra)``,
            one more with ``switch``).
        cont: the parameter continued along the curve.
        logs: names among ``frees`` and ``cont`` continued in ``log`` (default: those whose
            allowed range is positive).
        extra: further conditions (:class:`~jaxpursuit.branch.Level`), e.g. a constraint
            that binds.
        levels: further level expressions (``"EXPR=VALUE"`` in the augmented model's names)
            reported as events along the curve.
        switch: alternative conditions, the one imposed chosen by the augmented parameter
            ``limit_index`` (see :func:`~jaxpursuit.curves._augmented.augmented_model`).

    Returns:
        ``(problem, augmented model)``.
    """
    model = get_model(model)
    frees = tuple(frees)
    if logs is None:
        logs = frozenset(k for k in (*frees, cont) if is_log(model.params[k]))
    aug, tests = augmented_model(model, spec, frees, cont, frozenset(logs), tuple(extra),
                                 tuple(switch))
    levs = tests + tuple(parse_level(aug, s) for s in levels)
    prob = ContinuationProblem(aug, coord_name(cont, cont in logs), levs, detect=CURVE_DETECTORS)
    return prob, aug


def _tangent_null(fn, u):
    """The unit tangent (sign arbitrary) of the branch ``fn(u) = 0`` at ``u``."""
    v = np.asarray(cofactor_kernel(jax.jacfwd(fn)(jnp.asarray(u))))
    return v / np.linalg.norm(v)


#: The detector that finds each kind of event on the branch where it is located.
_LOCATE_DETECT = {"fold": ("fold",), "hopf": ("hopf",), "boundary": ("levels",),
                  "level": ("levels",)}


def locate_event(model, event, param, start, stop, params=None, settings=None, x0=None):
    """Find the first ``event`` on the branch in ``param`` from ``start`` to ``stop``.

    Arguments:
        model: a model or its name.
        event: ``"fold"``, ``"hopf"``, ``"boundary"``, ``"level:EXPR=VALUE"``, a
            :class:`~jaxpursuit.branch.Level` or ``None`` (the engagement condition).
        param: the branch parameter.
        start, stop: its range.
        params: the other parameters.
        x0: a guess of the branch's start state (default: the model's).

    Returns:
        ``(spec, x, value)``: the resolved :class:`EventSpec` (a level reached at its
        extremum along the branch becomes a ``touch``; an event on the singular line uses
        the desingularized field), the refined state and ``param`` there.
    """
    model = get_model(model)
    kind, level = parse_event(model, event)
    levels = list(model.levels)
    if kind == "level" and level.expr not in levels:
        levels.append(level)
    # only the detector of the event sought: a smaller program to compile, the same branch
    prob = ContinuationProblem(model, param, levels, detect=_LOCATE_DETECT[kind])
    b = continuation(prob, start, stop, params=params, x0=x0,
                     settings=settings or Settings(max_steps=512))
    want = {"fold": "fold", "hopf": "hopf", "boundary": "boundary", "level": "level"}[kind]
    found = [e for e in b.event_list() if e["kind"] == want
             and (kind != "level" or e.get("expr") == level.expr)]
    if not found:
        name = level.expr if kind == "level" else event
        raise CurveError(
            f"no {name or 'engagement'} event on the branch of {model.name!r} in {param} "
            f"from {start:g} to {stop:g} ({b.message}); widen the range or choose another "
            "event or start point")
    e = found[0]
    x = np.array([e["state"][s] for s in model.states])
    val = float(e["param"])
    return _event_spec(model, kind, level, param, x, val, params), x, val


def _event_spec(model, kind, level, param, x, val, params) -> EventSpec:
    """The :class:`EventSpec` of an event of kind ``kind`` (and ``level``) located at
    ``(x, val)`` on a branch in ``param``: a level reached at its extremum along the branch
    is a ``touch``; an event on the singular line takes the desingularized field."""
    q = model.parameters(params)
    q[param] = jnp.float64(val)
    regular = False
    if model.domain is not None and model.f_regular is not None:
        regular = bool(abs(float(model.domain(jnp.asarray(x), q))) < 1e-6)
    if kind == "boundary":
        return EventSpec("level", level, param, True)
    if kind in ("fold", "hopf"):
        return EventSpec(kind, None, param, regular)
    if not level.touch:  # a test function that only crosses (it says so)
        return EventSpec("level", level, param, regular)
    F = event_field(model, EventSpec("level", level, param, regular))
    Fu, gu = branch_functions(F, level, q, param)

    u = np.concatenate([x, [val]])
    t = _tangent_null(Fu, u)
    grad = np.asarray(jax.grad(gu)(jnp.asarray(u)))
    touch = abs(grad @ t) <= 1e-6 * np.linalg.norm(grad)
    return EventSpec("touch" if touch else "level", level, param, regular)


def _located_start(model, event, param, located, params):
    """``(spec, x, value)`` of :func:`locate_event` from an event already located on the
    branch (a dict with the model's ``state`` and the branch parameter's value ``param``,
    as :meth:`jaxpursuit.Branch.event_list` gives), checked; the branch is not run."""
    state = located.get("state") if isinstance(located, dict) else None
    if not isinstance(state, dict) or set(state) != set(model.states) or "param" not in located:
        raise CurveError(f"located= must be an event of a branch of {model.name!r} (a dict with "
                         f"'param' and 'state' over {', '.join(model.states)}), as "
                         "Branch.event_list() gives; or give start= and stop= to locate it")
    if not located.get("converged", True):
        raise CurveError(f"the located event at {param} = {located['param']:g} was not refined "
                         "(converged is False); give start= and stop= to locate it again")
    kind, level = parse_event(model, event)
    if located.get("param_name", param) != param:
        raise CurveError(f"the located event is on a branch in {located['param_name']!r}, the "
                         f"curve's branch parameter is {param!r}; give an event of a branch "
                         f"in {param!r}, or branch={located['param_name']!r}")
    if kind in ("fold", "hopf", "boundary") and located.get("kind", kind) != kind:
        raise CurveError(f"the located event is a {located['kind']!r} point, the curve "
                         f"continues a {kind!r} point; give an event of kind {kind!r}")
    x = np.array([float(state[k]) for k in model.states])
    val = float(located["param"])
    if not (np.all(np.isfinite(x)) and math.isfinite(val)):
        raise CurveError(f"the located event is not finite ({param} = {val}, state {x}); give "
                         "start= and stop= to locate it")
    return _event_spec(model, kind, level, param, x, val, params), x, val


def default_range(model, name, v):
    """``(lo, hi)``: the range a curve in parameter ``name`` explores from its value ``v``
    (two decades each way for a positive parameter, else its allowed range or ten times
    ``max(1, |v|)`` each way)."""
    ps = model.params[name]
    if is_log(ps):
        return v / 100.0, v * 100.0
    lo = ps.lower if ps.lower > -math.inf else v - 10.0 * max(1.0, abs(v))
    hi = ps.upper if ps.upper < math.inf else v + 10.0 * max(1.0, abs(v))
    return lo, hi


def _run_halves(model, spec, frees, cont, levels, x0, free_vals, fixed, c0, lo, hi, settings,
                switch=()):
    """The curve from ``cont = c0`` towards ``lo`` and towards ``hi`` (two runs of one
    single-lane program, stacked as a batch of two)."""
    prob, aug = curve_problem(model, spec, frees, cont, levels=levels, switch=switch)
    logs = {k for k in (*frees, cont) if is_log(model.params[k])}
    tr = (lambda k, v: math.log(v) if k in logs else v)
    y0 = jnp.asarray(list(x0) + [tr(k, free_vals[k]) for k in frees], jnp.float64)
    cn = coord_name(cont, cont in logs)
    fixed = {k: v for k, v in fixed.items() if k not in frees and k != cont}
    for k, v in fixed.items():
        if k != LIMIT:
            model.check_value(k, v)
    start = jnp.float64(tr(cont, c0))
    stops = jnp.asarray([tr(cont, lo), tr(cont, hi)], jnp.float64)
    fixed_j = {k: jnp.asarray(v, jnp.float64) for k, v in fixed.items()}
    # both halves may use the whole range (a curve that turns back, e.g. at a cusp). They
    # run as two calls of one single-lane program, stacked as a batch of two: a single
    # lane is traced and compiled without the batching of its loops, and costs less to
    # compile than the lock-step pair
    halves = [continuation(prob, start, stops[h], params=fixed_j, x0=y0, settings=settings,
                           bounds=(stops[0], stops[1])) for h in (0, 1)]
    B = jax.tree.map(lambda *z: jnp.stack(z), *halves)
    return prob, aug, B, logs, cn


def _collect(model, spec, prob, aug, B, logs, frees, cont, fixed, p_names):
    """Host-side: the stitched points and the classified events of a two-halves batch."""
    n = model.n
    cols = {}
    parts, evs = [], []
    for h in (0, 1):
        c = int(B.count[h])
        P = np.asarray(B.param[h])[:c]
        X = np.asarray(B.x[h])[:c]
        parts.append((P, X))
        ev = B.events
        for i in range(int(ev.count[h])):
            evs.append((h, int(ev.kind[h, i]), float(ev.param[h, i]), np.asarray(ev.x[h, i]),
                        bool(ev.converged[h, i]), int(ev.level[h, i])))
    (P0, X0), (P1, X1) = parts
    P = np.concatenate([P0[::-1][:-1], P1]) if len(P0) else P1
    X = np.concatenate([X0[::-1][:-1], X1]) if len(X0) else X1

    def unlog(k, v):
        return np.exp(v) if k in logs else v

    cols[cont] = unlog(cont, P)
    for j, k in enumerate(frees):
        cols[k] = unlog(k, X[:, n + j])
    for j, s in enumerate(model.states):
        cols[s] = X[:, j]
    values = {k: cols[k] for k in p_names}
    values.update({k: v for k, v in cols.items() if k not in values})

    f_aug = aug.f
    q_aug = aug.parameters(fixed | ({coord_name(cont, True): 0.0} if cont in logs else {}))
    cn = prob.param
    events = []
    for h, kind, pv, y, conv, lev in evs:
        name = EVENT_KINDS[kind]
        if name == "level":
            name = prob.levels[lev].expr
        if name == "fold":
            # the curve turns back in its continuation parameter; where the other
            # parameter's tangent component vanishes too, the projection onto the parameter
            # plane stops: a cusp of a fold curve
            def G(u):
                qq = dict(q_aug)
                qq[cn] = u[-1]
                return f_aug(u[:-1], qq)

            t = _tangent_null(G, np.concatenate([y, [pv]]))
            name = "cusp" if (spec.kind == "fold" and np.max(np.abs(t[n:]))
                              <= 1e-6) else "turning_point"
        d = {"kind": name, cont: float(unlog(cont, pv)), "converged": conv, "half":
             ("lower", "upper")[h]}
        for j, k in enumerate(frees):
            d[k] = float(unlog(k, y[n + j]))
        d["state"] = {s: float(y[j]) for j, s in enumerate(model.states)}
        events.append(d)
    # the start point is in both halves: drop duplicate events there
    uniq = []
    for d in events:
        if not any(u["kind"] == d["kind"] and all(
                abs(u[k] - d[k]) <= 1e-9 * (1 + abs(d[k])) for k in p_names) for u in uniq):
            uniq.append(d)
    return values, uniq


def _extra_columns(model, spec, values, fixed, frees, cont):
    """Along a Hopf curve: the frequency (NaN at a neutral saddle) and ``l1``."""
    if spec.kind != "hopf":
        return {}
    F = event_field(model, spec)
    X = jnp.asarray(np.stack([values[s] for s in model.states], axis=1))
    base = model.parameters({k: v for k, v in fixed.items() if k not in frees and k != cont})
    pv = {k: jnp.asarray(values[k]) for k in (*frees, cont)}

    def one(x, pvals):
        q = dict(base)
        q.update(pvals)
        J = jax.jacfwd(lambda z: jnp.asarray(F(z, q), jnp.float64))(x)
        w2 = omega2(J)
        return (jnp.where(w2 > 0, jnp.sqrt(jnp.abs(w2)), jnp.nan),
                lyapunov1(lambda z: jnp.asarray(F(z, q), jnp.float64), x))

    w, l1 = jit(jax.vmap(one))(X, pv)
    return {"omega_hopf": np.asarray(w), "l1": np.asarray(l1)}


def event_curve(model, event, params, *, branch=None, start=None, stop=None, at=None,
                hold=None, range=None, settings=None, levels=(), x0=None, located=None,
                throw=False):
    """Continue an event of a branch in two parameters.

    The event is first located on the branch in ``branch`` (from ``start`` to ``stop``)
    at the parameter values ``at``, unless ``located`` gives it; then the defining system
    ``[f; g]`` (see :mod:`jaxpursuit.curves._conditions`) is continued by the compiled
    engine.

    - ``branch`` is ``params[0]`` (the default): the classic two-parameter curve, e.g. a
      fold curve in ``(beta1, beta2)``, continued in ``params[1]`` over ``range``.
    - ``branch`` is a third parameter (the throttle): the curve in ``params`` on which the
      event happens at ``branch = hold`` (the engagement boundary, :func:`boundary`).
      The located event is first moved along ``params[0]`` (``params[1]`` fixed) until
      ``branch`` reaches ``hold`` or a declared constraint starts to bind, whichever is
      nearer; the curve then follows that limit.

    Arguments:
        model: a model or its name.
        event: see :func:`parse_event`.
        params: the two parameters of the curve ``(p1, p2)``.
        branch, start, stop: the branch on which the event is located.
        at: values of the other parameters, and the start values of ``p1``, ``p2``.
        hold: the value of ``branch`` along the curve (when it is not ``p1``).
        range: ``(lo, hi)`` of ``p2`` along the curve (default: a factor 100 either way
            for positive parameters, else the parameter's range).
        settings: :class:`Settings` of the curve's continuation (default
            :func:`curve_settings`); positive parameters are continued in ``log``.
        levels: extra level expressions on the curve's states and parameters.
        x0: a guess of the state at the start of the branch (default: the model's).
        located: the event already located on that branch (an entry of
            :meth:`jaxpursuit.Branch.event_list`, refined: its ``state`` and ``param``), in
            place of ``start`` and ``stop``: the branch is not computed again (nor its
            program compiled), and the curve starts from that point, which its first
            Newton iteration corrects onto the curve's defining system.
        throw: raise :class:`jaxpursuit.StatusError` where a half of the curve ended in
            one of the engine's failures (:data:`jaxpursuit.branch.FAILURES`), instead of
            returning the curve with that status.

    Returns:
        a :class:`Curve`.
    """
    model = get_model(model)
    p1, p2 = params
    for k in (p1, p2):
        model.check_name(k)
    if p1 == p2:
        raise CurveError(f"the two parameters of a curve must differ, got {p1!r} twice; give "
                         "two different parameters (e.g. a, omega)")
    branch = branch or p1
    model.check_name(branch)
    at = dict(at or {})
    fixed_all = {k: float(v) for k, v in model.parameters(at).items()}
    settings = settings or curve_settings()
    settings.check()
    locate_at = {k: v for k, v in fixed_all.items() if k != branch}
    if located is not None:
        spec, x, val = _located_start(model, event, branch, located, locate_at)
    elif start is None or stop is None:
        raise CurveError(f"give the range of the branch in {branch!r} (start, stop) on which "
                         "the event is located, or the event itself (located=)")
    else:
        spec, x, val = locate_event(model, event, branch, start, stop, locate_at, x0=x0)
    lo, hi = range if range is not None else default_range(model, p2, fixed_all[p2])
    if not lo < fixed_all[p2] < hi:
        raise CurveError(f"the start value {p2} = {fixed_all[p2]:g} must lie inside the curve's "
                         f"range ({lo:g}, {hi:g}); widen range= (--range) or start from "
                         f"another {p2} (at=, --set)")
    held, limit = {}, None
    frees = (p1,)
    fixed = dict(fixed_all)
    free_vals = {p1: fixed_all[p1]}
    if branch == p1:
        free_vals[p1] = val
    else:
        if hold is None:
            raise CurveError(f"the event is located on a branch in {branch!r}, which is not a "
                             f"curve parameter: give hold= (its value along the curve)")
        model.check_value(branch, hold)
        # move along p1 (p2 fixed) until branch = hold or a constraint binds
        fixed[branch] = val
        l1_, h1_ = default_range(model, p1, fixed_all[p1])
        prob, aug, B, logs, _ = _run_halves(
            model, spec, (branch,), p1, (f"{branch}={hold!r}",), x, {branch: val},
            fixed, fixed_all[p1], l1_, h1_, settings)
        _, evs = _collect(model, spec, prob, aug, B, logs, (branch,), p1, {
            k: v for k, v in fixed.items() if k not in (branch, p1)}, (p1, branch))
        limits = [e for e in evs if e["kind"] in (f"{branch}={hold!r}", *model.constraints)]
        if not limits:
            raise CurveError(
                f"moving {p1} from {fixed_all[p1]:g} over [{l1_:g}, {h1_:g}] with {p2} = "
                f"{fixed_all[p2]:g}, the {spec.label} never reaches {branch} = {hold:g} nor a "
                "declared constraint; start from another point")
        e0 = min(limits, key=lambda e: abs(math.log(e[p1] / fixed_all[p1]))
                 if is_log(model.params[p1]) else abs(e[p1] - fixed_all[p1]))
        x = np.array([e0["state"][s] for s in model.states])
        limit = e0["kind"] if e0["kind"] in model.constraints else "thrust"
        cur = limit_curve(model, spec, limit, (p1, p2), branch, hold, x,
                          {p1: e0[p1], branch: e0[branch]}, fixed, fixed_all[p2], lo, hi,
                          settings, tuple(levels))
    if branch == p1:
        prob, aug, B, logs, _ = _run_halves(model, spec, frees, p2, tuple(levels), x,
                                            free_vals, fixed, fixed_all[p2], lo, hi, settings)
        cur = _make_curve(model, spec, prob, aug, B, logs, frees, (p1, p2), fixed, held, limit)
    _status.check(BranchStatus, np.asarray(cur.status), FAILURES,
                  "a half of the curve (0: lower, 1: upper)", throw)
    return cur


def _make_curve(model, spec, prob, aug, B, logs, frees, params, fixed, held, limit):
    p1, p2 = params
    rest = {k: v for k, v in fixed.items() if k not in (*frees, p2)}
    values, evs = _collect(model, spec, prob, aug, B, logs, frees, p2, rest, (p1, p2))
    for k, v in held.items():
        values[k] = np.full(len(values[p1]), v)
    base = {k: v for k, v in rest.items() if k in model.params}  # the model's own
    return Curve(model=model.name, params=(p1, p2), values=values, event=spec.label,
                 held=held, events=evs, limit=limit,
                 extra_columns=_extra_columns(model, spec, values, base, frees, p2),
                 branch=B, spec=spec, base=base)


@functools.lru_cache(maxsize=64)
def _limits(model, branch: str, hold: float) -> tuple:
    """The limits of a reachable set as alternative conditions: the branch parameter at
    ``hold`` (named ``"BRANCH=HOLD"``), then each declared constraint's margin at zero."""
    def held(x, q):
        return q[branch] - hold

    return (Level(f"{branch}={hold!r}", held),) + tuple(
        Level(c, fn) for c, fn in model.constraints.items())


def limit_curve(model, spec, limit, params, branch, hold, x, vals, fixed, c0, lo, hi,
                 settings, levels=()):
    """The curve in ``params`` on which engagement meets ``limit``: ``"thrust"`` (the
    branch parameter held at ``hold``) or a declared constraint (its margin zero at the
    engagement point). The branch parameter and ``params[0]`` are the unknowns, and the
    limit is chosen by a parameter of the augmented system, so the curves of every limit
    are one compiled program; where another limit starts to bind is a level event (named
    after the constraint, or ``"BRANCH=HOLD"``)."""
    p1, p2 = params
    switch = _limits(model, branch, float(hold))
    names = [lev.expr for lev in switch]
    if limit != "thrust" and limit not in names:
        raise CurveError(f"unknown limit {limit!r}; the limits of {model.name!r} are thrust"
                         + "".join(f", {c}" for c in model.constraints))
    fixed = {**fixed, LIMIT: float(0 if limit == "thrust" else names.index(limit))}
    frees = (branch, p1)
    held = {branch: float(hold)} if limit == "thrust" else {}
    free_vals = {p1: vals[p1], branch: float(hold) if limit == "thrust" else vals[branch]}
    prob, aug, B, logs, _ = _run_halves(model, spec, frees, p2, tuple(levels), x, free_vals,
                                        fixed, c0, lo, hi, settings, switch)
    return _make_curve(model, spec, prob, aug, B, logs, frees, params, fixed, held,
                       "thrust" if limit == "thrust" and branch == "eta" else limit)
