"""Progress reports: the first part carries the compilation, rates are measured after it."""

import io
import time

from jaxpursuit._progress import Progress


def test_progress_lines_exclude_the_compilation_from_the_rate():
    out = io.StringIO()  # not a terminal: one line per update
    p = Progress("sweep paper3d", 300, stream=out)
    time.sleep(0.2)  # the "compilation" in the first part
    p.update(100)
    time.sleep(0.1)
    p.update(200)
    p.close()
    lines = out.getvalue().splitlines()
    assert lines[0] == "[sweep paper3d] 300 points: compiling (cached on disk for the next run)"
    assert "first part with compilation" in lines[1] and "100/300 points" in lines[1]
    rate = float(lines[2].split("(")[1].split()[0])
    # 100 points in ~0.1 s after the first part: about 1000 points/s, not 200/0.3 s
    assert 400 < rate < 1100
    assert lines[3].startswith("[sweep paper3d] done: 300 points in ")


def test_progress_disabled_prints_nothing():
    out = io.StringIO()
    p = Progress("x", 10, enabled=False, stream=out)
    p.update(5)
    p.close()
    assert out.getvalue() == ""


def test_ensemble_reports_its_chunks(capsys):
    import numpy as np

    from jaxpursuit import simulate as sim

    e = sim.ensemble("paper2d", np.array([[0.9, 0.4]] * 6), params={"k": 0.5}, t1=1.0,
                     chunk_size=2, workers=1, progress=True)
    assert e.status_names == ["finished"] * 6
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("[ensemble paper2d] 6 trajectories: compiling")
    assert [ln.split("]")[1].split(",")[0].strip() for ln in err[1:4]] == [
        "2/6 trajectories", "4/6 trajectories", "6/6 trajectories"]
    assert err[-1].startswith("[ensemble paper2d] done: 6 trajectories in ")
