"""Property-based checks of the engine's invariants on random valid parameters (hypothesis):
every point of a branch is an equilibrium to the Newton tolerance, every refined event
lies in its bracket, the engagement is the closed form, and a batch of lanes equals the
single calls."""

import math

import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import jaxpursuit as jp
from jaxpursuit.sweeps import sweep_settings

MODEL = jp.get_model("paper3d")
SETTINGS = sweep_settings()
log_a = st.floats(math.log(20.0), math.log(2000.0))
log_w = st.floats(math.log(0.02), math.log(2.0))
frac = st.floats(0.05, 0.5)


def _branch(a, w, start):
    return jp.continuation(MODEL, start, 1.0, param="eta", params={"a": a, "omega": w},
                           settings=SETTINGS)


@pytest.mark.slow
@settings(max_examples=12, deadline=None)
@given(la=log_a, lw=log_w, f=frac)
def test_points_are_equilibria_and_events_are_bracketed(la, lw, f):
    a, w = math.exp(la), math.exp(lw)
    eta_e = jp.constants({"a": a, "omega": w})["eta_engage"]
    b = _branch(a, w, f * min(eta_e, 1.0))
    n = int(b.count)
    assert n >= 2
    P, X = np.asarray(b.param)[:n], np.asarray(b.x)[:n]
    for eta, x in zip(P, X):
        if x[0] > 1e-6:  # the field is singular on r = 0 (the refined end point)
            p = MODEL.parameters({"a": a, "omega": w, "eta": float(eta)})
            assert np.max(np.abs(np.asarray(MODEL.f(jnp.asarray(x), p)))) < 1e-8
    for e in b.event_list():
        lo, hi = e["bracket"]
        assert lo - 1e-12 <= e["param"] <= hi + 1e-12 or not e["converged"]
    eng = b.events_of("boundary")
    if eta_e < 1.0:
        assert eng and eng[0]["param"] == pytest.approx(eta_e, rel=1e-9)
    else:
        assert not eng and jp.STATUS[int(b.status)] == "reached_end"


@pytest.mark.slow
@settings(max_examples=4, deadline=None)
@given(la=st.lists(log_a, min_size=3, max_size=3), lw=st.lists(log_w, min_size=3, max_size=3))
def test_batch_equals_single_calls(la, lw):
    a, w = np.exp(la), np.exp(lw)
    B = jp.continuation_batch(MODEL, 1e-3, 1.0, param="eta",
                              params={"a": jnp.asarray(a), "omega": jnp.asarray(w)},
                              settings=SETTINGS)
    for i in range(3):
        s = _branch(float(a[i]), float(w[i]), 1e-3)
        n = int(s.count)
        assert int(B.count[i]) == n and int(B.status[i]) == int(s.status)
        np.testing.assert_allclose(np.asarray(B.param[i])[:n], np.asarray(s.param)[:n],
                                   rtol=1e-12, atol=1e-14)
