"""The ``portrait`` and ``simulate`` commands (loaded by :mod:`jaxpursuit.cli`)."""

from __future__ import annotations

import argparse

from ._common import (
    FIGURE_EXTS,
    add_model_option,
    add_parameter_options,
    check_output,
    parse_pairs,
    parse_sets,
    say,
    write_csv,
    write_json,
)

__all__ = ["register"]


def _range(text: str | None, what: str):
    if text is None:
        return None
    parts = text.split(",")
    try:
        lo, hi = (float(s) for s in parts)
    except ValueError:
        raise ValueError(f"{what} expects LO,HI (two numbers), got {text!r}") from None
    return lo, hi


def _real_time(model):
    from ..models import MODELS, get_model

    model = get_model(model)
    if model.time == "t":
        return model
    name = model.name + "_rt"
    if name not in MODELS:
        raise ValueError(f"model {model.name!r} has no real-time form (no model {name!r}); "
                         "drop --real-time, or give a real-time model with --model (see "
                         "`jaxpursuit models`)")
    return MODELS[name]


def cmd_portrait(args) -> int:
    from ..models import get_model
    from ..simulate import portrait_data

    check_output(args.out, "--out", FIGURE_EXTS)
    check_output(args.json, "--json", (".json",))
    model = get_model(args.model)
    if args.real_time:
        model = _real_time(model)
    sets = parse_sets(args.set, model, args.param_set)
    axes = tuple(s.strip() for s in args.axes.split(",")) if args.axes else None
    try:
        nx, ny = (int(v) for v in args.starts.lower().split("x"))
    except ValueError:
        raise ValueError(f"--starts expects NXxNY such as 9x7, got {args.starts!r}") from None
    if nx < 1 or ny < 1 or args.field < 2:
        raise ValueError(f"--starts needs at least 1x1 start points and --field at least 2, "
                         f"got --starts {args.starts} --field {args.field}")
    xlim, ylim = _range(args.xlim, "--xlim"), _range(args.ylim, "--ylim")
    fixed = parse_pairs(args.x0, "--x0")
    say(f"phase portrait of {model.name} (compiling: cached on disk for the next run)")
    data = portrait_data(
        model, sets, axes=axes, xlim=xlim, ylim=ylim, fixed=fixed, n_field=args.field,
        n_starts=(nx, ny), t_span=args.t_span, both_directions=not args.forward_only,
        rtol=args.rtol,
    )
    from ..plot.portrait import phase_portrait

    phase_portrait(data, path=args.out)
    print(f"{len(data.trajectories)} trajectories ("
          + ", ".join(f"{v} {k}" for k, v in data.status_counts.items()) + ")")
    for e in data.equilibria:
        state = ", ".join(f"{s}={v:.10g}" for s, v in zip(model.states, e["x"]))
        print(f"  {e['type']}: {state}  ({e['n_unstable']} unstable)")
    if not data.equilibria:
        print("  no equilibrium in the window")
    if args.json:
        write_json(args.json, {
            "model": model.name, "params": data.params, "axes": list(data.axes),
            "equilibria": [
                {"state": dict(zip(model.states, map(float, e["x"]))), "type": e["type"],
                 "n_unstable": e["n_unstable"],
                 "eigvals": [[v.real, v.imag] for v in e["eigvals"]]}
                for e in data.equilibria
            ],
        })
    print(f"wrote {args.out}" + (f", {args.json}" if args.json else ""))
    return 0


def cmd_simulate(args) -> int:
    from ..models import ModelError, get_model
    from ..simulate import centre_state, parse_schedule, simulate, status_message

    check_output(args.out, "--out", (".csv",))
    check_output(args.json, "--json", (".json",))
    check_output(args.plot, "--plot", FIGURE_EXTS)
    if args.max_steps is not None and not 1 <= args.max_steps <= 10_000_000:
        raise ModelError(f"--max-steps must be between 1 and 10000000, got {args.max_steps}")
    model = get_model(args.model)
    sets = parse_sets(args.set, model, args.param_set)
    schedules = {}
    for text in args.throttle or []:
        name, sched = parse_schedule(text, model, sets)
        if name in schedules:
            raise ModelError(f"parameter {name!r} is scheduled twice: give one --throttle per "
                             "parameter (use steps:NAME=V1@T1,V2@T2 for several changes)")
        schedules[name] = sched
    for name in schedules:
        sets.pop(name, None)  # its --set value was the schedule's value before the change
    x0 = parse_pairs(args.x0, "--x0")
    unknown = set(x0) - set(model.states)
    if unknown:
        raise ModelError(f"--x0: unknown state(s) {sorted(unknown)} of {model.name!r}; "
                         f"its states are: {', '.join(model.states)}")
    if len(x0) < model.n:
        try:
            x0 = {**centre_state(model, sets), **x0}
        except ModelError as e:
            raise ModelError(f"{e} (missing --x0 for some states)") from None
    if args.until_capture is not None and args.until_capture < 0:
        raise ModelError(f"--until-capture (the capture radius) must be >= 0, got "
                         f"{args.until_capture}; e.g. --until-capture 1 (R <= 1 m in real "
                         "time)")
    if args.n_save < 2:
        raise ModelError(f"--n-save must be at least 2, got {args.n_save}")
    say(f"simulating {model.name} (compiling: cached on disk for the next run)")
    h = simulate(
        model, x0, t0=args.t0, t1=args.t1, params=sets, schedules=schedules,
        r_capture=args.until_capture, conditions=args.stop_when or (), n_save=args.n_save,
        rtol=args.rtol, atol=args.atol, solver=args.solver, max_steps=args.max_steps,
    )
    rows = h.rows()
    write_csv(args.out, rows)
    tn = h.time
    start = ", ".join(f"{s}={float(v):.6g}" for s, v in x0.items())
    print(status_message(h.status))
    print(f"  from {start} at {tn}={args.t0:g}; {h.num_steps} solver steps")
    if h.status_name == "captured":
        print(f"  capture time {tn} = {h.event_t:.10g}")
    elif h.status_name == "event":
        print(f"  {h.condition_names[h.event_index]} at {tn} = {h.event_t:.10g}")
    final = ", ".join(f"{s}={v:.10g}" for s, v in zip(h.states, h.x_final))
    print(f"  final ({tn}={h.t_final:.10g}): {final}")
    if args.json:
        write_json(args.json, {
            "model": model.name, "status": h.status_name, "t_final": h.t_final,
            "event_t": h.event_t, "final": dict(zip(h.states, map(float, h.x_final))),
            "num_steps": h.num_steps, "params": {k: float(v) for k, v in sets.items()},
            "schedules": list(args.throttle or []),
        })
    if args.plot:
        from ..plot.history import history_plot

        history_plot(h, path=args.plot)
    print(f"wrote {args.out} ({len(rows)} rows)" + (f", {args.json}" if args.json else "")
          + (f", {args.plot}" if args.plot else ""))
    return 0


def register(sub) -> None:
    """Add the ``portrait`` and ``simulate`` subcommands to the ``jaxpursuit`` parser (a
    list of option declarations, one per option: long, not complex)."""
    p = sub.add_parser(
        "portrait",
        help="phase portrait: direction field, trajectories, typed equilibria (Fig. 5)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Draw a phase portrait in the style of the paper's Fig. 5: the direction\n"
        "field, an ensemble of trajectories forwards and backwards in time from a grid of\n"
        "start points, and the equilibria in the window marked with their type.",
        epilog="examples:\n"
        "  jaxpursuit portrait --model paper2d --set k=0.5 --out fig5a.png\n"
        "  jaxpursuit portrait --model paper2d --real-time --set k=0.95 --set a=1 "
        "--set omega=1 --out fig5b.png\n"
        "  jaxpursuit portrait --model paper3d --set eta=0.5 --axes r,phi --x0 k=0.5 "
        "--out p3.png",
    )
    add_model_option(p)
    add_parameter_options(p)
    p.add_argument("--real-time", action="store_true",
                   help="use the model's real-time form (paperXd -> paperXd_rt: R in m, t in s)")
    p.add_argument("--axes", metavar="X,Y", help="the two plotted states (default: first two)")
    p.add_argument("--xlim", metavar="LO,HI", help="window of the first axis (default: r in "
                   "(0, 2], R in (0, 2a])")
    p.add_argument("--ylim", metavar="LO,HI", help="window of the second axis (default: "
                   "phi in [-pi, pi])")
    p.add_argument("--x0", action="append", metavar="STATE=VALUE",
                   help="start value of a state that is not plotted (3-state models)")
    p.add_argument("--starts", default="9x7", metavar="NXxNY",
                   help="grid of start points (default 9x7)")
    p.add_argument("--field", type=int, default=21, help="arrows per side (default 21)")
    p.add_argument("--t-span", type=float, help="integration time each way (default 30 in "
                   "psi, 30/omega s in real time)")
    p.add_argument("--forward-only", action="store_true", help="no backward trajectories")
    p.add_argument("--rtol", type=float, default=1e-8, help="relative tolerance (1e-8)")
    p.add_argument("--json", help="write the equilibria and their types as JSON")
    p.add_argument("--out", required=True, help="the figure (PNG, PDF, SVG)")
    p.set_defaults(func=cmd_portrait)

    s = sub.add_parser(
        "simulate",
        help="time history of one trajectory with throttle schedules and capture (Figs. 9-10)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Integrate one trajectory (diffrax, adaptive, float64) and write its time\n"
        "history: the time, each state, each state's rate (dVdt is the pursuer's\n"
        "acceleration) and each scheduled parameter. Without --x0 the pursuer starts at\n"
        "the pond centre at rest (R = a, phi = 0, V = 0).",
        epilog="throttle schedules (any parameter NAME):\n"
        "  step:t=10,eta=0.66[,from=0]        step at t (from: value before; default the\n"
        "                                     --set value, else 0)\n"
        "  ramp:t0=10,t1=30,eta=0.66[,from=0] linear ramp\n"
        "  steps:eta=0.5@0,0.6@10,0.66@20     piecewise constant VALUE@TIME\n"
        "  const:eta=0.65                     constant\n"
        "examples:\n"
        "  # Fig. 9: throttle step to 0.66 at t = 10 s, stop when R < 1 m\n"
        "  jaxpursuit simulate --model paper3d_rt --throttle 'step:t=10,eta=0.66' "
        "--until-capture 1 --out fig9.csv --plot fig9.png\n"
        "  # Fig. 10: step to eta = 0.65 at t = 0; R tends to a constant, no capture\n"
        "  jaxpursuit simulate --model paper3d_rt --throttle 'step:t=0,eta=0.65' --t1 400 "
        "--until-capture 1 --out fig10.csv --plot fig10.png\n"
        "  # stop when the pursuer reaches the target's speed\n"
        "  jaxpursuit simulate --model paper3d_rt --throttle 'step:t=10,eta=0.66' "
        "--stop-when 'V=a*omega' --out v.csv\n"
        "  jaxpursuit simulate --model paper2d --set k=1.5 --until-capture 1e-8 --out c.csv",
    )
    add_model_option(s)
    add_parameter_options(s)
    s.add_argument("--throttle", "--schedule", action="append", metavar="SPEC",
                   help="a parameter schedule, e.g. 'step:t=10,eta=0.66' (repeatable)")
    s.add_argument("--x0", action="append", metavar="STATE=VALUE",
                   help="initial state (default: the pond centre at rest)")
    s.add_argument("--until-capture", type=float, metavar="R_C",
                   help="stop at capture: r (or R, in m) at or below R_C")
    s.add_argument("--stop-when", action="append", metavar="EXPR=VALUE",
                   help="stop where EXPR crosses VALUE, e.g. 'V=a*omega' (repeatable)")
    s.add_argument("--t0", type=float, default=0.0, help="start time (default 0)")
    s.add_argument("--t1", type=float, help="end time (default 300 s, or psi = 50)")
    s.add_argument("--n-save", type=int, default=1001, help="saved points (default 1001)")
    s.add_argument("--rtol", type=float, default=1e-10, help="relative tolerance (1e-10)")
    s.add_argument("--atol", type=float, default=1e-10, help="absolute tolerance (1e-10)")
    s.add_argument("--solver", default="tsit5",
                   help="tsit5 (default), dopri5, dopri8, bosh3; kvaerno3/4/5 for stiff "
                   "runs (long runs near engagement)")
    s.add_argument("--max-steps", type=int, default=65536, help="most solver steps (65536)")
    s.add_argument("--json", help="write a summary (status, capture time, final state)")
    s.add_argument("--plot", help="figure of the time history (PNG, PDF, SVG)")
    s.add_argument("--out", required=True, help="history CSV: t, states, rates, schedules")
    s.set_defaults(func=cmd_simulate)
