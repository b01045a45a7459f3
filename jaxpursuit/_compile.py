"""How the package's programs are compiled: :func:`jit` and :func:`filter_jit` are
``jax.jit`` and ``equinox.filter_jit`` with the package's XLA compiler options.

The one option is for the CPU. XLA's newer CPU fusion emitters (the default of the JAX
the package is tested with) build an MLIR context and a pattern set for each fused kernel,
and a continuation program has several hundred kernels. With the classic elemental
emitter a branch program compiles in 0.73-0.80 of the time (a sweep chunk in the same
time), with the same answers and run times (``benchmarks/RESULTS.md``, "Compiler
options"). The option is given to each program the package compiles at top level: it
enters the persistent cache's key, leaves ``XLA_FLAGS`` and the user's own programs alone,
and other backends ignore it. Called inside a transformation (a user's ``jax.jit``, or one
of the package's programs inside another), a program is inlined into the enclosing one
and compiled with its options.

A single branch (and so a single curve, which is a branch of an augmented problem) is
compiled with LLVM's optimisation level 0 as well (``small=True``): its run takes
milliseconds and its compile seconds, and level 0 shortens the compile of the paper's
branch by about a third (the aircraft's by a fifth) with run times within a few percent
(``benchmarks/RESULTS.md``, "The first call"). Batches and sweeps, whose run is what
counts, keep the default level.

``JAXPURSUIT_XLA_DEFAULTS=1`` (before ``import jaxpursuit``) compiles with XLA's own
defaults instead. ``JAXPURSUIT_QUICK_COMPILE=1`` compiles every program, batches and
sweeps too, with :data:`SMALL_OPTIONS`: for work whose compile is most of the wait, such as
a test suite (the package's own sets it), where it halves the compile of a batch and can
make a long batch run slower. The answers agree to rounding (1e-14 on a batch of the
paper's branches; LLVM contracts and vectorises differently at the two levels).

Every program checks, when called, that JAX's 64-bit mode is on (:func:`require_x64`): the
package computes in float64 and does not switch the mode itself on import (a global
setting of the user's JAX); the command line switches it on.
"""

from __future__ import annotations

import functools
import os

import equinox as eqx
import jax

__all__ = ["COMPILER_OPTIONS", "jit", "filter_jit", "Float64Required", "require_x64"]


class Float64Required(RuntimeError):
    """JAX's 64-bit mode is off, and the package computes in float64."""


def require_x64() -> None:
    """Raise :class:`Float64Required`, saying how to switch it on, unless JAX computes in
    float64 (``jax_enable_x64``)."""
    if not jax.config.read("jax_enable_x64"):
        raise Float64Required(
            "jaxpursuit computes in float64, and JAX's 64-bit mode is off: call "
            "jax.config.update('jax_enable_x64', True) at the start of the script (before "
            "any array is made), or set JAX_ENABLE_X64=1 in the environment")


def _on(name: str) -> bool:
    return os.environ.get(name, "").strip().lower() in ("1", "true", "yes", "on")


#: The options added for a program that runs for milliseconds (one branch or curve):
#: LLVM's optimisation level 0. Its compile is what a user waits for.
SMALL_OPTIONS: dict = {"xla_backend_optimization_level": 0}


def _options() -> dict:
    """The options from the environment: none with ``JAXPURSUIT_XLA_DEFAULTS``; the
    classic CPU emitter, and with ``JAXPURSUIT_QUICK_COMPILE`` :data:`SMALL_OPTIONS`
    for every program."""
    if _on("JAXPURSUIT_XLA_DEFAULTS"):
        return {}
    try:
        version = tuple(int(v) for v in jax.__version__.split(".")[:3])
    except ValueError:
        return {}
    # the option exists from jaxlib 0.5.3 on (checked in its wheel); older XLA has only
    # the classic emitter, where passing it would be an error
    if version < (0, 5, 3):
        return {}
    quick = SMALL_OPTIONS if _on("JAXPURSUIT_QUICK_COMPILE") else {}
    return {"xla_cpu_use_fusion_emitters": False, **quick}


#: The XLA compiler options of every program the package compiles.
COMPILER_OPTIONS: dict = _options()


try:  # whether a call happens outside every transformation, or under vmap alone (JAX has
    # no public name for either)
    from jax._src.core import EvalTrace as _EvalTrace
    from jax._src.core import trace_ctx as _trace_ctx
    from jax._src.core import trace_state_clean as _trace_state_clean
    from jax._src.interpreters.batching import BatchTrace as _BatchTrace
except ImportError:  # pragma: no cover - another JAX: traced arguments tell instead
    _trace_state_clean = _trace_ctx = None


def _where_called(args, kwargs) -> str:
    """``"top"`` outside every transformation, ``"batched"`` under ``jax.vmap`` alone (the
    batched program is still compiled on its own, so it takes the options), ``"nested"``
    inside another program (a ``jax.jit``), where options are not allowed."""
    if _trace_state_clean is not None:
        if _trace_state_clean():
            return "top"
        t = _trace_ctx.trace
        while isinstance(t, _BatchTrace):
            t = t.parent_trace
        return "batched" if isinstance(t, _EvalTrace) else "nested"
    traced = any(isinstance(x, jax.core.Tracer) for x in jax.tree.leaves((args, kwargs)))
    return "nested" if traced else "top"


def _dispatch(make, fun, kwargs, small=False):
    """``make(fun, **kwargs)`` compiled with the options where it is called at top level;
    under ``jax.vmap`` alone with the options but without :data:`SMALL_OPTIONS` (a batch:
    ``jax.vmap(continuation)`` is then the very program ``continuation_batch`` compiles);
    inside another program (the package's own, or a user's ``jax.jit`` around a package
    call) it is inlined into the enclosing program, which JAX allows only without compiler
    options."""
    options = dict(COMPILER_OPTIONS)
    if small and options:  # (JAXPURSUIT_XLA_DEFAULTS=1 turns both off)
        options.update(SMALL_OPTIONS)
    plain = make(fun, **kwargs)
    top = make(fun, compiler_options=options, **kwargs) if options else plain
    batched = (make(fun, compiler_options=dict(COMPILER_OPTIONS), **kwargs)
               if small and COMPILER_OPTIONS else top)
    variants = {"top": top, "batched": batched, "nested": plain}

    @functools.wraps(fun)
    def call(*args, **kw):
        require_x64()
        return variants[_where_called(args, kw)](*args, **kw)

    call.lower = top.lower  # ahead-of-time lowering, with the options, as jax.jit's
    return call


def jit(fun=None, **kwargs):
    """``jax.jit`` with :data:`COMPILER_OPTIONS` (usable as a decorator, with or without
    keyword arguments)."""
    if fun is None:
        return functools.partial(jit, **kwargs)
    return _dispatch(jax.jit, fun, kwargs)


def filter_jit(fun=None, *, small=False, **kwargs):
    """``equinox.filter_jit`` with :data:`COMPILER_OPTIONS` (and :data:`SMALL_OPTIONS`
    with ``small=True``)."""
    if fun is None:
        return functools.partial(filter_jit, small=small, **kwargs)
    return _dispatch(eqx.filter_jit, fun, kwargs, small)
