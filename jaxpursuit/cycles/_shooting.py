"""Periodic orbits as zeros of a shooting residual, continued by the equilibrium engine.

A cycle of ``dx/dt = f(x, p)`` through ``x0`` with period ``T`` is a zero of

    G(x0, T; p) = [phi_T(x0; p) - x0 ; (x0 - x_ref) . v_ref]

(``phi_T`` the flow, the last row a Poincare section through a fixed reference point).
:func:`shooting_model` wraps ``G`` as a :class:`jaxpursuit.Model` whose state is
``(x0, T)``, so :func:`jaxpursuit.continuation` follows the family of cycles with its
predictor, corrector, step control and events (a fold of the augmented model is a fold
of cycles). With ``segments = m > 1`` the state holds ``m`` points along the orbit and
the residual matches each segment's end to the next point (multiple shooting), which
keeps the Jacobian well conditioned for orbits that expand strongly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from .._compile import jit
from ..branch import (
    STATUS,
    ContinuationProblem,
    Level,
    Settings,
    continuation,
    find_equilibrium,
)
from ..curves import lyapunov1
from ..models import Model, ModelError, get_model
from ._flow import check_method, flow

# the engine detectors used on the shooting model: folds of cycles, branch points (where
# the family meets another) and levels; the eigenvalues of dG are no stability test of
# the cycle, so the spectral detectors are off
_DETECT = frozenset({"fold", "branch_point", "levels"})

__all__ = ["shooting_model", "from_hopf", "from_orbit", "continue_cycles", "CycleGuess",
           "CycleBranch", "monodromy", "floquet"]


def _period_name(model: Model) -> str:
    name = "period"
    while name in model.states or name in model.params:
        name = "_" + name
    return name


def _unpack(u, n: int, segments: int):
    """The ``(segments, n)`` shooting points and the period from the augmented state."""
    return u[: n * segments].reshape(segments, n), u[n * segments]


def shooting_model(model, param: str, x_ref, *, params=None, v_ref=None, steps: int = 200,
                   segments: int = 1, guess=None, method: str = "rk8") -> Model:
    """The shooting residual of ``model``'s cycles as a model whose state is ``(x0, T)``.

    Arguments:
        model: a :class:`jaxpursuit.Model` (or its name).
        param: the parameter to be continued (checked to exist).
        x_ref: the reference point of the phase condition, shape ``(n,)``: the section is
            the hyperplane through ``x_ref`` normal to ``v_ref``.
        params: parameter values used to compute the default ``v_ref``.
        v_ref: the normal of the section; default ``f(x_ref, p)`` (the flow direction).
        steps: fixed RK steps over the whole period (split evenly among the segments;
            static).
        segments: the number of shooting segments (1: single shooting).
        guess: a default start state ``(x0 ..., T)`` of the augmented model.
        method: the fixed-step integrator of the flow: ``"rk8"`` (explicit 8th order) or
            ``"kvaerno5"`` (implicit, for stiff cycles: relaxation oscillations, a fast
            decay beside the orbit); see :mod:`jaxpursuit.cycles._flow`.

    Returns:
        a :class:`jaxpursuit.Model` with states ``x_k ...`` (per segment) and ``period``,
        the same parameters, and the field ``G``.
    """
    model = get_model(model)
    model.check_name(param)
    if segments < 1 or steps < segments:
        raise ModelError(f"need segments >= 1 and steps >= segments, got {segments}, {steps}")
    check_method(method)
    n = model.n
    x_ref = jnp.asarray(x_ref, jnp.float64)
    if x_ref.shape != (n,):
        raise ModelError(f"x_ref must have shape ({n},), got {x_ref.shape}")
    if v_ref is None:
        v_ref = jnp.asarray(model.f(x_ref, model.parameters(params)), jnp.float64)
    v_ref = jnp.asarray(v_ref, jnp.float64)
    if not float(jnp.linalg.norm(v_ref)) > 0:
        raise ModelError("the section normal v_ref is zero (x_ref is an equilibrium); give "
                         "a point on the orbit or an explicit v_ref")
    v_ref = v_ref / jnp.linalg.norm(v_ref)
    seg_steps = max(1, steps // segments)

    def G(u, p):
        xs, T = _unpack(u, n, segments)
        ends = jax.vmap(lambda x: flow(model.f, x, T / segments, p, seg_steps,
                                       method=method))(xs)
        match = (ends - jnp.roll(xs, -1, axis=0)).reshape(-1)
        return jnp.concatenate([match, jnp.dot(xs[0] - x_ref, v_ref)[None]])

    if segments == 1:
        names = model.states
    else:
        names = tuple(f"{s}_{k}" for k in range(segments) for s in model.states)
    names = names + (_period_name(model),)
    if guess is None:
        guess = tuple(float(v) for v in np.tile(np.asarray(x_ref), segments)) + (1.0,)
    sm = Model(f"{model.name}_cycles", G, names, dict(model.params),
               guess=tuple(float(g) for g in guess), time=model.time,
               description=f"shooting residual of the cycles of {model.name}")
    sm.base_model = model
    sm.shooting = {"n": n, "segments": segments, "steps": seg_steps, "x_ref": x_ref,
                   "v_ref": v_ref, "method": method}
    return sm


def _info(sm: Model):
    s = sm.shooting
    return s["n"], s["segments"], s["steps"]


def monodromy(sm: Model, u, p):
    """The monodromy matrix ``d phi_T / d x0`` of the cycle ``u`` of a shooting model.

    Arguments:
        sm: a model from :func:`shooting_model`.
        u: its state ``(x0 ..., T)``.
        p: the full parameter dictionary.

    Returns:
        the ``(n, n)`` matrix, the product of the segments' Jacobians in order.
    """
    n, m, k = _info(sm)
    xs, T = _unpack(jnp.asarray(u, jnp.float64), n, m)
    f = sm.base_model.f
    meth = sm.shooting["method"]
    Js = jax.vmap(lambda x: jax.jacfwd(lambda y: flow(f, y, T / m, p, k, method=meth))(x))(xs)
    M = jnp.eye(n)
    for i in range(m):
        M = Js[i] @ M
    return M


def floquet(sm: Model, u, p):
    """The Floquet multipliers of the cycle ``u`` (eigenvalues of the monodromy), complex,
    sorted by decreasing modulus (NumPy, on the host).

    Arguments:
        sm: a model from :func:`shooting_model`.
        u: its state ``(x0 ..., T)``.
        p: the full parameter dictionary.

    Returns:
        an ``(n,)`` complex array.
    """
    mu = np.linalg.eigvals(np.asarray(monodromy(sm, u, p)))
    return mu[np.argsort(-np.abs(mu), kind="stable")]


@dataclass
class CycleGuess:
    """A first cycle: a point on it, its period, and the parameter value it belongs to.

    Fields: ``param`` (the continued parameter's name), ``value`` (its value), ``x``
    (a point of the orbit, ``(n,)``), ``period``, ``params`` (the other parameters),
    ``amplitude`` (distance of ``x`` from the equilibrium, for cycles from a Hopf point),
    ``l1`` (the first Lyapunov coefficient used, NaN where none).
    """

    param: str
    value: float
    x: np.ndarray
    period: float
    params: dict = field(default_factory=dict)
    amplitude: float = math.nan
    l1: float = math.nan


def _hopf_point(model: Model, hopf):
    if isinstance(hopf, dict):
        return float(hopf["param"]), model.state_vector(hopf["state"])
    value, x = hopf
    return float(value), model.state_vector(x)


def _critical_pair(A):
    lam, V = np.linalg.eig(np.asarray(A))
    up = np.where(lam.imag > 0)[0]
    if len(up) == 0:
        raise ModelError("no complex pair of eigenvalues at this point: not a Hopf point")
    i = up[np.argmin(np.abs(lam[up].real))]
    q = V[:, i] / np.linalg.norm(V[:, i])
    return lam[i], q


def from_hopf(model, param: str, hopf, *, params=None, step: float = 1e-2,
              amplitude: float | None = None, l1: float | None = None) -> CycleGuess:
    """The first cycle of the family born at a Hopf point.

    The guess is ``x_eq + 2 |w| Re(e^{i theta} q)`` at the parameter ``p_h +- step``: ``q``
    the unit eigenvector of the critical pair ``+- i omega``, ``theta`` the phase that
    makes the displacement largest, ``x_eq`` the equilibrium re-solved at the new
    parameter, period ``2 pi / omega``. Without ``amplitude`` the radius comes from the
    normal form, ``|w|^2 = -Re(lambda) / (omega l1)``, on the side where it is positive
    (``l1`` computed by :func:`jaxpursuit.curves.lyapunov1` unless given).

    Arguments:
        model: the model (object or name).
        param: the continued parameter.
        hopf: a Hopf event (a dict from ``Branch.events_of("hopf")``) or a pair
            ``(parameter value, state)``.
        params: the other parameters (name -> value).
        step: the parameter offset from the Hopf point.
        amplitude: the distance of the start point from the equilibrium; when given,
            the cycle is sought at ``p_h + step``.
        l1: the first Lyapunov coefficient, if known.

    Returns:
        a :class:`CycleGuess`.
    """
    model = get_model(model)
    model.check_name(param)
    others = dict(params or {})
    others.pop(param, None)
    ph, xh = _hopf_point(model, hopf)

    def field_at(value):
        p = model.parameters({**others, param: value})
        return lambda x: jnp.asarray(model.f(x, p), jnp.float64)

    if l1 is None and amplitude is None:
        l1 = float(lyapunov1(field_at(ph), xh))
    l1 = math.nan if l1 is None else float(l1)

    def at(value):
        xe, ok = find_equilibrium(model, {**others, param: value}, x0=xh)
        if not bool(ok):
            raise ModelError(f"no equilibrium found near the Hopf point at {param} = {value}")
        lam, q = _critical_pair(jax.jacfwd(field_at(value))(xe))
        return np.asarray(xe), lam, q

    value = ph + step
    xe, lam, q = at(value)
    if amplitude is None:
        if not math.isfinite(l1) or l1 == 0.0:
            raise ModelError("l1 is zero or undefined here (degenerate Hopf point); "
                             "give amplitude")
        r2 = -lam.real / (lam.imag * l1)
        if r2 <= 0:
            value = ph - step
            xe, lam, q = at(value)
            r2 = -lam.real / (lam.imag * l1)
        if r2 <= 0:
            raise ModelError("the normal-form radius is not positive on either side; "
                             "give amplitude or a larger step")
        w = math.sqrt(r2)
    # the phase theta that maximises |Re(e^{i theta} q)|: half the angle of sum(q^2)
    theta = -0.5 * np.angle(np.sum(q * q))
    d = np.real(np.exp(1j * theta) * q)
    if amplitude is None:
        x = xe + 2.0 * w * d
        amp = float(2.0 * w * np.linalg.norm(d))
    else:
        amp = float(amplitude)
        x = xe + amp * d / np.linalg.norm(d)
    return CycleGuess(param, float(value), np.asarray(x), float(2 * np.pi / lam.imag),
                      others, amp, l1)


def from_orbit(model, param: str, value, x, *, params=None, transient: float = 0.0,
               span: float = 100.0, steps_per_unit: int = 50, tol: float = 1e-3) -> CycleGuess:
    """A first cycle from a trajectory that looks periodic: integrate from ``x`` through
    ``transient`` (to settle on an attracting orbit), then follow the orbit until it
    returns to the section through its point normal to the flow there; the period is
    the time of the first return that comes back within ``tol`` of the point (relative
    to the orbit's size), the crossing refined by cubic interpolation in time.

    Arguments:
        model: the model (object or name).
        param: the parameter to be continued; ``value`` its value.
        x: a start state (sequence or name -> value).
        params: the other parameters.
        transient: time integrated first and discarded.
        span: the longest time searched for a return.
        steps_per_unit: fixed 8th-order RK steps per unit time (transient and search).
        tol: how close (relative to the orbit's extent) a return must come.

    Returns:
        a :class:`CycleGuess` (corrected by Newton in :func:`continue_cycles`).

    Raises:
        ModelError: no close return within ``span`` (the orbit is not periodic there, or
            its period is longer), or the point is an equilibrium.
    """
    model = get_model(model)
    model.check_name(param)
    others = dict(params or {})
    others.pop(param, None)
    p = model.parameters({**others, param: value})
    x = jnp.asarray(model.state_vector(x), jnp.float64)
    for name, v in (("transient", transient), ("span", span)):
        if not (math.isfinite(v) and v >= 0):
            raise ModelError(f"{name} = {v} must be a finite time >= 0")
    if not span > 0 or steps_per_unit < 1:
        raise ModelError(f"need span > 0 and steps_per_unit >= 1, got {span}, {steps_per_unit}")
    if transient > 0:
        x = flow(model.f, x, transient, p, max(1, int(math.ceil(transient * steps_per_unit))))
    k = max(2, int(math.ceil(span * steps_per_unit)))
    _, traj = flow(model.f, x, span, p, k, record=True)
    traj = np.asarray(traj)
    if not np.all(np.isfinite(traj)):
        raise ModelError("the trajectory is not finite (it escapes): start closer to the "
                         "cycle or shorten the transient")
    x0 = traj[0]
    v = np.asarray(model.f(jnp.asarray(x0), p), float)
    if not np.linalg.norm(v) > 0:
        raise ModelError("the start point is an equilibrium: start on the orbit")
    v = v / np.linalg.norm(v)
    g = (traj - x0) @ v
    size = float(np.max(np.ptp(traj, axis=0))) or 1.0
    dt = span / k
    for i in range(2, k):
        if g[i - 1] < 0 <= g[i]:
            j = min(max(i - 1, 1), k - 2)  # cubic through 4 samples around the crossing
            ts = dt * np.arange(j - 1, j + 3)
            c = np.polyfit(ts - ts[1], g[j - 1:j + 3], 3)
            r = [z.real + ts[1] for z in np.roots(c)
                 if abs(z.imag) < 1e-12 and ts[1] - 1e-12 <= z.real + ts[1] <= ts[2] + 1e-12]
            T = r[0] if r else dt * (i - 1 + g[i - 1] / (g[i - 1] - g[i]))
            # the state there by the same cubic in time (no second integration)
            xr = np.array([np.polyval(np.polyfit(ts - ts[1], traj[j - 1:j + 3, q], 3), T - ts[1])
                           for q in range(traj.shape[1])])
            if np.linalg.norm(xr - x0) <= tol * size:
                return CycleGuess(param, float(value), x0, float(T), others)
    raise ModelError(f"the orbit did not return within {tol:g} of its start in time {span:g} "
                     "(not periodic here, or a longer period: raise span or the transient)")


@dataclass
class CycleBranch:
    """A continued family of cycles and, per valid point, what the orbit is like.

    Fields: ``branch`` (the engine's :class:`jaxpursuit.Branch` of the shooting model),
    ``model`` (the shooting model), ``param`` (values, ``(count,)``), ``x0`` (the orbit's
    point on the section, ``(count, n)``), ``period``, ``state_min`` / ``state_max``
    (``(count, n)``, over the integration grid), ``multipliers`` (``(count, n)`` complex,
    decreasing modulus), ``trivial_error`` (distance of the multiplier nearest 1 from 1:
    an accuracy figure), ``stable`` (all other multipliers inside the unit circle),
    ``folds`` (fold-of-cycles events), ``neimark_sackers`` (a complex pair of multipliers
    on the unit circle, each with its ``angle`` ``theta`` of ``exp(+-i theta)``; neutral
    saddle cycles, a real pair ``mu, 1/mu``, are left out), ``status`` (the engine's status
    name, or ``period_unbounded`` where the period reached ``max_period``: the family ends
    there, at a homoclinic orbit or a saddle-node on the cycle) and ``period_doublings`` (the level
    ``det(M + I) = 0``), as event dicts.
    """

    branch: object
    model: Model
    param: np.ndarray
    x0: np.ndarray
    period: np.ndarray
    state_min: np.ndarray
    state_max: np.ndarray
    multipliers: np.ndarray
    trivial_error: np.ndarray
    stable: np.ndarray
    folds: list
    period_doublings: list
    neimark_sackers: list = field(default_factory=list)
    status: str = ""

    def rows(self) -> list[dict]:
        """One dict per cycle: parameter, period, min/max of each state, stability and the
        multipliers' moduli."""
        states = self.model.base_model.states
        out = []
        for i in range(len(self.param)):
            r = {self.branch.param_name: float(self.param[i]), "period": float(self.period[i])}
            for j, s in enumerate(states):
                r[f"{s}_min"] = float(self.state_min[i, j])
                r[f"{s}_max"] = float(self.state_max[i, j])
            r["stable"] = bool(self.stable[i])
            r["trivial_error"] = float(self.trivial_error[i])
            r["multipliers_abs"] = [float(abs(z)) for z in self.multipliers[i]]
            out.append(r)
        return out


def _pd_level(sm: Model):
    def pd(u, p):
        n = sm.shooting["n"]
        return jnp.linalg.det(monodromy(sm, u, p) + jnp.eye(n))
    pd.__name__ = "det(M+I)"
    return Level("det(M+I)", pd, touch=False)


NS_EXPR = "mu_i mu_j = 1"


def _ns_level(sm: Model):
    """The Neimark-Sacker test: the product of ``mu_i mu_j - 1`` over the pairs of
    nontrivial multipliers, zero where two of them have product 1 (a complex pair on the
    unit circle, or a real pair ``mu, 1/mu``: a neutral saddle cycle, told apart after
    refinement). For three states it is ``det M - 1`` (the trivial multiplier is 1)."""
    n = sm.shooting["n"]

    def ns(u, p):
        M = monodromy(sm, u, p)
        if n == 3:
            return jnp.linalg.det(M) - 1.0
        mu = jnp.linalg.eigvals(M)
        keep = jnp.arange(n) != jnp.argmin(jnp.abs(mu - 1.0))
        i, j = jnp.triu_indices(n, 1)
        f = jnp.where(keep[i] & keep[j], mu[i] * mu[j] - 1.0, 1.0)
        return jnp.real(jnp.prod(f))
    ns.__name__ = NS_EXPR
    return Level(NS_EXPR, ns, touch=False)


PERIOD_EXPR = "period=max_period"


def _period_level(max_period: float):
    def g(u, p):
        return u[-1] - max_period
    g.__name__ = PERIOD_EXPR
    return Level(PERIOD_EXPR, g, touch=False)


def _cycle_levels(sm: Model, levels, period_doubling, neimark_sacker, max_period=None):
    """The user's levels, then the period-doubling and Neimark-Sacker tests (each by
    default for three or more states: in the plane the one nontrivial multiplier is
    ``exp(int div f dt) > 0``)."""
    n = sm.shooting["n"]
    pd = n >= 3 if period_doubling is None else period_doubling
    ns = n >= 3 if neimark_sacker is None else neimark_sacker
    return (tuple(levels) + ((_pd_level(sm),) if pd else ())
            + ((_ns_level(sm),) if ns and n >= 3 else ())
            + ((_period_level(float(max_period)),) if max_period is not None else ()))


def continue_cycles(model, param: str, guess: CycleGuess, stop, *, settings=None,
                    steps: int = 200, segments: int = 1, method: str = "rk8", direction=1,
                    period_doubling: bool | None = None, levels=(), bounds=None,
                    neimark_sacker: bool | None = None,
                    max_period: float | None = None) -> CycleBranch:
    """Continue the family of cycles through ``guess`` in ``param`` towards ``stop``.

    The start ``(x0, T)`` is corrected by Newton at ``guess.value``; the section is fixed
    through ``guess.x`` normal to the flow there, for the whole branch.

    Arguments:
        model: the model (object or name).
        param: the continued parameter.
        guess: a :class:`CycleGuess` (from :func:`from_hopf`, :func:`from_orbit`, or a
            point and period known otherwise); or a period-doubling event (an entry of
            :attr:`CycleBranch.period_doublings`): the branch is then the family of cycles
            of twice the period born there (branch switching; ``steps`` and ``segments``
            are the event's, doubled; ``direction`` as for a branch point in
            :func:`jaxpursuit.continuation`).
        stop: the parameter value where the branch ends.
        settings: :class:`jaxpursuit.Settings` for the engine.
        steps: RK steps per period (see :func:`shooting_model`).
        segments: shooting segments.
        method: the flow's integrator, ``"rk8"`` or ``"kvaerno5"`` for stiff cycles (see
            :func:`shooting_model`; a period-doubling start keeps the event's).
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

    Returns:
        a :class:`CycleBranch`.
    """
    model = get_model(model)
    check_method(method)
    if isinstance(guess, dict):
        return _doubled(model, param, guess, stop, settings, direction, period_doubling,
                        levels, bounds, neimark_sacker, max_period)
    others = {k: v for k, v in guess.params.items() if k != param}
    p0 = model.parameters({**others, param: guess.value})
    x = jnp.asarray(guess.x, jnp.float64)
    if segments == 1:
        pts = x[None]
    else:
        _, traj = flow(model.f, x, guess.period, p0, steps, record=True, method=method)
        pts = traj[:: max(1, steps // segments)][:segments]
    u0 = jnp.concatenate([pts.reshape(-1), jnp.asarray([guess.period], jnp.float64)])
    sm = shooting_model(model, param, x, params={**others, param: guess.value}, steps=steps,
                        segments=segments, guess=tuple(np.asarray(u0)), method=method)
    if max_period is not None and not (math.isfinite(max_period)
                                       and max_period > guess.period):
        raise ModelError(f"max_period = {max_period} must be a finite period above the "
                         f"first cycle's ({guess.period:g})")
    lv = _cycle_levels(sm, levels, period_doubling, neimark_sacker, max_period)
    prob = ContinuationProblem(sm, param, levels=lv, detect=_DETECT)
    b = continuation(prob, guess.value, stop, params=others, x0=u0,
                     settings=settings or Settings(), direction=direction, bounds=bounds)
    return describe(sm, b, others, max_period=max_period)


def describe(sm: Model, b, params=None, max_period=None) -> CycleBranch:
    """Period, state range and Floquet multipliers of every cycle of a branch of ``sm``.

    Arguments:
        sm: a model from :func:`shooting_model`.
        b: a :class:`jaxpursuit.Branch` of ``sm`` (single, not batched).
        params: the parameters other than the continued one.
        max_period: where the branch's level ``period = max_period`` was reached, the
            family ends there (status ``period_unbounded``).

    Returns:
        a :class:`CycleBranch`.
    """
    n, m, k = _info(sm)
    cnt = int(b.count)
    status = STATUS[int(b.status)]
    ev = b.event_list()
    ends = [e for e in ev if e["kind"] == "level" and e.get("expr") == PERIOD_EXPR]
    if max_period is not None and ends:
        cnt = min(cnt, int(ends[0]["step"]) + 1)
        status = "period_unbounded"
    P = np.asarray(b.param)[:cnt]
    U = np.asarray(b.x)[:cnt]
    if status == "period_unbounded":  # the refined end, where the period is max_period
        P = np.append(P, ends[0]["param"])
        U = np.vstack([U, np.asarray(list(ends[0]["state"].values()))[None]])
        cnt += 1
    base = sm.base_model
    name = b.param_name

    @jit
    def one(u, value):
        p = base.parameters({**(params or {}), name: value})
        xs, T = _unpack(u, n, m)
        trajs = jax.vmap(lambda y: flow(base.f, y, T / m, p, k, record=True,
                                        method=sm.shooting["method"])[1])(xs)
        flat = trajs.reshape(-1, n)
        return T, flat.min(0), flat.max(0), monodromy(sm, u, p)

    if cnt:
        T, lo, hi, M = jax.vmap(one)(jnp.asarray(U), jnp.asarray(P))
        T, lo, hi, M = (np.asarray(a) for a in (T, lo, hi, M))
    else:
        T, lo, hi, M = np.zeros(0), np.zeros((0, n)), np.zeros((0, n)), np.zeros((0, n, n))
    mult = np.zeros((cnt, n), complex)
    err = np.zeros(cnt)
    stable = np.zeros(cnt, bool)
    for i in range(cnt):
        mu = np.linalg.eigvals(M[i])
        mu = mu[np.argsort(-np.abs(mu), kind="stable")]
        j = int(np.argmin(np.abs(mu - 1.0)))
        mult[i] = mu
        err[i] = abs(mu[j] - 1.0)
        stable[i] = bool(np.all(np.abs(np.delete(mu, j)) < 1.0))
    if status == "period_unbounded":  # the events up to the end (cnt - 1: the end itself)
        ev = [e for e in ev if e["step"] < cnt - 1]
    shoot = sm.shooting
    setup = {"x_ref": [float(z) for z in np.asarray(shoot["x_ref"])],
             "v_ref": [float(z) for z in np.asarray(shoot["v_ref"])],
             "steps": int(shoot["steps"]), "segments": int(shoot["segments"]),
             "method": shoot["method"],
             "params": {k: float(v) for k, v in (params or {}).items()}}
    pds = [{**e, "cycle": setup} for e in ev
           if e["kind"] == "level" and e.get("expr") == "det(M+I)"]
    nss = []
    for e in ev:
        if e["kind"] != "level" or e.get("expr") != NS_EXPR:
            continue
        p_e = base.parameters({**(params or {}), name: e["param"]})
        mu = floquet(sm, np.asarray(list(e["state"].values())), p_e)
        pair = mu[(np.abs(mu.imag) > 1e-8) & (np.abs(np.abs(mu) - 1.0) < 1e-6)]
        if pair.size:  # else a neutral saddle cycle (a real pair mu, 1/mu)
            nss.append({**e, "kind": "neimark_sacker",
                        "angle": float(np.abs(np.angle(pair[0]))),
                        "multipliers": [[float(z.real), float(z.imag)] for z in mu]})
    return CycleBranch(b, sm, P, U[:, :n], T, lo, hi, mult, err, stable,
                       [e for e in ev if e["kind"] == "fold"], pds, nss, status)


def _doubled(model, param, pd: dict, stop, settings, direction, period_doubling, levels,
             bounds, neimark_sacker, max_period) -> CycleBranch:
    """The family of doubled-period cycles born at a period-doubling event: the cycle run
    twice is a solution of the shooting residual of period ``2 T`` for every parameter,
    and at the period doubling that family crosses the doubled cycles' family in a simple
    branch point (the multiplier -1 of the ``T`` cycle is the multiplier ``+1`` of the
    ``2 T`` one); the equilibrium engine's branch switching follows the other branch."""
    setup = pd.get("cycle")
    if not setup or pd.get("param_name", param) != param:
        raise ModelError("a period-doubling start must be an event of "
                         "CycleBranch.period_doublings of a branch in " + repr(param))
    n, m, k = model.n, int(setup["segments"]), int(setup["steps"])
    others = {kk: v for kk, v in setup["params"].items() if kk != param}
    u = np.asarray(list(pd["state"].values()), float)
    if u.shape != (n * m + 1,):
        raise ModelError(f"the event's state has {u.size} values, expected {n * m + 1}")
    xs, T = u[: n * m], u[n * m]
    u2 = np.concatenate([xs, xs, [2.0 * T]])
    sm2 = shooting_model(model, param, setup["x_ref"], v_ref=setup["v_ref"],
                         steps=2 * m * k, segments=2 * m, guess=tuple(u2),
                         method=setup.get("method", "rk8"))
    d = np.asarray(pd["direction"], float)  # (xs, T, p) of the T cycles
    d2 = np.concatenate([d[: n * m], d[: n * m], [2.0 * d[n * m]], [d[n * m + 1]]])
    event2 = {"kind": "branch_point", "param": float(pd["param"]), "param_name": param,
              "state": dict(zip(sm2.states, (float(z) for z in u2))),
              "direction": list(d2 / np.linalg.norm(d2))}
    lv = _cycle_levels(sm2, levels, period_doubling, neimark_sacker, max_period)
    prob = ContinuationProblem(sm2, param, levels=lv, detect=_DETECT)
    b = continuation(prob, event2, stop, params=others, settings=settings or Settings(),
                     direction=direction, bounds=bounds)
    return describe(sm2, b, others, max_period=max_period)
