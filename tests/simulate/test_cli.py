"""The ``simulate`` command: CSV columns, capture time, plot, help, clean errors."""

from __future__ import annotations

import csv
import json

import pytest

from jaxpursuit.cli import build_parser, main


def test_simulate_fig9_writes_history(tmp_path, capsys):
    out, png, js = tmp_path / "h.csv", tmp_path / "h.png", tmp_path / "h.json"
    rc = main(["simulate", "--model", "paper3d_rt", "--throttle", "step:t=10,eta=0.66",
               "--until-capture", "1", "--t1", "400", "--n-save", "401", "--out", str(out),
               "--plot", str(png), "--json", str(js)])
    assert rc == 0
    rows = list(csv.DictReader(out.open()))
    assert list(rows[0]) == ["t", "R", "phi", "V", "dRdt", "dphidt", "dVdt", "eta"]
    last = rows[-1]
    assert float(last["t"]) - 10 == pytest.approx(148.9627, abs=1e-4)
    assert float(last["R"]) == pytest.approx(1.0, abs=1e-9)
    assert float(rows[0]["eta"]) == 0.0 and float(last["eta"]) == 0.66
    assert png.stat().st_size > 10_000
    summary = json.loads(js.read_text())
    assert summary["status"] == "captured"
    assert "capture time t = 158.96" in capsys.readouterr().out


def test_help_has_examples(capsys):
    for cmd in ("simulate", "portrait"):
        with pytest.raises(SystemExit):
            build_parser().parse_args([cmd, "--help"])
        text = capsys.readouterr().out
        assert "examples:" in text and f"jaxpursuit {cmd} --model" in text


@pytest.mark.parametrize(
    "extra, match",
    [
        (["--set", "foo=1"], "unknown parameter 'foo'"),
        (["--until-capture", "-1"], "capture radius"),
        (["--throttle", "step:t=1"], "which parameter"),
        (["--throttle", "step:t=1,eta=2,eta2=3"], "two scheduled names"),
        (["--x0", "Q=1"], "unknown state(s) ['Q']"),
        (["--solver", "euler9"], "unknown solver 'euler9'"),
    ],
)
def test_simulate_bad_input_is_a_clean_error(tmp_path, capsys, extra, match):
    rc = main(["simulate", "--model", "paper3d_rt", "--out", str(tmp_path / "x.csv"), *extra])
    assert rc == 2
    assert match in capsys.readouterr().err
