"""The computations behind ``jaxpursuit reproduce``, one function per stage.

Every number comes from the public API: equilibria and their types from
:func:`jaxpursuit.continuation` (refined events) and :func:`jaxpursuit.simulate.portrait_data`,
time histories from :func:`jaxpursuit.simulate.simulate`, the reachable set from
:func:`jaxpursuit.sweep`. Nothing here solves, differentiates or classifies on its own;
the helpers only sort and compare what the engine returned.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from . import _paper

__all__ = [
    "RESOLUTION",
    "table1_constants",
    "portraits",
    "circle2d",
    "halves3d",
    "quadrant_stability",
    "table2_branch",
    "histories",
    "reachable",
    "split_eigenvalues",
    "match_columns",
]

#: Resolution of the default run and of ``--quick`` (the numbers do not depend on it).
RESOLUTION = {
    False: dict(starts=(9, 7), field=21, n_save=1201, grid=97),
    True: dict(starts=(3, 3), field=7, n_save=301, grid=13),
}

#: The 3-D curve is continued in two halves, each from just above a zero-Hopf fold at
#: eta = 0 to just above the other one. With steps of at most ``LOOP_DS_MAX`` (in
#: ``(r, phi, k, eta)``) a step always lands inside the window ``eta < LOOP_START`` around
#: the far fold (half-width ``asin(sqrt(LOOP_START/eta_e)) = 0.0088`` in the curve's angle), so
#: each half ends there, refined onto ``eta = LOOP_START``.
LOOP_START = 5e-5
LOOP_DS_MAX = 0.02

#: Reachable-set grid: decades of a [m] and omega [rad/s] (log axes).
REACH_A = (1.0, 4.0)
REACH_OMEGA = (-2.0, 1.0)
REACH_START, REACH_STOP = 1e-7, 1.0


def _complex(pairs) -> list[complex]:
    return [complex(re, im) for re, im in pairs]


def table1_constants() -> dict:
    """``C1, C2, eta_engage, eta_focus_node, V_max`` of Table 1 (``jaxpursuit.constants``)."""
    import jaxpursuit as jp

    return {k: float(v) for k, v in jp.constants(jp.paper3d.parameters()).items()}


# ---- Fig. 5 ------------------------------------------------------------------------------
def portraits(res: dict) -> list[dict]:
    """Phase portraits of the real-time 2-D model at the paper's ``k = 0.5, 0.95``
    (``a = 1 m``, ``omega = 1 rad/s``), with the equilibria in the window."""
    from jaxpursuit import simulate as sim

    a = 1.0
    out = []
    for k, *_ in _paper.FIG5:
        d = sim.portrait_data("paper2d_rt", {"k": k, "a": a, "omega": 1.0},
                              n_starts=res["starts"], n_field=res["field"])
        eqs = [
            {"k": k, "r": float(e["x"][0]) / a, "phi": float(e["x"][1]),
             "R": float(e["x"][0]), "type": e["type"], "n_unstable": e["n_unstable"],
             "eigenvalues": [[z.real, z.imag] for z in e["eigvals"]]}
            for e in d.equilibria
        ]
        out.append({"k": k, "data": d, "equilibria": eqs})
    return out


# ---- Fig. 6 ------------------------------------------------------------------------------
def circle2d():
    """The whole equilibrium curve of the 2-D model, continued in ``k`` from the engagement
    fold ``k = -1`` through ``r = 0`` (the desingularized field)."""
    import jaxpursuit as jp

    return jp.continuation("paper2d", -1.0, 1.0, param="k", through_singular=True)


# ---- Figs. 7 and 8 -----------------------------------------------------------------------
def halves3d(start: float = LOOP_START) -> list:
    """The closed curve of equilibria of the 3-D model (Table 1), continued in ``eta``
    through ``r = 0`` in two halves.

    - ``k > 0``: from the stable branch (``r > 0``) at ``eta = start`` over the engagement
      fold ``(r, phi, k) = (0, pi/2, 1)`` to the ``r < 0`` branch, ending at ``eta = start``;
    - ``k < 0``: from the ``r < 0`` branch near ``phi = -pi`` over the fold
      ``(0, -pi/2, -1)`` to the ``r > 0`` branch, ending at ``eta = start``.

    Between them only ``|k| < 0.0088`` around the two zero-Hopf points at ``eta = 0`` is
    left out; ``phi`` runs over ``(-pi, pi)``.

    Returns:
        ``[k > 0 half, k < 0 half]``.
    """
    import jaxpursuit as jp

    # no level events: k = 1 is only touched, at the engagement fold (marked already)
    prob = jp.ContinuationProblem("paper3d", "eta", levels=(), through_singular=True)
    settings = jp.Settings(ds_max=LOOP_DS_MAX)
    eta_e = table1_constants()["eta_engage"]
    # a start guess on the curve (cos s, s, sin s) at s = -pi + d (r < 0, k < 0); Newton
    # corrects it onto the equilibrium at eta = start (the k > 0 half starts from the
    # model's closed form)
    d = math.asin(math.sqrt(start / eta_e))
    x0 = (-math.cos(d), -math.pi + d, -math.sin(d))
    plus = jp.continuation(prob, start, 1.0, settings=settings)
    minus = jp.continuation(prob, start, 1.0, settings=settings, x0=x0)
    return [plus, minus]


def quadrant_stability(branches) -> dict:
    """Unstable-eigenvalue counts seen on each quadrant ``(sign r, sign k)`` of the curve,
    away from ``r = 0`` and ``k = 0``."""
    out: dict[str, list[int]] = {}
    for b in branches:
        c = int(b.count)
        X = np.asarray(b.x)[:c]
        NU = np.asarray(b.n_unstable)[:c]
        ok = (np.abs(X[:, 0]) > 1e-3) & (np.abs(X[:, 2]) > 1e-3) & (NU >= 0)
        for r, k, nu in zip(X[ok, 0], X[ok, 2], NU[ok]):
            key = f"{'A (r > 0)' if r > 0 else 'B (r < 0)'}, {'k > 0' if k > 0 else 'k < 0'}"
            out.setdefault(key, [])
            if int(nu) not in out[key]:
                out[key].append(int(nu))
    return {k: sorted(v) for k, v in sorted(out.items())}


# ---- Table 2 -----------------------------------------------------------------------------
def split_eigenvalues(lam) -> tuple[complex, list[complex], float]:
    """``(speed eigenvalue, (r, phi) pair, product of the pair)`` of three eigenvalues.

    The Jacobian of Eq. 13 is block triangular with ``det = 1`` on the ``(r, phi)`` block,
    so the pair is the one whose product is closest to 1; the pair is ordered as the paper
    prints it (``+i`` first, or the less negative first)."""
    lam = [complex(z) for z in lam]
    best = min(itertools.combinations(range(3), 2),
               key=lambda ij: abs(lam[ij[0]] * lam[ij[1]] - 1.0))
    pair = sorted((lam[i] for i in best), key=lambda z: (-z.imag, -z.real))
    speed = lam[({0, 1, 2} - set(best)).pop()]
    return speed, pair, (pair[0] * pair[1]).real


def match_columns(ours, paper) -> list[complex]:
    """``ours`` permuted to the paper's column order (the assignment of least total
    distance), so that each difference compares like with like."""
    ours = list(ours)
    perm = min(itertools.permutations(range(3)),
               key=lambda p: sum(abs(ours[p[j]] - paper[j]) for j in range(3)))
    return [ours[p] for p in perm]


def paper_rows() -> list[dict]:
    """The paper's Table 2 with its own consistency check: the ``(r, phi)`` pair must
    multiply to ``det J = 1``; for consistent rows, the trace ``lambda_2 + lambda_3`` fixes
    the throttle at which the paper's numbers were computed (``tr = -k/r`` on the branch)."""
    rows = []
    for eta, k, lam in _paper.TABLE2:
        speed, pair, det = split_eigenvalues(lam)
        consistent = abs(det - 1.0) < 5e-3
        rows.append({"eta": eta, "k": k, "eigenvalues": list(lam), "det_pair": det,
                     "consistent": consistent,
                     "minus_trace": round(-(pair[0] + pair[1]).real, 10) if consistent
                     else None})
    return rows


def _level_text(x: float) -> str:
    return repr(float(x))


def table2_branch():
    """The 3-D branch from ``eta = 0.3`` to engagement with level events at the paper's
    throttles and, for each consistent row, where our branch has the paper's trace
    (``k = T r`` with ``T = -(lambda2 + lambda3)``, since ``tr J = -k/r`` on the branch).

    Returns:
        ``(branch, paper rows, {row: eta level}, {row: trace level})``.
    """
    import jaxpursuit as jp

    rows = paper_rows()
    eta_levels = {i: f"eta={_level_text(r['eta'])}" for i, r in enumerate(rows)}
    trace_levels = {i: f"k={_level_text(r['minus_trace'])}*r" for i, r in enumerate(rows)
                    if r["consistent"]}
    prob = jp.ContinuationProblem("paper3d", "eta", (*eta_levels.values(),
                                                     *trace_levels.values()))
    b = jp.continuation(prob, 0.3, 1.0, settings=jp.Settings(max_events=24))
    return b, rows, eta_levels, trace_levels


def table2_results(b, rows, eta_levels, trace_levels) -> list[dict]:
    """Our row at each printed throttle (and at the implied one) beside the paper's."""
    ev = {e["expr"]: e for e in b.events_of("level")}
    out = []
    for i, row in enumerate(rows):
        e = ev.get(eta_levels[i].replace(" ", ""))
        if e is None:
            raise RuntimeError(f"no level event at {eta_levels[i]} on the Table 2 branch "
                               f"({b.message}); the branch must pass this throttle: check "
                               "that the Table 2 parameters and settings are unchanged, else "
                               "report it as a bug")
        lam = _complex(e["eigenvalues"])
        speed, pair, det = split_eigenvalues(lam)
        cols = match_columns(lam, row["eigenvalues"])
        item = {
            "eta": e["param"], "k": e["state"]["k"], "r": e["state"]["r"],
            "phi": e["state"]["phi"], "speed": speed, "pair": pair, "det_pair": det,
            "columns": cols, "converged": e["converged"], "paper": row,
            "diff_k": e["state"]["k"] - row["k"],
            "diff": [c - p for c, p in zip(cols, row["eigenvalues"])],
        }
        if i in trace_levels:
            ei = ev.get(trace_levels[i])
            if ei is not None:
                lam_i = _complex(ei["eigenvalues"])
                cols_i = match_columns(lam_i, row["eigenvalues"])
                item["implied"] = {
                    "expr": trace_levels[i], "eta": ei["param"], "k": ei["state"]["k"],
                    "columns": cols_i, "diff_k": ei["state"]["k"] - row["k"],
                    "diff": [c - p for c, p in zip(cols_i, row["eigenvalues"])],
                    "converged": ei["converged"],
                }
        out.append(item)
    return out


# ---- Figs. 9 and 10 ----------------------------------------------------------------------
def histories(res: dict, eta_engage: float) -> dict:
    """The throttle-step time histories of the real-time 3-D model from the pond centre at
    rest, ``(R, phi, V) = (a, 0, 0)`` (an equilibrium while ``eta = 0``).

    - ``fig9``: step ``0 -> 0.66`` at ``t = 10 s``, stopped at capture ``R = 1 m``;
    - ``fig10``: step to exactly ``eta_engage = C2/C1`` at ``t = 0``, to 600 s;
    - ``fig10_paper``: the paper's printed ``eta = 0.65`` (below ``C2/C1``), to 600 s.

    One compiled solve serves all three (same shapes and events; the capture radius and
    the end time are traced). Dopri8 at ``rtol = atol = 1e-12``.
    """
    from jaxpursuit import simulate as sim

    x0 = sim.centre_state("paper3d_rt")
    kw = dict(n_save=res["n_save"], solver="dopri8", rtol=1e-12, atol=1e-12)
    h9 = sim.simulate("paper3d_rt", x0, t1=200.0, r_capture=1.0,
                      schedules={"eta": sim.step(_paper.STEP_TIME_FIG9, _paper.ETA_FIG9)}, **kw)
    h10 = sim.simulate("paper3d_rt", x0, t1=600.0, r_capture=1e-6,
                       schedules={"eta": sim.step(0.0, eta_engage)}, **kw)
    h10p = sim.simulate("paper3d_rt", x0, t1=600.0, r_capture=1e-6,
                        schedules={"eta": sim.step(0.0, _paper.ETA_FIG10_PAPER)}, **kw)
    return {"fig9": h9, "fig10": h10, "fig10_paper": h10p}


def history_numbers(h: dict) -> dict:
    """The headline numbers of the time histories."""
    import jaxpursuit as jp

    h9, h10, h10p = h["fig9"], h["fig10"], h["fig10_paper"]
    aw = float(h9.params["a"]) * float(h9.params["omega"])
    x_star, ok = jp.find_equilibrium("paper3d_rt", {"eta": _paper.ETA_FIG10_PAPER})

    def at(hist, times):
        return {f"R_{t:g}s": hist.value_at("R", t) for t in times}

    return {
        "fig9": {
            "eta": _paper.ETA_FIG9, "step_time": _paper.STEP_TIME_FIG9,
            "status": h9.status_name, "capture_radius_m": 1.0,
            "capture_time_from_step": h9.event_t - _paper.STEP_TIME_FIG9,
            "capture_time": h9.event_t,
            "at_capture": {"R": float(h9.x_final[0]), "phi": float(h9.x_final[1]),
                           "V": float(h9.x_final[2]), "k": float(h9.x_final[2]) / aw},
            "max_acceleration": float(np.max(h9.columns()["dVdt"])),
            "solver_steps": h9.num_steps,
        },
        "fig10": {
            "eta": float(h10.columns()["eta"][-1]), "status": h10.status_name,
            **at(h10, (100.0, 200.0, 600.0)), "V_600s": float(h10.x_final[2]),
            "solver_steps": h10.num_steps,
        },
        "fig10_paper_eta": {
            "eta": _paper.ETA_FIG10_PAPER, "status": h10p.status_name,
            **at(h10p, (100.0, 200.0, 600.0)),
            "R_star": float(x_star[0]) if bool(ok) else None,
            "solver_steps": h10p.num_steps,
        },
    }


# ---- the reachable engagement set ----------------------------------------------------------
def reachable(res: dict):
    """The minimal engaging throttle over ``(a, omega)`` for the Table 1 aircraft.

    Calls ``jaxpursuit.sweep("paper3d", "eta", 1e-7, 1.0, {"a": a, "omega": omega},
    progress=False, available=1.0)`` with ``a = 10 .. 1e4 m``, ``omega = 0.01 .. 10 rad/s``
    (``n x n`` points, log-spaced).

    Returns:
        ``(dataset, None)``.
    """
    from .. import sweep

    n = res["grid"]
    a = 10.0 ** np.linspace(*REACH_A, n)
    omega = 10.0 ** np.linspace(*REACH_OMEGA, n)
    ds = sweep("paper3d", "eta", REACH_START, REACH_STOP, {"a": a, "omega": omega},
               progress=False, available=1.0)
    return ds, None


def reachable_numbers(ds, consts: dict) -> dict:
    """Summary of the map and its check against ``eta_min = (a omega / V_max)^2``."""
    import jaxpursuit as jp

    p = jp.paper3d.parameters()
    A, W = np.meshgrid(ds["a"].values, ds["omega"].values, indexing="ij")
    eta = ds["eta_min"].transpose("a", "omega").values
    feas = ds["feasible"].transpose("a", "omega").values
    closed = (float(p["rho"]) * float(p["S"]) * float(p["CD"]) * (A * W) ** 2
              / (2.0 * float(p["Tm"])))
    inside = closed <= REACH_STOP
    fin = np.isfinite(eta)
    err = float(np.max(np.abs(eta[fin] - closed[fin]))) if fin.any() else None
    rel = float(np.max(np.abs(eta[fin] / closed[fin] - 1.0))) if fin.any() else None
    margin = np.abs(closed - REACH_STOP) > 1e-9
    ia = int(np.argmin(np.abs(np.log(ds["a"].values / 100.0))))
    iw = int(np.argmin(np.abs(np.log(ds["omega"].values / 1.0))))
    status = ds["status"].values.ravel()
    names = jp.STATUS
    return {
        "call": f"jaxpursuit.sweep('paper3d', 'eta', {REACH_START!r}, {REACH_STOP!r}, "
                "{'a': 10**linspace(1, 4, n), 'omega': 10**linspace(-2, 1, n)}, "
                "progress=False, available=1.0)",
        "grid": {"a": [float(A.min()), float(A.max()), int(A.shape[0])],
                 "omega": [float(W.min()), float(W.max()), int(W.shape[1])]},
        "eta_range": [REACH_START, REACH_STOP],
        "feasible_fraction": float(np.mean(feas == 1)),
        "eta_min_max_abs_error": err,
        "eta_min_max_rel_error": rel,
        "engagement_found_where_expected": bool(np.all(fin[inside & margin])
                                                and not np.any(fin[~inside & margin])),
        "V_max": consts["V_max"],
        "table1_point": {"a": float(ds["a"].values[ia]), "omega": float(ds["omega"].values[iw]),
                         "eta_min": float(eta[ia, iw]), "feasible": int(feas[ia, iw])},
        "status_counts": {names[int(s)]: int(np.sum(status == s)) for s in np.unique(status)},
    }
