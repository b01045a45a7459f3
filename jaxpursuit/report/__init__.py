"""The paper, recomputed: ``jaxpursuit reproduce`` writes every figure and table of
Shekhawat & Sinha beside the paper's own numbers, and the reachable engagement set the
paper leaves open.

- :func:`reproduce`: run everything into a folder (figures, ``table2.csv``/``.md``,
  ``summary.json``, ``report.md``), one progress line per stage;
- the command ``jaxpursuit reproduce [--out DIR] [--quick]`` (:mod:`jaxpursuit.cli.reproduce`).

Only the public API is used: continuation branches and their refined events, the
simulation and portrait functions, the sweep, and the package's plotting functions.
"""

from ._run import FILES, reproduce, versions

__all__ = ["reproduce", "FILES", "versions"]
