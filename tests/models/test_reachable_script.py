"""scripts/reachable_set.py --quick: the F18-SA sweep through (1000 m, 0.1 rad/s) against
docs/reference-values.md (it shares the sweep kernel of the aero_sweeps fixture)."""

import runpy
import sys

import pytest


@pytest.mark.slow
def test_reachable_set_quick(tmp_path, monkeypatch, capsys, aero_sweeps):
    monkeypatch.setattr(sys, "argv", ["reachable_set.py", "--quick", "--out", str(tmp_path)])
    runpy.run_path("scripts/reachable_set.py", run_name="__main__")
    out = capsys.readouterr().out
    assert "(reference 0.68683838)" in out and "= 0.68683838" in out
    assert "binding limit = closed form at 100.0% of the points" in out
    assert (tmp_path / "reachable_set.png").stat().st_size > 20_000
    assert (tmp_path / "reachable_F18-SA.nc").exists()
