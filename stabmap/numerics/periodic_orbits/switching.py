"""Branch switching at period doubling, symmetry breaking and branch points.

The first cycle of the new branch solves the shooting equations (period 2T
at a period doubling) with p free and the constraint <v, x_0 - x*> = d along
the critical eigenvector v stored in the bifurcation."""

from __future__ import annotations

from typing import Any

import numpy as np

from stabmap.numerics.periodic_orbits.continuation import _empty_branch, continue_periodic_orbits
from stabmap.numerics.periodic_orbits.flow import JacobianFunction, Rhs
from stabmap.numerics.periodic_orbits.multipliers import _characterise
from stabmap.numerics.periodic_orbits.results import CycleBifurcation, PeriodicOrbitBranch
from stabmap.numerics.periodic_orbits.shooting import _newton, _setup


def switch_branch(
    rhs: Rhs,
    bifurcation: CycleBifurcation,
    parameter_bounds: tuple[float, float],
    *,
    distance: float = 1e-2,
    step: float = 0.01,
    jacobian: JacobianFunction | None = None,
    parameter_derivative: JacobianFunction | None = None,
    segments: int = 1,
    symmetry: np.ndarray | None = None,
    integrator: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-12,
    tolerance: float = 1e-9,
    max_iterations: int = 12,
    vectorized: bool = False,
    **options: Any,
) -> PeriodicOrbitBranch:
    """Continue the branch that bifurcates at a period doubling or (symmetry-)branch point.

    Parameters
    ----------
    rhs
        ``rhs(state, parameter) -> (n,)``, as for the branch the bifurcation came from.
    bifurcation
        A located :class:`CycleBifurcation` of kind period_doubling,
        symmetry_breaking or branch_point (with a finite ``direction``).
    parameter_bounds
        (p_min, p_max) of the new branch.
    distance
        Offset d of the first new cycle along the critical direction [state units].
    step
        Continuation step (its sign is ignored: the new branch is followed away
        from the bifurcation, on the side where its first cycle lies).
    jacobian, parameter_derivative, segments, symmetry, integrator, rtol, atol,
    tolerance, max_iterations, vectorized
        As :func:`continue_periodic_orbits` (full-period shooting always: the
        new cycles are asymmetric).
    **options
        Further keywords of :func:`continue_periodic_orbits` (e.g. ``measure``,
        ``max_points``, ``max_step``).

    Returns
    -------
    PeriodicOrbitBranch
        The new branch, starting at the first cycle found (status 3 if it was
        not found, 6 for a kind without a critical direction).

    Notes
    -----
    At a pitchfork (symmetry breaking), a branch point, or a period doubling
    seen as a pitchfork of the 2T-periodic problem, the new branch leaves
    (x*, T*, p*) tangent to the critical eigenvector v (Kuznetsov 2004, sec.
    10.3.2; Seydel 2010, sec. 5.6 "branch switching"). The first new cycle is
    found by Newton on the shooting and phase equations (period 2T* for
    period doubling) with p free and the constraint <v, x_0 - x*> = d, which
    excludes the old branch when that is transversal to v (for symmetry
    breaking and period doubling it is). The continuation then proceeds with
    the sign of p - p* of that cycle.
    """
    state = np.asarray(bifurcation.state, dtype=float)
    n = state.size
    direction = np.asarray(bifurcation.direction, dtype=float)
    switchable = ("period_doubling", "symmetry_breaking", "branch_point")
    if bifurcation.kind not in switchable or direction.shape != (n,) or not np.all(
        np.isfinite(direction)
    ):
        return _empty_branch(n, 6)
    factor = 2.0 if bifurcation.kind == "period_doubling" else 1.0
    period = factor * bifurcation.period
    parameter = float(bifurcation.parameter)
    problem, start = _setup(rhs, state + distance * direction, period, parameter, jacobian,
                            parameter_derivative, segments, symmetry, False, integrator, rtol,
                            atol, vectorized)
    constraint = np.zeros(problem.size)
    constraint[:n] = direction
    correction = _newton(problem, start, state, problem.field.value(state, parameter),
                         constraint, float(direction @ state) + distance, True, tolerance,
                         max_iterations)
    if correction.status != 0:
        return _empty_branch(n, 3)
    first = _characterise(problem, correction.y, correction.flows, correction.iterations,
                          correction.residual, 0)
    if first.status != 0:
        return _empty_branch(n, 3)
    side = 1.0 if first.parameter >= parameter else -1.0
    guess = first.segment_states if segments > 1 else first.state
    return continue_periodic_orbits(
        rhs, guess, first.period, first.parameter, parameter_bounds, step=side * abs(step),
        jacobian=jacobian, parameter_derivative=parameter_derivative, segments=segments,
        symmetry=symmetry, integrator=integrator, rtol=rtol, atol=atol, tolerance=tolerance,
        max_iterations=max_iterations, vectorized=vectorized, **options,
    )
