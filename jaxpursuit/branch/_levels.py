"""User level functions ``g(x, p) = 0`` of state and parameters (``"k=1"``, ``"r=0.5"``)."""

from __future__ import annotations

import ast
import functools
from collections.abc import Callable
from dataclasses import dataclass

import jax.numpy as jnp

from ..models import Model, ModelError

__all__ = ["Level", "parse_level", "engagement_condition"]

_FUNCS = {
    name: getattr(jnp, name)
    for name in ("sin", "cos", "tan", "arcsin", "arccos", "arctan", "arctan2", "sqrt", "exp",
                 "log", "abs", "sinh", "cosh", "tanh", "minimum", "maximum")
}
_FUNCS.update({"asin": jnp.arcsin, "acos": jnp.arccos, "atan": jnp.arctan, "pi": jnp.pi})


@dataclass(frozen=True)
class Level:
    """A level function: an event is reported where ``fn(x, p)`` crosses (or touches) zero.

    Arguments:
        expr: the text shown in results (``"k=1"``).
        fn: ``fn(x, p) -> scalar``.
        touch: also report where the level is only touched (an extremum of ``fn`` along
            the branch that reaches zero); ``False`` for test functions that only cross
            (it saves the derivative along the branch).
        jac_fn: optionally the same function from the Jacobian of the field at the point,
            ``jac_fn(x, p, J)`` with ``J = df/dx`` (``n x n``): the engine has ``J`` at
            every point it stores and every refinement step, and calls ``jac_fn`` there
            instead of ``fn`` (a test function of ``J``, such as one of the monodromy of a
            cycle, is then not differentiated twice). ``fn`` is used everywhere else and
            must agree with it.
        codim2: levels of the same model whose zeros along a curve of this level's zero
            (:func:`jaxpursuit.curves.event_curve`) are its codimension-two points, reported
            as that curve's events under their ``expr`` (the strong resonances along a
            curve of Neimark-Sacker points of cycles).
        name: what a curve of this level's zero is a curve of, in its results and
            figures (``"period_doubling"``); ``None``: ``"level EXPR"``.
    """

    expr: str
    fn: Callable
    touch: bool = True
    jac_fn: Callable | None = None
    codim2: tuple = ()
    name: str | None = None


def _compile_side(text: str, names: set, where: str):
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as e:
        raise ModelError(f"cannot parse level expression {where!r}: {e.msg}; write it as "
                         "EXPR=VALUE with Python arithmetic, e.g. r*cos(phi)=0.25") from None
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and node.id not in names and node.id not in _FUNCS:
            raise ModelError(
                f"unknown name {node.id!r} in level expression {where!r}; use state or "
                f"parameter names ({', '.join(sorted(names))}) and functions "
                f"({', '.join(sorted(_FUNCS))})"
            )
        if isinstance(node, (ast.Attribute, ast.Subscript, ast.Lambda)):
            raise ModelError(f"level expression {where!r} may only use names, numbers, "
                             "arithmetic and functions")
    return compile(tree, "<level>", "eval")


def parse_level(model: Model, spec) -> Level:
    """A :class:`Level` from ``"EXPR=VALUE"`` text, a callable ``g(x, p)`` or a Level.

    ``EXPR`` and ``VALUE`` are expressions in the model's state and parameter names, e.g.
    ``"k=1"``, ``"r=0.5"``, ``"r*cos(phi)=0.25"``, ``"V=a*omega"``.

    Arguments:
        model: the :class:`Model` whose names the expression may use.
        spec: ``"EXPR=VALUE"`` text (spaces ignored), a callable ``g(x, p) -> scalar``
            (its ``__name__`` becomes the expression shown), or a :class:`Level`
            (returned as it is).

    Returns:
        a :class:`Level` whose ``fn(x, p)`` is ``EXPR - VALUE``. Raises
        :class:`~jaxpursuit.models.ModelError` for unknown names or malformed text.
    """
    if isinstance(spec, Level):
        return spec
    if callable(spec):
        return Level(getattr(spec, "__name__", "level"), spec)
    return _parse_text(model, str(spec).replace(" ", ""))


@functools.lru_cache(maxsize=256)
def _parse_text(model: Model, text: str) -> Level:
    # cached so that the same expression gives the same (hashable) Level: no recompiles
    if text.count("=") != 1:
        raise ModelError(f"level expression {text!r} must have the form EXPR=VALUE, e.g. k=1")
    lhs, rhs = text.split("=")
    names = set(model.states) | set(model.params)
    code_l = _compile_side(lhs, names, text)
    code_r = _compile_side(rhs, names, text)
    states = model.states

    def fn(x, p):
        env = dict(_FUNCS)
        env.update(p)
        env.update({s: x[i] for i, s in enumerate(states)})
        return jnp.asarray(eval(code_l, {"__builtins__": {}}, env), jnp.float64) - jnp.asarray(
            eval(code_r, {"__builtins__": {}}, env), jnp.float64
        )

    return Level(text, fn)


def engagement_condition(model: Model, engage: str | None):
    """``(kind, level expression)`` of the event that means engagement.

    ``None`` takes the model's first level (``k=1`` for the paper's models), else the
    singular boundary; ``"boundary"`` or ``"level:EXPR=VALUE"`` choose explicitly.

    Arguments:
        model: a :class:`~jaxpursuit.models.Model`.
        engage: ``None``, ``"boundary"`` or ``"level:EXPR=VALUE"`` (e.g. ``"level:k=1"``).

    Returns:
        ``("level", "EXPR=VALUE")`` or ``("boundary", None)``; a :class:`ModelError` for
        any other text.
    """
    if engage is None:
        return ("level", model.levels[0]) if model.levels else ("boundary", None)
    if engage == "boundary":
        return ("boundary", None)
    if engage.startswith("level:"):
        return ("level", engage[len("level:"):])
    raise ModelError(f"engage must be 'boundary' or 'level:EXPR=VALUE', got {engage!r} "
                     "(e.g. --engage level:k=1, or leave it out for the model's first level)")
