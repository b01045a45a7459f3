"""First cycles to continue: from a Hopf point (the normal form's small circle) or from a
simulated orbit that returns to its section (the period from the first close return)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from ..branch import (
    find_equilibrium,
)
from ..curves import lyapunov1
from ..models import Model, ModelError, get_model
from ._flow import check_method, flow

__all__ = ["CycleGuess", "from_hopf", "from_orbit"]


@dataclass
class CycleGuess:
    """A first cycle: a point on it, its period, and the parameter value it belongs to.

    Fields: ``param`` (the continued parameter's name), ``value`` (its value), ``x``
    (a point of the orbit, ``(n,)``), ``period``, ``params`` (the other parameters),
    ``amplitude`` (distance of ``x`` from the equilibrium, for cycles from a Hopf point),
    ``l1`` (the first Lyapunov coefficient used, NaN where none), ``winding`` (periodic
    state -> whole turns it makes in one period, for a rotation that closes only modulo
    the state's period; empty for an orbit that closes).
    """

    param: str
    value: float
    x: np.ndarray
    period: float
    params: dict = field(default_factory=dict)
    amplitude: float = math.nan
    l1: float = math.nan
    winding: dict = field(default_factory=dict)


def _hopf_point(model: Model, hopf):
    if isinstance(hopf, dict):
        return float(hopf["param"]), model.state_vector(hopf["state"])
    value, x = hopf
    return float(value), model.state_vector(x)


def _critical_pair(A):
    lam, V = np.linalg.eig(np.asarray(A))
    up = np.where(lam.imag > 0)[0]
    if len(up) == 0:
        raise ModelError("no complex pair of eigenvalues at this point: not a Hopf point")
    i = up[np.argmin(np.abs(lam[up].real))]
    q = V[:, i] / np.linalg.norm(V[:, i])
    return lam[i], q


def from_hopf(model, param: str, hopf, *, params=None, step: float = 1e-2,
              amplitude: float | None = None, l1: float | None = None) -> CycleGuess:
    """The first cycle of the family born at a Hopf point.

    The guess is ``x_eq + 2 |w| Re(e^{i theta} q)`` at the parameter ``p_h +- step``: ``q``
    the unit eigenvector of the critical pair ``+- i omega``, ``theta`` the phase that
    makes the displacement largest, ``x_eq`` the equilibrium re-solved at the new
    parameter, period ``2 pi / omega``. Without ``amplitude`` the radius comes from the
    normal form, ``|w|^2 = -Re(lambda) / (omega l1)``, on the side where it is positive
    (``l1`` computed by :func:`jaxpursuit.curves.lyapunov1` unless given).

    Arguments:
        model: the model (object or name).
        param: the continued parameter.
        hopf: a Hopf event (a dict from ``Branch.events_of("hopf")``) or a pair
            ``(parameter value, state)``.
        params: the other parameters (name -> value).
        step: the parameter offset from the Hopf point.
        amplitude: the distance of the start point from the equilibrium; when given,
            the cycle is sought at ``p_h + step``.
        l1: the first Lyapunov coefficient, if known.

    Returns:
        a :class:`CycleGuess`.
    """
    model = get_model(model)
    model.check_name(param)
    others = dict(params or {})
    others.pop(param, None)
    ph, xh = _hopf_point(model, hopf)

    def field_at(value):
        p = model.parameters({**others, param: value})
        return lambda x: jnp.asarray(model.f(x, p), jnp.float64)

    if l1 is None and amplitude is None:
        l1 = float(lyapunov1(field_at(ph), xh))
    l1 = math.nan if l1 is None else float(l1)

    def at(value):
        xe, ok = find_equilibrium(model, {**others, param: value}, x0=xh)
        if not bool(ok):
            raise ModelError(f"no equilibrium found near the Hopf point at {param} = {value}")
        lam, q = _critical_pair(jax.jacfwd(field_at(value))(xe))
        return np.asarray(xe), lam, q

    value = ph + step
    xe, lam, q = at(value)
    if amplitude is None:
        if not math.isfinite(l1) or l1 == 0.0:
            raise ModelError("l1 is zero or undefined here (degenerate Hopf point); "
                             "give amplitude")
        r2 = -lam.real / (lam.imag * l1)
        if r2 <= 0:
            value = ph - step
            xe, lam, q = at(value)
            r2 = -lam.real / (lam.imag * l1)
        if r2 <= 0:
            raise ModelError("the normal-form radius is not positive on either side; "
                             "give amplitude or a larger step")
        w = math.sqrt(r2)
    # the phase theta that maximises |Re(e^{i theta} q)|: half the angle of sum(q^2)
    theta = -0.5 * np.angle(np.sum(q * q))
    d = np.real(np.exp(1j * theta) * q)
    if amplitude is None:
        x = xe + 2.0 * w * d
        amp = float(2.0 * w * np.linalg.norm(d))
    else:
        amp = float(amplitude)
        x = xe + amp * d / np.linalg.norm(d)
    return CycleGuess(param, float(value), np.asarray(x), float(2 * np.pi / lam.imag),
                      others, amp, l1)


def from_orbit(model, param: str, value, x, *, params=None, transient: float = 0.0,
               span: float = 100.0, steps_per_unit: int = 50, tol: float = 1e-3,
               method: str = "rk8") -> CycleGuess:
    """A first cycle from a trajectory that looks periodic: integrate from ``x`` through
    ``transient`` (to settle on an attracting orbit), then follow the orbit until it
    returns to the section through its point normal to the flow there; the period is
    the time of the first return that comes back within ``tol`` of the point (relative
    to the orbit's size), the crossing refined by cubic interpolation in time. Periodic
    states (``Model(periodic=...)``) are compared modulo their periods, so a rotation
    (an angle that gains whole turns each period) is found too, with its ``winding``.

    Arguments:
        model: the model (object or name).
        param: the parameter to be continued; ``value`` its value.
        x: a start state (sequence or name -> value).
        params: the other parameters.
        transient: time integrated first and discarded.
        span: the longest time searched for a return.
        steps_per_unit: fixed steps of the flow per unit time (transient and search).
        tol: how close (relative to the orbit's extent) a return must come.
        method: the flow's method (``"rk8"``, or ``"kvaerno5"`` for a stiff model, whose
            explicit steps would have to resolve its fastest decay).

    Returns:
        a :class:`CycleGuess` (corrected by Newton in :func:`continue_cycles`).

    Raises:
        ModelError: no close return within ``span`` (the orbit is not periodic there, or
            its period is longer), or the point is an equilibrium.
    """
    model = get_model(model)
    model.check_name(param)
    check_method(method)
    others = dict(params or {})
    others.pop(param, None)
    p = model.parameters({**others, param: value})
    x = jnp.asarray(model.state_vector(x), jnp.float64)
    for name, v in (("transient", transient), ("span", span)):
        if not (math.isfinite(v) and v >= 0):
            raise ModelError(f"{name} = {v} must be a finite time >= 0")
    if not span > 0 or steps_per_unit < 1:
        raise ModelError(f"need span > 0 and steps_per_unit >= 1, got {span}, {steps_per_unit}")
    if transient > 0:
        x = flow(model.f, x, transient, p, max(1, int(math.ceil(transient * steps_per_unit))),
                 method=method)
    k = max(2, int(math.ceil(span * steps_per_unit)))
    _, traj = flow(model.f, x, span, p, k, record=True, method=method)
    traj = np.asarray(traj)
    if not np.all(np.isfinite(traj)):
        raise ModelError("the trajectory is not finite (it escapes, or the explicit steps "
                         "are unstable for a stiff model): start closer to the cycle, shorten "
                         "the transient, or take method='kvaerno5' or more steps_per_unit")
    x0 = traj[0]
    v = np.asarray(model.f(jnp.asarray(x0), p), float)
    if not np.linalg.norm(v) > 0:
        raise ModelError("the start point is an equilibrium: start on the orbit")
    v = v / np.linalg.norm(v)
    # periodic states are compared modulo their periods: a rotation returns to x0 shifted
    # by whole turns
    L = np.array([model.periodic.get(q, 0.0) for q in model.states])
    g = np.asarray(model.wrap(traj - x0)) @ v
    size = float(np.max(np.where(L > 0, np.minimum(np.ptp(traj, axis=0), L),
                                 np.ptp(traj, axis=0)))) or 1.0
    dt = span / k
    for i in range(2, k):
        if g[i - 1] < 0 <= g[i]:
            j = min(max(i - 1, 1), k - 2)  # cubic through 4 samples around the crossing
            ts = dt * np.arange(j - 1, j + 3)
            c = np.polyfit(ts - ts[1], g[j - 1:j + 3], 3)
            r = [z.real + ts[1] for z in np.roots(c)
                 if abs(z.imag) < 1e-12 and ts[1] - 1e-12 <= z.real + ts[1] <= ts[2] + 1e-12]
            T = r[0] if r else dt * (i - 1 + g[i - 1] / (g[i - 1] - g[i]))
            # the state there by the same cubic in time (no second integration)
            xr = np.array([np.polyval(np.polyfit(ts - ts[1], traj[j - 1:j + 3, q], 3), T - ts[1])
                           for q in range(traj.shape[1])])
            turns = np.where(L > 0, np.round((xr - x0) / np.where(L > 0, L, 1.0)), 0.0)
            if np.linalg.norm(xr - x0 - turns * L) <= tol * size:
                winding = {q: int(w) for q, w in zip(model.states, turns) if w}
                return CycleGuess(param, float(value), np.asarray(model.wrap(x0)), float(T),
                                  others, winding=winding)
    raise ModelError(f"the orbit did not return within {tol:g} of its start in time {span:g} "
                     "(not periodic here, or a longer period: raise span or the transient)")


