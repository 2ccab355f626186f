"""The batched edge refinement holds every edge to its tolerance on hard cases.

Synthetic indicators stand in for ``edge_indicator`` (positive stable, negative
unstable); the probe counts rounds, so the tests also hold the method to few
sequential rounds.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from stabmap.models.beam_thrust.edges import locate_intervals
from stabmap.models.beam_thrust.pulsating_options import PulsatingOptions
from stabmap.models.beam_thrust.refinement import EdgeRefiner


def _refine(function, lower, upper, xtol, rising=None):  # noqa: ANN001, ANN202
    """Run an EdgeRefiner alone on ``function(x)``; (edges, rounds, points)."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    rows = np.arange(lower.size)
    f_lo, f_hi = function(rows, lower), function(rows, upper)
    if rising is None:
        rising = f_hi < 0.0
    refiner = EdgeRefiner(xtol)
    refiner.add(rows, lower, upper, f_lo, f_hi, rising)
    rounds = points = 0
    while True:
        row, x = refiner.request()
        if x.size == 0:
            break
        rounds += 1
        points += x.size
        value = function(row, x)
        refiner.receive((value < 0.0, value, value))
    return refiner.results(), rounds, points


@pytest.mark.parametrize("xtol", [1e-8, 1e-11])
def test_smooth_edges_to_tolerance_in_few_rounds(xtol: float) -> None:
    # curved indicators, roots anywhere in a grid step of 0.035
    roots = np.linspace(0.1, 6.9, 200) + 0.0123
    curvature = np.linspace(-20.0, 20.0, 200)

    def function(row: np.ndarray, x: np.ndarray) -> np.ndarray:
        u = x - roots[row]
        return -(u + curvature[row] * u * u) * (1.0 + 0.3 * np.sin(40.0 * x))

    lower = roots - 0.035 * np.linspace(0.05, 0.95, 200)
    edges, rounds, points = _refine(function, lower, lower + 0.035, xtol)
    assert np.all(np.abs(edges - roots) <= xtol)
    # superlinear from the grid bracket: no bisection phase
    assert rounds <= 8
    assert points <= 6 * roots.size


def test_edge_at_a_grid_node_and_descending_values() -> None:
    # zero exactly at an end of the bracket, and falling edges (positive above)
    roots = np.array([1.0, 2.0, 3.0])

    def function(row: np.ndarray, x: np.ndarray) -> np.ndarray:
        return np.where(row == 2, 1.0, -1.0) * (x - roots[row])

    edges, _, _ = _refine(function, np.array([1.0, 1.99, 2.99]), np.array([1.02, 2.0, 3.01]),
                          1e-8)
    assert np.all(np.abs(edges - roots) <= 1e-8)


def test_jump_and_double_root_are_located() -> None:
    # a jump of the indicator (a branch switch) and a tangency (double root)
    jump, double = 1.2761934, 0.9276572

    def function(row: np.ndarray, x: np.ndarray) -> np.ndarray:
        return np.where(row == 0, np.where(x < jump, -1e-7, 1.2e-4),
                        np.where(x < double, (x - double) ** 2, -(x - double) ** 2))

    edges, rounds, _ = _refine(function, np.array([1.2724, 0.9231]), np.array([1.3073, 0.9580]),
                               1e-8)
    assert abs(edges[0] - jump) <= 1e-8
    assert abs(edges[1] - double) <= 1e-8
    assert rounds <= 16


def test_undefined_points_count_as_unstable() -> None:
    # NaN (resonance, failed point) inside the unstable side
    def function(row: np.ndarray, x: np.ndarray) -> np.ndarray:
        value = 0.5 - x
        return np.where(np.abs(x - 0.7) < 0.05, np.nan, value)

    edges, _, _ = _refine(function, np.array([0.0]), np.array([1.0]), 1e-9,
                          rising=np.array([True]))
    assert abs(edges[0] - 0.5) <= 1e-9


def _chart(function, x):  # noqa: ANN001, ANN202
    rows = np.arange(function.rows)
    values = function(np.repeat(rows, x.size), np.tile(x, rows.size)).reshape(rows.size, x.size)
    return values < 0.0, values


class _Regions:
    """A synthetic chart: unstable regions [a, b] per row as a smooth indicator."""

    def __init__(self, regions: list[list[tuple[float, float]]]) -> None:
        self.regions = regions
        self.rows = len(regions)

    def __call__(self, row: np.ndarray, x: np.ndarray) -> np.ndarray:
        value = np.ones(x.shape)
        for r, intervals in enumerate(self.regions):
            mine = row == r
            for a, b in intervals:
                # negative inside (a, b), quadratic, positive outside
                value[mine] = np.minimum(value[mine], (x[mine] - a) * (x[mine] - b))
        return value

    def probe(self, row: np.ndarray, x: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        value = self(row, x)
        return value < 0.0, value, value


@pytest.mark.parametrize("log_axis", [False, True])
def test_close_edges_and_narrow_regions_are_located(log_axis: bool) -> None:
    # two regions a grid step apart, a region between two grid samples found from
    # its locus, and (log axis) unequal grid steps
    x = np.geomspace(0.5, 5.0, 60) if log_axis else np.linspace(0.5, 5.0, 60)
    narrow = (2.30001, 2.30004)
    chart = _Regions([[(1.0, 1.2), (1.3, 1.6)], [narrow], [(4.0, 5.5)]])
    unstable, values = _chart(chart, x)
    assert not unstable[1].any()  # the grid misses the narrow region
    loci = np.array([[np.nan], [2.3000], [np.nan]])
    options = PulsatingOptions(edge_tolerance=1e-10)
    lower, upper = locate_intervals(x, unstable, values, chart.probe, loci, options)
    for r, intervals in enumerate(chart.regions):
        expected_lo = np.array([a for a, _ in intervals])
        expected_hi = np.array([min(b, x[-1]) for _, b in intervals])
        assert lower[r].size == expected_lo.size
        assert np.all(np.abs(lower[r] - expected_lo) <= 1e-10)
        assert np.all(np.abs(upper[r] - expected_hi) <= 1e-10)


@pytest.mark.parametrize("spacing", ["descending", "log"])
def test_chart_edges_are_sign_changes_on_any_axis_order(tmp_path, spacing: str) -> None:
    """End to end on a small Beal chart: every located edge is a change of the
    indicator's sign within the tolerance, whatever the axis order or spacing,
    and a descending axis gives the ascending run's edges."""
    import yaml

    from stabmap.case import load_case
    from stabmap.models.beam_thrust.point_stability import evaluate_points
    from stabmap.sweep.engine import Engine

    tolerance = 1e-9
    base = {"name": "edges", "model": "beam-thrust", "analysis": "pulsating",
            "parameters": {"modes": 2, "control_gain": 1.0, "sensor_station": 0.5,
                           "thrust_ratio": 0.1, "longitudinal_frequency": 4.0},
            "sweep": {"thrust": {"start": 6.0, "stop": 18.0, "num": 2},
                      "forcing_frequency": {"start": 1.0, "stop": 6.0, "num": 25}},
            "solver": {"method": "floquet", "edge_tolerance": tolerance,
                       "search_iterations": 15}}
    variant = yaml.safe_load(yaml.safe_dump(base))
    frequency = variant["sweep"]["forcing_frequency"]
    if spacing == "descending":
        frequency["start"], frequency["stop"] = 6.0, 1.0
    else:
        frequency["spacing"] = "log"

    def run(case: dict, name: str) -> tuple[np.ndarray, np.ndarray]:
        path = tmp_path / f"{name}.yaml"
        path.write_text(yaml.safe_dump(case))
        result = Engine(load_case(path), jobs=1).run(tmp_path / f"{name}.h5")
        return result.variables["unstable_lo"], result.variables["unstable_hi"]

    lower, upper = run(variant, spacing)
    fixed = base["parameters"]
    for row, thrust in enumerate((6.0, 18.0)):
        edges = np.concatenate([lower[row], upper[row]])
        edges = edges[np.isfinite(edges) & (edges > 1.0) & (edges < 6.0)]
        assert edges.size
        x = np.concatenate([edges - tolerance, edges + tolerance])
        points = {name: np.full(x.size, value) for name, value in fixed.items()}
        points.update(thrust=np.full(x.size, thrust), forcing_frequency=x)
        solver = load_case(tmp_path / f"{spacing}.yaml").solver
        value = evaluate_points(points, solver)["edge_indicator"]
        value = np.where(np.isfinite(value), value, -1.0)
        below, above = np.split(value < 0.0, 2)
        assert np.all(below != above)
    if spacing == "descending":
        ascending_lower, ascending_upper = run(base, "ascending")
        np.testing.assert_allclose(lower, ascending_lower, rtol=0, atol=tolerance)
        np.testing.assert_allclose(upper, ascending_upper, rtol=0, atol=tolerance)


def _beal_probe(thrust: float, tolerance: float):  # noqa: ANN202
    """``probe(row, x)`` of one row of the 12,000-point chart of bench_floquet."""
    from stabmap.models.beam_thrust.point_stability import evaluate_points
    from stabmap.models.beam_thrust.pulsating_options import PulsatingOptions as Options

    solver = Options(method="floquet", edge_tolerance=tolerance)
    fixed = {"modes": 2, "control_gain": 1.0, "sensor_station": 0.5, "thrust_ratio": 0.1,
             "longitudinal_frequency": 100.0, "thrust": thrust}

    def probe(row: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        points = {name: np.full(x.size, value) for name, value in fixed.items()}
        out = evaluate_points(dict(points, forcing_frequency=x), solver)
        ok = out["status"] == 0
        return ((out["stable"] == 0) | ~ok, np.where(ok, out["stability_margin"], np.nan),
                np.where(ok, out["edge_indicator"], np.nan))

    return probe


def test_crowded_grid_bracket_keeps_the_zero_nearest_the_unstable_end() -> None:
    """Row 54 of the 12,000-point chart (T0 = 0.5 + 54 * 26/59): the grid bracket
    [0.05, 0.0849] holds three unstable stretches; the edge must be the first zero
    above the unstable end 0.05 (0.0529), or the interval claims stable points
    unstable (the batched rounds returned 0.0706: a stall sectioned from stale ends)."""
    probe = _beal_probe(0.5 + 54 * 26.0 / 59.0, 1e-8)
    lower, upper = 0.05, 0.05 + 6.95 / 199.0
    # the grid neighbour above is the free third point, as in locate_intervals
    third = lower + 2 * 6.95 / 199.0
    _, _, edge = probe(np.zeros(3, int), np.array([lower, upper, third]))
    refiner = EdgeRefiner(1e-8)
    refiner.add(np.zeros(1, int), np.array([lower]), np.array([upper]), edge[:1], edge[1:2],
                np.array([False]), np.array([third]), edge[2:])
    while True:
        row, x = refiner.request()
        if x.size == 0:
            break
        refiner.receive(probe(row, x))
    located = refiner.results()[0]
    samples = np.linspace(lower, located - 1e-8, 400)
    unstable, _, _ = probe(np.zeros(samples.size, int), samples)
    assert unstable.all(), f"edge {located}: stable at {samples[~unstable][:3]}"


def test_fig7_row_117_window_with_a_touching_dip_finds_the_region_beside_it(tmp_path) -> None:
    """Fig. 7 (configs/beal_fig7.yaml), row 117 (T0 = 0.5 + 117 * 26/119): the window
    around the locus 0.66212 holds no unstable grid sample, a zero-width touch of
    the margin at 0.65785 and an unstable region [0.654099, 0.654952] (8.5e-4 wide)
    that the golden-section search of 0ad4d61 found."""
    import yaml

    from stabmap.case import load_case
    from stabmap.sweep.engine import Engine

    case = yaml.safe_load((Path(__file__).parents[2] / "configs" / "beal_fig7.yaml").read_text())
    case.pop("output")
    case["sweep"]["thrust"] = {"values": [0.5 + 117 * 26.0 / 119.0]}
    path = tmp_path / "row117.yaml"
    path.write_text(yaml.safe_dump(case))
    result = Engine(load_case(path), jobs=1).run(tmp_path / "row117.h5")
    lower, upper = result.variables["unstable_lo"][0], result.variables["unstable_hi"][0]
    found = (np.abs(lower - 0.654099) < 1e-5) & (np.abs(upper - 0.654952) < 1e-5)
    assert found.any(), list(zip(lower, upper, strict=True))


def test_no_point_is_probed_twice() -> None:
    """The narrow-region search reuses its known points instead of probing them
    again (the vertex - d of a vertex that moved by d is the last vertex); the
    windows with a dip that stays positive run their whole search."""
    x = np.linspace(0.5, 5.0, 60)
    dips = [1.23, 2.71, 3.9]  # loci with no region: the search runs to its resolution
    narrow = (2.30001, 2.30004)
    chart = _Regions([[], [narrow], []])
    probed: list[tuple[int, float]] = []

    def probe(row: np.ndarray, at: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        probed.extend(zip(row.tolist(), at.tolist(), strict=True))
        value = chart(row, at)
        for centre in dips:
            value = np.minimum(value, 1e-4 + (at - centre) ** 2 * (1.0 + row))
        return value < 0.0, value, value

    unstable, values = _chart(chart, x)
    loci = np.array([dips + [np.nan], dips + [2.3000], dips + [np.nan]])
    lower, upper = locate_intervals(x, unstable, values, probe, loci,
                                    PulsatingOptions(edge_tolerance=1e-10))
    assert len(probed) == len(set(probed))
    assert [r.size for r in lower] == [0, 1, 0]
    assert abs(lower[1][0] - narrow[0]) <= 1e-10 and abs(upper[1][0] - narrow[1]) <= 1e-10


def _row_by_row_merge(rows, row_parts, lo_parts, hi_parts, gap):  # noqa: ANN001, ANN202
    """The merge one row at a time (the definition _merge_rows reproduces)."""
    from stabmap.models.beam_thrust.edges import _merge_intervals

    all_rows, all_lo, all_hi = (np.concatenate(p) for p in (row_parts, lo_parts, hi_parts))
    merged = [_merge_intervals(all_lo[all_rows == r], all_hi[all_rows == r], gap)
              for r in range(rows)]
    return [m[0] for m in merged], [m[1] for m in merged]


@pytest.mark.parametrize("seed", range(6))
def test_merged_rows_are_bitwise_the_row_by_row_union(seed: int) -> None:
    """All rows at once give the row-by-row union bit for bit: overlapping, touching
    within the gap, equal lower edges, nested intervals, and rows with NaN,
    reversed or zero edges (those go row by row)."""
    from stabmap.models.beam_thrust.edges import _merge_rows

    generator = np.random.default_rng(seed)
    rows, gap = 7, 4e-8
    parts = []
    for _ in range(3):
        count = int(generator.integers(0, 25))
        row = generator.integers(0, rows, count)
        lo = np.round(generator.uniform(0.1, 3.0, count), 2)  # ties
        hi = lo + generator.choice([0.0, gap / 2, 0.01, 0.3], count)
        parts.append((row, lo, hi))
    if seed % 2:
        row, lo, hi = parts[0]
        if row.size:
            lo[0], hi[-1] = np.nan, lo[-1] - 0.5  # NaN, reversed
            hi[len(hi) // 2] = 0.0
    row_parts, lo_parts, hi_parts = ([p[k] for p in parts] for k in range(3))
    got = _merge_rows(rows, row_parts, lo_parts, hi_parts, gap)
    expected = _row_by_row_merge(rows, row_parts, lo_parts, hi_parts, gap)
    for side in range(2):
        for mine, theirs in zip(got[side], expected[side], strict=True):
            assert mine.dtype == theirs.dtype and mine.shape == theirs.shape
            assert mine.tobytes() == theirs.tobytes()
    empty = _merge_rows(3, [np.zeros(0, int)], [np.zeros(0)], [np.zeros(0)], gap)
    assert [a.size for a in empty[0] + empty[1]] == [0] * 6


@pytest.mark.parametrize("seed", range(4))
def test_grid_intervals_are_row_intervals_flattened(seed: int) -> None:
    """The grid's intervals as flat arrays: row_intervals' starts and ends, row by
    row in its order (intervals open at either end of the axis included)."""
    from stabmap.models.beam_thrust.edges import _grid_intervals
    from stabmap.numerics.brackets import find_brackets, row_intervals

    generator = np.random.default_rng(seed)
    x = np.sort(generator.uniform(0.0, 7.0, 40))
    flags = generator.uniform(size=(9, 40)) < 0.3
    flags[2], flags[4] = True, False
    brackets = find_brackets(x, flags)
    edge = 0.5 * (brackets.lower + brackets.upper)
    rows, starts, ends = _grid_intervals(x, flags, brackets, edge)
    expected_starts, expected_ends = row_intervals(x, flags, brackets, edge)
    assert rows.tolist() == [r for r, row in enumerate(expected_starts) for _ in row]
    assert starts.tobytes() == np.concatenate(expected_starts).tobytes()
    assert ends.tobytes() == np.concatenate(expected_ends).tobytes()


class _Wavy(_Regions):
    """:class:`_Regions` times a positive wave: no parabola through three of its points
    is exact, so no probe lands on an edge exactly (as none does on a real chart)."""

    def __call__(self, row: np.ndarray, x: np.ndarray) -> np.ndarray:
        return super().__call__(row, x) * (1.0 + 0.3 * np.sin(40.0 * x))


# Regions inside one locus window (of +-1 grid step, 9 samples a quarter step apart),
# in grid steps from the locus c = x[k] + 0.3 step, so that no grid sample is unstable
# in the window: the one at the locus, a second one a stable window sample away, or one
# that crosses the window's end (reaching the next grid sample or not).
_WINDOW_CASES = {
    "two regions in the window": [(-0.05, 0.05), (0.4, 0.6)],
    "the window end unstable, the grid sample beyond stable": [(-0.05, 0.05), (0.8, 1.5)],
    "the window end unstable, the grid sample beyond unstable": [(-0.05, 0.05), (0.8, 2.5)],
    # Fig. 7 row 100 (T0 = 22.35): a narrow region at the window end, a stable gap, and
    # the grid's region: once joined over the gap, or cut at the window end
    "the window end in a region of its own, the grid sample beyond in another": [
        (-0.05, 0.05), (0.9, 1.1), (1.6, 2.5)],
    "the window start unstable": [(-1.6, -0.9), (-0.05, 0.05)],
    # the window's unstable samples are other regions' (at both ends): the narrow
    # region beside the locus, between two samples, is searched for all the same
    "the window seeded at its ends, a narrow region at the locus": [
        (-1.1, -0.9), (0.1, 0.1004), (0.9, 1.1)],
}


@pytest.mark.parametrize("regions", list(_WINDOW_CASES.values()), ids=list(_WINDOW_CASES))
def test_stable_window_samples_split_the_seeded_intervals(regions) -> None:  # noqa: ANN001
    # before: the seed ran to an unstable window end over the stable samples between
    # (and only the first unstable sample of a window seeded), so the two regions came
    # out as one interval, or the second one was cut at the window end
    x = np.linspace(0.5, 5.0, 60)
    step = x[1] - x[0]
    centre = x[30] + 0.3 * step
    expected = [(centre + a * step, centre + b * step) for a, b in regions]
    chart = _Wavy([expected])
    unstable, values = _chart(chart, x)
    window = (x >= centre - step) & (x <= centre + step)
    assert not unstable[0, window].any()  # the search runs in this window
    loci = np.array([[centre]])
    options = PulsatingOptions(edge_tolerance=1e-10)
    lower, upper = locate_intervals(x, unstable, values, chart.probe, loci, options)
    np.testing.assert_allclose(lower[0], [a for a, _ in expected], atol=1e-10)
    np.testing.assert_allclose(upper[0], [b for _, b in expected], atol=1e-10)
