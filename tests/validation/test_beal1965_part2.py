"""Beal (1965) Part II: stability under pulsating thrust (Figs. 7-9).

Every statement the paper makes about its charts is checked here on a few
thrust rows, with the same finalize path (grid brackets + Mettler-locus
seeded search + located edges) as the shipped cases, on a coarser grid.
The paper's values are qualitative (read off figures), so the tests check
the claims, not numbers; docs/validation.md (beam-thrust pulsating) lists
what we compute.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pytest

from stabmap.models.base import STATUS_OK
from stabmap.models.beam_thrust import loci as bt_loci
from stabmap.models.beam_thrust import point_stability, pulsating
from stabmap.models.beam_thrust.parameters import PARAMETERS
from stabmap.models.beam_thrust.pulsating_options import PulsatingOptions

FIXED = {parameter.name: parameter.default for parameter in PARAMETERS}
FIXED.update(modes=2, control_gain=1.0, sensor_station=0.5, thrust_ratio=0.1)


def _chart(thrust: np.ndarray, frequency: np.ndarray, solver=None, **fixed):
    """Grid + finalize for a small chart, as the engine would run it."""
    parameters = dict(FIXED, **fixed)
    solver = solver or PulsatingOptions()

    def evaluate(points: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        n = len(next(iter(points.values())))
        full = {name: np.asarray(points[name]) if name in points else np.full(n, value)
                for name, value in parameters.items()}
        return point_stability.evaluate_points(full, solver)

    rows, columns = np.meshgrid(thrust, frequency, indexing="ij")
    out = evaluate({"thrust": rows.ravel(), "forcing_frequency": columns.ravel()})
    grid = {name: value.reshape(rows.shape) for name, value in out.items()}
    final = pulsating._finalize({"thrust": thrust, "forcing_frequency": frequency}, parameters,
                         solver, grid, evaluate)
    labels = [str(label) for label in next(
        c.values for c in final.coordinates if c.name == "locus")]
    return grid, final, labels


def _width(final, labels, row: int, label: str) -> float:
    return float(final.variables["locus_width"][row, labels.index(label)])


@pytest.fixture(scope="module")
def fig7():
    thrust = np.array([1.0, 8.0, 20.0])
    return _chart(thrust, np.linspace(0.05, 7.0, 140), longitudinal_frequency=100.0)


def test_beal1965_fig7_twice_bending_frequencies_unstable(fig7):
    """'instabilities ... in the vicinity of twice any of the bending frequencies'."""
    _, final, labels = fig7
    for row in range(3):
        for label in ("2*omega(1)", "2*omega(2)"):
            assert _width(final, labels, row, label) > 0.0


def test_beal1965_fig7_two_omega_1_is_narrow(fig7):
    """2ω(1): regions 'so narrow that they only appear as solid curves'.

    Narrower than the chart's grid step (6.95/399 = 0.017) at low thrust, yet
    located by the seeded search; the paper's figure shows a line.
    """
    _, final, labels = fig7
    width = _width(final, labels, 0, "2*omega(1)")
    assert 0.0 < width < 0.017


def test_beal1965_fig7_sum_region_vanishes_beyond_intermediate_thrust(fig7):
    """ω(2)+ω(1): 'a narrow unstable region disappears completely beyond an
    intermediate value of T0'."""
    _, final, labels = fig7
    widths = [_width(final, labels, row, "omega(2)+omega(1)") for row in range(3)]
    assert widths[0] > 0.0 and widths[1] > 0.0 and widths[2] == 0.0
    # narrow: well below the distance between loci
    assert max(widths) < 0.02


def test_beal1965_fig7_difference_region_appears_beyond_intermediate_thrust(fig7):
    """ω(2)−ω(1): 'no instabilities ... for the smaller values of T0, a narrow
    region developed beyond an intermediate value of T0'."""
    _, final, labels = fig7
    widths = [_width(final, labels, row, "omega(2)-omega(1)") for row in range(3)]
    assert widths[0] == 0.0 and widths[1] == 0.0 and 0.0 < widths[2] < 0.05


def test_beal1965_fig7_some_loci_carry_no_instability(fig7):
    """'In some cases no instabilities were discovered ... (dashed lines)'."""
    _, final, labels = fig7
    assert np.all(final.variables["locus_width"][:, labels.index("omega(2)-omega(B)")] == 0.0)


def test_beal1965_fig8_new_region_near_four(fig7):
    """ω̄L = 4: 'a new region of instability in the vicinity of Ω = 4.0'."""
    thrust = np.array([8.0])
    frequency = np.linspace(3.0, 5.0, 60)
    _, final, labels = _chart(thrust, frequency, longitudinal_frequency=4.0)
    lower, upper = final.variables["unstable_lo"][0], final.variables["unstable_hi"][0]
    near_four = np.isfinite(lower) & (upper > 3.7) & (lower < 4.3)
    assert near_four.any()
    # ... and new: at omega_L = 100 the same stretch is stable except the
    # narrow omega(2)+omega(1) / omega(2)+omega(B) tongues away from 4
    _, rigid, _ = _chart(thrust, frequency, longitudinal_frequency=100.0)
    lower, upper = rigid.variables["unstable_lo"][0], rigid.variables["unstable_hi"][0]
    assert not (np.isfinite(lower) & (upper > 3.9) & (lower < 4.1)).any()


def test_beal1965_fig9_broad_region_near_two_merges_with_two_omega_1():
    """ω̄L = 2: the region near Ω = 2 'appears to merge with the region
    expected in the vicinity of 2ω(1). A relatively broad region results'."""
    thrust = np.array([8.0])
    frequency = np.linspace(1.5, 2.5, 60)
    _, final, labels = _chart(thrust, frequency, longitudinal_frequency=2.0)
    locus = final.variables["locus_frequency"][0, labels.index("2*omega(1)")]
    lower, upper = final.variables["unstable_lo"][0], final.variables["unstable_hi"][0]
    spans = np.isfinite(lower) & (lower <= locus) & (upper >= 2.0)
    assert spans.any()  # one interval covers both 2 omega(1) and Omega = 2
    broad = (upper - lower)[spans].max()
    _, rigid, rigid_labels = _chart(thrust, frequency, longitudinal_frequency=100.0)
    assert broad > 3 * _width(rigid, rigid_labels, 0, "2*omega(1)")


@pytest.mark.parametrize("centre", [4.0, 6.0])
def test_beal1965_fig9_regions_near_four_and_six(centre):
    """ω̄L = 2: 'an unstable region appears in the vicinity of Ω = 4.0, which
    is twice ω̄L ... unstable regions also appear to exist near 6.0'."""
    frequency = np.linspace(centre - 0.6, centre + 0.6, 50)
    _, final, _ = _chart(np.array([8.0]), frequency, longitudinal_frequency=2.0)
    lower, upper = final.variables["unstable_lo"][0], final.variables["unstable_hi"][0]
    assert (np.isfinite(lower) & (upper > centre - 0.3) & (lower < centre + 0.3)).any()


def test_beal1965_widths_roughly_linear_in_gamma():
    """'widths of the unstable regions were approximately linear with γ'."""
    frequency = np.linspace(1.7, 2.1, 12)
    widths = []
    for gamma in (0.01, 0.02, 0.04):
        _, final, labels = _chart(np.array([8.0]), frequency, longitudinal_frequency=100.0,
                                  thrust_ratio=gamma)
        widths.append(_width(final, labels, 0, "2*omega(1)"))
    ratios = np.asarray(widths[1:]) / np.asarray(widths[:-1])
    # first-order (k = 1) tongues open linearly in gamma; O(gamma^2)
    # corrections at gamma <= 0.04 stay below 10 %
    np.testing.assert_allclose(ratios, 2.0, rtol=0.1)


def test_beal1965_regions_emanate_from_mettler_loci():
    """As γ -> 0 the regions impinge on Ω = 2ω(i) and ω(i) + ω(j) (Mettler)."""
    frequency = np.linspace(0.05, 7.0, 60)
    # at gamma = 1e-3 the 2 omega(1) tongue is only 1e-9 deep in Z (|Z| - 1),
    # below the default Z tolerance (~3e-8): finer steps resolve it
    fine = PulsatingOptions(minimum_steps=64, steps_per_radian=4.0)
    _, final, labels = _chart(np.array([8.0]), frequency, solver=fine,
                              longitudinal_frequency=100.0, thrust_ratio=1e-3)
    loci = final.variables["locus_frequency"][0]
    lower, upper = final.variables["unstable_lo"][0], final.variables["unstable_hi"][0]
    for label in ("2*omega(1)", "2*omega(2)", "omega(1)+omega(B)"):
        centre = loci[labels.index(label)]
        inside = np.isfinite(lower) & (lower - 1e-6 <= centre) & (upper + 1e-6 >= centre)
        # the tongue contains its locus up to the O(gamma^2) = 1e-6 shift
        assert inside.any(), label


def test_beal1965_critical_thrust_attribute_n2():
    """The chart marks Part I's critical thrust: ω(B) -> 0 (paper 27.5 for N = 2).

    Our converged N = 2 Galerkin value is 26.577 (3.4 % below the paper's
    value read off Fig. 6; the Part I tests hold the same number).
    """
    value = bt_loci.critical_thrust(2, 1.0, 0.5)
    assert value == pytest.approx(26.577, abs=2e-3)
    frequencies = bt_loci.constant_thrust_frequencies(
        2, np.array([value - 1e-4]), np.ones(1), np.full(1, 0.5))
    assert frequencies[0, 0] < 0.05  # the q_B-dominated frequency goes to zero


def test_floquet_and_hill_agree_on_beal_chart():
    """Two independent routes on a grid of the Fig. 8 system (ω̄L = 4)."""
    thrust, frequency = np.meshgrid([2.0, 12.0, 22.0], np.linspace(1.0, 6.5, 16), indexing="ij")
    n = thrust.size
    points = {name: np.full(n, value) for name, value in FIXED.items()}
    points.update(thrust=thrust.ravel(), forcing_frequency=frequency.ravel(),
                  longitudinal_frequency=np.full(n, 4.0))
    by_floquet = point_stability.evaluate_points(points, PulsatingOptions())
    by_hill = point_stability.evaluate_points(points, PulsatingOptions(method="hill"))
    ok = (by_floquet["status"] == STATUS_OK) & (by_hill["status"] == STATUS_OK)
    assert ok.mean() > 0.9
    # away from edges (|margin| > 1e-6) the classifications agree exactly
    clear = ok & (np.abs(by_floquet["stability_margin"]) > 1e-6)
    np.testing.assert_array_equal(by_floquet["region_type"][clear],
                                  by_hill["region_type"][clear])
    # growth rates: both converged to ~1e-9 in Z; 1e-6 absolute is the sqrt
    # amplification of that error where a root sits next to Z = +-1
    np.testing.assert_allclose(by_floquet["growth_rate"][ok], by_hill["growth_rate"][ok],
                               atol=1e-6)


def test_solver_options_reject_unknown_method_and_keys():
    import pydantic

    with pytest.raises(pydantic.ValidationError) as error:
        PulsatingOptions(method="runge")
    assert "floquet" in str(error.value) and "hill" in str(error.value)
    with pytest.raises(pydantic.ValidationError):
        PulsatingOptions(stepz=3)


def test_longitudinal_resonance_is_singular_not_garbage():
    from stabmap.models.base import STATUS_SINGULAR

    n = 3
    points = {name: np.full(n, value) for name, value in FIXED.items()}
    points.update(thrust=np.full(n, 5.0), longitudinal_frequency=np.full(n, 2.0),
                  forcing_frequency=np.array([2.0, 4.0, 3.0]))
    out = point_stability.evaluate_points(points, PulsatingOptions())
    np.testing.assert_array_equal(out["status"], [STATUS_SINGULAR, STATUS_SINGULAR, STATUS_OK])
    assert np.isnan(out["growth_rate"][:2]).all() and np.isfinite(out["growth_rate"][2])


def test_point_results_do_not_depend_on_the_batch():
    """The engine chunks freely: a point's values must not depend on its batch
    (bitwise: fixed series length, per-point squaring and step counts)."""
    rng = np.random.default_rng(4)
    n = 1100  # above floquet._FUSE_BELOW, while the 5-point part is below it
    points = {name: np.full(n, value) for name, value in FIXED.items()}
    points.update(thrust=rng.uniform(0.5, 25, n), forcing_frequency=rng.uniform(0.05, 7, n),
                  longitudinal_frequency=np.full(n, 4.0))
    whole = point_stability.evaluate_points(points, PulsatingOptions())
    part = point_stability.evaluate_points({k: v[7:12] for k, v in points.items()},
                                           PulsatingOptions())
    for name in ("growth_rate", "stability_margin", "z_error"):
        np.testing.assert_array_equal(part[name], whole[name][7:12])


def test_stable_points_have_no_speckle():
    """Stable points are exactly neutral (every |rho| = 1 to round-off), and
    the verdicts do not change with a four times finer integration."""
    thrust, frequency = np.meshgrid(np.linspace(0.5, 26, 12), np.linspace(0.05, 7, 60),
                                    indexing="ij")
    n = thrust.size
    points = {name: np.full(n, value) for name, value in FIXED.items()}
    points.update(thrust=thrust.ravel(), forcing_frequency=frequency.ravel(),
                  longitudinal_frequency=np.full(n, 100.0))
    out = point_stability.evaluate_points(points, PulsatingOptions())
    stable = out["stable"] == 1
    assert stable.mean() > 0.8
    # log|rho| of a stable point is round-off (1e-12 allows for eig's eps*|M|)
    assert np.all(np.abs(np.log(out["max_multiplier"][stable])) < 1e-12)
    fine = point_stability.evaluate_points(points, PulsatingOptions(steps_per_radian=6.0,
                                                                          minimum_steps=64))
    # isolated flips would be speckle; only points within 1e-7 of an edge in
    # Z (a few 1e-8 in forcing frequency) may legitimately differ
    clear = np.abs(fine["stability_margin"]) > 1e-7
    np.testing.assert_array_equal(out["stable"][clear], fine["stable"][clear])


def test_pulsating_chart_end_to_end_and_plot(tmp_path, monkeypatch):
    """Engine -> HDF5 -> Result -> PNG on the small regression chart."""
    from pathlib import Path

    from stabmap.case import load_case
    from stabmap.models import get_analysis
    from stabmap.plots.beam_thrust_pulsating import locus_mathtext, plot_pulsating
    from stabmap.store import read_result, write_result
    from stabmap.sweep.engine import Engine

    assert get_analysis("beam-thrust", "pulsating") is pulsating.PULSATING
    case_file = (Path(__file__).parents[1] / "regression" / "cases"
                 / "beal_pulsating_small.yaml")
    monkeypatch.chdir(tmp_path)
    case = load_case(case_file)
    output = tmp_path / "small.h5"
    write_result(Engine(case, jobs=1).run(output), output)
    result = read_result(output)
    for name in ("growth_rate", "stable", "region_type", "status", "unstable_lo",
                 "unstable_hi", "interval_locus", "locus_frequency", "locus_width"):
        assert name in result
    assert result.dims["unstable_lo"] == ("thrust", "interval")
    assert result.dims["locus_width"] == ("thrust", "locus")
    assert np.isfinite(float(result.attrs["critical_thrust"]))
    lower, upper = result["unstable_lo"], result["unstable_hi"]
    finite = np.isfinite(lower)
    assert finite.any() and np.all(upper[finite] > lower[finite])
    figure = tmp_path / "chart.png"
    plot_pulsating(result, figure)
    assert figure.stat().st_size > 10_000
    assert locus_mathtext("omega(2)-omega(1)") == r"$\omega_{(2)}-\omega_{(1)}$"


def test_located_edges_are_exact_not_tolerance_shifted():
    """The 2ω(1) tongue at T0 = 1 is shallow (|Z| - 1 <= 4e-7): its flagged
    band is narrower than the true one by ~2e-5 on each side.  The located
    edges are the indicator's zeros, so a 4x finer integration (tolerance
    ~1e3 smaller) moves them by less than the edge tolerance."""
    frequency = np.linspace(1.9, 2.1, 12)
    edges = []
    for solver in (PulsatingOptions(),
                   PulsatingOptions(minimum_steps=32, steps_per_radian=6.0)):
        _, final, labels = _chart(np.array([1.0]), frequency, solver=solver,
                                  longitudinal_frequency=100.0)
        mine = final.variables["interval_locus"][0] == labels.index("2*omega(1)")
        edges.append(np.concatenate([final.variables["unstable_lo"][0][mine],
                                     final.variables["unstable_hi"][0][mine]]))
    assert edges[0].size == 2
    # 1e-8 edge tolerance plus the ~1e-9 Z error over a slope of ~1e-1
    np.testing.assert_allclose(edges[0], edges[1], atol=3e-8)


def test_located_edges_confirmed_by_hill(fig7):
    """Second route for the edges: Hill's method, evaluated 1e-6 either side
    of every edge located by the monodromy at T0 = 8, sees the change."""
    _, final, _ = fig7
    lower, upper = final.variables["unstable_lo"][1], final.variables["unstable_hi"][1]
    finite = np.isfinite(lower) & (lower > 0.5)  # Hill is slow below Omega = 0.5
    offsets = np.array([-1e-6, 1e-6])
    # stable, unstable across a lower edge; unstable, stable across an upper one
    frequency = np.concatenate([(lower[finite][:, None] + offsets).ravel(),
                                (upper[finite][:, None] + offsets).ravel()])
    n = frequency.size
    points = {name: np.full(n, value) for name, value in FIXED.items()}
    points.update(thrust=np.full(n, 8.0), forcing_frequency=frequency,
                  longitudinal_frequency=np.full(n, 100.0))
    by_hill = point_stability.evaluate_points(points, PulsatingOptions(method="hill"))
    assert np.all(by_hill["status"] == STATUS_OK)
    expected = np.concatenate([np.tile([1, 0], finite.sum()), np.tile([0, 1], finite.sum())])
    # 1e-6 from an edge the margin is >= ~1e-7 in Z for these tongues, far
    # above Hill's ~1e-13 error
    np.testing.assert_array_equal(by_hill["stable"], expected)


def _hill_at(thrust: float, frequency: np.ndarray) -> dict[str, np.ndarray]:
    """Hill's method (the second route) at the points of one thrust row."""
    n = frequency.size
    points = {name: np.full(n, value) for name, value in FIXED.items()}
    points.update(thrust=np.full(n, thrust), forcing_frequency=frequency,
                  longitudinal_frequency=np.full(n, 100.0))
    return point_stability.evaluate_points(points, PulsatingOptions(method="hill"))


def _covered(frequency: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Which frequencies lie strictly inside one of the intervals."""
    return ((frequency[:, None] > lower[None, :]) & (frequency[:, None] < upper[None, :])
            ).any(axis=1)


# The hostile tester's reproducers (Fig. 7 parameters, ω̄L = 100): coarse grids and
# loci_order > 1, where a locus window holds an unstable stretch, a stable one and
# an unstable window end; each with the stretch of Ω̄ where the defect showed.
_SPLIT_CASES = {
    # one interval [1.947, 2.415] across the stable grid point 2.0525 (margin +1.15e-4)
    "T26.5-60": (26.5, 60, 1, (1.90, 2.45)),
    # [2.262, 2.356]: across the stable stretch 2.305-2.339, and 2.356-2.454 missing
    "T26-50": (26.0, 50, 1, (2.20, 2.50)),
    # [0.950, 1.232] across the stable grid points 0.992 and 1.110 (margin 0.026)
    "T22.5-60-order4": (22.5, 60, 4, (0.93, 1.25)),
}


@pytest.mark.parametrize("case", list(_SPLIT_CASES), ids=list(_SPLIT_CASES))
def test_located_intervals_split_at_stable_points_hill_confirms(case):
    """Every stable sample of a locus window splits the interval there, and an unstable
    window end is followed to its edge: no stable grid point with a margin well above
    the Z error lies inside a located interval, and Hill's method on a grid 10x finer
    than the chart's over the stretch agrees with the intervals away from the edges."""
    thrust, samples, order, (start, stop) = _SPLIT_CASES[case]
    frequency = np.linspace(0.05, 7.0, samples)
    grid, final, _ = _chart(np.array([thrust]), frequency,
                            solver=PulsatingOptions(loci_order=order),
                            longitudinal_frequency=100.0)
    lower, upper = final.variables["unstable_lo"][0], final.variables["unstable_hi"][0]
    lower, upper = lower[np.isfinite(lower)], upper[np.isfinite(upper)]
    # a stable point inside a located interval has a negative indicator (the edges
    # are its zeros), so a margin of 1e-6 (5x the Z error bound) is a wrong interval
    clear = (grid["status"][0] == STATUS_OK) & (grid["stable"][0] == 1) & (
        grid["stability_margin"][0] > 1e-6)
    wrongly_inside = frequency[clear & _covered(frequency, lower, upper)]
    assert wrongly_inside.size == 0, f"stable grid points inside intervals: {wrongly_inside}"
    # the second route: Hill, away from the edges (|margin| > 1e-5 in Z)
    fine = np.linspace(start, stop, 31)
    hill = _hill_at(thrust, fine)
    assert np.all(hill["status"] == STATUS_OK)
    inside = _covered(fine, lower, upper)
    clearly_stable = (hill["stable"] == 1) & (hill["stability_margin"] > 1e-5)
    clearly_unstable = (hill["stable"] == 0) & (hill["stability_margin"] < -1e-5)
    assert not np.any(clearly_stable & inside), \
        f"Hill-stable inside an interval: {fine[clearly_stable & inside]}"
    assert not np.any(clearly_unstable & ~inside), \
        f"Hill-unstable outside the intervals: {fine[clearly_unstable & ~inside]}"


def test_locus_region_beside_other_regions_samples_is_found_hill_confirms():
    """A locus window whose samples are unstable only in other regions still searches
    between the stable samples around the locus (T̄0 = 22.5, loci_order 4: the window
    of (ω(2) - ω(B))/2 holds samples of the 2ω(1)/2 region and of the wide region
    above; it was seeded by them and never searched).  Hill's method on a scan of
    +-0.005 around the locus agrees with the located intervals away from the edges."""
    frequency = np.linspace(0.05, 7.0, 60)
    _, final, labels = _chart(np.array([22.5]), frequency,
                              solver=PulsatingOptions(loci_order=4),
                              longitudinal_frequency=100.0)
    locus = float(final.variables["locus_frequency"][0, labels.index("(omega(2)-omega(B))/2")])
    lower, upper = final.variables["unstable_lo"][0], final.variables["unstable_hi"][0]
    lower, upper = lower[np.isfinite(lower)], upper[np.isfinite(upper)]
    fine = np.linspace(locus - 0.005, locus + 0.005, 41)
    hill = _hill_at(22.5, fine)
    assert np.all(hill["status"] == STATUS_OK)
    inside = _covered(fine, lower, upper)
    clearly_stable = (hill["stable"] == 1) & (hill["stability_margin"] > 1e-5)
    clearly_unstable = (hill["stable"] == 0) & (hill["stability_margin"] < -1e-5)
    assert clearly_unstable.any()  # the scan meets the region
    assert not np.any(clearly_stable & inside), fine[clearly_stable & inside]
    assert not np.any(clearly_unstable & ~inside), fine[clearly_unstable & ~inside]
