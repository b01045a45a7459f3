"""Results as tables: every result's ``to_csv`` and ``to_xarray`` are built here.

A result says what its columns are (``rows()`` or named arrays over one dimension); these
functions write them, so that every CSV of the package has the same form (a header, one
line per point, floats at full precision) and every dataset the same layout (one
dimension per axis of the result, the status as a name and a message in ``attrs``).
"""

from __future__ import annotations

import csv

import numpy as np

__all__ = ["write_csv", "dataset"]


def write_csv(path, rows: list[dict], columns=None) -> None:
    """One row per dict, floats at full precision (``repr``). The columns are ``columns``
    (a row's missing entries left blank), else the first dict's keys; no rows and no
    columns write an empty file."""
    with open(path, "w", newline="") as fh:
        if not rows and columns is None:
            return
        w = csv.DictWriter(fh, fieldnames=list(columns if columns is not None else rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: (repr(float(v)) if isinstance(v, float) else v) for k, v in r.items()})


def dataset(variables: dict, coords: dict | None = None, attrs: dict | None = None):
    """An ``xarray.Dataset`` of ``name -> (dims, values)`` (``values`` as NumPy arrays)."""
    import xarray as xr

    data = {k: (dims, np.asarray(v)) for k, (dims, v) in variables.items()}
    cds = {k: (v if isinstance(v, tuple) else np.asarray(v)) for k, v in (coords or {}).items()}
    return xr.Dataset(data, coords=cds, attrs=dict(attrs or {}))
