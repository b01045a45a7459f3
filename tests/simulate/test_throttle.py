"""The real-time 3-D model with throttle schedules (the paper's Figs. 9-10) against
docs/reference-values.md and scipy's DOP853."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jaxpursuit import simulate as sim
from jaxpursuit.models import ModelError, get_model, paper3d_rt

START = {"R": 100.0, "phi": 0.0, "V": 0.0}  # (a, 0, 0): an equilibrium while eta = 0


def test_step_to_066_captures_after_1489627_s(fig9_capture):
    # docs/reference-values.md: step to eta = 0.66: R < 1 m after 148.9627 s (from the step)
    h = fig9_capture
    assert h.status_name == "captured"
    assert h.event_t - 10.0 == pytest.approx(148.9627, abs=1e-4)
    assert h.x_final[0] == pytest.approx(1.0, abs=1e-9)
    # before the step nothing moves: (a, 0, 0) is an equilibrium at eta = 0
    before = h.t < 10.0
    np.testing.assert_allclose(h.x[before], np.tile([100.0, 0.0, 0.0], (before.sum(), 1)),
                               atol=1e-12)
    np.testing.assert_array_equal(h.columns()["eta"], np.where(h.t < 10.0, 0.0, 0.66))


def test_step_history_agrees_with_solve_ivp_and_closed_form_speed(fig9_capture, ref):
    h = fig9_capture
    eta = 0.66
    # reference: two segments, so scipy does not step over the jump either
    sol = ref.dop853(ref.f3d_rt, (10.0, h.t_final), [100.0, 0.0, 0.0],
                     t_eval=h.t[(h.t >= 10.0)], args=(lambda t: eta,))
    np.testing.assert_allclose(h.x[h.t >= 10.0], sol.y.T, rtol=1e-8, atol=1e-7)
    # V(t) = V_ss tanh((t - 10)/tau_v) and dV/dt = (eta Tm/m) sech^2 after the step
    p, c = ref.TABLE1, ref.CONST
    v_ss = math.sqrt(eta) * c["V_max"]
    tau = p["m"] / math.sqrt(eta * p["Tm"] * p["rho"] * p["S"] * p["CD"] / 2)
    s = h.t[h.t >= 10.0] - 10.0
    cols = h.columns()
    np.testing.assert_allclose(cols["V"][h.t >= 10.0], v_ss * np.tanh(s / tau), rtol=1e-9,
                               atol=1e-9)
    np.testing.assert_allclose(cols["dVdt"][h.t >= 10.0],
                               eta * p["Tm"] / p["m"] / np.cosh(s / tau) ** 2, rtol=1e-9)
    assert list(cols)[:7] == ["t", "R", "phi", "V", "dRdt", "dphidt", "dVdt"]


def test_speed_reaches_a_omega_after_1293045_s():
    # docs/reference-values.md: V = a omega after 129.3045 s from the step (a user condition,
    # upwards)
    e = sim.ensemble("paper3d_rt", START, t1=400.0, schedules={"eta": sim.step(10.0, 0.66)},
                     conditions=[sim.condition("paper3d_rt", "V=a*omega", direction=True)],
                     r_capture=1.0, rtol=1e-10, atol=1e-10)
    assert e.status_names == ["event"] and int(e.event_index[0]) == 0
    assert float(e.event_t[0]) - 10.0 == pytest.approx(129.3045, abs=1e-4)
    assert float(e.event_x[0, 2]) == pytest.approx(100.0, abs=1e-9)


def test_fig10_eta_065_tends_to_a_constant_distance(ref):
    # docs/reference-values.md: eta = 0.65 < eta_e from t = 0: R(100 s) = 24.98256605 m,
    # R(200 s) = 4.67755923 m, R -> R* = a sqrt(1 - eta/eta_e) = 1.4437991666 m, no capture
    e = sim.ensemble("paper3d_rt", START, t1=200.0, schedules={"eta": sim.step(0.0, 0.65)},
                     save_ts=[100.0, 200.0], r_capture=1.0, rtol=1e-11, atol=1e-11,
                     solver="dopri8")
    assert e.status_names == ["finished"]
    np.testing.assert_allclose(np.asarray(e.ys[0, :, 0]), [24.98256605, 4.67755923], atol=2e-8)
    r_star = 100.0 * math.sqrt(1 - 0.65 / ref.ETA_E)
    assert r_star == pytest.approx(1.4437991666, abs=1e-9)


def test_eta_engage_exactly_no_capture_then_a_step_beyond_captures(ref):
    # eta = C2/C1 exactly: R -> 0 only asymptotically (no capture at 1 m by 200 s); the same
    # start with a step beyond it (0.66) captures (previous tests) -- here both in one batch
    eta_e = ref.ETA_E
    sched = sim.Schedule(ts=np.array([[0.0], [0.0]]), left=np.array([[0.0], [0.0]]),
                         right=np.array([[eta_e], [0.66]]))
    e = sim.ensemble("paper3d_rt", START, t1=200.0, schedules={"eta": sched},
                     save_ts=[100.0, 200.0], r_capture=1.0, rtol=1e-11, atol=1e-11,
                     solver="dopri8")
    assert e.status_names == ["finished", "captured"]
    sol = ref.dop853(ref.f3d_rt, (0.0, 200.0), [100.0, 0.0, 0.0], t_eval=[100.0, 200.0],
                     args=(lambda t: eta_e,))
    np.testing.assert_allclose(np.asarray(e.ys[0, :, 0]), sol.y[0], rtol=1e-8)
    assert float(e.ys[0, 1, 0]) > 1.0
    assert float(e.event_t[1]) == pytest.approx(148.9627, abs=1e-4)  # step at t = 0 here


def test_ramp_schedule_matches_segmented_solve_ivp(ref):
    # a ramp 0 -> 0.7 over 10 s ... 40 s: the kinks are jump times for the controller
    sched = sim.ramp(10.0, 40.0, 0.7)

    def eta(t):
        return float(np.interp(t, [10.0, 40.0], [0.0, 0.7]))

    h = sim.simulate("paper3d_rt", START, t1=120.0, schedules={"eta": sched}, n_save=13)
    y = [100.0, 0.0, 0.0]
    for a, b in ((0.0, 10.0), (10.0, 40.0), (40.0, 120.0)):
        y = ref.dop853(ref.f3d_rt, (a, b), y, args=(eta,)).y[:, -1]
    np.testing.assert_allclose(h.x_final, y, rtol=1e-8)
    np.testing.assert_allclose(h.columns()["eta"][[0, 1, 2, 3, 4, 12]],
                               [0, 0, 0.7 / 3, 1.4 / 3, 0.7, 0.7], atol=1e-14)


@pytest.mark.parametrize(
    "text, t, expect",
    [
        ("step:t=10,eta=0.66", [0.0, 9.99, 10.0, 50.0], [0.0, 0.0, 0.66, 0.66]),
        ("step:t=10,eta=0.66,from=0.2", [0.0, 10.0], [0.2, 0.66]),
        ("ramp:t0=10,t1=20,eta=0.6", [0.0, 15.0, 20.0, 30.0], [0.0, 0.3, 0.6, 0.6]),
        ("steps:eta=0.5@0,0.6@10,0.66@20", [-1.0, 0.0, 12.0, 25.0], [0.0, 0.5, 0.6, 0.66]),
        ("const:eta=0.65", [-5.0, 0.0, 1e3], [0.65, 0.65, 0.65]),
    ],
)
def test_schedule_values(text, t, expect):
    name, s = sim.parse_schedule(text, get_model("paper3d_rt"))
    assert name == "eta"
    np.testing.assert_allclose([float(s(tt)) for tt in t], expect, atol=1e-15)


def test_schedule_from_defaults_to_the_set_value():
    _, s = sim.parse_schedule("step:t=10,eta=0.66", paper3d_rt, {"eta": 0.3})
    assert float(s(0.0)) == 0.3


@pytest.mark.parametrize(
    "text, match",
    [
        ("step:t=10,etaa=0.66", "unknown parameter 'etaa'"),
        ("jump:t=1,eta=1", "expected one of"),
        ("step:eta=0.66", "missing t="),
        ("ramp:t0=20,t1=10,eta=0.6", "must be after"),
        ("step:t=1,eta=-0.5", "parameter 'eta'"),
        ("step:t=1,eta=x", "not a number"),
        ("steps:eta=0.5@10,0.6@5", "times must increase"),
    ],
)
def test_bad_schedules_name_the_problem(text, match):
    with pytest.raises(ModelError, match=match):
        sim.parse_schedule(text, paper3d_rt)
