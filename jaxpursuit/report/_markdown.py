"""``report.md``: one page with every figure, each paper number beside ours, and why they
differ where they do. Text only; every number comes from the summary."""

from __future__ import annotations

import math

from . import _paper
from ._table2 import fmt, max_diff, verdict

__all__ = ["report"]


def _g(x, digits=13) -> str:
    return "n/a" if x is None else f"{x:.{digits}g}"


def _headline(S: dict) -> list[str]:
    eq = {e["k"]: e for e in S["equilibria_fig5"]}
    f9, f10, f10p = S["fig9"], S["fig10"], S["fig10_paper_eta"]
    p5 = {k: (R, phi, ty) for k, R, phi, ty in _paper.FIG5}
    rows = [
        ("C1 = Tm/(m a omega^2)", "-", _g(S["C1"]), "Table 1"),
        ("C2 = rho a S CD/(2m)", "-", _g(S["C2"]), "Table 1"),
        ("V_max = sqrt(2 Tm/(rho S CD)) [m/s]", "-", _g(S["V_max"]), "top speed at full thrust"),
        ("engagement throttle eta_e (k = 1, r = 0)", _paper.TEXT["eta_engage"],
         _g(S["eta_engage"]), "refined boundary event; the paper rounds to 2 digits"),
        ("focus/node change, 2-D", "k = 2/sqrt(5) = 0.894",
         "k = " + ", ".join(sorted({f"+-{k:.15f}" for k in S["k_focus_node_2d"]})),
         "refined type-change events on all four branches"),
        ("focus/node change, 3-D", "k = 0.894 at eta ~ 0.52",
         f"k = {S['k_focus_node']:.15f} at eta = {S['eta_focus_node']:.13f}",
         "= 0.8 eta_e, the same k as in 2-D: the Jacobian is block triangular, so, "
         "contrary to the paper's remark, the critical k follows analytically"),
    ]
    e = S.get("engagement_point")
    if e:
        rows.append(("engagement point (r, phi, k) at eta_e", "(0, 90 deg, 1)",
                     f"({e['r']:.1e}, {math.degrees(e['phi']):.10f} deg, {e['k']:.12f})",
                     "agrees (refined onto r = 0 on the desingularized field)"))
    for k in (0.5, 0.95):
        e, (R, phi, ty) = eq[k], p5[k]
        note = "agrees"
        if f"{e['phi']:.3f}" != f"{phi:.3f}":
            note = (f"the paper truncates phi: {e['phi']:.4f} rounds to {e['phi']:.3f}, not "
                    f"{phi:.3f}")
        rows.append((f"Fig. 5 equilibrium, k = {k:g}", f"({R:.3f} m, {phi:.3f} rad), {ty}",
                     f"({e['R']:.10f}, {e['phi']:.10f}), {e['type']}", note))
    rows += [
        ("Fig. 9: eta = 0.66 at t = 10 s", "\"an engagement is achieved\"",
         f"R = 1 m {f9['capture_time_from_step']:.6f} s after the step; k = "
         f"{f9['at_capture']['k']:.6f}, phi = {f9['at_capture']['phi']:.6f} rad there",
         "agrees; the paper gives no time"),
        ("Fig. 10: step to the engagement throttle", "eta = 0.65: R -> 0 only asymptotically",
         f"eta = C2/C1: R(100, 200, 600 s) = {f10['R_100s']:.4f}, {f10['R_200s']:.4f}, "
         f"{f10['R_600s']:.4f} m -> 0; eta = 0.65: R -> R* = {f10p['R_star']:.6f} m",
         "0.65 is below C2/C1 = 0.6501355: R cannot reach 0"),
    ]
    out = ["| quantity | paper | jaxpursuit | note |", "|---|---|---|---|"]
    out += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    return out


def _table2(items) -> list[str]:
    out = ["| eta (paper) | k: paper / ours | max abs diff at printed eta | eta of the "
           "paper's trace | max abs diff there | verdict |", "|---|---|---|---|---|---|"]
    for it in items:
        p = it["paper"]
        imp = it.get("implied")
        out.append(
            f"| {p['eta']:.3f} | {p['k']:.3f} / {it['k']:.6f} | {max_diff(it):.1e} | "
            + (f"{imp['eta']:.5f} | {max_diff(it, 'implied'):.1e}" if imp else "- | -")
            + f" | {verdict(it)} |")
    return out


def _reachable(S: dict) -> list[str]:
    r = S["reachable"]
    if r.get("status") != "ok":
        return ["*Not computed in this run:* " + r.get("reason", "") + ". `reachable.png` "
                "appears once `jaxpursuit.sweep` is installed."]
    g = r["grid"]
    tp = r["table1_point"]
    a, w, grav = 100.0, 1.0, 9.81
    n_req = math.sqrt(1.0 + (a * w * w / grav) ** 2)
    return [
        "![reachable set](reachable.png)",
        "",
        f"The paper's conclusion leaves open which `(a, omega)` the aircraft can engage. "
        f"Sweeping `eta` from {r['eta_range'][0]:g} to {r['eta_range'][1]:g} over a "
        f"{g['a'][2]} x {g['omega'][2]} log grid (a = {g['a'][0]:g}..{g['a'][1]:g} m, "
        f"omega = {g['omega'][0]:g}..{g['omega'][1]:g} rad/s): engagement is possible "
        f"exactly where `a omega <= V_max = {S['V_max']:.4f} m/s`; the minimal throttle is "
        f"`eta_min = (a omega / V_max)^2` (largest deviation of the continuation from it "
        f"{r['eta_min_max_abs_error']:.1e}). The Table 1 case needs eta = "
        f"{tp['eta_min']:.10f}. Caveat: the paper's drag has no lift-induced part; a real "
        f"aircraft turning at a = 100 m, omega = 1 rad/s would pull {n_req:.1f} g.",
        *_real_aircraft(S),
    ]


def _real_aircraft(S: dict) -> list[str]:
    r = S.get("reachable_real_aircraft", {})
    if r.get("status") != "ok":
        return []
    counts = ", ".join(f"{k}: {v} of {r['grid_points'][k]}"
                       for k, v in r["engageable_points"].items())
    return [
        "",
        "### The real aircraft (drag polar, stall, structure)",
        "",
        "![reachable set of the real aircraft](reachable_set.png)",
        "",
        "With lift-induced drag (`aero3d`, parameter sets `textbook` and `F18-SA`) the "
        "reachable set shrinks from the half-plane `a omega <= V_max` to a narrow band, "
        "bounded by the sustained-turn thrust limit on both sides and by stall; the "
        "structural limit never binds at Table 1's thrust, and the paper's test point is "
        f"unreachable. Engageable grid points — {counts}.",
    ]


def report(S: dict, items: list[dict]) -> str:
    """The text of ``report.md`` from the summary ``S`` and the Table 2 comparison (the
    page's lines in reading order: long, not complex)."""
    v = S["versions"]
    quad = S["fig7_8"]["n_unstable_by_quadrant"]
    t_total = S["timings_s"].get("total_before_report", float("nan"))
    lines = [
        "# Shekhawat & Sinha, recomputed by jaxpursuit",
        "",
        f"`jaxpursuit reproduce{' --quick' if S['quick'] else ''}` with jaxpursuit "
        f"{v['jaxpursuit']}, jax {v['jax']}, diffrax {v['diffrax']} ({t_total:.0f} s, "
        "compilation included). Every number is recomputed from the paper's equations "
        "(Eq. 3, 5, 13) and Table 1 (`a = 100 m`, `omega = 1 rad/s` unless stated); "
        "`summary.json` holds them at full precision, `table2.md` the whole Table 2.",
        "",
        "## The paper's numbers beside ours",
        "",
        *_headline(S),
        "",
        "## Figures",
        "",
        "| | |",
        "|---|---|",
        "| ![Fig. 5(a)](fig5a.png) | ![Fig. 5(b)](fig5b.png) |",
        "",
        "Fig. 5: phase portraits in real time (`a = omega = 1`), equilibria typed by the "
        "engine (stable focus at k = 0.5, stable node at k = 0.95), as in the paper.",
        "",
        "![Fig. 6](fig6.png)",
        "",
        "Fig. 6: the 2-D equilibria form one closed curve `(r, phi, k) = (cos s, s, sin s)`, "
        "continued through `r = 0` on the desingularized field (the engagement points "
        "`(0, +-pi/2, +-1)` are ordinary folds, `LP/EP`). The points at `k = 0` pass the "
        "Hopf test, but they are degenerate centres (`C`: `H = r^2/2 - r cos phi` is "
        "conserved), not Hopf bifurcations: no limit cycle is born. The level `k = 1` (`UZ`) "
        "is reached only at the engagement fold.",
        "",
        "![Fig. 7](fig7.png)",
        "",
        "![Fig. 8](fig8.png)",
        "",
        "Figs. 7-8: the same closed curve for the 3-D model, continued in `eta` through "
        "`r = 0` (folds at `eta = eta_e`, zero-Hopf points `{0, +-i}` at `eta = 0`). "
        "Unstable eigenvalues per branch: "
        + "; ".join(f"{k}: {'/'.join(map(str, n))}" for k, n in quad.items())
        + ". So the speed dynamics change the stability of the `k < 0` branches, as the "
        "paper says, and the whole `r > 0, k > 0` branch is stable. (That change comes "
        "from the paper's drag `C2 k^2`, which is even in `k` and so accelerates a pursuer "
        "moving backwards; with drag opposing motion, as in the `aero3d` model, the `k < 0` "
        "branches keep the 2-D model's stability — see docs/aircraft.md.) Fig. 8 shows the "
        "`k > 0` half (the paper's focus): the `k < 0` half has the same `r(eta)` and "
        "`-k(eta)`, and its two unstable branches drawn on top of each other would read as "
        "a solid line; Fig. 7 shows all four. `phi` is on `(-pi, pi)` in Figs. 7-8 and on "
        "`[-pi/2, 3pi/2]` in Fig. 6 (continued from `k = -1`): the same curve modulo `2 pi`.",
        "",
        "| | |",
        "|---|---|",
        "| ![Fig. 9(a)](fig9a.png) | ![Fig. 9(b)](fig9b.png) |",
        "",
        "![Fig. 10](fig10.png)",
        "",
        f"Figs. 9-10: from the centre at rest, throttle step to {_paper.ETA_FIG9:g} at "
        "t = 10 s (the pursuer exceeds the target's speed and captures), and to exactly "
        "`eta_e` at t = 0 (R decreases ever more slowly and reaches 0 only as t -> inf). "
        "At the paper's printed 0.65 the distance does not go to 0.",
        "",
        "## Table 2",
        "",
        *_table2(items),
        "",
        "The paper prints `eta` to three digits. Where its eigenvalues fit a nearby "
        "throttle better than the printed one, the table gives that throttle: where our "
        "branch has the paper's trace `lambda2 + lambda3`, and the residual difference there "
        "is the paper's own "
        "precision (its `(r, phi)` pairs multiply to 0.9992-0.9999 instead of 1). The "
        "`eta = 0.649` row is inconsistent: the `(r, phi)` block of the Jacobian has "
        "`det J = 1` at every equilibrium, so its two eigenvalues must multiply to 1, but "
        f"the paper's -0.02910 and -30.435 multiply to {0.02910 * 30.435:.3f}; and its "
        "-0.0428 is the speed eigenvalue `-2 C2 k`, in the wrong column. Ours at 0.649: "
        + ", ".join(fmt(c, 6) for c in items[-1]["columns"]) + ".",
        "",
        "## The reachable engagement set",
        "",
        *_reachable(S),
        "",
    ]
    return "\n".join(lines)
