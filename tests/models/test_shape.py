"""A model whose functions return the wrong shape is a ModelError when it is built, naming
the returned and the expected shape (never a JAX error from inside a solver)."""

import re
import textwrap

import jax.numpy as jnp
import pytest

import jaxpursuit as jp
from jaxpursuit.cli import main


def field(x, p):
    return jnp.stack([p["mu"] - x[0] ** 2, -x[1]])


def make(f=field, **kw):
    return jp.Model("shape_test", f, ("x", "y"), {"mu": jp.Param(1.0)}, **kw)


@pytest.mark.parametrize("f, got", [
    (lambda x, p: jnp.stack([x[0], x[1], p["mu"]]), "(3,)"),
    (lambda x, p: p["mu"] - x[0] ** 2, "()"),
    (lambda x, p: jnp.stack([x, x]), "(2, 2)"),
])
def test_field_of_the_wrong_shape(f, got):
    with pytest.raises(jp.ModelError, match=re.escape(
            f"model 'shape_test': f returned shape {got}, expected (2,) (one derivative "
            "per state: x, y)")):
        make(f)


@pytest.mark.parametrize("kw, what, got, want", [
    ({"f_regular": lambda x, p: x[:1]}, "f_regular", "(1,)", "(2,)"),
    ({"equilibrium": lambda p: jnp.stack([p["mu"]] * 3)}, "equilibrium", "(3,)", "(2,)"),
    ({"domain": lambda x, p: x}, "domain", "(2,)", "()"),
    ({"constraints": {"stall": lambda x, p: x}}, "constraint 'stall'", "(2,)", "()"),
])
def test_other_functions_of_the_wrong_shape(kw, what, got, want):
    with pytest.raises(jp.ModelError, match=re.escape(
            f"{what} returned shape {got}, expected {want}")):
        make(**kw)


def test_a_field_that_fails_is_named():
    with pytest.raises(jp.ModelError, match=r"f fails on a state of shape \(2,\) .*"
                       r"TypeError: .*x\[0\] \.\. x\[1\]"):
        make(lambda x, p: x * jnp.ones(3))
    with pytest.raises(jp.ModelError, match=r"f fails .*\(mu\): KeyError: 'nu'"):
        make(lambda x, p: jnp.stack([p["nu"] * x[0], x[1]]))


def test_good_models_are_accepted():
    m = make(lambda x, p: [p["mu"] - x[0] ** 2, -x[1]])  # a list of components is a vector
    assert m.n == 2
    make(domain=lambda x, p: x[0], f_regular=field,
         equilibrium=lambda p: jnp.stack([jnp.sqrt(p["mu"]), 0.0]),
         constraints={"c": lambda x, p: 1.0 - x[0]})
    for model in jp.MODELS.values():  # every registered model passes its own check
        model._check_shapes()


def test_fingerprint_follows_the_field():
    a, b = make().fingerprint(), make().fingerprint()
    assert a == b and a["defaults"] == {"mu": 1.0}
    c = make(lambda x, p: jnp.stack([p["mu"] - x[0] ** 2, -1.0000001 * x[1]])).fingerprint()
    assert c["f"] != a["f"] and c["structure"] == a["structure"]
    d = jp.Model("shape_test", field, ("x", "y"), {"mu": jp.Param(2.0)}).fingerprint()
    assert d["f"] == a["f"] and d["defaults"] == {"mu": 2.0}


@pytest.mark.parametrize("command", [
    ["continue", "--param", "mu", "--from", "0.5", "--to", "1", "--out", "never.csv"],
    ["simulate", "--t1", "1", "--out", "never.csv"],
])
def test_user_file_of_the_wrong_shape_on_the_command_line(tmp_path, capsys, command):
    src = tmp_path / "wrong.py"
    src.write_text(textwrap.dedent("""
        import jax.numpy as jnp
        from jaxpursuit import Model, Param

        wrong = Model("wrong", lambda x, p: jnp.stack([x[0], x[1], p["mu"]]), ("x", "y"),
                      {"mu": Param(1.0)})
    """))
    args = [str(tmp_path / a) if a == "never.csv" else a for a in command[1:]]
    assert main([command[0], "--model", f"{src}:wrong", *args]) == 2
    err = capsys.readouterr().err
    assert "error: model 'wrong': f returned shape (3,), expected (2,)" in err, err
    assert "Traceback" not in err and not (tmp_path / "never.csv").exists()
