"""A curve of cycle bifurcations in a fresh process: the family, a first curve call
(tracing, compiling, running) and a second one.

    JAXPURSUIT_CACHE=off python -m benchmarks.curve_calls [located|relocate]

The family of the outer cycles of the quintic normal form beside a half-twisted pair
(``z' = (mu + i w) z + b |z|^2 z - |z|^4 z``, the pair doubling on the line
``b = 55/32 - mu/2``: ``tests/cycles/quintic_flip.py``, imported from the tests, so the
script runs from the repository root) in ``b`` at ``mu = -6/5``, 32 RK8 steps per
period; its period doubling continued over ``mu`` in ``[-1.7, -0.5]`` by
:func:`jaxpursuit.cycles.event_curve`, twice. ``located`` (the default) starts the curve
at the event as the family refined it; ``relocate`` marks the event unrefined, so the
curve locates it again on a branch of the shooting model (a program of its own), as every
call did before curves took ``located=``. Run with the persistent compilation cache off:
the first call then includes the compile, as a user's first call in a new environment.
Both curves are checked against the closed form (to 1e-10) before anything is printed.
"""

import sys
import time

T0 = time.perf_counter()

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

from jaxpursuit import cycles  # noqa: E402
from tests.cycles.quintic_flip import MODEL  # noqa: E402  (run from the repository root)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    form = argv[0] if argv else "located"
    if form not in ("located", "relocate"):
        print(f"form must be 'located' or 'relocate', got {form!r}")
        return 2
    t1 = time.perf_counter()
    b0, mu0 = 2.2, -1.2
    rho0 = (b0 + np.sqrt(b0 * b0 + 4 * mu0)) / 2
    g = cycles.CycleGuess("b", b0, np.array([np.sqrt(rho0), 0.0, 0.0, 0.0]), np.pi,
                          {"mu": mu0, "w": 2.0})
    fam = cycles.continue_cycles(MODEL, "b", g, 2.8, steps=32, method="rk8-compact",
                                 neimark_sacker=False)
    (pd,) = fam.period_doublings
    event = pd if form == "located" else {**pd, "converged": False}
    t2 = time.perf_counter()
    times, curves = [], []
    for _ in range(2):
        t = time.perf_counter()
        curves.append(cycles.event_curve(fam, event, "mu", (-1.7, -0.5), throw=True))
        times.append(time.perf_counter() - t)
    for c in curves:
        mu, b = c.values["mu"], c.values["b"]
        err = float(np.max(np.abs(b - (55 / 32 - mu / 2))))
        if not err < 1e-10:
            print(f"FAIL: the curve is off the line b = 55/32 - mu/2 by {err:.1e}")
            return 2
    print(f"{form}: import {t1 - T0:.1f} s, family {t2 - t1:.1f} s, first curve "
          f"{times[0]:.1f} s, second curve {times[1]:.1f} s ({len(curves[0].values['mu'])} "
          f"points, events {[e['kind'] for e in curves[0].events]}); max error {err:.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
