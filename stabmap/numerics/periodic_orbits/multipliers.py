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
    """Multipliers, symmetry kind and test functions of a converged orbit."""
    n = problem.n
    states, period, parameter = problem.split(y)
    x0 = states[0]
    f0 = problem.field.value(x0, parameter)
    product = np.eye(n)
    for flow in flows:
        product = flow.transition @ product
    symmetry = problem.symmetry
    kind = 0
    half_map: np.ndarray | None = None
    if problem.half:
        assert symmetry is not None
        half_map = symmetry @ product
        monodromy = half_map @ half_map
        kind = 2
    else:
        monodromy = product
        if symmetry is not None:
            scale = 1.0 + float(np.max(np.abs(x0)))
            if np.max(np.abs(symmetry @ x0 - x0)) <= _SYMMETRY_TOLERANCE * scale:
                kind = 1
            else:
                half = _flow(problem.field, x0, 0.5 * period, parameter, False,
                             problem.integrator, problem.rtol, problem.atol)
                if half.success and (
                    np.max(np.abs(half.end - symmetry @ x0)) <= _SYMMETRY_TOLERANCE * scale
                ):
                    kind = 2
                    half_map = symmetry @ half.transition
    complement = _orthonormal_complement(f0)
    nan_vector = np.full(n - 1, np.nan + 0j)
    tests: dict[str, float] = {}
    if kind == 2:
        assert half_map is not None
        rho = np.linalg.eigvals(complement.T @ half_map @ complement)
        multipliers = rho**2
        group = np.where(np.abs(rho.imag) > 1e-12, 0, np.sign(rho.real)).astype(np.int8)
        multipliers, rho, group = _sorted(multipliers, rho, group)
        tests["plus"] = float(np.prod(rho - 1.0).real)
        tests["symmetry_breaking"] = float(np.prod(rho + 1.0).real)
        half_multipliers = rho
    elif kind == 1:
        assert symmetry is not None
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
        half_multipliers = nan_vector
    else:
        multipliers = np.linalg.eigvals(complement.T @ monodromy @ complement)
        (multipliers,) = _sorted(multipliers)
        group = np.zeros(n - 1, dtype=np.int8)
        tests["plus"] = float(np.prod(multipliers - 1.0).real)
        tests["symmetry_breaking"] = float("nan")
        half_multipliers = nan_vector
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
