"""The paper's equilibrium branches: Fig. 6 (2-D, through r = 0) and Fig. 8 (3-D in eta).

    python scripts/paper_branches.py [--out DIR] [--quick]

Uses only the public API; change the model, parameters or levels to study another case.
"""

import argparse
import math
import pathlib

import jax

import jaxpursuit as jp
from jaxpursuit.plot import bifurcation_diagram

jax.config.update("jax_enable_x64", True)  # jaxpursuit computes in float64


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/branches")
    ap.add_argument("--quick", action="store_true", help="no figures; check one number")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    # Fig. 6: the closed curve of equilibria of the 2-D model, continued on the
    # desingularized field so that the engagement points r = 0 are ordinary folds.
    circle = jp.continuation("paper2d", -1.0, 1.0, param="k", through_singular=True)
    tc = [e["param"] for e in circle.events_of("type_change")]
    print(circle.message, "| focus/node at k =", ", ".join(f"{k:.12f}" for k in tc))
    assert all(abs(abs(k) - 2 / math.sqrt(5)) < 1e-8 for k in tc)

    # Fig. 8: the 3-D model (Table 1) from eta = 0.3 to engagement.
    b3 = jp.continuation("paper3d", 0.3, 1.0, param="eta")
    eng = b3.events_of("boundary")[0]["param"]
    print(b3.message, f"| engagement at eta = {eng:.12f} (C2/C1 = 0.650135524393)")
    assert abs(eng - 0.6501355243929856) < 1e-10
    if not args.quick:
        bifurcation_diagram(circle, model=jp.paper2d, path=out / "fig6.png",
                            title="paper2d: equilibria through r = 0")
        bifurcation_diagram(b3, model=jp.paper3d, path=out / "fig8.png",
                            title="paper3d (Table 1): equilibria against throttle")
        print(f"wrote {out}/fig6.png, {out}/fig8.png")


if __name__ == "__main__":
    main()
