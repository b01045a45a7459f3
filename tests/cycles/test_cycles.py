"""Periodic orbits by shooting, against known answers: the Hopf normal form (radius,
period, multipliers in closed form), Van der Pol's period, the subcritical normal form and
a fold of cycles."""

import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit import cycles

W = 2.0


def _normal_form(sign=-1.0, quintic=0.0):
    """``z' = (mu + i w) z + sign |z|^2 z + quintic |z|^4 z`` in real coordinates."""
    def f(x, p):
        r2 = x[0] ** 2 + x[1] ** 2
        c = p["mu"] + sign * r2 + quintic * r2 * r2
        return jnp.array([c * x[0] - p["w"] * x[1], p["w"] * x[0] + c * x[1]])
    return jp.Model("hopf_nf", f, ("x", "y"), {"mu": jp.Param(0.0), "w": jp.Param(W)},
                    guess=(0.0, 0.0))


def _check_normal_form(cb, sign):
    mu = cb.param
    assert len(mu) >= 5
    r = np.hypot(cb.x0[:, 0], cb.x0[:, 1])
    np.testing.assert_allclose(r, np.sqrt(-sign * mu), atol=1e-8)
    np.testing.assert_allclose(cb.period, 2 * np.pi / W, atol=1e-8)
    np.testing.assert_allclose(cb.state_max[:, 0], np.sqrt(-sign * mu), atol=1e-8)
    np.testing.assert_allclose(cb.state_min[:, 1], -np.sqrt(-sign * mu), atol=1e-8)
    # multipliers: the trivial 1 and exp(-2 r'(r) T) = exp(-4 pi mu / w) for the cubic case
    nontrivial = np.where(np.abs(cb.multipliers[:, 0] - 1) < np.abs(cb.multipliers[:, 1] - 1),
                          cb.multipliers[:, 1], cb.multipliers[:, 0])
    np.testing.assert_allclose(nontrivial, np.exp(-4 * np.pi * mu / W), atol=1e-8)
    assert np.all(cb.trivial_error < 1e-8)


def test_from_hopf_event():
    m = _normal_form(-1.0)
    # the Hopf point from the engine's branch of equilibria
    eq = jp.continuation(m, -0.5, 0.5, param="mu", params={"w": W}, x0=(0.0, 0.0))
    (h,) = eq.events_of("hopf")
    assert abs(h["param"]) < 1e-10
    g = cycles.from_hopf(m, "mu", h, params={"w": W}, step=0.05)
    assert g.value == pytest.approx(0.05)
    assert g.l1 == pytest.approx(-2 / W, rel=1e-8)    # Re c1 / omega with c1 = -2
    assert g.amplitude == pytest.approx(np.sqrt(0.05), rel=1e-8)
    assert g.period == pytest.approx(2 * np.pi / W, rel=1e-12)
    # an amplitude given: the point is at that distance, on the side of the step
    g2 = cycles.from_hopf(m, "mu", h, params={"w": W}, step=0.1, amplitude=0.3)
    assert g2.value == pytest.approx(0.1) and np.linalg.norm(g2.x) == pytest.approx(0.3)


def test_hopf_normal_form_supercritical():
    m = _normal_form(-1.0)
    g = cycles.from_hopf(m, "mu", (0.0, (0.0, 0.0)), params={"w": W}, step=0.05)
    cb = cycles.continue_cycles(m, "mu", g, 0.5)
    assert cb.branch.message.startswith("reached_end")
    assert cb.param[-1] == pytest.approx(0.5, abs=1e-12)
    _check_normal_form(cb, -1.0)
    assert cb.stable.all()
    assert cb.folds == []
    # the multipliers come from the monodromy the engine recorded at each cycle (the chord
    # corrector's Jacobian there): the same as integrating the cycle's tangents afterwards
    for i in (0, len(cb.param) // 2, len(cb.param) - 1):
        u = np.append(cb.x0[i], cb.period[i])
        mu = cycles.floquet(cb.model, u, cb.model.parameters({"w": W, "mu": cb.param[i]}))
        np.testing.assert_allclose(cb.multipliers[i], mu, atol=1e-9)
    rows = cb.rows()
    assert rows[-1]["period"] == pytest.approx(np.pi, abs=1e-8)
    assert cb.to_xarray()["period"].values[-1] == rows[-1]["period"]
    # a guess whose period is far too short: Newton lands on the trivial zero T = 0 of the
    # shooting residual (every point of the section), which is no cycle
    short = cycles.CycleGuess("mu", 0.25, np.array([0.5, 0.0]), 0.05, {"w": W})
    bad = cycles.continue_cycles(m, "mu", short, 0.5)
    assert bad.status == "start_failed" and len(bad.param) == 0
    with pytest.raises(jp.StatusError, match="the family of cycles ended with start_failed"):
        cycles.continue_cycles(m, "mu", short, 0.5, throw=True)


def test_hopf_normal_form_subcritical():
    m = _normal_form(+1.0)
    g = cycles.from_hopf(m, "mu", (0.0, (0.0, 0.0)), params={"w": W}, step=0.05)
    # l1 > 0: the cycles are on the side mu < 0
    assert g.l1 > 0 and g.value == pytest.approx(-0.05)
    # rk8-compact: rk8's steps in the smaller program (the supercritical case takes rk8)
    cb = cycles.continue_cycles(m, "mu", g, -0.5, method="rk8-compact")
    assert cb.branch.message.startswith("reached_end")
    assert np.all(cb.param < 0)
    _check_normal_form(cb, +1.0)
    assert not cb.stable.any()
    assert np.all(np.abs(cb.multipliers[:, 0]) > 1)


def _van_der_pol():
    def f(x, p):
        return jnp.array([x[1], p["mu"] * (1 - x[0] ** 2) * x[1] - x[0]])
    return jp.Model("vdp", f, ("x", "v"), {"mu": jp.Param(1.0)}, guess=(2.0, 0.0))


VDP_PERIOD = 6.663286859323  # mu = 1


@pytest.mark.parametrize("segments", [1, 3])
def test_van_der_pol_period(segments):
    m = _van_der_pol()
    g = cycles.CycleGuess("mu", 1.0, np.array([2.0, 0.0]), 6.6)
    # multiple shooting with rk8-compact (rk8's steps in the smaller program)
    cb = cycles.continue_cycles(m, "mu", g, 1.2, steps=300, segments=segments,
                                method="rk8" if segments == 1 else "rk8-compact")
    assert cb.param[0] == 1.0
    assert abs(cb.period[0] - VDP_PERIOD) < 1e-8
    assert cb.x0[0, 1] == pytest.approx(0.0, abs=1e-12)        # on the section v = 0
    assert cb.state_max[0, 0] == pytest.approx(2.00861986, abs=1e-6)
    assert np.all(cb.trivial_error < 1e-8)
    assert cb.stable.all()
    # the period grows with mu along the branch
    assert np.all(np.diff(cb.period) > 0)


def test_fold_of_cycles():
    # z' = (mu + i w) z + 2 |z|^2 z - |z|^4 z: cycles where mu + 2 s - s^2 = 0 (s = r^2),
    # the unstable (s < 1) and stable (s > 1) families meet in a fold at mu = -1, r = 1
    m = _normal_form(+2.0, quintic=-1.0)
    s = 1 - np.sqrt(0.5)                                          # mu = -0.5, unstable
    g = cycles.CycleGuess("mu", -0.5, np.array([np.sqrt(s), 0.0]), 2 * np.pi / W, {"w": W})
    cb = cycles.continue_cycles(m, "mu", g, -2.0, bounds=(-2.0, -0.5), method="rk8-compact")
    (fold,) = cb.folds
    assert fold["param"] == pytest.approx(-1.0, abs=1e-8)
    assert np.hypot(fold["state"]["x"], fold["state"]["y"]) == pytest.approx(1.0, abs=1e-6)
    r = np.hypot(cb.x0[:, 0], cb.x0[:, 1])
    np.testing.assert_allclose(cb.param, -(2 * r**2 - r**4), atol=1e-8)
    np.testing.assert_array_equal(cb.stable, r > 1)


def test_batch_of_families_equals_single_calls():
    """A list of guesses is a batch of families in one program (each with its own section
    and parameters): every family equals its single call, a family that cannot start is
    flagged while the others finish, and a later single call reuses the shooting model."""
    m = _normal_form(+2.0, quintic=-1.0)
    guesses = []
    for w, mu0 in [(2.0, -0.5), (1.5, -0.6), (3.0, -0.4)]:
        s = 1 - np.sqrt(1 + mu0)
        guesses.append(cycles.CycleGuess("mu", mu0, np.array([np.sqrt(s), 0.0]),
                                         2 * np.pi / w, {"w": w}))
    # no cycle of this model passes through (0.3, 0) at mu = -1.5 (all radii are > 0.54)
    guesses.append(cycles.CycleGuess("mu", -1.5, np.array([0.3, 0.0]), 2.0, {"w": 2.0}))
    # rk8-compact, as test_fold_of_cycles (the same problem): rk8's steps in the smaller
    # program, which a batch compiles for its run in a fraction of rk8's time
    kw = {"bounds": (-2.0, -0.3), "method": "rk8-compact"}
    cbs = cycles.continue_cycles(m, "mu", guesses, -2.0, **kw)
    assert [cb.status for cb in cbs] == ["reached_end"] * 3 + ["nonfinite"]
    assert len(cbs[3].param) == 0
    for g, cb in zip(guesses[:3], cbs[:3]):
        (fold,) = cb.folds
        assert fold["param"] == pytest.approx(-1.0, abs=1e-8)
        np.testing.assert_allclose(cb.period, 2 * np.pi / g.params["w"], atol=1e-8)
        one = cycles.continue_cycles(m, "mu", g, -2.0, **kw)
        assert one.model is cb.model  # the same problem: its programs are compiled once
        assert len(one.param) == len(cb.param)
        np.testing.assert_allclose(cb.param, one.param, atol=1e-12)
        np.testing.assert_allclose(cb.x0, one.x0, atol=1e-12)
        np.testing.assert_allclose(cb.period, one.period, atol=1e-12)
        np.testing.assert_allclose(cb.multipliers, one.multipliers, atol=1e-10)
        np.testing.assert_array_equal(cb.stable, one.stable)
        assert one.folds[0]["param"] == pytest.approx(fold["param"], abs=1e-12)
    with pytest.raises(jp.ModelError, match="same parameters"):
        cycles.continue_cycles(m, "mu", [guesses[0], cycles.CycleGuess(
            "mu", -0.5, guesses[0].x, 3.0, {})], -2.0, **kw)
