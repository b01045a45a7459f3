"""Events of a branch: the sign changes of the stored test functions, bracketed between
consecutive points, each refined by a bounded Illinois (secant/bisection) iteration whose
candidates are Newton-corrected onto the branch. All detectors share one refinement loop
over a lane's candidates in order along the branch (the test of each is selected by data):
one corrector in the compiled program instead of one per detector."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jax import lax

from .._bracket import illinois_update, secant_point
from ..linalg import eigvals
from ._context import _Ctx
from ._detectors import (
    C_DOM,
    C_HOPF,
    C_LEV,
    C_TYPE,
    K_BOUNDARY,
    K_HOPF,
    K_LEVEL,
    K_STAB,
    Intervals,
)
from ._result import Events


def _refine(ctx, u0, t0, u1, test_fn, bisect, max_iter, regular=False, f_hi=None,
            certify=None, jacobian=True):
    """Illinois (secant/bisection) iteration on ``test_fn(u, A)`` (``A = F_u`` at ``u``)
    along the branch between ``u0`` (tangent ``t0``) and ``u1`` (one traced loop whose body
    is the whole iteration: long by design); candidates are Newton-corrected onto the
    branch. ``f_hi`` replaces the test at ``u1`` (for an exit point that is not on the
    branch).

    The test at the bracket's ends is evaluated by the first two passes of the same loop,
    and with ``jacobian`` (static) the corrector returns ``F_u`` at its point
    (:func:`newton` with ``jacobian``), from which the test and the tangent at the refined
    point are taken: the compiled program holds one copy of the test and one of the
    Jacobian, where separate evaluations before and after the loop would each be another.
    Without it (a test that needs no Jacobian, such as the end point's) ``A`` is ``None``
    and the tangent is computed once after the loop: one more copy in the program, but no
    Jacobian per iteration at run time.

    ``certify`` (a bool, traced; ``test_fn`` then returns ``(value, err)``): where true,
    the loop evaluates the test twice more once it has converged, at ``v -+ h c`` with
    ``v`` the refined point, ``c = (u1 - u0) / s1`` the bracket's chord scaled so that
    ``t0 . c = 1`` and ``h`` the larger of four refinement tolerances and ``1e-8``
    (relative to the bracket), and the result is converged only where the test has
    opposite signs there, each larger than its rounding-error bound ``err`` (the test at
    ``-+ h`` without its shift, see :meth:`_Ctx.type_test`). Where rounding hides the sign
    over a wider interval (zeros that coincide or nearly so, a test that vanishes to
    higher order) the point is not separated from its neighbours. These evaluations are
    iterations of the same loop too, and the time they take overlaps the refinement of the
    other lanes under vmap.

    Returns ``(u, t, converged, iterations, test value, F_u at u)``.
    """
    bisect = jnp.asarray(bisect, bool)
    s1 = jnp.dot(t0, u1 - u0)
    s1 = jnp.where(s1 > 0, s1, jnp.sqrt(jnp.sum((u1 - u0) ** 2)))
    cert = certify is not None
    if cert:
        certify = jnp.asarray(certify, bool)
        fn = test_fn
    else:
        def fn(w, A):
            return test_fn(w, A), jnp.zeros(())

    tol = ctx.s.refine_tol * (1.0 + jnp.abs(s1))
    h = jnp.maximum(4.0 * ctx.s.refine_tol, 1e-8) * (1.0 + jnp.abs(s1))
    # phase -2, -1: the test at u0 and at u1 (no Newton iteration: they are branch
    # points); 0: refining; 1, 2: the certification's evaluations at s_v - h, s_v + h;
    # 3: done

    def cond(c):
        it, done, phase = c[8], c[9], c[12]
        return ((it < max_iter) | (phase != 0)) & ~done

    def body(c):
        (s_lo, f_lo, s_hi, f_hi_c, side, v_prev, conv_prev, fv_prev, it, done_prev, s_last,
         small_prev, phase, s_v, raws, errs, A_prev, f_ends) = c
        ref, pre = phase == 0, phase < 0
        s_sec, ok = secant_point(s_lo, s_hi, f_lo, f_hi_c)
        s = jnp.where(bisect, 0.5 * (s_lo + s_hi), s_sec)
        # the points that are not corrected onto the branch: the bracket's ends, and the
        # certification's (off it by h times the chord's angle to the branch, far below
        # the distance h that they certify); no Newton iteration in those steps, nor in a
        # lane that is done (under vmap the body runs for every lane until all are done)
        w = jnp.where(phase == -2, u0, jnp.where(
            phase == -1, u1, v_prev + (jnp.where(phase == 1, -h, h) / s1) * (u1 - u0)))
        guess = jnp.where(ref, u0 + (s / s1) * (u1 - u0), w)
        cx = _Ctx(ctx.prob, ctx.p, eqx.tree_at(
            lambda z: z.max_newton, ctx.s,
            jnp.where(ref & ~done_prev, ctx.s.max_newton, 0).astype(jnp.int32)))
        if jacobian:
            v, conv, _, A = cx.correct(u0, t0, s, guess, regular, jacobian=True)
        else:
            (v, conv, _), A = cx.correct(u0, t0, s, guess, regular), None
        v = jnp.where(ref, v, w)
        fv, err = fn(v, A)
        if f_hi is not None:  # the exit point's value replaces the test at u1
            fv = jnp.where(phase == -1, f_hi, fv)
        f_ends = jnp.where(jnp.arange(2) == phase + 2, fv, f_ends)
        s_lo_new, s_hi_new, f_lo_new, f_hi_new, side_new = illinois_update(
            s_lo, s_hi, f_lo, f_hi_c, side, s, fv)
        # converged: the bracket is closed, or a secant step (superlinear) moved less than
        # the tolerance; bisection steps only close the bracket
        small_step = ~bisect & ok & (jnp.abs(s - s_last) <= tol)
        done = ((s_hi_new - s_lo_new <= tol) | (fv == 0) | small_step | ~conv
                | ~jnp.isfinite(fv))
        # the certification's values: the test without its shift (see _Ctx.type_test)
        raw = fv - err if ctx.n <= 3 else fv
        at = jnp.arange(2) == phase - 1
        raws, errs = jnp.where(at, raw, raws), jnp.where(at, err, errs)
        if cert:
            nxt = jnp.where(ref, jnp.where(done & certify, 1, 0), phase + 1)
            fin = jnp.where(ref, done & ~certify, phase == 2)
        else:
            nxt, fin = jnp.where(pre, phase + 1, phase), done & ~pre
        # the ends' values start the bracket; u1 is the result until a step is taken
        at_u1 = phase == -1

        def keep(new, old):
            return jnp.where(ref, new, old)

        return (keep(s_lo_new, s_lo), jnp.where(phase == -2, fv, keep(f_lo_new, f_lo)),
                keep(s_hi_new, s_hi), jnp.where(at_u1, fv, keep(f_hi_new, f_hi_c)),
                keep(side_new, side), keep(v, v_prev), keep(conv, conv_prev),
                jnp.where(at_u1, fv, keep(fv, fv_prev)), it + jnp.where(pre, 0, 1), fin,
                keep(s, s_last), keep(small_step, small_prev), nxt.astype(jnp.int32),
                keep(s, s_v), raws, errs,
                A_prev if A is None else jnp.where(ref | at_u1, A, A_prev), f_ends)

    n = ctx.n
    zero = jnp.zeros(())
    init = (zero, zero, s1, zero, jnp.zeros((), jnp.int32), u1, jnp.ones((), bool), zero,
            jnp.zeros((), jnp.int32), jnp.zeros((), bool), s1, jnp.zeros((), bool),
            jnp.full((), -2, jnp.int32), s1, jnp.zeros(2), jnp.zeros(2),
            jnp.zeros((n, n + 1)), jnp.zeros(2))
    (s_lo, _, s_hi, _, _, v, conv, fv, it, _, _, small, phase, _, raws,
     errs, A, f_ends) = lax.while_loop(cond, body, init)
    not_pole = jnp.abs(fv) <= jnp.max(jnp.abs(f_ends))
    converged = (conv & ((s_hi - s_lo <= tol) | (fv == 0) | small) & not_pole
                 & jnp.isfinite(fv))
    if cert:
        sure = (raws[0] * raws[1] < 0) & jnp.all(jnp.abs(raws) > errs) & (phase == 3)
        converged = converged & (~certify | sure)
        it = it - jnp.where(phase == 3, 2, 0)  # the refinement's own iterations
    if jacobian:
        t, _ = ctx.orient(A, t0)
    else:
        t, A, _ = ctx.tangent(v, t0, regular)
    return v, t, converged, it, fv, A


def _check_critical(kind0, kind, conv, lam):
    """The refined point of a Hopf or stability-change detector must have an eigenvalue
    on the imaginary axis. Both are refined on the real part closest to zero, which also
    jumps (from ``-s`` to ``+s``) where two real eigenvalues ``+-s`` are equally close to
    zero: a neutral saddle, where the Hopf test vanishes too. When a fold lies in the same
    step (the unstable count changes there), the bracket may close on that jump instead of
    a crossing. Such a Hopf point is dropped (it is a neutral saddle: no pair ``+-i w``),
    and such a stability change is reported as not converged (it lies at the fold)."""
    re, im = jnp.real(lam), jnp.imag(lam)
    j = jnp.argmin(jnp.abs(re))
    scale = 1.0 + jnp.max(jnp.abs(lam))
    on_axis = jnp.abs(re[j]) <= _AXIS_TOL * scale
    pair = jnp.abs(im[j]) > 1e-10 * scale
    kind = jnp.where((kind0 == K_HOPF) & ~(on_axis & pair), 0, kind)
    conv = jnp.where(kind0 == K_STAB, conv & on_axis, conv)
    return kind, conv


#: How close to the imaginary axis (relative to ``1 + max |lambda|``) the critical
#: eigenvalue of a refined Hopf point or stability change must be (refined points reach
#: 1e-12; a neutral saddle's jump is at the saddle's eigenvalue, far from zero).
_AXIS_TOL = 1e-6


def _intervals(prob, st, buf, count, L, bnd_end) -> Intervals:
    """What the detectors read about each interval between consecutive points."""
    n, S = prob.model.n, st.max_steps
    TV, NU = buf.TV, buf.NU
    a, b = TV[:-1], TV[1:]
    idx = jnp.arange(S - 1)
    pair = idx + 1 < count
    fin = jnp.isfinite(a) & jnp.isfinite(b)
    sc = ((a < 0) != (b < 0)) & fin & pair[:, None]
    same_side = ((a[:, C_DOM] < 0) == (b[:, C_DOM] < 0)) & (
        jnp.minimum(jnp.abs(a[:, C_DOM]), jnp.abs(b[:, C_DOM])) >= st.boundary)
    nu_a, nu_b = NU[:-1], NU[1:]
    eig_ok = same_side & (nu_a >= 0) & (nu_b >= 0) & pair & fin[:, C_HOPF] & fin[:, C_TYPE]
    # a type change: the number of complex pairs changes (n <= 3: the type test changes
    # sign, which it does only there; n > 3: the stored counts differ)
    if n <= 3:
        ch_type = sc[:, C_TYPE]
    else:
        ch_type = (a[:, C_TYPE] != b[:, C_TYPE]) & fin[:, C_TYPE]
    cg = slice(C_LEV, C_LEV + L)
    # at a singular end point the end-of-branch check reports the levels reached there
    # (refining onto r = 0 on the original field would be ill-conditioned)
    last = (idx + 2 == count)[:, None]
    level_end = bnd_end & last & (jnp.abs(TV[jnp.maximum(count - 1, 0), cg]) <= st.touch_tol)
    small = jnp.minimum(jnp.abs(a[:, cg]), jnp.abs(b[:, cg])) < 1e-2
    return Intervals(sc=sc, eig_ok=eig_ok, dstab=nu_a != nu_b, ch_type=ch_type,
                     level_end=level_end, level_small=small, last_at_boundary=bnd_end & last,
                     n_levels=L)


def _test_function(prob, dets, tests):
    """The test of detector ``d`` (data) at ``v``: under vmap a switch would evaluate every
    branch anyway, so the tests the detectors need are computed once (sharing the tangent
    and the Jacobian) and the one of ``d`` is selected."""
    n = prob.model.n

    def test(c, v, t0, d, jl, ref, A):
        """The test of detector ``d`` at ``v``, where the continued field's Jacobian is
        ``A`` (from the corrector: see :func:`_refine`)."""
        out = {}
        if tests & {"fold", "bp", "touch"}:
            t, bp = c.orient(A, t0)
            out.update(fold=t[n], bp=bp)
        if tests & {"crit", "type"}:
            J = c.jac_orig(v, A)
            lam = eigvals(J)
        if "crit" in tests:
            re = jnp.real(lam)
            out["crit"] = re[jnp.argmin(jnp.abs(re))]
        if "type" in tests:
            out["type"], err = c.type_test(J, lam, ref)
        if "dom" in tests:
            out["dom"] = c.domain(v)
        jl0 = jnp.maximum(jl, 0)
        if "lev" in tests:
            out["lev"] = jnp.stack(c.levels(v, A))[jl0]
        if "touch" in tests:
            out["touch"] = jnp.stack(c.level_slopes(v, t))[jl0]
        vals = jnp.stack([jnp.asarray(out[dt[1]], jnp.float64) for dt in dets])
        if "type" in tests:  # with the type test's error bound (the certification's)
            return vals[d], err
        return vals[d]

    return test


def _refine_candidates(prob, ctx, st, buf, dets, tests, test, empty, L):
    """The candidates of every detector refined in one loop: in order along the branch
    (then detector order, then level), the first ``E`` of them."""
    n, model, TV = prob.model.n, prob.model, buf.TV
    E = empty.kind.shape[0]
    # columns of M: the detectors' widths side by side; per column its detector and level
    # index
    M = jnp.concatenate([d[2] for d in dets], axis=1)
    W = M.shape[1]
    col_det = jnp.array([k for k, d in enumerate(dets) for _ in range(d[2].shape[1])],
                        jnp.int32)
    col_lev = jnp.array([j if d[1] in ("lev", "touch") else -1 for d in dets
                         for j in range(d[2].shape[1])], jnp.int32)
    kinds = jnp.array([d[0] for d in dets], jnp.int32)
    type_det = jnp.array([d[1] == "type" for d in dets])
    flat = M.reshape(-1)
    found = jnp.nonzero(flat, size=E, fill_value=0)[0].astype(jnp.int32)
    n_d = jnp.minimum(jnp.sum(flat), E).astype(jnp.int32)

    def refine_one(k, carry):
        ev, n_it = carry
        step, col = found[k] // W, found[k] % W
        d, jl = col_det[col], col_lev[col]
        kind0 = kinds[d]
        u0, t0, u1 = buf.U[step], buf.T[step], buf.U[step + 1]
        # the type test, n > 3: relative to the pair count on the bracket's complex side
        ref = jnp.maximum(TV[step, C_TYPE], TV[step + 1, C_TYPE]).astype(jnp.int32) \
            if n > 3 else None
        v, t, conv, it, _, A = _refine(
            ctx, u0, t0, u1, lambda w, A: test(ctx, w, t0, d, jl, ref, A),
            type_det[d] & (model.n > 3), st.refine_iters,
            certify=type_det[d] if "type" in tests else None)
        if prob.spectral:
            lam = eigvals(ctx.jac_orig(v, A))
        else:
            lam = jnp.full((n,), jnp.nan * (1 + 1j))
        kind = jnp.abs(kind0)
        if prob.spectral:
            kind, conv = _check_critical(kind0, kind, conv, lam)
        lam = jnp.where(jnp.abs(ctx.domain(v)) < st.boundary, jnp.nan * (1 + 1j), lam)
        if any(lev.touch for lev in prob.levels):
            # a touch counts only where the level is (nearly) reached
            g = jnp.stack(ctx.levels(v, A))[jnp.maximum(jl, 0)]
            kind = jnp.where((kind0 < 0) & (jnp.abs(g) > st.touch_tol), 0, kind)
        ev = Events(
            kind=ev.kind.at[k].set(kind), param=ev.param.at[k].set(v[n]),
            x=ev.x.at[k].set(v[:n]), eigvals=ev.eigvals.at[k].set(lam),
            bracket=ev.bracket.at[k].set(jnp.stack([u0[n], u1[n]])),
            converged=ev.converged.at[k].set(conv),
            level=ev.level.at[k].set(jl),
            step=ev.step.at[k].set(step), count=ev.count,
        )
        return ev, n_it + it

    ev, n_ref = lax.fori_loop(0, n_d, refine_one, (empty, jnp.zeros((), jnp.int32)))
    return ev, n_ref


def _end_events(prob, ctx, st, buf, ev, n_found, count, bnd_end, u_f, lam_f):
    """The end-of-branch events after the ``n_found`` refined ones: the singular boundary,
    and the levels reached exactly there."""
    n, E = prob.model.n, ev.kind.shape[0]
    extra = [(K_BOUNDARY, -1, bnd_end)]
    x_f = u_f[:n]
    for jl in range(len(prob.levels)):
        # the levels at the end point, stored with it (it is the last point where bnd_end)
        g = jnp.abs(buf.TV[jnp.maximum(count - 1, 0), C_LEV + jl])
        dup = jnp.any((ev.kind == K_LEVEL) & (ev.level == jl)
                      & (jnp.abs(ev.param - u_f[n]) <= 1e-9 * (1 + jnp.abs(u_f[n]))))
        extra.append((K_LEVEL, jl, bnd_end & (g <= st.touch_tol) & ~dup))
    last = count - 1
    for kind, jl, flag in extra:
        slot = jnp.minimum(n_found, E - 1)
        put = flag & (n_found < E)
        ev = Events(
            kind=ev.kind.at[slot].set(jnp.where(put, kind, ev.kind[slot])),
            param=ev.param.at[slot].set(jnp.where(put, u_f[n], ev.param[slot])),
            x=ev.x.at[slot].set(jnp.where(put, x_f, ev.x[slot])),
            eigvals=ev.eigvals.at[slot].set(jnp.where(put, lam_f, ev.eigvals[slot])),
            bracket=ev.bracket.at[slot].set(
                jnp.where(put, jnp.stack([buf.U[jnp.maximum(last - 1, 0), n], u_f[n]]),
                          ev.bracket[slot])),
            converged=ev.converged.at[slot].set(jnp.where(put, True, ev.converged[slot])),
            level=ev.level.at[slot].set(jnp.where(put, jl, ev.level[slot])),
            step=ev.step.at[slot].set(jnp.where(put, last, ev.step[slot])),
            count=ev.count,
        )
        n_found = n_found + put.astype(n_found.dtype)
    return ev


def _events(prob, ctx, st, buf, count, E, L, status, bnd_end, u_f, lam_f):
    """The refined events of a lane: every candidate of every detector through one shared
    refinement loop, then the end-of-branch events, compacted in order."""
    n = prob.model.n
    iv = _intervals(prob, st, buf, count, L, bnd_end)
    # (kind code, test, mask over the intervals (S - 1, width)) of each detector that runs
    dets = [(d.kind, d.test, d.mask(iv)) for d in prob.detectors]
    tests = {d[1] for d in dets}
    test = _test_function(prob, dets, tests)

    empty = Events(
        kind=jnp.zeros((E,), jnp.int32), param=jnp.full((E,), jnp.nan),
        x=jnp.full((E, n), jnp.nan), eigvals=jnp.full((E, n), jnp.nan + 0j),
        bracket=jnp.full((E, 2), jnp.nan), converged=jnp.zeros((E,), bool),
        level=jnp.full((E,), -1, jnp.int32), step=jnp.full((E,), -1, jnp.int32),
        count=jnp.zeros((), jnp.int32),
    )
    if not dets:
        ev, n_ref = empty, jnp.zeros((), jnp.int32)
    else:
        ev, n_ref = _refine_candidates(prob, ctx, st, buf, dets, tests, test, empty, L)
    # rejected touches (kind 0) out, order kept
    order = jnp.argsort(ev.kind <= 0, stable=True)
    ev = jax.tree.map(lambda z: z[order] if z.ndim else z, ev)
    n_found = jnp.sum(ev.kind > 0).astype(jnp.int32)

    ev = _end_events(prob, ctx, st, buf, ev, n_found, count, bnd_end, u_f, lam_f)
    # compact: drop rejected (kind 0) slots, keep order
    valid = ev.kind > 0
    order = jnp.argsort(~valid, stable=True)
    ev = jax.tree.map(lambda z: z[order] if z.ndim else z, ev)
    ev = eqx.tree_at(lambda e: e.count, ev, jnp.sum(valid).astype(jnp.int32))
    return ev, n_ref

