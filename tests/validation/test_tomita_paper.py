"""Validation of the spinning-rocket model against Tomita (1964).

Every number the paper states about its Example 1 (Eq. 82 vehicle) and every
closed form it derives is checked here against the exact eigenvalues of
Eqs. (23) (two routes: state-matrix eigenvalues and the determinant-expanded
quartic).  Where they differ, the test holds our converged value and the
difference is documented in docs/validation.md (spinning-rocket).
"""

from __future__ import annotations

import numpy as np
import pytest

from stabmap.models.spinning_rocket import boundary, classification, equations, parameters
from stabmap.models.spinning_rocket import closed_forms as closed

EXAMPLE_1 = {p.name: p.default for p in parameters.PARAMETERS if p.name not in ("spin", "speed")}
SOLVER = parameters.BoundarySolver()


def _batch(points: dict) -> dict:
    return boundary.evaluate(points, SOLVER)


def _edges(params: dict, spin: np.ndarray, speed: np.ndarray) -> boundary.Finalized:
    grid_spin, grid_speed = np.meshgrid(spin, speed, indexing="ij")
    points = {k: np.full(grid_spin.size, v, dtype=float) for k, v in params.items()
              if k not in parameters.STRUCTURED_NAMES}
    points.update(stations=None, equations=params["equations"], spin=grid_spin.ravel(),
                  speed=grid_speed.ravel())
    result = _batch(points)
    grid = {k: v.reshape(grid_spin.shape) for k, v in result.items()}
    return boundary.finalize({"spin": spin, "speed": speed}, dict(params), SOLVER, grid, _batch)


def test_tomita1964_example1_sums_from_nose_and_tail() -> None:
    # Example 1: CL_N = 2, CL_T = 8, Cm_N = 0.9, Cm_T = -2.8 -> sum CL = 10, sum Cm = -1.9
    stations = [parameters.Station(name="nose", CL=2.0, Cm=0.9, mode=1.0, mode_slope=1.0),
                parameters.Station(name="tail", CL=8.0, Cm=-2.8, mode=1.0, mode_slope=1.0)]
    sums = parameters.station_sums(stations)
    assert sums["CL_sum"] == pytest.approx(10.0, abs=1e-12)  # exact sums of printed data
    assert sums["Cm_sum"] == pytest.approx(-1.9, abs=1e-12)


def test_tomita1964_eq82_sums_are_one_two_station_vehicle() -> None:
    # The nine printed sums over-determine a nose+tail vehicle: f, f' from two
    # sums each must reproduce the other three to the printed rounding.
    cl = np.array([2.0, 8.0])
    cm = np.array([0.9, -2.8])
    f = np.linalg.solve(np.array([cl, cm]), [EXAMPLE_1["CL_f_sum"], EXAMPLE_1["Cm_f_sum"]])
    fp = np.linalg.solve(np.array([cl, cm]), [EXAMPLE_1["CL_fp_sum"], EXAMPLE_1["Cm_fp_sum"]])
    stations = [parameters.Station(CL=c, Cm=m, mode=a, mode_slope=b)
                for c, m, a, b in zip(cl, cm, f, fp, strict=True)]
    sums = parameters.station_sums(stations)
    # printed to 3 significant figures: half a unit of the last printed digit
    assert sums["CL_f2_sum"] == pytest.approx(5.76, abs=0.005)
    assert sums["CL_ffp_sum"] == pytest.approx(-19.4, abs=0.05)
    # 0.9*0.45 + 2.8*0.35 = 1.385, printed (rounded half up) as 1.39
    assert sums["Cm_d_sum"] == pytest.approx(1.39, abs=0.0051)


def test_tomita1964_divergence_speed_eq29_printed_sums() -> None:
    # Paper: 2.83 from Eq. (29); Eq. (29) with the printed sums gives 2.8416.
    # 0.5 %: the paper's own arithmetic/rounding (3 figures, sums rounded).
    assert closed.divergence_speed_eq29(EXAMPLE_1) == pytest.approx(2.83, rel=5e-3)


def test_tomita1964_divergence_speed_exact_two_routes() -> None:
    # exact root of A0 (hand cofactor expansion) vs bisected eigenvalue boundary
    exact = closed.divergence_speed_exact(EXAMPLE_1)
    final = _edges(EXAMPLE_1, np.array([0.0]), np.linspace(0.0, 4.0, 41))
    located = final.variables["unstable_lo"][0, 0]
    # bisection to 1e-8 in speed; the A0 root is exact
    assert located == pytest.approx(exact, abs=2e-8)
    # both stay within 1 % of the paper's 2.83 (paper rounding + O(mu) terms)
    assert exact == pytest.approx(2.83, rel=1e-2)


def test_tomita1964_eq29_is_the_leading_order_in_mu() -> None:
    # Eq. (29) drops O(mu) relative terms of A0: the gap must halve with mu
    gaps = []
    for mu in (1e-3, 5e-4):
        params = dict(EXAMPLE_1, mu=mu)
        exact = closed.divergence_speed_exact(params)
        eq29 = closed.divergence_speed_eq29(params)
        gaps.append(exact * np.sqrt(mu) - eq29 * np.sqrt(mu))
    # linear in mu to within the O(mu^2) remainder (mu*|sums| ~ 0.04)
    assert gaps[0] / gaps[1] == pytest.approx(2.0, rel=0.05)


def test_tomita1964_eq27_a0_sign_misprint() -> None:
    # term by term against Eq. (27) as printed (T-time coefficients, linear in w)
    exact = boundary._p0_quartic_of_w(EXAMPLE_1)
    printed_1 = closed.printed_quartic_p0(EXAMPLE_1, 1.0)
    printed_2 = closed.printed_quartic_p0(EXAMPLE_1, 2.0)
    printed_slope = (printed_2 - printed_1) / (0.25 - 1.0)
    printed_intercept = printed_1 - printed_slope
    mu = EXAMPLE_1["mu"]
    # the determinant route and the hand cofactor expansion of A0 agree exactly
    slope, intercept = closed.constant_coefficient_p0(EXAMPLE_1)
    assert exact[0, 1] == pytest.approx(slope, rel=1e-12)
    assert exact[0, 0] == pytest.approx(intercept, rel=1e-12)
    # A0 slope: printed -mu E; exact adds mu(Cm - CL Cmd/Cm) = 5.4e-3 relative
    assert exact[0, 1] == pytest.approx(printed_slope[0], rel=1e-2)
    # A0 intercept: printed mu^2 {CLf Cmfp/k^2 - Q E} has the wrong sign; exact
    # is its negative up to the O(mu^3) terms (mu * |sums| ~ 5e-2 relative)
    assert exact[0, 0] == pytest.approx(-printed_intercept[0], rel=5e-2)
    assert np.sign(exact[0, 0]) == -np.sign(printed_intercept[0])
    # A1, A2, A3 as printed are right to O(mu^2) (A3 exactly)
    assert exact[3, 0] == pytest.approx(printed_intercept[3], rel=1e-14)
    assert exact[2, 0] == pytest.approx(printed_intercept[2], abs=5 * mu**2 * 100)
    assert exact[1, 0] == pytest.approx(printed_intercept[1], rel=5e-2)
    assert exact[1, 1] == pytest.approx(printed_slope[1], rel=5e-3)


def test_tomita1964_no_flutter_at_any_speed_example1() -> None:
    # Paper: F3 = -31, F3 - 4 F4 = -46,590 < 0, hence no flutter at any speed.
    # We get F1 = +89.2, F1^2 - 4F2 = -4.87e4 (documented); same conclusion:
    exact = boundary._p0_quartic_of_w(EXAMPLE_1)
    F1, F2 = closed.flutter_coefficients_eq30(exact, EXAMPLE_1["mu"])
    assert F1**2 - 4 * F2 < 0
    assert np.isnan(closed.flutter_speeds_eq32(F1, F2, EXAMPLE_1["mu"])[0])
    # second route: the oscillatory roots stay stable up to 30x the divergence speed
    speed = np.linspace(0.01, 90.0, 4000)
    roots = equations.eigenvalues(EXAMPLE_1, np.zeros(speed.size), speed)
    oscillatory = np.abs(roots.imag) > 1e-6
    assert (roots.real[oscillatory] < 0).all()


def test_tomita1964_whirl_at_spin_omega_b_low_speed() -> None:
    # Eq. (47): P_cr = omega_B as U -> 0.  The map's critical spin at a small
    # speed must approach 1 (the bending root j(1 - p) crosses zero at p = 1).
    spin = np.linspace(0.8, 1.3, 26)
    speed = np.array([0.0, 1e-3, 2e-3])
    final = _edges(EXAMPLE_1, spin, speed)
    critical = final.variables["critical_spin"]
    assert np.isnan(critical[0])  # U = 0 is neutral: no instability
    # O(speed) shift of the whirl edge (+ bisection 1e-8)
    assert critical[1] == pytest.approx(1.0, abs=5e-3)
    assert critical[2] == pytest.approx(1.0, abs=1e-2)


def test_tomita1964_eq54_whirl_for_decoupled_bending() -> None:
    # Eq. (53) is the bending factor of Eq. (50): exact when the bending
    # couples to no rigid motion (sum CL f = sum Cm f = sum CL f' = sum Cm f' = 0).
    params = dict(EXAMPLE_1, CL_f_sum=0.0, Cm_f_sum=0.0, CL_fp_sum=0.0, Cm_fp_sum=0.0)
    spin = np.array([1.05, 1.1])
    final = _edges(params, spin, np.linspace(0.0, 5.0, 51))
    upper = final.variables["unstable_hi"][:, 0]
    expected = np.sqrt((spin**2 - 1.0) / (-params["mu"] * params["CL_ffp_sum"]))
    np.testing.assert_allclose(closed.whirl_spin_eq54(params, upper), spin, atol=1e-7)
    # bisection to 1e-8 plus the stability tolerance 1e-12 over the slope of
    # the growth rate (~3e-4 per unit speed here)
    np.testing.assert_allclose(upper, expected, atol=2e-8)


def test_tomita1964_eq54_against_coupled_example1() -> None:
    # With Example 1's couplings the whirl region is much narrower than Eq. (54):
    # the O(mu^2) rigid-body coupling damps the slow forward whirl (documented).
    final = _edges(EXAMPLE_1, np.array([1.05]), np.linspace(0.0, 4.0, 41))
    upper = final.variables["unstable_hi"][0, 0]
    eq54 = np.sqrt((1.05**2 - 1.0) / (-EXAMPLE_1["mu"] * EXAMPLE_1["CL_ffp_sum"]))
    assert 0.5 < upper < 0.8 < eq54  # exact 0.652 vs Eq. (54) 2.30


def test_tomita1964_eq49_coefficients() -> None:
    # term by term against Eq. (49) with i0 = k_f = 0 (which Eq. 49 neglects)
    params = dict(EXAMPLE_1, magnus_moment=0.03)
    mu = params["mu"]
    for spin, speed in ((0.3, 1.0), (0.1, 2.0)):
        damping, stiffness = equations.equation_matrices(params, np.array([spin]),
                                                         np.array([speed]))
        tau = equations.characteristic_coefficients(damping, stiffness)[0]
        exact = tau / speed ** (4 - np.arange(5))  # T-time coefficients
        printed = closed.printed_quartic_eq49(params, spin, speed)
        # A3 = mu(...) + 4 j P_bar: exact
        assert exact[3] == pytest.approx(printed[3], abs=1e-14)
        # Im A2 and A1: right to O(mu^2) (|mu^2 products| < 1e-3)
        assert exact[2].imag == pytest.approx(printed[2].imag, abs=1e-5)
        assert exact[1] == pytest.approx(printed[1], abs=1e-3)
        # Re A2: printed + mu(Q + E) must be - mu(Q + E)
        shift = 2 * mu * (params["CL_ffp_sum"] + params["Cm_sum"] / params["gyration_sq"])
        # (the rest is O(mu^2 |sums|^2) < 1e-3, e.g. mu^2 CL Cmd/k^2 = 1.4e-4)
        assert exact[2].real == pytest.approx(printed[2].real - shift, abs=1e-3)
        # A0 lacks the mu^2 sum CLf sum Cm_fp / k^2 coupling (the divergence term)
        missing = -mu**2 * params["CL_f_sum"] * params["Cm_fp_sum"] / params["gyration_sq"]
        assert exact[0].real == pytest.approx(printed[0].real + missing, abs=2e-4)


def test_tomita1964_rigid_flutter_eq40() -> None:
    # omega_B = inf limit: no bending coupling (f = f' = 0), Magnus moment on
    rigid = dict(EXAMPLE_1, CL_f_sum=0.0, CL_fp_sum=0.0, CL_ffp_sum=0.0, CL_f2_sum=0.0,
                 Cm_f_sum=0.0, Cm_fp_sum=0.0, magnus_moment=0.05, inertia_ratio=0.01)
    spin = 0.3
    final = _edges(rigid, np.array([spin]), np.linspace(0.0, 0.5, 51))
    located = final.variables["unstable_hi"][0, 0] / spin
    corrected = closed.rigid_flutter_ratio_eq40(rigid, corrected=True)
    printed = closed.rigid_flutter_ratio_eq40(rigid)
    # the re-derived criterion drops O(mu sigma) = 2.4 % relative terms
    assert located == pytest.approx(corrected, rel=2.5e-2)
    # the printed Eq. (40) lacks a factor sigma: sqrt(sigma) = 4.9 too high
    sigma = rigid["CL_sum"] + rigid["Cm_d_sum"] / rigid["gyration_sq"]
    assert printed / corrected == pytest.approx(np.sqrt(sigma), rel=1e-12)
    # Eq. (42) and Eq. (52) are the same i0 -> 0 limit
    assert closed.rigid_flutter_ratio_eq42(rigid) == pytest.approx(
        closed.low_speed_ratio_eq52(rigid), rel=1e-12)
    # unstable from U = 0 up (Eq. 41), to the bisection tolerance
    assert final.variables["unstable_lo"][0, 0] < 1e-7


def test_tomita1964_critical_spin_and_speed_curves_meet() -> None:
    # Two routes to the whirl boundary of Example 1: an edge bisected along
    # speed at fixed spin, and the critical spin bisected along spin at that
    # speed, must be the same point of the P-U plane.
    spin = np.linspace(1.0, 1.5, 51)
    final = _edges(EXAMPLE_1, np.array([1.2]), np.linspace(0.0, 4.0, 41))
    edge_speed = final.variables["unstable_hi"][0, 0]  # whirl region's upper edge
    across = _edges(EXAMPLE_1, spin, np.array([edge_speed + 1e-6]))
    # the boundary's slope dP/dU ~ 0.4 maps the 1e-6 speed offset to ~4e-7 in
    # spin; both bisections are to 1e-8
    assert across.variables["critical_spin"][0] == pytest.approx(1.2, abs=2e-6)


def test_tomita1964_flutter_speed_eq32_where_eq31_admits() -> None:
    # Example 1 has no flutter; a variant with little bending aerodynamic
    # damping (sum CL f^2 = 0.5) and other mode sums does satisfy Eq. (31).
    # Eq. (32) with F1, F2 of the exact quartic is the exact Hurwitz root, so
    # it must coincide with the eigenvalue edge (bisection 1e-8).
    params = dict(EXAMPLE_1, CL_f2_sum=0.5, Cm_fp_sum=37.8, CL_f_sum=2.0, Cm_f_sum=3.0,
                  CL_fp_sum=55.4)
    F1, F2 = closed.flutter_coefficients_eq30(boundary._p0_quartic_of_w(params), params["mu"])
    assert F1 < 0 and F1**2 - 4 * F2 > 0  # Eq. (31)
    flutter_low, _ = closed.flutter_speeds_eq32(F1, F2, params["mu"])
    final = _edges(params, np.array([0.0]), np.linspace(0.0, 4.0, 81))
    assert final.variables["unstable_lo"][0, 0] == pytest.approx(flutter_low, abs=2e-8)
    # and the root there is oscillatory: flutter, at about the bending frequency
    points = {k: np.full(1, v, dtype=float) for k, v in params.items()
              if k not in parameters.STRUCTURED_NAMES}
    points.update(stations=None, equations=params["equations"], spin=np.zeros(1),
                  speed=np.array([flutter_low + 1e-4]))
    result = boundary.evaluate(points, SOLVER)
    assert result["instability_type"][0] == classification.TYPE_FLUTTER
    assert abs(result["frequency"][0]) == pytest.approx(1.0, abs=0.05)  # O(mu) shift
