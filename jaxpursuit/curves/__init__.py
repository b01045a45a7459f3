"""Two-parameter continuation of events, the engagement boundary, and event gradients.

- :func:`event_curve`: a fold, Hopf, level (or touched level) event of a branch continued
  in two parameters, with its codimension-two points (cusp, Bogdanov-Takens, zero-Hopf,
  generalized Hopf) refined along the way;
- :func:`limit_curve`: an event continued where a limit holds (a parameter at a value, or
  a declared constraint at zero margin): the pieces :mod:`jaxpursuit.reachable` builds
  the reachable set's boundary from;
- :func:`event_location`, :func:`sensitivity`: event locations as differentiable JAX
  functions of the model parameters (implicit function theorem).

All of it runs on the one compiled continuation engine: a curve is a branch of the
augmented system ``[f; g]`` (see :mod:`jaxpursuit.curves._augmented`).
"""

from ._conditions import EventSpec, lyapunov1
from ._curve import (
    CurveError,
    curve_problem,
    curve_settings,
    default_range,
    event_curve,
    limit_curve,
    locate_event,
    parse_event,
)
from ._gradients import event_location, sensitivity
from ._result import Curve

__all__ = [
    "Curve",
    "CurveError",
    "EventSpec",
    "curve_problem",
    "curve_settings",
    "default_range",
    "event_curve",
    "event_location",
    "limit_curve",
    "locate_event",
    "lyapunov1",
    "parse_event",
    "sensitivity",
]
