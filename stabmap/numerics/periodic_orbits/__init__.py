"""Periodic orbits of autonomous ODEs: shooting, Floquet multipliers, continuation.

Vehicle-agnostic: the system is a callable ``rhs(state, parameter) -> (n,)``
for x' = f(x, p), p a scalar (other parameters live in the closure; a
time-dependent signature f(x, t, p) is not used because the system is
autonomous). Optional callables: ``jacobian(state, parameter) -> (n, n)`` and
``parameter_derivative(state, parameter) -> (n,)``; otherwise central finite
differences (``vectorized=True`` lets them use one call on a (k, n) stack).

API in brief (what a model calls)::

    from stabmap.numerics.periodic_orbits import (
        find_periodic_orbit, continue_periodic_orbits, hopf_cycle_guess)

    guess = hopf_cycle_guess(x_star, q, omega, radius)        # from hopf.py data
    orbit = find_periodic_orbit(rhs, guess.state, guess.period, p)
    orbit.status == 0, orbit.period, orbit.state, orbit.multipliers, orbit.stable

    branch = continue_periodic_orbits(
        rhs, orbit.state, orbit.period, orbit.parameter,
        parameter_bounds=(p_min, p_max), step=0.01,
        symmetry=np.diag([-1, -1, 1, 1]),                     # optional, S f(x) = f(S x)
        measure=lambda states: np.max(np.abs(states[:, 0])))  # amplitude functional
    branch.parameter, branch.period, branch.amplitude, branch.multipliers, branch.stable
    for b in branch.bifurcations: b.kind, b.parameter, b.located

    # the asymmetric (or period-doubled) branch born at a located bifurcation
    new = switch_branch(rhs, branch.bifurcations[0], (p_min, p_max), step=0.01,
                        symmetry=S, measure=...)

Method (Seydel 2010, ch. 7; Doedel's AUTO notes, "periodic solutions"):
m-segment shooting (m = ``segments``, 1 = single shooting) on the unknowns
(x_0, ..., x_{m-1}, T) with

    phi_{T/m}(x_j) - x_{j+1} = 0  (j < m-1),   phi_{T/m}(x_{m-1}) - x_0 = 0,
    <f(x_ref, p_ref), x_0 - x_ref> = 0          (Poincare phase condition),

Newton's method with the monodromy from the variational equations
Phi' = Df(x) Phi, Phi(0) = I (and the parameter sensitivity s' = Df s + f_p
for continuation) integrated alongside x by scipy ``solve_ivp`` (a named
integrator of :data:`INTEGRATORS`). Multipliers are the eigenvalues of the
monodromy M = Phi_{m-1} ... Phi_0 without the trivial one: since M f(x_0) =
f(x_0), in an orthonormal basis Q of f(x_0)^perp the matrix Q^T M Q has exactly
the n - 1 nontrivial multipliers (the Poincare-map Jacobian), so the trivial
multiplier is removed by construction, not by picking the eigenvalue nearest 1.

Continuation (``method``): "pseudo_arclength" (Keller; the tangent is the null
vector of the shooting Jacobian in (x, T, p)) or "natural" (p stepped, secant
predictor); both with step control by Newton iteration count. A step across
which a multiplier crosses +1 without a turning point is retried at a quarter
of its length (down to 1e-3 of the initial step): a genuine branch point keeps
the crossing, while the narrow gap of an imperfect pitchfork (a symmetry
broken weakly, e.g. by one asymmetric aerodynamic term) is then resolved and
followed instead of jumped. The branch ends with a point on the parameter
bound it crosses, or where the cycle shrinks onto an equilibrium (Hopf point).

Bifurcations of cycles are detected by sign changes between branch points and
located by the Illinois method (:func:`stabmap.numerics.brackets.brent_batched`)
on the arclength of the secant between the two points, each trial point being
corrected back onto the branch:

    fold              dp/ds changes sign (turning point; a multiplier crosses +1)
    branch_point      prod(mu_i - 1) changes sign without a turning point
    period_doubling   prod(mu_i + 1) changes sign (a real multiplier crosses -1)
    neimark_sacker    prod_{i<j}(mu_i mu_j - 1) changes sign and the number of
                      complex multipliers outside the unit circle changes
    symmetry_breaking see below (only with ``symmetry``)

Symmetry. With an involution S (orthogonal, S^2 = I, S f(x, p) = f(S x, p)) a
cycle is classified (``symmetry_kind``) as 0 asymmetric (S maps it to another
cycle), 1 pointwise symmetric (S x(t) = x(t): it lies in Fix S) or 2 half-period
symmetric (x(t + T/2) = S x(t), e.g. a roll oscillation whose roll angle
changes sign after half a period). For kind 1, M commutes with S and splits
into the blocks on Fix S and on its complement; symmetry breaking is a
multiplier of the complement crossing +1. For kind 2, M = G^2 with the
half-period map G = S Phi(T/2) (Phi(T/2) the transition matrix over half a
period), G f(x_0) = f(x_0), and the nontrivial eigenvalues rho of G are square
roots of the multipliers: rho crossing +1 is a fold (or pitchfork) of
symmetric cycles, rho crossing -1 is symmetry breaking (a pitchfork creating a
pair of asymmetric cycles, mu = rho^2 crossing +1; Swift & Wiesenfeld 1984,
Kuznetsov 2004 sec. 7.4); period doubling of a kind-2 cycle would need
rho = +-i, which is not generic (Swift & Wiesenfeld). S must be an exact
symmetry of f: with a weakly asymmetric f pass ``symmetry=None`` (cycles are
then kind 0 and its imperfect pitchforks are followed, see above). The kind
is tested at each point with a relative tolerance of 1e-6 (integration and
Newton errors are ~1e-9). With ``enforce_half_period_symmetry=True`` the
shooting itself solves phi_{T/2}(x_0) = S x_0: half the integration time, and
the Newton matrix stays regular at symmetry breaking (in the full-period
formulation that point is a branch point of the shooting equations).

Branch switching (:func:`switch_branch`) at period doubling, symmetry breaking
and branch points: the first cycle of the new branch solves the shooting
equations (period 2T at a period doubling) with p free and the constraint
<v, x_0 - x*> = d along the critical eigenvector v stored in the bifurcation.

Status codes of an orbit (``PeriodicOrbit.status``): :data:`ORBIT_STATUS`;
of a branch (``PeriodicOrbitBranch.status``): :data:`BRANCH_STATUS`.

Modules: ``flow`` (the flow and its variational equations), ``results``
(orbit, branch and bifurcation records, status codes), ``equations`` (the
shooting equations), ``multipliers`` (nontrivial multipliers, symmetry kind),
``shooting`` (one orbit by Newton's method), ``continuation`` (a branch),
``bifurcations`` (test functions and their location), ``switching`` (branch
switching).  The names below are the package's API.

References
----------
Yu. A. Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., Springer
2004, ch. 1.5 (Poincare map, multipliers), 10.3 (continuation of cycles).
R. Seydel, *Practical Bifurcation and Stability Analysis*, 3rd ed., Springer
2010, ch. 7 (shooting, multiple shooting, test functions).
E. J. Doedel, *Lecture notes on numerical analysis of nonlinear equations*
(AUTO notes), sections on pseudo-arclength continuation and periodic solutions.
J. W. Swift, K. Wiesenfeld, "Suppression of period doubling in symmetric
systems", Phys. Rev. Lett. 52 (1984) 705.
"""

from __future__ import annotations

from stabmap.numerics.periodic_orbits.continuation import continue_periodic_orbits
from stabmap.numerics.periodic_orbits.extrema import periodic_extrema
from stabmap.numerics.periodic_orbits.flow import (
    INTEGRATORS,
    JacobianFunction,
    Measure,
    Rhs,
    sample_orbit,
)
from stabmap.numerics.periodic_orbits.results import (
    BIFURCATION_KINDS,
    BRANCH_STATUS,
    CONTINUATION_METHODS,
    ORBIT_STATUS,
    SYMMETRY_KINDS,
    CycleBifurcation,
    CycleGuess,
    PeriodicOrbit,
    PeriodicOrbitBranch,
)
from stabmap.numerics.periodic_orbits.shooting import find_periodic_orbit, hopf_cycle_guess
from stabmap.numerics.periodic_orbits.switching import switch_branch

__all__ = [
    "INTEGRATORS",
    "JacobianFunction",
    "Measure",
    "Rhs",
    "sample_orbit",
    "periodic_extrema",
    "BIFURCATION_KINDS",
    "BRANCH_STATUS",
    "CONTINUATION_METHODS",
    "ORBIT_STATUS",
    "SYMMETRY_KINDS",
    "CycleBifurcation",
    "CycleGuess",
    "PeriodicOrbit",
    "PeriodicOrbitBranch",
    "find_periodic_orbit",
    "hopf_cycle_guess",
    "continue_periodic_orbits",
    "switch_branch",
]
