"""Compiled half-period maps of ``q'' + (mean + cos(Ω t) amplitude) q = 0`` (numba).

The same commutator-free Magnus step and the same frozen-flow series as
:func:`stabmap.numerics.floquet.propagate` and
:func:`stabmap.numerics.floquet.frozen_flow`, written as one loop per point
over its steps on small scratch arrays instead of batched numpy calls.  The
numpy route spends most of its time in per-call overhead (a few hundred
3 x 3 products per call, a dozen calls per step); compiled, the work per step
is its arithmetic alone: about ``2 (7 m^3) + 2 (2m)^3`` multiply-adds (the two
frozen flows' series and the two ``2m x 2m`` products with the fundamental
matrix), 810 for ``m = 3``.

The operations per point are those of the numpy route in the same order, but
not bitwise the same (numpy's batched products sum in their own order): the
two agree to round-off (tests/unit/test_floquet_kernel.py).  Each point's
arithmetic depends on that point alone, so results do not depend on the batch.

numba is optional: without it (or with :data:`ENABLED` set to False, as the
tests do to run both routes) :func:`stabmap.numerics.floquet.propagate` uses
numpy.  ``cache=True`` keeps the compiled code beside this file; ``make
install`` fills the cache (:func:`warm_up`), so a first run does not compile.
"""

from __future__ import annotations

import importlib.util
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from math import ceil, cos, log

import numpy as np

from stabmap.numerics.threads import kernel_threads

# optional dependency, imported on the kernel's first use (numba's import
# costs about 0.5 s and brings modules, e.g. yaml, a model must not load)
AVAILABLE = importlib.util.find_spec("numba") is not None
"""Whether numba is installed."""

ENABLED = AVAILABLE
"""Use the compiled kernel when available (tests set it False to run numpy)."""


LANES = 64
"""Points integrated side by side in one pass (the innermost, vectorisable loop)."""


def _half_period_maps_python(mean: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray,
                             span: np.ndarray, steps: np.ndarray, nodes: np.ndarray,
                             weights: np.ndarray, coefficients: np.ndarray,
                             scaled_norm: float) -> np.ndarray:
    """Fundamental matrices ``Phi(span)`` (see :func:`half_period_maps`), plain loops.

    Points go in groups of :data:`LANES`, the lane index innermost so that the
    compiler vectorises across points.  A lane whose point has taken all its
    steps (or all its squarings) keeps its values by selection, never by
    arithmetic, so every point's result is the same in whatever group it falls.
    """
    n, m, _ = mean.shape
    size = 2 * m
    blocks = coefficients.shape[0] // 2
    lanes = LANES
    result = np.empty((n, size, size))
    phi = np.empty((size, size, lanes))
    product = np.empty((size, size, lanes))
    flow = np.empty((size, size, lanes))
    local_mean = np.empty((m, m, lanes))
    local_amplitude = np.empty((m, m, lanes))
    x = np.empty((m, m, lanes))
    x2 = np.empty((m, m, lanes))
    cube = np.empty((m, m, lanes))
    series = np.empty((2, m, m, lanes))
    temporary = np.empty((m, m, lanes))
    h = np.empty(lanes)
    omega = np.empty(lanes)
    count = np.zeros(lanes, dtype=np.int64)
    c1 = np.empty(lanes)
    c2 = np.empty(lanes)
    weight = np.empty(lanes)
    step = np.empty(lanes)
    norm = np.empty(lanes)
    squarings = np.zeros(lanes, dtype=np.int64)
    for first in range(0, n, lanes):
        # the last group may be partial: its loops run over its points only
        width = min(lanes, n - first)
        for lane in range(width):
            p = first + lane
            count[lane] = steps[p]
            h[lane] = span[p] / steps[p]
            omega[lane] = frequency[p]
            for i in range(m):
                for j in range(m):
                    local_mean[i, j, lane] = mean[p, i, j]
                    local_amplitude[i, j, lane] = amplitude[p, i, j]
        for i in range(size):
            for j in range(size):
                for lane in range(width):
                    phi[i, j, lane] = 1.0 if i == j else 0.0
        most = 0
        for lane in range(width):
            most = max(most, count[lane])
        for k in range(most):
            for lane in range(width):
                t0 = k * h[lane]
                c1[lane] = cos(omega[lane] * (t0 + nodes[0] * h[lane]))
                c2[lane] = cos(omega[lane] * (t0 + nodes[1] * h[lane]))
            for stage in range(2):
                # Q = mean + 2 (a c1 + b c2) amplitude, first (a2, a1), then (a1, a2)
                for lane in range(width):
                    if stage == 0:
                        weight[lane] = 2.0 * (weights[1] * c1[lane] + weights[0] * c2[lane])
                    else:
                        weight[lane] = 2.0 * (weights[0] * c1[lane] + weights[1] * c2[lane])
                    step[lane] = 0.5 * h[lane]
                    norm[lane] = 0.0
                # X = step^2 Q and its infinity norm
                for i in range(m):
                    for lane in range(width):
                        product[0, 0, lane] = 0.0  # row sum
                    for j in range(m):
                        for lane in range(width):
                            x[i, j, lane] = (step[lane] * step[lane]) * (
                                local_mean[i, j, lane]
                                + weight[lane] * local_amplitude[i, j, lane])
                            product[0, 0, lane] += abs(x[i, j, lane])
                    for lane in range(width):
                        norm[lane] = max(norm[lane], product[0, 0, lane])
                deepest = 0
                for lane in range(width):
                    squarings[lane] = 0
                    if norm[lane] > scaled_norm:
                        squarings[lane] = max(
                            int(ceil(log(norm[lane] / scaled_norm) / log(4.0))), 0)
                        deepest = max(deepest, squarings[lane])
                if deepest > 0:
                    for lane in range(width):
                        scale = 0.5 ** squarings[lane]
                        step[lane] = step[lane] * scale
                        for i in range(m):
                            for j in range(m):
                                x[i, j, lane] = x[i, j, lane] * (scale * scale)
                _product(x, x, x2, m, width)
                _product(x2, x, cube, m, width)
                # Paterson-Stockmeyer: p = B0 + Y (B1 + Y B2), Y = X^3, B_j quadratic
                for kind in range(2):
                    last = kind * blocks + blocks - 1
                    for i in range(m):
                        for j in range(m):
                            for lane in range(width):
                                series[kind, i, j, lane] = (
                                    coefficients[last, 0] * (1.0 if i == j else 0.0)
                                    + coefficients[last, 1] * x[i, j, lane]
                                    + coefficients[last, 2] * x2[i, j, lane])
                    for block in range(blocks - 2, -1, -1):
                        row_index = kind * blocks + block
                        _product(cube, series[kind], temporary, m, width)
                        for i in range(m):
                            for j in range(m):
                                for lane in range(width):
                                    series[kind, i, j, lane] = (
                                        coefficients[row_index, 0] * (1.0 if i == j else 0.0)
                                        + coefficients[row_index, 1] * x[i, j, lane]
                                        + coefficients[row_index, 2] * x2[i, j, lane]
                                        + temporary[i, j, lane])
                # flow = [[C, step S], [-(X S)/step, C]]
                _product(x, series[1], temporary, m, width)
                for i in range(m):
                    for j in range(m):
                        for lane in range(width):
                            flow[i, j, lane] = series[0, i, j, lane]
                            flow[m + i, m + j, lane] = series[0, i, j, lane]
                            flow[i, m + j, lane] = step[lane] * series[1, i, j, lane]
                            flow[m + i, j, lane] = -temporary[i, j, lane] / step[lane]
                for level in range(deepest):
                    _product(flow, flow, product, size, width)
                    for i in range(size):
                        for j in range(size):
                            for lane in range(width):
                                if squarings[lane] > level:
                                    flow[i, j, lane] = product[i, j, lane]
                # Phi <- flow Phi, for the lanes that still step
                _product(flow, phi, product, size, width)
                for i in range(size):
                    for j in range(size):
                        for lane in range(width):
                            if k < count[lane]:
                                phi[i, j, lane] = product[i, j, lane]
        for lane in range(width):
            for i in range(size):
                for j in range(size):
                    result[first + lane, i, j] = phi[i, j, lane]
    return result


def _product_python(left: np.ndarray, right: np.ndarray, out: np.ndarray, size: int,
                    width: int) -> None:
    """``out = left @ right`` for the first ``width`` lanes of (size, size, lanes) arrays,
    summed in q order."""
    for i in range(size):
        for j in range(size):
            for lane in range(width):
                out[i, j, lane] = 0.0
            for q in range(size):
                for lane in range(width):
                    out[i, j, lane] += left[i, q, lane] * right[q, j, lane]


_product: Callable[..., None] = _product_python
_half_period_maps_compiled: Callable[..., np.ndarray] | None = None
_compile_lock = threading.Lock()


def _compiled() -> Callable[..., np.ndarray]:
    """The numba dispatcher of the kernel, made on first use (loaded from the cache)."""
    global _product, _half_period_maps_compiled
    with _compile_lock:
        if _half_period_maps_compiled is None:
            if not AVAILABLE:
                raise RuntimeError("the compiled Floquet kernel needs numba")
            import numba

            # error_model="numpy": a division by zero gives inf instead of a
            # raise, which lets the lane loops vectorise (no branch per division)
            _product = numba.njit(cache=True, nogil=True, error_model="numpy",
                                  inline="always")(_product_python)
            _half_period_maps_compiled = numba.njit(
                cache=True, nogil=True, error_model="numpy")(_half_period_maps_python)
        return _half_period_maps_compiled


def half_period_maps(mean: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray,
                     span: np.ndarray, steps: np.ndarray, nodes: tuple[float, float],
                     weights: tuple[float, float], coefficients: np.ndarray,
                     scaled_norm: float) -> np.ndarray:
    """Fundamental matrices ``Phi(span)`` of ``q'' + (mean + cos(frequency t) amplitude) q = 0``.

    Parameters
    ----------
    mean, amplitude
        Stiffness matrices, shape (n, m, m).
    frequency
        Angular frequency of the modulation [rad per unit time], shape (n,).
    span
        End time per point, shape (n,).
    steps
        Equal steps per point, shape (n,), at least 1.
    nodes, weights
        Gauss-Legendre nodes on [0, 1] and the commutator-free weights
        ``(a1, a2)`` (Blanes & Moan 2006), as in :mod:`stabmap.numerics.floquet`.
    coefficients
        Paterson-Stockmeyer quadratic blocks of the cosine and sine series,
        shape (2 b, 3).
    scaled_norm
        Scaling and squaring bound on ``||X||_inf``.

    Returns
    -------
    numpy.ndarray
        Shape (n, 2m, 2m).

    Raises
    ------
    RuntimeError
        If numba is not available (callers check :data:`AVAILABLE`).
    """
    kernel = _compiled()
    steps = np.asarray(steps, dtype=np.int64)
    # lanes of a group run as many steps as the longest: group like counts
    order = np.argsort(steps, kind="stable")
    # with threads, group g goes to thread g mod threads (similar loads)
    threads = min(kernel_threads(), -(-order.size // (4 * LANES)))
    if threads > 1:
        group = np.arange(order.size) // LANES % threads
        counts = [int(np.count_nonzero(group == t)) for t in range(threads)]
        order = np.concatenate([order[group == t] for t in range(threads)])
    arrays = [np.asarray(mean, dtype=np.float64)[order],
              np.asarray(amplitude, dtype=np.float64)[order],
              np.asarray(frequency, dtype=np.float64)[order],
              np.asarray(span, dtype=np.float64)[order], steps[order]]
    constants = (np.asarray(nodes, dtype=np.float64), np.asarray(weights, dtype=np.float64),
                 np.ascontiguousarray(coefficients, dtype=np.float64), float(scaled_norm))
    if threads > 1:
        bounds = np.cumsum([0, *counts])
        pieces = [[np.ascontiguousarray(a[bounds[t]:bounds[t + 1]]) for a in arrays]
                  for t in range(threads)]
        sorted_maps = np.concatenate(list(_pool(threads).map(
            lambda piece: kernel(*piece, *constants), pieces)))
    else:
        sorted_maps = kernel(
            *(np.ascontiguousarray(a) for a in arrays), *constants)
    maps = np.empty_like(sorted_maps)
    maps[order] = sorted_maps
    return maps


_pools: dict[int, ThreadPoolExecutor] = {}


def _pool(threads: int) -> ThreadPoolExecutor:
    """A thread pool of ``threads`` workers, made once per process."""
    if threads not in _pools:
        _pools[threads] = ThreadPoolExecutor(max_workers=threads)
    return _pools[threads]


def warm_up() -> None:
    """Compile (or load from the cache) the kernel once; ``make install`` calls it."""
    if not AVAILABLE:
        return
    eye = np.eye(2)[None]
    half_period_maps(eye, 0.1 * eye, np.ones(1), np.ones(1), np.ones(1, dtype=np.int64),
                     (0.2, 0.8), (0.1, 0.4), np.zeros((6, 3)), 0.25)
