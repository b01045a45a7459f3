"""Phase portraits (the paper's Fig. 5): typed equilibria, trajectories, the figure, the CLI."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jaxpursuit import simulate as sim
from jaxpursuit.cli import main
from jaxpursuit.models import ModelError

FIG5 = {"a": 1.0, "omega": 1.0}


@pytest.fixture(scope="module")
def portraits():
    return {k: sim.portrait_data("paper2d_rt", {"k": k, **FIG5}, n_starts=(3, 3), n_field=5)
            for k in (0.5, 0.95)}


@pytest.mark.parametrize(
    "k, kind, point",
    [(0.5, "stable focus", (0.8660254038, 0.5235987756)),
     (0.95, "stable node", (0.3122498999, 1.2532358975))],
)
def test_fig5_equilibrium_and_type(portraits, k, kind, point):
    d = portraits[k]
    assert [e["type"] for e in d.equilibria] == [kind]
    e = d.equilibria[0]
    np.testing.assert_allclose(e["x"], point, atol=1e-9)
    assert e["n_unstable"] == 0
    # docs/reference-values.md: det J = 1, tr J = -k/r*
    lam = np.array(e["eigvals"])
    assert np.prod(lam).real == pytest.approx(1.0, abs=1e-12)
    assert np.sum(lam).real == pytest.approx(-k / math.sqrt(1 - k * k), abs=1e-12)


def test_portrait_trajectories_and_field(portraits):
    d = portraits[0.5]
    assert d.axes == ("R", "phi") and d.xlim == (0.0, 2.0)
    assert len(d.trajectories) == 18 and set(d.directions) == {1, -1}
    X, Y, U, V = d.field
    assert X.shape == (5, 5)
    ok = np.isfinite(U)
    # unit arrows relative to the window
    np.testing.assert_allclose(np.hypot(U[ok] / 2.0, V[ok] / (2 * math.pi)), 1.0)
    # forward trajectories that stay in the window end near the stable focus
    ends = [y[-1] for y, s in zip(d.trajectories, d.directions) if s > 0]
    near = [np.hypot(*(p - [0.8660254038, 0.5235987756])) < 1e-3 for p in ends]
    assert sum(near) >= 5


def test_phase_portrait_figure(portraits, tmp_path):
    from jaxpursuit.plot.portrait import phase_portrait

    out = tmp_path / "p.png"
    fig = phase_portrait(portraits[0.95], path=out)
    assert out.stat().st_size > 10_000
    assert "stable node" in fig.axes[0].get_legend().get_texts()[0].get_text()


def test_portrait_command(tmp_path, capsys):
    out = tmp_path / "fig5.png"
    js = tmp_path / "eq.json"
    rc = main(["portrait", "--model", "paper2d", "--real-time", "--set", "k=0.5", "--set",
               "a=1", "--set", "omega=1", "--starts", "3x3", "--field", "5", "--out", str(out),
               "--json", str(js)])
    assert rc == 0 and out.exists()
    text = capsys.readouterr().out
    assert "stable focus: R=0.8660254038, phi=0.5235987756" in text
    import json

    eq = json.loads(js.read_text())["equilibria"]
    assert eq[0]["type"] == "stable focus"


def test_portrait_bad_input(capsys, tmp_path):
    rc = main(["portrait", "--model", "paper2d", "--set", "kk=0.5", "--out",
               str(tmp_path / "x.png")])
    assert rc == 2 and "unknown parameter 'kk'" in capsys.readouterr().err
    rc = main(["portrait", "--model", "paper3d_rt", "--real-time", "--axes", "R,q", "--out",
               str(tmp_path / "x.png")])
    assert rc == 2 and "portrait axes" in capsys.readouterr().err
    with pytest.raises(ModelError, match="window for 'r'"):
        sim.portrait_data("paper2d", xlim=(1.0, 1.0))
