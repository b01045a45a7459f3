"""Capture time from the pond centre over (eta, a omega), real-time 3-D model.

    python scripts/capture_map.py [--out DIR] [--quick]

The pursuer starts at the centre of the target's circle at rest (R = a, phi = 0, V = 0)
with a constant throttle from t = 0; the map shows the time until R < 1 m (NaN: no capture
within t1, e.g. below the engagement throttle eta_e = (a omega / V_max)^2).
"""

import argparse
import pathlib

import jax
import numpy as np

from jaxpursuit import simulate as sim
from jaxpursuit.plot.history import capture_map_plot

jax.config.update("jax_enable_x64", True)  # jaxpursuit computes in float64


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/capture_map")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    etas = np.array([0.6, 0.66, 0.8, 1.0]) if args.quick else np.linspace(0.3, 1.0, 36)
    omegas = np.array([0.8, 1.0]) if args.quick else np.linspace(0.3, 1.2, 30)
    ds = sim.capture_time_map("paper3d_rt", {"eta": etas, "omega": omegas}, r_capture=1.0,
                              params={"a": 100.0}, t1=600.0, rtol=1e-9, atol=1e-9,
                              out=str(out / "capture_map.nc"))
    t = float(ds["capture_time"].sel(eta=0.66, omega=1.0, method="nearest"))
    if args.quick:
        # docs/reference-values.md: constant eta = 0.66 from V = 0, R = a: R < 1 m after 148.9627 s
        print(f"capture time at eta = 0.66, omega = 1 rad/s: {t:.4f} s (oracle 148.9627 s)")
        assert abs(t - 148.9627) < 1e-3
    capture_map_plot(ds, x="eta", y="omega", path=str(out / "capture_map.png"))
    print(f"wrote {out}/capture_map.nc, {out}/capture_map.png")


if __name__ == "__main__":
    main()
