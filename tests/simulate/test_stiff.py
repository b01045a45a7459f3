"""Stiff integration: the Kvaerno (ESDIRK) solvers in the lane-refilling loop.

Oracles: the Prothero-Robinson equation ``y' = lam (y - sin s) + cos s`` (``s' = 1``), whose
solution from ``y(0) = 0`` is ``sin t`` exactly for every ``lam``, and from ``y(0) = y0``
is ``sin t + y0 e^{lam t}``; the paper's real-time 3-D model at ``eta = 0.65`` to 3000 s,
which settles on its equilibrium ``R* = a sqrt(1 - eta / eta_e)`` (docs/reference-values.md)
while its fast eigenvalue grows without bound as ``R`` falls (its values at 100 s and 200 s
come from scipy's DOP853 at tolerance 1e-13, an independent integrator).
"""

import math

import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit import simulate as sim

ETA_E = 9253769 / 14233600


def _pr(x, p):
    return jnp.stack([p["lam"] * (x[0] - jnp.sin(x[1])) + jnp.cos(x[1]), jnp.ones_like(x[1])])


PR = jp.Model("prothero_robinson", _pr, ("y", "s"), {"lam": jp.Param(-1e5)}, guess=(0.0, 0.0))
X0 = np.array([[0.0, 0.0], [0.5, 0.0], [0.0, 0.0], [-0.3, 0.0]])
LAM = np.array([-1e5, -1e3, -1e7, -50.0])


@pytest.mark.parametrize("solver", ["kvaerno3", "kvaerno5"])
def test_prothero_robinson_exact_solution(solver):
    kw = dict(t1=10.0, params={"lam": LAM}, rtol=1e-9, atol=1e-11, workers=1, solver=solver)
    e = sim.ensemble(PR, X0, **kw)
    assert e.status_names == ["finished"] * 4
    exact = np.sin(10.0) + X0[:, 0] * np.exp(LAM * 10.0)
    np.testing.assert_allclose(np.asarray(e.x_final)[:, 0], exact, rtol=0, atol=2e-9)
    # the step count is set by the accuracy of sin t, not by the stiffness: lam = -1e7
    # takes no more steps than lam = -1e5 (an explicit solver needs |h lam| < 3.3)
    steps = np.asarray(e.num_steps)
    assert steps[2] <= 1.2 * steps[0] and steps.max() < 20000
    # per trajectory the same steps whatever the slot or the number of slots (the states
    # to the last bits that the vector width moves, as the stiffness amplifies them)
    one = sim.ensemble(PR, X0, lanes=1, **kw)
    np.testing.assert_array_equal(np.asarray(one.num_steps), steps)
    np.testing.assert_allclose(np.asarray(one.x_final), np.asarray(e.x_final), rtol=1e-11,
                               atol=1e-15)


def test_explicit_solver_exhausts_its_steps_where_kvaerno_finishes():
    assert {"kvaerno3", "kvaerno4", "kvaerno5"} <= set(sim.SOLVERS)
    e = sim.ensemble(PR, X0[:1], t1=10.0, params={"lam": -1e5}, solver="tsit5",
                     max_steps=4096, workers=1)
    assert e.status_names == ["max_steps"]


def test_fig10_to_3000_s_settles_on_the_equilibrium():
    """Fig. 10's throttle step at the paper's eta = 0.65, continued to 3000 s: an explicit
    solver takes more than 65536 steps (bounded by the fast eigenvalue); Kvaerno5 finishes
    in under a thousand, through the reference values at 100 s and 200 s."""
    h = sim.simulate("paper3d_rt", sim.centre_state("paper3d_rt"), t1=3000.0, r_capture=1e-6,
                     n_save=31, schedules={"eta": sim.step(0.0, 0.65)}, solver="kvaerno5",
                     rtol=1e-10, atol=1e-10)
    assert h.status_name == "finished" and h.num_steps < 1000
    assert h.value_at("R", 100.0) == pytest.approx(24.98256605, abs=2e-8)
    assert h.value_at("R", 200.0) == pytest.approx(4.67755923, abs=2e-8)
    assert float(h.x_final[0]) == pytest.approx(100 * math.sqrt(1 - 0.65 / ETA_E), abs=1e-9)
