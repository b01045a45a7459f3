"""A fold of cycles continued in two parameters, from the command line: ``jaxpursuit cycles
--curve fold`` continues the family from an orbit to its fold of cycles and follows that
fold in a second parameter (:func:`jaxpursuit.cycles.event_curve`, on the family's own
shooting problem, through :func:`jaxpursuit.curves.event_curve`). On
``z' = (mu + i w) z + b |z|^2 z - |z|^4 z`` the cycles are
``|z|^2 = (b +- sqrt(b^2 + 4 mu)) / 2``, which meet in a fold at ``mu = -b^2/4``. (The
same normal form beside a half-twisted pair, ``quintic_flip.py``, adds a fold-flip on
that curve; its doubling curve, which meets the fold there, is checked in
``test_pd_ns_curves.py``. Beside a turning pair, ``quintic_torus.py``, the fold curve meets
a curve of Neimark-Sacker points in a fold-Neimark-Sacker point, checked here.)"""

import csv

import numpy as np
import pytest

from jaxpursuit import cycles
from jaxpursuit.cli import main
from tests.cycles.quintic_torus import BETA
from tests.cycles.quintic_torus import MODEL as TORUS

pytestmark = pytest.mark.slow

QUINTIC = '''
import jax.numpy as jnp
import jaxpursuit as jp

def f(x, p):
    r2 = x[0] ** 2 + x[1] ** 2
    c = p["mu"] + p["b"] * r2 - r2 * r2
    return jnp.stack([c * x[0] - p["w"] * x[1], p["w"] * x[0] + c * x[1]])

MODEL = jp.Model("hopf_nf5_fold_curve", f, ("x", "y"),
                 {"mu": jp.Param(0.0), "w": jp.Param(2.0), "b": jp.Param(2.0)})
'''


def test_fold_of_cycles_as_a_curve_from_the_command_line(tmp_path, capsys):
    """From the stable outer cycle at mu = -1/2 (b = 2) the family reaches its fold at
    mu = -1 = -b^2/4; the fold continued over b in [1, 3] is mu = -b^2/4 to 1e-11, both
    halves reaching the ends of the range, with the period 2 pi / w; a planar cycle has
    no codimension-two test along a fold, and none of an equilibrium's is reported."""
    path = tmp_path / "quintic.py"
    path.write_text(QUINTIC)
    out, png = tmp_path / "fold.csv", tmp_path / "fold.png"
    r = float(np.sqrt((2.0 + np.sqrt(2.0)) / 2))  # the outer cycle at mu = -1/2, b = 2
    rc = main(["cycles", "--model", f"{path}:MODEL", "--param", "mu", "--from", "-0.5",
               "--to", "-2", "--orbit", f"x={r!r}", "--orbit", "y=0", "--steps", "24",
               "--curve", "fold", "--curve-range", "b=1:3", "--curve-out", str(out),
               "--curve-plot", str(png),
               "--method", "rk8-compact"])  # a curve differentiates the flow twice
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "fold of cycles: mu=-1  " in text or "fold of cycles: mu=-0.99999999" in text, text
    assert "fold in (mu, b)" in text and text.count("reached_end") >= 3
    summary = text[text.index("fold in (mu, b)"):].splitlines()
    assert len(summary) == 3, summary  # the title, the points and statuses, what it wrote
    with open(out) as fh:
        rows = list(csv.DictReader(fh))
    b, mu = (np.array([float(row[k]) for row in rows]) for k in ("b", "mu"))
    assert b.min() == pytest.approx(1.0, abs=1e-12) and b.max() == pytest.approx(3.0)
    np.testing.assert_allclose(mu, -b ** 2 / 4, atol=1e-11)
    np.testing.assert_allclose([float(row["period"]) for row in rows], np.pi, rtol=1e-9)
    assert png.stat().st_size > 10_000


def test_fold_neimark_sacker_point_on_a_fold_curve():
    """On ``quintic_torus.py`` the pair beside the cycles has the multipliers
    ``exp((alpha +- i beta) T)``, ``alpha = b + mu/2 - 3/2``: the fold of cycles
    ``mu = -b^2/4``, continued over ``b`` in ``[1, 3]`` from the family's fold at ``b =
    5/2``, meets the pair's unit circle at ``(mu, b) = (-1, 2)``, with the angle
    ``beta T = 0.8 pi``. Along the curve the double multiplier 1 of the fold is divided
    out of the characteristic polynomial before the pairs are tested; the other test
    along a fold (fold-flip, a multiplier at -1) finds nothing."""
    b0, mu0 = 2.5, -0.5
    rho = (b0 + np.sqrt(b0 ** 2 + 4 * mu0)) / 2  # the outer cycle, |z|^2 = rho
    g = cycles.CycleGuess("mu", mu0, np.array([np.sqrt(rho), 0.0, 0.0, 0.0]), np.pi,
                          {"w": 2.0, "b": b0})
    fam = cycles.continue_cycles(TORUS, "mu", g, -2.0, steps=32, method="rk8-compact",
                                 bounds=(-2.0, mu0))
    (fold,) = fam.folds
    assert fold["param"] == pytest.approx(-b0 ** 2 / 4, abs=1e-8)
    assert fam.neimark_sackers == [] and fam.period_doublings == []
    c = cycles.event_curve(fam, fold, "b", (1.0, 3.0))
    assert c.status_names == ("reached_end", "reached_end"), c.message
    b, mu = np.asarray(c.values["b"]), np.asarray(c.values["mu"])
    np.testing.assert_allclose(mu, -b ** 2 / 4, atol=1e-10)
    assert b.min() == pytest.approx(1.0, abs=1e-12) and b.max() == pytest.approx(3.0)
    assert [e["kind"] for e in c.events] == ["fold_neimark_sacker"], c.events
    (e,) = c.events
    assert e["converged"]
    assert e["b"] == pytest.approx(2.0, abs=1e-9) and e["mu"] == pytest.approx(-1.0, abs=1e-9)
    assert e["angle"] == pytest.approx(BETA * np.pi, abs=1e-8)
    mods = sorted(abs(complex(*z)) for z in e["multipliers"])
    np.testing.assert_allclose(mods, 1.0, atol=1e-7)  # the fold's double 1 and the pair
