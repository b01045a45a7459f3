"""Fold and Hopf curves through known codimension-two points (textbook models, closed forms).

TEXTBOOK: dx/dt = y, dy/dt = b1 + b2 x - x^3 + (x - 1/2) y, on x < 1.
  equilibria y = 0, b1 = x^3 - b2 x; det J = 3x^2 - b2, tr J = x - 1/2;
  fold curve b2 = 3 x^2, b1 = -2 x^3: cusp at (b1, b2) = (0, 0), x = 0;
  Bogdanov-Takens where the fold curve has x = 1/2: (b1, b2) = (-1/4, 3/4);
  Hopf curve x = 1/2, b1 = 1/8 - b2/2 (b2 < 3/4), ending in the same Bogdanov-Takens point.
ZERO_HOPF (below): a Hopf pair beside a fold in z, meeting at zero-Hopf (0, 0).
BAUTIN: the generalized Hopf normal form, dr/dt = r (b1 + b2 r^2 - r^4), dtheta/dt = 1;
  Hopf curve b1 = 0 with first Lyapunov coefficient l1 = 2 b2 (Kuznetsov's normalization
  <q, q> = 1), generalized Hopf at b2 = 0.
"""

import math

import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit.branch import STATUS
from jaxpursuit.curves import event_curve


def _textbook(x, p):
    return jnp.stack([x[1], p["b1"] + p["b2"] * x[0] - x[0] ** 3 + (x[0] - 0.5) * x[1]])


TEXTBOOK = jp.Model("textbook_cusp_bt", _textbook, ("x", "y"),
                    {"b1": jp.Param(0.0), "b2": jp.Param(1.0)},
                    domain=lambda x, p: 1.0 - x[0], guess=(-1.5, 0.0))


def _bautin(x, p):
    r2 = x[0] ** 2 + x[1] ** 2
    g = p["b1"] + p["b2"] * r2 - r2 ** 2
    return jnp.stack([g * x[0] - x[1], x[0] + g * x[1]])


BAUTIN = jp.Model("bautin_normal_form", _bautin, ("x", "y"),
                  {"b1": jp.Param(0.0), "b2": jp.Param(-0.5)}, guess=(0.0, 0.0))


@pytest.fixture(scope="module")
def fold_curve():
    return event_curve(TEXTBOOK, "fold", ("b1", "b2"), start=-2.0, stop=2.0, at={"b2": 1.0},
                       range=(-1.0, 4.0))


@pytest.fixture(scope="module")
def hopf_curve():
    return event_curve(TEXTBOOK, "hopf", ("b1", "b2"), start=-1.0, stop=0.9,
                       at={"b2": -0.5}, range=(-2.0, 1.5), x0=(-0.8, 0.0))


def _one(curve, kind):
    found = [e for e in curve.events if e["kind"] == kind]
    assert len(found) == 1, curve.summary()
    assert found[0]["converged"]
    return found[0]


@pytest.mark.slow
def test_fold_curve_on_closed_form(fold_curve):
    v = fold_curve.values
    assert np.max(np.abs(v["b2"] - 3 * v["x"] ** 2)) < 1e-10
    assert np.max(np.abs(v["b1"] + 2 * v["x"] ** 3)) < 1e-10
    assert np.max(np.abs(v["y"])) < 1e-12
    # both folds: through the cusp from x < 0 to x > 0
    assert v["x"].min() < -0.9 and v["x"].max() > 0.99


@pytest.mark.slow
def test_cusp_and_bogdanov_takens_on_fold_curve(fold_curve):
    cusp = _one(fold_curve, "cusp")
    assert abs(cusp["b1"]) < 1e-8 and abs(cusp["b2"]) < 1e-8 and abs(cusp["state"]["x"]) < 1e-8
    bt = _one(fold_curve, "bogdanov_takens")
    assert bt["b1"] == pytest.approx(-0.25, abs=1e-8)
    assert bt["b2"] == pytest.approx(0.75, abs=1e-8)
    assert bt["state"]["x"] == pytest.approx(0.5, abs=1e-8)
    assert not [e for e in fold_curve.events if e["kind"] == "turning_point"]


@pytest.mark.slow
def test_curve_ends_cleanly_at_the_domain_boundary(fold_curve):
    # from b2 = 1 downwards: through the cusp, back up on x > 0 to the domain edge x = 1
    # (b2 = 3); upwards: the end of the range b2 = 4
    assert fold_curve.status == (STATUS.index("boundary"), STATUS.index("reached_end"))
    v = fold_curve.values
    i = np.argmax(v["x"])
    assert v["x"][i] == pytest.approx(1.0, abs=1e-5) and v["b2"][i] == pytest.approx(3.0, 1e-4)
    assert v["b2"].max() == pytest.approx(4.0, abs=1e-12)
    # steps controlled along the curve: no gaps in the plotted curve
    d = np.hypot(np.diff(v["b1"]), np.diff(v["b2"]))
    assert d.max() < 0.1 and len(d) > 30


@pytest.mark.slow
def test_hopf_curve_to_bogdanov_takens(hopf_curve):
    v = hopf_curve.values
    assert np.max(np.abs(v["x"] - 0.5)) < 1e-10
    assert np.max(np.abs(v["b1"] - (0.125 - 0.5 * v["b2"]))) < 1e-10
    bt = _one(hopf_curve, "bogdanov_takens")
    assert bt["b1"] == pytest.approx(-0.25, abs=1e-8)
    assert bt["b2"] == pytest.approx(0.75, abs=1e-8)
    # the Hopf frequency omega^2 = det J = 3/4 - b2, NaN past Bogdanov-Takens (neutral saddle)
    w = hopf_curve.extra_columns["omega_hopf"]
    below = v["b2"] < 0.75 - 1e-9
    assert np.allclose(w[below], np.sqrt(0.75 - v["b2"][below]), rtol=1e-10)
    assert np.all(np.isnan(w[v["b2"] > 0.75 + 1e-9]))


@pytest.mark.slow
def test_generalized_hopf_and_lyapunov_coefficient():
    c = event_curve(BAUTIN, "hopf", ("b1", "b2"), start=-1.0, stop=1.0, at={"b2": -0.5},
                    range=(-1.0, 1.0))
    v = c.values
    assert np.max(np.abs(v["b1"])) < 1e-12
    assert np.max(np.abs(c.extra_columns["l1"] - 2 * v["b2"])) < 1e-10
    gh = _one(c, "generalized_hopf")
    assert abs(gh["b2"]) < 1e-8 and abs(gh["b1"]) < 1e-8
    # the same curve from the Hopf point of a branch computed beforehand (located=): no
    # branch is run again, and the curve is the same to rounding
    b = jp.continuation(BAUTIN, -1.0, 1.0, param="b1", params={"b2": -0.5})
    hopf = [e for e in b.event_list() if e["kind"] == "hopf"]
    assert len(hopf) == 1 and abs(hopf[0]["param"]) < 1e-10
    c2 = event_curve(BAUTIN, "hopf", ("b1", "b2"), at={"b2": -0.5}, range=(-1.0, 1.0),
                     located=hopf[0])
    assert len(c2.values["b2"]) == len(v["b2"])
    for k in ("b1", "b2", "x", "y"):
        assert np.max(np.abs(c2.values[k] - v[k])) < 1e-10, k
    assert [e["kind"] for e in c2.events] == [e["kind"] for e in c.events]


def test_event_not_found_is_a_clear_error():
    with pytest.raises(ValueError, match="no hopf event on the branch"):
        event_curve(BAUTIN, "hopf", ("b1", "b2"), start=0.1, stop=1.0, at={"b2": -0.5},
                    range=(-1.0, 1.0))
    with pytest.raises(ValueError, match="must differ"):
        event_curve(BAUTIN, "hopf", ("b1", "b1"), start=-1.0, stop=1.0)
    hopf = {"kind": "hopf", "param": 0.0, "param_name": "b1", "converged": True,
            "state": {"x": 0.0, "y": 0.0}}
    for bad, msg in [({"param": 0.0}, "located= must be an event"),
                     ({**hopf, "state": {"x": 0.0}}, "located= must be an event"),
                     ({**hopf, "converged": False}, "was not refined"),
                     ({**hopf, "kind": "fold"}, "give an event of kind 'hopf'"),
                     ({**hopf, "param_name": "b2"}, "on a branch in 'b2'"),
                     ({**hopf, "param": float("nan")}, "not finite")]:
        with pytest.raises(ValueError, match=msg):
            event_curve(BAUTIN, "hopf", ("b1", "b2"), at={"b2": -0.5}, range=(-1.0, 1.0),
                        located=bad)
    with pytest.raises(ValueError, match="inside the curve's range"):
        event_curve(BAUTIN, "hopf", ("b1", "b2"), start=-1.0, stop=1.0, at={"b2": 2.0},
                    range=(-1.0, 1.0))


_ = math


def _zero_hopf_model(x, p):
    r2 = x[0] ** 2 + x[1] ** 2
    return jnp.stack([p["b1"] * x[0] - x[1] - x[0] * r2, x[0] + p["b1"] * x[1] - x[1] * r2,
                      p["b2"] - x[2] ** 2])


# a Hopf pair b1 +- i (Hopf curve b1 = 0) beside a fold in z (fold curve b2 = 0, z = 0):
# the curves meet in the zero-Hopf point (b1, b2) = (0, 0), eigenvalues +-i and 0
ZERO_HOPF = jp.Model("zero_hopf_test", _zero_hopf_model, ("x", "y", "z"),
                     {"b1": jp.Param(0.0), "b2": jp.Param(1.0)}, guess=(0.0, 0.0, 1.0))


@pytest.mark.slow
def test_zero_hopf_on_the_hopf_curve():
    h = event_curve(ZERO_HOPF, "hopf", ("b1", "b2"), start=-1.0, stop=1.0, at={"b2": 1.0},
                    range=(-1.0, 2.0))
    assert np.max(np.abs(h.values["b1"])) < 1e-12
    assert np.allclose(h.values["z"] ** 2, h.values["b2"], atol=1e-12)
    zh = _one(h, "zero_hopf")
    assert abs(zh["b1"]) < 1e-8 and abs(zh["b2"]) < 1e-8 and abs(zh["state"]["z"]) < 1e-8


@pytest.mark.slow
def test_zero_hopf_on_the_fold_curve():
    f = event_curve(ZERO_HOPF, "fold", ("b2", "b1"), start=1.0, stop=-1.0, at={"b1": -0.5},
                    range=(-1.0, 1.0))
    assert np.max(np.abs(f.values["b2"])) < 1e-12 and np.max(np.abs(f.values["z"])) < 1e-8
    zf = _one(f, "zero_hopf")
    assert abs(zf["b1"]) < 1e-8 and abs(zf["b2"]) < 1e-8
