"""Unit tests of the wing-rock model: expansion, exact system, MTS, measures, interface."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pydantic
import pytest

from stabmap.models.wing_rock import amplitude as wr_amplitude
from stabmap.models.wing_rock import cubic, cycles, equations, mts, parameters, simulation
from stabmap.models.wing_rock.aero import PRESETS, AeroModel, resolve_aero
from stabmap.numerics.polynomial_expansion import Polynomial, inverse_one_plus

UNIFORM = PRESETS["appendix-b-uniform"]
DIMENSIONAL = PRESETS["appendix-b-dimensional"]
VEHICLE = equations.Vehicle()
ALPHA0 = np.radians(np.array([22.0, 27.0, 31.0, 36.0, 40.0]))


# ---------------------------------------------------------------- polynomial expansion


def test_inverse_one_plus_is_exact_to_the_truncation_degree():
    x = Polynomial.variable(2, 0, np.array([1.0, 2.0]), max_degree=5)
    y = Polynomial.variable(2, 1, 1.0, max_degree=5)
    u = x * x * 0.3 - x * y
    product = (1.0 + u) * inverse_one_plus(u)
    # every term of degree 1..5 cancels exactly (exact rational arithmetic in floats)
    for exponent, value in product.terms.items():
        expected = 1.0 if sum(exponent) == 0 else 0.0
        np.testing.assert_allclose(value, expected, atol=1e-14)


def test_inverse_one_plus_rejects_a_constant_term():
    with pytest.raises(ValueError, match="vanish"):
        inverse_one_plus(Polynomial.constant(1, 0.5))


# ---------------------------------------------------------------- Eq. (16) vs exact EOM


def _truncated_rhs(model: cubic.CubicModel, x: np.ndarray) -> np.ndarray:
    phi, phi_dot, theta, theta_dot = x
    roll = -model.omega_sq * phi + model.roll_damping * phi_dot
    pitch = -model.pitch_frequency_sq * theta + model.pitch_damping * theta_dot
    for c, e in zip(model.roll, equations.ROLL_MONOMIALS, strict=True):
        roll = roll + c * np.prod([x[i] ** e[i] for i in range(4)], axis=0)
    for d, e in zip(model.pitch, equations.PITCH_MONOMIALS, strict=True):
        pitch = pitch + d * np.prod([x[i] ** e[i] for i in range(4)], axis=0)
    return np.stack([roll, pitch])


@pytest.mark.parametrize("aero", [UNIFORM, DIMENSIONAL], ids=["uniform", "dimensional"])
def test_cubic_model_is_the_third_order_taylor_expansion_of_the_exact_eom(aero):
    """Route 2 for Eq. (16): the truncation error of the expansion is O(|x|^4).

    With the exact right-hand side (2x2 solve) as reference, halving the state
    scale must divide the error by ~16 (degree-4 remainder), which would fail
    for any wrong coefficient of degree <= 3 (error O(h^k), k <= 3).
    """
    model = cubic.cubic_model(aero, VEHICLE, ALPHA0)
    system = equations.exact_system(aero, VEHICLE, ALPHA0)
    direction = np.array([0.8, -2.5, 0.3, 1.1])[:, None] * np.ones(ALPHA0.size)
    errors = []
    for scale in (0.02, 0.01, 0.005):
        x = scale * direction
        exact = system.derivative(x)[[1, 3]]
        # the asymmetric C_m term 0.4 beta q (phi theta_dot in pitch) has no slot in
        # Eq. (16): it is O(|x|^2) and removed here from the exact side
        exact = exact - _unlisted_terms(aero, x)
        errors.append(np.max(np.abs(exact - _truncated_rhs(model, x))))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    # remainder degree 4 -> ratio 16; 12..20 allows the degree-5 admixture at these scales
    assert np.all((ratios > 12) & (ratios < 20)), ratios


def _unlisted_terms(aero: AeroModel, x: np.ndarray) -> np.ndarray:
    """Terms of the exact expansion (degree <= 3) outside Eq. (16)'s monomial lists."""
    roll, pitch = equations.accelerations(aero, VEHICLE, ALPHA0, 3)
    listed_roll = set(equations.ROLL_MONOMIALS) | {(1, 0, 0, 0), (0, 1, 0, 0)}
    listed_pitch = set(equations.PITCH_MONOMIALS) | {(0, 0, 1, 0), (0, 0, 0, 1)}
    out = np.zeros((2, x.shape[1]))
    for row, (poly, listed) in enumerate(((roll, listed_roll), (pitch, listed_pitch))):
        for exponent, value in poly.terms.items():
            if exponent not in listed and np.any(value != 0):
                out[row] += value * np.prod([x[i] ** exponent[i] for i in range(4)], axis=0)
    return out


def test_only_the_asymmetric_cm_term_falls_outside_eq16():
    """Appendix B's 0.4 beta cq/2V in C_m is odd in beta: the one unlisted monomial."""
    assert cubic.asymmetric_terms(UNIFORM) == ["aero.pitching_moment[7]"]
    _, pitch = equations.accelerations(UNIFORM, VEHICLE, ALPHA0, 3)
    unlisted = {
        e
        for e, v in pitch.terms.items()
        if e not in set(equations.PITCH_MONOMIALS) | {(0, 0, 1, 0), (0, 0, 0, 1)} and np.any(v != 0)
    }
    assert unlisted == {(1, 0, 0, 1)}


def test_linear_coefficients_match_the_closed_forms():
    """omega^2 = -c1_bar sin(alpha0), mu = c2_bar + c3_bar sin(alpha0) (Appendix A, correct)."""
    model = cubic.cubic_model(UNIFORM, VEHICLE, ALPHA0)
    k_roll = VEHICLE.roll_moment_scale
    half_b_v = VEHICLE.span / (2 * VEHICLE.airspeed)
    a = ALPHA0
    cl_beta = -0.295 * a + 0.1975 * a**2
    cl_p = -0.22 + 0.63 * a - 0.797 * a**2 + 0.975 * a**3
    np.testing.assert_allclose(model.omega_sq, -k_roll * cl_beta * np.sin(a), rtol=1e-13)
    np.testing.assert_allclose(
        model.roll_damping, k_roll * half_b_v * (cl_p - 0.011 * np.sin(a)), rtol=1e-12
    )
    k_pitch = VEHICLE.pitch_moment_scale
    np.testing.assert_allclose(model.pitch_frequency_sq, 0.68 * k_pitch, rtol=1e-13)
    half_c_v = VEHICLE.chord / (2 * VEHICLE.airspeed)
    np.testing.assert_allclose(model.pitch_damping, -2.0 * k_pitch * half_c_v, rtol=1e-13)


def test_exact_jacobian_and_scalar_path_match_the_batched_field():
    rhs = cycles.ParameterisedSystem(UNIFORM, VEHICLE)
    x = np.array([0.2, -0.5, 0.05, 0.3])
    batched = rhs.system(31.0).derivative(x[:, None])[:, 0]
    np.testing.assert_allclose(rhs(x, 31.0), batched, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(rhs(np.stack([x, x]), 31.0)[1], batched, rtol=1e-14)
    step = 1e-6
    finite = np.array(
        [(rhs(x + step * e, 31.0) - rhs(x - step * e, 31.0)) / (2 * step) for e in np.eye(4)]
    ).T
    # central differences: error ~ h^2 |f'''| + eps/h ~ 1e-9 on entries of order 10
    np.testing.assert_allclose(rhs.jacobian(x, 31.0), finite, atol=1e-7)
    np.testing.assert_allclose(
        rhs.system(31.0).jacobian(x[:, None])[:, :, 0], rhs.jacobian(x, 31.0), atol=1e-12
    )



def _loop_field(system, state):  # noqa: ANN001, ANN202
    """f and Df of one state by the plain-float monomial loop (the previous form)."""
    terms = [(float(system.coefficients[0, m, 0]), float(system.coefficients[1, m, 0]),
              tuple(int(e) for e in system.exponents[m]))
             for m in range(system.exponents.shape[0])]
    r, n1, n2 = (float(system.izz_over_iyy[0]), float(system.n1[0]), float(system.n2[0]))
    top = int(system.exponents.max())
    values = list(state)
    powers = [[v**p for p in range(top + 1)] for v in values]
    f1 = f2 = 0.0
    df1, df2 = [0.0] * 4, [0.0] * 4
    for c1, c2, exponent in terms:
        factors = [powers[i][exponent[i]] for i in range(4)]
        monomial = factors[0] * factors[1] * factors[2] * factors[3]
        f1 += c1 * monomial
        f2 += c2 * monomial
        for j in range(4):
            e = exponent[j]
            if e:
                rest = e * powers[j][e - 1]
                for i in range(4):
                    if i != j:
                        rest *= factors[i]
                df1[j] += c1 * rest
                df2[j] += c2 * rest
    phi = values[0]
    m22 = 1.0 + r * phi * phi
    det = m22 - n1 * n2 * phi * phi
    phi_ddot = (m22 * f1 - n1 * phi * f2) / det
    theta_ddot = (f2 - n2 * phi * f1) / det
    d_det = 2 * (r - n1 * n2) * phi
    jac = np.zeros((4, 4))
    jac[0, 1] = jac[2, 3] = 1.0
    for j in range(4):
        g1 = m22 * df1[j] - n1 * phi * df2[j]
        g2 = df2[j] - n2 * phi * df1[j]
        if j == 0:
            g1 += 2 * r * phi * f1 - n1 * f2 - phi_ddot * d_det
            g2 += -n2 * f1 - theta_ddot * d_det
        jac[1, j] = g1 / det
        jac[3, j] = g2 / det
    return np.array([values[1], phi_ddot, values[3], theta_ddot]), jac



def test_exact_system_of_a_batch_is_bitwise_that_of_each_point():
    """ParameterisedSystem builds alpha0 and alpha0 +- step in one batch: each must be
    the system built alone."""
    alpha0_deg = np.array([27.34 - 1e-4, 27.34, 27.34 + 1e-4, 35.123])
    batch = equations.exact_system(UNIFORM, VEHICLE, np.radians(alpha0_deg))
    for i, value in enumerate(alpha0_deg):
        alone = equations.exact_system(UNIFORM, VEHICLE, np.radians([value]))
        assert np.array_equal(alone.exponents, batch.exponents)
        for name in ("coefficients", "n1", "n2", "izz_over_iyy"):
            assert np.array_equal(getattr(alone, name)[..., 0], getattr(batch, name)[..., i])

@pytest.mark.parametrize("aero", [UNIFORM, DIMENSIONAL], ids=["uniform", "dimensional"])
def test_compiled_scalar_field_is_bitwise_the_monomial_loop(aero):
    """The unrolled code of scalar_field does the loop's arithmetic in the loop's order."""
    rhs = cycles.ParameterisedSystem(aero, VEHICLE)
    rng = np.random.default_rng(3)
    for alpha0_deg in (21.0, 27.34, 31.0, 35.5):
        for x in rng.normal(scale=0.4, size=(20, 4)):
            value, jac = _loop_field(rhs.system(alpha0_deg), x.tolist())
            assert np.array_equal(rhs(x, alpha0_deg), value)
            assert np.array_equal(rhs.jacobian(x, alpha0_deg), jac)
            value, matrix, sensitivity = rhs.linearise(x, alpha0_deg, True)
            assert np.array_equal(value, rhs(x, alpha0_deg))
            assert np.array_equal(matrix, jac)
            assert np.array_equal(sensitivity, rhs.parameter_derivative(x, alpha0_deg))


# ---------------------------------------------------------------- MTS


def test_p1_closed_form_equals_numerical_averaging():
    """Eq. (34) p1 vs averaging with an FFT harmonic balance of the pitch response."""
    for aero in (UNIFORM, DIMENSIONAL):
        model = cubic.cubic_model(aero, VEHICLE, ALPHA0)
        # both are exact for trigonometric polynomials of degree <= 6 with 64 samples
        np.testing.assert_allclose(
            mts.averaged_p1(model), mts.mts_coefficients(model).p1, rtol=1e-12
        )


def test_mts_amplitude_cases():
    mu = np.array([-1.0, 0.0, 2.0, 2.0])
    p1 = np.array([-1.0, -1.0, -4.0, 1.0])
    amplitude = mts.mts_amplitude(mu, p1)
    np.testing.assert_array_equal(amplitude[:2], [0.0, 0.0])
    assert amplitude[2] == pytest.approx(0.5)
    assert np.isnan(amplitude[3])  # subcritical: no small stable cycle


def test_mts_response_starts_at_the_initial_state_and_reaches_eq50():
    alpha0 = np.radians([29.0])
    model = cubic.cubic_model(UNIFORM, VEHICLE, alpha0)
    coefficients = mts.mts_coefficients(model)
    time = np.linspace(0.0, 60.0, 30001)
    initial = np.array([[0.04], [0.0], [-0.02], [0.0]])
    response = mts.mts_response(model, coefficients, time, initial)
    assert response.roll[0, 0] == pytest.approx(0.04, abs=1e-14)
    assert response.pitch[0, 0] == pytest.approx(-0.02, abs=1e-14)
    # after 60 s (mu~ t = 19) A1 has converged to Eq. (50) to ~exp(-19)
    limit = mts.mts_amplitude(model.roll_damping, coefficients.p1)[0]
    assert response.roll_amplitude[0, -1] == pytest.approx(limit, rel=1e-6)


def test_measure_cycle_on_a_synthetic_signal():
    time = np.arange(0.0, 30.0, 0.02)
    w = 4.1
    roll = 0.3 + 0.15 * np.sin(w * time + 0.2)
    pitch = -0.01 + 0.002 * np.cos(w * time) + 0.005 * np.sin(2 * w * time + 1.0)
    measures = simulation.measure_cycle(time, roll[None], pitch[None])
    # peak refinement by parabolas: error ~ (w dt)^4 / 100 relative; crossings ~ 1e-6
    assert measures.roll_amplitude[0] == pytest.approx(0.15, rel=1e-5)
    assert measures.roll_mean[0] == pytest.approx(0.3, rel=1e-5)
    assert measures.roll_frequency[0] == pytest.approx(w, rel=1e-5)
    assert measures.pitch_mean[0] == pytest.approx(-0.01, abs=1e-6)
    assert measures.pitch_first_harmonic[0] == pytest.approx(0.002, abs=1e-6)
    assert measures.pitch_second_harmonic[0] == pytest.approx(0.005, abs=1e-6)


# ---------------------------------------------------------------- aero data and interface


def test_aero_presets_and_validation():
    assert resolve_aero("appendix-b-dimensional") is DIMENSIONAL
    with pytest.raises(ValueError, match="appendix-b-uniform"):
        resolve_aero("appendix-c")
    custom = resolve_aero(
        {
            "rolling_moment": [{"coefficients": [0, -0.3], "powers": {"sideslip": 1}}],
            "pitching_moment": [{"coefficients": [-0.7], "powers": {"alpha": 1}}],
        }
    )
    assert isinstance(custom, AeroModel)
    with pytest.raises(pydantic.ValidationError):
        AeroModel.model_validate(
            {
                "rolling_moment": [{"coefficients": [1.0], "powers": {"yaw": 1}}],
                "pitching_moment": [],
            }
        )
    with pytest.raises(pydantic.ValidationError):
        AeroModel.model_validate({"rolling_moment": [], "pitching_moment": [], "extra": 1})


def test_prepare_rejects_a_constant_term():
    aero = {"rolling_moment": [{"coefficients": [0.01]}], "pitching_moment": []}
    with pytest.raises(ValueError, match="constant term"):
        parameters.prepare({"aero": aero})


def _points(alpha0_deg, **overrides):
    values = {p.name: p.default for p in parameters.PARAMETERS}
    values.update(overrides)
    n = len(alpha0_deg)
    points = {k: (np.full(n, v, dtype=float) if k != "aero" else v) for k, v in values.items()}
    points["alpha0_deg"] = np.asarray(alpha0_deg, dtype=float)
    return points


def test_evaluate_amplitude_without_simulation_shapes_and_routes():
    options = parameters.AmplitudeOptions(simulate=False, p1_by_normal_form=True)
    out = wr_amplitude.AMPLITUDE.evaluate(_points([22.0, 30.0, 38.0]), options)
    names = {v.name for v in wr_amplitude.AMPLITUDE.outputs(None, None, options)}
    assert names <= set(out)
    assert out["status"].dtype == np.int8 and np.all(out["status"] == 0)
    assert out["amplitude_mts_deg"][0] == 0.0 and out["amplitude_mts_deg"][1] > 0
    # the three p1 routes; 1e-5: O(delta^2) extrapolation in nu and FD multilinear forms
    np.testing.assert_allclose(out["p1_averaged"], out["p1"], rtol=1e-12)
    np.testing.assert_allclose(out["p1_normal_form"], out["p1"], rtol=1e-5)


def test_both_roll_amplitudes_are_stored_in_degrees_and_say_what_they_are():
    """Half peak-to-peak and max |phi| differ by |mean| on an asymmetric cycle: both kept."""
    from stabmap.models.wing_rock.branches import EVENT_VARIABLES, POINT_VARIABLES

    options = parameters.AmplitudeOptions(simulate=False)
    described = {v.name: v for v in wr_amplitude.AMPLITUDE.outputs(None, None, options)}
    half = described["amplitude_simulated_deg"]
    largest = described["roll_max_abs_simulated_deg"]
    assert half.units == largest.units == "degree"
    assert "half peak-to-peak" in half.long_name and "(max phi - min phi)/2" in half.long_name
    assert "MTS" in half.long_name  # the definition the MTS amplitude A1 compares with
    assert "max |phi|" in largest.long_name
    tables = {name: (units, long_name) for name, units, long_name, *_ in POINT_VARIABLES}
    tables.update({name: (units, long_name) for name, units, long_name, *_ in EVENT_VARIABLES})
    for name, words in (
        ("branch_amplitude_deg", "(max phi - min phi)/2"),
        ("branch_roll_max_abs_deg", "max |phi|"),
        ("cycle_bifurcation_amplitude_deg", "(max phi - min phi)/2"),
        ("cycle_bifurcation_roll_max_abs_deg", "max |phi|"),
    ):
        assert tables[name][0] == "degree" and words in tables[name][1], name


def test_measure_cycle_max_abs_on_an_asymmetric_signal():
    time = np.arange(0.0, 30.0, 0.02)
    roll = -0.05 + 0.15 * np.sin(4.1 * time)
    measures = simulation.measure_cycle(time, roll[None], 0 * roll[None])
    # parabola refinement: (w dt)^4 / 100 relative, as in the synthetic test above
    assert measures.roll_amplitude[0] == pytest.approx(0.15, rel=1e-5)
    assert measures.roll_max_abs[0] == pytest.approx(0.20, rel=1e-5)


def test_continued_orbit_measure_interpolates_the_extrema():
    """The branch measure on one sampled period: exact for a trigonometric polynomial."""
    phase = 0.3 + 2 * np.pi * np.arange(256) / 256
    roll = 0.02 + 0.2 * np.sin(phase) + 0.03 * np.cos(2 * phase)
    fine = 0.3 + np.linspace(0.0, 2 * np.pi, 2_000_001)
    exact = 0.02 + 0.2 * np.sin(fine) + 0.03 * np.cos(2 * fine)
    states = np.zeros((256, 4))
    states[:, 0] = roll
    half, mean, largest = cycles._roll_measure(states)
    # the fine grid is within (2 pi / 2e6)^2 / 2 * 0.32 ~ 2e-12 rad of the true extrema
    top, bottom = exact.max(), exact.min()
    assert half == pytest.approx(np.degrees(0.5 * (top - bottom)), rel=1e-10)
    assert mean == pytest.approx(np.degrees(0.5 * (top + bottom)), rel=1e-9)
    assert largest == pytest.approx(np.degrees(max(top, -bottom)), rel=1e-10)
    # the largest sample alone is visibly low
    assert np.degrees(0.5 * (roll.max() - roll.min())) < half * (1 - 1e-6)


def test_divergent_points_get_the_diverged_status():
    """At 39 deg the paper's initial condition leaves every bounded set (uniform reading)."""
    options = parameters.AmplitudeOptions(
        simulation=parameters.SimulationOptions(segment=10.0, max_duration=60.0, rtol=1e-8)
    )
    out = wr_amplitude.AMPLITUDE.evaluate(_points([39.0]), options)
    assert out["status"][0] == wr_amplitude.STATUS_DIVERGED
    assert np.isnan(out["amplitude_simulated_deg"][0])


def test_swept_vehicle_parameter_is_batched():
    points = _points([31.0, 31.0], airspeed=np.array([100.0, 120.0]))
    out = wr_amplitude.AMPLITUDE.evaluate(points, parameters.AmplitudeOptions(simulate=False))
    scale = (120.0 / 100.0) ** 2  # omega^2 ~ dynamic pressure
    assert out["natural_roll_frequency"][1] ** 2 == pytest.approx(
        scale * out["natural_roll_frequency"][0] ** 2, rel=1e-12
    )


def test_models_layer_imports_no_io_or_plotting():
    code = (
        "import sys, stabmap.models.wing_rock, stabmap.models.wing_rock.aero, "
        "stabmap.numerics.polynomial_expansion; "
        "bad = {'h5py', 'matplotlib', 'typer', 'yaml', 'stabmap.case', 'stabmap.store'} "
        "& set(sys.modules); print(sorted(bad))"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert result.stdout.strip() == "[]"


def test_plot_functions_write_pngs(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from stabmap.plots.wing_rock import plot_amplitude, plot_response
    from stabmap.result import Result

    alpha = np.array([26.0, 28.0, 30.0])
    n = alpha.size
    amplitude = Result(
        attrs={"model": "wing-rock", "analysis": "amplitude", "onset_alpha0_deg": 27.34},
        data={
            "alpha0_deg": alpha,
            "status": np.zeros(n, dtype=np.int8),
            "amplitude_mts_deg": np.array([0.0, 4.5, 8.6]),
            "amplitude_simulated_deg": np.array([0.0, 4.4, 8.2]),
            "roll_mean_simulated_deg": np.zeros(n),
            "roll_damping": np.array([-0.2, 0.1, 0.5]),
            "p1": np.array([-8.0, -10.0, -11.0]),
            "branch_alpha0_deg": np.array([27.4, 28.0, 30.0]),
            "branch_amplitude_deg": np.array([1.0, 4.6, 8.6]),
            "branch_stable": np.array([1, 1, 0]),
            "branch_id": np.zeros(3, dtype=int),
            "cycle_bifurcation_alpha0_deg": np.array([27.34, 29.0]),
            "cycle_bifurcation_amplitude_deg": np.array([0.0, 7.0]),
            "cycle_bifurcation_kind": np.array([0, 4]),
        },
        axes=("alpha0_deg",),
    )
    plot_amplitude(amplitude, tmp_path / "amplitude.png")
    time = np.linspace(0, 1, 11)
    response = Result(
        attrs={"model": "wing-rock", "analysis": "response"},
        data={
            "alpha0_deg": np.array([31.0]),
            "time": time,
            **{
                k: np.zeros((1, 11))
                for k in ("roll_deg", "pitch_deg", "roll_mts_deg", "pitch_mts_deg")
            },
        },
        axes=("alpha0_deg",),
    )
    plot_response(response, tmp_path / "response.png")
    assert (tmp_path / "amplitude.png").stat().st_size > 1000
    assert (tmp_path / "response.png").stat().st_size > 1000


# ---------------------------------------------------------------- Appendix A as printed

# Eq. (10) monomials as exponents of (beta, p, beta_dot, alpha, q, alpha_dot)
_B, _P, _BD, _A, _Q, _AD = range(6)
_C_BAR = [
    (_B,),
    (_P,),
    (_BD,),
    (_B, _B, _B),
    (_B, _B, _P),
    (_B, _B, _BD),
    (_B, _P, _P),
    (_B, _BD, _BD),
    (_BD, _BD, _BD),
    (_P, _P, _P),
    (_B, _A),
    (_B, _Q),
    (_B, _AD),
    (_BD, _A),
    (_BD, _Q),
    (_BD, _AD),
    (_P, _A),
    (_P, _Q),
    (_P, _AD),
    (_B, _A, _A),
    (_B, _Q, _Q),
    (_B, _AD, _AD),
    (_BD, _A, _A),
    (_BD, _Q, _Q),
    (_BD, _AD, _AD),
    (_P, _A, _A),
    (_P, _Q, _Q),
    (_P, _AD, _AD),
    (_B, _A, _Q),
    (_P, _A, _Q),
    (_BD, _A, _Q),
    (_B, _A, _AD),
    (_P, _A, _AD),
    (_BD, _A, _AD),
    (_B, _Q, _AD),
    (_P, _Q, _AD),
    (_BD, _Q, _AD),
    (_B, _BD, _P),
]
_D_BAR = [
    (_A,),
    (_Q,),
    (_AD,),
    (_A, _A),
    (_A, _Q),
    (_A, _AD),
    (_Q, _Q),
    (_Q, _AD),
    (_AD, _AD),
    (_A, _A, _A),
    (_A, _A, _Q),
    (_A, _A, _AD),
    (_Q, _Q, _Q),
    (_Q, _Q, _A),
    (_A, _AD, _AD),
    (_Q, _AD, _AD),
    (_Q, _Q, _AD),
    (_AD, _AD, _AD),
    (_A, _Q, _AD),
    (_A, _B, _B),
    (_A, _B, _P),
    (_A, _B, _BD),
    (_A, _P, _P),
    (_A, _P, _BD),
    (_A, _BD, _BD),
    (_Q, _B, _B),
    (_Q, _B, _P),
    (_Q, _B, _BD),
    (_Q, _P, _P),
    (_Q, _P, _BD),
    (_Q, _BD, _BD),
    (_AD, _B, _B),
    (_AD, _B, _P),
    (_AD, _B, _BD),
    (_AD, _P, _P),
    (_AD, _P, _BD),
    (_AD, _BD, _BD),
    (_B, _B),
    (_B, _P),
    (_P, _P),
    (_B, _BD),
    (_BD, _BD),
]
_NAMES = {
    _B: "sideslip",
    _P: "roll_rate",
    _BD: "sideslip_rate_dimensional",
    _A: "alpha",
    _Q: "pitch_rate",
    _AD: "alpha_rate",
}


def _random_full_aero(seed: int) -> AeroModel:
    """Every monomial of Eq. (10) present, random coefficients (constant in alpha0)."""
    rng = np.random.default_rng(seed)

    def terms(monomials):
        out = []
        for monomial in monomials:
            powers: dict[str, int] = {}
            for variable in monomial:
                powers[_NAMES[variable]] = powers.get(_NAMES[variable], 0) + 1
            out.append({"coefficients": [float(rng.uniform(-1, 1))], "powers": powers})
        return out

    return AeroModel.model_validate(
        {"rolling_moment": terms(_C_BAR), "pitching_moment": terms(_D_BAR)}
    )


def _bar_coefficients(aero: AeroModel, alpha0: float):
    """c_bar_k, d_bar_k of Eq. (10): Q1/Ixx, Q2/Iyy as polynomials in the dimensional
    (beta, p, beta_dot, alpha, q, alpha_dot)."""
    a = np.array([alpha0])
    half_b = VEHICLE.span / (2 * VEHICLE.airspeed)
    half_c = VEHICLE.chord / (2 * VEHICLE.airspeed)
    scales = {
        "sideslip": (_B, 1.0),
        "roll_rate": (_P, half_b),
        "sideslip_rate": (_BD, half_b),
        "sideslip_rate_dimensional": (_BD, 1.0),
        "alpha": (_A, 1.0),
        "pitch_rate": (_Q, half_c),
        "alpha_rate": (_AD, half_c),
    }
    variables = {
        name: Polynomial.variable(6, index, np.full(1, scale), 3)
        for name, (index, scale) in scales.items()
    }
    q1 = (
        equations.moment_coefficient(aero.rolling_moment, variables, a, 3)
        * VEHICLE.roll_moment_scale
    )
    q2 = (
        equations.moment_coefficient(aero.pitching_moment, variables, a, 3)
        * VEHICLE.pitch_moment_scale
    )

    def exponent(monomial):
        e = [0] * 6
        for variable in monomial:
            e[variable] += 1
        return tuple(e)

    c = [0.0] + [float(q1.coefficient(exponent(m), (1,))[0]) for m in _C_BAR]
    d = [0.0] + [float(q2.coefficient(exponent(m), (1,))[0]) for m in _D_BAR]
    return c, d


def _appendix_a_as_printed(c, d, s):  # noqa: PLR0915 - a transcription
    """Appendix A exactly as printed (misprints included), c and d 1-based."""
    n1, n2, n3 = VEHICLE.inertia_ratios
    k = n2 / n3 - n1 * n2
    roll = {
        1: k * c[1] * s + c[4] * s**3 - n1 * d[38] * s**2,
        2: k * (c[2] + c[3] * s) + c[5] * s**2 + c[6] * s**3 - n1 * (d[39] + d[41] * s) * s,
        3: c[7] * s + c[38] * s**2 + c[8] * s**3 - n1 * (-n2 + d[40] + d[42] * s**2),
        4: c[9] * s**3 + c[10],
        5: c[11] * s - n1 * d[1],
        6: (c[12] + c[13]) * s - n1 * (d[2] + d[3]),
        7: c[14] * s + c[17],
        8: -n1 + (c[15] + c[16]) * s + c[18] + c[18],
        9: c[20] - n1 * d[4],
        10: n1 / n3 + (c[21] + c[22] + c[35]) * s - n1 * (d[7] + d[8] + d[9]),
        11: c[23] * s + c[26],
        12: (c[24] + c[25] + c[37]) * s + c[27] + c[28] + c[36],
        13: (c[29] + c[32]) * s - n1 * (d[5] + d[6]),
        14: c[30] + c[33] + (c[31] + c[34]) * s,
    }
    pitch = {
        1: d[4],
        2: d[5] + d[6],
        3: d[7] + d[8] + d[9],
        4: d[10],
        5: d[11] + d[12],
        6: d[14] + d[15] + d[19],
        7: d[13] + d[16] + d[17] + d[18],
        8: (-n2 / n3 + n1 * n3) * d[1] + d[20] * s**2 - n2 * c[11] * s,
        9: (d[21] + d[22]) * s - n2 * (c[14] * s + c[17]),
        10: d[23] + (d[24] + d[25] * s) * s,
        11: (-n2 / n3 + n1 * n2) * (d[2] + d[3]) + (d[26] + d[32]) * s - n2 * (c[12] + c[13]) * s,
        12: -2 * (n2 / n3)
        + n1 * n2
        + (d[27] + d[33]) * s
        + (d[28] + d[34]) * s**2
        - n2 * ((c[15] + c[16]) * s + c[18] + c[19]),
        13: d[29] + d[35] + (d[30] + d[36]) * s + (d[31] + d[37]) * s**2,
        14: d[38] * s**2 - n2 * c[1] * s,
        15: (d[39] + d[41] * s) * s - n2 * (c[2] + c[3] * s),
        16: -n2 + d[40] + d[42] * s**2,
    }
    linear = {
        "omega_sq": -c[1] * s,
        "roll_damping": c[2] + c[3] * s,
        "pitch_frequency_sq": -d[1],
        "pitch_damping": d[2] + d[3],
    }
    return roll, pitch, linear


def test_appendix_a_as_printed_against_the_derived_coefficients():
    """The printed Appendix A agrees with the exact expansion except for its misprints.

    A random aero model with every Eq. (10) term makes each relation testable (with
    Appendix B several c_bar/d_bar vanish and a misprint can hide).  The misprinted
    relations are exactly those listed in docs/models/wing_rock.md: c1, c2 (n1 n2, not
    n2/n3 - n1 n2), c8 (c18 + c19), c9 (c20 sin), d8 (n1 n2), d9 (d22 sin), d11 (sin^2).
    """
    aero = _random_full_aero(7)
    alpha0 = np.radians(31.0)
    s = np.sin(alpha0)
    c, d = _bar_coefficients(aero, alpha0)
    printed_roll, printed_pitch, linear = _appendix_a_as_printed(c, d, s)
    model = cubic.cubic_model(aero, VEHICLE, np.array([alpha0]))
    for name, value in linear.items():
        assert getattr(model, name)[0] == pytest.approx(value, rel=1e-12)
    wrong_roll = {
        k
        for k, v in printed_roll.items()
        if not np.isclose(model.roll[k - 1, 0], v, rtol=1e-10, atol=1e-12)
    }
    wrong_pitch = {
        k
        for k, v in printed_pitch.items()
        if not np.isclose(model.pitch[k - 1, 0], v, rtol=1e-10, atol=1e-12)
    }
    assert wrong_roll == {1, 2, 8, 9}
    assert wrong_pitch == {8, 9, 11}
    # and the corrected relations hold
    n1, n2, n3 = VEHICLE.inertia_ratios
    corrected = {
        ("roll", 1): n1 * n2 * c[1] * s + c[4] * s**3 - n1 * d[38] * s**2,
        ("roll", 2): n1 * n2 * (c[2] + c[3] * s)
        + c[5] * s**2
        + c[6] * s**3
        - n1 * (d[39] + d[41] * s) * s,
        ("roll", 8): -n1 + (c[15] + c[16]) * s + c[18] + c[19],
        ("roll", 9): c[20] * s - n1 * d[4],
        ("pitch", 8): (-n2 / n3 + n1 * n2) * d[1] + d[20] * s**2 - n2 * c[11] * s,
        ("pitch", 9): (d[21] + d[22] * s) * s - n2 * (c[14] * s + c[17]),
        ("pitch", 11): (-n2 / n3 + n1 * n2) * (d[2] + d[3])
        + (d[26] + d[32]) * s**2
        - n2 * (c[12] + c[13]) * s,
    }
    for (row, k), value in corrected.items():
        derived = (model.roll if row == "roll" else model.pitch)[k - 1, 0]
        assert derived == pytest.approx(value, rel=1e-10)


def test_aero_schema_reports_errors_in_the_branch_the_value_belongs_to():
    from stabmap.models.wing_rock.aero import AeroSpecification

    adapter = pydantic.TypeAdapter(AeroSpecification)
    assert adapter.validate_python("appendix-b-uniform") == "appendix-b-uniform"
    with pytest.raises(pydantic.ValidationError) as error:
        adapter.validate_python(
            {
                "rolling_moment": [{"coefficients": [1.0], "powers": {"sidslip": 1}}],
                "pitching_moment": [],
            }
        )
    locations = [e["loc"] for e in error.value.errors()]
    assert all(loc[0] == "model" and "powers" in loc for loc in locations)


def test_finalize_reports_onset_and_survives_a_failed_continuation(monkeypatch):
    def broken(*args, **kwargs):
        raise np.linalg.LinAlgError("singular Newton matrix")

    monkeypatch.setattr(wr_amplitude, "continue_cycles", broken)
    fixed = {p.name: p.default for p in parameters.PARAMETERS if p.name != "alpha0_deg"}
    axes = {"alpha0_deg": np.array([26.0, 28.0])}
    grid = {"status": np.zeros(2, dtype=np.int8)}
    options = parameters.AmplitudeOptions(simulate=False)
    result = wr_amplitude.AMPLITUDE.finalize(axes, fixed, options, grid, None)
    assert result.attributes["onset_alpha0_deg"] == pytest.approx(27.3369, abs=1e-4)
    assert "LinAlgError" in result.attributes["continuation_error"]
    assert not result.variables


def test_simulated_outputs_are_bitwise_independent_of_the_batch():
    """A point's outputs must not depend on its chunk (``--jobs``, chunk size, order).

    Below onset (26 deg, decays), limit cycles (29, 33, 36 deg) and divergence
    (39 deg) in one batch; short settings keep it fast (the property is per step).
    """
    alpha0 = [26.0, 29.0, 39.0, 33.0, 36.0]
    options = parameters.AmplitudeOptions(
        simulation=parameters.SimulationOptions(segment=4.0, max_duration=12.0, rtol=1e-9)
    )
    batch = wr_amplitude.AMPLITUDE.evaluate(_points(alpha0), options)
    reverse = wr_amplitude.AMPLITUDE.evaluate(_points(alpha0[::-1]), options)
    assert batch["status"][2] == wr_amplitude.STATUS_DIVERGED
    for i, a in enumerate(alpha0):
        alone = wr_amplitude.AMPLITUDE.evaluate(_points([a]), options)
        for key, values in batch.items():
            assert np.array_equal(alone[key][0], values[i], equal_nan=True), (key, a)
            assert np.array_equal(reverse[key][-1 - i], values[i], equal_nan=True), (key, a)



def test_plain_float_route_is_bitwise_the_batched_route(monkeypatch):
    """simulation.integrate below SCALAR_POINTS (point by point in plain floats) gives
    bitwise the batched integrator's states and flags: the threshold moves only the cost.

    Decay (26 deg), limit cycles (29, 33, 35 deg, the last chaotic) and divergence (39 deg).
    """
    system = equations.exact_system(UNIFORM, VEHICLE, np.radians([26.0, 29.0, 39.0, 33.0, 35.0]))
    initial = np.zeros((4, 5))
    initial[0], initial[2] = 0.04, -0.02
    runs = []
    for threshold in (0, 100):
        monkeypatch.setattr(simulation, "SCALAR_POINTS", threshold)
        runs.append(simulation.simulate_to_attractor(
            system, initial, segment=5.0, max_duration=30.0, rtol=1e-9, atol=1e-11
        ))
    batched, plain = runs
    assert batched.diverged[2] and not batched.diverged[[0, 1, 3, 4]].any()
    for key in simulation.CycleMeasures.__dataclass_fields__:
        assert np.array_equal(getattr(batched.measures, key), getattr(plain.measures, key),
                              equal_nan=True), key
    for key in ("diverged", "settled", "settle_time", "final_state", "failed"):
        assert np.array_equal(getattr(batched, key), getattr(plain, key), equal_nan=True), key


def test_branch_tables_carry_both_amplitudes_of_each_orbit():
    """store_branches writes column 0 (half peak-to-peak) and 2 (max |phi|) of the measure."""
    from types import SimpleNamespace

    from stabmap.models.base import Finalized
    from stabmap.models.wing_rock.branches import store_branches

    branch = SimpleNamespace(
        parameter=np.array([30.0, 31.0, 32.0]),
        period=np.array([1.5, 1.5, 1.6]),
        # (half peak-to-peak, mean, max |phi|) [deg], as cycles._roll_measure returns
        amplitude=np.array([[5.0, 0.0, 5.0], [6.0, 1.0, 7.0], [7.0, -2.0, 9.0]]),
        multipliers=np.full((3, 3), 0.5),
        stable=np.array([True, True, False]),
        bifurcations=[SimpleNamespace(parameter=31.5, kind="period_doubling", located=True)],
    )
    hopf = SimpleNamespace(parameter=27.3, status=1)
    finalized = Finalized(attributes={})
    store_branches(finalized, {"hopf": hopf, "branches": [branch], "origins": ["hopf"]})
    variables = finalized.variables
    np.testing.assert_array_equal(variables["branch_amplitude_deg"], [5.0, 6.0, 7.0])
    np.testing.assert_array_equal(variables["branch_roll_max_abs_deg"], [5.0, 7.0, 9.0])
    np.testing.assert_array_equal(variables["branch_roll_mean_deg"], [0.0, 1.0, -2.0])
    # the Hopf point (zero amplitude) first, then the doubling interpolated halfway
    np.testing.assert_array_equal(variables["cycle_bifurcation_amplitude_deg"], [0.0, 6.5])
    np.testing.assert_array_equal(variables["cycle_bifurcation_roll_max_abs_deg"], [0.0, 8.0])


def test_continuation_tasks_are_bitwise_the_sequential_run():
    """continue_cycles through a tasks mapper (the engine's workers) gives bitwise the
    branches of the sequential run: each task builds its own system.  The mapper here
    pickles each task and its result (as a worker process does) and runs them in
    reverse order; the extra start is an orbit of the Hopf branch itself."""
    import pickle

    options = parameters.ContinuationOptions(max_points=4, period_doubled_branch=False)
    first = cycles.continue_cycles(UNIFORM, VEHICLE, 27.34, 40.0, options)
    orbit = first["branches"][0].orbits[2]
    starts = [(orbit.parameter, orbit.state, orbit.period)]
    calls: list[int] = []

    def mapper(function, arguments):  # noqa: ANN001, ANN202
        calls.append(len(arguments))
        done = [pickle.loads(pickle.dumps(function(*pickle.loads(pickle.dumps(a)))))
                for a in arguments[::-1]]
        return done[::-1]

    sequential = cycles.continue_cycles(UNIFORM, VEHICLE, 27.34, 40.0, options, starts)
    mapped = cycles.continue_cycles(UNIFORM, VEHICLE, 27.34, 40.0, options, starts, mapper)
    assert calls == [3]  # the Hopf branch, the extra start up and down
    assert mapped["origins"] == sequential["origins"]
    assert len(mapped["branches"]) == 3
    for ours, theirs in zip(mapped["branches"], sequential["branches"], strict=True):
        for key in ("parameter", "period", "state", "amplitude", "multipliers", "stable"):
            assert np.array_equal(getattr(ours, key), getattr(theirs, key)), key
        assert [(e.kind, e.parameter) for e in ours.bifurcations] == [
            (e.kind, e.parameter) for e in theirs.bifurcations]


@pytest.mark.parametrize("with_sensitivity", [True, False])
def test_variational_right_hand_side_is_bitwise_the_generic_one(with_sensitivity):
    """ParameterisedSystem.variational, which periodic_orbits.flow uses when it can, is
    bitwise the generic right-hand side built on linearise (x, Φ and s at random states)."""
    from stabmap.numerics.periodic_orbits import flow

    rhs = cycles.ParameterisedSystem(UNIFORM, VEHICLE)
    field = flow._VectorField(rhs, rhs.jacobian, rhs.parameter_derivative, True)
    fast = rhs.variational(31.0, with_sensitivity)
    size = 24 if with_sensitivity else 20
    for y in np.random.default_rng(5).normal(scale=0.1, size=(200, size)):
        value, matrix, sensitivity = field.linearise(y[:4], 31.0, with_sensitivity)
        parts = [value, (matrix @ y[4:20].reshape(4, 4)).ravel()]
        if with_sensitivity:
            parts.append(matrix @ y[20:] + sensitivity)
        assert np.array_equal(fast(0.0, y), np.concatenate(parts))


def _early_case(asymmetric_branch=True):
    fixed = {p.name: p.default for p in parameters.PARAMETERS if p.name != "alpha0_deg"}
    fixed["aero"] = "appendix-b-uniform"
    options = parameters.AmplitudeOptions(
        continuation=parameters.ContinuationOptions(asymmetric_branch=asymmetric_branch))
    alpha0 = np.array([29.0, 30.0, 31.0, 32.0])
    # a symmetric cycle at 29 and 30 deg, the first asymmetric one at 31
    grid = {"status": np.zeros(4, dtype=np.int8),
            "amplitude_simulated_deg": np.array([8.0, 9.0, 10.0, 11.0]),
            "roll_mean_simulated_deg": np.array([0.0, 0.01, 3.0, 4.0])}
    return fixed, {"alpha0_deg": alpha0}, options, grid


def test_early_continuations_wait_for_the_points_that_decide_them():
    """The Hopf task goes with the branches through the first asymmetric attractor, once
    the points up to it are known; the tasks are those finalize plans with the whole grid
    (same keys and arguments), and none is returned twice."""
    fixed, axes, options, grid = _early_case()
    early = wr_amplitude.early_amplitude_tasks
    known = np.array([True, True, False, False])
    assert early(fixed, axes, options, grid, known, frozenset()) == []  # not decided yet
    known[2] = True
    tasks = early(fixed, axes, options, grid, known, frozenset())
    keys = [task.key for task in tasks]
    assert keys == ["hopf", "simulated cycle at 31.0 deg, down",
                    "simulated cycle at 31.0 deg, up"]
    assert early(fixed, axes, options, grid, known, frozenset(keys)) == []
    # finalize's plan with every point known: the same tasks
    values = wr_amplitude._scalar_fixed(fixed, axes)
    aero, vehicle = resolve_aero(values["aero"]), equations.Vehicle.from_parameters(values)
    onsets = mts.onset_angles(aero, vehicle, *options.onset_search_deg)
    starts = wr_amplitude._simulated_starts(aero, vehicle, values, axes, grid,
                                            np.ones(4, dtype=bool), options)
    planned = cycles.continuation_plan(aero, vehicle, float(onsets[0]),
                                       wr_amplitude._upper_deg(axes, onsets),
                                       options.continuation, simulated_starts=starts)
    assert [task.key for task in planned] == keys
    for ours, theirs in zip(tasks, planned, strict=True):
        assert ours.function is theirs.function
        assert repr(ours.arguments) == repr(theirs.arguments)


def test_early_hopf_task_at_once_when_nothing_else_can_come():
    fixed, axes, options, grid = _early_case(asymmetric_branch=False)
    nothing = np.zeros(4, dtype=bool)
    tasks = wr_amplitude.early_amplitude_tasks(fixed, axes, options, grid, nothing, frozenset())
    assert [task.key for task in tasks] == ["hopf"]
    fixed, axes, options, grid = _early_case()
    descending = {"alpha0_deg": axes["alpha0_deg"][::-1]}
    tasks = wr_amplitude.early_amplitude_tasks(fixed, descending, options, grid, nothing,
                                               frozenset())
    assert [task.key for task in tasks] == ["hopf"]  # finalize decides the rest
