"""The ensemble integrator: diffrax's explicit Runge-Kutta tableaus and dense interpolants in a
lane-refilling loop.

``jax.vmap`` over ``diffrax.diffeqsolve`` keeps every lane in the loop until the slowest one
has finished, and under ``vmap`` every ``lax.cond`` of the solve (event root find, saving)
runs in every step of every lane. Here one ``lax.while_loop`` advances ``L`` *slots* side by
side, four steps each per iteration; a slot whose trajectory has ended (end time, event,
max steps, failure) is frozen, and after the four steps the ended slots write their results
and take the next trajectories from the queue. The loop therefore stays full until the
queue runs dry (lane efficiency near 1 instead of mean/max of the step counts), and all
per-step work is straight-line array code:

- the step is the solver's Butcher tableau unrolled (``diffrax.AbstractERK.tableau``; FSAL
  reuse of the last stage), error norm and step-size control as diffrax's ``PIDController``
  with its default coefficients (integral control, safety 0.9, factors 0.2 .. 10, an
  accepted step never shrinks);
- save points inside an accepted step come from the solver's own dense interpolant
  (``solver.interpolation_cls``), written straight into the output; a step is clipped to
  end at its second save point (fourth for 8th-order solvers), so saving is a fixed number
  of interpolant evaluations per step, with no inner loop;
- an event only *detects* the sign change in the loop (condition values at both ends of the
  step). The slot stores that step's interpolant and retires; after the loop one vectorised
  bracketed root find (Illinois regula falsi, then a secant polish) per event lane locates
  the crossing on the interpolant and fills the save points before it. Root finding thus
  costs once per trajectory, not once per step and lane.

Time runs forwards inside (``tau = sign * t``), so ``t1 < t0`` integrates backwards with the
same code. Initial step sizes (Hairer's rule) and the first field values are computed for
all trajectories in one vectorised pass before the loop. Per-lane arrays keep the lanes on
the last axis (``(n, L)``), so that a state component is one contiguous row and the model's
field needs no transposes. A trajectory's arithmetic does not depend on which slot runs it
or on ``L`` (up to an ulp where the vector width changes ``sin``/``cos``), and from the
same first step the steps are diffrax's (tested against ``diffeqsolve``).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .._bracket import illinois_update, secant_point
from ._events import FAILED, FINISHED, MAX_STEPS
from ._stepper import Stepper, _rms, stepper

__all__ = ["Stepper", "stepper", "solve_queue", "PENDING"]

#: Internal status of a lane whose event is located after the loop.
PENDING = 99
#: Steps each slot takes between two retire-and-refill passes (a pass is a dozen small
#: gathers and scatters: done every step it would cost as much as the step itself).
_SUBSTEPS = 4
#: Slots that write their results and are refilled per pass (at least; L / 8 for L lanes).
_RETIRE = 16
#: Per-trajectory results kept only for lanes that stopped on an event.
_EVENT_FIELDS = ("ksave", "ta", "tb", "ya", "yb", "ca", "cb", "k")

def initial_step(F, t0, y0, f0, rtol, atol, order):
    """Hairer's starting step size (Hairer, Norsett & Wanner I, II.4), all lanes at once.
    diffrax's ``diffeqsolve`` chose a different first step on the test problem, so step
    counts equal diffrax's only from the same first step (tested that way)."""
    scale = atol + jnp.abs(y0) * rtol
    d0 = _rms(y0 / scale)
    d1 = _rms(f0 / scale)
    small = (d0 < 1e-5) | (d1 < 1e-5)
    h0 = jnp.where(small, 1e-6, 0.01 * d0 / jnp.where(small, 1.0, d1))
    f1 = F(t0 + h0, y0 + h0[None, :] * f0)
    d2 = _rms((f1 - f0) / scale) / h0
    dmax = jnp.maximum(d1, d2)
    h1 = jnp.where(dmax <= 1e-15, jnp.maximum(1e-6, h0 * 1e-3),
                   (0.01 / jnp.where(dmax <= 1e-15, 1.0, dmax)) ** (1.0 / order))
    return jnp.minimum(100 * h0, h1)


def _take(tree, idx, batched):
    """Rows ``idx`` of the batched leaves of ``tree`` (``batched``: same structure of bools)."""
    return jax.tree.map(lambda a, b: a[idx] if b else a, tree, batched)


def _save_points(st, save_taus, N, ys, rows, kk, mask, t_a, t_b, upto, y_a, y_b, k):
    """Write the save points ``tau_k <= upto`` (from index ``kk`` on, at most
    ``st.saves_per_step`` of them) of the lanes in ``mask`` from their step's interpolant on
    ``[t_a, t_b]`` into the flat ``(n, N * S)`` buffer ``ys`` (``rows``: the lanes'
    trajectories). Returns the buffer and the lanes' next save indices."""
    S = save_taus.shape[0]
    n, L = y_a.shape
    m = st.saves_per_step
    kks = kk[None, :] + jnp.arange(m, dtype=kk.dtype)[:, None]  # (m, L): candidates
    tk = save_taus[jnp.minimum(kks, S - 1)]
    go = mask & (kks < S) & (tk <= upto)
    val = jax.vmap(lambda tt: st.interpolate_lanes(t_a, t_b, y_a, y_b, k, tt))(tk)
    at = jnp.where(go, rows * S + kks, N * S).reshape(m * L)
    ys = ys.at[:, at].set(jnp.moveaxis(val, 1, 0).reshape(n, m * L), mode="drop")
    kk = kk + jnp.sum(go, axis=0, dtype=kk.dtype)
    return ys, kk


def solve_queue(st: Stepper, *, field, conds, dirs, codes, x0, p, p_batched, n_valid, inside,
                tau0, tau1, knots, save_taus, rtol, atol, root_tol, max_steps, lanes, save):
    """Integrate the queue of trajectories ``x0[i]`` (``i < n_valid`` with ``inside[i]``).

    (Its length is deliberate: one traced loop whose body closes over the stepper, the
    field, the events and the lanes' buffers; cut into functions, each would take and
    return a dozen traced values.)

    Arguments:
        field: ``field(tau, y, q)`` for one lane (``q``: its rows of ``p``), in forward time.
        conds: event conditions ``c(tau, y, q)`` for one lane (a tuple, may be empty);
            ``dirs``: ``None`` (either crossing), ``False`` (downwards), ``True`` (upwards);
            ``codes``: the status code each condition ends a lane with.
        x0: ``(N, n)``; p: pytree of per-lane inputs; ``p_batched`` says which leaves have
            the leading axis ``N`` (the others are shared).
        knots: ``None`` or a function ``q -> (K,)`` of jump times (forward time) of a lane.
        save_taus: ``(S,)`` increasing forward times (``save`` False: unused).
        lanes: how many slots run side by side.

    Returns:
        a dict of per-trajectory arrays (leading axis ``N``): ``t, x, status, steps, acc,
        rej``, ``event`` (which condition, ``-1``: none) and ``ys`` ``(N * S, n)``; and the
        loop's ``iterations``.
    """
    N, n = x0.shape
    L = lanes
    E = len(conds)
    S = save_taus.shape[0]
    dtype = x0.dtype
    tau0 = jnp.asarray(tau0, dtype)
    tau1 = jnp.asarray(tau1, dtype)
    p_axes = jax.tree.map(lambda b: 0 if b else None, p_batched)
    m = st.saves_per_step
    # about L * _SUBSTEPS / (mean steps) slots end per pass; L / 8 covers trajectories of
    # 32 steps and more on average (shorter ones wait a pass or two)
    R = min(L, max(_RETIRE, L // 8))

    # every per-lane array has the lanes last: (L,), (n, L), (E, L), (s, n, L)
    def F_lanes(q):
        def F(t, y):
            return jax.vmap(field, in_axes=(0, 1, p_axes), out_axes=1)(t, y, q)
        return F

    def C_lanes(t, y, q):
        if not E:
            return jnp.zeros((0, t.shape[0]), dtype)
        return jax.vmap(lambda tt, yy, qq: jnp.stack([c(tt, yy, qq) for c in conds]),
                        in_axes=(0, 1, p_axes), out_axes=1)(t, y, q)

    # ---- before the loop: the first field value, step size and conditions of every lane
    xT = x0.T
    all_t = jnp.full((N,), tau0)
    F_all = F_lanes(p)
    f_init = F_all(all_t, xT)
    # as diffrax: a proposed end within 100 ulp of t1 becomes t1 (no sliver of a last
    # step); a rejected step's retry that would pass that point goes half way instead
    floor = tau1
    for _ in range(100):
        floor = jnp.nextafter(floor, -jnp.inf)

    def clip_to_end(t, tnext, keep):
        return jnp.where(tnext > floor, jnp.where(keep, tau1, t + 0.5 * (tau1 - t)), tnext)

    h_init = initial_step(F_all, all_t, xT, f_init, rtol, atol, st.order + 0.0)
    te_init = clip_to_end(all_t, tau0 + h_init, True)
    c_init = C_lanes(all_t, xT, p)
    queue = (jnp.arange(N) < n_valid) & inside
    order = jnp.argsort(~queue, stable=True)
    M = jnp.sum(queue).astype(jnp.int32)
    k_init = jnp.sum(save_taus <= tau0).astype(jnp.int32) if save else jnp.int32(0)

    f_N = jnp.zeros((N,), dtype)
    i_N = jnp.zeros((N,), jnp.int32)
    out = dict(t=jnp.full((N,), tau0), x=xT, status=i_N - 1, steps=i_N, acc=i_N)
    if save:
        first = (save_taus <= tau0)[None, None, :]
        out["ys"] = jnp.where(first, xT[:, :, None], jnp.nan).reshape(n, N * S)
    if E:
        out.update(ksave=i_N, ta=f_N, tb=f_N, ya=xT, yb=xT,
                   k=jnp.zeros((st.stages, n, N), dtype), ca=c_init, cb=c_init)

    def load(idx, valid):
        """Slot state for the trajectories at queue positions ``idx`` (idle if not valid)."""
        size = idx.shape[0]
        j = jnp.where(valid, order[jnp.clip(idx, 0, N - 1)], N)
        jc = jnp.clip(j, 0, N - 1)
        zi = jnp.zeros((size,), jnp.int32)
        sl = dict(j=j, act=valid, done=jnp.zeros((size,), bool), status=zi - 1,
                  t=jnp.full((size,), tau0), y=xT[:, jc], f0=f_init[:, jc], te=te_init[jc],
                  cp=c_init[:, jc], ks=zi + k_init, steps=zi, acc=zi)
        if E:  # the start of the step on which the lane's event occurred
            sl.update(ta=jnp.full((size,), tau0), ya=xT[:, jc],
                      k=jnp.zeros((st.stages, n, size), dtype), ca=c_init[:, jc])
        return sl

    safety, fmin, fmax = 0.9, 0.2, 10.0
    expo = -1.0 / st.order

    def substep(_, sc):
        """One step of every running slot; a slot that ends (t1, event, max steps, failure)
        is marked done and keeps its final state until it is retired."""
        s, ys = sc
        j, t, y, te = s["j"], s["t"], s["y"], s["te"]
        run = s["act"] & ~s["done"]
        q = _take(p, jnp.clip(j, 0, N - 1), p_batched)
        F = F_lanes(q)
        # the step's end: t1, the next jump of a schedule, the m-th next save point
        tn = jnp.minimum(te, tau1)
        if knots is not None:
            kn = jax.vmap(knots, in_axes=(p_axes,), out_axes=1, axis_size=L)(q)
            nxt = jnp.min(jnp.where(kn > t[None, :], kn, jnp.inf), axis=0)
            tn = jnp.minimum(tn, nxt)
        if save:
            last = s["ks"] + (m - 1)
            tn = jnp.where(last < S, jnp.minimum(tn, save_taus[jnp.minimum(last, S - 1)]), tn)
        hit_end = tn >= tau1
        hu = tn - t
        y1, err, k, f_last = st.step(F, t, y, hu, s["f0"], rtol, atol)
        scale = atol + rtol * jnp.maximum(jnp.abs(y), jnp.abs(y1))
        en = _rms(err / scale)
        finite = jnp.isfinite(en) & jnp.all(jnp.isfinite(y1), axis=0)
        accepted = finite & (en < 1.0)
        # diffrax's PIDController with its defaults (integral control)
        en_safe = jnp.where(finite, en, jnp.inf)
        factor = safety * jnp.where(en_safe > 0, en_safe, 1.0) ** expo
        factor = jnp.where(en_safe == 0, fmax, factor)
        factor = jnp.where(finite, factor, fmin)
        factor = jnp.clip(factor, jnp.where(accepted, 1.0, fmin),
                          jnp.where(accepted, fmax, safety))
        h_new = hu * factor
        # a lane fails when its step size collapses, or at once when the field at its
        # current (accepted) state is not finite: no step from there can succeed
        dead = ~jnp.all(jnp.isfinite(s["f0"]), axis=0)
        failed = run & ~accepted & ((h_new < 1e-14 * jnp.maximum(1.0, jnp.abs(t))) | dead)
        steps = s["steps"] + run
        ok = run & accepted

        cn = C_lanes(tn, y1, q)
        ev = jnp.zeros_like(ok)
        for i, d in enumerate(dirs):
            down = (s["cp"][i] > 0) & (cn[i] <= 0)
            up = (s["cp"][i] < 0) & (cn[i] >= 0)
            ev = ev | (down if d is False else up if d is True else down | up)
        ev = ok & ev
        ks_new = s["ks"]
        if save:
            ys, ks_new = _save_points(st, save_taus, N, ys, j, s["ks"], ok & ~ev, t, tn, tn, y,
                                      y1, k)
        maxed = run & ~(ok & (ev | hit_end)) & ~failed & (steps >= max_steps)
        ends = (ok & (ev | hit_end)) | failed | maxed
        status = jnp.where(ev, PENDING, jnp.where(
            ok & hit_end, FINISHED, jnp.where(failed, FAILED, MAX_STEPS)))
        t_keep = jnp.where(ok, tn, t)
        if not st.fsal:
            f_next = F(tn, y1)
        elif knots is not None:
            f_next = jnp.where(tn == nxt, F(tn, y1), f_last)  # the field jumps at a knot
        else:
            f_next = f_last
        new = dict(s, t=t_keep, y=jnp.where(ok, y1, y), f0=jnp.where(ok, f_next, s["f0"]),
                   te=jnp.where(run, clip_to_end(t_keep, t_keep + h_new, accepted), te),
                   cp=jnp.where(ok, cn, s["cp"]), ks=ks_new, steps=steps,
                   acc=s["acc"] + ok, done=s["done"] | ends,
                   status=jnp.where(ends, status, s["status"]))
        if E:
            new.update(ta=jnp.where(ev, t, s["ta"]), ya=jnp.where(ev, y, s["ya"]),
                       k=jnp.where(ev, k, s["k"]), ca=jnp.where(ev, s["cp"], s["ca"]))
        return new, ys

    def body(c):
        s, out = c["s"], dict(c["out"])
        s, ys = jax.lax.fori_loop(0, _SUBSTEPS, substep,
                                  (s, out["ys"] if save else jnp.zeros((0,), dtype)))
        if save:
            out["ys"] = ys
        # slots that are done write their results and take the next trajectories of the
        # queue, the first R of them (scatters of R rows, not of L); the others stay done
        # (frozen) until a later pass
        sl = jnp.nonzero(s["done"], size=R, fill_value=L)[0]
        valid = sl < L
        slc = jnp.minimum(sl, L - 1)
        fin = dict(t=s["t"], status=s["status"], steps=s["steps"], acc=s["acc"], x=s["y"])
        if E:
            fin.update(ksave=s["ks"], ta=s["ta"], tb=s["t"], ya=s["ya"], yb=s["y"],
                       ca=s["ca"], cb=s["cp"], k=s["k"])
        rows = jnp.where(valid, s["j"][slc], N)
        erows = jnp.where(valid & (s["status"][slc] == PENDING), rows, N)
        for name, v in fin.items():
            at = erows if name in _EVENT_FIELDS else rows
            out[name] = out[name].at[..., at].set(v[..., slc], mode="drop")
        pos = c["next"] + jnp.cumsum(valid, dtype=jnp.int32) - 1
        fresh = load(pos, valid & (pos < M))
        dest = jnp.where(valid, sl, L)
        s = {name: v.at[..., dest].set(fresh[name], mode="drop") for name, v in s.items()}
        return dict(s=s, next=c["next"] + jnp.sum(valid, dtype=jnp.int32), out=out,
                    it=c["it"] + 1)

    carry = dict(s=load(jnp.arange(L), jnp.arange(L) < M), next=jnp.int32(L), out=out,
                 it=jnp.int32(0))
    final = jax.lax.while_loop(lambda c: jnp.any(c["s"]["act"]), body, carry)
    out = final["out"]
    out["event"] = jnp.full((N,), -1, jnp.int32)
    if E:
        out = _locate_events(st, out, conds, dirs, codes, p, p_axes, save_taus, save,
                             root_tol)
    res = dict(t=out["t"], x=out["x"].T, status=out["status"], steps=out["steps"],
               acc=out["acc"], rej=out["steps"] - out["acc"], event=out["event"],
               iterations=final["it"] * _SUBSTEPS)
    if save:
        res["ys"] = out["ys"].T
    return res


def _locate_events(st, out, conds, dirs, codes, p, p_axes, save_taus, save, root_tol):
    """Root-find the first crossing of each lane that stopped on an event (one vectorised
    pass over all lanes) and fill its save points up to the event."""
    N = out["t"].shape[0]
    E = len(conds)
    pend = out["status"] == PENDING

    def lane(ta, tb, ya, yb, k, ca, cb, q):
        def y_at(t):
            return st.interpolate(ta, tb, ya, yb, k, t)

        def root(i):
            ci, d = conds[i], dirs[i]
            down = (ca[i] > 0) & (cb[i] <= 0)
            up = (ca[i] < 0) & (cb[i] >= 0)
            hit = down if d is False else up if d is True else down | up
            sgn = jnp.sign(ca[i])

            def g(t):
                return sgn * ci(t, y_at(t), q)

            # bracket: g(lo) > 0 (not yet), g(hi) <= 0 (crossed); Illinois regula falsi
            def cond(c):
                lo, hi, glo, ghi, side, it = c
                return (hi - lo > root_tol) & (ghi != 0) & (it < 100)

            def body(c):
                lo, hi, glo, ghi, side, it = c
                x, _ = secant_point(lo, hi, glo, ghi)
                return (*illinois_update(lo, hi, glo, ghi, side, x, g(x)), it + 1)

            init = (ta, tb, sgn * ca[i], sgn * cb[i], jnp.int32(0), jnp.int32(0))
            lo, hi, _, _, _, _ = jax.lax.while_loop(cond, body, init)
            # secant polish on the final bracket (stays inside it)
            glo, ghi = g(lo), g(hi)
            x = jnp.where(ghi == 0, hi, hi - ghi * (hi - lo) / (ghi - glo))
            return jnp.where(hit, jnp.clip(x, lo, hi), jnp.inf)

        tr = jnp.stack([root(i) for i in range(E)])
        first = jnp.argmin(tr)
        te = jnp.where(jnp.isfinite(tr[first]), tr[first], tb)
        return te, y_at(te), first

    te, xe, which = jax.vmap(lane, in_axes=(0, 0, 1, 1, 2, 1, 1, p_axes), out_axes=(0, 1, 0))(
        out["ta"], out["tb"], out["ya"], out["yb"], out["k"], out["ca"], out["cb"], p)
    out = dict(out)
    out["t"] = jnp.where(pend, te, out["t"])
    out["x"] = jnp.where(pend, xe, out["x"])
    out["event"] = jnp.where(pend, which, -1).astype(jnp.int32)
    out["status"] = jnp.where(pend, jnp.asarray(codes, jnp.int32)[which], out["status"])
    if save:
        out["ys"], _ = _save_points(st, save_taus, N, out["ys"], jnp.arange(N), out["ksave"],
                                    pend, out["ta"], out["tb"], out["t"], out["ya"], out["yb"],
                                    out["k"])
    return out
