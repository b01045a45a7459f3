"""The report's bookkeeping on the paper's own numbers (no compilation)."""

from __future__ import annotations

import pytest

from jaxpursuit.cli import build_parser
from jaxpursuit.report import _compute as C
from jaxpursuit.report import _markdown, _paper
from jaxpursuit.report._table2 import fmt


def test_paper_rows_consistency():
    rows = C.paper_rows()
    assert [r["eta"] for r in rows] == [0.487, 0.5, 0.518, 0.524, 0.554, 0.649]
    # det J = 1 on the (r, phi) block: the first five rows multiply to 1 within 1e-3 ...
    for r in rows[:5]:
        assert r["consistent"] and abs(r["det_pair"] - 1) < 1e-3
        assert r["minus_trace"] > 0
    # ... the last one does not: -0.02910 * -30.435 = 0.886 (its closest pair)
    last = rows[-1]
    assert not last["consistent"] and last["minus_trace"] is None
    assert last["det_pair"] == pytest.approx(0.02910 * 30.435, abs=1e-12)


def test_split_and_match():
    lam = (-0.8645 - 0.5025j, -0.03709, -0.8645 + 0.5025j)
    speed, pair, det = C.split_eigenvalues(lam)
    assert speed == -0.03709 and pair == [-0.8645 + 0.5025j, -0.8645 - 0.5025j]
    assert det == pytest.approx(0.8645**2 + 0.5025**2)
    speed, pair, _ = C.split_eigenvalues((-1.229, -0.03848, -0.8130))
    assert speed == -0.03848 and pair == [-0.8130, -1.229]
    # our eigenvalues permuted into the paper's columns (least total distance)
    ours = [-23.865, -0.04190, -0.04281]
    assert C.match_columns(ours, _paper.TABLE2[-1][2]) == [-0.04190, -0.04281, -23.865]


def test_fmt():
    assert fmt(-0.8645 + 0.5025j, 4) == "-0.8645 + 0.5025i"
    assert fmt(-0.8645 - 0.5025j, 4) == "-0.8645 - 0.5025i"
    assert fmt(-1.229 + 0j) == "-1.229"


def test_reachable_text_when_the_sweep_is_missing():
    text = "\n".join(_markdown._reachable({"reachable": {"status": "unavailable",
                                                        "reason": "no sweep engine"}}))
    assert "Not computed" in text and "no sweep engine" in text


def test_command_is_registered():
    args = build_parser().parse_args(["reproduce", "--quick"])
    assert args.out == "results/paper" and args.quick and callable(args.func)
