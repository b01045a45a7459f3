"""The two forms of the RK8 flow, and the monodromy read from the shooting Jacobian."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit import cycles
from jaxpursuit.cycles._shooting import monodromy_of_jacobian


def _rossler(x, p):
    return jnp.stack([-x[1] - x[2], x[0] + p["a"] * x[1], p["b"] + x[2] * (x[0] - p["c"])])


MODEL = jp.Model("rossler_flow", _rossler, ("x", "y", "z"),
                 {"a": jp.Param(0.2), "b": jp.Param(0.2), "c": jp.Param(2.5)})


def test_rk8_forms_agree_and_converge():
    """The written-out stages and the loop over the tableau's rows are one method: the
    same end state to rounding; halving the step cuts the error 2^8-fold (8th order)."""
    x0, p = jnp.array([1.0, -2.0, 0.1]), MODEL.parameters({})
    a = cycles.flow(MODEL.f, x0, 3.0, p, 16)
    b = cycles.flow(MODEL.f, x0, 3.0, p, 16, method="rk8-compact")
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-13)
    ref = cycles.flow(MODEL.f, x0, 3.0, p, 256)
    e1 = float(jnp.max(jnp.abs(cycles.flow(MODEL.f, x0, 3.0, p, 8) - ref)))
    e2 = float(jnp.max(jnp.abs(a - ref)))
    assert 2.0 ** 7 < e1 / e2 < 2.0 ** 9
    with pytest.raises(jp.ModelError, match="rk8-compact"):
        cycles.flow(MODEL.f, x0, 3.0, p, 8, method="rk9")


@pytest.mark.parametrize("segments", [1, 3])
def test_monodromy_from_the_shooting_jacobian(segments):
    """The period-doubling and torus tests read the monodromy off the Jacobian of the
    shooting residual: it equals the monodromy integrated on its own (the product of the
    segments' Jacobians), at a point that is no cycle as well."""
    sm = cycles.shooting_model(MODEL, "c", np.array([1.0, -2.0, 0.1]), steps=12,
                               segments=segments)
    p = sm.parameters({})
    rng = np.random.default_rng(segments)
    u = jnp.asarray(np.concatenate([rng.normal(size=3 * segments), [2.7]]))
    J = jax.jacfwd(lambda v: sm.f(v, p))(u)
    np.testing.assert_allclose(monodromy_of_jacobian(sm, J), cycles.monodromy(sm, u, p),
                               rtol=1e-12, atol=1e-12)
