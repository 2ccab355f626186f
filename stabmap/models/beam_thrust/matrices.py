"""The Galerkin matrices of Eq. (19): F (constant thrust, control) and G (pulsating thrust).

``q'' + [F + γ cos(Ω̄ τ) G] q = 0``, both already multiplied by the inverse mass matrix.

References
----------
E. Beal, "Dynamic stability of a flexible missile under constant and pulsating thrusts" (1965).
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np

from stabmap.models.beam_thrust.basis import (
    BASIS_FREE_FREE,
    Basis,
    _basis,
    _check_modes,
    _projection,
    _quadrature_order,
    _reduce,
    is_structure_basis,
)
from stabmap.models.beam_thrust.parameters import LAMBDA1_4
from stabmap.numerics import floquet_arithmetic, floquet_kernel
from stabmap.numerics.beam_modes import (
    gauss_legendre_unit,
)


def _control_term(modes: int, sensor_station: np.ndarray,
                  basis: str = BASIS_FREE_FREE) -> np.ndarray:
    """M⁻¹ times the control load matrix b_i(1) b_j'(ξ_G), shape (n, m+1, m+1).

    From the gimbal force T Kθ y'(ξ_G) δ(ξ − 1) of Eq. (9), whose Galerkin
    weight b_i(1) takes the delta at the end with full weight as Eq. (18) does.
    """
    # b'(ξG) at each distinct station only (a sweep's station is mostly one
    # fixed value: 750 identical mode evaluations a chunk were 0.5 us a point)
    stations, inverse = _distinct_rows(np.atleast_1d(np.asarray(sensor_station, dtype=float)))
    return _cached_rows(_station_products, modes, basis, stations)[inverse]


def _cached_rows(function: Any, modes: int, basis: str, rows: np.ndarray) -> np.ndarray:
    """``function(modes, basis, rows.tobytes())``, from its ``lru_cache`` for small ``rows``.

    Batches of rows whose (k, m+1, m+1) output exceeds ``_CACHED_LOADS_BYTES``
    are computed, not kept.
    """
    size = _projection(modes, basis)["inverse_mass"].shape[0]
    cached = rows.shape[0] * size * size * 8 <= _CACHED_LOADS_BYTES
    compute = function if cached else function.__wrapped__
    result: np.ndarray = compute(modes, basis, rows.tobytes())
    return result


# the fixed parameters' products, per distinct station set: the set-up every
# call paid (a finalize probe round is 14-18 calls; 0.2 ms each for the mode
# evaluations at the station); pure, lru_cache is thread-safe
@lru_cache(maxsize=64)
def _station_products(modes: int, basis: str, stations: bytes) -> np.ndarray:
    """M⁻¹ b(1) b'(ξ_G)ᵀ at distinct stations (the bytes of a float64 array, shape (k, 1)).

    Read-only, shape (k, m+1, m+1), full basis order (q_A, q_B, q1..).
    """
    projection = _projection(modes, basis)
    left = projection["inverse_mass"] @ projection["end"]
    right = _basis(modes, np.frombuffer(stations, dtype=np.float64), 1, basis)
    products = left[None, :, None] * right[:, None, :]
    products.flags.writeable = False
    return products


@lru_cache(maxsize=64)
def _reduced_control(modes: int, basis: str, stations: bytes) -> np.ndarray:
    """:func:`_station_products` / λ1⁴ without q_A, reordered as F (read-only)."""
    table = np.frombuffer(stations, dtype=np.float64).reshape(-1, 1)
    control = _reduce(_cached_rows(_station_products, modes, basis, table) / LAMBDA1_4,
                      modes, basis)
    control.flags.writeable = False
    return control


def _distinct_rows(*columns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of equal-length float columns, bit for bit, and where each row went.

    Parameters
    ----------
    *columns
        Shape (n,) each.

    Returns
    -------
    rows, inverse
        ``rows`` shape (k, len(columns)), ``inverse`` shape (n,) with
        ``rows[inverse]`` the stacked columns exactly.

    Notes
    -----
    Compared as bit patterns, so -0.0 and 0.0 (or two NaNs of different
    payloads) stay apart: a function of the rows, evaluated at the distinct
    ones and gathered, gives every point the bits of its own evaluation.
    Columns constant over the batch are left out of the sort.
    """
    values = np.stack([np.asarray(column, dtype=np.float64) for column in columns], axis=1)
    n = values.shape[0]
    if n == 0:
        return values, np.zeros(0, dtype=np.intp)
    bits = values.view(np.int64)
    varying = [j for j in range(bits.shape[1]) if not (bits[:, j] == bits[0, j]).all()]
    if not varying:
        return values[:1], np.zeros(n, dtype=np.intp)
    order = np.lexsort(bits[:, varying[::-1]].T)
    ordered = bits[order][:, varying]
    first = np.ones(n, dtype=bool)
    first[1:] = (ordered[1:] != ordered[:-1]).any(axis=1)
    inverse = np.empty(n, dtype=np.intp)
    inverse[order] = np.cumsum(first) - 1
    return values[order[first]], inverse


def constant_thrust_matrix(
    modes: int,
    thrust: np.ndarray,
    control_gain: np.ndarray,
    sensor_station: np.ndarray,
    *,
    basis: Basis = BASIS_FREE_FREE,
) -> np.ndarray:
    """F of ``q'' + F q = 0`` under constant thrust, for a batch of points.

    Parameters
    ----------
    modes
        Number N of free-free bending modes.
    thrust
        T̄0 = T0 l²/EI [-], shape (n,) (or scalar).
    control_gain
        Kθ, gimbal angle per sensed slope [rad/rad], shape (n,).
    sensor_station
        ξ_G = x_G/l [-], shape (n,).
    basis
        ``"free-free"`` (the paper's, default) or ``"shear-enriched"``
        (adds the end-shear function ψ, coordinate q_S; see :data:`BASES`).

    Returns
    -------
    numpy.ndarray
        F, shape (n, m, m) with m = N+1 (free-free) or N+2 (shear-enriched),
        coordinates (q1..qN[, q_S], q_B) (see :func:`coordinate_names`), time
        τ = ω1 t; its eigenvalues are ω̄².

    Notes
    -----
    Galerkin projection of Eq. (9) with γ = 0,

        y'''' + T̄0 (ξ y')' + λ1⁴ ÿ + T̄0 Kθ y'(ξ_G) δ(ξ − 1) = 0,

    on y = q_A + q_B ξ + Σ q_n φ_n (Eqs. 14, 15): with M_ij = ∫ b_i b_j,

        λ1⁴ M q̈ + [E + T̄0 (A + Kθ C)] q = 0,
        E_ij = ∫ b_i b_j'''',  A_ij = b_i(1) b_j'(1) − ∫ ξ b_i' b_j',
        C_ij = b_i(1) b_j'(ξ_G),

    and F = (M⁻¹ [E + T̄0 (A + Kθ C)] / λ1⁴) with the q_A row and column
    dropped (the q_A column is zero).  With ``shear-enriched``, E is the
    symmetric weak form ∫ b_i'' b_j'' (equal to ∫ b_i b_j'''' in every
    free-free column; ψ has ψ'''(1) ≠ 0, which the boundary terms restore)
    and F = M⁻¹K is formed the same way.  This reproduces Eq. (20) once the
    misprints listed in ``docs/models/beam_thrust.md`` are corrected, e.g.
    ``F_jk = ω̄j² δjk + T̄0/λ1⁴ [φj(1) φk'(1) − ∫ ξ φj' φk' + Kθ φj(1) φk'(ξG)]``
    and ``F_{N+1,N+1} = 6 T̄0 Kθ/λ1⁴``.

    With a structure's basis (:class:`~stabmap.models.structure.StructureBasis`)
    the same weak form on the structure's own modes,
    :func:`stabmap.models.structure.constant_thrust_matrix` (T̄0 = T0 l²/EI_ref,
    τ = ω_ref t).
    """
    modes = _check_modes(modes)
    if is_structure_basis(basis):
        from stabmap.models import structure

        return structure.constant_thrust_matrix(basis.projection(modes), thrust, control_gain,
                                                sensor_station)
    thrust, control_gain, sensor_station = np.broadcast_arrays(
        np.atleast_1d(np.asarray(thrust, dtype=float)),
        np.atleast_1d(np.asarray(control_gain, dtype=float)),
        np.atleast_1d(np.asarray(sensor_station, dtype=float)),
    )
    # reordered before the elementwise products, not after: the same operations
    # on the same values (so the same bits), on (N+1)² entries instead of (N+2)²
    base, axial = _constant_parts(modes, basis)
    stations, inverse = _distinct_rows(sensor_station)
    control = _cached_rows(_reduced_control, modes, basis, stations)[inverse]
    return base[None] + thrust[:, None, None] * (
        axial[None] + control_gain[:, None, None] * control
    )


@lru_cache(maxsize=64)
def _constant_parts(modes: int, basis: str) -> tuple[np.ndarray, np.ndarray]:
    """M⁻¹ E / λ1⁴ and M⁻¹ A / λ1⁴ of :func:`constant_thrust_matrix`, reduced (read-only)."""
    projection = _projection(modes, basis)
    inverse_mass = projection["inverse_mass"]
    base = _reduce(inverse_mass @ projection["elastic"] / LAMBDA1_4, modes, basis)
    axial = _reduce(inverse_mass @ projection["axial"] / LAMBDA1_4, modes, basis)
    base.flags.writeable = False
    axial.flags.writeable = False
    return base, axial


def longitudinal_force_shape(xi: np.ndarray, frequency_ratio: np.ndarray) -> np.ndarray:
    """Φ(ξ) = sin(π σ̄ ξ)/sin(π σ̄), the pulsating axial-force distribution.

    Parameters
    ----------
    xi
        Stations, shape (q,).
    frequency_ratio
        σ̄ = Ω/ωL, shape (n,); 0 gives the rigid limit Φ = ξ.

    Returns
    -------
    numpy.ndarray
        Φ, shape (n, q); inf/nan at longitudinal resonance (σ̄ a nonzero
        integer), where the steady longitudinal response does not exist.

    Notes
    -----
    Beal 1965, Eq. (8), from the steady solution Eq. (4) of the longitudinal
    wave equation (1) with P(0) = 0 and P(1) = T (Eq. 5).
    """
    ratio = np.asarray(frequency_ratio, dtype=float)[:, None]
    xi = np.asarray(xi, dtype=float)[None, :]
    # sin(πσ̄) at an integer σ̄ is ~1e-16, not 0: flag resonance explicitly
    resonant = (ratio != 0.0) & (np.abs(ratio - np.round(ratio)) <= 8 * np.finfo(float).eps
                                 * np.abs(ratio))
    if floquet_kernel.ENABLED:
        # the same operations compiled (bitwise numpy's where its sin is libm's):
        # without the (n, q) temporaries, 2-3x faster for a probe round's new σ̄
        shape = floquet_arithmetic.sine_ratio(ratio[:, 0], xi[0])
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            shape = np.sin(np.pi * ratio * xi) / np.sin(np.pi * ratio)
    # the few special rows overwritten (two (n, q) selections cost 0.3 us a point)
    shape[resonant[:, 0]] = np.inf
    shape[ratio[:, 0] == 0.0] = xi[0]
    return shape


def pulsating_thrust_matrix(
    modes: int,
    thrust: np.ndarray,
    control_gain: np.ndarray,
    sensor_station: np.ndarray,
    frequency_ratio: np.ndarray,
    *,
    basis: Basis = BASIS_FREE_FREE,
) -> np.ndarray:
    """G of ``q'' + (F + γ cos(Ω̄τ) G) q = 0``, for a batch of points.

    Parameters
    ----------
    modes
        Number N of free-free bending modes.
    thrust
        T̄0 = T0 l²/EI [-], shape (n,).  G is proportional to it.
    control_gain
        Kθ [rad/rad], shape (n,).
    sensor_station
        ξ_G [-], shape (n,).
    frequency_ratio
        σ̄ = Ω/ωL = Ω̄/ω̄L [-], shape (n,); 0 = longitudinally rigid (Φ = ξ).
    basis
        As :func:`constant_thrust_matrix`.

    Returns
    -------
    numpy.ndarray
        G, shape (n, m, m), coordinates (q1..qN[, q_S], q_B), time τ = ω1 t.
        At a longitudinal resonance (σ̄ = 1, 2, ...) the entries are inf/nan
        (no exception): the caller records such points as singular.

    Notes
    -----
    Projection of the pulsating part of Eq. (9),
    ``γ cos(Ω̄τ) T̄0 [(Φ y')' + Kθ y'(ξ_G) δ(ξ − 1)]``, on the same basis as
    :func:`constant_thrust_matrix`:

        B_ij = b_i(1) Φ(1) b_j'(1) − ∫ Φ b_i' b_j',   Φ(1) = 1,
        G = M⁻¹ T̄0 (B + Kθ C) / λ1⁴  without the q_A row and column.

    For σ̄ = 0, Φ = ξ and G = F − diag(ω̄n², 0) exactly.  Compared with the
    printed Eq. (20) the entry ``G_{j,N+1}`` reads
    ``T̄0/λ1⁴ [∫ φj Φ' dξ + Kθ φj(1)]`` (the print has φj' for φj).

    With a structure's basis ``frequency_ratio`` is the forcing Ω̄ = Ω/ω_ref
    itself: Φ comes from the structure's bar
    (:func:`stabmap.models.structure.pulsating_thrust_matrix`).
    """
    modes = _check_modes(modes)
    if is_structure_basis(basis):
        from stabmap.models import structure

        return structure.pulsating_thrust_matrix(basis.projection(modes), thrust, control_gain,
                                                 sensor_station, frequency_ratio)
    thrust, control_gain, sensor_station, frequency_ratio = np.broadcast_arrays(
        np.atleast_1d(np.asarray(thrust, dtype=float)),
        np.atleast_1d(np.asarray(control_gain, dtype=float)),
        np.atleast_1d(np.asarray(sensor_station, dtype=float)),
        np.atleast_1d(np.asarray(frequency_ratio, dtype=float)),
    )
    # G / T̄0 depends on (σ̄, Kθ, ξ_G) alone: a chart's chunk has a few hundred
    # distinct σ̄ for 750 points, and every chunk of a sweep the same ones
    rows, inverse = _distinct_rows(frequency_ratio, control_gain, sensor_station)
    # only batches of loads up to 1 MB are kept (16 MB for the whole cache);
    # the loads come reordered (elementwise products after the reordering:
    # the same bits)
    loads = _cached_rows(_pulsating_loads, modes, basis, rows)
    with np.errstate(invalid="ignore", over="ignore"):
        return thrust[:, None, None] * loads[inverse] / LAMBDA1_4


def pulsating_system(
    modes: int,
    thrust: np.ndarray,
    control_gain: np.ndarray,
    sensor_station: np.ndarray,
    frequency_ratio: np.ndarray,
    thrust_ratio: np.ndarray,
    *,
    basis: Basis = BASIS_FREE_FREE,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """F and γ G of ``q'' + (F + γ cos(Ω̄τ) G) q = 0``, whether finite, and their norms.

    Parameters
    ----------
    modes, thrust, control_gain, sensor_station, frequency_ratio, basis
        As :func:`pulsating_thrust_matrix`, shape (n,) each.
    thrust_ratio
        γ = T1/T0 [-], shape (n,).

    Returns
    -------
    mean, amplitude, finite, norm
        F (:func:`constant_thrust_matrix`) and γ G (γ times
        :func:`pulsating_thrust_matrix`), shape (n, m, m) each; True where
        every entry of both is finite, shape (n,); the Frobenius norms
        ``||F||_F + ||γ G||_F`` that bound ``||P(τ)||`` for the step count,
        shape (n,).

    Notes
    -----
    With the compiled kernel and a beam basis, the cached parts are gathered
    by index and the elementwise products, the test and the norms done in
    one call with the GIL released
    (:func:`stabmap.numerics.floquet_arithmetic.pulsating_system`), bitwise the
    numpy formulas used otherwise: the same operations in the same order
    (its norms' summation order checked against numpy once per process,
    :func:`~stabmap.numerics.floquet_arithmetic.norms_are_numpys`).
    """
    thrust, control_gain, sensor_station, frequency_ratio, thrust_ratio = np.broadcast_arrays(
        *(np.atleast_1d(np.asarray(value, dtype=float))
          for value in (thrust, control_gain, sensor_station, frequency_ratio, thrust_ratio)))
    if (floquet_kernel.ENABLED and not is_structure_basis(basis)
            and floquet_arithmetic.norms_are_numpys()):
        modes = _check_modes(modes)
        base, axial = _constant_parts(modes, basis)
        stations, station_index = _distinct_rows(sensor_station)
        control = _cached_rows(_reduced_control, modes, basis, stations)
        rows, row_index = _distinct_rows(frequency_ratio, control_gain, sensor_station)
        loads = _cached_rows(_pulsating_loads, modes, basis, rows)
        return floquet_arithmetic.pulsating_system(base, axial, control, station_index, loads,
                                               row_index, thrust, control_gain, thrust_ratio,
                                               LAMBDA1_4)
    arguments = (modes, thrust, control_gain, sensor_station)
    mean = constant_thrust_matrix(*arguments, basis=basis)
    amplitude = thrust_ratio[:, None, None] * pulsating_thrust_matrix(
        *arguments, frequency_ratio, basis=basis)
    finite = np.isfinite(amplitude).all(axis=(-2, -1)) & np.isfinite(mean).all(axis=(-2, -1))
    with np.errstate(over="ignore", invalid="ignore"):
        norm = np.linalg.norm(mean, axis=(-2, -1)) + np.linalg.norm(amplitude, axis=(-2, -1))
    return mean, amplitude, finite, norm


_CACHED_LOADS_BYTES = 2**20

# a chart's chunks repeat the same distinct (σ̄, Kθ, ξ_G) rows: cached per
# process, keyed on their bits (a pure function; lru_cache is thread-safe, and
# a race only computes an entry twice).  16 entries of at most 1 MB (larger
# batches are computed, not kept); a finalize probe round rarely repeats its
# rows and just misses.
@lru_cache(maxsize=16)
def _pulsating_loads(modes: int, basis: str, rows: bytes) -> np.ndarray:
    """M⁻¹ (B + Kθ C) of :func:`pulsating_thrust_matrix` at distinct rows (σ̄, Kθ, ξ_G).

    ``rows`` is the bytes of a float64 array of shape (k, 3); returns the
    read-only loads, shape (k, m, m), without q_A and reordered as G
    (q1..qN[, q_S], q_B).
    """
    table = np.frombuffer(rows, dtype=np.float64).reshape(-1, 3)
    frequency_ratio, control_gain, sensor_station = table[:, 0], table[:, 1], table[:, 2]
    projection = _projection(modes, basis)
    ratio_max = float(np.nanmax(np.abs(frequency_ratio), initial=0.0))
    if _quadrature_order(modes, ratio_max) > len(projection["nodes"]):
        nodes, weights = gauss_legendre_unit(_quadrature_order(modes, ratio_max))
        slope = _basis(modes, nodes, 1, basis)
        products = weights[:, None, None] * slope[:, :, None] * slope[:, None, :]
    else:
        nodes, products = projection["nodes"], projection["slope_products"]
    force_shape = longitudinal_force_shape(nodes, frequency_ratio)  # (k, q)
    with np.errstate(invalid="ignore", over="ignore"):
        # one (1 x q)(q x m^2) product per row (4x faster than einsum; the
        # same call for every row, so a point's G never depends on its batch)
        quadrature = force_shape[:, None, :] @ products.reshape(products.shape[0], -1)
        axial = np.outer(projection["end"], projection["end_slope"])[None] - quadrature.reshape(
            force_shape.shape[0], *products.shape[1:])
        loads = projection["inverse_mass"] @ axial + control_gain[:, None, None] * (
            _control_term(modes, sensor_station, basis)
        )
    loads = _reduce(loads, modes, basis)
    loads.flags.writeable = False
    return loads
