"""Batched polynomials: products, determinants of polynomial matrices, roots.

Vehicle-agnostic.  A batch of polynomials is an array of coefficients of shape
``(..., degree + 1)`` in *ascending* powers (``c[..., k]`` multiplies
``x**k``), real or complex.  Everything works over the leading batch axes at
once, so a whole stability chart is one call.
"""

from __future__ import annotations

from collections.abc import Callable
from itertools import permutations

import numpy as np


def multiply(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Product of two batches of polynomials (ascending coefficients).

    Parameters
    ----------
    first, second
        Coefficients, shapes ``(..., m + 1)`` and ``(..., n + 1)``; the batch
        axes broadcast.

    Returns
    -------
    numpy.ndarray
        Coefficients of the product, shape ``(..., m + n + 1)``.
    """
    first = np.asarray(first)
    second = np.asarray(second)
    m, n = first.shape[-1], second.shape[-1]
    batch = np.broadcast_shapes(first.shape[:-1], second.shape[:-1])
    dtype = np.result_type(first, second)
    out = np.zeros(batch + (m + n - 1,), dtype=dtype)
    # a Cauchy product written as m shifted additions: m is small here (a few)
    for k in range(m):
        out[..., k : k + n] += first[..., k : k + 1] * second
    return out


def add(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Sum of two batches of polynomials of possibly different degrees."""
    first = np.asarray(first)
    second = np.asarray(second)
    length = max(first.shape[-1], second.shape[-1])
    pad_first = [(0, 0)] * (first.ndim - 1) + [(0, length - first.shape[-1])]
    pad_second = [(0, 0)] * (second.ndim - 1) + [(0, length - second.shape[-1])]
    return np.pad(first, pad_first) + np.pad(second, pad_second)


def _permutation_sign(permutation: tuple[int, ...]) -> int:
    sign = 1
    seen = list(permutation)
    for i in range(len(seen)):
        while seen[i] != i:
            j = seen[i]
            seen[i], seen[j] = seen[j], seen[i]
            sign = -sign
    return sign


def determinant(matrix: np.ndarray) -> np.ndarray:
    """Determinant of a batch of small square matrices of polynomials.

    Parameters
    ----------
    matrix
        Coefficients, shape ``(..., size, size, degree + 1)``: entry
        ``(i, j)`` is a polynomial in ascending powers.

    Returns
    -------
    numpy.ndarray
        Coefficients of the determinant, shape
        ``(..., size * degree + 1)``.

    Notes
    -----
    Leibniz expansion, ``det = sum_s sign(s) prod_i M[i, s(i)]``, exact in
    polynomial arithmetic: size! products, meant for size <= 5.  Being a
    pure expansion it shares nothing with an eigenvalue solver, which makes
    it an independent route to a characteristic polynomial.
    """
    matrix = np.asarray(matrix)
    size = matrix.shape[-2]
    if matrix.shape[-3] != size:
        raise ValueError(f"matrix: expected square blocks; got shape {matrix.shape}")
    degree = matrix.shape[-1] - 1
    total = np.zeros(matrix.shape[:-3] + (size * degree + 1,), dtype=matrix.dtype)
    for permutation in permutations(range(size)):
        term = matrix[..., 0, permutation[0], :]
        for row in range(1, size):
            term = multiply(term, matrix[..., row, permutation[row], :])
        total = add(total, _permutation_sign(permutation) * term)
    return total


def trim_leading(coefficients: np.ndarray, count: int) -> np.ndarray:
    """Drop the ``count`` highest-power coefficients (known to vanish)."""
    return np.asarray(coefficients)[..., : coefficients.shape[-1] - count]


def roots(coefficients: np.ndarray) -> np.ndarray:
    """Roots of a batch of polynomials as eigenvalues of companion matrices.

    Parameters
    ----------
    coefficients
        Ascending coefficients, shape ``(n, degree + 1)``; the leading
        coefficient ``coefficients[:, -1]`` must be non-zero.

    Returns
    -------
    numpy.ndarray
        Complex roots, shape ``(n, degree)``, in no particular order.

    Notes
    -----
    The companion matrix of the monic polynomial
    ``x**d + a[d-1] x**(d-1) + ... + a[0]`` has ones on its subdiagonal and
    ``-a`` in its last column; its eigenvalues are the roots.  This is what
    ``numpy.roots`` does for one polynomial, here for a batch at once.
    """
    coefficients = np.asarray(coefficients)
    if coefficients.ndim == 1:
        coefficients = coefficients[None, :]
    degree = coefficients.shape[-1] - 1
    monic = coefficients[:, :-1] / coefficients[:, -1:]
    companion = np.zeros((coefficients.shape[0], degree, degree), dtype=monic.dtype)
    companion[:, np.arange(1, degree), np.arange(degree - 1)] = 1.0
    companion[:, :, -1] = -monic
    return np.linalg.eigvals(companion)


def evaluate(coefficients: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Horner evaluation of a batch of polynomials at a batch of points.

    Parameters
    ----------
    coefficients
        Ascending coefficients, shape ``(..., degree + 1)``.
    x
        Points, shape broadcasting against ``coefficients.shape[:-1]``.
    """
    coefficients = np.asarray(coefficients)
    value = np.zeros(np.broadcast_shapes(coefficients.shape[:-1], np.shape(x)),
                     dtype=np.result_type(coefficients, x))
    for k in range(coefficients.shape[-1] - 1, -1, -1):
        value = value * x + coefficients[..., k]
    return value


def characteristic_polynomial(matrices: np.ndarray) -> np.ndarray:
    """Characteristic polynomial det(x I - A) of a batch of square matrices.

    Parameters
    ----------
    matrices
        Shape ``(..., n, n)``, real or complex.

    Returns
    -------
    numpy.ndarray
        Ascending coefficients, shape ``(..., n + 1)``, monic.

    Notes
    -----
    Faddeev-LeVerrier recursion, ``M_k = A M_{k-1} + c_{n-k+1} I``,
    ``c_{n-k} = -tr(A M_k) / k``: exact in exact arithmetic and well
    conditioned enough for the n <= 8 matrices it is used on; no eigenvalue
    solver involved.
    """
    matrices = np.asarray(matrices)
    n = matrices.shape[-1]
    identity = np.broadcast_to(np.eye(n, dtype=matrices.dtype), matrices.shape)
    coefficients = np.zeros(matrices.shape[:-2] + (n + 1,), dtype=np.result_type(matrices, 1.0))
    coefficients[..., n] = 1.0
    previous = np.zeros_like(matrices, dtype=coefficients.dtype)
    for k in range(1, n + 1):
        current = previous + coefficients[..., n - k + 1, None, None] * identity
        product = matrices @ current
        coefficients[..., n - k] = -np.trace(product, axis1=-2, axis2=-1) / k
        previous = product
    return coefficients


def _cube_roots_of_unity() -> np.ndarray:
    return np.exp(2j * np.pi * np.arange(3) / 3)


def quartic_roots(coefficients: np.ndarray, separation: float = 1e-3, polish: int = 2,
                  fallback: Callable[[np.ndarray], np.ndarray] | None = None) -> np.ndarray:
    """Roots of a batch of quartics in closed form, polished, with a safe fallback.

    Parameters
    ----------
    coefficients
        Ascending coefficients, shape ``(n, 5)``, ``coefficients[:, 4] != 0``.
    separation
        Rows whose closest two roots are nearer than
        ``separation * (1 + max |root|)`` are recomputed by :func:`roots`
        (companion eigenvalues) or ``fallback``: near a multiple root the
        closed form and Newton's method lose half the digits.
    polish
        Newton steps on the original quartic after the closed form.

    fallback
        ``fallback(rows) -> roots`` for the boolean mask ``rows``, shape
        ``(rows.sum(), 4)``; e.g. eigenvalues of the structured matrix whose
        characteristic polynomial this is (a multiple root that is not a
        defective eigenvalue keeps full accuracy there, unlike in any
        polynomial root finder).

    Returns
    -------
    numpy.ndarray
        Complex roots, shape ``(n, 4)``.

    Notes
    -----
    Ferrari's method.  With ``x = y - a/4`` the monic quartic becomes
    ``y^4 + p y^2 + q y + r``; a root ``m`` of the resolvent cubic
    ``m^3 + p m^2 + (p^2/4 - r) m - q^2/8 = 0`` (Cardano, the largest of its
    three roots in modulus for conditioning) splits it into
    ``y^2 -/+ s y + p/2 + m +/- q/(2 s) = 0`` with ``s = sqrt(2 m)``.
    The whole batch is a few dozen array operations, an order of magnitude
    faster than one LAPACK call per quartic.  Rows whose polished roots have a
    relative backward error ``|p(x)| / sum |c_k| |x|^k`` above 1e-10 (roots
    of very different magnitude, where the closed form cancels the small
    ones away) also go to the fallback.
    """
    coefficients = np.asarray(coefficients, dtype=complex)
    if coefficients.ndim == 1:
        coefficients = coefficients[None, :]
    # overflow and NaN in the closed form are caught below (non-finite rows
    # go to the fallback): no warnings on the user's terminal
    with np.errstate(all="ignore"):
        x = _ferrari(coefficients, polish)
        residual = np.abs(evaluate(coefficients[:, None, :], x))
        scale = sum(np.abs(coefficients[:, None, k]) * np.abs(x) ** k for k in range(5))
        backward = np.where(scale > 0, residual / scale, 0.0).max(axis=1)
    gap = np.full(x.shape[0], np.inf)
    for i in range(4):
        for k in range(i + 1, 4):
            gap = np.minimum(gap, np.abs(x[:, i] - x[:, k]))
    close = gap < separation * (1.0 + np.abs(x).max(axis=1))
    # Roots of very different magnitude (a density ratio mu = 1e30: two roots
    # ~mu, two O(1)) make Ferrari's closed form cancel the small ones away;
    # Newton polish cannot recover them.  A polished root of a degree-4
    # Horner sum has a relative backward error of a few eps (~1e-15); 1e-10
    # leaves five orders of margin, while the lost roots measured 1e-3 to 1.
    inaccurate = ~(backward <= 1e-10)
    bad = close | inaccurate | ~np.isfinite(x).all(axis=1)
    if bad.any():
        x[bad] = roots(coefficients[bad]) if fallback is None else fallback(bad)
    return x


def _ferrari(coefficients: np.ndarray, polish: int) -> np.ndarray:
    """Ferrari's closed form with ``polish`` Newton steps, shape (n, 4) (see quartic_roots)."""
    monic = coefficients / coefficients[:, 4:5]
    d, c, b, a = monic[:, 0], monic[:, 1], monic[:, 2], monic[:, 3]
    p = b - 3.0 * a**2 / 8.0
    q = c - a * b / 2.0 + a**3 / 8.0
    r = d - a * c / 4.0 + a**2 * b / 16.0 - 3.0 * a**4 / 256.0
    # resolvent cubic m^3 + p m^2 + (p^2/4 - r) m - q^2/8, depressed m = t - p/3
    c2, c1, c0 = p, p**2 / 4.0 - r, -(q**2) / 8.0
    big_p = c1 - c2**2 / 3.0
    big_q = 2.0 * c2**3 / 27.0 - c2 * c1 / 3.0 + c0
    root = np.sqrt(big_q**2 / 4.0 + big_p**3 / 27.0)
    u = np.where(np.abs(-big_q / 2.0 + root) >= np.abs(-big_q / 2.0 - root),
                 -big_q / 2.0 + root, -big_q / 2.0 - root)
    cube = u ** (1.0 / 3.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        branches = cube[:, None] * _cube_roots_of_unity()[None, :]
        t = np.where(np.abs(branches) > 0, branches - big_p[:, None] / (3.0 * branches), 0.0)
    m_all = t - c2[:, None] / 3.0
    m = m_all[np.arange(m_all.shape[0]), np.argmax(np.abs(m_all), axis=1)]
    s = np.sqrt(2.0 * m)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(np.abs(s) > 0, q / s, 0.0)
    first = np.sqrt(-2.0 * m - 2.0 * p - 2.0 * ratio)
    second = np.sqrt(-2.0 * m - 2.0 * p + 2.0 * ratio)
    y = np.stack([(s + first) / 2.0, (s - first) / 2.0,
                  (-s + second) / 2.0, (-s - second) / 2.0], axis=1)
    x = y - a[:, None] / 4.0
    derivative = monic[:, 1:] * np.arange(1, 5)
    for _ in range(polish):
        value = evaluate(monic[:, None, :], x)
        slope = evaluate(derivative[:, None, :], x)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(slope != 0, value / slope, 0.0)
        x = x - np.where(np.isfinite(step), step, 0.0)
    return x
