"""The ``jaxpursuit`` command line: the parser of every command and :func:`main`.

Each command lives in its own module of this package (``continuation``, ``sweep``,
``cycles``, ``cycle_sweep``, ``curves``, ``simulate``, ``reproduce``) with a
``register(subparsers)`` function; what they share is in :mod:`jaxpursuit.cli._common`.
No numerics here.
"""

from __future__ import annotations

import argparse
import sys

from . import continuation, curves, cycle_sweep, cycles, reproduce, simulate, sweep
from ._common import QUIET, ParseError

__all__ = ["main", "build_parser"]

#: The command modules, in the order of ``jaxpursuit --help``.
COMMANDS = (continuation, cycles, cycle_sweep, simulate, sweep, curves, reproduce)


def _version() -> str:
    from .._version import __version__

    return __version__


def cmd_models(args) -> int:
    from ..models import MODELS, get_model

    if args.names:
        for name in args.names:
            print(get_model(name).describe())
            print()
        return 0
    for m in MODELS.values():
        print(m.describe())
        print()
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The parser of the whole command line (every subcommand registered)."""
    p = argparse.ArgumentParser(
        prog="jaxpursuit",
        description="Batch bifurcation and sweep engine for pursuit-evasion dynamics.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="run `jaxpursuit COMMAND --help` for a command's options and examples.\n"
        "examples:\n"
        "  jaxpursuit models\n"
        "  jaxpursuit continue --model paper3d --param eta --from 0.3 --to 1 --out branch.csv\n"
        "  jaxpursuit sweep --model paper3d --param eta --from 1e-9 --to 1 \\\n"
        "      --grid a=10:3000:32 --grid omega=0.01:3:32 --log a,omega --out sweep.nc\n"
        "Errors in the arguments print `error: ...` and exit with status 2.\n"
        "Compiled programs are kept in ~/.cache/jaxpursuit/xla (JAXPURSUIT_CACHE=off or DIR).",
    )
    p.add_argument("--version", action="version", version=f"jaxpursuit {_version()}")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress lines on stderr (results and errors are still printed)")
    sub = p.add_subparsers(dest="command", required=True)

    m = sub.add_parser(
        "models",
        help="list the models with their parameters, defaults, units",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="List every registered model (or the ones named): its states,\n"
        "parameters (default, unit, meaning, allowed range), named parameter sets and\n"
        "constraints.",
        epilog="examples:\n"
        "  jaxpursuit models\n"
        "  jaxpursuit models paper3d aero3d\n"
        "A model of your own is given to the other commands as --model FILE.py:NAME.",
    )
    m.add_argument("names", nargs="*", metavar="NAME",
                   help="models to describe (default: all); a name or FILE.py:NAME")
    m.set_defaults(func=cmd_models)

    for mod in COMMANDS:
        mod.register(sub)
    return p


def main(argv=None) -> int:
    """Run the ``jaxpursuit`` command line.

    Arguments:
        argv: the arguments after the program name (default: ``sys.argv[1:]``).

    Returns:
        the exit status: 0 on success, 2 for an error in the arguments, the model or a
        file (printed as ``error: ...`` on stderr), or the command's own status.
    """
    import jax

    from ..batch import initialize
    from ..models import ModelError

    parser = build_parser()
    args = parser.parse_args(argv)
    QUIET["on"] = bool(args.quiet)
    # the command line computes in float64, and joins the cluster its environment names
    # (JAXPURSUIT_COORDINATOR, ...) before anything computes
    jax.config.update("jax_enable_x64", True)
    initialize()
    try:
        return int(args.func(args) or 0)
    except (ModelError, ParseError, ValueError, FileExistsError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # a file that cannot be read or written: name it, no traceback
        where = f"{e.filename}: " if getattr(e, "filename", None) else ""
        print(f"error: {where}{e.strerror or e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
