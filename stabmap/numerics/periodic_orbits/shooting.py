"""One periodic orbit by shooting: Newton's method on the shooting equations, the starting guess."""

from __future__ import annotations

import numpy as np

from stabmap.numerics.periodic_orbits.equations import _Correction, _Shooting
from stabmap.numerics.periodic_orbits.flow import (
    JacobianFunction,
    Rhs,
    _check_integrator,
    _Flow,
    _flow,
    _VectorField,
)
from stabmap.numerics.periodic_orbits.multipliers import _characterise
from stabmap.numerics.periodic_orbits.results import ORBIT_STATUS, CycleGuess, PeriodicOrbit


def _newton(
    problem: _Shooting,
    start: np.ndarray,
    reference_state: np.ndarray,
    reference_direction: np.ndarray,
    constraint: np.ndarray,
    constraint_value: float,
    with_sensitivity: bool,
    tolerance: float,
    max_iterations: int,
) -> _Correction:
    """Newton on shooting + phase + one linear constraint c^T y = value.

    Fixed-parameter shooting is the constraint c = e_p; pseudo-arclength is
    c = tangent. Backtracking halves a step that increases the residual.
    """
    m, n = problem.segments, problem.n
    y = start.astype(float).copy()
    failed = _Correction(y, 0, 2, float("nan"), np.zeros((m * n + 1, m * n + 2)), [])

    def full_residual(
        point: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, list[_Flow]] | None:
        evaluated = problem.evaluate(point, with_sensitivity)
        if evaluated is None:
            return None
        shooting, matrix, flows = evaluated
        phase = float(reference_direction @ (point[:n] - reference_state))
        rest = float(constraint @ point - constraint_value)
        value = np.concatenate([shooting, [phase, rest]])
        phase_row = np.zeros(m * n + 2)
        phase_row[:n] = reference_direction
        jac = np.vstack([matrix, phase_row, constraint])
        return value, jac, flows

    evaluated = full_residual(y)
    if evaluated is None:
        return failed
    value, jac, flows = evaluated
    norm = float(np.max(np.abs(value)))
    scale = 1.0 + float(np.max(np.abs(y)))
    for iteration in range(1, max_iterations + 1):
        try:
            delta = np.linalg.solve(jac, -value)
        except np.linalg.LinAlgError:
            return _Correction(y, iteration, 3, norm, jac[:-1], flows)
        if not np.all(np.isfinite(delta)):
            return _Correction(y, iteration, 4, norm, jac[:-1], flows)
        step_size = float(np.max(np.abs(delta)))
        if step_size <= tolerance * scale:
            # the error of y is ~ |delta|: y + delta is converged to ~ |delta|^2
            return _Correction(y + delta, iteration, 0, norm, jac[:-1], flows)
        # backtracking: accept the first of delta, delta/2, ..., delta/16 that
        # lowers the residual; none does -> no convergence (cheap failure near folds)
        fraction = 1.0
        trial_evaluated = None
        for _ in range(5):
            trial = y + fraction * delta
            fraction *= 0.5
            if problem.split(trial)[1] <= 0.0:
                continue
            candidate = full_residual(trial)
            if candidate is not None and float(np.max(np.abs(candidate[0]))) < norm:
                trial_evaluated = candidate
                break
        if trial_evaluated is None:
            return _Correction(y, iteration, 1, norm, jac[:-1], flows)
        y = trial
        value, jac, flows = trial_evaluated
        norm = float(np.max(np.abs(value)))
    return _Correction(y, max_iterations, 1, norm, jac[:-1], flows)


def _setup(
    rhs: Rhs,
    state: np.ndarray,
    period: float,
    parameter: float,
    jacobian: JacobianFunction | None,
    parameter_derivative: JacobianFunction | None,
    segments: int,
    symmetry: np.ndarray | None,
    enforce_half_period_symmetry: bool,
    integrator: str,
    rtol: float,
    atol: float,
    vectorized: bool,
) -> tuple[_Shooting, np.ndarray]:
    """Validate inputs (once, at the entry) and build the problem and first y."""
    _check_integrator(integrator)
    if segments < 1:
        raise ValueError(f"segments must be >= 1, got {segments}")
    start = np.asarray(state, dtype=float)
    n = start.shape[-1]
    if symmetry is not None:
        symmetry = np.asarray(symmetry, dtype=float)
        if symmetry.shape != (n, n):
            raise ValueError(f"symmetry must have shape {(n, n)}, got {symmetry.shape}")
        if not np.allclose(symmetry @ symmetry, np.eye(n)) or not np.allclose(
            symmetry, symmetry.T
        ):
            raise ValueError("symmetry must be a symmetric involution (S = S^T, S^2 = I)")
    if enforce_half_period_symmetry and symmetry is None:
        raise ValueError("enforce_half_period_symmetry needs a symmetry matrix")
    field_ = _VectorField(rhs, jacobian, parameter_derivative, vectorized)
    problem = _Shooting(field_, n, segments, symmetry, enforce_half_period_symmetry,
                        integrator, rtol, atol)
    if start.ndim == 2:
        if start.shape[0] != segments:
            raise ValueError(f"state has {start.shape[0]} segment rows, segments={segments}")
        states = start
    else:
        # segment starts by integrating the guess: adequate for moderately
        # unstable cycles; pass (segments, n) starts for strongly unstable ones
        starts = [start]
        duration = problem.fraction * period / segments
        for _ in range(segments - 1):
            flow = _flow(field_, starts[-1], duration, parameter, False, integrator, rtol, atol)
            starts.append(flow.end if flow.success else starts[-1])
        states = np.array(starts)
    return problem, problem.pack(states, period, parameter)


def find_periodic_orbit(
    rhs: Rhs,
    state: np.ndarray,
    period: float,
    parameter: float,
    *,
    jacobian: JacobianFunction | None = None,
    segments: int = 1,
    symmetry: np.ndarray | None = None,
    enforce_half_period_symmetry: bool = False,
    integrator: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-12,
    tolerance: float = 1e-9,
    max_iterations: int = 25,
    vectorized: bool = False,
) -> PeriodicOrbit:
    """Periodic orbit of x' = f(x, p) near (x0, T) by (multiple) shooting.

    Parameters
    ----------
    rhs
        ``rhs(state, parameter) -> (n,)``.
    state
        Initial guess x0, shape (n,), or segment starts, shape (segments, n).
    period
        Initial guess T [time units] (the full period, also with
        ``enforce_half_period_symmetry``).
    parameter
        p (fixed).
    jacobian
        Optional ``jacobian(state, parameter) -> (n, n)``.
    segments
        Number of shooting segments m (1: single shooting; more for strongly
        unstable cycles, whose single-shot map is ill-conditioned).
    symmetry
        Optional involution S with S f(x, p) = f(S x, p), S = S^T, S^2 = I.
    enforce_half_period_symmetry
        Solve phi_{T/2}(x0) = S x0 (cycles with x(t + T/2) = S x(t)).
    integrator
        Name from :data:`INTEGRATORS`.
    rtol, atol
        Integration tolerances (tight by default: multipliers inherit them).
    tolerance
        Newton stops when max|dy| <= tolerance (1 + max|y|).
    max_iterations
        Upper bound on Newton iterations.
    vectorized
        ``rhs`` accepts (k, n) stacks (finite-difference Jacobian in one call).

    Returns
    -------
    PeriodicOrbit
        ``status`` 0 on convergence; failures are a status, never an exception
        (bad arguments raise ``ValueError`` at the entry).

    Notes
    -----
    Newton on G(X, T) = 0 with the Poincare phase condition
    <f(x0_guess), x_0 - x0_guess> = 0 (Seydel 2010, sec. 7.3); the Jacobian
    blocks are the segment transition matrices, -I (or -S), and f(x_j(T/m)) / m
    for the period. At convergence the Newton step is O(tolerance) and the
    multipliers are accurate to about max(rtol, tolerance) times the
    conditioning of M.

    Without ``jacobian`` the variational equations use a central-difference
    Jacobian whose rounding noise is ~eps^(2/3) ~ 4e-11 relative; an rtol much
    below 1e-10 then only makes the integrator chase that noise (tiny steps).
    Give ``jacobian`` for tighter work.
    """
    problem, y = _setup(rhs, state, period, parameter, jacobian, None, segments, symmetry,
                        enforce_half_period_symmetry, integrator, rtol, atol, vectorized)
    n = problem.n
    reference = y[:n].copy()
    direction = problem.field.value(reference, parameter)
    constraint = np.zeros(problem.size)
    constraint[-1] = 1.0
    correction = _newton(problem, y, reference, direction, constraint, float(parameter),
                         False, tolerance, max_iterations)
    if correction.status != 0 and not correction.flows:
        return _failed_orbit(problem, correction)
    return _characterise(problem, correction.y, correction.flows, correction.iterations,
                         correction.residual, correction.status)


def _failed_orbit(problem: _Shooting, correction: _Correction) -> PeriodicOrbit:
    states, period, parameter = problem.split(correction.y)
    n = problem.n
    nan_vector = np.full(n - 1, np.nan + 0j)
    return PeriodicOrbit(
        state=states[0].copy(), period=period, parameter=parameter,
        segment_states=states.copy(), monodromy=np.full((n, n), np.nan), half_period_map=None,
        multipliers=nan_vector, half_period_multipliers=nan_vector,
        multiplier_group=np.zeros(n - 1, dtype=np.int8), trivial_multiplier_error=float("nan"),
        symmetry_kind=0, stable=False, test_functions={}, iterations=correction.iterations,
        residual=correction.residual, status=correction.status,
        message=ORBIT_STATUS[correction.status],
    )


def hopf_cycle_guess(
    equilibrium: np.ndarray,
    eigenvector: np.ndarray,
    frequency: float,
    radius: float,
) -> CycleGuess:
    """Small cycle near a Hopf point: x(0) = x* + 2 r Re(q), T = 2 pi / omega.

    Parameters
    ----------
    equilibrium
        x*, shape (n,).
    eigenvector
        Critical right eigenvector q (A q = i omega q), complex, shape (n,);
        with Kuznetsov's normalisation <q, q> = 1 (as from
        :func:`stabmap.numerics.hopf.hopf_analysis`) ``radius`` is rho.
    frequency
        omega [rad per time unit].
    radius
        r, e.g. ``HopfPoint.predicted_radius(p)`` = sqrt(-(d mu/dp)(p - p*) /
        (omega l1)).

    Returns
    -------
    CycleGuess
        x(0) = x* + 2 r Re(q) (phase 0 of x* + 2 r Re(q e^{i omega t})) and
        T = 2 pi / omega; the O(r^2) errors are removed by the shooting.
    """
    q = np.asarray(eigenvector, dtype=complex)
    state = np.asarray(equilibrium, dtype=float) + 2.0 * radius * np.real(q)
    return CycleGuess(state=state, period=2.0 * np.pi / frequency)
