"""The reachable-set sweep in a fresh process: import, compile + first run, second run.

    python -m benchmarks.fresh_sweep [N]      (N x N grid, default 256)

What a user waits for on a first call of the 256 x 256 sweep, compilation included (run it
in a new process; the benchmark suite turns the persistent compilation cache off).
The result is checked against the closed form before anything is printed.
"""

import sys
import time

T0 = time.perf_counter()

import numpy as np  # noqa: E402

import jaxpursuit as jp  # noqa: E402


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    n = int(argv[0]) if argv else 256
    t1 = time.perf_counter()
    A, W = np.geomspace(20, 400, n), np.geomspace(0.02, 0.3, n)

    def start(p):
        return 0.05 * jp.constants(p)["eta_engage"]

    def run():
        return jp.sweep("paper3d", "eta", start, 1.0, {"a": A, "omega": W},
                        log=("a", "omega"), chunk=8192, progress=False)

    ds = run()
    t2 = time.perf_counter()
    ds = run()
    t3 = time.perf_counter()
    p = jp.paper3d.parameters(a=A[:, None], omega=W[None, :])
    ref = np.asarray(jp.constants(p)["eta_engage"])
    err = float(np.nanmax(np.abs(ds.eta_min.values / ref - 1)))
    if not err < 1e-8 or not np.all(np.isfinite(ds.eta_min.values)):
        print(f"FAIL: eta_min disagrees with the closed form (max rel err {err:.1e})")
        return 2
    print(f"{n}x{n}: import {t1 - T0:.1f} s, first call (compile + run) {t2 - t1:.1f} s, "
          f"second call {t3 - t2:.2f} s, fresh process total {t2 - T0:.1f} s; "
          f"max rel err {err:.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
