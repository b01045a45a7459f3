"""Statuses of results, one vocabulary for the whole package.

Each result family declares its statuses once, as an :class:`equinox.Enumeration` whose
entries are the status names and whose values are what each means. Results keep the
integer code of the entry in their buffers (so a batch of results is a batch of arrays, as
anything else under ``jax.vmap``); the helpers here turn codes into names and messages,
and implement ``throw=True``: raise :class:`StatusError` where a result ended in one of its
family's failures, instead of returning it.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["StatusError", "names", "code", "message", "codes", "check"]


class StatusError(RuntimeError):
    """A result ended in a failure status and the call was made with ``throw=True``."""


def names(enum) -> tuple[str, ...]:
    """The status names of an enumeration, in code order (``names(E)[code]``)."""
    # the enumeration's own table: entries in declaration order, code = position
    return tuple(enum._name_to_item)


def code(enum, name: str) -> int:
    """The integer code of the status ``name`` (``ValueError`` naming the known ones)."""
    try:
        return int(enum._name_to_item[name]._value)
    except KeyError:
        raise ValueError(f"unknown status {name!r}; known: {', '.join(names(enum))}") from None


def codes(enum, *status_names: str) -> tuple[int, ...]:
    """The codes of several statuses."""
    return tuple(code(enum, n) for n in status_names)


def message(enum, c) -> str:
    """``"name: what it means"`` for the status code ``c`` of ``enum``."""
    n = names(enum)[int(c)]
    return f"{n}: {enum[getattr(enum, n)]}"


def check(enum, status, failures, what: str, throw: bool, token=None):
    """With ``throw``, raise where any code in ``status`` is one of ``failures``.

    Arguments:
        enum: the status enumeration of the result.
        status: an integer code, or an array of codes (a batch).
        failures: the codes that count as failures.
        what: the result's name, for the message (``"the branch"``).
        throw: ``False`` returns ``token`` unchanged.
        token: the result the status belongs to (default: ``status`` itself).

    Returns:
        ``token``; traced, the same pytree threaded through
        :func:`equinox.branched_error_if`, so that the check runs wherever any of its
        arrays is used (use the returned value).

    Raises:
        StatusError: concrete codes with a failure: the message names the first failing
            lane, its status and what it means, and how many lanes failed.
    """
    token = status if token is None else token
    if not throw:
        return token
    failures = np.asarray(failures, np.int32)
    if isinstance(status, jax.core.Tracer):
        bad = jnp.isin(status, failures)
        flat = jnp.ravel(status)
        first = flat[jnp.argmax(jnp.ravel(bad))]
        msgs = [f"{what} ended with {message(enum, c)} (pass throw=False to get the "
                "status instead)" for c in range(len(enum))]
        return eqx.branched_error_if(token, jnp.any(bad), first, msgs)
    arr = np.asarray(status)
    bad = np.isin(arr, failures)
    if bad.any():
        idx = np.argwhere(bad)[0]
        at = ", ".join(str(int(i)) for i in idx)
        lane = "" if arr.ndim == 0 else f" (lane {at}; {int(bad.sum())} of {bad.size} lanes " \
            "failed)"
        raise StatusError(f"{what}{lane} ended with {message(enum, arr[tuple(idx)])}; pass "
                          "throw=False to get the status instead")
    return token
