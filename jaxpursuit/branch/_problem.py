"""What a branch computation continues: :class:`ContinuationProblem` (a model, the
continued parameter, the levels watched, the detectors run), and the codes the engine
stores (columns of the per-point test vector, event kinds)."""

from __future__ import annotations

import functools

import equinox as eqx

from ..models import Model, ModelError
from ._levels import Level, parse_level

__all__ = ["ContinuationProblem", "DETECTORS", "K_FOLD", "K_HOPF", "K_BP", "K_STAB", "K_TYPE",
           "K_LEVEL", "K_BOUNDARY"]

# columns of the per-point test vector
C_FOLD, C_BP, C_HOPF, C_TYPE, C_DOM, C_CRIT, C_LEV = range(7)
# event kind codes (see EVENT_KINDS)
K_FOLD, K_HOPF, K_BP, K_STAB, K_TYPE, K_LEVEL, K_BOUNDARY = 1, 2, 3, 4, 5, 6, 7

#: The event detectors of a branch (all run by default; see ``ContinuationProblem.detect``).
DETECTORS = frozenset({"fold", "hopf", "branch_point", "stability", "type", "levels"})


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
        detect: the event detectors to run (default all of :data:`DETECTORS`). Without
            ``"hopf"``, ``"stability"`` and ``"type"`` no eigenvalues are computed (the
            curves of :mod:`jaxpursuit.curves`, whose augmented Jacobian has no meaningful
            spectrum, run that way).
    """

    model: Model = eqx.field(static=True)
    param: str = eqx.field(static=True)
    levels: tuple = eqx.field(static=True)
    through_singular: bool = eqx.field(static=True)
    detect: frozenset = eqx.field(static=True)

    def __init__(self, model, param, levels=None, through_singular=False, detect=None):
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
        detect = DETECTORS if detect is None else frozenset(detect)
        unknown = detect - DETECTORS
        if unknown:
            raise ModelError(f"unknown detectors {sorted(unknown)}; choose from "
                             f"{sorted(DETECTORS)}")
        self.detect = frozenset(detect)

    @property
    def spectral(self) -> bool:
        """Whether eigenvalues are computed (some detector needs them)."""
        return bool(self.detect & {"hopf", "stability", "type"})


@functools.lru_cache(maxsize=256)
def _constraint_level(model, name):
    return Level(name, model.constraints[name])
