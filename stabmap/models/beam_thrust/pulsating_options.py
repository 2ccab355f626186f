"""Solver options and status codes of the ``pulsating`` analysis."""

from __future__ import annotations

from typing import Literal

from stabmap.models.options import Options, option


class PulsatingOptions(Options):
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
        At most this many rounds of the search minimising the stability
        margin inside a window where no sample was unstable (each round
        probes the parabola's vertex and a point either side of it).
    search_resolution
        The search stops at this bracket width in Ω̄ around the margin
        minimum: a region narrower than this around it can be missed.
    max_intervals
        Size of the ``interval`` dimension (unstable intervals per row).
    """

    method: Literal["floquet", "hill"] = "floquet"
    steps_per_radian: float = option(1.5, gt=0.0, le=100.0)
    minimum_steps: int = option(8, ge=2, le=10_000)
    extra_harmonics: int = option(8, ge=1, le=200)
    check_harmonics: int = option(4, ge=1, le=50)
    # at 1e-3 relative error in Z the stability test |trace| <= 2 is no
    # longer decided by the monodromy (inf switched the check off)
    max_z_error: float = option(1e-7, gt=0.0, le=1e-3)
    refinements: int = option(3, ge=0, le=10)
    # ~3 s per point at two modes; the Fig. 7-9 charts need at most 236
    # (1.9e3 after three refinements), far inside the budget
    max_steps: int = option(100_000, ge=16, le=100_000_000)
    # a complex eigenproblem of order 1200 takes ~1 s; the Fig. 7-9 charts need <= 468
    max_matrix_size: int = option(1200, ge=16, le=20_000)
    resonance_tolerance: float = option(1e-9, gt=0.0, lt=0.1)
    loci_order: int = option(1, ge=1, le=4)
    edge_tolerance: float = option(1e-8, gt=0.0, le=1e-2)
    search_samples: int = option(9, ge=3, le=1000)
    search_window: float = option(1.0, gt=0.0, le=20.0)
    search_iterations: int = option(40, ge=0, le=200)
    search_resolution: float = option(1e-6, gt=0.0, le=1e-2)
    max_intervals: int = option(24, ge=1, le=1000)


MAX_FREQUENCY_RATIO = 1.0e4
"""Largest σ̄ = Ω̄/ω̄L whose G is computed: its Gauss-Legendre quadrature takes
about π σ̄ / 2 nodes (1.6e4 here); beyond, the point is not converged (status
3), instead of a quadrature order that cannot be allocated."""

STATUS_CODES: dict[int, str] = {}
"""No model-specific codes: longitudinal resonance is ``STATUS_SINGULAR`` (4),
an error estimate above ``max_z_error`` is ``STATUS_NOT_CONVERGED`` (3)."""
