"""2-D kinematic model against the closed forms of docs/reference-values.md."""

import math

import numpy as np
import pytest

from ..conftest import SQ5, valid


def closed_eigs(k, r):
    tau = -k / r
    disc = complex(tau * tau - 4.0)
    s = np.sqrt(disc)
    return np.array([(tau + s) / 2, (tau - s) / 2])


def test_equilibria_on_closed_form(branch2d):
    P, X, L, NU, TY = valid(branch2d)
    assert branch2d.message.startswith("reached_end")
    assert P[0] == pytest.approx(0.05, abs=1e-14) and P[-1] == pytest.approx(0.99, abs=1e-12)
    assert np.max(np.abs(np.sin(X[:, 1]) - P)) < 1e-10
    assert np.max(np.abs(X[:, 0] - np.cos(X[:, 1]))) < 1e-10
    assert np.all(X[:, 0] > 0)
    assert len(P) > 10


def test_eigenvalues_closed_form(branch2d):
    P, X, L, NU, TY = valid(branch2d)
    for k, r, lam in zip(P, X[:, 0], L):
        ref = closed_eigs(k, r)
        got = sorted(lam, key=lambda z: (-z.real, -z.imag))
        ref = sorted(ref, key=lambda z: (-z.real, -z.imag))
        assert np.max(np.abs(np.array(got) - np.array(ref))) < 1e-9 * (1 + abs(ref[1]))
        # det J = 1 exactly, tr J = -k / r
        assert (lam[0] * lam[1]).real == pytest.approx(1.0, abs=1e-9)


def test_types_and_stability(branch2d):
    from jaxpursuit import TYPES

    P, X, L, NU, TY = valid(branch2d)
    assert np.all(NU == 0)
    for k, ty in zip(P, TY):
        if k < 2 / SQ5 - 1e-6:
            assert TYPES[ty] == "stable focus"
        elif k > 2 / SQ5 + 1e-6:
            assert TYPES[ty] == "stable node"


def test_type_change_event(branch2d):
    ev = branch2d.events_of("type_change")
    assert len(ev) == 1
    e = ev[0]
    assert e["converged"]
    assert e["param"] == pytest.approx(2 / SQ5, abs=1e-8)
    assert e["state"]["r"] == pytest.approx(1 / SQ5, abs=1e-8)
    # the double eigenvalue -1
    for re, _im in e["eigenvalues"]:
        assert re == pytest.approx(-1.0, abs=1e-6)
    assert e["bracket"][0] < e["param"] < e["bracket"][1]


def test_circle_through_singular(circle2d):
    """Fig. 6: the closed curve (r, phi, k) = (cos s, s, sin s), all four quadrants."""
    from jaxpursuit import TYPES

    P, X, L, NU, TY = valid(circle2d)
    assert circle2d.message.startswith("closed_loop")
    r, phi = X[:, 0], X[:, 1]
    assert np.max(np.abs(r**2 + P**2 - 1)) < 1e-10
    assert np.max(np.abs(np.sin(phi) - P)) < 1e-10
    assert np.max(np.abs(np.cos(phi) - r)) < 1e-10
    # every quadrant visited
    for sr in (1, -1):
        for sk in (1, -1):
            assert np.sum((np.sign(r) == sr) & (np.sign(P) == sk) & (np.abs(P) > 0.1)) > 5
    # stability pattern of docs/reference-values.md (original field's Jacobian)
    defined = (NU >= 0) & (np.abs(r) > 1e-3) & (np.abs(P) > 1e-6)
    for i in np.nonzero(defined)[0]:
        k, rr = P[i], r[i]
        stable_expected = (rr > 0) == (k > 0)
        assert (NU[i] == 0) == stable_expected, (k, rr, NU[i])
        node = abs(k) > 2 / SQ5 + 1e-6
        focus = abs(k) < 2 / SQ5 - 1e-6
        name = TYPES[TY[i]]
        if node:
            assert name == ("stable node" if stable_expected else "unstable node")
        if focus:
            assert name == ("stable focus" if stable_expected else "unstable focus")
    # exactly on r = 0 the original Jacobian is undefined, and the output says so
    on_line = np.abs(r) < 1e-12
    assert on_line.any()
    assert np.all(NU[on_line] == -1) and all(TYPES[t] == "undefined" for t in TY[on_line])
    assert np.all(np.isnan(L[on_line].real))


def test_circle_events(circle2d):
    ev = circle2d.event_list()
    kinds = [e["kind"] for e in ev]
    folds = sorted(e["param"] for e in ev if e["kind"] == "fold")
    assert len(folds) == 1 or len(folds) == 2
    # the folds are the engagement points (0, +-pi/2, +-1) of the desingularized field
    for e in ev:
        if e["kind"] in ("fold", "boundary"):
            assert abs(e["param"]) == pytest.approx(1.0, abs=1e-9)
            assert e["state"]["r"] == pytest.approx(0.0, abs=1e-9)
            assert math.sin(e["state"]["phi"]) == pytest.approx(e["param"], abs=1e-9)
    assert any(e["kind"] == "fold" and e["param"] > 0 for e in ev)
    # four focus/node changes at |k| = 2/sqrt(5)
    tc = [e for e in ev if e["kind"] == "type_change"]
    assert len(tc) == 4
    for e in tc:
        assert abs(e["param"]) == pytest.approx(2 / SQ5, abs=1e-8)
        assert abs(e["state"]["r"]) == pytest.approx(1 / SQ5, abs=1e-8)
    # k = 0: the degenerate centre (+-i), where stability changes on both halves
    hopf = [e for e in ev if e["kind"] == "hopf"]
    assert len(hopf) == 2
    for e in hopf:
        assert e["param"] == pytest.approx(0.0, abs=1e-9)
        assert abs(e["state"]["r"]) == pytest.approx(1.0, abs=1e-9)
        ims = sorted(abs(im) for _, im in e["eigenvalues"])
        assert ims == pytest.approx([1.0, 1.0], abs=1e-8)
    # no branch point anywhere: the determinant of the desingularized system has no pole
    assert "branch_point" not in kinds
    # stability changes only at k = 0, never reported through the pole at r = 0
    for e in ev:
        if e["kind"] == "stability_change":
            assert e["param"] == pytest.approx(0.0, abs=1e-9)
    lv = [e for e in ev if e["kind"] == "level"]
    assert lv and all(e["expr"] == "k=1" and e["param"] == pytest.approx(1.0, abs=1e-9)
                      for e in lv)


def test_original_field_stops_at_boundary():
    """Without --through-singular the A branch ends cleanly at r -> 0 (k = 1)."""
    import jaxpursuit as jp

    b = jp.continuation("paper2d", 0.5, 2.0, param="k")
    assert b.message.startswith("boundary")
    P, X, *_ = valid(b)
    assert P[-1] == pytest.approx(1.0, abs=1e-12)
    assert X[-1, 0] == pytest.approx(0.0, abs=1e-12)
    assert X[-1, 1] == pytest.approx(math.pi / 2, abs=1e-8)
    assert [e["kind"] for e in b.event_list()].count("boundary") == 1
