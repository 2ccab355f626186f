"""Continuation of a branch of periodic orbits: pseudo-arclength or natural, with step control."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from stabmap.numerics.periodic_orbits.bifurcations import _detect
from stabmap.numerics.periodic_orbits.equations import _Shooting
from stabmap.numerics.periodic_orbits.flow import JacobianFunction, Measure, Rhs, sample_orbit
from stabmap.numerics.periodic_orbits.multipliers import _characterise
from stabmap.numerics.periodic_orbits.results import (
    BRANCH_STATUS,
    CONTINUATION_METHODS,
    PeriodicOrbitBranch,
    _Point,
)
from stabmap.numerics.periodic_orbits.shooting import _newton, _setup


def _half_peak_to_peak(states: np.ndarray) -> np.ndarray:
    return 0.5 * (np.max(states, axis=0) - np.min(states, axis=0))


def _tangent(jacobian: np.ndarray, previous: np.ndarray) -> np.ndarray | None:
    """Unit null vector of the (N-1, N) Jacobian, oriented along ``previous``."""
    bordered = np.vstack([jacobian, previous])
    right = np.zeros(jacobian.shape[1])
    right[-1] = 1.0
    try:
        tangent = np.linalg.solve(bordered, right)
    except np.linalg.LinAlgError:
        return None
    norm = np.linalg.norm(tangent)
    if not np.isfinite(norm) or norm == 0.0:
        return None
    tangent = tangent / norm
    return tangent if tangent @ previous >= 0.0 else -tangent


def continue_periodic_orbits(
    rhs: Rhs,
    state: np.ndarray,
    period: float,
    parameter: float,
    parameter_bounds: tuple[float, float],
    *,
    step: float = 0.01,
    min_step: float = 1e-6,
    max_step: float = 0.1,
    max_points: int = 200,
    method: Literal["pseudo_arclength", "natural"] = "pseudo_arclength",
    jacobian: JacobianFunction | None = None,
    parameter_derivative: JacobianFunction | None = None,
    segments: int = 1,
    symmetry: np.ndarray | None = None,
    enforce_half_period_symmetry: bool = False,
    measure: Measure | None = None,
    samples: int = 256,
    locate: bool = True,
    locate_tolerance: float = 1e-8,
    max_period: float = np.inf,
    collapse_tolerance: float = 1e-6,
    integrator: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-12,
    tolerance: float = 1e-9,
    max_iterations: int = 12,
    vectorized: bool = False,
) -> PeriodicOrbitBranch:
    """Continue a branch of periodic orbits in p, detecting and locating bifurcations.

    Parameters
    ----------
    rhs
        ``rhs(state, parameter) -> (n,)``.
    state, period, parameter
        A point near the first cycle (shape (n,) or (segments, n)), its period
        and parameter; the first point is corrected at fixed p.
    parameter_bounds
        (p_min, p_max): the continuation stops on leaving this interval, with a
        last point corrected onto the bound it crossed.
    step
        Initial step (arclength, or in p for "natural"); its sign is the
        initial direction in p.
    min_step, max_step
        Bounds of the adaptive step |ds|.
    max_points
        Upper bound on branch points.
    method
        "pseudo_arclength" (passes folds) or "natural" (p stepped; stops at folds).
    jacobian, parameter_derivative
        Optional exact Df(x, p) (n, n) and df/dp(x, p) (n,).
    segments
        Shooting segments m.
    symmetry, enforce_half_period_symmetry
        As :func:`find_periodic_orbit`; enables symmetry-breaking detection.
    measure
        Amplitude functional: ``measure(states) -> scalar or array`` on
        ``samples`` equispaced states of one period, shape (samples, n);
        default: half the peak-to-peak excursion of each state, (n,).
    samples
        Samples per orbit for ``measure``.
    locate
        Locate bifurcations (otherwise report the interval midpoint).
    locate_tolerance
        Absolute tolerance on the arclength of a located point.
    max_period
        Stop when T exceeds it.
    collapse_tolerance
        Stop when the largest half peak-to-peak excursion falls below
        ``collapse_tolerance * (1 + max|x|)`` (the branch reached a Hopf
        point), or when f(x_0) reverses (the step jumped across it).
    integrator, rtol, atol, tolerance, max_iterations, vectorized
        As :func:`find_periodic_orbit`.

    Returns
    -------
    PeriodicOrbitBranch
        Arrays per point and the bifurcations; ``status`` says why it stopped.

    Notes
    -----
    Pseudo-arclength (Keller 1977; Doedel's AUTO notes): with y = (X, T, p),
    the shooting and phase equations F(y) = 0 ((N-1) rows, N unknowns) and the
    unit tangent t_k (F_y t_k = 0), the predictor y_k + ds t_k is corrected by
    Newton on F(y) = 0, t_k^T (y - y_k) = ds. The phase condition of each step
    uses the previous cycle: <f(x_k, p_k), x_0 - x_k> = 0. The step grows by
    1.5 after <= 3 Newton iterations, shrinks by 0.6 after >= 6, halves on
    failure or when the tangent turns by more than ~25 degrees.
    """
    if method not in CONTINUATION_METHODS:
        raise ValueError(f"unknown method {method!r}; valid: {', '.join(CONTINUATION_METHODS)}")
    low, high = min(parameter_bounds), max(parameter_bounds)
    problem, y = _setup(rhs, state, period, parameter, jacobian, parameter_derivative,
                        segments, symmetry, enforce_half_period_symmetry, integrator,
                        rtol, atol, vectorized)
    measure_function = measure if measure is not None else _half_peak_to_peak
    corrector = _Corrector(problem, method == "natural", 1.0 if step >= 0 else -1.0,
                           tolerance, max_iterations)

    def orbit_samples(point: _Point) -> np.ndarray:
        return _samples(problem, point, samples, integrator, rtol, atol)

    # first point: fixed p
    first_base = _Point(y, corrector.e_p * corrector.direction, None)  # type: ignore[arg-type]
    first = corrector(y, first_base, corrector.e_p, float(parameter))
    if first is None:
        return _empty_branch(problem.n, 3)
    points = [first]
    amplitudes = [np.asarray(measure_function(orbit_samples(first)))]
    ds = abs(step)
    resolve_step = max(min_step, 1e-3 * abs(step))
    status = 1
    while len(points) < max_points:
        current = points[-1]
        accepted, ds = _advance(corrector, points, ds, min_step, resolve_step)
        if accepted is None:
            status = 2
            break
        ds = _adapted_step(ds, accepted.orbit.iterations, min_step, max_step)
        clipped = _onto_bounds(corrector, current, accepted, low, high)
        if clipped is None:
            status = 0
            break
        accepted, p_new, at_bound = clipped
        if _through_equilibrium(problem, current, accepted, p_new):
            status = 5
            break
        sampled = orbit_samples(accepted)
        points.append(accepted)
        amplitudes.append(np.asarray(measure_function(sampled)))
        stop = _stop_status(accepted, sampled, max_period, collapse_tolerance, at_bound)
        if stop is not None:
            status = stop
            break

    bifurcations = _detect(problem, points, corrector.natural, locate, locate_tolerance,
                           corrector, corrector.e_p)
    return _branch(points, amplitudes, bifurcations, status)


class _Corrector:
    """Newton correction of a predicted point onto the branch, with its tangent and orbit.

    ``corrector(start, base, constraint, value)`` solves the shooting and phase
    equations (phase condition from ``base``) with the extra row
    ``constraint @ y = value``: fixed p (``constraint = e_p``) or the
    pseudo-arclength condition.  None where Newton, the tangent or the orbit's
    characterisation fails.
    """

    def __init__(self, problem: _Shooting, natural: bool, direction: float, tolerance: float,
                 max_iterations: int) -> None:
        self.problem = problem
        self.natural = natural
        self.direction = direction
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        self.e_p = np.zeros(problem.size)
        self.e_p[-1] = 1.0

    def __call__(self, start: np.ndarray, base: _Point, constraint: np.ndarray,
                 value: float) -> _Point | None:
        problem, n = self.problem, self.problem.n
        x_reference = base.y[:n]
        phase_direction = problem.field.value(x_reference, float(base.y[-1]))
        correction = _newton(problem, start, x_reference, phase_direction, constraint, value,
                             True, self.tolerance, self.max_iterations)
        if correction.status != 0:
            return None
        tangent = (self.e_p * self.direction if self.natural
                   else _tangent(correction.jacobian, base.tangent))
        if tangent is None:
            return None
        orbit = _characterise(problem, correction.y, correction.flows, correction.iterations,
                              correction.residual, 0)
        if orbit.status != 0:
            return None
        return _Point(correction.y, tangent, orbit)


def _advance(corrector: _Corrector, points: list[_Point], ds: float, min_step: float,
             resolve_step: float) -> tuple[_Point | None, float]:
    """One accepted step from the last point: predictor, corrector, step halving.

    Returns the new point (None when the step fell below ``min_step``) and the
    step it was taken with.
    """
    current = points[-1]
    natural, direction, e_p = corrector.natural, corrector.direction, corrector.e_p
    while ds >= min_step:
        if natural:
            predictor = current.y + ds * direction * e_p
            if len(points) >= 2:  # secant predictor in p
                previous = points[-2]
                dp = current.y[-1] - previous.y[-1]
                if dp != 0.0:
                    predictor = current.y + (ds * direction / dp) * (current.y - previous.y)
            candidate = corrector(predictor, current, e_p, float(current.y[-1] + ds * direction))
        else:
            predictor = current.y + ds * current.tangent
            value = float(current.tangent @ current.y + ds)
            candidate = corrector(predictor, current, current.tangent, value)
        if candidate is not None and (
            natural or float(candidate.tangent @ current.tangent) > 0.9
        ):
            if ds > resolve_step and _suspect_jump(current, candidate, natural):
                # a multiplier through +1 without a turning point is either a
                # genuine branch point (persists at any step) or a jump across
                # the gap of an imperfect one (disappears at a smaller step)
                ds = max(resolve_step, 0.25 * ds)
                continue
            return candidate, ds
        ds *= 0.5
    return None, ds


def _adapted_step(ds: float, iterations: int, min_step: float, max_step: float) -> float:
    """Grow the step by 1.5 after an easy correction (<= 3 iterations), shrink by 0.6
    after a hard one (>= 6)."""
    if iterations <= 3:
        return min(max_step, 1.5 * ds)
    if iterations >= 6:
        return max(min_step, 0.6 * ds)
    return ds


def _onto_bounds(corrector: _Corrector, current: _Point, accepted: _Point, low: float,
                 high: float) -> tuple[_Point, float, bool] | None:
    """The accepted point, or the last point exactly on the bound it crossed.

    Returns (point, its p, on the bound); None when the point on the bound
    cannot be corrected (the branch then ends at ``current``).
    """
    p_new = float(accepted.y[-1])
    if low <= p_new <= high:
        return accepted, p_new, False
    # last point exactly on the bound: corrected at fixed p from the
    # secant interpolation between the current and the rejected point
    bound = high if p_new > high else low
    p_current = float(current.y[-1])
    fraction = (bound - p_current) / (p_new - p_current)
    predictor = current.y + fraction * (accepted.y - current.y)
    end = corrector(predictor, current, corrector.e_p, bound) if fraction > 1e-9 else None
    if end is None:
        return None
    return end, bound, True


def _through_equilibrium(problem: _Shooting, current: _Point, accepted: _Point,
                         p_new: float) -> bool:
    """True when the step went through an equilibrium (the Hopf point).

    The section point's velocity then reverses: the "new" cycle is the old one
    traversed from the other side.
    """
    flow_before = problem.field.value(current.orbit.state, current.orbit.parameter)
    flow_after = problem.field.value(accepted.orbit.state, p_new)
    return float(flow_before @ flow_after) <= 0.0


def _stop_status(accepted: _Point, sampled: np.ndarray, max_period: float,
                 collapse_tolerance: float, at_bound: bool) -> int | None:
    """Why the branch ends at this (appended) point, as a BRANCH_STATUS code, or None."""
    if accepted.orbit.period > max_period:
        return 4
    excursion = float(np.max(_half_peak_to_peak(sampled)))
    if not excursion > collapse_tolerance * (1.0 + float(np.max(np.abs(sampled)))):
        return 5
    if at_bound:
        return 0
    return None


def _branch(points: list[_Point], amplitudes: list[np.ndarray], bifurcations: list[Any],
            status: int) -> PeriodicOrbitBranch:
    """The branch's arrays, one row per point."""
    orbits = [point.orbit for point in points]
    return PeriodicOrbitBranch(
        parameter=np.array([o.parameter for o in orbits]),
        period=np.array([o.period for o in orbits]),
        state=np.array([o.state for o in orbits]),
        amplitude=np.array(amplitudes),
        multipliers=np.array([o.multipliers for o in orbits]),
        half_period_multipliers=np.array([o.half_period_multipliers for o in orbits]),
        stable=np.array([o.stable for o in orbits]),
        symmetry_kind=np.array([o.symmetry_kind for o in orbits]),
        parameter_tangent=np.array([point.tangent[-1] for point in points]),
        orbits=orbits,
        bifurcations=bifurcations,
        status=status,
        message=BRANCH_STATUS[status],
    )


def _empty_branch(n: int, status: int) -> PeriodicOrbitBranch:
    empty = np.empty(0)
    return PeriodicOrbitBranch(
        parameter=empty, period=empty, state=np.empty((0, n)), amplitude=empty,
        multipliers=np.empty((0, n - 1), complex),
        half_period_multipliers=np.empty((0, n - 1), complex), stable=np.empty(0, bool),
        symmetry_kind=np.empty(0, int), parameter_tangent=empty, orbits=[],
        bifurcations=[], status=status, message=BRANCH_STATUS[status],
    )


def _suspect_jump(current: _Point, candidate: _Point, natural: bool) -> bool:
    """True when the +1 test function changes sign without a turning point."""
    before = current.orbit.test_functions.get("plus", np.nan)
    after = candidate.orbit.test_functions.get("plus", np.nan)
    turning = (not natural) and current.tangent[-1] * candidate.tangent[-1] < 0.0
    return bool(before * after < 0.0 and not turning)


def _jacobian_at(problem: _Shooting, point: _Point) -> np.ndarray:
    """Shooting + phase Jacobian at a point (phase row along f(x_0))."""
    evaluated = problem.evaluate(point.y, True)
    if evaluated is None:
        return np.full((problem.size - 1, problem.size), np.nan)
    _, matrix, _ = evaluated
    n = problem.n
    phase_row = np.zeros(problem.size)
    phase_row[:n] = problem.field.value(point.y[:n], float(point.y[-1]))
    return np.vstack([matrix, phase_row])


def _samples(
    problem: _Shooting, point: _Point, samples: int, integrator: str, rtol: float, atol: float
) -> np.ndarray:
    return sample_orbit(problem.field.rhs, point.orbit.state, point.orbit.period,
                        point.orbit.parameter, samples, integrator, rtol, atol)
