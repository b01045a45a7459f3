"""A fold of cycles continued in two parameters, from the command line: ``jaxpursuit cycles
--curve fold`` continues the family from an orbit to its fold of cycles and follows that
fold in a second parameter (:func:`jaxpursuit.cycles.event_curve`, on the family's own
shooting problem, through :func:`jaxpursuit.curves.event_curve`), on the model of
``quintic_flip.py``: the fold is at ``mu = -b^2/4`` and meets a period doubling at
``b = 5/2``."""

import csv
import pathlib

import numpy as np
import pytest

from jaxpursuit.cli import main

pytestmark = pytest.mark.slow

MODEL_FILE = pathlib.Path(__file__).with_name("quintic_flip.py")


def test_fold_of_cycles_as_a_curve_from_the_command_line(tmp_path, capsys):
    """From the stable outer cycle at mu = -1/2 (b = 2) the family reaches its fold at
    mu = -1 = -b^2/4; the fold continued over b in [1, 3] is mu = -b^2/4 to 1e-11, both
    halves reaching the ends of the range, with the period 2 pi / w, and its one
    codimension-two point is the fold-flip at b = 5/2 (to 1e-9)."""
    out, png = tmp_path / "fold.csv", tmp_path / "fold.png"
    r = float(np.sqrt((2.0 + np.sqrt(2.0)) / 2))  # the outer cycle at mu = -1/2, b = 2
    rc = main(["cycles", "--model", f"{MODEL_FILE}:MODEL", "--param", "mu", "--from", "-0.5",
               "--to", "-2", "--orbit", f"x={r!r}", "--orbit", "y=0", "--orbit", "u=0",
               "--orbit", "v=0", "--steps", "32",
               "--curve", "fold", "--curve-range", "b=1:3", "--curve-out", str(out),
               "--curve-plot", str(png),
               "--method", "rk8-compact"])  # a curve differentiates the flow twice
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "fold of cycles: mu=-1  " in text or "fold of cycles: mu=-0.99999999" in text, text
    assert "fold in (mu, b)" in text and text.count("reached_end") >= 3
    (line,) = [ln for ln in text.splitlines() if ln.strip().startswith("fold_flip")]
    b_ff = float(line.split("b=")[1].split()[0])
    assert b_ff == pytest.approx(2.5, abs=1e-9) and "not converged" not in line
    assert "zero_hopf" not in text and "bogdanov" not in text
    with open(out) as fh:
        rows = list(csv.DictReader(fh))
    b, mu = (np.array([float(row[k]) for row in rows]) for k in ("b", "mu"))
    assert b.min() == pytest.approx(1.0, abs=1e-12) and b.max() == pytest.approx(3.0)
    np.testing.assert_allclose(mu, -b ** 2 / 4, atol=1e-11)
    np.testing.assert_allclose([float(row["period"]) for row in rows], np.pi, rtol=1e-9)
    assert png.stat().st_size > 10_000
