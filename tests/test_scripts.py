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


#: scripts whose --quick run takes a minute or more: checked with -m slow
SLOW = {"custom_model", "throttle_sweep", "design_tradeoff"}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n
                                  for n in SCRIPTS])
def test_script_quick(name, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", [f"{name}.py", "--quick", "--out", str(tmp_path)])
    runpy.run_path(f"scripts/{name}.py", run_name="__main__")
    assert SCRIPTS[name] in capsys.readouterr().out
