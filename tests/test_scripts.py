"""Each script's --quick mode: runs and checks one number against a closed form/oracle."""

import runpy
import sys

import pytest

SCRIPTS = {
    "paper_branches": "engagement at eta = 0.650135524393",
    "throttle_sweep": "closed form",
    "design_tradeoff": "Tm -1.0000000000, CD +1.0000000000",
    "capture_map": "oracle 148.9627 s",
    "custom_model": "engagement at eta = 0.650135524393",
}


@pytest.mark.parametrize("name", list(SCRIPTS))
def test_script_quick(name, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", [f"{name}.py", "--quick", "--out", str(tmp_path)])
    runpy.run_path(f"scripts/{name}.py", run_name="__main__")
    assert SCRIPTS[name] in capsys.readouterr().out
