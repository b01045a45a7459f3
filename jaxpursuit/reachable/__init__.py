"""The reachable engagement set: which target circles ``(a, omega)`` a pursuer can engage.

- :func:`boundary`, :func:`reachable_boundary`: its boundary traced as curves in two
  parameters (the throttle limit, then every declared constraint from corner to corner);
- :func:`boundary_agreement`, :func:`boundary_for_sweep`: a traced boundary over a sweep's
  grid and whether the two agree (every feasibility flip of the grid bracketed by it).

The grid itself is computed by :func:`jaxpursuit.sweep`.
"""

from .agreement import boundary_agreement, boundary_for_sweep
from .boundary import boundary, reachable_boundary

__all__ = ["boundary", "reachable_boundary", "boundary_agreement", "boundary_for_sweep"]
