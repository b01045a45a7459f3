"""The compiled pseudo-arclength continuation: one ``lax`` loop per branch, vmappable.

Layout of one branch computation (all inside one jitted function):

1. start: Newton on ``[F(x, lam); lam - start]``, tangent from the cofactors of ``F_u``;
2. main loop (``lax.while_loop``): tangent predictor, Newton corrector on the bordered
   system ``[F(u); t.(u - u_i) - ds]``, step control (grow / shrink / angle), stop tests
   (parameter end, singular boundary, closed curve, step collapse, max steps); at each
   accepted point the tangent, eigenvalues, stability and a vector of test functions are
   stored in fixed-size buffers;
3. end point: refined exactly onto the parameter end or the singular boundary;
4. events (``_detect.py``): sign changes of the stored test functions, bracketed between
   consecutive points, each refined by a bounded Illinois (secant/bisection) iteration
   whose candidates are Newton-corrected onto the branch. All detectors share one
   refinement loop over a lane's candidates in order along the branch (the test of each is
   selected by data): one corrector in the compiled program instead of one per detector,
   and a lane's events cost the sum of their iterations, not the sum over detectors of the
   slowest lane's. Under ``vmap`` all lanes run the same number of iterations of each loop
   (lock-step); the per-lane counts are in ``stats``.
"""

from __future__ import annotations

import functools

import equinox as eqx
import jax
import jax.numpy as jnp
from jax import lax

from ..linalg import det
from ..stability import UNDEFINED
from ._context import _Ctx, _null_vector
from ._detect import _events, _refine
from ._detectors import C_BP, C_FOLD, C_LEV
from ._newton import newton, residual_small
from ._problem import ContinuationProblem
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
    Settings,
)

__all__ = ["run_batch", "TRACE_COUNT"]

RUNNING = -1


class Lane(eqx.Module):
    """The main loop's state of one lane: the step counter ``i`` (valid points so far
    minus one), the current point ``u`` and tangent ``t``, the step ``ds``, the status
    (``RUNNING`` until the lane stops), counters (Newton iterations, rejected steps, loop
    iterations), the point where it left the range or the domain (``u_exit``), its start
    point and tangent (for the closed-loop test), its parameter window ``lo, hi``
    (with the tolerance ``wtol`` of the end test), and ``A``, the Jacobian ``F_u`` at
    ``u`` for the chord corrector (empty for Newton's)."""

    i: jax.Array
    u: jax.Array
    t: jax.Array
    ds: jax.Array
    status: jax.Array
    newton: jax.Array
    rejected: jax.Array
    iters: jax.Array
    u_exit: jax.Array
    u_s: jax.Array
    t_s: jax.Array
    lo: jax.Array
    hi: jax.Array
    wtol: jax.Array
    A: jax.Array


class Row(eqx.Module):
    """What is stored per point: ``U`` the point ``(x, lam)``, ``T`` its tangent, ``TV``
    the vector of test functions (columns ``C_*``), ``LAM`` the eigenvalues, ``NU`` the
    unstable count, ``TY`` the type code, ``R`` the problem's recorded values (none
    without a ``record``). The point buffers are a ``Row`` of arrays with
    the points along their leading axes."""

    U: jax.Array
    T: jax.Array
    TV: jax.Array
    LAM: jax.Array
    NU: jax.Array
    TY: jax.Array
    R: jax.Array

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

    # G0's value and Jacobian at u_s, from the Newton loop: F and F_u there (its rows)
    u_s, conv0, it0, G0_s, J0 = newton(G0, u_init, st.newton_tol, st.max_newton, True)
    F0, A0 = G0_s[:n], J0[:n]
    t_s = _null_vector(A0)
    want = dir_sign * jnp.where(stop != start, jnp.sign(stop - start), 1.0)
    big = jnp.argmax(jnp.abs(t_s))
    flip = jnp.where(jnp.abs(t_s[n]) > 1e-10, t_s[n] * want < 0, t_s[big] * dir_sign < 0)
    t_s = jnp.where(flip, -t_s, t_s)
    bp_s = det(jnp.concatenate([A0, t_s[None, :]], axis=0))
    start_ok = conv0 & jnp.all(jnp.isfinite(t_s)) & residual_small(F0, A0, u_s,
                                                                    st.newton_tol)
    if not prob.through_singular:
        start_ok = start_ok & (ctx.domain(u_s) >= st.boundary)
    lam_s, nu_s, ty_s, tv_s = ctx.point(u_s, t_s, A0, bp_s)
    state = Lane(
        i=jnp.zeros((), jnp.int32), u=u_s, t=t_s, ds=st.ds + 0.0,
        # a field (or Jacobian) that is not finite at the start is named as such
        status=jnp.where(start_ok, RUNNING, jnp.where(
            jnp.all(jnp.isfinite(F0)) & jnp.all(jnp.isfinite(A0)), START_FAILED, NONFINITE)
        ).astype(jnp.int32),
        newton=it0, rejected=jnp.zeros((), jnp.int32), iters=jnp.zeros((), jnp.int32),
        u_exit=u_s, u_s=u_s, t_s=t_s, lo=lo, hi=hi, wtol=1e-9 * (1.0 + (hi - lo)),
        A=A0 if st.corrector == "chord" else jnp.zeros((0,)),
    )
    row = Row(U=u_s, T=t_s, TV=tv_s, LAM=lam_s, NU=nu_s, TY=ty_s, R=ctx.record(u_s, A0))
    return state, row


def _step(prob, st, c, p):
    """One predictor-corrector step of one lane; a no-op for a lane that has stopped.

    Returns the new state, the row to store and its buffer index (``max_steps``, a scratch
    row, when nothing is stored)."""
    n, S = prob.model.n, st.max_steps
    ctx = _Ctx(prob, p, st)
    wrap = _wrap_fn(prob.model)
    running = c.status == RUNNING
    u, t, ds, i, u_s, t_s = c.u, c.t, c.ds, c.i, c.u_s, c.t_s
    u_pred = u + ds * t
    chord = c.A if st.corrector == "chord" else None
    v, conv, it, A = ctx.correct(u, t, ds, u_pred, jacobian=True, chord=chord)
    t_new, bp = ctx.orient(A, t)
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
    outside = (lam_v > c.hi + c.wtol) | (lam_v < c.lo - c.wtol)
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
    iters = c.iters + 1
    status = jnp.where(
        hit_boundary, BOUNDARY,
        jnp.where(hit_end, REACHED_END,
        jnp.where(closed, CLOSED_LOOP,
        jnp.where(failed & (ds_new < st.ds_min), jnp.where(finite, STEP_COLLAPSE, NONFINITE),
        jnp.where((j >= S - 2) | (iters >= 4 * S), MAX_STEPS, RUNNING)))))
    u_exit = jnp.where(hit_boundary, jnp.where(conv_f & v_out, v, u_pred),
                       jnp.where(hit_end, v, c.u_exit))
    new = eqx.tree_at(
        lambda z: (z.i, z.u, z.t, z.ds, z.status, z.newton, z.rejected, z.iters, z.u_exit,
                   z.A), c,
        (j, jnp.where(keep, v, u), jnp.where(keep, t_new, t), ds_new, status.astype(jnp.int32),
         c.newton + it, c.rejected + failed.astype(jnp.int32), iters, u_exit,
         jnp.where(keep, A, c.A) if chord is not None else c.A))
    new = jax.tree.map(lambda a, b: jnp.where(running, a, b), new, c)
    row = Row(U=v, T=t_new, TV=tv, LAM=lam, NU=nu, TY=ty, R=ctx.record(v, A))
    idx = jnp.where(running & keep, j, S).astype(jnp.int32)
    return new, row, idx


def _finish(prob, st, c, buf, p):
    """One lane after its main loop: refined end point, events, the Branch."""
    model = prob.model
    n, E, L = model.n, st.max_events, len(prob.levels)
    ctx = _Ctx(prob, p, st)
    wrap = _wrap_fn(model)
    i, status = c.i, c.status
    lo, hi = c.lo, c.hi
    u_last, t_last = buf.U[i], buf.T[i]
    is_end = status == REACHED_END
    is_bnd = status == BOUNDARY
    edge = jnp.where(c.u_exit[n] > hi, hi, lo)
    regular = model.f_regular is not None and not prob.through_singular
    target = 0.0 if regular else st.boundary
    f_exit = jnp.where(is_end, c.u_exit[n] - edge, ctx.domain(c.u_exit) - target)
    need = is_end | is_bnd
    # the boundary point is found on f_regular where the model has one (domain = 0 is a
    # regular point there), the parameter end on the field itself
    use_reg = is_bnd if regular else False

    def end_test(v, _):
        return jnp.where(is_end, v[n] - edge, ctx.domain(v) - target)

    u_f, t_f, conv_f, it_f, _, A_f = _refine(
        ctx, u_last, t_last, c.u_exit, end_test, False,
        jnp.where(need, st.refine_iters, 0), regular=use_reg, f_hi=f_exit, jacobian=False,
    )
    if regular:  # the original field's Jacobian (undefined on r = 0), not the regular one's
        _, A_f, bp_f = ctx.tangent(u_f, t_f)
    else:
        _, bp_f = ctx.orient(A_f, t_f)
    lam_f, nu_f, ty_f, tv_f = ctx.point(u_f, t_f, A_f, bp_f)
    # the singular end point is not a regular point of the field: no fold/BP tests there
    for col in (C_FOLD, C_BP):
        tv_f = tv_f.at[col].set(jnp.where(is_bnd, jnp.nan, tv_f[col]))
    # the boundary point refined beyond the parameter range (a step that left the domain
    # close to the end value): the branch reached the end before the boundary, whose
    # point is dropped; the status says reached_end
    beyond = is_bnd & ((u_f[n] > hi + c.wtol) | (u_f[n] < lo - c.wtol))
    status = jnp.where(beyond, REACHED_END, status)
    is_bnd = is_bnd & ~beyond
    append = need & conv_f & ~beyond
    closed = status == CLOSED_LOOP
    j = i + 1
    # a closed loop ends on its first point (continued across the periods of its states)
    row = jax.tree.map(lambda first, end: jnp.where(closed, first, end),
                       eqx.tree_at(lambda r: r.U, jax.tree.map(lambda b: b[0], buf),
                                   u_last + wrap(buf.U[0] - u_last)),
                       Row(U=u_f, T=t_f, TV=tv_f, LAM=lam_f, NU=nu_f, TY=ty_f,
                           R=ctx.record(u_f, A_f)))
    add = append | closed
    buf = jax.tree.map(lambda b, r: b.at[j].set(jnp.where(add, r, b[j])), buf, row)
    # no valid point when the branch could not start (also when its field was not finite
    # there: the start point was never an equilibrium)
    no_start = (status == START_FAILED) | (
        (status == NONFINITE) & (i == 0) & ~jnp.all(jnp.isfinite(ctx.F(c.u_s))))
    count = jnp.where(no_start, 0, jnp.where(add, i + 2, i + 1)).astype(jnp.int32)
    ev, n_ref = _events(prob, ctx, st, buf, count, E, L, status, is_bnd & append, u_f, lam_f)
    return Branch(
        param=buf.U[:, n], x=buf.U[:, :n], eigvals=buf.LAM, n_unstable=buf.NU,
        type=buf.TY, count=count, status=status, status_backward=jnp.int32(NOT_RUN),
        events=ev, record=buf.R,
        stats={"steps": i, "rejected": c.rejected, "newton_iterations": c.newton,
               "refine_iterations": n_ref + it_f, "end_refine_iterations": it_f,
               "loop_iterations": c.iters},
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
    # the point buffers, one scratch row past the end (where a step that stores nothing
    # writes)
    empty = Row(
        U=jnp.full((B, S + 1, n + 1), jnp.nan), T=jnp.zeros((B, S + 1, n + 1)),
        TV=jnp.full((B, S + 1, m_cols), jnp.nan),
        LAM=jnp.full((B, S + 1, n), jnp.nan * (1 + 1j)),
        NU=jnp.full((B, S + 1), -1, jnp.int32), TY=jnp.full((B, S + 1), UNDEFINED, jnp.int32),
        R=jnp.full((B, S + 1, row.R.shape[-1]), jnp.nan),
    )
    buf = jax.tree.map(lambda b, r: b.at[:, 0].set(r), empty, row)
    lanes = jnp.arange(B)

    def cond(carry):
        return jnp.any(carry[0].status == RUNNING)

    def body(carry):
        state, buf = carry
        state, row, idx = _per_lane(functools.partial(_step, prob), B)(st, state, p)
        buf = jax.tree.map(lambda b, r: b.at[lanes, idx].set(r), buf, row)
        return state, buf

    state, buf = lax.while_loop(cond, body, (state, buf))
    buf = jax.tree.map(lambda b: b[:, :S], buf)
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

