"""Shared fixtures for the models beyond the paper: each compiled computation runs once.

Compilations here: the 8-lane engagement batch of :func:`jaxpursuit.reachable.aircraft.engagement`
(oracle points, the paper-set branch, refined boundaries), one sweep kernel shared by the
three parameter sets, and the paper3d branch of ``tests/conftest.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

import jaxpursuit as jp
import jaxpursuit.models.aero as aero
import jaxpursuit.models.guidance  # noqa: F401  (registers deviated, pronav)
import jaxpursuit.models.heading  # noqa: F401  (registers turnlimited)
from jaxpursuit.reachable import aircraft, limits

# docs/reference-values.md, "Steady engagement on the target's circle": eta_min of the steady
# engagement at (1000 m, 0.1 rad/s)
ETA_1000 = {"paper": 0.65013552, "textbook": 0.91684169, "F18-SA": 0.68683838}
# a grid through (1000 m, 0.1 rad/s) that crosses the thrust, stall and a_min / omega_max
# limits of the textbook and F18-SA polars
GRID_A = 1000.0 * 10 ** (np.arange(-3, 5) * 0.2)
GRID_W = 0.1 * 10 ** (np.arange(-10, 6) * 0.07)
SETS = ("paper", "textbook", "F18-SA")


@pytest.fixture(scope="session")
def oracle_points():
    """(1000 m, 0.1) and (100 m, 1) for each set: engagement by continuation (the (100 m,
    1) lanes start at eta = 100 > eta_min, with larger steps)."""
    out = {}
    for s in SETS:
        if s == "paper":
            out[s] = aircraft.engagement([1000.0, 100.0], [0.1, 1.0], s, branches=True)
        else:
            out[s] = aircraft.engagement([1000.0, 100.0], [0.1, 1.0], s, start=[2.0, 100.0],
                                          stop=0.0, ds_max=[0.2, 1.0], branches=True)
    return out


@pytest.fixture(scope="session")
def paper_set_branch():
    """aero3d with the paper set, (100 m, 1 rad/s), eta from 0.3 to engagement with the
    default settings of tests/conftest.py's branch3d."""
    e = aircraft.engagement(100.0, 1.0, "paper", start=0.3, stop=1.0, ds_max=0.05,
                             branches=True)
    return e["branches"][0]


@pytest.fixture(scope="session")
def aero_sweeps():
    """Sweeps of aero3d over GRID_A x GRID_W for the three sets (one compiled kernel)."""
    return aircraft.reachable_sets(GRID_A, GRID_W, sets=SETS, chunk=128)


def closed_labels(set_name, a, w, available=1.0):
    """The binding limit from the closed forms: 0 none, 1 thrust, 2 stall, 3 structure."""
    e = limits.steady_engagement(a, w, set_name=set_name)
    p = aero.aircraft_values(set_name)
    return np.where(e["eta_min"] > available, 1,
                    np.where(e["CL_req"] > p["CLmax"], 2,
                             np.where(e["n_req"] > p["n_max"], 3, 0)))


_ = jp
