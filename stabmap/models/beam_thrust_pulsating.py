"""``beam-thrust`` under pulsating thrust: Floquet charts (Beal 1965, Part II).

The Galerkin equations of the beam under the end thrust ``T0 (1 + γ cos Ω̄τ)``
are (Beal 1965, Eq. 19)

    q'' + [F + γ cos(Ω̄ τ) G(σ̄)] q = 0,   σ̄ = Ω̄ / ω̄L,

with ``F`` and ``G`` from :mod:`stabmap.models.beam_thrust` (coordinates
``(q1..qN, qB)``, time ``τ = ω1 t``).  The coefficient is even and periodic
with period ``T = 2π/Ω̄``, so the stability follows from the monodromy over
half a period (:mod:`stabmap.numerics.floquet`) or from Hill's infinite
determinant (:mod:`stabmap.numerics.hill`), selected by ``solver.method``.

Per grid point the analysis returns ``growth_rate`` (max ln|ρ| / T per unit
τ), ``stable``, ``region_type`` (Mettler: 1 a real ``Z = cos 2πα`` beyond
±1, 2 a complex ``Z``), ``stability_margin`` and ``z_error``.  ``finalize``
locates the edges of every unstable interval along ``forcing_frequency`` for
each value of the other (slow) axis, searches the Mettler loci
``Ω̄ = 2ω̄(i)/k``, ``|ω̄(i) ± ω̄(j)|/k`` and the longitudinal resonances
``Ω̄ = k ω̄L`` for regions narrower than the grid step, and reports which
loci carry instability and how wide it is.

See ``docs/models/beam_thrust_pulsating.md``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import pydantic

from stabmap.models.base import (
    STATUS_NOT_CONVERGED,
    STATUS_OK,
    STATUS_SINGULAR,
    Analysis,
    Coordinate,
    Finalized,
    Variable,
)
from stabmap.models.beam_thrust import (
    BASIS_FREE_FREE,
    MODEL,
    PARAMETERS,
    basis_of,
    constant_thrust_matrix,
    constant_thrust_spectrum,
    coordinate_names,
    pulsating_thrust_matrix,
)
from stabmap.numerics.brackets import Brackets, bisect_flag, find_brackets, row_intervals
from stabmap.numerics.floquet import (
    cosine_stiffness,
    edge_indicator,
    floquet_even,
    growth_rate_from_z,
    half_period_steps,
    region_type,
    stability_margin,
    z_tolerance,
)
from stabmap.numerics.hill import hill_floquet, hill_harmonics, hill_matrix_size


class PulsatingOptions(pydantic.BaseModel):
    """Solver options of the ``pulsating`` analysis.

    Attributes
    ----------
    method
        ``floquet`` (monodromy by a commutator-free Magnus integrator over
        half a period, Richardson-extrapolated) or ``hill`` (Hill's
        infinite determinant, the independent cross-check).
    steps_per_radian
        Floquet: steps per radian of phase of the fastest mode
        (``sqrt ||F + γ cos G||``) over the half period.
    minimum_steps
        Floquet: fewest steps per half period.
    extra_harmonics
        Hill: harmonics beyond ``ceil(sqrt||F|| / Ω̄)``.
    check_harmonics
        Hill: the convergence check repeats with this many more harmonics.
    max_z_error
        Floquet: a point whose estimated error in Z exceeds this times
        ``1 + max|Z|`` is integrated again with twice the steps, up to
        ``refinements`` times, and then recorded as not converged (status 3).
        Hill: the change between the two truncations is held to the same
        bound.
    refinements
        Floquet: step doublings allowed per point (see ``max_z_error``).
    max_steps
        Floquet: step budget, the most steps one integration over a half
        period may take.  A point that needs more (large thrust, very low
        forcing frequency: the steps grow like ``sqrt(||F||) / Ω̄``) is not
        integrated and is recorded as not converged (status 3) at once; a
        refinement that would exceed the budget is not made (the point stays
        status 3 if its error is still above ``max_z_error``).
    max_matrix_size
        Hill: the largest truncated Hill matrix, of order ``(2H + 1) 2m``
        with the check harmonics included (its eigenvalues cost
        ``O(size^3)``); a point that needs a larger one is recorded as not
        converged (status 3) without being computed.
    resonance_tolerance
        Points with ``|sin(π σ̄)|`` below this are at longitudinal
        resonance, where G is unbounded: status 4, no values.
    loci_order
        Largest Mettler order k of the searched loci ``2ω(i)/k``,
        ``|ω(i) ± ω(j)|/k``.
    edge_tolerance
        Absolute width in Ω̄ to which every region edge is located.
    search_samples
        Samples across each locus window (of ``search_window`` grid steps
        either side of the locus) in the narrow-region search.
    search_window
        Half-width of a locus window in grid steps.
    search_iterations
        At most this many golden-section iterations minimising the stability
        margin inside a window where no sample was unstable.
    search_resolution
        The golden-section search stops at this bracket width in Ω̄: a
        region narrower than this around its margin minimum can be missed.
    max_intervals
        Size of the ``interval`` dimension (unstable intervals per row).
    """

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True)

    method: Literal["floquet", "hill"] = "floquet"
    steps_per_radian: float = pydantic.Field(1.5, gt=0.0, le=100.0)
    minimum_steps: int = pydantic.Field(8, ge=2, le=10_000)
    extra_harmonics: int = pydantic.Field(8, ge=1, le=200)
    check_harmonics: int = pydantic.Field(4, ge=1, le=50)
    max_z_error: float = pydantic.Field(1e-7, gt=0.0)
    refinements: int = pydantic.Field(3, ge=0, le=10)
    # ~3 s per point at two modes; the Fig. 7-9 charts need at most 236
    # (1.9e3 after three refinements), far inside the budget
    max_steps: int = pydantic.Field(100_000, ge=16, le=100_000_000)
    # a complex eigenproblem of order 1200 takes ~1 s; the Fig. 7-9 charts need <= 468
    max_matrix_size: int = pydantic.Field(1200, ge=16, le=20_000)
    resonance_tolerance: float = pydantic.Field(1e-9, gt=0.0, lt=0.1)
    loci_order: int = pydantic.Field(1, ge=1, le=4)
    edge_tolerance: float = pydantic.Field(1e-8, gt=0.0, le=1e-2)
    search_samples: int = pydantic.Field(9, ge=3, le=1000)
    search_window: float = pydantic.Field(1.0, gt=0.0, le=20.0)
    search_iterations: int = pydantic.Field(40, ge=0, le=200)
    search_resolution: float = pydantic.Field(1e-6, gt=0.0, le=1e-2)
    max_intervals: int = pydantic.Field(24, ge=1, le=1000)


MAX_FREQUENCY_RATIO = 1.0e4
"""Largest σ̄ = Ω̄/ω̄L whose G is computed: its Gauss-Legendre quadrature takes
about π σ̄ / 2 nodes (1.6e4 here); beyond, the point is not converged (status
3), instead of a quadrature order that cannot be allocated."""

STATUS_CODES: dict[int, str] = {}
"""No model-specific codes: longitudinal resonance is ``STATUS_SINGULAR`` (4),
an error estimate above ``max_z_error`` is ``STATUS_NOT_CONVERGED`` (3)."""


# --------------------------------------------------------------------------
# Per-point stability
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class PointStability:
    """Floquet characteristics of a batch of grid points (one mode count)."""

    z: np.ndarray
    z_error: np.ndarray
    period: np.ndarray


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
                   solver: PulsatingOptions) -> np.ndarray:
    """Half-period step counts; above ``solver.max_steps`` where over budget."""
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        period = 2.0 * np.pi / frequency
        norm = np.linalg.norm(mean, axis=(-2, -1)) + np.linalg.norm(amplitude, axis=(-2, -1))
    return half_period_steps(period, norm, solver.steps_per_radian, solver.minimum_steps,
                             limit=solver.max_steps)


def _floquet_affordable(mean: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray,
                        solver: PulsatingOptions) -> np.ndarray:
    return _floquet_steps(mean, amplitude, frequency, solver) <= solver.max_steps


def _hill_affordable(mean: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray,
                     solver: PulsatingOptions) -> np.ndarray:
    harmonics = hill_harmonics(mean, frequency, solver.extra_harmonics,
                               limit=solver.max_matrix_size)
    size = hill_matrix_size(harmonics + solver.check_harmonics, mean.shape[-1])
    return size <= solver.max_matrix_size


def _floquet_method(mean: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray,
                    solver: PulsatingOptions) -> PointStability:
    period = 2.0 * np.pi / frequency
    steps = _floquet_steps(mean, amplitude, frequency, solver)
    stiffness = cosine_stiffness(mean, amplitude, frequency)
    result = floquet_even(stiffness, period, steps)
    z, z_error = result.z.copy(), result.z_error.copy()
    # points whose error estimate is too large (strong modulation near a
    # longitudinal resonance) are redone with twice the steps, each on its
    # own: the outcome of a point never depends on the rest of the batch
    for _ in range(solver.refinements):
        retry = np.nonzero(~(z_error <= solver.max_z_error * (1.0 + np.abs(z).max(axis=-1)))
                           & (2 * steps <= solver.max_steps))[0]
        if retry.size == 0:
            break
        steps = steps.copy()
        steps[retry] *= 2
        again = floquet_even(stiffness.subset(retry), period[retry], steps[retry])
        z[retry], z_error[retry] = again.z, again.z_error
    return PointStability(z, z_error, period)


def _hill_method(mean: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray,
                 solver: PulsatingOptions) -> PointStability:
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


def _outputs(fixed: Mapping[str, Any], axes: Mapping[str, np.ndarray],
             solver: Any) -> list[Variable]:
    return [
        Variable("growth_rate", "1",
                 "largest Floquet exponent real part max ln|rho| / T per unit tau = omega_1 t"),
        Variable("stable", "1", "1 if every Z = cos(2 pi alpha) is real in [-1, 1]",
                 dtype="int8", fill=0),
        Variable("region_type", "1",
                 "Mettler type: 0 stable, 1 real Z beyond +-1, 2 complex Z", dtype="int8",
                 fill=0),
        Variable("stability_margin", "1",
                 "signed distance to the nearest onset in the Z plane (<0 unstable)"),
        Variable("z_error", "1", "estimated absolute error of Z = cos(2 pi alpha)"),
        Variable("edge_indicator", "1",
                 "signed indicator analytic across edges: 1-|Z| or ((Zi-Zj)/2)^2 (<0 unstable)"),
        Variable("max_multiplier", "1", "largest Floquet multiplier modulus max |rho|"),
    ]


def _group_by_modes(modes: np.ndarray) -> list[tuple[int, np.ndarray]]:
    modes = np.asarray(modes).astype(int)
    return [(int(value), np.nonzero(modes == value)[0]) for value in np.unique(modes)]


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
    :func:`stabmap.numerics.floquet.z_tolerance` of the method's own error
    estimate.
    """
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
        arguments = (modes, thrust[index], np.asarray(points["control_gain"])[index],
                     np.asarray(points["sensor_station"])[index])
        mean = constant_thrust_matrix(*arguments, basis=basis)
        amplitude = np.asarray(points["thrust_ratio"], dtype=float)[index, None, None] * (
            pulsating_thrust_matrix(*arguments, ratio[keep], basis=basis)
        )
        finite = np.isfinite(amplitude).all(axis=(-2, -1)) & np.isfinite(mean).all(axis=(-2, -1))
        status[index[~finite]] = STATUS_SINGULAR
        index, mean, amplitude = index[finite], mean[finite], amplitude[finite]
        frequency = omega[keep][finite]
        # over the step / matrix budget: not computed, never a made-up monodromy
        affordable = AFFORDABLE[solver.method](mean, amplitude, frequency, solver)
        status[index[~affordable]] = STATUS_NOT_CONVERGED
        index, mean, amplitude = index[affordable], mean[affordable], amplitude[affordable]
        frequency = frequency[affordable]
        if index.size == 0:
            continue
        result = method(mean, amplitude, frequency, solver)
        tolerance = z_tolerance(result.z_error, result.z)
        growth[index] = growth_rate_from_z(result.z, result.period)
        kind[index] = region_type(result.z, tolerance)
        stable[index] = kind[index] == 0
        margin[index] = stability_margin(result.z, tolerance)
        z_error[index] = result.z_error
        edge[index] = edge_indicator(result.z, tolerance)
        largest[index] = np.exp(growth[index] * result.period)
        # relative to max|Z|: deep inside a region |Z| is large and so is
        # its absolute error, without doubt about the classification
        scale = 1.0 + np.abs(result.z).max(axis=-1)
        converged = result.z_error <= solver.max_z_error * scale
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


# --------------------------------------------------------------------------
# Constant-thrust frequencies, Mettler loci, Part-I critical thrust
# --------------------------------------------------------------------------


def constant_thrust_frequencies(modes: int, thrust: np.ndarray, control_gain: np.ndarray,
                                sensor_station: np.ndarray, *,
                                basis: str = BASIS_FREE_FREE) -> np.ndarray:
    """ω̄(i) = sqrt of the eigenvalues of F, ascending, shape (n, m).

    NaN where an ω̄² is complex or negative (beyond the critical thrust).
    Named as in Beal's Fig. 6 (Kθ = 1, ξG = 0.5): ascending order is
    ``ω̄(B) < ω̄(1) < ... < ω̄(N)`` (q_B-dominated mode lowest); m = N + 1,
    or N + 2 with ``basis="shear-enriched"`` (one more, highest, ``ω̄(N+1)``).
    """
    spectrum = constant_thrust_spectrum(modes, thrust, control_gain, sensor_station,
                                        basis=basis)
    values = spectrum.values
    real = np.abs(values.imag) <= 1e-9 * np.maximum(1.0, np.abs(values))
    with np.errstate(invalid="ignore"):
        return np.where(real & (values.real >= 0.0), np.sqrt(np.abs(values.real)), np.nan)


def frequency_names(modes: int, basis: str = BASIS_FREE_FREE) -> list[str]:
    """Names of the ascending frequencies: ``["B", "1", ..., "N"]`` (``"N+1"`` added
    with ``basis="shear-enriched"``: its extra root lies above the N-th)."""
    count = len(coordinate_names(modes, basis)) - 1
    return ["B"] + [str(k) for k in range(1, count + 1)]


@dataclass(frozen=True)
class Loci:
    """Curves along which instability regions emanate as γ -> 0.

    Attributes
    ----------
    labels
        ASCII labels, e.g. ``2*omega(1)``, ``omega(2)+omega(1)``,
        ``omega(2)-omega(B)``, ``(2*omega(1))/2``, ``2*omega_L``.
    frequency
        Ω̄ of each locus per row, shape (rows, L); NaN where undefined.
    kind
        1 for 2ω(i)/k (type-1 regions), 2 for |ω(i) ± ω(j)|/k (type 2),
        0 for a longitudinal resonance k ω̄L.
    """

    labels: list[str]
    frequency: np.ndarray
    kind: np.ndarray


def mettler_loci(frequencies: np.ndarray, order: int, longitudinal_frequency: float,
                 frequency_max: float, names: list[str]) -> Loci:
    """Mettler loci Ω̄ = 2ω̄(i)/k, |ω̄(i) ± ω̄(j)|/k and resonances k ω̄L.

    Parameters
    ----------
    frequencies
        ω̄(i) per row, shape (rows, m), ascending.
    order
        Largest k.
    longitudinal_frequency
        ω̄L (inf: no resonance loci).
    frequency_max
        Resonance loci up to this Ω̄.
    names
        Names of the m frequencies.

    Notes
    -----
    Beal 1965, Part II, after Eq. 40 (Mettler's classification).
    """
    rows, m = frequencies.shape
    labels: list[str] = []
    columns: list[np.ndarray] = []
    kinds: list[int] = []

    def add(label: str, value: np.ndarray, kind: int) -> None:
        labels.append(label)
        columns.append(value)
        kinds.append(kind)

    for k in range(1, order + 1):
        suffix = "" if k == 1 else f"/{k}"

        def wrap(text: str, suffix: str = suffix) -> str:
            return f"({text}){suffix}" if suffix else text

        for i in range(m):
            add(wrap(f"2*omega({names[i]})"), 2.0 * frequencies[:, i] / k, 1)
        for j in range(m):
            for i in range(j):
                add(wrap(f"omega({names[j]})+omega({names[i]})"),
                    (frequencies[:, j] + frequencies[:, i]) / k, 2)
                add(wrap(f"omega({names[j]})-omega({names[i]})"),
                    np.abs(frequencies[:, j] - frequencies[:, i]) / k, 2)
    if np.isfinite(longitudinal_frequency):
        # resonances k = σ̄ beyond MAX_FREQUENCY_RATIO lie where no point is
        # computed; the cap also keeps ω̄L = 1e-300 from asking for 1e300 loci
        with np.errstate(over="ignore", divide="ignore"):
            count = np.floor(frequency_max / longitudinal_frequency)
        count = int(min(count, MAX_FREQUENCY_RATIO)) if np.isfinite(count) else int(
            MAX_FREQUENCY_RATIO)
        for k in range(1, count + 1):
            add("omega_L" if k == 1 else f"{k}*omega_L",
                np.full(rows, k * longitudinal_frequency), 0)
    frequency = np.stack(columns, axis=1) if columns else np.zeros((rows, 0))
    return Loci(labels, frequency, np.asarray(kinds, dtype=np.int8))


def critical_thrust(modes: int, control_gain: float, sensor_station: float,
                    thrust_max: float = 200.0, step: float = 0.25,
                    tolerance: float = 1e-10, basis: str = BASIS_FREE_FREE) -> float:
    """Lowest thrust at which the constant-thrust system loses stability (Part I).

    Scans ``stable`` of :func:`stabmap.models.beam_thrust.constant_thrust_spectrum`
    and bisects the first change.  NaN if stable up to ``thrust_max``.
    """
    samples = np.arange(0.0, thrust_max + step, step)
    ones = np.ones_like(samples)
    stable = constant_thrust_spectrum(modes, samples, control_gain * ones,
                                      sensor_station * ones, basis=basis).stable
    brackets = find_brackets(samples, ~stable)
    onset = np.nonzero(brackets.rising)[0]
    if onset.size == 0:
        return float("nan")
    first = Brackets(brackets.row[onset[:1]], brackets.lower[onset[:1]],
                     brackets.upper[onset[:1]], brackets.rising[onset[:1]])

    def unstable(row: np.ndarray, x: np.ndarray) -> np.ndarray:
        ones_x = np.ones_like(x)
        return ~constant_thrust_spectrum(modes, x, control_gain * ones_x,
                                         sensor_station * ones_x, basis=basis).stable

    refined = bisect_flag(unstable, first, xtol=tolerance)
    return float(0.5 * (refined.lower[0] + refined.upper[0]))


# --------------------------------------------------------------------------
# finalize: located boundaries and narrow-region search
# --------------------------------------------------------------------------

_GOLDEN = 0.5 * (np.sqrt(5.0) - 1.0)

# Below this many grid points finalize evaluates in-process (see _finalize).
DIRECT_EVALUATION_POINTS = 16 * 2048


def _merge_intervals(lower: np.ndarray, upper: np.ndarray, gap: float
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Union of intervals of one row (overlapping or within ``gap``)."""
    order = np.argsort(lower)
    merged_lo: list[float] = []
    merged_hi: list[float] = []
    for lo, hi in zip(lower[order], upper[order], strict=True):
        if merged_hi and lo <= merged_hi[-1] + gap:
            merged_hi[-1] = max(merged_hi[-1], hi)
        else:
            merged_lo.append(float(lo))
            merged_hi.append(float(hi))
    return np.asarray(merged_lo), np.asarray(merged_hi)


Probe = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]
"""``probe(row, x) -> (unstable, margin, edge indicator)`` at x of rows, batched."""


def illinois_rows(function: Callable[[np.ndarray, np.ndarray], np.ndarray], row: np.ndarray,
                  lower: np.ndarray, upper: np.ndarray, f_lower: np.ndarray,
                  f_upper: np.ndarray, xtol: float, max_iterations: int = 60
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Illinois (modified regula falsi) on many brackets of many rows at once.

    Like :func:`stabmap.numerics.brackets.brent_batched`, but the function
    also receives each bracket's row: ``function(row, x) -> f``.

    Returns
    -------
    estimate, converged, narrow
        The root estimate of each bracket, whether it converged (the bracket
        narrower than ``xtol``, or two successive estimates closer than
        ``xtol / 4``: regula falsi keeps one end far away, so the bracket
        alone is a slow criterion; the caller then confirms the sign change
        at ``estimate +- xtol/2``), and whether the bracket itself is
        narrower than ``xtol``.

    Notes
    -----
    A bisection step replaces the secant step when the bracket has not
    halved over the last three steps (guards against the linear convergence
    of regula falsi on strongly curved functions).
    """
    lo, hi = lower.astype(float).copy(), upper.astype(float).copy()
    f_lo, f_hi = f_lower.astype(float).copy(), f_upper.astype(float).copy()
    valid = np.isfinite(f_lo) & np.isfinite(f_hi) & (np.sign(f_lo) != np.sign(f_hi))
    side = np.zeros(lo.shape, dtype=int)
    estimate = 0.5 * (lo + hi)
    settled = np.zeros(lo.shape, dtype=bool)
    history = np.repeat((hi - lo)[None], 3, axis=0)
    for iteration in range(max_iterations):
        active = valid & ~settled & (hi - lo > xtol)
        if not active.any():
            break
        i = np.nonzero(active)[0]
        c = (lo[i] * f_hi[i] - hi[i] * f_lo[i]) / (f_hi[i] - f_lo[i])
        stalled = (hi[i] - lo[i]) > 0.5 * history[iteration % 3, i]
        inside = (c > lo[i]) & (c < hi[i]) & ~stalled
        c = np.where(inside, c, 0.5 * (lo[i] + hi[i]))
        history[iteration % 3, i] = hi[i] - lo[i]
        fc = np.asarray(function(row[i], c), dtype=float)
        bad = ~np.isfinite(fc)
        valid[i[bad]] = False
        i, c, fc, was_secant = i[~bad], c[~bad], fc[~bad], inside[~bad]
        settled[i] = was_secant & (np.abs(c - estimate[i]) <= 0.25 * xtol)
        estimate[i] = c
        same_as_lower = np.sign(fc) == np.sign(f_lo[i])
        exact = fc == 0.0
        # Illinois: halve the retained end's value when it is kept twice
        f_hi[i] = np.where(same_as_lower & (side[i] == -1), 0.5 * f_hi[i], f_hi[i])
        f_lo[i] = np.where(~same_as_lower & (side[i] == 1), 0.5 * f_lo[i], f_lo[i])
        lo[i] = np.where(same_as_lower, c, lo[i])
        f_lo[i] = np.where(same_as_lower, fc, f_lo[i])
        hi[i] = np.where(same_as_lower, hi[i], c)
        f_hi[i] = np.where(same_as_lower, f_hi[i], fc)
        side[i] = np.where(same_as_lower, -1, 1)
        settled[i[exact]] = True
    narrow = valid & (hi - lo <= xtol)
    estimate = np.where(narrow, 0.5 * (lo + hi), estimate)
    return estimate, valid & (settled | narrow), narrow


def refine_edges(brackets: Brackets, edge_lower: np.ndarray, edge_upper: np.ndarray,
                 probe: Probe, xtol: float, switch_width: float = 1e-3,
                 max_extensions: int = 6) -> np.ndarray:
    """Exact edge abscissae near brackets of a change of stability, to ``xtol``.

    The located edge is the zero of :func:`stabmap.numerics.floquet.edge_indicator`
    (a root Z reaching +-1, or two real roots meeting), not the
    tolerance-shifted edge of the stability flag: a point between the two
    carries a Z beyond [-1, 1] by less than the Z tolerance, and for a
    shallow tongue that band can be 1e-5 wide in Ω̄.

    0. A bracket whose stable end already has a negative indicator (it lies
       in that band) is extended outward from its stable end by doubling
       steps, at most ``max_extensions`` times, until the indicator turns
       positive.
    1. Batched bisection on the indicator's sign until every bracket is
       narrower than ``switch_width`` (far from the edge the indicator may
       switch branch, where regula falsi would crawl).
    2. Safeguarded Illinois on the indicator, analytic across the edge; an
       estimate that settled in a bracket still wider than ``xtol`` is
       accepted if the signed margin (same sign as the indicator) changes
       sign across ``estimate +- xtol/2``.
    3. The rest (a resonance point inside, where the indicator is undefined
       and counts as unstable) is bisected on the indicator's sign to
       ``xtol``; brackets that could not be extended fall back to bisection
       on the flag (tolerance-shifted edge).
    """
    if brackets.row.size == 0:
        return np.zeros(0)
    rows = brackets.row
    rising = brackets.rising
    lo, hi = brackets.lower.astype(float).copy(), brackets.upper.astype(float).copy()
    f_lo, f_hi = edge_lower.astype(float).copy(), edge_upper.astype(float).copy()

    def signed(values: np.ndarray) -> np.ndarray:
        # undefined (resonance, failed point) counts as unstable
        return np.where(np.isfinite(values), values, -1.0)

    f_lo, f_hi = signed(f_lo), signed(f_hi)
    # 0. stable end inside the tolerance band: walk outward
    stuck = np.nonzero((f_lo < 0.0) & (f_hi < 0.0))[0]
    flagged = np.zeros(lo.shape, dtype=bool)
    if stuck.size:
        rise = rising[stuck]
        stable_end = np.where(rise, lo[stuck], hi[stuck])
        stable_value = np.where(rise, f_lo[stuck], f_hi[stuck])
        direction = np.where(rise, -1.0, 1.0) * (hi[stuck] - lo[stuck])
        pending = np.ones(stuck.size, dtype=bool)
        for _ in range(max_extensions):
            index = np.nonzero(pending)[0]
            if index.size == 0:
                break
            # never step to Ω̄ <= 0 (the period would not exist)
            trial = np.maximum(stable_end[index] + direction[index], 0.5 * stable_end[index])
            value = signed(probe(rows[stuck[index]], trial)[2])
            positive = value >= 0.0
            # the zero lies between the last negative point and this one
            done = index[positive]
            target = stuck[done]
            outer, outer_value = trial[positive], value[positive]
            inner, inner_value = stable_end[done], stable_value[done]
            lo[target] = np.where(rise[done], outer, inner)
            f_lo[target] = np.where(rise[done], outer_value, inner_value)
            hi[target] = np.where(rise[done], inner, outer)
            f_hi[target] = np.where(rise[done], inner_value, outer_value)
            pending[done] = False
            going = index[~positive]
            stable_end[going] = trial[~positive]
            stable_value[going] = value[~positive]
            direction[going] *= 2.0
        flagged[stuck[pending]] = True
    active = ~flagged
    # 1. bisection on the indicator's sign
    for _ in range(200):
        wide = np.nonzero(active & (hi - lo > switch_width))[0]
        if wide.size == 0:
            break
        middle = 0.5 * (lo[wide] + hi[wide])
        indicator = signed(probe(rows[wide], middle)[2])
        same_as_upper = np.sign(indicator) == np.sign(f_hi[wide])
        up, down = wide[same_as_upper], wide[~same_as_upper]
        hi[up], f_hi[up] = middle[same_as_upper], indicator[same_as_upper]
        lo[down], f_lo[down] = middle[~same_as_upper], indicator[~same_as_upper]

    def edge(row: np.ndarray, x: np.ndarray) -> np.ndarray:
        return probe(row, x)[2]

    # 2. Illinois on the indicator
    estimate, converged, narrow = illinois_rows(edge, rows, lo, hi, f_lo, f_hi, xtol)
    converged &= active
    if (converged & ~narrow).any():
        index = np.nonzero(converged & ~narrow)[0]
        left = signed(probe(rows[index], estimate[index] - 0.5 * xtol)[1])
        right = signed(probe(rows[index], estimate[index] + 0.5 * xtol)[1])
        # the unstable side (negative) is the upper side of a rising edge
        consistent = np.where(rising[index], (left >= 0.0) & (right < 0.0),
                              (left < 0.0) & (right >= 0.0))
        converged[index[~consistent]] = False
    result = estimate
    # 3. bisection for the rest
    rest = np.nonzero(~converged & active)[0]
    if rest.size:

        def negative(row: np.ndarray, x: np.ndarray) -> np.ndarray:
            return signed(probe(row, x)[2]) < 0.0

        refined = bisect_flag(negative, Brackets(rows[rest], lo[rest], hi[rest], rising[rest]),
                              xtol=xtol)
        result[rest] = 0.5 * (refined.lower + refined.upper)
    if flagged.any():
        index = np.nonzero(flagged)[0]

        def unstable(row: np.ndarray, x: np.ndarray) -> np.ndarray:
            return probe(row, x)[0]

        refined = bisect_flag(unstable, Brackets(rows[index], brackets.lower[index],
                                                 brackets.upper[index], rising[index]),
                              xtol=xtol)
        result[index] = 0.5 * (refined.lower + refined.upper)
    return result


def locate_intervals(
    x: np.ndarray,
    unstable: np.ndarray,
    edge_values: np.ndarray,
    probe: Probe,
    loci: np.ndarray,
    solver: PulsatingOptions,
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Unstable intervals of every row, edges located, narrow ones found.

    Parameters
    ----------
    x
        Increasing samples of the fast axis (Ω̄), shape (s,).
    unstable
        Grid flags, shape (rows, s).
    edge_values
        Grid values of the edge indicator, shape (rows, s).
    probe
        ``probe(row, x) -> (unstable, margin, edge)``, batched.
    loci
        Seed abscissae per row, shape (rows, L) (NaN: none).
    solver
        Options (edge tolerance, window sizes, iterations).

    Returns
    -------
    lower, upper
        Per row, the merged intervals' edges (ascending).

    Notes
    -----
    1. Grid brackets: every change of the flag between samples.  An
       interval open at an end of the axis keeps the axis end.
    2. Around each locus whose window holds no unstable grid sample,
       ``search_samples`` points across ``+- search_window`` grid steps; if
       none is unstable, a golden-section search minimises the stability
       margin (which dips to zero or below where a region emanates) between
       the neighbours of the best sample, down to ``search_resolution``.
       Each unstable point found seeds two brackets to the window's ends.
    3. All brackets of 1 and 2 are refined together by :func:`refine_edges`
       to ``edge_tolerance``; intervals are merged per row.
    Everything is batched over all rows and loci per iteration.
    """
    rows, samples = unstable.shape
    tol = solver.edge_tolerance
    lo_parts: list[np.ndarray] = []
    hi_parts: list[np.ndarray] = []
    row_parts: list[np.ndarray] = []

    # 1. grid brackets (refined below together with the seeded ones)
    grid = find_brackets(x, unstable)
    column = np.searchsorted(x, grid.lower)
    grid_lower = edge_values[grid.row, column]
    grid_upper = edge_values[grid.row, column + 1]
    seeded: tuple[Brackets, np.ndarray, np.ndarray] | None = None
    seed_rows = np.zeros(0, dtype=int)
    left_ok = right_ok = np.zeros(0, dtype=bool)
    lo_seed = hi_seed = np.zeros(0)

    # 2. narrow regions near the loci
    step = float(np.median(np.diff(x))) if samples > 1 else 1.0
    row_index, locus_index = np.nonzero(
        np.isfinite(loci) & (loci > x[0]) & (loci < x[-1])
    )
    centre = loci[row_index, locus_index]
    # a window that already holds an unstable grid sample is resolved by the
    # grid brackets of step 1 (its region is at least a grid step wide)
    reach = solver.search_window * step
    first = np.searchsorted(x, centre - reach, side="left")
    last = np.searchsorted(x, centre + reach, side="right")
    cumulative = np.concatenate([np.zeros((rows, 1), int), np.cumsum(unstable, axis=1)], axis=1)
    resolved = cumulative[row_index, last] - cumulative[row_index, first] > 0
    row_index, locus_index, centre = (v[~resolved] for v in (row_index, locus_index, centre))
    if centre.size:
        offsets = np.linspace(-solver.search_window, solver.search_window,
                              solver.search_samples) * step
        window = np.clip(centre[:, None] + offsets[None, :], x[0], x[-1])
        flat_rows = np.repeat(row_index, offsets.size)
        flags, values, edges = (v.reshape(window.shape)
                                for v in probe(flat_rows, window.ravel()))
        values = np.where(np.isfinite(values), values, np.inf)
        found = np.asarray(flags.any(axis=1), dtype=bool)
        best = np.argmin(np.where(flags, -np.inf, values), axis=1)
        unstable_at = window[np.arange(centre.size), best]
        edge_at = edges[np.arange(centre.size), best]
        # golden section where the window shows no unstable sample
        search = np.nonzero(~found)[0]
        a = window[search, np.maximum(best[search] - 1, 0)]
        b = window[search, np.minimum(best[search] + 1, offsets.size - 1)]
        c = b - _GOLDEN * (b - a)
        d = a + _GOLDEN * (b - a)
        uc, fc, ec = probe(row_index[search], c)
        ud, fd, ed = probe(row_index[search], d)
        for _ in range(solver.search_iterations):
            hit = uc | ud
            if hit.any():
                where = np.nonzero(hit)[0]
                found[search[where]] = True
                unstable_at[search[where]] = np.where(uc[where], c[where], d[where])
                edge_at[search[where]] = np.where(uc[where], ec[where], ed[where])
            keep = ~hit & (b - a > solver.search_resolution)
            if not keep.any():
                break
            search, a, b, c, d, fc, fd, ec, ed = (
                v[keep] for v in (search, a, b, c, d, fc, fd, ec, ed))
            move_left = ~(fc >= fd)  # minimum in [a, d] (NaN counts as left)
            b = np.where(move_left, d, b)
            a = np.where(move_left, a, c)
            new = np.where(move_left, b - _GOLDEN * (b - a), a + _GOLDEN * (b - a))
            u_new, value, e_new = probe(row_index[search], new)
            fd, d, ed, fc, c, ec, uc, ud = (
                np.where(move_left, fc, value), np.where(move_left, c, new),
                np.where(move_left, ec, e_new),
                np.where(move_left, value, fd), np.where(move_left, new, d),
                np.where(move_left, e_new, ed),
                move_left & u_new, ~move_left & u_new)
        seeds = np.nonzero(found)[0]
        if seeds.size:
            seed_rows = row_index[seeds]
            inside = unstable_at[seeds]
            # the window's ends are stable unless a wide region reaches them;
            # such regions are grid regions already located in step 1
            left_ok = ~flags[seeds, 0]
            right_ok = ~flags[seeds, -1]
            brackets = Brackets(
                row=np.concatenate([seed_rows[left_ok], seed_rows[right_ok]]),
                lower=np.concatenate([window[seeds, 0][left_ok], inside[right_ok]]),
                upper=np.concatenate([inside[left_ok], window[seeds, -1][right_ok]]),
                rising=np.concatenate([np.ones(left_ok.sum(), bool),
                                       np.zeros(right_ok.sum(), bool)]),
            )
            edge_lower = np.concatenate([edges[seeds, 0][left_ok], edge_at[seeds][right_ok]])
            edge_upper = np.concatenate([edge_at[seeds][left_ok], edges[seeds, -1][right_ok]])
            seeded = (brackets, edge_lower, edge_upper)
            lo_seed = window[seeds, 0].copy()
            hi_seed = window[seeds, -1].copy()

    # 3. every edge of the chart refined in the same batched rounds
    all_brackets, all_lower, all_upper = grid, grid_lower, grid_upper
    if seeded is not None:
        all_brackets = Brackets(*(np.concatenate([getattr(grid, name), getattr(seeded[0], name)])
                                  for name in ("row", "lower", "upper", "rising")))
        all_lower = np.concatenate([grid_lower, seeded[1]])
        all_upper = np.concatenate([grid_upper, seeded[2]])
    located = refine_edges(all_brackets, all_lower, all_upper, probe, tol)
    edge, located = located[:grid.row.size], located[grid.row.size:]
    starts, ends = row_intervals(x, unstable, grid, edge)
    lo_parts += starts
    hi_parts += ends
    row_parts += [np.full(len(s), r) for r, s in enumerate(starts)]
    if seeded is not None:
        count_left = int(left_ok.sum())
        lo_seed[left_ok] = located[:count_left]
        hi_seed[right_ok] = located[count_left:]
        lo_parts.append(lo_seed)
        hi_parts.append(hi_seed)
        row_parts.append(seed_rows)

    all_rows = np.concatenate(row_parts) if row_parts else np.zeros(0, int)
    all_lo = np.concatenate(lo_parts) if lo_parts else np.zeros(0)
    all_hi = np.concatenate(hi_parts) if hi_parts else np.zeros(0)
    lower: list[np.ndarray] = []
    upper: list[np.ndarray] = []
    for r in range(rows):
        mine = all_rows == r
        lo, hi = _merge_intervals(all_lo[mine], all_hi[mine], 4.0 * tol)
        lower.append(lo)
        upper.append(hi)
    return lower, upper


def assign_loci(lower: np.ndarray, upper: np.ndarray, loci: np.ndarray) -> np.ndarray:
    """Index of the locus nearest each interval (0 distance if inside), -1 if none.

    Parameters
    ----------
    lower, upper
        Interval edges of one row, shape (k,).
    loci
        Locus abscissae of that row, shape (L,).
    """
    if lower.size == 0 or loci.size == 0:
        return np.full(lower.shape, -1, dtype=np.int16)
    distance = np.maximum(np.maximum(lower[:, None] - loci[None, :],
                                     loci[None, :] - upper[:, None]), 0.0)
    distance = np.where(np.isfinite(distance), distance, np.inf)
    nearest = np.argmin(distance, axis=1)
    none = ~np.isfinite(distance[np.arange(lower.size), nearest])
    return np.where(none, -1, nearest).astype(np.int16)


def _boundaries_drawn(names: list[str]) -> bool:
    """Whether finalize locates the boundaries: forcing_frequency and one other axis."""
    return "forcing_frequency" in names and len(names) == 2 and "modes" not in names


def check_sweep(fixed: Mapping[str, Any], axes: Mapping[str, np.ndarray],
                solver: PulsatingOptions) -> None:
    """Refuse at validation what :func:`_finalize` cannot do (see ``Analysis.check_sweep``).

    The Mettler loci the boundary search starts from depend on the
    longitudinal frequency (σ̄ = Ω̄/ω̄L), one value per chart.
    """
    if _boundaries_drawn(list(axes)) and "longitudinal_frequency" in axes:
        raise ValueError(
            "sweep.longitudinal_frequency: the pulsating boundaries over forcing_frequency "
            "need one longitudinal frequency per chart; expected a fixed "
            "longitudinal_frequency under parameters (or sweep thrust or thrust_ratio "
            "beside forcing_frequency)")


def _finalize(axes: Mapping[str, np.ndarray], fixed: Mapping[str, Any],
              solver: PulsatingOptions, grid: Mapping[str, np.ndarray],
              evaluate: Callable[[Mapping[str, np.ndarray]], dict[str, np.ndarray]]
              ) -> Finalized:
    names = list(axes)
    attributes: dict[str, Any] = {}
    basis = basis_of(fixed)
    constant = {name: fixed[name] for name in ("modes", "control_gain", "sensor_station")
                if name in fixed}
    if len(constant) == 3:
        attributes["critical_thrust"] = critical_thrust(
            int(constant["modes"]), float(constant["control_gain"]),
            float(constant["sensor_station"]), basis=basis)
    if not _boundaries_drawn(names):
        return Finalized(attributes=attributes)
    fast = names.index("forcing_frequency")
    slow_name = names[1 - fast]
    slow = np.asarray(axes[slow_name], dtype=float)
    x = np.asarray(axes["forcing_frequency"], dtype=float)
    stable = np.asarray(grid["stable"])
    status = np.asarray(grid["status"])
    edge_values = np.asarray(grid["edge_indicator"], dtype=float)
    if fast == 0:
        stable, status, edge_values = stable.T, status.T, edge_values.T
    order = np.argsort(x)
    x, stable, status = x[order], stable[:, order], status[:, order]
    edge_values = np.where(status == STATUS_OK, edge_values[:, order], np.nan)
    # failed points (resonance) count as unstable: no stable operation there
    unstable = (stable == 0) | (status != STATUS_OK)

    if stable.size < DIRECT_EVALUATION_POINTS:
        # small grids: the engine's callback would cut each probe into the
        # grid's tiny chunks (size/16 points), whose per-call overhead then
        # dominates; evaluate_points is pure and batch-independent, so the
        # values are identical (tests/validation/test_beal1965_part2.py)
        def evaluate(points: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
            n = len(next(iter(points.values())))
            full = {name: np.full(n, value) for name, value in fixed.items()
                    if np.ndim(value) == 0}
            full.update({name: np.asarray(value) for name, value in points.items()})
            return evaluate_points(full, solver)

    def probe(row: np.ndarray, frequency: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if row.size == 0:
            return np.zeros(0, bool), np.zeros(0), np.zeros(0)
        out = evaluate({slow_name: slow[row], "forcing_frequency": frequency})
        ok = out["status"] == STATUS_OK
        return ((out["stable"] == 0) | ~ok, np.where(ok, out["stability_margin"], np.nan),
                np.where(ok, out["edge_indicator"], np.nan))

    modes = int(fixed["modes"])
    values = {name: np.full(slow.shape, float(fixed[name])) for name in
              ("thrust", "control_gain", "sensor_station", "longitudinal_frequency")
              if name != slow_name}
    values[slow_name] = slow
    frequencies = constant_thrust_frequencies(modes, values["thrust"], values["control_gain"],
                                              values["sensor_station"], basis=basis)
    longitudinal = values["longitudinal_frequency"]
    if not np.all(longitudinal == longitudinal[0]):
        raise ValueError("sweep: the pulsating boundaries need a fixed longitudinal_frequency")
    loci = mettler_loci(frequencies, solver.loci_order, float(longitudinal[0]), float(x[-1]),
                        frequency_names(modes, basis))
    # resonance loci are searched too: their centre sample is singular and
    # counts as unstable, so the edges of the region around it get located
    lower, upper = locate_intervals(x, unstable, edge_values, probe, loci.frequency, solver)

    rows, count = slow.size, solver.max_intervals
    lo = np.full((rows, count), np.nan)
    hi = np.full((rows, count), np.nan)
    locus_of = np.full((rows, count), -1, dtype=np.int16)
    width = np.where(np.isfinite(loci.frequency), 0.0, np.nan)
    truncated = 0
    for r in range(rows):
        k = min(lower[r].size, count)
        truncated = max(truncated, lower[r].size - count)
        lo[r, :k], hi[r, :k] = lower[r][:k], upper[r][:k]
        assigned = assign_loci(lower[r], upper[r], loci.frequency[r])
        locus_of[r, :k] = assigned[:k]
        for index, w in zip(assigned, upper[r] - lower[r], strict=True):
            if index >= 0:
                width[r, index] += w
    attributes.update({
        "locus_labels": ";".join(loci.labels),
        "locus_kinds": ";".join(str(int(k)) for k in loci.kind),
        "edge_tolerance": solver.edge_tolerance,
        "intervals_truncated": int(truncated),
    })
    interval_dims = (slow_name, "interval")
    locus_dims = (slow_name, "locus")
    descriptions = [
        Variable("unstable_lo", "1", "lower edge Omega/omega_1 of each unstable interval",
                 dims=interval_dims, grid=False, allow_nonfinite=True),
        Variable("unstable_hi", "1", "upper edge Omega/omega_1 of each unstable interval",
                 dims=interval_dims, grid=False, allow_nonfinite=True),
        Variable("interval_locus", "1",
                 "index of the locus (locus_labels) each interval belongs to, -1 none",
                 dims=interval_dims, dtype="int16", grid=False, fill=-1),
        Variable("locus_frequency", "1", "Omega/omega_1 of each Mettler/resonance locus",
                 dims=locus_dims, grid=False, allow_nonfinite=True),
        Variable("locus_width", "1",
                 "total width in Omega/omega_1 of the unstable intervals of each locus "
                 "(0: no instability found, the paper's dashed lines)",
                 dims=locus_dims, grid=False, allow_nonfinite=True),
        Variable("constant_frequency", "1",
                 "constant-thrust frequencies omega_(i)/omega_1, ascending (B, 1, ..., N)",
                 dims=(slow_name, "frequency"), grid=False, allow_nonfinite=True),
    ]
    coordinates = [
        Coordinate("interval", np.arange(1, count + 1, dtype=np.int64), "1",
                   "unstable interval number along forcing_frequency, ascending"),
        Coordinate("locus", np.arange(len(loci.labels), dtype=np.int64), "1",
                   "locus number (labels in the root attribute locus_labels)"),
        Coordinate("frequency", np.arange(frequencies.shape[1], dtype=np.int64), "1",
                   "constant-thrust frequency number (0 = B, then 1..N)"),
    ]
    return Finalized(
        variables={"unstable_lo": lo, "unstable_hi": hi, "interval_locus": locus_of,
                   "locus_frequency": loci.frequency, "locus_width": width,
                   "constant_frequency": frequencies},
        descriptions=descriptions,
        coordinates=coordinates,
        attributes=attributes,
    )


PULSATING = Analysis(
    model=MODEL,
    name="pulsating",
    parameters=PARAMETERS,
    outputs=_outputs,
    evaluate=evaluate_points,
    solver_options=PulsatingOptions,
    finalize=_finalize,
    status_codes=STATUS_CODES,
    check_sweep=check_sweep,
    description=(
        "Floquet stability chart of q'' + (F + gamma cos(Omega tau) G) q = 0 (Beal 1965, "
        "Part II): growth rate, Mettler region type, located edges of every unstable "
        "interval along forcing_frequency and the Mettler loci they belong to."
    ),
)
