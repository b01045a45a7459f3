"""Ensembles of the 2-D model against docs/reference-values.md closed forms and scipy's DOP853."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jaxpursuit import simulate as sim
from jaxpursuit.models import ModelError


def test_k_below_one_converges_to_oracle_equilibrium(conv_2d):
    k = np.asarray(conv_2d.params["k"])
    status = np.asarray(conv_2d.status)
    xf = np.asarray(conv_2d.x_final)
    done = status == sim.STATUS.index("finished")
    assert done.sum() >= 12  # most lanes stay in the domain
    for kk in (0.5, 0.95):
        lanes = done & (k == kk)
        assert lanes.any()
        r_star, phi_star = math.sqrt(1 - kk**2), math.asin(kk)
        np.testing.assert_allclose(xf[lanes, 0], r_star, atol=1e-7)
        # phi converges modulo 2 pi
        dphi = np.remainder(xf[lanes, 1] - phi_star + math.pi, 2 * math.pi) - math.pi
        np.testing.assert_allclose(dphi, 0.0, atol=1e-7)
    # the oracle's Fig. 5 points
    assert abs(math.sqrt(1 - 0.25) - 0.8660254038) < 1e-10
    assert abs(math.asin(0.95) - 1.2532358975) < 1e-10


def test_sample_agrees_with_solve_ivp(conv_2d, starts_2d, ref):
    ts = np.asarray(conv_2d.ts)
    k = np.asarray(conv_2d.params["k"])
    status = np.asarray(conv_2d.status)
    checked = 0
    for lane in (0, 5, 9, 14):
        if status[lane] != 0:
            continue
        sol = ref.dop853(ref.f2d, (0.0, 80.0), starts_2d[lane], t_eval=ts, args=(k[lane],))
        np.testing.assert_allclose(np.asarray(conv_2d.ys[lane]), sol.y.T, rtol=0, atol=2e-8)
        checked += 1
    assert checked >= 2


def test_k_above_one_captures_in_finite_psi(capture_2d):
    # docs/reference-values.md: psi_c(1.5) = 0.917491204, psi_c(2) = 0.580795421,
    # psi_c(10) = 0.100504487,
    # psi_c(1.01) = 14.828414537; capture at r = 1e-10 is earlier by about 1e-10/(k-1)
    names = capture_2d.status_names
    assert names[:4] == ["captured"] * 4
    t = np.asarray(capture_2d.event_t)
    np.testing.assert_allclose(t[:4], [0.917491204, 0.580795421, 0.100504487, 14.828414537],
                               atol=1e-6)
    k = np.asarray(capture_2d.params["k"])[:4]
    assert np.all(1 / k < t[:4]) and np.all(t[:4] <= 1 / (k - 1))
    np.testing.assert_allclose(np.asarray(capture_2d.event_x)[:4, 0], 1e-10, rtol=1e-6)
    # the event is the lane's last state; saved points after it are NaN
    assert np.all(np.isnan(np.asarray(capture_2d.ys)[:3, 1:]))


def test_k_equal_one_no_capture(capture_2d, ref):
    # docs/reference-values.md: k = 1 from the centre, no capture; r(psi) ~ 2/(psi + 8.71655)
    assert capture_2d.status_names[4] == "finished"
    r200 = float(capture_2d.ys[4, 2, 0])
    assert r200 == pytest.approx(2 / (200 + 8.71655), rel=3e-4)
    sol = ref.dop853(ref.f2d, (0.0, 200.0), [1.0, 0.0], t_eval=[100.0, 200.0], args=(1.0,))
    np.testing.assert_allclose(np.asarray(capture_2d.ys[4, 1:, 0]), sol.y[0], rtol=1e-7)


def test_limiting_circle_radius_k_a_in_inertial_frame(ref):
    # docs/reference-values.md: for k < 1 the pursuer tends to the circle of radius k a about
    # the centre
    a, k = 100.0, 0.5
    ts = np.linspace(0.0, 60.0, 61)
    e = sim.ensemble("paper2d_rt", {"R": a, "phi": 0.0}, params={"k": k, "a": a, "omega": 1.0},
                     t1=60.0, save_ts=ts, r_capture=1e-3, rtol=1e-11, atol=1e-11,
                     solver="dopri8")
    frame = sim.inertial_frame("paper2d_rt", ts, np.asarray(e.ys[0]), {"a": a, "omega": 1.0})
    radius = np.hypot(*frame["pursuer"].T)
    assert radius[0] == pytest.approx(0.0, abs=1e-12)  # starts at the centre
    assert radius[-1] == pytest.approx(k * a, rel=1e-6)
    np.testing.assert_allclose(np.hypot(*frame["target"].T), a)

    # independent check: integrate the chase itself in the inertial frame
    def chase(t, P):
        T = a * np.array([np.cos(t), np.sin(t)])
        d = T - P
        return k * a * d / np.linalg.norm(d)

    sol = ref.dop853(chase, (0.0, 60.0), [0.0, 0.0], t_eval=ts[1:])
    np.testing.assert_allclose(frame["pursuer"][1:], sol.y.T, atol=1e-5)


@pytest.mark.slow
def test_status_codes_names_and_step_counts():
    x0 = np.array([
        [1.0, 0.0],    # k = 0.5: finishes
        [1.0, 0.0],    # k = 1.5: captured
        [1.9, 1.5],    # k = 0.2: leaves the box r <= 2
        [1.0, 1.5],    # k = 0.2: user condition r = 1.5 (upwards)
        [-0.5, 0.0],   # starts outside the domain
        [0.0005, 0.0],  # starts inside the capture radius
    ])
    k = np.array([0.5, 1.5, 0.2, 0.2, 0.5, 0.5])
    up = sim.condition("paper2d", "r=1.5", direction=True)
    e = sim.ensemble("paper2d", x0, params={"k": k}, t1=20.0, r_capture=1e-3,
                     bounds={"r": (None, 2.0)}, conditions=[up], save_ts=np.linspace(0, 20, 5))
    assert e.status_names == ["finished", "captured", "left_domain", "event", "left_domain",
                              "captured"]
    assert e.counts() == {"finished": 1, "captured": 2, "left_domain": 2, "event": 1}
    assert list(np.asarray(e.event_index)) == [-1, -1, -1, 0, -1, -1]
    assert e.condition_names == ("r=1.5",)
    assert np.isnan(float(e.event_t[0])) and float(e.t_final[0]) == 20.0
    assert float(e.event_x[3, 0]) == pytest.approx(1.5, abs=1e-10)
    assert float(e.event_x[2, 0]) == pytest.approx(2.0, abs=1e-10)
    assert float(e.event_t[4]) == 0.0 and float(e.event_t[5]) == 0.0
    steps = np.asarray(e.num_steps)
    assert np.all(steps[:4] > 0) and np.all(steps[4:] < 40)  # frozen lanes cost little
    np.testing.assert_array_equal(steps, np.asarray(e.num_accepted + e.num_rejected))
    assert 0 < e.lane_efficiency() <= 1
    assert sim.status_name(4) == "max_steps"
    # too few steps -> max steps
    short = sim.ensemble("paper2d", x0[:1], params={"k": 0.5}, t1=20.0, max_steps=3)
    assert short.status_names == ["max_steps"]


def test_chunked_in_threads_equals_unchunked(starts_2d, conv_2d):
    k = np.repeat([0.5, 0.95], 8)
    e = sim.ensemble("paper2d", starts_2d, params={"k": k}, t1=80.0,
                     save_ts=np.linspace(0, 80, 9), r_capture=1e-6, rtol=1e-10, atol=1e-12,
                     chunk_size=6, workers=2)
    np.testing.assert_array_equal(np.asarray(e.status), np.asarray(conv_2d.status))
    # a chunk is a program of another lane count, whose rounding may differ (by 1e-16 per
    # step; 5e-12 after 80 time units at LLVM's level 0): the same steps, the same states
    # to the integrator's tolerance
    np.testing.assert_allclose(np.asarray(e.x_final), np.asarray(conv_2d.x_final), rtol=1e-10)
    np.testing.assert_array_equal(np.asarray(e.num_steps), np.asarray(conv_2d.num_steps))


def test_initial_condition_builders():
    g = sim.grid_states("paper2d", {"r": (0.5, 1.5, 3), "phi": [0.0, 1.0]})
    assert g.shape == (6, 2)
    np.testing.assert_allclose(g[:, 0], [0.5, 0.5, 1.0, 1.0, 1.5, 1.5])
    g3 = sim.grid_states("paper3d", {"r": [1.0], "phi": [0.0, 0.5]}, fixed={"k": 0.2})
    np.testing.assert_allclose(g3[:, 2], 0.2)
    r1 = sim.random_states("paper2d", {"r": (0.1, 1.0), "phi": (0, 1)}, 5, seed=3)
    r2 = sim.random_states("paper2d", {"r": (0.1, 1.0), "phi": (0, 1)}, 5, seed=3)
    np.testing.assert_array_equal(r1, r2)
    assert np.all((r1[:, 0] >= 0.1) & (r1[:, 0] <= 1.0))
    c = sim.centre_state("paper3d_rt", {"a": 250.0})
    assert c == {"R": 250.0, "phi": 0.0, "V": 0.0}


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(params={"kk": 0.5}), "unknown parameter 'kk'"),
        (dict(params={"k": float("nan")}), "parameter 'k'"),
        (dict(r_capture=-0.1), "r_capture"),
        (dict(bounds={"q": (0, 1)}), "unknown state 'q'"),
        (dict(params={"k": [0.5, 0.6, 0.7]}), "batch sizes differ"),
        (dict(rtol=0.0), "rtol"),
        (dict(solver="rk99"), "unknown solver 'rk99'"),
        (dict(schedules={"k": sim.step(1.0, 0.5)}, params={"k": 0.3}), "both set and scheduled"),
        (dict(save_ts=[0.0, 2.0]), "save_ts must lie in"),
        (dict(bounds={"r": (1.0, 0.5)}), "need lo < hi"),
        (dict(conditions=["q=1"]), "unknown name 'q'"),
    ],
)
def test_bad_input_names_the_problem(kwargs, match):
    with pytest.raises(ModelError, match=match):
        sim.ensemble("paper2d", [[1.0, 0.0], [0.5, 0.0]], t1=1.0, **kwargs)


def test_bad_grids_name_the_axis():
    with pytest.raises(ModelError, match="empty grid: axis 'r'"):
        sim.grid_states("paper2d", {"r": (0.1, 1.0, 0), "phi": [0.0]})
    with pytest.raises(ModelError, match="empty grid: axis 'phi'"):
        sim.grid_states("paper2d", {"r": [1.0], "phi": []})
    with pytest.raises(ModelError, match="no value for state"):
        sim.grid_states("paper2d", {"r": [1.0]})
    with pytest.raises(ModelError, match="unknown state 'x'"):
        sim.grid_states("paper2d", {"x": [1.0], "phi": [0.0]})
    with pytest.raises(ModelError, match="empty ensemble"):
        sim.ensemble("paper2d", np.zeros((0, 2)), t1=1.0)
    with pytest.raises(ModelError, match="shape"):
        sim.ensemble("paper2d", [1.0, 0.0, 3.0], t1=1.0)
