"""``beam-thrust`` under pulsating thrust: Floquet charts (Beal 1965, Part II).

The Galerkin equations of the beam under the end thrust ``T0 (1 + γ cos Ω̄τ)``
are (Beal 1965, Eq. 19)

    q'' + [F + γ cos(Ω̄ τ) G(σ̄)] q = 0,   σ̄ = Ω̄ / ω̄L,

with ``F`` and ``G`` from :mod:`stabmap.models.beam_thrust.matrices` (coordinates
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
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from stabmap.models.base import (
    STATUS_OK,
    Analysis,
    Coordinate,
    EarlyTask,
    Finalized,
    Variable,
    run_tasks,
)
from stabmap.models.beam_thrust.basis import basis_of
from stabmap.models.beam_thrust.edges import Probe, locate_intervals
from stabmap.models.beam_thrust.loci import (
    Loci,
    assign_loci,
    constant_thrust_frequencies,
    critical_thrust,
    frequency_names,
    mettler_loci,
)
from stabmap.models.beam_thrust.parameters import MODEL, PARAMETERS, prepare
from stabmap.models.beam_thrust.point_stability import _outputs, evaluate_points
from stabmap.models.beam_thrust.pulsating_options import STATUS_CODES, PulsatingOptions
from stabmap.models.beam_thrust.units import (
    axis_coordinates,
    frequency_to_hertz,
    reference_attributes,
    structure_model,
    thrust_to_newton,
)
from stabmap.numerics import floquet_kernel

Evaluator = Callable[[Mapping[str, np.ndarray]], dict[str, np.ndarray]]


@dataclass(frozen=True)
class _Chart:
    """The grid as rows along ``forcing_frequency`` (ascending), one row per slow value."""

    slow_name: str
    slow: np.ndarray  # (rows,) values of the other axis
    frequency: np.ndarray  # (columns,) forcing_frequency, ascending
    unstable: np.ndarray  # (rows, columns) bool; failed points (resonance) count as unstable
    edge_values: np.ndarray  # (rows, columns) edge indicator, NaN at failed points
    failed: np.ndarray  # (rows, columns) bool: status > 0, not computed


@dataclass(frozen=True)
class _IntervalTable:
    """Located unstable intervals per row, padded to ``max_intervals``, and their loci."""

    lower: np.ndarray  # (rows, max_intervals)
    upper: np.ndarray
    locus: np.ndarray  # (rows, max_intervals) int16, -1 none
    locus_width: np.ndarray  # (rows, loci) total unstable width on each locus
    truncated: int  # largest number of intervals of a row beyond max_intervals
    failed: np.ndarray | None = None  # (rows, max_intervals) int8: 1 holds failed points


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
              evaluate: Evaluator) -> Finalized:
    """Critical thrust and, on a (slow axis, forcing_frequency) chart, the located intervals.

    Steps: the critical thrust of the constant-thrust system (root attribute);
    the grid's rows along forcing_frequency; a probe that evaluates extra points
    of a row; the Mettler loci of each row; the located edges of every unstable
    interval (grid brackets and loci); the intervals assigned to loci; the
    output variables.
    """
    # usually computed on a worker during the grid (early_tasks)
    critical, = run_tasks(_critical_tasks(fixed), None, getattr(evaluate, "early", None))
    attributes = dict(critical)
    model = structure_model(fixed)
    if model is not None:
        attributes.update(reference_attributes(model))
    names = list(axes)
    if not _boundaries_drawn(names):
        return Finalized(attributes=attributes, coordinates=axis_coordinates(fixed, axes))
    chart = _chart_rows(axes, grid)
    probe = _row_probe(chart, fixed, solver, evaluate)
    frequencies, loci = _row_loci(chart, fixed, solver)
    # resonance loci are searched too: their centre sample is singular and
    # counts as unstable, so the edges of the region around it get located
    lower, upper = locate_intervals(chart.frequency, chart.unstable, chart.edge_values, probe,
                                    loci.frequency, solver)
    table = _marked(_interval_table(lower, upper, loci, solver.max_intervals), chart)
    attributes.update({
        "edge_tolerance": solver.edge_tolerance,
        "intervals_truncated": int(table.truncated),
    })
    finalized = _chart_outputs(chart.slow_name, table, loci, frequencies, attributes,
                               "Hz" if model is not None else "1")
    finalized.coordinates += axis_coordinates(fixed, axes)
    return finalized


_CRITICAL_TASK = "critical_thrust"


def _critical_tasks(fixed: Mapping[str, Any]) -> list[EarlyTask]:
    """The critical-thrust attribute as a task: it depends on the fixed parameters alone."""
    return [EarlyTask(_CRITICAL_TASK, _critical_thrust_attribute, (dict(fixed),))]


def early_tasks(fixed: Mapping[str, Any], axes: Mapping[str, np.ndarray],
                solver: PulsatingOptions, grid: Mapping[str, np.ndarray], known: np.ndarray,
                submitted: frozenset[str]) -> list[EarlyTask]:
    """Finalize work that can run on the workers during the grid (``Analysis.early_tasks``).

    The critical thrust of the constant-thrust system (eight spectrum calls,
    7-9 ms of finalize's serial part on Fig. 7) needs none of the grid: it is
    returned before the first chunk.
    """
    return [task for task in _critical_tasks(fixed) if task.key not in submitted]


def _critical_thrust_attribute(fixed: Mapping[str, Any]) -> dict[str, Any]:
    """``critical_thrust`` of the constant system when modes, gain and station are fixed."""
    constant = {name: fixed[name] for name in ("modes", "control_gain", "sensor_station")
                if name in fixed}
    if len(constant) != 3:
        return {}
    critical = critical_thrust(int(constant["modes"]), float(constant["control_gain"]),
                               float(constant["sensor_station"]), basis=basis_of(fixed))
    model = structure_model(fixed)
    if model is None:
        return {"critical_thrust": critical}
    # a structure: N, with the nondimensional T l^2/EI_ref beside it
    return {"critical_thrust": float(thrust_to_newton(model, np.asarray(critical))),
            "critical_thrust_nondimensional": critical}


def _chart_rows(axes: Mapping[str, np.ndarray], grid: Mapping[str, np.ndarray]) -> _Chart:
    """Rows along forcing_frequency, sorted ascending, failed points marked unstable."""
    names = list(axes)
    fast = names.index("forcing_frequency")
    slow_name = names[1 - fast]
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
    return _Chart(slow_name, np.asarray(axes[slow_name], dtype=float), x, unstable, edge_values,
                  status != STATUS_OK)


def _row_probe(chart: _Chart, fixed: Mapping[str, Any], solver: PulsatingOptions,
               evaluate: Evaluator) -> Probe:
    """``probe(row, frequency)``: instability, margin and edge indicator at extra points."""
    # every probe round goes through the engine's evaluate, which shares a batch
    # between the --jobs worker threads (pieces of 2048 points beyond that); the
    # values are those of one evaluate_points call (tests/unit/test_engine.py)
    def probe(row: np.ndarray, frequency: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if row.size == 0:
            return np.zeros(0, bool), np.zeros(0), np.zeros(0)
        out = evaluate({chart.slow_name: chart.slow[row], "forcing_frequency": frequency})
        ok = out["status"] == STATUS_OK
        return ((out["stable"] == 0) | ~ok, np.where(ok, out["stability_margin"], np.nan),
                np.where(ok, out["edge_indicator"], np.nan))

    return probe


def _row_loci(chart: _Chart, fixed: Mapping[str, Any], solver: PulsatingOptions
              ) -> tuple[np.ndarray, Loci]:
    """Constant-thrust frequencies (rows, m) and the Mettler loci of every row."""
    modes = int(fixed["modes"])
    basis = basis_of(fixed)
    values = {name: np.full(chart.slow.shape, float(fixed[name])) for name in
              ("thrust", "control_gain", "sensor_station", "longitudinal_frequency")
              if name != chart.slow_name}
    values[chart.slow_name] = chart.slow
    model = structure_model(fixed)
    thrust = values["thrust"] / model.reference_thrust if model else values["thrust"]
    frequencies = constant_thrust_frequencies(modes, thrust, values["control_gain"],
                                              values["sensor_station"], basis=basis)
    if model is not None:
        # the chart's axis is in Hz: the loci are linear in the frequencies
        frequencies = frequency_to_hertz(model, frequencies)
    longitudinal = values["longitudinal_frequency"]
    if not np.all(longitudinal == longitudinal[0]):
        raise ValueError("sweep: the pulsating boundaries need a fixed longitudinal_frequency")
    resonances = None
    if model is not None and model.bar is not None:
        # the structure's own axial resonances, in Hz like the chart's axis
        resonances = frequency_to_hertz(model, model.axial_frequencies(16)
                                        / model.reference_frequency)
    loci = mettler_loci(frequencies, solver.loci_order, float(longitudinal[0]),
                        float(chart.frequency[-1]), frequency_names(modes, basis), resonances)
    return frequencies, loci


def _interval_table(lower: list[np.ndarray], upper: list[np.ndarray], loci: Loci,
                    count: int) -> _IntervalTable:
    """Pad each row's intervals to ``count`` and sum their widths on the loci.

    Every interval of every row at once: its locus as :func:`assign_loci` gives
    it for its row (the same elementwise distances), and the widths added to
    their loci in the order of the rows and intervals (``np.add.at`` adds
    repeated indices in order), as row by row.
    """
    rows = len(lower)
    sizes = np.asarray([edges.size for edges in lower], dtype=int)
    lo = np.full((rows, count), np.nan)
    hi = np.full((rows, count), np.nan)
    locus_of = np.full((rows, count), -1, dtype=np.int16)
    width = np.where(np.isfinite(loci.frequency), 0.0, np.nan)
    truncated = max(0, int((sizes - count).max())) if rows else 0
    if not sizes.sum():
        return _IntervalTable(lo, hi, locus_of, width, truncated)
    row = np.repeat(np.arange(rows), sizes)
    column = np.arange(row.size) - np.repeat(np.cumsum(sizes) - sizes, sizes)
    flat_lo, flat_hi = np.concatenate(lower), np.concatenate(upper)
    assigned = assign_loci(flat_lo, flat_hi, loci.frequency[row])
    kept = column < count
    lo[row[kept], column[kept]] = flat_lo[kept]
    hi[row[kept], column[kept]] = flat_hi[kept]
    locus_of[row[kept], column[kept]] = assigned[kept]
    on_locus = assigned >= 0
    np.add.at(width, (row[on_locus], assigned[on_locus]), (flat_hi - flat_lo)[on_locus])
    return _IntervalTable(lo, hi, locus_of, width, truncated)


def _marked(table: _IntervalTable, chart: _Chart) -> _IntervalTable:
    """The table with what the grid did not compute said, not passed off as found.

    A failed point counts as unstable (no stable operation there), so an
    interval holding one may end where the computation stopped, not at a
    stability edge: ``failed`` is 1 for it.  A row without a stable point
    (every point unstable or failed, e.g. above the critical thrust) has no
    regions to measure along the loci: its locus widths are NaN, not the
    0 that means "no instability found".
    """
    rows = chart.failed.shape[0]
    held = np.concatenate([np.zeros((rows, 1), dtype=np.int64),
                           np.cumsum(chart.failed, axis=1)], axis=1)
    row = np.arange(rows)[:, None]
    # grid points in [lower, upper]; a NaN (no interval) sorts past every point
    first = np.searchsorted(chart.frequency, table.lower, side="left")
    last = np.searchsorted(chart.frequency, table.upper, side="right")
    failed = ((held[row, last] > held[row, first]) & np.isfinite(table.lower)).astype(np.int8)
    without_stable = np.asarray(chart.unstable.all(axis=1))
    width = np.where(without_stable[:, None], np.nan, table.locus_width)
    return replace(table, locus_width=width, failed=failed)


def _chart_outputs(slow_name: str, table: _IntervalTable, loci: Loci, frequencies: np.ndarray,
                   attributes: dict[str, Any], units: str = "1") -> Finalized:
    """The grid=False variables of the chart: intervals, loci, constant-thrust frequencies.

    ``units`` of the frequency-valued outputs: "1" (Ω/ω1), "Hz" with a structure
    (f = Ω/2π as on the forcing_frequency axis, ω(i)/2π for the roots); their
    long_names say which.
    """
    count = table.lower.shape[1]
    interval_dims = (slow_name, "interval")
    locus_dims = (slow_name, "locus")
    # the long_names name the quantity in the variable's units
    if units == "1":
        forcing, root = "Omega/omega_1", "omega_(i)/omega_1"
    else:  # Hz, as the forcing_frequency axis
        forcing, root = "f = Omega/(2 pi)", "f_(i) = omega_(i)/(2 pi)"
    descriptions = [
        Variable("unstable_lo", units, f"lower edge {forcing} of each unstable interval",
                 dims=interval_dims, grid=False, allow_nonfinite=True),
        Variable("unstable_hi", units, f"upper edge {forcing} of each unstable interval",
                 dims=interval_dims, grid=False, allow_nonfinite=True),
        Variable("interval_failed", "1",
                 "1 where the interval holds grid points that were not computed (status "
                 "> 0, counted unstable): its edges there are where the computation "
                 "stopped, not located stability edges", dims=interval_dims, dtype="int8",
                 grid=False, fill=0, flags=INTERVAL_FLAGS),
        Variable("interval_locus", "1",
                 "position along locus of the locus each interval belongs to, -1 none",
                 dims=interval_dims, dtype="int16", grid=False, fill=-1),
        Variable("locus_frequency", units, f"{forcing} of each Mettler/resonance locus",
                 dims=locus_dims, grid=False, allow_nonfinite=True),
        Variable("locus_width", units,
                 f"total width in {forcing} of the unstable intervals of "
                 "each locus (0: no instability found, the paper's dashed lines; NaN: "
                 "no stable point on the row, e.g. above the critical thrust)",
                 dims=locus_dims, grid=False, allow_nonfinite=True),
        Variable("locus_kind", "1", "kind of each locus (which Mettler type it bounds)",
                 dims=("locus",), dtype="int8", grid=False, fill=0, flags=LOCUS_FLAGS),
        Variable("constant_frequency", units,
                 f"constant-thrust frequencies {root}, ascending (B, 1, ..., N)",
                 dims=(slow_name, "constant_root"), grid=False, allow_nonfinite=True),
    ]
    coordinates = [
        Coordinate("interval", np.arange(count, dtype=np.int32), "1",
                   "unstable interval index along forcing_frequency from 0, ascending"),
        Coordinate("locus", np.asarray(loci.labels, dtype=str), "1",
                   "Mettler/resonance locus, e.g. 2*omega(1) or omega(2)+omega(1)"),
        Coordinate("constant_root", np.arange(frequencies.shape[1], dtype=np.int32), "1",
                   "constant-thrust frequency index (0 = B, then 1..N)"),
    ]
    return Finalized(
        variables={"unstable_lo": table.lower, "unstable_hi": table.upper,
                   "interval_locus": table.locus, "locus_frequency": loci.frequency,
                   "interval_failed": (table.failed if table.failed is not None
                                       else np.zeros(table.lower.shape, dtype=np.int8)),
                   "locus_width": table.locus_width, "constant_frequency": frequencies,
                   "locus_kind": np.asarray(loci.kind, dtype=np.int8)},
        descriptions=descriptions,
        coordinates=coordinates,
        attributes=attributes,
    )


# whether an interval holds points the grid did not compute, as CF flag meanings
INTERVAL_FLAGS: dict[int, str] = {0: "computed", 1: "holds_failed_points"}

# the kinds of loci (loci.Loci.kind) as CF flag meanings
LOCUS_FLAGS: dict[int, str] = {
    0: "longitudinal_resonance",
    1: "type_1_twice_a_frequency",
    2: "type_2_sum_or_difference_of_frequencies",
}


def _releases_gil(solver: PulsatingOptions) -> bool:
    """The Floquet route runs in the GIL-free compiled kernel (when it was built)."""
    return solver.method == "floquet" and floquet_kernel.ENABLED


PULSATING = Analysis(
    model=MODEL,
    name="pulsating",
    parameters=PARAMETERS,
    prepare=prepare,
    outputs=_outputs,
    evaluate=evaluate_points,
    solver_options=PulsatingOptions,
    finalize=_finalize,
    finalize_stage="locating edges",
    status_codes=STATUS_CODES,
    check_sweep=check_sweep,
    early_tasks=early_tasks,
    description=(
        "Floquet stability chart of q'' + (F + gamma cos(Omega tau) G) q = 0 (Beal 1965, "
        "Part II): growth rate, Mettler region type, located edges of every unstable "
        "interval along forcing_frequency and the Mettler loci they belong to."
    ),
    releases_gil=_releases_gil,
)
