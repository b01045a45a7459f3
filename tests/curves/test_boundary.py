"""The engagement boundary of the paper's 3-D model as a curve, and event gradients.

Closed forms (docs/reference-values.md): eta_min = rho S CD (a w)^2 / (2 Tm); the boundary
eta_min = 1 is
a w = V_max = sqrt(2 Tm / (rho S CD)); d eta_min / d a = 2 eta_min / a, elasticities +1 for
S, CD, rho, -1 for Tm, 0 for m, +2 for a and omega.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit import curves, reachable
from jaxpursuit.cli import main
from jaxpursuit.reachable import limits

V_MAX = 124.02180604770
A = np.geomspace(20.0, 2500.0, 11)
W = np.geomspace(0.02, 2.5, 9)
# the sweep tests' configuration: the compiled chunk program is shared
KW = dict(log=("a", "omega"), record=[0.2, 0.5], chunk=32, progress=False)


def eta_closed(a, w):
    return 1.225 * 37.16 * 0.1423 * (a * w) ** 2 / (2 * 49817.6)


@pytest.fixture(scope="module")
def bnd():
    return reachable.boundary("paper3d", ("a", "omega"), range=(0.01, 3.0))


@pytest.mark.slow
def test_boundary_is_a_omega_equals_vmax(bnd):
    v = bnd.values
    assert bnd.limit == "thrust" and bnd.held == {"eta": 1.0}
    assert bnd.status == (1, 1)  # both halves reached the ends of the omega range
    assert v["omega"].min() == pytest.approx(0.01, rel=1e-12)
    assert v["omega"].max() == pytest.approx(3.0, rel=1e-12)
    assert np.max(np.abs(v["a"] * v["omega"] / V_MAX - 1)) < 1e-8
    assert np.max(np.abs(v["k"] - 1)) < 1e-10 and np.max(np.abs(v["r"])) < 1e-10
    # evenly resampled in log coordinates (steps bounded, enough points to plot)
    d = np.hypot(np.diff(np.log(v["a"])), np.diff(np.log(v["omega"])))
    assert bnd.n_points > 50 and d.max() < 0.1
    assert not bnd.events  # no codimension-two point on this boundary


@pytest.mark.slow
def test_boundary_agrees_with_the_sweep_heatmap(bnd, tmp_path):
    ds = jp.sweep("paper3d", "eta", 1e-5, 1.0, {"a": A, "omega": W}, **KW)
    feas = ds["feasible"].values
    # the traced curve, interpolated in log coordinates: a*(omega)
    order = np.argsort(bnd.values["omega"])
    a_star = np.exp(np.interp(np.log(W), np.log(bnd.values["omega"][order]),
                              np.log(bnd.values["a"][order])))
    for j in range(len(W)):
        inside = A < a_star[j] * (1 - 1e-9)
        outside = A > a_star[j] * (1 + 1e-9)
        assert np.all(feas[inside, j] == 1) and np.all(feas[outside, j] == 0)
    from jaxpursuit.plot.maps import reachable_heatmap

    out = tmp_path / "map.png"
    reachable_heatmap(ds, out, curves=[(bnd.values["a"], bnd.values["omega"], "traced")])
    assert out.stat().st_size > 10000


@pytest.mark.slow
def test_sensitivity_closed_forms():
    at = {"a": 150.0, "omega": 0.5}
    S = curves.sensitivity("paper3d", at, ["a", "omega", "Tm", "S", "CD", "m", "rho"])
    eta = eta_closed(150.0, 0.5)
    assert S["value"] == pytest.approx(eta, rel=1e-12)
    rows = {r["name"]: r for r in S["rows"]}
    want = {"a": 2, "omega": 2, "Tm": -1, "S": 1, "CD": 1, "m": 0, "rho": 1}
    for k, e in want.items():
        assert rows[k]["elasticity"] == pytest.approx(e, abs=1e-10), k
        # central differences agree (to their own truncation error)
        assert rows[k]["derivative"] == pytest.approx(rows[k]["finite_difference"], rel=1e-6,
                                                      abs=1e-12)
    assert rows["a"]["derivative"] == pytest.approx(2 * eta / 150.0, rel=1e-10)


@pytest.mark.slow
def test_gradients_vmap_over_a_grid():
    spec, _, _ = curves.locate_event("paper3d", None, "eta", 1e-3, 10.0,
                                     {"a": 150.0, "omega": 0.5})
    assert spec.kind == "touch" and spec.regular

    def eta_min(a, w):
        return curves.event_location("paper3d", spec, "eta", {"a": a, "omega": w},
                                     1e-3, 10.0)[0]

    a = jnp.array([40.0, 120.0, 300.0])
    w = jnp.array([0.9, 0.3, 0.25])
    val, (ga, gw) = jax.jit(jax.vmap(jax.value_and_grad(eta_min, argnums=(0, 1))))(a, w)
    ref = eta_closed(np.asarray(a), np.asarray(w))
    assert np.allclose(val, ref, rtol=1e-12)
    assert np.allclose(ga, 2 * ref / np.asarray(a), rtol=1e-10)
    assert np.allclose(gw, 2 * ref / np.asarray(w), rtol=1e-10)


def test_boundary_and_sensitivity_commands(tmp_path, capsys):
    out = tmp_path / "b.csv"
    assert main(["boundary", "--model", "paper3d", "--params", "a,omega",
                 "--range", "omega=0.01:3", "--out", str(out),
                 "--plot", str(tmp_path / "b.png"), "--json", str(tmp_path / "b.json")]) == 0
    import csv

    rows = list(csv.DictReader(out.open()))
    assert len(rows) > 50 and set(rows[0]) >= {"a", "omega", "r", "phi", "k", "eta"}
    aw = np.array([float(r["a"]) * float(r["omega"]) for r in rows])
    assert np.max(np.abs(aw / V_MAX - 1)) < 1e-8
    assert (tmp_path / "b.png").stat().st_size > 10000
    capsys.readouterr()
    assert main(["sensitivity", "--model", "paper3d", "--at", "a=150,omega=0.5",
                 "--wrt", "Tm,S,CD,m,rho,a,omega"]) == 0
    text = capsys.readouterr().out
    assert "eta_min = 0.365701232471" in text
    line = [ln for ln in text.splitlines() if ln.split()[:1] == ["Tm"]][0]
    assert float(line.split()[3]) == pytest.approx(-1.0, abs=1e-8)


def test_bad_input():
    with pytest.raises(ValueError, match="unknown parameter 'bogus'"):
        reachable.boundary("paper3d", ("a", "bogus"))
    with pytest.raises(ValueError, match="bounded parameter"):
        reachable.boundary("paper3d", ("eta", "omega"))
    assert main(["boundary", "--model", "paper3d", "--params", "a", "--out", "x.csv"]) == 2


@pytest.mark.slow
def test_real_aircraft_thrust_boundary_closed_form():
    """aero3d with the textbook (symmetric) polar: the sustained-turn thrust limit has the
    closed form of ``limits.thrust_boundary`` (two roots in omega^2, merging at a_min); the
    traced curve passes that turning point, and the stall limit starts to bind on it
    where ``limits.stall_boundary`` crosses it."""
    from jaxpursuit.models import aero

    at = {**aero.aircraft_values("textbook"), "a": 1000.0, "omega": 0.05}
    c = reachable.boundary("aero3d", ("a", "omega"), at=at, start=2.0, stop=0.0,
                        range=(0.005, 1.0))
    a, w = c.values["a"], c.values["omega"]
    lo, hi = limits.thrust_boundary(a, set_name="textbook")
    err = np.minimum(np.abs(w / lo - 1), np.abs(w / hi - 1))
    assert np.nanmax(err) < 1e-8 and np.isfinite(err).sum() >= len(a) - 2
    assert a.min() == pytest.approx(limits.a_min(set_name="textbook"), rel=1e-4)
    kinds = {e["kind"]: e for e in c.events}
    # the largest sustained turn rate: the curve's turning point in omega
    assert kinds["turning_point"]["omega"] == pytest.approx(limits.omega_max(set_name="textbook"),
                                                            rel=1e-8)
    st = kinds["stall"]
    assert st["omega"] == pytest.approx(float(limits.stall_boundary(st["a"], set_name="textbook")),
                                        rel=1e-8)


@pytest.mark.slow
def test_real_aircraft_whole_boundary_thrust_and_stall():
    """F18-SA: the reachable set is bounded by the thrust limit and the stall limit (closed
    form ``limits.stall_boundary``, independent of the polar); they meet at one corner."""
    from jaxpursuit.models import aero

    at = {**aero.aircraft_values("F18-SA"), "a": 1000.0, "omega": 0.05}
    segs = reachable.reachable_boundary("aero3d", ("a", "omega"), at=at, start=2.0, stop=0.0,
                                     range=(0.005, 1.0))
    by = {s.limit: s for s in segs}
    assert {"thrust", "stall"} <= set(by)
    st = by["stall"]
    on = st.extra_columns["on_boundary"] == 1
    assert on.sum() > 20
    a, w = st.values["a"], st.values["omega"]
    assert np.nanmax(np.abs(w / limits.stall_boundary(a, set_name="F18-SA") - 1)) < 1e-10
    assert np.all(st.values["eta"][on] <= 1 + 1e-9)
    corner = [e for e in by["thrust"].events if e["kind"] == "stall"][0]
    back = [e for e in st.events if e["kind"] == "eta=1.0"][0]
    assert corner["a"] == pytest.approx(back["a"], rel=1e-9)
    assert corner["omega"] == pytest.approx(back["omega"], rel=1e-9)
