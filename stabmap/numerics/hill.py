"""Hill's method (infinite determinant) for ``q'' + (F + cos(W t) C) q = 0``.

Vehicle-agnostic and batched over the leading axis.  With ``x = (q, q')``
the system is ``x' = (A0 + cos(W t) A1) x``, ``A0 = [[0, I], [-F, 0]]``,
``A1 = [[0, 0], [-C, 0]]``.  The Floquet form
``x = exp(lambda t) sum_k c_k exp(i k W t)`` turns it into

    (lambda + i k W) c_k = A0 c_k + (A1 / 2)(c_{k-1} + c_{k+1}),  k in Z,

(Beal 1965, Eqs. 28-30, written for the first-order system), an eigenvalue
problem for the Floquet exponents ``lambda``; truncation to ``|k| <= H``
gives a block-tridiagonal matrix of order ``(2H + 1) 2m``.

Truncation artefacts.  The exact spectrum repeats with period ``i W`` and
the eigenvector of the copy ``lambda + i l W`` is that of ``lambda`` shifted by
``l`` harmonics.  The truncated problem reproduces the copies whose
eigenvectors lie well inside ``|k| <= H``; eigenvalues whose eigenvectors
crowd the truncation edge are artefacts.  We keep, per point, the ``2m``
eigenvalues whose eigenvectors have the harmonic centroid
``sum_k k |c_k|^2 / sum_k |c_k|^2`` closest to zero (one representative of
each exponent; the "symmetry" criterion of Lazarus & Thomas 2010), and
check convergence by repeating with more harmonics.

References
----------
A. Lazarus, O. Thomas, "A harmonic-based method for computing the stability
of periodic solutions of dynamical systems", C. R. Mecanique 338 (2010).
T. R. Beal, AIAA J. 3 (1965), Part II.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stabmap.numerics.floquet import growth_rate_from_z
from stabmap.numerics.threads import single_thread


@dataclass(frozen=True)
class HillResult:
    """Floquet exponents and ``Z`` from Hill's method.

    Attributes
    ----------
    exponents
        The ``6m`` most central Floquet exponents ``lambda`` (about three
        copies of each), shape (n, 6m) [per unit time].
    z
        ``Z = cosh(lambda T) = cos 2 pi alpha``, one per exponent pair,
        shape (n, m), sorted by real part.
    growth_rate
        ``max ln|rho| / T`` from ``z`` [per unit time], shape (n,); equal to
        ``max Re lambda`` of the true exponents.
    z_error
        ``max |Z_H - Z_{H+extra}|`` between two truncations, shape (n,).
    harmonics
        Truncation order H used per point, shape (n,).
    """

    exponents: np.ndarray
    z: np.ndarray
    growth_rate: np.ndarray
    z_error: np.ndarray
    harmonics: np.ndarray


def hill_matrix(
    mean: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray, harmonics: int
) -> np.ndarray:
    """Truncated Hill matrix, shape (n, (2H+1) 2m, (2H+1) 2m), complex.

    Parameters
    ----------
    mean, amplitude
        ``F`` and ``C``, shape (n, m, m).
    frequency
        Modulation frequency ``W`` [rad per unit time], shape (n,).
    harmonics
        Truncation order ``H`` (harmonics ``-H..H``).
    """
    n, m, _ = mean.shape
    d = 2 * m
    size = (2 * harmonics + 1) * d
    matrix = np.zeros((n, size, size), dtype=complex)
    a0 = np.zeros((n, d, d))
    a0[:, :m, m:] = np.eye(m)
    a0[:, m:, :m] = -mean
    half_a1 = np.zeros((n, d, d))
    half_a1[:, m:, :m] = -0.5 * amplitude
    identity = np.eye(d)
    for row, k in enumerate(range(-harmonics, harmonics + 1)):
        block = slice(row * d, (row + 1) * d)
        matrix[:, block, block] = a0 - 1j * k * frequency[:, None, None] * identity
        if row > 0:
            left = slice((row - 1) * d, row * d)
            matrix[:, block, left] = half_a1
            matrix[:, left, block] = half_a1
    return matrix


def harmonic_centroid(eigenvectors: np.ndarray, harmonics: int) -> np.ndarray:
    """Harmonic centroid ``sum_k k |c_k|^2 / sum_k |c_k|^2`` of each eigenvector.

    Parameters
    ----------
    eigenvectors
        Shape (n, D, D), columns are eigenvectors, ``D = (2H + 1) d``.
    harmonics
        Truncation order H.

    Returns
    -------
    numpy.ndarray
        Shape (n, D).
    """
    n, size, _ = eigenvectors.shape
    d = size // (2 * harmonics + 1)
    weight = (np.abs(eigenvectors) ** 2).reshape(n, 2 * harmonics + 1, d, size).sum(axis=2)
    k = np.arange(-harmonics, harmonics + 1, dtype=float)
    return np.einsum("k,nkj->nj", k, weight) / weight.sum(axis=1)


def cluster_z(values: np.ndarray, centroid: np.ndarray, count: int) -> np.ndarray:
    """The ``count`` distinct ``Z`` shared by the most central eigenvalues.

    ``Z = cosh(lambda T)`` is the same for every copy ``lambda + i l W`` and
    for ``-lambda``, so each true ``Z`` is repeated by the central
    eigenvalues while an artefact stands alone.  Values are clustered
    greedily (most central first, relative radius 1e-7, far above the
    ~1e-12 spread of duplicates); the ``count`` largest clusters are kept,
    ties going to the more central.  Two true roots closer than the radius
    (only at a type-2 edge, where they coalesce) merge; the missing root is
    then filled with the nearest cluster's value.

    Parameters
    ----------
    values
        ``Z`` of the candidate eigenvalues, shape (n, K).
    centroid
        Their harmonic centroids, shape (n, K).
    count
        Number ``m`` of roots to return.

    Returns
    -------
    numpy.ndarray
        Shape (n, count), sorted by real part.
    """
    n, k = values.shape
    order = np.argsort(np.abs(centroid), axis=-1)
    values = np.take_along_axis(values, order, axis=-1)
    radius = 1e-7 * (1.0 + np.abs(values))
    near = np.abs(values[:, :, None] - values[:, None, :]) <= radius[:, :, None]
    unassigned = np.ones((n, k), dtype=bool)
    representative = np.full((n, k), np.nan, dtype=complex)
    size = np.full((n, k), -np.inf)
    rows = np.arange(n)
    for cluster in range(k):
        if not unassigned.any():
            break
        # first (most central) unassigned value seeds the next cluster
        seed = np.argmax(unassigned, axis=-1)
        live = unassigned[rows, seed]
        members = near[rows, seed] & unassigned & live[:, None]
        representative[:, cluster] = np.where(live, values[rows, seed], np.nan)
        # ties in size are broken towards earlier (more central) clusters
        size[:, cluster] = members.sum(axis=-1) - cluster * 1e-3
        unassigned &= ~members
    keep = np.argsort(-size, axis=-1)[:, :count]
    z = np.take_along_axis(representative, keep, axis=-1)
    # fewer clusters than roots (two roots merged): repeat the largest cluster
    z = np.where(np.isnan(z), z[:, :1], z)
    return np.take_along_axis(z, np.argsort(z.real, axis=-1), axis=-1)


def _hill_once(
    mean: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray, harmonics: int
) -> tuple[np.ndarray, np.ndarray]:
    m = mean.shape[-1]
    eigenvalues, eigenvectors = np.linalg.eig(hill_matrix(mean, amplitude, frequency, harmonics))
    centroid = harmonic_centroid(eigenvectors, harmonics)
    # candidates: about three copies (l = -1, 0, 1) of each of the 2m exponents
    candidates = np.argsort(np.abs(centroid), axis=-1)[:, : 6 * m]
    exponents = np.take_along_axis(eigenvalues, candidates, axis=-1)
    period = 2.0 * np.pi / frequency
    z = cluster_z(
        np.cosh(exponents * period[:, None]),
        np.take_along_axis(centroid, candidates, axis=-1),
        m,
    )
    return exponents, z


def set_distance(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Hausdorff distance between two sets of roots per point, shape (n,).

    Order-free: a conjugate pair ``x +- iy`` has equal real parts, so two
    runs may list it in either order and an elementwise difference would
    report ``2y`` as an error.
    """
    distance = np.abs(first[:, :, None] - second[:, None, :])
    return np.maximum(distance.min(axis=2).max(axis=1), distance.min(axis=1).max(axis=1))


def hill_harmonics(mean: np.ndarray, frequency: np.ndarray, extra: int,
                   limit: int = 2**40) -> np.ndarray:
    """Truncation order per point: the fastest mode's harmonic plus ``extra``.

    A mode of frequency ``w`` couples most to harmonics near ``w / W``, so
    ``H = ceil(sqrt(||F||) / W) + extra``.  Orders above ``limit`` (or not
    computable: inf, NaN) are returned as ``limit + 1``, clipped in floating
    point before the integer conversion so that they never wrap around.
    """
    norm = np.linalg.norm(mean, ord=2, axis=(-2, -1))
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        order = np.ceil(np.sqrt(norm) / frequency) + extra
    order = np.where(np.isfinite(order) & (order <= limit), order, float(limit + 1))
    return order.astype(np.int64)


def hill_matrix_size(harmonics: np.ndarray, modes: int) -> np.ndarray:
    """Order ``(2H + 1) 2m`` of the truncated Hill matrix (see :func:`hill_matrix`)."""
    return (2 * np.asarray(harmonics, dtype=np.int64) + 1) * 2 * modes


def hill_floquet(
    mean: np.ndarray,
    amplitude: np.ndarray,
    frequency: np.ndarray,
    extra_harmonics: int = 8,
    check_harmonics: int = 4,
) -> HillResult:
    """Floquet exponents and ``Z`` of ``q'' + (F + cos(W t) C) q = 0``.

    Parameters
    ----------
    mean, amplitude
        ``F`` and ``C``, shape (n, m, m).
    frequency
        ``W`` [rad per unit time], shape (n,), positive.
    extra_harmonics
        Harmonics beyond ``ceil(sqrt||F|| / W)`` (see :func:`hill_harmonics`).
    check_harmonics
        Repeat with this many more harmonics; ``z_error`` is the change.

    Returns
    -------
    HillResult
    """
    mean = np.asarray(mean, dtype=float)
    amplitude = np.asarray(amplitude, dtype=float)
    frequency = np.asarray(frequency, dtype=float)
    n, m, _ = mean.shape
    harmonics = hill_harmonics(mean, frequency, extra_harmonics)
    exponents = np.empty((n, 6 * m), dtype=complex)
    z = np.empty((n, m), dtype=complex)
    z_error = np.empty(n)
    # LAPACK threads only add overhead on many small matrices
    with single_thread():
        for count in np.unique(harmonics):
            index = np.nonzero(harmonics == count)[0]
            args = (mean[index], amplitude[index], frequency[index])
            exponents[index], z[index] = _hill_once(*args, int(count))
            _, z_check = _hill_once(*args, int(count) + check_harmonics)
            z_error[index] = set_distance(z[index], z_check)
    return HillResult(
        exponents=exponents,
        z=z,
        growth_rate=growth_rate_from_z(z, 2.0 * np.pi / frequency),
        z_error=z_error,
        harmonics=harmonics,
    )
