"""Galerkin trial functions: the rigid-body functions {1, ξ}, the free-free bending modes and
the optional end-shear function, with the projections of the thrust terms on them.

References
----------
E. Beal, "Dynamic stability of a flexible missile under constant and pulsating thrusts" (1965).
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from functools import lru_cache
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np

from stabmap.models.beam_thrust.parameters import MAX_MODES, STRUCTURE_MODULE
from stabmap.numerics.beam_modes import (
    free_free_eigenvalues,
    free_free_modes,
    gauss_legendre_unit,
)

if TYPE_CHECKING:
    from typing_extensions import TypeIs  # typing.TypeIs from Python 3.13

    from stabmap.models.structure import StructureBasis

BASIS_FREE_FREE = "free-free"
BASIS_SHEAR_ENRICHED = "shear-enriched"

#: Galerkin bases and the number of trial functions each adds to {1, ξ, φ1..φN}.
#: ``free-free`` is the paper's (Eqs. 14, 15); ``shear-enriched`` adds the
#: end-shear function ψ of :func:`shear_function` (coordinate q_S), which lets
#: the trial space meet the engine-end condition y'''(1) = T̄0 Kθ y'(ξ_G) that
#: no free-free mode can (docs/models/beam_thrust.md, "Shear-enriched basis").
BASES: dict[str, int] = {BASIS_FREE_FREE: 0, BASIS_SHEAR_ENRICHED: 1}

#: A basis name of the uniform model, or a structure's own basis
#: (:class:`stabmap.models.structure.StructureBasis`: its free-free modes plus
#: the end-shear attachment function, coordinates in the same order).
Basis: TypeAlias = "str | StructureBasis"


def is_structure_basis(basis: Basis) -> TypeIs[StructureBasis]:
    """Whether ``basis`` is a structure's own: never before a structure was
    validated (which imports its module, :data:`STRUCTURE_MODULE`)."""
    module = sys.modules.get(STRUCTURE_MODULE)
    return module is not None and isinstance(basis, module.StructureBasis)


def _extra_functions(basis: Basis) -> int:
    """Number of trial functions ``basis`` adds to the free-free basis."""
    if is_structure_basis(basis):
        return basis.extra_functions
    try:
        return BASES[basis]
    except KeyError:
        raise ValueError(f"basis: expected one of {', '.join(BASES)}, got {basis!r}") from None


def basis_of(points: Mapping[str, Any]) -> Basis:
    """The ``basis`` of a batch of points (a string, or a broadcast array of one).

    With a ``structure`` the structure's own basis (:class:`StructureBasis`).
    """
    structure = points.get("structure")
    if isinstance(structure, np.ndarray):  # broadcast by a caller: one per batch
        structure = structure.flat[0] if structure.size else None
    if structure is not None:
        from stabmap.models.structure import StructureBasis

        return StructureBasis.of(structure)
    value = points.get("basis", BASIS_FREE_FREE)
    if isinstance(value, str):
        return value
    names = np.unique(np.asarray(value).astype(str))
    if names.size != 1:
        raise ValueError(f"basis: one basis per batch expected, got {names.tolist()}")
    return str(names[0])


def coordinate_count(modes: int, basis: Basis = BASIS_FREE_FREE) -> int:
    """Number m of generalised coordinates: N + 1, plus 1 with ``shear-enriched``."""
    return modes + 1 + _extra_functions(basis)


def coordinate_names(modes: int, basis: Basis = BASIS_FREE_FREE) -> list[str]:
    """Names of the m generalised coordinates, in matrix order.

    ``["q1", ..., "qN", "qB"]``: bending coordinates first, the rigid-body
    rotation q_B last (Beal 1965, Eq. 19).  The rigid translation q_A has been
    eliminated.  With ``basis="shear-enriched"`` the amplitude q_S of the
    end-shear function ψ (:func:`shear_function`) comes between them:
    ``["q1", ..., "qN", "qS", "qB"]``.
    """
    extra = ["qS"] * _extra_functions(basis)
    return [f"q{n}" for n in range(1, modes + 1)] + extra + ["qB"]


def rigid_coordinate_index(modes: int, basis: Basis = BASIS_FREE_FREE) -> int:
    """Index of the rigid-body rotation coordinate q_B in F and G (the last, m − 1)."""
    return coordinate_count(modes, basis) - 1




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
    # c·b summed per station, not as one matrix-vector product: BLAS's gemv
    # sums a row in an order that depends on how many rows the call has, so a
    # station's ψ (and a sweep's results) depended on the other stations of its
    # chunk (configs/beal_fig4_converged.yaml differed with the chunk size)
    projection = (_free_free_basis(modes, xi, derivative) * coefficients).sum(axis=-1)
    return (_shear_polynomial(xi, derivative) - projection) / norm


def _reduce(full: np.ndarray, modes: int, basis: str = BASIS_FREE_FREE) -> np.ndarray:
    """Drop q_A and reorder (q_A, q_B, q1..qN[, qS]) -> (q1..qN[, qS], q_B), last two axes."""
    rows, columns = _reduce_order(modes, basis)
    return full[..., rows, columns]


@lru_cache(maxsize=64)
def _reduce_order(modes: int, basis: str) -> tuple[np.ndarray, np.ndarray]:
    """The row and column indices of :func:`_reduce` (read-only)."""
    order = np.r_[2 : coordinate_count(modes, basis) + 1, 1]
    rows, columns = order[:, None], order[None, :]
    rows.flags.writeable = False
    columns.flags.writeable = False
    return rows, columns


def _check_modes(modes: int) -> int:
    modes_int = int(modes)
    if modes_int != modes or not 1 <= modes_int <= MAX_MODES:
        raise ValueError(f"modes: expected an integer in 1..{MAX_MODES}, got {modes}")
    return modes_int


def _group_by_modes(modes: np.ndarray) -> list[tuple[int, np.ndarray]]:
    """(N, indices) for each distinct mode count in a batch (a handful)."""
    modes = np.asarray(modes).astype(int)
    if modes.size and (modes == modes.flat[0]).all():  # a sweep's usual case: one N
        return [(int(modes.flat[0]), np.arange(modes.size))]
    # return_counts: a plain np.unique imports numpy.ma (its masked-array
    # check, numpy 2.3+), 13-30 ms of every run's start-up
    distinct = np.unique(modes, return_counts=True)[0]
    return [(int(value), np.nonzero(modes == value)[0]) for value in distinct]
