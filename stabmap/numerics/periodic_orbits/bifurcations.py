"""Bifurcations of cycles between two branch points: test functions, location, critical direction.

Detected by sign changes of the test functions (fold, branch point, period
doubling, Neimark-Sacker, symmetry breaking) and located by the Illinois method
on the arclength of the secant, each trial point corrected back onto the branch."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from stabmap.numerics.brackets import brent_batched
from stabmap.numerics.periodic_orbits.equations import _Shooting
from stabmap.numerics.periodic_orbits.multipliers import _orthonormal_complement
from stabmap.numerics.periodic_orbits.results import CycleBifurcation, PeriodicOrbit, _Point


def _detect(
    problem: _Shooting,
    points: list[_Point],
    natural: bool,
    locate: bool,
    locate_tolerance: float,
    correct: Callable[[np.ndarray, _Point, np.ndarray, float], _Point | None],
    e_p: np.ndarray,
) -> list[CycleBifurcation]:
    """Sign changes of the test functions between neighbours, then location."""
    found: list[CycleBifurcation] = []
    for k in range(len(points) - 1):
        left, right = points[k], points[k + 1]
        tests_left, tests_right = left.orbit.test_functions, right.orbit.test_functions

        def changed(name: str, tl: dict[str, float] = tests_left,
                    tr: dict[str, float] = tests_right) -> bool:
            a, b = tl.get(name, np.nan), tr.get(name, np.nan)
            return bool(np.isfinite(a) and np.isfinite(b) and a * b < 0.0)

        same_kind = left.orbit.symmetry_kind == right.orbit.symmetry_kind
        turning = (not natural) and left.tangent[-1] * right.tangent[-1] < 0.0
        kinds: list[tuple[str, str]] = []
        if turning:
            kinds.append(("fold", "tangent"))
        elif changed("plus") and same_kind:
            kinds.append(("branch_point", "plus"))
        if changed("period_doubling"):
            kinds.append(("period_doubling", "period_doubling"))
        if changed("neimark_sacker") and (
            tests_left["complex_unstable"] != tests_right["complex_unstable"]
        ):
            kinds.append(("neimark_sacker", "neimark_sacker"))
        if same_kind and left.orbit.symmetry_kind > 0 and changed("symmetry_breaking"):
            kinds.append(("symmetry_breaking", "symmetry_breaking"))
        for kind, test in kinds:
            found.append(_locate(problem, left, right, k, kind, test, natural, locate,
                                 locate_tolerance, correct, e_p))
    return found


def _locate(
    problem: _Shooting,
    left: _Point,
    right: _Point,
    interval: int,
    kind: str,
    test: str,
    natural: bool,
    locate: bool,
    locate_tolerance: float,
    correct: Callable[[np.ndarray, _Point, np.ndarray, float], _Point | None],
    e_p: np.ndarray,
) -> CycleBifurcation:
    """Root of the test function along the secant direction from ``left``."""
    secant = right.y - left.y
    direction = e_p.copy() if natural else left.tangent.copy()
    if natural:
        direction *= np.sign(secant[-1]) or 1.0
    length = float(direction @ secant)
    cache: dict[float, _Point | None] = {0.0: left, length: right}

    def point_at(sigma: float) -> _Point | None:
        if sigma not in cache:
            predictor = left.y + (sigma / length) * secant
            cache[sigma] = correct(predictor, left, direction, float(direction @ left.y + sigma))
        return cache[sigma]

    def value_of(point: _Point | None) -> float:
        if point is None:
            return float("nan")
        if test == "tangent":
            return float(point.tangent[-1])
        return float(point.orbit.test_functions[test])

    def function(sigma: np.ndarray) -> np.ndarray:
        return np.array([value_of(point_at(float(s))) for s in np.atleast_1d(sigma)])

    located = False
    best: _Point | None = None
    if locate and length > 0.0:
        root, converged = brent_batched(
            function, np.array([0.0]), np.array([length]), xtol=locate_tolerance, rtol=0.0
        )
        if converged[0]:
            best = point_at(float(root[0]))
            located = best is not None
    if best is None:
        # not located: the secant midpoint stands in for the bifurcation
        a, b = left.orbit, right.orbit
        return CycleBifurcation(
            kind=kind, parameter=0.5 * (a.parameter + b.parameter),
            period=0.5 * (a.period + b.period), state=0.5 * (a.state + b.state),
            multipliers=0.5 * (a.multipliers + b.multipliers), interval=interval, located=False,
        )
    orbit = best.orbit
    return CycleBifurcation(
        kind=kind, parameter=orbit.parameter, period=orbit.period, state=orbit.state,
        multipliers=orbit.multipliers, interval=interval, located=located,
        direction=_critical_direction(problem, orbit, kind),
    )


def _real_unit(vector: np.ndarray) -> np.ndarray:
    """A real unit vector along a (real-eigenvalue) complex eigenvector."""
    vector = vector * np.exp(-1j * np.angle(vector[np.argmax(np.abs(vector))]))
    real = np.real(vector)
    return real / np.linalg.norm(real)


def _eigenvector_nearest(matrix: np.ndarray, target: float) -> np.ndarray:
    values, vectors = np.linalg.eig(matrix)
    return vectors[:, int(np.argmin(np.abs(values - target)))]


def _critical_direction(problem: _Shooting, orbit: PeriodicOrbit, kind: str) -> np.ndarray:
    """State-space direction of the bifurcating branch (see CycleBifurcation)."""
    n = problem.n
    f0 = problem.field.value(orbit.state, orbit.parameter)
    complement = _orthonormal_complement(f0)
    if kind == "period_doubling":
        return _real_unit(_eigenvector_nearest(orbit.monodromy, -1.0))
    half_map = orbit.half_period_map
    if kind == "symmetry_breaking" and orbit.symmetry_kind == 2 and half_map is not None:
        reduced = complement.T @ half_map @ complement
        return _real_unit(complement @ _eigenvector_nearest(reduced, -1.0))
    if kind == "symmetry_breaking" and orbit.symmetry_kind == 1 and problem.symmetry is not None:
        values, vectors = np.linalg.eigh(0.5 * (problem.symmetry + problem.symmetry.T))
        minus_space = vectors[:, values < 0]
        block = minus_space.T @ orbit.monodromy @ minus_space
        return _real_unit(minus_space @ _eigenvector_nearest(block, 1.0))
    if kind == "branch_point":
        reduced = complement.T @ orbit.monodromy @ complement
        return _real_unit(complement @ _eigenvector_nearest(reduced, 1.0))
    return np.full(n, np.nan)
