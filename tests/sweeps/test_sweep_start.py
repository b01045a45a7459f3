"""A sweep's start that depends on the grid point (function, expression, array): one
compiled chunk program for all of them, the results against the closed form."""

import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit import sweep
from jaxpursuit.batch import GridError
from jaxpursuit.branch import _engine

A = np.geomspace(50.0, 2500.0, 4)
W = np.geomspace(0.02, 1.5, 5)
KW = dict(log=("a", "omega"), chunk=32, progress=False)


def eta_closed(a, w):
    return 1.225 * 37.16 * 0.1423 * (a * w) ** 2 / (2 * 49817.6)


def _check(ds):
    ref = eta_closed(A[:, None], W[None, :])
    em = ds["eta_min"].values
    has = ref <= 1.0
    assert np.array_equal(np.isfinite(em), has)
    assert np.max(np.abs(em[has] - ref[has]) / ref[has]) < 1e-8
    fn = ds["eta_focus_node"].values
    assert np.max(np.abs(fn[has] - 0.8 * ref[has]) / ref[has]) < 1e-10


def test_equal_functions_compile_once():
    """Three calls with three equal lambdas (distinct function objects): the chunk
    program is traced by the first call at most, never by the next two."""
    counts = [_engine.TRACE_COUNT[0]]
    d1 = sweep("paper3d", "eta", lambda p: 0.05 * jp.constants(p)["eta_engage"], 1.0,
               {"a": A, "omega": W}, **KW)
    counts.append(_engine.TRACE_COUNT[0])
    d2 = sweep("paper3d", "eta", lambda p: 0.05 * jp.constants(p)["eta_engage"], 1.0,
               {"a": A, "omega": W}, **KW)
    counts.append(_engine.TRACE_COUNT[0])
    d3 = sweep("paper3d", "eta", lambda p: 0.05 * jp.constants(p)["eta_engage"], 1.0,
               {"a": A, "omega": W}, **KW)
    counts.append(_engine.TRACE_COUNT[0])
    assert counts[1] - counts[0] <= 1
    assert counts[3] == counts[2] == counts[1]
    for d in (d1, d2, d3):
        _check(d)
    for name in ("eta_min", "eta_focus_node", "n_steps", "status"):
        assert np.array_equal(d1[name].values, d2[name].values, equal_nan=True)
        assert np.array_equal(d1[name].values, d3[name].values, equal_nan=True)


def test_other_function_expression_array_share_the_program():
    """A different start function is not mistaken for the first (its own start values)
    and, like an expression and an array over the grid, runs on the same program."""
    sweep("paper3d", "eta", lambda p: 0.05 * jp.constants(p)["eta_engage"], 1.0,
          {"a": A, "omega": W}, **KW)
    n0 = _engine.TRACE_COUNT[0]
    c = jp.constants(jp.paper3d.parameters(a=A[:, None], omega=W[None, :]))
    start = 0.3 * np.asarray(c["eta_engage"])
    d_fn = sweep("paper3d", "eta", lambda p: 0.3 * jp.constants(p)["eta_engage"], 1.0,
                 {"a": A, "omega": W}, **KW)
    d_ex = sweep("paper3d", "eta", "0.3*eta_engage", 1.0, {"a": A, "omega": W}, **KW)
    d_ar = sweep("paper3d", "eta", start, 1.0, {"a": A, "omega": W}, **KW)
    assert _engine.TRACE_COUNT[0] == n0
    for d in (d_fn, d_ex, d_ar):
        _check(d)
    # fewer steps from the nearer start: the start values were the lanes' own
    d_05 = sweep("paper3d", "eta", "0.05*eta_engage", 1.0, {"a": A, "omega": W}, **KW)
    has = np.isfinite(d_05["eta_min"].values)
    n_fn, n_05 = d_fn["n_steps"].values[has], d_05["n_steps"].values[has]
    assert np.all(n_fn <= n_05) and n_fn.sum() < n_05.sum()
    assert d_ex.attrs["start"] == "0.3*eta_engage" and d_ar.attrs["start"] == "array"
    for name in ("eta_min", "eta_focus_node", "n_steps"):
        assert np.array_equal(d_ex[name].values, d_ar[name].values, equal_nan=True)


@pytest.mark.parametrize("start,match", [
    (np.ones(3), "grid's shape"),
    ("0.05*nonsense", "unknown name"),
    (lambda p: jp.constants(p)["eta_engage"] * np.ones(2), "scalar"),
])
def test_bad_start(start, match):
    with pytest.raises((GridError, jp.ModelError), match=match):
        sweep("paper3d", "eta", start, 1.0, {"a": A, "omega": W}, **KW)
