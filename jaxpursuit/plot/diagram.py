"""Bifurcation diagrams in the paper's style: solid stable, dashed unstable, events marked."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["bifurcation_diagram", "EVENT_STYLE"]

EVENT_STYLE = {
    "fold": dict(marker="s", color="tab:red", label="fold"),
    "hopf": dict(marker="D", color="tab:purple", label="Hopf"),
    "branch_point": dict(marker="X", color="tab:brown", label="branch point"),
    "stability_change": dict(marker="v", color="tab:orange", label="stability change"),
    "type_change": dict(marker="o", color="tab:blue", label="focus/node change"),
    "level": dict(marker="*", color="tab:green", label="level"),
    "boundary": dict(marker="P", color="black", label="singular boundary (engagement)"),
}


def _segments(stable, defined):
    """Index runs of constant stability (runs overlap by one point so lines join)."""
    runs, start = [], 0
    n = len(stable)
    for i in range(1, n + 1):
        if i == n or stable[i] != stable[start] or defined[i] != defined[start]:
            runs.append((start, min(i + 1, n), stable[start], defined[start]))
            start = i
    return runs


def bifurcation_diagram(branches, model=None, path=None, states=None, x_name=None, title=None,
                        events=True, axes=None):
    """Plot branches against the continuation parameter (or against a state ``x_name``).

    Arguments:
        branches: a :class:`jaxpursuit.Branch` or a list of them (single, not batched).
        model: the model, for state units in the labels (optional).
        path: write a PNG there if given.
        states: which states to plot (default: all), one panel each.
        x_name: the horizontal variable (default: the continuation parameter); any state.
        title: figure title.
        events: mark the refined events.
        axes: existing axes to draw into (one per state).

    Returns:
        the matplotlib figure.
    """
    if not isinstance(branches, (list, tuple)):
        branches = [branches]
    b0 = branches[0]
    states = list(states or b0.states)
    xn = x_name or b0.param_name
    if axes is None:
        fig, axes = plt.subplots(1, len(states), figsize=(4.2 * len(states), 3.8),
                                 squeeze=False)
        axes = axes[0]
    else:
        fig = axes[0].figure
    units = dict(zip(model.states, model.state_units)) if model is not None else {}
    if model is not None:
        units.update({k: v.unit for k, v in model.params.items()})
    seen = set()
    for b in branches:
        c = int(b.count)
        P = np.asarray(b.param)[:c]
        X = np.asarray(b.x)[:c]
        nu = np.asarray(b.n_unstable)[:c]
        cols = {b.param_name: P, **{s: X[:, j] for j, s in enumerate(b.states)}}
        xs = cols[xn]
        defined = nu >= 0
        # undefined points (on the singular line) join their neighbours' style
        stab = np.where(defined, nu == 0, False)
        for ax, s in zip(axes, states):
            ys = cols[s]
            for i0, i1, st, _df in _segments(list(stab), list(np.ones_like(defined))):
                ax.plot(xs[i0:i1], ys[i0:i1], "-" if st else "--", color="k",
                        lw=1.6 if st else 1.2)
            if events:
                for e in b.event_list():
                    sty = EVENT_STYLE[e["kind"]]
                    vals = {b.param_name: e["param"], **e["state"]}
                    lab = sty["label"] if e["kind"] not in seen else None
                    ax.plot(vals[xn], vals[s], ls="none", marker=sty["marker"],
                            color=sty["color"], ms=7, label=lab, mec="k", mew=0.5)
                    seen.add(e["kind"])
    for ax, s in zip(axes, states):
        ax.set_xlabel(f"{xn} [{units.get(xn, '-')}]")
        ax.set_ylabel(f"{s} [{units.get(s, '-')}]")
        ax.grid(alpha=0.3)
    handles = {"stable": plt.Line2D([], [], color="k", ls="-"),
               "unstable": plt.Line2D([], [], color="k", ls="--")}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    ncol = min(4, len(handles))
    fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=ncol,
               frameon=False, fontsize=8)
    nrows = -(-len(handles) // ncol)
    if title:
        fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.06 * nrows + 0.02, 1, 0.95 if title else 1))
    if path:
        fig.savefig(path, dpi=130)
        plt.close(fig)
    return fig
