"""The command line's conveniences and the small API contracts they rest on."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit.cli import main
from jaxpursuit.models import ModelError

from .conftest import C1, C2, ETA_E


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"jaxpursuit {jp.__version__}"


def test_models_by_name(capsys):
    assert main(["models", "paper3d"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("paper3d:") and "paper2d:" not in out
    assert main(["models", "aero3d"]) == 0
    assert "set textbook" in capsys.readouterr().out


def test_continue_without_out_prints_the_summary(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc = main(["--quiet", "continue", "--model", "paper3d", "--param", "eta", "--from", "0.3",
               "--to", "1"])
    cap = capsys.readouterr()
    assert rc == 0 and cap.err == ""  # --quiet: no progress lines
    assert cap.out.startswith("boundary: ")
    line = [s for s in cap.out.splitlines() if s.strip().startswith("boundary:")][-1]
    assert float(line.split("eta=")[1].split()[0]) == pytest.approx(ETA_E, rel=1e-10)
    assert list(tmp_path.iterdir()) == []  # nothing written without --out


def test_parameter_set_values():
    aero = jp.get_model("aero3d")
    vals = aero.parameter_set("textbook")
    assert vals["CL0"] == 0.0 and vals["K"] == pytest.approx(0.113670)
    vals["K"] = 9.0  # a copy: the model's set is unchanged
    assert aero.parameter_set("textbook")["K"] == pytest.approx(0.113670)
    with pytest.raises(ModelError, match="its sets are: .*textbook"):
        aero.parameter_set("nope")
    from jaxpursuit.cli import parse_sets

    got = parse_sets(["K=0.2"], aero, "textbook")
    assert got["K"] == 0.2 and got["CD0"] == pytest.approx(0.102259)


def test_constants_defaults_and_types():
    c = jp.constants({})
    assert c == jp.constants()
    assert all(isinstance(v, float) for v in c.values())
    assert c["C1"] == pytest.approx(C1, rel=1e-15) and c["C2"] == pytest.approx(C2, rel=1e-15)
    assert c["eta_engage"] == pytest.approx(ETA_E, rel=1e-15)
    assert c["V_max"] == pytest.approx(math.sqrt(2 * 49817.6 / (1.225 * 37.16 * 0.1423)),
                                       rel=1e-15)
    # arrays broadcast
    arr = jp.constants({"a": np.array([100.0, 200.0])})
    np.testing.assert_allclose(arr["C2"], [C2, 2 * C2], rtol=1e-15)


def test_model_wrap_periodic_states():
    m = jp.get_model("paper2d")
    x = jnp.array([[0.5, 7.0], [0.5, -4.0], [0.5, math.pi]])
    w = np.asarray(m.wrap(x))
    np.testing.assert_allclose(w[:, 0], 0.5)
    np.testing.assert_allclose(w[:, 1], [7.0 - 2 * math.pi, -4.0 + 2 * math.pi, math.pi],
                               atol=1e-15)


def test_event_brackets_in_increasing_order():
    b = jp.continuation("paper3d", 0.3, 1.0, param="eta")
    for e in b.event_list():
        lo, hi = e["bracket"]
        assert lo <= e["param"] <= hi or not e["converged"]
        assert lo <= hi


LORENZ = '''
import jax.numpy as jnp
import jaxpursuit as jp

def f(x, p):
    X, Y, Z = x
    return jnp.stack([p["sigma"] * (Y - X), X * (p["rho"] - Z) - Y, X * Y - p["beta"] * Z])

MODEL = jp.Model("lorenz_cli", f, ("X", "Y", "Z"),
                 {"sigma": jp.Param(10.0), "rho": jp.Param(2.0), "beta": jp.Param(8.0 / 3.0)},
                 guess=(1.6, 1.6, 1.0))
'''


@pytest.mark.slow
def test_user_model_long_branch_with_default_settings(tmp_path, capsys):
    """A branch of arclength ~40 (Lorenz, rho from 2 to 30) reaches its end with the
    command line's defaults (the step bound scales with the range) and finds the Hopf point
    rho_H = sigma (sigma + beta + 3) / (sigma - beta - 1) = 470/19."""
    path = tmp_path / "lorenz.py"
    path.write_text(LORENZ)
    rc = main(["continue", "--model", f"{path}:MODEL", "--param", "rho", "--from", "2",
               "--to", "30"])
    out = capsys.readouterr().out
    assert rc == 0 and out.startswith("reached_end"), out
    hopf = [s for s in out.splitlines() if s.strip().startswith("hopf:")]
    assert len(hopf) == 1
    assert float(hopf[0].split("rho=")[1].split()[0]) == pytest.approx(470 / 19, rel=1e-10)


@pytest.mark.slow
def test_sweep_where_no_point_can_start_says_why(tmp_path, capsys):
    """--from 1 --to 1e-6: no equilibrium at full throttle on any of these circles (the
    pursuer outruns every target), so no grid point gives an answer: exit 2 and the
    reason, not a map of NaN."""
    out = tmp_path / "s.nc"
    rc = main(["sweep", "--model", "paper3d", "--param", "eta", "--from", "1", "--to", "1e-6",
               "--grid", "a=10:100:2", "--grid", "omega=0.01:0.1:2", "--log", "a,omega",
               "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "no grid point gave an answer" in err and "start_failed" in err


def test_x64_is_required(tmp_path):
    """Importing the package leaves JAX's settings alone; a computation without float64
    stops with a message saying how to switch it on; the command line switches it on."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "JAX_ENABLE_X64": "0"}
    code = ("import jax, jaxpursuit as jp\n"
            "print(jax.numpy.zeros(1).dtype)\n"
            "try:\n"
            "    jp.continuation('paper2d', 0.1, 0.9, param='k')\n"
            "except jp.Float64Required as e:\n"
            "    print(e)\n"
            "try:\n"
            "    jp.Settings(ds=0.1)\n"
            "except jp.Float64Required as e:\n"
            "    print('settings:', e)\n")
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                       timeout=120)
    out = r.stdout.splitlines()
    assert out[0] == "float32", r.stderr
    assert out[1].startswith("jaxpursuit computes in float64, and JAX's 64-bit mode is off: "
                             "call jax.config.update('jax_enable_x64', True)")
    # settings made before float64 is on: the same error, not a float32 value and a warning
    assert out[2].startswith("settings: jaxpursuit computes in float64"), r.stdout
    assert "truncated" not in r.stderr, r.stderr
    r = subprocess.run([sys.executable, "-m", "jaxpursuit.cli", "-q", "continue", "--model",
                        "paper2d", "--param", "k", "--from", "0.1", "--to", "0.9", "--out",
                        str(tmp_path / "b.csv")], env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    first = open(tmp_path / "b.csv").read().splitlines()[1].split(",")
    assert float(first[1]) == pytest.approx(math.sqrt(1 - 0.1**2), rel=1e-14)  # float64
