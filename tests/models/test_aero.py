"""aero3d (pure pursuit with the drag polar) against the closed forms of
docs/reference-values.md."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
import jaxpursuit.models.aero as aero
from jaxpursuit.reachable import aircraft, limits

from .conftest import ETA_1000, GRID_A, GRID_W, SETS, closed_labels

M = aero.aero3d


def test_registered_with_sets_and_constraints():
    assert jp.get_model("aero3d") is M
    assert set(M.parameter_sets) == {"F18-SA", "textbook", "paper"}
    assert set(M.constraints) == {"stall", "structure"}
    text = M.describe()
    assert "set F18-SA" in text and "set paper" in text and "stall, structure" in text
    # the defaults are the F18-SA set on a circle with the paper's a*omega
    d = M.defaults()
    assert all(d[k] == v for k, v in aero.PARAMETER_SETS["F18-SA"].items())
    assert d["a"] * d["omega"] == 100.0
    c = M.derived_values(M.parameters())
    assert float(c["eta_min"]) == pytest.approx(0.68683838, rel=1e-8)
    c = M.derived_values(M.parameters(set_name="paper"))
    assert float(c["eta_min"]) == pytest.approx(9253769 / 14233600, rel=1e-13)
    with pytest.raises(jp.ModelError, match="unknown parameter set"):
        M.parameters(set_name="F-35")


def test_paper_set_field_is_paper3d():
    """Same field values, desingularized field and Jacobian as paper3d, to round-off."""
    rng = np.random.default_rng(3)
    for _ in range(8):
        x = jnp.asarray(rng.uniform([-1.5, -3.0, -1.5], [1.5, 3.0, 1.5]))
        eta = float(rng.uniform(0.0, 2.0))
        a, w = float(rng.uniform(20, 3000)), float(rng.uniform(0.01, 3))
        p = M.parameters({"eta": eta, "a": a, "omega": w}, set_name="paper")
        q = jp.paper3d.parameters(eta=eta, a=a, omega=w)
        for fa, fb in ((M.f, jp.paper3d.f), (M.f_regular, jp.paper3d.f_regular),
                       (jax.jacfwd(M.f), jax.jacfwd(jp.paper3d.f))):
            np.testing.assert_allclose(np.asarray(fa(x, p)), np.asarray(fb(x, q)),
                                       rtol=1e-13, atol=1e-15)
    c = M.derived_values(M.parameters({"a": 100.0, "omega": 1.0}, set_name="paper"))
    assert float(c["C1"]) == pytest.approx(249088 / 7559175, rel=1e-14)
    assert float(c["C2"]) == pytest.approx(64776383 / 3023670000, rel=1e-14)


@pytest.mark.slow
def test_paper_set_branch_is_paper3d(paper_set_branch, branch3d):
    """The same branch point for point (paper3d from tests/conftest.py: eta 0.3 -> 1)."""
    b, r = paper_set_branch, branch3d
    n = int(r.count)
    assert int(b.count) == n and int(b.status) == int(r.status)
    np.testing.assert_allclose(np.asarray(b.param)[:n], np.asarray(r.param)[:n], rtol=1e-13)
    np.testing.assert_allclose(np.asarray(b.x)[:n], np.asarray(r.x)[:n], rtol=0, atol=1e-13)
    lb, lr = np.asarray(b.eigvals)[:n], np.asarray(r.eigvals)[:n]
    fin = np.isfinite(lr)
    assert np.array_equal(fin, np.isfinite(lb))
    np.testing.assert_allclose(lb[fin], lr[fin], rtol=1e-10, atol=1e-12)
    assert np.array_equal(np.asarray(b.type)[:n], np.asarray(r.type)[:n])
    eb = [e["param"] for e in b.events_of("boundary")]
    assert eb == pytest.approx([9253769 / 14233600], rel=1e-13)


@pytest.mark.slow
def test_eta_min_at_the_oracle_points(oracle_points):
    for s in SETS:
        e = oracle_points[s]
        ref = limits.steady_engagement(np.array([1000.0, 100.0]), np.array([0.1, 1.0]),
                                     set_name=s)["eta_min"]
        np.testing.assert_allclose(e["eta_min"], ref, rtol=1e-11)
        assert e["eta_min"][0] == pytest.approx(ETA_1000[s], rel=1e-8)
        # engagement is the point k = 1, r = 0, phi = pi/2 on the target's circle
        np.testing.assert_allclose(e["x"][:, 2], 1.0, atol=1e-12)
        np.testing.assert_allclose(e["x"][:, 0], 0.0, atol=1e-12)
        np.testing.assert_allclose(e["x"][:, 1], math.pi / 2, atol=1e-9)
    # (100 m, 1 rad/s): a 10.2 g turn at C_L 6.67: unreachable with a real polar
    for s in ("textbook", "F18-SA"):
        e = oracle_points[s]
        c = M.derived_values(M.parameters({"a": 100.0, "omega": 1.0}, set_name=s))
        assert float(c["n_req"]) == pytest.approx(10.243, abs=5e-4)
        assert float(c["CL_req"]) == pytest.approx(6.674, abs=5e-4)
        assert e["eta_min"][1] > 20 and e["margin_stall"][1] < 0 < e["margin_stall"][0]
        assert e["margin_structure"][1] == pytest.approx(7.5 - float(c["n_req"]), rel=1e-12)
    assert oracle_points["paper"]["eta_min"][1] == pytest.approx(0.6501355243929856, rel=1e-12)


@pytest.mark.slow
def test_constraint_crossings_on_the_branch(oracle_points):
    """Stall and structure are level events of the branch, at the closed-form speeds."""
    b = oracle_points["F18-SA"]["branches"][0]  # (1000 m, 0.1): k from 0 towards 1
    p = aero.aircraft_values("F18-SA", a=1000.0, omega=0.1)
    G = 1000 * 0.01 / 9.81
    P = p["rho"] * 100.0**2 * p["S"] / (2 * p["m"] * p["g"])
    # C_L(k) = sqrt(1 + G^2 k^2) / (k^2 P) = C_Lmax: a quadratic in k^2
    c = p["CLmax"] * P
    k2 = (G**2 + math.sqrt(G**4 + 4 * c**2)) / (2 * c**2)
    stall = [e for e in b.events_of("level") if e["expr"] == "stall"]
    assert len(stall) == 1 and stall[0]["state"]["k"] == pytest.approx(math.sqrt(k2), rel=1e-10)
    b = oracle_points["textbook"]["branches"][1]  # (100 m, 1): passes n = 7.5 before k = 1
    st = [e for e in b.events_of("level") if e["expr"] == "structure"]
    assert len(st) == 1
    assert st[0]["state"]["k"] == pytest.approx(math.sqrt(7.5**2 - 1) / (100 / 9.81), rel=1e-10)


def test_closed_forms_are_consistent():
    """The boundary formulas against the steady engagement they come from."""
    p = aero.aircraft_values("textbook")
    a = np.array([600.0, 1000.0, 3000.0])
    lo, hi = limits.thrust_boundary(a)
    for w in (lo, hi):
        np.testing.assert_allclose(limits.steady_engagement(a, w, set_name="textbook")["eta_min"],
                                   1.0, rtol=1e-12)
    # a_min is the double root, omega_max the top of the thrust boundary
    am = limits.a_min()
    lo2, hi2 = limits.thrust_boundary(np.array([am * (1 + 1e-9), am * (1 - 1e-6)]))
    assert abs(hi2[0] / lo2[0] - 1) < 1e-3 and np.isnan(hi2[1])
    aa = np.geomspace(am * (1 + 1e-12), 20 * am, 200001)
    assert np.nanmax(limits.thrust_boundary(aa)[1]) == pytest.approx(limits.omega_max(), rel=1e-9)
    assert am == pytest.approx(586.3168976684544, rel=1e-12)
    # stall: C_L = C_Lmax on the curve, which exists for a > 2 (W/S)/(rho g C_Lmax)
    ws = limits.stall_boundary(a, set_name="textbook")
    np.testing.assert_allclose(limits.steady_engagement(a, ws, set_name="textbook")["CL_req"],
                               p["CLmax"], rtol=1e-12)
    a0 = limits.stall_a_min(set_name="textbook")
    assert np.isnan(limits.stall_boundary(0.999 * a0, set_name="textbook"))
    assert np.isfinite(limits.stall_boundary(1.001 * a0, set_name="textbook"))
    # structure: n = n_max on the curve, far above the thrust limit at Table 1's thrust
    wn = limits.structure_boundary(a)
    np.testing.assert_allclose(limits.steady_engagement(a, wn)["n_req"], 7.5, rtol=1e-12)
    assert np.all(wn > hi)
    # the symmetric-polar closed forms refuse a cambered polar or a thrust lapse
    with pytest.raises(ValueError, match="symmetric"):
        limits.thrust_boundary(a, set_name="F18-SA")


@pytest.mark.slow
def test_seeded_reachable_sets_equal_branches(aero_sweeps):
    """The seeded method on the real aircraft (three limits, their corners, the lanes
    without a steady state at the start): on the grid that has the fixture's grid at every
    second point (its 128 lanes: the coarse grid, in the fixture's compiled program) the
    same eta_min, feasibility, binding limit, margins and focus/node throttle as a branch
    per point, to 1e-10."""
    a = 1000.0 * 10 ** (np.arange(-6, 9) * 0.1)
    w = 0.1 * 10 ** (np.arange(-20, 11) * 0.035)
    assert np.allclose(a[::2], GRID_A) and np.allclose(w[::2], GRID_W)
    ref = aircraft.reachable_sets(a, w, sets=SETS, chunk=128)
    got = aircraft.reachable_sets(a, w, sets=SETS, chunk=128,
                                  method=jp.sweeps.Seeded(stride=2))
    for s in SETS:
        r, g = ref[s], got[s]
        how = g["method"].values
        assert np.sum(how == 1) >= 30, s  # located points on every set
        for name in ("feasible", "binding", "status"):
            assert np.array_equal(r[name].values, g[name].values), (s, name)
        for name in ("eta_min", "eta_focus_node", "margin_stall", "margin_structure"):
            x, y = r[name].values, g[name].values
            assert np.array_equal(np.isnan(x), np.isnan(y)), (s, name)
            fin = np.isfinite(x)
            assert np.max(np.abs(x[fin] - y[fin]) / np.maximum(1.0, np.abs(x[fin]))) < 1e-10
        # the coarse points are the fixture's own branches
        assert np.array_equal(g["eta_min"].values[::2, ::2],
                              aero_sweeps[s]["eta_min"].values, equal_nan=True)


@pytest.mark.slow
def test_sweep_eta_min_and_binding_labels(aero_sweeps):
    """eta_min to 1e-8 of the closed form at every engaging point, and the binding limit
    equal to the closed-form one at every grid point (boundaries to grid resolution)."""
    A, W = np.meshgrid(GRID_A, GRID_W, indexing="ij")
    for s in SETS:
        ds = aero_sweeps[s]
        em = ds["eta_min"].values
        ref = limits.steady_engagement(A, W, set_name=s)["eta_min"]
        has = np.isfinite(em)
        assert has.sum() >= 20
        assert np.max(np.abs(em[has] / ref[has] - 1)) < 1e-8
        # no engagement found only where eta_min is above the start throttle (2)
        assert np.all(ref[~has] > 2.0)
        assert np.all(ds["feasible"].values >= 0) and np.all(ds["binding"].values >= 0)
        assert np.array_equal(ds["binding"].values, closed_labels(s, A, W)), s
        assert em[GRID_A == 1000.0][0][GRID_W == 0.1][0] == pytest.approx(ETA_1000[s], rel=1e-8)
    b = aero_sweeps["textbook"]["binding"].values
    assert (b == 2).sum() >= 2 and not (b == 3).any()  # stall binds, structure never
    # a_min and omega_max (symmetric polar) to grid resolution
    thrust_ok = aero_sweeps["textbook"]["eta_min"].values <= 1.0
    cols = np.nonzero(thrust_ok.any(axis=1))[0]
    assert GRID_A[cols[0] - 1] < limits.a_min() <= GRID_A[cols[0]]
    rows = np.nonzero(thrust_ok.any(axis=0))[0]
    assert GRID_W[rows[-1]] <= limits.omega_max() < GRID_W[rows[-1] + 1]


@pytest.mark.slow
def test_refined_boundaries_along_grid_lines(aero_sweeps):
    """Bisection between neighbouring sweep points of one grid line: the thrust limit
    (both roots of the quadratic) and the stall curve to 1e-8."""
    b = aero_sweeps["textbook"]["binding"].values
    thrust = aero_sweeps["textbook"]["eta_min"].values <= 1.0
    lines, lo, hi, kind = [], [], [], []
    for i in range(len(GRID_A)):
        flips = np.nonzero(np.diff(thrust[i].astype(int)) != 0)[0]
        for j in flips:
            lines.append(i)
            lo.append(GRID_W[j])
            hi.append(GRID_W[j + 1])
            kind.append("thrust")
        stall = np.nonzero((b[i, :-1] == 2) & (b[i, 1:] == 0))[0]
        for j in stall:
            lines.append(i)
            lo.append(GRID_W[j])
            hi.append(GRID_W[j + 1])
            kind.append("stall")
    lines, lo, hi, kind = map(np.asarray, (lines, lo, hi, kind))
    assert (kind == "thrust").sum() >= 6 and (kind == "stall").sum() >= 1
    a = GRID_A[lines]
    t = kind == "thrust"
    w_t = aircraft.refine_boundary(a[t], lo[t], hi[t], "textbook", "thrust")
    r_lo, r_hi = limits.thrust_boundary(a[t])
    ref = np.where(np.abs(w_t - r_lo) < np.abs(w_t - r_hi), r_lo, r_hi)
    np.testing.assert_allclose(w_t, ref, rtol=1e-8)
    w_s = aircraft.refine_boundary(a[~t], lo[~t], hi[~t], "textbook", "stall")
    np.testing.assert_allclose(w_s, limits.stall_boundary(a[~t], set_name="textbook"), rtol=1e-8)


def test_drag_opposes_motion_and_fig7_stability():
    """k|k| drag (odd = 1) against the paper's k^2 (odd = 0) on the k < 0 equilibria of the
    paper's aircraft: the speed eigenvalue is -2 C2 |k| (never unstable) and the k < 0
    branches keep the stability of the 2-D model; with k^2 they are the time reversal of
    the k > 0 ones (docs/reference-values.md: A three unstable directions, B one)."""
    from jaxpursuit.stability import classify

    c = M.derived_values(M.parameters({"a": 100.0, "omega": 1.0}, set_name="paper"))
    C1, C2 = float(c["C1"]), float(c["C2"])
    k = -0.5
    counts = {}
    for odd in (0.0, 1.0):
        p = M.parameters({"odd": odd, "a": 100.0, "omega": 1.0}, set_name="paper")
        # equilibria need eta C1 = C2 k^2 (odd 0) or C2 k |k| (odd 1: reverse thrust)
        p["eta"] = jnp.asarray((C2 * k * abs(k) if odd else C2 * k * k) / C1)
        for name, s in (("A", math.asin(k)), ("B", math.pi - math.asin(k))):
            x = jnp.array([math.cos(s), s, k])
            assert np.max(np.abs(np.asarray(M.f(x, p)))) < 1e-12
            lam = np.linalg.eigvals(np.asarray(jax.jacfwd(M.f)(x, p)))
            want = -2 * C2 * (abs(k) if odd else k)  # block triangular: the speed eigenvalue
            assert np.min(np.abs(lam - want)) < 1e-12
            counts[(odd, name)] = int(classify(jnp.asarray(lam, jnp.complex128))[0])
    assert counts == {(0.0, "A"): 3, (0.0, "B"): 1, (1.0, "A"): 2, (1.0, "B"): 0}


def test_smooth_sign_is_harmless():
    """k^3/sqrt(k^2 + eps^2): bias at most eps^2/2 of k|k| and a second derivative bounded
    by 2.33 for every eps (k|k| jumps from -2 to 2; Newton sees it as smooth as k^2)."""
    for eps in (1e-6, 1e-3):
        p = M.parameters({"eps_k": eps, "K": 0.0})
        P = float(aero.groups(p)["P"])

        def d(k, p=p, P=P):
            return aero.drag_over_weight(k, 1.0, p) / (P * p["CD0"])

        ks = jnp.concatenate([-jnp.geomspace(10.0, 1e-9, 300), jnp.geomspace(1e-9, 10.0, 300)])
        bias = np.asarray(jax.vmap(d)(ks)) - np.asarray(ks * jnp.abs(ks))
        k2 = np.asarray(ks) ** 2
        assert np.all(np.abs(bias) <= 0.5 * eps**2 + 4e-16 * k2)  # plus round-off
        d2 = np.asarray(jax.vmap(jax.grad(jax.grad(d)))(ks))
        assert np.max(np.abs(d2)) < 2.33  # max of (2u^5 + 5u^3 + 6u)/(u^2 + 1)^(5/2): 2.3274


def test_desingularized_field_and_thrust_lapse():
    """f_regular vanishes where f does (r != 0) and at the engagement point, where the
    pursuer flies the target's circle (n = n_req); a thrust lapse divides eta_min by
    tau(a omega) in both the model and the closed form."""
    lapse = {"TL1": -0.3, "TL2": 0.2}
    for over in ({}, lapse):
        p = M.parameters({"a": 800.0, "omega": 0.12, **over})
        c = M.derived_values(p)
        ref = limits.steady_engagement(800.0, 0.12, aero.aircraft_values("F18-SA", **over))
        assert float(c["eta_min"]) == pytest.approx(float(ref["eta_min"]), rel=1e-11)
        p["eta"] = c["eta_min"]
        x_eng = jnp.array([0.0, math.pi / 2, 1.0])
        assert np.max(np.abs(np.asarray(M.f_regular(x_eng, p)))) < 1e-15
        p["eta"] = jnp.asarray(1.1 * float(c["eta_min"]))
        x = M.equilibrium(p)
        assert 0 < float(x[0]) < 1
        assert np.max(np.abs(np.asarray(M.f(x, p)))) < 1e-12
        assert np.max(np.abs(np.asarray(M.f_regular(x, p)))) < 1e-12
    M_ = 800 * 0.12 / 340.29
    tau = 1 - 0.3 * M_ + 0.2 * M_**2
    base = limits.steady_engagement(800.0, 0.12)["eta_min"]
    lap = limits.steady_engagement(800.0, 0.12, aero.aircraft_values("F18-SA", **lapse))
    assert float(lap["eta_min"]) == pytest.approx(float(base) / tau, rel=1e-13)


def test_neutral_saddle_beside_a_fold_is_no_hopf_point():
    """F18-SA at (20 km, 0.00405 rad/s), just above its minimum-drag speed: the branch from
    full thrust passes a fold at eta = 0.473210 and, in the same step, a neutral saddle
    (real eigenvalues +-0.2258, where the Hopf test prod(l_i + l_j) vanishes too). There is
    no pair +-i w on this branch, so no Hopf point; the stability change lies at the fold
    and its refinement, which closed on the saddle, is flagged as not converged."""
    p = {**aero.aircraft_values("F18-SA"), "a": 20000.0, "omega": 0.004050942113609622}
    p.pop("eta")
    b = jp.continuation(M, 1.0, 1e-4, param="eta", params=p, settings=jp.Settings(max_steps=2048))
    assert b.message.startswith("boundary")
    kinds = [e["kind"] for e in b.event_list()]
    assert "hopf" not in kinds and "fold" in kinds
    (fold,) = b.events_of("fold")
    assert fold["param"] == pytest.approx(0.47321, abs=1e-6)
    for e in b.events_of("stability_change"):
        lam = np.array([complex(*z) for z in e["eigenvalues"]])
        on_axis = np.min(np.abs(lam.real)) < 1e-6 * (1 + np.max(np.abs(lam)))
        assert e["converged"] == on_axis
    # the complex pair of the branch (a stable focus until the type change) keeps its real
    # part negative: no pair crosses the axis
    c = int(b.count)
    lam = np.asarray(b.eigvals)[: c - 1]
    cplx = np.abs(lam.imag) > 1e-10
    assert cplx.any() and lam.real[cplx].max() < -0.1
