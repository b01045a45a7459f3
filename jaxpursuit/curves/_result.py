"""The result of a curve in two parameters."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import _tables
from ..branch import STATUS, status_message

__all__ = ["Curve"]


@dataclass
class Curve:
    """A curve of an event in two parameters (host-side arrays, valid points only).

    Fields: ``params`` (the two parameter names of the plane), ``values`` (name -> array
    over the curve's points: both parameters, every state, every free parameter),
    ``event`` (what is continued), ``held`` (parameters fixed along it), ``status``
    (of the two halves, from the start towards the lower and the upper end of the range),
    ``events`` (dicts: ``kind``, the parameter values, the state, ``converged``),
    ``limit`` (for an engagement boundary: ``thrust`` or the constraint that binds),
    ``branch`` (the engine's :class:`jaxpursuit.Branch` of the augmented problem whose
    points the curve is: its two halves as a batch of two, lower then upper, in the
    augmented states and the continued coordinate), ``spec`` (the event as located) and
    ``base`` (the model's own parameters held along the curve).
    """

    model: str
    params: tuple
    values: dict
    event: str
    held: dict
    events: list = field(default_factory=list)
    limit: str | None = None
    extra_columns: dict = field(default_factory=dict)
    branch: object = None
    spec: object = None
    base: dict = field(default_factory=dict)

    @property
    def n_points(self) -> int:
        return len(next(iter(self.values.values())))

    @property
    def status(self) -> tuple[int, int]:
        """The two halves' status codes (:class:`jaxpursuit.BranchStatus`), lower then
        upper: those of :attr:`branch`."""
        return tuple(int(c) for c in np.asarray(self.branch.status))

    @property
    def status_names(self) -> tuple[str, str]:
        """The two halves' statuses by name (``STATUS[code]``), lower then upper."""
        return tuple(STATUS[int(s)] for s in self.status)

    @property
    def message(self) -> str:
        return "; ".join(f"{side}: {status_message(s)}" for side, s in zip(("lower", "upper"),
                                                                           self.status))

    def rows(self) -> list[dict]:
        """One dict per point: the columns of ``values`` (then ``extra_columns``)."""
        cols = {**self.values, **self.extra_columns}
        return [{k: float(v[i]) for k, v in cols.items()} for i in range(self.n_points)]

    def to_csv(self, path) -> None:
        """Write :meth:`rows` as CSV."""
        _tables.write_csv(path, self.rows())

    def to_xarray(self):
        """The curve as an ``xarray.Dataset`` over ``point``: every column of ``values``
        and ``extra_columns``; ``attrs``: ``model``, ``event``, ``params``, ``limit``, the
        held parameters, ``status`` (lower, upper) and ``message``."""
        cols = {**self.values, **self.extra_columns}
        attrs = {"model": self.model, "event": self.event, "params": list(self.params),
                 "limit": self.limit or "", "status": list(self.status_names),
                 "message": self.message}
        attrs.update({f"held_{k}": float(v) for k, v in self.held.items()})
        return _tables.dataset({k: (("point",), v) for k, v in cols.items()}, attrs=attrs)

    def summary(self) -> str:
        p1, p2 = self.params
        v1, v2 = self.values[p1], self.values[p2]
        lines = [f"{self.model}: {self.event} in ({p1}, {p2})"
                 + (f", {', '.join(f'{k}={v:g}' for k, v in self.held.items())} held"
                    if self.held else "")
                 + (f"; limit: {self.limit}" if self.limit else ""),
                 f"  {self.n_points} points, {p1} in [{v1.min():.6g}, {v1.max():.6g}], "
                 f"{p2} in [{v2.min():.6g}, {v2.max():.6g}]; {self.message}"]
        for e in self.events:
            where = ", ".join(f"{k}={e[k]:.10g}" for k in self.params)
            lines.append(f"  {e['kind']:<17} at {where}" + ("" if e["converged"]
                                                             else " (not converged)"))
        return "\n".join(lines)
