"""Floquet multipliers of a cycle without the trivial one, and its symmetry kind.

In an orthonormal basis Q of f(x_0)^perp the matrix Q^T M Q has exactly the
n - 1 nontrivial multipliers of the monodromy M (the Poincare-map Jacobian).
With an involution S a cycle is asymmetric (0), pointwise symmetric (1) or
half-period symmetric (2); see the package docstring."""

from __future__ import annotations

import numpy as np

from stabmap.numerics.periodic_orbits.equations import _Shooting
from stabmap.numerics.periodic_orbits.flow import _Flow, _flow
from stabmap.numerics.periodic_orbits.results import ORBIT_STATUS, PeriodicOrbit

# A cycle is called symmetric when S maps it onto itself to this relative
# accuracy: far above the Newton/integration error (~1e-9), far below any
# genuine asymmetry worth reporting.
_SYMMETRY_TOLERANCE = 1e-6


def _orthonormal_complement(vector: np.ndarray) -> np.ndarray:
    """Orthonormal basis (n, n-1) of the complement of ``vector`` (n,)."""
    _, _, vh = np.linalg.svd(vector[None, :])
    return vh[1:].T


def _sorted(values: np.ndarray, *companions: np.ndarray) -> list[np.ndarray]:
    order = np.argsort(-np.abs(values), kind="stable")
    return [values[order]] + [companion[order] for companion in companions]


def _pair_product(multipliers: np.ndarray) -> float:
    """prod_{i<j} (mu_i mu_j - 1): changes sign at a Neimark-Sacker crossing."""
    total = 1.0 + 0j
    for i in range(multipliers.size):
        for j in range(i + 1, multipliers.size):
            total *= multipliers[i] * multipliers[j] - 1.0
    return float(total.real)


def _characterise(
    problem: _Shooting,
    y: np.ndarray,
    flows: list[_Flow],
    iterations: int,
    residual: float,
    status: int,
) -> PeriodicOrbit:
    """Multipliers, symmetry kind and test functions of a converged orbit.

    Steps: the monodromy and the symmetry kind; the nontrivial multipliers and
    the kind's test functions; the tests common to every kind; the status.
    """
    states, period, parameter = problem.split(y)
    x0 = states[0]
    f0 = problem.field.value(x0, parameter)
    monodromy, half_map, kind = _monodromy_and_kind(problem, x0, period, parameter, flows)
    if kind == 2:
        assert half_map is not None
        multipliers, half_multipliers, group, tests = _half_period_symmetric(f0, half_map)
    elif kind == 1:
        assert problem.symmetry is not None
        multipliers, half_multipliers, group, tests = _pointwise_symmetric(
            f0, monodromy, problem.symmetry)
    else:
        multipliers, half_multipliers, group, tests = _asymmetric(f0, monodromy)
    tests["period_doubling"] = float(np.prod(multipliers + 1.0).real)
    tests["neimark_sacker"] = _pair_product(multipliers)
    tests["complex_unstable"] = float(
        np.count_nonzero((np.abs(multipliers.imag) > 1e-9) & (np.abs(multipliers) > 1.0))
    )
    trivial_error = float(np.min(np.abs(np.linalg.eigvals(monodromy) - 1.0)))
    finite = np.all(np.isfinite(multipliers)) and np.isfinite(period)
    if status == 0 and not finite:
        status = 4
    if status == 0 and (period <= 0.0 or np.linalg.norm(f0) <= 1e-12 * (1.0 + np.linalg.norm(x0))):
        status = 5
    return PeriodicOrbit(
        state=x0.copy(),
        period=period,
        parameter=parameter,
        segment_states=states.copy(),
        monodromy=monodromy,
        half_period_map=half_map,
        multipliers=multipliers,
        half_period_multipliers=half_multipliers,
        multiplier_group=np.asarray(group, dtype=np.int8),
        trivial_multiplier_error=trivial_error,
        symmetry_kind=kind,
        stable=bool(np.all(np.abs(multipliers) < 1.0)),
        test_functions=tests,
        iterations=iterations,
        residual=residual,
        status=status,
        message=ORBIT_STATUS[status],
    )


def _monodromy_and_kind(problem: _Shooting, x0: np.ndarray, period: float, parameter: float,
                        flows: list[_Flow]) -> tuple[np.ndarray, np.ndarray | None, int]:
    """The monodromy M, the half-period map G (kind 2) and the symmetry kind.

    Kind 2 with half-period shooting (M = G^2); otherwise kind 1 when S x0 = x0,
    kind 2 when the flow over half a period maps x0 to S x0, else kind 0 (all
    to a relative tolerance of :data:`_SYMMETRY_TOLERANCE`).
    """
    product = np.eye(problem.n)
    for flow in flows:
        product = flow.transition @ product
    symmetry = problem.symmetry
    if problem.half:
        assert symmetry is not None
        half_map = symmetry @ product
        return half_map @ half_map, half_map, 2
    if symmetry is None:
        return product, None, 0
    scale = 1.0 + float(np.max(np.abs(x0)))
    if np.max(np.abs(symmetry @ x0 - x0)) <= _SYMMETRY_TOLERANCE * scale:
        return product, None, 1
    half = _flow(problem.field, x0, 0.5 * period, parameter, False,
                 problem.integrator, problem.rtol, problem.atol)
    if half.success and (
        np.max(np.abs(half.end - symmetry @ x0)) <= _SYMMETRY_TOLERANCE * scale
    ):
        return product, symmetry @ half.transition, 2
    return product, None, 0


Characterised = tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, float]]
"""(multipliers, half-period multipliers, multiplier group, test functions)."""


def _half_period_symmetric(f0: np.ndarray, half_map: np.ndarray) -> Characterised:
    """Kind 2: eigenvalues rho of G on f0^perp, multipliers rho^2; rho = -1 breaks symmetry."""
    complement = _orthonormal_complement(f0)
    tests: dict[str, float] = {}
    rho = np.linalg.eigvals(complement.T @ half_map @ complement)
    multipliers = rho**2
    group = np.where(np.abs(rho.imag) > 1e-12, 0, np.sign(rho.real)).astype(np.int8)
    multipliers, rho, group = _sorted(multipliers, rho, group)
    tests["plus"] = float(np.prod(rho - 1.0).real)
    tests["symmetry_breaking"] = float(np.prod(rho + 1.0).real)
    return multipliers, rho, group, tests


def _pointwise_symmetric(f0: np.ndarray, monodromy: np.ndarray,
                         symmetry: np.ndarray) -> Characterised:
    """Kind 1: M split on Fix S (without f0) and its complement; +1 on the complement
    breaks symmetry."""
    nan_vector = np.full(f0.size - 1, np.nan + 0j)
    tests: dict[str, float] = {}
    values, vectors = np.linalg.eigh(0.5 * (symmetry + symmetry.T))
    plus_space = vectors[:, values > 0]
    minus_space = vectors[:, values < 0]
    inside = plus_space @ _orthonormal_complement(plus_space.T @ f0)
    symmetric = np.linalg.eigvals(inside.T @ monodromy @ inside)
    antisymmetric = np.linalg.eigvals(minus_space.T @ monodromy @ minus_space)
    multipliers = np.concatenate([symmetric, antisymmetric])
    group = np.concatenate([np.ones(symmetric.size), -np.ones(antisymmetric.size)])
    multipliers, group = _sorted(multipliers, group.astype(np.int8))
    tests["plus"] = float(np.prod(symmetric - 1.0).real)
    tests["symmetry_breaking"] = float(np.prod(antisymmetric - 1.0).real)
    return multipliers, nan_vector, group, tests


def _asymmetric(f0: np.ndarray, monodromy: np.ndarray) -> Characterised:
    """Kind 0: the eigenvalues of M on f0^perp (the Poincare-map Jacobian)."""
    complement = _orthonormal_complement(f0)
    nan_vector = np.full(f0.size - 1, np.nan + 0j)
    tests: dict[str, float] = {}
    multipliers = np.linalg.eigvals(complement.T @ monodromy @ complement)
    (multipliers,) = _sorted(multipliers)
    group = np.zeros(f0.size - 1, dtype=np.int8)
    tests["plus"] = float(np.prod(multipliers - 1.0).real)
    tests["symmetry_breaking"] = float("nan")
    return multipliers, nan_vector, group, tests
