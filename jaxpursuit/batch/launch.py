"""Run a command as N local processes of one JAX cluster (loopback coordinator).

    python -m jaxpursuit.batch.launch -n 2 [--store OUT.chunks] -- python my_sweep.py

Each copy gets ``JAXPURSUIT_COORDINATOR=127.0.0.1:PORT`` (a free port),
``JAXPURSUIT_NUM_PROCESSES=N`` and ``JAXPURSUIT_PROCESS_ID=I``; ``import jaxpursuit`` joins
the cluster from them. Output is forwarded (stderr lines prefixed ``[pI]`` unless they
already carry a ``[...]`` tag; stdout of process 0 as is). If one process fails, the others
are stopped at once (they would otherwise wait for JAX's heartbeat timeout) and the chunks
still missing from ``--store`` are listed; the same run with ``--resume`` completes them.
``jaxpursuit sweep --processes N`` is this launcher around the sweep command.
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import threading
import time

__all__ = ["launch", "free_port", "main"]


def free_port() -> int:
    """A TCP port free on the loopback interface now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _forward(src, dst, prefix: str) -> None:
    for line in iter(src.readline, ""):
        if prefix and not line.startswith("["):
            line = prefix + line
        dst.write(line)
        dst.flush()
    src.close()


def _stop(procs) -> None:
    # SIGKILL, not SIGTERM: JAX's preemption service catches SIGTERM (it is a preemption
    # notice to a JAX process, which then goes on); chunks are written atomically, so a
    # killed process loses only its group in flight
    for p in procs:
        if p.poll() is None:
            p.kill()
    for p in procs:
        p.wait()


def _describe(rc: int) -> str:
    if rc < 0:
        try:
            return f"was killed by {signal.Signals(-rc).name}"
        except ValueError:
            return f"was killed by signal {-rc}"
    return f"exited with status {rc}"


def launch(cmd: list[str], n: int, *, store=None, env: dict | None = None,
           log=None) -> int:
    """Run ``cmd`` as ``n`` processes of one cluster on this machine and wait for them.

    Arguments:
        cmd: the command (argv list) each process runs.
        n: the number of processes.
        store: the checkpoint directory of the run, to name the missing chunks on failure.
        env: the environment (default: this process's) to which the cluster variables are
            added.
        log: where the launcher's own lines go (default ``sys.stderr``).

    Returns:
        0 if every process succeeded, else the first failure's status (128 + signal for a
        killed process).
    """
    from . import missing_chunks

    log = log or sys.stderr
    if n < 1:
        raise ValueError(f"--processes must be at least 1, got {n}")
    addr = f"127.0.0.1:{free_port()}"
    base = dict(os.environ if env is None else env)
    procs, threads = [], []
    for i in range(n):
        e = dict(base, JAXPURSUIT_COORDINATOR=addr, JAXPURSUIT_NUM_PROCESSES=str(n),
                 JAXPURSUIT_PROCESS_ID=str(i), PYTHONUNBUFFERED="1")
        p = subprocess.Popen(cmd, env=e, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, bufsize=1)
        procs.append(p)
        for src, dst, pre in ((p.stdout, sys.stdout, "" if i == 0 else f"[p{i}] "),
                              (p.stderr, sys.stderr, f"[p{i}] ")):
            t = threading.Thread(target=_forward, args=(src, dst, pre), daemon=True)
            t.start()
            threads.append(t)
    print(f"[launch] {n} processes, coordinator {addr}, pids "
          f"{' '.join(str(p.pid) for p in procs)}", file=log, flush=True)
    failed = None
    try:
        while failed is None and any(p.poll() is None for p in procs):
            for i, p in enumerate(procs):
                rc = p.poll()
                if rc not in (None, 0):
                    failed = (i, rc)
                    break
            else:
                time.sleep(0.05)
        if failed is None:
            failed = next(((i, p.returncode) for i, p in enumerate(procs) if p.returncode),
                          None)
    except KeyboardInterrupt:
        failed = (None, -signal.SIGINT)
    if failed is not None:
        _stop(procs)
    for t in threads:
        t.join(timeout=5)
    if failed is None:
        return 0
    i, rc = failed
    who = "interrupted" if i is None else f"process {i} (pid {procs[i].pid}) {_describe(rc)}"
    msg = f"[launch] {who}; stopped the other processes"
    if store is not None:
        miss = missing_chunks(store)
        if miss is None:
            msg += f"; no chunk plan in {store} yet (the run had not started its chunks)"
        elif miss:
            from . import _ranges

            msg += (f"; {len(miss)} chunks missing ({_ranges(miss)}), the others are kept "
                    f"in {store}: run again with --resume to compute only these")
        else:
            msg += f"; all chunks are in {store}: run again with --resume to assemble them"
    print(msg, file=log, flush=True)
    return 128 - rc if rc < 0 else rc


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m jaxpursuit.batch.launch",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("-n", "--processes", type=int, required=True)
    ap.add_argument("--store", help="the run's checkpoint directory (to report missing chunks)")
    ap.add_argument("cmd", nargs=argparse.REMAINDER, help="-- COMMAND ...")
    a = ap.parse_args(argv)
    cmd = a.cmd[1:] if a.cmd[:1] == ["--"] else a.cmd
    if not cmd:
        ap.error("give the command after --")
    return launch(cmd, a.processes, store=a.store)


if __name__ == "__main__":
    sys.exit(main())
