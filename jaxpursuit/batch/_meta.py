"""What a checkpoint store's ``meta`` holds and how two of them are compared: chunk
digests, settings as text, the versions a result depends on, and the named differences
that refuse a resume."""

from __future__ import annotations

import hashlib
import json
import re

import numpy as np

FORMAT = 2  # the layout of a store: meta, checksummed chunks with their lanes, lock


def _digest(data: dict) -> str:
    """SHA-256 of a chunk's arrays: names, dtypes, shapes and bytes, in name order."""
    h = hashlib.sha256()
    for k in sorted(data, key=str):
        a = np.ascontiguousarray(data[k])
        h.update(f"{k}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def describe(obj) -> str:
    """A setting (a solver, stop conditions, parameter schedules) as text for a store's
    ``meta``: ``repr(obj)`` without memory addresses (the same in every process) and, when
    it holds arrays, a hash of their values (a module's ``repr`` shows only their shapes).
    """
    import jax

    text = re.sub(r" at 0x[0-9a-fA-F]+", "", repr(obj))
    leaves = [np.asarray(v) for v in jax.tree_util.tree_leaves(obj)
              if isinstance(v, (np.ndarray, np.generic, jax.Array, float, int))]
    if not leaves:
        return text
    return f"{text} values {_digest(dict(enumerate(leaves)))[:16]}"


def _versions() -> dict:
    import jax
    import jaxlib

    from .._version import __version__

    # the platform and device kind too: the same program may round differently on another
    # kind of device, and a resume must give the bits of the run it continues
    dev = jax.local_devices()[0]
    return {"format": FORMAT, "jaxpursuit": __version__,
            "jax": jax.__version__, "jaxlib": jaxlib.__version__,
            "platform": dev.platform, "device_kind": dev.device_kind}


def _flat(d, prefix=""):
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and v:
            out.update(_flat(v, key + "."))
        else:
            out[key] = v
    return out


def _short(v) -> str:
    s = "(absent)" if v is _ABSENT else json.dumps(v, sort_keys=True)
    return s if len(s) <= 72 else s[:40] + "..." + s[-29:]  # the end: where hashes are


_ABSENT = object()


def differences(old: dict, new: dict) -> list[str]:
    """``"key: old -> new"`` for every entry (nested keys dotted) where two metas differ."""
    a, b = _flat(old), _flat(new)

    def same(k):  # equal values, or the same JSON text (NaN is NaN)
        return k in a and k in b and (a[k] == b[k] or json.dumps(a[k], sort_keys=True)
                                      == json.dumps(b[k], sort_keys=True))

    return [f"{k}: {_short(a.get(k, _ABSENT))} -> {_short(b.get(k, _ABSENT))}"
            for k in sorted(set(a) | set(b)) if not same(k)]
