"""The peak memory of a command and every process it starts (pytest's workers, the
subprocesses of the tests): the sum of their proportional set sizes (PSS, so pages shared
between processes count once), sampled every 0.5 s from ``/proc`` (Linux only).

    python -m benchmarks.peak_memory COMMAND [ARGS...]

Prints the command's exit status, its wall time and the peak on stderr, and exits with the
command's status.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time


def _children() -> dict[int, list[int]]:
    """Parent pid -> child pids, for every process now running."""
    tree: dict[int, list[int]] = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat") as fh:
                ppid = int(fh.read().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue  # the process ended meanwhile
        tree.setdefault(ppid, []).append(int(d))
    return tree


def _descendants(pid: int, tree: dict[int, list[int]]) -> list[int]:
    out = [pid]
    for c in tree.get(pid, []):
        out += _descendants(c, tree)
    return out


def _pss_kib(pid: int) -> int:
    try:
        with open(f"/proc/{pid}/smaps_rollup") as fh:
            for line in fh:
                if line.startswith("Pss:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__, file=sys.stderr)
        return 2
    proc = subprocess.Popen(argv)
    peak, t0 = 0, time.time()
    while proc.poll() is None:
        peak = max(peak, sum(_pss_kib(p) for p in _descendants(proc.pid, _children())))
        time.sleep(0.5)
    print(f"rc {proc.returncode}, wall {time.time() - t0:.1f} s, peak PSS {peak / 1024:.0f} MiB "
          f"= {peak * 1024 / 1e9:.2f} GB", file=sys.stderr)
    return proc.returncode


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
