"""A fold of cycles continued in two parameters, from the command line: ``jaxpursuit cycles
--curve fold`` continues the family from an orbit to its fold of cycles and follows that
fold in a second parameter (:func:`jaxpursuit.cycles.event_curve`, on the family's own
shooting problem, through :func:`jaxpursuit.curves.event_curve`). On
``z' = (mu + i w) z + b |z|^2 z - |z|^4 z`` the cycles are
``|z|^2 = (b +- sqrt(b^2 + 4 mu)) / 2``, which meet in a fold at ``mu = -b^2/4``. (The
same normal form beside a half-twisted pair, ``quintic_flip.py``, adds a fold-flip on
that curve; its doubling curve, which meets the fold there, is checked in
``test_pd_ns_curves.py``.)"""

import csv

import numpy as np
import pytest

from jaxpursuit.cli import main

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
