"""Two-parameter continuation of events, the engagement boundary, and event gradients.

- :func:`event_curve`: a fold, Hopf, level (or touched level) event of a branch continued
  in two parameters, with its codimension-two points (cusp, Bogdanov-Takens, zero-Hopf,
  generalized Hopf) refined along the way;
- :func:`boundary`: the boundary of the reachable engagement set as a curve (where the
  minimal engaging throttle equals the available one, or a declared constraint binds);
- :func:`event_location`, :func:`sensitivity`: event locations as differentiable JAX
  functions of the model parameters (implicit function theorem).

All of it runs on the one compiled continuation engine: a curve is a branch of the
augmented system ``[f; g]`` (see :mod:`jaxpursuit.curves._augmented`).
"""

from ._agree import boundary_agreement, boundary_for_sweep
from ._conditions import EventSpec, lyapunov1
from ._curve import (
    Curve,
    CurveError,
    boundary,
    curve_problem,
    curve_settings,
    event_curve,
    locate_event,
    parse_event,
    reachable_boundary,
)
from ._gradients import event_location, sensitivity

__all__ = [
    "Curve",
    "CurveError",
    "EventSpec",
    "boundary",
    "boundary_agreement",
    "boundary_for_sweep",
    "curve_problem",
    "curve_settings",
    "event_curve",
    "event_location",
    "locate_event",
    "lyapunov1",
    "parse_event",
    "reachable_boundary",
    "sensitivity",
]
