"""A branch point of cycles and the switch onto the other family, both ways, against the
closed form.

The model is a Hopf normal form in ``(x, y)`` beside a pitchfork in ``z``::

    x' = x - w y - (x^2 + y^2) x,   y' = w x + y - (x^2 + y^2) y,   z' = lam z - z^3.

Its cycle ``x^2 + y^2 = 1, z = 0`` exists for every ``lam``, with period ``2 pi / w`` and
multipliers ``1, exp(-4 pi / w), exp(2 pi lam / w)``: the last crosses ``+1`` at
``lam = 0``, where the cycles ``z = +-sqrt(lam)`` branch off (``lam > 0``), with the same
period and multipliers ``1, exp(-4 pi / w), exp(-4 pi lam / w)``.
"""

import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit import cycles

pytestmark = pytest.mark.slow


def _field(x, p):
    r2 = x[0] ** 2 + x[1] ** 2
    return jnp.stack([x[0] - p["w"] * x[1] - r2 * x[0], p["w"] * x[0] + x[1] - r2 * x[1],
                      p["lam"] * x[2] - x[2] ** 3])


MODEL = jp.Model("hopf_pitchfork", _field, ("x", "y", "z"),
                 {"lam": jp.Param(-0.3), "w": jp.Param(1.0)}, guess=(0.0, 0.0, 0.0))
ST = jp.Settings(ds=0.05, ds_max=0.1, max_steps=48)
W = 1.0
#: the cycle-bifurcation tests this file does not check are off, and the flow is rk8's
#: steps in the smaller program (less to compile)
OFF = {"period_doubling": False, "neimark_sacker": False, "method": "rk8-compact"}


@pytest.fixture(scope="module")
def parent():
    g = cycles.CycleGuess("lam", -0.3, np.array([1.0, 0.0, 0.0]), 2 * np.pi / W, {"w": W})
    return cycles.continue_cycles(MODEL, "lam", g, 0.3, settings=ST, **OFF)


def test_branch_point_of_cycles(parent):
    """One branch point on [-0.3, 0.3], at lam = 0 (to 1e-10), where the symmetric cycle
    loses its stability: its multipliers are the closed form's on both sides."""
    cb = parent
    assert cb.status == "reached_end"
    (bp,) = cb.branch_points
    assert bp["converged"] and abs(bp["param"]) < 1e-10
    assert cb.to_xarray()["branch_point"].values == pytest.approx([bp["param"]])
    lam = cb.param
    np.testing.assert_allclose(cb.period, 2 * np.pi / W, atol=1e-9)
    np.testing.assert_allclose(cb.x0[:, 2], 0.0, atol=1e-12)
    expect = np.sort(np.stack([np.ones_like(lam), np.full_like(lam, np.exp(-4 * np.pi / W)),
                               np.exp(2 * np.pi * lam / W)], axis=1), axis=1)
    np.testing.assert_allclose(np.sort(np.abs(cb.multipliers), axis=1), expect,
                               rtol=1e-8, atol=1e-9)
    assert np.all(cb.stable[lam < -1e-3]) and not np.any(cb.stable[lam > 1e-3])


@pytest.mark.parametrize("direction, sign", [(1, 1.0), (-1, -1.0)])
def test_switch_onto_the_asymmetric_cycles(parent, direction, sign):
    """From the branch point, each direction gives one of the two new families: z =
    +-sqrt(lam) on the section, period 2 pi / w, stable, multipliers to 1e-8."""
    (bp,) = parent.branch_points
    nb = cycles.continue_cycles(MODEL, "lam", bp, 0.3, settings=ST, direction=direction,
                                **OFF)
    assert nb.status == "reached_end"
    assert nb.param[-1] == pytest.approx(0.3, abs=1e-12)
    assert len(nb.param) >= 4 and np.all(nb.param > 0)
    lam = nb.param
    np.testing.assert_allclose(nb.x0[:, 2], sign * np.sqrt(lam), rtol=1e-9)
    np.testing.assert_allclose(nb.period, 2 * np.pi / W, atol=1e-9)
    expect = np.sort(np.stack([np.ones_like(lam), np.full_like(lam, np.exp(-4 * np.pi / W)),
                               np.exp(-4 * np.pi * lam / W)], axis=1), axis=1)
    np.testing.assert_allclose(np.sort(np.abs(nb.multipliers), axis=1), expect,
                               rtol=1e-8, atol=1e-9)
    assert np.all(nb.stable) and np.all(nb.trivial_error < 1e-8)
    assert not nb.branch_points
