"""The ``continue`` command: one branch of equilibria in one parameter."""

from __future__ import annotations

import argparse
import math
import sys

from ._common import (
    FIGURE_EXTS,
    ParseError,
    add_model_option,
    add_parameter_options,
    check_output,
    parse_pairs,
    parse_sets,
    say,
    write_json,
)

__all__ = ["register"]


#: The largest branch buffer the command line allocates (points); a longer branch is
#: continued in pieces from the end point of the last one.
MAX_BUFFER = 1_000_000


def check_buffer(max_steps: int, n: int) -> None:
    """Refuse a point buffer that cannot fit before anything is compiled: each point holds
    the parameter, ``n`` states, ``n`` complex eigenvalues and two integers, and XLA keeps a
    few copies of the buffers while it runs."""
    if max_steps < 3:
        raise ParseError(f"--max-steps must be at least 3, got {max_steps}")
    if max_steps > MAX_BUFFER:
        gb = max_steps * (8 * (1 + n) + 16 * n + 8) * 4 / 1e9
        raise ParseError(f"--max-steps {max_steps} would need about {gb:.1f} GB of buffers; "
                         f"give at most {MAX_BUFFER} (and a larger --ds-max for a long "
                         "branch, or continue it in pieces with --from at the last point)")


def check_branch_args(args) -> None:
    """The checks ``continue`` and ``cycles`` share, before anything is compiled: the
    output files (``--out`` CSV, ``--events`` JSON, ``--plot`` figure) and the range
    ``--from``/``--to``."""
    check_output(args.out, "--out", (".csv",))
    check_output(args.events, "--events", (".json",))
    check_output(args.plot, "--plot", FIGURE_EXTS)
    check_range(args)


def check_range(args) -> None:
    """``--from`` and ``--to``: finite and different."""
    for name, v in (("--from", args.start), ("--to", args.stop)):
        if not math.isfinite(v):
            raise ParseError(f"{name} must be a finite number, got {v}")
    if args.start == args.stop:
        raise ParseError(f"--from and --to are both {args.start:g}: give a range to continue "
                         "over")


def branch_sets(args, model) -> dict:
    """``--param-set`` and ``--set`` values of ``model``, checked against ``--param``."""
    sets = parse_sets(args.set, model, args.param_set)
    model.check_name(args.param)
    if args.param in sets:
        raise ParseError(f"--set {args.param}=... conflicts with --param {args.param}: "
                         "the continuation parameter is given by --from/--to")
    return sets


def default_ds_max(start: float, stop: float) -> float:
    """0.05 per unit of the parameter's range, at least 0.05: a branch over a range of 28
    (Lorenz from rho = 2 to 30) gets steps of 1.4 instead of 0.05."""
    return 0.05 * max(1.0, abs(stop - start))


def _start_hint(model, params: dict, param: str, start: float) -> str:
    """Where the model's derived values say the branch lives, for a failed start."""
    try:
        p = model.parameters({**params, param: start})
        derived = model.derived_values(p)
    except Exception:  # a derived() that cannot evaluate here adds nothing to the message
        return ""
    near = {k: float(v) for k, v in derived.items()
            if k.startswith(param + "_") and getattr(v, "ndim", 0) == 0
            and math.isfinite(float(v))}
    if not near:
        return ""
    return (f"; at these parameters {model.name} has "
            + ", ".join(f"{k} = {v:.6g}" for k, v in near.items())
            + f" (is --from {start:g} beyond them?)")


def _max_steps_hint(branch, start: float, stop: float, max_steps: int, ds_max: float) -> str:
    import numpy as np

    P = np.asarray(branch.param)[: int(branch.count)]
    covered = abs(float(P[-1]) - start) / abs(stop - start) if stop != start else 1.0
    if not 0.0 < covered < 1.0:
        return ""
    factor = 1.2 / covered
    return (f" ({100 * covered:.0f}% of [{min(start, stop):g}, {max(start, stop):g}] covered:"
            f" raise --max-steps to about {int(math.ceil(max_steps * factor))} or --ds-max to "
            f"about {ds_max * factor:.3g})")


def _report(args, model, branch, first, ds_max: float) -> None:
    """Print the branch's outcome and events, and write the files asked for (the figure
    shows the first branch too after a switch)."""
    from ..branch import MAX_STEPS

    status = int(branch.status)
    hint = _max_steps_hint(branch, args.start, args.stop, args.max_steps, ds_max) \
        if status == MAX_STEPS else ""
    print(f"{branch.message}{hint}; {int(branch.count)} points, "
          f"{int(branch.stats['rejected'])} rejected steps, "
          f"{int(branch.stats['newton_iterations'])} Newton iterations")
    events = branch.event_list()
    for e in events:
        extra = f" ({e['expr']})" if "expr" in e else ""
        state = ", ".join(f"{k}={v:.10g}" for k, v in e["state"].items())
        print(f"  {e['kind']}{extra}: {args.param}={e['param']:.12g}  {state}"
              f"{'' if e['converged'] else '  [not converged]'}")
    wrote = []
    if args.out:
        branch.to_csv(args.out)
        wrote.append(args.out)
    if args.events:
        write_json(args.events, events)
        wrote.append(args.events)
    if args.plot:
        from ..plot import bifurcation_diagram

        bifurcation_diagram([first, branch] if first is not None else branch, model=model,
                            path=args.plot)
        wrote.append(args.plot)
    if wrote:
        print("wrote " + ", ".join(wrote))


def cmd_continue(args) -> int:
    from ..branch import (
        START_FAILED,
        Settings,
        continuation,
        parse_level,
        status_message,
    )
    from ..models import get_model

    check_branch_args(args)
    model = get_model(args.model)
    check_buffer(args.max_steps, model.n)
    sets = branch_sets(args, model)
    ds_max = args.ds_max if args.ds_max is not None else default_ds_max(args.start, args.stop)
    settings = Settings(ds=min(args.ds, ds_max) if ds_max > 0 else args.ds, ds_max=ds_max,
                        ds_min=args.ds_min, max_steps=args.max_steps, newton_tol=args.tol)
    settings.check()
    model.parameters({**sets, args.param: args.start})  # values checked before compiling
    x0 = parse_pairs(args.x0, "--x0", "STATE", "r=0.9") or None
    if x0 is not None:
        model.state_vector(x0)
    levels = list(model.levels) + [parse_level(model, t) for t in args.level or []]
    if args.switch is not None and args.switch < 1:
        raise ParseError(f"--switch counts branch points from 1, got {args.switch}")
    say(f"continuing {model.name} in {args.param} from {args.start:g} to {args.stop:g}"
        f"{' through the singular line' if args.through_singular else ''} "
        "(compiling: cached on disk for the next run)")
    branch = continuation(
        model, args.start, args.stop, param=args.param, params=sets, x0=x0, settings=settings,
        levels=levels, through_singular=args.through_singular,
        direction="both" if args.both else 1,
    )
    first = None
    if args.switch is not None and int(branch.count):
        bps = branch.events_of("branch_point")
        if len(bps) < args.switch:
            raise ParseError(f"the branch has {len(bps)} branch point(s), not {args.switch}: "
                             "widen --from/--to")
        bp = bps[args.switch - 1]
        say(f"switching at the branch point {args.param} = {bp['param']:.12g} onto the "
            "other branch")
        first = branch
        branch = continuation(
            model, bp, args.stop, param=args.param, params=sets, settings=settings,
            levels=levels, through_singular=args.through_singular,
            direction="both" if args.both else 1)
    status = int(branch.status)
    if int(branch.count) == 0:
        hint = _start_hint(model, sets, args.param, args.start) if status == START_FAILED \
            else ""
        print("error: the branch could not start: " + status_message(status) + hint,
              file=sys.stderr)
        return 2
    _report(args, model, branch, first, ds_max)
    return 0


def register(sub) -> None:
    """Add the ``continue`` subcommand to the ``jaxpursuit`` parser."""
    c = sub.add_parser(
        "continue",
        help="continue a branch of equilibria in one parameter",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
        "  jaxpursuit continue --model paper3d --param eta --from 0.3 --to 1\n"
        "  jaxpursuit continue --model paper3d --param eta --from 0.3 --to 1 "
        "--out branch.csv --events events.json --plot fig8.png\n"
        "  jaxpursuit continue --model paper2d --param k --from -1 --to 1 --through-singular "
        "--out circle.csv --plot fig6.png\n"
        "  jaxpursuit continue --model aero3d --param-set textbook --param eta --from 2 "
        "--to 0.01\n"
        "  jaxpursuit continue --model FILE.py:lorenz --param rho --from 0.5 --to 30 "
        "--switch 1\n"
        "Exit status 2 when the branch cannot start (no equilibrium found at --from).",
        description="Continue a branch of equilibria in one parameter (pseudo-arclength,\n"
        "float64) and report its special points: folds, Hopf points, branch points,\n"
        "stability and type changes, levels and the singular boundary. Without --out\n"
        "it prints the summary and the events only.",
    )
    add_model_option(c)
    c.add_argument("--param", required=True,
                   help="the continuation parameter (one of the model's parameters)")
    c.add_argument("--from", dest="start", type=float, required=True,
                   help="parameter value at the start (the equilibrium there is found)")
    c.add_argument("--to", dest="stop", type=float, required=True,
                   help="the branch ends where the parameter leaves [from, to]")
    add_parameter_options(c)
    c.add_argument("--x0", action="append", metavar="STATE=VALUE",
                   help="guess of the start state (repeatable; default: closed form or "
                   "model guess)")
    c.add_argument("--level", action="append", metavar="EXPR=VALUE",
                   help="report where EXPR crosses VALUE, e.g. r=0.5 (repeatable; the "
                   "model's own levels such as k=1 are always watched)")
    c.add_argument("--through-singular", action="store_true",
                   help="continue on the desingularized field across r = 0 (paper Fig. 6)")
    c.add_argument("--both", action="store_true", help="continue in both directions")
    c.add_argument("--switch", type=int, default=None, metavar="K",
                   help="switch at the K-th branch point of the branch onto the other branch "
                   "through it (towards --to; with --both, the whole of it); --out and "
                   "--events then hold the new branch, --plot both")
    c.add_argument("--ds", type=float, default=0.01, help="initial step (default 0.01)")
    c.add_argument("--ds-max", type=float, default=None,
                   help="largest step (default 0.05 per unit of |to - from|, at least 0.05)")
    c.add_argument("--ds-min", type=float, default=1e-9, help="smallest step (default 1e-9)")
    c.add_argument("--max-steps", type=int, default=512, help="point buffer size (512)")
    c.add_argument("--tol", type=float, default=1e-10, help="Newton tolerance (1e-10)")
    c.add_argument("--out", help="branch CSV (one row per point)")
    c.add_argument("--events", help="events JSON")
    c.add_argument("--plot", help="bifurcation diagram (.png, .pdf or .svg)")
    c.set_defaults(func=cmd_continue)
