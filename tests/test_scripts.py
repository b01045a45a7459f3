import runpy
import sys


def test_paper_branches_quick(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["paper_branches.py", "--quick", "--out", str(tmp_path)])
    runpy.run_path("scripts/paper_branches.py", run_name="__main__")
    assert "engagement at eta = 0.650135524393" in capsys.readouterr().out
