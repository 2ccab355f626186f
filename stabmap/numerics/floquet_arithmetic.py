"""Compiled twins of the numpy arithmetic around the Floquet kernel (C, GIL-free).

What numpy did per pulsating batch before and after the integration of
:mod:`stabmap.numerics.floquet_kernel`, about 45 calls holding the GIL
around their loops, done by the same C library (``_floquet_kernel.c``) in
numpy's operations and order, so that threads share a batch: for the
pulsating beam's loads, the force shape ``sin(π σ ξ)/sin(π σ)``
(:func:`sine_ratio`) and the matrices ``F`` and ``γ G`` from their cached
parts with their norms (:func:`pulsating_system`); the step counts of
:func:`stabmap.numerics.floquet.half_period_steps` (:func:`half_period_steps`);
after the integration the sorted roots, multipliers and growth rates
(:func:`finish`) and the classification (:func:`classify_roots`,
:func:`classify`).  Each is bitwise numpy's where the processor's primitives
are numpy's (its fused complex product and modulus on x86-64 with FMA3,
libm's ``log`` and ``pow``): checked once per process by
:func:`roots_are_numpys` and :func:`steps_are_numpys`, numpy's own route kept
where they differ.  Split from :mod:`stabmap.numerics.floquet_kernel` (which
loads the library and integrates), bodies unchanged.
"""

from __future__ import annotations

import numpy as np

from stabmap.numerics.floquet_kernel import _load, _load_lock


def sine_ratio(ratio: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """``sin(π σ ξ) / sin(π σ)`` for every ratio σ and station ξ, compiled.

    The arithmetic of ``np.sin(np.pi * ratio[:, None] * xi) /
    np.sin(np.pi * ratio[:, None])`` (``(π σ) ξ``, libm's ``sin``, one
    division per entry), bitwise numpy's where numpy's ``sin`` is libm's (on
    x86-64 without AVX-512; elsewhere within an ulp), without its three
    temporary (n, q) arrays: the force shape of
    :func:`stabmap.models.beam_thrust.matrices.longitudinal_force_shape`, a
    new one for every probe point of the edge refinement (79 stations).

    Parameters
    ----------
    ratio
        σ, shape (n,).
    xi
        ξ, shape (q,).

    Returns
    -------
    numpy.ndarray
        Shape (n, q); inf/nan where ``sin(π σ)`` is 0, as numpy's.
    """
    ratio = np.ascontiguousarray(ratio, dtype=np.float64)
    xi = np.ascontiguousarray(xi, dtype=np.float64)
    if ratio.ndim != 1 or xi.ndim != 1:
        raise ValueError("sine_ratio: ratio (n,) and xi (q,) expected")
    out = np.empty((ratio.shape[0], xi.shape[0]))
    _load().stabmap_sine_ratio(ratio.shape[0], xi.shape[0], ratio.ctypes.data, xi.ctypes.data,
                               out.ctypes.data)
    return out


def pulsating_system(base: np.ndarray, axial: np.ndarray, control: np.ndarray,
                     control_index: np.ndarray, loads: np.ndarray, loads_index: np.ndarray,
                     thrust: np.ndarray, gain: np.ndarray, ratio: np.ndarray,
                     divisor: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The pulsating beam's ``F`` and ``γ G`` from their cached parts, compiled.

    The arithmetic of
    :func:`stabmap.models.beam_thrust.matrices.constant_thrust_matrix` and of
    ``ratio * pulsating_thrust_matrix(...)`` after their cached parts are
    gathered, with the finiteness test and the Frobenius norms of the step
    count (:func:`stabmap.models.beam_thrust.point_stability._floquet_steps`),
    operation for operation (numpy's pairwise sum of the squares): bitwise
    numpy's, in one call with the GIL released instead of about 25 numpy
    calls holding it around their loops.

    Parameters
    ----------
    base, axial
        ``M⁻¹E/λ1⁴`` and ``M⁻¹A/λ1⁴``, shape (m, m).
    control
        ``M⁻¹C/λ1⁴`` at distinct stations, shape (k, m, m).
    control_index
        Row of ``control`` per point, shape (n,).
    loads
        ``M⁻¹(B + Kθ C)`` at distinct rows, shape (j, m, m).
    loads_index
        Row of ``loads`` per point, shape (n,).
    thrust, gain, ratio
        T̄0, Kθ and the thrust ratio γ, shape (n,) each.
    divisor
        λ1⁴, the divisor of the loads.

    Returns
    -------
    mean, amplitude, finite, norm
        ``F = base + T̄0 (axial + Kθ control)`` and
        ``γ G = γ ((T̄0 loads) / λ1⁴)``, shape (n, m, m) each; True where
        every entry of both is finite; ``||F||_F + ||γ G||_F``, shape (n,).
    """
    base = np.ascontiguousarray(base, dtype=np.float64)
    axial = np.ascontiguousarray(axial, dtype=np.float64)
    control = np.ascontiguousarray(control, dtype=np.float64)
    loads = np.ascontiguousarray(loads, dtype=np.float64)
    control_index = np.ascontiguousarray(control_index, dtype=np.int64)
    loads_index = np.ascontiguousarray(loads_index, dtype=np.int64)
    thrust = np.ascontiguousarray(thrust, dtype=np.float64)
    gain = np.ascontiguousarray(gain, dtype=np.float64)
    ratio = np.ascontiguousarray(ratio, dtype=np.float64)
    n, m = thrust.shape[0], base.shape[-1]
    if not (base.shape == axial.shape == (m, m) and control.shape[1:] == loads.shape[1:]
            == (m, m) and control_index.shape == loads_index.shape == gain.shape
            == ratio.shape == (n,)):
        raise ValueError("pulsating_system: base, axial (m, m), control, loads (k, m, m), "
                         "indices, thrust, gain, ratio (n,) expected")
    # the gathers read these rows: out of range would read past the tables
    if n and not (0 <= int(control_index.min()) and int(control_index.max()) < len(control)
                  and 0 <= int(loads_index.min()) and int(loads_index.max()) < len(loads)):
        raise ValueError("pulsating_system: an index beyond its table")
    mean = np.empty((n, m, m))
    amplitude = np.empty((n, m, m))
    finite = np.empty(n, dtype=np.int8)
    norm = np.empty(n)
    if _load().stabmap_pulsating_system(
            n, m, base.ctypes.data, axial.ctypes.data, control.ctypes.data,
            control_index.ctypes.data, loads.ctypes.data, loads_index.ctypes.data,
            thrust.ctypes.data, gain.ctypes.data, ratio.ctypes.data, float(divisor),
            mean.ctypes.data, amplitude.ctypes.data, finite.ctypes.data, norm.ctypes.data):
        raise MemoryError("pulsating_system: could not allocate the scratch arrays")
    return mean, amplitude, finite.view(bool), norm


_norms_check: bool | None = None


def _sine_uniform(shape: tuple[int, ...], frequency: float, phase: float) -> np.ndarray:
    """Pseudo-random numbers in [0, 1): the fractional part of a scaled
    ``|sin(k a + b)|`` over ``k = 0, 1, ...``; deterministic, no numpy.random."""
    k = np.arange(int(np.prod(shape)), dtype=float).reshape(shape)
    return np.modf(np.abs(np.sin(k * frequency + phase)) * 43758.5453)[0]


def norms_are_numpys() -> bool:
    """Whether :func:`pulsating_system`'s norms are numpy's bits here (once per process).

    Its products are single IEEE operations, the same everywhere; its
    Frobenius norms follow numpy's pairwise summation, which another numpy
    may order otherwise.  Checked with ``F`` and ``γ G`` set to pseudo-random
    tables (zero axial and control parts, unit thrust and ratio) of 2 to 20
    modes, the sums of every branch of the pairwise order, against
    ``numpy.linalg.norm``; where they differ the caller keeps numpy's.  The
    tables come from :func:`_sine_uniform`: numpy.random would cost a run
    17-24 ms of import.
    """
    global _norms_check
    with _load_lock:
        checked = _norms_check
    if checked is None:
        same = True
        for modes in (2, 3, 12, 20):  # sums of 4, 9, 144, 400: every branch
            base = _sine_uniform((modes, modes), 12.9898, 0.1) - 0.5
            scale = 10.0 ** (6.0 * _sine_uniform((7, 1, 1), 37.719, 0.3) - 3.0)
            loads = (_sine_uniform((7, modes, modes), 78.233, 0.7) - 0.5) * scale
            zero, index, one = np.zeros((modes, modes)), np.arange(7), np.ones(7)
            _, _, _, norm = pulsating_system(base, zero, zero[None], np.zeros(7, np.int64),
                                             loads, index, one, np.zeros(7), one, 1.0)
            # as the caller's numpy route: over the last two axes of a stack
            means = np.repeat(base[None], 7, axis=0)
            reference = (np.linalg.norm(means, axis=(-2, -1))
                         + np.linalg.norm(loads, axis=(-2, -1)))
            same = same and norm.tobytes() == reference.tobytes()
        with _load_lock:
            _norms_check = checked = bool(same)
    return checked


def _classification_outputs(n: int) -> tuple[np.ndarray, ...]:
    """Empty tolerance, kind (int8), margin, indicator and scale of ``n`` points."""
    return (np.empty(n), np.empty(n, dtype=np.int8), np.empty(n), np.empty(n), np.empty(n))


def classify(z: np.ndarray, modulus: np.ndarray, distance: np.ndarray, gap: np.ndarray,
             z_error: np.ndarray, floor: float
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Tolerance, Mettler type, margin, edge indicator and ``1 + max|Z|``, compiled.

    The arithmetic of :func:`stabmap.numerics.floquet_roots.classify` on its numpy
    route (``z_tolerance``, ``region_type``, ``stability_margin``,
    ``edge_indicator``) after the elementwise parts numpy computes first,
    bitwise the same: about 70 numpy calls a batch become one.

    Parameters
    ----------
    z
        Roots ``Z``, shape (n, m), complex.
    modulus
        ``|Z_i|`` (numpy's ``abs``), shape (n, m).
    distance
        Distance of each root from [-1, 1]
        (:func:`stabmap.numerics.floquet_roots.instability_distance`), shape (n, m).
    gap
        ``|Z_i - Z_j|``, shape (n, m, m) (any values on the diagonal).
    z_error
        Error estimates, shape (n,), NaN where unknown.
    floor
        Relative round-off floor of the tolerance.

    Returns
    -------
    tolerance, kind, margin, indicator, scale
        Shape (n,) each; ``kind`` int8.
    """
    z = np.ascontiguousarray(z, dtype=np.complex128)
    n, m = z.shape
    modulus = np.ascontiguousarray(modulus, dtype=np.float64)
    distance = np.ascontiguousarray(distance, dtype=np.float64)
    gap = np.ascontiguousarray(gap, dtype=np.float64)
    z_error = np.ascontiguousarray(z_error, dtype=np.float64)
    if not (modulus.shape == distance.shape == (n, m) and gap.shape == (n, m, m)
            and z_error.shape == (n,)):
        raise ValueError("classify: z, modulus, distance (n, m), gap (n, m, m), z_error (n,)")
    tolerance, kind, margin, indicator, scale = _classification_outputs(n)
    _load().stabmap_classify(n, m, z.ctypes.data, modulus.ctypes.data, distance.ctypes.data,
                             gap.ctypes.data, z_error.ctypes.data, float(floor),
                             tolerance.ctypes.data, kind.ctypes.data, margin.ctypes.data,
                             indicator.ctypes.data, scale.ctypes.data)
    return tolerance, kind, margin, indicator, scale


SORTED_ROOTS = 3
"""Roots per point up to which :func:`finish` sorts them as ``np.argsort`` does
(its insertion sort: stable, NaN last); more are sorted by numpy first."""

_MAX_ROOTS = 64  # the C functions' scratch per point


def finish(z: np.ndarray, period: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sorted roots, multipliers and growth rates of a batch, compiled.

    The numpy arithmetic of :func:`stabmap.numerics.floquet._result` (roots
    sorted by real part, :func:`~stabmap.numerics.floquet.multipliers_from_z`,
    ``max ln|rho| / T``) operation for operation, with numpy's own complex
    modulus, fused complex product and complex division: bitwise numpy's
    where :func:`roots_are_numpys` (checked once per process), one call with
    the GIL released instead of about 20 numpy calls.

    Parameters
    ----------
    z
        Roots ``Z``, shape (n, m), complex, unsorted.
    period
        ``T``, shape (n,).

    Returns
    -------
    z, multipliers, growth_rate
        Shape (n, m), (n, 2m) and (n,).
    """
    z = np.ascontiguousarray(z, dtype=np.complex128)
    n, m = z.shape
    period = np.ascontiguousarray(period, dtype=np.float64)
    if period.shape != (n,) or m > _MAX_ROOTS:
        raise ValueError(f"finish: z (n, m <= {_MAX_ROOTS}) and period (n,) expected")
    sort = m <= SORTED_ROOTS
    if not sort:  # numpy's sort of longer rows is not an insertion sort: numpy's own
        z = np.ascontiguousarray(np.take_along_axis(z, np.argsort(z.real, axis=-1), axis=-1))
    ordered = np.empty((n, m), dtype=np.complex128)
    multipliers = np.empty((n, 2 * m), dtype=np.complex128)
    growth = np.empty(n)
    _load().stabmap_finish(n, m, z.ctypes.data, int(sort), period.ctypes.data,
                           ordered.ctypes.data, multipliers.ctypes.data, growth.ctypes.data)
    return ordered, multipliers, growth


def classify_roots(z: np.ndarray, z_error: np.ndarray, floor: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`classify` with the moduli, distances and gaps computed in C too.

    Bitwise numpy's where :func:`roots_are_numpys`; the whole of
    :func:`stabmap.numerics.floquet_roots.classify` in one call.

    Parameters
    ----------
    z
        Roots ``Z``, shape (n, m), complex.
    z_error
        Error estimates, shape (n,), NaN where unknown.
    floor
        Relative round-off floor of the tolerance.

    Returns
    -------
    tolerance, kind, margin, indicator, scale
        As :func:`classify`.
    """
    z = np.ascontiguousarray(z, dtype=np.complex128)
    n, m = z.shape
    z_error = np.ascontiguousarray(z_error, dtype=np.float64)
    if z_error.shape != (n,) or m > _MAX_ROOTS:
        raise ValueError(f"classify_roots: z (n, m <= {_MAX_ROOTS}) and z_error (n,) expected")
    tolerance, kind, margin, indicator, scale = _classification_outputs(n)
    if _load().stabmap_classify_roots(n, m, z.ctypes.data, z_error.ctypes.data, float(floor),
                                      tolerance.ctypes.data, kind.ctypes.data,
                                      margin.ctypes.data, indicator.ctypes.data,
                                      scale.ctypes.data):
        raise MemoryError("classify_roots: could not allocate the scratch arrays")
    return tolerance, kind, margin, indicator, scale


_roots_check: bool | None = None


def _probe_roots(count: int, modes: int) -> np.ndarray:
    """Roots that tell numpy's arithmetic from near variants (unfused products,
    hypot): moduli over 12 decades, real roots about +-1, conjugate pairs
    (equal real parts), zeros of both signs, inf and NaN parts.  Pseudo-random
    from sines (numpy.random is not imported by a run)."""
    uniform = [_sine_uniform((count, modes), a, b)
               for a, b in ((12.9898, 0.1), (78.233, 0.7), (37.719, 0.3))]
    scale = 10.0 ** (12.0 * uniform[0] - 6.0)
    z = (uniform[1] - 0.5) * scale + 1j * (uniform[2] - 0.5) * scale
    z[: count // 4] = 3.0 * uniform[1][: count // 4] - 1.5
    if modes > 1:
        pairs = slice(count // 4, count // 2)
        z[pairs, 1] = np.conj(z[pairs, 0])
    special = np.array([0.0, -0.0, 1.0, -1.0, 1j, np.inf, -np.inf, np.nan, complex(np.nan, 1.0),
                        complex(1.0, np.inf), complex(-0.0, -0.0), complex(np.inf, np.nan)])
    tail = count // 8
    z[-tail:] = special[(np.arange(tail * modes) * 5 % special.size).reshape(tail, modes)]
    return z


def roots_are_numpys() -> bool:
    """Whether :func:`finish` and :func:`classify_roots` give numpy's bits here.

    They mirror numpy's loops on x86-64 with FMA3 (its fused complex product
    and modulus); on other processors numpy's may round otherwise.  Checked
    once per process on :func:`_probe_roots` (under 1 ms) against the numpy
    arithmetic they replace; where they differ, the callers keep numpy's.
    """
    global _roots_check
    with _load_lock:
        checked = _roots_check
    if checked is None:
        # the numpy arithmetic these replace (imported here: they import this module)
        from stabmap.numerics.floquet import _sorted_roots_numpy
        from stabmap.numerics.floquet_roots import _classify_numpy_parts

        # one probe of three roots a point: the arithmetic checked is the same
        # for any count (the unit tests check every count against numpy)
        z = _probe_roots(160, 3)
        period = np.linspace(0.5, 40.0, z.shape[0])
        with np.errstate(all="ignore"):
            error = np.where(np.arange(z.shape[0]) % 5 == 0, np.nan,
                             np.abs(z.real).max(axis=-1) * 1e-9)
            compiled = (*finish(z, period), *classify_roots(z, error, 1e-11))
            reference = (*_sorted_roots_numpy(z, period),
                         *_classify_numpy_parts(z, error, 1e-11))
        same = all(a.dtype == b.dtype and a.tobytes() == b.tobytes()
                   for a, b in zip(compiled, reference, strict=True))
        with _load_lock:
            _roots_check = checked = bool(same)
    return checked


def half_period_steps(period: np.ndarray, stiffness_norm: np.ndarray,
                      steps_per_radian: float, minimum_steps: int, granularity: float,
                      limit: int) -> np.ndarray:
    """:func:`stabmap.numerics.floquet.half_period_steps`, compiled.

    Its numpy operations in its order with libm's ``log`` and ``pow``: the
    same counts where numpy's float64 ``log`` and ``power`` are libm's
    (x86-64 without AVX-512; checked once per process by
    :func:`steps_are_numpys`), in one call instead of about 20.

    Parameters
    ----------
    period, stiffness_norm
        Shape (n,) each.
    steps_per_radian, minimum_steps, granularity, limit
        As :func:`stabmap.numerics.floquet.half_period_steps`.

    Returns
    -------
    numpy.ndarray
        int64, shape (n,), even.
    """
    period = np.ascontiguousarray(period, dtype=np.float64)
    stiffness_norm = np.ascontiguousarray(stiffness_norm, dtype=np.float64)
    n = period.shape[0]
    if period.shape != (n,) or stiffness_norm.shape != (n,):
        raise ValueError("half_period_steps: period and stiffness_norm (n,) expected")
    steps = np.empty(n, dtype=np.int64)
    _load().stabmap_half_period_steps(
        n, period.ctypes.data, stiffness_norm.ctypes.data, float(steps_per_radian),
        float(max(minimum_steps, 2)), float(granularity), float(limit),
        float(limit + 2 - limit % 2), steps.ctypes.data)
    return steps


_steps_check: bool | None = None


def steps_are_numpys() -> bool:
    """Whether :func:`half_period_steps` gives numpy's counts here (once per process).

    Checked on 1,000 phases spread over 20 decades, zero, inf and NaN, and
    one at each of 320 rungs of the ladder, against the numpy arithmetic it
    replaces; where they differ the caller keeps numpy's.
    """
    global _steps_check
    with _load_lock:
        checked = _steps_check
    if checked is None:
        from stabmap.numerics.floquet import _half_period_steps_numpy  # it imports this module

        k = np.arange(1000, dtype=float)
        norm = np.r_[10.0 ** (20.0 * np.modf(np.abs(np.sin(k * 12.9898)) * 43758.5453)[0]
                             - 10.0), 0.0, np.inf, np.nan, (2.0 ** (np.arange(320) / 8.0)) ** 2]
        period = np.r_[np.full(1000, 2.0), 1.0, 1.0, 1.0, np.full(320, 2.0)]
        with np.errstate(all="ignore"):
            reference = _half_period_steps_numpy(period, norm, 1.0, 8, 2.0**0.125, 2**30)
        same = bool(np.array_equal(half_period_steps(period, norm, 1.0, 8, 2.0**0.125, 2**30),
                                   reference))
        with _load_lock:
            _steps_check = checked = same
    return checked

