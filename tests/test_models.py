import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit.models import ModelError
from jaxpursuit.models.aero import aero3d
from jaxpursuit.models.guidance import pronav

from .conftest import C1, C2, ETA_E


def test_table1_constants_exact():
    c = jp.constants(jp.paper3d.parameters())
    assert float(c["C1"]) == pytest.approx(C1, rel=1e-14)
    assert float(c["C2"]) == pytest.approx(C2, rel=1e-14)
    assert float(c["eta_engage"]) == pytest.approx(ETA_E, rel=1e-14)
    assert float(c["eta_focus_node"]) == pytest.approx(0.5201084195143885, rel=1e-14)
    assert float(c["V_max"]) == pytest.approx(124.02180604770, rel=1e-12)


def test_fields_match_equations():
    p = jp.paper3d.parameters(eta=0.4)
    x = jnp.array([0.7, 0.3, 0.8])
    f = np.asarray(jp.paper3d.f(x, p))
    assert f[0] == pytest.approx(math.sin(0.3) - 0.8)
    assert f[1] == pytest.approx(math.cos(0.3) / 0.7 - 1)
    assert f[2] == pytest.approx(0.4 * C1 - C2 * 0.64)
    # the real-time form is the rotating form scaled: dR/dt = a w r', dV/dt = a w^2 k'
    prt = jp.paper3d_rt.parameters(eta=0.4)
    frt = np.asarray(jp.paper3d_rt.f(jnp.array([70.0, 0.3, 80.0]), prt))
    assert frt[0] == pytest.approx(100 * f[0], rel=1e-12)
    assert frt[1] == pytest.approx(1.0 * f[1], rel=1e-12)
    assert frt[2] == pytest.approx(100 * f[2], rel=1e-12)
    # desingularized field: same zero set, regular at r = 0
    fr = np.asarray(jp.paper3d.f_regular(jnp.array([0.0, math.pi / 2, 1.0]),
                                         jp.paper3d.parameters(eta=ETA_E)))
    assert np.max(np.abs(fr)) < 1e-15


def test_closed_form_equilibria():
    for k in (0.5, 0.95):
        x = np.asarray(jp.paper2d.equilibrium(jp.paper2d.parameters(k=k)))
        assert np.max(np.abs(np.asarray(jp.paper2d.f(jnp.asarray(x),
                                                      jp.paper2d.parameters(k=k))))) < 1e-15
    x = np.asarray(jp.paper2d.equilibrium(jp.paper2d.parameters(k=0.5)))
    assert x == pytest.approx([0.8660254038, 0.5235987756], abs=1e-10)
    x = np.asarray(jp.paper2d.equilibrium(jp.paper2d.parameters(k=0.95)))
    assert x == pytest.approx([0.3122498999, 1.2532358975], abs=1e-10)


@pytest.mark.parametrize(
    "kw, fragment",
    [
        ({"a": -1.0}, "'a'"),
        ({"omega": 0.0}, "'omega'"),
        ({"m": float("nan")}, "'m'"),
        ({"S": -2.0}, "'S'"),
        ({"wingspan": 3.0}, "unknown parameter 'wingspan'"),
    ],
)
def test_bad_parameters_named(kw, fragment):
    with pytest.raises(ModelError) as err:
        jp.paper3d.parameters(kw)
    assert fragment in str(err.value)
    if "unknown" not in fragment:
        assert "allowed range" in str(err.value) or "finite" in str(err.value)


def test_unknown_model_and_state():
    with pytest.raises(ModelError, match="unknown model 'nope'"):
        jp.get_model("nope")
    with pytest.raises(ModelError, match="unknown state"):
        jp.paper2d.state_vector({"r": 1.0, "theta": 0.0})


def test_user_model_api():
    m = jp.Model("fold1", lambda x, p: jnp.stack([p["lam"] - x[0] ** 2]), ("x",),
                 {"lam": jp.Param(0.5, "-", "parameter")}, guess=(1.0,))
    x, ok = jp.find_equilibrium(m, {"lam": 0.25})
    assert bool(ok) and float(x[0]) == pytest.approx(0.5, abs=1e-14)
    assert "lam" in m.describe()


def test_singular_field_derived_from_regular():
    # the fields of singular=... models are f_regular divided by the domain in the named
    # rates: checked against the equations written out, and the Jacobian against them too
    x = jnp.array([0.6, 0.8, 0.1])
    lam = (math.cos(0.8) - 0.8 * math.sin(0.1)) / 0.6  # pronav, k = 0.8, N = 3
    f = np.asarray(pronav.f(x, pronav.parameters()))
    assert f == pytest.approx([math.sin(0.8) - 0.8 * math.cos(0.1), lam - 1, 2 * lam],
                              rel=1e-15, abs=1e-16)
    assert pronav.singular == ("phi", "eps") and jp.paper3d.singular == ("phi",)
    assert aero3d.singular == ()  # its regular form is more than a factor: both given
    J = np.asarray(jax.jacfwd(jp.paper2d.f)(jnp.array([0.6, 0.8]), jp.paper2d.parameters()))
    want = [[0.0, math.cos(0.8)], [-math.cos(0.8) / 0.36, -math.sin(0.8) / 0.6]]
    np.testing.assert_allclose(J, want, rtol=1e-14)
    # and where the domain vanishes, only the regular form is evaluated
    assert np.all(np.isfinite(np.asarray(jp.paper2d.f_regular(jnp.array([0.0, 0.8]),
                                                               jp.paper2d.parameters()))))


@pytest.mark.parametrize("kw, fragment", [
    ({"singular": ("theta",)}, "not states"),
    ({"singular": ("phi",), "f": lambda x, p: x}, "f=None"),
    ({"singular": ("phi",), "f_regular": None}, "give f_regular and domain"),
    ({"f": None}, "no vector field"),
])
def test_singular_bad_declarations_named(kw, fragment):
    args = {"f": None, "f_regular": lambda x, p: x, "domain": lambda x, p: x[0],
            "singular": ()}
    args.update(kw)
    f = args.pop("f")
    with pytest.raises(ModelError, match=fragment):
        jp.Model("bad", f, ("r", "phi"), {"k": 0.5}, **args)
