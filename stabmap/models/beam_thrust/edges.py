"""Edges of the unstable intervals along ``forcing_frequency``: location and refinement.

Brackets from the grid and from the Mettler loci (for regions narrower than
the grid step) are refined together, and together with the narrow-region
search, in batched probe rounds (:mod:`stabmap.models.beam_thrust.refinement`)."""

from __future__ import annotations

import numpy as np

from stabmap.models.beam_thrust.pulsating_options import PulsatingOptions
from stabmap.models.beam_thrust.refinement import EdgeRefiner, Outputs, Probe, signed
from stabmap.numerics.brackets import Brackets, find_brackets

__all__ = ["Probe", "locate_intervals"]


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
    1. Grid brackets: every change of the flag between samples, refined by
       :class:`~stabmap.models.beam_thrust.refinement.EdgeRefiner` to
       ``edge_tolerance``.  An interval open at an end of the axis keeps the
       axis end.
    2. Around each locus whose window holds no unstable grid sample,
       ``search_samples`` points across ``+- search_window`` grid steps; if
       none is unstable, :class:`_NarrowSearch` minimises the edge indicator
       (which dips to zero or below where a region emanates) between the
       neighbours of the best sample, down to ``search_resolution``.  Each
       run of unstable points found (between stable points of the window)
       seeds two brackets, to the nearest points on either side with a
       non-negative indicator, refined like the grid's; a run reaching the
       window's end is followed beyond it (to the next grid sample, or to the
       stable end of that sample's grid bracket).
    3. Intervals are merged per row.
    Steps 1 and 2 run side by side: every round is one probe call holding
    the points of all brackets and all windows of the chart, and a seed's
    brackets join the refinement in the round after it is found.
    """
    rows = unstable.shape[0]
    tol = solver.edge_tolerance
    grid = find_brackets(x, unstable)
    column = np.searchsorted(x, grid.lower)
    refiner = EdgeRefiner(tol)
    third, edge_third = _grid_neighbour(x, edge_values, grid.row, column)
    grid_index = refiner.add(grid.row, grid.lower, grid.upper, edge_values[grid.row, column],
                             edge_values[grid.row, column + 1], grid.rising, third, edge_third)
    search = _NarrowSearch(x, unstable, edge_values, loci, solver)
    # the refiner index of the grid bracket starting at each sample (-1: none)
    search.grid_bracket[grid.row, column] = grid_index
    # regions inside a bracket, met by its look-backs: (row, left and right bracket)
    spawned: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    while True:
        refine_rows, refine_x = refiner.request()
        search_rows, search_x = search.request()
        if refine_x.size + search_x.size == 0:
            # the last grid brackets closed in this request: the runs waiting for them
            if search.follow(refiner):
                continue
            break
        outputs = probe(np.concatenate([refine_rows, search_rows]),
                        np.concatenate([refine_x, search_x]))
        count = refine_x.size
        refiner.receive((outputs[0][:count], outputs[1][:count], outputs[2][:count]))
        search.receive((outputs[0][count:], outputs[1][count:], outputs[2][count:]), refiner)
        search.follow(refiner)
        spawned_rows, spawned_x, spawned_f = refiner.spawned()
        if spawned_rows.size:
            # each side's bracket has the other side's stable point as its third
            left = refiner.add(spawned_rows, spawned_x[:, 0], spawned_x[:, 1], spawned_f[:, 0],
                               spawned_f[:, 1], np.ones(spawned_rows.size, bool),
                               spawned_x[:, 2], spawned_f[:, 2])
            right = refiner.add(spawned_rows, spawned_x[:, 1], spawned_x[:, 2], spawned_f[:, 1],
                                spawned_f[:, 2], np.zeros(spawned_rows.size, bool),
                                spawned_x[:, 0], spawned_f[:, 0])
            spawned.append((spawned_rows, left, right))
    located = refiner.results()
    grid_rows, starts, ends = _grid_intervals(x, unstable, grid, located[grid_index])
    lo_parts: list[np.ndarray] = [starts]
    hi_parts: list[np.ndarray] = [ends]
    row_parts: list[np.ndarray] = [grid_rows]
    seeded_rows, seeded_lower, seeded_upper = search.intervals(located)
    lo_parts.append(seeded_lower)
    hi_parts.append(seeded_upper)
    row_parts.append(seeded_rows)
    for spawned_rows, left, right in spawned:
        lo_parts.append(located[left])
        hi_parts.append(located[right])
        row_parts.append(spawned_rows)
    return _merge_rows(rows, row_parts, lo_parts, hi_parts, 4.0 * tol)


def _grid_intervals(x: np.ndarray, unstable: np.ndarray, grid: Brackets, edge: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(row, start, end) of the grid's unstable intervals, rows ascending: those of
    :func:`stabmap.numerics.brackets.row_intervals`, in its order, as flat arrays.

    An interval open at the first or last sample starts or ends there; the
    rising edges start the others, the falling edges end them, in the order of
    the brackets (rows in order, ascending in a row).
    """
    head = np.nonzero(unstable[:, 0])[0]
    tail = np.nonzero(unstable[:, -1])[0]
    rising, falling = np.nonzero(grid.rising)[0], np.nonzero(~grid.rising)[0]
    # within a row: the head (key -1) first, then the brackets in order; the tail last
    start_rows = np.concatenate([head, grid.row[rising]])
    start_key = np.concatenate([np.full(head.size, -1), rising])
    end_rows = np.concatenate([grid.row[falling], tail])
    end_key = np.concatenate([falling, np.full(tail.size, grid.row.size)])
    start_order = np.lexsort((start_key, start_rows))
    end_order = np.lexsort((end_key, end_rows))
    starts = np.concatenate([np.full(head.size, x[0]), edge[rising]])[start_order]
    ends = np.concatenate([edge[falling], np.full(tail.size, x[-1])])[end_order]
    return start_rows[start_order], starts.astype(float), ends.astype(float)


def _grid_neighbour(x: np.ndarray, edge_values: np.ndarray, row: np.ndarray,
                    column: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The grid sample beyond the end of each bracket nearer its zero (smaller |indicator|),
    a free third point for the first interpolation; NaN where there is none."""
    samples = x.size
    if row.size == 0:
        return np.zeros(0), np.zeros(0)
    left_end = np.abs(edge_values[row, column]) <= np.abs(edge_values[row, column + 1])
    beyond = np.where(left_end, column - 1, column + 2)
    beyond = np.where((beyond < 0) | (beyond >= samples), np.where(left_end, column + 2,
                                                                    column - 1), beyond)
    inside = (beyond >= 0) & (beyond < samples)
    beyond = np.clip(beyond, 0, samples - 1)
    value = np.where(inside, edge_values[row, beyond], np.nan)
    return np.where(inside, x[beyond], np.nan), value


_GOLDEN = 0.5 * (np.sqrt(5.0) - 1.0)

# offset of the type-2 branch's smooth values (all below 1 in magnitude near a minimum)
_BRANCH = 16.0


def _search_values(margin: np.ndarray, edge: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The margin to minimise (NaN as +inf) and its smooth form for the parabola.

    On the type-1 branch the margin is ``1 - |Z|`` and equals the indicator;
    on the type-2 branch it is the half-gap ``|Zi - Zj|/2``, which behaves like
    a square root near a double root, and the indicator is its square (the
    discriminant), smooth there: the parabola is fitted to whichever the
    point's branch gives, and only to three points of one branch.
    """
    margins = np.where(np.isfinite(margin), margin, np.inf)
    type_1 = edge == margin
    smooth = np.where(type_1, margin, edge)
    # the branches told apart by an offset the parabola test cannot miss: type 2 is
    # compared only with type 2 (see _NarrowSearch._next_points)
    return margins, np.where(np.isfinite(smooth), np.where(type_1, smooth, smooth + _BRANCH),
                             np.nan)


def _around_lowest(x: np.ndarray, margin: np.ndarray, smooth: np.ndarray,
                   indicator: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per row of points, the lowest margin and its two neighbours in x, shape (n, 3).

    Returns (x, margin, smooth margin, indicator) of the three.  Points not
    finite or repeated are dropped; where the lowest is the first or the last
    point, the middle is NaN (the bracket is the lowest point and its one
    neighbour) and the smooth values are NaN (no parabola).
    """
    count = x.shape[0]
    arrays = (x, margin, smooth, indicator)
    # v[rows, columns] is take_along_axis(v, columns, axis=1), at half its call cost
    rows = np.arange(count)[:, None]
    order = np.argsort(x, axis=1, kind="stable")
    x, margin, smooth, indicator = (v[rows, order] for v in arrays)
    dropped = ~np.isfinite(x) | np.concatenate([np.zeros((count, 1), bool),
                                                x[:, 1:] == x[:, :-1]], axis=1)
    x = np.where(dropped, np.inf, x)
    margin = np.where(dropped, np.inf, margin)
    order = np.argsort(x, axis=1, kind="stable")
    sorted_arrays = [v[rows, order] for v in (x, margin, smooth, indicator)]
    distinct = (~dropped).sum(axis=1)
    lowest = np.argmin(sorted_arrays[1], axis=1)
    at_left, at_right = lowest == 0, lowest == distinct - 1
    # the lowest at an end: bracket [end, its neighbour] around a NaN middle
    first = np.where(at_left, 0, np.where(at_right, distinct - 2, lowest - 1))
    columns = first[:, None] + np.array([0, 1, 2])[None, :]
    columns[at_left | at_right, 2] = columns[at_left | at_right, 1]
    out = [v[rows, columns] for v in sorted_arrays]
    end = at_left | at_right
    out[0][end, 1], out[1][end, 1], out[3][end, 1] = np.nan, np.inf, np.nan
    out[2][end] = np.nan
    return tuple(out)


class _NarrowSearch:
    """Step 2 of :func:`locate_intervals`: unstable points near the loci the grid missed.

    Round 0 probes a window of ``search_samples`` points across
    ``+- search_window`` grid steps around each locus whose window holds no
    unstable grid sample.  A window where some are unstable is seeded from
    them (see below); where its middle sample (the locus) is stable, the
    search goes on between the stable samples around it, at least three, as
    in a window with none (:meth:`_locus_stretch`): its unstable samples may
    belong to other regions, beside a narrower one at the locus (T̄0 = 22.5,
    ω̄L = 100, ``loci_order`` 4: the (ω(2) - ω(B))/2 region [1.07485,
    1.07567] in a window seeded by the 2ω(1)/2 region and the wide one above;
    its seeds had joined them all across the stable samples).  In every
    window searched, each
    further round probes the vertex ``v`` of the parabola through the lowest
    indicator value and its two neighbours, and ``v +- d`` (``d`` the vertex's
    last move, at least ``search_resolution / 4``): near its minimum the
    indicator is smooth (``1 - |Z|`` or the discriminant ``((Zi - Zj)/2)^2``),
    so the bracket around the minimum shrinks superlinearly where the
    golden-section search on the margin took 0.618 per round.  Where the three
    lowest points do not bracket a minimum, the round probes the quarter
    points of the bracket instead.  A window stops when a point is unstable,
    when its bracket is narrower than ``search_resolution``, or after
    ``search_iterations`` rounds.

    Beside it, in the same rounds, each such window runs the golden-section
    search of the margin (one point per round, two in the first) between the
    same neighbours, for as long as its parabolic search runs: the parabola
    stays at the lowest dip, which may be a zero-width touch of the margin
    beside a region the golden steps fall into (Fig. 7, row 117: a touch at
    0.65785, a region [0.654099, 0.654952] found at the golden search's third
    point).  The first unstable point of either seeds the window.

    The first unstable point found seeds the window: every run of its evaluated
    points that holds an unstable one, between points that are stable with a
    non-negative indicator, becomes an interval with a rising and a falling
    bracket to those stable points, so every stable point in the window splits
    the intervals there.  A run that reaches an end of the window continues to
    the nearest grid sample beyond it: bracketed to it when it is stable; when
    it is unstable, to the stable end of that sample's grid bracket once it is
    closed, where that lies beyond the window end (:meth:`follow`).  Before,
    only the first unstable point seeded, and its interval ran to an unstable
    window end over any stable points between: two tongues joined
    across a stable stretch (T̄0 = 26.5, ω̄L = 100, a 60-point grid: one
    interval [1.947, 2.415] over the grid point 2.0525, stable with margin
    1.2e-4), and a region beyond the window end was cut at it.
    """

    def __init__(self, x: np.ndarray, unstable: np.ndarray, edge_values: np.ndarray,
                 loci: np.ndarray, solver: PulsatingOptions) -> None:
        rows, samples = unstable.shape
        self.solver = solver
        # the grid, for the runs that reach a window's end (see _seed), and its brackets
        self.grid, self.grid_unstable, self.grid_edge = x, unstable, edge_values
        self.grid_bracket = np.full(unstable.shape, -1)
        # runs that reached a window end next to an unstable grid sample, waiting for
        # that sample's grid bracket (see follow): row, window end, its indicator,
        # grid bracket, whether the run lies above the window end (a rising edge)
        self.pending: list[np.ndarray] = [np.zeros(0, int), np.zeros(0), np.zeros(0),
                                          np.zeros(0, int), np.zeros(0, bool)]
        step = _median(np.diff(x)) if samples > 1 else 1.0
        row_index, _ = np.nonzero(np.isfinite(loci) & (loci > x[0]) & (loci < x[-1]))
        centre = loci[np.isfinite(loci) & (loci > x[0]) & (loci < x[-1])]
        # a window that already holds an unstable grid sample is resolved by the
        # grid brackets of step 1 (its region is at least a grid step wide)
        reach = solver.search_window * step
        first = np.searchsorted(x, centre - reach, side="left")
        last = np.searchsorted(x, centre + reach, side="right")
        cumulative = np.concatenate([np.zeros((rows, 1), int), np.cumsum(unstable, axis=1)],
                                    axis=1)
        resolved = cumulative[row_index, last] - cumulative[row_index, first] > 0
        self.row, centre = row_index[~resolved], centre[~resolved]
        offsets = np.linspace(-solver.search_window, solver.search_window,
                              solver.search_samples) * step
        self.window = np.clip(centre[:, None] + offsets[None, :], x[0], x[-1])
        self.round = 0
        # the windows being searched and their (left, middle, right) points
        self.search = np.zeros(0, int)
        self.points = np.zeros((0, 3))
        self.values = np.zeros((0, 3))  # the stability margin (NaN as +inf)
        self.smooth = np.zeros((0, 3))  # the margin, squared on the type-2 branch
        self.indicator = np.zeros((0, 3))  # the edge indicator (NaN as -1)
        self.vertex = np.zeros(0)
        self.was_vertex = np.zeros(0, bool)
        self.probed = np.zeros((0, 3))
        # which probed points repeat a known one, and which (see request)
        self.repeated = np.zeros((0, 3), bool)
        self.repeated_of = np.zeros((0, 3), int)
        self.samples_edge = np.zeros((0, samples))
        self.samples_unstable = np.zeros((0, samples), bool)
        self.samples_valid = np.zeros((0, samples), bool)
        # the golden-section lane (see _golden_request): windows, bracket [a, b], points
        # c < d and their margins, the points asked for this round
        self.golden = np.zeros(0, int)
        self.golden_abcd = np.zeros((0, 4))
        self.golden_margin = np.zeros((0, 2))
        self.golden_x = np.zeros((0, 2))
        # the seeded intervals: row, refiner indices of the lower and upper brackets
        # (-1: none) and the interval's end where there is none
        self.seed_row: list[np.ndarray] = []
        self.seed_left: list[np.ndarray] = []
        self.seed_right: list[np.ndarray] = []
        self.seed_lower: list[np.ndarray] = []
        self.seed_upper: list[np.ndarray] = []

    def request(self) -> tuple[np.ndarray, np.ndarray]:
        """The (row, x) of this round's search points."""
        if self.round == 0:
            return np.repeat(self.row, self.window.shape[1]), self.window.ravel()
        if self.search.size == 0:
            return np.zeros(0, int), np.zeros(0)
        self.probed = self._next_points()
        # a point at one of the three known points (the vertex - d of a vertex that moved
        # by d is the last vertex, a fifth of these points) is not probed again: its
        # outputs are the known point's (evaluate is pointwise and pure)
        same = self.probed[:, :, None] == self.points[:, None, :]
        self.repeated = same.any(axis=2)
        self.repeated_of = np.argmax(same, axis=2)
        new = ~self.repeated
        golden = np.isfinite(self.golden_x)
        return (np.concatenate([np.repeat(self.row[self.search], new.sum(axis=1)),
                                np.repeat(self.row[self.golden], golden.sum(axis=1))]),
                np.concatenate([self.probed[new], self.golden_x[golden]]))

    def receive(self, outputs: Outputs, refiner: EdgeRefiner) -> None:
        """Take this round's outputs; seed the refiner with the unstable points found."""
        unstable, margin, edge = outputs
        if self.round == 0:
            self.round = 1
            if not self.row.size:
                return
            shape = self.window.shape
            flags, values = unstable.reshape(shape).astype(bool), signed(edge.reshape(shape))
            self.samples_edge, self.samples_unstable = values, flags
            found = np.nonzero(flags.any(axis=1))[0]
            self._seed(found, self.window[found], values[found], flags[found], refiner)
            # a seeded window whose locus sample is stable searches on between the stable
            # samples around it: the unstable samples may be other regions' (see Notes)
            self.samples_valid = self._locus_stretch(flags, values, found)
            search = np.nonzero(self.samples_valid.any(axis=1))[0]
            if self.solver.search_iterations == 0 or not search.size:
                return
            margins, smooth = _search_values(margin.reshape(shape)[search],
                                             edge.reshape(shape)[search])
            margins = np.where(self.samples_valid[search], margins, np.inf)
            self.search = search
            self.points, self.values, self.smooth, self.indicator = _around_lowest(
                self._valid_samples(search), margins, smooth, values[search])
            self.vertex = self.window[search, np.argmin(margins, axis=1)]
            self._golden_start(search, margins)
            return
        if self.search.size == 0:
            return
        self.round += 1
        shape = self.probed.shape
        new = ~self.repeated
        count = int(new.sum())
        golden = (unstable[count:], margin[count:], edge[count:])
        unstable, margin, edge = self._with_repeated(unstable[:count], margin[:count],
                                                     edge[:count])
        flags = unstable.reshape(shape).astype(bool)
        values = signed(edge.reshape(shape))
        window = self.search
        # every point of the window known so far, for the seeds' brackets
        known_x = np.concatenate([self._valid_samples(window), self.points, self.probed],
                                 axis=1)
        known_f = np.concatenate([self.samples_edge[window], self.indicator, values], axis=1)
        known_u = np.concatenate([self.samples_unstable[window],
                                  np.zeros(self.points.shape, bool), flags], axis=1)
        hit = flags.any(axis=1)
        found = np.nonzero(hit)[0]
        if found.size:
            order = np.argsort(known_x[found], axis=1, kind="stable")
            rows = found[:, None]
            self._seed(window[found], known_x[rows, order], known_f[rows, order],
                       known_u[rows, order], refiner)
        # the three points around the lowest margin among the bracket and the new points
        margins, smooth = _search_values(margin.reshape(shape), edge.reshape(shape))
        x6 = np.concatenate([self.points, self.probed], axis=1)
        f6 = np.concatenate([self.values, margins], axis=1)
        s6 = np.concatenate([self.smooth, smooth], axis=1)
        e6 = np.concatenate([self.indicator, values], axis=1)
        points, margins, smooth, indicator = _around_lowest(x6, f6, s6, e6)
        keep = ~hit & (points[:, 2] - points[:, 0] > self.solver.search_resolution)
        keep &= self.round <= self.solver.search_iterations
        self.vertex = np.where(self.was_vertex, self.probed[:, 1], self.vertex)
        self.search = window[keep]
        self.points, self.values, self.smooth = points[keep], margins[keep], smooth[keep]
        self.indicator = indicator[keep]
        self.vertex = self.vertex[keep]
        self._golden_receive(golden, window[found], refiner)

    def _locus_stretch(self, flags: np.ndarray, values: np.ndarray, found: np.ndarray
                       ) -> np.ndarray:
        """Which samples of each window the search may use, shape (windows, samples).

        Every sample of a window with no unstable sample; in a seeded window
        whose middle sample (the locus) is stable with a non-negative indicator,
        the contiguous such samples around it, where they are at least three;
        none elsewhere (the window is not searched).
        """
        columns = flags.shape[1]
        seeded = np.asarray(flags.any(axis=1), bool)
        valid = np.repeat(~seeded[:, None], columns, axis=1)
        if not found.size or columns < 3:
            return valid
        middle = columns // 2
        stable = ~flags[found] & (values[found] >= 0.0)
        position = np.arange(columns)[None, :]
        # the nearest samples that are not stable on either side of the middle
        before = np.where(~stable & (position < middle), position, -1).max(axis=1)
        after = np.where(~stable & (position > middle), position, columns).min(axis=1)
        stretch = (position > before[:, None]) & (position < after[:, None])
        usable = stable[:, middle] & (after - before - 1 >= 3)
        valid[found] = stretch & usable[:, None]
        return valid

    def _valid_samples(self, windows: np.ndarray) -> np.ndarray:
        """The samples of ``windows``, NaN where the search may not use them."""
        return np.where(self.samples_valid[windows], self.window[windows], np.nan)

    def _with_repeated(self, unstable: np.ndarray, margin: np.ndarray, edge: np.ndarray
                       ) -> Outputs:
        """The outputs of every parabolic point of this round, shape (windows, 3): the
        probe's, and the known point's where the point was one (see :meth:`request`).

        A known point of a searched window is stable with a finite margin and
        indicator (an unstable or failed one would have seeded the window), so
        its stored margin and indicator are the probe's outputs there.
        """
        new = ~self.repeated
        rows = np.nonzero(self.repeated)
        source = self.repeated_of[rows]
        full_unstable = np.zeros(self.probed.shape, bool)
        full_margin = np.empty(self.probed.shape)
        full_edge = np.empty(self.probed.shape)
        full_unstable[new], full_margin[new], full_edge[new] = unstable, margin, edge
        full_margin[rows] = self.values[rows[0], source]
        full_edge[rows] = self.indicator[rows[0], source]
        return full_unstable.ravel(), full_margin.ravel(), full_edge.ravel()

    def _golden_start(self, search: np.ndarray, margins: np.ndarray) -> None:
        """The golden-section lane of the windows searched: between the neighbours of the
        lowest sample, its first two points asked for next round."""
        columns = margins.shape[1]
        best = np.argmin(margins, axis=1)
        # the neighbours among the samples the search may use (see _locus_stretch)
        valid = self.samples_valid[search]
        rows = np.arange(search.size)
        left = np.maximum(best - 1, 0)
        right = np.minimum(best + 1, columns - 1)
        left = np.where(valid[rows, left], left, best)
        right = np.where(valid[rows, right], right, best)
        a = self.window[search, left]
        b = self.window[search, right]
        c, d = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
        self.golden = search
        self.golden_abcd = np.stack([a, b, c, d], axis=1)
        self.golden_margin = np.full((search.size, 2), np.nan)
        self.golden_x = np.stack([c, d], axis=1)

    def _among(self, windows: np.ndarray, pool: np.ndarray) -> np.ndarray:
        """Which of ``windows`` (window numbers) are in ``pool``.

        A mask over the windows, not ``np.isin``: that sorts through
        ``np.unique``, which imports ``numpy.ma`` (25 ms of a run's start-up).
        """
        member = np.zeros(self.window.shape[0], bool)
        member[pool] = True
        return member[windows]

    def _golden_receive(self, outputs: Outputs, parabolic_hits: np.ndarray,
                        refiner: EdgeRefiner) -> None:
        """One golden-section step per window; an unstable point seeds like the
        parabola's (unless the parabola hit in the same window this round), and
        stops both; the lane stops with the window's parabolic search."""
        unstable, margin, edge = outputs
        asked = np.isfinite(self.golden_x)
        flags = np.zeros(asked.shape, bool)
        values = np.full(asked.shape, np.nan)
        indicator = np.full(asked.shape, np.nan)
        flags[asked] = unstable.astype(bool)
        values[asked] = np.where(np.isfinite(margin), margin, np.inf)
        indicator[asked] = signed(edge)
        self.golden_margin = np.where(asked, values, self.golden_margin)
        window = self.golden
        hit = flags.any(axis=1) & ~self._among(window, parabolic_hits)
        found = np.nonzero(hit)[0]
        if found.size:
            # the window's samples and the unstable point, ascending
            column = np.argmax(flags[found], axis=1)
            x = np.concatenate([self._valid_samples(window[found]),
                                self.golden_x[found, column][:, None]], axis=1)
            f = np.concatenate([self.samples_edge[window[found]],
                                indicator[found, column][:, None]], axis=1)
            u = np.concatenate([self.samples_unstable[window[found]],
                                np.ones((found.size, 1), bool)], axis=1)
            order = np.argsort(x, axis=1, kind="stable")
            rows = np.arange(found.size)[:, None]
            self._seed(window[found], x[rows, order], f[rows, order], u[rows, order], refiner)
            seeded = self._among(self.search, window[found])
            self.search, self.points = self.search[~seeded], self.points[~seeded]
            self.values, self.smooth = self.values[~seeded], self.smooth[~seeded]
            self.indicator, self.vertex = self.indicator[~seeded], self.vertex[~seeded]
        a, b, c, d = self.golden_abcd.T
        f_c, f_d = self.golden_margin.T
        keep = ~flags.any(axis=1) & self._among(window, self.search) & (
            b - a > self.solver.search_resolution)
        move_left = ~(f_c >= f_d)  # the minimum in [a, d] (NaN counts as left)
        b = np.where(move_left, d, b)
        a = np.where(move_left, a, c)
        new = np.where(move_left, b - _GOLDEN * (b - a), a + _GOLDEN * (b - a))
        c, d = np.where(move_left, new, d), np.where(move_left, c, new)
        f_c, f_d = np.where(move_left, np.nan, f_d), np.where(move_left, f_c, np.nan)
        self.golden = window[keep]
        self.golden_abcd = np.stack([a, b, c, d], axis=1)[keep]
        self.golden_margin = np.stack([f_c, f_d], axis=1)[keep]
        self.golden_x = np.stack([np.where(move_left, new, np.nan),
                                  np.where(move_left, np.nan, new)], axis=1)[keep]

    def _next_points(self) -> np.ndarray:
        """The vertex and the points at its last move either side; quarter points where the
        three points do not bracket a minimum."""
        left, middle, right = self.points.T
        f_left, f_middle, f_right = self.smooth.T
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            p = (middle - left) * (f_middle - f_right)
            q = (middle - right) * (f_middle - f_left)
            vertex = middle - 0.5 * ((middle - left) * p - (middle - right) * q) / (p - q)
        width = right - left
        one_branch = ((f_left >= 0.5 * _BRANCH) == (f_middle >= 0.5 * _BRANCH)) & (
            (f_right >= 0.5 * _BRANCH) == (f_middle >= 0.5 * _BRANCH))
        bracketed = one_branch & (f_middle <= f_left) & (f_middle <= f_right) & (
            middle > left) & (middle < right)
        valid = bracketed & np.isfinite(vertex) & (vertex > left) & (vertex < right)
        # stay near the lowest point: a second dip elsewhere in the bracket (a touching,
        # zero-width locus) must not draw the search away from a region beside it
        vertex = np.clip(vertex, middle - 0.25 * width, middle + 0.25 * width)
        move = np.clip(np.abs(vertex - self.vertex), 0.25 * self.solver.search_resolution,
                       0.125 * width)
        quarter = left[:, None] + np.array([0.25, 0.5, 0.75])[None, :] * width[:, None]
        around = np.stack([vertex - move, vertex, vertex + move], axis=1)
        around = np.clip(around, left[:, None], right[:, None])
        self.was_vertex = valid
        return np.where(valid[:, None], around, quarter)

    def _seed(self, window: np.ndarray, x: np.ndarray, values: np.ndarray, flags: np.ndarray,
              refiner: EdgeRefiner) -> None:
        """Brackets around every unstable run of each window's ascending points.

        A run is a maximal sequence of points that are not stable with a
        non-negative indicator (the stable ends a bracket needs) and that holds
        an unstable point; every stable point between two runs splits them, so
        each run is an interval of its own with a rising bracket from the stable
        point before it and a falling one to the stable point after it.  A run
        that reaches an end of the window (no stable point beyond it there)
        continues to the nearest grid sample beyond that end: bracketed to it
        when it is stable; when it is unstable, the interval ends at the window
        end until that sample's grid bracket is closed (:meth:`follow`); at the
        axis end when the window ends there.
        """
        if not window.size:
            return
        count, columns = x.shape
        valid = np.isfinite(x)  # the NaN middle of an end bracket sorts last
        member = valid & ~(~flags & (values >= 0.0))
        none = np.zeros((count, 1), bool)
        starts = member & ~np.concatenate([none, member[:, :-1]], axis=1)
        ends = member & ~np.concatenate([member[:, 1:], none], axis=1)
        # the runs in order (row-major: the k-th start pairs with the k-th end)
        run, first = np.nonzero(starts)
        _, last = np.nonzero(ends)
        unstable_count = np.concatenate([np.zeros((count, 1), int),
                                         np.cumsum(flags & valid, axis=1)], axis=1)
        keep = unstable_count[run, last + 1] - unstable_count[run, first] > 0
        run, first, last = run[keep], first[keep], last[keep]
        row = self.row[window[run]]
        lower_index, lower_fixed = self._side(
            refiner, row, x[run, first], values[run, first], first > 0,
            x[run, np.maximum(first - 1, 0)], values[run, np.maximum(first - 1, 0)], rising=True)
        end = valid.sum(axis=1)[run] - 1
        upper_index, upper_fixed = self._side(
            refiner, row, x[run, last], values[run, last], last < end,
            x[run, np.minimum(last + 1, columns - 1)],
            values[run, np.minimum(last + 1, columns - 1)], rising=False)
        self.seed_row.append(row)
        self.seed_left.append(lower_index)
        self.seed_right.append(upper_index)
        self.seed_lower.append(lower_fixed)
        self.seed_upper.append(upper_fixed)

    def _side(self, refiner: EdgeRefiner, row: np.ndarray, inner: np.ndarray,
              inner_value: np.ndarray, inside: np.ndarray, stable: np.ndarray,
              stable_value: np.ndarray, rising: bool) -> tuple[np.ndarray, np.ndarray]:
        """One side of each run: the refiner index of its bracket (-1: none) and the
        interval's end where it has none (NaN where it has one).

        ``inner`` is the run's last point on this side; ``stable`` (where
        ``inside``) the window's stable point beyond it.  Elsewhere the run
        reaches the window's end ``inner`` and continues to the nearest grid
        sample beyond it (see :meth:`_seed`).
        """
        grid = self.grid
        beyond = (np.searchsorted(grid, inner, side="left") - 1 if rising
                  else np.searchsorted(grid, inner, side="right"))
        at_axis_end = ~inside & ((beyond < 0) | (beyond >= grid.size))
        beyond = np.clip(beyond, 0, grid.size - 1)
        grid_unstable = self.grid_unstable[row, beyond]
        outer = np.where(inside, stable, grid[beyond])
        outer_value = np.where(inside, stable_value, self.grid_edge[row, beyond])
        # next to an unstable grid sample: the window end for now (see follow)
        follow = ~inside & ~at_axis_end & grid_unstable
        fixed = np.where(at_axis_end, grid[-1] if not rising else grid[0],
                         np.where(follow, inner, np.nan))
        if follow.any():
            i = np.nonzero(follow)[0]
            # the grid bracket between the sample and its neighbour towards the window
            # (grid_bracket[r, c] lies between samples c and c + 1)
            bracket = self.grid_bracket[row[i], beyond[i] if rising else beyond[i] - 1]
            added = [row[i], inner[i], inner_value[i], bracket, np.full(i.size, rising)]
            self.pending = [np.concatenate([known, part]) for known, part in
                            zip(self.pending, added, strict=True)]
        bracketed = np.isnan(fixed)
        index = np.full(row.size, -1)
        if bracketed.any():
            i = np.nonzero(bracketed)[0]
            ends = (outer[i], inner[i]) if rising else (inner[i], outer[i])
            values = (outer_value[i], inner_value[i]) if rising else (inner_value[i],
                                                                      outer_value[i])
            index[i] = refiner.add(row[i], ends[0], ends[1], values[0], values[1],
                                   np.full(i.size, rising))
        return index, fixed

    def follow(self, refiner: EdgeRefiner) -> bool:
        """Bracket the runs that reached a window end next to an unstable grid sample;
        whether a bracket was added.

        The grid bracket between that sample and its stable neighbour in the
        window holds the window end; its refinement keeps the edge nearest the
        unstable sample, so once it is closed its stable end, where it lies
        beyond the window end, is a stable point past the run: the run's own
        edge is bracketed between the window end and it (and refined like the
        rest) instead of the run being joined to the grid's region over the
        ground between, or cut at the window end.  A grid edge at or before
        the window end leaves the interval at the window end, where it
        overlaps the grid's.
        """
        row, inner, inner_value, bracket, above = self.pending
        if not row.size:
            return False
        ready = (bracket < 0) | refiner.closed(np.maximum(bracket, 0))
        if not ready.any():
            return False
        stable, stable_value = refiner.stable_point(np.maximum(bracket[ready], 0))
        row_r, inner_r, value_r, above_r = row[ready], inner[ready], inner_value[ready], \
            above[ready]
        beyond = (bracket[ready] >= 0) & np.isfinite(stable) & np.where(
            above_r, stable < inner_r, stable > inner_r)
        self.pending = [part[~ready] for part in self.pending]
        if not beyond.any():
            return False
        i = np.nonzero(beyond)[0]
        lower = np.where(above_r[i], stable[i], inner_r[i])
        upper = np.where(above_r[i], inner_r[i], stable[i])
        f_lower = np.where(above_r[i], stable_value[i], value_r[i])
        f_upper = np.where(above_r[i], value_r[i], stable_value[i])
        index = refiner.add(row_r[i], lower, upper, f_lower, f_upper, above_r[i])
        # an interval of its own from the window end, merged with the run's
        none = np.full(i.size, -1)
        self.seed_row.append(row_r[i])
        self.seed_left.append(np.where(above_r[i], index, none))
        self.seed_right.append(np.where(above_r[i], none, index))
        self.seed_lower.append(np.where(above_r[i], np.nan, inner_r[i]))
        self.seed_upper.append(np.where(above_r[i], inner_r[i], np.nan))
        return True

    def intervals(self, located: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(row, lower, upper) of every seeded interval: the located edges, or the grid
        sample or axis end a run reaching its window's end continues to."""
        if not self.seed_row:
            return np.zeros(0, int), np.zeros(0), np.zeros(0)
        left, right = np.concatenate(self.seed_left), np.concatenate(self.seed_right)
        lower = np.where(left >= 0, located[np.maximum(left, 0)],
                         np.concatenate(self.seed_lower))
        upper = np.where(right >= 0, located[np.maximum(right, 0)],
                         np.concatenate(self.seed_upper))
        return np.concatenate(self.seed_row), lower, upper


def _merge_rows(rows: int, row_parts: list[np.ndarray], lo_parts: list[np.ndarray],
                hi_parts: list[np.ndarray], gap: float
                ) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Per row, the union of its intervals (from the grid and from the seeds).

    All rows at once: sorted by (row, lower edge), a new interval starts where
    the lower edge lies beyond the running maximum of the upper edges (within
    the row) by more than ``gap``.  That is :func:`_merge_intervals`, bit for
    bit, where every interval is finite with ``lower <= upper`` and
    ``upper != 0`` (then the union does not depend on the order of equal lower
    edges); a row with any other interval goes through :func:`_merge_intervals`
    itself.
    """
    all_rows = np.concatenate(row_parts) if row_parts else np.zeros(0, int)
    all_lo = np.concatenate(lo_parts) if lo_parts else np.zeros(0)
    all_hi = np.concatenate(hi_parts) if hi_parts else np.zeros(0)
    if all_rows.size == 0:
        return [np.zeros(0) for _ in range(rows)], [np.zeros(0) for _ in range(rows)]
    order = np.lexsort((all_lo, all_rows))
    row, lo, hi = all_rows[order], all_lo[order], all_hi[order]
    counts = np.bincount(row, minlength=rows)
    column = np.arange(row.size) - (np.cumsum(counts) - counts)[row]
    width = int(counts.max())
    lower = np.full((rows, width), np.nan)
    upper = np.full((rows, width), -np.inf)
    lower[row, column], upper[row, column] = lo, hi
    valid = np.arange(width)[None, :] < counts[:, None]
    reach = np.maximum.accumulate(upper, axis=1)
    new = valid.copy()
    new[:, 1:] &= lower[:, 1:] > reach[:, :-1] + gap
    # the last interval of each merged one: the next starts anew or there is none
    last = valid.copy()
    last[:, :-1] &= new[:, 1:] | ~valid[:, 1:]
    merged = new.sum(axis=1)
    split = np.cumsum(merged)[:-1]
    merged_lo = np.split(lower[new], split)
    merged_hi = np.split(reach[last], split)
    unordered = ~(np.isfinite(lo) & np.isfinite(hi) & (lo <= hi) & (hi != 0.0))
    for r in np.nonzero(np.bincount(row[unordered], minlength=rows))[0]:
        mine = all_rows == r
        merged_lo[r], merged_hi[r] = _merge_intervals(all_lo[mine], all_hi[mine], gap)
    return merged_lo, merged_hi


def _median(values: np.ndarray) -> float:
    """``np.median`` of a 1-D array, bitwise, without importing ``numpy.ma`` (which
    ``np.median`` does: 13-38 ms of a run's start-up)."""
    ordered = np.sort(values)
    middle = ordered.size // 2
    if ordered.size % 2:
        return float(ordered[middle])
    return float((ordered[middle - 1] + ordered[middle]) / 2.0)
