"""Periodic orbits (limit cycles): continuation by shooting on the equilibrium engine,
with Floquet multipliers, folds of cycles and period-doubling detection.

- :func:`shooting_model`: the shooting residual ``G(x0, T; p)`` as a
  :class:`jaxpursuit.Model`, continued by :func:`jaxpursuit.continuation`;
  :func:`cached_shooting_model`, the same object for the same model and discretisation
  (the section is a parameter: :func:`section_params`), so that its compiled programs
  are reused.
- :func:`from_hopf`: the first cycle of the family born at a Hopf point.
- :func:`from_orbit`: a first cycle from a trajectory that returns to its section.
- :func:`continue_cycles`: the family, with per-cycle period, state range, multipliers
  and stability (:class:`CycleBranch`); :func:`cycle_settings`, its default settings
  (the chord corrector).
- :func:`sweep_cycles`: a family at every point of a grid of other parameters, and the
  quantities read off it (the period and state range at given values, the first fold of
  cycles and period doubling) as a dataset, through the grid machinery of sweeps.
- :func:`monodromy`, :func:`floquet`: the monodromy matrix and its eigenvalues.
- :func:`bifurcation_level`: the test function of a period doubling or a Neimark-Sacker
  point as a level, which :func:`jaxpursuit.curves.event_curve` continues in two
  parameters; :func:`event_curve`: a family's fold of cycles, period doubling or
  Neimark-Sacker point continued in a second parameter that way.
- :func:`flow`: the differentiable fixed-step RK flow used throughout (explicit 8th order,
  or the implicit Kvaerno5 for stiff cycles; :data:`METHODS`).
"""

from ._curves import event_curve
from ._family import continue_cycles, cycle_settings, describe
from ._flow import METHODS, flow
from ._levels import BIFURCATIONS, bifurcation_level
from ._result import CycleBranch, CycleStatus
from ._shooting import cached_shooting_model, floquet, monodromy, section_params, shooting_model
from ._start import CycleGuess, from_hopf, from_orbit
from ._sweep import sweep_cycles

__all__ = ["shooting_model", "cached_shooting_model", "section_params", "from_hopf",
           "from_orbit", "continue_cycles", "describe", "monodromy", "floquet", "flow", "METHODS",
           "cycle_settings", "bifurcation_level", "BIFURCATIONS", "CycleGuess", "CycleBranch",
           "CycleStatus", "sweep_cycles", "event_curve"]
