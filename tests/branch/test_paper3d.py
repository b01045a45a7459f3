"""3-D model (Eq. 13, Table 1) against the closed forms, Table 2 and AUTO-07p."""

import csv
import math
import pathlib

import numpy as np
import pytest

from ..conftest import C1, C2, ETA_E, TABLE2_ETA, valid

# docs/reference-values.md, Table 2 exact: eta -> (k, lambda_speed, (r, phi) block eigenvalues)
TABLE2 = {
    0.487: (0.865490951933, -0.0370829974, (-0.8638935138 + 0.5036744949j,
                                           -0.8638935138 - 0.5036744949j)),
    0.500: (0.876966600713, -0.0375746853, (-0.9124588208 + 0.4091685476j,
                                           -0.9124588208 - 0.4091685476j)),
    0.518: (0.892612432046, -0.0382450497, (-0.9899769615 + 0.1412289479j,
                                           -0.9899769615 - 0.1412289479j)),
    0.524: (0.897767118393, -0.0384659085, (-0.8227193958, -1.2154812505)),
    0.554: (0.923108890648, -0.0395517071, (-0.5364478168, -1.8641142134)),
    0.649: (0.999126320121, -0.0428087650, (-0.0419022894, -23.865044470)),
}


def closed_eigs3(k):
    r = math.sqrt(1 - k * k)
    tau = -k / r
    s = np.sqrt(complex(tau * tau - 4))
    return np.array([-2 * C2 * k, (tau + s) / 2, (tau - s) / 2])


def _match(got, ref):
    got = sorted(got, key=lambda z: (z.real, z.imag))
    ref = sorted(ref, key=lambda z: (z.real, z.imag))
    return np.max(np.abs(np.array(got) - np.array(ref)) / (1 + np.abs(np.array(ref))))


def test_branch_closed_form(branch3d):
    P, X, L, NU, TY = valid(branch3d)
    assert branch3d.message.startswith("boundary")
    inside = X[:, 0] > 1e-6
    k = np.sqrt(P * C1 / C2)
    assert np.max(np.abs(X[:, 2] - k)) < 1e-10
    assert np.max(np.abs(X[:, 0] - np.sqrt(np.maximum(1 - k**2, 0)))) < 1e-9
    assert np.max(np.abs(np.sin(X[:, 1]) - X[:, 2])) < 1e-10
    for i in np.nonzero(inside)[0]:
        assert _match(L[i], closed_eigs3(X[i, 2])) < 1e-8
    assert np.all(NU[inside] == 0)  # the whole k > 0 A branch is stable


def test_refined_events(branch3d):
    ev = branch3d.event_list()
    tc = branch3d.events_of("type_change")
    assert len(tc) == 1 and tc[0]["converged"]
    assert tc[0]["param"] == pytest.approx(0.8 * ETA_E, abs=1e-8)
    assert tc[0]["state"]["k"] == pytest.approx(2 / math.sqrt(5), abs=1e-8)
    k1 = [e for e in ev if e["kind"] == "level" and e["expr"] == "k=1"]
    assert len(k1) == 1
    assert k1[0]["param"] == pytest.approx(ETA_E, abs=1e-8)
    bnd = branch3d.events_of("boundary")
    assert len(bnd) == 1
    assert bnd[0]["param"] == pytest.approx(ETA_E, abs=1e-12)
    assert bnd[0]["state"]["r"] == pytest.approx(0.0, abs=1e-12)
    assert bnd[0]["state"]["phi"] == pytest.approx(math.pi / 2, abs=1e-10)
    assert bnd[0]["state"]["k"] == pytest.approx(1.0, abs=1e-12)
    # end point of the branch is the refined engagement point
    P, X, *_ = valid(branch3d)
    assert P[-1] == pytest.approx(ETA_E, abs=1e-12) and X[-1, 0] == pytest.approx(0, abs=1e-12)
    assert not branch3d.events_of("fold") and not branch3d.events_of("branch_point")


def test_table2_exact(branch3d):
    """The paper's Table 2 throttles as level events: our eigenvalues match the exact
    values of docs/reference-values.md (the paper's own rows are rounded; its eta = 0.649 row is
    off)."""
    ev = {round(e["param"], 6): e for e in branch3d.events_of("level")
          if e["expr"].startswith("eta=")}
    assert sorted(ev) == sorted(TABLE2_ETA)
    for eta, (k, lam_s, block) in TABLE2.items():
        e = ev[eta]
        assert e["converged"]
        assert e["state"]["k"] == pytest.approx(k, abs=1e-11)
        lam = np.array([complex(re, im) for re, im in e["eigenvalues"]])
        assert _match(lam, [lam_s, *block]) < 2e-10
        # the two (r, phi) eigenvalues multiply to det = 1
        blk = [z for z in lam if abs(z - lam_s) > 1e-6]
        assert abs(np.prod(blk) - 1) < 1e-9
    # the paper's 0.649 row: its (r, phi) eigenvalues -0.0291 and -30.435 (speed -0.0428)
    # multiply to 0.886, not 1: inconsistent with det J = 1
    assert abs(0.02910 * 30.435 - 1) > 0.1


def test_against_auto07p(branch3d):
    """AUTO-07p's branch (second method): states at AUTO's throttles, and its LP."""
    # AUTO-07p's output, described in tests/data/auto07p_README.md (EPSL = EPSU = 1e-10)
    path = pathlib.Path(__file__).resolve().parents[1] / "data/auto07p_paper3d_eta.csv"
    rows = list(csv.DictReader(open(path)))
    P, X, *_ = valid(branch3d)
    # the closed form is exact; compare AUTO with it at AUTO's own eta (11 digits printed)
    for row in rows:
        eta = float(row["eta"])
        k = math.sqrt(eta * C1 / C2)
        if k >= 1:
            continue
        assert float(row["k"]) == pytest.approx(k, abs=2e-9)
        r = float(row["r"])
        assert r**2 + float(row["k"]) ** 2 == pytest.approx(1.0, abs=1e-9)
        if r > 1e-3:  # r = sqrt(1 - k^2) is ill-conditioned near engagement
            assert r == pytest.approx(math.sqrt(1 - k * k), rel=1e-6)
    # our branch interpolated at AUTO's points (ours are exact to 1e-10)
    sel = [r for r in rows if 0.3 <= float(r["eta"]) < 0.64]
    for row in sel:
        eta = float(row["eta"])
        assert np.interp(eta, P, X[:, 2]) == pytest.approx(float(row["k"]), abs=5e-4)
    lp = [r for r in rows if r["special"] == "LP"]
    assert lp and float(lp[0]["eta"]) == pytest.approx(valid(branch3d)[0][-1], abs=1e-10)


@pytest.mark.slow
def test_vmap_equals_single():
    import jax
    import jax.numpy as jnp

    import jaxpursuit as jp

    # the detector whose events are checked (the end point is refined without one): three
    # programs of one detector compile in about half the time of three with all of them
    prob = jp.ContinuationProblem("paper3d", "eta", detect=("type",))
    a = jnp.array([100.0, 100.0, 200.0, 400.0])
    w = jnp.array([0.5, 1.0, 0.3, 0.2])
    settings = jp.Settings(max_steps=128)

    def one(a, w):
        return jp.continuation(prob, 0.05, 1.0, params={"a": a, "omega": w}, settings=settings)

    B = jax.vmap(one)(a, w)
    # the batched entry point (traced once) computes the same batch, bit for bit
    Bb = jp.continuation_batch(prob, 0.05, 1.0, params={"a": a, "omega": w},
                               settings=settings)
    for x, y in zip(jax.tree.leaves(B), jax.tree.leaves(Bb)):
        assert np.array_equal(np.asarray(x), np.asarray(y), equal_nan=True)
    for i in range(4):
        b = one(a[i], w[i])
        bi = jax.tree.map(lambda z: z[i], B)
        assert int(b.count) == int(bi.count) and int(b.status) == int(bi.status)
        c = int(b.count)
        assert np.max(np.abs(np.asarray(b.x)[:c] - np.asarray(bi.x)[:c])) < 1e-12
        assert np.max(np.abs(np.asarray(b.param)[:c] - np.asarray(bi.param)[:c])) < 1e-12
        # near r = 0 the eigenvalues grow like 1/r and amplify the last-bit differences of
        # the states (a batch of 1 and of 4 vectorise differently) to 2e-12 at r = 0.02
        r = np.asarray(b.x)[:c, 0]
        la, lb = np.asarray(b.eigvals)[:c], np.asarray(bi.eigvals)[:c]
        rel = np.abs(la - lb) / (1 + np.abs(la))
        assert np.max(rel[r > 0.05]) < 1e-12 and np.max(rel[r > 1e-2]) < 1e-10
        ea, eb = b.event_list(), bi.event_list()
        assert [e["kind"] for e in ea] == [e["kind"] for e in eb]
        for x, y in zip(ea, eb):
            assert x["param"] == pytest.approx(y["param"], abs=1e-12)
        # and each lane is right: engagement at eta_e = C2/C1 of its own (a, omega)
        cst = jp.constants(jp.paper3d.parameters(a=a[i], omega=w[i]))
        bnd = b.events_of("boundary")[0]["param"]
        assert bnd == pytest.approx(float(cst["eta_engage"]), rel=1e-12)
        tc = b.events_of("type_change")[0]["param"]
        assert tc == pytest.approx(float(cst["eta_focus_node"]), rel=1e-9)
