"""Two processes of one JAX cluster (loopback coordinator, CPU) against one process: the
same dataset bit for bit; a process killed mid-sweep, then ``--resume`` on another number
of processes completes the same dataset."""

import json
import pathlib
import sys

import numpy as np
import pytest
import xarray as xr

from jaxpursuit import sweep
from jaxpursuit.batch import ChunkStore, GridError, missing_chunks, run_chunked
from jaxpursuit.batch.launch import launch
from jaxpursuit.cli import main

HERE = pathlib.Path(__file__).parent
DELTA = np.linspace(-0.6, 0.6, 40)  # the CLI's delta=-0.6:0.6:40
CLI = ["sweep", "--model", "deviated", "--param", "k", "--from", "0.05", "--to", "0.99",
       "--grid", "delta=-0.6:0.6:40", "--chunk", "4"]


@pytest.fixture(scope="module")
def ref():
    """One process, one device: the reference (10 chunks of 4 points)."""
    return sweep("deviated", "k", 0.05, 0.99, {"delta": DELTA}, chunk=4, progress=False)


def same(a, b):
    assert list(a.data_vars) == list(b.data_vars) and a.attrs == b.attrs
    for name in list(a.data_vars) + list(a.coords):
        x, y = a[name].values, b[name].values
        assert x.dtype == y.dtype and np.array_equal(x, y, equal_nan=True), name
        assert a[name].attrs == b[name].attrs, name


@pytest.mark.slow
def test_two_processes_bit_for_bit(tmp_path, ref, capsys):
    out = tmp_path / "two.nc"
    assert main(CLI + ["--out", str(out), "--processes", "2"]) == 0
    err = capsys.readouterr().err
    assert "[launch] 2 processes, coordinator 127.0.0.1:" in err and "[sweep p0/2]" in err
    assert not pathlib.Path(f"{out}.chunks").exists()
    same(xr.load_dataset(out, engine="scipy"), ref)


@pytest.mark.slow
def test_killed_process_then_resume(tmp_path, ref, capsys):
    out, log = tmp_path / "k.nc", tmp_path / "groups"
    store = pathlib.Path(f"{out}.chunks")
    rc = launch([sys.executable, str(HERE / "_worker.py"), "kill", str(out), str(log)], 2,
                store=store)
    err = capsys.readouterr().err
    assert rc == 128 + 9, err
    assert "process 1" in err and "SIGKILL" in err and "--resume" in err
    # process 1 saved two groups before it died; process 0 (slow) was stopped mid-run
    assert int(pathlib.Path(f"{log}.1").read_text()) == 2
    miss = missing_chunks(store)
    assert miss and len(miss) < 10 and f"{len(miss)} chunks missing" in err
    assert not out.exists()
    # resume on one process (a different number): only the missing chunks are computed
    assert main(CLI + ["--out", str(out), "--resume"]) == 0
    assert not store.exists()
    same(xr.load_dataset(out, engine="scipy"), ref)


def test_stuck_process_barrier_timeout(tmp_path):
    """The cluster path (JAXPURSUIT_* variables, no launcher): a process that hangs makes
    the final barrier time out; process 0 names the chunk that process 1 still holds."""
    import os
    import subprocess

    from jaxpursuit.batch.launch import free_port

    env = dict(os.environ, JAXPURSUIT_COORDINATOR=f"127.0.0.1:{free_port()}",
               JAXPURSUIT_NUM_PROCESSES="2", JAXPURSUIT_BARRIER_TIMEOUT="2")
    procs = [subprocess.Popen([sys.executable, str(HERE / "_worker.py"), "stuck",
                               str(tmp_path / "st"), "-"], stdout=subprocess.PIPE, text=True,
                              env=dict(env, JAXPURSUIT_PROCESS_ID=str(i))) for i in (0, 1)]
    outs = [p.communicate(timeout=120)[0] for p in procs]
    assert [p.returncode for p in procs] == [3, 3], outs
    # process 0 reports the one chunk process 1 held; process 1 saved it before it, too,
    # reached the (failed) barrier, so a resume would only assemble
    assert len(json.loads(outs[0].split("IncompleteRun ")[1])) == 1
    assert missing_chunks(tmp_path / "st") == []


def test_worker_command_line_round_trip():
    from jaxpursuit.cli import build_parser
    from jaxpursuit.cli.sweep import _argv

    argv = CLI + ["--log", "delta", "--set", "delta=0.1", "--record", "k=0.2:0.5:2",
                  "--out", "x.nc", "--resume", "--processes", "3", "--available", "0.7"]
    a = build_parser().parse_args(argv)
    b = build_parser().parse_args(_argv(a))
    assert {**vars(a), "processes": 1, "func": None} == {**vars(b), "func": None}


def test_single_process_needs_nothing(tmp_path):
    """Without the distributed runtime the store and run are the single-process ones."""
    store = ChunkStore(tmp_path / "s", {"x": 1}, resume=False)
    res = run_chunked(lambda v: {"y": v["x"] * 2}, {"x": np.arange(7.0)}, 3, store=store,
                      progress=False)
    assert np.array_equal(res["y"], np.arange(7.0) * 2) and missing_chunks(store.path) == []
    with pytest.raises(GridError, match="resume"):
        ChunkStore(tmp_path / "s", {"x": 1}, resume=False)
    assert launch([sys.executable, "-c", "import sys; sys.exit(3)"], 2) == 3


@pytest.mark.slow
def test_capture_map_two_processes(tmp_path):
    """Ensembles (capture-time maps) run on the same mechanism: 2 processes, same data."""
    import jaxpursuit as jp

    kw = dict(model="paper2d", grid={"k": [1.5, 2.0, 2.5], "phi": [0.0, 0.5, 1.0]},
              x0={"r": 1.0}, r_capture=1e-9, t1=20.0, chunk_size=2)
    out = tmp_path / "cap.nc"
    assert launch([sys.executable, str(HERE / "_worker.py"), "capture", str(out),
                   json.dumps(kw)], 2) == 0
    one = jp.simulate.capture_time_map(**kw)
    two = xr.load_dataset(out, engine="scipy")
    assert not pathlib.Path(f"{out}.chunks").exists()
    for name in one.data_vars:
        assert np.array_equal(one[name].values, two[name].values, equal_nan=True), name
