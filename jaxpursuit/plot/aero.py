"""The reachable engagement set of the real aircraft: sweeps of ``aero3d`` over ``(a, omega)``
for the paper's drag and the drag polars, drawn side by side with the closed-form limits.

This module drives the engines; its own arithmetic is only the bisection of
:func:`refine_boundary` and the relabelling of start failures in :func:`reachable_sets`:

- :func:`reachable_sets` runs the sweeps (one per parameter set) through
  :func:`jaxpursuit.sweep`, with the throttle range that suits each drag model;
- :func:`engagement` runs the same continuation for a few ``(a, omega)`` points at once
  (one compiled batch, reused by every call) and :func:`refine_boundary` bisects a limit
  along a grid line with it;
- :func:`reachable_set_figure` draws them: ``eta_min`` on log axes, the thrust, stall and
  structural boundaries of :func:`jaxpursuit.reachable.limits.boundary_curves`, the points where
  a constraint binds filled and hatched, and the paper's test point ``(100 m, 1 rad/s)``;
- :func:`reproduce_reachable_set` does both and writes the datasets and the figure.
"""

from __future__ import annotations

import functools
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..models import aero  # noqa: E402
from ..reachable import limits  # noqa: E402
from . import style  # noqa: E402
from .maps import reachable_heatmap  # noqa: E402

__all__ = ["reachable_sets", "engagement", "refine_boundary", "reachable_set_figure",
           "reproduce_reachable_set", "SWEEP_SETTINGS", "PAPER_POINT"]

#: The paper's test case: a 10.2 g turn the Table 1 aircraft cannot fly.
PAPER_POINT = (100.0, 1.0)

#: Continuation settings of the sweeps: enough event slots for the stall and structure
#: crossings, Hopf and fold points on the back side of the drag curve, and the engagement.
SWEEP_SETTINGS = dict(max_steps=192, max_events=16, ds_max=0.2)

_STYLES = {"thrust": (style.COLORS["black"], (0, (4, 2))),
           "stall": (style.COLORS["blue"], "-."),
           "structure": (style.COLORS["vermillion"], (0, (1, 1.5)))}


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
                   out_dir=None, chunk: int = 128, progress=False, settings=None) -> dict:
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
                   progress=progress, settings=settings)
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

    from ..branch import Settings, continuation_batch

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
    out = {"eta_min": [], "x": [], "status": [], "branches": []}
    out.update({f"margin_{c}": [] for c in model.constraints})
    for i0 in range(0, n, batch):
        idx = np.minimum(np.arange(i0, i0 + batch), n - 1)
        p = model.parameters({**fixed, "a": a[idx], "omega": omega[idx]})
        p.pop("eta")
        P = {k: jnp.broadcast_to(v, (batch,)) for k, v in p.items()}
        st = eqx.tree_at(lambda s: s.ds_max, base, jnp.asarray(dsm[idx]))  # per lane
        B = continuation_batch(_problem(), jnp.asarray(start[idx]), jnp.asarray(stop[idx]),
                               params=P, settings=st)
        kinds = np.asarray(B.events.kind)
        m = (kinds == 7)  # the singular boundary: the engagement k = 1, r = 0
        has = m.any(axis=1)
        j = m.argmax(axis=1)
        rows = np.arange(batch)
        eta = np.where(has, np.asarray(B.events.param)[rows, j], np.nan)
        x = np.where(has[:, None], np.asarray(B.events.x)[rows, j], np.nan)
        take = slice(0, min(batch, n - i0))
        out["eta_min"].append(eta[take])
        out["x"].append(x[take])
        out["status"].append(np.asarray(B.status)[take])
        for c, fn in model.constraints.items():
            q = {k: np.asarray(v) for k, v in P.items()}
            q["eta"] = eta
            mg = np.asarray(jax.vmap(fn)(jnp.asarray(x), {k: jnp.asarray(v) for k, v in
                                                            q.items()}))
            out[f"margin_{c}"].append(mg[take])
        if branches:
            out["branches"] += [jax.tree.map(lambda z, r=r: z[r], B)
                                for r in range(take.stop)]
    res = {k: np.concatenate(v) for k, v in out.items() if k != "branches"}
    if branches:
        res["branches"] = out["branches"]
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


def _curve_label(lab: str) -> str:
    """A boundary label of :func:`jaxpursuit.reachable.limits.boundary_curves` with symbols."""
    return (lab.replace("eta_min", style.symbol("eta_min"))
            .replace("C_Lmax", "C$_\\mathregular{L,max}$").replace("C_L", style.symbol("C_L")))


@style.styled
def reachable_set_figure(datasets: dict, path=None, available: float = 1.0,
                         point=PAPER_POINT, n_curve: int = 400, title=None):
    """Panels of ``eta_min`` over ``(a, omega)`` (log axes), one per parameter set, with the
    closed-form thrust, stall and structural boundaries (``curves=`` of
    :func:`jaxpursuit.plot.maps.reachable_heatmap`), the constraint-bound points filled and
    hatched, and the paper's test point marked with its closed-form requirements; one
    legend under the panels.

    Arguments:
        datasets: set name -> dataset of :func:`reachable_sets`.
        path: write the figure there (``.png``, ``.pdf``, ``.svg`` by suffix).
        available: the throttle limit drawn.
        point: the ``(a, omega)`` point to mark (default the paper's ``(100 m, 1 rad/s)``).
        n_curve: points per boundary curve.
        title: the figure's title.

    Returns:
        the matplotlib figure.
    """
    names = list(datasets)
    w = style.TWO_COLUMN if len(names) > 1 else style.ONE_COLUMN
    fig, axes = plt.subplots(1, len(names), figsize=(w, 2.75), squeeze=False)
    handles = {}
    for ax, name in zip(axes[0], names):
        ds = datasets[name]
        A = np.geomspace(float(ds["a"].min()), float(ds["a"].max()), n_curve)
        curves = []
        for xs, ys, lab in limits.boundary_curves(A, name, available=available):
            ys = np.where(np.asarray(ys) > 0, ys, np.nan)
            if np.isfinite(ys).any():
                curves.append((xs, ys, _curve_label(lab)))
        reachable_heatmap(ds, None, x="a", y="omega", available=available,
                          curves=curves, ax=ax, title=f"{name} drag", products=False)
        # distinct styles per kind of limit
        lines = ax.get_lines()[-len(curves):] if curves else []
        for ln, (_, _, lab) in zip(lines, curves):
            color, ls = _STYLES.get(lab.split()[0], (style.COLORS["black"], "--"))
            ln.set_color(color)
            ln.set_linestyle(ls)
        leg = ax.get_legend()
        restyled = {ln.get_label(): ln for ln in lines}
        for h in leg.legend_handles:
            lab = h.get_label()
            key = "thrust" if lab.startswith("thrust") else lab.split(";")[0]
            text = (f"thrust limit ({style.symbol('eta_min')} = {available:g})"
                    if key == "thrust" else
                    key + ("; grid points circled" if ";" in lab else ""))
            if key not in handles:
                h = restyled.get(lab, h)
                handles[key] = (h, text)
        leg.remove()
        if point is not None:
            req = limits.steady_engagement(point[0], point[1], set_name=name)
            (mk,) = ax.plot([point[0]], [point[1]], marker="*", ms=9, color="w",
                            mec="k", mew=0.6, ls="none", zorder=6,
                            label=f"the paper's point a = {point[0]:g} m, "
                                  f"\u03c9 = {point[1]:g} rad/s")
            handles.setdefault("point", (mk, mk.get_label()))
            ax.annotate(f"\u2606 needs {style.symbol('eta_min')} = "
                        f"{float(req['eta_min']):.3g},\nn = {float(req['n_req']):.3g}, "
                        f"{style.symbol('C_L')} = {float(req['CL_req']):.3g}",
                        (0.97, 0.97), xycoords="axes fraction", ha="right", va="top",
                        fontsize=6.5, zorder=6)
        if ax is not axes[0][0]:
            ax.set_ylabel("")
    fig.suptitle(title or "Reachable engagement set of the Table 1 aircraft: "
                 f"{style.symbol('eta_min')} \u2264 {available:g} within stall and structure")
    fig.tight_layout(w_pad=0.6)
    style.legend_below(fig, [h for h, _ in handles.values()],
                       [t for _, t in handles.values()], ncol=2)
    if path:
        style.save(fig, path)
    return fig


def reproduce_reachable_set(out_dir, n: int = 48, quick: bool = False, progress=False) -> dict:
    """The answer to the paper's open question for a real aircraft: the reachable set of the
    Table 1 aircraft with the paper's drag, the textbook polar and the F18-SA polar.

    Arguments:
        out_dir: where ``reachable_<set>.nc`` and ``reachable_set.png`` go.
        n: grid points per axis (``a`` in 50 m .. 20 km, ``omega`` in 0.003 .. 3 rad/s).
        quick: only ``F18-SA`` on an 8 x 16 grid through ``(1000 m, 0.1 rad/s)``.
        progress: a line per chunk on stderr.

    Returns:
        ``{"datasets": ..., "figure": path}``.
    """
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if quick:
        a, w = 1000.0 * 10 ** (np.arange(-3, 5) * 0.2), 0.1 * 10 ** (np.arange(-10, 6) * 0.07)
        sets = ("F18-SA",)
    else:
        a, w = np.geomspace(50.0, 2e4, n), np.geomspace(3e-3, 3.0, n)
        sets = ("paper", "textbook", "F18-SA")
    dsets = reachable_sets(a, w, sets=sets, out_dir=out, chunk=128, progress=progress)
    fig = out / "reachable_set.png"
    reachable_set_figure(dsets, fig)
    return {"datasets": dsets, "figure": fig}
