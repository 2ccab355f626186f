"""Flexible missile as a uniform free-free beam under end thrust (Beal 1965).

Model ``beam-thrust``.  Lateral motion of a uniform beam driven by an end
thrust ``T0 (1 + γ cos Ωt)`` whose gimbal angle is ``θ = Kθ ∂y/∂x(x_G)``,
discretised by Galerkin's method on the rigid-body functions {1, ξ} and the
free-free bending modes φ1..φN (Beal 1965, Eqs. 9, 14, 15).

Nondimensionalisation (Beal 1965, Eq. 9)
----------------------------------------
- station ξ = x/l, time τ = ω1 t with ω1 the fundamental free-free bending
  frequency, so ``λ1⁴ = ω1² m l⁴/EI`` (λ1 = 4.7300);
- thrust T̄0 = T0 l²/EI (parameter ``thrust``; Euler load = π²);
- frequencies ω̄ = ω/ω1; forcing Ω̄ = Ω/ω1 (``forcing_frequency``);
  longitudinal ω̄L = ωL/ω1 (``longitudinal_frequency``, ``inf`` = rigid);
  σ̄ = Ω/ωL = Ω̄/ω̄L (``frequency_ratio`` of :func:`pulsating_thrust_matrix`).

Generalised coordinates
-----------------------
After eliminating the rigid translation q_A (it never enters the stiffness),
m = N + 1 coordinates remain, in the paper's order (Eq. 19)::

    q = (q1, ..., qN, qB)

q1..qN are bending coordinates (index 0..N-1) and qB, the rigid-body rotation
(slope of the straight-line term q_B ξ), is the last one (index N, see
:func:`rigid_coordinate_index`).  The equations of motion are

    q'' + [F + γ cos(Ω̄ τ) G] q = 0,   (') = d/dτ         (Beal 1965, Eq. 19)

with F from :func:`constant_thrust_matrix` and G from
:func:`pulsating_thrust_matrix` (both already multiplied by the inverse mass
matrix).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Any, Literal

import numpy as np
import pydantic

from stabmap.models.base import (
    STATUS_NONFINITE,
    STATUS_OK,
    Analysis,
    Coordinate,
    Finalized,
    Parameter,
    Variable,
)
from stabmap.numerics.beam_modes import (
    free_free_eigenvalues,
    free_free_modes,
    gauss_legendre_unit,
)
from stabmap.numerics.brackets import Brackets, bisect_flag
from stabmap.numerics.eigen import eigenvalues_batched, track_modes

MODEL = "beam-thrust"

# Largest number of bending modes accepted.  Beyond ~40 the Galerkin matrix
# spans ω̄² up to 10⁵ and nothing in the paper needs it.
MAX_MODES = 40

LAMBDA1 = float(free_free_eigenvalues(1)[0])  # 4.730040744862704
LAMBDA1_4 = LAMBDA1**4  # 500.5639..., Beal 1965 Eq. (25) prints 500.6

PARAMETERS: tuple[Parameter, ...] = (
    Parameter("modes", 5, "1", "number N of free-free bending modes in the Galerkin basis",
              kind=int, minimum=1, maximum=MAX_MODES),
    Parameter("thrust", 0.0, "1", "constant thrust T0 l^2/EI", minimum=0.0),
    Parameter("control_gain", 0.0, "1",
              "directional control gain K_theta (gimbal angle / sensed slope)", minimum=0.0),
    Parameter("sensor_station", 0.5, "1", "direction-sensor station xi_G = x_G/l",
              minimum=0.0, maximum=1.0),
    Parameter("thrust_ratio", 0.1, "1", "pulsating thrust ratio gamma = T1/T0", minimum=0.0),
    Parameter("forcing_frequency", 1.0, "1", "thrust pulsation frequency Omega/omega_1",
              minimum=0.0, exclusive_minimum=True),
    Parameter("longitudinal_frequency", np.inf, "1",
              "fundamental longitudinal frequency omega_L/omega_1 (inf = rigid)",
              minimum=0.0, exclusive_minimum=True, allow_inf=True),
    Parameter("basis", "free-free", "1",
              "Galerkin trial functions: free-free (the paper's rigid + free-free modes) or "
              "shear-enriched (plus one function carrying end shear, fast with control)",
              kind=object, sweepable=False, schema=Literal["free-free", "shear-enriched"]),
)
"""Parameters shared by every analysis of ``beam-thrust``.

Defaults: N = 5 (the paper's converged count for the critical thrust,
Part I), no thrust, no control system (Kθ = 0, Part I's first case), sensor
at mid-length, γ = 0.1 (the paper's value in Part II), Ω̄ = 1, longitudinally
rigid beam, the paper's free-free basis (``basis``, see :data:`BASES`).
``thrust_ratio``, ``forcing_frequency`` and ``longitudinal_frequency`` only
matter to the ``pulsating`` analysis.
"""


PULSATING_ONLY = ("thrust_ratio", "forcing_frequency", "longitudinal_frequency")


def _not_sweepable(names: tuple[str, ...]) -> tuple[Parameter, ...]:
    """PARAMETERS with the named ones fixed-only (same names and defaults)."""
    return tuple(replace(p, sweepable=False) if p.name in names else p for p in PARAMETERS)


# `constant` ignores the pulsation and `critical` also scans thrust itself:
# sweeping a parameter that cannot change the result is refused by the case
# loader (a typo must not look like a result).
CONSTANT_PARAMETERS = _not_sweepable(PULSATING_ONLY)
CRITICAL_PARAMETERS = _not_sweepable(("thrust",) + PULSATING_ONLY)


BASIS_FREE_FREE = "free-free"
BASIS_SHEAR_ENRICHED = "shear-enriched"

#: Galerkin bases and the number of trial functions each adds to {1, ξ, φ1..φN}.
#: ``free-free`` is the paper's (Eqs. 14, 15); ``shear-enriched`` adds the
#: end-shear function ψ of :func:`shear_function` (coordinate q_S), which lets
#: the trial space meet the engine-end condition y'''(1) = T̄0 Kθ y'(ξ_G) that
#: no free-free mode can (docs/models/beam_thrust.md, "Shear-enriched basis").
BASES: dict[str, int] = {BASIS_FREE_FREE: 0, BASIS_SHEAR_ENRICHED: 1}


def _extra_functions(basis: str) -> int:
    """Number of trial functions ``basis`` adds to the free-free basis."""
    try:
        return BASES[basis]
    except KeyError:
        raise ValueError(f"basis: expected one of {', '.join(BASES)}, got {basis!r}") from None


def basis_of(points: Mapping[str, Any]) -> str:
    """The ``basis`` of a batch of points (a string, or a broadcast array of one)."""
    value = points.get("basis", BASIS_FREE_FREE)
    if isinstance(value, str):
        return value
    names = np.unique(np.asarray(value).astype(str))
    if names.size != 1:
        raise ValueError(f"basis: one basis per batch expected, got {names.tolist()}")
    return str(names[0])


def coordinate_count(modes: int, basis: str = BASIS_FREE_FREE) -> int:
    """Number m of generalised coordinates: N + 1, plus 1 with ``shear-enriched``."""
    return modes + 1 + _extra_functions(basis)


def coordinate_names(modes: int, basis: str = BASIS_FREE_FREE) -> list[str]:
    """Names of the m generalised coordinates, in matrix order.

    ``["q1", ..., "qN", "qB"]``: bending coordinates first, the rigid-body
    rotation q_B last (Beal 1965, Eq. 19).  The rigid translation q_A has been
    eliminated.  With ``basis="shear-enriched"`` the amplitude q_S of the
    end-shear function ψ (:func:`shear_function`) comes between them:
    ``["q1", ..., "qN", "qS", "qB"]``.
    """
    extra = ["qS"] * _extra_functions(basis)
    return [f"q{n}" for n in range(1, modes + 1)] + extra + ["qB"]


def rigid_coordinate_index(modes: int, basis: str = BASIS_FREE_FREE) -> int:
    """Index of the rigid-body rotation coordinate q_B in F and G (the last, m − 1)."""
    return coordinate_count(modes, basis) - 1


# --------------------------------------------------------------------------
# Galerkin projection
# --------------------------------------------------------------------------


def _quadrature_order(modes: int, frequency_ratio_max: float = 0.0) -> int:
    """Gauss-Legendre order resolving ∫ Φ φj' φk' to machine precision.

    The integrands are trigonometric/exponential with total wavenumber at most
    2λN + πσ̄; Gauss-Legendre is exact to rounding once the node count exceeds
    about half the wavenumber, plus a margin.  σ̄ up to 20 uses one fixed order
    so that results do not depend on how a sweep is chunked.
    """
    lam_n = float(free_free_eigenvalues(modes)[-1])
    return int(lam_n + 0.5 * np.pi * max(20.0, frequency_ratio_max)) + 40


@lru_cache(maxsize=64)
def _projection(modes: int, basis: str = BASIS_FREE_FREE) -> dict[str, np.ndarray]:
    """Thrust-independent Galerkin arrays on the basis b = (1, ξ, φ1..φN[, ψ]).

    Returns (all read-only):

    - ``inverse_mass`` M⁻¹, M_ij = ∫ b_i b_j dξ;
    - ``elastic`` E_ij = ∫ b_i'' b_j'' dξ, computed as ∫ b_i b_j'''' dξ
      (= diag(λn⁴) on the bending block) plus, in the column of the end-shear
      function ψ (``shear-enriched`` only), the boundary terms
      ``−[b_i ψ''' − b_i' ψ'']₀¹`` that vanish for every free-free function;
    - ``axial`` ∫ b_i (ξ b_j')' dξ = b_i(1) b_j'(1) − ∫ ξ b_i' b_j' dξ;
    - ``end`` b(1); ``end_slope`` b'(1);
    - ``nodes``, ``weights`` and ``slope_products`` w_q b_i'(ξ_q) b_j'(ξ_q),
      reused by the pulsating term.
    """
    extra = _extra_functions(basis)
    order = _quadrature_order(modes)
    nodes, weights = gauss_legendre_unit(order)
    values = _basis(modes, nodes, 0, basis)
    slope = _basis(modes, nodes, 1, basis)
    fourth = _basis(modes, nodes, 4, basis)
    mass = values.T @ (weights[:, None] * values)
    elastic = values.T @ (weights[:, None] * fourth)
    end = _basis(modes, np.array([1.0]), 0, basis)[0]
    end_slope = _basis(modes, np.array([1.0]), 1, basis)[0]
    if extra:
        # ∫ v y'''' = [v y''' − v' y'']₀¹ + ∫ v'' y'': the Galerkin form of the
        # free-end beam is the symmetric ∫ v'' y''; the gimbal force enters
        # through the control term b_i(1) (the natural end-shear condition)
        ends = np.array([0.0, 1.0])
        v, dv = _basis(modes, ends, 0, basis), _basis(modes, ends, 1, basis)
        second = _basis(modes, ends, 2, basis)[:, -extra:]
        third = _basis(modes, ends, 3, basis)[:, -extra:]
        boundary = (np.outer(v[1], third[1]) - np.outer(dv[1], second[1])
                    - np.outer(v[0], third[0]) + np.outer(dv[0], second[0]))
        elastic[:, -extra:] -= boundary
    # Eq. (15) term T ∂/∂ξ(ξ ∂y/∂ξ), integrated by parts (no term at ξ = 0)
    axial = np.outer(end, end_slope) - slope.T @ ((weights * nodes)[:, None] * slope)
    arrays = {
        "inverse_mass": np.linalg.inv(mass),
        "elastic": elastic,
        "axial": axial,
        "end": end,
        "end_slope": end_slope,
        "nodes": nodes,
        "weights": weights,
        "slope_products": weights[:, None, None] * slope[:, :, None] * slope[:, None, :],
    }
    for array in arrays.values():
        array.flags.writeable = False
    return arrays


def _free_free_basis(modes: int, xi: np.ndarray, derivative: int) -> np.ndarray:
    """(1, ξ, φ1..φN) or its derivative at stations ξ, shape xi.shape + (N+2,)."""
    xi = np.asarray(xi, dtype=float)
    rigid = np.zeros(xi.shape + (2,))
    if derivative == 0:
        rigid[..., 0] = 1.0
        rigid[..., 1] = xi
    elif derivative == 1:
        rigid[..., 1] = 1.0
    return np.concatenate([rigid, free_free_modes(modes, xi, derivative)], axis=-1)


def _basis(modes: int, xi: np.ndarray, derivative: int,
           basis: str = BASIS_FREE_FREE) -> np.ndarray:
    """Basis (1, ξ, φ1..φN[, ψ]) or a derivative at ξ, shape xi.shape + (N+2[+1],)."""
    functions = _free_free_basis(modes, xi, derivative)
    if not _extra_functions(basis):
        return functions
    return np.concatenate([functions, shear_function(modes, xi, derivative)[..., None]],
                          axis=-1)


def _shear_polynomial(xi: np.ndarray, derivative: int) -> np.ndarray:
    """p(ξ) = ξ⁵/20 − ξ⁴/12 or a derivative (0..4): p''(0) = p'''(0) = p''(1) = 0, p'''(1) = 1."""
    coefficients = np.polynomial.Polynomial([0.0, 0.0, 0.0, 0.0, -1.0 / 12.0, 1.0 / 20.0])
    return coefficients.deriv(derivative)(np.asarray(xi, dtype=float))


@lru_cache(maxsize=64)
def _shear_coefficients(modes: int) -> tuple[np.ndarray, float]:
    """Components c of p on (1, ξ, φ1..φN) and the norm of p − c·b (read-only c)."""
    nodes, weights = gauss_legendre_unit(_quadrature_order(modes))
    functions = _free_free_basis(modes, nodes, 0)
    mass = functions.T @ (weights[:, None] * functions)
    residual = _shear_polynomial(nodes, 0)
    coefficients = np.zeros(modes + 2)
    for _ in range(2):  # Gram-Schmidt twice: the residual is ~N^-3.5 of p
        step = np.linalg.solve(mass, functions.T @ (weights * residual))
        coefficients += step
        residual = residual - functions @ step
    coefficients.flags.writeable = False
    return coefficients, float(np.sqrt(weights @ residual**2))


def shear_function(modes: int, xi: np.ndarray, derivative: int = 0) -> np.ndarray:
    """End-shear trial function ψ of the ``shear-enriched`` basis (or a derivative).

    Parameters
    ----------
    modes
        Number N of free-free modes ψ is made orthogonal to.
    xi
        Stations ξ = x/l in [0, 1], any shape.
    derivative
        Order d of d^dψ/dξ^d, 0..4.

    Returns
    -------
    numpy.ndarray
        ψ^(d)(ξ), shape ``xi.shape`` [-].

    Notes
    -----
    ``p(ξ) = ξ⁵/20 − ξ⁴/12`` is the static deflection of the free-free beam
    under a unit lateral force at the engine end (ξ = 1) balanced by the
    rigid-body inertia load: ``p'''' = 6ξ − 2`` (uniform translation plus
    rotation acceleration, zero net force and moment with the end force),
    ``p''(0) = p'''(0) = p''(1) = 0`` and ``p'''(1) = 1``.  ψ is p minus its
    L²-projection on (1, ξ, φ1..φN), normalised to ``∫₀¹ ψ² dξ = 1``; the
    φk all have zero shear, so ψ keeps ψ'''(1) = 1/‖p − Pp‖ ≠ 0, the one
    boundary value the free-free modes cannot carry.  The basis stays
    orthonormal on its elastic part (mass matrix = blockdiag(rigid, I)).
    """
    coefficients, norm = _shear_coefficients(int(modes))
    xi = np.asarray(xi, dtype=float)
    values = _shear_polynomial(xi, derivative) - _free_free_basis(modes, xi,
                                                                  derivative) @ coefficients
    return values / norm


def _reduce(full: np.ndarray, modes: int, basis: str = BASIS_FREE_FREE) -> np.ndarray:
    """Drop q_A and reorder (q_A, q_B, q1..qN[, qS]) -> (q1..qN[, qS], q_B), last two axes."""
    order = np.r_[2 : coordinate_count(modes, basis) + 1, 1]
    return full[..., order[:, None], order[None, :]]


def _check_modes(modes: int) -> int:
    modes_int = int(modes)
    if modes_int != modes or not 1 <= modes_int <= MAX_MODES:
        raise ValueError(f"modes: expected an integer in 1..{MAX_MODES}, got {modes}")
    return modes_int


def _control_term(modes: int, sensor_station: np.ndarray,
                  basis: str = BASIS_FREE_FREE) -> np.ndarray:
    """M⁻¹ times the control load matrix b_i(1) b_j'(ξ_G), shape (n, m+1, m+1).

    From the gimbal force T Kθ y'(ξ_G) δ(ξ − 1) of Eq. (9), whose Galerkin
    weight b_i(1) takes the delta at the end with full weight as Eq. (18) does.
    """
    projection = _projection(modes, basis)
    left = projection["inverse_mass"] @ projection["end"]
    right = _basis(modes, sensor_station, 1, basis)
    return left[None, :, None] * right[:, None, :]


def constant_thrust_matrix(
    modes: int,
    thrust: np.ndarray,
    control_gain: np.ndarray,
    sensor_station: np.ndarray,
    *,
    basis: str = BASIS_FREE_FREE,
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
    """
    modes = _check_modes(modes)
    thrust, control_gain, sensor_station = np.broadcast_arrays(
        np.atleast_1d(np.asarray(thrust, dtype=float)),
        np.atleast_1d(np.asarray(control_gain, dtype=float)),
        np.atleast_1d(np.asarray(sensor_station, dtype=float)),
    )
    projection = _projection(modes, basis)
    inverse_mass = projection["inverse_mass"]
    base = inverse_mass @ projection["elastic"] / LAMBDA1_4
    axial = inverse_mass @ projection["axial"] / LAMBDA1_4
    control = _control_term(modes, sensor_station, basis) / LAMBDA1_4
    full = base[None] + thrust[:, None, None] * (
        axial[None] + control_gain[:, None, None] * control
    )
    return _reduce(full, modes, basis)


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
    with np.errstate(divide="ignore", invalid="ignore"):
        shape = np.sin(np.pi * ratio * xi) / np.sin(np.pi * ratio)
    shape = np.where(resonant, np.inf, shape)
    return np.where(ratio == 0.0, xi, shape)


def pulsating_thrust_matrix(
    modes: int,
    thrust: np.ndarray,
    control_gain: np.ndarray,
    sensor_station: np.ndarray,
    frequency_ratio: np.ndarray,
    *,
    basis: str = BASIS_FREE_FREE,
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
    """
    modes = _check_modes(modes)
    thrust, control_gain, sensor_station, frequency_ratio = np.broadcast_arrays(
        np.atleast_1d(np.asarray(thrust, dtype=float)),
        np.atleast_1d(np.asarray(control_gain, dtype=float)),
        np.atleast_1d(np.asarray(sensor_station, dtype=float)),
        np.atleast_1d(np.asarray(frequency_ratio, dtype=float)),
    )
    projection = _projection(modes, basis)
    ratio_max = float(np.nanmax(np.abs(frequency_ratio), initial=0.0))
    if _quadrature_order(modes, ratio_max) > len(projection["nodes"]):
        nodes, weights = gauss_legendre_unit(_quadrature_order(modes, ratio_max))
        slope = _basis(modes, nodes, 1, basis)
        products = weights[:, None, None] * slope[:, :, None] * slope[:, None, :]
    else:
        nodes, products = projection["nodes"], projection["slope_products"]
    force_shape = longitudinal_force_shape(nodes, frequency_ratio)  # (n, q)
    with np.errstate(invalid="ignore", over="ignore"):
        axial = np.outer(projection["end"], projection["end_slope"])[None] - np.einsum(
            "nq,qij->nij", force_shape, products
        )
        loads = projection["inverse_mass"] @ axial + control_gain[:, None, None] * (
            _control_term(modes, sensor_station, basis)
        )
        full = thrust[:, None, None] * loads / LAMBDA1_4
    return _reduce(full, modes, basis)


# --------------------------------------------------------------------------
# Spectrum under constant thrust
# --------------------------------------------------------------------------

# |Im ω̄²| above this fraction of max(1, |ω̄²|) counts as complex.  LAPACK
# returns real eigenvalues of a real matrix with zero imaginary part; a
# spurious pair only appears within O(eps·|F|) of an exact coalescence, while
# at a relative distance 1e-12 from one the true |Im| is already ~1e-6.
IMAG_TOLERANCE = 1e-9

# Matrices per LAPACK call inside a batch (bounds memory to ~32 MB).
_BLOCK_ENTRIES = 4_000_000


@dataclass(frozen=True)
class Spectrum:
    """ω̄² of a batch of points and which of them are vibratory.

    Attributes
    ----------
    values
        Complex ω̄², shape (n, m), m = N+1 (N+2 shear-enriched), sorted by real
        then imaginary part.
    vibratory
        False for the rigid rotation mode where it is a zero of F by
        construction (Kθ·T̄0 = 0: the q_B column of F vanishes), True otherwise.
    complex_pairs, negative
        Per point: number of complex-conjugate pairs (coalesced frequencies)
        and of real negative ω̄² (divergence) among the vibratory modes.
    """

    values: np.ndarray
    vibratory: np.ndarray
    complex_pairs: np.ndarray
    negative: np.ndarray

    @property
    def stable(self) -> np.ndarray:
        """Every vibratory ω̄² real and positive (Beal 1965, after Eq. 22)."""
        return (self.complex_pairs == 0) & (self.negative == 0)


def constant_thrust_spectrum(
    modes: int,
    thrust: np.ndarray,
    control_gain: np.ndarray,
    sensor_station: np.ndarray,
    basis: str = BASIS_FREE_FREE,
) -> Spectrum:
    """Eigenvalues ω̄² of F and their stability classification, batched.

    Parameters
    ----------
    modes, thrust, control_gain, sensor_station
        As :func:`constant_thrust_matrix`, arrays of shape (n,).
    basis
        As :func:`constant_thrust_matrix`; ``values`` has m = N+1 (or N+2) columns.

    Returns
    -------
    Spectrum
        ω̄² = (ω/ω1)² from ``det(F − ω̄² I) = 0`` (Beal 1965, Eq. 22).

    Notes
    -----
    Where Kθ·T̄0 = 0 the q_B column of F is zero, so F is block triangular:
    ω̄² = 0 exactly (rigid rotation with translation, no bending; the paper
    excludes it from the stability definition, Part I) together with the
    eigenvalues of the N×N bending block, which are computed from the block
    itself so that the rigid zero is exact and never mistaken for a bending
    root.  The rigid translation q_A was eliminated before F was formed.
    """
    modes = _check_modes(modes)
    thrust, control_gain, sensor_station = np.broadcast_arrays(
        np.atleast_1d(np.asarray(thrust, dtype=float)),
        np.atleast_1d(np.asarray(control_gain, dtype=float)),
        np.atleast_1d(np.asarray(sensor_station, dtype=float)),
    )
    n, m = thrust.shape[0], coordinate_count(modes, basis)
    last = m - 1  # q_B, the rigid rotation
    values = np.full((n, m), np.nan + 0j)
    rigid = thrust * control_gain == 0.0
    block = max(1, _BLOCK_ENTRIES // (m * m))
    for start in range(0, n, block):
        part = slice(start, start + block)
        matrices = constant_thrust_matrix(
            modes, thrust[part], control_gain[part], sensor_station[part], basis=basis
        )
        rigid_part = rigid[part]
        chunk = np.full((matrices.shape[0], m), np.nan + 0j)
        if (~rigid_part).any():
            chunk[~rigid_part] = eigenvalues_batched(matrices[~rigid_part])
        if rigid_part.any():
            chunk[rigid_part, :last] = eigenvalues_batched(matrices[rigid_part, :last, :last])
            chunk[rigid_part, last] = 0.0
        values[part] = chunk
    vibratory = np.ones((n, m), dtype=bool)
    vibratory[rigid, last] = False
    is_complex = np.abs(values.imag) > IMAG_TOLERANCE * np.maximum(1.0, np.abs(values))
    complex_pairs = np.count_nonzero(is_complex & vibratory, axis=1) // 2
    # exact sign test: any tolerance here would shift a located zero crossing
    # by tolerance/|dω̄²/dT̄|.  (Below T̄0 ~ 1e-12 the rotation root
    # 6T̄0Kθ/λ1⁴ drowns in rounding; the searches never probe that close to 0.)
    negative = np.count_nonzero(~is_complex & (values.real < 0.0) & vibratory, axis=1)
    # rigid slot sits last before sorting; sort both arrays together
    order = np.lexsort((values.imag, values.real), axis=-1)
    return Spectrum(
        values=np.take_along_axis(values, order, axis=1),
        vibratory=np.take_along_axis(vibratory, order, axis=1),
        complex_pairs=complex_pairs,
        negative=negative,
    )


# --------------------------------------------------------------------------
# Analysis `constant`
# --------------------------------------------------------------------------


def _mode_count(fixed: Mapping[str, Any], axes: Mapping[str, np.ndarray]) -> int:
    """Largest m = N + 1 (+1 shear-enriched) over the grid."""
    modes = int(np.max(axes["modes"])) if "modes" in axes else int(fixed["modes"])
    return coordinate_count(modes, basis_of(fixed))


def _constant_outputs(fixed: Mapping[str, Any], axes: Mapping[str, np.ndarray],
                      solver: Any) -> list[Variable]:
    return [
        Variable("omega_sq_real", "1", "real part of squared frequency (omega/omega_1)^2",
                 dims=("mode",), allow_nonfinite=True),
        Variable("omega_sq_imag", "1", "imaginary part of squared frequency (omega/omega_1)^2",
                 dims=("mode",), allow_nonfinite=True),
        Variable("stable", "1", "1 if every vibratory (omega/omega_1)^2 is real and positive",
                 dtype="int8", fill=0),
    ]


def _mode_coordinate(count: int) -> Coordinate:
    return Coordinate("mode", np.arange(1, count + 1, dtype=np.int64), "1",
                      "eigenvalue curve number (ascending at the first thrust sample)")


def _constant_coordinates(fixed: Mapping[str, Any], axes: Mapping[str, np.ndarray],
                          solver: Any) -> list[Coordinate]:
    # Chunks cannot know the grid's largest N, so evaluate pads every point to
    # MAX_MODES + 1 (+1 shear-enriched) slots and finalize trims to the grid's
    # largest m.
    return [_mode_coordinate(coordinate_count(MAX_MODES, basis_of(fixed)))]


def _group_by_modes(modes: np.ndarray) -> list[tuple[int, np.ndarray]]:
    """(N, indices) for each distinct mode count in a batch (a handful)."""
    modes = np.asarray(modes).astype(int)
    return [(int(value), np.nonzero(modes == value)[0]) for value in np.unique(modes)]


def _constant_evaluate(points: Mapping[str, np.ndarray], solver: Any) -> dict[str, np.ndarray]:
    thrust = np.asarray(points["thrust"], dtype=float)
    n = thrust.shape[0]
    basis = basis_of(points)
    values = np.full((n, coordinate_count(MAX_MODES, basis)), np.nan + 0j)
    stable = np.zeros(n, dtype=np.int8)
    for modes, index in _group_by_modes(points["modes"]):
        spectrum = constant_thrust_spectrum(
            modes, thrust[index], points["control_gain"][index], points["sensor_station"][index],
            basis=basis,
        )
        values[index, : coordinate_count(modes, basis)] = spectrum.values
        stable[index] = spectrum.stable
    status = np.where(np.isfinite(values[:, 0]), STATUS_OK, STATUS_NONFINITE).astype(np.int8)
    return {
        "omega_sq_real": values.real,
        "omega_sq_imag": values.imag,
        "stable": stable,
        "status": status,
    }


def _constant_finalize(axes: Mapping[str, np.ndarray], fixed: Mapping[str, Any], solver: Any,
                       grid: Mapping[str, np.ndarray], evaluate: Any) -> Finalized:
    count = _mode_count(fixed, axes)
    values = (grid["omega_sq_real"] + 1j * grid["omega_sq_imag"])[..., :count]
    names = list(axes)
    if "thrust" in names and len(axes["thrust"]) > 1:
        values = track_modes(values, axis=names.index("thrust"))
    descriptions = [d for d in _constant_outputs(fixed, axes, solver) if d.dims == ("mode",)]
    variables = {"omega_sq_real": np.ascontiguousarray(values.real),
                 "omega_sq_imag": np.ascontiguousarray(values.imag)}
    attributes: dict[str, Any] = {
        "euler_load": float(np.pi**2),
        "mechanism_codes": json.dumps({str(k): v for k, v in MECHANISM_CODES.items()}),
    }
    thrust = np.asarray(axes.get("thrust", []), dtype=float)
    if thrust.size > 1 and np.all(np.diff(thrust) > 0):
        others = [name for name in names if name != "thrust"]
        critical, mechanism = _critical_along_thrust(axes, fixed, others, thrust)
        variables.update({"critical_thrust": critical, "mechanism": mechanism})
        descriptions += [
            Variable("critical_thrust", "1",
                     "critical thrust T0 l^2/EI located within the thrust axis (NaN: none)",
                     dims=tuple(others), grid=False, allow_nonfinite=True),
            Variable("mechanism", "1", "mechanism at the critical thrust (see mechanism_codes)",
                     dims=tuple(others), dtype="int8", grid=False, fill=0),
        ]
    return Finalized(variables=variables, descriptions=descriptions,
                     coordinates=[_mode_coordinate(count)], attributes=attributes)


def _critical_along_thrust(axes: Mapping[str, np.ndarray], fixed: Mapping[str, Any],
                           others: list[str], thrust: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray]:
    """First onset of instability within the swept thrust range, located to 1e-10."""
    shape = tuple(len(axes[name]) for name in others)
    mesh = np.meshgrid(*[np.asarray(axes[name]) for name in others], indexing="ij")
    values = {name: grid.ravel() for name, grid in zip(others, mesh, strict=True)}
    size = int(np.prod(shape, dtype=int))

    def column(name: str) -> np.ndarray:
        return values[name] if name in values else np.full(size, fixed[name])

    modes = column("modes").astype(int)
    gain = column("control_gain").astype(float)
    station = column("sensor_station").astype(float)
    basis = basis_of(fixed)
    critical = np.full(size, np.nan)
    mechanism = np.zeros(size, dtype=np.int8)
    for count, index in _group_by_modes(modes):
        found = stability_intervals(count, gain[index], station[index], thrust, rtol=1e-10,
                                    max_intervals=1, max_events=1, basis=basis)
        critical[index] = found["critical_thrust"]
        mechanism[index] = found["mechanism"]
    return critical.reshape(shape), mechanism.reshape(shape)


CONSTANT = Analysis(
    model=MODEL,
    name="constant",
    parameters=CONSTANT_PARAMETERS,
    outputs=_constant_outputs,
    coordinates=_constant_coordinates,
    evaluate=_constant_evaluate,
    finalize=_constant_finalize,
    description=(
        "Squared frequencies (omega/omega_1)^2 = eigenvalues of F under constant thrust "
        "(Beal 1965, Eq. 22), curves tracked continuously along the thrust axis; "
        "stable = every vibratory root real and positive."
    ),
)


# --------------------------------------------------------------------------
# Analysis `critical`
# --------------------------------------------------------------------------

MECHANISM_NONE = 0
MECHANISM_COALESCENCE = 1
MECHANISM_DIVERGENCE = 2
MECHANISM_CODES: dict[int, str] = {
    MECHANISM_NONE: "none (no change below max_thrust, or unstable from the first sample)",
    MECHANISM_COALESCENCE: "coalescence of two frequencies (flutter): a complex pair appears "
                           "(onset) or splits into two real roots (end)",
    MECHANISM_DIVERGENCE: "a frequency through zero (divergence): a real (omega/omega_1)^2 "
                          "turns negative (onset) or positive again (end)",
}

EVENT_CODES: dict[int, str] = {
    1: "two real (omega/omega_1)^2 meet and become a complex pair",
    -1: "a complex pair splits into two real (omega/omega_1)^2",
    2: "a real (omega/omega_1)^2 passes through zero to negative",
    -2: "a negative (omega/omega_1)^2 passes through zero to positive",
}

STATUS_TRUNCATED = 10
CRITICAL_STATUS_CODES: dict[int, str] = {
    STATUS_TRUNCATED: "more unstable intervals or events below max_thrust than "
                      "max_intervals / max_events; the lists are truncated",
}


MAX_THRUST_SAMPLES = 1.0e6
"""Most scan samples of the critical analysis (``max_thrust / thrust_step``)."""


class CriticalOptions(pydantic.BaseModel):
    """Solver options of the ``critical`` analysis.

    Attributes
    ----------
    max_thrust
        Upper end of the thrust scan, T̄0 = T0 l²/EI.
    thrust_step
        Sampling step of the scan.  Every change of the spectrum's type between
        neighbouring samples is a bracket; regions that open and close within
        one step are hunted from the slopes of the root gaps
        (:func:`locate_events`) where an end's slope points at them; keep the
        step below the thrust scale on which the roots curve.
    rtol
        Relative width to which each located thrust is refined.
    max_intervals, max_events
        Sizes of the ``interval`` and ``event`` dimensions.
    """

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True)

    max_thrust: float = pydantic.Field(1000.0, gt=0.0)
    thrust_step: float = pydantic.Field(0.5, gt=0.0)
    rtol: float = pydantic.Field(1e-8, gt=0.0, le=1e-3)
    max_intervals: int = pydantic.Field(8, ge=1, le=1000)
    max_events: int = pydantic.Field(16, ge=1, le=1000)

    @pydantic.model_validator(mode="after")
    def _step_below_maximum(self) -> CriticalOptions:
        if self.thrust_step >= self.max_thrust:
            raise ValueError("thrust_step must be smaller than max_thrust")
        # the scan evaluates every sample at every point: 1e6 samples is
        # already minutes per point; 1e300 / 0.5 could not even be allocated
        if not self.max_thrust / self.thrust_step <= MAX_THRUST_SAMPLES:
            raise ValueError(f"expected max_thrust / thrust_step <= {MAX_THRUST_SAMPLES:.0e}; "
                             f"got {self.max_thrust / self.thrust_step:.3g}")
        return self


def thrust_samples(options: CriticalOptions) -> np.ndarray:
    """Scan abscissae 0..max_thrust with spacing at most ``thrust_step``."""
    count = int(np.ceil(options.max_thrust / options.thrust_step - 1e-9)) + 1
    return np.linspace(0.0, options.max_thrust, count)


def _critical_outputs(fixed: Mapping[str, Any], axes: Mapping[str, np.ndarray],
                      solver: Any) -> list[Variable]:
    if "thrust" in axes:
        raise ValueError(
            "sweep.thrust: the critical analysis scans thrust itself up to solver.max_thrust; "
            "sweep modes, control_gain or sensor_station instead"
        )
    return [
        Variable("critical_thrust", "1", "critical thrust T0 l^2/EI (lowest onset of instability)",
                 allow_nonfinite=True),
        Variable("mechanism", "1", "mechanism at the critical thrust (see mechanism_codes)",
                 dtype="int8", fill=0),
        Variable("critical_omega_sq", "1",
                 "(omega/omega_1)^2 of the destabilising root at the critical thrust",
                 allow_nonfinite=True),
        Variable("unstable_lo", "1", "lower end of each unstable thrust interval",
                 dims=("interval",), allow_nonfinite=True),
        Variable("unstable_hi", "1",
                 "upper end of each unstable thrust interval (max_thrust if still unstable)",
                 dims=("interval",), allow_nonfinite=True),
        Variable("onset_mechanism", "1", "mechanism at the lower end of each interval",
                 dims=("interval",), dtype="int8", fill=0),
        Variable("end_mechanism", "1",
                 "mechanism at the upper end of each interval (0: open at max_thrust)",
                 dims=("interval",), dtype="int8", fill=0),
        Variable("event_thrust", "1",
                 "thrust of each change of the spectrum's type (coalescence, zero crossing)",
                 dims=("event",), allow_nonfinite=True),
        Variable("event_kind", "1", "kind of each event (see event_codes)",
                 dims=("event",), dtype="int8", fill=0),
    ]


def _critical_coordinates(fixed: Mapping[str, Any], axes: Mapping[str, np.ndarray],
                          solver: CriticalOptions) -> list[Coordinate]:
    return [
        Coordinate("interval", np.arange(1, solver.max_intervals + 1, dtype=np.int64), "1",
                   "unstable thrust interval number, ascending thrust"),
        Coordinate("event", np.arange(1, solver.max_events + 1, dtype=np.int64), "1",
                   "spectrum event number, ascending thrust"),
    ]


def _signature(modes: int, rows: np.ndarray, thrust: np.ndarray, control_gain: np.ndarray,
               sensor_station: np.ndarray, basis: str = BASIS_FREE_FREE
               ) -> tuple[np.ndarray, np.ndarray, Spectrum]:
    """(complex pairs, negative roots) at points ``rows`` of a group and thrusts ``thrust``."""
    spectrum = constant_thrust_spectrum(modes, thrust, control_gain[rows], sensor_station[rows],
                                        basis=basis)
    return spectrum.complex_pairs, spectrum.negative, spectrum


def _nearness(spectrum: Spectrum) -> np.ndarray:
    """How far each point is from a change of type, per indicator, shape (n, m).

    Column 0: the real ω̄² closest to zero, signed (a zero crossing flips
    its sign); column k ≥ 1: the gap between the k-th and (k+1)-th real ω̄²
    in ascending order (a coalescence closes it).  NaN where there are fewer
    real roots.  The rigid zero root (Kθ·T̄0 = 0) is included, so that the
    columns correspond at T̄0 = 0 and just above it, where that root becomes
    the small rotation root.
    """
    values = spectrum.values
    is_real = np.abs(values.imag) <= IMAG_TOLERANCE * np.maximum(1.0, np.abs(values))
    real = np.where(is_real, values.real, np.nan)
    real = np.sort(real, axis=1)  # NaN last
    magnitude = np.where(np.isfinite(real), np.abs(real), np.inf)
    nearest = np.take_along_axis(real, np.argmin(magnitude, axis=1)[:, None], axis=1)
    return np.concatenate([nearest, np.diff(real, axis=1)], axis=1)


def _probe(modes: int, rows: np.ndarray, thrust: np.ndarray, control_gain: np.ndarray,
           sensor_station: np.ndarray, basis: str = BASIS_FREE_FREE
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Signature, nearness and its thrust derivative (forward difference)."""
    here = constant_thrust_spectrum(modes, thrust, control_gain[rows], sensor_station[rows],
                                    basis=basis)
    step = 1e-7 * np.maximum(1.0, np.abs(thrust))
    ahead = constant_thrust_spectrum(modes, thrust + step, control_gain[rows],
                                     sensor_station[rows], basis=basis)
    near = _nearness(here)
    with np.errstate(invalid="ignore"):
        slope = (_nearness(ahead) - near) / step[:, None]
    # a change of type within the difference step (next to a located event):
    # no usable slope, and nothing hidden can fit in 1e-7 T̄0 anyway
    jumped = ((ahead.complex_pairs != here.complex_pairs)
              | (ahead.negative != here.negative))
    slope[jumped] = np.nan
    return here.complex_pairs, here.negative, near, slope


def _scan(modes: int, control_gain: np.ndarray, sensor_station: np.ndarray,
          samples: np.ndarray, basis: str = BASIS_FREE_FREE) -> tuple[np.ndarray, ...]:
    """Signature, nearness and its slope at every sample, in blocks of rows.

    Returns pairs (k, s), negative (k, s), near (k, s, m), slope (k, s, m).
    """
    k, s, m = control_gain.shape[0], samples.shape[0], coordinate_count(modes, basis)
    pairs = np.zeros((k, s), dtype=np.int64)
    negative = np.zeros((k, s), dtype=np.int64)
    near = np.full((k, s, m), np.nan)
    slope = np.full((k, s, m), np.nan)
    rows_per_block = max(1, _BLOCK_ENTRIES // (s * m * m))
    for start in range(0, k, rows_per_block):
        block = np.arange(start, min(k, start + rows_per_block))
        rows = np.repeat(block, s)
        p, q, n, d = _probe(modes, rows, np.tile(samples, block.size), control_gain,
                            sensor_station, basis=basis)
        pairs[block] = p.reshape(block.size, s)
        negative[block] = q.reshape(block.size, s)
        near[block] = n.reshape(block.size, s, m)
        slope[block] = d.reshape(block.size, s, m)
    return pairs, negative, near, slope


def _may_hide_change(near_a: np.ndarray, slope_a: np.ndarray, near_b: np.ndarray,
                     slope_b: np.ndarray, width: np.ndarray) -> np.ndarray:
    """True where a linear prediction from either end flips an indicator's sign.

    Ends without a usable slope (NaN: next to a located event) predict nothing.
    """
    with np.errstate(invalid="ignore"):
        from_a = near_a + slope_a * width[:, None]
        from_b = near_b - slope_b * width[:, None]
        # a strict sign change (an exact zero, the rigid root, predicts nothing)
        flips = (near_a * from_a < 0) | (near_b * from_b < 0)
    return flips.any(axis=1)


_MAX_SEARCH_INTERVALS_PER_START = 64

# Relative width below which the search for hidden regions stops: a region of
# unstable thrust narrower than 1e-9 T̄0 has no engineering meaning and would
# only be resolved at the cost of ~30 more batched levels per near-miss.
HIDDEN_RESOLUTION = 1e-9


def _hidden_changes(modes: int, control_gain: np.ndarray, sensor_station: np.ndarray,
                    row: np.ndarray, a: np.ndarray, b: np.ndarray, base: np.ndarray,
                    near_a: np.ndarray, slope_a: np.ndarray, near_b: np.ndarray,
                    slope_b: np.ndarray, rtol: float, spacing: float,
                    basis: str = BASIS_FREE_FREE
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points inside regions that open and close within an interval.

    An interval with the same signature ``base`` at both ends can still hide a
    coalescence region (two roots meet and split again) or a dip below zero.
    Where a linear prediction of any indicator (:func:`_nearness`) from
    either end, with its slope, changes sign inside the interval, the
    interval is bisected (batched over all such intervals); a midpoint whose
    signature differs reveals the hidden region; halves that no longer
    predict a sign change are dropped, so a near-miss stops once the halves
    are shorter than the distance to a sign change at the current slope.

    Returns
    -------
    index, inside, signature
        Which input intervals hide a change, a thrust inside each hidden
        region, and the signature (pairs, negative) there, shape (2, found).
    """
    candidate = _may_hide_change(near_a, slope_a, near_b, slope_b, b - a)
    origin = np.nonzero(candidate)[0]
    origin_count = origin.size
    row, a, b, base = row[origin], a[origin], b[origin], base[:, origin]
    near_a, slope_a = near_a[origin], slope_a[origin]
    near_b, slope_b = near_b[origin], slope_b[origin]
    found_origin, found_x, found_signature = [], [], []
    for _ in range(64):
        if a.size == 0:
            break
        middle = 0.5 * (a + b)
        p, q, n, d = _probe(modes, row, middle, control_gain, sensor_station, basis=basis)
        differs = (p != base[0]) | (q != base[1])
        done = np.zeros(a.shape, dtype=bool)
        if differs.any():
            found_origin.append(origin[differs])
            found_x.append(middle[differs])
            found_signature.append(np.stack([p[differs], q[differs]]))
            done = np.isin(origin, origin[differs])  # one point per interval suffices
        # regions narrower than HIDDEN_RESOLUTION (relative) are not hunted
        keep = ~done & ((b - a) > 2.0 * max(rtol, HIDDEN_RESOLUTION) * np.maximum(np.abs(b),
                                                                                 spacing))
        half = 0.5 * (b - a)
        left = keep & _may_hide_change(near_a, slope_a, n, d, half)
        right = keep & _may_hide_change(n, d, near_b, slope_b, half)
        row = np.concatenate([row[left], row[right]])
        origin = np.concatenate([origin[left], origin[right]])
        base = np.concatenate([base[:, left], base[:, right]], axis=1)
        a, b = (np.concatenate([a[left], middle[right]]),
                np.concatenate([middle[left], b[right]]))
        near_a = np.concatenate([near_a[left], n[right]])
        slope_a = np.concatenate([slope_a[left], d[right]])
        near_b = np.concatenate([n[left], near_b[right]])
        slope_b = np.concatenate([d[left], slope_b[right]])
        if a.size > max(_MAX_SEARCH_INTERVALS_PER_START * origin_count, 1000):
            break  # pathological growth: keep what was found
    if not found_origin:
        return np.zeros(0, dtype=int), np.zeros(0), np.zeros((2, 0), dtype=int)
    origins = np.concatenate(found_origin)
    unique, first = np.unique(origins, return_index=True)
    return unique, np.concatenate(found_x)[first], np.concatenate(found_signature,
                                                                  axis=1)[:, first]


def locate_events(
    modes: int,
    control_gain: np.ndarray,
    sensor_station: np.ndarray,
    samples: np.ndarray,
    rtol: float,
    basis: str = BASIS_FREE_FREE,
) -> tuple[Brackets, np.ndarray, np.ndarray]:
    """Every change of the spectrum's type along thrust, located to ``rtol``.

    Parameters
    ----------
    modes
        Number N of bending modes.
    control_gain, sensor_station
        Kθ and ξ_G of each point, shape (k,).
    samples
        Increasing thrusts T̄0 of the scan, shape (s,).
    rtol
        Relative width to which each event is located.
    basis
        Galerkin basis (:data:`BASES`), as :func:`constant_thrust_matrix`.

    Returns
    -------
    brackets
        One per event, ``row`` = point index, rows ascending and thrust
        ascending within a row; the event is at the midpoint, to ``rtol``
        relative.
    before, after
        Number of complex pairs (row 0) and of negative ω̄² (row 1) among
        the vibratory modes just below and just above each event, shape
        (2, events).

    Notes
    -----
    1. The scan classifies every sample (batched eigenvalues) by its
       signature (complex pairs, negative roots) and records the indicators
       of :func:`_nearness` with their slopes.
    2. An interval whose end signatures differ is shrunk by batched
       bisection on "the signature equals the one at the upper end"
       (:func:`stabmap.numerics.brackets.bisect_flag`): bisection rather than
       a secant method because at a coalescence the imaginary part grows like
       the square root of the distance, and the signature is discrete; about
       log2(step/(rtol·T)) ≈ 30 batched calls for all brackets together.
    3. An interval with equal end signatures is searched for a hidden region
       (:func:`_hidden_changes`); a point found inside splits it in two.
    4. What is left of an interval on either side of a located change goes
       back to 2-3, so several changes within one sample step are separated.
    """
    control_gain = np.asarray(control_gain, dtype=float)
    sensor_station = np.asarray(sensor_station, dtype=float)
    samples = np.asarray(samples, dtype=float)
    k, s = control_gain.shape[0], samples.shape[0]
    pairs, negative, near, slope = _scan(modes, control_gain, sensor_station, samples, basis=basis)
    row, column = np.nonzero(np.ones((k, max(s - 1, 0)), dtype=bool))
    a, b = samples[column], samples[column + 1]
    sig_a = np.stack([pairs[row, column], negative[row, column]])
    sig_b = np.stack([pairs[row, column + 1], negative[row, column + 1]])
    near_a, slope_a = near[row, column], slope[row, column]
    near_b, slope_b = near[row, column + 1], slope[row, column + 1]
    spacing = float(np.min(np.diff(samples))) if s > 1 else 1.0
    nonzero = np.abs(samples[samples != 0])
    # one absolute width for every bracket: rtol relative at the smallest thrust
    xtol = rtol * float(np.min(nonzero, initial=float(np.max(np.abs(samples), initial=1.0))))
    events: list[tuple[np.ndarray, ...]] = []
    for _ in range(16):  # each pass separates one more change per interval
        if row.size == 0:
            break
        changed = (sig_a != sig_b).any(axis=0)
        pieces: list[tuple[np.ndarray, ...]] = []
        # equal ends: look for hidden regions, split where one is found
        clean = np.nonzero(~changed & (b - a > 2 * xtol))[0]
        index, inside, inside_sig = _hidden_changes(
            modes, control_gain, sensor_station, row[clean], a[clean], b[clean],
            sig_a[:, clean], near_a[clean], slope_a[clean], near_b[clean], slope_b[clean],
            rtol, spacing, basis=basis)
        if index.size:
            hidden = clean[index]
            _, _, n_in, d_in = _probe(modes, row[hidden], inside, control_gain, sensor_station,
                                      basis=basis)
            pieces.append((row[hidden], a[hidden], inside, sig_a[:, hidden], inside_sig,
                           near_a[hidden], slope_a[hidden], n_in, d_in))
            pieces.append((row[hidden], inside, b[hidden], inside_sig, sig_b[:, hidden],
                           n_in, d_in, near_b[hidden], slope_b[hidden]))
        # different ends: locate the change to the upper signature
        ch = np.nonzero(changed)[0]
        if ch.size:
            refined = _bisect_to_target(modes, control_gain, sensor_station, row[ch], a[ch],
                                        b[ch], sig_b[:, ch], xtol, basis=basis)
            p_lo, q_lo, n_lo, d_lo = _probe(modes, row[ch], refined.lower, control_gain,
                                            sensor_station, basis=basis)
            _, _, n_hi, d_hi = _probe(modes, row[ch], refined.upper, control_gain,
                                      sensor_station, basis=basis)
            at_lower = np.stack([p_lo, q_lo])
            events.append((row[ch], refined.lower, refined.upper, at_lower, sig_b[:, ch]))
            below = refined.lower - a[ch] > 2 * xtol
            above = b[ch] - refined.upper > 2 * xtol
            pieces.append((row[ch][below], a[ch][below], refined.lower[below],
                           sig_a[:, ch][:, below], at_lower[:, below], near_a[ch][below],
                           slope_a[ch][below], n_lo[below], d_lo[below]))
            pieces.append((row[ch][above], refined.upper[above], b[ch][above],
                           sig_b[:, ch][:, above], sig_b[:, ch][:, above], n_hi[above],
                           d_hi[above], near_b[ch][above], slope_b[ch][above]))
        if not pieces:
            break
        row, a, b = (np.concatenate([piece[i] for piece in pieces]) for i in range(3))
        sig_a, sig_b = (np.concatenate([piece[i] for piece in pieces], axis=1)
                        for i in (3, 4))
        near_a, slope_a, near_b, slope_b = (np.concatenate([piece[i] for piece in pieces])
                                            for i in range(5, 9))
    if not events:
        empty = np.zeros(0, dtype=int)
        return (Brackets(empty, np.zeros(0), np.zeros(0), np.zeros(0, dtype=bool)),
                np.zeros((2, 0), dtype=int), np.zeros((2, 0), dtype=int))
    e_row, e_lower, e_upper = (np.concatenate([e[i] for e in events]) for i in range(3))
    before, after = (np.concatenate([e[i] for e in events], axis=1) for i in (3, 4))
    order = np.lexsort((e_lower, e_row))
    located = Brackets(row=e_row[order], lower=e_lower[order], upper=e_upper[order],
                       rising=np.ones(order.shape, dtype=bool))
    return located, before[:, order], after[:, order]


def _bisect_to_target(modes: int, control_gain: np.ndarray, sensor_station: np.ndarray,
                      row: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                      target: np.ndarray, xtol: float, basis: str = BASIS_FREE_FREE) -> Brackets:
    """Shrink each [lower, upper] onto the change to the ``target`` signature."""
    # bisect_flag hands its predicate the bracket's ``row``: give it the bracket
    # number so the predicate knows each bracket's point and target signature
    numbered = Brackets(row=np.arange(row.shape[0]), lower=lower, upper=upper,
                        rising=np.ones(row.shape, dtype=bool))

    def same_as_target(bracket: np.ndarray, x: np.ndarray) -> np.ndarray:
        p, q, _ = _signature(modes, row[bracket], x, control_gain, sensor_station, basis=basis)
        return (p == target[0, bracket]) & (q == target[1, bracket])

    return bisect_flag(same_as_target, numbered, xtol=xtol)


def _event_kind(delta_complex: np.ndarray, delta_negative: np.ndarray) -> np.ndarray:
    """EVENT_CODES from the count changes; a new complex pair dominates."""
    return np.select(
        [delta_complex > 0, delta_complex < 0, delta_negative > 0, delta_negative < 0],
        [1, -1, 2, -2],
        0,
    ).astype(np.int8)


def _rank_in_row(row: np.ndarray) -> np.ndarray:
    """0, 1, 2, ... within each run of equal (sorted) ``row`` values."""
    if row.size == 0:
        return row.copy()
    starts = np.r_[0, np.nonzero(np.diff(row))[0] + 1]
    first = np.repeat(starts, np.diff(np.r_[starts, row.size]))
    return np.arange(row.size) - first


def stability_intervals(
    modes: int,
    control_gain: np.ndarray,
    sensor_station: np.ndarray,
    samples: np.ndarray,
    rtol: float = 1e-8,
    max_intervals: int = 8,
    max_events: int = 16,
    basis: str = BASIS_FREE_FREE,
) -> dict[str, np.ndarray]:
    """Critical thrust, unstable thrust intervals and spectrum events, batched.

    Parameters
    ----------
    modes
        Number N of bending modes.
    control_gain, sensor_station
        Kθ and ξ_G of each point, shape (k,).
    samples
        Increasing thrusts of the scan, shape (s,); the scan ends at
        ``samples[-1]``.
    rtol
        Relative accuracy of every located thrust.
    max_intervals, max_events
        Widths of the interval and event arrays (NaN / 0 padded).
    basis
        Galerkin basis (:data:`BASES`), as :func:`constant_thrust_matrix`.

    Returns
    -------
    dict
        ``critical_thrust`` (k,), ``mechanism`` (k,) int8 (MECHANISM_CODES),
        ``critical_omega_sq`` (k,): ω̄² of the destabilising root there
        (the coalescence value, 0 for a divergence); ``unstable_lo``,
        ``unstable_hi``, ``onset_mechanism``, ``end_mechanism``
        (k, max_intervals); ``event_thrust``, ``event_kind`` (k, max_events);
        ``status`` (k,) int8 (STATUS_TRUNCATED where a list overflowed).

    Notes
    -----
    Stable means every vibratory ω̄² real and positive (Beal 1965, Part I);
    an unstable interval opens where that first fails and closes where it
    holds again (a coalescence region can close, Fig. 4a-b).  An interval
    still open at the end of the scan has ``unstable_hi = samples[-1]`` and
    ``end_mechanism = 0``.
    """
    samples = np.asarray(samples, dtype=float)
    k = np.asarray(control_gain).shape[0]
    out = {
        "critical_thrust": np.full(k, np.nan),
        "mechanism": np.zeros(k, dtype=np.int8),
        "critical_omega_sq": np.full(k, np.nan),
        "unstable_lo": np.full((k, max_intervals), np.nan),
        "unstable_hi": np.full((k, max_intervals), np.nan),
        "onset_mechanism": np.zeros((k, max_intervals), dtype=np.int8),
        "end_mechanism": np.zeros((k, max_intervals), dtype=np.int8),
        "event_thrust": np.full((k, max_events), np.nan),
        "event_kind": np.zeros((k, max_events), dtype=np.int8),
        "status": np.zeros(k, dtype=np.int8),
    }
    located, before, after = locate_events(modes, control_gain, sensor_station, samples, rtol,
                                           basis=basis)
    delta_complex, delta_negative = after - before
    row = located.row
    where = 0.5 * (located.lower + located.upper)
    kind = _event_kind(delta_complex, delta_negative)
    truncated = np.zeros(k, dtype=bool)

    rank = _rank_in_row(row)
    keep = rank < max_events
    truncated[row[~keep]] = True
    out["event_thrust"][row[keep], rank[keep]] = where[keep]
    out["event_kind"][row[keep], rank[keep]] = kind[keep]

    # stability changes are the events across which "stable" flips
    first = _signature(modes, np.arange(k), np.full(k, samples[0]), control_gain,
                       sensor_station, basis=basis)[2]
    initially = ~first.stable
    unstable_before = np.asarray((before > 0).any(axis=0))
    unstable_after = np.asarray((after > 0).any(axis=0))
    flip = np.nonzero(unstable_before != unstable_after)[0]
    f_row, f_where, f_rising = row[flip], where[flip], unstable_after[flip]
    f_mechanism = np.where(np.abs(kind[flip]) == 1, MECHANISM_COALESCENCE,
                           MECHANISM_DIVERGENCE).astype(np.int8)
    slot = (_rank_in_row(f_row) + initially[f_row]) // 2
    keep = slot < max_intervals
    truncated[f_row[~keep]] = True
    rising, falling = keep & f_rising, keep & ~f_rising
    out["unstable_lo"][f_row[rising], slot[rising]] = f_where[rising]
    out["onset_mechanism"][f_row[rising], slot[rising]] = f_mechanism[rising]
    out["unstable_hi"][f_row[falling], slot[falling]] = f_where[falling]
    out["end_mechanism"][f_row[falling], slot[falling]] = f_mechanism[falling]
    out["unstable_lo"][initially, 0] = samples[0]
    lo, hi = out["unstable_lo"], out["unstable_hi"]
    out["unstable_hi"] = np.where(np.isfinite(lo) & ~np.isfinite(hi), samples[-1], hi)

    # the critical thrust is the first onset; find the root that causes it
    out["critical_thrust"] = lo[:, 0].copy()
    out["mechanism"] = out["onset_mechanism"][:, 0].copy()
    onset = np.nonzero(rising & (slot == 0))[0]
    if onset.size:
        points = f_row[onset]
        spectrum = _signature(modes, points, located.upper[flip][onset], control_gain,
                              sensor_station, basis=basis)[2]
        values = np.where(spectrum.vibratory, spectrum.values, np.nan)
        coalesced = np.abs(values.imag) > IMAG_TOLERANCE * np.maximum(1.0, np.abs(values))
        # the pair that has just appeared has the smallest |Im|
        newest = np.argmin(np.where(coalesced, np.abs(values.imag), np.inf), axis=1)
        out["critical_omega_sq"][points] = np.where(
            f_mechanism[onset] == MECHANISM_COALESCENCE,
            values[np.arange(points.size), newest].real,
            0.0,
        )
    out["status"] = np.where(truncated, STATUS_TRUNCATED, STATUS_OK).astype(np.int8)
    return out


def _critical_evaluate(points: Mapping[str, np.ndarray],
                       solver: CriticalOptions) -> dict[str, np.ndarray]:
    gain = np.asarray(points["control_gain"], dtype=float)
    station = np.asarray(points["sensor_station"], dtype=float)
    basis = basis_of(points)
    samples = thrust_samples(solver)
    pieces = []
    for modes, index in _group_by_modes(points["modes"]):
        pieces.append((index, stability_intervals(
            modes, gain[index], station[index], samples, solver.rtol,
            solver.max_intervals, solver.max_events, basis=basis)))
    out: dict[str, np.ndarray] = {}
    for name, first in pieces[0][1].items():
        out[name] = np.empty((gain.shape[0], *first.shape[1:]), dtype=first.dtype)
        for index, piece in pieces:
            out[name][index] = piece[name]
    return out


def _critical_finalize(axes: Mapping[str, np.ndarray], fixed: Mapping[str, Any],
                       solver: CriticalOptions, grid: Mapping[str, np.ndarray],
                       evaluate: Any) -> Finalized:
    return Finalized(attributes={
        "mechanism_codes": json.dumps({str(k): v for k, v in MECHANISM_CODES.items()}),
        "event_codes": json.dumps({str(k): v for k, v in EVENT_CODES.items()}),
        "euler_load": float(np.pi**2),
        "silverberg_limit": silverberg_limit(),
    })


def silverberg_limit() -> float:
    """N → ∞ zero-frequency thrust with control: first root of J_{2/3}(⅔√T̄) = 0.

    Silverberg's buckling condition for a free-free beam whose end thrust stays
    parallel to a fixed line (Beal 1965, Eq. 23, which prints 25.67); the
    zero-frequency shape of the controlled beam is that one rotated (Fig. 5).
    Returns 25.6382, the limit the Galerkin crossing converges to.
    """
    # imported here: scipy costs ~0.5 s of start-up that case validation
    # (which imports this module for its parameters) should not pay
    from scipy.optimize import brentq
    from scipy.special import jv

    return float(brentq(lambda t: jv(2.0 / 3.0, 2.0 / 3.0 * np.sqrt(t)), 10.0, 40.0,
                        xtol=1e-13))


CRITICAL = Analysis(
    model=MODEL,
    name="critical",
    parameters=CRITICAL_PARAMETERS,
    outputs=_critical_outputs,
    coordinates=_critical_coordinates,
    evaluate=_critical_evaluate,
    solver_options=CriticalOptions,
    finalize=_critical_finalize,
    status_codes=CRITICAL_STATUS_CODES,
    description=(
        "Critical thrust and its mechanism (coalescence or frequency through zero), every "
        "unstable thrust interval and every spectrum event up to solver.max_thrust."
    ),
)
