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

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from scipy.integrate import solve_ivp

from stabmap.numerics.brackets import brent_batched

Rhs = Callable[[np.ndarray, float], np.ndarray]
JacobianFunction = Callable[[np.ndarray, float], np.ndarray]
Measure = Callable[[np.ndarray], np.ndarray | float]

INTEGRATORS: tuple[str, ...] = ("DOP853", "Radau", "BDF", "LSODA", "RK45")
"""Names accepted as ``integrator`` (scipy ``solve_ivp`` methods). DOP853 for
non-stiff systems at tight tolerances; Radau/BDF for stiff ones (they get the
block-diagonal Jacobian of the augmented system)."""

CONTINUATION_METHODS: tuple[str, ...] = ("pseudo_arclength", "natural")

ORBIT_STATUS: dict[int, str] = {
    0: "converged",
    1: "Newton iteration did not converge",
    2: "integration failed",
    3: "singular Newton matrix",
    4: "non-finite values",
    5: "degenerate orbit (non-positive period or collapsed onto an equilibrium)",
}

BRANCH_STATUS: dict[int, str] = {
    0: "parameter bound reached",
    1: "maximum number of points reached",
    2: "step below minimum (corrector failed: fold in natural continuation, or lost)",
    3: "initial orbit not converged",
    4: "period exceeded max_period (approach to a homoclinic orbit?)",
    5: "orbit collapsed onto an equilibrium (Hopf point reached)",
    6: "no branch to switch to (bifurcation kind without a critical direction)",
}

BIFURCATION_KINDS: tuple[str, ...] = (
    "fold", "branch_point", "period_doubling", "neimark_sacker", "symmetry_breaking",
)

SYMMETRY_KINDS: dict[int, str] = {
    0: "asymmetric (or no symmetry given)",
    1: "pointwise symmetric, S x(t) = x(t)",
    2: "half-period symmetric, x(t + T/2) = S x(t)",
}

_EPS = np.finfo(float).eps
_DIFFERENCE_STEP = _EPS ** (1.0 / 3.0)  # central differences: O(h^2) + O(eps/h)
# A cycle is called symmetric when S maps it onto itself to this relative
# accuracy: far above the Newton/integration error (~1e-9), far below any
# genuine asymmetry worth reporting.
_SYMMETRY_TOLERANCE = 1e-6


# --------------------------------------------------------------------------- vector field


class _VectorField:
    """f, Df and df/dp of x' = f(x, p), exact where given, else central differences."""

    def __init__(
        self,
        rhs: Rhs,
        jacobian: JacobianFunction | None,
        parameter_derivative: JacobianFunction | None,
        vectorized: bool,
    ) -> None:
        self.rhs = rhs
        self.jacobian = jacobian
        self.parameter_derivative = parameter_derivative
        self.vectorized = vectorized

    def value(self, state: np.ndarray, parameter: float) -> np.ndarray:
        return np.asarray(self.rhs(state, parameter), dtype=float)

    def matrix(self, state: np.ndarray, parameter: float) -> np.ndarray:
        return self.linearise(state, parameter, False)[1]

    def linearise(
        self, state: np.ndarray, parameter: float, with_sensitivity: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """f, Df and (optionally) df/dp at (x, p), with as few calls of ``rhs`` as possible.

        Without an exact Jacobian: central differences with step
        eps^(1/3) max(1, |x_j|) (error ~eps^(2/3)), all 2n + 1 states in one
        call when ``vectorized``. df/dp by a central difference in p (two calls).
        """
        n = state.size
        if self.jacobian is not None:
            value = self.value(state, parameter)
            matrix = np.asarray(self.jacobian(state, parameter), dtype=float)
        else:
            h = _DIFFERENCE_STEP * np.maximum(1.0, np.abs(state))
            offsets = np.diag(h)
            stack = np.concatenate([state[None, :], state + offsets, state - offsets])
            if self.vectorized:
                values = np.asarray(self.rhs(stack, parameter), dtype=float)
            else:
                values = np.array([self.rhs(s, parameter) for s in stack], dtype=float)
            value = values[0]
            matrix = ((values[1 : n + 1] - values[n + 1 :]) / (2.0 * h)[:, None]).T
        if not with_sensitivity:
            return value, matrix, None
        if self.parameter_derivative is not None:
            sensitivity = np.asarray(self.parameter_derivative(state, parameter), dtype=float)
        else:
            # central, not forward: the integrator must see a right-hand side
            # smooth to ~rtol, and a forward difference's ~sqrt(eps) noise
            # makes DOP853 at rtol 1e-10 collapse its step
            step = _DIFFERENCE_STEP * max(1.0, abs(parameter))
            sensitivity = (
                self.value(state, parameter + step) - self.value(state, parameter - step)
            ) / (2.0 * step)
        return value, matrix, sensitivity


@dataclass(frozen=True)
class _Flow:
    end: np.ndarray
    transition: np.ndarray
    sensitivity: np.ndarray
    success: bool


def _flow(
    field_: _VectorField,
    start: np.ndarray,
    duration: float,
    parameter: float,
    with_sensitivity: bool,
    integrator: str,
    rtol: float,
    atol: float,
) -> _Flow:
    """x(duration), Phi(duration) and dx/dp(duration) from x(0) = start."""
    n = start.size
    size = n + n * n + (n if with_sensitivity else 0)
    identity = np.eye(n)

    def augmented(_time: float, y: np.ndarray) -> np.ndarray:
        value, a, sensitivity = field_.linearise(y[:n], parameter, with_sensitivity)
        out = np.empty(size)
        out[:n] = value
        out[n : n + n * n] = (a @ y[n : n + n * n].reshape(n, n)).ravel()
        if sensitivity is not None:
            out[n + n * n :] = a @ y[n + n * n :] + sensitivity
        return out

    def augmented_jacobian(_time: float, y: np.ndarray) -> np.ndarray:
        # second derivatives dropped: exact enough for the implicit solvers' Newton
        a = field_.matrix(y[:n], parameter)
        blocks = [a, np.kron(a, identity)] + ([a] if with_sensitivity else [])
        out = np.zeros((size, size))
        offset = 0
        for block in blocks:
            k = block.shape[0]
            out[offset : offset + k, offset : offset + k] = block
            offset += k
        return out

    y0 = np.concatenate([start, identity.ravel(), np.zeros(n if with_sensitivity else 0)])
    if not (np.isfinite(duration) and duration > 0.0 and np.all(np.isfinite(start))):
        # solve_ivp would loop forever on a NaN end time
        nan = np.full(n, np.nan)
        return _Flow(nan, np.full((n, n), np.nan), nan, False)
    options: dict[str, object] = {}
    if integrator in ("Radau", "BDF", "LSODA"):
        options["jac"] = augmented_jacobian
    try:
        solution = solve_ivp(
            augmented, (0.0, duration), y0, method=integrator, rtol=rtol, atol=atol, **options
        )
        success = bool(solution.success)
        final = solution.y[:, -1]
    except (ValueError, FloatingPointError, np.linalg.LinAlgError):
        success, final = False, np.full(size, np.nan)
    success = success and bool(np.all(np.isfinite(final)))
    return _Flow(
        end=final[:n],
        transition=final[n : n + n * n].reshape(n, n),
        sensitivity=final[n + n * n :] if with_sensitivity else np.zeros(n),
        success=success,
    )


def sample_orbit(
    rhs: Rhs,
    state: np.ndarray,
    period: float,
    parameter: float,
    samples: int = 256,
    integrator: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> np.ndarray:
    """States of the orbit through ``state`` at ``samples`` equispaced times in [0, T).

    Parameters
    ----------
    rhs
        ``rhs(state, parameter) -> (n,)``.
    state
        x(0), shape (n,).
    period
        T [time units].
    parameter
        p.
    samples
        Number of samples.
    integrator, rtol, atol
        As :func:`find_periodic_orbit`.

    Returns
    -------
    numpy.ndarray
        x(k T / samples), shape (samples, n); NaN if the integration failed.
    """
    _check_integrator(integrator)
    x0 = np.asarray(state, dtype=float)
    if not (np.isfinite(period) and period > 0.0 and np.all(np.isfinite(x0))):
        return np.full((samples, x0.size), np.nan)
    times = np.linspace(0.0, period, samples, endpoint=False)
    solution = solve_ivp(
        lambda _t, x: np.asarray(rhs(x, parameter), dtype=float),
        (0.0, period), x0, method=integrator, rtol=rtol, atol=atol, t_eval=times,
    )
    if not solution.success or solution.y.shape[1] != samples:
        return np.full((samples, x0.size), np.nan)
    return solution.y.T


def _check_integrator(integrator: str) -> None:
    if integrator not in INTEGRATORS:
        raise ValueError(f"unknown integrator {integrator!r}; valid: {', '.join(INTEGRATORS)}")


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class CycleGuess:
    """Starting data for the shooting method: a point near the cycle and a period.

    Attributes
    ----------
    state
        x(0), shape (n,).
    period
        T [time units].
    """

    state: np.ndarray
    period: float


@dataclass(frozen=True)
class PeriodicOrbit:
    """A periodic orbit found by shooting, with its Floquet data.

    Attributes
    ----------
    state
        x(0) on the cycle (satisfies the phase condition), shape (n,).
    period
        Minimal period T [time units] (the full period also when
        ``enforce_half_period_symmetry`` was used).
    parameter
        p.
    segment_states
        Starting points of the shooting segments, shape (m, n).
    monodromy
        M = Phi(T), shape (n, n).
    half_period_map
        G = S Phi(T/2) for half-period symmetric cycles (kind 2), else None.
    multipliers
        The n - 1 nontrivial Floquet multipliers, sorted by decreasing modulus.
    half_period_multipliers
        For kind 2, the eigenvalues rho of G with rho^2 = multipliers (same
        order); NaN otherwise.
    multiplier_group
        Per multiplier: kind 1: +1 on Fix S, -1 on its complement; kind 2: sign
        of a real rho (0 if complex); kind 0: 0.
    trivial_multiplier_error
        |mu - 1| for the eigenvalue of M nearest 1: a check of the accuracy.
    symmetry_kind
        See :data:`SYMMETRY_KINDS`.
    stable
        True when every nontrivial multiplier has modulus < 1.
    test_functions
        Values of the bifurcation test functions at this orbit (see module doc).
    iterations
        Newton iterations used.
    residual
        Max-norm of the shooting residual at the last evaluation.
    status
        0 converged, else :data:`ORBIT_STATUS`.
    message
        Text for ``status``.
    """

    state: np.ndarray
    period: float
    parameter: float
    segment_states: np.ndarray
    monodromy: np.ndarray
    half_period_map: np.ndarray | None
    multipliers: np.ndarray
    half_period_multipliers: np.ndarray
    multiplier_group: np.ndarray
    trivial_multiplier_error: float
    symmetry_kind: int
    stable: bool
    test_functions: dict[str, float]
    iterations: int
    residual: float
    status: int
    message: str


@dataclass(frozen=True)
class CycleBifurcation:
    """A bifurcation of cycles found along a branch.

    Attributes
    ----------
    kind
        One of :data:`BIFURCATION_KINDS`.
    parameter
        p at the located point (or the interval midpoint if not located).
    period
        T there.
    state
        x(0) of the cycle there, shape (n,).
    multipliers
        Nontrivial multipliers there.
    interval
        k: the bifurcation lies between branch points k and k + 1.
    located
        True when the root finding converged.
    direction
        Unit critical eigenvector at x(0), shape (n,), real: for
        period_doubling the eigenvector of M for mu = -1; for
        symmetry_breaking that of G = S Phi(T/2) for rho = -1 (kind 2) or of
        M on the complement of Fix S for mu = +1 (kind 1); for branch_point
        the nontrivial eigenvector of M for mu = +1. NaN for folds and
        Neimark-Sacker points. Used by :func:`switch_branch`.
    """

    kind: str
    parameter: float
    period: float
    state: np.ndarray
    multipliers: np.ndarray
    interval: int
    located: bool
    direction: np.ndarray = field(default_factory=lambda: np.empty(0))


@dataclass(frozen=True)
class PeriodicOrbitBranch:
    """A continued branch of periodic orbits (k points).

    Attributes
    ----------
    parameter, period
        p and T per point, shape (k,).
    state
        x(0) per point, shape (k, n).
    amplitude
        ``measure`` of each orbit, shape (k,) + measure's shape; default:
        half the peak-to-peak excursion of each state, shape (k, n).
    multipliers
        Nontrivial multipliers, shape (k, n - 1), complex.
    half_period_multipliers
        rho per point (kind 2), else NaN, shape (k, n - 1).
    stable
        shape (k,), bool.
    symmetry_kind
        shape (k,), int.
    parameter_tangent
        dp/ds of the unit tangent (pseudo-arclength), or +-1 (natural), shape (k,).
    orbits
        The :class:`PeriodicOrbit` of each point.
    bifurcations
        Detected bifurcations, in branch order.
    status
        Why the continuation stopped: :data:`BRANCH_STATUS`.
    message
        Text for ``status``.
    """

    parameter: np.ndarray
    period: np.ndarray
    state: np.ndarray
    amplitude: np.ndarray
    multipliers: np.ndarray
    half_period_multipliers: np.ndarray
    stable: np.ndarray
    symmetry_kind: np.ndarray
    parameter_tangent: np.ndarray
    orbits: list[PeriodicOrbit] = field(repr=False)
    bifurcations: list[CycleBifurcation]
    status: int
    message: str


# --------------------------------------------------------------------------- shooting core


class _Shooting:
    """Residual and Jacobian of the m-segment shooting equations in y = (X, T, p)."""

    def __init__(
        self,
        field_: _VectorField,
        n: int,
        segments: int,
        symmetry: np.ndarray | None,
        enforce_half_period_symmetry: bool,
        integrator: str,
        rtol: float,
        atol: float,
    ) -> None:
        self.field = field_
        self.n = n
        self.segments = segments
        self.symmetry = symmetry
        self.half = enforce_half_period_symmetry
        # boundary condition phi(x_{m-1}) = R x_0 over the fraction c of the period
        self.boundary: np.ndarray = (
            symmetry if (self.half and symmetry is not None) else np.eye(n)
        )
        self.fraction = 0.5 if self.half else 1.0
        self.integrator = integrator
        self.rtol = rtol
        self.atol = atol

    @property
    def size(self) -> int:
        """Number of unknowns: m n states, T and p."""
        return self.segments * self.n + 2

    def split(self, y: np.ndarray) -> tuple[np.ndarray, float, float]:
        m, n = self.segments, self.n
        return y[: m * n].reshape(m, n), float(y[m * n]), float(y[m * n + 1])

    def pack(self, states: np.ndarray, period: float, parameter: float) -> np.ndarray:
        return np.concatenate([np.ravel(states), [period, parameter]])

    def evaluate(
        self, y: np.ndarray, with_sensitivity: bool
    ) -> tuple[np.ndarray, np.ndarray, list[_Flow]] | None:
        """Residual (m n,) and Jacobian (m n, m n + 2), or None if integration failed."""
        states, period, parameter = self.split(y)
        m, n = self.segments, self.n
        duration = self.fraction * period / m
        flows = [
            _flow(self.field, states[j], duration, parameter, with_sensitivity,
                  self.integrator, self.rtol, self.atol)
            for j in range(m)
        ]
        if not all(flow.success for flow in flows):
            return None
        residual = np.empty(m * n)
        matrix = np.zeros((m * n, m * n + 2))
        for j, flow in enumerate(flows):
            rows = slice(j * n, (j + 1) * n)
            following = states[j + 1] if j < m - 1 else self.boundary @ states[0]
            residual[rows] = flow.end - following
            matrix[rows, j * n : (j + 1) * n] += flow.transition
            if j < m - 1:
                matrix[rows, (j + 1) * n : (j + 2) * n] -= np.eye(n)
            else:
                matrix[rows, 0:n] -= self.boundary
            matrix[rows, m * n] = (self.fraction / m) * self.field.value(flow.end, parameter)
            matrix[rows, m * n + 1] = flow.sensitivity
        return residual, matrix, flows


@dataclass
class _Correction:
    y: np.ndarray
    iterations: int
    status: int
    residual: float
    jacobian: np.ndarray  # shooting + phase rows, (m n + 1, m n + 2)
    flows: list[_Flow]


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


# --------------------------------------------------------------------------- continuation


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


@dataclass
class _Point:
    y: np.ndarray
    tangent: np.ndarray
    orbit: PeriodicOrbit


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
    n, size = problem.n, problem.size
    measure_function = measure if measure is not None else _half_peak_to_peak
    natural = method == "natural"
    direction = 1.0 if step >= 0 else -1.0
    e_p = np.zeros(size)
    e_p[-1] = 1.0

    def correct(
        start: np.ndarray, base: _Point, constraint: np.ndarray, value: float
    ) -> _Point | None:
        x_reference = base.y[:n]
        phase_direction = problem.field.value(x_reference, float(base.y[-1]))
        correction = _newton(problem, start, x_reference, phase_direction, constraint, value,
                             True, tolerance, max_iterations)
        if correction.status != 0:
            return None
        tangent = e_p * direction if natural else _tangent(correction.jacobian, base.tangent)
        if tangent is None:
            return None
        orbit = _characterise(problem, correction.y, correction.flows, correction.iterations,
                              correction.residual, 0)
        if orbit.status != 0:
            return None
        return _Point(correction.y, tangent, orbit)

    # first point: fixed p
    first_base = _Point(y, e_p * direction, None)  # type: ignore[arg-type]
    first = correct(y, first_base, e_p, float(parameter))
    if first is None:
        return _empty_branch(n, 3)
    points = [first]
    amplitudes = [np.asarray(measure_function(_samples(problem, first, samples, integrator,
                                                        rtol, atol)))]
    ds = abs(step)
    resolve_step = max(min_step, 1e-3 * abs(step))
    status = 1
    while len(points) < max_points:
        current = points[-1]
        accepted: _Point | None = None
        while ds >= min_step:
            if natural:
                predictor = current.y + ds * direction * e_p
                if len(points) >= 2:  # secant predictor in p
                    previous = points[-2]
                    dp = current.y[-1] - previous.y[-1]
                    if dp != 0.0:
                        predictor = current.y + (ds * direction / dp) * (current.y - previous.y)
                candidate = correct(predictor, current, e_p, float(current.y[-1] + ds * direction))
            else:
                predictor = current.y + ds * current.tangent
                value = float(current.tangent @ current.y + ds)
                candidate = correct(predictor, current, current.tangent, value)
            if candidate is not None and (
                natural or float(candidate.tangent @ current.tangent) > 0.9
            ):
                if ds > resolve_step and _suspect_jump(current, candidate, natural):
                    # a multiplier through +1 without a turning point is either a
                    # genuine branch point (persists at any step) or a jump across
                    # the gap of an imperfect one (disappears at a smaller step)
                    ds = max(resolve_step, 0.25 * ds)
                    continue
                accepted = candidate
                break
            ds *= 0.5
        if accepted is None:
            status = 2
            break
        iterations = accepted.orbit.iterations
        if iterations <= 3:
            ds = min(max_step, 1.5 * ds)
        elif iterations >= 6:
            ds = max(min_step, 0.6 * ds)
        p_new = float(accepted.y[-1])
        at_bound = False
        if not low <= p_new <= high:
            # last point exactly on the bound: corrected at fixed p from the
            # secant interpolation between the current and the rejected point
            bound = high if p_new > high else low
            p_current = float(current.y[-1])
            fraction = (bound - p_current) / (p_new - p_current)
            predictor = current.y + fraction * (accepted.y - current.y)
            end = correct(predictor, current, e_p, bound) if fraction > 1e-9 else None
            if end is None:
                status = 0
                break
            accepted, p_new, at_bound = end, bound, True
        # through an equilibrium (the Hopf point) the section point's velocity
        # reverses: the "new" cycle is the old one traversed from the other side
        flow_before = problem.field.value(current.orbit.state, current.orbit.parameter)
        flow_after = problem.field.value(accepted.orbit.state, p_new)
        if float(flow_before @ flow_after) <= 0.0:
            status = 5
            break
        orbit_samples = _samples(problem, accepted, samples, integrator, rtol, atol)
        points.append(accepted)
        amplitudes.append(np.asarray(measure_function(orbit_samples)))
        if accepted.orbit.period > max_period:
            status = 4
            break
        excursion = float(np.max(_half_peak_to_peak(orbit_samples)))
        if not excursion > collapse_tolerance * (1.0 + float(np.max(np.abs(orbit_samples)))):
            status = 5
            break
        if at_bound:
            status = 0
            break

    bifurcations = _detect(problem, points, natural, locate, locate_tolerance, correct, e_p)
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
