"""A vector field that is not finite is reported as such: ``nonfinite`` on a branch, a
``failed`` lane in an ensemble, never a ``start_failed`` or ``max_steps`` that hides it."""

import jax.numpy as jnp
import numpy as np

import jaxpursuit as jp
from jaxpursuit import simulate as sim


def _nan_field(x, p):
    # finite where the model is built (the shape check), NaN once p["c"] > 1
    return jnp.stack([x[1], -x[0]]) * jnp.where(p["c"] > 1.0, jnp.nan, 1.0)


MODEL = jp.Model("nan_field", _nan_field, ("u", "v"), {"c": jp.Param(0.5)}, guess=(0.0, 0.0))


def test_ensemble_lane_with_a_nan_field_fails():
    e = sim.ensemble(MODEL, np.array([[1.0, 0.0], [1.0, 0.0]]),
                     params={"c": np.array([0.5, 2.0])}, t1=5.0, workers=1)
    assert e.status_names == ["finished", "failed"]
    assert int(e.num_steps[1]) <= 1


def test_branch_on_a_nan_field_is_nonfinite():
    b = jp.continuation(MODEL, 2.0, 3.0, param="c")
    assert jp.STATUS[int(b.status)] == "nonfinite" and int(b.count) == 0
