"""Batched Floquet analysis of undamped second-order periodic systems.

The systems are ``q'' + P(t) q = 0`` with ``P`` periodic of period ``T`` (one
``T`` per point of a batch), written in first-order form ``x' = A(t) x`` with
``x = (q, q')`` and ``A = [[0, I], [-P, 0]]``.  Everything is numpy over the
leading (point) axis; nothing here knows about vehicles.

Integrator
----------
Fourth-order commutator-free Magnus method (Blanes & Moan 2006) on
Gauss-Legendre nodes.  Each of its two exponentials has the form
``exp(s [[0, I], [-Q, 0]])``, the *exact* flow of a frozen stiffness ``Q``:

    exp(s A_Q) = [[C(X), s S(X)], [-(1/s) X S(X), C(X)]],  X = s^2 Q,
    C(X) = cos(sqrt X) = sum_k (-X)^k / (2k)!,
    S(X) = sin(sqrt X)/sqrt X = sum_k (-X)^k / (2k + 1)!,

evaluated by truncated power series (only ``m x m`` matrix products).  The
method is exact for constant ``P``, so its error comes only from the time
variation of ``P`` and the step is not limited by the oscillation frequency
beyond ``s ||Q||^(1/2) <= 1``, which keeps the series at machine precision.

Half-period symmetry
--------------------
If ``P`` is even, ``P(-t) = P(t)``, then with ``S = diag(I, -I)`` the
fundamental matrix satisfies ``Phi(-t) = S Phi(t) S`` and the monodromy is
``M = S W^-1 S W`` with ``W = Phi(T/2)``: half the integration.  Moreover
``S M S = M^-1``, so ``M + M^-1 = 2 diag(M11, M22)``: the numbers
``Z = (rho + 1/rho)/2 = cos 2 pi alpha`` (Beal 1965, Eq. 31) are exactly the
``m`` eigenvalues of the upper-left block ``M11``.

References
----------
S. Blanes, P. C. Moan, "Fourth- and sixth-order commutator-free Magnus
integrators for linear and non-linear dynamical systems", Appl. Numer. Math.
56 (2006) 1519-1537.
T. R. Beal, "Dynamic stability of a flexible missile under constant and
pulsating thrusts", AIAA J. 3 (1965), Part II, Eqs. (26)-(40).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from math import factorial, sqrt

import numpy as np

from stabmap.numerics import floquet_arithmetic, floquet_kernel
from stabmap.numerics.threads import single_thread

Stiffness = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""``stiffness(t, index) -> P``: times (k,), point indices (k,) -> (k, m, m)."""

# Gauss-Legendre nodes on [0, 1] and the commutator-free weights (Blanes & Moan
# 2006, Eq. (43)); the exponential with weights (ALPHA_1, ALPHA_2) acts second.
_GAUSS_NODES = (0.5 - sqrt(3.0) / 6.0, 0.5 + sqrt(3.0) / 6.0)
_ALPHA_1 = (3.0 - 2.0 * sqrt(3.0)) / 12.0
_ALPHA_2 = (3.0 + 2.0 * sqrt(3.0)) / 12.0

# Series terms for C and S: with ||X|| <= 1, 1/(2*10)! ~ 4e-19 is below eps.
_SERIES_TERMS = 10
# After scaling ||X|| <= 1/4: 8 terms leave (1/4)^8/16! ~ 7e-19.  One fixed
# count for every point keeps each point's arithmetic independent of its batch.
_SCALED_NORM = 0.25
_SCALED_TERMS = 8
_COS_COEFFICIENTS = [(-1.0) ** k / factorial(2 * k) for k in range(_SERIES_TERMS)]
_SIN_COEFFICIENTS = [(-1.0) ** k / factorial(2 * k + 1) for k in range(_SERIES_TERMS)]
# Paterson-Stockmeyer blocks B_j (quadratic in X) of the two series, stacked:
# rows 0..2 cosine blocks, rows 3..5 sine blocks.
_QUADRATIC_COEFFICIENTS = np.zeros((2, 9))
_QUADRATIC_COEFFICIENTS[0, :_SCALED_TERMS] = _COS_COEFFICIENTS[:_SCALED_TERMS]
_QUADRATIC_COEFFICIENTS[1, :_SCALED_TERMS] = _SIN_COEFFICIENTS[:_SCALED_TERMS]
_QUADRATIC_COEFFICIENTS = _QUADRATIC_COEFFICIENTS.reshape(6, 3)

ORDER = 4
"""Order of the commutator-free Magnus integrator."""

# Batches smaller than this integrate the Richardson pair in one step loop.
_FUSE_BELOW = 1024


@dataclass(frozen=True)
class FloquetResult:
    """Floquet characteristics of a batch of periodic systems.

    Attributes
    ----------
    z
        ``Z = cos 2 pi alpha = (rho + 1/rho)/2``, shape (n, m), complex
        (Beal 1965, Eq. 31); for a stable system all are real in [-1, 1].
    multipliers
        Floquet multipliers ``rho = Z +- (Z^2 - 1)^(1/2)``, shape (n, 2m).
    growth_rate
        ``max ln|rho| / T`` [per unit time of the system], shape (n,).
    z_error
        Estimated absolute error of ``z`` (step doubling), shape (n,); NaN
        when no estimate was requested.
    period
        Period ``T`` of each point, shape (n,).
    steps
        Integration steps used over the integrated span, shape (n,).
    block
        The unextrapolated ``M11`` at ``steps``, shape (n, m, m): the coarse
        block of a rerun with twice the steps (``floquet_even(coarse_block=)``).
    """

    z: np.ndarray
    multipliers: np.ndarray
    growth_rate: np.ndarray
    z_error: np.ndarray
    period: np.ndarray
    steps: np.ndarray
    block: np.ndarray | None = None


class CosineStiffness:
    """Stiffness ``P(t) = mean + cos(frequency t) amplitude`` of a batch.

    Callable as :data:`Stiffness`; :meth:`subset` gives the stiffness of some
    of the points, so that the integrator indexes the matrices once per group
    of equal step counts instead of once per step.

    Parameters
    ----------
    mean, amplitude
        Matrices, shape (n, m, m).
    frequency
        Angular frequency of the modulation [rad per unit time], shape (n,).
    """

    def __init__(self, mean: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray):
        self.mean = np.asarray(mean, dtype=float)
        self.amplitude = np.asarray(amplitude, dtype=float)
        self.frequency = np.asarray(frequency, dtype=float)

    def __call__(self, t: np.ndarray, index: np.ndarray | None = None) -> np.ndarray:
        if index is None:
            return self.mean + np.cos(self.frequency * t)[:, None, None] * self.amplitude
        return self.subset(index)(t)

    def subset(self, index: np.ndarray) -> CosineStiffness:
        """The stiffness of the points ``index``."""
        return CosineStiffness(self.mean[index], self.amplitude[index], self.frequency[index])

    def head(self, count: int, t: np.ndarray) -> np.ndarray:
        """``P(t)`` of the first ``count`` points (views, no copies of the matrices)."""
        return (self.mean[:count]
                + np.cos(self.frequency[:count] * t)[:, None, None] * self.amplitude[:count])


def cosine_stiffness(mean: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray
                     ) -> CosineStiffness:
    """Stiffness ``P(t) = mean + cos(frequency t) amplitude`` (see :class:`CosineStiffness`)."""
    return CosineStiffness(mean, amplitude, frequency)


def frozen_flow(step: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """Exact flow ``exp(step [[0, I], [-Q, 0]])`` of ``q'' + Q q = 0``.

    Parameters
    ----------
    step
        Time step per point, shape (k,).
    stiffness
        Frozen stiffness ``Q``, shape (k, m, m).

    Returns
    -------
    numpy.ndarray
        The 2m x 2m propagator, shape (k, 2m, 2m).

    Notes
    -----
    Scaling and squaring per point: the step is halved ``s`` times until
    ``||X||_inf <= 1/4`` and the flow squared ``s`` times (``exp(2A) =
    exp(A)^2``).  ``C(X)`` and ``S(X)`` are then 8-term series (remainder
    ``(1/4)^8 / 16! ~ 7e-19``), evaluated Paterson-Stockmeyer style in
    ``Y = X^3``: ``p(X) = B0(X) + Y (B1(X) + Y B2(X))`` with quadratic
    ``B_j``, both series stacked, i.e. 2 + 2 + 1 batched matrix products.
    The same term count for every point keeps each point's arithmetic
    independent of the rest of the batch.
    """
    k, m, _ = stiffness.shape
    x = (step * step)[:, None, None] * stiffness
    # scaling and squaring, per point: halve the step s times until
    # ||X|| <= 1/4 (each halving divides X by 4), square the flow s times
    norm = np.abs(x).sum(axis=-1).max(axis=-1)  # infinity norm
    if norm.max(initial=0.0) > _SCALED_NORM:
        with np.errstate(divide="ignore"):
            squarings = np.ceil(np.log(norm / _SCALED_NORM) / np.log(4.0))
        squarings = np.where(squarings > 0.0, squarings, 0.0).astype(int)
        scale = 0.5**squarings
        step = step * scale
        x = x * (scale * scale)[:, None, None]
        most = int(squarings.max())
    else:
        most = 0
    blocks = _QUADRATIC_COEFFICIENTS.shape[0] // 2
    powers = np.empty((3, k, m, m))
    powers[0] = np.eye(m)
    powers[1] = x
    powers[2] = x @ x
    quadratics = np.tensordot(_QUADRATIC_COEFFICIENTS, powers, axes=1)
    cube = powers[2] @ x
    both = quadratics.reshape(2, blocks, k, m, m)
    result = both[:, -1]
    for j in range(blocks - 2, -1, -1):
        result = both[:, j] + cube[None] @ result
    cos_x, sin_x = result[0], result[1]
    flow = np.empty((k, 2 * m, 2 * m))
    flow[:, :m, :m] = cos_x
    flow[:, m:, m:] = cos_x
    flow[:, :m, m:] = step[:, None, None] * sin_x
    flow[:, m:, :m] = -(x @ sin_x) / step[:, None, None]
    for level in range(most):
        again = np.nonzero(squarings > level)[0]
        flow[again] = flow[again] @ flow[again]
    return flow


def propagate(
    stiffness: Stiffness, index: np.ndarray, span: np.ndarray, steps: np.ndarray | int
) -> np.ndarray:
    """Fundamental matrix ``Phi(span)`` of ``q'' + P(t) q = 0``, ``Phi(0) = I``.

    Parameters
    ----------
    stiffness
        ``stiffness(t, index)``, see :data:`Stiffness`.
    index
        Indices of the points to integrate, shape (k,).
    span
        End time per point, shape (k,).
    steps
        Number of equal steps per point, shape (k,) (or one for all).

    Returns
    -------
    numpy.ndarray
        Shape (k, 2m, 2m).

    Notes
    -----
    Fourth-order commutator-free Magnus step (Blanes & Moan 2006):
    ``x_{n+1} = exp(h(a1 A1 + a2 A2)) exp(h(a2 A1 + a1 A2)) x_n`` with
    ``A_i = A(t_n + c_i h)`` at the Gauss nodes.  Since ``a1 + a2 = 1/2``
    each exponent is ``(h/2) [[0, I], [-Q, 0]]`` with
    ``Q = 2 (a P1 + b P2)``, an exact frozen flow.

    Points are sorted by decreasing step count and step ``n`` advances the
    leading points that still need it (a contiguous prefix): the work is
    the sum of the step counts, the Python overhead that of the largest one,
    and each point's arithmetic is independent of the other points of the
    batch (results do not depend on how a sweep is chunked).
    """
    index = np.asarray(index)
    span = np.asarray(span, dtype=float)
    steps = np.broadcast_to(np.asarray(steps, dtype=int), span.shape)
    if isinstance(stiffness, CosineStiffness) and floquet_kernel.ENABLED and span.size:
        # the same steps compiled, one loop per point (floquet_kernel)
        local = stiffness.subset(index)
        return floquet_kernel.half_period_maps(
            local.mean, local.amplitude, local.frequency, span, steps, _GAUSS_NODES,
            (_ALPHA_1, _ALPHA_2), _QUADRATIC_COEFFICIENTS, _SCALED_NORM)
    order = np.argsort(-steps, kind="stable")
    sorted_steps = steps[order]
    h = span[order] / sorted_steps
    half = 0.5 * h
    if isinstance(stiffness, CosineStiffness):
        local = stiffness.subset(index[order])

        def frozen_pair(t0: np.ndarray, hk: np.ndarray, count: int) -> np.ndarray:
            # Q = 2 (a P1 + b P2) = mean + 2 (a c1 + b c2) amplitude, a + b = 1/2
            c1 = np.cos(local.frequency[:count] * (t0 + _GAUSS_NODES[0] * hk))
            c2 = np.cos(local.frequency[:count] * (t0 + _GAUSS_NODES[1] * hk))
            pair = np.empty((2 * count, *local.mean.shape[1:]))
            mean, amplitude = local.mean[:count], local.amplitude[:count]
            pair[:count] = mean + (2.0 * (_ALPHA_2 * c1 + _ALPHA_1 * c2))[:, None, None] * amplitude
            pair[count:] = mean + (2.0 * (_ALPHA_1 * c1 + _ALPHA_2 * c2))[:, None, None] * amplitude
            return pair
    else:
        sorted_index = index[order]

        def frozen_pair(t0: np.ndarray, hk: np.ndarray, count: int) -> np.ndarray:
            p1 = stiffness(t0 + _GAUSS_NODES[0] * hk, sorted_index[:count])
            p2 = stiffness(t0 + _GAUSS_NODES[1] * hk, sorted_index[:count])
            return 2.0 * np.concatenate([_ALPHA_2 * p1 + _ALPHA_1 * p2,
                                         _ALPHA_1 * p1 + _ALPHA_2 * p2])

    m = frozen_pair(np.zeros(1), np.zeros(1), 1).shape[-1] if span.size else 1
    fundamental = np.broadcast_to(np.eye(2 * m), (span.size, 2 * m, 2 * m)).copy()
    # active[n] = number of points with more than n steps (a prefix)
    descending = -sorted_steps
    for n in range(int(sorted_steps[0]) if span.size else 0):
        count = int(np.searchsorted(descending, -n, side="left"))
        hk, half_k = h[:count], half[:count]
        # both exponentials in one batched call (half the Python overhead)
        flows = frozen_flow(np.concatenate([half_k, half_k]), frozen_pair(n * hk, hk, count))
        fundamental[:count] = flows[count:] @ (flows[:count] @ fundamental[:count])
    result = np.empty_like(fundamental)
    result[order] = fundamental
    return result


def monodromy_block(half_period_map: np.ndarray) -> np.ndarray:
    """Upper-left block ``M11`` of the monodromy from the half-period map.

    Parameters
    ----------
    half_period_map
        ``W = Phi(T/2)`` of an even system, shape (n, 2m, 2m).

    Returns
    -------
    numpy.ndarray
        ``M11`` with ``M = S W^-1 S W``, shape (n, m, m); its eigenvalues are
        the ``Z = cos 2 pi alpha`` of the system.
    """
    if floquet_kernel.ENABLED and half_period_map.shape[0]:
        # the same arithmetic compiled (numpy's batched inverse costs 1.6 us a map)
        return floquet_kernel.monodromy_blocks(half_period_map)
    m = half_period_map.shape[-1] // 2
    inverse = np.linalg.inv(half_period_map)
    # (S W^-1 S)_11 = X11, (S W^-1 S)_12 = -X12
    return inverse[:, :m, :m] @ half_period_map[:, :m, :m] - (
        inverse[:, :m, m:] @ half_period_map[:, m:, :m]
    )


def multipliers_from_z(z: np.ndarray) -> np.ndarray:
    """Floquet multipliers ``rho = Z +- (Z^2 - 1)^(1/2)`` (Beal Eqs. 32-33).

    Parameters
    ----------
    z
        Shape (n, m), complex.

    Returns
    -------
    numpy.ndarray
        Shape (n, 2m): the larger-modulus root of each pair first, then
        its reciprocal.
    """
    z = np.asarray(z, dtype=complex)
    root = np.sqrt(z * z - 1.0)
    plus, minus = z + root, z - root
    larger = np.where(np.abs(plus) >= np.abs(minus), plus, minus)
    return np.concatenate([larger, 1.0 / larger], axis=-1)


def growth_rate_from_z(z: np.ndarray, period: np.ndarray) -> np.ndarray:
    """Largest Floquet exponent real part, ``max ln|rho| / T``.

    Parameters
    ----------
    z
        Shape (n, m), complex.
    period
        Shape (n,).

    Returns
    -------
    numpy.ndarray
        Shape (n,) [per unit time]; 0 for a neutrally stable system.
    """
    return _growth_rate(multipliers_from_z(z), period)


def _growth_rate(multipliers: np.ndarray, period: np.ndarray) -> np.ndarray:
    """``max ln|rho| / T`` from the multipliers (:func:`growth_rate_from_z`)."""
    return np.log(np.abs(multipliers).max(axis=-1)) / period


def floquet_even(
    stiffness: Stiffness,
    period: np.ndarray,
    steps: np.ndarray,
    extrapolate: bool = True,
    coarse_block: np.ndarray | None = None,
) -> FloquetResult:
    """Floquet characteristics of even periodic ``q'' + P(t) q = 0``, batched.

    Parameters
    ----------
    stiffness
        ``stiffness(t, index) -> P``, (k, m, m); ``P`` even and periodic in t
        with the period of each point.
    period
        Period ``T`` per point, shape (n,).
    steps
        Integration steps over the half period per point, shape (n,), even.
    extrapolate
        Also integrate with half the steps, estimate the error of ``M11`` by
        Richardson's formula ``|M_h - M_2h| / (2^4 - 1)`` and return the
        extrapolated ``(16 M_h - M_2h) / 15`` (costs 50 % more).
    coarse_block
        ``M11`` at ``steps // 2`` when the caller has it (the ``block`` of an
        earlier result at half these steps): the coarse integration is then
        skipped.  Per point the same arithmetic as integrating it again, so the
        result is bitwise that of a call without it.

    Returns
    -------
    FloquetResult

    Notes
    -----
    ``M = S W^-1 S W`` with ``W = Phi(T/2)`` (module notes) and ``Z`` the
    eigenvalues of ``M11``.  The commutator-free Magnus step is symmetric, so
    its global error expands in even powers ``c4 h^4 + c6 h^6 + ...`` and the
    extrapolation is of order 6 (checked in tests/unit/test_floquet.py).  The
    estimate ``z_error`` is that of the *unextrapolated* ``M_h`` in the max
    norm: an upper bound of the returned error with a margin of about
    ``(h c6 / c4)^2`` , which bounds the eigenvalue error of well-separated
    roots (Bauer-Fike, up to the eigenvector condition number).
    """
    period = np.asarray(period, dtype=float)
    steps = np.broadcast_to(np.asarray(steps, dtype=int), period.shape)
    n = period.shape[0]
    block_error = np.full(n, np.nan)
    # BLAS/LAPACK threads only add overhead on many tiny matrices
    with single_thread():
        index = np.arange(n)
        half_period = 0.5 * period
        coarse_steps = np.maximum(steps // 2, 1)
        fused = bool(extrapolate and n and floquet_kernel.ENABLED
                     and isinstance(stiffness, CosineStiffness))
        if fused:
            # the whole arithmetic below in one compiled call, GIL released
            # throughout (bitwise the calls one by one: same operations, order)
            assert isinstance(stiffness, CosineStiffness)
            unextrapolated, block_error, z = floquet_kernel.floquet_even(
                stiffness.mean, stiffness.amplitude, stiffness.frequency, half_period, steps,
                coarse_steps, coarse_block, _GAUSS_NODES, (_ALPHA_1, _ALPHA_2),
                _QUADRATIC_COEFFICIENTS, _SCALED_NORM)
        elif extrapolate and coarse_block is not None:
            # the caller has M11 at half the steps already (a step doubling)
            block = monodromy_block(propagate(stiffness, index, half_period, steps))
            coarse = np.asarray(coarse_block, dtype=float)
        elif extrapolate and n < _FUSE_BELOW and not floquet_kernel.ENABLED:
            # small batches are overhead-bound: fine and coarse integrations
            # share one sweep of the step loop (same arithmetic per point)
            both = monodromy_block(propagate(
                stiffness, np.concatenate([index, index]),
                np.concatenate([half_period, half_period]),
                np.concatenate([steps, coarse_steps])))
            block, coarse = both[:n], both[n:]
        else:
            block = monodromy_block(propagate(stiffness, index, half_period, steps))
            if extrapolate:
                coarse = monodromy_block(propagate(stiffness, index, half_period, coarse_steps))
        if not fused:
            unextrapolated = block
            if extrapolate:
                difference = block - coarse
                block_error = np.abs(difference).max(axis=(-2, -1)) / (2.0**ORDER - 1.0)
                block = block + difference / (2.0**ORDER - 1.0)
            if floquet_kernel.ENABLED and n:
                # the same QR algorithm compiled (eigvals costs 1.1 us a 3 x 3 matrix)
                z = floquet_kernel.eigenvalues(block)
            else:
                # complex even when LAPACK finds every root real (it then returns floats)
                z = np.linalg.eigvals(block).astype(complex)
    return _result(z, block_error, period, steps, unextrapolated)


def _result(z: np.ndarray, z_error: np.ndarray, period: np.ndarray, steps: np.ndarray,
            block: np.ndarray) -> FloquetResult:
    """The :class:`FloquetResult` of unsorted roots ``z`` (row by row)."""
    if floquet_kernel.ENABLED and z.shape[0] and floquet_arithmetic.roots_are_numpys():
        # the same arithmetic compiled, GIL released (bitwise: checked once per process)
        z, multipliers, growth = floquet_arithmetic.finish(z, period)
    else:
        z, multipliers, growth = _sorted_roots_numpy(z, period)
    return FloquetResult(
        z=z,
        multipliers=multipliers,
        growth_rate=growth,
        z_error=z_error,
        period=period,
        steps=steps,
        block=block,
    )


def _sorted_roots_numpy(z: np.ndarray, period: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roots sorted by real part, their multipliers and ``max ln|rho| / T`` (numpy)."""
    # sort roots by real part so neighbouring points list them alike
    z = np.take_along_axis(z, np.argsort(z.real, axis=-1), axis=-1)
    multipliers = multipliers_from_z(z)
    return z, multipliers, _growth_rate(multipliers, period)


def floquet_even_refined(
    stiffness: CosineStiffness,
    period: np.ndarray,
    steps: np.ndarray,
    refinements: int,
    max_z_error: float,
    max_steps: int,
) -> FloquetResult:
    """:func:`floquet_even`, with the points whose error estimate is too large redone.

    A point is integrated again with twice its steps while its estimate is
    not ``z_error <= max_z_error (1 + max|Z|)`` (NaN counts as too large) and
    ``2 steps <= max_steps``, at most ``refinements`` times; each retry's
    coarse integration is the last fine one (``coarse_block``).  Each point on
    its own: its outcome never depends on the rest of the batch.

    Parameters
    ----------
    stiffness
        :func:`cosine_stiffness` of the batch (retries take its ``subset``).
    period, steps
        As :func:`floquet_even` (extrapolated).
    refinements
        Step doublings allowed per point.
    max_z_error
        Error estimate allowed relative to ``1 + max|Z|``.
    max_steps
        Largest step count a retry may use.

    Returns
    -------
    FloquetResult
        ``steps`` the last steps of each point.

    Notes
    -----
    On the compiled route the doublings are done in the same C call
    (:func:`stabmap.numerics.floquet_kernel.floquet_refined`), bitwise the
    calls one by one; points it leaves pending (an estimate within a relative
    1e-12 of the threshold, where C's ``hypot`` might decide otherwise than
    numpy's ``abs``) go on here with numpy's decision.
    """
    period = np.asarray(period, dtype=float)
    n = period.shape[0]
    steps = np.array(np.broadcast_to(np.asarray(steps, dtype=int), period.shape))
    left = np.full(n, refinements, dtype=np.int64)
    if n and floquet_kernel.ENABLED:
        # no BLAS in the call: no thread limit needed
        fine, error, roots, last, rounds, eligible = floquet_kernel.floquet_refined(
            stiffness.mean, stiffness.amplitude, stiffness.frequency, 0.5 * period, steps,
            np.maximum(steps // 2, 1), _GAUSS_NODES, (_ALPHA_1, _ALPHA_2),
            _QUADRATIC_COEFFICIENTS, _SCALED_NORM, refinements, max_z_error, max_steps)
        result = _result(roots, error, period, last, fine)
        left -= rounds
        eligible &= left > 0
    else:
        result = floquet_even(stiffness, period, steps)
        eligible = np.ones(n, dtype=bool)
    # the result's own fresh arrays, updated in place below (no other reference)
    z, z_error, growth, block = result.z, result.z_error, result.growth_rate, result.block
    multipliers, steps = result.multipliers, np.array(result.steps)
    assert block is not None  # floquet_even always returns it
    for _ in range(refinements if eligible.any() else 0):  # the kernel decided them all
        retry = np.nonzero(eligible
                           & ~(z_error <= max_z_error * (1.0 + np.abs(z).max(axis=-1)))
                           & (2 * steps <= max_steps))[0]
        if retry.size == 0:
            break
        steps[retry] *= 2
        # the retry's coarse integration (the old steps) is the last fine one
        again = floquet_even(stiffness.subset(retry), period[retry], steps[retry],
                             coarse_block=block[retry])
        z[retry], z_error[retry], growth[retry] = again.z, again.z_error, again.growth_rate
        multipliers[retry] = again.multipliers
        block = block.copy()
        block[retry] = again.block
        left[retry] -= 1
        eligible &= left > 0
    return FloquetResult(z=z, multipliers=multipliers, growth_rate=growth, z_error=z_error,
                         period=period, steps=steps, block=block)


def half_period_steps(
    period: np.ndarray,
    stiffness_norm: np.ndarray,
    steps_per_radian: float,
    minimum_steps: int,
    granularity: float = 2.0**0.125,
    limit: int = 2**40,
) -> np.ndarray:
    """Half-period step counts from the phase advanced by the fastest mode.

    Parameters
    ----------
    period
        Shape (n,).
    stiffness_norm
        Upper bound of ``||P(t)||`` over the period, shape (n,); its square
        root bounds the fastest natural frequency.
    steps_per_radian
        Steps per radian of phase of the fastest mode.
    minimum_steps
        At least this many steps per half period (time variation of P).
    granularity
        Counts are rounded up to even numbers on a geometric ladder with this
        ratio, so that a batch falls into few groups.
    limit
        Largest count returned as is.  A count above it, or one that cannot
        be computed (inf or NaN phase), is returned as the even number
        ``limit + 2 - limit % 2``, so ``steps > limit`` tells the caller
        which points exceed its step budget; the float count is clipped
        before the integer conversion, so it never wraps around (a count
        past 2^63 used to become negative: no step, identity monodromy).

    Returns
    -------
    numpy.ndarray
        int64, shape (n,), even.

    Notes
    -----
    :func:`frozen_flow` is exact for any step (scaling and squaring), so the
    step is limited by accuracy alone: the time variation of P (minimum
    steps per half period) and the coupling of that variation with the
    fastest mode (steps per radian; values below 1 are allowed).
    """
    if floquet_kernel.ENABLED and floquet_arithmetic.steps_are_numpys():
        # the same operations compiled (bitwise: checked once per process)
        period, stiffness_norm = np.broadcast_arrays(np.asarray(period, dtype=float),
                                                     np.asarray(stiffness_norm, dtype=float))
        return floquet_arithmetic.half_period_steps(
            period.ravel(), stiffness_norm.ravel(), steps_per_radian, minimum_steps,
            granularity, limit).reshape(period.shape)
    return _half_period_steps_numpy(period, stiffness_norm, steps_per_radian, minimum_steps,
                                    granularity, limit)


def _half_period_steps_numpy(period: np.ndarray, stiffness_norm: np.ndarray,
                             steps_per_radian: float, minimum_steps: int,
                             granularity: float = 2.0**0.125, limit: int = 2**40) -> np.ndarray:
    """:func:`half_period_steps` by numpy."""
    half = 0.5 * np.asarray(period, dtype=float)
    phase = half * np.sqrt(np.asarray(stiffness_norm, dtype=float))
    needed = np.maximum(steps_per_radian * phase, max(minimum_steps, 2))
    rung = np.ceil(np.log(needed) / np.log(granularity) - 1e-9)
    with np.errstate(over="ignore", invalid="ignore"):
        count = np.ceil(granularity**rung - 1e-9)
        count = 2.0 * np.ceil(count / 2.0)
    beyond = float(limit + 2 - limit % 2)
    count = np.where(np.isfinite(count) & (count <= limit), count, beyond)
    return count.astype(np.int64)
