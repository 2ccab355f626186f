"""numerics.brackets against cases with known edges."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from stabmap.numerics.brackets import (
    Brackets,
    bisect_flag,
    brent_batched,
    find_brackets,
    pad_rows,
    row_intervals,
)

X = np.linspace(0.0, 10.0, 41)
SCALE = np.array([1.0, 1.3])


def _flag(row: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.sin(x * SCALE[row]) > 0


def test_bisection_locates_every_edge_of_every_row() -> None:
    flags = _flag(np.repeat([[0], [1]], X.size, axis=1), X[None, :])
    refined = bisect_flag(_flag, find_brackets(X, flags), xtol=1e-10)
    edge = 0.5 * (refined.lower + refined.upper)
    exact = np.pi * np.round(edge * SCALE[refined.row] / np.pi) / SCALE[refined.row]
    # bisection to xtol leaves the edge within xtol/2 of the true one
    assert np.max(np.abs(edge - exact)) <= 0.5e-10
    assert np.all(refined.upper - refined.lower <= 1e-10)


def test_row_intervals_close_open_ends_and_pad() -> None:
    flags = _flag(np.repeat([[0], [1]], X.size, axis=1), X[None, :])
    flags[:, 0] = True  # open at the grid start on both rows
    refined = bisect_flag(_flag, find_brackets(X, flags), xtol=1e-12)
    starts, ends = row_intervals(X, flags, refined, 0.5 * (refined.lower + refined.upper))
    for row in range(2):
        assert starts[row][0] == X[0]
        assert len(starts[row]) == len(ends[row])
        assert np.all(ends[row] > starts[row])
        np.testing.assert_allclose(ends[row][0], np.pi / SCALE[row], atol=1e-12)
    padded = pad_rows(starts)
    assert padded.shape == (2, max(len(s) for s in starts))
    assert np.isnan(padded[0, len(starts[0]):]).all()
    assert pad_rows([np.array([1.0, 2.0, 3.0])], width=2).tolist() == [[1.0, 2.0]]


def test_brent_batched_finds_roots_and_flags_bad_brackets() -> None:
    def function(z: np.ndarray) -> np.ndarray:
        return np.cos(z) - z  # one root, 0.739085...

    roots, converged = brent_batched(function, np.array([0.0, 0.5, 2.0]),
                                     np.array([1.0, 0.9, 3.0]))
    assert converged.tolist() == [True, True, False]  # no sign change on [2, 3]
    # Illinois stops at xtol = rtol = 1e-12 on the bracket
    np.testing.assert_allclose(function(roots[:2]), 0.0, atol=1e-11)


@pytest.mark.parametrize("levels", [2, 3, 4, 5])
def test_bisect_flag_levels_take_the_plain_steps_in_fewer_calls(levels: int) -> None:
    """Several steps per predicate call give the plain bisection's brackets bit
    for bit (noisy flags, located and unlocatable brackets, a step budget that
    is not a multiple of ``levels``), in about ``levels`` times fewer calls."""
    rng = np.random.default_rng(levels)
    count = 40
    lower = rng.uniform(-5.0, 5.0, count)
    upper = lower + rng.choice([1e-12, 1e-3, 0.25, 3.0, 1e300], count)
    edge = lower + rng.uniform(0.0, 1.0, count) * (upper - lower)
    rising = rng.random(count) < 0.5
    calls = {"plain": 0, "levels": 0}

    def flag(name: str) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
        def predicate(row: np.ndarray, x: np.ndarray) -> np.ndarray:
            calls[name] += 1
            unstable = (x > edge[row]) ^ (np.sin(1e3 * x) > 0.9)
            return np.where(rising[row], unstable, ~unstable)
        return predicate

    brackets = Brackets(np.arange(count), lower, upper, rising)
    for xtol, budget in ((1e-10, 2100), (0.0, 2100), (1e-3, 7)):
        calls.update(plain=0, levels=0)
        plain = bisect_flag(flag("plain"), brackets, xtol, budget)
        stepped = bisect_flag(flag("levels"), brackets, xtol, budget, levels=levels)
        np.testing.assert_array_equal(stepped.lower, plain.lower)
        np.testing.assert_array_equal(stepped.upper, plain.upper)
        assert calls["levels"] <= -(-calls["plain"] // levels) + 1


@pytest.mark.parametrize("upper", [40.0, 1.0e11, 1.0e308])
def test_bisect_flag_rtol_is_relative_to_the_edge_not_to_the_bracket(upper: float) -> None:
    # the edge at 26.577 is found to rtol/2 of itself whatever bracket it started
    # in; xtol is only the floor, for an edge at 0
    brackets = Brackets(np.array([0, 1]), np.array([0.0, 0.0]), np.array([upper, 1.0]),
                        np.array([True, True]))
    edges = np.array([26.577, 0.0])
    refined = bisect_flag(lambda row, x: x > edges[row], brackets, xtol=1e-12, rtol=1e-10)
    middle = 0.5 * (refined.lower + refined.upper)
    assert abs(middle[0] - 26.577) <= 0.5e-10 * 26.577
    assert refined.upper[0] - refined.lower[0] <= 1e-10 * refined.lower[0]
    assert 0.0 < middle[1] <= 1e-12
