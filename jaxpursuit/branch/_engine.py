"""The compiled pseudo-arclength continuation: one ``lax`` loop per branch, vmappable.

Layout of one branch computation (all inside one jitted function):

1. start: Newton on ``[F(x, lam); lam - start]``, tangent from the cofactors of ``F_u``;
2. main loop (``lax.while_loop``): tangent predictor, Newton corrector on the bordered
   system ``[F(u); t.(u - u_i) - ds]``, step control (grow / shrink / angle), stop tests
   (parameter end, singular boundary, closed curve, step collapse, max steps); at each
   accepted point the tangent, eigenvalues, stability and a vector of test functions are
   stored in fixed-size buffers;
3. end point: refined exactly onto the parameter end or the singular boundary;
4. events: sign changes of the stored test functions, bracketed between consecutive points,
   each refined by a bounded Illinois (secant/bisection) iteration whose candidates are
   Newton-corrected onto the branch. All detectors share one refinement loop over a lane's
   candidates in order along the branch (the test of each is selected by data): one
   corrector in the compiled program instead of one per detector, and a lane's events
   cost the sum of their iterations, not the sum over detectors of the slowest lane's.
   Under ``vmap`` all lanes run the same number of iterations of each loop (lock-step);
   the per-lane counts are in ``stats``.
"""

from __future__ import annotations

import functools

import equinox as eqx
import jax
import jax.numpy as jnp
from jax import lax

from .._bracket import illinois_update, secant_point
from .._compile import jit
from ..linalg import cofactor_kernel, complex_pairs, det, eigvals, hopf_test, pair_test, solve_det
from ..models import Model, ModelError
from ..stability import classify
from ._levels import Level, parse_level
from ._newton import newton, value_and_jacobian
from ._result import (
    BOUNDARY,
    CLOSED_LOOP,
    MAX_STEPS,
    NONFINITE,
    NOT_RUN,
    REACHED_END,
    START_FAILED,
    STEP_COLLAPSE,
    Branch,
    Events,
    Settings,
)

__all__ = ["ContinuationProblem", "run_batch", "DETECTORS"]

RUNNING = -1
# columns of the per-point test vector
C_FOLD, C_BP, C_HOPF, C_TYPE, C_DOM, C_CRIT, C_LEV = range(7)
# event kind codes (see EVENT_KINDS)
K_FOLD, K_HOPF, K_BP, K_STAB, K_TYPE, K_LEVEL, K_BOUNDARY = 1, 2, 3, 4, 5, 6, 7


#: The event detectors of a branch (all run by default; see ``ContinuationProblem.detect``).
DETECTORS = frozenset({"fold", "hopf", "branch_point", "stability", "type", "levels"})


class ContinuationProblem(eqx.Module):
    """What to continue: a model, the parameter to vary, level functions to watch.

    Arguments:
        model: a :class:`jaxpursuit.Model`.
        param: the name of the continuation parameter.
        levels: level expressions (``"k=1"``), callables ``g(x, p)`` or :class:`Level`;
            ``None`` takes the model's own (``model.levels``).
        through_singular: continue on the model's desingularized field ``f_regular``
            (same zero set, smooth across ``r = 0``), so the branch passes the singular
            line as an ordinary fold; eigenvalues and stability are still those of the
            original field (undefined exactly on the line).
        detect: the event detectors to run (default all of :data:`DETECTORS`). Without
            ``"hopf"``, ``"stability"`` and ``"type"`` no eigenvalues are computed (the
            curves of :mod:`jaxpursuit.curves`, whose augmented Jacobian has no meaningful
            spectrum, run that way).
    """

    model: Model = eqx.field(static=True)
    param: str = eqx.field(static=True)
    levels: tuple = eqx.field(static=True)
    through_singular: bool = eqx.field(static=True)
    detect: frozenset = eqx.field(static=True)

    def __init__(self, model, param, levels=None, through_singular=False, detect=None):
        from ..models import get_model

        model = get_model(model)
        model.check_name(param)
        if through_singular and model.f_regular is None:
            raise ModelError(
                f"model {model.name!r} has no desingularized field f_regular, so it cannot "
                "be continued through its singular boundary; drop through_singular"
            )
        specs = model.levels if levels is None else tuple(levels)
        self.model = model
        self.param = param
        # the model's declared constraints are always watched, as level events by name
        cons = tuple(_constraint_level(model, name) for name in model.constraints)
        self.levels = tuple(parse_level(model, s) for s in specs) + cons
        self.through_singular = bool(through_singular)
        detect = DETECTORS if detect is None else frozenset(detect)
        unknown = detect - DETECTORS
        if unknown:
            raise ModelError(f"unknown detectors {sorted(unknown)}; choose from "
                             f"{sorted(DETECTORS)}")
        self.detect = frozenset(detect)

    @property
    def spectral(self) -> bool:
        """Whether eigenvalues are computed (some detector needs them)."""
        return bool(self.detect & {"hopf", "stability", "type"})


@functools.lru_cache(maxsize=256)
def _constraint_level(model, name):
    return Level(name, model.constraints[name])


class _Ctx:
    """The functions of one branch computation (closed over the parameters)."""

    def __init__(self, prob: ContinuationProblem, p: dict, settings: Settings):
        self.prob, self.p, self.s = prob, p, settings
        m = prob.model
        self.n = m.n
        self.field = m.f_regular if prob.through_singular else m.f

    def q(self, lam):
        q = dict(self.p)
        q[self.prob.param] = lam
        return q

    def F(self, u, regular=False):
        """The continued field (``regular``: the desingularized one; may be traced)."""
        m = self.prob.model
        x, q = u[: self.n], self.q(u[self.n])
        if isinstance(regular, bool):
            fld = m.f_regular if regular else self.field
            return jnp.asarray(fld(x, q), jnp.float64)
        a = jnp.asarray(m.f_regular(x, q), jnp.float64)
        b = jnp.asarray(self.field(x, q), jnp.float64)
        return jnp.where(regular, a, b)

    def domain(self, u):
        m = self.prob.model
        if m.domain is None:
            return jnp.ones((), jnp.float64)
        return jnp.asarray(m.domain(u[: self.n], self.q(u[self.n])), jnp.float64)

    def tangent(self, u, border, regular=False):
        """Unit tangent oriented along ``border``; ``F_u``; and the BP test det([F_u; t])
        (jitted with the problem static, like :meth:`correct`)."""
        if isinstance(regular, bool):
            return _tangent_s(self.prob, regular, self.p, self.s, u, border)
        return _tangent_t(self.prob, self.p, self.s, u, border, regular)

    def _tangent(self, u, border, regular):
        _, A = value_and_jacobian(lambda v: self.F(v, regular), u)
        M = jnp.concatenate([A, border[None, :]], axis=0)
        e = jnp.zeros(self.n + 1).at[self.n].set(1.0)
        tt, d = solve_det(M, e)
        nrm = jnp.sqrt(jnp.sum(tt * tt))
        t = tt / nrm
        c = jnp.dot(border, t)
        t = jnp.where(c < 0, -t, t)
        bp = d / jnp.abs(c)
        return t, A, bp

    def jac_orig(self, u, A):
        if not self.prob.through_singular:
            return A[:, : self.n]
        m = self.prob.model
        return jax.jacfwd(m.f)(u[: self.n], self.q(u[self.n]))

    def type_test(self, J, lam=None, pairs=None):
        """The type-change test and its rounding-error bound ``err`` (:func:`pair_test`):
        its sign changes only where a complex pair turns real. ``n <= 3``: shifted by
        ``err``, so that it is negative only where the pair is certain (a double real
        eigenvalue, the test zero to rounding, counts as real: no event where two real
        eigenvalues meet). ``n > 3``: relative to ``pairs`` complex pairs (the count on
        the complex side of a bracket)."""
        val, err = pair_test(J, lam, pairs, self.s.hyperbolic_rtol)
        if self.n <= 3:
            val = val + err
        return val, err

    def type_column(self, J, lam):
        """The per-point type column: the test itself for ``n <= 3`` (one pair at most: its
        sign is the count), the number of complex pairs for ``n > 3``."""
        if self.n <= 3:
            return self.type_test(J, lam)[0]
        return complex_pairs(lam, self.s.hyperbolic_rtol).astype(jnp.float64)

    def point(self, u, t, A, bp):
        """Eigenvalues, stability and the test vector at a branch point (jitted with the
        problem static, like :meth:`correct`)."""
        return _point(self.prob, self.p, self.s, u, t, A, bp)

    def _point(self, u, t, A, bp):
        dom = self.domain(u)
        x, q = u[: self.n], self.q(u[self.n])
        levs = [jnp.asarray(lev.fn(x, q), jnp.float64) for lev in self.prob.levels]
        dlevs = [jnp.asarray(g, jnp.float64) for g in self.level_slopes(u, t)]
        if not self.prob.spectral:  # no detector needs eigenvalues (curves)
            nan = jnp.full((), jnp.nan)
            tests = jnp.stack([t[self.n], bp, nan, nan, dom, nan] + levs + dlevs)
            lam = jnp.full((self.n,), jnp.nan * (1 + 1j))
            return lam, jnp.int32(-1), jnp.int32(8), tests
        J = self.jac_orig(u, A)
        lam = eigvals(J)
        # on (and numerically at) the singular line the original Jacobian is meaningless
        lam = jnp.where(jnp.abs(dom) < self.s.boundary, jnp.nan * (1 + 1j), lam)
        nu, ty = classify(lam, self.s.hyperbolic_rtol)
        re = jnp.real(lam)
        crit = re[jnp.argmin(jnp.abs(re))]  # real part closest to zero: stability crossings
        tests = jnp.stack([t[self.n], bp, hopf_test(J, lam), self.type_column(J, lam), dom, crit]
                          + levs + dlevs)
        return lam, nu, ty, tests

    def level_slopes(self, u, t):
        """Derivatives of the level functions along ``t`` (NaN for crossing-only levels)."""
        return [
            jax.jvp(lambda v, lev=lev: lev.fn(v[: self.n], self.q(v[self.n])), (u,), (t,))[1]
            if lev.touch else jnp.full((), jnp.nan)
            for lev in self.prob.levels
        ]

    def correct(self, u0, t0, s, guess, regular=False):
        """Newton onto the branch on the hyperplane ``t0.(u - u0) = s``.

        A jitted function of explicit arguments (the problem static), so that its many
        call sites (main loop, end point, every refinement loop) share one trace."""
        if isinstance(regular, bool):
            return _correct_s(self.prob, regular, self.p, self.s, u0, t0, s, guess)
        return _correct_t(self.prob, self.p, self.s, u0, t0, s, guess, regular)

    def _correct(self, u0, t0, s, guess, regular):
        def G(v):
            return jnp.concatenate([self.F(v, regular), jnp.dot(t0, v - u0)[None] - s])

        return newton(G, guess, self.s.newton_tol, self.s.max_newton)


@functools.partial(jit, static_argnums=(0,))
def _point(prob, p, st, u, t, A, bp):
    return _Ctx(prob, p, st)._point(u, t, A, bp)


@functools.partial(jit, static_argnums=(0, 1))
def _correct_s(prob, regular, p, st, u0, t0, s, guess):
    return _Ctx(prob, p, st)._correct(u0, t0, s, guess, regular)


@functools.partial(jit, static_argnums=(0,))
def _correct_t(prob, p, st, u0, t0, s, guess, regular):
    return _Ctx(prob, p, st)._correct(u0, t0, s, guess, regular)


@functools.partial(jit, static_argnums=(0, 1))
def _tangent_s(prob, regular, p, st, u, border):
    return _Ctx(prob, p, st)._tangent(u, border, regular)


@functools.partial(jit, static_argnums=(0,))
def _tangent_t(prob, p, st, u, border, regular):
    return _Ctx(prob, p, st)._tangent(u, border, regular)


def _null_vector(A):
    """The unit kernel of an ``n x (n+1)`` matrix (signed cofactors: works at folds)."""
    v = cofactor_kernel(A)
    return v / jnp.sqrt(jnp.sum(v * v))


def _refine(ctx, u0, t0, u1, test_fn, bisect, max_iter, regular=False, f_hi=None,
            certify=None):
    """Illinois (secant/bisection) iteration on ``test_fn(u)`` along the branch between
    ``u0`` (tangent ``t0``) and ``u1``; candidates are Newton-corrected onto the branch.
    ``f_hi`` replaces the test at ``u1`` (for an exit point that is not on the branch).

    ``certify`` (a bool, traced; ``test_fn`` then returns ``(value, err)``): where true,
    the loop evaluates the test twice more once it has converged, at ``v -+ h c`` with
    ``v`` the refined point, ``c = (u1 - u0) / s1`` the bracket's chord scaled so that
    ``t0 . c = 1`` and ``h`` the larger of four refinement tolerances and ``1e-8``
    (relative to the bracket), and the result is converged only where the test has
    opposite signs there, each larger than its rounding-error bound ``err`` (the test at
    ``-+ h`` without its shift, see :meth:`_Ctx.type_test`). Where rounding hides the sign
    over a wider interval (zeros that coincide or nearly so, a test that vanishes to
    higher order) the point is not separated from its neighbours. The two evaluations are
    iterations of the same loop, so the compiled program holds one copy of the test, and
    the time they take overlaps the refinement of the other lanes under vmap.

    Returns ``(u, t, converged, iterations, test value)``.
    """
    bisect = jnp.asarray(bisect, bool)
    s1 = jnp.dot(t0, u1 - u0)
    s1 = jnp.where(s1 > 0, s1, jnp.sqrt(jnp.sum((u1 - u0) ** 2)))
    cert = certify is not None
    if cert:
        certify = jnp.asarray(certify, bool)
        fn = test_fn
    else:
        def fn(w):
            return test_fn(w), jnp.zeros(())

    f_lo0 = fn(u0)[0]
    f_hi0 = fn(u1)[0] if f_hi is None else f_hi
    tol = ctx.s.refine_tol * (1.0 + jnp.abs(s1))
    h = jnp.maximum(4.0 * ctx.s.refine_tol, 1e-8) * (1.0 + jnp.abs(s1))
    # phase 0: refining; 1, 2: the certification's evaluations at s_v - h, s_v + h; 3: done

    def cond(c):
        it, done, phase = c[8], c[9], c[12]
        return ((it < max_iter) | (phase > 0)) & ~done

    def body(c):
        (s_lo, f_lo, s_hi, f_hi, side, v_prev, conv_prev, fv_prev, it, done_prev, s_last,
         small_prev, phase, s_v, raws, errs) = c
        ref = phase == 0
        s_sec, ok = secant_point(s_lo, s_hi, f_lo, f_hi)
        s = jnp.where(bisect, 0.5 * (s_lo + s_hi), s_sec)
        guess = u0 + (s / s1) * (u1 - u0)
        if cert:
            # the certification's points are not corrected onto the branch (they are off it
            # by h times the chord's angle to the branch, far below the distance h that
            # they certify): no Newton iteration in those steps, nor in a lane that is
            # done (under vmap the body runs for every lane until all are done)
            cx = _Ctx(ctx.prob, ctx.p, eqx.tree_at(
                lambda z: z.max_newton, ctx.s,
                jnp.where(ref & ~done_prev, ctx.s.max_newton, 0).astype(jnp.int32)))
            v, conv, _ = cx.correct(u0, t0, s, guess, regular)
            w = v_prev + (jnp.where(phase == 1, -h, h) / s1) * (u1 - u0)
            v = jnp.where(ref, v, w)
        else:
            v, conv, _ = ctx.correct(u0, t0, s, guess, regular)
        fv, err = fn(v)
        s_lo_new, s_hi_new, f_lo_new, f_hi_new, side_new = illinois_update(
            s_lo, s_hi, f_lo, f_hi, side, s, fv)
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
            nxt, fin = phase, done

        def keep(new, old):
            return jnp.where(ref, new, old)

        return (keep(s_lo_new, s_lo), keep(f_lo_new, f_lo), keep(s_hi_new, s_hi),
                keep(f_hi_new, f_hi), keep(side_new, side), keep(v, v_prev),
                keep(conv, conv_prev), keep(fv, fv_prev), it + 1, fin, keep(s, s_last),
                keep(small_step, small_prev), nxt.astype(jnp.int32), keep(s, s_v), raws, errs)

    init = (jnp.zeros(()), f_lo0, s1, f_hi0, jnp.zeros((), jnp.int32), u1, jnp.ones((), bool),
            f_hi0, jnp.zeros((), jnp.int32), jnp.zeros((), bool), s1, jnp.zeros((), bool),
            jnp.zeros((), jnp.int32), s1, jnp.zeros(2), jnp.zeros(2))
    (s_lo, _, s_hi, _, _, v, conv, fv, it, _, _, small, phase, _, raws,
     errs) = lax.while_loop(cond, body, init)
    not_pole = jnp.abs(fv) <= jnp.maximum(jnp.abs(f_lo0), jnp.abs(f_hi0))
    converged = (conv & ((s_hi - s_lo <= tol) | (fv == 0) | small) & not_pole
                 & jnp.isfinite(fv))
    if cert:
        sure = (raws[0] * raws[1] < 0) & jnp.all(jnp.abs(raws) > errs) & (phase == 3)
        converged = converged & (~certify | sure)
        it = it - jnp.where(phase == 3, 2, 0)  # the refinement's own iterations
    t, _, _ = ctx.tangent(v, t0, regular)
    return v, t, converged, it, fv


TRACE_COUNT = [0]  # incremented each time a batch of branches is traced (tests: no recompiles)


def _wrap_fn(model):
    period = jnp.array([model.periodic.get(sn, 0.0) for sn in model.states] + [0.0])

    def wrap(d):  # differences modulo the periods of angle-like states
        safe = jnp.where(period > 0, period, 1.0)
        return jnp.where(period > 0, d - safe * jnp.round(d / safe), d)

    return wrap


def _start(prob, st, x0, p, start, stop, dir_sign, lo, hi):
    """One lane's start point: the state of the main loop and the first buffer row."""
    n = prob.model.n
    ctx = _Ctx(prob, p, st)
    u_init = jnp.concatenate([jnp.asarray(x0, jnp.float64), start[None]])

    def G0(v):
        return jnp.concatenate([ctx.F(v), (v[n] - start)[None]])

    u_s, conv0, it0 = newton(G0, u_init, st.newton_tol, st.max_newton)
    F0, A0 = value_and_jacobian(ctx.F, u_s)
    t_s = _null_vector(A0)
    want = dir_sign * jnp.where(stop != start, jnp.sign(stop - start), 1.0)
    big = jnp.argmax(jnp.abs(t_s))
    flip = jnp.where(jnp.abs(t_s[n]) > 1e-10, t_s[n] * want < 0, t_s[big] * dir_sign < 0)
    t_s = jnp.where(flip, -t_s, t_s)
    bp_s = det(jnp.concatenate([A0, t_s[None, :]], axis=0))
    start_ok = conv0 & jnp.all(jnp.isfinite(t_s))
    if not prob.through_singular:
        start_ok = start_ok & (ctx.domain(u_s) >= st.boundary)
    lam_s, nu_s, ty_s, tv_s = ctx.point(u_s, t_s, A0, bp_s)
    state = dict(
        i=jnp.zeros((), jnp.int32), u=u_s, t=t_s, ds=st.ds + 0.0,
        # a field (or Jacobian) that is not finite at the start is named as such
        status=jnp.where(start_ok, RUNNING, jnp.where(
            jnp.all(jnp.isfinite(F0)) & jnp.all(jnp.isfinite(A0)), START_FAILED, NONFINITE)
        ).astype(jnp.int32),
        newton=it0, rejected=jnp.zeros((), jnp.int32), iters=jnp.zeros((), jnp.int32),
        u_exit=u_s, u_s=u_s, t_s=t_s, lo=lo, hi=hi, wtol=1e-9 * (1.0 + (hi - lo)),
    )
    row = dict(U=u_s, T=t_s, TV=tv_s, LAM=lam_s, NU=nu_s, TY=ty_s)
    return state, row


def _step(prob, st, c, p):
    """One predictor-corrector step of one lane; a no-op for a lane that has stopped.

    Returns the new state, the row to store and its buffer index (``max_steps``, a scratch
    row, when nothing is stored)."""
    n, S = prob.model.n, st.max_steps
    ctx = _Ctx(prob, p, st)
    wrap = _wrap_fn(prob.model)
    running = c["status"] == RUNNING
    u, t, ds, i, u_s, t_s = c["u"], c["t"], c["ds"], c["i"], c["u_s"], c["t_s"]
    u_pred = u + ds * t
    v, conv, it = ctx.correct(u, t, ds, u_pred)
    t_new, A, bp = ctx.tangent(v, t)
    finite = jnp.all(jnp.isfinite(v)) & jnp.all(jnp.isfinite(t_new))
    if prob.through_singular:
        pred_out = jnp.zeros((), bool)
        v_out = jnp.zeros((), bool)
    else:
        pred_out = ctx.domain(u_pred) < st.boundary
        v_out = ctx.domain(v) < st.boundary
    conv_f = conv & finite
    good = conv_f & (jnp.dot(t_new, t) >= jnp.cos(st.max_angle)) & ~pred_out & ~v_out
    hit_boundary = ~good & (pred_out | (conv_f & v_out))
    lam_v = v[n]
    outside = (lam_v > c["hi"] + c["wtol"]) | (lam_v < c["lo"] - c["wtol"])
    hit_end = good & outside
    keep = good & ~outside
    d0 = jnp.dot(t_s, wrap(u - u_s))
    d1 = jnp.dot(t_s, wrap(v - u_s))
    near = jnp.sqrt(jnp.sum(wrap(v - u_s) ** 2)) <= 2.0 * jnp.sqrt(jnp.sum((v - u) ** 2))
    closed = keep & (i >= 3) & (d0 < 0) & (d1 >= 0) & near
    lam, nu, ty, tv = ctx.point(v, t_new, A, bp)
    j = jnp.where(keep, i + 1, i)
    ds_new = jnp.where(
        keep,
        jnp.where(it <= st.easy_newton, jnp.minimum(ds * st.grow, st.ds_max), ds),
        jnp.where(good | hit_boundary, ds, ds * st.shrink),
    )
    failed = ~good & ~hit_boundary
    iters = c["iters"] + 1
    status = jnp.where(
        hit_boundary, BOUNDARY,
        jnp.where(hit_end, REACHED_END,
        jnp.where(closed, CLOSED_LOOP,
        jnp.where(failed & (ds_new < st.ds_min), jnp.where(finite, STEP_COLLAPSE, NONFINITE),
        jnp.where((j >= S - 2) | (iters >= 4 * S), MAX_STEPS, RUNNING)))))
    u_exit = jnp.where(hit_boundary, jnp.where(conv_f & v_out, v, u_pred),
                       jnp.where(hit_end, v, c["u_exit"]))
    new = dict(c)
    new.update(
        i=j, u=jnp.where(keep, v, u), t=jnp.where(keep, t_new, t), ds=ds_new,
        status=status.astype(jnp.int32), newton=c["newton"] + it,
        rejected=c["rejected"] + failed.astype(jnp.int32), iters=iters, u_exit=u_exit,
    )
    new = jax.tree.map(lambda a, b: jnp.where(running, a, b), new, c)
    row = dict(U=v, T=t_new, TV=tv, LAM=lam, NU=nu, TY=ty)
    idx = jnp.where(running & keep, j, S).astype(jnp.int32)
    return new, row, idx


def _finish(prob, st, c, buf, p):
    """One lane after its main loop: refined end point, events, the Branch."""
    model = prob.model
    n, E, L = model.n, st.max_events, len(prob.levels)
    ctx = _Ctx(prob, p, st)
    wrap = _wrap_fn(model)
    i, status = c["i"], c["status"]
    lo, hi = c["lo"], c["hi"]
    u_last, t_last = buf["U"][i], buf["T"][i]
    is_end = status == REACHED_END
    is_bnd = status == BOUNDARY
    edge = jnp.where(c["u_exit"][n] > hi, hi, lo)
    regular = model.f_regular is not None and not prob.through_singular
    target = 0.0 if regular else st.boundary
    f_exit = jnp.where(is_end, c["u_exit"][n] - edge, ctx.domain(c["u_exit"]) - target)
    need = is_end | is_bnd
    # the boundary point is found on f_regular where the model has one (domain = 0 is a
    # regular point there), the parameter end on the field itself
    use_reg = is_bnd if regular else False

    def end_test(v):
        return jnp.where(is_end, v[n] - edge, ctx.domain(v) - target)

    u_f, t_f, conv_f, it_f, _ = _refine(
        ctx, u_last, t_last, c["u_exit"], end_test, False,
        jnp.where(need, st.refine_iters, 0), regular=use_reg, f_hi=f_exit,
    )
    _, A_f, bp_f = ctx.tangent(u_f, t_f)  # the original field: undefined on r = 0
    lam_f, nu_f, ty_f, tv_f = ctx.point(u_f, t_f, A_f, bp_f)
    # the singular end point is not a regular point of the field: no fold/BP tests there
    for col in (C_FOLD, C_BP):
        tv_f = tv_f.at[col].set(jnp.where(is_bnd, jnp.nan, tv_f[col]))
    # the boundary point refined beyond the parameter range (a step that left the domain
    # close to the end value): the branch reached the end before the boundary, whose
    # point is dropped; the status says reached_end
    beyond = is_bnd & ((u_f[n] > hi + c["wtol"]) | (u_f[n] < lo - c["wtol"]))
    status = jnp.where(beyond, REACHED_END, status)
    is_bnd = is_bnd & ~beyond
    append = need & conv_f & ~beyond
    closed = status == CLOSED_LOOP
    j = i + 1
    row = dict(U=jnp.where(closed, u_last + wrap(buf["U"][0] - u_last), u_f),
               T=jnp.where(closed, buf["T"][0], t_f), TV=jnp.where(closed, buf["TV"][0], tv_f),
               LAM=jnp.where(closed, buf["LAM"][0], lam_f),
               NU=jnp.where(closed, buf["NU"][0], nu_f), TY=jnp.where(closed, buf["TY"][0], ty_f))
    add = append | closed
    buf = {k: buf[k].at[j].set(jnp.where(add, row[k], buf[k][j])) for k in buf}
    # no valid point when the branch could not start (also when its field was not finite
    # there: the start point was never an equilibrium)
    no_start = (status == START_FAILED) | (
        (status == NONFINITE) & (i == 0) & ~jnp.all(jnp.isfinite(ctx.F(c["u_s"]))))
    count = jnp.where(no_start, 0, jnp.where(add, i + 2, i + 1)).astype(jnp.int32)
    ev, n_ref = _events(prob, ctx, st, buf, count, E, L, status, is_bnd & append, u_f, lam_f)
    return Branch(
        param=buf["U"][:, n], x=buf["U"][:, :n], eigvals=buf["LAM"], n_unstable=buf["NU"],
        type=buf["TY"], count=count, status=status, status_backward=jnp.int32(NOT_RUN),
        events=ev,
        stats={"steps": i, "rejected": c["rejected"], "newton_iterations": c["newton"],
               "refine_iterations": n_ref + it_f, "end_refine_iterations": it_f,
               "loop_iterations": c["iters"]},
        states=model.states, param_name=prob.param,
        level_exprs=tuple(lev.expr for lev in prob.levels),
    )


def run_batch(prob: ContinuationProblem, st: Settings, x0, p, start, stop, dir_sign, lo, hi):
    """A batch of branches in lock-step: every argument has a leading batch axis ``B``
    (``st``'s array fields too). The main loop runs while any lane runs; lanes that have
    stopped are no-ops, and each step writes one row per lane into the point buffers
    (no per-iteration copy of the buffers, which a ``vmap`` of a per-lane while loop
    would make)."""
    TRACE_COUNT[0] += 1
    model = prob.model
    n, S, L = model.n, st.max_steps, len(prob.levels)
    B = x0.shape[0]
    m_cols = C_LEV + 2 * L
    state, row = _per_lane(functools.partial(_start, prob), B)(st, x0, p, start, stop,
                                                                dir_sign, lo, hi)
    empty = {
        "U": jnp.full((B, S + 1, n + 1), jnp.nan), "T": jnp.zeros((B, S + 1, n + 1)),
        "TV": jnp.full((B, S + 1, m_cols), jnp.nan),
        "LAM": jnp.full((B, S + 1, n), jnp.nan * (1 + 1j)),
        "NU": jnp.full((B, S + 1), -1, jnp.int32), "TY": jnp.full((B, S + 1), 8, jnp.int32),
    }
    buf = {k: v.at[:, 0].set(row[k]) for k, v in empty.items()}
    lanes = jnp.arange(B)

    def cond(carry):
        return jnp.any(carry[0]["status"] == RUNNING)

    def body(carry):
        state, buf = carry
        state, row, idx = _per_lane(functools.partial(_step, prob), B)(st, state, p)
        buf = {k: buf[k].at[lanes, idx].set(row[k]) for k in buf}
        return state, buf

    state, buf = lax.while_loop(cond, body, (state, buf))
    buf = {k: v[:, :S] for k, v in buf.items()}
    return _per_lane(functools.partial(_finish, prob), B)(st, state, buf, p)


def _per_lane(fn, B):
    """``jax.vmap(fn)`` over the lanes; for a single lane, ``fn`` on it directly (the same
    computation: a batched while loop with one lane runs the lane's own iterations), which
    spares the batching of the corrector and refinement loops in tracing and compiling."""
    if B != 1:
        return jax.vmap(fn)

    def one(*args):
        out = fn(*jax.tree.map(lambda z: z[0], args))
        return jax.tree.map(lambda z: jnp.asarray(z)[None], out)

    return one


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


def _events(prob, ctx, st, buf, count, E, L, status, bnd_end, u_f, lam_f):
    n = prob.model.n
    S = st.max_steps
    TV, NU = buf["TV"], buf["NU"]
    a, b = TV[:-1], TV[1:]
    idx = jnp.arange(S - 1)
    pair = idx + 1 < count
    fin = jnp.isfinite(a) & jnp.isfinite(b)
    sc = ((a < 0) != (b < 0)) & fin & pair[:, None]
    same_side = ((a[:, C_DOM] < 0) == (b[:, C_DOM] < 0)) & (
        jnp.minimum(jnp.abs(a[:, C_DOM]), jnp.abs(b[:, C_DOM])) >= st.boundary)
    nu_a, nu_b = NU[:-1], NU[1:]
    eig_ok = same_side & (nu_a >= 0) & (nu_b >= 0) & pair & fin[:, C_HOPF] & fin[:, C_TYPE]
    dstab = nu_a != nu_b
    # a type change: the number of complex pairs changes (n <= 3: the type test changes
    # sign, which it does only there; n > 3: the stored counts differ)
    if n <= 3:
        ch_type = sc[:, C_TYPE]
    else:
        ch_type = (a[:, C_TYPE] != b[:, C_TYPE]) & fin[:, C_TYPE]
    # The detectors: a mask of the intervals where each fires. The Hopf point is detected
    # by its test function and a change of the unstable count, and refined on the real part
    # closest to zero (the Hopf test also vanishes at neutral saddles).
    model = prob.model

    # (kind code, test, mask over the intervals (S - 1, width), detector name)
    dets = [(K_FOLD, "fold", sc[:, C_FOLD:C_FOLD + 1], "fold"),
            (K_HOPF, "crit", (sc[:, C_HOPF] & eig_ok & dstab)[:, None], "hopf"),
            (K_BP, "bp", sc[:, C_BP:C_BP + 1], "branch_point"),
            (K_STAB, "crit", (eig_ok & dstab)[:, None], "stability"),
            (K_TYPE, "type", (ch_type & eig_ok)[:, None], "type")]
    dets = [d[:3] for d in dets if d[3] in prob.detect]
    if prob.through_singular:
        dets.append((K_BOUNDARY, "dom", sc[:, C_DOM:C_DOM + 1]))
    if L and "levels" in prob.detect:
        cg = slice(C_LEV, C_LEV + L)
        cd = slice(C_LEV + L, C_LEV + 2 * L)
        # at a singular end point the end-of-branch check below reports the levels reached
        # there (refining onto r = 0 on the original field would be ill-conditioned)
        last = (idx + 2 == count)[:, None]
        at_end = bnd_end & last & (jnp.abs(TV[jnp.maximum(count - 1, 0), cg]) <= st.touch_tol)
        dets.append((K_LEVEL, "lev", sc[:, cg] & ~at_end))
        small = jnp.minimum(jnp.abs(a[:, cg]), jnp.abs(b[:, cg])) < 1e-2
        if any(lev.touch for lev in prob.levels):
            dets.append((-K_LEVEL, "touch", sc[:, cd] & ~sc[:, cg] & small & ~(bnd_end & last)))

    def g_all(c, v):
        return jnp.stack([jnp.asarray(lev.fn(v[:n], c.q(v[n])), jnp.float64)
                          for lev in prob.levels])

    tests = {d[1] for d in dets}

    def test(c, v, t0, d, jl, ref):
        """The test function of detector ``d`` (data) at ``v``: under vmap a switch would
        evaluate every branch anyway, so the tests the detectors need are computed once
        (sharing the tangent and the Jacobian) and the one of ``d`` is selected."""
        out = {}
        if tests & {"fold", "bp", "touch"}:
            t, A, bp = c.tangent(v, t0)
            out.update(fold=t[n], bp=bp)
        elif tests & {"crit", "type"}:
            _, A = value_and_jacobian(c.F, v)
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
            out["lev"] = g_all(c, v)[jl0]
        if "touch" in tests:
            out["touch"] = jnp.stack(c.level_slopes(v, t))[jl0]
        vals = jnp.stack([jnp.asarray(out[dt[1]], jnp.float64) for dt in dets])
        if "type" in tests:  # with the type test's error bound (the certification's)
            return vals[d], err
        return vals[d]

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
        # All detectors share one refinement loop: the candidates in order along the branch
        # (then detector order, then level), the first E of them. Columns of M: the
        # detectors' widths side by side; per column its detector and level index.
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
            u0, t0, u1 = buf["U"][step], buf["T"][step], buf["U"][step + 1]
            # the type test, n > 3: relative to the pair count on the bracket's complex side
            ref = jnp.maximum(TV[step, C_TYPE], TV[step + 1, C_TYPE]).astype(jnp.int32) \
                if n > 3 else None
            v, t, conv, it, _ = _refine(
                ctx, u0, t0, u1, lambda w: test(ctx, w, t0, d, jl, ref),
                type_det[d] & (model.n > 3), st.refine_iters,
                certify=type_det[d] if "type" in tests else None)
            if prob.spectral:
                _, A = value_and_jacobian(ctx.F, v)
                lam = eigvals(ctx.jac_orig(v, A))
            else:
                lam = jnp.full((n,), jnp.nan * (1 + 1j))
            kind = jnp.abs(kind0)
            if prob.spectral:
                kind, conv = _check_critical(kind0, kind, conv, lam)
            lam = jnp.where(jnp.abs(ctx.domain(v)) < st.boundary, jnp.nan * (1 + 1j), lam)
            if L:  # a touch counts only where the level is (nearly) reached
                g = g_all(ctx, v)[jnp.maximum(jl, 0)]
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
    # rejected touches (kind 0) out, order kept
    order = jnp.argsort(ev.kind <= 0, stable=True)
    ev = jax.tree.map(lambda z: z[order] if z.ndim else z, ev)
    n_found = jnp.sum(ev.kind > 0).astype(jnp.int32)

    # end-of-branch events: the singular boundary, and levels reached exactly there
    extra = [(K_BOUNDARY, -1, bnd_end)]
    x_f, q_f = u_f[:n], ctx.q(u_f[n])
    for jl, lev in enumerate(prob.levels):
        g = jnp.abs(lev.fn(x_f, q_f))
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
                jnp.where(put, jnp.stack([buf["U"][jnp.maximum(last - 1, 0), n], u_f[n]]),
                          ev.bracket[slot])),
            converged=ev.converged.at[slot].set(jnp.where(put, True, ev.converged[slot])),
            level=ev.level.at[slot].set(jnp.where(put, jl, ev.level[slot])),
            step=ev.step.at[slot].set(jnp.where(put, last, ev.step[slot])),
            count=ev.count,
        )
        n_found = n_found + put.astype(n_found.dtype)

    # compact: drop rejected (kind 0) slots, keep order
    valid = ev.kind > 0
    order = jnp.argsort(~valid, stable=True)
    ev = jax.tree.map(lambda z: z[order] if z.ndim else z, ev)
    ev = eqx.tree_at(lambda e: e.count, ev, jnp.sum(valid).astype(jnp.int32))
    return ev, n_ref

