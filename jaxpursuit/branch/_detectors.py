"""The event detectors of a branch, as strategy objects, and the codes the engine stores
(columns of the per-point test vector, event kinds).

A detector says where along a branch it fires (a mask over the intervals between
consecutive points, from the sign changes of the per-point test vector and the unstable
counts, :class:`Intervals`), which test function refines it (one of the tests the shared
refinement loop evaluates, selected by data: see :func:`._detect._events`), and the event
kind it reports. A :class:`ContinuationProblem` holds the detectors it runs
(``detect=``, by name or as objects); :data:`DETECTORS` names the built-in ones.
"""

from __future__ import annotations

from typing import ClassVar, NamedTuple

import equinox as eqx
import jax

# columns of the per-point test vector
C_FOLD, C_BP, C_HOPF, C_TYPE, C_DOM, C_CRIT, C_LEV = range(7)
# event kind codes (see EVENT_KINDS)
K_FOLD, K_HOPF, K_BP, K_STAB, K_TYPE, K_LEVEL, K_BOUNDARY = 1, 2, 3, 4, 5, 6, 7

__all__ = ["Intervals", "Detector", "Fold", "Hopf", "BranchPoint", "StabilityChange",
           "TypeChange", "Boundary", "LevelCrossing", "LevelTouch", "DETECTORS",
           "detectors_of", "K_FOLD", "K_HOPF", "K_BP", "K_STAB", "K_TYPE", "K_LEVEL",
           "K_BOUNDARY"]


class Intervals(NamedTuple):
    """What the detectors read, per interval between consecutive points (``S - 1`` rows).

    ``sc``: sign changes of the per-point test vector (its columns); ``eig_ok``: both ends
    have countable eigenvalues, on the same side of the singular boundary; ``dstab``: the
    unstable count differs; ``ch_type``: the number of complex pairs changes; ``level_end``:
    a level reached exactly at a singular end point (reported by the end-of-branch check
    instead, ``(S - 1, L)``); ``level_small``: a level within 1e-2 of zero at an end of the
    interval; ``last_at_boundary``: the last interval of a branch that ends on the singular
    boundary (``(S - 1, 1)``); ``n_levels``: ``L``.
    """

    sc: jax.Array
    eig_ok: jax.Array
    dstab: jax.Array
    ch_type: jax.Array
    level_end: jax.Array
    level_small: jax.Array
    last_at_boundary: jax.Array
    n_levels: int


class Detector(eqx.Module):
    """An event detector: the intervals where it fires, its test and its event kind.

    Class attributes: ``name`` (what ``detect=`` calls it), ``kind`` (the event code it
    reports; negative for a candidate the refinement may reject: a touch that does not
    reach its level), ``test`` (the refined test function: ``fold`` the parameter
    component of the tangent, ``crit`` the real part closest to zero, ``bp`` the bordered
    determinant, ``type`` the type test, ``dom`` the domain function, ``lev`` and
    ``touch`` a level and its slope along the branch).
    """

    name: ClassVar[str]
    kind: ClassVar[int]
    test: ClassVar[str]

    def active(self, prob) -> bool:
        """Whether the detector runs on ``prob`` (static)."""
        return True

    def mask(self, iv: Intervals) -> jax.Array:
        """Where it fires: ``(S - 1, width)`` booleans (width 1, or one per level)."""
        raise NotImplementedError


class Fold(Detector):
    """A turning point in the parameter: the tangent's parameter component changes sign."""

    name = "fold"
    kind = K_FOLD
    test = "fold"

    def mask(self, iv):
        return iv.sc[:, C_FOLD:C_FOLD + 1]


class Hopf(Detector):
    """A pair of eigenvalues crosses the imaginary axis: the Hopf test changes sign and the
    unstable count changes (the Hopf test also vanishes at neutral saddles); refined on
    the real part closest to zero."""

    name = "hopf"
    kind = K_HOPF
    test = "crit"

    def mask(self, iv):
        return (iv.sc[:, C_HOPF] & iv.eig_ok & iv.dstab)[:, None]


class BranchPoint(Detector):
    """A branch point: the determinant of the bordered Jacobian changes sign."""

    name = "branch_point"
    kind = K_BP
    test = "bp"

    def mask(self, iv):
        return iv.sc[:, C_BP:C_BP + 1]


class StabilityChange(Detector):
    """The number of unstable eigenvalues changes."""

    name = "stability"
    kind = K_STAB
    test = "crit"

    def mask(self, iv):
        return (iv.eig_ok & iv.dstab)[:, None]


class TypeChange(Detector):
    """The number of complex pairs changes (a focus becomes a node)."""

    name = "type"
    kind = K_TYPE
    test = "type"

    def mask(self, iv):
        return (iv.ch_type & iv.eig_ok)[:, None]


class Boundary(Detector):
    """A crossing of the singular boundary, on a branch continued through it."""

    name = "boundary"
    kind = K_BOUNDARY
    test = "dom"

    def active(self, prob):
        return prob.through_singular

    def mask(self, iv):
        return iv.sc[:, C_DOM:C_DOM + 1]


class LevelCrossing(Detector):
    """A level function crosses zero (one column per level)."""

    name = "levels"
    kind = K_LEVEL
    test = "lev"

    def active(self, prob):
        return bool(prob.levels)

    def mask(self, iv):
        cg = slice(C_LEV, C_LEV + iv.n_levels)
        return iv.sc[:, cg] & ~iv.level_end


class LevelTouch(Detector):
    """A level whose slope along the branch changes sign near zero without a crossing (an
    extremum that touches the level); kept only where the level is reached."""

    name = "levels"
    kind = -K_LEVEL
    test = "touch"

    def active(self, prob):
        return any(lev.touch for lev in prob.levels)

    def mask(self, iv):
        L = iv.n_levels
        cg, cd = slice(C_LEV, C_LEV + L), slice(C_LEV + L, C_LEV + 2 * L)
        return iv.sc[:, cd] & ~iv.sc[:, cg] & iv.level_small & ~iv.last_at_boundary


#: The detectors in the order the engine runs them (their candidates are refined in order
#: along the branch, then in this order).
_ORDER = (Fold(), Hopf(), BranchPoint(), StabilityChange(), TypeChange(), Boundary(),
          LevelCrossing(), LevelTouch())

#: The names ``detect=`` takes (``levels`` covers crossings and touches); the boundary
#: detector runs on every branch continued through the singular boundary.
DETECTOR_NAMES = frozenset(d.name for d in _ORDER) - {"boundary"}
#: The names of the built-in detectors (all run by default).
DETECTORS = DETECTOR_NAMES


def names_of(detect) -> frozenset:
    """The names of ``detect``: names or :class:`Detector` objects (``ValueError``
    naming an unknown one)."""
    out = set()
    for d in detect:
        name = d.name if isinstance(d, Detector) else d
        if name not in DETECTOR_NAMES:
            raise ValueError(f"unknown detector {name!r}; choose from "
                             f"{sorted(DETECTOR_NAMES)} or give Detector objects")
        out.add(name)
    return frozenset(out)


def detectors_of(prob) -> tuple:
    """The detectors that run on ``prob``, in the engine's order."""
    return tuple(d for d in _ORDER
                 if (d.name in prob.detect or isinstance(d, Boundary)) and d.active(prob))
