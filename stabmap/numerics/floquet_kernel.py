"""Compiled half-period maps of ``q'' + (mean + cos(Ω t) amplitude) q = 0`` (C).

The same commutator-free Magnus step and the same frozen-flow series as
:func:`stabmap.numerics.floquet.propagate` and
:func:`stabmap.numerics.floquet.frozen_flow`, written in C
(``_floquet_kernel.c``, built by ``pip install`` as an optional setuptools
extension) as one loop over the steps of a group of points on small scratch
arrays instead of batched numpy calls.  The numpy route spends most of its
time in per-call overhead (a few hundred 3 x 3 products per call, a dozen
calls per step); compiled, the work per step is its arithmetic alone: about
``2 (7 m^3) + 2 (2m)^3`` multiply-adds (the two frozen flows' series and the
two ``2m x 2m`` products with the fundamental matrix), 810 for ``m = 3``.

The operations per point are those of the numpy route in the same order, but
not bitwise the same (numpy's batched products sum in their own order): the
two agree to round-off (tests/unit/test_floquet_kernel.py).  Each point's
arithmetic depends on that point alone, so results do not depend on the batch.

The same library does the rest of a point's Floquet arithmetic that numpy
spent its per-matrix overhead on: the monodromy block from the half-period
map (:func:`monodromy_blocks`, an LU inverse) and its eigenvalues
(:func:`eigenvalues`, Francis QR), used by :mod:`stabmap.numerics.floquet`
on the compiled route; all of it with Richardson's estimate in one call
(:func:`floquet_even`), and with the step doublings of the points whose
estimate is too large (:func:`floquet_refined`).  What the same library does
around the integration, numpy's arithmetic bitwise (the pulsating beam's
loads, the step counts, the roots' sorting, multipliers and classification),
is in :mod:`stabmap.numerics.floquet_arithmetic`.

The library is loaded with :mod:`ctypes` on first use (0.4 ms), whose calls
release the GIL, so threads can share a batch.  Without it (no C compiler at
install, or with :data:`ENABLED` set to False, as the tests do to run both
routes) :mod:`stabmap.numerics.floquet` uses numpy throughout.
"""

from __future__ import annotations

import ctypes
import importlib.util
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from stabmap.numerics.threads import kernel_threads


# the built libraries' files, found without importing them (ctypes loads them)
def _library_file(name: str) -> str | None:
    spec = importlib.util.find_spec(f"stabmap.numerics.{name}")
    return spec.origin if spec is not None else None


_LIBRARY_FILE = _library_file("_floquet_kernel")
# the same source built for AVX2 (x86-64 only), used where the processor has it
_AVX2_LIBRARY_FILE = _library_file("_floquet_kernel_avx2")

AVAILABLE = _LIBRARY_FILE is not None
"""Whether the compiled kernel was built (``pip install`` with a C compiler)."""

ENABLED = AVAILABLE
"""Use the compiled kernel when available (tests set it False to run numpy)."""

_library: ctypes.CDLL | None = None
_load_lock = threading.Lock()
_POINTER = ctypes.c_void_p


def _load() -> ctypes.CDLL:
    """The kernel's library (the AVX2 build where the processor has it), loaded once."""
    global _library
    with _load_lock:
        if _library is None:
            if _LIBRARY_FILE is None:
                raise RuntimeError("the compiled Floquet kernel was not built "
                                   "(reinstall with a C compiler: make install)")
            library = ctypes.CDLL(_LIBRARY_FILE)
            if _AVX2_LIBRARY_FILE is not None and library.stabmap_cpu_has_avx2():
                library = ctypes.CDLL(_AVX2_LIBRARY_FILE)
            function = library.stabmap_half_period_maps
            function.restype = ctypes.c_int
            function.argtypes = [ctypes.c_int64, ctypes.c_int64, *[_POINTER] * 9,
                                 ctypes.c_int64, ctypes.c_double, _POINTER]
            library.stabmap_lanes.restype = ctypes.c_int
            blocks = library.stabmap_monodromy_blocks
            blocks.restype = ctypes.c_int
            blocks.argtypes = [ctypes.c_int64, ctypes.c_int64, _POINTER, _POINTER]
            roots = library.stabmap_eigenvalues
            roots.restype = ctypes.c_int64
            roots.argtypes = [ctypes.c_int64, ctypes.c_int64, _POINTER, _POINTER]
            classify = library.stabmap_classify
            classify.restype = None
            classify.argtypes = [ctypes.c_int64, ctypes.c_int64, *[_POINTER] * 5,
                                 ctypes.c_double, *[_POINTER] * 5]
            system = library.stabmap_pulsating_system
            system.restype = ctypes.c_int
            system.argtypes = [ctypes.c_int64, ctypes.c_int64, *[_POINTER] * 9, ctypes.c_double,
                               *[_POINTER] * 4]
            roots = library.stabmap_classify_roots
            roots.restype = ctypes.c_int
            roots.argtypes = [ctypes.c_int64, ctypes.c_int64, _POINTER, _POINTER,
                              ctypes.c_double, *[_POINTER] * 5]
            finish = library.stabmap_finish
            finish.restype = None
            finish.argtypes = [ctypes.c_int64, ctypes.c_int64, _POINTER, ctypes.c_int64,
                               *[_POINTER] * 4]
            ladder = library.stabmap_half_period_steps
            ladder.restype = None
            ladder.argtypes = [ctypes.c_int64, _POINTER, _POINTER, *[ctypes.c_double] * 5,
                               _POINTER]
            sines = library.stabmap_sine_ratio
            sines.restype = None
            sines.argtypes = [ctypes.c_int64, ctypes.c_int64, *[_POINTER] * 3]
            fused = library.stabmap_floquet_even
            fused.restype = ctypes.c_int64
            fused.argtypes = [ctypes.c_int64, ctypes.c_int64, *[_POINTER] * 10,
                              ctypes.c_int64, ctypes.c_double, ctypes.c_int64,
                              *[_POINTER] * 5]
            refined = library.stabmap_floquet_refined
            refined.restype = ctypes.c_int64
            refined.argtypes = [ctypes.c_int64, ctypes.c_int64, *[_POINTER] * 10,
                                ctypes.c_int64, ctypes.c_double, ctypes.c_int64,
                                ctypes.c_double, ctypes.c_int64, ctypes.c_double,
                                *[_POINTER] * 7]
            _library = library
        return _library


def library_file() -> str:
    """The file of the library in use (the AVX2 build or the portable one)."""
    return str(_load()._name)


def lanes() -> int:
    """Points the kernel integrates side by side (its group size)."""
    return int(_load().stabmap_lanes())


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
        If the kernel was not built (callers check :data:`AVAILABLE`).
    """
    library = _load()
    kernel = library.stabmap_half_period_maps
    batch = _Batch(mean, amplitude, frequency, span, steps, nodes, weights, coefficients)
    n, m = batch.n, batch.m
    maps = np.empty((n, 2 * m, 2 * m))

    def run(piece: np.ndarray) -> int:
        # each point's map is written to its own row of maps: no reordering
        return int(kernel(piece.size, m, piece.ctypes.data, *batch.pointers(batch.steps),
                          float(scaled_norm), maps.ctypes.data))

    if any(batch.run(run)):
        raise MemoryError("half_period_maps: the kernel could not allocate its scratch arrays")
    return maps


def _coarse_steps(coarse_steps: np.ndarray, n: int, caller: str) -> np.ndarray:
    """``coarse_steps`` as the kernel reads it: int64, shape (n,), each at least 1."""
    coarse_steps = np.ascontiguousarray(coarse_steps, dtype=np.int64)
    if coarse_steps.shape != (n,) or (n and int(coarse_steps.min()) < 1):
        raise ValueError(f"{caller}: coarse_steps (n,), at least 1, expected")
    return coarse_steps


def floquet_even(mean: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray,
                 span: np.ndarray, steps: np.ndarray, coarse_steps: np.ndarray,
                 coarse_block: np.ndarray | None, nodes: tuple[float, float],
                 weights: tuple[float, float], coefficients: np.ndarray,
                 scaled_norm: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Monodromy blocks, Richardson estimate and eigenvalues in one compiled call.

    The arithmetic of :func:`stabmap.numerics.floquet.floquet_even` on the
    compiled route, which called :func:`half_period_maps`,
    :func:`monodromy_blocks` (fine and coarse) and :func:`eigenvalues` with
    numpy's elementwise extrapolation between them: the same operations in
    the same order (bitwise the same results), with the GIL released for all
    of them instead of five short calls with numpy holding it in between.

    Parameters
    ----------
    mean, amplitude, frequency, span, steps, nodes, weights, coefficients, scaled_norm
        As :func:`half_period_maps` (``span`` the half period).
    coarse_steps
        Steps of the coarse integration, shape (n,), at least 1.
    coarse_block
        ``M11`` at ``coarse_steps`` when the caller has it, shape (n, m, m):
        the coarse integration is then skipped; None to integrate it.

    Returns
    -------
    block, error, z
        The unextrapolated ``M11`` at ``steps``, shape (n, m, m); the
        estimate ``max |M_h - M_2h| / (2^4 - 1)``, shape (n,); the
        eigenvalues of the extrapolated ``M_h + (M_h - M_2h) / (2^4 - 1)``,
        shape (n, m), complex, unsorted (NaN where QR did not converge).
    """
    library = _load()
    kernel = library.stabmap_floquet_even
    batch = _Batch(mean, amplitude, frequency, span, steps, nodes, weights, coefficients)
    n, m = batch.n, batch.m
    coarse_steps = _coarse_steps(coarse_steps, n, "floquet_even")
    if coarse_block is None:
        coarse = np.empty((n, m, m))
    else:
        coarse = np.array(coarse_block, dtype=np.float64, order="C")  # a copy: never written
        if coarse.shape != (n, m, m):
            raise ValueError("floquet_even: coarse_block (n, m, m) expected")
    maps = np.empty((n, 2 * m, 2 * m))
    block = np.empty((n, m, m))
    error = np.empty(n)
    values = np.empty((n, m), dtype=np.complex128)
    # after the fine steps' pointer: the coarse steps (the C signature's order)
    pointers = batch.pointers(batch.steps)

    def run(piece: np.ndarray) -> int:
        return int(kernel(piece.size, m, piece.ctypes.data, *pointers[:5],
                          coarse_steps.ctypes.data, *pointers[5:], float(scaled_norm),
                          int(coarse_block is not None), maps.ctypes.data, block.ctypes.data,
                          coarse.ctypes.data, error.ctypes.data, values.ctypes.data))

    if any(code < 0 for code in batch.run(run)):
        raise MemoryError("floquet_even: the kernel could not allocate its scratch arrays")
    return block, error, values


DECISION_MARGIN = 1e-12
"""Relative band around the retry threshold left to numpy by :func:`floquet_refined`.

numpy's ``abs`` of a complex root and C's ``hypot`` agree to a few ulps
(2e-16 relative each), so outside this band both decide alike."""


def floquet_refined(mean: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray,
                    span: np.ndarray, steps: np.ndarray, coarse_steps: np.ndarray,
                    nodes: tuple[float, float], weights: tuple[float, float],
                    coefficients: np.ndarray, scaled_norm: float, refinements: int,
                    max_z_error: float, max_steps: int
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                               np.ndarray]:
    """:func:`floquet_even` and its step doublings in one compiled call.

    A point is redone with twice the steps while ``2 steps <= max_steps`` and
    not ``error <= max_z_error (1 + max|Z|)``, at most ``refinements`` times,
    each retry with the last fine block as its coarse one: the loop of
    :func:`stabmap.numerics.floquet.floquet_even_refined`, the same
    arithmetic per point (bitwise its calls one by one), without returning to
    Python between rounds.  Where the error lies within
    :data:`DECISION_MARGIN` of the threshold (C's ``hypot`` is not numpy's
    ``abs`` to the last bit) or a root is not finite, the point is left
    ``pending`` for the caller to decide with numpy.

    Parameters
    ----------
    mean, amplitude, frequency, span, steps, coarse_steps, nodes, weights, coefficients, scaled_norm
        As :func:`floquet_even` (no coarse block: the first coarse
        integration is done here).
    refinements, max_z_error, max_steps
        The retry rule (:class:`stabmap.models.beam_thrust.pulsating_options.PulsatingOptions`).

    Returns
    -------
    block, error, z, steps, rounds, pending
        As :func:`floquet_even` at each point's last steps; ``steps`` those
        last steps, ``rounds`` the retries done (int64), ``pending`` True
        where the caller has to decide the next round, shape (n,) each.
    """
    library = _load()
    kernel = library.stabmap_floquet_refined
    batch = _Batch(mean, amplitude, frequency, span, steps, nodes, weights, coefficients)
    n, m = batch.n, batch.m
    coarse_steps = _coarse_steps(coarse_steps, n, "floquet_refined")
    final_steps = np.array(batch.steps, dtype=np.int64)  # a copy, written by the kernel
    rounds = np.zeros(n, dtype=np.int64)
    pending = np.zeros(n, dtype=np.int8)
    coarse = np.empty((n, m, m))
    maps = np.empty((n, 2 * m, 2 * m))
    block = np.empty((n, m, m))
    error = np.empty(n)
    values = np.empty((n, m), dtype=np.complex128)
    pointers = batch.pointers(final_steps)

    def run(piece: np.ndarray) -> int:
        # each point's arrays are its own rows: pieces never share a point
        return int(kernel(piece.size, m, piece.ctypes.data, *pointers[:5],
                          coarse_steps.ctypes.data, *pointers[5:], float(scaled_norm),
                          int(refinements), float(max_z_error), int(max_steps),
                          float(DECISION_MARGIN), rounds.ctypes.data, pending.ctypes.data,
                          maps.ctypes.data, block.ctypes.data, coarse.ctypes.data,
                          error.ctypes.data, values.ctypes.data))

    # the threads' pieces are cut by the first steps (batch.steps)
    if any(code < 0 for code in batch.run(run)):
        raise MemoryError("floquet_refined: the kernel could not allocate its scratch arrays")
    return block, error, values, final_steps, rounds, pending.astype(bool)


class _Batch:
    """The checked, contiguous inputs of a kernel call and its split over threads."""

    def __init__(self, mean: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray,
                 span: np.ndarray, steps: np.ndarray, nodes: tuple[float, float],
                 weights: tuple[float, float], coefficients: np.ndarray):
        self.mean = np.ascontiguousarray(mean, dtype=np.float64)
        self.amplitude = np.ascontiguousarray(amplitude, dtype=np.float64)
        self.frequency = np.ascontiguousarray(frequency, dtype=np.float64)
        self.span = np.ascontiguousarray(span, dtype=np.float64)
        self.steps = np.ascontiguousarray(steps, dtype=np.int64)
        self.n, self.m = self.mean.shape[0], self.mean.shape[-1]
        n = self.n
        if self.amplitude.shape != self.mean.shape or not (
                self.frequency.shape == self.span.shape == self.steps.shape == (n,)):
            raise ValueError("half_period_maps: mean, amplitude (n, m, m) and frequency, span, "
                             "steps (n,) expected")
        if n and int(self.steps.min()) < 1:
            raise ValueError("half_period_maps: steps must be at least 1")
        self.nodes = np.ascontiguousarray(nodes, dtype=np.float64)
        self.weights = np.ascontiguousarray(weights, dtype=np.float64)
        self.coefficients = np.ascontiguousarray(coefficients, dtype=np.float64)

    def pointers(self, steps: np.ndarray) -> list[int]:
        """mean, amplitude, frequency, span, steps, nodes, weights, coefficients, blocks."""
        return [self.mean.ctypes.data, self.amplitude.ctypes.data, self.frequency.ctypes.data,
                self.span.ctypes.data, steps.ctypes.data, self.nodes.ctypes.data,
                self.weights.ctypes.data, self.coefficients.ctypes.data,
                self.coefficients.shape[0] // 2]

    def run(self, call: Callable[[np.ndarray], int]) -> list[int]:
        """``call(order piece)`` on each thread's share of the points; the return codes."""
        group_size = int(_load().stabmap_lanes())
        n = self.n
        # lanes of a group run as many steps as the longest: group like counts
        order = np.argsort(self.steps, kind="stable").astype(np.int64, copy=False)
        # with threads, group g goes to thread g mod threads (similar loads)
        threads = min(kernel_threads(), -(-n // (4 * group_size)))
        if threads <= 1:
            return [call(order)]
        group = np.arange(n) // group_size % threads
        return list(_pool(threads).map(call, [order[group == t] for t in range(threads)]))


def monodromy_blocks(half_period_maps: np.ndarray) -> np.ndarray:
    """``M11`` of ``M = S W^-1 S W`` for every ``W``, compiled.

    The same as :func:`stabmap.numerics.floquet.monodromy_block` (there with
    numpy's batched inverse, whose per-matrix overhead was 1.6 us per 6 x 6
    map): ``W^-1`` by LU with partial pivoting, then ``X11 W11 - X12 W21``.

    Parameters
    ----------
    half_period_maps
        ``W = Phi(T/2)``, shape (n, 2m, 2m).

    Returns
    -------
    numpy.ndarray
        Shape (n, m, m).
    """
    maps = np.ascontiguousarray(half_period_maps, dtype=np.float64)
    n, size = maps.shape[0], maps.shape[-1]
    m = size // 2
    blocks = np.empty((n, m, m))
    if _load().stabmap_monodromy_blocks(n, m, maps.ctypes.data, blocks.ctypes.data):
        raise MemoryError("monodromy_blocks: could not allocate the scratch arrays")
    return blocks


def eigenvalues(matrices: np.ndarray) -> np.ndarray:
    """Eigenvalues of real square matrices, compiled (numpy's ``eigvals`` replaced).

    Balancing, Hessenberg reduction and Francis double-shift QR (EISPACK
    ``balanc``, ``elmhes``, ``hqr``; Wilkinson & Reinsch 1971), backward
    stable like LAPACK's ``geev`` that :func:`numpy.linalg.eigvals` calls,
    without its per-matrix overhead (1.1 us per 3 x 3 matrix there).

    Parameters
    ----------
    matrices
        Shape (n, m, m), real.

    Returns
    -------
    numpy.ndarray
        Shape (n, m), complex, in the order of the QR deflation (complex pairs
        with the positive imaginary part first, as LAPACK's); NaN where the
        iteration did not converge (30 sweeps per root), where ``eigvals``
        would raise.
    """
    blocks = np.ascontiguousarray(matrices, dtype=np.float64)
    n, m = blocks.shape[0], blocks.shape[-1]
    values = np.empty((n, m), dtype=np.complex128)
    if _load().stabmap_eigenvalues(n, m, blocks.ctypes.data, values.ctypes.data) < 0:
        raise MemoryError("eigenvalues: could not allocate the scratch arrays")
    return values


_pools: dict[int, ThreadPoolExecutor] = {}


def _pool(threads: int) -> ThreadPoolExecutor:
    """A thread pool of ``threads`` workers, made once per process."""
    if threads not in _pools:
        _pools[threads] = ThreadPoolExecutor(max_workers=threads)
    return _pools[threads]
