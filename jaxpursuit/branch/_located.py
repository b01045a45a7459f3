"""Events of a branch located from seeds, without continuing the branch.

Where the events of a neighbouring branch are known (a grid point next to this one), each
event of this branch is the root of a small system near them: the singular end point
solves ``[f_regular(x, lam); domain(x, lam)] = 0`` and a level event ``[F(x, lam);
g(x, lam)] = 0``, both by the one Newton method from the seeded point; the type change is
refined by the branch's own refinement loop (:func:`_refine`, with its certification of the
sign change) on a bracket in the parameter whose end points are equilibria. Each is the
same root that the branch's refinement converges to, so the values agree to the
refinement tolerance; whether it is the event the branch would have found is decided by
the caller (the seeds' bracket, the neighbours' event structure).
"""

from __future__ import annotations

import jax.numpy as jnp

from ..linalg import eigvals
from ._context import _Ctx
from ._detect import _refine
from ._newton import newton, value_and_jacobian
from ._problem import ContinuationProblem
from ._result import Settings

__all__ = ["locate_events"]


def locate_events(problem: ContinuationProblem, p: dict, settings: Settings, engage: int,
                  seed: dict) -> dict:
    """One lane's sweep events located from seeds (traced; ``vmap`` it over lanes).

    (One traced function on purpose: the certificate needs every located event's state,
    bracket and Newton result at once; it reads top to bottom as the method's steps.)

    Arguments:
        problem: the branch's problem (its levels hold the engagement level, if any).
        p: the lane's parameters (the continuation parameter's value is ignored).
        settings: Newton tolerance and iterations, refinement tolerance and iterations.
        engage: the index of the engagement level, or ``-1``: the singular end point.
        seed: ``start``, ``stop`` (the branch's range); ``at_boundary`` (whether the
            branch ends at the singular boundary) and ``u_end`` (the seeded end point
            there); ``u_eng`` (the seeded engagement point ``(x, lam)``) and ``at_end``
            (with a level: whether it is reached at that end point, where the level is
            then checked); ``type_rho``, ``type_rho_lo``, ``type_rho_hi`` (the seeded
            type change and a bracket of it, as fractions of the way from the end of the
            branch to its start, inside ``(0, 1]``; NaN where there is none) and
            ``x_type`` (the seeded state there); ``x_rec`` (``(R, n)`` seeded states at
            the recorded values ``rec_values`` ``(R,)``, values of the continuation
            parameter).

    Returns:
        ``end`` (the parameter where the branch ends), ``u_end`` (the singular end
        point, where there is one), ``end_converged``, ``u_eng``,
        ``eng_converged``, ``u_type``, ``type_converged`` (the refinement
        converged, certified, on a bracket whose ends are equilibria with opposite test
        signs), ``u_rec`` ``(R, n + 1)``,
        ``rec_converged``, ``rec_eigvals`` ``(R, n)`` and ``newton_iterations``.
    """
    model = problem.model
    n = model.n
    ctx = _Ctx(problem, p, settings)
    e = jnp.zeros(n + 1).at[n].set(1.0)
    tol, its = settings.newton_tol, settings.max_newton

    # the end of the branch: the singular end point where the branch ends there (an
    # engagement level reached there is reported at that point, as the branch does), else
    # the end of the parameter range
    regular = model.f_regular is not None and not problem.through_singular
    target = 0.0 if (regular or problem.through_singular) else settings.boundary

    def G_end(v):
        return jnp.concatenate([ctx.F(v, regular), (ctx.domain(v) - target)[None]])

    bnd = seed["at_boundary"]
    u_b, conv_b, it_e = newton(G_end, seed["u_end"], tol, its)
    end = jnp.where(bnd, u_b[n], seed["stop"])
    conv_end = ~bnd | conv_b
    if engage < 0:
        u_e, conv_e = u_b, conv_b & bnd
    else:
        lev = problem.levels[engage]
        at_end = seed["at_end"]

        def G(v):
            return jnp.concatenate([ctx.F(v), jnp.asarray(lev.fn(v[:n], ctx.q(v[n])),
                                                          jnp.float64)[None]])

        u_l, conv_l, it_l = newton(G, seed["u_eng"], tol, its)
        g_end = jnp.abs(lev.fn(u_b[:n], ctx.q(u_b[n])))
        u_e = jnp.where(at_end, u_b, u_l)
        conv_e = jnp.where(at_end, conv_b & bnd & (g_end <= settings.touch_tol), conv_l)
        it_e = it_e + it_l

    def at(lam, x, reg=False):
        """The equilibrium at the parameter value ``lam``, Newton from ``x`` (``reg``: on
        the desingularised field, regular near the singular boundary; its spurious zeros
        on the boundary are refused)."""
        u = jnp.concatenate([x, jnp.asarray(lam, jnp.float64)[None]])
        v, conv, it, A = ctx.correct(u, e, 0.0, u, reg, jacobian=True)
        return v, conv & (ctx.domain(v) >= settings.boundary), it, A

    def spectrum(v, A):
        """The original field's Jacobian and eigenvalues at ``v``, from ``A``, the
        Jacobian that the corrector returned there (the desingularised field's where
        ``regular``: then evaluated again)."""
        if regular:
            _, A = value_and_jacobian(ctx.F, v)
        J = ctx.jac_orig(v, A)
        return J, eigvals(J)

    # the type change as a fraction of the way from the end of the branch back to its
    # start (a smooth function of the grid point that the neighbours' values predict
    # better than the parameter value itself): its bracket in the parameter, sorted; one
    # that misses the root has no sign change and is not certified
    s0 = seed["start"]
    b0 = end + seed["type_rho_lo"] * (s0 - end)
    b1 = end + seed["type_rho_hi"] * (s0 - end)
    lo, hi = jnp.minimum(b0, b1), jnp.maximum(b0, b1)
    has = jnp.isfinite(lo) & jnp.isfinite(hi)
    # each end's Newton starts from the state on the line through the singular end point
    # and the seeded type-change state (near that point the states change fast)
    rc = seed["type_rho"]
    x_t = seed["x_type"]
    x_b = jnp.where(bnd, u_b[:n], x_t)

    def x_at(b):
        f = (b - end) / (rc * (s0 - end))
        return x_b + jnp.clip(f, 0.0, 2.0) * (x_t - x_b)

    # the type change may lie close to the singular end point: its equilibria are found
    # on the desingularised field, as the branch finds its end point
    u0, c0, i0, A0 = at(jnp.where(has, lo, end), x_at(lo), regular)
    u1, c1, i1, A1 = at(jnp.where(has, hi, end), x_at(hi), regular)
    J0, l0 = spectrum(u0, A0)
    J1, l1 = spectrum(u1, A1)
    # n > 3: the test relative to the pair count on the bracket's complex side
    ref = (jnp.maximum(ctx.type_column(J0, l0), ctx.type_column(J1, l1)).astype(jnp.int32)
           if n > 3 else None)
    f0, f1 = ctx.type_test(J0, l0, ref)[0], ctx.type_test(J1, l1, ref)[0]

    def test(v, A):
        J, lam = spectrum(v, A)
        return ctx.type_test(J, lam, ref)

    ends = has & c0 & c1 & ((f0 < 0) != (f1 < 0)) & (u1[n] > u0[n])
    # refined along the chord of the bracket, parametrised by arclength as on the branch
    # (the refinement tolerance is relative to the chord's length in the state and the
    # parameter, so a small parameter range is refined as finely as the branch does)
    d = u1 - u0
    chord = d / jnp.maximum(jnp.sqrt(jnp.sum(d * d)), 1e-300)
    u_t, _, conv_t, it_t, _, _ = _refine(ctx, u0, chord, u1, test, n > 3,
                                      jnp.where(ends, settings.refine_iters, 0),
                                      regular=regular, certify=jnp.asarray(True),
                                      jacobian=not regular)
    conv_t = conv_t & ends & (ctx.domain(u_t) >= settings.boundary)

    u_r, c_r, l_r, it_r = [], [], [], jnp.zeros((), jnp.int32)
    for j, x in enumerate(seed["x_rec"]):
        u, c, it, A = at(seed["rec_values"][j], x)
        lam = eigvals(ctx.jac_orig(u, A))
        u_r.append(u)
        c_r.append(c)
        l_r.append(jnp.where(jnp.abs(ctx.domain(u)) < settings.boundary, jnp.nan * (1 + 1j),
                             lam))
        it_r = it_r + it
    if u_r:
        U_r, C_r, L_r = jnp.stack(u_r), jnp.stack(c_r), jnp.stack(l_r)
    else:
        U_r = jnp.zeros((0, n + 1))
        C_r = jnp.zeros((0,), bool)
        L_r = jnp.zeros((0, n), jnp.complex128)
    return {"end": end, "u_end": u_b, "end_converged": conv_end, "u_eng": u_e,
            "eng_converged": conv_e, "u_type": u_t, "type_converged": conv_t,
            "u_rec": U_r, "rec_converged": C_r, "rec_eigvals": L_r,
            "newton_iterations": it_e + i0 + i1 + it_t + it_r}
