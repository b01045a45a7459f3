"""The persistent compilation cache: compiled programs kept on disk between processes.

A first call of each kind of program (a continuation of one model, a sweep chunk of one
shape) compiles it; later processes load it from disk instead. On by default for the
Python API and the command line, in ``~/.cache/jaxpursuit/xla``.

- ``JAXPURSUIT_CACHE=off`` (or ``0``, ``none``) before ``import jaxpursuit`` turns it off;
  ``JAXPURSUIT_CACHE=DIR`` moves it.
- :func:`compilation_cache` changes it from Python at any time (``None`` turns it off).
- A cache directory set by the user through JAX's own ``jax_compilation_cache_dir`` is
  left as it is.
"""

from __future__ import annotations

import os

import jax

__all__ = ["compilation_cache", "default_cache_dir"]

_OFF = ("off", "0", "none", "false", "")


def default_cache_dir() -> str | None:
    """The directory named by ``JAXPURSUIT_CACHE``, its default, or ``None`` when off."""
    where = os.environ.get("JAXPURSUIT_CACHE",
                           os.path.join(os.path.expanduser("~"), ".cache", "jaxpursuit", "xla"))
    return None if where.strip().lower() in _OFF else where


def compilation_cache(path: str | None = "default", min_compile_secs: float = 1.0):
    """Keep compiled programs on disk in ``path`` (``"default"``: see
    :func:`default_cache_dir`; ``None``: no persistent cache).

    Arguments:
        path: the cache directory, ``"default"``, or ``None`` to turn the cache off.
        min_compile_secs: programs that compile faster than this are not stored.

    Returns:
        the directory now in use, or ``None``.
    """
    if path == "default":
        path = default_cache_dir()
    try:
        if path is None:
            jax.config.update("jax_compilation_cache_dir", None)
            return None
        jax.config.update("jax_compilation_cache_dir", str(path))
        jax.config.update("jax_persistent_cache_min_compile_time_secs", float(min_compile_secs))
    except (AttributeError, ValueError):  # a JAX without the persistent cache
        return None
    return path


def _enable_default() -> None:
    """At import: the default cache, unless the user configured JAX's own already."""
    try:
        if jax.config.jax_compilation_cache_dir:
            return
    except AttributeError:
        return
    compilation_cache("default")
