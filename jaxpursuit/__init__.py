"""jaxpursuit: JAX-accelerated batch bifurcation and sweep engine for pursuit-evasion dynamics.

Public API:

- models: :class:`Model`, :class:`Param`, :func:`get_model`, :func:`register`, the built-ins
  ``paper2d``, ``paper3d``, ``paper2d_rt``, ``paper3d_rt`` and :data:`MODELS`;
- continuation: :func:`continuation` (and :func:`continuation_batch`, a batch of lanes
  traced once), :class:`ContinuationProblem`, :class:`Settings`,
  :class:`Branch`, :func:`find_equilibrium`;
- sweeps: :func:`sweep` (grids over parameters, the reachable engagement set);
- ensembles and time simulation: the :mod:`jaxpursuit.simulate` module;
- stability: :func:`classify`, :data:`TYPES`; small linear algebra in :mod:`jaxpursuit.linalg`;
- :func:`compilation_cache`: where compiled programs are kept on disk (on by default).

The package computes in float64. It does not switch JAX's 64-bit mode on when imported:
switch JAX's 64-bit mode on first (``jax.config.update("jax_enable_x64", True)``, or
``JAX_ENABLE_X64=1``); a computation started without it raises :class:`Float64Required`
saying so. The command line switches it on itself.
"""

import typing as _typing

from ._cache import _enable_default, compilation_cache

_enable_default()  # compiled programs persist on disk (JAXPURSUIT_CACHE=off to opt out)

from ._compile import Float64Required  # noqa: E402
from ._status import StatusError  # noqa: E402
from ._version import __version__  # noqa: E402
from .branch import (  # noqa: E402
    EVENT_KINDS,
    STATUS,
    Branch,
    BranchStatus,
    ContinuationProblem,
    Events,
    Level,
    Settings,
    continuation,
    continuation_batch,
    find_equilibrium,
    status_message,
)
from .models import (  # noqa: E402
    MODELS,
    TABLE1,
    Model,
    ModelError,
    Param,
    constants,
    get_model,
    paper2d,
    paper2d_rt,
    paper3d,
    paper3d_rt,
    register,
)
from .stability import TYPES, classify  # noqa: E402
from .sweeps import sweep  # noqa: E402

if _typing.TYPE_CHECKING:  # pragma: no cover - for static tools
    from . import simulate


def __getattr__(name):
    """``jaxpursuit.simulate`` (ensembles and time simulation) is imported on first use:
    it loads diffrax, which a continuation or a sweep does not need."""
    if name == "simulate":
        import importlib

        return importlib.import_module(".simulate", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = [
    "continuation",
    "continuation_batch",
    "ContinuationProblem",
    "Settings",
    "Branch",
    "Events",
    "Level",
    "BranchStatus",
    "STATUS",
    "StatusError",
    "Float64Required",
    "EVENT_KINDS",
    "status_message",
    "find_equilibrium",
    "Model",
    "ModelError",
    "Param",
    "MODELS",
    "TABLE1",
    "constants",
    "get_model",
    "register",
    "paper2d",
    "paper3d",
    "paper2d_rt",
    "paper3d_rt",
    "TYPES",
    "classify",
    "sweep",
    "simulate",
    "compilation_cache",
    "__version__",
]
