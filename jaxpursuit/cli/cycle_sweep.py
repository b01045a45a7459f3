"""The ``cycle-sweep`` command: at every point of a parameter grid, the family of cycles
from that point's Hopf point (or from the orbit through a given point) continued in one
parameter, and its quantities over the grid (:func:`jaxpursuit.cycles.sweep_cycles`):
the period and state range of the cycle at given values of the parameter, the first fold
of cycles and the first period doubling, written as netCDF."""

from __future__ import annotations

import argparse
import math

from ._common import QUIET, ParseError, add_model_option, add_parameter_options, check_output, say
from .continuation import branch_sets, check_buffer, check_range, default_ds_max
from .cycles import add_first_cycle_options, check_first_cycle_args, parse_orbit

__all__ = ["register"]


def _check_args(args) -> None:
    """The options that need no model, checked before any work."""
    check_output(args.out, "--out", (".nc",))
    check_range(args)
    if not args.grid:
        raise ParseError("give at least one --grid NAME=LO:HI:N (the parameters swept)")
    check_first_cycle_args(args)
    if args.chunk < 1:
        raise ParseError(f"--chunk must be at least 1, got {args.chunk}")
    if args.threads is not None and args.threads < 1:
        raise ParseError(f"--threads must be at least 1, got {args.threads}")
    lo, hi = sorted((args.start, args.stop))
    for v in args.at or []:
        if not (math.isfinite(v) and lo <= v <= hi):
            raise ParseError(f"--at {v:g} is outside [--from, --to] = [{lo:g}, {hi:g}]")


def _guess(args, model, orbit):
    """The first cycle at a grid point: from the orbit through ``orbit`` at ``--from``,
    or from the K-th Hopf point of the point's equilibrium branch on ``[--from, --to]``
    (refused where its cycles are born on the ``--from`` side, away from ``--to``)."""
    from ..branch import Settings, continuation
    from ..cycles import from_hopf, from_orbit
    from ..models import ModelError

    k = args.hopf or 1
    eq_settings = Settings(ds_max=default_ds_max(args.start, args.stop))

    def guess(p):
        q = {name: v for name, v in p.items() if name != args.param}
        if orbit is not None:
            return from_orbit(model, args.param, args.start, orbit, params=q,
                              transient=args.transient, span=args.span, method=args.method)
        eq = continuation(model, args.start, args.stop, param=args.param, params=q,
                          settings=eq_settings)
        hopfs = eq.events_of("hopf")
        if len(hopfs) < k:
            raise ModelError(f"the equilibrium branch has {len(hopfs)} Hopf point(s) on "
                             f"[{args.start:g}, {args.stop:g}], not {k} ({eq.message})")
        h = hopfs[k - 1]
        g = from_hopf(model, args.param, h, params=q, step=args.ds)
        if (g.value - h["param"]) * (args.stop - h["param"]) < 0:
            raise ModelError(f"the cycles of the Hopf point at {args.param} = "
                             f"{h['param']:.6g} are born on the --from side (subcritical "
                             "here): they do not run towards --to")
        return g

    return guess


def _summary(ds, param: str) -> None:
    """The counts of the families' statuses and the ranges of the swept quantities."""
    import numpy as np

    from ..branch import STATUS

    codes, counts = np.unique(ds["status"].values, return_counts=True)
    print(f"{ds['status'].size} grid points: " + ", ".join(
        f"{int(n)} {STATUS[int(c)]}" for c, n in zip(codes, counts)))
    if ds.attrs.get("guess_failed"):
        print(f"  {ds.attrs['guess_failed']} without a first cycle; the first: "
              f"{ds.attrs['guess_first_failure']}")

    def span(v):
        v = np.asarray(v, float)
        v = v[np.isfinite(v)]
        return f"from {v.min():.10g} to {v.max():.10g} ({v.size} points)" if v.size \
            else "none"

    print(f"  first fold of cycles: {param} {span(ds['fold'])}")
    if "period_doubling" in ds:
        print(f"  first period doubling: {param} {span(ds['period_doubling'])}")
    for i, v in enumerate(ds["at"].values if "at" in ds.coords else []):
        print(f"  at {param} = {v:g}: period {span(ds['period'][..., i])}")


def cmd_cycle_sweep(args) -> int:
    from ..batch import parse_axis
    from ..cycles import cycle_settings, sweep_cycles
    from ..models import get_model

    _check_args(args)
    model = get_model(args.model)
    check_buffer(args.max_steps, model.n * args.segments + 1)
    sets = branch_sets(args, model)
    logs = [s.strip() for s in (args.log or "").split(",") if s.strip()]
    axes = {}
    for g in args.grid:
        name, vals = parse_axis(g, log=g.split("=", 1)[0].strip() in logs)
        if name in axes:
            raise ParseError(f"grid axis {name!r} given twice")
        axes[name] = vals
    orbit = parse_orbit(args, model)
    ds_max = args.ds_max if args.ds_max is not None else default_ds_max(args.start, args.stop)
    settings = cycle_settings(ds=min(args.ds, ds_max), ds_max=ds_max, max_steps=args.max_steps)
    settings.check()
    lo, hi = sorted((args.start, args.stop))
    say(f"the first cycle of each of {math.prod(len(v) for v in axes.values())} grid points "
        f"({'from the orbit through ' + str(orbit) if orbit else 'from its Hopf point'}), "
        f"then the families to {args.param} = {args.stop:g} (compiling: cached on disk)")
    ds = sweep_cycles(model, args.param, _guess(args, model, orbit), args.stop, axes,
                      at=args.at or (), params=sets, log=logs, steps=args.steps,
                      segments=args.segments, method=args.method, bounds=(lo, hi),
                      settings=settings, chunk=args.chunk, out=args.out, resume=args.resume,
                      workers=args.threads, progress=not QUIET["on"])
    if ds is None:  # a worker other than process 0 of a multi-process run
        return 0
    _summary(ds, args.param)
    print(f"wrote {args.out}")
    return 0


def register(sub) -> None:
    """Add the ``cycle-sweep`` subcommand to the ``jaxpursuit`` parser."""
    c = sub.add_parser(
        "cycle-sweep",
        help="a family of cycles at every point of a parameter grid (period, range, folds)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="At every point of a grid over other parameters, continue the family\n"
        "of cycles born at the point's K-th Hopf point (--hopf K, default 1) or through\n"
        "the orbit at --orbit (at --from) in --param towards --to, all families in one\n"
        "compiled batch, and write what a bifurcation study reads off them as netCDF:\n"
        "the status of each family, the period and each state's range at the --at\n"
        "values, the first fold of cycles and the first period doubling.",
        epilog="examples:\n"
        "  jaxpursuit cycle-sweep --model FILE.py:hopf --param mu --from -0.5 --to 0.5 "
        "--grid w=1:3:16 --at 0.25 --out cycles.nc\n"
        "  jaxpursuit cycle-sweep --model FILE.py:quintic --param mu --from -0.5 --to -2 "
        "--orbit x=0.54 --orbit y=0 --grid w=1:3:16 --out folds.nc",
    )
    add_model_option(c)
    c.add_argument("--param", required=True, help="the continued parameter")
    c.add_argument("--from", dest="start", type=float, required=True,
                   help="one end of the range (with --orbit: the first cycle's value)")
    c.add_argument("--to", dest="stop", type=float, required=True,
                   help="where every family ends")
    add_parameter_options(c)
    c.add_argument("--grid", action="append", metavar="NAME=LO:HI:N",
                   help="a grid axis over another parameter (repeatable)")
    c.add_argument("--log", metavar="A,B", help="logarithmic grid axes")
    c.add_argument("--at", action="append", type=float, metavar="VALUE",
                   help="record the cycle at this value of --param (repeatable)")
    add_first_cycle_options(c, "start each family from the K-th Hopf point of its "
                            "equilibrium branch on [--from, --to] (default 1)")
    c.add_argument("--ds", type=float, default=0.01,
                   help="initial step, and the distance of the first cycle from the Hopf "
                   "point (0.01)")
    c.add_argument("--ds-max", type=float, default=None,
                   help="largest step (default 0.05 per unit of |to - from|)")
    c.add_argument("--max-steps", type=int, default=200, help="cycles per family at most")
    c.add_argument("--chunk", type=int, default=256, help="families per compiled batch")
    c.add_argument("--threads", type=int, default=None,
                   help="chunks computed at once (default: one per CPU core)")
    c.add_argument("--out", required=True, help="the netCDF file (.nc); finished chunks "
                   "are checkpointed in OUT.chunks/")
    c.add_argument("--resume", action="store_true",
                   help="continue a killed run from its checkpoints")
    c.set_defaults(func=cmd_cycle_sweep)
