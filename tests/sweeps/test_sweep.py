"""The reachable engagement set against the closed form; checkpoints, devices, bad grids."""

import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

import jaxpursuit as jp
from jaxpursuit import sweep
from jaxpursuit.batch import GridError
from jaxpursuit.cli import main

A = np.geomspace(20.0, 2500.0, 11)
W = np.geomspace(0.02, 2.5, 9)
REC = [0.2, 0.5]
V_MAX = 124.02180604770
KW = dict(log=("a", "omega"), record=REC, chunk=32, progress=False)


def eta_closed(a, w):
    return 1.225 * 37.16 * 0.1423 * (a * w) ** 2 / (2 * 49817.6)


@pytest.fixture(scope="module")
def ds():
    return sweep("paper3d", "eta", 1e-5, 1.0, {"a": A, "omega": W}, **KW)


def test_eta_min_closed_form(ds):
    ref = eta_closed(A[:, None], W[None, :])
    em = ds["eta_min"].values
    assert em.shape == (11, 9) and list(ds["eta_min"].dims) == ["a", "omega"]
    has = np.isfinite(em)
    assert has.sum() > 40
    assert np.max(np.abs(em[has] - ref[has]) / ref[has]) < 1e-8
    # where no engagement was found the closed form is above the end value (or below start)
    assert np.all((ref[~has] > 1.0) | (ref[~has] < 1e-5))
    feas = ds["feasible"].values
    aw = A[:, None] * W[None, :]
    decided = feas >= 0
    assert np.array_equal(feas[decided] == 1, aw[decided] < V_MAX)
    assert np.all(feas[aw > V_MAX] == 0)
    # the focus/node throttle is 0.8 eta_min (k = 2/sqrt 5)
    fn = ds["eta_focus_node"].values
    assert np.nanmax(np.abs(fn[has] - 0.8 * ref[has]) / ref[has]) < 1e-8
    assert ds["eta_min"].attrs["units"] == "-" and ds["a"].attrs["units"] == "m"
    assert ds.attrs["model"] == "paper3d"


def test_recorded_equilibria(ds):
    c = jp.constants(jp.paper3d.parameters(a=A[:, None], omega=W[None, :]))
    for j, eta in enumerate(REC):
        k = np.sqrt(eta * np.asarray(c["C1"]) / np.asarray(c["C2"]))
        got = ds["k"].isel(eta_rec=j).values
        ok = k < 1
        assert np.nanmax(np.abs(got[ok] - k[ok])) < 1e-10
        assert np.all(np.isnan(got[~ok]))
        r = ds["r"].isel(eta_rec=j).values
        assert np.nanmax(np.abs(r[ok] - np.sqrt(1 - k[ok] ** 2))) < 1e-9
        # the speed eigenvalue -2 C2 k is among the recorded ones
        lam = ds["eig_re"].isel(eta_rec=j).values
        sp = -2 * np.asarray(c["C2"]) * k
        d = np.min(np.abs(lam - sp[..., None]), axis=-1)
        assert np.nanmax(d[ok]) < 1e-9
        assert np.all(ds["n_unstable"].isel(eta_rec=j).values[ok] == 0)


@pytest.mark.slow
def test_failed_lanes_only_in_their_own_cells(ds):
    """omega = 1e-4: at the start throttle the pursuer is already faster than the target
    (no equilibrium), so those lanes cannot start. They are continued again from 1e-3
    times the start: at a = 224 m that finds the engagement (eta_min = 3.3e-8, the closed
    form); at a = 20 m (eta_min = 2.6e-10) it still cannot start, and that lane is flagged
    and NaN. The other lanes of the same chunk are the fixture's values bit for bit."""
    # all of A x three omegas: 33 lanes, two chunks of the fixture's 32 (its program)
    iw = [3, 6]
    bad = sweep("paper3d", "eta", 1e-5, 1.0, {"a": A, "omega": [1e-4, W[3], W[6]]}, **KW)
    st = bad["status"].values
    assert st[0, 0] == jp.STATUS.index("start_failed")
    assert np.isnan(bad["eta_min"].values[0, 0]) and bad["feasible"].values[0, 0] == -1
    assert bad["eta_start"].values[0, 0] == pytest.approx(1e-8)
    assert bad["eta_min"].values[5, 0] == pytest.approx(eta_closed(A[5], 1e-4), rel=1e-8)
    assert bad["feasible"].values[5, 0] == 1 and bad["eta_start"].values[5, 0] == 1e-8
    assert np.all(bad["eta_start"].values[:, 1:] == 1e-5)
    no_restart = sweep("paper3d", "eta", 1e-5, 1.0, {"a": A, "omega": [1e-4, W[3], W[6]]},
                       restart=None, **KW)
    assert np.all(no_restart["status"].values[:, 0] == jp.STATUS.index("start_failed"))
    ref = ds.isel(omega=iw)
    for name in ("eta_min", "feasible", "eta_focus_node", "status", "n_steps", "k"):
        assert np.array_equal(bad[name].values[:, 1:], ref[name].values, equal_nan=True), name


# a finer grid for the seeded method: 13 x 11 points, every second one a branch (7 x 6 =
# 42 coarse lanes, in chunks of the fixture's 32: its compiled program); small a omega,
# where eta_min is below the start (restarted lanes), and a omega above V_max (no
# engagement up to eta = 1) make cells whose corners differ
A2 = np.geomspace(20.0, 2500.0, 13)
W2 = np.geomspace(0.02, 2.5, 11)


def test_seeded_equals_branches():
    """The seeded method against a branch per point (and the closed forms): the same
    answers to 1e-10 wherever it located a point; every kind of point present."""
    kw = dict(KW, record=[0.2, 0.5])
    ref = sweep("paper3d", "eta", 1e-5, 1.0, {"a": A2, "omega": W2}, **kw)
    got = sweep("paper3d", "eta", 1e-5, 1.0, {"a": A2, "omega": W2},
                method=jp.sweeps.Seeded(stride=2), **kw)
    how = got["method"].values
    assert set(np.unique(how)) == {0, 1, 2} and np.sum(how == 1) >= 20
    assert np.all(ref["method"].values == 0) and got.attrs["method"] == "seeded"
    for name in ("eta_min", "eta_focus_node", "k", "r", "phi", "eig_re", "eig_im"):
        a, b = ref[name].values, got[name].values
        assert np.array_equal(np.isnan(a), np.isnan(b)), name
        fin = np.isfinite(a)
        assert np.max(np.abs(a[fin] - b[fin]) / np.maximum(np.abs(a[fin]), 1e-300)
                      * (np.abs(a[fin]) > 1e-8) + np.abs(a[fin] - b[fin])
                      * (np.abs(a[fin]) <= 1e-8)) < 1e-10, name
    for name in ("feasible", "binding", "status", "eta_focus_node_converged", "n_unstable",
                 "type", "eta_start"):
        assert np.array_equal(ref[name].values, got[name].values), name
    em = got["eta_min"].values
    closed = eta_closed(A2[:, None], W2[None, :])
    fin = np.isfinite(em)
    assert np.max(np.abs(em[fin] - closed[fin]) / closed[fin]) < 1e-12
    fn = got["eta_focus_node"].values
    assert np.nanmax(np.abs(fn[fin] - 0.8 * closed[fin]) / closed[fin]) < 1e-10
    # located points cost no branch
    assert np.all(got["n_steps"].values[how == 1] == 0)
    # chunks in threads (the default on a CPU: one per core) or one at a time: bit for bit
    one = sweep("paper3d", "eta", 1e-5, 1.0, {"a": A2, "omega": W2},
                method=jp.sweeps.Seeded(stride=2), workers=1, **kw)
    for name in got.data_vars:
        assert np.array_equal(one[name].values, got[name].values, equal_nan=True), name


def test_threads_do_not_change_the_map(ds):
    """Four chunks one at a time and three at once: the same dataset, bit for bit."""
    one = sweep("paper3d", "eta", 1e-5, 1.0, {"a": A, "omega": W}, workers=1, **KW)
    three = sweep("paper3d", "eta", 1e-5, 1.0, {"a": A, "omega": W}, workers=3, **KW)
    for name in ds.data_vars:
        for other in (one, three):
            assert np.array_equal(other[name].values, ds[name].values, equal_nan=True), name
    with pytest.raises(GridError, match="workers must be a whole number >= 1, got 0"):
        sweep("paper3d", "eta", 1e-5, 1.0, {"a": A, "omega": W}, workers=0, **KW)


def test_sweep_method_errors():
    with pytest.raises(GridError, match="not a sweep method"):
        sweep("paper3d", "eta", 1e-5, 1.0, {"a": A, "omega": W}, method="fast", **KW)
    with pytest.raises(GridError, match="stride must be an integer >= 2"):
        jp.sweeps.Seeded(stride=1)
    with pytest.raises(GridError, match="resume"):
        sweep("paper3d", "eta", 1e-5, 1.0, {"a": A2, "omega": W2}, method="seeded",
              out="x.nc", resume=True, **KW)


def test_killed_and_resumed_equals_uninterrupted(tmp_path, ds):
    out = tmp_path / "s.nc"

    class Stop(Exception):
        pass

    def kill_after_two(i, n, done, total, el):
        if i == 1:
            raise Stop

    with pytest.raises(Stop):  # one chunk at a time: two are done when it stops
        sweep("paper3d", "eta", 1e-5, 1.0, {"a": A, "omega": W}, out=str(out), workers=1,
              **{**KW, "progress": kill_after_two})
    chunks = sorted(pathlib.Path(f"{out}.chunks").glob("chunk_*.npz"))
    assert len(chunks) == 2 and not out.exists()
    # without --resume an unfinished checkpoint is not overwritten
    with pytest.raises(GridError, match="resume"):
        sweep("paper3d", "eta", 1e-5, 1.0, {"a": A, "omega": W}, out=str(out), **KW)
    # a different sweep may not resume it
    with pytest.raises(GridError, match="different"):
        sweep("paper3d", "eta", 1e-5, 0.9, {"a": A, "omega": W}, out=str(out), resume=True,
              **KW)
    done = []
    res = sweep("paper3d", "eta", 1e-5, 1.0, {"a": A, "omega": W}, out=str(out), resume=True,
                workers=1, **{**KW, "progress": lambda i, *a: done.append(i)})
    assert done == [0, 1, 2, 3]
    assert not pathlib.Path(f"{out}.chunks").exists()
    disk = xr.load_dataset(out, engine="scipy")
    for name in ds.data_vars:
        for other in (res, disk):
            assert np.array_equal(np.asarray(other[name].values), np.asarray(ds[name].values),
                                  equal_nan=True), name


@pytest.mark.slow
def test_two_devices_same_dataset(tmp_path, ds):
    script = tmp_path / "run.py"
    out = tmp_path / "two.nc"
    script.write_text(
        "import numpy as np, jax, jaxpursuit\n"
        "from jaxpursuit import sweep\n"
        "assert jax.device_count() == 2\n"
        f"sweep('paper3d', 'eta', 1e-5, 1.0, {{'a': np.geomspace(20.0, 2500.0, 11), "
        f"'omega': np.geomspace(0.02, 2.5, 9)}}, log=('a', 'omega'), record={REC!r}, "
        f"chunk=32, progress=False, out={str(out)!r})\n"
    )
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2")
    subprocess.run([sys.executable, str(script)], check=True, env=env, timeout=600)
    two = xr.load_dataset(out, engine="scipy")
    # each device runs exactly the program and the chunks one device would: bit for bit
    for name in ds.data_vars:
        assert np.array_equal(two[name].values, ds[name].values, equal_nan=True), name


@pytest.mark.parametrize(
    "grid, kw, match",
    [
        ({}, {}, "no axes"),
        ({"a": []}, {}, "empty"),
        ({"a": [-1.0, 10.0]}, {"log": ("a",)}, "logarithmic"),
        ({"wingspan": [1.0, 2.0]}, {}, "not a parameter"),
        ({"a": [10.0, 20.0]}, {"params": {"a": 5.0}}, "both a grid axis"),
        ({"eta": [0.1, 0.2]}, {}, "continuation parameter"),
        ({"a": [10.0, -20.0]}, {}, "'a'"),
    ],
)
def test_bad_grids(grid, kw, match):
    with pytest.raises((GridError, jp.ModelError), match=match):
        sweep("paper3d", "eta", 1e-5, 1.0, grid, progress=False, **kw)


def test_sweep_cli(tmp_path, capsys):
    out, png = tmp_path / "c.nc", tmp_path / "c.png"
    rc = main(["sweep", "--model", "paper3d", "--param", "eta", "--from", "1e-5", "--to", "1",
               "--grid", "a=20:2500:11", "--grid", "omega=0.02:2.5:9", "--log", "a,omega",
               "--record", "eta=0.2:0.5:2", "--chunk", "32", "--out", str(out),
               "--plot", str(png)])
    assert rc == 0
    d = xr.load_dataset(out, engine="scipy")
    ref = eta_closed(d["a"].values[:, None], d["omega"].values[None, :])
    em = d["eta_min"].values
    ok = np.isfinite(em)
    assert np.max(np.abs(em[ok] - ref[ok]) / ref[ok]) < 1e-8
    assert json.loads(d.attrs["fixed_parameters"])["Tm"] == 49817.6
    assert png.stat().st_size > 10_000
    assert main(["sweep", "--model", "paper3d", "--param", "eta", "--from", "1e-5", "--to",
                 "1", "--grid", "a=-1:10:3", "--log", "a", "--out", str(out)]) == 2
    assert "logarithmic" in capsys.readouterr().err
    # the seeded method from the command line: the same map (the programs of
    # test_seeded_equals_branches: its grid, stride and chunk)
    args = ["sweep", "--model", "paper3d", "--param", "eta", "--from", "1e-5", "--to", "1",
            "--grid", "a=20:2500:13", "--grid", "omega=0.02:2.5:11", "--log", "a,omega",
            "--record", "eta=0.2:0.5:2", "--chunk", "32", "--out", str(out)]
    capsys.readouterr()
    assert main(args + ["--method", "seeded", "--stride", "2"]) == 0
    assert "points located from their neighbours" in capsys.readouterr().out
    d = xr.load_dataset(out, engine="scipy")
    assert d.attrs["method"] == "seeded" and np.sum(d["method"].values == 1) >= 20
    em = d["eta_min"].values
    ok = np.isfinite(em)
    ref = eta_closed(d["a"].values[:, None], d["omega"].values[None, :])
    assert np.max(np.abs(em[ok] - ref[ok]) / ref[ok]) < 1e-12
    capsys.readouterr()
    assert main(args + ["--method", "seeded", "--stride", "1"]) == 2
    assert "--stride must be at least 2" in capsys.readouterr().err
