"""beam-thrust model: Galerkin matrices, spectrum, and the constant/critical analyses.

The Galerkin matrices are built by projecting the operator of Beal (1965)
Eq. (9) (stabmap.models.beam_thrust).  Here they are checked term by term
against independent transcriptions of the printed Eqs. (18) and (20), whose
integrals are evaluated with scipy's adaptive quadrature instead of the
model's Gauss-Legendre rule.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pydantic
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from stabmap.models.beam_thrust.basis import coordinate_names, rigid_coordinate_index
from stabmap.models.beam_thrust.constant import CONSTANT
from stabmap.models.beam_thrust.critical import CRITICAL, CriticalOptions
from stabmap.models.beam_thrust.intervals import STATUS_TRUNCATED, stability_intervals
from stabmap.models.beam_thrust.matrices import (
    constant_thrust_matrix,
    longitudinal_force_shape,
    pulsating_thrust_matrix,
)
from stabmap.models.beam_thrust.parameters import LAMBDA1_4, MAX_MODES
from stabmap.models.beam_thrust.spectrum import constant_thrust_spectrum
from stabmap.numerics import floquet_arithmetic, floquet_kernel
from stabmap.numerics.beam_modes import free_free_eigenvalues, free_free_modes


def phi(n: int, x: float, d: int = 0) -> float:
    """φn^(d)(x) for mode n (1-based), scalar."""
    return float(free_free_modes(n, np.array(x), d)[n - 1])


def Phi(x: float, sigma: float, d: int = 0) -> float:
    """Eq. (8) and its derivative, scalar."""
    if sigma == 0.0:
        return x if d == 0 else 1.0
    k = np.pi * sigma
    return (np.sin(k * x) if d == 0 else k * np.cos(k * x)) / np.sin(k)


def integral(function) -> float:
    return quad(function, 0.0, 1.0, epsabs=1e-12, epsrel=1e-12, limit=200)[0]


@lru_cache(maxsize=32)
def transcribed_integrals(modes: int, station: float, sigma: float) -> dict[str, np.ndarray]:
    """Every integral and end value in Eqs. (18), (20), by adaptive quadrature."""
    n = range(1, modes + 1)
    return {
        "p1": np.array([phi(j, 1.0) for j in n]),
        "dp1": np.array([phi(j, 1.0, 1) for j in n]),
        "dpg": np.array([phi(j, station, 1) for j in n]),
        "pg": np.array([phi(j, station) for j in n]),
        "s_xi": np.array([[integral(lambda x, j=j, k=k: x * phi(j, x, 1) * phi(k, x, 1))
                           for k in n] for j in n]),
        "s_Phi": np.array([[integral(lambda x, j=j, k=k: Phi(x, sigma) * phi(j, x, 1)
                                     * phi(k, x, 1)) for k in n] for j in n]),
        "phi_dPhi": np.array([integral(lambda x, j=j: phi(j, x) * Phi(x, sigma, 1)) for j in n]),
        "dphi_dPhi": np.array([integral(lambda x, j=j: phi(j, x, 1) * Phi(x, sigma, 1))
                               for j in n]),
        "force_integral": np.array(0.5 if sigma == 0 else (
            (1 - np.cos(np.pi * sigma)) / (np.pi * sigma * np.sin(np.pi * sigma)))),
    }


def printed_eq20(modes, thrust, gain, station, sigma, corrected=True):
    """F and G of Beal 1965 Eq. (20), transcribed entry by entry.

    ``corrected=False`` keeps the misprint G_{j,N+1} = T/λ1⁴ [∫ φj' Φ' + Kθ φj(1)].
    """
    N, c = modes, thrust / LAMBDA1_4
    w2 = (free_free_eigenvalues(N) ** 4) / LAMBDA1_4
    t = transcribed_integrals(modes, station, sigma)
    p1, dp1, dpg = t["p1"], t["dp1"], t["dpg"]
    column_integral = t["phi_dPhi"] if corrected else t["dphi_dPhi"]
    F = np.zeros((N + 1, N + 1))
    G = np.zeros((N + 1, N + 1))
    for j in range(N):
        for k in range(N):
            F[j, k] = w2[j] * (j == k) + c * (p1[j] * dp1[k] - t["s_xi"][j, k]
                                              + gain * p1[j] * dpg[k])
            G[j, k] = c * (p1[j] * dp1[k] - t["s_Phi"][j, k] + gain * p1[j] * dpg[k])
        F[j, N] = c * gain * p1[j]
        G[j, N] = c * (column_integral[j] + gain * p1[j])
    for k in range(N):
        F[N, k] = 12 * c * (0.5 * dp1[k] - p1[k] + 0.5 * gain * dpg[k])
        G[N, k] = 12 * c * (0.5 * dp1[k] - p1[k] + t["phi_dPhi"][k] + 0.5 * gain * dpg[k])
    F[N, N] = 6 * c * gain
    G[N, N] = 12 * c * (0.5 - t["force_integral"] + 0.5 * gain)
    return F, G


def printed_eq18(modes, thrust, gain, station, sigma, typo_slope=False, typo_gamma=False):
    """F and G from the equations of motion Eq. (18), q_A eliminated as in Eq. (19).

    Unknowns (q_A, q_B, q1..qN).  ``typo_slope`` keeps the printed φn(ξG) in
    the second equation's control term; ``typo_gamma`` keeps the printed
    factor γ cos Ω̄τ on the term ∫ ξ φn' φk' of the third.
    """
    N, T, K = modes, thrust, gain
    t = transcribed_integrals(modes, station, sigma)
    p1, dp1, dpg, pg = t["p1"], t["dp1"], t["dpg"], t["pg"]
    size = N + 2
    mass = np.zeros((size, size))
    mass[:2, :2] = [[1.0, 0.5], [0.5, 1.0 / 3.0]]
    mass[2:, 2:] = np.eye(N)
    mass *= LAMBDA1_4
    constant = np.zeros((size, size))  # coefficient of 1
    pulsating = np.zeros((size, size))  # coefficient of γ cos Ω̄τ
    slope_end = np.r_[0.0, 1.0, dp1]  # qB + Σ qn φn'(1) on (qA, qB, q)
    slope_sensor = np.r_[0.0, 1.0, dpg]
    # first equation
    for target in (constant, pulsating):
        target[0] += T * slope_end + T * K * slope_sensor
    # second equation
    sensor_second = np.r_[0.0, 1.0, pg] if typo_slope else slope_sensor
    for target in (constant, pulsating):
        target[1] += T * slope_end - T * np.r_[0.0, 0.0, p1] + T * K * sensor_second
    constant[1, 1] -= T / 2
    pulsating[1, 1] -= T * t["force_integral"]
    pulsating[1, 2:] += T * t["phi_dPhi"]
    # third equations
    for k in range(N):
        row = 2 + k
        constant[row, row] += free_free_eigenvalues(N)[k] ** 4
        for target in (constant, pulsating):
            target[row] += T * slope_end * p1[k] + T * K * slope_sensor * p1[k]
        constant[row, 1] -= T * p1[k]
        pulsating[row, 1] -= T * (p1[k] - t["phi_dPhi"][k])
        (pulsating if typo_gamma else constant)[row, 2:] -= T * t["s_xi"][:, k]
        pulsating[row, 2:] -= T * t["s_Phi"][:, k]
    order = np.r_[2:size, 1]
    F = np.linalg.solve(mass, constant)[np.ix_(order, order)]
    G = np.linalg.solve(mass, pulsating)[np.ix_(order, order)]
    assert np.allclose(np.linalg.solve(mass, constant)[:, 0], 0.0)  # q_A column is zero
    return F, G


CASES = [(3, 37.0, 0.7, 0.3, 0.4), (2, 110.0, 0.0, 0.5, 0.0), (4, 12.5, 1.5, 0.85, 1.3)]


@pytest.mark.parametrize(("modes", "thrust", "gain", "station", "sigma"), CASES)
def test_projection_matches_printed_eq20(modes, thrust, gain, station, sigma):
    F_printed, G_printed = printed_eq20(modes, thrust, gain, station, sigma)
    F = constant_thrust_matrix(modes, thrust, gain, station)[0]
    G = pulsating_thrust_matrix(modes, thrust, gain, station, sigma)[0]
    # two quadratures of the same integrals (adaptive vs Gauss-Legendre):
    # both accurate to ~1e-13 of entries of size up to ω̄N² ~ 80
    np.testing.assert_allclose(F, F_printed, rtol=1e-10, atol=1e-11)
    np.testing.assert_allclose(G, G_printed, rtol=1e-10, atol=1e-11)


@pytest.mark.parametrize(("modes", "thrust", "gain", "station", "sigma"), CASES)
def test_corrected_eq18_eliminates_to_eq20(modes, thrust, gain, station, sigma):
    F18, G18 = printed_eq18(modes, thrust, gain, station, sigma)
    F20, G20 = printed_eq20(modes, thrust, gain, station, sigma)
    # same integrals on both sides: only rounding of the elimination differs
    np.testing.assert_allclose(F18, F20, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(G18, G20, rtol=1e-12, atol=1e-12)


def test_printed_eq18_slope_misprint_contradicts_eq20():
    # Eq. (18), second equation, prints φn(ξG) where the gimbal load needs φn'(ξG)
    modes, thrust, gain, station = 3, 37.0, 0.7, 0.3
    F_typo, _ = printed_eq18(modes, thrust, gain, station, 0.0, typo_slope=True)
    F20, _ = printed_eq20(modes, thrust, gain, station, 0.0)
    difference = np.abs(F_typo - F20)
    assert difference[-1, :modes].max() > 1e-2  # only the q_B row changes
    assert difference[:modes].max() < 1e-12


def test_printed_eq18_gamma_misprint_contradicts_eq20():
    # Eq. (18), third equation, prints γ cos Ω̄τ on ∫ ξ φn' φk': F would then lack it
    modes, thrust, gain, station = 3, 37.0, 0.7, 0.3
    F_typo, G_typo = printed_eq18(modes, thrust, gain, station, 0.4, typo_gamma=True)
    F20, G20 = printed_eq20(modes, thrust, gain, station, 0.4)
    assert np.abs(F_typo - F20)[:modes, :modes].max() > 1e-2
    assert np.abs(G_typo - G20)[:modes, :modes].max() > 1e-2


def test_printed_eq20_g_column_misprint_breaks_rigid_limit():
    # with Φ = ξ (σ̄ = 0) the pulsating load is the constant one: G = F − diag(ω̄², 0)
    modes, thrust, gain, station = 3, 37.0, 0.7, 0.3
    F, G = printed_eq20(modes, thrust, gain, station, 0.0)
    _, G_misprint = printed_eq20(modes, thrust, gain, station, 0.0, corrected=False)
    stiffness = np.diag(np.r_[free_free_eigenvalues(modes) ** 4 / LAMBDA1_4, 0.0])
    np.testing.assert_allclose(G, F - stiffness, atol=1e-11)
    # φ1, φ3 symmetric: ∫φj' = 0 hides the misprint; φ2 antisymmetric: ∫φ2' = −4
    assert abs(G_misprint[1, modes] - G[1, modes]) > 1e-2


def test_pulsating_matrix_rigid_limit_and_continuity():
    thrust, gain, station = np.full(3, 20.0), np.full(3, 0.8), np.full(3, 0.6)
    F = constant_thrust_matrix(5, thrust, gain, station)
    G = pulsating_thrust_matrix(5, thrust, gain, station, np.array([0.0, 1e-7, 0.0]))
    stiffness = np.diag(np.r_[free_free_eigenvalues(5) ** 4 / LAMBDA1_4, 0.0])
    np.testing.assert_allclose(G[0], F[0] - stiffness, atol=1e-12)
    # Φ = sin(πσ̄ξ)/sin(πσ̄) = ξ + O(σ̄²)
    np.testing.assert_allclose(G[1], G[0], atol=1e-12)


def test_pulsating_matrix_at_longitudinal_resonance_is_nonfinite_not_raising():
    with np.errstate(all="raise"):
        G = pulsating_thrust_matrix(2, [10.0, 10.0], [1.0, 1.0], [0.5, 0.5], [1.0, 0.5])
    assert not np.isfinite(G[0]).all()
    assert np.isfinite(G[1]).all()
    shape = longitudinal_force_shape(np.array([0.0, 0.5, 1.0]), np.array([0.0, 0.5]))
    np.testing.assert_allclose(shape, [[0.0, 0.5, 1.0], [0.0, np.sqrt(0.5), 1.0]])


@pytest.mark.skipif(not floquet_kernel.AVAILABLE, reason="compiled kernel not built")
def test_force_shape_compiled_as_numpy(monkeypatch):
    """The compiled Φ(ξ) is numpy's to an ulp (bitwise where numpy's sin is
    libm's), with the same special rows (resonance, σ̄ = 0)."""
    xi = np.r_[0.0, np.random.default_rng(3).uniform(0.0, 1.0, 79), 1.0]
    sigma = np.r_[0.0, 1.0, 2.0, -3.0, 1e-9,
                  np.random.default_rng(4).uniform(-20.0, 20.0, 300),
                  np.random.default_rng(5).uniform(0.0, 0.07, 300)]
    shapes = {}
    for enabled in (False, True):
        monkeypatch.setattr(floquet_kernel, "ENABLED", enabled)
        shapes[enabled] = longitudinal_force_shape(xi, sigma)
    numpy_route, compiled = shapes[False], shapes[True]
    finite = np.isfinite(numpy_route)
    assert (np.isfinite(compiled) == finite).all()
    assert (numpy_route[~finite] == compiled[~finite]).all()  # inf rows at resonance
    np.testing.assert_array_max_ulp(compiled[finite], numpy_route[finite], maxulp=1)
    assert (compiled[0] == xi).all() and np.isinf(compiled[1:4]).all()


def test_matrix_at_zero_thrust_and_linearity():
    modes = 4
    F0 = constant_thrust_matrix(modes, 0.0, 1.0, 0.5)[0]
    np.testing.assert_allclose(F0, np.diag(np.r_[free_free_eigenvalues(4) ** 4 / LAMBDA1_4, 0]),
                               atol=1e-11)
    F1, F2, F3 = constant_thrust_matrix(modes, [1.0, 2.0, 3.0], 0.4, 0.2)
    np.testing.assert_allclose(F3 - F2, F2 - F1, atol=1e-12)
    assert coordinate_names(2) == ["q1", "q2", "qB"]
    assert rigid_coordinate_index(2) == 2
    with pytest.raises(ValueError, match="modes"):
        constant_thrust_matrix(MAX_MODES + 1, 1.0, 0.0, 0.5)


def faddeev_leverrier(matrix: np.ndarray) -> np.ndarray:
    """Characteristic polynomial coefficients of det(λI − A), highest power first."""
    m = matrix.shape[0]
    coefficients = [1.0]
    work = np.eye(m)
    for k in range(1, m + 1):
        product = matrix @ work
        c = -np.trace(product) / k
        coefficients.append(c)
        work = product + c * np.eye(m)
    return np.array(coefficients)


@pytest.mark.parametrize(("thrust", "gain", "station"),
                         [(30.0, 0.0, 0.5), (120.0, 0.0, 0.5), (20.0, 1.0, 0.0),
                          (26.9, 1.0, 0.5), (60.0, 2.0, 0.9)])
def test_eigenvalues_agree_with_characteristic_polynomial(thrust, gain, station):
    # DESIGN second route: roots of det(F − ω̄² I) (Eq. 22) from its coefficients
    modes = 3
    F = constant_thrust_matrix(modes, thrust, gain, station)[0]
    roots = np.roots(faddeev_leverrier(F))
    spectrum = constant_thrust_spectrum(modes, thrust, gain, station)
    expected = np.sort_complex(roots)
    computed = np.sort_complex(spectrum.values[0])
    # well-separated roots of a degree-4 polynomial: relative error ~1e-12
    np.testing.assert_allclose(computed, expected, rtol=1e-8, atol=1e-9)


def sylvester_discriminant(coefficients: np.ndarray) -> float:
    """Resultant of p and p' (∝ the discriminant), from the Sylvester matrix."""
    p = np.asarray(coefficients, dtype=float)
    dp = np.polyder(p)
    n, m = len(p) - 1, len(dp) - 1
    size = n + m
    sylvester = np.zeros((size, size))
    for i in range(m):
        sylvester[i, i:i + n + 1] = p
    for i in range(n):
        sylvester[m + i, i:i + m + 1] = dp
    return float(np.linalg.det(sylvester))


def test_coalescence_thrust_agrees_with_discriminant_n5():
    # second route for the flutter edge: the characteristic polynomial of the
    # bending block gets a double root, i.e. its discriminant changes sign
    modes = 5

    def discriminant(thrust: float) -> float:
        F = constant_thrust_matrix(modes, thrust, 0.0, 0.5)[0, :modes, :modes]
        return sylvester_discriminant(faddeev_leverrier(F))

    root = brentq(discriminant, 105.0, 112.0, xtol=1e-12, rtol=1e-14)
    found = stability_intervals(modes, np.array([0.0]), np.array([0.5]),
                                np.linspace(0, 200, 401), rtol=1e-10)
    # the discriminant is a smooth simple zero: both to ~1e-9 relative
    assert found["critical_thrust"][0] == pytest.approx(root, rel=1e-8)
    assert found["mechanism"][0] == 1


def test_coalescence_thrust_agrees_with_quadratic_n2():
    # N = 2, Kθ = 0: 2×2 bending block, coalescence where tr² = 4 det
    def discriminant(thrust: float) -> float:
        block = constant_thrust_matrix(2, thrust, 0.0, 0.5)[0, :2, :2]
        return np.trace(block) ** 2 - 4 * np.linalg.det(block)

    root = brentq(discriminant, 100.0, 130.0, xtol=1e-12)
    found = stability_intervals(2, np.array([0.0]), np.array([0.5]),
                                np.linspace(0, 200, 401), rtol=1e-10)
    assert found["critical_thrust"][0] == pytest.approx(root, rel=1e-8)


def test_divergence_thrust_agrees_with_symmetric_reduced_matrix():
    # With Kθ ≠ 0, F q = 0 reduces (eliminate q_B via the sensed slope) to
    # H q = 0, H = diag(ω̄n²) + T/λ1⁴ (2 φ(1)φ(1)ᵀ − ∫ξφ'φ'ᵀ): symmetric and
    # independent of Kθ and ξ_G, so det F = 6 T Kθ/λ1⁴ det H.
    modes = 3
    lam = free_free_eigenvalues(modes)
    end = free_free_modes(modes, np.array(1.0))
    stiffness_axial = transcribed_integrals(modes, 0.5, 0.0)["s_xi"]

    def smallest(thrust: float) -> float:
        H = np.diag(lam**4 / LAMBDA1_4) + thrust / LAMBDA1_4 * (
            2 * np.outer(end, end) - stiffness_axial)
        return float(np.linalg.eigvalsh(H)[0])

    root = brentq(smallest, 20.0, 30.0, xtol=1e-12)
    for gain, station in [(1.0, 0.5), (0.3, 0.9)]:
        F = constant_thrust_matrix(modes, root, gain, station)[0]
        H = np.diag(lam**4 / LAMBDA1_4) + root / LAMBDA1_4 * (
            2 * np.outer(end, end) - stiffness_axial)
        # the determinant identity, relative to the product of ω̄² scales
        scale = np.prod(lam**4 / LAMBDA1_4) * 6 * root * gain / LAMBDA1_4
        assert abs(np.linalg.det(F)) / scale < 1e-9
        assert abs(np.linalg.det(H)) < 1e-9
    found = stability_intervals(modes, np.array([1.0, 0.3]), np.array([0.5, 0.9]),
                                np.linspace(0, 60, 121), rtol=1e-10)
    np.testing.assert_allclose(found["critical_thrust"], root, rtol=1e-8)
    np.testing.assert_array_equal(found["mechanism"], [2, 2])


def test_rigid_zero_modes_are_exact_and_excluded():
    spectrum = constant_thrust_spectrum(3, [0.0, 50.0, 0.0, 5.0], [0.0, 0.0, 1.0, 1.0],
                                        [0.5] * 4)
    # Kθ·T̄0 = 0: one ω̄² = 0 exactly, flagged non-vibratory
    for point in range(3):
        zero = spectrum.values[point][~spectrum.vibratory[point]]
        assert zero.shape == (1,) and zero[0] == 0.0
    assert spectrum.vibratory[3].all()
    np.testing.assert_array_equal(spectrum.stable, [True, True, True, True])
    # N = 1 beyond 81.4: the bending root is negative although the rigid one is 0
    late = constant_thrust_spectrum(1, [90.0], [0.0], [0.5])
    assert late.negative[0] == 1 and not late.stable[0]


def _points(modes, thrust, gain, station):
    arrays = np.broadcast_arrays(np.asarray(modes), np.asarray(thrust, dtype=float),
                                 np.asarray(gain, dtype=float), np.asarray(station, dtype=float))
    names = ("modes", "thrust", "control_gain", "sensor_station")
    return {name: np.ascontiguousarray(a) for name, a in zip(names, arrays, strict=True)}


def test_constant_analysis_pads_tracks_and_locates():
    thrust = np.linspace(0.0, 130.0, 131)
    axes = {"modes": np.array([1, 2]), "thrust": thrust}
    modes, grid_thrust = np.meshgrid(axes["modes"], thrust, indexing="ij")
    points = _points(modes.ravel(), grid_thrust.ravel(), 0.0, 0.5)
    out = CONSTANT.evaluate(points, CONSTANT.solver_options())
    assert out["omega_sq_real"].shape == (262, MAX_MODES + 1)
    grid = {k: v.reshape(modes.shape + v.shape[1:]) for k, v in out.items()}
    fixed = {"control_gain": 0.0, "sensor_station": 0.5}
    final = CONSTANT.finalize(axes, fixed, CONSTANT.solver_options(), grid, None)
    real = final.variables["omega_sq_real"]
    imag = final.variables["omega_sq_imag"]
    assert real.shape == (2, 131, 3)
    assert np.isnan(real[0, :, 2]).all()  # N = 1 has two slots, padded to three
    # index coordinates count from 0 (CF files)
    assert final.coordinates[0].values.tolist() == [0, 1, 2]
    # N = 2: the two bending curves meet (coalescence) and continue as a pair
    after = thrust > 118.0
    np.testing.assert_allclose(real[1, after, 1], real[1, after, 2], rtol=1e-12)
    assert (imag[1, after, 1] * imag[1, after, 2] < 0).all()
    assert (np.abs(np.diff(real[1, :, 1:], axis=0)) < 1.0).all()  # continuous curves
    np.testing.assert_array_equal(grid["stable"][1], thrust < 116.1)
    critical = final.variables["critical_thrust"]
    found = stability_intervals(2, np.array([0.0]), np.array([0.5]),
                                np.linspace(0, 1000, 2001), rtol=1e-10)
    assert critical[1] == pytest.approx(found["critical_thrust"][0], rel=1e-8)
    assert final.variables["mechanism"].tolist() == [2, 1]


def test_constant_evaluate_is_independent_of_batch_composition():
    points = _points([2, 3, 2, 5], [10.0, 50.0, 120.0, 26.0], [0.0, 1.0, 0.0, 0.5],
                     [0.5, 0.2, 0.5, 0.9])
    together = CONSTANT.evaluate(points, None)
    for i in range(4):
        alone = CONSTANT.evaluate({k: v[i:i + 1] for k, v in points.items()}, None)
        np.testing.assert_array_equal(alone["omega_sq_real"][0], together["omega_sq_real"][i])
        assert alone["stable"][0] == together["stable"][i]


def test_critical_options_are_strict():
    with pytest.raises(pydantic.ValidationError):
        CriticalOptions(max_thrust=100.0, thrust_stpe=0.1)
    with pytest.raises(pydantic.ValidationError):
        CriticalOptions(max_thrust=1.0, thrust_step=2.0)
    with pytest.raises(ValueError, match="sweep.thrust"):
        CRITICAL.outputs({}, {"thrust": np.array([1.0, 2.0])}, CriticalOptions())


def test_critical_reports_closing_region_and_truncation():
    options = CriticalOptions(max_thrust=40.0, thrust_step=0.25, max_intervals=1)
    points = _points([2, 2], 0.0, [1.0, 1.0], [0.0, 0.5])
    out = CRITICAL.evaluate(points, options)
    # ξG = 0: coalescence region then divergence -> two intervals, only one slot
    assert out["status"].tolist() == [STATUS_TRUNCATED, 0]
    assert out["mechanism"].tolist() == [1, 2]
    assert out["end_mechanism"][0, 0] == 1  # the coalescence region closes again
    wide = CRITICAL.evaluate(points, options.model_copy(update={"max_intervals": 3}))
    assert wide["status"].tolist() == [0, 0]
    assert np.isfinite(wide["unstable_lo"][0, :2]).all()
    assert wide["unstable_hi"][0, 1] == 40.0 and wide["end_mechanism"][0, 1] == 0


def test_critical_thrust_reaches_requested_tolerance():
    points = _points([3, 4], 0.0, [0.0, 1.0], [0.5, 0.2])
    coarse = CRITICAL.evaluate(points, CriticalOptions(max_thrust=200.0, rtol=1e-7))
    fine = CRITICAL.evaluate(points, CriticalOptions(max_thrust=200.0, rtol=1e-13,
                                                     thrust_step=0.3))
    np.testing.assert_allclose(coarse["critical_thrust"], fine["critical_thrust"], rtol=1e-7)


def _result_from(analysis, axes, fixed, solver):
    """A Result as the store would read it back, built without the engine."""
    from stabmap.result import Result

    names = list(axes)
    mesh = np.meshgrid(*axes.values(), indexing="ij")
    points = {name: grid.ravel() for name, grid in zip(names, mesh, strict=True)}
    size = mesh[0].size
    for name in ("modes", "thrust", "control_gain", "sensor_station"):
        if name not in points:
            points[name] = np.full(size, fixed[name])
    out = analysis.evaluate(points, solver)
    shape = mesh[0].shape
    grid = {k: v.reshape(shape + v.shape[1:]) for k, v in out.items()}
    final = analysis.finalize(axes, fixed, solver, grid, None)
    result = Result(attrs={"model": "beam-thrust", "analysis": analysis.name, "name": "test",
                           **final.attributes},
                    axes=tuple(names), parameters=dict(fixed))
    descriptions = {d.name: d for d in analysis.outputs(fixed, axes, solver)}
    descriptions.update({d.name: d for d in final.descriptions})
    grid.update(final.variables)
    for name, values in grid.items():
        if name == "status":
            continue
        description = descriptions[name]
        result.data[name] = values
        result.dims[name] = (tuple(names) + description.dims if description.grid
                             else description.dims)
    for name, values in axes.items():
        result.data[name], result.dims[name] = values, (name,)
    return result


def test_plot_constant_writes_png(tmp_path):
    from stabmap.plots.beam_thrust import plot_constant

    axes = {"sensor_station": np.array([0.0, 0.5]), "control_gain": np.array([0.5, 1.0]),
            "thrust": np.linspace(0.0, 30.0, 61)}
    result = _result_from(CONSTANT, axes, {"modes": 2}, None)
    path = tmp_path / "constant.png"
    plot_constant(result, path)
    assert path.stat().st_size > 10_000


def test_plot_critical_writes_png(tmp_path):
    from stabmap.plots.beam_thrust import plot_critical

    axes = {"control_gain": np.array([0.0, 1.0]), "modes": np.array([1, 2, 3])}
    options = CriticalOptions(max_thrust=150.0, thrust_step=1.0)
    result = _result_from(CRITICAL, axes, {"thrust": 0.0, "sensor_station": 0.5}, options)
    path = tmp_path / "critical.png"
    plot_critical(result, path)
    assert path.stat().st_size > 10_000
    assert result.attrs["silverberg_limit"] == pytest.approx(25.638, abs=1e-3)


@pytest.mark.parametrize("samples", [[0.0, 13.0, 26.0, 39.0], [0.0, 39.0], [10.0, 39.0]])
def test_critical_finds_regions_narrower_than_the_step(samples):
    # N = 2, Kθ = 1, ξG = 0: coalescence region 14.66-24.57, then zero crossing
    # 26.58 (Fig. 4a).  With 13-wide steps no sample lies in the region (it
    # opens and closes between 13 and 26); with one step, all three changes
    # share a single sample interval.  All must be found, to rtol.
    reference = stability_intervals(2, np.array([1.0]), np.array([0.0]),
                                    np.linspace(0.0, 39.0, 157), rtol=1e-12)
    coarse = stability_intervals(2, np.array([1.0]), np.array([0.0]), np.array(samples),
                                 rtol=1e-12)
    np.testing.assert_array_equal(coarse["event_kind"][0, :3], [1, -1, 2])
    np.testing.assert_allclose(coarse["event_thrust"][0, :3],
                               reference["event_thrust"][0, :3], rtol=1e-10)
    np.testing.assert_allclose(coarse["unstable_lo"][0, :2], [14.6623109, 26.5770147],
                               rtol=1e-8)


def test_critical_near_miss_is_not_an_event():
    # Kθ = 0, N = 5: ω̄1 dips to a minimum near T̄ = 85 without reaching zero,
    # and no pair meets before 109.86: a coarse scan must report nothing there
    found = stability_intervals(5, np.array([0.0]), np.array([0.5]),
                                np.array([0.0, 40.0, 80.0, 100.0]), rtol=1e-10)
    assert np.isnan(found["event_thrust"][0]).all()


def test_analyses_share_parameter_names_and_defaults():
    from stabmap.models.beam_thrust.parameters import PARAMETERS

    def table(analysis):
        return [(p.name, p.default, p.units) for p in analysis.parameters]

    shared = [(p.name, p.default, p.units) for p in PARAMETERS]
    assert table(CONSTANT) == shared and table(CRITICAL) == shared
    sweepable = {a.name: {p.name for p in a.parameters if p.sweepable}
                 for a in (CONSTANT, CRITICAL)}
    # a sweep of something that cannot change the result is refused
    assert sweepable["constant"] == {"modes", "thrust", "control_gain", "sensor_station"}
    assert sweepable["critical"] == {"modes", "control_gain", "sensor_station"}


def test_pulsating_matrix_of_repeated_rows_is_bitwise_each_point_alone(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """G is computed once per distinct (sigma, gain, station) of a batch and cached: the
    same bits as every point alone, cached or not, with -0.0 apart from 0.0."""
    from stabmap.models.beam_thrust import matrices

    rng = np.random.default_rng(7)
    n = 120
    sigma = rng.choice([0.0, 0.01, 0.3, 1.7], n)
    gain = rng.choice([1.0, 0.0, -0.0], n)
    station = rng.choice([0.5, 0.2], n)
    thrust = rng.uniform(0.5, 30.0, n)
    batch = pulsating_thrust_matrix(3, thrust, gain, station, sigma)
    again = pulsating_thrust_matrix(3, thrust, gain, station, sigma)  # from the cache
    np.testing.assert_array_equal(again, batch)
    for k in range(0, n, 7):
        alone = pulsating_thrust_matrix(3, thrust[k:k + 1], gain[k:k + 1], station[k:k + 1],
                                        sigma[k:k + 1])
        assert alone.tobytes() == batch[k:k + 1].tobytes()
    monkeypatch.setattr(matrices, "_CACHED_LOADS_BYTES", 0)  # computed, not kept
    assert pulsating_thrust_matrix(3, thrust, gain, station, sigma).tobytes() == batch.tobytes()


@pytest.mark.parametrize("basis", ["free-free", "shear-enriched"])
@pytest.mark.parametrize("modes", [1, 2, 4])
def test_matrices_reordered_before_the_products_are_bitwise_the_full_formula(
        modes: int, basis: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """F and G are formed on the reduced, reordered entries and their per-station
    set-up is cached: the same bits as the products in the full basis order, then
    reduced (the formula as first written), cached or not."""
    from stabmap.models.beam_thrust import basis as basis_module
    from stabmap.models.beam_thrust import matrices

    rng = np.random.default_rng(11)
    n = 90
    thrust = rng.uniform(0.5, 30.0, n)
    gain = rng.choice([1.0, 0.0, -0.0, -2.5], n)
    station = rng.choice([0.5, 0.2, 0.0, 1.0], n)
    sigma = rng.choice([0.0, 0.01, 0.3, 1.7], n)
    projection = basis_module._projection(modes, basis)
    left = projection["inverse_mass"] @ projection["end"]
    control = left[None, :, None] * basis_module._basis(modes, station, 1, basis)[:, None, :]
    inverse_mass = projection["inverse_mass"]
    base = inverse_mass @ projection["elastic"] / LAMBDA1_4
    axial = inverse_mass @ projection["axial"] / LAMBDA1_4
    full = base[None] + thrust[:, None, None] * (
        axial[None] + gain[:, None, None] * (control / LAMBDA1_4))
    expected_f = basis_module._reduce(full, modes, basis)
    shape = matrices.longitudinal_force_shape(projection["nodes"], sigma)
    products = projection["slope_products"]
    quadrature = (shape[:, None, :] @ products.reshape(products.shape[0], -1)).reshape(
        n, *products.shape[1:])
    loads = inverse_mass @ (np.outer(projection["end"], projection["end_slope"])[None]
                            - quadrature) + gain[:, None, None] * control
    expected_g = basis_module._reduce(thrust[:, None, None] * loads / LAMBDA1_4, modes, basis)
    for limit in (matrices._CACHED_LOADS_BYTES, 0):  # cached, then computed and not kept
        monkeypatch.setattr(matrices, "_CACHED_LOADS_BYTES", limit)
        for _ in range(2):
            f = constant_thrust_matrix(modes, thrust, gain, station, basis=basis)
            g = pulsating_thrust_matrix(modes, thrust, gain, station, sigma, basis=basis)
            assert f.tobytes() == expected_f.tobytes()
            assert g.tobytes() == expected_g.tobytes()
            assert f.flags.c_contiguous and g.flags.c_contiguous


@pytest.mark.skipif(not floquet_kernel.AVAILABLE, reason="compiled kernel not built")
@pytest.mark.parametrize("basis", ["free-free", "shear-enriched"])
@pytest.mark.parametrize("modes", [1, 2, 3, 4])
def test_compiled_pulsating_system_is_bitwise_numpys(modes: int, basis: str,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """F, γG, their finiteness and norms in one compiled call: the bits of the numpy
    formulas (constant_thrust_matrix, γ pulsating_thrust_matrix, np.isfinite and
    np.linalg.norm), with signed zero gains, rigid and resonant bars, a 0 and an
    overflowing thrust ratio."""
    from stabmap.models.beam_thrust import matrices

    rng = np.random.default_rng(5 + modes)
    n = 400
    thrust = rng.uniform(0.0, 30.0, n)
    gain = rng.choice([1.0, 0.0, -0.0, -2.5], n)
    station = rng.choice([0.5, 0.2, 0.0, 1.0], n)
    sigma = rng.choice([0.0, 0.01, 0.3, 1.7, 1.0, 2.0], n)  # 1 and 2: resonant (inf/NaN)
    ratio = rng.choice([0.1, 0.0, 0.35, 1e308], n)
    routes = {}
    for enabled in (True, False):
        monkeypatch.setattr(floquet_kernel, "ENABLED", enabled)
        with np.errstate(all="ignore"):
            routes[enabled] = matrices.pulsating_system(modes, thrust, gain, station, sigma,
                                                        ratio, basis=basis)
    (mean, amplitude, finite, norm), expected = routes[True], routes[False]
    assert not finite.all() and finite.any()
    assert finite.dtype == bool and finite.tolist() == expected[2].tolist()
    for value, reference in ((mean, expected[0]), (amplitude, expected[1]), (norm, expected[3])):
        assert value.shape == reference.shape and value.tobytes() == reference.tobytes()
    # the numpy route is the formulas of evaluate_points as first written
    with np.errstate(all="ignore"):
        f = constant_thrust_matrix(modes, thrust, gain, station, basis=basis)
        g = ratio[:, None, None] * pulsating_thrust_matrix(modes, thrust, gain, station, sigma,
                                                           basis=basis)
        total = np.linalg.norm(f, axis=(-2, -1)) + np.linalg.norm(g, axis=(-2, -1))
    assert f.tobytes() == mean.tobytes() and g.tobytes() == amplitude.tobytes()
    assert total.tobytes() == norm.tobytes()
    assert finite.tolist() == (np.isfinite(f).all(axis=(-2, -1))
                               & np.isfinite(g).all(axis=(-2, -1))).tolist()


def test_compiled_pulsating_system_checks_its_indices() -> None:
    """An index beyond its table is refused before the C call reads past it."""
    if not floquet_kernel.AVAILABLE:
        pytest.skip("compiled kernel not built")
    table = np.zeros((1, 2, 2))
    one = np.ones(1)
    with pytest.raises(ValueError, match="beyond"):
        floquet_arithmetic.pulsating_system(np.eye(2), np.eye(2), table, np.array([1]), table,
                                        np.array([0]), one, one, one, LAMBDA1_4)



@pytest.mark.skipif(not floquet_kernel.AVAILABLE, reason="compiled kernel not built")
def test_numpys_pulsating_system_kept_where_the_norm_check_fails(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Where numpy sums the norms in another order than the compiled call (another
    numpy), its own route is used: never the compiled call, the same outputs here."""
    from stabmap.models.beam_thrust import matrices

    monkeypatch.setattr(floquet_kernel, "ENABLED", True)
    monkeypatch.setattr(floquet_arithmetic, "_norms_check", None)
    arguments = (2, np.linspace(0.5, 26.5, 50), np.full(50, 1.0), np.full(50, 0.5),
                 np.linspace(0.0005, 0.07, 50), np.full(50, 0.1))
    compiled = matrices.pulsating_system(*arguments)
    monkeypatch.setattr(floquet_arithmetic, "_norms_check", False)

    def refused(*args: object) -> None:
        raise AssertionError("the compiled call was used although the check failed")

    monkeypatch.setattr(floquet_arithmetic, "pulsating_system", refused)
    for value, reference in zip(matrices.pulsating_system(*arguments), compiled, strict=True):
        assert value.tobytes() == reference.tobytes()


@pytest.mark.skipif(not floquet_kernel.AVAILABLE, reason="compiled kernel not built")
def test_norm_check_passes_here_and_tells_another_summation_order(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The once-per-process norm check passes against a numpy that sums in the
    compiled call's pairwise order and fails against one that sums in another
    (here: exactly rounded sums).  On a numpy whose order differs already the
    first half does not apply: its callers keep numpy's route there."""
    import math

    monkeypatch.setattr(floquet_arithmetic, "_norms_check", None)
    if not floquet_arithmetic.norms_are_numpys():
        pytest.skip("this numpy sums its norms in another order")

    def exact_norm(stack: np.ndarray, axis: tuple[int, int]) -> np.ndarray:
        rows = stack.reshape(stack.shape[0], -1)
        return np.array([math.sqrt(math.fsum(float(v) * float(v) for v in row))
                         for row in rows])

    monkeypatch.setattr(np.linalg, "norm", exact_norm)
    monkeypatch.setattr(floquet_arithmetic, "_norms_check", None)
    assert not floquet_arithmetic.norms_are_numpys()

def test_pulsating_point_with_an_unbounded_error_estimate_is_not_ok():
    """A point whose roots overflow (thrust_ratio 1e308, Hill's method: |Z| and the
    error estimate inf) is recorded in ``status``: ``inf <= max_z_error * inf``
    passed the convergence test and the point came out status 0, stable, with a
    NaN growth rate, margin and indicator."""
    from stabmap.models.beam_thrust.point_stability import evaluate_points
    from stabmap.models.beam_thrust.pulsating_options import PulsatingOptions

    points = {"thrust": np.array([10.0, 10.0]), "control_gain": np.array([1.0, 1.0]),
              "sensor_station": np.array([1.0, 1.0]), "thrust_ratio": np.array([1e308, 0.1]),
              "forcing_frequency": np.array([1.0, 1.0]),
              "longitudinal_frequency": np.array([100.0, 100.0]), "modes": np.array([1, 1])}
    with np.errstate(all="ignore"):
        outputs = evaluate_points(points, PulsatingOptions(method="hill"))
    assert outputs["status"][0] != 0
    ok = outputs["status"] == 0
    assert ok[1]
    for name in ("growth_rate", "stability_margin", "z_error", "edge_indicator",
                 "max_multiplier"):
        assert np.isfinite(outputs[name][ok]).all(), name


PULSATING_CHART = """\
model: beam-thrust
analysis: pulsating
parameters: {modes: 2, control_gain: 1.0, sensor_station: 0.5, thrust_ratio: 0.1,
             longitudinal_frequency: 100.0}
sweep:
  thrust: {start: 2.0, stop: 20.0, num: 3}
  forcing_frequency: {start: 0.5, stop: 4.0, num: 24}
solver: {method: floquet}
"""


def test_pulsating_critical_thrust_runs_on_a_worker_during_the_grid(tmp_path, monkeypatch):
    """The critical-thrust attribute is an early task: with two jobs it is not
    computed in finalize's thread, and its bits are those of finalize's own call
    (one job) and of ``critical_thrust`` itself."""
    import threading

    from stabmap.case import load_case_text
    from stabmap.models.beam_thrust import loci, pulsating
    from stabmap.sweep.engine import Engine

    calls: list[str] = []

    def counted(*args, **kwargs):
        calls.append(threading.current_thread().name)
        return loci.critical_thrust(*args, **kwargs)

    monkeypatch.setattr(pulsating, "critical_thrust", counted)
    values = {}
    for jobs in (1, 2):
        calls.clear()
        case = load_case_text(PULSATING_CHART, "chart.yaml")
        result = Engine(case, jobs=jobs).run(tmp_path / f"chart{jobs}.h5")
        values[jobs] = result.attributes["critical_thrust"]
        main_calls = [name for name in calls if name == threading.main_thread().name]
        assert len(main_calls) == (1 if jobs == 1 else 0)
    expected = loci.critical_thrust(2, 1.0, 0.5)
    assert np.float64(values[1]).tobytes() == np.float64(expected).tobytes()
    assert np.float64(values[2]).tobytes() == np.float64(expected).tobytes()


@pytest.mark.parametrize("count", [2, 24])
def test_interval_table_is_bitwise_the_row_by_row_table(count):
    """All intervals at once give the row-by-row table: loci of each row, widths
    summed in interval order on shared loci, truncation to ``count``."""
    from stabmap.models.beam_thrust.loci import Loci, assign_loci
    from stabmap.models.beam_thrust.pulsating import _interval_table

    generator = np.random.default_rng(3)
    rows, columns = 6, 5
    frequency = np.sort(generator.uniform(0.0, 5.0, (rows, columns)), axis=1)
    frequency[1, 2] = np.nan
    loci = Loci([f"l{j}" for j in range(columns)], frequency, np.ones(columns, np.int8))
    lower, upper = [], []
    for r in range(rows):
        size = 0 if r == 3 else int(generator.integers(1, 7))
        lo = np.sort(generator.uniform(0.0, 5.0, size))
        lower.append(lo)
        upper.append(lo + generator.uniform(0.0, 0.2, size))
    table = _interval_table(lower, upper, loci, count)
    width = np.where(np.isfinite(frequency), 0.0, np.nan)
    for r in range(rows):
        k = min(lower[r].size, count)
        assigned = assign_loci(lower[r], upper[r], frequency[r])
        np.testing.assert_array_equal(table.lower[r, :k], lower[r][:k])
        np.testing.assert_array_equal(table.upper[r, :k], upper[r][:k])
        assert np.isnan(table.lower[r, k:]).all()
        assert table.locus[r, :k].tolist() == assigned[:k].tolist()
        assert (table.locus[r, k:] == -1).all()
        for index, w in zip(assigned, upper[r] - lower[r], strict=True):
            if index >= 0:
                width[r, index] += w
    assert table.locus_width.tobytes() == width.tobytes()
    assert table.truncated == max(0, max(lo.size for lo in lower) - count)


@pytest.mark.parametrize("upper", [1.0e5, 1.0e11, 1.0e12, 1.0e13, 1.0e308])
@pytest.mark.parametrize("lowest", [0.0, 10.0])
def test_located_thrust_is_relative_to_itself_not_to_the_samples(upper, lowest):
    # N = 2, Kθ = 1, ξG = 0.5: zero crossing at 26.577.  The bisection's width
    # was rtol times the smallest non-zero sample: one step 0 .. 1e12 gave
    # NaN, 0 .. 1e11 25.068, 0 .. 1e308 2.9e297 (all with status 0).
    reference = stability_intervals(2, np.array([1.0]), np.array([0.5]),
                                    np.linspace(0.0, 40.0, 161), rtol=1e-13)
    found = stability_intervals(2, np.array([1.0]), np.array([0.5]),
                                np.array([lowest, upper]), rtol=1e-10)
    assert found["mechanism"][0] == 2
    # 1e-10 requested: the bisection's midpoint is within rtol/2 of the edge
    assert found["critical_thrust"][0] == pytest.approx(reference["critical_thrust"][0],
                                                        rel=1e-10)


def test_critical_scan_with_a_huge_step_finds_the_first_instability():
    # max_thrust 1e12, thrust_step 1e11: both points gave 372.53 "divergence";
    # Kθ = 0 is first unstable by coalescence at 116.097 (a region that closes
    # at 623.5, inside the first step), Kθ = 1 by divergence at 26.577
    points = _points([2, 2], 0.0, [0.0, 1.0], [0.5, 0.5])
    reference = CRITICAL.evaluate(points, CriticalOptions(max_thrust=700.0, rtol=1e-12))
    coarse = CRITICAL.evaluate(points, CriticalOptions(max_thrust=1.0e12, thrust_step=1.0e11))
    assert reference["mechanism"].tolist() == [1, 2]
    assert coarse["mechanism"].tolist() == [1, 2]
    np.testing.assert_allclose(coarse["critical_thrust"], reference["critical_thrust"],
                               rtol=1e-8)


def test_divergence_closing_just_below_a_coalescence_is_found():
    # N = 5, Kθ = 0.1, ξG = 0.875: divergence 25.757 .. 97.523, coalescence at
    # 97.963.  Grid step 100: the bisection lands on the coalescence and the
    # end just below it had no slope (its forward step crosses the event), so
    # nothing predicted the dip: 97.96 "coalescence" was the critical thrust.
    reference = stability_intervals(5, np.array([0.1]), np.array([0.875]),
                                    np.linspace(0.0, 200.0, 801), rtol=1e-12)
    assert reference["mechanism"][0] == 2
    for samples in ([0.0, 100.0, 200.0], [0.0, 200.0]):
        coarse = stability_intervals(5, np.array([0.1]), np.array([0.875]),
                                     np.array(samples), rtol=1e-12)
        assert coarse["mechanism"][0] == 2
        np.testing.assert_allclose(coarse["unstable_lo"][0, :2],
                                   reference["unstable_lo"][0, :2], rtol=1e-10)
        np.testing.assert_allclose(coarse["unstable_hi"][0, :1],
                                   reference["unstable_hi"][0, :1], rtol=1e-10)


def test_one_step_holding_more_than_sixteen_changes():
    # N = 10, Kθ = 1, ξG = 0.875 holds 20+ changes below 2000; one grid step
    # separated only 16 of them, top down, and dropped the rest: the critical
    # thrust 25.658 came out NaN with status 0.
    kwargs = {"rtol": 1e-10, "max_events": 64, "max_intervals": 32}
    reference = stability_intervals(10, np.array([1.0]), np.array([0.875]),
                                    np.linspace(0.0, 2000.0, 4001), **kwargs)
    coarse = stability_intervals(10, np.array([1.0]), np.array([0.875]),
                                 np.array([0.0, 2000.0]), **kwargs)
    assert np.isfinite(reference["event_thrust"][0]).sum() > 16
    assert coarse["status"][0] == 0
    np.testing.assert_array_equal(coarse["event_kind"], reference["event_kind"])
    # located to 1e-10 relative in both runs
    np.testing.assert_allclose(coarse["event_thrust"], reference["event_thrust"], rtol=1e-9)
    assert coarse["critical_thrust"][0] == pytest.approx(25.658, abs=1e-3)


@pytest.mark.parametrize(("units", "symbol", "foreign"), [
    ("1", "Omega/omega_1", "Omega/(2 pi)"), ("Hz", "Omega/(2 pi)", "omega_1")])
def test_pulsating_chart_long_names_agree_with_their_units(units, symbol, foreign):
    # with a structure the chart's edges, loci and frequencies are in Hz; their
    # long_name said "lower edge Omega/omega_1 ..." beside units "Hz"
    from stabmap.models.beam_thrust.loci import Loci
    from stabmap.models.beam_thrust.pulsating import _chart_outputs, _IntervalTable

    table = _IntervalTable(np.full((1, 2), np.nan), np.full((1, 2), np.nan),
                           np.full((1, 2), -1, dtype=np.int16), np.zeros((1, 1)), 0)
    loci = Loci(["2*omega(1)"], np.ones((1, 1)), np.ones(1, dtype=np.int8))
    finalized = _chart_outputs("thrust", table, loci, np.ones((1, 3)), {}, units)
    frequency_valued = [d for d in finalized.descriptions if d.units == units
                        and d.name not in ("interval_locus", "locus_kind", "interval_failed")]
    assert {d.name for d in frequency_valued} == {
        "unstable_lo", "unstable_hi", "locus_frequency", "locus_width", "constant_frequency"}
    for description in frequency_valued:
        assert foreign not in description.long_name, (description.name, description.long_name)
        assert symbol in description.long_name or "omega_(i)" in description.long_name, (
            description.name, description.long_name)
