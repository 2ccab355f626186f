"""What the Floquet numbers ``Z = cos 2 pi alpha`` of a batch say about stability.

Mettler's region types, the signed stability margin, the edge indicator that
is analytic across an edge, and the tolerance on ``Z`` derived from the
integration error (:mod:`stabmap.numerics.floquet` computes ``Z``; Beal 1965,
Part II, Eqs. (31)-(40)).  Batched over the leading (point) axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stabmap.numerics import floquet_arithmetic, floquet_kernel


def instability_distance(z: np.ndarray) -> np.ndarray:
    """Distance of each ``Z`` from the stable set ``[-1, 1]`` of the real axis.

    Returns shape (n, m).  A point is unstable when some distance exceeds the
    stability tolerance (Beal 1965, text after Eq. 40: all Z real in [-1, 1]).
    """
    z = np.asarray(z, dtype=complex)
    beyond = np.maximum(np.abs(z.real) - 1.0, 0.0)
    return np.hypot(beyond, z.imag)


def region_type(z: np.ndarray, tolerance: np.ndarray | float) -> np.ndarray:
    """Mettler's classification of a point (0 stable, 1 real Z, 2 complex Z).

    Parameters
    ----------
    z
        Shape (n, m), complex.
    tolerance
        Stability tolerance on ``Z``, scalar or shape (n,).

    Returns
    -------
    numpy.ndarray
        int8, shape (n,): 0 if every ``Z`` is within ``tolerance`` of
        [-1, 1]; else 2 if the offending root with the largest distance has
        ``|Im Z| > tolerance`` (type 2, complex pair), otherwise 1 (type 1,
        real Z beyond +-1).
    """
    distance = instability_distance(z)
    tolerance = np.broadcast_to(np.asarray(tolerance, dtype=float), distance.shape[:1])
    worst = np.argmax(distance, axis=-1)
    worst_z = np.take_along_axis(z, worst[:, None], axis=-1)[:, 0]
    unstable = distance.max(axis=-1) > tolerance
    complex_root = np.abs(worst_z.imag) > tolerance
    kind = np.where(complex_root, 2, 1)
    return np.where(unstable, kind, 0).astype(np.int8)


def edge_indicator(z: np.ndarray, tolerance: np.ndarray | float) -> np.ndarray:
    """Signed function, locally analytic across every stability edge.

    Parameters
    ----------
    z
        Shape (n, m), complex.
    tolerance
        Stability tolerance on ``Z``, scalar or shape (n,).

    Returns
    -------
    numpy.ndarray
        Shape (n,): > 0 stable, < 0 unstable, zero on an edge.

    Notes
    -----
    Near a type-1 edge a real root crosses +-1: the indicator is
    ``1 - |Z|`` on both sides (stable side: the smallest ``1 - |Z_i|``;
    unstable side: minus the distance beyond +-1).  Near a type-2 edge two
    real roots meet and leave the axis as ``x +- i y``: the indicator is the
    pair's half-difference squared, ``((Z_i - Z_j)/2)^2``, positive before
    and ``-y^2`` after -- the discriminant, analytic where ``|Im Z|`` and the
    gap both vanish like a square root.  A stable point takes whichever
    onset is nearer (in the margin's sense, :func:`stability_margin`), an
    unstable one follows its Mettler type.  Regula falsi therefore converges
    superlinearly on it, unlike on the margin itself at type-2 edges.
    """
    z = np.asarray(z, dtype=complex)
    tolerance = np.broadcast_to(np.asarray(tolerance, dtype=float), z.shape[:1])
    distance = instability_distance(z).max(axis=-1)
    to_type_1 = (1.0 - np.abs(z.real)).min(axis=-1)
    m = z.shape[-1]
    half_gap = np.full(z.shape[:1], np.inf)
    if m > 1:
        gap = np.abs(z[:, :, None] - z[:, None, :])
        gap[:, np.arange(m), np.arange(m)] = np.inf
        half_gap = 0.5 * gap.min(axis=(-2, -1))
    stable_value = np.where(to_type_1 <= half_gap, to_type_1, half_gap**2)
    kind = region_type(z, tolerance)
    unstable_value = np.where(kind == 2, -(distance**2), -distance)
    return np.where(kind == 0, stable_value, unstable_value)


def stability_margin(z: np.ndarray, tolerance: np.ndarray | float) -> np.ndarray:
    """Signed distance to the nearest onset of instability in the ``Z`` plane.

    Parameters
    ----------
    z
        Shape (n, m), complex.
    tolerance
        Stability tolerance on ``Z``, scalar or shape (n,).

    Returns
    -------
    numpy.ndarray
        Shape (n,).  For a stable point, the smallest of ``1 - |Z_i|`` (type-1
        onset, a root reaching +-1) and ``|Z_i - Z_j| / 2`` (type-2 onset, two
        real roots meeting); for an unstable point, minus the largest
        distance of a root from [-1, 1].  Continuous across a type-1 edge and
        zero on every edge; used to search narrow regions near their loci.
    """
    z = np.asarray(z, dtype=complex)
    tolerance = np.broadcast_to(np.asarray(tolerance, dtype=float), z.shape[:1])
    distance = instability_distance(z).max(axis=-1)
    to_edge = (1.0 - np.abs(z.real)).min(axis=-1)
    m = z.shape[-1]
    if m > 1:
        gap = np.abs(z[:, :, None] - z[:, None, :])
        gap[:, np.arange(m), np.arange(m)] = np.inf
        to_edge = np.minimum(to_edge, 0.5 * gap.min(axis=(-2, -1)))
    return np.where(distance > tolerance, -distance, to_edge)


@dataclass(frozen=True)
class Classification:
    """Stability of a batch of points from their roots ``Z`` (:func:`classify`).

    Attributes
    ----------
    tolerance
        :func:`z_tolerance`, shape (n,).
    kind
        :func:`region_type` (0 stable, 1, 2), int8, shape (n,).
    margin
        :func:`stability_margin`, shape (n,).
    indicator
        :func:`edge_indicator`, shape (n,).
    scale
        ``1 + max|Z_i|``, shape (n,): the scale of a point's error tests.
    """

    tolerance: np.ndarray
    kind: np.ndarray
    margin: np.ndarray
    indicator: np.ndarray
    scale: np.ndarray


def classify(z: np.ndarray, z_error: np.ndarray, floor: float = 1e-11) -> Classification:
    """Tolerance, Mettler type, margin and edge indicator of a batch, in one call.

    Parameters
    ----------
    z
        Shape (n, m), complex.
    z_error
        Estimated absolute error of ``z``, shape (n,); NaN where unknown.
    floor
        Relative round-off floor of :func:`z_tolerance`.

    Returns
    -------
    Classification
        ``tolerance = z_tolerance(z_error, z, floor)`` and, with it,
        :func:`region_type`, :func:`stability_margin` and
        :func:`edge_indicator`: the same values as those functions called
        one by one.

    Notes
    -----
    On the compiled route the whole of it is one C call with the GIL released
    (:func:`stabmap.numerics.floquet_arithmetic.classify_roots`): ``|Z_i|``, the
    distances from [-1, 1] and ``|Z_i - Z_j|`` by numpy's own arithmetic (its
    vectorised complex modulus, mirrored in C and checked against numpy once
    per process, :func:`~stabmap.numerics.floquet_arithmetic.roots_are_numpys`),
    then the reductions and selections of the four functions.  Where that
    check fails numpy computes those elementwise parts and the compiled
    :func:`stabmap.numerics.floquet_arithmetic.classify` the rest.  Either way
    bitwise the numpy route (tests/unit/test_floquet_kernel.py).
    """
    z = np.asarray(z, dtype=complex)
    z_error = np.asarray(z_error, dtype=float)
    if floquet_kernel.ENABLED and z.shape[0]:
        if floquet_arithmetic.roots_are_numpys():
            # numpy's elementwise parts compiled too (bitwise: checked once per process)
            return Classification(*floquet_arithmetic.classify_roots(z, z_error, floor))
        return Classification(*_classify_numpy_parts(z, z_error, floor))
    tolerance = z_tolerance(z_error, z, floor)
    return Classification(tolerance, region_type(z, tolerance), stability_margin(z, tolerance),
                          edge_indicator(z, tolerance), 1.0 + np.abs(z).max(axis=-1))


def _classify_numpy_parts(z: np.ndarray, z_error: np.ndarray, floor: float
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`classify` by numpy's moduli, distances and gaps and the compiled rest."""
    m = z.shape[-1]
    gap = (np.abs(z[:, :, None] - z[:, None, :]) if m > 1
           else np.zeros((z.shape[0], 1, 1)))
    return floquet_arithmetic.classify(z, np.abs(z), instability_distance(z), gap, z_error, floor)


def z_tolerance(z_error: np.ndarray, z: np.ndarray, floor: float = 1e-11) -> np.ndarray:
    """Stability tolerance on ``Z`` derived from the integration error.

    ``tolerance = max(z_error, floor * (1 + max|Z|))``.  ``z_error`` bounds
    the error of the unextrapolated result, so it exceeds the error of the
    extrapolated ``Z`` by a wide margin (5-10x at the default steps, max ratio 0.2
    measured over the Fig. 7-9 range); the floor covers round-off in ``M11``, whose entries
    grow like ``max|Z|``, when the integrator is nearly exact.

    Parameters
    ----------
    z_error
        Shape (n,), NaN where unknown (then only the floor applies).
    z
        Shape (n, m).
    floor
        Relative round-off floor.
    """
    scale = 1.0 + np.abs(z).max(axis=-1)
    estimate = np.where(np.isfinite(z_error), z_error, 0.0)
    return np.maximum(estimate, floor * scale)
