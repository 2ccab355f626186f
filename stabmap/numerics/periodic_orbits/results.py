"""What the periodic-orbit solvers return: orbits, branches, cycle bifurcations, status codes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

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


@dataclass
class _Point:
    y: np.ndarray
    tangent: np.ndarray
    orbit: PeriodicOrbit
