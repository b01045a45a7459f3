"""Small dense linear algebra, unrolled for the tiny systems of pursuit models.

Under ``jax.vmap`` over many lanes, LAPACK calls on 3x3 or 4x4 matrices are dominated by
per-call overhead. Here each matrix entry is a scalar of the (batched) computation, so a
solve or an eigenvalue computation becomes a short sequence of elementwise vector
operations over the whole batch. For ``n`` above :data:`UNROLL_MAX` the LAPACK routines of
``jnp.linalg`` are used (``eig`` is CPU-only in JAX). ``benchmarks/bench_linalg.py``
measures both.

Everything is float64; eigenvalues are complex128, sorted by decreasing real part, then
decreasing imaginary part.
"""

from __future__ import annotations

import jax.numpy as jnp

__all__ = [
    "solve_det",
    "solve",
    "det",
    "cofactor_kernel",
    "eigvals",
    "char_poly",
    "hopf_test",
    "compound2",
    "discriminant",
    "pair_test",
    "complex_pairs",
    "UNROLL_MAX",
]

UNROLL_MAX = 6


def _solve_det_unrolled(A, b):
    n = A.shape[0]
    rows = [[A[i, j] for j in range(n)] + [b[i]] for i in range(n)]
    sign = jnp.ones((), A.dtype)
    for k in range(n):
        # partial pivoting by pairwise selects: after this, |rows[k][k]| is the column max
        for i in range(k + 1, n):
            take = jnp.abs(rows[i][k]) > jnp.abs(rows[k][k])
            rk, ri = rows[k], rows[i]
            rows[k] = [jnp.where(take, y, x) for x, y in zip(rk, ri)]
            rows[i] = [jnp.where(take, x, y) for x, y in zip(rk, ri)]
            sign = jnp.where(take, -sign, sign)
        piv = rows[k][k]
        zero = piv == 0  # the column is zero from row k down: nothing to eliminate, det 0
        for i in range(k + 1, n):
            fac = jnp.where(zero, 0.0, rows[i][k] / jnp.where(zero, 1.0, piv))
            rows[i] = [rows[i][j] - fac * rows[k][j] if j > k else rows[i][j] for j in range(n + 1)]
    d = sign
    for k in range(n):
        d = d * rows[k][k]
    x = [None] * n
    for k in reversed(range(n)):
        s = rows[k][n]
        for j in range(k + 1, n):
            s = s - rows[k][j] * x[j]
        x[k] = s / rows[k][k]
    return jnp.stack(x), d


def solve_det(A, b):
    """Solve ``A x = b`` for one right-hand side and return ``(x, det A)``.

    Arguments:
        A: ``(n, n)`` float64 matrix.
        b: ``(n,)`` right-hand side.

    Returns:
        ``(x, det)``; a singular ``A`` gives non-finite ``x`` (callers check).
    """
    n = A.shape[-1]
    if n <= UNROLL_MAX:
        return _solve_det_unrolled(A, b)
    return jnp.linalg.solve(A, b), jnp.linalg.det(A)


def solve(A, b):
    """Solve ``A x = b`` for one right-hand side (:func:`solve_det` without the determinant).

    Arguments:
        A: ``(n, n)`` float64 matrix.
        b: ``(n,)`` right-hand side.

    Returns:
        ``x``, shape ``(n,)``; a singular ``A`` gives non-finite entries (callers check).
    """
    return solve_det(A, b)[0]


def det(A):
    """Determinant of a square matrix: closed forms for ``n <= 3``, unrolled elimination
    with partial pivoting up to :data:`UNROLL_MAX`, ``jnp.linalg.det`` beyond.

    Arguments:
        A: ``(n, n)`` float64 matrix.

    Returns:
        ``det A``, a float64 scalar.
    """
    n = A.shape[-1]
    if n == 1:
        return A[0, 0]
    if n == 2:
        return A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    if n == 3:
        return (
            A[0, 0] * (A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1])
            - A[0, 1] * (A[1, 0] * A[2, 2] - A[1, 2] * A[2, 0])
            + A[0, 2] * (A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0])
        )
    if n <= UNROLL_MAX:
        return _solve_det_unrolled(A, jnp.zeros(n, A.dtype))[1]
    return jnp.linalg.det(A)


def cofactor_kernel(A):
    """The kernel of an ``n x (n+1)`` matrix of rank ``n`` from its signed maximal minors
    (unnormalized; polynomial in the entries, so smooth, and regular at folds).

    Arguments:
        A: ``(n, n + 1)`` matrix.

    Returns:
        ``(n + 1,)`` vector ``v`` with ``A v = 0`` (zero where the rank drops below ``n``).
    """
    n1 = A.shape[1]
    return jnp.stack([(-1.0) ** i * det(jnp.concatenate([A[:, :i], A[:, i + 1:]], axis=1))
                      for i in range(n1)])


def char_poly(J):
    """Coefficients ``(c_{n-1}, ..., c_0)`` of the monic ``det(lambda I - J)``: closed forms
    for n <= 3, the Faddeev-LeVerrier recursion beyond. Polynomial in the entries of ``J``
    either way, so smooth where eigenvalues meet (a test function built on it can be
    differentiated along a curve).

    Arguments:
        J: ``(n, n)`` real matrix (a Jacobian, a monodromy matrix).

    Returns:
        a tuple of ``n`` float64 scalars ``(c_{n-1}, ..., c_0)``, so that
        ``det(lambda I - J) = lambda^n + c_{n-1} lambda^(n-1) + ... + c_0``.
    """
    n = J.shape[-1]
    tr = jnp.trace(J)
    if n == 1:
        return (-tr,)
    if n == 2:
        return (-tr, det(J))
    if n == 3:
        m2 = (
            J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
            + J[0, 0] * J[2, 2] - J[0, 2] * J[2, 0]
            + J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1]
        )
        return (-tr, m2, -det(J))
    coeffs = []
    eye = jnp.eye(n, dtype=J.dtype)
    M = jnp.zeros_like(J)
    c = jnp.ones((), J.dtype)
    for k in range(1, n + 1):
        M = J @ M + c * eye
        c = -jnp.trace(J @ M) / k
        coeffs.append(c)
    return tuple(coeffs)


def _quadratic_roots(b, c, disc=None):
    """Roots of ``l^2 + b l + c`` as complex128, the larger real part first."""
    if disc is None:
        disc = b * b - 4.0 * c
    sq = jnp.sqrt(jnp.abs(disc))
    real = disc >= 0
    # stable real roots: q = -(b + sign(b) sq)/2, roots q and c/q
    sgn = jnp.where(b >= 0, 1.0, -1.0)
    q = -0.5 * (b + sgn * sq)
    q_safe = jnp.where(q == 0, 1.0, q)
    r1 = jnp.where(q == 0, 0.5 * sq, q)
    r2 = jnp.where(q == 0, -0.5 * sq, c / q_safe)
    hi = jnp.maximum(r1, r2)
    lo = jnp.minimum(r1, r2)
    re_c = -0.5 * b
    im_c = 0.5 * sq
    l1 = jnp.where(real, hi + 0j, re_c + 1j * im_c)
    l2 = jnp.where(real, lo + 0j, re_c - 1j * im_c)
    return l1, l2


def _cubic_real_root(c2, c1, c0):
    """One real root of ``l^3 + c2 l^2 + c1 l + c0``: the largest in magnitude, polished."""
    p = c1 - c2 * c2 / 3.0
    q = 2.0 * c2**3 / 27.0 - c2 * c1 / 3.0 + c0
    D = q * q / 4.0 + p**3 / 27.0
    # one real root (D > 0): stable Cardano
    sqD = jnp.sqrt(jnp.maximum(D, 0.0))
    sgn = jnp.where(q >= 0, 1.0, -1.0)
    A = -sgn * jnp.cbrt(jnp.abs(q) / 2.0 + sqD)
    A_safe = jnp.where(A == 0, 1.0, A)
    t_one = jnp.where(A == 0, 0.0, A - p / (3.0 * A_safe))
    # three real roots (D <= 0): trigonometric form
    p_neg = jnp.minimum(p, -1e-300)
    m = 2.0 * jnp.sqrt(-p_neg / 3.0)
    arg = jnp.clip(3.0 * q / (p_neg * m), -1.0, 1.0)
    arg = jnp.where(jnp.isfinite(arg), arg, 0.0)
    th = jnp.arccos(arg) / 3.0
    ts = [m * jnp.cos(th - 2.0 * jnp.pi * j / 3.0) for j in range(3)]
    lams = [t - c2 / 3.0 for t in ts]
    big = lams[0]
    for lam in lams[1:]:
        big = jnp.where(jnp.abs(lam) > jnp.abs(big), lam, big)
    # D = 0 (a double or triple root): Cardano's form, exact there (the trigonometric one
    # divides 0 by 0 at a triple root)
    lam = jnp.where(D >= 0, t_one - c2 / 3.0, big)
    # Newton polish on the polynomial; a step is kept only where it lowers |p| (next to a
    # multiple root p' is rounding noise and a plain step jumps away)
    return _polish(lam, c2, c1, c0)


def _polish(lam, c2, c1, c0, steps=2):
    """Newton steps on ``l^3 + c2 l^2 + c1 l + c0``, each kept only where it lowers |p|."""
    def p(x):
        return ((x + c2) * x + c1) * x + c0

    f = p(lam)
    for _ in range(steps):
        fp = (3.0 * lam + 2.0 * c2) * lam + c1
        new = lam - f / jnp.where(fp != 0, fp, 1.0)
        f_new = p(new)
        keep = (fp != 0) & jnp.isfinite(new) & (jnp.abs(f_new) <= jnp.abs(f))
        lam, f = jnp.where(keep, new, lam), jnp.where(keep, f_new, f)
    return lam


def _decoupled3(J):
    """A decoupled state of a 3x3 matrix: row or column ``i`` zero off the diagonal (exactly,
    as a model's Jacobian has where an equation or a state does not couple). Returns
    ``(found, (J_ii, a, b, c, d))`` with ``[[a, b], [c, d]]`` the block without ``i`` (the
    first such ``i``); ``J_ii`` is then an eigenvalue and the block has the other two."""
    found = jnp.zeros((), bool)
    out = None
    for i in reversed(range(3)):
        j, k = [m for m in range(3) if m != i]
        dec = (((J[i, j] == 0) & (J[i, k] == 0)) | ((J[j, i] == 0) & (J[k, i] == 0)))
        ent = (J[i, i], J[j, j], J[j, k], J[k, j], J[k, k])
        out = ent if out is None else tuple(jnp.where(dec, x, y) for x, y in zip(ent, out))
        found = found | dec
    return found, out


def _sort(lams):
    """Sort a few complex scalars by decreasing (real, imag) with a compare-swap network
    (cheaper under vmap than a general sort)."""
    lams = list(lams)
    m = len(lams)

    def before(a, b):
        return (a.real > b.real) | ((a.real == b.real) & (a.imag >= b.imag))

    for i in range(m):
        for j in range(m - 1 - i):
            a, b = lams[j], lams[j + 1]
            ok = before(a, b)
            lams[j], lams[j + 1] = jnp.where(ok, a, b), jnp.where(ok, b, a)
    return jnp.stack(lams)


def eigvals(J):
    """Eigenvalues of a real square matrix, complex128, sorted by decreasing real part.

    Closed forms for ``n <= 3`` (the quadratic with a cancellation-free discriminant; the
    cubic's largest real root, polished by Newton, then deflation; for ``n = 3`` with a
    decoupled state, a row or column ``i`` zero off the diagonal, ``J_ii`` and the 2x2
    block without ``i``: exact to rounding where ``J_ii`` meets the block's eigenvalues,
    which the characteristic polynomial resolves only to its roots' conditioning), LAPACK
    beyond.

    Arguments:
        J: ``(n, n)`` real float64 matrix (a Jacobian).

    Returns:
        ``(n,)`` complex128 eigenvalues, sorted by decreasing real part, then decreasing
        imaginary part (a complex pair comes as ``(a + bi, a - bi)``).
    """
    n = J.shape[-1]
    if n == 1:
        return J[0, 0][None] + 0j
    if n == 2:
        a, b, c, d = J[0, 0], J[0, 1], J[1, 0], J[1, 1]
        disc = (a - d) ** 2 + 4.0 * b * c
        l1, l2 = _quadratic_roots(-(a + d), a * d - b * c, disc)
        return jnp.stack([l1, l2])
    if n == 3:
        c2, c1, c0 = char_poly(J)
        l1 = _cubic_real_root(c2, c1, c0)
        bq = c2 + l1
        cq = c1 + l1 * bq
        l2, l3 = _quadratic_roots(bq, cq)
        dec, (lii, a, b, c, d) = _decoupled3(J)
        b2, b3 = _quadratic_roots(-(a + d), a * d - b * c, (a - d) ** 2 + 4.0 * b * c)
        lams = [jnp.where(dec, x, y) for x, y in zip((lii + 0j, b2, b3), (l1 + 0j, l2, l3))]
        return _sort(lams)
    lam = jnp.linalg.eigvals(J)
    order = jnp.lexsort((-lam.imag, -lam.real))
    return lam[order]


def hopf_test(J, lam=None):
    """Product of ``lambda_i + lambda_j`` over ``i < j``: zero at a Hopf point (or a neutral
    saddle), changes sign when a complex pair crosses the imaginary axis. Real polynomial in
    the entries of ``J`` for ``n <= 3``.

    Arguments:
        J: ``(n, n)`` real matrix (a Jacobian).
        lam: its eigenvalues, if already computed (used only for ``n > 3``; default:
            :func:`eigvals` of ``J``).

    Returns:
        the float64 scalar ``prod_{i<j} (lambda_i + lambda_j)`` (``1`` for ``n = 1``,
        ``trace J`` for ``n = 2``, ``c_0 - c_1 c_2`` for ``n = 3``).
    """
    n = J.shape[-1]
    if n == 1:
        return jnp.ones((), J.dtype)
    if n == 2:
        return jnp.trace(J)
    if n == 3:
        c2, c1, c0 = char_poly(J)
        return c0 - c1 * c2
    lam = eigvals(J) if lam is None else lam
    i, j = jnp.triu_indices(n, 1)
    return jnp.real(jnp.prod(lam[i] + lam[j]))


def compound2(M):
    """The second compound matrix of ``M`` (its exterior square), whose eigenvalues are the
    products ``mu_i mu_j`` (``i < j``) of the eigenvalues of ``M``: the entry of rows
    ``i < j`` and columns ``k < l`` (in :func:`jax.numpy.triu_indices` order) is the minor
    ``M_ik M_jl - M_il M_jk``. Polynomial in the entries of ``M``, so
    ``det(compound2(M) - I)`` is a smooth test for two eigenvalues with product 1.

    Arguments:
        M: ``(n, n)`` real matrix, ``n >= 2``.

    Returns:
        the ``(n (n - 1) / 2)``-square matrix.
    """
    n = M.shape[-1]
    i, j = jnp.triu_indices(n, 1)
    return (M[i[:, None], i[None, :]] * M[j[:, None], j[None, :]]
            - M[i[:, None], j[None, :]] * M[j[:, None], i[None, :]])


def discriminant(J, lam=None):
    """Discriminant of the characteristic polynomial, ``prod_{i<j} (lambda_i - lambda_j)^2``.

    Its sign is ``(-1)^(number of complex pairs)``: it changes sign where a complex pair
    becomes two real eigenvalues (a focus becomes a node). Polynomial in ``J`` for n <= 3.

    Arguments:
        J: ``(n, n)`` real matrix (a Jacobian).
        lam: its eigenvalues, if already computed (used only for ``n > 3``; default:
            :func:`eigvals` of ``J``).

    Returns:
        the discriminant, a float64 scalar (``1`` for ``n = 1``).
    """
    n = J.shape[-1]
    if n == 1:
        return jnp.ones((), J.dtype)
    if n == 2:
        return (J[0, 0] - J[1, 1]) ** 2 + 4.0 * J[0, 1] * J[1, 0]
    if n == 3:
        c2, c1, c0 = char_poly(J)
        return (
            18.0 * c2 * c1 * c0 - 4.0 * c2**3 * c0 + c2**2 * c1**2 - 4.0 * c1**3 - 27.0 * c0**2
        )
    lam = eigvals(J) if lam is None else lam
    i, j = jnp.triu_indices(n, 1)
    return jnp.real(jnp.prod((lam[i] - lam[j]) ** 2))


_U = 2.220446049250313e-16  # float64 unit roundoff


def _disc2(a, b, c, d):
    """Discriminant of the 2x2 block ``[[a, b], [c, d]]`` and a bound on its rounding error."""
    val = (a - d) ** 2 + 4.0 * b * c
    err = 8.0 * _U * ((jnp.abs(a) + jnp.abs(d)) ** 2 + 4.0 * jnp.abs(b * c))
    return val, err


def _pair_test3(J, lam):
    """:func:`pair_test` for ``n = 3`` from the eigenvalues ``lam`` of :func:`eigvals`
    (sorted by decreasing real part; exact zero imaginary parts for real ones)."""
    # one complex pair: -(2 Im)^2, the discriminant of its quadratic factor. Three real:
    # the smallest squared difference of two of them (neighbours in the sorted order: the
    # closest pair, the one that meets where a pair is born). With a decoupled state the
    # eigenvalues are J_ii and the 2x2 block's (see eigvals), exact to rounding even where
    # J_ii meets the block's (a triple eigenvalue through the characteristic polynomial:
    # roots to eps^(1/3)), and the test is the block's discriminant (smooth through the
    # change, for the refinement)
    re, im = jnp.real(lam), jnp.imag(lam)
    cplx = jnp.any(im != 0)
    g01, g12 = (re[0] - re[1]) ** 2, (re[1] - re[2]) ** 2
    val = jnp.where(cplx, -4.0 * jnp.max(im) ** 2, jnp.minimum(g01, g12))
    # the eigenvalue outside that pair
    sep = jnp.where(cplx, re[jnp.argmin(jnp.abs(im))], jnp.where(g01 <= g12, re[2], re[0]))
    # rounding error. Decoupled: the block's discriminant. Otherwise: of p(sep) (the
    # coefficients included), hence of the root (first order at a simple root, square /
    # cube root at a double / triple one), then of the pair's discriminant
    # c2^2 - 2 c2 sep - 3 sep^2 - 4 c1 as a function of it
    red, (_, a, b, c, d) = _decoupled3(J)
    val_red, err_red = _disc2(a, b, c, d)
    c2, c1, _ = char_poly(J)
    nrm = jnp.sum(jnp.abs(J))
    al = jnp.abs(sep)
    e_p = 32.0 * _U * (nrm + al) ** 3
    tiny = jnp.finfo(J.dtype).tiny
    p1 = jnp.maximum(jnp.abs((3.0 * sep + 2.0 * c2) * sep + c1), tiny)
    p2 = jnp.maximum(jnp.abs(3.0 * sep + c2), tiny)
    dl = jnp.minimum(jnp.minimum(e_p / p1, jnp.sqrt(e_p / p2)), jnp.cbrt(e_p))
    err = jnp.abs(2.0 * c2 + 6.0 * sep) * dl + 3.0 * dl * dl + 32.0 * _U * (nrm + al) ** 2
    return jnp.where(red, val_red, val), jnp.where(red, err_red, err)


def complex_pairs(lam, rtol: float = 1e-10):
    """Number of complex-conjugate pairs among eigenvalues: imaginary parts above
    ``rtol * (1 + max |lambda|)``, the tolerance of :func:`jaxpursuit.stability.classify`.

    Arguments:
        lam: ``(n,)`` complex eigenvalues.
        rtol: the relative tolerance.

    Returns:
        an int32 scalar.
    """
    return jnp.sum(jnp.imag(lam) > rtol * _eig_scale(lam)).astype(jnp.int32)


def _eig_scale(lam):
    return 1.0 + jnp.max(jnp.abs(jnp.where(jnp.isfinite(lam), lam, 0.0)))


def pair_test(J, lam=None, pairs=None, rtol: float = 1e-10):
    """The type-change (focus/node) test: negative where the eigenvalues include a complex
    pair (``pairs`` of them for ``n > 3``), positive where that pair is two real ones.

    Unlike :func:`discriminant`, it changes sign only where a complex pair turns real: it
    is the discriminant of the factor of the characteristic polynomial that carries the
    pair (``-(2 Im)^2`` on the complex side, the squared distance of the two real
    eigenvalues it turned into on the other), so a real eigenvalue meeting another real
    one (where the discriminant touches zero) or the pair's real part leaves its sign
    alone.

    - ``n = 2``: the discriminant ``(a - d)^2 + 4 b c``.
    - ``n = 3``: ``-(2 Im)^2`` of the pair, else the smallest squared difference of two
      real eigenvalues; with a decoupled state (row or column ``i`` of ``J`` zero off the
      diagonal) the eigenvalues are ``J_ii`` and the 2x2 block's (:func:`eigvals`), so
      the test is that block's discriminant, exact to rounding where ``J_ii`` meets the
      pair.
    - ``n > 3``: from the eigenvalues ``lam``: ``-(2 Im)^2`` of the ``pairs``-th pair by
      decreasing imaginary part where there are that many, else the squared smallest gap
      between real eigenvalues.

    Arguments:
        J: ``(n, n)`` real matrix (a Jacobian).
        lam: its eigenvalues as :func:`eigvals` gives them (default: computed).
        pairs: the number of pairs on the complex side (``n > 3`` only; default all of
            ``lam``'s).
        rtol: the relative size of an imaginary part that counts as complex (``n > 3``).

    Returns:
        ``(value, error)``: the test and a bound on its rounding error (its sign is
        certain where ``|value| > error``); ``(1, 0)`` for ``n = 1``.
    """
    n = J.shape[-1]
    if n == 1:
        return jnp.ones((), J.dtype), jnp.zeros((), J.dtype)
    if n == 2:
        return _disc2(J[0, 0], J[0, 1], J[1, 0], J[1, 1])
    lam = eigvals(J) if lam is None else lam
    if n == 3:
        return _pair_test3(J, lam)
    m = complex_pairs(lam, rtol) if pairs is None else jnp.asarray(pairs, jnp.int32)
    im, re = jnp.imag(lam), jnp.real(lam)
    scale = _eig_scale(lam)
    cplx = jnp.abs(im) > rtol * scale
    ims = jnp.sort(jnp.where(cplx & (im > 0), im, 0.0))[::-1]
    has = complex_pairs(lam, rtol) >= m
    im_m = ims[jnp.clip(m - 1, 0, n - 1)]
    rs = jnp.sort(jnp.where(cplx, jnp.inf, re))
    gaps = jnp.where(jnp.isfinite(rs[1:]) & jnp.isfinite(rs[:-1]), rs[1:] - rs[:-1], jnp.inf)
    val = jnp.where(has & (m > 0), -(2.0 * im_m) ** 2, jnp.min(gaps) ** 2)
    return val, 1e3 * _U * scale * scale
