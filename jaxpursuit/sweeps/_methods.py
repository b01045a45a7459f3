"""How a sweep gets its answers: a branch per grid point, or branches on a coarse grid and
the events of every other point located from its neighbours'.

The answers of a sweep are smooth functions of the grid's parameters between the places
where the branch's event structure changes (the focus/node change meeting the engagement,
a recorded value crossing it, the start or end of the range). :class:`Seeded` uses this:
it continues a branch only at every ``stride``-th point along each axis, and at the points
between them solves each event directly (:func:`jaxpursuit.branch.locate_events`), seeded
by multilinear interpolation of the cell's corners. A located point counts only with a
certificate: the corners of its cell have the same event structure (status, which events,
how many type changes, start values); every solve converged; the engagement lies within
the corners' range widened by their spread, and its state near the interpolated one; the
type change is bracketed by two equilibria with opposite certain signs of the test and
refined by the branch's own certified refinement; the recorded values lie where the
corners say (between start and engagement, or not). Every point without one, and every
point of a cell whose corners differ, gets its own branch: the result is the per-point
branches' wherever the certificate fails.
"""

from __future__ import annotations

import itertools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._compile import filter_jit
from ..batch import GridError, run_chunked
from ..branch import STATUS, locate_events
from ..stability import classify

__all__ = ["Branches", "Seeded", "as_method"]


class Branches(eqx.Module):
    """Every grid point gets its own branch (the reference method)."""

    name = "branch"


class Seeded(eqx.Module):
    """Branches on every ``stride``-th grid point along each axis (and the last); the
    events of the points between located from those of their cell's corners, each with a
    certificate, and a branch wherever that fails (see the module's description).

    Arguments:
        stride: grid points per cell along an axis (``>= 2``).
        chunk: located points per compiled batch (they hold no point buffers: larger
            batches than a branch's amortise the per-operation cost of the lock-step loops;
            16384 is 55 % faster than 4096 per point on the development machine).
    """

    stride: int = eqx.field(default=8, static=True)
    chunk: int = eqx.field(default=16384, static=True)
    name = "seeded"

    def __check_init__(self):
        if not isinstance(self.stride, int) or self.stride < 2:
            raise GridError(f"Seeded(stride={self.stride!r}): the stride must be an integer "
                            ">= 2 (grid points per cell along an axis)")
        if not isinstance(self.chunk, int) or self.chunk < 1:
            raise GridError(f"Seeded(chunk={self.chunk!r}): give a positive number of "
                            "located points per batch")


def as_method(method):
    """A sweep method from its name (``"branch"``, ``"seeded"``) or an instance."""
    if isinstance(method, (Branches, Seeded)):
        return method
    names = {"branch": Branches, "seeded": Seeded}
    if isinstance(method, str) and method in names:
        return names[method]()
    raise GridError(f"method={method!r} is not a sweep method: give 'branch' (a branch per "
                    "grid point), 'seeded' or Seeded(stride=...) (branches on a coarse grid, "
                    "the other points located from their neighbours)")


def _coarse_axes(shape, stride):
    """Per axis: the indices that get a branch (every ``stride``-th and the last)."""
    out = []
    for L in shape:
        idx = list(range(0, L, stride))
        if idx[-1] != L - 1:
            idx.append(L - 1)
        out.append(np.asarray(idx))
    return out


def _key(res, starts_used, starts, rec_vals):
    """Per coarse point an integer that is equal where the event structure is: the status,
    whether an engagement, a type change and each recorded value were found, how many type
    changes, whether the type change converged, and whether the start was lowered."""
    st = res["status"].astype(np.int64)
    eng = np.isfinite(res["eng"])
    fn = np.isfinite(res["focus_node"])
    ok_fn = res["focus_node_converged"] != 0
    nt = np.minimum(res["n_type"], 7).astype(np.int64)
    moved = starts_used != starts
    k = (st + 64 * eng + 128 * fn + 256 * ok_fn + 512 * nt + 4096 * moved
         + 8192 * res["eng_at_end"])
    for j in range(len(rec_vals)):
        k = k + (16384 << j) * np.isfinite(res["rec_x"][:, j, 0]).astype(np.int64)
    # a cell is located only where its corners engage, every type change converged
    good = eng & ok_fn & ~moved
    return np.where(good, k, -1 - np.arange(len(k)))  # distinct negatives: never equal


def seeded_run(method, model, branch_fn, located_fn, inputs, starts, shape, chunk,
               progress, restart_fn, rec_vals, workers):
    """The coarse-to-fine sweep: ``branch_fn`` (per-point branches of a chunk of lanes),
    ``located_fn`` (located events of a chunk of lanes from seeds) over ``inputs``; returns
    the per-point results, the start each point used and the method of each point
    (0: its own branch on the coarse grid, 1: located, 2: its own branch, the certificate
    having failed)."""
    D = len(shape)
    N = int(np.prod(shape))
    axes = _coarse_axes(shape, method.stride)
    cshape = tuple(len(a) for a in axes)
    cflat = np.ravel_multi_index(np.meshgrid(*axes, indexing="ij"), shape).reshape(-1)
    is_c = np.zeros(N, bool)
    is_c[cflat] = True
    fine = np.flatnonzero(~is_c)
    cb = min(chunk, len(cflat))  # one branch program for coarse and fallback lanes

    def branches(lanes, label):
        r = run_chunked(branch_fn, {k: v[lanes] for k, v in inputs.items()}, cb,
                        progress=progress, label=label, jit=False, fixed=True,
                        workers=workers)
        used = restart_fn(r, lanes)
        return r, used

    res_c, used_c = branches(cflat, "sweep (coarse grid)")
    key = _key(res_c, used_c, starts[cflat], rec_vals).reshape(cshape)

    # each fine point's cell: per axis the lower corner and the weight of the upper one
    multi = np.unravel_index(fine, shape)
    lo_i, w = [], []
    for d in range(D):
        a = axes[d]
        k = np.clip(np.searchsorted(a, multi[d], side="right") - 1, 0, len(a) - 2) \
            if len(a) > 1 else np.zeros(len(fine), int)
        lo_i.append(k)
        span = (a[np.minimum(k + 1, len(a) - 1)] - a[k]).astype(float)
        w.append(np.where(span > 0, (multi[d] - a[k]) / np.where(span > 0, span, 1.0), 0.0))
    corners, weights = [], []
    for bits in itertools.product((0, 1), repeat=D):
        ci = tuple(np.minimum(lo_i[d] + bits[d], cshape[d] - 1) for d in range(D))
        corners.append(np.ravel_multi_index(ci, cshape))
        weights.append(np.prod([w[d] if bits[d] else 1.0 - w[d] for d in range(D)], axis=0))
    C = np.stack(corners)  # (2^D, Nf) coarse flat indices
    Wt = np.stack(weights)
    kf = key.reshape(-1)[C]
    same = np.all(kf == kf[:1], axis=0) & (kf[0] >= 0)

    todo = fine[same]
    method_of = np.zeros(N, np.int8)
    out = {k: np.empty((N,) + v.shape[1:], v.dtype) for k, v in res_c.items()}
    for k, v in res_c.items():
        out[k][cflat] = v
    used = starts.copy()
    used[cflat] = used_c
    fail = fine[~same]
    if len(todo):  # seeds for the points of cells whose corners agree
        seeds = _seeds(res_c, C[:, same], Wt[:, same], lambda d: np.asarray(model.wrap(d)),
                       starts[todo], used_c, rec_vals)
        loc_in = {**{k: v[todo] for k, v in inputs.items()}, **seeds}
        r = run_chunked(located_fn, loc_in, min(method.chunk, len(todo)), progress=progress,
                        label="sweep (located points)", jit=False, workers=workers)
        ok = r.pop("certified").astype(bool)
        for k, v in r.items():
            out[k][todo[ok]] = v[ok]
        method_of[todo[ok]] = 1
        fail = np.sort(np.concatenate([fail, todo[~ok]]))
    if len(fail):
        r, used_f = branches(fail, "sweep (uncertified points)")
        for k, v in r.items():
            out[k][fail] = v
        used[fail] = used_f
        method_of[fail] = 2
    return out, used, method_of


def _seeds(res_c, C, Wt, wrap, start, start_c, rec_vals):
    """The seeds of the fine points: multilinear interpolation of the corners' values
    (states as differences from the first corner, modulo the periods of angle-like states),
    and the brackets: the corners' range widened by their spread. (NaN where a corner has
    no such event: such cells are not located.)"""
    with np.errstate(divide="ignore", invalid="ignore"):
        return _seeds_of(res_c, C, Wt, wrap, start, start_c, rec_vals)


def _seeds_of(res_c, C, Wt, wrap, start, start_c, rec_vals):
    def interp(v):
        """Of the logarithms where every corner is positive (power laws of log axes are
        straight lines there), else of the values."""
        vc = v[C]
        pos = np.all(vc > 0, axis=0)
        lin = np.einsum("cf,cf->f", Wt, vc)
        lg = np.exp(np.einsum("cf,cf->f", Wt, np.log(np.where(vc > 0, vc, 1.0))))
        return np.where(pos, lg, lin)

    def states(x):
        x0 = x[C[0]]
        d = wrap(x[C] - x0[None])
        return x0 + np.einsum("cf,cf...->f...", Wt, d), np.max(np.abs(d), axis=0)

    def bracket(v):
        """The corners' range widened by their spread (by their ratio where positive)."""
        vc = v[C]
        lo, hi = np.min(vc, axis=0), np.max(vc, axis=0)
        pad = (hi - lo) + 1e-9 * (1.0 + np.abs(hi))
        pos = lo > 0
        r = np.where(pos, hi / np.where(pos, lo, 1.0), 1.0) * (1.0 + 1e-9)
        return (np.where(pos, lo / r, lo - pad), np.where(pos, hi * r, hi + pad))

    e_lo, e_hi = bracket(res_c["eng"])
    x_e, dx_e = states(res_c["x_eng"])
    end_lo, end_hi = bracket(res_c["end"])
    x_b, _ = states(res_c["x_end"])
    # the type change as the fraction rho of the way from the end of the branch to its
    # start, and a bracket about the interpolated value as wide as the corners' spread (a
    # missed root is no sign change: not certified)
    rho = (res_c["focus_node"] - res_c["end"]) / (start_c - res_c["end"])
    rc = np.einsum("cf,cf->f", Wt, rho[C])
    half = 0.5 * (np.max(rho[C], axis=0) - np.min(rho[C], axis=0)) + 1e-6
    t_lo, t_hi = np.maximum(rc - half, 1e-3), np.minimum(rc + half, 1.0)
    x_t, _ = states(res_c["x_fn"])
    x_t = np.where(np.isfinite(x_t), x_t, x_e)
    R = len(rec_vals)
    if R:
        x_r = np.stack([states(res_c["rec_x"][:, j])[0] for j in range(R)], axis=1)
        x_r = np.where(np.isfinite(x_r), x_r, x_e[:, None])
        rec_has = np.isfinite(res_c["rec_x"][C[0], :, 0])
    else:
        x_r = np.zeros((len(start), 0, x_e.shape[1]))
        rec_has = np.zeros((len(start), 0), bool)
    return {"s:eng": interp(res_c["eng"]), "s:x_eng": x_e,
            "s:eng_lo": e_lo, "s:eng_hi": e_hi, "s:x_tol": 2.0 * dx_e + 1e-6 * (1.0 + np.abs(x_e)),
            "s:type_rho": rc, "s:type_rho_lo": t_lo, "s:type_rho_hi": t_hi, "s:x_type": x_t,
            "s:x_rec": x_r, "s:rec_has": rec_has,
            "s:rec_values": np.broadcast_to(np.asarray(rec_vals, float), (len(start), R)),
            "s:status": res_c["status"][C[0]], "s:n_type": res_c["n_type"][C[0]],
            "s:at_end": res_c["eng_at_end"][C[0]],
            "s:at_boundary": res_c["status"][C[0]] == STATUS.index("boundary"),
            "s:end": interp(res_c["end"]), "s:end_lo": end_lo, "s:end_hi": end_hi,
            "s:x_end": np.where(np.isfinite(x_b), x_b, x_e)}


def outputs(static, fixed, vals, eng, x_eng, fn, fn_conv, x_fn, X, LAM):
    """The per-point quantities of a chunk (both methods) from its lanes' events: the
    engagement ``eng`` and its state, the first type change ``fn`` (its state, and
    whether it converged: 1, 0, or -1 where there is none), the recorded states ``X``
    ``(B, R, n)`` and eigenvalues ``LAM``; the constraint margins at the engagement."""
    problem = static.problem
    model, param = problem.model, problem.param
    res = {"eng": eng, "x_eng": x_eng, "focus_node": fn, "x_fn": x_fn,
           "focus_node_converged": fn_conv}
    for cname, cfn in model.constraints.items():
        def margin(v, x, e, cfn=cfn):
            q = model.parameters({**fixed, **v})
            q[param] = e
            return cfn(x, q)

        res[f"margin_{cname}"] = jax.vmap(margin)(vals, x_eng, eng)
    if static.rec_idx:
        nu, ty = jax.vmap(jax.vmap(classify))(LAM)
        res.update(rec_x=X, rec_eig_re=jnp.real(LAM), rec_eig_im=jnp.imag(LAM),
                   rec_n_unstable=nu, rec_type=ty)
    return res


@filter_jit
def located_chunk(static, vals, fixed, start, stop, settings):
    """One chunk of located points (``vals`` holds the parameters and the ``s:`` seeds):
    the per-point quantities of a branch chunk, and ``certified``."""
    problem, kind = static.problem, static.kind
    model, n = problem.model, problem.model.n
    seeds = {k[2:]: v for k, v in vals.items() if k.startswith("s:")}
    pars = {k: v for k, v in vals.items() if not k.startswith("s:")}
    wrap = model.wrap
    engage = static.engage_idx if kind == "level" else -1

    def lane(v, s, s0):
        p = model.parameters({**fixed, **v})
        seed = {"start": s0, "stop": stop, "at_boundary": s["at_boundary"],
                "u_end": jnp.concatenate([s["x_end"], s["end"][None]]),
                "u_eng": jnp.concatenate([s["x_eng"], s["eng"][None]]), "at_end": s["at_end"],
                "type_rho": s["type_rho"], "type_rho_lo": s["type_rho_lo"],
                "type_rho_hi": s["type_rho_hi"], "x_type": s["x_type"], "x_rec": s["x_rec"],
                "rec_values": s["rec_values"]}
        r = locate_events(problem, p, settings, engage, seed)
        u_e, u_t, end = r["u_eng"], r["u_type"], r["end"]
        eng = u_e[n]
        lo, hi = jnp.minimum(s0, stop), jnp.maximum(s0, stop)

        def within(z, a, b):  # strictly between a and b, in either order
            return (z > jnp.minimum(a, b)) & (z < jnp.maximum(a, b))

        # the end of the branch and the engagement where the neighbours say, the
        # engagement's state near theirs; inside the range
        ok = (r["end_converged"] & (end >= s["end_lo"]) & (end <= s["end_hi"])
              & r["eng_converged"] & (eng >= s["eng_lo"]) & (eng <= s["eng_hi"])
              & (eng > lo) & (eng < hi)
              & jnp.all(jnp.abs(wrap(u_e[:n] - s["x_eng"])) <= s["x_tol"]))
        # the type change and the recorded values on the branch (between its start and
        # end) exactly where the neighbours have them
        has_t = jnp.isfinite(s["type_rho_lo"])
        fn = u_t[n]
        ok = ok & (~has_t | (r["type_converged"] & within(fn, s0, end)))
        inside = within(s["rec_values"], s0, end)
        ok = ok & jnp.all(jnp.where(s["rec_has"], r["rec_converged"] & inside, ~inside))
        x_rec = jnp.where(s["rec_has"][:, None], r["u_rec"][:, :n], jnp.nan)
        lam = jnp.where(s["rec_has"][:, None], r["rec_eigvals"], jnp.nan * (1 + 1j))
        return {"eng": eng, "x_eng": u_e[:n], "fn": jnp.where(has_t, fn, jnp.nan),
                "x_fn": jnp.where(has_t, u_t[:n], jnp.nan),
                "fn_conv": jnp.where(has_t, r["type_converged"].astype(jnp.int8), -1),
                "rec_x": x_rec, "rec_lam": lam, "ok": ok, "it": r["newton_iterations"],
                "end": end, "x_end": jnp.where(s["at_boundary"], r["u_end"][:n], jnp.nan)}

    s0 = jnp.broadcast_to(start, next(iter(pars.values())).shape)
    o = jax.vmap(lane)(pars, seeds, s0)
    res = outputs(static, fixed, pars, o["eng"], o["x_eng"], o["fn"], o["fn_conv"],
                  o["x_fn"], o["rec_x"], o["rec_lam"])
    B = o["eng"].shape[0]
    res.update(n_steps=jnp.zeros(B, jnp.int32), n_rejected=jnp.zeros(B, jnp.int32),
               loop_iterations=o["it"].astype(jnp.int32), status=seeds["status"],
               n_type=seeds["n_type"], eng_at_end=seeds["at_end"], end=o["end"],
               x_end=o["x_end"], certified=o["ok"])
    return res
