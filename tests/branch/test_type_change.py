"""The focus/node (type-change) event where a real eigenvalue meets the complex pair's
real part as the pair turns real, against closed forms; no event where two real
eigenvalues cross; an unlocatable change reported as not converged."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit.linalg import discriminant, pair_test

# Table 1: 2 C2 k = 1 at the focus/node state k = 2/sqrt(5) (C2 = sqrt(5)/4), so there the
# speed eigenvalue -2 C2 k equals the (r, phi) block's double eigenvalue -1
M, S, CD, RHO = 15118.35, 37.16, 0.1423, 1.225
A_STAR = math.sqrt(5) / 4 * 2 * M / (RHO * S * CD)


def test_paper3d_grid_across_the_coincidence():
    """A grid of a across A_STAR (both sides, and A_STAR itself) at three omega: the
    throttle of the refined change is 0.8 C2/C1 to 1e-10 on every point."""
    a = A_STAR + np.array([-150.0, -40.0, -10.0, -1.0, 0.0, 1.0, 10.0, 40.0, 150.0])
    w = np.array([0.02, 0.03, 0.04])
    # the settings of tests/sweeps/test_sweep.py: one compiled program for both
    ds = jp.sweep("paper3d", "eta", 1e-5, 1.0, {"a": a, "omega": w}, log=("a", "omega"),
                  record=[0.2, 0.5], chunk=32, progress=False)
    c = jp.constants(jp.paper3d.parameters(a=a[:, None], omega=w[None, :]))
    ref = 0.8 * np.asarray(c["C2"]) / np.asarray(c["C1"])
    fn = ds["eta_focus_node"].values
    assert np.all(np.isfinite(fn))
    assert np.max(np.abs(fn - ref) / ref) < 1e-10
    assert np.all(ds["eta_focus_node_converged"].values == 1)


# One 3-state family, one compiled batch: the linear fields below in coordinates
# w = P(mix) x with P(0) = I (a decoupled state: exact zeros in the Jacobian) and P(1) full
# (every entry couples), chosen by the parameter `kind`:
#   0: x' = y + (z - mu), y' = mu - x + mu y, z' = mu/2 (z - mu), equilibrium (mu, 0, mu):
#      the (x, y) block [[0, 1], [-1, mu]] turns from focus to node at mu = -2 (double
#      eigenvalue -1), where the z eigenvalue mu/2 is -1 too;
#   1: eigenvalues -1, -2 (fixed, real, coupled) and mu, equilibrium (1, 0, 0): mu crosses
#      both real ones, no type change;
#   2: the block [[0, 1], [-1, -2 + mu^3]] and z' = -5 z, equilibrium 0: its
#      discriminant (mu^3 - 4) mu^3 changes sign at mu = 0 but vanishes there to third
#      order (rounding hides its sign for |mu| < 1e-5).
_P1 = np.array([[2.0, 1.0, 0.0], [1.0, 2.0, 1.0], [0.0, 1.0, 2.0]])


def _field(x, p):
    mu, kind = p["mu"], p["kind"]
    f0 = jnp.stack([x[1] + (x[2] - mu), mu - x[0] + mu * x[1], 0.5 * mu * (x[2] - mu)])
    f1 = jnp.stack([-(x[0] - 1.0) + 0.5 * x[2], -2.0 * x[1] + (x[0] - 1.0), mu * x[2]])
    f2 = jnp.stack([x[1], -x[0] + (-2.0 + mu**3) * x[1], -5.0 * x[2]])
    return jnp.where(kind == 0, f0, jnp.where(kind == 1, f1, f2))


def _P(mix):
    return jnp.eye(3) + mix * (jnp.asarray(_P1) - jnp.eye(3))


def _f(w, p):
    P = _P(p["mix"])
    return P @ _field(jnp.linalg.solve(P, w), p)


FAMILY = jp.Model("type_change_family", _f, ("u", "v", "w"),
                  {"mu": jp.Param(-3.0), "mix": jp.Param(0.0), "kind": jp.Param(0.0)},
                  guess=(0.0, 0.0, 0.0))
# lanes: (mix, kind, start, stop, equilibrium at the start in x)
LANES = {"decoupled": (0.0, 0, -3.0, -1.0, (-3.0, 0.0, -3.0)),
         "mixed": (1.0, 0, -3.0, -1.0, (-3.0, 0.0, -3.0)),
         "real": (1.0, 1, -3.0, -0.5, (1.0, 0.0, 0.0)),
         "flat": (0.0, 2, -0.5, 0.5, (0.0, 0.0, 0.0))}


@pytest.fixture(scope="module")
def family():
    mix, kind, start, stop, xeq = (np.array(v) for v in zip(*LANES.values()))
    x0 = np.stack([np.asarray(_P(m)) @ x for m, x in zip(mix, xeq)])
    # only the detectors these tests read: a smaller program to compile
    prob = jp.ContinuationProblem(FAMILY, "mu", ("mu=-2", "mu=-1"),
                                  detect=("type", "levels"))
    B = jp.continuation_batch(prob, start, stop, params={"mix": mix, "kind": kind}, x0=x0)
    return {name: jax.tree.map(lambda z, i=i: z[i], B) for i, name in enumerate(LANES)}


def test_pair_test_closed_form():
    """The test is the block's discriminant mu^2 - 4, also at the triple eigenvalue, where
    the characteristic polynomial's discriminant vanishes to third order."""
    for mu in (-2.5, -2.0 - 1e-7, -2.0, -2.0 + 1e-7, -1.5):
        J = jnp.array([[0.0, 1.0, 1.0], [-1.0, mu, 0.0], [0.0, 0.0, 0.5 * mu]])
        val, err = pair_test(J)
        assert float(val) == pytest.approx(mu * mu - 4, abs=1e-14)
        assert float(err) < 1e-13
        if mu != -2.0 and abs(mu + 2.0) < 1e-6:
            # the full discriminant is O((mu + 2)^3) there: below its rounding
            assert abs(float(discriminant(J))) < 1e-13


@pytest.mark.slow
@pytest.mark.parametrize("lane", ["decoupled", "mixed"])
def test_real_eigenvalue_meets_the_pair_where_it_turns_real(family, lane):
    """One type change, at mu = -2, in both coordinates. Decoupled: exact to rounding.
    Mixed: a triple eigenvalue with one eigenvector, which the characteristic polynomial
    resolves only to eps^(1/3); the change is right to 1e-8 where it is reported as
    converged and flagged otherwise (still inside its bracket, to 1e-6)."""
    b = family[lane]
    assert b.message.startswith("reached")
    tc = b.events_of("type_change")
    assert len(tc) == 1
    lo, hi = sorted(tc[0]["bracket"])
    assert lo <= -2.0 <= hi
    if lane == "decoupled":
        assert tc[0]["converged"]
        assert tc[0]["param"] == pytest.approx(-2.0, abs=1e-12)
    else:
        tol = 1e-8 if tc[0]["converged"] else 1e-6
        assert tc[0]["param"] == pytest.approx(-2.0, abs=tol)
    # node below, focus above
    P, TY = np.asarray(b.param)[: int(b.count)], np.asarray(b.type)[: int(b.count)]
    assert np.all(TY[P < -2.01] == jp.TYPES.index("stable node"))
    assert np.all(TY[P > -1.99] == jp.TYPES.index("stable focus"))


@pytest.mark.slow
def test_real_eigenvalues_cross_without_event(family):
    """mu crosses -2 and -1 (the discriminant touches zero twice) and lands exactly on
    both (level events): every eigenvalue stays real, so there is no type change."""
    b = family["real"]
    assert b.message.startswith("reached")
    assert not b.events_of("type_change")
    lev = b.events_of("level")
    assert [round(e["param"], 12) for e in lev] == [-2.0, -1.0]
    for e in lev:  # a double real eigenvalue with one eigenvector: to sqrt(eps)
        ev = np.array([complex(*z) for z in e["eigenvalues"]])
        assert np.max(np.abs(ev.imag)) < 1e-7
        assert np.sort(ev.real) == pytest.approx(np.sort([-2.0, -1.0, e["param"]]), abs=1e-7)
    TY = np.asarray(b.type)[: int(b.count)]
    assert np.all(TY == jp.TYPES.index("stable node"))


@pytest.mark.slow
def test_unlocatable_change_not_converged(family):
    """Where rounding hides the test's sign over an interval wider than the tolerance the
    change is still reported once, inside its bracket, but as not converged."""
    tc = family["flat"].events_of("type_change")
    assert len(tc) == 1
    lo, hi = sorted(tc[0]["bracket"])
    assert lo <= 0.0 <= hi
    assert abs(tc[0]["param"]) < 1e-4
    assert not tc[0]["converged"]
