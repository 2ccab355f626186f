"""Edges of the unstable intervals along ``forcing_frequency``: location and refinement.

Brackets from the grid and from the Mettler loci (for regions narrower than
the grid step) are refined by the Illinois method, batched over rows."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from stabmap.models.beam_thrust.pulsating_options import PulsatingOptions
from stabmap.numerics.brackets import Brackets, bisect_flag, find_brackets, row_intervals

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
    f_lo, f_hi = _signed(f_lo), _signed(f_hi)
    ends = (lo, hi, f_lo, f_hi)  # refined in place by steps 0 and 1
    # 0. stable end inside the tolerance band: walk outward
    flagged = _extend_stuck(rows, rising, ends, probe, max_extensions)
    active = ~flagged
    # 1. bisection on the indicator's sign
    _bisect_indicator(rows, active, ends, probe, switch_width)
    # 2. Illinois on the indicator
    result, converged = _illinois_edges(rows, rising, active, ends, probe, xtol)
    # 3. bisection for the rest
    rest = np.nonzero(~converged & active)[0]
    if rest.size:

        def negative(row: np.ndarray, x: np.ndarray) -> np.ndarray:
            return _signed(probe(row, x)[2]) < 0.0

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


Ends = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""(lower, upper, indicator at lower, indicator at upper) of every bracket."""


def _signed(values: np.ndarray) -> np.ndarray:
    """The edge indicator with undefined values (resonance, failed point) as unstable."""
    return np.where(np.isfinite(values), values, -1.0)


def _extend_stuck(rows: np.ndarray, rising: np.ndarray, ends: Ends, probe: Probe,
                  max_extensions: int) -> np.ndarray:
    """Step 0 of :func:`refine_edges`: brackets with a negative indicator at both ends
    extended outward from their stable end by doubling steps (``ends`` updated in place).

    Returns the brackets that could not be extended (flagged for bisection on the flag).
    """
    lo, hi, f_lo, f_hi = ends
    stuck = np.nonzero((f_lo < 0.0) & (f_hi < 0.0))[0]
    flagged = np.zeros(lo.shape, dtype=bool)
    if not stuck.size:
        return flagged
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
        value = _signed(probe(rows[stuck[index]], trial)[2])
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
    return flagged


def _bisect_indicator(rows: np.ndarray, active: np.ndarray, ends: Ends, probe: Probe,
                      switch_width: float) -> None:
    """Step 1: bisection on the indicator's sign until every active bracket is narrower
    than ``switch_width`` (``ends`` updated in place)."""
    lo, hi, f_lo, f_hi = ends
    for _ in range(200):
        wide = np.nonzero(active & (hi - lo > switch_width))[0]
        if wide.size == 0:
            break
        middle = 0.5 * (lo[wide] + hi[wide])
        indicator = _signed(probe(rows[wide], middle)[2])
        same_as_upper = np.sign(indicator) == np.sign(f_hi[wide])
        up, down = wide[same_as_upper], wide[~same_as_upper]
        hi[up], f_hi[up] = middle[same_as_upper], indicator[same_as_upper]
        lo[down], f_lo[down] = middle[~same_as_upper], indicator[~same_as_upper]


def _illinois_edges(rows: np.ndarray, rising: np.ndarray, active: np.ndarray, ends: Ends,
                    probe: Probe, xtol: float) -> tuple[np.ndarray, np.ndarray]:
    """Step 2: Illinois on the indicator; (estimates, accepted).

    An estimate in a bracket still wider than ``xtol`` is accepted only if the
    signed margin changes sign across ``estimate +- xtol/2`` as the edge's
    direction says.
    """
    lo, hi, f_lo, f_hi = ends

    def edge(row: np.ndarray, x: np.ndarray) -> np.ndarray:
        return probe(row, x)[2]

    estimate, converged, narrow = illinois_rows(edge, rows, lo, hi, f_lo, f_hi, xtol)
    converged &= active
    if (converged & ~narrow).any():
        index = np.nonzero(converged & ~narrow)[0]
        left = _signed(probe(rows[index], estimate[index] - 0.5 * xtol)[1])
        right = _signed(probe(rows[index], estimate[index] + 0.5 * xtol)[1])
        # the unstable side (negative) is the upper side of a rising edge
        consistent = np.where(rising[index], (left >= 0.0) & (right < 0.0),
                              (left < 0.0) & (right >= 0.0))
        converged[index[~consistent]] = False
    return estimate, converged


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
    rows = unstable.shape[0]
    tol = solver.edge_tolerance
    # 1. grid brackets (refined below together with the seeded ones)
    grid = find_brackets(x, unstable)
    column = np.searchsorted(x, grid.lower)
    grid_lower = edge_values[grid.row, column]
    grid_upper = edge_values[grid.row, column + 1]
    # 2. narrow regions near the loci
    seeds = _seed_narrow_regions(x, unstable, probe, loci, solver)
    # 3. every edge of the chart refined in the same batched rounds
    all_brackets, all_lower, all_upper = grid, grid_lower, grid_upper
    if seeds is not None:
        all_brackets = Brackets(*(np.concatenate([getattr(grid, name),
                                                  getattr(seeds.brackets, name)])
                                  for name in ("row", "lower", "upper", "rising")))
        all_lower = np.concatenate([grid_lower, seeds.edge_lower])
        all_upper = np.concatenate([grid_upper, seeds.edge_upper])
    located = refine_edges(all_brackets, all_lower, all_upper, probe, tol)
    edge, located = located[:grid.row.size], located[grid.row.size:]
    starts, ends = row_intervals(x, unstable, grid, edge)
    lo_parts: list[np.ndarray] = list(starts)
    hi_parts: list[np.ndarray] = list(ends)
    row_parts: list[np.ndarray] = [np.full(len(s), r) for r, s in enumerate(starts)]
    if seeds is not None:
        count_left = int(seeds.left_ok.sum())
        seeds.lower[seeds.left_ok] = located[:count_left]
        seeds.upper[seeds.right_ok] = located[count_left:]
        lo_parts.append(seeds.lower)
        hi_parts.append(seeds.upper)
        row_parts.append(seeds.rows)
    return _merge_rows(rows, row_parts, lo_parts, hi_parts, 4.0 * tol)


@dataclass(frozen=True)
class _Seeds:
    """Brackets seeded by the unstable points found near the loci.

    Each point seeds a bracket to each end of its search window (``left_ok``,
    ``right_ok``: the end is stable, so the bracket holds an edge); ``lower``
    and ``upper`` are the seeded intervals before refinement (the window ends),
    overwritten by the refined edges.
    """

    brackets: Brackets
    edge_lower: np.ndarray
    edge_upper: np.ndarray
    rows: np.ndarray
    left_ok: np.ndarray
    right_ok: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


def _seed_narrow_regions(x: np.ndarray, unstable: np.ndarray, probe: Probe, loci: np.ndarray,
                         solver: PulsatingOptions) -> _Seeds | None:
    """Step 2 of :func:`locate_intervals`: unstable points near the loci the grid missed.

    A window of ``search_samples`` points across ``+- search_window`` grid steps
    around each locus whose window holds no unstable grid sample; where none is
    unstable, :func:`_golden_search` of the stability margin.  None if no
    unstable point is found.
    """
    rows, samples = unstable.shape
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
    if not centre.size:
        return None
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
    _golden_search(row_index, window, best, found, unstable_at, edge_at, probe, solver)
    seeds = np.nonzero(found)[0]
    if not seeds.size:
        return None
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
    return _Seeds(brackets, edge_lower, edge_upper, seed_rows, left_ok, right_ok,
                  window[seeds, 0].copy(), window[seeds, -1].copy())


def _golden_search(row_index: np.ndarray, window: np.ndarray, best: np.ndarray,
                   found: np.ndarray, unstable_at: np.ndarray, edge_at: np.ndarray,
                   probe: Probe, solver: PulsatingOptions) -> None:
    """Golden-section minimum of the stability margin where a window shows no unstable sample.

    Between the neighbours of each window's best sample, down to
    ``search_resolution``; an unstable point met on the way is recorded in
    ``found``, ``unstable_at`` and ``edge_at`` (updated in place).  Batched over
    the windows: one probe per iteration for all of them, which is why the
    iteration stays one loop.
    """
    samples = window.shape[1]
    search = np.nonzero(~found)[0]
    a = window[search, np.maximum(best[search] - 1, 0)]
    b = window[search, np.minimum(best[search] + 1, samples - 1)]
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


def _merge_rows(rows: int, row_parts: list[np.ndarray], lo_parts: list[np.ndarray],
                hi_parts: list[np.ndarray], gap: float
                ) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Per row, the union of its intervals (from the grid and from the seeds)."""
    all_rows = np.concatenate(row_parts) if row_parts else np.zeros(0, int)
    all_lo = np.concatenate(lo_parts) if lo_parts else np.zeros(0)
    all_hi = np.concatenate(hi_parts) if hi_parts else np.zeros(0)
    lower: list[np.ndarray] = []
    upper: list[np.ndarray] = []
    for r in range(rows):
        mine = all_rows == r
        lo, hi = _merge_intervals(all_lo[mine], all_hi[mine], gap)
        lower.append(lo)
        upper.append(hi)
    return lower, upper
