"""The unrolled small solves and closed-form eigenvalues against LAPACK."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxpursuit import classify
from jaxpursuit.linalg import compound2, discriminant, eigvals, hopf_test, solve_det


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_solve_det(n):
    rng = np.random.default_rng(n)
    A = rng.normal(size=(n, n))
    A[0, 0] = 1e-14  # forces pivoting
    b = rng.normal(size=n)
    x, d = jax.jit(solve_det)(jnp.asarray(A), jnp.asarray(b))
    assert np.allclose(np.asarray(x), np.linalg.solve(A, b), rtol=1e-12, atol=1e-12)
    assert float(d) == pytest.approx(np.linalg.det(A), rel=1e-12)


@pytest.mark.parametrize("n", [2, 3, 4])
def test_solve_det_zero_column(n):
    """A zero column (an exactly singular matrix, as at a branch point on a branch along a
    parameter axis): the determinant is 0, not NaN; the solution is not finite."""
    rng = np.random.default_rng(20 + n)
    A = rng.normal(size=(n, n))
    A[:, 0] = 0.0
    x, d = jax.jit(solve_det)(jnp.asarray(A), jnp.asarray(rng.normal(size=n)))
    assert float(d) == 0.0
    assert not np.all(np.isfinite(np.asarray(x)))


def test_newton_accepts_an_exact_singular_root():
    """Newton started on a root where the Jacobian is singular returns it, converged."""
    from jaxpursuit.branch._newton import newton

    def G(v):  # the bordered system of x' = lam x - x^2 at its branch point (0, 0)
        return jnp.stack([v[1] * v[0] - v[0] ** 2, v[1]])

    v, conv, it = jax.jit(lambda v0: newton(G, v0, 1e-10, 8))(jnp.zeros(2))
    assert bool(conv) and np.all(np.asarray(v) == 0.0) and int(it) == 1
    # away from the root a singular Jacobian still fails (no step exists)
    _, conv, _ = jax.jit(lambda v0: newton(lambda w: jnp.stack([w[0] ** 2 + 1.0, 0.0 * w[1]]),
                                           v0, 1e-10, 8))(jnp.zeros(2))
    assert not bool(conv)


@pytest.mark.parametrize("n", [2, 3])
def test_eigvals_closed_form(n):
    rng = np.random.default_rng(10 + n)
    f = jax.jit(jax.vmap(eigvals))
    A = rng.normal(size=(200, n, n))
    got = np.asarray(f(jnp.asarray(A)))
    for a, g in zip(A, got):
        ref = np.linalg.eigvals(a)
        ref = ref[np.lexsort((-ref.imag, -ref.real))]
        assert np.max(np.abs(g - ref)) < 1e-10 * (1 + np.max(np.abs(ref)))
    # symmetric (three real roots) and a triangular matrix with a repeated root
    S = rng.normal(size=(3, 3))
    S = S + S.T
    g = np.sort(np.asarray(eigvals(jnp.asarray(S))).real)
    assert np.allclose(g, np.sort(np.linalg.eigvalsh(S)), atol=1e-12)
    T = np.array([[2.0, 1.0, 0.3], [0.0, -1.0, 0.5], [0.0, 0.0, -1.0]])
    g = np.sort(np.asarray(eigvals(jnp.asarray(T))).real)
    assert np.allclose(g, [-1, -1, 2], atol=1e-7)


def test_test_functions_and_classifier():
    J = jnp.array([[0.0, 1.0], [-1.0, -0.5]])  # stable focus
    assert float(hopf_test(J)) == pytest.approx(-0.5)
    assert float(discriminant(J)) == pytest.approx(0.25 - 4)
    nu, ty = classify(eigvals(J))
    assert int(nu) == 0 and int(ty) == 1
    J3 = jnp.array([[1.0, 0, 0], [0, -2.0, 0], [0, 0, -3.0]])
    nu, ty = classify(eigvals(J3))
    assert int(nu) == 1 and int(ty) == 4  # saddle
    lam = eigvals(J3)
    # product of pairwise sums, (1-2)(1-3)(-2-3) = -10
    assert float(hopf_test(J3)) == pytest.approx(-10.0)
    assert float(discriminant(J3)) == pytest.approx((3 * 4 * 1) ** 2)
    assert np.isclose(float(hopf_test(J3, lam)), -10.0)
    nu, ty = classify(jnp.array([jnp.nan + 0j, 1.0 + 0j]))
    assert int(nu) == -1 and int(ty) == 8


def test_compound2_eigenvalues_are_the_pair_products():
    """The second compound matrix of a random 4 x 4 and 5 x 5 matrix: its eigenvalues are
    the products mu_i mu_j (i < j) of the matrix's, and its determinant is det(M)^(n-1)
    (Sylvester-Franke)."""
    rng = np.random.default_rng(3)
    for n in (4, 5):
        M = rng.normal(size=(n, n))
        C = np.asarray(compound2(jnp.asarray(M)))
        mu = np.linalg.eigvals(M)
        i, j = np.triu_indices(n, 1)
        np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(C)),
                                   np.sort_complex(mu[i] * mu[j]), atol=1e-12)
        assert np.linalg.det(C) == pytest.approx(np.linalg.det(M) ** (n - 1), rel=1e-12)
