"""Periodic orbits as zeros of a shooting residual, continued by the equilibrium engine.

A cycle of ``dx/dt = f(x, p)`` through ``x0`` with period ``T`` is a zero of

    G(x0, T; p) = [phi_T(x0; p) - x0 ; (x0 - x_ref) . v_ref]

(``phi_T`` the flow, the last row a Poincare section through a fixed reference point).
:func:`shooting_model` wraps ``G`` as a :class:`jaxpursuit.Model` whose state is
``(x0, T)``, so :func:`jaxpursuit.continuation` follows the family of cycles with its
predictor, corrector, step control and events (a fold of the augmented model is a fold
of cycles). With ``segments = m > 1`` the state holds ``m`` points along the orbit and
the residual matches each segment's end to the next point (multiple shooting), which
keeps the Jacobian well conditioned for orbits that expand strongly. The section's point
and normal are parameters of the shooting model (:func:`section_params`), so a batch of
families with a section each is one program.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..models import Model, ModelError, Param, get_model
from ._flow import check_method, flow

# the engine detectors used on the shooting model: folds of cycles, branch points (where
# the family meets another) and levels; the eigenvalues of dG are no stability test of
# the cycle, so the spectral detectors are off
_DETECT = frozenset({"fold", "branch_point", "levels"})

__all__ = ["shooting_model", "cached_shooting_model", "section_params", "monodromy",
           "monodromy_of_jacobian", "floquet", "check_winding"]


def _period_name(model: Model) -> str:
    name = "period"
    while name in model.states or name in model.params:
        name = "_" + name
    return name


def _unpack(u, n: int, segments: int):
    """The ``(segments, n)`` shooting points and the period from the augmented state."""
    return u[: n * segments].reshape(segments, n), u[n * segments]


def check_winding(model: Model, winding) -> dict:
    """``winding`` (periodic state -> whole turns per period) checked against ``model``:
    the states must be periodic (``Model(periodic=...)``) and the turns integers; zero
    turns are dropped."""
    out = {}
    for name, w in dict(winding or {}).items():
        if name not in model.periodic:
            raise ModelError(f"winding of {name!r}: not a periodic state of {model.name} "
                             f"(periodic: {', '.join(model.periodic) or 'none'})")
        if float(w) != int(w):
            raise ModelError(f"winding of {name!r} = {w}: give whole turns per period")
        if int(w):
            out[name] = int(w)
    return out


def shooting_model(model, param: str, x_ref, *, params=None, v_ref=None, steps: int = 200,
                   segments: int = 1, guess=None, method: str = "rk8",
                   winding=None) -> Model:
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
        method: the fixed-step integrator of the flow: ``"rk8"`` (explicit 8th order),
            ``"rk8-compact"`` (the same steps as a smaller program: compiles faster where
            the flow is differentiated twice, as in a curve of cycle bifurcations, and
            runs slower) or ``"kvaerno5"`` (implicit, for stiff cycles: relaxation
            oscillations, a fast decay beside the orbit); see
            :mod:`jaxpursuit.cycles._flow`.
        winding: periodic state -> whole turns it makes in one period (a rotation: the
            orbit closes only modulo the state's period, ``x(T) = x(0) + w P``); the
            last segment's end is matched to the first point shifted by those turns.

    Returns:
        a :class:`jaxpursuit.Model` with states ``x_k ...`` (per segment) and ``period``,
        the same parameters and the section's (``section_x_<state>``,
        ``section_v_<state>``, defaults ``x_ref`` and the unit ``v_ref``), and the
        field ``G``.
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
    winding = check_winding(model, winding)
    shift = jnp.zeros((segments, n), jnp.float64).at[-1].set(jnp.asarray(
        [winding.get(q, 0) * model.periodic.get(q, 0.0) for q in model.states], jnp.float64))
    # the section is data (parameters of the shooting model, defaults x_ref and v_ref):
    # a batch of families, each with its own section, is one program
    xs_names, vs_names = _section_names(model)

    def G(u, p):
        xs, T = _unpack(u, n, segments)
        x_ref = jnp.stack([p[k] for k in xs_names])
        v_ref = jnp.stack([p[k] for k in vs_names])
        ends = jax.vmap(lambda x: flow(model.f, x, T / segments, p, seg_steps,
                                       method=method))(xs)
        match = (ends - jnp.roll(xs, -1, axis=0) - shift).reshape(-1)
        return jnp.concatenate([match, jnp.dot(xs[0] - x_ref, v_ref)[None]])

    if segments == 1:
        names = model.states
    else:
        names = tuple(f"{s}_{k}" for k in range(segments) for s in model.states)
    names = names + (_period_name(model),)
    if guess is None:
        guess = tuple(float(v) for v in np.tile(np.asarray(x_ref), segments)) + (1.0,)
    section = {**{k: Param(float(z)) for k, z in zip(xs_names, np.asarray(x_ref))},
               **{k: Param(float(z)) for k, z in zip(vs_names, np.asarray(v_ref))}}
    # the domain is the period: the residual has a trivial zero at T = 0 for every point of
    # the section, so a family that collapses onto it ends there (status boundary), and a
    # start that converges onto it is no cycle (start_failed)
    sm = Model(f"{model.name}_cycles", G, names, {**model.params, **section},
               domain=lambda u, p: u[-1],
               guess=tuple(float(g) for g in guess), time=model.time,
               description=f"shooting residual of the cycles of {model.name}")
    sm.base_model = model
    sm.shooting = {"n": n, "segments": segments, "steps": seg_steps, "x_ref": x_ref,
                   "v_ref": v_ref, "method": method, "section": (xs_names, vs_names),
                   "winding": winding}
    sm.codim2 = _curve_tests(sm)
    return sm


#: Shooting models kept for reuse by :func:`cached_shooting_model`, at most
#: :data:`_MODELS_MAX`, the oldest dropped first.
_MODELS: dict = {}
_MODELS_MAX = 32


def cached_shooting_model(model: Model, param: str, x_ref, v_ref, steps: int, segments: int,
                          method: str, winding=None) -> Model:
    """:func:`shooting_model`, the same object for the same model, parameter,
    discretisation and winding. The section is a parameter of the shooting model (its
    defaults are those of the first call), so families, switches and curves with sections
    of their own share the model, and with it the programs compiled for it in the process:
    a second curve or family of the same model is not traced again."""
    winding = dict(winding or {})
    key = (model, param, int(steps), int(segments), method, tuple(sorted(winding.items())))
    hit = _MODELS.get(key)
    if hit is None:
        hit = shooting_model(model, param, x_ref, v_ref=v_ref, steps=steps, segments=segments,
                             method=method, winding=winding)
        if len(_MODELS) >= _MODELS_MAX:
            _MODELS.pop(next(iter(_MODELS)))
        _MODELS[key] = hit
    return hit


def _curve_tests(sm: Model) -> dict:
    """The codimension-two tests along curves of the shooting residual's folds (folds of
    cycles: :func:`jaxpursuit.cycles._levels.fold_tests`), and none along curves of its
    Hopf points, which are not cycle bifurcations."""
    from ._levels import fold_tests

    return {"fold": fold_tests(sm), "hopf": ()}


def _section_names(model: Model):
    """The shooting model's parameter names of the section's point and normal (one per
    state of ``model``, clear of its own names)."""
    taken = set(model.states) | set(model.params)
    pre = "section_"
    while any(k.startswith(pre) for k in taken):
        pre = "_" + pre
    return (tuple(f"{pre}x_{s}" for s in model.states),
            tuple(f"{pre}v_{s}" for s in model.states))


def section_params(sm: Model, x_ref, v_ref) -> dict:
    """The parameters of the shooting model ``sm`` that place its section through
    ``x_ref`` normal to ``v_ref`` (shapes ``(..., n)``: a batch of sections; the normal
    is scaled to unit length)."""
    xs_names, vs_names = sm.shooting["section"]
    x_ref = jnp.asarray(x_ref, jnp.float64)
    v_ref = jnp.asarray(v_ref, jnp.float64)
    v_ref = v_ref / jnp.linalg.norm(v_ref, axis=-1, keepdims=True)
    return {**{k: x_ref[..., i] for i, k in enumerate(xs_names)},
            **{k: v_ref[..., i] for i, k in enumerate(vs_names)}}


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
    return segments_product(Js)


def segments_product(Js):
    """The monodromy matrix from the segments' Jacobians ``(m, n, n)``, in order."""
    M = jnp.eye(Js.shape[-1])
    for i in range(Js.shape[0]):
        M = Js[i] @ M
    return M


def monodromy_of_jacobian(sm: Model, J):
    """The monodromy matrix from the Jacobian ``J`` of the shooting residual (its rows
    and columns of the shooting points): with one segment its first block is
    ``M - I``; with ``m`` segments the diagonal blocks are the segments' Jacobians
    (the next point enters with ``-I``), multiplied in order."""
    n, m, _ = _info(sm)
    if m == 1:
        return J[:n, :n] + jnp.eye(n)
    return segments_product(jnp.stack([J[i * n:(i + 1) * n, i * n:(i + 1) * n]
                                       for i in range(m)]))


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

