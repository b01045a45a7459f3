"""A fold of cycles continued in two parameters, from the command line: ``jaxpursuit cycles
--curve fold`` continues the family from an orbit to its fold of cycles and follows that
fold in a second parameter (:func:`jaxpursuit.cycles.event_curve`, on the family's own
shooting problem, through :func:`jaxpursuit.curves.event_curve`). On
``z' = (mu + i w) z + b |z|^2 z - |z|^4 z`` the cycles are
``|z|^2 = (b +- sqrt(b^2 + 4 mu)) / 2``, which meet in a fold at ``mu = -b^2/4``; beside a
turning pair (``quintic_torus.py``) the fold curve meets a curve of Neimark-Sacker points
in a fold-Neimark-Sacker point. (The same normal form beside a half-twisted pair,
``quintic_flip.py``, adds a fold-flip on that curve; its doubling curve, which meets the
fold there, is checked in ``test_pd_ns_curves.py``.)"""

import csv
import json

import numpy as np
import pytest

from jaxpursuit.cli import main
from tests.cycles import quintic_torus
from tests.cycles.quintic_torus import BETA

TORUS_FILE = quintic_torus.__file__

pytestmark = pytest.mark.slow


def test_fold_of_cycles_as_a_curve_from_the_command_line(tmp_path, capsys):
    """On ``quintic_torus.py`` (b = 5/2) the family from the outer cycle at mu = -1/2
    reaches its fold at mu = -25/16 = -b^2/4; the fold continued over b in [1, 3] is
    mu = -b^2/4 to 1e-11, both halves reaching the ends of the range, with the period
    2 pi / w, and none of an equilibrium's tests is reported along it. Its one event is
    the fold-Neimark-Sacker point (-1, 2), where the pair beside the cycles, with the
    multipliers exp((alpha +- i beta) T), alpha = b + mu/2 - 3/2, reaches the unit
    circle at the angle beta T = 0.8 pi: along the curve the fold's double multiplier 1
    is divided out of the characteristic polynomial before the pairs are tested."""
    out, png, ev = tmp_path / "fold.csv", tmp_path / "fold.png", tmp_path / "events.json"
    b0, mu0 = 2.5, -0.5
    r = float(np.sqrt((b0 + np.sqrt(b0 ** 2 + 4 * mu0)) / 2))  # the outer cycle
    rc = main(["cycles", "--model", f"{TORUS_FILE}:MODEL", "--param", "mu", "--from",
               str(mu0), "--to", "-2", "--set", f"b={b0}", "--orbit", f"x={r!r}",
               "--orbit", "y=0", "--orbit", "u=0", "--orbit", "v=0", "--steps", "32",
               "--curve", "fold", "--curve-range", "b=1:3", "--curve-out", str(out),
               "--curve-plot", str(png), "--events", str(ev),
               "--method", "rk8-compact"])  # a curve differentiates the flow twice
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "fold of cycles: mu=-1.5625  " in text, text
    assert "fold in (mu, b)" in text and text.count("reached_end") >= 3
    summary = text[text.index("fold in (mu, b)"):].splitlines()
    # the title, the points and statuses, the one event, what it wrote
    assert len(summary) == 4 and summary[2].split() == ["fold_neimark_sacker", "at",
                                                        "mu=-1,", "b=2"], summary
    with open(out) as fh:
        rows = list(csv.DictReader(fh))
    b, mu = (np.array([float(row[k]) for row in rows]) for k in ("b", "mu"))
    assert b.min() == pytest.approx(1.0, abs=1e-12) and b.max() == pytest.approx(3.0)
    np.testing.assert_allclose(mu, -b ** 2 / 4, atol=1e-11)
    np.testing.assert_allclose([float(row["period"]) for row in rows], np.pi, rtol=1e-9)
    assert png.stat().st_size > 10_000
    # the point itself, to the refinement's accuracy, from the events file
    with open(ev) as fh:
        curve = json.load(fh)["curve"]
    assert curve["event"] == "fold" and curve["params"] == ["mu", "b"]
    (e,) = curve["events"]
    assert e["kind"] == "fold_neimark_sacker" and e["converged"]
    assert e["b"] == pytest.approx(2.0, abs=1e-9) and e["mu"] == pytest.approx(-1.0, abs=1e-9)
    assert e["angle"] == pytest.approx(BETA * np.pi, abs=1e-8)
    mods = sorted(abs(complex(*z)) for z in e["multipliers"])
    np.testing.assert_allclose(mods, 1.0, atol=1e-7)  # the fold's double 1 and the pair
