"""Branch switching at simple branch points, checked against the closed-form branches."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit.branch._switch import other_tangent

TRANS = jp.Model("transcritical_switch", lambda x, p: jnp.stack([p["lam"] * x[0] - x[0] ** 2]),
                 ("x",), {"lam": jp.Param(-1.0)}, guess=(0.0,))


def _lorenz(x, p):
    s, r, b = p["sigma"], p["rho"], p["beta"]
    return jnp.stack([s * (x[1] - x[0]), x[0] * (r - x[2]) - x[1], x[0] * x[1] - b * x[2]])


LORENZ = jp.Model("lorenz_switch", _lorenz, ("x", "y", "z"),
                  {"sigma": jp.Param(10.0), "rho": jp.Param(0.5), "beta": jp.Param(8 / 3)},
                  guess=(0.0, 0.0, 0.0))


@pytest.fixture(scope="module")
def trans_bp():
    b = jp.continuation(TRANS, -1.0, 1.0, param="lam")
    (ev,) = b.events_of("branch_point")
    return ev


def test_transcritical_other_branch_whole(trans_bp):
    """x' = lam x - x^2: from the branch point (0, 0) of x = 0 onto x = lam, both halves,
    passing the branch point again."""
    assert trans_bp["direction"] == pytest.approx([0.0, 1.0], abs=1e-12)
    nb = jp.continuation(TRANS, trans_bp, 1.0, param="lam", direction="both")
    c = int(nb.count)
    P, X = np.asarray(nb.param)[:c], np.asarray(nb.x)[:c, 0]
    assert P[0] == pytest.approx(-1.0, abs=1e-12) and P[-1] == pytest.approx(1.0, abs=1e-12)
    assert np.max(np.abs(X - P)) < 1e-13  # the branch x = lam
    bp = nb.events_of("branch_point")
    assert len(bp) == 1 and abs(bp[0]["param"]) < 1e-12
    # stable for lam > 0 on this branch (f_x = lam - 2 x = -lam)
    NU = np.asarray(nb.n_unstable)[:c]
    assert np.all(NU[P > 1e-6] == 0) and np.all(NU[P < -1e-6] == 1)


def test_branch_point_a_rounding_error_off(trans_bp):
    """A branch point refined to lam = 1e-15 rather than 0 (F_u then is not exactly zero,
    but tiny against its size a little way along the branch) is still one."""
    nb = jp.continuation(TRANS, {**trans_bp, "param": 1e-15}, 1.0, param="lam",
                         direction="both")
    c = int(nb.count)
    P, X = np.asarray(nb.param)[:c], np.asarray(nb.x)[:c, 0]
    assert P[0] == pytest.approx(-1.0, abs=1e-12) and P[-1] == pytest.approx(1.0, abs=1e-12)
    assert np.max(np.abs(X - P)) < 1e-13


def test_branching_equation_tangent(trans_bp):
    """The other tangent is (1, 1)/sqrt(2), the known one (0, 1) is told apart by its chord."""
    prob = jp.ContinuationProblem(TRANS, "lam")
    t, info = other_tangent(prob, TRANS.parameters(), np.zeros(2), trans_bp["direction"])
    assert abs(t @ np.array([1.0, 1.0]) / math.sqrt(2)) == pytest.approx(1.0, abs=1e-13)
    assert info["cos_known"] == pytest.approx(1.0, abs=1e-13)
    assert info["discriminant"] > 0


def test_switch_errors(trans_bp):
    with pytest.raises(jp.ModelError, match="branch_point"):
        jp.continuation(TRANS, {**trans_bp, "kind": "fold"}, 1.0, param="lam")
    with pytest.raises(jp.ModelError, match="direction"):
        jp.continuation(TRANS, {k: v for k, v in trans_bp.items() if k != "direction"}, 1.0,
                        param="lam")
    with pytest.raises(jp.ModelError, match="within 2 ds"):
        jp.continuation(TRANS, trans_bp, 0.0, param="lam")
    with pytest.raises(jp.ModelError, match="x0"):
        jp.continuation(TRANS, trans_bp, 1.0, param="lam", x0=[0.0])
    # a point that is no branch point: the regular branch x = 0 at lam = -0.5
    far = {**trans_bp, "param": -0.5}
    with pytest.raises(jp.ModelError, match="branch point|two real roots|degenerate"):
        jp.continuation(TRANS, far, 1.0, param="lam")


@pytest.mark.slow
def test_lorenz_pitchfork_to_hopf():
    """Lorenz at rho = 1: the pitchfork's two halves x = y = +-sqrt(beta (rho - 1)),
    z = rho - 1, followed to their Hopf point rho_H = sigma (sigma + beta + 3) /
    (sigma - beta - 1) = 470/19."""
    b = jp.continuation(LORENZ, 0.5, 5.0, param="rho")
    (ev,) = b.events_of("branch_point")
    assert ev["param"] == pytest.approx(1.0, abs=1e-12)
    st = jp.Settings(ds_max=0.5, max_steps=256)
    for d, sign in ((1, 1.0), (-1, -1.0)):
        nb = jp.continuation(LORENZ, ev, 30.0, param="rho", direction=d, settings=st)
        assert jp.STATUS[int(nb.status)] == "reached_end"
        c = int(nb.count)
        P, X = np.asarray(nb.param)[:c], np.asarray(nb.x)[:c]
        assert np.all(np.sign(X[:, 0]) == sign)
        assert np.max(np.abs(np.abs(X[:, 0]) - np.sqrt(8 / 3 * (P - 1)))) < 1e-11
        assert np.max(np.abs(X[:, 2] - (P - 1))) < 1e-11
        (hopf,) = nb.events_of("hopf")
        assert hopf["param"] == pytest.approx(470 / 19, abs=1e-9)
