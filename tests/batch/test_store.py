"""Fault campaign of the chunk checkpoint store: a sweep process SIGKILLed at a random chunk
and resumed (bit for bit), damaged chunks, a truncated meta.json, an edited model, two
writers at once, stale and foreign locks, and inputs that fail validation."""

import json
import os
import pathlib
import random
import re
import signal
import socket
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
import xarray as xr

from jaxpursuit.batch import ChunkStore, GridError, StoreError, StoreLocked, break_lock, run_chunked
from jaxpursuit.cli import main

# -- a store run with a cheap function (numpy, no compilation), in this process or not ------
N, C = 32, 4  # 8 chunks
X = np.arange(N, dtype=float) * 0.37


def fn(v):
    x = np.asarray(v["x"])
    return {"y": np.sin(x) * np.exp(-x / 7.0), "n": (x * 3).astype(np.int32)}


REF = fn({"x": X})
WORKER = f"N, C = {N}, {C}\n" + textwrap.dedent("""
    import os, sys, time
    import numpy as np
    from jaxpursuit.batch import ChunkStore, StoreError, run_chunked
    path, resume = sys.argv[1], sys.argv[2] == "resume"
    delay = float(os.environ.get("STORE_TEST_DELAY", "0"))
    gate = os.environ.get("STORE_TEST_GATE")
    def fn(v):
        time.sleep(delay)
        x = np.asarray(v["x"])
        while gate and x[0] > 0 and not os.path.exists(gate):  # chunks after the first
            time.sleep(0.01)
        return {"y": np.sin(x) * np.exp(-x / 7.0), "n": (x * 3).astype(np.int32)}
    try:
        store = ChunkStore(path, {"kind": "store test", "n": N}, resume)
        res = run_chunked(fn, {"x": np.arange(N, dtype=float) * 0.37}, C, store=store,
                          progress=False, jit=False)
    except StoreError as e:
        print(f"refused: {e}", flush=True)
        sys.exit(2)
    np.savez(path + ".result.npz", **res)
    store.remove()
""")


def worker(tmp_path, store, resume=False, delay=0.0, gate=None):
    script = tmp_path / "worker.py"
    script.write_text(WORKER)
    env = dict(os.environ, STORE_TEST_DELAY=str(delay), STORE_TEST_GATE=str(gate or ""))
    return subprocess.Popen([sys.executable, str(script), str(store),
                             "resume" if resume else "new"], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def chunks(store) -> list[str]:
    return sorted(p.name for p in pathlib.Path(store).glob("chunk_*.npz"))


def wait_for_chunks(store, k, proc, timeout=120.0):
    t = time.monotonic()
    while len(chunks(store)) < k:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t < timeout, "the worker wrote no chunk in time"
        time.sleep(0.005)


class Stop(Exception):
    pass


def partial(store, n_done: int, meta=None):
    """A run stopped (exception) after its first ``n_done`` chunks."""
    def stop(i, *a):
        if i == n_done - 1:
            raise Stop

    with pytest.raises(Stop):
        run_chunked(fn, {"x": X}, C, store=ChunkStore(store, meta or {"kind": "t"}, False),
                    progress=stop, jit=False)
    assert len(chunks(store)) == n_done


def resumed(store, meta=None, seen=None):
    def traced(v):
        if seen is not None:
            seen.append(int(round(v["x"][0] / 0.37)) // C)
        return fn(v)

    s = ChunkStore(store, meta or {"kind": "t"}, resume=True)
    return run_chunked(traced, {"x": X}, C, store=s, progress=False, jit=False), s


def equal(a, b):
    assert sorted(a) == sorted(b)
    for k in a:
        assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k]), k


def test_sigkill_at_a_random_chunk_then_resume(tmp_path):
    """A real process SIGKILLed from outside (at a random chunk, at a random moment in
    it: computing, writing or between), then resumed: the result of an uninterrupted run,
    bit for bit, and only the chunks it lacked were computed."""
    seed = random.randrange(1 << 30)
    rng = random.Random(seed)
    store = tmp_path / "s.chunks"
    p = worker(tmp_path, store, delay=0.05)
    k = rng.randrange(1, N // C - 1)
    wait_for_chunks(store, k, p)
    time.sleep(rng.uniform(0.0, 0.05))
    p.send_signal(signal.SIGKILL)
    p.communicate()
    assert p.returncode == -signal.SIGKILL, f"seed {seed}"
    have = chunks(store)
    assert k <= len(have) < N // C and (store / "lock").exists(), f"seed {seed}"
    seen = []
    res, _ = resumed_meta(store, seen)
    equal(res, REF)
    assert sorted(seen) == [i for i in range(N // C) if f"chunk_{i:06d}.npz" not in have]


def resumed_meta(store, seen):
    """Resume with the worker's meta (the lock of the killed worker is taken over)."""
    def traced(v):
        seen.append(int(round(v["x"][0] / 0.37)) // C)
        return fn(v)

    s = ChunkStore(store, {"kind": "store test", "n": N}, resume=True)
    return run_chunked(traced, {"x": X}, C, store=s, progress=False, jit=False), s


def test_damaged_chunks_are_named_deleted_and_recomputed_first(tmp_path, capsys):
    store = tmp_path / "d.chunks"
    partial(store, 6)
    f = [store / f"chunk_{i:06d}.npz" for i in range(6)]
    blob = f[1].read_bytes()
    f[1].write_bytes(blob[: len(blob) // 2])  # truncated
    f[3].write_bytes(b"")  # zero bytes
    raw = bytearray(f[2].read_bytes())  # a flipped byte in the middle
    raw[len(raw) // 2] ^= 0xFF
    f[2].write_bytes(bytes(raw))
    with np.load(f[4]) as z:  # valid zip, data altered, old checksum kept
        d = {k: z[k] for k in z.files}
    d["y"] = d["y"] + 1e-16
    np.savez(f[4], **d)
    (store / "chunk_000099.npz").write_bytes(b"x")  # a chunk the plan does not have
    capsys.readouterr()
    seen = []
    res, s = resumed(store, seen=seen)
    err = capsys.readouterr().err
    equal(res, REF)
    # verified when the store opened, before any chunk was computed; each one named
    assert sorted(e.index for e in s.discarded) == [1, 2, 3, 4, 99]
    for i, why in ((1, "unreadable"), (2, "unreadable"), (3, "unreadable (0 bytes"),
                   (4, "its checksum does not match"), (99, "the run has only 8 chunks")):
        assert f"chunk {i} ({store / f'chunk_{i:06d}.npz'}) is damaged: {why}" in err, err
    # computed again: the damaged and the missing ones, each once; the good ones not
    assert sorted(seen) == [1, 2, 3, 4, 6, 7]


def test_truncated_meta_is_named(tmp_path):
    store = tmp_path / "m.chunks"
    partial(store, 2)
    meta = store / "meta.json"
    meta.write_text(meta.read_text()[:20])
    with pytest.raises(StoreError, match=f"metadata {re.escape(str(meta))} is unreadable "
                       ".*delete"):
        resumed(store)
    meta.unlink()
    with pytest.raises(StoreError, match="no meta.json"):
        resumed(store)


def test_a_different_computation_is_refused_with_what_changed(tmp_path):
    store = tmp_path / "c.chunks"
    partial(store, 2, {"kind": "t", "grid": "abc", "settings": {"ds": 0.05}})
    with pytest.raises(StoreError, match=r"different computation.*settings\.ds: 0\.05 -> "
                       r"0\.1.*delete"):
        resumed(store, {"kind": "t", "grid": "abc", "settings": {"ds": 0.1}})
    with pytest.raises(StoreError, match=r"grid: \"abc\" -> \"abd\""):
        resumed(store, {"kind": "t", "grid": "abd", "settings": {"ds": 0.05}})
    # equal values compare equal however they are spelled (NaN is NaN, 1 is 1.0)
    nan = tmp_path / "nan.chunks"
    partial(nan, 2, {"start": float("nan"), "fixed": {"a": 1}})
    equal(resumed(nan, {"start": float("nan"), "fixed": {"a": 1.0}})[0], REF)
    # a store of another software version (a recorded key) is refused too
    m = json.loads((store / "meta.json").read_text())
    m["store"]["jax"] = "0.0.1"
    (store / "meta.json").write_text(json.dumps(m))
    with pytest.raises(StoreError, match=r"store\.jax: \"0\.0\.1\" -> "):
        resumed(store, {"kind": "t", "grid": "abc", "settings": {"ds": 0.05}})


def test_two_writers(tmp_path):
    """A second run on a store in use is refused (naming the writer's pid and host), both
    when it opens the store and when it tries to take the lock, and writes nothing; the
    first completes with the right result."""
    store, gate = tmp_path / "w.chunks", tmp_path / "go"
    a = worker(tmp_path, store, gate=gate)  # waits at its second chunk until the gate opens
    wait_for_chunks(store, 1, a)
    # this process is the second writer, with and without --resume
    who = f"being written by another run (pid {a.pid} on host {socket.gethostname()}, since "
    for resume in (True, False):
        with pytest.raises(StoreLocked, match=re.escape(who)):
            ChunkStore(store, {"kind": "store test", "n": N}, resume)
    s = ChunkStore(tmp_path / "other", {"kind": "store test", "n": N}, True)
    s.path = store  # as if it had opened the store just before the first run locked it
    with pytest.raises(StoreLocked, match=re.escape(who)):
        run_chunked(fn, {"x": X}, C, store=s, progress=False, jit=False)
    assert chunks(store) == ["chunk_000000.npz"] and (store / "meta.json").exists()
    gate.touch()
    out, err = a.communicate(timeout=120)
    assert a.returncode == 0, err
    assert not store.exists()
    with np.load(f"{store}.result.npz") as z:
        equal({k: z[k] for k in z.files}, REF)


def test_stale_and_foreign_locks(tmp_path, capsys):
    store = tmp_path / "l.chunks"
    partial(store, 3)
    # a lock of a process that is gone (this host): taken over, with a note
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    lock = store / "lock"
    lock.write_text(json.dumps({"pid": dead.pid, "host": socket.gethostname(),
                                "since": "then"}))
    capsys.readouterr()
    res, s = resumed(store)
    equal(res, REF)
    assert f"took over the lock of pid {dead.pid}" in capsys.readouterr().err
    s.remove()
    # a lock from another host: this host cannot tell, so the user decides
    partial(store, 3)
    lock.write_text(json.dumps({"pid": 1, "host": "elsewhere.example", "since": "then"}))
    with pytest.raises(StoreLocked, match="pid 1 on host elsewhere.example.*delete "
                       + re.escape(str(lock))):
        resumed(store)
    assert break_lock(store) and not lock.exists()
    equal(resumed(store)[0], REF)


def test_lock_of_this_process(tmp_path, monkeypatch):
    """A run in this process still holds the store (opened by a relative path, then by
    an absolute one): a second one is refused; after a failed run the lock is given back
    and a resume goes on."""
    monkeypatch.chdir(tmp_path)
    store = tmp_path / "p.chunks"
    inner = {}

    def nested(v):
        if not inner:
            with pytest.raises(StoreLocked, match=f"pid {os.getpid()}"):
                run_chunked(fn, {"x": X}, C, store=ChunkStore(store, {"kind": "t"}, True),
                            progress=False, jit=False)
            inner["refused"] = True
        return fn(v)

    s = ChunkStore("p.chunks", {"kind": "t"}, False)
    equal(run_chunked(nested, {"x": X}, C, store=s, progress=False, jit=False), REF)
    assert inner == {"refused": True}
    s.remove()
    partial(store, 2)
    assert not (store / "lock").exists()
    equal(resumed(store)[0], REF)


def test_failures_leave_no_store(tmp_path):
    store = tmp_path / "v.chunks"
    for chunk, match in ((0, "--chunk must be at least 1, got 0"), (-3, "got -3")):
        with pytest.raises(GridError, match=match):
            run_chunked(fn, {"x": X}, chunk, store=ChunkStore(store, {}, False))
        assert not store.exists()

    def broken(v):
        raise RuntimeError("bad field")

    with pytest.raises(RuntimeError, match="bad field"):
        run_chunked(broken, {"x": X}, C, store=ChunkStore(store, {}, False), jit=False)
    assert not store.exists()
    # a store with no finished chunk (a run killed before its first) is started afresh
    store.mkdir()
    (store / "meta.json").write_text("{\"other\": 1}")
    equal(run_chunked(fn, {"x": X}, C, store=ChunkStore(store, {}, False), progress=False,
                      jit=False), REF)


def test_sweep_validation_leaves_no_store(tmp_path, capsys):
    out = tmp_path / "z.nc"
    cli = ["sweep", "--model", "deviated", "--param", "k", "--from", "0.05", "--to", "0.99",
           "--grid", "delta=-0.6:0.6:4", "--out", str(out)]
    assert main(cli + ["--chunk", "0"]) == 2
    assert "--chunk must be at least 1, got 0" in capsys.readouterr().err
    assert not pathlib.Path(f"{out}.chunks").exists() and not out.exists()


# -- real sweeps of a user's model file -----------------------------------------------------
TOY = textwrap.dedent('''
    import jax.numpy as jnp

    from jaxpursuit import Model, Param

    GAIN = 1.0


    def f(x, p):
        return jnp.stack([p["mu"] - GAIN * x[0] ** 2 + p["a"] * x[1], x[0] - p["b"] * x[1]])


    def equilibrium(p):
        c = p["a"] / p["b"]
        x = (c + jnp.sqrt(c * c + 4.0 * GAIN * p["mu"])) / (2.0 * GAIN)
        return jnp.stack([x, x / p["b"]])


    toy = Model("toy", f, ("x", "y"), {"mu": Param(1.0), "a": Param(0.1),
                                       "b": Param(1.0, lower=0.5)},
                equilibrium=equilibrium, guess=(1.0, 1.0), levels=("x=1.5",))
''')
SLOW_SAVE = textwrap.dedent("""
    import sys, time
    import jaxpursuit.batch._store as st
    save = st.ChunkStore.save
    def slow(self, i, data):
        save(self, i, data)
        time.sleep(0.3)
    st.ChunkStore.save = slow
    from jaxpursuit.cli import main
    sys.exit(main(sys.argv[1:]))
""")


@pytest.fixture(scope="module")
def toy_file(tmp_path_factory):
    """The user's model file and the sweep command of it."""
    d = tmp_path_factory.mktemp("toy")
    (d / "toy.py").write_text(TOY)
    cli = ["sweep", "--model", f"{d / 'toy.py'}:toy", "--param", "mu", "--from", "1",
           "--to", "4", "--grid", "a=0:0.3:4", "--grid", "b=1:2:4", "--chunk", "4"]
    return d, cli


@pytest.fixture(scope="module")
def toy(toy_file):
    """... and its uninterrupted dataset (one compilation of the sweep)."""
    d, cli = toy_file
    assert main(cli + ["--out", str(d / "ref.nc")]) == 0
    return d, cli, xr.load_dataset(d / "ref.nc", engine="scipy")


def same(a, b):
    assert list(a.data_vars) == list(b.data_vars) and a.attrs == b.attrs
    for name in list(a.data_vars) + list(a.coords):
        x, y = a[name].values, b[name].values
        assert x.dtype == y.dtype and np.array_equal(x, y, equal_nan=True), name


@pytest.mark.slow
def test_sweep_sigkilled_then_resumed_bit_for_bit(toy, tmp_path, capsys):
    """A real sweep command SIGKILLed from outside at a random chunk, then resumed with
    the same command plus --resume: the uninterrupted dataset, bit for bit."""
    d, cli, ref = toy
    out = tmp_path / "k.nc"
    store = pathlib.Path(f"{out}.chunks")
    (tmp_path / "slow.py").write_text(SLOW_SAVE)
    seed = random.randrange(1 << 30)
    rng = random.Random(seed)
    k = rng.randrange(1, 4)
    p = subprocess.Popen([sys.executable, str(tmp_path / "slow.py"), *cli, "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_chunks(store, k, p, timeout=300)
    time.sleep(rng.uniform(0.0, 0.3))
    p.send_signal(signal.SIGKILL)
    p.communicate()
    assert p.returncode == -signal.SIGKILL and not out.exists(), f"seed {seed}"
    assert 1 <= len(chunks(store)) <= 4
    capsys.readouterr()
    assert main(cli + ["--out", str(out), "--resume"]) == 0, f"seed {seed}"
    assert f"took over the lock of pid {p.pid}" in capsys.readouterr().err
    assert not store.exists()
    same(xr.load_dataset(out, engine="scipy"), ref)


def test_sweep_of_an_edited_model_is_refused(toy_file, tmp_path, capsys, monkeypatch):
    """The model file edited between the kill and --resume: refused, naming what changed
    (the field, the equilibrium, the source), nothing computed and the chunks kept; so is a
    resume with another end value. The first run's chunks here come from a stand-in of
    the sweep's kernel (the store and its identity are the sweep's own; a refusal comes
    before any compilation)."""
    import jaxpursuit.sweeps as sweeps

    d, cli = toy_file
    out = tmp_path / "e.nc"
    store = pathlib.Path(f"{out}.chunks")
    real = sweeps.run_chunked

    def first_two_chunks(fn, inputs, chunk, store=None, **kw):
        def stop(i, *a):
            if i == 1:
                raise Stop

        return real(lambda v: {"eng": np.zeros(len(v["a"]))}, inputs, chunk, store=store,
                    progress=stop, jit=False)

    monkeypatch.setattr(sweeps, "run_chunked", first_two_chunks)
    with pytest.raises(Stop):
        main(cli + ["--out", str(out)])
    monkeypatch.setattr(sweeps, "run_chunked", real)
    kept = chunks(store)
    assert len(kept) == 2 and not (store / "lock").exists()
    src = d / "toy.py"
    try:
        src.write_text(TOY.replace("GAIN = 1.0", "GAIN = 1.25"))
        r = subprocess.run([sys.executable, "-m", "jaxpursuit.cli", *cli, "--out", str(out),
                            "--resume"], capture_output=True, text=True, timeout=300)
    finally:
        src.write_text(TOY)
    assert r.returncode == 2, r.stderr
    err = r.stderr
    assert f"error: checkpoint directory {store} belongs to a different computation" in err
    assert "model_fingerprint.f: " in err and "model_fingerprint.source: " in err
    assert "model_fingerprint.equilibrium: " in err and "Traceback" not in err
    for what in ("grid", "stop", "settings", "chunk", "store."):
        assert f"; {what}" not in err and f": {what}" not in err, what
    assert chunks(store) == kept and not out.exists()
    # the same model, another end value: refused in this process too, naming it
    capsys.readouterr()
    assert main([*cli[:8], "5", *cli[9:], "--out", str(out), "--resume"]) == 2
    assert "changed since its chunks were written: stop: 4.0 -> 5.0. " in \
        capsys.readouterr().err
    assert chunks(store) == kept


def test_capture_map_identity_holds_the_schedule_values(tmp_path, monkeypatch):
    """A capture map resumed with another throttle schedule (same shapes, other values) or
    another solver is refused, naming it (the chunks here come from a stand-in of the
    ensemble kernel: a refusal comes before any compilation)."""
    import jaxpursuit.simulate._capture_map as cm
    from jaxpursuit.simulate import step

    real = cm.run_chunked

    def first_chunk(fn, inputs, chunk, store=None, **kw):
        def stop(i, *a):
            raise Stop

        n = len(next(iter(inputs.values())))
        return real(lambda v: {"t": np.zeros(len(v["phi"]))}, inputs, chunk, store=store,
                    progress=stop, jit=False) if n else None

    kw = dict(model="paper2d", grid={"phi": [0.0, 0.5, 1.0]}, x0={"r": 1.0}, r_capture=1e-9,
              t1=20.0, chunk_size=2, out=str(tmp_path / "cap.nc"))
    monkeypatch.setattr(cm, "run_chunked", first_chunk)
    with pytest.raises(Stop):
        cm.capture_time_map(**kw, schedules={"k": step(1.0, 1.5, before=2.0)})
    monkeypatch.setattr(cm, "run_chunked", real)
    with pytest.raises(StoreError, match=r"changed since its chunks were written: "
                       r"schedules: \"{'k': Schedule.*values [0-9a-f]{16}\" -> \"{'k': Schedule.*"
                       r"values [0-9a-f]{16}\""):
        cm.capture_time_map(**kw, schedules={"k": step(1.0, 1.25, before=2.0)}, resume=True)
    with pytest.raises(StoreError, match=r"solver: \"None\" -> \"'dopri8'\""):
        cm.capture_time_map(**kw, schedules={"k": step(1.0, 1.5, before=2.0)}, resume=True,
                            solver="dopri8")


def test_threads_fixed_chunks_and_lanes_of_any_shape():
    """Chunks in threads equal one at a time; ``fixed=True`` pads a short run to the chunk
    size; lanes may carry more axes than one (the ensembles' states)."""
    seen = []

    def g(v):
        seen.append(v["x"].shape)
        return {"y": v["x"] @ np.array([1.0, 2.0]), "lane": v["lane"] * 2}

    X2 = np.stack([X, -X], axis=1)
    lanes = np.arange(N)
    one = run_chunked(g, {"x": X2, "lane": lanes}, C, progress=False, jit=False)
    three = run_chunked(g, {"x": X2, "lane": lanes}, C, progress=False, jit=False, workers=3)
    for k in one:
        assert np.array_equal(one[k], three[k])
    assert np.array_equal(one["y"], -X) and np.array_equal(one["lane"], 2 * lanes)
    seen.clear()
    short = run_chunked(g, {"x": X2[:3], "lane": lanes[:3]}, C, progress=False, jit=False,
                        fixed=True)
    assert seen == [(C, 2)] and np.array_equal(short["y"], -X[:3])
    with pytest.raises(GridError, match="workers must be at least 1, got 0"):
        run_chunked(g, {"x": X2, "lane": lanes}, C, progress=False, jit=False, workers=0)
