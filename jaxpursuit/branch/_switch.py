"""Branch switching at a simple branch point: the other branch's tangent from the
algebraic branching equation, and a first point on that branch.

At a simple branch point ``u*`` of ``F(u) = 0`` (``F : R^{n+1} -> R^n``, ``u = (x, p)``)
the Jacobian ``A = F_u(u*)`` has rank ``n - 1``: a two-dimensional kernel spanned by
``phi_1, phi_2`` and a one-dimensional left kernel ``psi``. Every branch through ``u*``
leaves it along a tangent ``t = a phi_1 + b phi_2`` whose coefficients solve the algebraic
branching equation (Keller; Seydel, *Practical Bifurcation and Stability Analysis*, sec.
5.6; Kuznetsov, *Elements of Applied Bifurcation Theory*, sec. 10.2)

    c_11 a^2 + 2 c_12 a b + c_22 b^2 = 0,     c_ij = psi . F_uu[phi_i, phi_j],

a quadratic form with two real root directions where ``c_12^2 > c_11 c_22`` (two branches
cross transversally). One of them is the branch already computed, the other is returned.
The first point on the new branch is the zero of ``F`` on the hyperplane
``t . (u - u*) = h`` (a pseudo-arclength step of length ``h`` along ``t``), found by Newton
from ``u* + h t``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .._compile import filter_jit
from ..models import ModelError
from ._context import _Ctx, _null_vector
from ._newton import newton
from ._problem import ContinuationProblem
from ._result import Settings

__all__ = ["switch_point", "other_tangent"]


@filter_jit
def _branching_data(prob: ContinuationProblem, p: dict, u, d):
    """``(A, s, kernel basis (2, n+1), psi, C, scale)`` at ``u``: the Jacobian, its
    singular values, the 2 x 2 matrix ``C`` of the branching equation, and the size of
    the Jacobian a little way along ``d`` (the scale its singular values are judged by:
    at a branch point of a scalar equation ``F_u`` vanishes altogether)."""
    ctx = _Ctx(prob, p, Settings())
    F = ctx.F
    A = jax.jacfwd(F)(u)
    h = 1e-3 * (1.0 + jnp.max(jnp.abs(u)))
    scale = jnp.maximum(jnp.max(jnp.abs(A)), jnp.max(jnp.abs(jax.jacfwd(F)(u + h * d))))
    Ufull, s, Vt = jnp.linalg.svd(A, full_matrices=True)
    K = Vt[-2:]
    psi = Ufull[:, -1]

    def d2(v, w):  # F_uu[v, w]
        return jax.jvp(lambda z: jax.jvp(F, (z,), (v,))[1], (u,), (w,))[1]

    C = jnp.array([[psi @ d2(K[i], K[j]) for j in range(2)] for i in range(2)])
    return A, s, K, psi, C, scale


def other_tangent(prob: ContinuationProblem, p: dict, u, direction):
    """The unit tangent of the branch through the branch point ``u`` that is not the one
    arriving along ``direction`` (a vector of ``R^{n+1}``: the known branch's tangent or
    a chord of it).

    Arguments:
        prob: the continuation problem.
        p: the model's full parameter dictionary.
        u: the branch point ``(x, p)``.
        direction: the known branch's direction at ``u``.

    Returns:
        ``(t, info)``: the tangent (unoriented) and a dict with the branching equation's
        matrix ``C``, its discriminant and the two smallest singular values of ``F_u``.

    Raises:
        ModelError: where the point is no simple branch point with two real branches.
    """
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    A, s, K, psi, C, scale = (np.asarray(z) for z in _branching_data(
        prob, p, jnp.asarray(u, jnp.float64), jnp.asarray(d)))
    scale = float(scale) or 1.0
    info = {"C": C, "discriminant": float(C[0, 1] ** 2 - C[0, 0] * C[1, 1]),
            "singular_values": s[-2:] / scale if s.size > 1 else s / scale}
    if s[-1] / scale > 1e-6:
        raise ModelError(f"F_u has full rank here (smallest singular value {s[-1] / scale:.2g} "
                         "relative): not a branch point")
    if s.size > 1 and s[-2] / scale < 1e-6:
        raise ModelError("F_u has a kernel of dimension three or more here: not a simple "
                         "branch point (try a point refined more closely, or another event)")
    mu, E = np.linalg.eigh(0.5 * (C + C.T))
    cs = float(np.max(np.abs(C))) or 1.0
    if not (mu[0] < -1e-9 * cs and mu[1] > 1e-9 * cs):
        if abs(mu[0]) <= 1e-9 * cs and abs(mu[1]) <= 1e-9 * cs:
            raise ModelError("the branching equation vanishes identically here (a degenerate "
                             "branch point): the second derivatives do not decide the "
                             "directions")
        raise ModelError("the branching equation has no two real roots here (an isolated "
                         "solution, or a branch point of higher order): no other branch "
                         "to switch to")
    # mu_0 a'^2 + mu_1 b'^2 = 0 in the eigenbasis: a'/b' = +- sqrt(-mu_1 / mu_0)
    roots = [np.sqrt(mu[1]) * E[:, 0] + sg * np.sqrt(-mu[0]) * E[:, 1] for sg in (1.0, -1.0)]
    tangents = [K.T @ r for r in roots]
    tangents = [t / np.linalg.norm(t) for t in tangents]
    cos = [abs(float(t @ d)) for t in tangents]
    info["cos_known"] = max(cos)
    info["cos_other"] = min(cos)
    return tangents[int(np.argmin(cos))], info


@filter_jit
def _first_point(prob: ContinuationProblem, p: dict, st: Settings, u_star, t, h):
    ctx = _Ctx(prob, p, st)

    def G(v):
        return jnp.concatenate([ctx.F(v), (jnp.dot(t, v - u_star) - h)[None]])

    v, conv, _ = newton(G, u_star + h * t, st.newton_tol, st.max_newton)
    tv = _null_vector(jax.jacfwd(ctx.F)(v))
    return v, conv, tv


def switch_point(prob: ContinuationProblem, p: dict, st: Settings, event: dict, stop,
                 direction):
    """A first point on the other branch through the branch point ``event``.

    Arguments:
        prob, p, st: the problem, full parameters and settings (``st.ds`` is the distance
            from the branch point along the new tangent).
        event: a ``branch_point`` event dict (from :meth:`Branch.event_list`).
        stop: the parameter value the new branch heads for.
        direction: ``1`` (towards ``stop``), ``-1`` (away from it) or ``"both"``.

    Returns:
        ``(value, x, engine_direction, info)``: the parameter and state of the first point,
        the direction argument that continues it away from the branch point (``"both"``
        kept), and the branching data.
    """
    n = prob.model.n
    if event.get("kind") != "branch_point":
        raise ModelError(f"branch switching starts at a 'branch_point' event, got kind "
                         f"{event.get('kind')!r}")
    if event.get("param_name", prob.param) != prob.param:
        raise ModelError(f"the event is on a branch in {event['param_name']!r}, not in "
                         f"{prob.param!r}")
    if "direction" not in event:
        raise ModelError("the event has no 'direction' (the known branch's chord): take it "
                         "from Branch.event_list()")
    x = prob.model.state_vector(event["state"])
    u_star = np.concatenate([np.asarray(x, float), [float(event["param"])]])
    t, info = other_tangent(prob, p, u_star, event["direction"])
    lam = u_star[n]
    stop = float(stop)
    # orientation: towards stop in the parameter; where the new branch is perpendicular to
    # the parameter axis (a pitchfork), towards its largest state component's positive side
    if abs(t[n]) > 1e-8 and stop != lam:
        t = t * np.sign(t[n] * (stop - lam))
    else:
        big = int(np.argmax(np.abs(t[:n])))
        t = t * np.sign(t[big])
    if direction == -1:
        t = -t
    h = float(st.ds)
    v, conv, tv = (np.asarray(z) for z in _first_point(prob, p, st, jnp.asarray(u_star),
                                                        jnp.asarray(t), h))
    if not bool(conv) or not np.all(np.isfinite(v)):
        raise ModelError(f"no point of the other branch found at distance ds = {h:g} from "
                         "the branch point: try a smaller Settings(ds=...)")
    if np.linalg.norm(v - u_star) < 0.1 * h:
        raise ModelError("the corrector fell back onto the branch point: try another ds")
    tv = tv * np.sign(tv @ (v - u_star))  # along the new branch, away from the point
    if direction == "both":
        eng = "both"
    elif abs(tv[n]) > 1e-10:  # the engine orients its first tangent as in _engine._start does
        eng = int(np.sign(tv[n]) * (np.sign(stop - v[n]) or 1.0))
    else:
        eng = int(np.sign(tv[int(np.argmax(np.abs(tv)))])) or 1
    info.update(tangent=t, first_point=v)
    return float(v[n]), v[:n], eng, info
