"""Shared fixtures: branches computed once per session (each distinct problem compiles once)."""

import atexit
import math
import os
import shutil
import sys
import tempfile

# Hermetic tests: a compilation cache of this test session only (never the user's
# ~/.cache), shared with the subprocesses the tests start, so a program they compile again
# (a sweep worker, a script) is loaded rather than recompiled. Set before jaxpursuit is
# imported, which reads it.
if "JAXPURSUIT_CACHE" not in os.environ:
    _CACHE = tempfile.mkdtemp(prefix="jaxpursuit-test-xla-")
    os.environ["JAXPURSUIT_CACHE"] = _CACHE
    atexit.register(shutil.rmtree, _CACHE, ignore_errors=True)  # by the process that made it

# a test's wait is its compile: every program compiled at LLVM's level 0, as a single
# branch always is (about half the compile of a batch; the same answers), unless the run
# asks otherwise
os.environ.setdefault("JAXPURSUIT_QUICK_COMPILE", "1")
# glibc's per-thread malloc arenas keep freed memory of XLA's compiler threads: two arenas
# per process (the workers of pytest-xdist and the subprocesses the tests start inherit
# it) keep the suite's peak memory that of what is alive, not of what was ever allocated.
os.environ.setdefault("MALLOC_ARENA_MAX", "2")
# the package computes in float64 and leaves JAX's 64-bit mode to its user: on here, and in
# the subprocesses the tests start (scripts and workers switch it on themselves as well)
os.environ["JAX_ENABLE_X64"] = "1"

import gc  # noqa: E402

import jax  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import jaxpursuit as jp  # noqa: E402

jax.config.update("jax_enable_x64", True)

SQ5 = math.sqrt(5.0)
# docs/reference-values.md, 3-D model with Table 1
C1 = 249088 / 7559175
C2 = 64776383 / 3023670000
ETA_E = 9253769 / 14233600


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_programs():
    """Free the programs a test module compiled when it ends (they are kept on disk in the
    session's cache, so a later module that needs one again loads it instead of compiling
    it): the suite's memory stays that of one module, not of all of them."""
    yield
    jax.clear_caches()
    # and the package's own memo tables (problems, jitted wrappers, curve systems), which
    # hold traced functions alive past the module that made them
    for name, mod in list(sys.modules.items()):
        if name.startswith("jaxpursuit"):
            for obj in list(vars(mod).values()):
                if callable(getattr(obj, "cache_clear", None)):
                    obj.cache_clear()
    gc.collect()


def valid(b):
    """Host copies of the valid part of a single branch."""
    c = int(b.count)
    return (np.asarray(b.param)[:c], np.asarray(b.x)[:c], np.asarray(b.eigvals)[:c],
            np.asarray(b.n_unstable)[:c], np.asarray(b.type)[:c])


@pytest.fixture(scope="session")
def branch2d():
    """The A branch of the 2-D model, k from 0.05 to 0.99 (no singular crossing)."""
    return jp.continuation("paper2d", 0.05, 0.99, param="k")


@pytest.fixture(scope="session")
def circle2d():
    """The whole equilibrium circle of the 2-D model through r = 0 (paper Fig. 6)."""
    return jp.continuation("paper2d", -1.0, 1.0, param="k", through_singular=True)


TABLE2_ETA = (0.487, 0.5, 0.518, 0.524, 0.554, 0.649)


@pytest.fixture(scope="session")
def branch3d():
    """The paper's 3-D branch from eta = 0.3 to engagement, with the Table 2 throttles
    as level events on the parameter."""
    levels = ("k=1",) + tuple(f"eta={e}" for e in TABLE2_ETA)
    return jp.continuation("paper3d", 0.3, 1.0, param="eta", levels=levels)
