"""``jaxpursuit boundary`` and ``jaxpursuit sensitivity``."""

from __future__ import annotations

import argparse
import json

from ._common import (
    FIGURE_EXTS,
    ParseError,
    add_model_option,
    add_parameter_options,
    check_output,
    parse_range,
    parse_sets,
    write_csv,
    write_json,
)

__all__ = ["register"]


def _names(text, what):

    out = [s.strip() for s in (text or "").split(",") if s.strip()]
    if not out:
        raise ParseError(f"{what} needs at least one name, comma-separated (e.g. {what} a,omega)")
    return out


def _pairs(text, model):

    items = [s for s in (text or "").split(",") if s.strip()]
    if any("=" not in s for s in items):
        raise ParseError(f"--at expects NAME=VALUE,NAME=VALUE (e.g. --at a=150,omega=0.5), "
                         f"got {text!r}")
    return parse_sets(items, model)


def _branch_param(model, params, given):
    if given:
        model.check_name(given)
        return given
    if "eta" in model.params and "eta" not in params:
        return "eta"
    return params[0]


def cmd_boundary(args) -> int:
    from ..curves import event_curve
    from ..models import get_model
    from ..reachable import boundary, reachable_boundary

    check_output(args.out, "--out", (".csv",))
    check_output(args.json, "--json", (".json",))
    check_output(args.plot, "--plot", FIGURE_EXTS)
    model = get_model(args.model)
    params = _names(args.params, "--params")
    if len(params) != 2:
        raise ParseError(f"--params takes two parameter names (the curve's plane, e.g. "
                         f"--params a,omega), got {params}")
    for k in params:
        model.check_name(k)
    sets = parse_sets(args.set, model, args.param_set)
    branch = _branch_param(model, params, args.param)
    rng = parse_range(args.range, model, params[1]) if args.range else None
    if branch == params[1]:
        raise ParseError(f"the branch parameter {branch!r} cannot be the curve's continuation "
                         f"parameter; put it first in --params or choose another --param")
    if branch == params[0]:
        if args.start is None or args.stop is None:
            raise ParseError(f"give --from and --to: the range of the branch in {branch!r} on "
                             "which the event is located")
        c = event_curve(model, args.from_event, params, branch=branch, start=args.start,
                        stop=args.stop, at=sets, range=rng)
    elif args.all_limits:
        segs = reachable_boundary(model, params, param=branch, engage=args.from_event,
                                  start=args.start, stop=args.stop, available=args.available,
                                  at=sets, range=rng)
    else:
        c = boundary(model, params, param=branch, engage=args.from_event, start=args.start,
                     stop=args.stop, available=args.available, at=sets, range=rng)
    if args.all_limits and branch != params[0]:
        for c in segs:
            print(c.summary())
        _segments_csv(segs, args.out)
        c = segs[0]
    else:
        segs = [c]
        print(c.summary())
        c.to_csv(args.out)
    print(f"wrote {args.out}")
    if args.json:

        write_json(args.json, {"model": c.model, "params": list(c.params), "event": c.event,
                               "segments": [{"limit": s.limit, "held": s.held,
                                             "status": list(s.status), "events": s.events}
                                            for s in segs]})
        print(f"wrote {args.json}")
    if args.plot:
        from ..plot.curves import curve_plot

        curve_plot(segs, args.plot, units={k: model.params[k].unit for k in params})
        print(f"wrote {args.plot}")
    return 0


def _segments_csv(segs, path) -> None:
    """The segments of a reachable-set boundary in one CSV: ``segment``, ``limit``,
    ``on_boundary`` and the union of the segments' columns (blank where absent)."""
    cols = []
    for s in segs:
        for k in (*s.values, *s.extra_columns):
            if k not in cols:
                cols.append(k)
    rows = [{"segment": j, "limit": s.limit, **r} for j, s in enumerate(segs) for r in s.rows()]
    write_csv(path, rows, columns=["segment", "limit", *cols])


def cmd_sensitivity(args) -> int:
    from ..curves import sensitivity
    from ..models import get_model

    model = get_model(args.model)

    check_output(args.json, "--json", (".json",))
    at = {**parse_sets(args.set, model, args.param_set), **_pairs(args.at, model)}
    wrt = _names(args.wrt, "--wrt") if args.wrt else None
    param = _branch_param(model, [], args.param)
    for k in wrt or []:
        model.check_name(k)
        if k == param:
            raise ParseError(f"--wrt {k}: {k!r} is the branch parameter (the event's own "
                             "value); differentiate by other parameters")
    S = sensitivity(model, at, wrt, param=param, engage=args.engage, start=args.start,
                    stop=args.stop, available=args.available)
    where = ", ".join(f"{k}={v:g}" for k, v in at.items()) or "defaults"
    print(f"{model.name} at {where}: {param}_min = {S['value']:.12g}  ({S['event']})")
    print(f"{'p':>8} {'value':>14} {'d ' + param + '_min/dp':>18} {'elasticity':>12} "
          f"{'central diff.':>18}")
    for r in S["rows"]:
        print(f"{r['name']:>8} {r['value']:>14.6g} {r['derivative']:>18.10g} "
              f"{r['elasticity']:>12.8f} {r['finite_difference']:>18.10g}")
    print("elasticity = (p / eta_min) d eta_min/dp: +1 means 1 % more p needs 1 % more "
          f"{param}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(S, fh, indent=2)
        print(f"wrote {args.json}")
    return 0


def register(sub) -> None:
    """Add the ``boundary`` and ``sensitivity`` subcommands (a list of option
    declarations, one per option: long, not complex)."""
    b = sub.add_parser(
        "boundary",
        help="trace the engagement boundary (or any event) as a curve in two parameters",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
        "  # where the minimal engaging throttle reaches full thrust, a w = V_max:\n"
        "  jaxpursuit boundary --model paper3d --params a,omega --range omega=0.01:3 \\\n"
        "      --out boundary.csv --plot boundary.png\n"
        "  # a fold located on the branch in b1, continued in (b1, b2):\n"
        "  jaxpursuit boundary --model MYMODEL --params b1,b2 --from-event fold \\\n"
        "      --from -2 --to 2 --range b2=-1:2 --out fold.csv\n"
        "The event is located on a branch in --param (default eta) from --from to --to at\n"
        "the --set values. When --param is not one of --params, the curve follows the\n"
        "event at --param = --available (full thrust), or the declared constraint that\n"
        "binds first. Codimension-two points met on the way are refined and listed.",
        description="Trace an event (by default the engagement: the minimal engaging\n"
        "throttle reaching --available) as a curve in two parameters, by continuation of\n"
        "the augmented system; with --all-limits, the whole boundary of the reachable set.",
    )
    add_model_option(b)
    b.add_argument("--params", required=True, metavar="P1,P2", help="the curve's two parameters")
    b.add_argument("--from-event", default=None, metavar="EVENT",
                   help="fold, hopf, boundary or level:EXPR=VALUE (default: the model's "
                   "engagement condition, level:k=1 for the paper's models)")
    b.add_argument("--param", default=None,
                   help="the branch parameter the event is located on (default eta)")
    b.add_argument("--from", dest="start", type=float, default=None,
                   help="branch start (default: up from 1e-3 x available, or, where that "
                   "branch does not engage, down from 2 x available)")
    b.add_argument("--to", dest="stop", type=float, default=None,
                   help="branch end (default: available)")
    b.add_argument("--available", type=float, default=1.0,
                   help="the value of --param held along the boundary (default 1)")
    b.add_argument("--range", default=None, metavar="P2=LO:HI",
                   help="range of the second parameter along the curve (default: its allowed "
                   "range, or start/100 to start*100 for a positive parameter)")
    add_parameter_options(b)
    b.add_argument("--all-limits", action="store_true",
                   help="the whole boundary of the reachable set: from every corner where "
                   "another limit (a declared constraint, or the throttle) starts to bind, "
                   "trace that limit too (CSV: segment, limit, on_boundary columns)")
    b.add_argument("--out", required=True, help="CSV: one row per curve point")
    b.add_argument("--json", help="also write the curve's events and statuses as JSON")
    b.add_argument("--plot", help="PNG of the curve with its special points")
    b.set_defaults(func=cmd_boundary)

    s = sub.add_parser(
        "sensitivity",
        help="derivatives of the minimal engaging throttle w.r.t. model parameters (IFT)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="example:\n"
        "  jaxpursuit sensitivity --model paper3d --at a=150,omega=0.5 --wrt Tm,S,CD,m\n"
        "Derivatives by the implicit function theorem at the refined event, checked\n"
        "against central differences (printed beside them).",
        description="Locate the engagement event (the minimal engaging throttle) at one\n"
        "parameter point and print its derivative and elasticity with respect to each\n"
        "model parameter.",
    )
    add_model_option(s)
    s.add_argument("--at", default="", metavar="A=V,B=W",
                   help="the point: comma-separated parameter values (default: the model's "
                   "defaults)")
    s.add_argument("--wrt", default=None, metavar="P,Q",
                   help="comma-separated parameters to differentiate by (default: all but "
                   "--param)")
    s.add_argument("--param", default=None,
                   help="the branch (throttle-like) parameter (default eta)")
    s.add_argument("--engage", default=None, metavar="EVENT",
                   help="fold, hopf, boundary or level:EXPR=VALUE (default: the model's "
                   "engagement condition)")
    s.add_argument("--from", dest="start", type=float, default=None,
                   help="branch start (default: up from 1e-3 x available, or, where that "
                   "branch does not engage, down from 2 x available)")
    s.add_argument("--to", dest="stop", type=float, default=None,
                   help="branch end (default 10 x available going up, 1e-3 x available "
                   "going down)")
    s.add_argument("--available", type=float, default=1.0,
                   help="scales the default branch range (default 1: full thrust)")
    add_parameter_options(s)
    s.add_argument("--json", help="write the result as JSON")
    s.set_defaults(func=cmd_sensitivity)
