"""``jaxpursuit sweep``: the reachable engagement set and other grid sweeps."""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from ._common import (
    FIGURE_EXTS,
    ParseError,
    add_model_option,
    add_parameter_options,
    check_output,
    parse_sets,
    say,
)

__all__ = ["register"]


_PARSER = None  # the sweep subparser (to rebuild a worker's command line)


def _argv(args) -> list[str]:
    """The command line of ``args`` without ``--processes`` (for the workers)."""
    out = ["sweep"]
    for a in _PARSER._actions:
        if not a.option_strings or a.dest in ("help", "processes"):
            continue
        v, flag = getattr(args, a.dest, None), a.option_strings[-1]
        if isinstance(a, argparse._StoreTrueAction):
            out += [flag] if v else []
        elif isinstance(a, argparse._AppendAction):
            for item in v or []:
                out += [flag, str(item)]
        elif v is not None:
            out += [flag, repr(v) if isinstance(v, float) else str(v)]
    return out


def _launch(args) -> int:
    """``--processes N``: N local workers of one JAX cluster run this same sweep."""
    from ..batch.launch import launch

    cmd = [sys.executable, "-m", "jaxpursuit.cli", *_argv(args)]
    print(f"sweep on {args.processes} local processes (each compiles once, then takes "
          "chunks from the shared counter)", file=sys.stderr, flush=True)
    return launch(cmd, args.processes, store=f"{args.out}.chunks")


def _check_args(args) -> None:
    """The options that need no model, checked before any work."""
    check_output(args.out, "--out", (".nc",))
    check_output(args.plot, "--plot", FIGURE_EXTS)
    if args.boundary and not args.plot:
        raise ParseError("--boundary draws the traced boundary on the --plot figure: give "
                         "--plot FILE.png too")
    if args.plot and len(args.grid or []) < 2:
        raise ParseError("--plot draws the map over two grid axes: give --grid twice (or "
                         "drop --plot)")
    for name, v in (("--from", args.start), ("--to", args.stop), ("--available", args.available)):
        if not math.isfinite(v):
            raise ParseError(f"{name} must be a finite number, got {v}")
    if args.start == args.stop:
        raise ParseError(f"--from and --to are both {args.start:g}: give a range to sweep over")
    if args.available <= 0:
        raise ParseError(f"--available must be positive (the largest available {args.param}),"
                         f" got {args.available:g}")
    if args.chunk < 1:
        raise ParseError(f"--chunk must be at least 1, got {args.chunk}")
    if args.threads is not None and args.threads < 1:
        raise ParseError(f"--threads must be at least 1, got {args.threads}")


def cmd_sweep(args) -> int:
    from ..batch import GridError, IncompleteRun, parse_axis
    from ..models import get_model
    from ..sweeps import Seeded, sweep

    _check_args(args)
    model = get_model(args.model)
    sets = parse_sets(args.set, model, args.param_set)
    logs = [s.strip() for s in (args.log or "").split(",") if s.strip()]
    axes = {}
    for g in args.grid or []:
        name, vals = parse_axis(g, log=g.split("=", 1)[0].strip() in logs)
        if name in axes:
            raise GridError(f"grid axis {name!r} given twice")
        axes[name] = vals
    record = None
    if args.record:
        name, record = parse_axis(args.record)
        if name != args.param:
            raise ParseError(f"--record samples the continuation parameter {args.param!r}, "
                             f"not {name!r}")
    if args.processes < 1:
        raise ParseError(f"--processes must be at least 1, got {args.processes}")
    if args.processes > 1:
        if args.method != "branch":
            raise ParseError("--processes runs the branch method (--method branch): the "
                             "seeded method runs in one process")
        return _launch(args)
    if args.stride < 2:
        raise ParseError(f"--stride must be at least 2 (grid points per cell), got "
                         f"{args.stride}")
    if args.method == "seeded" and args.resume:
        raise ParseError("--resume continues the checkpoints of --method branch; the "
                         "seeded method keeps none (rerun it: it is fast)")
    method = Seeded(stride=args.stride) if args.method == "seeded" else "branch"
    try:
        ds = sweep(model, args.param, args.start, args.stop, axes, params=sets, log=logs,
                   record=record, chunk=args.chunk, out=args.out, resume=args.resume,
                   available=args.available, engage=args.engage, method=method,
                   workers=args.threads)
    except IncompleteRun as e:  # another process died or timed out: say what is missing
        print(f"error: {e}", file=sys.stderr)
        return 3
    if ds is None:  # a worker other than process 0 of a multi-process run
        return 0
    var = f"{args.param}_min"
    feas = ds["feasible"].values
    if np.all(feas == -1):  # nothing to show: say why instead of a map of NaN
        from ..branch import status_message

        codes, counts = np.unique(ds["status"].values, return_counts=True)
        top = int(codes[np.argmax(counts)])
        print(f"error: no grid point gave an answer ({feas.size} of {feas.size}: "
              f"{status_message(top)}); check --from/--to (the branch starts from the "
              f"equilibrium at --from {args.start:g}) and --set; {args.out} holds the statuses",
              file=sys.stderr)
        return 2
    print(f"{feas.size} grid points: {(feas == 1).sum()} engageable, {(feas == 0).sum()} not, "
          f"{(feas == -1).sum()} failed; {var} in "
          f"[{float(ds[var].min()):.6g}, {float(ds[var].max()):.6g}]; wrote {args.out}")
    if ds.attrs.get("method") == "seeded":
        how = ds["method"].values
        print(f"seeded (stride {args.stride}): {(how == 0).sum()} branches on the coarse grid, "
              f"{(how == 1).sum()} points located from their neighbours, {(how == 2).sum()} "
              "branches where the certificate failed")
    if args.plot:
        _plot(args, ds, list(axes), model)
    return 0


def _plot(args, ds, names, model) -> None:
    """``--plot``: the heatmap over the first two grid axes ``names`` (and, with
    ``--boundary``, the traced boundary drawn over it and checked against the grid)."""
    from ..plot.maps import reachable_heatmap

    sub = ds.isel({k: 0 for k in names[2:]})
    lines = []
    if args.boundary:
        from ..reachable import boundary_agreement, boundary_for_sweep

        say(f"tracing the engagement boundary over ({names[0]}, {names[1]}) as a curve "
            "(compiling: cached on disk for the next run)")
        t0 = time.perf_counter()
        segs = boundary_for_sweep(sub, model, x=names[0], y=names[1])
        say(f"traced {len(segs)} segment(s) in {time.perf_counter() - t0:.1f} s")
        for c in segs:
            on = c.extra_columns.get("on_boundary")
            yv = c.values[names[1]] if on is None else np.where(on == 1, c.values[names[1]],
                                                                np.nan)
            lines.append((c.values[names[0]], yv, f"traced: {c.limit or c.event}"))
        ag = boundary_agreement(sub, segs, x=names[0], y=names[1])
        print(f"traced boundary ({len(segs)} segment(s)): {ag['bracketed']}/{ag['flips']} "
              f"feasibility flips of the grid bracketed by it, {ag['matched']}/"
              f"{ag['crossings']} of its crossings at a flip"
              + ("" if ag["agree"] else "  (DISAGREE: refine the grid or check)"))
    reachable_heatmap(sub, args.plot, x=names[0], y=names[1], curves=lines)
    print(f"wrote {args.plot}")


def register(sub) -> None:
    s = sub.add_parser(
        "sweep",
        help="continue a branch at every point of a parameter grid (reachable engagement set)",
        description="Continue the branch in --param from --from to --to at every point of a\n"
        "grid over model parameters (any number of --grid axes), a chunk of points at a\n"
        "time as one compiled lock-step batch; write eta_min, feasible, binding, status\n"
        "and recorded states as netCDF, checkpointing every finished chunk.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="example (the reachable set of the Table 1 aircraft, paper drag model):\n"
        "  jaxpursuit sweep --model paper3d --param eta --from 1e-6 --to 1 \\\n"
        "      --grid a=10:3000:64 --grid omega=0.01:3:64 --log a,omega \\\n"
        "      --record eta=0.1:0.9:5 --out sweep.nc --plot reachable.png\n"
        "a killed sweep continues with the same command plus --resume.",
    )
    add_model_option(s)
    s.add_argument("--param", required=True, help="the continuation parameter (eta)")
    s.add_argument("--from", dest="start", type=float, required=True,
                   help="start value (each grid point starts from its equilibrium there)")
    s.add_argument("--to", dest="stop", type=float, required=True, help="end value")
    s.add_argument("--grid", action="append", metavar="NAME=LO:HI:N",
                   help="a grid axis over any model parameter (repeatable)")
    s.add_argument("--log", metavar="A,B", help="logarithmic grid axes")
    s.add_argument("--record", metavar="PARAM=LO:HI:K",
                   help="record equilibria, eigenvalues and type at K values of the parameter")
    add_parameter_options(s)
    s.add_argument("--available", type=float, default=1.0,
                   help="largest available value of the parameter (default 1: full thrust)")
    s.add_argument("--engage", default=None,
                   help="engagement event: 'level:k=1' (default: the model's first level) "
                   "or 'boundary'")
    s.add_argument("--chunk", type=int, default=4096, help="grid points per batch (4096)")
    s.add_argument("--threads", type=int, default=None, metavar="N",
                   help="batches computed at once, one core each (default: the CPU cores; 1 "
                   "on a GPU and in each process of --processes); the answers do not depend "
                   "on it")
    s.add_argument("--out", required=True, help="netCDF output (checkpoints in OUT.chunks/)")
    s.add_argument("--resume", action="store_true", help="continue a killed sweep")
    s.add_argument("--method", choices=("branch", "seeded"), default="branch",
                   help="branch: a branch per grid point (the reference); seeded: branches "
                   "every --stride points along each axis, the events of the others located "
                   "from their cell's corners with a certificate (a branch where it fails; "
                   "the same answers, 10-20x faster on large grids)")
    s.add_argument("--stride", type=int, default=8,
                   help="with --method seeded: grid points per cell along an axis (8)")
    s.add_argument("--plot", help="heatmap PNG of the minimal engaging value")
    s.add_argument("--boundary", action="store_true",
                   help="with --plot: trace the engagement boundary as a curve over the "
                   "grid (jaxpursuit boundary), draw it and check that it agrees with the grid")
    s.add_argument("--processes", type=int, default=1, metavar="N",
                   help="run on N local processes of one JAX cluster (loopback coordinator); "
                   "on a cluster start one process per host/GPU with JAXPURSUIT_* variables "
                   "instead (docs/distributed.md)")
    s.set_defaults(func=cmd_sweep)
    global _PARSER
    _PARSER = s


_ = sys
