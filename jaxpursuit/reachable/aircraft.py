"""The reachable engagement set of the real aircraft (``aero3d``): sweeps over ``(a, omega)``
for the paper's drag and the drag polars, and engagement at a few points at once.

- :func:`reachable_sets` runs the sweeps (one per parameter set) through
  :func:`jaxpursuit.sweep`, with the throttle range that suits each drag model;
- :func:`engagement` runs the same continuation for a few ``(a, omega)`` points at once
  (one compiled batch, reused by every call) and :func:`refine_boundary` bisects a limit
  along a grid line with it;
- :func:`figure_grid` is the grid of the reproduced figure.
"""

from __future__ import annotations

import functools
import pathlib

import numpy as np

from ..models import aero

__all__ = ["reachable_sets", "engagement", "refine_boundary", "figure_grid", "SWEEP_SETTINGS",
           "PAPER_POINT"]

#: The paper's test case: a 10.2 g turn the Table 1 aircraft cannot fly.
PAPER_POINT = (100.0, 1.0)

#: Continuation settings of the sweeps: enough event slots for the stall and structure
#: crossings, Hopf and fold points on the back side of the drag curve, and the engagement.
SWEEP_SETTINGS = dict(max_steps=192, max_events=16, ds_max=0.2)

def _throttle_range(set_name: str, available: float):
    """``(start, stop)`` of the throttle continuation for a parameter set.

    With induced drag the steady speed ratio at a throttle has a slow (back-side) root,
    where the throttle needed grows without bound as ``k -> 0``: the branch is started
    there at ``eta = 2 * available`` and continued *down*; it passes the minimum-drag fold
    and reaches the engagement ``k = 1`` (``r = 0``) exactly when ``eta_min < start``
    (the drag of the steady turn has one minimum in ``k``: checked over the figure's
    ``(a, omega)`` range for both polars).
    Without induced drag (the paper's set) the branch starts near ``k = 0`` at a tiny
    throttle and is continued up, as the paper does."""
    if aero.PARAMETER_SETS[set_name]["K"] > 0:
        return 2.0 * available, 0.0
    return 1e-6, 2.0 * available


def reachable_sets(a, omega, sets=("paper", "textbook", "F18-SA"), available: float = 1.0,
                   out_dir=None, chunk: int = 128, progress=False, settings=None,
                   method="branch") -> dict:
    """The reachable engagement set of ``aero3d`` over the ``(a, omega)`` grid, one sweep
    per parameter set.

    Arguments:
        a, omega: 1-D grid values (positive; the axes are logarithmic).
        sets: parameter sets of :data:`jaxpursuit.models.aero.PARAMETER_SETS`.
        available: the largest throttle (1: full thrust).
        out_dir: write ``reachable_<set>.nc`` there (checkpointed while running).
        chunk, progress: see :func:`jaxpursuit.sweep`.
        settings: continuation :class:`jaxpursuit.Settings` (default
            :data:`SWEEP_SETTINGS`).
        method: ``"branch"`` or ``"seeded"`` (see :func:`jaxpursuit.sweep`).

    Returns:
        set name -> ``xarray.Dataset`` of :func:`jaxpursuit.sweep` (``eta_min``,
        ``feasible``, ``binding``, ``margin_stall``, ``margin_structure``, ...). Grid points
        whose start failed because the model has no steady state at all at the start
        throttle (so ``eta_min > start``: even that throttle cannot hold the target's
        circle) are relabelled ``reached_end`` / not engageable / thrust-bound; the count
        is in the attribute ``no_steady_state_at_start``.
    """
    import jax
    import jax.numpy as jnp

    from ..branch import STATUS, Settings
    from ..sweeps import sweep

    settings = settings or Settings(**SWEEP_SETTINGS)
    out = {}
    for name in sets:
        start, stop = _throttle_range(name, available)
        fixed = aero.PARAMETER_SETS[name]
        path = None if out_dir is None else str(pathlib.Path(out_dir) / f"reachable_{name}.nc")
        ds = sweep(aero.aero3d, "eta", start, stop, {"a": a, "omega": omega}, params=fixed,
                   log=("a", "omega"), available=available, chunk=chunk, out=path,
                   progress=progress, settings=settings, method=method)
        st = ds["status"].values
        failed = st == STATUS.index("start_failed")
        if failed.any():
            A, W = np.meshgrid(ds["a"].values, ds["omega"].values, indexing="ij")
            p = aero.aero3d.parameters({**fixed, "eta": start, "a": A[failed],
                                        "omega": W[failed]})
            x0 = np.asarray(jax.vmap(aero.aero3d.equilibrium)(
                {k: jnp.broadcast_to(v, A[failed].shape) for k, v in p.items()}))
            none = np.zeros_like(failed)
            none[failed] = np.any(~np.isfinite(x0), axis=-1)
            ds["status"].values[none] = STATUS.index("reached_end")
            ds["feasible"].values[none] = 0
            ds["binding"].values[none] = 1
            ds.attrs["no_steady_state_at_start"] = int(none.sum())
            if path is not None:
                ds.to_netcdf(path, engine="scipy")
        ds.attrs["parameter_set"] = name
        out[name] = ds
    return out


@functools.lru_cache(maxsize=1)
def _problem():
    from ..branch import ContinuationProblem

    return ContinuationProblem(aero.aero3d, "eta")


def engagement(a, omega, set_name: str = "F18-SA", *, start=None, stop=None, ds_max=None,
               params=None, available: float = 1.0, batch: int = 8, branches: bool = False):
    """The engagement throttle and the constraint margins there for a few ``(a, omega)``
    points: one vmapped continuation per batch of ``batch`` lanes (compiled once for all
    calls with the same ``batch``), the same branch a sweep follows.

    Arguments:
        a, omega: arrays of equal length (or scalars).
        set_name: the parameter set; ``params`` override single values.
        start, stop, ds_max: per-lane (or scalar) throttle range and largest step; defaults
            those of :func:`reachable_sets` (``ds_max`` 0.2).
        available: the throttle limit that sets the default range.
        batch: lanes per compiled call.
        branches: also return the :class:`jaxpursuit.Branch` of each lane.

    Returns:
        dict of arrays: ``eta_min`` (NaN: no engagement in the range), ``x`` (the
        engagement state), ``margin_<constraint>`` and ``status``; ``branches`` (a list)
        when asked.
    """
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    from ..batch import run_chunked
    from ..branch import K_BOUNDARY, Settings, continuation_batch

    model = aero.aero3d
    a, omega = np.broadcast_arrays(np.atleast_1d(np.asarray(a, float)),
                                   np.atleast_1d(np.asarray(omega, float)))
    n = a.size
    s0, s1 = _throttle_range(set_name, available)
    start = np.broadcast_to(np.asarray(s0 if start is None else start, float), (n,))
    stop = np.broadcast_to(np.asarray(s1 if stop is None else stop, float), (n,))
    dsm = np.broadcast_to(np.asarray(SWEEP_SETTINGS["ds_max"] if ds_max is None else ds_max,
                                     float), (n,))
    fixed = {**aero.PARAMETER_SETS[set_name], **(params or {})}
    model.parameters({**fixed, "a": a, "omega": omega})  # checks names and ranges
    base = Settings(max_steps=256, max_events=16)
    treedef = {}  # the structure of a batch's Branch, for the lanes' branches

    def lanes_fn(c):
        p = model.parameters({**fixed, "a": c["a"], "omega": c["omega"]})
        p.pop("eta")
        P = {k: jnp.broadcast_to(v, (batch,)) for k, v in p.items()}
        st = eqx.tree_at(lambda s: s.ds_max, base, jnp.asarray(c["ds_max"]))  # per lane
        B = continuation_batch(_problem(), jnp.asarray(c["start"]), jnp.asarray(c["stop"]),
                               params=P, settings=st)
        kinds = np.asarray(B.events.kind)
        m = kinds == K_BOUNDARY  # the singular boundary: the engagement k = 1, r = 0
        has = m.any(axis=1)
        j = m.argmax(axis=1)
        rows = np.arange(batch)
        eta = np.where(has, np.asarray(B.events.param)[rows, j], np.nan)
        x = np.where(has[:, None], np.asarray(B.events.x)[rows, j], np.nan)
        res = {"eta_min": eta, "x": x, "status": np.asarray(B.status)}
        q = {k: jnp.asarray(v) for k, v in P.items()} | {"eta": jnp.asarray(eta)}
        for name, fn in model.constraints.items():
            res[f"margin_{name}"] = np.asarray(jax.vmap(fn)(jnp.asarray(x), q))
        if branches:
            leaves, treedef["branch"] = jax.tree.flatten(B)
            res.update({f"branch{i}": np.asarray(v) for i, v in enumerate(leaves)})
        return res

    res = run_chunked(lanes_fn, {"a": a, "omega": omega, "start": start, "stop": stop,
                                 "ds_max": dsm}, batch, progress=False, jit=False, local=True,
                     fixed=True)
    if branches:
        tree = treedef["branch"]
        leaves = [res.pop(f"branch{i}") for i in range(tree.num_leaves)]
        res["branches"] = [jax.tree.unflatten(tree, [jnp.asarray(v[r]) for v in leaves])
                           for r in range(n)]
    return res


def refine_boundary(a, lo, hi, set_name: str = "textbook", limit: str = "thrust",
                    available: float = 1.0, tol: float = 1e-13, max_iter: int = 60,
                    params=None) -> np.ndarray:
    """A limit of the reachable set located along grid lines ``a = const``: bisection in
    ``log omega`` between ``lo`` and ``hi`` (a bracket, e.g. two neighbouring sweep points
    on either side), every evaluation a batch of :func:`engagement` continuations.

    Arguments:
        a, lo, hi: arrays (one grid line each).
        limit: ``"thrust"`` (``eta_min = available``; no engagement counts as above it),
            or a constraint name (``"stall"``, ``"structure"``: its margin is zero).
        tol: stop when the bracket is below ``tol`` relative.

    Returns:
        ``omega`` on the limit for each line (NaN where ``[lo, hi]`` does not bracket it).
    """
    a = np.atleast_1d(np.asarray(a, float))
    lo, hi = (np.broadcast_to(np.asarray(v, float), a.shape).copy() for v in (lo, hi))

    def g(w):
        e = engagement(a, w, set_name, params=params, available=available)
        if limit == "thrust":
            return np.where(np.isfinite(e["eta_min"]), e["eta_min"] - available, 1.0)
        return -e[f"margin_{limit}"]

    g_lo, g_hi = g(lo), g(hi)
    ok = np.sign(g_lo) != np.sign(g_hi)
    for _ in range(max_iter):
        if np.all(np.abs(np.log(hi / lo)) < tol):
            break
        mid = np.sqrt(lo * hi)
        gm = g(mid)
        same = np.sign(gm) == np.sign(g_lo)
        lo, g_lo = np.where(same, mid, lo), np.where(same, gm, g_lo)
        hi = np.where(same, hi, mid)
    return np.where(ok, np.sqrt(lo * hi), np.nan)


def figure_grid(n: int = 48, quick: bool = False):
    """``(a, omega, sets)`` of the reproduced reachable-set figure: ``a`` in 50 m .. 20 km
    and ``omega`` in 0.003 .. 3 rad/s on ``n`` log-spaced points each, all three parameter
    sets; ``quick``: only ``F18-SA`` on an 8 x 16 grid through ``(1000 m, 0.1 rad/s)``."""
    if quick:
        a, w = 1000.0 * 10 ** (np.arange(-3, 5) * 0.2), 0.1 * 10 ** (np.arange(-10, 6) * 0.07)
        return a, w, ("F18-SA",)
    return np.geomspace(50.0, 2e4, n), np.geomspace(3e-3, 3.0, n), ("paper", "textbook",
                                                                      "F18-SA")
