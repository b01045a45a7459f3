"""Ensembles and time simulation with diffrax: events, parameter schedules, histories, maps.

- :func:`ensemble`: one compiled lane-refilling loop of a diffrax explicit Runge-Kutta solver
  for a batch of initial states (and parameters, and schedules) -> :class:`Ensemble` (states
  at save times, final states, per-lane status in :data:`STATUS`, event time and state, step
  counts); see :mod:`._integrate`.
- initial states: :func:`grid_states`, :func:`random_states`, :func:`centre_state`.
- events: capture (``r_capture``), leaving the domain / state ``bounds``, user
  :class:`Condition` objects (:func:`condition` parses ``"V=a*omega"``); all continuous,
  located by a bracketed root find on the solver's dense interpolant.
- schedules: :class:`Schedule` (:func:`constant`, :func:`step`, :func:`ramp`, :func:`steps`,
  :func:`parse_schedule`) replace a parameter by a function of time inside the field; their
  knots are the integrator's ``jump_ts``.
- :func:`simulate`: one time history with derivatives (``dV/dt``) -> :class:`History`;
  :func:`inertial_frame` for the pursuer's path about the circle's centre.
- :func:`portrait_data` and :func:`equilibria`: the numbers of a phase portrait.
- :func:`capture_time_map`: capture time over a parameter / initial-state grid -> xarray.

Figures: :mod:`jaxpursuit.plot.portrait` and :mod:`jaxpursuit.plot.history`. Commands:
``jaxpursuit portrait`` and ``jaxpursuit simulate`` (:mod:`jaxpursuit.cli.simulate`).
"""

from ._capture_map import capture_time_map
from ._ensemble import SOLVERS, Ensemble, default_lanes, default_workers, ensemble, get_solver
from ._events import (
    FAILURES,
    STATUS,
    Condition,
    TrajectoryStatus,
    condition,
    status_message,
    status_name,
)
from ._history import History, default_t1, inertial_frame, simulate
from ._initial import axis_values, centre_state, grid_states, product_grid, random_states
from ._portrait import PortraitData, default_window, equilibria, portrait_data
from ._schedule import Schedule, constant, parse_schedule, ramp, step, steps

__all__ = [
    "ensemble",
    "Ensemble",
    "SOLVERS",
    "get_solver",
    "default_workers",
    "default_lanes",
    "TrajectoryStatus",
    "STATUS",
    "FAILURES",
    "Condition",
    "condition",
    "status_name",
    "status_message",
    "Schedule",
    "constant",
    "step",
    "ramp",
    "steps",
    "parse_schedule",
    "simulate",
    "History",
    "default_t1",
    "inertial_frame",
    "grid_states",
    "random_states",
    "centre_state",
    "product_grid",
    "axis_values",
    "portrait_data",
    "PortraitData",
    "equilibria",
    "default_window",
    "capture_time_map",
]
