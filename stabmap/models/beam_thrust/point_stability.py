"""Stability of q'' + [F + γ cos(Ω̄ τ) G(σ̄)] q = 0 at a batch of grid points.

By the monodromy over half a period (:mod:`stabmap.numerics.floquet`) or by
Hill's infinite determinant (:mod:`stabmap.numerics.hill`), selected by
``solver.method`` from :data:`METHODS`."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from stabmap.models.base import (
    STABLE_FLAGS,
    STATUS_NOT_CONVERGED,
    STATUS_OK,
    STATUS_SINGULAR,
    Variable,
)
from stabmap.models.beam_thrust.basis import _group_by_modes, basis_of, is_structure_basis
from stabmap.models.beam_thrust.matrices import pulsating_system
from stabmap.models.beam_thrust.pulsating_options import MAX_FREQUENCY_RATIO, PulsatingOptions
from stabmap.models.beam_thrust.units import nondimensional_points
from stabmap.numerics.floquet import (
    cosine_stiffness,
    floquet_even_refined,
    growth_rate_from_z,
    half_period_steps,
)
from stabmap.numerics.floquet_roots import classify


@dataclass(frozen=True)
class PointStability:
    """Floquet characteristics of a batch of grid points (one mode count)."""

    z: np.ndarray
    z_error: np.ndarray
    period: np.ndarray
    growth_rate: np.ndarray | None = None  # max ln|rho| / T when the method has it


def frequency_ratio(forcing_frequency: np.ndarray, longitudinal_frequency: np.ndarray
                    ) -> np.ndarray:
    """σ̄ = Ω̄/ω̄L (0 for a longitudinally rigid beam, ω̄L = inf)."""
    return np.asarray(forcing_frequency, dtype=float) / np.asarray(
        longitudinal_frequency, dtype=float
    )


def at_resonance(ratio: np.ndarray, tolerance: float) -> np.ndarray:
    """True where ``sin(π σ̄)`` vanishes (σ̄ a positive integer), to ``tolerance``.

    There Φ(ξ) of Beal's Eq. (8) and so G are unbounded: the steady
    longitudinal response the model assumes (Eq. 4) does not exist.
    """
    ratio = np.asarray(ratio, dtype=float)
    return (ratio > 0.5) & (np.abs(np.sin(np.pi * ratio)) < tolerance)


def _floquet_steps(mean: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray,
                   solver: PulsatingOptions, norm: np.ndarray | None = None) -> np.ndarray:
    """Half-period step counts; above ``solver.max_steps`` where over budget.

    ``norm`` is ``||mean||_F + ||amplitude||_F`` when the caller has it
    (:func:`~stabmap.models.beam_thrust.matrices.pulsating_system`)."""
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        period = 2.0 * np.pi / frequency
        if norm is None:
            norm = (np.linalg.norm(mean, axis=(-2, -1))
                    + np.linalg.norm(amplitude, axis=(-2, -1)))
    return half_period_steps(period, norm, solver.steps_per_radian, solver.minimum_steps,
                             limit=solver.max_steps)


def _floquet_affordable(mean: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray,
                        solver: PulsatingOptions) -> np.ndarray:
    return _floquet_steps(mean, amplitude, frequency, solver) <= solver.max_steps


def _hill_affordable(mean: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray,
                     solver: PulsatingOptions) -> np.ndarray:
    from stabmap.numerics.hill import hill_harmonics, hill_matrix_size  # hill cases only

    harmonics = hill_harmonics(mean, frequency, solver.extra_harmonics,
                               limit=solver.max_matrix_size)
    size = hill_matrix_size(harmonics + solver.check_harmonics, mean.shape[-1])
    return size <= solver.max_matrix_size


def _floquet_method(mean: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray,
                    solver: PulsatingOptions, steps: np.ndarray | None = None
                    ) -> PointStability:
    """Floquet characteristics by the monodromy; ``steps`` as :func:`_floquet_steps`
    gives them (computed here when not given)."""
    period = 2.0 * np.pi / frequency
    if steps is None:
        steps = _floquet_steps(mean, amplitude, frequency, solver)
    # points whose error estimate is too large (strong modulation near a
    # longitudinal resonance) are redone with twice the steps, each on its
    # own: the outcome of a point never depends on the rest of the batch
    result = floquet_even_refined(cosine_stiffness(mean, amplitude, frequency), period, steps,
                                  solver.refinements, solver.max_z_error, solver.max_steps)
    return PointStability(result.z, result.z_error, period, result.growth_rate)


def _hill_method(mean: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray,
                 solver: PulsatingOptions) -> PointStability:
    from stabmap.numerics.hill import hill_floquet  # hill cases only

    result = hill_floquet(mean, amplitude, frequency, solver.extra_harmonics,
                          solver.check_harmonics)
    return PointStability(result.z, result.z_error, 2.0 * np.pi / frequency)


METHODS: dict[str, Callable[..., PointStability]] = {
    "floquet": _floquet_method,
    "hill": _hill_method,
}
"""Solver method name -> ``method(F, γG, Ω̄, solver) -> PointStability``."""

AFFORDABLE: dict[str, Callable[..., np.ndarray]] = {
    "floquet": _floquet_affordable,
    "hill": _hill_affordable,
}
"""Solver method name -> ``affordable(F, γG, Ω̄, solver)``: True where the point
fits the method's budget (``max_steps``, ``max_matrix_size``)."""


# Mettler's types (numerics.floquet_roots.region_type) as CF flag meanings
REGION_FLAGS: dict[int, str] = {
    0: "stable",
    1: "type_1_real_Z_beyond_plus_or_minus_1",
    2: "type_2_complex_Z",
}


def _outputs(fixed: Mapping[str, Any], axes: Mapping[str, np.ndarray],
             solver: Any) -> list[Variable]:
    return [
        Variable("growth_rate", "1",
                 "largest Floquet exponent real part max ln|rho| / T per unit tau = omega_1 t"),
        Variable("stable", "1", "every Z = cos(2 pi alpha) real in [-1, 1]",
                 dtype="int8", fill=0, flags=STABLE_FLAGS),
        Variable("region_type", "1", "Mettler type of the region (Z = cos(2 pi alpha))",
                 dtype="int8", fill=0, flags=REGION_FLAGS),
        Variable("stability_margin", "1",
                 "signed distance to the nearest onset in the Z plane (<0 unstable)"),
        Variable("z_error", "1", "estimated absolute error of Z = cos(2 pi alpha)"),
        Variable("edge_indicator", "1",
                 "signed indicator analytic across edges: 1-|Z| or ((Zi-Zj)/2)^2 (<0 unstable)"),
        Variable("max_multiplier", "1", "largest Floquet multiplier modulus max |rho|"),
    ]


def evaluate_points(points: Mapping[str, np.ndarray], solver: PulsatingOptions
                    ) -> dict[str, np.ndarray]:
    """Stability of a batch of grid points (the ``evaluate`` of ``PULSATING``).

    Parameters
    ----------
    points
        Every parameter of :data:`stabmap.models.beam_thrust.PARAMETERS`,
        arrays of shape (n,).
    solver
        :class:`PulsatingOptions`.

    Returns
    -------
    dict
        The outputs of :func:`_outputs` and ``status``, each shape (n,).

    Notes
    -----
    ``q'' + (F + γ cos(Ω̄τ) G) q = 0`` (Beal 1965, Eq. 19); the point is
    stable when every ``Z`` of the characteristic polynomial is real within
    [-1, 1] (text after Eq. 40), judged with the tolerance
    :func:`stabmap.numerics.floquet_roots.z_tolerance` of the method's own error
    estimate.
    """
    points = nondimensional_points(points)  # a structure's N and Hz -> T̄ and Ω̄
    thrust = np.asarray(points["thrust"], dtype=float)
    n = thrust.shape[0]
    growth = np.full(n, np.nan)
    stable = np.zeros(n, dtype=np.int8)
    kind = np.zeros(n, dtype=np.int8)
    margin = np.full(n, np.nan)
    z_error = np.full(n, np.nan)
    edge = np.full(n, np.nan)
    largest = np.full(n, np.nan)
    status = np.full(n, STATUS_OK, dtype=np.int8)
    method = METHODS[solver.method]
    basis = basis_of(points)
    for modes, group in _group_by_modes(points["modes"]):
        omega = np.asarray(points["forcing_frequency"], dtype=float)[group]
        if is_structure_basis(basis):
            from stabmap.models.structure import axial_resonance

            # the structure's bar gives Φ from Ω̄ itself; resonances are its own
            ratio = omega
            singular = axial_resonance(basis.projection(modes), omega,
                                       solver.resonance_tolerance)
        else:
            ratio = frequency_ratio(omega, np.asarray(points["longitudinal_frequency"])[group])
            singular = at_resonance(ratio, solver.resonance_tolerance)
        status[group[singular]] = STATUS_SINGULAR
        # G's quadrature needs ~ π σ̄ / 2 nodes: beyond the budget not computed
        too_fast = ~singular & ~(np.abs(ratio) <= MAX_FREQUENCY_RATIO)
        status[group[too_fast]] = STATUS_NOT_CONVERGED
        keep = ~singular & ~too_fast
        index = group[keep]
        if index.size == 0:
            continue
        # F, γG, their finiteness and norms in one compiled call where it can be
        mean, amplitude, finite, norm = pulsating_system(
            modes, thrust[index], np.asarray(points["control_gain"])[index],
            np.asarray(points["sensor_station"])[index], ratio[keep],
            np.asarray(points["thrust_ratio"], dtype=float)[index], basis=basis)
        frequency = omega[keep]
        if not finite.all():  # the usual batch has none to drop: no copies
            status[index[~finite]] = STATUS_SINGULAR
            index, mean, amplitude = index[finite], mean[finite], amplitude[finite]
            frequency, norm = frequency[finite], norm[finite]
        # over the step / matrix budget: not computed, never a made-up monodromy
        extra: dict[str, np.ndarray] = {}
        if solver.method == "floquet":
            # the step counts decide the budget and are the method's own: once
            steps = _floquet_steps(mean, amplitude, frequency, solver, norm)
            affordable = steps <= solver.max_steps
            extra["steps"] = steps[affordable]
        else:
            affordable = AFFORDABLE[solver.method](mean, amplitude, frequency, solver)
        if not affordable.all():
            status[index[~affordable]] = STATUS_NOT_CONVERGED
            index, mean, amplitude = index[affordable], mean[affordable], amplitude[affordable]
            frequency = frequency[affordable]
        if index.size == 0:
            continue
        result = method(mean, amplitude, frequency, solver, **extra)
        # tolerance, region type, margin and indicator in one pass (compiled)
        classes = classify(result.z, result.z_error)
        # the same function of the same z as growth_rate_from_z, computed once
        growth[index] = (result.growth_rate if result.growth_rate is not None
                         else growth_rate_from_z(result.z, result.period))
        kind[index] = classes.kind
        stable[index] = classes.kind == 0
        margin[index] = classes.margin
        z_error[index] = result.z_error
        edge[index] = classes.indicator
        largest[index] = np.exp(growth[index] * result.period)
        # relative to max|Z|: deep inside a region |Z| is large and so is
        # its absolute error, without doubt about the classification
        # (an unbounded estimate or roots, inf <= inf, is no convergence)
        converged = ((result.z_error <= solver.max_z_error * classes.scale)
                     & np.isfinite(result.z_error) & np.isfinite(classes.scale))
        status[index[~converged]] = STATUS_NOT_CONVERGED
    return {
        "growth_rate": growth,
        "stable": stable,
        "region_type": kind,
        "stability_margin": margin,
        "z_error": z_error,
        "edge_indicator": edge,
        "max_multiplier": largest,
        "status": status,
    }
