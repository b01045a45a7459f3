"""The ``cycles`` command and ``continue --switch``, on textbook models given as files."""

import csv
import json

import pytest

from jaxpursuit.cli import main

VDP = '''
import jax.numpy as jnp
import jaxpursuit as jp

def f(x, p):  # x'' - (mu - x^2) x' + x = 0: a regular Hopf point at mu = 0; Van der Pol at 1
    return jnp.stack([x[1], (p["mu"] - x[0] ** 2) * x[1] - x[0]])

MODEL = jp.Model("vdp_cli", f, ("x", "v"), {"mu": jp.Param(0.0)}, guess=(0.0, 0.0))
'''

TRANS = '''
import jax.numpy as jnp
import jaxpursuit as jp

MODEL = jp.Model("trans_switch_cli", lambda x, p: jnp.stack([p["lam"] * x[0] - x[0] ** 2]),
                 ("x",), {"lam": jp.Param(-1.0)}, guess=(0.0,))
'''



@pytest.fixture
def vdp(tmp_path):
    path = tmp_path / "vdp.py"
    path.write_text(VDP)
    return f"{path}:MODEL"


@pytest.mark.parametrize("extra, msg", [
    (["--hopf", "0"], "--hopf counts from 1"),
    (["--switch", "0"], "--switch counts branch points of cycles from 1"),
    (["--hopf", "1", "--orbit", "x=2", "--orbit", "v=0"], "not both"),
    (["--orbit", "x=2"], "missing v"),
    (["--state", "q"], "'q' is not a state"),
    (["--steps", "4"], "--steps >= 8"),
    (["--transient", "-1"], "--transient"),
    (["--max-period", "nan"], "--max-period"),
    (["--out", "c.txt"], ".csv"),
    (["--curve", "fold"], "--curve needs --curve-range"),
    (["--curve-out", "c.csv"], "go with --curve KIND"),
    (["--curve", "fold", "--curve-range", "mu=0:1", "--curve-out", "c.csv"],
     "a second parameter"),
    (["--curve", "fold", "--curve-range", "q=0:1", "--curve-out", "c.csv"], "'q'"),
    (["--curve", "fold", "--curve-range", "mu", "--curve-out", "c.csv"], "NAME=LO:HI"),
    (["--curve", "fold", "--curve-range", "mu=0:1", "--curve-out", "c.txt"], ".csv"),
])
def test_cycles_argument_errors(vdp, capsys, extra, msg):
    rc = main(["cycles", "--model", vdp, "--param", "mu", "--from", "-0.5", "--to", "1"]
              + extra)
    err = capsys.readouterr().err
    assert rc == 2 and msg in err, err
    assert "Traceback" not in err


@pytest.mark.slow
def test_cycles_from_hopf_van_der_pol(vdp, tmp_path, capsys):
    """x'' - (mu - x^2) x' + x = 0: a supercritical Hopf point at mu = 0 (amplitude
    2 sqrt(mu), period 2 pi); at mu = 1 the equation is Van der Pol's, whose period is
    6.66328685932313 and amplitude 2.00862 (x_max)."""
    out, ev, fig = tmp_path / "c.csv", tmp_path / "e.json", tmp_path / "c.png"
    rc = main(["cycles", "--model", vdp, "--param", "mu", "--from", "-0.5", "--to", "1",
               "--out", str(out), "--events", str(ev), "--plot", str(fig),
               "--method", "rk8-compact"])  # rk8's steps in the smaller program
    text = capsys.readouterr().out
    assert rc == 0, text
    rows = list(csv.DictReader(out.open()))
    assert float(rows[0]["period"]) == pytest.approx(2 * 3.141592653589793, rel=1e-2)
    last = rows[-1]
    assert float(last["mu"]) == pytest.approx(1.0, abs=1e-12)
    assert float(last["period"]) == pytest.approx(6.66328685932313, abs=1e-8)
    assert float(last["x_max"]) == pytest.approx(2.00862, abs=2e-3)  # on the RK grid
    assert all(r["stable"] == "True" for r in rows)
    assert all(float(r["trivial_error"]) < 1e-8 for r in rows)
    events = json.loads(ev.read_text())
    (hopf,) = [e for e in events["equilibria"] if e["kind"] == "hopf"]
    assert hopf["param"] == pytest.approx(0.0, abs=1e-10)
    assert events["cycles"][0]["family"] == 1
    assert fig.stat().st_size > 10_000


@pytest.mark.slow
def test_continue_switch_transcritical(tmp_path, capsys):
    """continue --switch 1 on x' = lam x - x^2: from the trivial branch's branch point at
    lam = 0 onto x = lam, both halves with --both; the CSV is the new branch."""
    path = tmp_path / "trans.py"
    path.write_text(TRANS)
    out, fig = tmp_path / "b.csv", tmp_path / "b.png"
    rc = main(["continue", "--model", f"{path}:MODEL", "--param", "lam", "--from", "-1",
               "--to", "1", "--switch", "1", "--both", "--out", str(out), "--plot", str(fig)])
    text = capsys.readouterr().out
    assert rc == 0 and text.startswith("reached_end"), text
    rows = list(csv.DictReader(out.open()))
    lam = [float(r["lam"]) for r in rows]
    assert min(lam) == pytest.approx(-1.0, abs=1e-12) and max(lam) == pytest.approx(1.0)
    assert max(abs(float(r["x"]) - float(r["lam"])) for r in rows) < 1e-12
    assert "branch_point" in text and fig.stat().st_size > 10_000
    assert main(["continue", "--model", f"{path}:MODEL", "--param", "lam", "--from", "-1",
                 "--to", "1", "--switch", "2"]) == 2
    assert "1 branch point(s), not 2" in capsys.readouterr().err
