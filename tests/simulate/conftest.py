"""Shared fixtures for the ensemble / simulation tests.

The expensive part of every test here is compilation, so the ensembles are solved once per
session and shared; tests that must compile their own keep the shapes of these fixtures.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import jaxpursuit  # noqa: F401  (float64)
from jaxpursuit import simulate as sim
from jaxpursuit.models import constants, paper3d_rt

TABLE1 = {k: v.default for k, v in paper3d_rt.params.items()}
CONST = {k: float(v) for k, v in constants(paper3d_rt.parameters()).items()}
ETA_E = 9253769 / 14233600  # C2/C1 exactly (docs/reference-values.md)


def f2d(t, x, k):
    return [math.sin(x[1]) - k, math.cos(x[1]) / x[0] - 1.0]


def f3d_rt(t, x, eta_of_t, p=TABLE1):
    R, phi, V = x
    aw = p["a"] * p["omega"]
    eta = eta_of_t(t)
    return [
        aw * math.sin(phi) - V,
        aw * math.cos(phi) / R - p["omega"],
        (eta * p["Tm"] - 0.5 * p["rho"] * V**2 * p["S"] * p["CD"]) / p["m"],
    ]


def dop853(f, t_span, y0, t_eval=None, args=(), events=None):
    """The independent reference: scipy's DOP853 at rtol = atol = 1e-12."""
    return solve_ivp(f, t_span, y0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t_eval,
                     args=args, events=events)


@pytest.fixture(scope="session")
def ref():
    """The independent references: scipy DOP853 and the fields written out by hand."""
    return SimpleNamespace(dop853=dop853, f2d=f2d, f3d_rt=f3d_rt, TABLE1=TABLE1, CONST=CONST,
                           ETA_E=ETA_E)


@pytest.fixture(scope="session")
def starts_2d():
    """16 seeded random starts in r > 0 (the same shape for every 2-D ensemble test)."""
    return sim.random_states("paper2d", {"r": (0.2, 1.8), "phi": (-1.0, 2.0)}, 16, seed=1)


@pytest.fixture(scope="session")
def conv_2d(starts_2d):
    """k = 0.5 and k = 0.95 (8 lanes each, a parameter batch) to psi = 60, Tsit5."""
    k = np.repeat([0.5, 0.95], 8)
    return sim.ensemble(
        "paper2d", starts_2d, params={"k": k}, t1=80.0, save_ts=np.linspace(0, 80, 9),
        r_capture=1e-6, rtol=1e-10, atol=1e-12,
    )


@pytest.fixture(scope="session")
def capture_2d():
    """k > 1 (and k = 1) from the pond centre, capture radius 1e-10, Dopri8."""
    k = np.array([1.5, 2.0, 10.0, 1.01, 1.0])
    return sim.ensemble(
        "paper2d", {"r": 1.0, "phi": 0.0}, params={"k": k}, t1=200.0,
        save_ts=[0.0, 100.0, 200.0], r_capture=1e-10, rtol=1e-11, atol=1e-13, solver="dopri8",
    )


@pytest.fixture(scope="session")
def fig9_capture():
    """Throttle step 0 -> 0.66 at t = 10 s from (R, phi, V) = (a, 0, 0); stop at R = 1 m."""
    return sim.simulate(
        "paper3d_rt", {"R": 100.0, "phi": 0.0, "V": 0.0}, t1=400.0,
        schedules={"eta": sim.step(10.0, 0.66, before=0.0)}, r_capture=1.0, n_save=401,
    )
