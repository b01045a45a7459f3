"""The package's compiler options: given to the programs it compiles, switchable off."""

import jax.numpy as jnp
import numpy as np
import pytest

from jaxpursuit import _compile


def test_options_and_opt_out(monkeypatch):
    # (independent of the environment the tests run in)
    monkeypatch.setenv("JAXPURSUIT_XLA_DEFAULTS", "0")
    monkeypatch.setenv("JAXPURSUIT_QUICK_COMPILE", "0")
    assert _compile._options() == {"xla_cpu_use_fusion_emitters": False}
    # a quick compile: every program with the single branch's LLVM level 0
    monkeypatch.setenv("JAXPURSUIT_QUICK_COMPILE", "1")
    assert _compile._options() == {"xla_cpu_use_fusion_emitters": False,
                                   "xla_backend_optimization_level": 0}
    monkeypatch.setenv("JAXPURSUIT_XLA_DEFAULTS", "1")
    assert _compile._options() == {}


def test_jit_wrappers_compile_with_the_options(monkeypatch):
    f = _compile.jit(lambda x: jnp.sin(x) * 2.0)
    g = _compile.filter_jit(lambda x, n: jnp.cos(x) ** n)
    assert float(f(jnp.float64(0.5))) == 2.0 * np.sin(0.5)
    assert float(g(jnp.float64(0.5), 2)) == np.cos(0.5) ** 2
    # the options reach XLA: with a name XLA does not know, both wrappers are refused
    monkeypatch.setattr(_compile, "COMPILER_OPTIONS", {"xla_no_such_option": True})
    for wrap in (_compile.jit, _compile.filter_jit):
        with pytest.raises(Exception, match="xla_no_such_option"):
            wrap(lambda x: x + 1.0)(jnp.float64(1.0))


def test_small_programs_get_their_own_options(monkeypatch):
    """``small=True`` (a single branch) adds SMALL_OPTIONS; other programs do not."""
    monkeypatch.setattr(_compile, "SMALL_OPTIONS", {"xla_no_such_small_option": True})
    assert float(_compile.filter_jit(lambda x: x * 3.0)(jnp.float64(1.0))) == 3.0
    if _compile.COMPILER_OPTIONS:  # with XLA's defaults both are off
        with pytest.raises(Exception, match="xla_no_such_small_option"):
            _compile.filter_jit(lambda x: x + 1.0, small=True)(jnp.float64(1.0))


def test_package_calls_inside_a_users_jit():
    """Inside another transformation the package's programs are inlined (JAX refuses
    compiler options on a nested jit): jit and vmap around a continuation work."""
    import jax

    import jaxpursuit as jp

    def last(k0):
        b = jp.continuation("paper2d", k0, 0.99, param="k")
        return b.x[b.count - 1]

    # no traced argument reaches the package here: the enclosing trace itself is detected
    got = np.asarray(jax.jit(lambda: last(0.05))())
    np.testing.assert_allclose(got, [np.sqrt(1 - 0.99**2), np.arcsin(0.99)], rtol=1e-12)
