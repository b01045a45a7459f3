"""A cycle bifurcation of a family continued in a second parameter: :func:`event_curve`
takes a fold of cycles, a period doubling or a Neimark-Sacker point of a
:class:`CycleBranch` and follows it with :func:`jaxpursuit.curves.event_curve`, on the
family's own shooting problem (its section, steps, segments and parameters)."""

from __future__ import annotations

import numpy as np

from .. import curves
from ..models import ModelError
from ._levels import FOLD_NS, bifurcation_level
from ._shooting import cached_shooting_model, floquet, section_params

__all__ = ["event_curve"]

def _kind(event: dict) -> str:
    if event.get("kind") == "fold":
        return "fold"
    if event.get("kind") == "neimark_sacker":
        return "neimark_sacker"
    if event.get("kind") == "level" and event.get("expr") == "det(M+I)":
        return "period_doubling"
    raise ModelError(
        f"a curve starts at a fold of cycles, a period doubling or a Neimark-Sacker point "
        f"(an entry of CycleBranch.folds, period_doublings or neimark_sackers), got an event "
        f"of kind {event.get('kind')!r}")


def event_curve(family, event: dict, param2: str, range=None, *, method=None, settings=None,
                levels=(), throw: bool = False):
    """Continue a cycle bifurcation of ``family`` in its parameter and ``param2``.

    Arguments:
        family: the :class:`CycleBranch` the event belongs to.
        event: an entry of ``family.folds``, ``family.period_doublings`` or
            ``family.neimark_sackers``.
        param2: the second parameter, continued along the curve.
        range: ``(lo, hi)`` of ``param2`` (default: :func:`jaxpursuit.curves.default_range`).
        method: the flow's integrator on the curve (default: the family's).
            ``"rk8-compact"`` compiles the curve, which differentiates the flow twice, in
            about half the time of ``"rk8"``, the same method to rounding.
        settings: :class:`jaxpursuit.Settings` of the curve (default
            :func:`jaxpursuit.curves.curve_settings`).
        levels: extra level expressions reported along the curve (e.g. ``"b=2"``).
        throw: raise where a half of the curve ended in a failure.

    Returns:
        a :class:`jaxpursuit.curves.Curve` in ``(family's parameter, param2)``: its
        ``values`` hold both parameters, the cycle's point on the section and ``period``;
        along a curve of Neimark-Sacker points its events include the strong resonances.
        The curve starts at the event as the family refined it; an event whose
        refinement did not converge is located again on the family's branch, from the
        cycle stored just before it.
    """
    kind = _kind(event)
    setup = event.get("cycle")
    param = event.get("param_name")
    if not setup or param is None:
        raise ModelError("the event carries no cycle setup: give an entry of the family's "
                         "folds, period_doublings or neimark_sackers")
    base = family.model.base_model
    base.check_name(param2)
    if param2 == param:
        raise ModelError(f"the second parameter must differ from the family's, got {param2!r} "
                         "twice; give another parameter (e.g. one of "
                         + ", ".join(k for k in base.params if k != param) + ")")
    m = int(setup["segments"])
    x_ref, v_ref = np.asarray(setup["x_ref"], float), np.asarray(setup["v_ref"], float)
    # the family's shooting model where the method is the same (its section a parameter,
    # given below): a second curve of the model reuses the compiled curve program
    sm = cached_shooting_model(base, param, x_ref, v_ref, m * int(setup["steps"]), m,
                               method or setup.get("method", "rk8"),
                               dict(setup.get("winding", {})))
    b = family.branch
    i = min(max(int(event.get("step", 0)), 0), int(b.count) - 1)
    p0 = float(np.asarray(b.param)[i])
    u0 = np.asarray(b.x)[i]
    pe = float(event["param"])
    reach = max(abs(pe - p0), 1e-3 * (1.0 + abs(pe)))
    stop = pe + reach if pe >= p0 else pe - reach
    test = "fold" if kind == "fold" else bifurcation_level(sm, kind)
    params = {k: v for k, v in setup["params"].items() if k != param}
    sec = {k: float(v) for k, v in section_params(sm, x_ref, v_ref).items()}
    # the family refined the event already: the curve starts there, without a branch to
    # locate it again (a program of its own to compile); an unrefined one is located anew
    located = event if event.get("converged") else None
    c = curves.event_curve(sm, test, (param, param2), start=p0, stop=stop,
                           at={**params, **sec, param: p0}, x0=list(u0), range=range,
                           settings=settings, levels=levels, located=located, throw=throw)
    if kind in ("fold", "neimark_sacker"):
        c.events = _torus_points(sm, c.events, params, (param, param2))
    return c


def _torus_points(sm, events, params, names) -> list:
    """A fold or Neimark-Sacker curve's events with its ``fold_neimark_sacker`` points
    checked: kept, with the pair's angle and the multipliers, where two multipliers form a
    complex pair on the unit circle; dropped where the test's zero is not one: on a fold
    curve a real pair ``nu, 1/nu`` (a neutral saddle cycle, no bifurcation, as on a
    family), on a Neimark-Sacker curve the 1:1 resonance (the pair at 1, reported as
    ``resonance_1:1``) or a fold of neutral saddle cycles."""
    out = []
    for e in events:
        if e["kind"] != FOLD_NS:
            out.append(e)
            continue
        p = sm.base_model.parameters({**params, **{k: e[k] for k in names}})
        mu = floquet(sm, np.asarray(list(e["state"].values()), float), p)
        pair = mu[(np.abs(mu.imag) > 1e-8) & (np.abs(np.abs(mu) - 1.0) < 1e-6)]
        if pair.size:
            out.append({**e, "angle": float(np.abs(np.angle(pair[0]))),
                        "multipliers": [[float(z.real), float(z.imag)] for z in mu]})
    return out
