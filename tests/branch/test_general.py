"""User-defined models with known bifurcations, batching, recompilation and bad input."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit.branch._engine import TRACE_COUNT
from jaxpursuit.models import ModelError

from ..conftest import valid

DELTA = -0.3  # deviated pursuit lead angle (docs/reference-values.md)


def _deviated(x, p):
    r, phi = x[0], x[1]
    k, d = p["k"], p["delta"]
    return jnp.stack([jnp.sin(phi) - k * jnp.cos(d), (jnp.cos(phi) - k * jnp.sin(d)) / r - 1.0])


DEVIATED = jp.Model(
    "deviated_test", _deviated, ("r", "phi"),
    {"k": jp.Param(0.5), "delta": jp.Param(DELTA, "rad", "lead angle")},
    domain=lambda x, p: x[0], guess=(0.9, 0.4),
)


def test_deviated_pursuit_saddle_node():
    """Equilibria r = -k sin d +- sqrt(1 - k^2 cos^2 d); saddle-node at k cos d = 1;
    det J = (r + k sin d)/r, tr J = -k cos d / r (docs/reference-values.md)."""
    b = jp.continuation(DEVIATED, 0.3, 2.0, param="k", params={"delta": DELTA})
    P, X, L, NU, TY = valid(b)
    sd, cd = math.sin(DELTA), math.cos(DELTA)
    folds = b.events_of("fold")
    assert len(folds) == 1
    assert folds[0]["param"] == pytest.approx(1 / cd, abs=1e-9)
    assert folds[0]["state"]["r"] == pytest.approx(-(1 / cd) * sd, abs=1e-7)
    for k, (r, _phi), lam, nu, ty in zip(P, X, L, NU, TY):
        root = math.sqrt(max(1 - (k * cd) ** 2, 0.0))
        assert min(abs(r - (-k * sd + root)), abs(r - (-k * sd - root))) < 1e-8
        detj = (lam[0] * lam[1]).real
        if abs(k * cd - 1) > 1e-3:
            assert detj == pytest.approx((r + k * sd) / r, rel=1e-8, abs=1e-9)
            assert (lam[0] + lam[1]).real == pytest.approx(-k * cd / r, rel=1e-8, abs=1e-9)
        if r + k * sd < -1e-6:  # the lower branch, past the fold: saddles
            assert jp.TYPES[ty] == "saddle" and nu == 1
    assert np.any(X[:, 0] + P * sd < -1e-3)  # the fold was passed
    stab = b.events_of("stability_change")
    assert stab and stab[0]["param"] == pytest.approx(1 / cd, abs=1e-8)


TRANS = jp.Model("transcritical_test", lambda x, p: jnp.stack([p["lam"] * x[0] - x[0] ** 2]),
                 ("x",), {"lam": jp.Param(-1.0)}, guess=(0.0,))


def test_branch_point_transcritical():
    """x' = lam x - x^2: the trivial branch crosses x = lam at a branch point (0, 0)."""
    b = jp.continuation(TRANS, -1.0, 1.0, param="lam")
    bp = b.events_of("branch_point")
    assert len(bp) == 1 and bp[0]["converged"]
    assert bp[0]["param"] == pytest.approx(0.0, abs=1e-9)
    st = b.events_of("stability_change")
    assert st and st[0]["param"] == pytest.approx(0.0, abs=1e-9)
    assert not b.events_of("fold")


def _hopf_nf(x, p):
    mu = p["mu"]
    r2 = x[0] ** 2 + x[1] ** 2
    return jnp.stack([mu * x[0] - x[1] - x[0] * r2 + p["c"] * x[0] ** 2,
                      x[0] + mu * x[1] - x[1] * r2])


HOPF = jp.Model("hopf_test", _hopf_nf, ("x", "y"), {"mu": jp.Param(-1.0), "c": jp.Param(0.3)},
                guess=(0.0, 0.0))


def test_hopf_normal_form():
    b = jp.continuation(HOPF, -1.0, 1.0, param="mu")
    h = b.events_of("hopf")
    assert len(h) == 1 and h[0]["converged"]
    assert h[0]["param"] == pytest.approx(0.0, abs=1e-10)
    ims = sorted(im for _, im in h[0]["eigenvalues"])
    assert ims == pytest.approx([-1.0, 1.0], abs=1e-9)
    P, X, L, NU, TY = valid(b)
    assert np.all(NU[P < -1e-6] == 0) and np.all(NU[P > 1e-6] == 2)
    assert not b.events_of("fold") and not b.events_of("type_change")


def test_no_recompile_when_tolerances_change(branch2d):
    n0 = TRACE_COUNT[0]
    b1 = jp.continuation("paper2d", 0.05, 0.99, param="k",
                         settings=jp.Settings(newton_tol=1e-12, ds_max=0.03, ds=0.005,
                                              refine_tol=1e-13, boundary=1e-7))
    b2 = jp.continuation("paper2d", 0.1, 0.9, param="k",
                         settings=jp.Settings(newton_tol=1e-9, ds_max=0.08, max_newton=6))
    assert TRACE_COUNT[0] == n0
    assert int(b1.count) > int(b2.count) > 3  # the settings did take effect
    assert b1.events_of("type_change")[0]["param"] == pytest.approx(2 / math.sqrt(5), abs=1e-8)


@pytest.mark.slow
def test_both_directions_stitched():
    b = jp.continuation("paper2d", 0.5, 0.9, param="k", direction="both")
    P, X, *_ = valid(b)
    assert b.message.startswith("reached_end") and "backward" in b.message
    # from 0.5 backward to 0.5 - ... the window is [0.5, 0.9]: backward ends at once
    assert np.all(np.diff(P) > 0)
    b = jp.continuation("paper3d", 0.3, 1.0, param="eta", direction="both",
                        params={"a": 100.0})
    P, X, *_ = valid(b)
    assert P[0] == pytest.approx(0.3, abs=1e-12) and P[-1] == pytest.approx(0.6501355243929856,
                                                                            abs=1e-12)


def test_batch_over_start_points_and_lane_status():
    """vmap over start points: one lane has no equilibrium at its start (k > 1); it is
    flagged start_failed and the other lanes still finish."""
    prob = jp.ContinuationProblem("paper2d", "k")
    starts = jnp.array([0.1, 0.4, 1.3])
    B = jax.vmap(lambda s: jp.continuation(prob, s, 0.99))(starts)
    status = [jp.STATUS[int(s)] for s in B.status]
    assert status == ["reached_end", "reached_end", "start_failed"]
    assert int(B.count[2]) == 0
    tc = B.events.param[:2, 0]
    assert np.allclose(np.asarray(tc), 2 / math.sqrt(5), atol=1e-8)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: jp.continuation("paper3d", 0.3, 1.0, param="thrust"), "unknown parameter"),
        (lambda: jp.continuation("paper3d", 0.3, 1.0, param="eta", params={"a": -5.0}),
         "'a'"),
        (lambda: jp.continuation("paper3d", float("nan"), 1.0, param="eta"), "start"),
        (lambda: jp.continuation("paper3d", 0.3, 1.0, param="eta", params={"eta": 0.2}),
         "continuation parameter"),
        (lambda: jp.continuation(TRANS, 0.3, 1.0, param="lam", through_singular=True),
         "desingularized"),
        (lambda: jp.continuation("paper3d", 0.3, 1.0, param="eta",
                                 settings=jp.Settings(ds=-1.0)), "'ds'"),
        (lambda: jp.continuation("paper3d", 0.3, 1.0, param="eta", levels=["q=1"]),
         "unknown name 'q'"),
        (lambda: jp.continuation_batch("paper3d", [0.3, 0.4], 1.0, param="eta",
                                       params={"a": [100.0, 200.0, 300.0]}),
         "same leading lane axis"),
        (lambda: jp.continuation_batch("paper3d", [0.3, 0.4], 1.0, param="eta",
                                       params={"omega": [0.1, -0.2]}), "'omega'"),
        (lambda: jp.continuation("paper3d", 0.3, 1.0, param="eta",
                                 settings=jp.Settings(corrector="broyden")),
         "corrector = 'broyden' is not one of newton, chord"),
        (lambda: jp.ContinuationProblem("paper3d", "eta", record=3.0), "record must be"),
    ],
)
def test_bad_input_clear_errors(call, match):
    with pytest.raises((ModelError, ValueError), match=match):
        call()


def test_cannot_start_says_why():
    b = jp.continuation("paper3d", 0.9, 1.0, param="eta")  # eta > eta_e: no equilibrium
    assert int(b.count) == 0
    assert b.message.startswith("start_failed") and "equilibrium" in b.message


def test_chord_corrector_and_recorded_values(branch2d):
    """The chord corrector follows the same branch as Newton's, to rounding, with the
    same events, and takes more (cheaper) iterations; a problem's ``record`` holds its
    function of every stored point, here the trace and determinant of ``df/dx``, against
    the Jacobian taken afterwards by autodiff."""
    def rec(x, p, J):
        return jnp.stack([jnp.trace(J), jnp.linalg.det(J)])

    prob = jp.ContinuationProblem("paper2d", "k", levels=["r=0.5"], record=rec)
    p = {}
    st = {"ds": 0.01, "ds_max": 0.01}  # the same steps: the same points
    nw = jp.continuation(prob, 0.05, 0.95, params=p, settings=jp.Settings(**st))
    ch = jp.continuation(prob, 0.05, 0.95, params=p,
                         settings=jp.Settings(**st, corrector="chord"))
    c = int(nw.count)
    assert int(ch.count) == c > 20
    assert nw.message == ch.message
    np.testing.assert_allclose(np.asarray(ch.param)[:c], np.asarray(nw.param)[:c], atol=1e-12)
    np.testing.assert_allclose(np.asarray(ch.x)[:c], np.asarray(nw.x)[:c], atol=1e-12)
    e_n, e_c = nw.event_list(), ch.event_list()
    assert [e["kind"] for e in e_c] == [e["kind"] for e in e_n] and len(e_n) >= 2
    for a, b in zip(e_n, e_c):
        assert b["param"] == pytest.approx(a["param"], abs=1e-12)
    assert int(ch.stats["newton_iterations"]) > int(nw.stats["newton_iterations"])
    # the record: (trace, det) of df/dx at every point of both branches
    m = jp.get_model("paper2d")
    for b in (nw, ch):
        R = np.asarray(b.record)[:c]
        assert R.shape == (c, 2)
        for i in (0, c // 2, c - 1):
            q = m.parameters({**p, "k": float(b.param[i])})
            J = np.asarray(jax.jacfwd(m.f)(jnp.asarray(b.x[i]), q))
            np.testing.assert_allclose(R[i], [np.trace(J), np.linalg.det(J)], rtol=1e-9,
                                       atol=1e-12)
    assert np.asarray(branch2d.record).shape[-1] == 0  # no record: no columns
