"""Bad command lines: every one is refused before any work with exit status 2, no
traceback, and a message that names the bad value (or option) and what to do."""

import os

import pytest

from jaxpursuit.cli import main

C3 = ["continue", "--model", "paper3d", "--param", "eta", "--from", "0.3", "--to", "1"]
SW = ["sweep", "--model", "paper3d", "--param", "eta", "--from", "1e-6", "--to", "1",
      "--grid", "a=10:3000:4", "--grid", "omega=0.01:3:4", "--log", "a,omega"]
BD = ["boundary", "--model", "paper3d", "--params", "a,omega", "--set", "a=100",
      "--set", "omega=1"]
SE = ["sensitivity", "--model", "paper3d"]
PO = ["portrait", "--model", "paper2d", "--set", "k=0.5"]
SI = ["simulate", "--model", "paper2d", "--set", "k=0.5"]

CASES = [
    # continue: model, parameters, values
    (["continue", "--model", "nope", "--param", "k", "--from", "0", "--to", "1"], "nope"),
    (["continue", "--model", "no/such/file.py:M", "--param", "k", "--from", "0", "--to", "1"],
     "no/such/file.py"),
    (["continue", "--model", "paper3d", "--param", "zeta", "--from", "0", "--to", "1"], "zeta"),
    (C3 + ["--set", "a=-3"], "'a'"),
    (C3 + ["--set", "a=nan"], "nan"),
    (C3 + ["--set", "a=inf"], "inf"),
    (C3 + ["--set", "a"], "NAME=VALUE"),
    (C3 + ["--set", "a=abc"], "'abc'"),
    (C3 + ["--set", "eta=0.4"], "conflicts"),
    (C3 + ["--set", "foo=1"], "foo"),
    (C3 + ["--param-set", "nope"], "nope"),
    (C3 + ["--x0", "r"], "STATE=VALUE"),
    (C3 + ["--x0", "r=x"], "'x'"),
    (C3 + ["--x0", "q=1"], "q"),
    (C3 + ["--ds-max", "-1"], "ds_max"),
    (C3 + ["--ds-min", "0"], "ds_min"),
    (C3 + ["--tol", "0"], "newton_tol"),
    (C3 + ["--max-steps", "2"], "--max-steps"),
    (C3 + ["--max-steps", "100000000"], "100000000"),
    (["continue", "--model", "paper3d", "--param", "eta", "--from", "nan", "--to", "1"],
     "--from"),
    (["continue", "--model", "paper3d", "--param", "eta", "--from", "0.3", "--to", "inf"],
     "--to"),
    (["continue", "--model", "paper3d", "--param", "eta", "--from", "0.3", "--to", "0.3"],
     "0.3"),
    (C3 + ["--out", "missing_dir/b.csv"], "missing_dir"),
    (C3 + ["--out", "."], "directory"),
    (C3 + ["--out", "b.txt"], "b.txt"),
    (C3 + ["--events", "e.csv"], "e.csv"),
    (C3 + ["--plot", "x.xyz"], "x.xyz"),
    (C3 + ["--plot", "missing_dir/x.png"], "missing_dir"),
    (C3 + ["--level", "k"], "k"),
    # sweep
    (SW + ["--out", "s.csv"], "s.csv"),
    (SW + ["--out", "missing_dir/s.nc"], "missing_dir"),
    (SW + ["--out", "s.nc", "--plot", "h.xyz"], "h.xyz"),
    (SW + ["--out", "s.nc", "--boundary"], "--plot"),
    (SW + ["--out", "s.nc", "--chunk", "0"], "--chunk"),
    (SW + ["--out", "s.nc", "--threads", "0"], "--threads"),
    (SW[:-4] + ["--log", "a", "--out", "s.nc", "--plot", "h.png"], "give --grid twice"),
    (SW + ["--out", "s.nc", "--available", "nan"], "--available"),
    (SW + ["--out", "s.nc", "--available", "-1"], "--available"),
    (SW + ["--out", "s.nc", "--processes", "0"], "--processes"),
    (["sweep", "--model", "paper3d", "--param", "eta", "--from", "nan", "--to", "1",
      "--grid", "a=10:3000:4", "--out", "s.nc"], "--from"),
    (["sweep", "--model", "paper3d", "--param", "eta", "--from", "1", "--to", "1",
      "--grid", "a=10:3000:4", "--out", "s.nc"], "1"),
    (["sweep", "--model", "paper3d", "--param", "eta", "--from", "1e-6", "--to", "1",
      "--grid", "a=10:3000", "--out", "s.nc"], "a=10:3000"),
    (["sweep", "--model", "paper3d", "--param", "eta", "--from", "1e-6", "--to", "1",
      "--grid", "a=10:3000:0", "--out", "s.nc"], "'a'"),
    (["sweep", "--model", "paper3d", "--param", "eta", "--from", "1e-6", "--to", "1",
      "--grid", "a=0:3000:4", "--log", "a", "--out", "s.nc"], "'a'"),
    (["sweep", "--model", "paper3d", "--param", "eta", "--from", "1e-6", "--to", "1",
      "--grid", "a:10", "--out", "s.nc"], "a:10"),
    (["sweep", "--model", "paper3d", "--param", "eta", "--from", "1e-6", "--to", "1",
      "--grid", "a=10:30:4", "--grid", "a=1:2:2", "--out", "s.nc"], "'a'"),
    (["sweep", "--model", "paper3d", "--param", "eta", "--from", "1e-6", "--to", "1",
      "--grid", "zeta=1:2:2", "--out", "s.nc"], "zeta"),
    (SW + ["--out", "s.nc", "--record", "k=0.1:0.9:5"], "'k'"),
    (SW + ["--out", "s.nc", "--set", "S=-1"], "'S'"),
    # boundary and sensitivity
    (BD + ["--out", "b.csv", "--range", "omega=0:3"], "omega"),
    (BD + ["--out", "b.csv", "--range", "omega=0.01:3:5"], "omega=0.01:3:5"),
    (BD + ["--out", "b.csv", "--range", "omega=3:0.01"], "omega=0.01:3"),
    (BD + ["--out", "b.csv", "--range", "a=1:3"], "'a'"),
    (BD + ["--out", "b.txt"], "b.txt"),
    (BD + ["--out", "b.csv", "--plot", "p.xyz"], "p.xyz"),
    (["boundary", "--model", "paper3d", "--params", "a", "--out", "b.csv"], "--params"),
    (["boundary", "--model", "paper3d", "--params", "a,zeta", "--out", "b.csv"], "zeta"),
    (SE + ["--wrt", "zeta"], "zeta"),
    (SE + ["--wrt", "eta"], "eta"),
    (SE + ["--at", "a"], "NAME=VALUE"),
    (SE + ["--json", "missing_dir/s.json"], "missing_dir"),
    # portrait and simulate
    (PO + ["--out", "p.xyz"], "p.xyz"),
    (PO + ["--out", "missing_dir/p.png"], "missing_dir"),
    (PO + ["--out", "p.png", "--starts", "9by7"], "9by7"),
    (PO + ["--out", "p.png", "--starts", "0x3"], "0x3"),
    (PO + ["--out", "p.png", "--xlim", "1"], "--xlim"),
    (PO + ["--out", "p.png", "--json", "p.txt"], "p.txt"),
    (SI + ["--out", "h.txt"], "h.txt"),
    (SI + ["--out", "h.csv", "--plot", "h.xyz"], "h.xyz"),
    (SI + ["--out", "h.csv", "--x0", "q=1"], "q"),
    (SI + ["--out", "h.csv", "--n-save", "1"], "--n-save"),
    (SI + ["--out", "h.csv", "--until-capture", "-1"], "--until-capture"),
    (SI + ["--out", "h.csv", "--max-steps", "2147483648"], "--max-steps"),
    (SI + ["--out", "h.csv", "--throttle", "jump:t=1,k=2"], "jump"),
    # reproduce and models
    (["reproduce", "--out", "README.md"], "README.md"),
    (["models", "nope"], "nope"),
]


@pytest.mark.parametrize("argv, needle", CASES, ids=[" ".join(c[0])[:60] for c in CASES])
def test_bad_command_line(argv, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "README.md").write_text("a file, not a folder\n")
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err
    assert err.startswith("error: "), err
    assert needle in err, err
    # nothing was written where the command was refused
    assert sorted(os.listdir(tmp_path)) == ["README.md"]


def test_table_is_large():
    assert len(CASES) >= 60
