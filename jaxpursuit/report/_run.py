"""``reproduce``: run the stages in order, one progress line each, and write the files."""

from __future__ import annotations

import contextlib
import json
import math
import platform
import sys
import time
from pathlib import Path

from . import _compute as C
from . import _figures as F
from . import _paper
from . import _table2 as T

__all__ = ["reproduce", "FILES", "versions"]

#: Everything ``reproduce`` writes (``reachable.*`` only where the sweep engine exists;
#: ``reachable.nc`` only with a netCDF backend).
FILES = ("fig5a.png", "fig5b.png", "fig6.png", "fig7.png", "fig8.png", "table2.csv",
         "table2.md", "fig9a.png", "fig9b.png", "fig10.png", "reachable.png", "reachable.nc",
         "reachable_set.png",
         "summary.json", "report.md")

N_STAGES = 8


class _Progress:
    """One line per stage on ``stream``: its number, name, seconds, total seconds, result."""

    def __init__(self, stream, total: int):
        self.stream = stream
        self.total = total
        self.i = 0
        self.t0 = time.perf_counter()
        self.times: dict[str, float] = {}

    def say(self, text: str) -> None:
        print(text, file=self.stream, flush=True)

    @contextlib.contextmanager
    def stage(self, name: str):
        self.i += 1
        t = time.perf_counter()
        note = {"text": ""}
        try:
            yield note
        except BaseException:
            self._line(name, time.perf_counter() - t, "FAILED")
            raise
        self._line(name, time.perf_counter() - t, note["text"])

    def _line(self, name: str, seconds: float, text: str) -> None:
        self.times[name] = round(seconds, 2)
        self.say(f"[{self.i}/{self.total}] {name:<9} {seconds:6.1f} s   "
                 f"(elapsed {self.elapsed:6.1f} s)   {text}")

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.t0


def versions() -> dict:
    """Versions of jaxpursuit, jax, diffrax and what else made the numbers.

    Returns:
        dict name -> version string for jaxpursuit, jax, jaxlib, diffrax, equinox, numpy,
        matplotlib and xarray (``None`` for a package that is not installed), plus
        ``python`` and ``platform``.
    """
    from importlib.metadata import PackageNotFoundError, version

    import jaxpursuit

    out = {"jaxpursuit": jaxpursuit.__version__}
    for name in ("jax", "jaxlib", "diffrax", "equinox", "numpy", "matplotlib", "xarray"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = None
    out["python"] = platform.python_version()
    out["platform"] = platform.platform()
    return out


def _event(b, kind: str) -> dict | None:
    ev = b.events_of(kind)
    return ev[0] if ev else None


def _events_brief(branches, kinds=("fold", "type_change", "boundary", "hopf")) -> list[dict]:
    out = []
    for b in branches:
        for e in b.event_list():
            if e["kind"] in kinds:
                out.append({"kind": e["kind"], e["param_name"]: e["param"], **e["state"],
                            "converged": e["converged"]})
    return out


def _reachable_stage(res):
    try:
        return C.reachable(res) + (False,)
    except Exception as e:  # the sweep engine is new: keep the rest of the run
        return None, f"the sweep failed: {type(e).__name__}: {e}", True


def reproduce(out="results/paper", quick: bool = False, stream=None) -> dict:
    """Recompute every figure and table of the paper, and the reachable set it asks for.

    Arguments:
        out: the output folder (created).
        quick: reduced resolution (fewer portrait trajectories, saved points and sweep
            grid points); the numbers in ``summary.json`` do not depend on it.
        stream: where the progress lines go (default ``sys.stderr``).

    Returns:
        the summary (also written to ``summary.json``).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res = C.RESOLUTION[bool(quick)]
    prog = _Progress(stream or sys.stderr, N_STAGES)
    prog.say(f"jaxpursuit reproduce: Shekhawat & Sinha's figures and tables into {out}/"
             f"{' (quick)' if quick else ''}; the first call of each kind compiles")
    consts = C.table1_constants()
    S: dict = {"paper": "Shekhawat & Sinha, A Study of the Circular Pursuit Dynamics using "
                        "Bifurcation Theoretic Computational Approach",
               "quick": bool(quick), "out": str(out)}
    S.update({k: consts[k] for k in ("C1", "C2", "V_max")})
    _stages(out, S, prog, res, consts)
    prog.say(f"done in {prog.elapsed:.1f} s")
    return S


def _stages(out: Path, S: dict, prog: _Progress, res: dict, consts: dict) -> None:
    """The seven stages in order; each writes its files and fills its part of ``S`` (one
    block per stage, in the report's order: long, not complex)."""
    eta_e = consts["eta_engage"]
    with prog.stage("fig5") as st:
        ports = C.portraits(res)
        F.fig5(ports[0], out / "fig5a.png", "a")
        F.fig5(ports[1], out / "fig5b.png", "b")
        S["equilibria_fig5"] = [e for p in ports for e in p["equilibria"]]
        st["text"] = "; ".join(f"k = {e['k']:g}: {e['type']} (R, phi) = ({e['R']:.10f}, "
                               f"{e['phi']:.10f})" for e in S["equilibria_fig5"])

    with prog.stage("fig6") as st:
        circle = C.circle2d()
        F.fig6(circle, out / "fig6.png")
        tc = [abs(e["param"]) for e in circle.events_of("type_change")]
        S["k_focus_node_2d"] = tc
        S["fig6"] = {"status": circle.message, "n_points": int(circle.count),
                     "events": _events_brief([circle])}
        st["text"] = (f"{circle.message.split(':')[0]}, {int(circle.count)} points, "
                      f"focus/node at |k| = {tc[0]:.12f}" if tc else circle.message)

    with prog.stage("fig7-8") as st:
        loop = C.halves3d()
        F.fig7(loop, out / "fig7.png")
        F.fig8(loop[0], out / "fig8.png")
        S["fig7_8"] = {"start_eta": C.LOOP_START, "halves": ["k > 0", "k < 0"],
                       "status": [b.message for b in loop],
                       "n_points": [int(b.count) for b in loop],
                       "n_unstable_by_quadrant": C.quadrant_stability(loop),
                       "events": _events_brief(loop)}
        st["text"] = (f"2 halves, {sum(int(b.count) for b in loop)} points, "
                      + "/".join(b.message.split(":")[0] for b in loop)
                      + "; unstable eigenvalues: "
                      + ", ".join(f"{k}: {v}" for k, v in S["fig7_8"]
                                  ["n_unstable_by_quadrant"].items()))

    with prog.stage("table2") as st:
        b, *levels = C.table2_branch()
        items = C.table2_results(b, *levels)
        T.write_csv(out / "table2.csv", items)
        (out / "table2.md").write_text(T.markdown(items))
        bnd, tcv = _event(b, "boundary"), _event(b, "type_change")
        S["eta_engage"] = bnd["param"] if bnd else None
        S["engagement_point"] = bnd["state"] if bnd else None
        S["eta_focus_node"] = tcv["param"] if tcv else None
        S["k_focus_node"] = tcv["state"]["k"] if tcv else None
        S["table2"] = T.summary_rows(items)
        S["table2_branch"] = {"status": b.message, "n_points": int(b.count),
                              "levels": list(b.level_exprs)}
        st["text"] = (f"engagement at eta = {S['eta_engage']:.13f}, focus/node at eta = "
                      f"{S['eta_focus_node']:.13f}; max |ours - paper| per row "
                      + ", ".join(f"{T.max_diff(it):.1e}" for it in items))

    with prog.stage("fig9-10") as st:
        hs = C.histories(res, eta_e)
        F.fig9a(hs["fig9"], eta_e, out / "fig9a.png")
        F.fig9b(hs["fig9"], out / "fig9b.png")
        nums = C.history_numbers(hs)
        F.fig10(hs["fig10"], hs["fig10_paper"], nums["fig10_paper_eta"]["R_star"], eta_e,
                out / "fig10.png")
        S.update(nums)
        S["capture_time_fig9"] = nums["fig9"]["capture_time_from_step"]
        st["text"] = (f"capture R = 1 m {S['capture_time_fig9']:.6f} s after the step; "
                      f"eta = C2/C1: R(600 s) = {nums['fig10']['R_600s']:.4f} m; "
                      f"eta = 0.65: R -> {nums['fig10_paper_eta']['R_star']:.6f} m")

    with prog.stage("reachable") as st:
        ds, why, failed = _reachable_stage(res)
        if ds is None:
            S["reachable"] = {"status": "failed" if failed else "unavailable", "reason": why}
            st["text"] = f"FAILED ({why}); continuing" if failed else f"skipped: {why}"
        else:
            S["reachable"] = {"status": "ok", **C.reachable_numbers(ds, consts)}
            F.reachable_map(ds, consts["V_max"], out / "reachable.png")
            with contextlib.suppress(Exception):  # netCDF needs a backend (scipy)
                ds.to_netcdf(out / "reachable.nc")
            r = S["reachable"]
            st["text"] = (f"{r['grid']['a'][2]} x {r['grid']['omega'][2]} grid, "
                          f"{100 * r['feasible_fraction']:.1f}% engageable, max |eta_min - "
                          f"(a omega/V_max)^2| = {r['eta_min_max_abs_error']:.1e}")

    with prog.stage("reachable-aircraft") as st:
        # the paper's open question for the real aircraft: drag polar, stall, structure
        from ..plot.aero import reachable_set_figure
        from ..reachable.aircraft import figure_grid, reachable_sets

        try:
            a, w, sets = figure_grid(quick=S["quick"])
            ra = {"datasets": reachable_sets(a, w, sets=sets, out_dir=out, chunk=128)}
            reachable_set_figure(ra["datasets"], out / "reachable_set.png")
            counts = {name: int((d["feasible"].values == 1).sum())
                      for name, d in ra["datasets"].items()}
            S["reachable_real_aircraft"] = {
                "status": "ok", "figure": "reachable_set.png", "engageable_points": counts,
                "grid_points": {n: int(d["feasible"].size) for n, d in ra["datasets"].items()},
            }
            st["text"] = "engageable grid points: " + ", ".join(
                f"{k} {v}" for k, v in counts.items())
        except Exception as e:  # keep the rest of the run
            S["reachable_real_aircraft"] = {"status": "failed", "reason": f"{e}"}
            st["text"] = f"FAILED ({e}); continuing"

    with prog.stage("report") as st:
        from . import _markdown

        S["paper_values"] = {
            "eta_engage": _paper.TEXT["eta_engage"], "k_focus_node": _paper.TEXT["k_focus_node"],
            "eta_focus_node": _paper.TEXT["eta_focus_node"],
            "equilibria_fig5": [{"k": k, "R": R, "phi": phi, "type": ty}
                                for k, R, phi, ty in _paper.FIG5],
        }
        S["versions"] = versions()
        S["timings_s"] = {**prog.times, "total_before_report": round(prog.elapsed, 2)}
        S["files"] = [f for f in FILES if (out / f).exists() or f in ("summary.json",
                                                                       "report.md")]
        (out / "report.md").write_text(_markdown.report(S, items))
        _write_json(out / "summary.json", S)
        st["text"] = f"wrote {len(S['files'])} files to {out}/"


def _clean(obj):
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, complex):
        return [obj.real, obj.imag]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):
        return _clean(obj.item())
    return obj


def _write_json(path, obj) -> None:
    with open(path, "w") as fh:
        json.dump(_clean(obj), fh, indent=2, allow_nan=False)
        fh.write("\n")
