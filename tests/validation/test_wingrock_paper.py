"""Wing rock: validation against the paper's statements (seed 001, Appendix B aircraft).

Every number the paper states is a test; where the paper only states a quality
("excellent agreement", "oscillation with twice the frequency") the test pins
which β̇ reading reproduces it (docs/models/wing_rock.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from stabmap.models.wing_rock import aero as wr_aero
from stabmap.models.wing_rock import amplitude as wr_amplitude
from stabmap.models.wing_rock import cubic, cycles, equations, parameters, response, simulation
from stabmap.models.wing_rock import mts as wr_mts
from stabmap.models.wing_rock.aero import PRESETS
from stabmap.numerics.hopf import locate_hopf
from stabmap.numerics.periodic_orbits import find_periodic_orbit, hopf_cycle_guess, sample_orbit

UNIFORM = PRESETS["appendix-b-uniform"]
DIMENSIONAL = PRESETS["appendix-b-dimensional"]
VEHICLE = equations.Vehicle()
PAPER_INITIAL = np.array([[0.04], [0.0], [-0.02], [0.0]])  # Fig. 6: (phi0, theta0) rad


def _hopf(aero):
    rhs = cycles.ParameterisedSystem(aero, VEHICLE)
    point = locate_hopf(rhs, np.zeros(4), 27.0, 27.6, vectorized=True, jacobian=rhs.jacobian)
    assert point.status == 0
    return rhs, point


def _orbit(aero, alpha0_deg):
    rhs, hopf = _hopf(aero)
    guess = hopf_cycle_guess(
        np.zeros(4),
        hopf.right_eigenvector,
        hopf.frequency,
        float(hopf.predicted_radius(alpha0_deg)),
    )
    orbit = find_periodic_orbit(
        rhs, guess.state, guess.period, alpha0_deg, vectorized=True, jacobian=rhs.jacobian
    )
    assert orbit.status == 0
    states = sample_orbit(rhs, orbit.state, orbit.period, alpha0_deg, samples=512)
    return orbit, states


def test_wingrock2dof_onset_alpha0_27_34():
    """Paper Sec. IV: 'the wing rock onset is at alpha0 = 27.34 deg'.

    Tolerance 0.005 deg: the paper prints two decimals (half a unit of the last
    digit); the issue asks for 0.01.  Both beta-dot readings share the linear
    -0.011 beta-dot term, so the onset is the same for both.
    """
    for aero in (UNIFORM, DIMENSIONAL):
        onsets = wr_mts.onset_angles(aero, VEHICLE)
        assert onsets.size == 1
        assert onsets[0] == pytest.approx(27.34, abs=0.005)


def test_wingrock2dof_onset_by_two_routes():
    """mu~(alpha0) = 0 (Illinois on Eq. 16) vs the Hopf point of the exact 4-D system.

    1e-8 deg: both are converged roots (1e-12 rad and xtol 1e-12) of the same
    linearisation reached by different code (expansion vs exact Jacobian).
    """
    onset = wr_mts.onset_angles(UNIFORM, VEHICLE)[0]
    _, hopf = _hopf(UNIFORM)
    assert hopf.parameter == pytest.approx(onset, abs=1e-8)
    assert hopf.transversality > 0  # the roll pair crosses into the right half plane


def test_wingrock2dof_hopf_is_supercritical_from_20_to_40_deg():
    """Paper Sec. III.B/Fig. 5: p1 < 0 -> supercritical Hopf, stable limit cycle."""
    alpha0 = np.radians(np.linspace(20.0, 40.0, 81))
    for aero in (UNIFORM, DIMENSIONAL):
        model = cubic.cubic_model(aero, VEHICLE, alpha0)
        assert np.all(wr_mts.mts_coefficients(model).p1 < 0)


def test_wingrock2dof_p1_routes_agree():
    """p1: Eq. (34) closed form vs first Lyapunov coefficient of Eq. (16) (MTS ordering).

    1e-5 relative: the l1 route uses finite-difference multilinear forms (~1e-9)
    and an O(delta^2) extrapolation of the pitch damping to zero.
    """
    model = cubic.cubic_model(UNIFORM, VEHICLE, np.radians(np.array([20.0, 27.34, 33.0, 40.0])))
    np.testing.assert_allclose(
        cycles.p1_normal_form(model), wr_mts.mts_coefficients(model).p1, rtol=1e-5
    )


def test_wingrock2dof_exact_l1_at_onset_differs_from_mts_by_pitch_damping_effect():
    """The exact 4-D system keeps the pitch damping nu~ (-1.43 1/s) that the MTS drops.

    Its l1 at onset gives p1 = -9.449 vs the MTS -9.496 (uniform reading): the
    0.5 % is the O(nu~/Omega) effect of damping on the forced pitch response.
    Bound 2 %: a mistake in either route would give O(1) differences.
    """
    _, hopf = _hopf(UNIFORM)
    model = cubic.cubic_model(UNIFORM, VEHICLE, np.radians([hopf.parameter]))
    p1_mts = wr_mts.mts_coefficients(model).p1[0]
    p1_exact = cycles.p1_from_normal_form(hopf)
    assert abs(p1_exact / p1_mts - 1) < 0.02


def test_wingrock2dof_near_onset_mts_amplitude_error_is_order_mu():
    """MTS amplitude (Eq. 50) vs the shooting orbit of the exact equations near onset.

    Near the Hopf point A_orbit/A_mts -> sqrt(p1_mts/p1_exact) (the O(nu~) p1
    difference above); what remains must be O(mu~): it must halve when the
    distance to onset halves (within 25 %: the next order is O(mu~^2)), and be
    below 0.1 mu~ [s] in size (measured -0.09 mu~).
    """
    rhs, hopf = _hopf(UNIFORM)
    model0 = cubic.cubic_model(UNIFORM, VEHICLE, np.radians([hopf.parameter]))
    limit_ratio = np.sqrt(wr_mts.mts_coefficients(model0).p1[0] / cycles.p1_from_normal_form(hopf))
    residual = []
    damping = []
    for distance in (0.1, 0.2, 0.4):
        alpha0 = hopf.parameter + distance
        _, states = _orbit(UNIFORM, alpha0)
        amplitude = 0.5 * (states[:, 0].max() - states[:, 0].min())
        model = cubic.cubic_model(UNIFORM, VEHICLE, np.radians([alpha0]))
        mts = wr_mts.mts_amplitude(model.roll_damping, wr_mts.mts_coefficients(model).p1)[0]
        residual.append(amplitude / (mts * limit_ratio) - 1)
        damping.append(model.roll_damping[0])
    residual = np.array(residual)
    assert np.all(np.abs(residual) < 0.1 * np.array(damping))
    ratios = residual[1:] / residual[:-1]
    assert np.all(np.abs(ratios - 2.0) < 0.5), ratios


def test_wingrock2dof_pitch_response_mean_m0A1sq_at_twice_roll_frequency():
    """Eq. (29): theta -> m0 A1^2 + A1^2 (m1 cos 2Psi + m2 sin 2Psi) on the limit cycle.

    At alpha0 = 27.5 deg (A1 = 2.25 deg) on the exact periodic orbit: mean within
    1 % of m0 A1^2 (static: no damping effect; O(A1^2) ~ 0.2 % corrections).  The
    2-omega amplitude is 4 % below A1^2 sqrt(m1^2 + m2^2) because the MTS drops the
    pitch damping nu~ (-1.43 1/s, not small) from the forced response; with it,
    |Omega^2 - 4 omega^2| / |Omega^2 - 4 omega^2 - 2i omega nu~| = 0.962, the orbit
    agrees to 1 %.  The 1-omega pitch content is small: it comes only from the
    odd-in-beta C_m term 0.4 beta cq/2V, i.e. e phi theta_dot with e = 0.147 1/s in
    the pitch equation, giving |theta_1|/|theta_2| ~ e A1 2 omega / |Omega^2 - omega^2|
    = 8e-3 here (measured 2.6e-3); bound 1e-2.
    """
    orbit, states = _orbit(UNIFORM, 27.5)
    model = cubic.cubic_model(UNIFORM, VEHICLE, np.radians([27.5]))
    coefficients = wr_mts.mts_coefficients(model)
    amplitude = wr_mts.mts_amplitude(model.roll_damping, coefficients.p1)[0]
    spectrum = np.fft.rfft(states[:, 2]) / states.shape[0]
    mean = spectrum[0].real
    first, second = 2 * np.abs(spectrum[1]), 2 * np.abs(spectrum[2])
    assert mean == pytest.approx(coefficients.m0[0] * amplitude**2, rel=1e-2)
    expected = amplitude**2 * np.hypot(coefficients.m1[0], coefficients.m2[0])
    detuning = model.pitch_frequency_sq[0] - 4 * model.omega_sq[0]
    damped = expected * abs(detuning) / abs(detuning - 2j * model.omega[0] * model.pitch_damping[0])
    assert second == pytest.approx(damped, rel=1e-2)
    assert second == pytest.approx(expected, rel=5e-2)  # the MTS as printed
    assert first < 1e-2 * second


def test_wingrock2dof_fig6_excellent_agreement_with_dimensional_alpha_beta_dot_terms():
    """Fig. 6 (alpha0 = 31 deg, paper IC): 'excellent agreement', new pitch equilibrium
    and a sustained pitch oscillation at twice the roll frequency.

    Reproduced by the dimensional reading of 1.6 alpha beta-dot and -6.1 alpha^2
    beta-dot: settled simulation vs MTS amplitude within 1 % (measured 0.2 %), pitch
    mean within 2 %, 2-omega pitch amplitude within 5 %, negligible 1-omega pitch.
    """
    system = equations.exact_system(DIMENSIONAL, VEHICLE, np.radians([31.0]))
    run = simulation.simulate_to_attractor(system, PAPER_INITIAL, rtol=1e-9)
    assert run.settled[0]
    measures = run.measures
    model = cubic.cubic_model(DIMENSIONAL, VEHICLE, np.radians([31.0]))
    coefficients = wr_mts.mts_coefficients(model)
    amplitude = wr_mts.mts_amplitude(model.roll_damping, coefficients.p1)[0]
    assert measures.roll_amplitude[0] == pytest.approx(amplitude, rel=1e-2)
    assert abs(measures.roll_mean[0]) < 1e-2 * amplitude
    assert measures.pitch_mean[0] == pytest.approx(coefficients.m0[0] * amplitude**2, rel=2e-2)
    second = amplitude**2 * np.hypot(coefficients.m1[0], coefficients.m2[0])
    assert measures.pitch_second_harmonic[0] == pytest.approx(second, rel=5e-2)
    assert measures.pitch_first_harmonic[0] < 0.1 * measures.pitch_second_harmonic[0]


def test_wingrock2dof_fig6_uniform_reading_settles_on_an_asymmetric_cycle():
    """With every beta-dot scaled by b/2V (the default) the MTS does *not* agree at 31 deg:

    from the paper's IC the simulation settles on an asymmetric cycle (roll mean
    about -0.9 deg, pitch content at 1 omega of about 1.2 deg) 7 % below the MTS
    amplitude; the cycles become asymmetric near 30.7 deg (imperfect pitchfork, the
    mirror arm reached here is born in a fold at 30.82 deg).  Thresholds are a
    factor ~2 inside the measured values.
    """
    system = equations.exact_system(UNIFORM, VEHICLE, np.radians([31.0]))
    run = simulation.simulate_to_attractor(system, PAPER_INITIAL, rtol=1e-9)
    model = cubic.cubic_model(UNIFORM, VEHICLE, np.radians([31.0]))
    amplitude = wr_mts.mts_amplitude(model.roll_damping, wr_mts.mts_coefficients(model).p1)[0]
    assert abs(np.degrees(run.measures.roll_mean[0])) > 0.4
    assert np.degrees(run.measures.pitch_first_harmonic[0]) > 0.6
    assert run.measures.roll_amplitude[0] < 0.97 * amplitude


@pytest.mark.parametrize(
    ("alpha0_deg", "tolerance"),
    [(27.2, 0.05), (27.5, 0.01)],
)
def test_wingrock2dof_fig7_mts_transient_tracks_the_integration(alpha0_deg, tolerance):
    """Fig. 7: below (27.2) the motion decays, above (27.5) it grows to the limit cycle,
    and the MTS transient (Eq. 69) follows the integration.

    Compared: the roll envelope (half peak-to-peak over the last 10 s of 150 s).
    Tolerances: 1 % above onset (the O(mu) amplitude error is ~0.1 % here), 5 %
    below onset where the envelope has decayed to a quarter and the MTS phase and
    O(A^2) frequency errors over 90 cycles dominate.
    """
    options = parameters.ResponseOptions(duration=150.0, samples=7501, rtol=1e-9)
    points = {
        p.name: np.full(1, p.default) if p.kind is float else p.default
        for p in parameters.PARAMETERS
    }
    points["alpha0_deg"] = np.array([alpha0_deg])
    out = response.RESPONSE.evaluate(points, options)
    time = np.linspace(0.0, options.duration, options.samples)
    window = time > 140.0
    numerical = 0.5 * np.ptp(out["roll_deg"][0, window])
    analytic = 0.5 * np.ptp(out["roll_mts_deg"][0, window])
    initial = np.degrees(0.04)
    if alpha0_deg < 27.34:
        assert numerical < 0.5 * initial
    else:
        assert numerical == pytest.approx(out["amplitude_mts_deg"][0], rel=tolerance)
    assert analytic == pytest.approx(numerical, rel=tolerance)


def test_wingrock2dof_cubic_sideslip_rolling_moment_alone_changes_only_the_frequency():
    """Sec. IV: 'a cubic variation of rolling moment with sideslip, by itself, does not
    cause wing rock … only causes a slight increase or decrease in the frequency'.

    Adding k beta^3 to C_l changes c1 only: p1 (amplitude, Eq. 34) and mu~ (onset)
    are unchanged to rounding, while the frequency correction p3 changes.
    """
    extra = {"coefficients": [-2.0], "powers": {"sideslip": 3}}
    base = UNIFORM.model_dump()
    modified = wr_aero.resolve_aero({**base, "rolling_moment": [*base["rolling_moment"], extra]})
    alpha0 = np.radians(np.array([25.0, 30.0, 35.0]))
    before = cubic.cubic_model(UNIFORM, VEHICLE, alpha0)
    after = cubic.cubic_model(modified, VEHICLE, alpha0)
    np.testing.assert_allclose(after.roll_damping, before.roll_damping, rtol=1e-14)
    np.testing.assert_allclose(
        wr_mts.mts_coefficients(after).p1,
        wr_mts.mts_coefficients(before).p1,
        rtol=1e-13,
    )
    change = wr_mts.mts_coefficients(after).p3 - wr_mts.mts_coefficients(before).p3
    assert np.all(np.abs(change) > 1e-3 * np.abs(wr_mts.mts_coefficients(before).p3))


def test_wingrock2dof_onset_not_affected_by_the_pitch_degree_of_freedom():
    """Conclusions: 'the onset of wing rock is not affected by the additional degree of
    freedom in pitch': dropping every C_m term that couples roll into pitch (and
    changing the pitch stiffness) leaves the onset unchanged to 1e-10 deg."""
    base = UNIFORM.model_dump()
    longitudinal_only = [
        term
        for term in base["pitching_moment"]
        if not set(term["powers"]) & {"sideslip", "roll_rate", "sideslip_rate"}
    ]
    longitudinal_only[0] = {"coefficients": [-1.5], "powers": {"alpha": 1}}
    modified = wr_aero.resolve_aero({**base, "pitching_moment": longitudinal_only})
    assert wr_mts.onset_angles(modified, VEHICLE)[0] == pytest.approx(
        wr_mts.onset_angles(UNIFORM, VEHICLE)[0], abs=1e-10
    )


def test_wingrock2dof_finalize_continues_a_stable_branch_from_the_hopf_point():
    """The finalize step's primary branch near onset: stable cycles whose amplitude
    follows Eq. (50) within the error law established above, |A/A_mts - 1| <=
    0.003 + 0.1 mu~[s] (0.25 % pitch-damping offset of p1, O(mu~) slope -0.09 s),
    and the Hopf point recorded as the first cycle bifurcation."""
    fixed = {p.name: p.default for p in parameters.PARAMETERS if p.name != "alpha0_deg"}
    axes = {"alpha0_deg": np.array([27.0, 28.5])}
    options = parameters.AmplitudeOptions(
        simulate=False,
        continuation=parameters.ContinuationOptions(
            asymmetric_branch=False, period_doubled_branch=False
        ),
    )
    result = wr_amplitude.AMPLITUDE.finalize(axes, fixed, options, {"status": np.zeros(2)}, None)
    alpha = result.variables["branch_alpha0_deg"]
    assert alpha.min() < 27.4 and alpha.max() >= 28.5 - 1e-9
    assert np.all(result.variables["branch_stable"] == 1)
    model = cubic.cubic_model(UNIFORM, VEHICLE, np.radians(alpha))
    mts = np.degrees(wr_mts.mts_amplitude(model.roll_damping, wr_mts.mts_coefficients(model).p1))
    error = np.abs(result.variables["branch_amplitude_deg"] / mts - 1)
    assert np.all(error <= 0.003 + 0.1 * model.roll_damping)
    assert result.variables["cycle_bifurcation_kind"][0] == cycles.BIFURCATION_KINDS["hopf"]
    assert result.attributes["onset_alpha0_deg_hopf"] == pytest.approx(
        result.attributes["onset_alpha0_deg"], abs=1e-8
    )
