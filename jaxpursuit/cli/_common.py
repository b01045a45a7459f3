"""What every command shares: parameter parsing, output checks, files and progress lines.

No numerics here. The commands (one module each in this package) import from this module;
it imports nothing of theirs.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

from .._tables import write_csv

__all__ = [
    "ParseError",
    "parse_sets",
    "parse_pairs",
    "parse_range",
    "add_model_option",
    "add_parameter_options",
    "check_output",
    "write_json",
    "write_csv",
    "say",
]


class ParseError(ValueError):
    """A command-line value that does not parse; :func:`jaxpursuit.cli.main` prints it as
    ``error: ...`` and exits with status 2.

    Arguments:
        message: what was wrong and what to give instead.
    """


#: Set by ``--quiet``: progress lines are not printed (results and errors still are).
QUIET = {"on": False}


def say(msg: str) -> None:
    """One progress line on stderr (silenced by ``--quiet``)."""
    if not QUIET["on"]:
        print(msg, file=sys.stderr, flush=True)


def add_model_option(p: argparse.ArgumentParser) -> None:
    """``--model NAME`` (a registered model, or ``FILE.py:NAME`` of the user's own)."""
    p.add_argument("--model", required=True,
                   help="model name or FILE.py:NAME (see `jaxpursuit models`)")


def add_parameter_options(p: argparse.ArgumentParser) -> None:
    """``--set NAME=VALUE`` (repeatable) and ``--param-set NAME`` on a command's parser."""
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="fix a model parameter (repeatable; applied after --param-set)")
    p.add_argument("--param-set", dest="param_set", metavar="NAME",
                   help="a named parameter set of the model, e.g. textbook or F18-SA for "
                   "aero3d (`jaxpursuit models NAME` lists them)")


def parse_pairs(items, what: str, key: str = "NAME", example: str = "k=0.5") -> dict:
    """``["r=0.9", "phi=0.4"]`` -> ``{"r": 0.9, "phi": 0.4}`` for an option ``what`` that
    takes ``KEY=VALUE`` items; :class:`ParseError` naming the item otherwise."""
    out = {}
    for item in items or []:
        if "=" not in item:
            raise ParseError(f"{what} expects {key}=VALUE (e.g. {what} {example}), got {item!r}")
        k, v = item.split("=", 1)
        try:
            out[k.strip()] = float(v)
        except ValueError:
            raise ParseError(f"{what} {k.strip()}: {v!r} is not a number") from None
    return out


def parse_sets(items, model, set_name: str | None = None) -> dict:
    """``["a=100", "omega=0.5"]`` -> ``{"a": 100.0, "omega": 0.5}``, names checked.

    Arguments:
        items: ``NAME=VALUE`` strings (the ``--set`` values; ``None`` for none).
        model: the :class:`~jaxpursuit.models.Model` whose parameter names are allowed.
        set_name: a named parameter set of the model (``--param-set``); its values come
            first and ``items`` override them.

    Returns:
        dict name -> float. Raises :class:`ParseError` for text without ``=`` or a value
        that is not a finite number, :class:`~jaxpursuit.models.ModelError` for an unknown
        name or parameter set.
    """
    out = {}
    if set_name is not None:
        out.update(model.parameter_set(set_name))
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
        if not math.isfinite(out[name]):
            raise ParseError(f"--set {name}: {val!r} is not a finite number")
    return out


def parse_range(text: str, model, expect: str, what: str = "--range") -> tuple[float, float]:
    """``"omega=0.01:3"`` -> ``(0.01, 3.0)``: a parameter's interval, checked.

    Arguments:
        text: ``NAME=LO:HI`` with ``LO < HI``.
        model: the model whose parameter ``NAME`` is; both ends must be allowed values.
        expect: the parameter the interval must be for.
        what: the option's name for the messages.
    """
    if "=" not in text or text.count(":") != 1:
        raise ParseError(f"{what} expects NAME=LO:HI with two numbers (e.g. {what} "
                         f"{expect}=0.01:3), got {text!r}")
    name, spec = (s.strip() for s in text.split("=", 1))
    if name != expect:
        raise ParseError(f"{what} is for the parameter {expect!r}, not {name!r}")
    try:
        lo, hi = (float(v) for v in spec.split(":"))
    except ValueError:
        raise ParseError(f"{what} {text!r}: LO and HI must be numbers") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ParseError(f"{what} {text!r}: LO and HI must be finite")
    if lo >= hi:
        raise ParseError(f"{what} {text!r}: LO must be below HI (give {name}={min(lo, hi):g}:"
                         f"{max(lo, hi):g})")
    model.check_value(name, lo)
    model.check_value(name, hi)
    return lo, hi


#: Figure formats matplotlib writes, by file extension.
FIGURE_EXTS = (".png", ".pdf", ".svg", ".eps", ".jpg", ".jpeg", ".tif", ".tiff")


def check_output(path: str | None, what: str, exts: tuple[str, ...] | None = None) -> None:
    """Refuse an output path before any work: its folder must exist and be writable, the
    path must not be a folder, and its extension must be one of ``exts``.

    Arguments:
        path: the path given (``None``: nothing to check).
        what: the option's name for the message, e.g. ``"--out"``.
        exts: allowed extensions (lower case, with the dot), or ``None`` for any.
    """
    if path is None:
        return
    if os.path.isdir(path):
        raise ParseError(f"{what} {path}: is a directory; give a file name")
    if exts is not None and os.path.splitext(path)[1].lower() not in exts:
        raise ParseError(f"{what} {path}: the extension must be one of {', '.join(exts)}")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ParseError(f"{what} {path}: the folder {folder} does not exist; create it first")
    if not os.access(folder, os.W_OK) or (os.path.exists(path) and not os.access(path, os.W_OK)):
        raise ParseError(f"{what} {path}: not writable; choose another location")


def _json_num(x):
    return None if (isinstance(x, float) and not math.isfinite(x)) else x


def _clean(obj):
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return _json_num(obj)


def write_json(path, obj) -> None:
    """``obj`` as indented JSON, non-finite numbers as ``null``."""
    with open(path, "w") as fh:
        json.dump(_clean(obj), fh, indent=2, allow_nan=False)
        fh.write("\n")
