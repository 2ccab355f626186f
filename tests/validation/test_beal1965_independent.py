"""Independent cross-check of the beam-thrust Galerkin model (Beal 1965).

Reference: ``tests/validation/beam_collocation.py``. It solves the boundary-value problem
derived in ``docs/models/beam_thrust_independent.md`` by Chebyshev collocation, with a
power-series determinant and a closed-form Bessel root as further checks. It never uses
free-free beam modes. Against it we hold the package's converged Galerkin results: the
``CRITICAL`` and ``CONSTANT`` analyses and the F and G matrix functions.

There are two tolerances, and every one below is one of these two quantities:

* The reference's own error. Collocation degree 32 and 40, and the series/closed-form
  values, agree to < 1e-8 relative (``test_reference_is_converged``).
* The Galerkin model's truncation error at N modes. It was measured against the
  reference, for N = 8 ... 40, when this file was written:
  - Without control (Kθ = 0) it decays like N^-4.2 ... N^-4.7.
  - With control (Kθ > 0) it decays only like N^-1.5 ... N^-2.8. Every trial function has
    y'''(1) = 0, but the exact solution has y'''(1) = T̄0 Kθ y'(ξG) (the gimbal force).
    This is a property of the paper's method, not an implementation error, and it is why
    the with-control tolerances are loose.

Each with-control test therefore also checks that the error **decreases** with N. A
Galerkin model converging to a different limit would fail there even when it sits
inside the tolerance.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from stabmap.models.beam_thrust import constant as bt_constant
from stabmap.models.beam_thrust import critical as bt_critical
from stabmap.models.beam_thrust import events, matrices, parameters
from tests.validation import beam_collocation as bc

# Reference values. Collocation degree 40; checked against the power series and the closed
# form in test_reference_is_converged.
SILVERBERG = bc.silverberg_thrust()               # 25.638181376802 (paper prints 25.67)
COALESCENCE = {                                     # Kθ = 0: (thrust, ω̄² at coalescence)
    "1st/2nd": (109.68919195873782, 1.0635576199),  # paper 109.9 (N = 5)
    "3rd/4th": (404.73303239571163, 4.9254734186),  # paper ≈405 (N = 8)
    "5th/6th": (881.0057999757361, 12.222431391),   # paper ≈870 (N = 8, Fig. 3)
}
FIG4A_INTERVAL = (16.936003733774683, 21.252116553219093)  # Kθ = 1, ξG = 0
FIG4B_GAIN_THRESHOLD = 1.0443986414729287  # ξG = 0.2: coalescence only for Kθ above this

N_MAX = parameters.MAX_MODES  # 40


def critical(modes: int, gains: list[float], stations: list[float], max_thrust: float,
             step: float) -> dict[str, np.ndarray]:
    """The package's ``critical`` analysis at the given points."""
    n = len(gains)
    points: dict[str, np.ndarray] = {p.name: np.full(n, p.default, dtype=float)
                                     for p in parameters.PARAMETERS if p.kind is not object}
    points["modes"] = np.full(n, modes, dtype=int)
    points["control_gain"] = np.asarray(gains, dtype=float)
    points["sensor_station"] = np.asarray(stations, dtype=float)
    options = bt_critical.CriticalOptions(max_thrust=max_thrust, thrust_step=step, rtol=1e-11,
                                 max_intervals=4, max_events=8)
    return bt_critical.CRITICAL.evaluate(points, options)


def constant(modes: int, thrust: float, gain: float, station: float) -> np.ndarray:
    """The package's ``constant`` analysis: ω̄² of the vibratory modes at one point."""
    points: dict[str, np.ndarray] = {p.name: np.full(1, p.default, dtype=float)
                                     for p in parameters.PARAMETERS if p.kind is not object}
    points.update(modes=np.array([modes]), thrust=np.array([thrust]),
                  control_gain=np.array([gain]), sensor_station=np.array([station]))
    out = bt_constant.CONSTANT.evaluate(points, None)
    values = (out["omega_sq_real"] + 1j * out["omega_sq_imag"])[0, : modes + 1]
    if gain * thrust == 0.0:  # the rigid rotation, an exact zero of F, is not vibratory
        values = values[np.abs(values) > 0.0]
    return ordered(values)


def first_event(out: dict[str, np.ndarray], row: int, kind: int) -> float:
    kinds = out["event_kind"][row]
    return float(out["event_thrust"][row][np.flatnonzero(kinds == kind)[0]])


def ordered(values: np.ndarray) -> np.ndarray:
    """By real, then imaginary part (conjugate pairs have identical real parts)."""
    return values[np.lexsort((values.imag, values.real))]


def scaled_error(values: np.ndarray, reference: np.ndarray) -> float:
    """Largest |Δω̄²| / max(|ω̄²|, 1): relative above 1, absolute below."""
    values, reference = ordered(values), ordered(reference)
    return float(np.max(np.abs(values - reference) / np.maximum(np.abs(reference), 1.0)))


# ----------------------------------------------------------------------------------------
# The reference itself


def test_reference_is_converged() -> None:
    """Collocation (degrees 32-48), power series and closed form agree to 1e-8."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # fsolve's "xtol too small"
        for (thrust, omega2), pair, bracket in zip(
                COALESCENCE.values(), [(0, 1), (2, 3), (4, 5)],
                [(100.0, 120.0), (380.0, 420.0), (840.0, 900.0)], strict=True):
            for n in (40, 48):  # degree 32 is still 3e-8 off for the 5th/6th pair
                assert bc.coalescence_thrust(n, pair, bracket) == pytest.approx(thrust, rel=1e-8)
            t_series, w_series = bc.series_coalescence(thrust, omega2)
            assert t_series == pytest.approx(thrust, rel=1e-9)
            assert w_series == pytest.approx(omega2, rel=1e-8)
    assert SILVERBERG == pytest.approx(25.638181376802, rel=1e-12)
    for gain, station in [(0.25, 0.0), (1.0, 0.2), (1.0, 0.5), (4.0, 0.8)]:
        for n in (32, 40):
            assert bc.zero_crossing_thrust(n, gain, station) == pytest.approx(SILVERBERG,
                                                                              rel=1e-9)
    lo, hi = FIG4A_INTERVAL
    assert bc.coalescence_thrust(32, (0, 1), (15.0, 19.0), 1.0, 0.0) == pytest.approx(lo,
                                                                                     rel=1e-9)
    assert bc.coalescence_thrust(32, (0, 1), (19.0, 23.0), 1.0, 0.0) == pytest.approx(hi,
                                                                                     rel=1e-9)
    # the y form (translation included) and the w form give the same non-zero spectrum
    for thrust, gain, station in [(50.0, 0.0, 0.0), (20.0, 1.0, 0.5), (10.0, 2.0, 0.8)]:
        y = bc.omega2(40, thrust, gain, station, form="y", count=8)
        w = bc.omega2(40, thrust, gain, station, form="w", count=8)
        y, w = y[np.abs(y) > 1e-4][:4], w[np.abs(w) > 1e-4][:4]
        assert y == pytest.approx(w, rel=1e-7)


# ----------------------------------------------------------------------------------------
# (1)-(2) no control: coalescence thrusts

# Measured Galerkin relative error at N = 10/20/40: 1.2e-4/6.0e-6/2.4e-7 (1st/2nd),
# 1.4e-3/7.6e-5/3.1e-6 (3rd/4th), 5.1e-3/3.4e-4/1.4e-5 (5th/6th); tolerance = 2x the
# N = 40 value.  Richardson limit from N = 10, 20, 40 (fitted order): 6.7e-8, 1.1e-6, 9.4e-6.
KZERO_TOL = {"1st/2nd": (5e-7, 3e-7), "3rd/4th": (7e-6, 3e-6), "5th/6th": (3e-5, 3e-5)}


@pytest.fixture(scope="module")
def kzero_scans() -> dict[int, dict[str, np.ndarray]]:
    return {n: critical(n, [0.0], [0.0], 900.0, 2.0) for n in (10, 20, N_MAX)}


@pytest.mark.parametrize("index,name", list(enumerate(COALESCENCE)))
def test_coalescence_thrusts_without_control(kzero_scans: dict, index: int, name: str) -> None:
    reference, omega2 = COALESCENCE[name]
    tol_raw, tol_extrapolated = KZERO_TOL[name]
    values = {}
    for n, out in kzero_scans.items():
        kinds = out["event_kind"][0]
        onsets = out["event_thrust"][0][kinds == 1]  # every event below 900 is a coalescence
        assert np.all(kinds[kinds != 0] == 1)
        values[n] = float(onsets[index])
    v10, v20, v40 = values[10], values[20], values[N_MAX]
    assert v40 == pytest.approx(reference, rel=tol_raw)
    order = np.log2((v10 - v20) / (v20 - v40))
    assert order > 3.5  # algebraic convergence towards the reference, not to another limit
    limit = v40 - (v20 - v40) / (2.0**order - 1.0)
    assert limit == pytest.approx(reference, rel=tol_extrapolated)
    if index == 0:
        out = kzero_scans[N_MAX]
        assert out["mechanism"][0] == events.MECHANISM_COALESCENCE
        assert out["critical_thrust"][0] == pytest.approx(reference, rel=tol_raw)
        # ω̄² of the coalescing pair: Galerkin N = 40 vs reference, measured 3.6e-7
        assert out["critical_omega_sq"][0] == pytest.approx(omega2, rel=1e-6)


# ----------------------------------------------------------------------------------------
# (3) with control: the lowest frequency through zero at Silverberg's thrust

# Measured Galerkin relative error at N = 10/20/40: 7.6e-4/1.1e-4/1.5e-5 (order ≈ 2.8);
# tolerance 2x the N = 40 value.
CROSSING_TOL = 3e-5
CONTROL_POINTS = [(1.0, 0.0), (1.0, 0.2), (1.0, 0.5), (1.0, 0.8), (0.5, 0.5), (2.0, 0.8)]


@pytest.fixture(scope="module")
def control_scans() -> dict[int, dict[str, np.ndarray]]:
    gains, stations = zip(*CONTROL_POINTS, strict=True)
    return {n: critical(n, list(gains), list(stations), 30.0, 0.25) for n in (10, 20, N_MAX)}


def test_zero_crossing_with_control(control_scans: dict) -> None:
    crossings = {n: np.array([first_event(out, row, 2) for row in range(len(CONTROL_POINTS))])
                 for n, out in control_scans.items()}
    # exact in the continuum (§4 of the doc) and preserved by the Galerkin projection:
    # the spread over (Kθ, ξG) is measured at 4e-9 (eigenvalue/bisection noise)
    for values in crossings.values():
        assert np.ptp(values) < 1e-7
    errors = {n: abs(values[0] - SILVERBERG) / SILVERBERG for n, values in crossings.items()}
    assert errors[N_MAX] < CROSSING_TOL
    assert errors[10] > errors[20] > errors[N_MAX]
    assert errors[20] / errors[N_MAX] > 4.0  # order > 2 between N = 20 and 40
    # the reference agrees for every (Kθ, ξG), to its own 1e-9
    for gain, station in CONTROL_POINTS:
        assert bc.zero_crossing_thrust(32, gain, station) == pytest.approx(SILVERBERG, rel=1e-9)


# ----------------------------------------------------------------------------------------
# (4) Fig. 4, Kθ = 1, ξG in {0, 0.2, 0.5, 0.8}

# Interval ends: Galerkin error 2.3e-2/7.2e-3/2.0e-3 (onset) and 2.0e-2/5.9e-3/1.6e-3 (end)
# at N = 10/20/40, order ≈ 1.6 (the gimbal force in a y'''(1) = 0 basis); tolerance 4e-3.
FIG4_INTERVAL_TOL = 4e-3


def test_fig4_coalescence_region_only_for_nose_sensor(control_scans: dict) -> None:
    lo_ref, hi_ref = FIG4A_INTERVAL
    errors = []
    for n, out in control_scans.items():
        # ξG = 0: a flutter region that opens and closes by coalescence, then divergence
        assert out["onset_mechanism"][0][:2].tolist() == [events.MECHANISM_COALESCENCE,
                                                          events.MECHANISM_DIVERGENCE]
        assert out["end_mechanism"][0][0] == events.MECHANISM_COALESCENCE
        lo, hi = out["unstable_lo"][0][0], out["unstable_hi"][0][0]
        errors.append(max(abs(lo - lo_ref) / lo_ref, abs(hi - hi_ref) / hi_ref))
        if n >= 20:
            # ξG = 0.2, 0.5, 0.8 (and the other gains): stable up to the zero crossing
            for row in range(1, len(CONTROL_POINTS)):
                assert out["mechanism"][row] == events.MECHANISM_DIVERGENCE
                assert out["critical_thrust"][row] == pytest.approx(SILVERBERG, rel=1e-3)
    assert errors[-1] < FIG4_INTERVAL_TOL
    assert errors[0] > errors[1] > errors[2]
    # the reference agrees: a complex pair only for ξG = 0 below the crossing
    for station, expect_complex in [(0.0, True), (0.2, False), (0.5, False), (0.8, False)]:
        found = any(np.abs(bc.bending_omega2(32, t, 1.0, station, count=4).imag).max() > 1e-9
                    for t in np.arange(0.25, 25.6, 0.25))
        assert found == expect_complex


def test_fig4b_region_is_a_two_mode_artefact() -> None:
    """The paper (N = 2) reports a flutter region for Kθ = 1 at ξG = 0.2. That region
    exists for N <= 4 Galerkin, but not for N >= 5, and not in the reference: there the
    region needs Kθ > 1.0444."""
    by_n = {n: critical(n, [1.0], [0.2], 30.0, 0.25) for n in (2, 5, N_MAX)}
    assert by_n[2]["mechanism"][0] == events.MECHANISM_COALESCENCE      # paper's curve b
    assert by_n[2]["unstable_hi"][0][0] < SILVERBERG                # it closes again
    for n in (5, N_MAX):
        assert by_n[n]["mechanism"][0] == events.MECHANISM_DIVERGENCE
    def closest(gain: float) -> float:  # min over thrust of (ω̄a² − ω̄b²)², < 0 if complex
        return float(minimize_scalar(lambda t: bc.pair_discriminant(t, 32, (0, 1), gain, 0.2),
                                     bounds=(15.0, 24.0), method="bounded",
                                     options={"xatol": 1e-9}).fun)

    assert closest(1.0) > 0.015  # 0.0192 at T̄0 ≈ 19.33: the two roots stay 0.138 apart
    assert closest(FIG4B_GAIN_THRESHOLD * 0.999) > 0.0
    assert closest(FIG4B_GAIN_THRESHOLD * 1.001) < 0.0


# ----------------------------------------------------------------------------------------
# Spectra: CONSTANT analysis and the G matrix (frozen time)

# Largest scaled ω̄² error (see scaled_error) of the lowest four vibratory roots, measured
# at N = 20 / 40: Kθ = 0 up to 2.4e-5 / 9.4e-7 (tolerance 2e-6), Kθ > 0 up to 6.1e-4 /
# 1.6e-4 (tolerance 3.5e-4): 2x the N = 40 value, the reference's own error being < 1e-8.
SPECTRUM_POINTS = [(25.0, 0.0, 0.0, 2e-6), (50.0, 0.0, 0.0, 2e-6), (100.0, 0.0, 0.0, 2e-6),
                   (20.0, 1.0, 0.5, 3.5e-4), (10.0, 2.0, 0.8, 3.5e-4),
                   (20.0, 0.5, 0.2, 3.5e-4), (5.0, 1.0, 0.0, 3.5e-4)]


@pytest.mark.parametrize("thrust,gain,station,tol", SPECTRUM_POINTS)
def test_constant_spectrum(thrust: float, gain: float, station: float, tol: float) -> None:
    reference = bc.bending_omega2(40, thrust, gain, station, count=4)
    errors = {n: scaled_error(constant(n, thrust, gain, station)[:4], reference)
              for n in (20, N_MAX)}
    assert errors[N_MAX] < tol
    assert errors[N_MAX] < errors[20]


# Frozen time, γ cos Ω̄τ = c: eig(F + c G) must be the spectrum of the beam under
# P = T̄0 (ξ + c Φ), end thrust T̄0 (1 + c), gimbal force T̄0 (1 + c) Kθ y'(ξG).
# Scaled error measured at N = 40: Kθ = 0 ≤ 1.9e-7 (tolerance 5e-7); Kθ = 1, ξG = 0.5
# ≤ 2.5e-4 (tolerance 5e-4), falling from N = 20 like the constant-thrust spectrum.
FROZEN = [(0.3, 0.0), (-0.3, 0.25), (0.3, 0.5), (0.2, 1.3), (0.1, 2.5)]


@pytest.mark.parametrize("thrust,gain,station,tol", [(50.0, 0.0, 0.0, 5e-7),
                                                     (20.0, 1.0, 0.5, 5e-4)])
def test_pulsating_matrix_frozen_time(thrust: float, gain: float, station: float,
                                      tol: float) -> None:
    for c, sigma in FROZEN:
        axial = bc.frozen_pulsating_axial(c, sigma)
        reference = bc.omega2(40, thrust, gain, station, axial=axial, count=5)
        errors = []
        for n in (20, N_MAX):
            t, k, x = np.array([thrust]), np.array([gain]), np.array([station])
            f = matrices.constant_thrust_matrix(n, t, k, x)[0]
            g = matrices.pulsating_thrust_matrix(n, t, k, x, np.array([sigma]))[0]
            values = ordered(np.linalg.eigvals(f + c * g))[:5]
            errors.append(scaled_error(values, reference))
        assert errors[1] < tol, (c, sigma)
        assert errors[1] < errors[0], (c, sigma)
