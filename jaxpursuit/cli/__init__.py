"""The ``jaxpursuit`` command line (``jaxpursuit COMMAND --help`` for each command).

:func:`main` runs it; :func:`build_parser` is its parser. One module per command, the
shared parsing in :mod:`jaxpursuit.cli._common`.
"""

from ._common import ParseError, parse_sets
from .main import build_parser, main

__all__ = ["main", "build_parser", "parse_sets", "ParseError"]
