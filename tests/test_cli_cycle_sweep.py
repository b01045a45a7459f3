"""The ``cycles --switch`` option at a branch point of cycles and the ``cycle-sweep``
command, on textbook models given as files (beside ``test_cli_cycles.py``: its long tests
in a file of their own, so the two test workers share them)."""

import csv
import json

import pytest

from jaxpursuit.cli import main

PITCHFORK = '''
import jax.numpy as jnp
import jaxpursuit as jp

def f(x, p):  # a Hopf normal form in (x, y) beside a pitchfork in z
    r2 = x[0] ** 2 + x[1] ** 2
    return jnp.stack([x[0] - x[1] - r2 * x[0], x[0] + x[1] - r2 * x[1],
                      p["lam"] * x[2] - x[2] ** 3])

MODEL = jp.Model("cycle_pitchfork_cli", f, ("x", "y", "z"), {"lam": jp.Param(-0.3)},
                 guess=(0.0, 0.0, 0.0))
'''

HOPF = '''
import jax.numpy as jnp
import jaxpursuit as jp

def f(x, p):  # z' = (mu + i w) z - |z|^2 z: cycles of radius sqrt(mu), period 2 pi / w
    r2 = x[0] ** 2 + x[1] ** 2
    return jnp.stack([(p["mu"] - r2) * x[0] - p["w"] * x[1],
                      p["w"] * x[0] + (p["mu"] - r2) * x[1]])

MODEL = jp.Model("hopf_sweep_cli", f, ("x", "y"), {"mu": jp.Param(0.0), "w": jp.Param(2.0)},
                 guess=(0.0, 0.0))
'''


@pytest.fixture
def hopf(tmp_path):
    path = tmp_path / "hopf.py"
    path.write_text(HOPF)
    return f"{path}:MODEL"


@pytest.mark.slow
def test_cycles_switch_at_a_branch_point_of_cycles(tmp_path, capsys):
    """cycles --switch 1: the cycle x^2 + y^2 = 1, z = 0 (period 2 pi) has a branch point
    of cycles at lam = 0, where the cycles z = +-sqrt(lam) branch off; the two switched
    families (the two sides of the point) are those two."""
    path = tmp_path / "pf.py"
    path.write_text(PITCHFORK)
    out, ev = tmp_path / "c.csv", tmp_path / "e.json"
    rc = main(["cycles", "--model", f"{path}:MODEL", "--param", "lam", "--from", "-0.3",
               "--to", "0.3", "--orbit", "x=1", "--orbit", "y=0", "--orbit", "z=0",
               "--ds", "0.05", "--ds-max", "0.1", "--switch", "1", "--out", str(out),
               "--events", str(ev), "--method", "rk8-compact"])  # the smaller program
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "branch point of cycles: lam=" in text
    assert "switched cycles, one side: reached_end" in text
    assert "switched cycles, other side: reached_end" in text
    events = json.loads(ev.read_text())["cycles"]
    (bp,) = events[0]["branch_points"]
    assert abs(bp["param"]) < 1e-10
    assert not events[1]["branch_points"] and not events[1]["folds"]
    rows = list(csv.DictReader(out.open()))
    for family, sign in (("2", 1.0), ("3", -1.0)):
        mine = [r for r in rows if r["family"] == family]
        lam = [float(r["lam"]) for r in mine]
        z = [float(r["z_max"]) for r in mine]
        assert lam[-1] == pytest.approx(0.3, abs=1e-12) and min(lam) > 0
        assert all(abs(zi - sign * li ** 0.5) < 1e-9 for zi, li in zip(z, lam))
        assert all(float(r["period"]) == pytest.approx(2 * 3.141592653589793, abs=1e-9)
                   for r in mine)
        assert all(r["stable"] == "True" for r in mine)


@pytest.mark.parametrize("extra, msg", [
    ([], "at least one --grid"),
    (["--grid", "w=1:3:4", "--hopf", "0"], "--hopf counts from 1"),
    (["--grid", "w=1:3:4", "--at", "0.9"], "--at 0.9 is outside"),
    (["--grid", "w=1:3:4", "--grid", "w=1:2:3"], "given twice"),
    (["--grid", "q=1:3:4"], "q"),
    (["--grid", "w=1:3:4", "--chunk", "0"], "--chunk"),
])
def test_cycle_sweep_argument_errors(hopf, capsys, tmp_path, extra, msg):
    rc = main(["cycle-sweep", "--model", hopf, "--param", "mu", "--from", "-0.5", "--to",
               "0.5", "--out", str(tmp_path / "s.nc")] + extra)
    err = capsys.readouterr().err
    assert rc == 2 and msg in err, err
    assert "Traceback" not in err
    assert not (tmp_path / "s.nc").exists()


@pytest.mark.slow
def test_cycle_sweep_from_hopf_points(tmp_path, capsys):
    """cycle-sweep over w: at each grid point the family from its Hopf point at mu = 0;
    at mu = 0.25 the cycle has period 2 pi / w and radius 0.5 (the closed form)."""
    import numpy as np
    import xarray as xr

    path = tmp_path / "hopf.py"
    path.write_text(HOPF)
    out = tmp_path / "s.nc"
    rc = main(["cycle-sweep", "--model", f"{path}:MODEL", "--param", "mu", "--from", "-0.5",
               "--to", "0.5", "--grid", "w=1:3:5", "--at", "0.25", "--out", str(out),
               "--method", "rk8-compact"])  # the same steps, in the smaller program
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "5 grid points: 5 reached_end" in text
    ds = xr.open_dataset(out)
    w = ds["w"].values
    np.testing.assert_allclose(ds["period"].values[:, 0], 2 * np.pi / w, rtol=1e-9)
    np.testing.assert_allclose(ds["x_max"].values[:, 0], 0.5, rtol=1e-6)  # RK grid
    assert np.all(np.isnan(ds["fold"].values))
