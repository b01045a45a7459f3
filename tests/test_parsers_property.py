"""Property-based checks of the text parsers (grids, ranges, parameter sets, levels,
schedules): valid text gives the values it spells, and any text either parses or raises
the package's own error with a message, never another exception."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import jaxpursuit as jp
from jaxpursuit.batch import GridError, parse_axis
from jaxpursuit.branch import parse_level
from jaxpursuit.cli import ParseError, parse_sets
from jaxpursuit.cli._common import parse_range
from jaxpursuit.models import ModelError
from jaxpursuit.simulate import parse_schedule

P3 = jp.get_model("paper3d")
FAST = settings(max_examples=60, deadline=None)
finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
positive = st.floats(min_value=1e-6, max_value=1e6)
junk = st.text(alphabet="aeikmr=:,.@-+e0123456789 xyz*()", max_size=24)


@FAST
@given(lo=finite, hi=finite, n=st.integers(1, 50))
def test_linear_axis_spells_its_values(lo, hi, n):
    name, vals = parse_axis(f"a={lo!r}:{hi!r}:{n}")
    assert name == "a" and len(vals) == n and vals[0] == lo
    if n > 1:  # (one point: LO alone)
        assert vals[-1] == pytest.approx(hi, abs=1e-9 * (1 + abs(hi)))


@FAST
@given(lo=positive, hi=positive, n=st.integers(2, 50))
def test_log_axis_is_geometric(lo, hi, n):
    _, vals = parse_axis(f"omega={lo!r}:{hi!r}:{n}", log=True)
    ratios = vals[1:] / vals[:-1]
    np.testing.assert_allclose(ratios, ratios[0], rtol=1e-9)


@FAST
@given(vals=st.lists(finite, min_size=1, max_size=8))
def test_value_list_axis(vals):
    _, got = parse_axis("eta=" + ",".join(repr(v) for v in vals))
    np.testing.assert_array_equal(got, vals)


@FAST
@given(text=junk)
def test_any_axis_text_parses_or_says_why(text):
    try:
        parse_axis(text)
    except GridError as e:
        assert str(e)


@FAST
@given(lo=positive, width=positive)
def test_range_is_ordered_and_checked(lo, width):
    hi = lo + width
    if hi == lo:
        return
    assert parse_range(f"omega={lo!r}:{hi!r}", P3, "omega") == (lo, hi)
    with pytest.raises(ParseError, match="LO must be below HI"):
        parse_range(f"omega={hi!r}:{lo!r}", P3, "omega")


@FAST
@given(text=junk)
def test_any_range_text_parses_or_says_why(text):
    try:
        lo, hi = parse_range(text, P3, "omega")
        assert 0 < lo < hi
    except (ParseError, ModelError) as e:
        assert str(e)


@FAST
@given(vals=st.dictionaries(st.sampled_from(["a", "omega", "m", "Tm", "S", "rho"]), positive,
                            min_size=1))
def test_sets_round_trip(vals):
    got = parse_sets([f"{k}={v!r}" for k, v in vals.items()], P3)
    assert got == vals


@FAST
@given(items=st.lists(junk, max_size=3))
def test_any_sets_text_parses_or_says_why(items):
    try:
        got = parse_sets(items, P3)
        assert all(math.isfinite(v) for v in got.values())
    except (ParseError, ModelError) as e:
        assert str(e)


@FAST
@given(v=finite)
def test_level_value_is_where_it_vanishes(v):
    lev = parse_level(P3, f"k={v!r}")
    p = P3.parameters()
    x = np.array([0.5, 0.3, v])
    assert float(lev.fn(x, p)) == pytest.approx(0.0, abs=1e-12 * (1 + abs(v)))


@FAST
@given(text=junk)
def test_any_level_text_parses_or_says_why(text):
    try:
        parse_level(P3, text)
    except (ModelError, ValueError) as e:
        assert str(e)


@FAST
@given(t=st.floats(0, 1e4), v=st.floats(0, 2))
def test_step_schedule(t, v):
    name, sched = parse_schedule(f"step:t={t!r},eta={v!r}", jp.get_model("paper3d_rt"))
    assert name == "eta"


@FAST
@given(text=junk)
def test_any_schedule_text_parses_or_says_why(text):
    try:
        parse_schedule(text, jp.get_model("paper3d_rt"))
    except (ModelError, ValueError) as e:
        assert str(e)
