"""The result of a family of cycles: :class:`CycleBranch` (each point read as an orbit:
period, state range, Floquet multipliers, stability; the cycle bifurcations refined on the
way) and the statuses a family ends with, :class:`CycleStatus`."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import _status, _tables
from ..branch import FAILURES, BranchStatus
from ..models import Model

__all__ = ["CycleStatus", "CycleBranch", "CYCLE_FAILURES"]


class CycleStatus(BranchStatus):
    """How a family of cycles ended: a branch status of the shooting model's branch, or
    ``period_unbounded``."""

    period_unbounded = ("the period reached max_period: the family approaches a homoclinic "
                        "orbit or a saddle-node on the cycle, where the period grows "
                        "without bound")
    period_vanished = ("the period went to zero: the family collapsed onto the trivial zero "
                       "T = 0 of the shooting residual, which is no cycle (start closer to "
                       "the cycle: a smaller step from the Hopf point, more steps)")


#: The statuses that ``throw=True`` raises on: the engine's failures, and a family that
#: collapsed onto the trivial zero ``T = 0``.
CYCLE_FAILURES = FAILURES + (_status.code(CycleStatus, "period_vanished"),)


@dataclass
class CycleBranch:
    """A continued family of cycles and, per valid point, what the orbit is like.

    Fields: ``branch`` (the engine's :class:`jaxpursuit.Branch` of the shooting model),
    ``model`` (the shooting model), ``param`` (values, ``(count,)``), ``x0`` (the orbit's
    point on the section, ``(count, n)``), ``period``, ``state_min`` / ``state_max``
    (``(count, n)``, over the integration grid), ``multipliers`` (``(count, n)`` complex,
    decreasing modulus), ``trivial_error`` (distance of the multiplier nearest 1 from 1:
    an accuracy figure), ``stable`` (all other multipliers inside the unit circle, and the
    cycle not neutral), ``neutral`` (every other multiplier within 1e-8 of the unit
    circle: an elliptic cycle of a conservative or reversible system, neither attracting
    nor repelling to first order),
    ``folds`` (fold-of-cycles events), ``neimark_sackers`` (a complex pair of multipliers
    on the unit circle, each with its ``angle`` ``theta`` of ``exp(+-i theta)``; neutral
    saddle cycles, a real pair ``mu, 1/mu``, are left out), ``status`` (the engine's status
    name, or ``period_unbounded`` where the period reached ``max_period``: the family ends
    there, at a homoclinic orbit or a saddle-node on the cycle), ``period_doublings`` (the level
    ``det(M + I) = 0``) and ``branch_points`` (branch points of cycles: a second
    multiplier crosses ``+1`` where another family crosses this one, e.g. a pitchfork
    that breaks a symmetry of the cycle), as event dicts, each with the ``cycle`` setup
    of its family (section, steps, segments, method, parameters); a period doubling or
    branch point is also a start of :func:`continue_cycles` (branch switching), and any of
    them a start of :func:`jaxpursuit.cycles.event_curve` (the event in two parameters).
    ``unbounded_end``: where the status is ``period_unbounded``, what the family ends at,
    told from its last cycle (:mod:`jaxpursuit.cycles._end`): ``kind`` ``"homoclinic"``
    (a saddle equilibrium on the orbit, with its ``equilibrium`` and ``eigenvalues``) or
    ``"saddle_node"`` (no equilibrium on the orbit yet: the bottleneck of a saddle-node
    about to appear on it), the orbit's ``slowest_point`` and ``min_speed``; else ``None``.
    """

    branch: object
    model: Model
    param: np.ndarray
    x0: np.ndarray
    period: np.ndarray
    state_min: np.ndarray
    state_max: np.ndarray
    multipliers: np.ndarray
    trivial_error: np.ndarray
    stable: np.ndarray
    folds: list
    period_doublings: list
    neimark_sackers: list = field(default_factory=list)
    status: str = ""
    branch_points: list = field(default_factory=list)
    neutral: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    unbounded_end: dict | None = None

    @property
    def message(self) -> str:
        """``"status: what it means"`` (:class:`CycleStatus`)."""
        return _status.message(CycleStatus, _status.code(CycleStatus, self.status))

    def rows(self) -> list[dict]:
        """One dict per cycle: parameter, period, min/max of each state, stability (and
        whether the cycle is neutral), the trivial multiplier's error and every multiplier
        (``mult<j>_abs``, ``_re``, ``_im``)."""
        states = self.model.base_model.states
        out = []
        for i in range(len(self.param)):
            r = {self.branch.param_name: float(self.param[i]), "period": float(self.period[i])}
            for j, s in enumerate(states):
                r[f"{s}_min"] = float(self.state_min[i, j])
                r[f"{s}_max"] = float(self.state_max[i, j])
            r["stable"] = bool(self.stable[i])
            r["neutral"] = bool(self.neutral[i])
            r["trivial_error"] = float(self.trivial_error[i])
            for j, z in enumerate(self.multipliers[i]):
                r[f"mult{j}_abs"] = float(abs(z))
                r[f"mult{j}_re"] = float(z.real)
                r[f"mult{j}_im"] = float(z.imag)
            out.append(r)
        return out

    def to_csv(self, path) -> None:
        """Write :meth:`rows` as CSV."""
        _tables.write_csv(path, self.rows())

    def to_xarray(self):
        """The family as an ``xarray.Dataset`` over ``point`` (the parameter a coordinate):
        ``period``, ``x0``, ``state_min``, ``state_max`` (``point, state``),
        ``multipliers`` (``point, multiplier``; complex), ``trivial_error``, ``stable``,
        ``neutral``;
        the fold, period-doubling, Neimark-Sacker and branch-point parameter values over
        their own dimensions; ``attrs``: ``param``, ``status``, ``message``,
        ``unbounded_end`` (its kind, or empty)."""
        states = list(self.model.base_model.states)
        ps = lambda evs: np.array([e["param"] for e in evs], float)  # noqa: E731
        return _tables.dataset({
            "period": (("point",), self.period),
            "x0": (("point", "state"), self.x0),
            "state_min": (("point", "state"), self.state_min),
            "state_max": (("point", "state"), self.state_max),
            "multipliers": (("point", "multiplier"), self.multipliers),
            "trivial_error": (("point",), self.trivial_error),
            "stable": (("point",), self.stable),
            "neutral": (("point",), self.neutral),
            "fold": (("fold",), ps(self.folds)),
            "period_doubling": (("period_doubling",), ps(self.period_doublings)),
            "neimark_sacker": (("neimark_sacker",), ps(self.neimark_sackers)),
            "branch_point": (("branch_point",), ps(self.branch_points)),
        }, coords={self.branch.param_name: ("point", self.param), "state": states},
            attrs={"param": self.branch.param_name, "status": self.status,
                   "message": self.message,
                   "unbounded_end": (self.unbounded_end or {}).get("kind", "")})
