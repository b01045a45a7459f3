"""Bifurcation diagrams in the style of AUTO and MatCont plots: each segment of constant
stability drawn in its own colour (solid stable, dashed unstable) and labelled with its
number of unstable eigenvalues, special points marked and labelled with their codes
(``LP`` fold, ``HB`` Hopf, ``BP`` branch point, ``EP`` end on the singular boundary,
``UZ`` a level), one legend under the panels."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import style  # noqa: E402

__all__ = ["bifurcation_diagram", "EVENT_STYLE", "unstable_segments"]

C = style.COLORS

#: Marker, colour, code (written beside the point; ``""``: marker only) and legend text of
#: each event kind, in drawing priority (a point where several events coincide is drawn
#: with the marker of the first and labelled with all codes).
EVENT_STYLE = {
    "fold": dict(marker="s", color=C["vermillion"], code="LP", label="fold (limit point)"),
    "hopf": dict(marker="D", color=C["purple"], code="HB", label="Hopf bifurcation"),
    "branch_point": dict(marker="^", color=C["green"], code="BP", label="branch point"),
    "boundary": dict(marker="P", color=C["black"], code="EP",
                     label="engagement: end on the singular boundary r = 0"),
    "level": dict(marker="*", color=C["orange"], code="UZ", label="level"),
    "stability_change": dict(marker="v", color=C["sky"], code="",
                             label="change of the unstable count"),
    "type_change": dict(marker="o", color=C["blue"], code="", label="focus/node change",
                        mfc="white"),
}

#: Codes of bifurcations: a coinciding stability change is their consequence and is not
#: labelled separately.
_BIFURCATIONS = ("fold", "hopf", "branch_point")


def unstable_segments(n_unstable):
    """Runs of a constant number of unstable eigenvalues along a branch.

    Points where the count is undefined (``-1``: on the singular line) take the count of
    the point before them (of the first defined point at the start), so that a segment
    runs through them.

    Arguments:
        n_unstable: the per-point counts of the valid points of a branch.

    Returns:
        a list of ``(i0, i1, n)``: points ``i0 .. i1 - 1`` (runs overlap by one point so
        that the lines join) have ``n`` unstable eigenvalues.
    """
    nu = np.asarray(n_unstable, int).copy()
    if nu.size == 0:
        return []
    ok = nu >= 0
    if not ok.any():
        return [(0, nu.size, -1)]
    first = int(np.argmax(ok))
    nu[:first] = nu[first]
    for i in range(first + 1, nu.size):
        if nu[i] < 0:
            nu[i] = nu[i - 1]
    runs, start = [], 0
    for i in range(1, nu.size + 1):
        if i == nu.size or nu[i] != nu[start]:
            runs.append((start, min(i + 1, nu.size), int(nu[start])))
            start = i
    return runs


def _color(n):
    return style.UNSTABLE_COLORS[min(max(n, 0), len(style.UNSTABLE_COLORS) - 1)]


def _count_text(n):
    if n < 0:
        return "undefined stability"
    if n == 0:
        return "stable (0 unstable eigenvalues)"
    return f"{n} unstable eigenvalue" + ("s" if n > 1 else "")


def _span(v):
    v = np.asarray(v, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return 0.0, 1.0
    lo, hi = float(v.min()), float(v.max())
    return lo, (hi - lo) or 1.0


def _midpoint(xs, ys, sx, sy):
    """The index of the point halfway along a polyline (lengths in axis-normalized units)
    and the polyline's length."""
    d = np.hypot(np.diff(xs) / sx[1], np.diff(ys) / sy[1])
    d = np.where(np.isfinite(d), d, 0.0)
    s = np.concatenate([[0.0], np.cumsum(d)])
    if s[-1] <= 0:
        return 0, 0.0
    return int(np.searchsorted(s, 0.5 * s[-1])), float(s[-1])


def _clusters(points, sx, sy, tol=0.025):
    """Group events that are within ``tol`` of each other in axis-normalized units."""
    groups = []
    for p in points:
        for g in groups:
            q = g[0]
            if (abs(p["x"] - q["x"]) / sx[1] < tol and abs(p["y"] - q["y"]) / sy[1] < tol):
                g.append(p)
                break
        else:
            groups.append([p])
    return groups


_OFFSETS = [(1, 1), (-1, 1), (1, -1), (-1, -1), (1.4, 0), (-1.4, 0), (0, 1.4), (0, -1.4)]


def _code_label(ax, text, p, pts, curve_pts, sx, sy):
    """Write an event's codes beside it, on the side farthest from the other events and
    the curves (scored in axis-normalized units), inside the axes."""
    px, py = (p["x"] - sx[0]) / sx[1], (p["y"] - sy[0]) / sy[1]
    others = np.array([[(q["x"] - sx[0]) / sx[1], (q["y"] - sy[0]) / sy[1]] for q in pts
                       if abs(q["x"] - p["x"]) / sx[1] > 1e-9
                       or abs(q["y"] - p["y"]) / sy[1] > 1e-9] or [[np.inf, np.inf]])
    cp = curve_pts[np.all(np.isfinite(curve_pts), axis=1)]
    best, score = _OFFSETS[0], -np.inf
    w = 0.025 * len(text) + 0.02   # the label's half-width, roughly
    for ox, oy in _OFFSETS:
        cx, cy = px + ox * (w + 0.02), py + oy * 0.075
        if not (w - 0.05 <= cx <= 1.05 - w and 0.0 <= cy <= 1.05):
            continue
        d_ev = np.min(np.hypot((others[:, 0] - cx) / (w + 0.03), (others[:, 1] - cy) / 0.08))
        d_cv = np.min(np.hypot((cp[:, 0] - cx) / (w + 0.01), (cp[:, 1] - cy) / 0.05)) \
            if cp.size else np.inf
        sc = min(d_ev, 1.5) + 0.7 * min(d_cv, 1.5)
        if sc > score + 1e-9:
            best, score = (ox, oy), sc
    ox, oy = best
    ax.annotate(text, (p["x"], p["y"]), xytext=(5 * np.sign(ox), 5 * np.sign(oy)),
                textcoords="offset points", fontsize=6.5, zorder=6,
                ha="left" if ox > 0 else ("right" if ox < 0 else "center"),
                va="bottom" if oy > 0 else ("top" if oy < 0 else "center"))


@style.styled
def bifurcation_diagram(branches, model=None, path=None, states=None, x_name=None, title=None,
                        events=True, axes=None, event_style=None, counts=True):
    """Plot branches against the continuation parameter (or against a state ``x_name``).

    Each run of a constant number of unstable eigenvalues is one line: solid black when
    stable, dashed and coloured by the count when not, the count written at its middle
    (``counts``). Events are marked; coinciding events (within 2.5 % of the axes) share one
    marker, labelled with all their codes.

    Arguments:
        branches: a :class:`jaxpursuit.Branch` or a list of them (single, not batched).
        model: the model, for state and parameter units in the labels (optional).
        path: write the figure there if given (``.png``, ``.pdf``, ``.svg`` by suffix).
        states: which states to plot (default: all), one panel each.
        x_name: the horizontal variable (default: the continuation parameter); any state.
        title: figure title.
        events: mark the refined events.
        axes: existing axes to draw into (one per state).
        event_style: kind -> entries that replace those of :data:`EVENT_STYLE` (e.g.
            ``{"hopf": {"code": "C", "label": "degenerate centre"}}``).
        counts: write the number of unstable eigenvalues on each segment.

    Returns:
        the matplotlib figure.
    """
    if not isinstance(branches, (list, tuple)):
        branches = [branches]
    b0 = branches[0]
    states = list(states or b0.states)
    xn = x_name or b0.param_name
    sty_all = {k: {**v, **(event_style or {}).get(k, {})} for k, v in EVENT_STYLE.items()}
    if axes is None:
        n = len(states)
        w = style.ONE_COLUMN if n == 1 else style.TWO_COLUMN
        fig, axes = plt.subplots(1, n, figsize=(w, 2.5 if n > 1 else 2.7), squeeze=False)
        axes = axes[0]
    else:
        fig = axes[0].figure
    units = dict(zip(model.states, model.state_units)) if model is not None else {}
    if model is not None:
        units.update({k: v.unit for k, v in model.params.items()})
    data = []
    for b in branches:
        c = int(b.count)
        X = np.asarray(b.x)[:c]
        cols = {b.param_name: np.asarray(b.param)[:c],
                **{s: X[:, j] for j, s in enumerate(b.states)}}
        data.append((b, cols, unstable_segments(np.asarray(b.n_unstable)[:c])))
    present, legend_events, drawn = set(), {}, set()
    sx = _span(np.concatenate([cols[xn] for _, cols, _ in data]))
    for ax, s in zip(axes, states):
        sy = _span(np.concatenate([cols[s] for _, cols, _ in data]))
        _draw_runs(ax, data, xn, s, sx, sy, counts, present)
        if events:
            _draw_events(ax, data, xn, s, sx, sy, sty_all, legend_events, drawn)
    for ax, s in zip(axes, states):
        ax.set_xlabel(style.label(xn, units.get(xn)))
        ax.set_ylabel(style.label(s, units.get(s)))
        ax.grid(True)
        ax.margins(x=0.06, y=0.08)
    handles = _handles(present, legend_events, drawn, sty_all)
    if title:
        fig.suptitle(style.wrap(title, fig))
    fig.tight_layout()
    leg = style.legend_below(fig, handles, ncol=2 if len(axes) > 1 else 1)
    if counts:
        leg.set_title("numbers on the curves: unstable eigenvalues", prop={"size": 7})
    if path:
        style.save(fig, path)
    return fig


def _draw_runs(ax, data, xn, s, sx, sy, counts, present) -> None:
    """Each run of a constant unstable count as one line, its count written at its middle
    where there is room (``counts``); the counts seen are added to ``present``."""
    written = []
    for _b, cols, runs in data:
        xs, ys = cols[xn], cols[s]
        for i0, i1, nu in runs:
            present.add(nu)
            ax.plot(xs[i0:i1], ys[i0:i1], ls="-" if nu == 0 else (0, (4.0, 2.0)),
                    color=_color(nu), lw=1.3 if nu == 0 else 1.1, zorder=2)
            if not counts or nu < 0:
                continue
            im, length = _midpoint(xs[i0:i1], ys[i0:i1], sx, sy)
            px, py = xs[i0 + im], ys[i0 + im]
            near = any(abs(px - qx) / sx[1] < 0.06 and abs(py - qy) / sy[1] < 0.06
                       and n == nu for qx, qy, n in written)
            if length < 0.08 or near:
                continue
            written.append((px, py, nu))
            ax.text(px, py, str(nu), fontsize=6.5, color=_color(nu), ha="center",
                    va="center", zorder=4,
                    bbox=dict(boxstyle="circle,pad=0.18", fc="white", ec=_color(nu),
                              lw=0.6))


def _draw_events(ax, data, xn, s, sx, sy, sty_all, legend_events, drawn) -> None:
    """The events as markers, coinciding ones sharing one marker labelled with all their
    codes; their legend texts go into ``legend_events``, the kinds drawn into ``drawn``."""
    pts = []
    for b, _cols, _ in data:
        for e in b.event_list():
            vals = {b.param_name: e["param"], **e["state"]}
            pts.append({"kind": e["kind"], "x": vals[xn], "y": vals[s],
                        "expr": e.get("expr")})
    order = list(sty_all)
    curve_pts = np.concatenate(
        [np.stack([(cols[xn] - sx[0]) / sx[1], (cols[s] - sy[0]) / sy[1]], axis=1)
         for _, cols, _ in data])
    for g in _clusters(pts, sx, sy):
        g.sort(key=lambda p: order.index(p["kind"]))
        kinds = list(dict.fromkeys(p["kind"] for p in g))
        top = sty_all[kinds[0]]
        drawn.add(kinds[0])
        ax.plot(g[0]["x"], g[0]["y"], ls="none", marker=top["marker"],
                color=top["color"], mfc=top.get("mfc", top["color"]),
                ms=6 if top["marker"] != "*" else 8, mec="k", mew=0.5, zorder=5)
        bif = any(k in _BIFURCATIONS for k in kinds)
        codes = [sty_all[k]["code"] for k in kinds
                 if sty_all[k]["code"] and not (bif and k == "stability_change")]
        for p in g:
            k = p["kind"]
            if bif and k == "stability_change":
                continue
            lab = sty_all[k]["label"] + (
                " " + p["expr"].replace("=", " = ") if k == "level" and p["expr"]
                else "")
            legend_events.setdefault(k, lab)
        if codes:
            _code_label(ax, "/".join(codes), g[0], pts, curve_pts, sx, sy)


def _handles(present, legend_events, drawn, sty_all) -> list:
    """The legend: one line per unstable count, one entry per event kind (a marker where
    it was drawn, the code alone where it was only written beside another's marker)."""
    handles = [plt.Line2D([], [], color=_color(n), ls="-" if n == 0 else (0, (4.0, 2.0)),
                          lw=1.3 if n == 0 else 1.1, label=_count_text(n))
               for n in sorted(present)]
    for k, lab in legend_events.items():
        st = sty_all[k]
        text = f"{st['code']}: {lab}" if st["code"] else lab
        if k in drawn:
            handles.append(plt.Line2D([], [], ls="none", marker=st["marker"],
                                      color=st["color"], mfc=st.get("mfc", st["color"]),
                                      mec="k", mew=0.5, ms=6 if st["marker"] != "*" else 8,
                                      label=text))
        else:  # only written as a code beside another event's marker
            handles.append(plt.Line2D([], [], ls="none", marker="none", label=text))
    return handles
