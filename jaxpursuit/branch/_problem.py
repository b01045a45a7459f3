"""What a branch computation continues: :class:`ContinuationProblem` (a model, the
continued parameter, the levels watched, the detectors run)."""

from __future__ import annotations

import functools

import equinox as eqx

from ..models import Model, ModelError
from ._detectors import DETECTOR_NAMES, detectors_of, names_of
from ._levels import Level, parse_level

__all__ = ["ContinuationProblem"]


class ContinuationProblem(eqx.Module):
    """What to continue: a model, the parameter to vary, level functions to watch.

    Arguments:
        model: a :class:`jaxpursuit.Model`.
        param: the name of the continuation parameter.
        levels: level expressions (``"k=1"``), callables ``g(x, p)`` or :class:`Level`;
            ``None`` takes the model's own (``model.levels``).
        through_singular: continue on the model's desingularized field ``f_regular``
            (same zero set, smooth across ``r = 0``), so the branch passes the singular
            line as an ordinary fold; eigenvalues and stability are still those of the
            original field (undefined exactly on the line).
        detect: the event detectors to run, by name (:data:`DETECTORS`) or as
            :class:`~jaxpursuit.branch.Detector` objects (default all). Without
            ``"hopf"``, ``"stability"`` and ``"type"`` no eigenvalues are computed (the
            curves of :mod:`jaxpursuit.curves`, whose augmented Jacobian has no meaningful
            spectrum, run that way). The problem keeps their names (static); the engine
            runs :attr:`detectors`.
        record: a function ``record(x, p, J) -> (k,)`` of every stored point, ``J =
            df/dx`` there (the original field's), kept in :attr:`Branch.record`: what a
            result needs of each solution beyond its state (BifurcationKit's
            ``record_from_solution``), taken from the Jacobian the engine already has
            instead of a second pass over the branch. A shooting model records its
            monodromy matrix this way (:func:`jaxpursuit.cycles.continue_cycles`).
    """

    model: Model = eqx.field(static=True)
    param: str = eqx.field(static=True)
    levels: tuple = eqx.field(static=True)
    through_singular: bool = eqx.field(static=True)
    detect: frozenset = eqx.field(static=True)
    record: object = eqx.field(static=True)

    def __init__(self, model, param, levels=None, through_singular=False, detect=None,
                 record=None):
        from ..models import get_model

        model = get_model(model)
        model.check_name(param)
        if through_singular and model.f_regular is None:
            raise ModelError(
                f"model {model.name!r} has no desingularized field f_regular, so it cannot "
                "be continued through its singular boundary; drop through_singular"
            )
        specs = model.levels if levels is None else tuple(levels)
        self.model = model
        self.param = param
        # the model's declared constraints are always watched, as level events by name
        cons = tuple(_constraint_level(model, name) for name in model.constraints)
        self.levels = tuple(parse_level(model, s) for s in specs) + cons
        self.through_singular = bool(through_singular)
        try:
            self.detect = DETECTOR_NAMES if detect is None else names_of(detect)
        except ValueError as e:
            raise ModelError(str(e)) from None
        if record is not None and not callable(record):
            raise ModelError(f"record must be a function record(x, p, J), got {record!r}")
        self.record = record

    @property
    def detectors(self) -> tuple:
        """The :class:`~jaxpursuit.branch.Detector` objects that run, in the engine's
        order."""
        return detectors_of(self)

    @property
    def spectral(self) -> bool:
        """Whether eigenvalues are computed (some detector needs them)."""
        return bool(self.detect & {"hopf", "stability", "type"})


@functools.lru_cache(maxsize=256)
def _constraint_level(model, name):
    return Level(name, model.constraints[name])
