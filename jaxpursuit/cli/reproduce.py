"""The ``reproduce`` command (loaded by :mod:`jaxpursuit.cli`)."""

from __future__ import annotations

import argparse
import os
import sys

from ._common import ParseError

__all__ = ["register"]


def _check_folder(path: str) -> None:
    """The output folder: an existing writable folder, or one that can be created."""
    if os.path.exists(path) and not os.path.isdir(path):
        raise ParseError(f"--out {path}: is a file, not a folder; give a folder name")
    probe = path
    while not os.path.exists(probe):
        probe = os.path.dirname(os.path.abspath(probe))
    if not os.access(probe, os.W_OK):
        raise ParseError(f"--out {path}: {probe} is not writable; choose another folder")


def cmd_reproduce(args) -> int:
    from ..report import reproduce

    _check_folder(args.out)
    S = reproduce(args.out, quick=args.quick)
    print(f"wrote {', '.join(S['files'])} to {args.out}/")
    status = S["reachable"].get("status")
    if status != "ok":
        print(f"note: reachable.png not written ({S['reachable'].get('reason')})",
              file=sys.stderr)
    return 1 if status == "failed" else 0


def register(sub) -> None:
    """Add the ``reproduce`` subcommand to the ``jaxpursuit`` parser."""
    p = sub.add_parser(
        "reproduce",
        help="recompute the paper's figures and tables beside its numbers, and the "
        "reachable set",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Recompute every figure and table of Shekhawat & Sinha (Figs. 5-10,\n"
        "Table 2) with this engine, side by side with the paper's printed numbers, plus the\n"
        "reachable engagement set over (a, omega) that the paper leaves open. Writes PNGs,\n"
        "table2.csv/.md, summary.json and a one-page report.md.",
        epilog="examples:\n"
        "  jaxpursuit reproduce                      # into results/paper/\n"
        "  jaxpursuit reproduce --out /tmp/p --quick  # reduced resolution, same numbers\n"
        "Exit status 1 if the reachable-set step failed (the other outputs are written).",
    )
    p.add_argument("--out", default="results/paper", help="output folder (default "
                   "results/paper)")
    p.add_argument("--quick", action="store_true", help="reduced resolution (portraits, "
                   "saved points, sweep grid); summary numbers are unchanged")
    p.set_defaults(func=cmd_reproduce)
