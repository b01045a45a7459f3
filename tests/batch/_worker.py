"""A user's sweep script, run unchanged on each process of a launched cluster.

``python _worker.py MODE OUT LOG``: MODE ``kill`` makes process 1 SIGKILL itself at its
second group of chunks (mid-sweep) while process 0 waits; each process writes the number
of groups it ran to ``LOG.<rank>``; MODE ``capture`` runs a capture-time map instead
(its arguments as JSON in LOG); MODE ``stuck`` makes process 1 hang in a chunk.
"""

import json
import os
import signal
import sys
import time

import jax
import numpy as np

import jaxpursuit as jp

jax.config.update("jax_enable_x64", True)
jp.batch.initialize()  # one of the processes of the cluster its environment names
mode, out, log = sys.argv[1:4]
rank = jax.process_index()
assert jax.process_count() == 2 and len(jax.local_devices()) == 1
groups = []


def progress(i, n, done, total, seconds):
    groups.append(i)
    with open(f"{log}.{rank}", "w") as fh:
        json.dump(len(groups), fh)
    if mode != "kill":
        return
    if rank == 1 and i == 1:
        os.kill(os.getpid(), signal.SIGKILL)
    if rank == 0:
        # wait until process 1 has saved a group (whichever compiled first), then be slow:
        # process 1 dies at its next group and the launcher stops this one mid-run
        t = time.monotonic()
        while not os.path.exists(f"{log}.1") and time.monotonic() - t < 300:
            time.sleep(0.02)
        time.sleep(2.0)


if mode == "stuck":  # process 1 hangs inside its first chunk: the barrier times out
    from jaxpursuit.batch import ChunkStore, IncompleteRun, run_chunked

    def fn(v):
        time.sleep(5.0 if rank == 1 else 0.3)
        return {"y": np.asarray(v["x"]) * 2}

    try:
        run_chunked(fn, {"x": np.arange(20.0)}, 4, store=ChunkStore(out, {}, resume=False),
                    progress=False, jit=False)
    except IncompleteRun as e:
        print(f"IncompleteRun {json.dumps(e.missing)}", flush=True)
        sys.exit(3)
    sys.exit(0)
if mode == "capture":  # an ensemble: a capture-time map (diffrax), arguments as JSON in LOG
    ds = jp.simulate.capture_time_map(**json.loads(log), out=out)
    assert (ds is None) == (rank != 0)
    sys.exit(0)
ds = jp.sweep("deviated", "k", 0.05, 0.99, {"delta": np.linspace(-0.6, 0.6, 40)}, chunk=4,
              out=out, progress=progress)
assert (ds is None) == (rank != 0)
