"""Batched bracketing and refinement of region edges along one axis.

Vehicle-agnostic: works on arrays of samples and on callables that evaluate a
batch of abscissae at once, so that every open bracket of a whole chart is
refined by one call per iteration.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Brackets:
    """Intervals [lower, upper] across which a boolean flag changes.

    Attributes
    ----------
    row
        Index of the row (slow-axis point) each bracket belongs to, shape (m,).
    lower, upper
        Abscissae enclosing the change, shape (m,).
    rising
        True where the flag is False at ``lower`` and True at ``upper``.
    """

    row: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    rising: np.ndarray


def find_brackets(x: np.ndarray, flag: np.ndarray) -> Brackets:
    """Locate every change of a boolean flag between neighbouring samples.

    Parameters
    ----------
    x
        Sample abscissae, shape (n,), increasing.
    flag
        Boolean samples, shape (rows, n).

    Returns
    -------
    Brackets
        One bracket per change, rows in order, abscissae increasing in a row.
    """
    flag = np.asarray(flag, dtype=bool)
    if flag.ndim == 1:
        flag = flag[None, :]
    change = flag[:, 1:] != flag[:, :-1]
    row, column = np.nonzero(change)
    return Brackets(
        row=row,
        lower=np.asarray(x)[column],
        upper=np.asarray(x)[column + 1],
        rising=flag[row, column + 1],
    )


def bisect_flag(
    predicate: Callable[[np.ndarray, np.ndarray], np.ndarray],
    brackets: Brackets,
    xtol: float,
    max_iterations: int = 2100,
    levels: int = 1,
    rtol: float = 0.0,
) -> Brackets:
    """Shrink every bracket by bisection on a boolean predicate, all at once.

    Parameters
    ----------
    predicate
        ``predicate(row, x) -> bool array``: the flag at abscissae ``x`` on
        rows ``row`` (both shape (k,)), evaluated as one batch.
    brackets
        Brackets from :func:`find_brackets`.
    xtol
        Absolute width at which a bracket is considered located; with
        ``rtol`` it is only the floor, for an edge at (or very near) 0.
    max_iterations
        Upper bound on bisection steps (each halves every open bracket).
        The default 2100 closes any finite float64 bracket (1e308 down to
        the smallest subnormal is 2^2098): with 200, a grid step from 26.6
        to 1e308 stopped at 3.1e247 and that was returned as the edge.
    levels
        Bisection steps taken per call of ``predicate``: each call gets the
        ``2**levels - 1`` midpoints those steps could visit, so few brackets
        cost ``levels`` times fewer calls.  The steps and the result are
        those of ``levels=1``, bit for bit.
    rtol
        Relative width at which a bracket is considered located: it is
        located once ``upper - lower <= max(xtol, rtol * min(|lower|, |upper|))``,
        so an edge is found to ``rtol / 2`` relative whatever the width of the
        bracket it started in (0 = the absolute ``xtol`` alone).

    Returns
    -------
    Brackets
        The refined brackets; the edge is at ``(lower + upper) / 2`` to
        within ``max(xtol, rtol * |edge|) / 2``, or to the floating-point
        resolution there when that is finer.  A bracket still open after ``max_iterations``
        has NaN ends: an edge that was not located is never a number.

    Notes
    -----
    Bisection rather than a secant method because stability indicators such
    as the Floquet growth rate vanish like a square root at a boundary, where
    superlinear methods lose their order; bisection's cost is only
    log2(width/xtol) batched calls.
    """
    lower = brackets.lower.astype(float).copy()
    upper = brackets.upper.astype(float).copy()
    steps_left = max_iterations
    while steps_left > 0:
        open_ = _still_open(lower, upper, xtol, rtol)
        if not open_.any():
            break
        index = np.nonzero(open_)[0]
        depth = min(levels, steps_left)
        lower[index], upper[index] = _bisection_steps(
            predicate, brackets.row[index], brackets.rising[index], lower[index],
            upper[index], xtol, depth, rtol)
        steps_left -= depth
    open_ = _still_open(lower, upper, xtol, rtol)
    lower[open_], upper[open_] = np.nan, np.nan
    return Brackets(brackets.row, lower, upper, brackets.rising)


def _still_open(lower: np.ndarray, upper: np.ndarray, xtol: float,
                rtol: float = 0.0) -> np.ndarray:
    """Brackets wider than ``max(xtol, rtol * min(|lower|, |upper|))`` whose middle
    is a float strictly inside."""
    middle = 0.5 * lower + 0.5 * upper  # halves first: no overflow near 1e308
    width = np.maximum(xtol, rtol * np.minimum(np.abs(lower), np.abs(upper)))
    # adjacent floats: located as far as float64 can tell
    return ((upper - lower) > width) & (middle > lower) & (middle < upper)


def _bisection_steps(predicate: Callable[[np.ndarray, np.ndarray], np.ndarray],
                     row: np.ndarray, rising: np.ndarray, lower: np.ndarray,
                     upper: np.ndarray, xtol: float, depth: int, rtol: float = 0.0
                     ) -> tuple[np.ndarray, np.ndarray]:
    """``depth`` bisection steps of open brackets from one predicate call.

    The call gets every midpoint of the binary tree of depth ``depth`` below
    each bracket (node ``n``'s children are ``2n + 1`` and ``2n + 2``), each
    computed as a plain step would compute it; the walk then takes, level by
    level, the half whose flag the middle shares, and stops a bracket as the
    plain loop would (located, or adjacent floats).
    """
    nodes = 2 ** depth - 1
    node_lower = np.empty((nodes, lower.size))
    node_upper = np.empty((nodes, lower.size))
    node_lower[0], node_upper[0] = lower, upper
    for parent in range(nodes // 2):
        middle = 0.5 * node_lower[parent] + 0.5 * node_upper[parent]
        node_lower[2 * parent + 1], node_upper[2 * parent + 1] = node_lower[parent], middle
        node_lower[2 * parent + 2], node_upper[2 * parent + 2] = middle, node_upper[parent]
    node_middle = 0.5 * node_lower + 0.5 * node_upper
    flags = np.asarray(predicate(np.tile(row, nodes), node_middle.ravel()),
                       dtype=bool).reshape(nodes, lower.size)
    lower, upper = lower.copy(), upper.copy()
    node = np.zeros(lower.size, int)
    column = np.arange(lower.size)
    active = np.ones(lower.size, bool)
    for _ in range(depth):
        active &= _still_open(lower, upper, xtol, rtol)
        middle = node_middle[node, column]
        same_as_upper = flags[node, column] == rising
        upper = np.where(active & same_as_upper, middle, upper)
        lower = np.where(active & ~same_as_upper, middle, lower)
        node = 2 * node + np.where(same_as_upper, 1, 2)
        node = np.where(node < nodes, node, 0)
    return lower, upper


def brent_batched(
    function: Callable[[np.ndarray], np.ndarray],
    lower: np.ndarray,
    upper: np.ndarray,
    xtol: float = 1e-12,
    rtol: float = 1e-12,
    max_iterations: int = 100,
) -> tuple[np.ndarray, np.ndarray]:
    """Roots of a smooth function on many brackets at once (Illinois method).

    Parameters
    ----------
    function
        ``function(x) -> f`` evaluated elementwise on a batch, shape (m,).
    lower, upper
        Brackets with ``f(lower) * f(upper) <= 0``, shape (m,).
    xtol, rtol
        Convergence when the bracket is narrower than ``xtol + rtol*|x|``.
    max_iterations
        Upper bound on iterations.

    Returns
    -------
    root, converged
        Root estimates and a flag per bracket (False: bracket was invalid
        or the iteration limit was reached).

    Notes
    -----
    The Illinois modification of regula falsi halves the retained end's
    function value when the same end is kept twice, giving superlinear
    convergence without Brent's bookkeeping, and it vectorises.
    """
    a = np.asarray(lower, dtype=float).copy()
    b = np.asarray(upper, dtype=float).copy()
    fa = np.asarray(function(a), dtype=float)
    fb = np.asarray(function(b), dtype=float)
    valid = np.isfinite(fa) & np.isfinite(fb) & (fa * fb <= 0)
    side = np.zeros(a.shape, dtype=int)
    root = np.where(fa == 0, a, b)
    done = ~valid | (fa == 0) | (fb == 0)
    for _ in range(max_iterations):
        active = ~done & (np.abs(b - a) > xtol + rtol * np.abs(b))
        done |= ~active & valid
        if not active.any():
            break
        i = np.nonzero(active)[0]
        c = (a[i] * fb[i] - b[i] * fa[i]) / (fb[i] - fa[i])
        fc = np.asarray(function(c), dtype=float)
        keep_a = fc * fb[i] < 0  # root between c and b: c replaces a
        # Illinois: halve the function value at the end kept twice in a row
        a_i, b_i, fa_i, fb_i = a[i], b[i], fa[i], fb[i]
        new_a = np.where(keep_a, b_i, a_i)
        new_fa = np.where(keep_a, fb_i, fa_i)
        repeated = (side[i] == -1) & ~keep_a
        new_fa = np.where(repeated, new_fa * 0.5, new_fa)
        a[i], fa[i] = new_a, new_fa
        b[i], fb[i] = c, fc
        side[i] = np.where(keep_a, 1, -1)
        root[i] = c
        done[i[fc == 0]] = True
    converged = valid & ((np.abs(b - a) <= xtol + rtol * np.abs(b)) | (fa * fb == 0))
    return root, converged


def row_intervals(x: np.ndarray, flag: np.ndarray, brackets: Brackets,
                  edge: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Flagged intervals of every row from located edges.

    Parameters
    ----------
    x
        Sample abscissae, shape (n,), increasing.
    flag
        Boolean samples, shape (rows, n) (True inside an interval).
    brackets
        The brackets of ``flag`` (:func:`find_brackets`), in their order.
    edge
        Located edge of each bracket, shape (m,).

    Returns
    -------
    starts, ends
        Per row, the interval starts and ends in increasing order; an
        interval still open at the first or last sample starts or ends there.
    """
    flag = np.asarray(flag, dtype=bool)
    if flag.ndim == 1:
        flag = flag[None, :]
    starts: list[np.ndarray] = []
    ends: list[np.ndarray] = []
    for row in range(flag.shape[0]):  # a few hundred rows at most: bookkeeping only
        mine = brackets.row == row
        rising, position = brackets.rising[mine], np.asarray(edge)[mine]
        head = [float(x[0])] if flag[row, 0] else []
        tail = [float(x[-1])] if flag[row, -1] else []
        starts.append(np.concatenate([head, position[rising]]).astype(float))
        ends.append(np.concatenate([position[~rising], tail]).astype(float))
    return starts, ends


def pad_rows(values: list[np.ndarray], width: int | None = None) -> np.ndarray:
    """Stack ragged rows into shape (rows, width), NaN padded.

    ``width`` defaults to the longest row (at least 1); longer rows are cut.
    """
    width = max(1, max((len(v) for v in values), default=0)) if width is None else width
    out = np.full((len(values), width), np.nan)
    for row, value in enumerate(values):
        count = min(len(value), width)
        out[row, :count] = value[:count]
    return out
