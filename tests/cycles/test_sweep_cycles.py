"""Sweeps of cycle quantities over a grid, against the closed form of the quintic normal
form ``z' = (mu + i w) z + b |z|^2 z - |z|^4 z``: its cycles ``r^2 = s`` solve
``mu + b s - s^2 = 0``, so the fold of cycles is at ``mu = -b^2 / 4``, the cycle at
``mu = v`` on the outer (stable) branch has ``s = (b + sqrt(b^2 + 4 v)) / 2``, and every
cycle has the period ``2 pi / w``."""

import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit import cycles
from jaxpursuit.batch import GridError

pytestmark = pytest.mark.slow


def _model():
    def f(x, p):
        r2 = x[0] ** 2 + x[1] ** 2
        c = p["mu"] + p["b"] * r2 - r2 * r2
        return jnp.stack([c * x[0] - p["w"] * x[1], p["w"] * x[0] + c * x[1]])
    return jp.Model("nf5b", f, ("x", "y"), {"mu": jp.Param(0.0), "w": jp.Param(2.0),
                                             "b": jp.Param(2.0)})


def _guess(p):
    """A cycle of the inner (unstable) branch at mu = -b^2/8; none for b > 2.4."""
    b, w = p["b"], p["w"]
    if b > 2.4:
        raise jp.ModelError("no first cycle here")
    mu0 = -b * b / 8
    s = (b - np.sqrt(b * b + 4 * mu0)) / 2
    return cycles.CycleGuess("mu", mu0, np.array([np.sqrt(s), 0.0]), 2 * np.pi / w, p)


def test_sweep_of_cycle_quantities(tmp_path):
    grid = {"w": [1.0, 2.0, 3.0], "b": [1.5, 2.0, 2.5]}
    # rk8, whose stages written out run about three times faster than rk8-compact's loop:
    # the run of this batch is most of the test (22 s against 45 s)
    kw = dict(at=[0.25], bounds=(-3.0, 0.5), chunk=4, progress=False, method="rk8")
    out = tmp_path / "cycles.nc"
    ds = cycles.sweep_cycles(_model(), "mu", _guess, -3.0, grid, out=str(out), **kw)
    B, W = ds.b.values[None, :], ds.w.values[:, None]
    good = np.broadcast_to(B <= 2.4, ds.status.shape)
    assert np.all(ds.status.values[good] == jp.STATUS.index("reached_end"))
    assert np.all(ds.status.values[~good] == jp.STATUS.index("start_failed"))
    assert np.all(ds.n_cycles.values[~good] == 0) and np.all(ds.n_cycles.values[good] > 20)
    fold = np.broadcast_to(-B ** 2 / 4, ds.fold.shape)
    np.testing.assert_allclose(ds.fold.values[good], fold[good], atol=1e-9)
    assert np.all(np.isnan(ds.fold.values[~good]))
    s = np.broadcast_to((B + np.sqrt(B ** 2 + 1.0)) / 2, good.shape)
    period = ds.period.sel(at=0.25).values
    np.testing.assert_allclose(period[good], np.broadcast_to(2 * np.pi / W, good.shape)[good],
                               atol=1e-10)
    np.testing.assert_allclose(ds.x_max.sel(at=0.25).values[good], np.sqrt(s[good]),
                               atol=1e-10)
    np.testing.assert_allclose(ds.y_min.sel(at=0.25).values[good], -np.sqrt(s[good]),
                               atol=1e-10)
    assert np.all(np.isnan(period[~good]))
    assert ds.attrs["guess_failed"] == 3 and "no first cycle here" in ds.attrs[
        "guess_first_failure"]
    # checkpointed: a resumed run reads the chunks and gives the same dataset
    again = cycles.sweep_cycles(_model(), "mu", _guess, -3.0, grid, out=str(out),
                                resume=True, **kw)
    for k in ds.data_vars:
        np.testing.assert_array_equal(again[k].values, ds[k].values)
    # bad input: a grid axis that is the continued parameter, and no guess anywhere
    with pytest.raises(GridError, match="grid axis 'mu'"):
        cycles.sweep_cycles(_model(), "mu", _guess, -3.0, {"mu": [0.1]}, progress=False)
    with pytest.raises(jp.ModelError, match="guess failed everywhere"):
        cycles.sweep_cycles(_model(), "mu", _guess, -3.0, {"b": [2.5]}, progress=False)
