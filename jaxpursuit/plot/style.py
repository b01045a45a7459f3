"""The shared figure style: symbols and units in the labels, journal figure sizes,
colour-blind-safe colours, legends outside the data, and writing PNG, PDF or SVG by the
extension of the path.

- :func:`symbol` / :func:`label`: ``"eta"`` -> ``η``, ``"eta_min"`` -> ``η_min`` (subscript),
  ``("phi", "rad")`` -> ``φ [rad]``; dimensionless quantities (unit ``"-"``) get no unit.
- :data:`ONE_COLUMN`, :data:`TWO_COLUMN` and :func:`figsize`: widths of a one- and a
  two-column journal figure (89 mm and 183 mm).
- :data:`COLORS`: the Okabe-Ito palette (distinguishable with every common colour-vision
  deficiency); :data:`UNSTABLE_COLORS` colour a branch by its number of unstable
  eigenvalues.
- :func:`rc` / :func:`styled`: the font sizes and line widths as a ``matplotlib`` rc
  context (a decorator for figure functions); the global ``rcParams`` stay untouched.
- :func:`legend_below`: one legend under the axes, outside every data area.
- :func:`save`: write a figure; the suffix (``.png``, ``.pdf``, ``.svg``, ``.eps``) picks the
  format, and the vector formats carry no creation date, so that they are reproducible.
"""

from __future__ import annotations

import functools
import pathlib
import re

__all__ = ["GREEK", "COLORS", "UNSTABLE_COLORS", "ONE_COLUMN", "TWO_COLUMN", "DPI", "RC",
           "symbol", "unit_text", "label", "wrap", "figsize", "rc", "styled", "legend_below",
           "save", "FORMATS"]

#: Names written as Greek letters in labels.
GREEK = {
    "alpha": "\u03b1", "beta": "\u03b2", "gamma": "\u03b3", "delta": "\u03b4",
    "epsilon": "\u03b5", "zeta": "\u03b6", "eta": "\u03b7", "theta": "\u03b8",
    "kappa": "\u03ba", "lambda": "\u03bb", "mu": "\u03bc", "nu": "\u03bd", "xi": "\u03be",
    "pi": "\u03c0", "rho": "\u03c1", "sigma": "\u03c3", "tau": "\u03c4", "phi": "\u03c6",
    "chi": "\u03c7", "psi": "\u03c8", "omega": "\u03c9",
    "Gamma": "\u0393", "Delta": "\u0394", "Theta": "\u0398", "Lambda": "\u039b",
    "Sigma": "\u03a3", "Phi": "\u03a6", "Psi": "\u03a8", "Omega": "\u03a9",
}

#: The Okabe-Ito palette.
COLORS = {
    "black": "#000000", "orange": "#E69F00", "sky": "#56B4E9", "green": "#009E73",
    "yellow": "#F0E442", "blue": "#0072B2", "vermillion": "#D55E00", "purple": "#CC79A7",
    "grey": "#BBBBBB",
}

#: Line colour of a branch segment with ``n`` unstable eigenvalues (``n >= 4``: the last).
UNSTABLE_COLORS = (COLORS["black"], COLORS["blue"], COLORS["vermillion"], COLORS["purple"],
                   COLORS["green"])

#: Figure widths in inches: one journal column (89 mm) and the full page width (183 mm).
ONE_COLUMN = 3.5
TWO_COLUMN = 7.2

#: Resolution of raster (PNG) output.
DPI = 300

#: The rc settings of every figure of the package (8-point text at print size).
RC = {
    "font.size": 8.0,
    "axes.titlesize": 8.5,
    "axes.labelsize": 8.0,
    "xtick.labelsize": 7.0,
    "ytick.labelsize": 7.0,
    "legend.fontsize": 7.0,
    "figure.titlesize": 9.0,
    "axes.linewidth": 0.6,
    "lines.linewidth": 1.2,
    "lines.markersize": 5.0,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "xtick.minor.width": 0.4,
    "ytick.minor.width": 0.4,
    "grid.linewidth": 0.4,
    "grid.alpha": 0.35,
    "hatch.linewidth": 0.8,
    "legend.frameon": False,
    "legend.handlelength": 2.2,
    "savefig.dpi": DPI,
    "pdf.fonttype": 42,       # TrueType in PDF: editable text, accepted by journals
    "svg.fonttype": "none",   # text as text in SVG
    "svg.hashsalt": "jaxpursuit",  # fixed element ids: the same figure, the same file
    "mathtext.default": "regular",
}

#: Output formats by suffix.
FORMATS = ("png", "pdf", "svg", "eps")

_UNITS = {"m/s^2": "m/s\u00b2", "m^2": "m\u00b2", "1/s": "s\u207b\u00b9", "rad/s^2":
          "rad/s\u00b2", "kg/m^3": "kg/m\u00b3", "deg": "\u00b0"}


def symbol(name: str) -> str:
    """The symbol of a quantity name: Greek letters spelled out become the letter, a suffix
    after ``_`` becomes a subscript (``"eta_min"`` -> ``η`` with subscript ``min``,
    ``"C_L"`` -> ``C`` with subscript ``L``), ``"dVdt"`` -> ``dV/dt``; other names are kept.
    """
    name = str(name)
    m = re.fullmatch(r"d(\w)d(\w)", name)
    if m:
        return f"d{symbol(m.group(1))}/d{symbol(m.group(2))}"
    base, _, sub = name.partition("_")
    text = GREEK.get(base, base)
    if sub:
        sub = GREEK.get(sub, sub).replace(" ", r"\ ")
        text += rf"$_\mathregular{{{sub}}}$"
    return text


def unit_text(unit: str | None) -> str:
    """A unit as printed (``"m/s^2"`` -> ``m/s²``); ``""`` for none or dimensionless."""
    if unit is None or unit in ("", "-", "1"):
        return ""
    return _UNITS.get(unit, unit)


def label(name: str, unit: str | None = None) -> str:
    """An axis label: the symbol of ``name`` and its unit in brackets (none when
    dimensionless): ``label("phi", "rad")`` -> ``φ [rad]``, ``label("eta", "-")`` -> ``η``."""
    u = unit_text(unit)
    return f"{symbol(name)} [{u}]" if u else symbol(name)


def wrap(text: str, fig, fontsize: float | None = None) -> str:
    """``text`` broken into lines that fit the width of ``fig`` at ``fontsize`` (default
    the figure-title size); existing line breaks are kept."""
    import textwrap

    fs = fontsize or RC["figure.titlesize"]
    width = max(20, int(fig.get_figwidth() * 72.0 / (0.56 * fs)))
    return "\n".join(textwrap.fill(line, width) for line in str(text).split("\n"))


def figsize(columns: int = 1, aspect: float = 0.75) -> tuple[float, float]:
    """``(width, height)`` in inches of a one- (``columns=1``) or two-column figure, with
    ``height = aspect * width``."""
    w = ONE_COLUMN if columns == 1 else TWO_COLUMN
    return (w, aspect * w)


@functools.lru_cache(maxsize=1)
def _rc() -> dict:
    from cycler import cycler

    order = ("blue", "vermillion", "green", "orange", "purple", "sky", "black", "yellow")
    return {**RC, "axes.prop_cycle": cycler(color=[COLORS[c] for c in order])}


def rc():
    """The package's rc settings as a context manager (``with rc(): ...``)."""
    import matplotlib

    return matplotlib.rc_context(_rc())


def styled(fn):
    """Run a figure function inside :func:`rc` (text sizes are fixed when artists are
    made, so the figure keeps them after the context ends)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with rc():
            return fn(*args, **kwargs)

    return wrapper


def legend_below(fig, handles, labels=None, ncol: int | None = None, ax=None, pad=0.02):
    """One legend under the axes ``ax`` (or under the whole figure), outside the data.

    Arguments:
        fig: the figure.
        handles: legend handles; their labels are used when ``labels`` is not given.
        labels: the texts.
        ncol: columns (default: up to 3, fewer for few entries).
        ax: anchor under these axes (default: under all axes of the figure).
        pad: the gap under the anchor, in figure (or axes) fractions.

    Returns:
        the legend (saved with ``bbox_inches="tight"`` by :func:`save`, so nothing is cut).
    """
    if labels is None:
        labels = [h.get_label() for h in handles]
    ncol = ncol or min(3, max(1, len(handles)))
    kw = dict(ncol=ncol, frameon=False, handlelength=2.2, columnspacing=1.2,
              borderaxespad=0.0)
    fig.canvas.draw()  # the tick labels' extent, to place the legend under them
    renderer = fig.canvas.get_renderer()
    if ax is not None:
        bottom = ax.get_tightbbox(renderer).y0
        y = ax.transAxes.inverted().transform((0.0, bottom))[1]
        return ax.legend(handles, labels, loc="upper center",
                         bbox_to_anchor=(0.5, y - pad), bbox_transform=ax.transAxes, **kw)
    bottom = min(a.get_tightbbox(renderer).y0 for a in fig.axes if a.get_visible())
    y = fig.transFigure.inverted().transform((0.0, bottom))[1]
    return fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, y - pad),
                      bbox_transform=fig.transFigure, **kw)


def save(fig, path, dpi: int = DPI, close: bool = True) -> pathlib.Path:
    """Write ``fig`` to ``path``; the suffix picks the format (``.png``, ``.pdf``, ``.svg``,
    ``.eps``; none: PNG). The bounding box is tight (legends outside the axes included);
    PDF and SVG files carry no creation date, so the same figure gives the same file.

    Returns:
        the path written.
    """
    path = pathlib.Path(path)
    fmt = path.suffix.lower().lstrip(".") or "png"
    if fmt not in FORMATS:
        raise ValueError(f"cannot write a figure as {path.suffix!r}: use one of "
                         + ", ".join(f".{f}" for f in FORMATS))
    meta = {"pdf": {"CreationDate": None, "ModDate": None}, "svg": {"Date": None},
            "eps": {}, "png": {}}[fmt]
    with rc():
        fig.savefig(path, format=fmt, dpi=dpi, bbox_inches="tight", pad_inches=0.03,
                    metadata=meta or None)
    if close:
        import matplotlib.pyplot as plt

        plt.close(fig)
    return path
