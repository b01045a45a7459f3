"""The ``cycles`` command: a family of periodic orbits in one parameter, from a Hopf point
of the equilibrium branch or from a simulated orbit, with Floquet multipliers, folds of
cycles, period doublings and branch points of cycles (optionally switching onto the
doubled cycles, or onto the other family at a branch point, and continuing a fold, period
doubling or Neimark-Sacker point in a second parameter)."""

from __future__ import annotations

import argparse
import math

from ._common import (
    FIGURE_EXTS,
    ParseError,
    add_model_option,
    add_parameter_options,
    check_output,
    parse_pairs,
    parse_range,
    say,
    write_csv,
    write_json,
)
from .continuation import branch_sets, check_branch_args, check_buffer, default_ds_max

__all__ = ["register", "cycle_rows", "add_first_cycle_options", "check_first_cycle_args",
           "parse_orbit"]


def cycle_rows(families) -> list[dict]:
    """One CSV row per cycle of each family: family number, parameter, period, min/max of
    every state, stability, the trivial multiplier's error and every multiplier."""
    return [{"family": f, **r} for f, cb in enumerate(families, start=1) for r in cb.rows()]


def _neutral(cb) -> str:
    """``", K neutral"`` where the family has neutral cycles (else nothing)."""
    k = int(cb.neutral.sum())
    return f", {k} neutral" if k else ""


def _summary(cb, param: str, name: str) -> None:
    import numpy as np

    n = len(cb.param)
    if n == 0:
        print(f"{name}: no cycle (the first one did not converge: {cb.branch.message})")
        return
    st = np.asarray(cb.stable)
    msg = ("period_unbounded: the period reached --max-period" if cb.status == "period_unbounded"
           else cb.branch.message)
    end = cb.unbounded_end
    if end:
        msg += {"homoclinic": ", at a homoclinic orbit to the saddle at "
                + ", ".join(f"{z:.8g}" for z in end.get("equilibrium", ())),
                "saddle_node": ", at a saddle-node appearing on the cycle (no equilibrium on "
                f"the orbit; slowest speed {end['min_speed']:.3g})"}.get(
            end["kind"], ", at an equilibrium on the orbit that is neither a saddle nor a "
            "saddle-node")
    lo, hi = float(cb.param.min()), float(cb.param.max())
    turns = "" if {lo, hi} == {float(cb.param[0]), float(cb.param[-1])} \
        else f" (in [{lo:.10g}, {hi:.10g}])"
    print(f"{name}: {msg}; {n} cycles, {param} from {cb.param[0]:.10g} to "
          f"{cb.param[-1]:.10g}{turns}, period {cb.period[0]:.10g} to {cb.period[-1]:.10g}, "
          f"{int(st.sum())} stable{_neutral(cb)}; largest |trivial multiplier - 1| = "
          f"{float(np.max(cb.trivial_error)):.1e}")
    for kind, evs in (("fold of cycles", cb.folds), ("period doubling", cb.period_doublings),
                      ("Neimark-Sacker", cb.neimark_sackers),
                      ("branch point of cycles", cb.branch_points)):
        for e in evs:
            T = list(e["state"].values())[-1]
            extra = f"  angle={e['angle']:.10g}" if "angle" in e else ""
            print(f"  {kind}: {param}={e['param']:.12g}  period={T:.10g}{extra}"
                  f"{'' if e['converged'] else '  [not converged]'}")


def check_first_cycle_args(args) -> None:
    """The options of the first cycle and the shooting (:func:`add_first_cycle_options`),
    checked before any work; ``cycles`` and ``cycle-sweep`` share them."""
    if args.hopf is not None and args.orbit:
        raise ParseError("give --hopf K or --orbit STATE=VALUE ..., not both")
    if args.hopf is not None and args.hopf < 1:
        raise ParseError(f"--hopf counts from 1, got {args.hopf}")
    if args.steps < 8 or args.segments < 1 or args.steps < args.segments:
        raise ParseError(f"need --steps >= 8 and 1 <= --segments <= --steps, got "
                         f"{args.steps}, {args.segments}")
    if args.transient < 0 or not math.isfinite(args.transient):
        raise ParseError(f"--transient must be a finite time >= 0, got {args.transient}")


def parse_orbit(args, model) -> dict | None:
    """``--orbit STATE=VALUE ...`` as a state dict (every state, checked), or ``None``."""
    orbit = parse_pairs(args.orbit, "--orbit", "STATE", "x=2") or None
    if orbit is not None:
        missing = [s for s in model.states if s not in orbit]
        if missing:
            raise ParseError(f"--orbit needs every state of {model.name}; missing "
                             + ", ".join(missing))
        model.state_vector(orbit)
    return orbit


def add_first_cycle_options(c, hopf_help: str) -> None:
    """The options of the first cycle (a Hopf point or an orbit) and of the shooting."""
    c.add_argument("--hopf", type=int, default=None, metavar="K", help=hopf_help)
    c.add_argument("--orbit", action="append", metavar="STATE=VALUE",
                   help="start from the orbit through this point instead (every state)")
    c.add_argument("--transient", type=float, default=0.0,
                   help="with --orbit: time integrated first to settle on the cycle")
    c.add_argument("--span", type=float, default=100.0,
                   help="with --orbit: the longest time searched for a return (100)")
    c.add_argument("--steps", type=int, default=200,
                   help="fixed Runge-Kutta steps per period (200)")
    # jaxpursuit.cycles.METHODS, spelled out: the command line imports the package lazily
    c.add_argument("--method", choices=("rk8", "rk8-compact", "kvaerno5"), default="rk8",
                   help="the flow's integrator: rk8 (explicit 8th order, default), "
                   "rk8-compact (the same, a smaller program: a shorter compile, a slower "
                   "run) or kvaerno5 (implicit, for stiff cycles)")
    c.add_argument("--segments", type=int, default=1, help="shooting segments (1)")


def _check_args(args) -> None:
    """The cycle options that need no model, checked before any work."""
    check_first_cycle_args(args)
    if args.switch is not None and args.switch < 1:
        raise ParseError(f"--switch counts branch points of cycles from 1, got {args.switch}")
    if args.max_period is not None and not (math.isfinite(args.max_period)
                                            and args.max_period > 0):
        raise ParseError(f"--max-period must be a finite period > 0, got {args.max_period}")
    if args.curve is None:
        if args.curve_range or args.curve_out or args.curve_plot:
            raise ParseError("--curve-range, --curve-out and --curve-plot go with --curve KIND")
    elif not (args.curve_range and args.curve_out):
        raise ParseError("--curve needs --curve-range P2=LO:HI (the second parameter and its "
                         "range) and --curve-out FILE.csv")
    check_output(args.curve_out, "--curve-out", (".csv",))
    check_output(args.curve_plot, "--curve-plot", FIGURE_EXTS)


def _curve_range(args, model):
    """``--curve-range P2=LO:HI`` as ``(P2, (LO, HI))``, checked against the model."""
    text = args.curve_range
    name = text.split("=", 1)[0].strip() if "=" in text else ""
    if name:
        model.check_name(name)
        if name == args.param:
            raise ParseError(f"--curve-range is for a second parameter, not the family's "
                             f"{args.param!r}")
    return name, parse_range(text, model, name or "P2", "--curve-range")


def _curve(args, model, family, p2, rng) -> None:
    """``--curve KIND``: the family's first event of that kind continued in
    ``(--param, P2)``, written to ``--curve-out`` (and ``--curve-plot``)."""
    from ..cycles import event_curve

    evs = {"fold": family.folds, "period_doubling": family.period_doublings,
           "neimark_sacker": family.neimark_sackers}[args.curve]
    if not evs:
        raise ParseError(f"the family has no {args.curve.replace('_', ' ')} to continue: "
                         "widen --from/--to, or choose another --curve")
    e = evs[0]
    say(f"continuing the {args.curve.replace('_', ' ')} at {args.param} = {e['param']:.10g} "
        f"in ({args.param}, {p2}) over {p2} in [{rng[0]:g}, {rng[1]:g}] (compiling the curve, "
        "which differentiates the flow twice)")
    c = event_curve(family, e, p2, rng, method=args.method)
    print(c.summary())
    c.to_csv(args.curve_out)
    wrote = [args.curve_out]
    if args.events:  # the curve's events beside the family's
        import json

        with open(args.events) as fh:
            data = json.load(fh)
        data["curve"] = {"event": c.event, "params": [args.param, p2], "events": c.events}
        write_json(args.events, data)
        wrote.append(args.events)
    if args.curve_plot:
        from ..plot.curves import curve_plot

        curve_plot([c], args.curve_plot,
                   units={k: model.params[k].unit for k in (args.param, p2)})
        wrote.append(args.curve_plot)
    print("wrote " + ", ".join(wrote))


def _first_cycle(args, model, sets, eq, orbit, lo, hi):
    """The first cycle (from the chosen Hopf point of ``eq``, or from the orbit through
    ``--orbit``) and the end of the family's range."""
    from ..cycles import from_hopf, from_orbit

    if orbit is None:
        hopfs = eq.events_of("hopf")
        k = args.hopf or 1
        if len(hopfs) < k:
            raise ParseError(f"the equilibrium branch on [{lo:g}, {hi:g}] has {len(hopfs)} "
                             f"Hopf point(s), not {k}: widen --from/--to or start with "
                             "--orbit")
        h = hopfs[k - 1]
        say(f"Hopf point {k} at {args.param} = {h['param']:.10g}; the first cycle from "
            "its normal form")
        guess = from_hopf(model, args.param, h, params=sets, step=args.ds)
        end = hi if guess.value > h["param"] else lo
    else:
        say(f"the first cycle from the orbit through {orbit} at {args.param} = "
            f"{args.start:g} (transient {args.transient:g})")
        guess = from_orbit(model, args.param, args.start, orbit, params=sets,
                           transient=args.transient, span=args.span, method=args.method)
        end = args.stop
    return guess, end


def _write(args, model, eq, families, state, names) -> None:
    """``--out`` (the cycles' rows), ``--events`` and ``--plot``."""
    wrote = []
    if args.out:
        write_csv(args.out, cycle_rows(families))
        wrote.append(args.out)
    if args.events:
        write_json(args.events, {
            "equilibria": eq.event_list() if eq is not None and int(eq.count) else [],
            "cycles": [{"family": i + 1, "folds": cb.folds,
                        "period_doublings": cb.period_doublings,
                        "neimark_sackers": cb.neimark_sackers,
                        "branch_points": cb.branch_points,
                        "unbounded_end": cb.unbounded_end}
                       for i, cb in enumerate(families)]})
        wrote.append(args.events)
    if args.plot:
        from ..plot import cycle_diagram

        cycle_diagram(eq if eq is not None and int(eq.count) else None, families, state,
                      model=model, path=args.plot,
                      names=names)
        wrote.append(args.plot)
    if wrote:
        print("wrote " + ", ".join(wrote))


def cmd_cycles(args) -> int:
    from ..branch import Settings, continuation
    from ..cycles import continue_cycles, cycle_settings
    from ..models import get_model

    check_branch_args(args)
    _check_args(args)
    model = get_model(args.model)
    check_buffer(args.max_steps, model.n * args.segments + 1)
    sets = branch_sets(args, model)
    model.parameters({**sets, args.param: args.start})
    orbit = parse_orbit(args, model)
    curve = _curve_range(args, model) if args.curve else None
    state = args.state or model.states[0]
    if state not in model.states:
        raise ParseError(f"--state {state!r} is not a state of {model.name} "
                         f"({', '.join(model.states)})")
    ds_max = args.ds_max if args.ds_max is not None else default_ds_max(args.start, args.stop)
    settings = cycle_settings(ds=min(args.ds, ds_max), ds_max=ds_max, max_steps=args.max_steps)
    settings.check()
    lo, hi = min(args.start, args.stop), max(args.start, args.stop)

    eq = None
    if orbit is None or args.plot:
        say(f"continuing the equilibria of {model.name} in {args.param} from {args.start:g} "
            f"to {args.stop:g} (compiling: cached on disk for the next run)")
        eq = continuation(model, args.start, args.stop, param=args.param, params=sets,
                          settings=Settings(ds_max=ds_max))
        if int(eq.count) == 0 and orbit is None:
            raise ParseError(f"the equilibrium branch could not start at --from "
                             f"{args.start:g}: {eq.message}")
    guess, end = _first_cycle(args, model, sets, eq, orbit, lo, hi)
    say(f"continuing the cycles to {args.param} = {end:g} (compiling the shooting "
        "problem: cached on disk for the next run)")
    if args.max_period is not None and not args.max_period > guess.period:
        raise ParseError(f"--max-period {args.max_period:g} must exceed the first cycle's "
                         f"period {guess.period:g}")
    families = [continue_cycles(model, args.param, guess, end, settings=settings,
                                steps=args.steps, segments=args.segments, method=args.method,
                                bounds=(lo, hi), max_period=args.max_period)]
    _summary(families[0], args.param, "cycles")
    names = ["cycles"]
    if args.doubling and families[0].period_doublings:
        pd = families[0].period_doublings[0]
        say(f"switching onto the doubled cycles at {args.param} = {pd['param']:.10g}")
        families.append(continue_cycles(model, args.param, pd, end, settings=settings,
                                        bounds=(lo, hi), max_period=args.max_period))
        names.append("doubled cycles")
        _summary(families[-1], args.param, names[-1])
    if args.switch is not None:
        bps = families[0].branch_points
        if len(bps) < args.switch:
            raise ParseError(f"the family has {len(bps)} branch point(s) of cycles, not "
                             f"{args.switch}: widen --from/--to")
        bp = bps[args.switch - 1]
        say(f"switching at the branch point of cycles {args.param} = {bp['param']:.10g} "
            "onto the other family, on both sides of the point")
        for side, direction in (("one side", 1), ("other side", -1)):
            families.append(continue_cycles(model, args.param, bp, end, settings=settings,
                                            direction=direction, bounds=(lo, hi),
                                            max_period=args.max_period))
            names.append(f"switched cycles, {side}")
            _summary(families[-1], args.param, names[-1])
    _write(args, model, eq, families, state, names)
    if not len(families[0].param):
        return 2
    if curve is not None:
        _curve(args, model, families[0], *curve)
    return 0


def register(sub) -> None:
    """Add the ``cycles`` subcommand to the ``jaxpursuit`` parser."""
    c = sub.add_parser(
        "cycles",
        help="continue a family of periodic orbits (from a Hopf point or an orbit)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Continue a family of periodic orbits in one parameter by shooting,\n"
        "with the Floquet multipliers of every cycle, folds of cycles, period\n"
        "doublings and Neimark-Sacker points. The first cycle comes from the K-th\n"
        "Hopf point of the equilibrium branch on [--from, --to] (--hopf K, the default\n"
        "K = 1) or from a trajectory started at --orbit that returns to its section\n"
        "(at --from).",
        epilog="examples:\n"
        "  jaxpursuit cycles --model FILE.py:vdp --param mu --from -0.5 --to 1 "
        "--out cycles.csv --plot cycles.png\n"
        "  jaxpursuit cycles --model FILE.py:roessler --param c --from 2.5 --to 3.2 "
        "--orbit x=1 --orbit y=1 --orbit z=0 --transient 200 --doubling\n"
        "  jaxpursuit cycles --model FILE.py:roessler --param c --from 2.5 --to 3.2 "
        "--orbit x=1 --orbit y=1 --orbit z=0 --transient 200 --curve period_doubling "
        "--curve-range a=0.1:0.3 --curve-out pd.csv --method rk8-compact\n"
        "Exit status 2 when no cycle converges.",
    )
    add_model_option(c)
    c.add_argument("--param", required=True, help="the continued parameter")
    c.add_argument("--from", dest="start", type=float, required=True,
                   help="one end of the parameter range (with --orbit: the orbit's value)")
    c.add_argument("--to", dest="stop", type=float, required=True,
                   help="the other end of the range")
    add_parameter_options(c)
    add_first_cycle_options(
        c, "start from the K-th Hopf point of the equilibrium branch (default 1)")
    c.add_argument("--doubling", action="store_true",
                   help="switch onto the doubled cycles at the first period doubling")
    c.add_argument("--switch", type=int, default=None, metavar="K",
                   help="switch at the K-th branch point of cycles onto the other family "
                   "(continued from it on both sides: two more families)")
    c.add_argument("--max-period", type=float, default=None,
                   help="end the family where its period reaches this (the approach to a "
                   "homoclinic orbit)")
    c.add_argument("--curve", choices=("fold", "period_doubling", "neimark_sacker"),
                   default=None, help="continue the family's first event of this kind in "
                   "two parameters (--param and the one of --curve-range); --method "
                   "rk8-compact compiles the curve faster")
    c.add_argument("--curve-range", default=None, metavar="P2=LO:HI",
                   help="with --curve: the second parameter and its range")
    c.add_argument("--curve-out", default=None, help="with --curve: the curve's CSV")
    c.add_argument("--curve-plot", default=None,
                   help="with --curve: the curve in the parameter plane (.png, .pdf, .svg)")
    c.add_argument("--state", help="the state of the diagram (default: the first)")
    c.add_argument("--ds", type=float, default=0.01, help="initial step (0.01)")
    c.add_argument("--ds-max", type=float, default=None,
                   help="largest step (default 0.05 per unit of |to - from|)")
    c.add_argument("--max-steps", type=int, default=200, help="cycles at most (200)")
    c.add_argument("--out", help="cycles CSV (one row per cycle)")
    c.add_argument("--events", help="events JSON (equilibria and cycles; with --curve, the "
                   "curve's events too)")
    c.add_argument("--plot", help="bifurcation diagram with the cycles (.png, .pdf, .svg)")
    c.set_defaults(func=cmd_cycles)
