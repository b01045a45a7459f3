"""The ``jaxpursuit`` command line: argument parsing, files and progress; no numerics here."""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys

__all__ = ["main", "parse_sets", "ParseError"]


class ParseError(ValueError):
    """A command-line value that does not parse; :func:`main` prints it as ``error: ...``
    and exits with status 2.

    Arguments:
        message: what was wrong and what to give instead.
    """


def parse_sets(items, model) -> dict:
    """``["a=100", "omega=0.5"]`` -> ``{"a": 100.0, "omega": 0.5}``, names checked.

    Arguments:
        items: ``NAME=VALUE`` strings (the ``--set`` values; ``None`` for none).
        model: the :class:`~jaxpursuit.models.Model` whose parameter names are allowed.

    Returns:
        dict name -> float. Raises :class:`ParseError` for text without ``=`` or a value
        that is not a number, :class:`~jaxpursuit.models.ModelError` for an unknown name.
    """
    out = {}
    for item in items or []:
        if "=" not in item:
            raise ParseError(f"--set expects NAME=VALUE (e.g. --set a=100), got {item!r}")
        name, val = item.split("=", 1)
        name = name.strip()
        model.check_name(name)
        try:
            out[name] = float(val)
        except ValueError:
            raise ParseError(f"--set {name}: {val!r} is not a number") from None
    return out


def _json_num(x):
    return None if (isinstance(x, float) and not math.isfinite(x)) else x


def _clean(obj):
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return _json_num(obj)


def write_json(path, obj) -> None:
    with open(path, "w") as fh:
        json.dump(_clean(obj), fh, indent=2, allow_nan=False)
        fh.write("\n")


def write_csv(path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as fh:
        if not rows:
            return
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})


# ---- commands ---------------------------------------------------------------------------
def cmd_models(args) -> int:
    from .models import MODELS

    for m in MODELS.values():
        print(m.describe())
        print()
    return 0


def cmd_continue(args) -> int:
    from .branch import Settings, continuation, status_message
    from .models import get_model

    model = get_model(args.model)
    sets = parse_sets(args.set, model)
    model.check_name(args.param)
    if args.param in sets:
        raise ParseError(f"--set {args.param}=... conflicts with --param {args.param}: "
                         "the continuation parameter is given by --from/--to")
    settings = Settings(
        ds=args.ds, ds_max=args.ds_max, ds_min=args.ds_min, max_steps=args.max_steps,
        newton_tol=args.tol,
    )
    levels = list(model.levels) + list(args.level or [])
    x0 = None
    if args.x0:
        x0 = {}
        for item in args.x0:
            if "=" not in item:
                raise ParseError(f"--x0 expects STATE=VALUE (e.g. --x0 r=0.9), got {item!r}")
            k, v = item.split("=", 1)
            try:
                x0[k.strip()] = float(v)
            except ValueError:
                raise ParseError(f"--x0 {k.strip()}: {v!r} is not a number") from None
    _progress(f"continuing {model.name} in {args.param} from {args.start:g} to {args.stop:g}"
              f"{' through the singular line' if args.through_singular else ''} (compiling...)")
    branch = continuation(
        model, args.start, args.stop, param=args.param, params=sets, x0=x0, settings=settings,
        levels=levels, through_singular=args.through_singular,
        direction="both" if args.both else 1,
    )
    status = int(branch.status)
    print(f"{branch.message}; {int(branch.count)} points, "
          f"{int(branch.stats['rejected'])} rejected steps, "
          f"{int(branch.stats['newton_iterations'])} Newton iterations")
    if int(branch.count) == 0:
        print("error: the branch could not start: " + status_message(status),
              file=sys.stderr)
        return 2
    rows = branch.rows()
    write_csv(args.out, rows)
    events = branch.event_list()
    for e in events:
        extra = f" ({e['expr']})" if "expr" in e else ""
        state = ", ".join(f"{k}={v:.10g}" for k, v in e["state"].items())
        print(f"  {e['kind']}{extra}: {args.param}={e['param']:.12g}  {state}"
              f"{'' if e['converged'] else '  [not converged]'}")
    if args.events:
        write_json(args.events, events)
    if args.plot:
        from .plot import bifurcation_diagram

        bifurcation_diagram(branch, model=model, path=args.plot)
    print(f"wrote {args.out}" + (f", {args.events}" if args.events else "")
          + (f", {args.plot}" if args.plot else ""))
    return 0


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="jaxpursuit",
        description="Batch bifurcation and sweep engine for pursuit-evasion dynamics.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="run `jaxpursuit COMMAND --help` for a command's options and examples.\n"
        "examples:\n"
        "  jaxpursuit models\n"
        "  jaxpursuit continue --model paper3d --param eta --from 0.3 --to 1 --out branch.csv\n"
        "  jaxpursuit sweep --model paper3d --param eta --from 1e-6 --to 1 \\\n"
        "      --grid a=10:3000:32 --grid omega=0.01:3:32 --log a,omega --out sweep.nc\n"
        "Errors in the arguments print `error: ...` and exit with status 2.",
    )
    sub = p.add_subparsers(dest="command", required=True)

    m = sub.add_parser(
        "models",
        help="list the models with their parameters, defaults, units",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="List every registered model: its states, parameters (default, unit,\n"
        "meaning, allowed range), named parameter sets and constraints.",
        epilog="example:\n"
        "  jaxpursuit models\n"
        "A model of your own is given to the other commands as --model FILE.py:NAME.",
    )
    m.set_defaults(func=cmd_models)

    c = sub.add_parser(
        "continue",
        help="continue a branch of equilibria in one parameter",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
        "  jaxpursuit continue --model paper3d --param eta --from 0.3 --to 1 "
        "--out branch.csv --events events.json --plot fig8.png\n"
        "  jaxpursuit continue --model paper2d --param k --from -1 --to 1 --through-singular "
        "--out circle.csv --plot fig6.png\n"
        "  jaxpursuit continue --model paper3d --param eta --from 0.05 --to 1 "
        "--set a=200 --set omega=0.5 --level r=0.5 --out b.csv\n"
        "Exit status 2 when the branch cannot start (no equilibrium found at --from).",
        description="Continue a branch of equilibria in one parameter (pseudo-arclength,\n"
        "float64) and report its special points: folds, Hopf points, branch points,\n"
        "stability and type changes, levels and the singular boundary.",
    )
    c.add_argument("--model", required=True,
                   help="model name or FILE.py:NAME (see `jaxpursuit models`)")
    c.add_argument("--param", required=True,
                   help="the continuation parameter (one of the model's parameters)")
    c.add_argument("--from", dest="start", type=float, required=True,
                   help="parameter value at the start (the equilibrium there is found)")
    c.add_argument("--to", dest="stop", type=float, required=True,
                   help="the branch ends where the parameter leaves [from, to]")
    c.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="fix another parameter (repeatable)")
    c.add_argument("--x0", action="append", metavar="STATE=VALUE",
                   help="guess of the start state (repeatable; default: closed form or "
                   "model guess)")
    c.add_argument("--level", action="append", metavar="EXPR=VALUE",
                   help="report where EXPR crosses VALUE, e.g. r=0.5 (repeatable; the "
                   "model's own levels such as k=1 are always watched)")
    c.add_argument("--through-singular", action="store_true",
                   help="continue on the desingularized field across r = 0 (paper Fig. 6)")
    c.add_argument("--both", action="store_true", help="continue in both directions")
    c.add_argument("--ds", type=float, default=0.01, help="initial step (default 0.01)")
    c.add_argument("--ds-max", type=float, default=0.05, help="largest step (default 0.05)")
    c.add_argument("--ds-min", type=float, default=1e-9, help="smallest step (default 1e-9)")
    c.add_argument("--max-steps", type=int, default=512, help="point buffer size (512)")
    c.add_argument("--tol", type=float, default=1e-10, help="Newton tolerance (1e-10)")
    c.add_argument("--out", required=True, help="branch CSV (one row per point)")
    c.add_argument("--events", help="events JSON")
    c.add_argument("--plot", help="bifurcation diagram PNG")
    c.set_defaults(func=cmd_continue)

    for mod in _subcommands():
        mod.register(sub)
    return p


def _subcommands():
    """The subcommands defined beside their packages (each module has ``register``)."""
    from .curves import _cli as curves_cli
    from .report import _cli as report_cli
    from .simulate import _cli as simulate_cli
    from .sweeps import _cli as sweeps_cli

    return (simulate_cli, sweeps_cli, curves_cli, report_cli)


def _compilation_cache() -> None:
    """Keep compiled kernels on disk between runs (the first run of each kind compiles;
    later runs load it). ``JAXPURSUIT_CACHE=off`` disables, ``JAXPURSUIT_CACHE=DIR`` moves it."""
    import os

    import jax

    where = os.environ.get("JAXPURSUIT_CACHE",
                           os.path.join(os.path.expanduser("~"), ".cache", "jaxpursuit", "xla"))
    if where.lower() in ("off", "0", "none", ""):
        return
    try:
        jax.config.update("jax_compilation_cache_dir", where)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    except Exception:  # an older jax without the persistent cache: compile every time
        pass


def main(argv=None) -> int:
    """Run the ``jaxpursuit`` command line.

    Arguments:
        argv: the arguments after the program name (default: ``sys.argv[1:]``).

    Returns:
        the exit status: 0 on success, 2 for an error in the arguments or the model
        (printed as ``error: ...`` on stderr), or the command's own status.
    """
    from .models import ModelError

    _compilation_cache()

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ModelError, ParseError, ValueError, FileExistsError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
