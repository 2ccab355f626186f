"""Edge refinement in rounds: every bracket of a chart advanced by one batched probe per round.

:class:`EdgeRefiner` holds the brackets of every edge of every row and, per
round, asks for one point per bracket (two in the round that closes it);
:func:`stabmap.models.beam_thrust.edges.locate_intervals` merges its requests
with the narrow-region search's into one probe call, so the number of
sequential probe rounds, not their size, is what the refinement costs.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Probe = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]
"""``probe(row, x) -> (unstable, margin, edge indicator)`` at x of rows, batched."""

Outputs = tuple[np.ndarray, np.ndarray, np.ndarray]
"""(unstable, margin, edge indicator) of the points of one request."""

_EXTEND, _ITERATE, _FLAG, _DONE, _SECTION = 0, 1, 2, 3, 4

# a bracket whose width did not halve over this many rounds is cut into equal sections
_STALL_ROUNDS = 2
# points per round of a sectioned bracket (it shrinks 4-fold per round)
_SECTIONS = 3
# a sectioned bracket returns to interpolation where the parabola through three of
# its points predicts the fourth to this fraction of their largest |indicator|
_SMOOTH = 0.05
# a move of the unstable end longer than this fraction of the first bracket is
# looked back on (see EdgeRefiner._looked_back)
_LOOK_FRACTION = 0.25
# float64 brackets close within ~2100 halvings (1e308 down to the smallest subnormal)
_MAX_ROUNDS = 2200


def signed(values: np.ndarray) -> np.ndarray:
    """The edge indicator with undefined values (resonance, failed point) as unstable."""
    return np.where(np.isfinite(values), values, -1.0)


def _nearest_unstable_change(change: np.ndarray, unstable_upper: np.ndarray) -> np.ndarray:
    """Index of the change nearest the unstable end of each row of segments: the last
    where the upper end is unstable, else the first (a row has at least one)."""
    first = np.argmax(change, axis=1)
    last = change.shape[1] - 1 - np.argmax(change[:, ::-1], axis=1)
    return np.where(unstable_upper, last, first)


def _quadratic_root(lo: np.ndarray, hi: np.ndarray, f_lo: np.ndarray, f_hi: np.ndarray,
                    third: np.ndarray, f_third: np.ndarray) -> np.ndarray:
    """Root in (lo, hi) of the parabola through the three points; NaN where there is none.

    ``p(x) = f_lo + d1 u + d2 u (u - w)``, ``u = x - lo``, ``w = hi - lo``
    (Newton's divided differences).  Since ``p(lo) p(hi) < 0`` exactly one
    root lies in (lo, hi); both roots are formed without cancellation and the
    one inside is kept.
    """
    width = hi - lo
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        d1 = (f_hi - f_lo) / width
        d2 = ((f_third - f_lo) / (third - lo) - d1) / (third - hi)
        b = d1 - d2 * width
        root = np.sqrt(b * b - 4.0 * d2 * f_lo)
        q = -0.5 * (b + np.copysign(root, b))
        first, second = f_lo / q, q / d2
        inside_first = (first > 0.0) & (first < width)
        u = np.where(inside_first, first, second)
        u = np.where(np.isfinite(u) & (u > 0.0) & (u < width), u, np.nan)
    return lo + u


class EdgeRefiner:
    """Zeros of the edge indicator in many brackets, advanced round by round.

    Parameters
    ----------
    xtol
        Absolute width [unit of the axis] to which every edge is located: a
        bracket is closed when it is at most ``xtol`` wide, and the edge is its
        middle (within ``xtol / 2`` of the indicator's change of sign).
    max_extensions
        Doubling steps allowed to a bracket whose stable end has a negative
        indicator (see Notes).

    Notes
    -----
    Per round and bracket ``[lo, hi]`` (indicator values of opposite signs):

    * the root of the parabola through ``lo``, ``hi`` and the third point
      (the last end given up, or the grid neighbour at the start), else the
      secant's root; a bracket that did not halve over three rounds takes the
      middle instead (kinks where the indicator switches branch, undefined
      points);
    * when the parabola's root differs from the secant's by less than
      ``xtol / 4`` (the estimate is then far better than ``xtol``), the round
      probes ``estimate +- 0.49 xtol`` instead: one round closes the bracket
      where the secant or Illinois method would keep its far end and need a
      second confirming round.

    A bracket whose stable end already has a negative indicator (it lies in
    the band where a root is beyond +-1 by less than the Z tolerance) is first
    extended outward from that end by doubling steps, at most
    ``max_extensions`` times, until the indicator is positive; one that cannot
    be is bisected on the stability flag (three points per round) instead.
    """

    # per bracket (see add): one array each, in the order the brackets were added
    row: np.ndarray
    rising: np.ndarray
    mode: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    f_lo: np.ndarray
    f_hi: np.ndarray
    third: np.ndarray
    f_third: np.ndarray
    start_lo: np.ndarray
    start_hi: np.ndarray
    step: np.ndarray
    stable_end: np.ndarray
    stable_value: np.ndarray
    result: np.ndarray
    extensions: np.ndarray
    rounds: np.ndarray
    end_step: np.ndarray
    look_back: np.ndarray
    look_end: np.ndarray
    look_value: np.ndarray
    look_from: np.ndarray
    look_from_value: np.ndarray
    look_stable: np.ndarray
    look_stable_value: np.ndarray
    history: np.ndarray
    value_history: np.ndarray

    def __init__(self, xtol: float, max_extensions: int = 6) -> None:
        self.xtol = float(xtol)
        self.max_extensions = int(max_extensions)
        names = ("row", "rising", "mode", "lo", "hi", "f_lo", "f_hi", "third", "f_third",
                 "start_lo", "start_hi", "step", "stable_end", "stable_value", "result",
                 "extensions", "rounds", "end_step", "look_back", "look_end", "look_value",
                 "look_from", "look_from_value", "look_stable", "look_stable_value")
        self._fields = names
        # each field is a view of the first ``count`` entries of its store, which
        # grows by doubling: an add writes its brackets in place instead of
        # concatenating 27 arrays (23 adds on Fig. 7)
        self._count = 0
        self._store: dict[str, np.ndarray] = {}
        for name in names:
            kind = int if name in ("row", "mode", "extensions", "rounds") else float
            self._store[name] = np.zeros(0, dtype=bool if name in ("rising", "end_step")
                                         else kind)
        for name in ("history", "value_history"):
            self._store[name] = np.zeros((_STALL_ROUNDS, 0))
        self._views()
        self._request: list[tuple[int, np.ndarray, np.ndarray]] = []
        self._spawned: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    @property
    def active(self) -> bool:
        """Whether some bracket is still open."""
        return bool((self.mode != _DONE).any())

    def add(self, row: np.ndarray, lower: np.ndarray, upper: np.ndarray, edge_lower: np.ndarray,
            edge_upper: np.ndarray, rising: np.ndarray, third: np.ndarray | None = None,
            edge_third: np.ndarray | None = None) -> np.ndarray:
        """Open brackets (their indicator values at the ends); returns their indices.

        ``third``, ``edge_third``: an optional point outside each bracket and its
        indicator (NaN: none) for the first interpolation.
        """
        count = row.size
        f_lo, f_hi = signed(np.asarray(edge_lower, float)), signed(np.asarray(edge_upper, float))
        lower, upper = np.asarray(lower, float), np.asarray(upper, float)
        stuck = (f_lo < 0.0) & (f_hi < 0.0)
        rising = np.asarray(rising, bool)
        nan = np.full(count, np.nan)
        third = nan if third is None else np.asarray(third, float)
        f_third = nan if edge_third is None else np.asarray(edge_third, float)
        new = {
            "row": np.asarray(row, int), "rising": rising,
            "mode": np.where(stuck, _EXTEND, _ITERATE),
            "lo": lower, "hi": upper, "f_lo": f_lo, "f_hi": f_hi,
            "third": np.where(np.isfinite(f_third), third, np.nan), "f_third": f_third,
            "start_lo": lower, "start_hi": upper,
            # extension: from the stable end outward by doubling steps (never to Ω̄ <= 0)
            "step": np.where(rising, -1.0, 1.0) * (upper - lower),
            "stable_end": np.where(rising, lower, upper),
            "stable_value": np.where(rising, f_lo, f_hi),
            "result": nan, "extensions": np.zeros(count, int), "rounds": np.zeros(count, int),
            "end_step": np.zeros(count, bool),
            "look_back": nan, "look_end": nan, "look_value": nan, "look_from": nan,
            "look_from_value": nan, "look_stable": nan, "look_stable_value": nan,
        }
        # an end exactly on the edge: located already
        exact_lo, exact_hi = (f_lo == 0.0) & ~stuck, (f_hi == 0.0) & ~stuck
        new["mode"] = np.where(exact_lo | exact_hi, _DONE, new["mode"])
        new["result"] = np.where(exact_lo, lower, np.where(exact_hi, upper, nan))
        first = self._count
        end = first + count
        capacity = self._store["row"].size
        if end > capacity:
            capacity = max(end, 2 * capacity)
            for name, stored in self._store.items():
                grown = np.empty(stored.shape[:-1] + (capacity,), dtype=stored.dtype)
                grown[..., :first] = stored[..., :first]
                self._store[name] = grown
        for name in self._fields:
            self._store[name][first:end] = new[name]
        self._store["history"][:, first:end] = np.inf
        self._store["value_history"][:, first:end] = np.inf
        self._count = end
        self._views()
        return np.arange(first, end)

    def _views(self) -> None:
        """Every field as the view of its store's first ``_count`` entries."""
        for name, stored in self._store.items():
            setattr(self, name, stored[..., :self._count])

    def request(self) -> tuple[np.ndarray, np.ndarray]:
        """The (row, x) this round asks for; closes brackets that need no more points."""
        self._request = []
        # the tests on the iterating brackets only (most of a chart's are done after a
        # few rounds), in ascending order as on the whole arrays
        iterate = np.nonzero(self.mode == _ITERATE)[0]
        lo, hi = self.lo[iterate], self.hi[iterate]
        # closed: no wider than xtol, or at adjacent floats
        middle = 0.5 * lo + 0.5 * hi
        closed = (hi - lo <= self.xtol) | ~((middle > lo) & (middle < hi))
        self._close(iterate[closed])
        iterate = iterate[~closed]
        # a probe that hit the zero exactly has located its edge
        f_lo_zero = self.f_lo[iterate] == 0.0
        hit = f_lo_zero | (self.f_hi[iterate] == 0.0)
        exact = iterate[hit]
        self.result[exact] = np.where(f_lo_zero[hit], self.lo[exact], self.hi[exact])
        self.mode[exact] = _DONE
        iterate = iterate[~hit]
        # an edge that was not located is never a number
        too_long = self.rounds[iterate] >= _MAX_ROUNDS
        lost = iterate[too_long]
        self.result[lost], self.mode[lost] = np.nan, _DONE
        iterate = iterate[~too_long]
        rows: list[np.ndarray] = []
        xs: list[np.ndarray] = []
        extend = np.nonzero(self.mode == _EXTEND)[0]
        if extend.size:
            trial = np.maximum(self.stable_end[extend] + self.step[extend],
                               0.5 * self.stable_end[extend])
            self._request.append((_EXTEND, extend, trial))
            rows.append(self.row[extend])
            xs.append(trial)
        # chosen before the iteration points, which switch stalled brackets to sections
        sectioned = {mode: np.nonzero(self.mode == mode)[0] for mode in (_SECTION, _FLAG)}
        if iterate.size:
            points = self._iteration_points(iterate)
            # a bracket that stalled is sectioned in this round already, from its
            # present ends, and asks for no iteration point
            stalled = self.mode[iterate] == _SECTION
            sectioned[_SECTION] = np.concatenate([sectioned[_SECTION], iterate[stalled]])
            iterate, points = iterate[~stalled], points[~stalled]
        if iterate.size:
            points = np.concatenate([points, self.look_back[iterate, None]], axis=1)
            self._request.append((_ITERATE, iterate, points))
            for column in range(points.shape[1]):
                use = np.isfinite(points[:, column])
                rows.append(self.row[iterate[use]])
                xs.append(points[use, column])
        fractions = np.arange(1, _SECTIONS + 1) / (_SECTIONS + 1)
        for mode, index in sectioned.items():
            if not index.size:
                continue
            points = self.lo[index, None] + fractions[None, :] * (self.hi - self.lo)[index, None]
            self._request.append((mode, index, points))
            rows.append(np.repeat(self.row[index], fractions.size))
            xs.append(points.ravel())
        if not rows:
            return np.zeros(0, int), np.zeros(0)
        return np.concatenate(rows), np.concatenate(xs)

    def receive(self, outputs: Outputs) -> None:
        """Take the probe's outputs for the points of the last :meth:`request`."""
        unstable, _, edge = outputs
        offset = 0
        for mode, index, points in self._request:
            if mode == _EXTEND:
                count = index.size
                self._extended(index, points, signed(edge[offset:offset + count]))
            elif mode == _ITERATE:
                use = np.isfinite(points)
                values = np.full(points.shape, np.nan)
                for column in range(points.shape[1]):
                    count = int(use[:, column].sum())
                    values[use[:, column], column] = signed(edge[offset:offset + count])
                    offset += count
                self._iterated(index, points, values)
                continue
            else:
                count = points.size
                if mode == _FLAG:
                    flags = unstable[offset:offset + count].reshape(points.shape).astype(bool)
                    self._sectioned(index, points, flags, None)
                else:
                    values = signed(edge[offset:offset + count]).reshape(points.shape)
                    self._sectioned(index, points, values < 0.0, values)
            offset += count

    def spawned(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Regions met by the look-backs since the last call: (row, x, indicator), x of
        shape (n, 3) ascending, a stable point, an unstable point, a stable point.

        A look-back that finds a stable point sends its bracket back to the
        zero nearest the unstable end; the unstable point the probe had moved
        to lies between that point and the bracket's stable end, so a region
        lies there, which the caller brackets on both sides (the old
        bisection kept such a region inside the interval, stable stretch and
        all).
        """
        if not self._spawned:
            return np.zeros(0, int), np.zeros((0, 3)), np.zeros((0, 3))
        rows, x, f = (np.concatenate(part) for part in zip(*self._spawned, strict=True))
        self._spawned = []
        return rows, x, f

    def results(self) -> np.ndarray:
        """Located edge of every bracket (in the order added)."""
        return self.result.copy()

    def closed(self, index: np.ndarray) -> np.ndarray:
        """Whether each of the brackets ``index`` is closed (its edge located or lost)."""
        return self.mode[index] == _DONE

    def stable_point(self, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The end of each bracket ``index`` with a positive indicator and that value, NaN
        where neither end has one (an edge on the stability flag, or a probe that hit
        the zero itself: a point on the edge is no stable point beyond it)."""
        stable_lo = self.f_lo[index] > 0.0
        stable_hi = ~stable_lo & (self.f_hi[index] > 0.0)
        x = np.where(stable_lo, self.lo[index], np.where(stable_hi, self.hi[index], np.nan))
        f = np.where(stable_lo, self.f_lo[index], np.where(stable_hi, self.f_hi[index], np.nan))
        return x, f

    # -- the steps -----------------------------------------------------------------

    def _close(self, index: np.ndarray) -> None:
        """The edge of a closed bracket: the secant's zero across it (far below ``xtol`` from
        the indicator's zero where it is smooth), the middle for the flag's brackets."""
        lo, hi, f_lo, f_hi = self.lo[index], self.hi[index], self.f_lo[index], self.f_hi[index]
        middle = 0.5 * lo + 0.5 * hi
        with np.errstate(divide="ignore", invalid="ignore"):
            secant = lo + (hi - lo) * (f_lo / (f_lo - f_hi))
        smooth = (self.mode[index] != _FLAG) & (secant >= lo) & (secant <= hi)
        self.result[index] = np.where(smooth, secant, middle)
        self.mode[index] = _DONE

    def _iteration_points(self, index: np.ndarray) -> np.ndarray:
        """Per bracket one point (column 0), or two points straddling the estimate."""
        lo, hi, f_lo, f_hi = self.lo[index], self.hi[index], self.f_lo[index], self.f_hi[index]
        width = hi - lo
        secant = lo + width * (f_lo / (f_lo - f_hi))
        secant = np.where((secant > lo) & (secant < hi), secant, 0.5 * lo + 0.5 * hi)
        quadratic = _quadratic_root(lo, hi, f_lo, f_hi, self.third[index], self.f_third[index])
        usable = np.isfinite(quadratic)
        estimate = np.where(usable, quadratic, secant)
        step = 0.98 * self.xtol
        # the estimate within xtol/2 of an end: one point xtol inside from that end
        near_lo = (estimate - lo < 0.5 * step) & (estimate - lo <= hi - estimate)
        near_hi = ~near_lo & (hi - estimate < 0.5 * step)
        at_end = (near_lo | near_hi) & ~self.end_step[index]
        estimate = np.where(at_end & near_lo, lo + step, np.where(at_end & near_hi, hi - step,
                                                                   estimate))
        # near the same end again after a step inside it that kept its sign (a zero of
        # small slope there, a near-tangency): halve, not a crawl of xtol per two rounds
        again = (near_lo | near_hi) & self.end_step[index]
        estimate = np.where(again, 0.5 * lo + 0.5 * hi, estimate)
        slot = self.rounds[index] % _STALL_ROUNDS
        # neither the bracket halved nor the smaller |indicator| at its ends fell 16-fold
        # (superlinear convergence does both; a jump or a double root neither)
        stalled = (width > 0.5 * self.history[slot, index]) & (
            np.minimum(np.abs(f_lo), np.abs(f_hi)) > 0.0625 * self.value_history[slot, index])
        # a pending look-back goes first (it may move the bracket back)
        stalled &= ~at_end & ~np.isfinite(self.look_back[index])
        # not superlinear here (a jump where the indicator switches branch, an undefined
        # point): equal sections from this round on (see request)
        self.mode[index[stalled]] = _SECTION
        half = 0.49 * self.xtol
        straddle = usable & ~stalled & ~at_end & (np.abs(quadratic - secant) <= 0.25 * self.xtol)
        left = np.where(straddle, np.maximum(estimate - half, lo + 0.25 * half), estimate)
        right = np.where(straddle, np.minimum(estimate + half, hi - 0.25 * half), np.nan)
        # a straddle that does not fit inside the bracket degenerates to one point
        right = np.where(right > left, right, np.nan)
        self.end_step[index] = at_end
        return np.stack([left, right], axis=1)

    def _iterated(self, index: np.ndarray, points: np.ndarray, values: np.ndarray) -> None:
        """New brackets from the probed points: the sign change next to the estimate; after
        the first round, the look-back point (see :meth:`_looked_back`)."""
        old_unstable = np.where(self.f_lo[index] < 0.0, self.lo[index], self.hi[index])
        old_value = np.where(self.f_lo[index] < 0.0, self.f_lo[index], self.f_hi[index])
        self._update(index, points[:, :2], values[:, :2])
        back = self._looked_back(index, points[:, 2], values[:, 2])
        # a probe moved the unstable end across unseen ground: look back half-way next round
        new_unstable = np.where(self.f_lo[index] < 0.0, self.lo[index], self.hi[index])
        moved = np.abs(new_unstable - old_unstable) > _LOOK_FRACTION * (
            self.start_hi[index] - self.start_lo[index])
        new_value = np.where(self.f_lo[index] < 0.0, self.f_lo[index], self.f_hi[index])
        # not where the probe converges (|indicator| down 16-fold, as in the stall test)
        converging = np.abs(new_value) <= 0.0625 * np.abs(old_value)
        look = ~back & moved & ~converging & (self.mode[index] == _ITERATE)
        self.look_back[index] = np.where(look, 0.5 * old_unstable + 0.5 * new_unstable, np.nan)
        self.look_end[index] = old_unstable
        self.look_value[index] = old_value
        # the unstable point and the stable end beyond it: a region if the look-back is stable
        self.look_from[index] = new_unstable
        self.look_from_value[index] = new_value
        stable_lo = self.f_lo[index] >= 0.0
        self.look_stable[index] = np.where(stable_lo, self.lo[index], self.hi[index])
        self.look_stable_value[index] = np.where(stable_lo, self.f_lo[index], self.f_hi[index])

    def _looked_back(self, index: np.ndarray, point: np.ndarray, value: np.ndarray
                     ) -> np.ndarray:
        """A stable look-back point: the bracket goes back to [old unstable end, point].

        The first probe of a bracket that lands on the unstable side moves the
        unstable end across ground no probe has seen; if a stable stretch lies
        there (several sign changes in one grid step), the edge nearest the
        unstable end is the one that claims no stable point unstable.
        """
        back = np.isfinite(point) & (value >= 0.0)
        i = index[back]
        if i.size:
            # the unstable point passed over lies between two stable points: a region of
            # its own, bracketed on both sides (see spawned)
            triple = np.sort(np.stack([point[back], self.look_from[i], self.look_stable[i]],
                                      axis=1), axis=1)
            upper_unstable = self.look_end[i] > point[back]
            f_look, f_from, f_stable = value[back], self.look_from_value[i], \
                self.look_stable_value[i]
            self._spawned.append((self.row[i], triple,
                                  np.stack([np.where(upper_unstable, f_stable, f_look), f_from,
                                            np.where(upper_unstable, f_look, f_stable)],
                                           axis=1)))
            end, end_value, x, f = self.look_end[i], self.look_value[i], point[back], value[back]
            upper_unstable = end > x
            self.lo[i] = np.where(upper_unstable, x, end)
            self.hi[i] = np.where(upper_unstable, end, x)
            self.f_lo[i] = np.where(upper_unstable, f, end_value)
            self.f_hi[i] = np.where(upper_unstable, end_value, f)
            self.third[i], self.f_third[i] = np.nan, np.nan
            self.history[:, i] = np.inf
            self.value_history[:, i] = np.inf
            self.end_step[i] = False
        return back

    def _update(self, index: np.ndarray, points: np.ndarray, values: np.ndarray) -> None:
        """The bracket from one or two points inside it."""
        slot = self.rounds[index] % _STALL_ROUNDS
        self.history[slot, index] = self.hi[index] - self.lo[index]
        self.value_history[slot, index] = np.minimum(np.abs(self.f_lo[index]),
                                                     np.abs(self.f_hi[index]))
        self.rounds[index] += 1
        lo, hi, f_lo, f_hi = self.lo[index], self.hi[index], self.f_lo[index], self.f_hi[index]
        two = np.isfinite(points[:, 1])
        # the ordered points lo < p0 <= p1 < hi (one point: p1 = p0)
        x = np.stack([lo, points[:, 0], np.where(two, points[:, 1], points[:, 0]), hi], axis=1)
        f = np.stack([f_lo, values[:, 0], np.where(two, values[:, 1], values[:, 0]), f_hi],
                     axis=1)
        negative = f < 0.0
        change = negative[:, 1:] != negative[:, :-1]
        # prefer the middle segment (between the two probes), then the change nearest
        # the unstable end: an edge found beyond a stable stretch would claim it unstable
        pick = np.where(change[:, 1], 1, _nearest_unstable_change(change, f_hi < 0.0))
        rows = np.arange(index.size)
        new_lo, new_hi = x[rows, pick], x[rows, pick + 1]
        # the third point: the nearest probed point outside the new bracket
        column = np.arange(4)[None, :]
        outside = ((column < pick[:, None]) | (column > pick[:, None] + 1)) & np.isfinite(f)
        outside &= (x != new_lo[:, None]) & (x != new_hi[:, None])
        distance = np.where(outside, np.minimum(np.abs(x - new_lo[:, None]),
                                                np.abs(x - new_hi[:, None])), np.inf)
        nearest = np.argmin(distance, axis=1)
        found = np.isfinite(distance[rows, nearest])
        self.third[index] = np.where(found, x[rows, nearest], np.nan)
        self.f_third[index] = np.where(found, f[rows, nearest], np.nan)
        self.lo[index], self.hi[index] = new_lo, new_hi
        self.f_lo[index], self.f_hi[index] = f[rows, pick], f[rows, pick + 1]

    def _extended(self, index: np.ndarray, trial: np.ndarray, value: np.ndarray) -> None:
        """A doubling step outward: a positive indicator closes the new bracket."""
        positive = value >= 0.0
        done = index[positive]
        rise = self.rising[done]
        outer, outer_value = trial[positive], value[positive]
        inner, inner_value = self.stable_end[done], self.stable_value[done]
        self.lo[done] = np.where(rise, outer, inner)
        self.f_lo[done] = np.where(rise, outer_value, inner_value)
        self.hi[done] = np.where(rise, inner, outer)
        self.f_hi[done] = np.where(rise, inner_value, outer_value)
        self.mode[done] = _ITERATE
        self.history[:, done] = np.inf
        self.value_history[:, done] = np.inf
        going = index[~positive]
        self.stable_end[going] = trial[~positive]
        self.stable_value[going] = value[~positive]
        self.step[going] *= 2.0
        self.extensions[going] += 1
        failed = going[self.extensions[going] >= self.max_extensions]
        # no positive indicator outside: the tolerance-shifted edge of the flag
        self.lo[failed], self.hi[failed] = self.start_lo[failed], self.start_hi[failed]
        self.mode[failed] = _FLAG

    def _sectioned(self, index: np.ndarray, points: np.ndarray, flags: np.ndarray,
                   indicator: np.ndarray | None) -> None:
        """Equal sections: the first change of the flag (``on_flag``) or of the indicator's
        sign between consecutive points; closed at ``xtol`` like the rest."""
        lo, hi = self.lo[index], self.hi[index]
        on_flag = indicator is None
        if on_flag:
            rising = self.rising[index]
            first, last = ~rising, rising
        else:
            first, last = self.f_lo[index] < 0.0, self.f_hi[index] < 0.0
        x = np.concatenate([lo[:, None], points, hi[:, None]], axis=1)
        flag = np.concatenate([first[:, None], flags, last[:, None]], axis=1)
        change = _nearest_unstable_change(flag[:, 1:] != flag[:, :-1], last)
        rows = np.arange(index.size)
        self.lo[index], self.hi[index] = x[rows, change], x[rows, change + 1]
        if not on_flag:
            values = np.concatenate([self.f_lo[index, None], indicator, self.f_hi[index, None]],
                                    axis=1)
            self.f_lo[index] = values[rows, change]
            self.f_hi[index] = values[rows, change + 1]
            self._resume_if_smooth(index, x, values, change)
        middle = 0.5 * self.lo[index] + 0.5 * self.hi[index]
        closed = (self.hi[index] - self.lo[index] <= self.xtol) | ~(
            (middle > self.lo[index]) & (middle < self.hi[index]))
        self._close(index[closed])

    def _resume_if_smooth(self, index: np.ndarray, x: np.ndarray, values: np.ndarray,
                          change: np.ndarray) -> None:
        """Back to interpolation where the indicator is smooth at the sections' scale: the
        parabola through the new bracket's ends and one neighbour predicts the other."""
        count, columns = x.shape
        rows = np.arange(count)
        # the four points j-1 .. j+2 around the new bracket [j, j+1], shifted inside
        start = np.clip(change - 1, 0, columns - 4)
        four = start[:, None] + np.arange(4)[None, :]
        px, pf = x[rows[:, None], four], values[rows[:, None], four]
        # Newton form through the first three, evaluated at the fourth
        with np.errstate(divide="ignore", invalid="ignore"):
            d1 = (pf[:, 1] - pf[:, 0]) / (px[:, 1] - px[:, 0])
            d2 = ((pf[:, 2] - pf[:, 1]) / (px[:, 2] - px[:, 1]) - d1) / (px[:, 2] - px[:, 0])
            predicted = pf[:, 0] + (px[:, 3] - px[:, 0]) * (d1 + d2 * (px[:, 3] - px[:, 1]))
        scale = np.abs(pf).max(axis=1)
        smooth = np.abs(predicted - pf[:, 3]) <= _SMOOTH * scale
        smooth &= (values[rows, change] != -1.0) & (values[rows, change + 1] != -1.0)
        if columns < 4 or not smooth.any():
            return
        back = index[smooth]
        # the third point: the neighbour outside the new bracket nearer to it
        outside = np.where(change[smooth] - 1 >= 0, change[smooth] - 1, change[smooth] + 2)
        self.third[back] = x[rows[smooth], outside]
        self.f_third[back] = values[rows[smooth], outside]
        self.mode[back] = _ITERATE
        self.history[:, back] = np.inf
        self.value_history[:, back] = np.inf
        self.end_step[back] = False
