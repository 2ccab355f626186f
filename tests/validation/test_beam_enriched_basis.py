"""The shear-enriched Galerkin basis of beam-thrust against the independent reference.

The paper's basis {1, ξ, φ1..φN} has y'''(1) = 0 in every trial function, while with
control the exact solution has y'''(1) = T̄0 Kθ y'(ξG) (the gimbal force; see
``docs/models/beam_thrust_independent.md`` §3).  ``basis="shear-enriched"`` adds one
function ψ with ψ'''(1) ≠ 0 (``beam_thrust.shear_function``).  Against the collocation
reference of ``tests/validation/beam_collocation.py`` (its own error < 1e-8, shown in
``test_beal1965_independent.test_reference_is_converged``) we hold, at N = 5, 10, 20:

* with control: the zero crossing (Silverberg's 25.6381814), the Fig. 4a coalescence
  region 16.936004-21.252117 (Kθ = 1, ξG = 0) and the lowest four ω̄², each error below
  a tolerance of about 3x the value measured when this file was written, and far below
  the paper-faithful basis's error at the same N;
* without control: the same converged coalescence thrusts and spectra (ψ spoils nothing);
* the structure: ψ orthonormal to the rest of the basis, coordinates (q1..qN, qS, qB),
  the F block of the free-free modes unchanged, the pulsating analysis consistent.

The paper-faithful default is held bitwise by the existing tests (unchanged).
"""

from __future__ import annotations

import numpy as np
import pytest

from stabmap.models.beam_thrust import basis as bt_basis
from stabmap.models.beam_thrust import (
    constant,
    events,
    loci,
    matrices,
    parameters,
    point_stability,
    pulsating_options,
)
from stabmap.models.beam_thrust import intervals as bt_intervals
from stabmap.models.beam_thrust import spectrum as bt_spectrum
from stabmap.numerics.beam_modes import free_free_modes, gauss_legendre_unit
from tests.validation import beam_collocation as bc

ENRICHED = bt_basis.BASIS_SHEAR_ENRICHED
FREE = bt_basis.BASIS_FREE_FREE

SILVERBERG = 25.638181376802  # bc.silverberg_thrust(), closed form (Beal Eq. 23)
FIG4A_INTERVAL = (16.936003733774683, 21.252116553219093)  # Kθ = 1, ξG = 0, collocation
COALESCENCE = (109.68919195873782, 404.73303239571163, 881.0057999757361)  # Kθ = 0
CONTROL_POINTS = [(1.0, 0.0), (1.0, 0.2), (1.0, 0.5), (1.0, 0.8), (0.5, 0.5), (2.0, 0.8)]
SPECTRUM_CONTROL = [(20.0, 1.0, 0.5), (10.0, 2.0, 0.8), (20.0, 0.5, 0.2), (5.0, 1.0, 0.0)]
SPECTRUM_FREE = [(25.0, 0.0, 0.0), (50.0, 0.0, 0.0), (100.0, 0.0, 0.0)]
ORDERS = (5, 10, 20)


def intervals(modes: int, basis: str, gains: np.ndarray, stations: np.ndarray,
              max_thrust: float, step: float) -> dict[str, np.ndarray]:
    samples = np.linspace(0.0, max_thrust, int(round(max_thrust / step)) + 1)
    return bt_intervals.stability_intervals(modes, gains, stations, samples, rtol=1e-11,
                                  max_intervals=4, max_events=8, basis=basis)


def ordered(values: np.ndarray) -> np.ndarray:
    return values[np.lexsort((values.imag, values.real))]


def vibratory(modes: int, thrust: float, gain: float, station: float, basis: str
              ) -> np.ndarray:
    """The lowest four vibratory ω̄² of the constant-thrust spectrum."""
    spectrum = bt_spectrum.constant_thrust_spectrum(modes, [thrust], [gain], [station], basis=basis)
    return ordered(spectrum.values[0][spectrum.vibratory[0]])[:4]


def scaled_error(values: np.ndarray, reference: np.ndarray) -> float:
    """Largest |Δω̄²| / max(|ω̄²|, 1), as in test_beal1965_independent."""
    values, reference = ordered(values), ordered(reference)
    return float(np.max(np.abs(values - reference) / np.maximum(np.abs(reference), 1.0)))


# ----------------------------------------------------------------------------------------
# Structure


@pytest.mark.parametrize("modes", [1, 5, 20, parameters.MAX_MODES])
def test_shear_function_is_orthonormal_and_carries_end_shear(modes: int) -> None:
    nodes, weights = gauss_legendre_unit(bt_basis._quadrature_order(modes))
    psi = bt_basis.shear_function(modes, nodes)
    others = np.column_stack([np.ones_like(nodes), nodes, free_free_modes(modes, nodes)])
    # orthogonal to 1, ξ and every φk, unit norm, to rounding amplified by the
    # cancellation in ψ ∝ p − Pp: ‖p − Pp‖ falls from 5e-4 (N = 1) to 1.8e-8 (N = 40);
    # measured at N = 40: 8.5e-11 (orthogonality), 4e-12 (norm)
    assert np.abs(others.T @ (weights * psi)).max() < 1e-9
    assert weights @ psi**2 == pytest.approx(1.0, rel=1e-10)
    # free ends: ψ''(0) = ψ'''(0) = ψ''(1) = 0 (the φk meet them, p does exactly);
    # ψ'''(1) ≠ 0 is the point of it
    ends = np.array([0.0, 1.0])
    second, third = bt_basis.shear_function(modes, ends, 2), bt_basis.shear_function(modes, ends, 3)
    scale = abs(third[1])
    assert scale > 1.0
    assert max(abs(second[0]), abs(second[1]), abs(third[0])) < 1e-9 * scale


@pytest.mark.parametrize("modes", [1, 2, 4, 10])
@pytest.mark.parametrize("derivative", [0, 1])
def test_shear_function_at_a_station_does_not_depend_on_the_others(modes: int,
                                                                  derivative: int) -> None:
    """Pointwise, bit for bit: a sweep's chunk holds the distinct sensor stations
    of its points, so ψ at a station must not depend on how many others the call
    has (with BLAS's gemv it did, and configs/beal_fig4_converged.yaml changed in
    round-off with the chunk size; under OPENBLAS_CORETYPE=Sandybridge too)."""
    xi = np.random.default_rng(1).uniform(0.0, 1.0, 90)
    together = bt_basis.shear_function(modes, xi, derivative)
    for pick in (slice(0, 1), slice(3, 7), slice(0, 90, 11), slice(None, None, -1)):
        np.testing.assert_array_equal(bt_basis.shear_function(modes, xi[pick], derivative),
                                      together[pick])


def test_coordinates_and_shapes() -> None:
    assert bt_basis.coordinate_names(3, ENRICHED) == ["q1", "q2", "q3", "qS", "qB"]
    assert bt_basis.rigid_coordinate_index(3, ENRICHED) == 4
    assert bt_basis.coordinate_count(3, ENRICHED) == 5
    assert bt_basis.coordinate_names(3) == ["q1", "q2", "q3", "qB"]  # default unchanged
    t, k, x = np.array([8.0, 20.0]), np.array([1.0, 0.0]), np.array([0.5, 0.2])
    f = matrices.constant_thrust_matrix(3, t, k, x, basis=ENRICHED)
    g = matrices.pulsating_thrust_matrix(3, t, k, x, np.array([0.1, 0.0]), basis=ENRICHED)
    assert f.shape == g.shape == (2, 5, 5)
    with pytest.raises(ValueError, match="basis"):
        matrices.constant_thrust_matrix(3, t, k, x, basis="chebyshev")


def test_free_free_block_of_f_is_unchanged() -> None:
    """ψ is orthonormal to the φk, so the φ-φ block of F = M⁻¹K is the paper's: the
    enriched F only borders it with the q_S row and column."""
    t, k, x = np.array([5.0, 30.0, 80.0]), np.array([0.0, 1.0, 2.0]), np.array([0.0, 0.5, 0.8])
    for modes in (2, 10):
        free = matrices.constant_thrust_matrix(modes, t, k, x)
        enriched = matrices.constant_thrust_matrix(modes, t, k, x, basis=ENRICHED)
        keep = np.r_[0:modes, modes + 1]  # drop q_S
        # rounding: the mass matrix's ψ-φ entries are ~1e-13 instead of 0 and M⁻¹ meets
        # the q_S column (up to 7e3 at N = 10); measured 3.5e-11 absolute, entries ~10
        np.testing.assert_allclose(enriched[:, keep[:, None], keep], free, rtol=0,
                                   atol=1e-9 * np.abs(free).max())


def test_rigid_rotation_is_exact_without_control() -> None:
    """Kθ = 0: the q_B column of F vanishes (F·e_B = T̄0 M⁻¹ ∫b = T̄0 e_A, dropped)."""
    f = matrices.constant_thrust_matrix(10, np.array([50.0]), np.array([0.0]), np.array([0.5]),
                                  basis=ENRICHED)[0]
    assert np.abs(f[:, -1]).max() < 1e-12 * np.abs(f).max()
    spectrum = bt_spectrum.constant_thrust_spectrum(10, [50.0], [0.0], [0.5], basis=ENRICHED)
    assert spectrum.vibratory.sum() == 11 and np.count_nonzero(spectrum.values == 0) == 1
    # with control the rigid rotation root is 6 T̄0 Kθ/λ1⁴ at small thrust (Beal's F_BB)
    small = bt_spectrum.constant_thrust_spectrum(
        10, [1e-4], [1.0], [0.5], basis=ENRICHED).values[0, 0]
    assert small.real == pytest.approx(6e-4 / parameters.LAMBDA1_4, rel=1e-4)


# ----------------------------------------------------------------------------------------
# With control: fast convergence


@pytest.fixture(scope="module")
def control_scans() -> dict[tuple[str, int], dict[str, np.ndarray]]:
    gains, stations = (np.array(v) for v in zip(*CONTROL_POINTS, strict=True))
    return {(basis, n): intervals(n, basis, gains, stations, 30.0, 0.25)
            for basis in (FREE, ENRICHED) for n in ORDERS}


# Measured relative error of the zero crossing at N = 5/10/20: enriched 1.5e-7 / 4.9e-10 /
# 2.1e-11, free-free 4.6e-3 / 7.8e-4 / 1.1e-4.  Tolerances 3x the enriched values; at
# N = 20 the floor is the located thrust's own accuracy (rtol 1e-11 plus eigenvalue
# rounding), so 1e-10.
CROSSING_TOL = {5: 5e-7, 10: 1.5e-9, 20: 1e-10}


def test_zero_crossing_converges_fast(control_scans: dict) -> None:
    for n in ORDERS:
        errors = {}
        for basis in (FREE, ENRICHED):
            out = control_scans[basis, n]
            kinds, thrusts = out["event_kind"], out["event_thrust"]
            crossing = np.array([thrusts[r][np.flatnonzero(kinds[r] == 2)[0]]
                                 for r in range(len(CONTROL_POINTS))])
            errors[basis] = float(np.max(np.abs(crossing - SILVERBERG)) / SILVERBERG)
        assert errors[ENRICHED] < CROSSING_TOL[n], (n, errors)
        # measured ratio 3e4 / 1.6e6 / 5e6: "far below" = at least 1000x
        assert errors[ENRICHED] < 1e-3 * errors[FREE], (n, errors)
    assert bc.silverberg_thrust() == pytest.approx(SILVERBERG, rel=1e-12)


# Fig. 4a region ends (max of both relative errors) at N = 5/10/20: enriched 1.2e-5 /
# 5.0e-6 / 1.6e-7, free-free 7.8e-2 / 2.3e-2 / 7.1e-3; tolerances 3x the enriched values.
FIG4A_TOL = {5: 4e-5, 10: 1.5e-5, 20: 5e-7}


def test_fig4a_region_converges_fast(control_scans: dict) -> None:
    lo_ref, hi_ref = FIG4A_INTERVAL
    for n in ORDERS:
        errors = {}
        for basis in (FREE, ENRICHED):
            out = control_scans[basis, n]
            # ξG = 0: opens and closes by coalescence, then the frequency through zero
            assert out["onset_mechanism"][0][:2].tolist() == [events.MECHANISM_COALESCENCE,
                                                              events.MECHANISM_DIVERGENCE]
            assert out["end_mechanism"][0][0] == events.MECHANISM_COALESCENCE
            lo, hi = out["unstable_lo"][0][0], out["unstable_hi"][0][0]
            errors[basis] = max(abs(lo - lo_ref) / lo_ref, abs(hi - hi_ref) / hi_ref)
        assert errors[ENRICHED] < FIG4A_TOL[n], (n, errors)
        # measured ratio 6e3 / 4.6e3 / 4.4e4: at least 1000x
        assert errors[ENRICHED] < 1e-3 * errors[FREE], (n, errors)
        # the other sensor stations and gains: stable up to the zero crossing (N >= 5)
        enriched = control_scans[ENRICHED, n]
        assert (enriched["mechanism"][1:] == events.MECHANISM_DIVERGENCE).all()


# Largest scaled error of the lowest four ω̄² over SPECTRUM_CONTROL at N = 5/10/20:
# enriched 5.2e-5 / 2.2e-6 / 1.2e-7, free-free 6.7e-3 / 2.4e-3 / 6.1e-4; tolerances 3x.
SPECTRUM_TOL = {5: 1.6e-4, 10: 7e-6, 20: 4e-7}


def test_controlled_spectrum_converges_fast() -> None:
    references = [bc.bending_omega2(40, *point, count=4) for point in SPECTRUM_CONTROL]
    for n in ORDERS:
        errors = {basis: max(scaled_error(vibratory(n, *point, basis), reference)
                             for point, reference in zip(SPECTRUM_CONTROL, references,
                                                         strict=True))
                  for basis in (FREE, ENRICHED)}
        assert errors[ENRICHED] < SPECTRUM_TOL[n], (n, errors)
        # measured ratio 130 / 1060 / 5100: at least 50x (N = 5 is the closest)
        assert errors[ENRICHED] < errors[FREE] / 50.0, (n, errors)
    # N = 5 enriched beats the paper-faithful basis at its largest N = 40 (1.6e-4)
    worst_free_40 = max(scaled_error(vibratory(parameters.MAX_MODES, *point, FREE), reference)
                        for point, reference in zip(SPECTRUM_CONTROL, references, strict=True))
    assert SPECTRUM_TOL[5] <= worst_free_40


# ----------------------------------------------------------------------------------------
# Without control: the same converged values


# Kθ = 0 coalescence thrusts, relative error at N = 10/20/40: enriched 3.5e-5/1.6e-6/6.1e-8
# (1st/2nd), 4.3e-4/2.1e-5/8.2e-7 (3rd/4th), 1.4e-3/9.8e-5/3.9e-6 (5th/6th); free-free
# 3.5x larger each (the same order ~4.5, one trial function more).  Tolerance 2x the
# enriched N = 40 value; the order test shows the limit is the reference's.
KZERO_TOL = (1.5e-7, 2e-6, 8e-6)


def test_coalescence_thrusts_without_control_unchanged() -> None:
    values = {}
    for basis in (FREE, ENRICHED):
        for n in (10, 20, parameters.MAX_MODES):
            out = intervals(n, basis, np.array([0.0]), np.array([0.0]), 900.0, 2.0)
            kinds = out["event_kind"][0]
            assert np.all(kinds[kinds != 0] == 1)  # every event below 900 a coalescence
            values[basis, n] = out["event_thrust"][0][kinds == 1][:3]
    for index, reference in enumerate(COALESCENCE):
        v10, v20, v40 = (values[ENRICHED, n][index] for n in (10, 20, parameters.MAX_MODES))
        assert v40 == pytest.approx(reference, rel=KZERO_TOL[index])
        assert np.log2((v10 - v20) / (v20 - v40)) > 3.5  # algebraic, towards the reference
        for n in (10, 20, parameters.MAX_MODES):  # ψ never makes a value worse
            assert (abs(values[ENRICHED, n][index] - reference)
                    <= abs(values[FREE, n][index] - reference))


# Kθ = 0 spectra, largest scaled error at N = 20 / 40: enriched 6.3e-6 / 2.4e-7, free-free
# 2.5e-5 / 9.4e-7 (test_beal1965_independent holds the latter to 2e-6); tolerance 2x.
def test_spectrum_without_control_unchanged() -> None:
    for point in SPECTRUM_FREE:
        reference = bc.bending_omega2(40, *point, count=4)
        errors = {(basis, n): scaled_error(vibratory(n, *point, basis), reference)
                  for basis in (FREE, ENRICHED) for n in (20, parameters.MAX_MODES)}
        assert errors[ENRICHED, parameters.MAX_MODES] < 5e-7, point
        assert errors[ENRICHED, parameters.MAX_MODES] < errors[ENRICHED, 20], point
        assert errors[ENRICHED, 20] <= errors[FREE, 20], point


# ----------------------------------------------------------------------------------------
# Analyses with the enriched basis


def test_constant_analysis_mode_dimension() -> None:
    fixed = {p.name: p.default for p in constant.CONSTANT.parameters}
    fixed.update(modes=4, basis=ENRICHED, control_gain=1.0, sensor_station=0.0)
    [coordinate] = constant.CONSTANT.coordinates(fixed, {}, None)
    assert coordinate.values.size == parameters.MAX_MODES + 2
    thrust = np.linspace(0.0, 30.0, 121)
    points = {name: np.full(thrust.size, value) for name, value in fixed.items()
              if name != "basis"}
    points.update(thrust=thrust, basis=ENRICHED)
    out = constant.CONSTANT.evaluate(points, None)
    assert out["omega_sq_real"].shape == (thrust.size, parameters.MAX_MODES + 2)
    assert np.isfinite(out["omega_sq_real"][:, :6]).all()
    assert np.isnan(out["omega_sq_real"][:, 6:]).all()
    grid = {name: value for name, value in out.items()}
    final = constant.CONSTANT.finalize({"thrust": thrust}, fixed, None, grid, None)
    assert final.variables["omega_sq_real"].shape == (thrust.size, 6)
    # the located critical thrust: the Fig. 4a coalescence onset; N = 4 enriched is
    # measured 3.4e-4 above the reference (free-free N = 4: 7.6 % below)
    assert final.variables["critical_thrust"] == pytest.approx(FIG4A_INTERVAL[0], rel=1e-3)


def test_pulsating_small_gamma_multipliers_match_constant_frequencies() -> None:
    """γ → 0: Z_j = cos(2π ω̄_j/Ω̄) with ω̄_j the constant-thrust frequencies (m = N + 2)."""
    modes, n = 5, 4
    thrust = np.array([8.0, 20.0, 8.0, 20.0])
    gain, station = np.ones(n), np.full(n, 0.5)
    omega = np.array([1.3, 1.3, 3.7, 0.9])
    solver = pulsating_options.PulsatingOptions(minimum_steps=64, steps_per_radian=4.0)
    mean = matrices.constant_thrust_matrix(modes, thrust, gain, station, basis=ENRICHED)
    amplitude = 1e-9 * matrices.pulsating_thrust_matrix(modes, thrust, gain, station,
                                                  np.zeros(n), basis=ENRICHED)
    result = point_stability.METHODS["floquet"](mean, amplitude, omega, solver)
    frequencies = loci.constant_thrust_frequencies(modes, thrust, gain, station, basis=ENRICHED)
    assert frequencies.shape == (n, modes + 2) and np.isfinite(frequencies).all()
    expected = np.sort(np.cos(2.0 * np.pi * frequencies / omega[:, None]), axis=1)
    # γ = 1e-9 shifts Z by O(γ) ~ 1e-9; the integrator's error estimate is below 1e-7
    np.testing.assert_allclose(np.sort(result.z.real, axis=1), expected, rtol=0, atol=1e-6)
    assert np.abs(result.z.imag).max() < 1e-6
    # the analysis itself runs with the basis: stable at γ → 0 away from the tongues
    points = {p.name: np.full(n, p.default) for p in parameters.PARAMETERS if p.name != "basis"}
    points.update(modes=np.full(n, modes), thrust=thrust, control_gain=gain,
                  sensor_station=station, forcing_frequency=omega,
                  thrust_ratio=np.full(n, 1e-9), basis=ENRICHED)
    out = point_stability.evaluate_points(points, solver)
    assert (out["status"] == 0).all()
    assert loci.frequency_names(modes, ENRICHED) == ["B", "1", "2", "3", "4", "5", "6"]
