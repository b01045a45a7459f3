import csv
import json

import pytest

from jaxpursuit.cli import main

from .conftest import ETA_E


def test_continue_paper3d_files(tmp_path, capsys):
    out, ev, png = tmp_path / "b.csv", tmp_path / "e.json", tmp_path / "d.png"
    rc = main(["continue", "--model", "paper3d", "--param", "eta", "--from", "0.3", "--to", "1",
               "--out", str(out), "--events", str(ev), "--plot", str(png)])
    assert rc == 0
    rows = list(csv.DictReader(open(out)))
    assert list(rows[0])[:4] == ["eta", "r", "phi", "k"]
    assert {"eig0_re", "eig0_im", "eig2_im", "n_unstable", "type"} <= set(rows[0])
    assert rows[0]["type"] == "stable focus" and rows[-2]["type"] == "stable node"
    assert float(rows[-1]["eta"]) == pytest.approx(ETA_E, abs=1e-12)
    assert rows[-1]["type"] == "undefined"  # exactly at r = 0
    events = json.load(open(ev))
    kinds = [e["kind"] for e in events]
    assert "type_change" in kinds and "boundary" in kinds and "level" in kinds
    for e in events:
        assert set(e) >= {"kind", "param", "state", "converged"}
        assert set(e["state"]) == {"r", "phi", "k"}
    lvl = [e for e in events if e["kind"] == "level"][0]
    assert lvl["expr"] == "k=1" and lvl["param"] == pytest.approx(ETA_E, abs=1e-8)
    assert png.stat().st_size > 10_000


def test_continue_through_singular(tmp_path):
    out = tmp_path / "c.csv"
    rc = main(["continue", "--model", "paper2d", "--param", "k", "--from", "-1", "--to", "1",
               "--through-singular", "--out", str(out)])
    assert rc == 0
    rows = list(csv.DictReader(open(out)))
    rs = [float(r["r"]) for r in rows]
    assert min(rs) < -0.99 and max(rs) > 0.99


def test_models_listing(capsys):
    assert main(["models"]) == 0
    text = capsys.readouterr().out
    assert "paper3d" in text and "Tm" in text and "rad/s" in text


@pytest.mark.parametrize(
    "argv, msg",
    [
        (["continue", "--model", "nope", "--param", "k", "--from", "0", "--to", "1",
          "--out", "x.csv"], "unknown model"),
        (["continue", "--model", "paper3d", "--param", "eta", "--from", "0.3", "--to", "1",
          "--set", "a=-3", "--out", "x.csv"], "'a'"),
        (["continue", "--model", "paper3d", "--param", "eta", "--from", "0.3", "--to", "1",
          "--set", "eta=0.4", "--out", "x.csv"], "conflicts"),
        (["continue", "--model", "paper3d", "--param", "eta", "--from", "0.3", "--to", "1",
          "--set", "foo=1", "--out", "x.csv"], "unknown parameter 'foo'"),
    ],
)
def test_cli_bad_input(argv, msg, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert msg in capsys.readouterr().err


def test_cli_cannot_start(tmp_path, capsys):
    rc = main(["continue", "--model", "paper3d", "--param", "eta", "--from", "0.9", "--to", "1",
               "--out", str(tmp_path / "x.csv")])
    assert rc == 2
    assert "could not start" in capsys.readouterr().err
