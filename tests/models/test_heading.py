"""turnlimited (turn-rate-limited heading) against docs/reference-values.md: deviated-pursuit steady
states, the reduction to pure pursuit, and engagement as capture within a radius."""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import jaxpursuit as jp
import jaxpursuit.models.aero as aero
import jaxpursuit.models.heading as heading
from jaxpursuit import simulate as sim

M = heading.turnlimited
CIRCLE = {"a": 1000.0, "omega": 0.1}  # kappa = Kg / omega = 10


def _eta_at_k1(p):
    return float(aero.aero_constants(p)["eta_min"])


@pytest.mark.parametrize("ff", [1.0, 0.0])
def test_steady_states_are_deviated_pursuit(ff):
    """The state built from the closed forms -- sin(eps*) = (ff - W artanh(1/W)) / kappa,
    r = -k sin(eps*) + sqrt(1 - k^2 cos^2(eps*)), at k = 1 r = 2 |sin(eps*)| -- is an
    equilibrium of the field, and it is the model's closed-form start state."""
    for eta in (None, 0.66, 0.685):  # below the capture fold of both laws
        q = M.parameters({**CIRCLE, "ff": ff, "eta": 0.5})
        q["eta"] = jnp.asarray(_eta_at_k1(q) if eta is None else eta)
        x = np.asarray(M.equilibrium(q))
        k = float(x[2])
        W = float(heading.turn_rate_limit(k, q))
        s = (ff - W * math.atanh(1.0 / W)) / 10.0
        if ff == 0.0:
            assert s == pytest.approx(-(W / 10.0) * math.atanh(1.0 / W), rel=1e-15)
        r = -k * s + math.sqrt(1 - k * k * (1 - s * s))
        phi = math.atan2(k * math.sqrt(1 - s * s), r + k * s)
        ref = jnp.array([r, phi, k, math.asin(s)])
        np.testing.assert_allclose(x, np.asarray(ref), rtol=1e-12, atol=1e-14)
        assert np.max(np.abs(np.asarray(M.f(ref, q)))) < 1e-12
        if eta is None:  # on the target's circle speed: trailing at 2 |sin(eps*)|
            assert k == pytest.approx(1.0, abs=1e-12) and W > 3
            assert r == pytest.approx(2 * abs(s), rel=1e-10)


@pytest.mark.parametrize("set_name", ["F18-SA", "paper"])
def test_unlimited_turn_rate_is_pure_pursuit(set_name):
    """W -> inf and eps = 0: the field is aero3d's (the paper's Eq. 13 for 'paper') with
    eps' = 0, to round-off."""
    big = {"CLmax": aero.UNLIMITED, "n_max": aero.UNLIMITED}
    p = M.parameters({**CIRCLE, **big, "eta": 0.7}, set_name=set_name)
    q = aero.aero3d.parameters({**CIRCLE, **big, "eta": 0.7}, set_name=set_name)
    assert float(heading.turn_rate_limit(0.3, p)) > 1e10
    rng = np.random.default_rng(5)
    for _ in range(6):
        x3 = jnp.asarray(rng.uniform([0.05, -3.0, 0.1], [2.0, 3.0, 1.5]))
        f4 = np.asarray(M.f(jnp.concatenate([x3, jnp.zeros(1)]), p))
        np.testing.assert_allclose(f4[:3], np.asarray(aero.aero3d.f(x3, q)), rtol=1e-12,
                                   atol=1e-15)
        assert f4[3] == 0.0


def _eq13(t, x, p):
    r, phi, k = x
    c = aero.aero_constants({kk: jnp.asarray(v) for kk, v in p.items()})
    return [math.sin(phi) - k, math.cos(phi) / r - 1,
            p["eta"] * float(c["C1"]) - float(c["C2"]) * k * k]


@pytest.fixture(scope="module")
def runs():
    """One ensemble, three lanes: the paper's aircraft with unlimited turn rate from the
    pond centre (eps(0) = 0), and the F18-SA with feedback-only steering above and below
    its capture throttle, from (near) the trailing equilibrium below it. (From the pond
    centre at k = 0.9 the F18-SA loses its speed in the first hard turn: induced drag.)"""
    f18 = {**CIRCLE, "ff": 0.0}
    p18 = M.parameters(f18)
    # the capture threshold: the saddle-node k cos(eps*(k)) = 1 of the steady states
    kf = brentq(lambda k: k * math.sqrt(1 - float(heading.steady_look_angle(k, p18)) ** 2)
                - 1, 1.0, 1.5, xtol=1e-15)
    eta_f = float(aero.drag_over_weight(kf, aero.load_factor(kf, 1.0, p18), p18)
                  / aero.groups(p18)["T_hat"])
    paper = aero.aircraft_values("paper", CLmax=aero.UNLIMITED, n_max=aero.UNLIMITED)
    lanes = [{**paper, "eta": 0.6}, {**aero.aircraft_values("F18-SA"), **f18, "eta": eta_f + 0.01},
             {**aero.aircraft_values("F18-SA"), **f18, "eta": eta_f - 0.01}]
    params = {k: np.array([lane.get(k, M.params[k].default) for lane in lanes])
              for k in M.params}
    trail = np.asarray(M.equilibrium(M.parameters(lanes[2])))
    x0 = np.stack([[1.0, 0.0, 0.2, 0.0], trail, trail * [1.3, 1.0, 0.98, 1.0]])
    ts = np.linspace(0.0, 400.0, 9)
    e = sim.ensemble(M, x0, params=params, t1=400.0, save_ts=ts, r_capture=1e-3,
                     rtol=1e-11, atol=1e-13)
    return {"e": e, "ts": ts, "paper": {**paper, "eta": 0.6}, "eta_f": eta_f, "kf": kf,
            "p18": {**f18, "eta": eta_f - 0.01}}


@pytest.mark.slow
def test_ensemble_reduces_to_the_papers_model(runs):
    e, ts = runs["e"], runs["ts"]
    p = runs["paper"]
    ref = solve_ivp(_eq13, (0.0, ts[-1]), [1.0, 0.0, 0.2], t_eval=ts, args=(p,),
                    method="DOP853", rtol=1e-12, atol=1e-12)
    y = np.asarray(e.ys[0])
    np.testing.assert_allclose(y[:, :3], ref.y.T, rtol=0, atol=1e-7)
    np.testing.assert_allclose(y[:, 3], 0.0, atol=1e-12)


@pytest.mark.slow
def test_engagement_is_capture_within_a_radius(runs):
    """Above the saddle-node throttle the pursuer closes to the capture radius; below it
    it settles on the trailing deviated-pursuit equilibrium."""
    e = runs["e"]
    assert e.status_names[1:] == ["captured", "finished"]
    x, conv = jp.find_equilibrium(M, runs["p18"])
    assert bool(conv)
    np.testing.assert_allclose(np.asarray(e.x_final[2]), np.asarray(x), atol=1e-6)
    assert 20 < float(e.event_t[1]) < 40  # the slow passage by the vanished saddle-node
    assert 0.1 < float(x[0]) < 0.5  # it trails at a finite distance


@pytest.mark.slow
def test_capture_fold_by_continuation(runs):
    """The default engagement of a turnlimited sweep: the level k cos(eps) = 1, reached at
    the saddle-node of the steady states (a fold in eta)."""
    b = jp.continuation(M, 0.66, 3.0, param="eta", params={**CIRCLE, "ff": 0.0},
                        settings=jp.Settings(max_steps=256, max_events=16))
    lev = [ev for ev in b.events_of("level") if ev["expr"] == "k*cos(eps)=1"]
    assert len(lev) == 1 and lev[0]["param"] == pytest.approx(runs["eta_f"], rel=1e-9)
    assert lev[0]["state"]["k"] == pytest.approx(runs["kf"], rel=1e-9)
    folds = b.events_of("fold")
    assert folds and folds[0]["param"] == pytest.approx(runs["eta_f"], rel=1e-9)
    # at k = 1 (before the fold) the pursuer trails at r = 2 |sin(eps*)|
    k1 = [ev for ev in b.events_of("level") if ev["expr"] == "k=1"][0]
    assert k1["state"]["r"] == pytest.approx(2 * abs(math.sin(k1["state"]["eps"])), rel=1e-9)
