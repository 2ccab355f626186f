"""Shooting, Floquet multipliers and continuation of cycles against analytic results.

Tolerances: integrations run at rtol = 1e-10 (module default) unless stated;
Newton stops at a step of 1e-9 relative. A quantity computed from the orbit is
then accurate to ~1e-9 relative, multipliers (eigenvalues of a product of
transition matrices) to ~1e-8 absolute; the bounds below leave one decade.
"""

from __future__ import annotations

import numpy as np
import pytest

from stabmap.numerics.periodic_orbits import (
    INTEGRATORS,
    continue_periodic_orbits,
    find_periodic_orbit,
    hopf_cycle_guess,
    sample_orbit,
    switch_branch,
)

# --------------------------------------------------------------------------- systems


def hopf_normal_form(frequency: float, cubic: float):
    """x' = mu x - w y + a x r^2, y' = w x + mu y + a y r^2 (r' = mu r + a r^3)."""

    def rhs(state: np.ndarray, mu: float) -> np.ndarray:
        x, y = state
        r2 = x * x + y * y
        return np.array([mu * x - frequency * y + cubic * x * r2,
                         frequency * x + mu * y + cubic * y * r2])

    def jacobian(state: np.ndarray, mu: float) -> np.ndarray:
        x, y = state
        r2 = x * x + y * y
        return np.array([
            [mu + cubic * (r2 + 2 * x * x), -frequency + 2 * cubic * x * y],
            [frequency + 2 * cubic * x * y, mu + cubic * (r2 + 2 * y * y)],
        ])

    return rhs, jacobian


def bautin(state: np.ndarray, mu: float) -> np.ndarray:
    """Bautin normal form, r' = r (mu + r^2 - r^4), theta' = 1."""
    x, y = state
    r2 = x * x + y * y
    g = mu + r2 - r2 * r2
    return np.array([g * x - y, x + g * y])


def van_der_pol(state: np.ndarray, mu: float) -> np.ndarray:
    """x'' - mu (1 - x^2) x' + x = 0."""
    return np.array([state[1], mu * (1.0 - state[0] ** 2) * state[1] - state[0]])


def twisted_band(state: np.ndarray, p: float, twist: bool, rotation: float = 0.15) -> np.ndarray:
    """Unit circle x^2 + y^2 = 1, z = 0 (theta' = 1) with designed normal dynamics.

    (a, b) = (r - 1, z). ``twist``: in the frame turning by half a revolution
    per period (a Moebius band), (a~, b~) = R(-theta/2)(a, b) obey
    a~' = p a~ - a~^3, b~' = -b~ (odd, so single-valued in (x, y, z)); then
    (a, b)' = R(theta/2)(a~', b~') + J (a, b) / 2. The circle's monodromy is
    -diag(e^{2 pi p}, e^{-2 pi}): a multiplier -e^{2 pi p} passes -1 at p = 0
    (period doubling), and for p > 0 the doubled cycle a~ = sqrt(p), b~ = 0,
    i.e. z = sqrt(p) sin(theta/2), has period 4 pi and multipliers
    e^{-8 pi p}, e^{-4 pi}. Otherwise (a, b)' = [[p, -nu], [nu, p]] (a, b):
    multipliers e^{2 pi (p +- i nu)} leave the unit circle at p = 0
    (Neimark-Sacker).
    """
    x, y, z = state
    r = np.hypot(x, y)
    c, s = x / r, y / r
    a, b = r - 1.0, z
    if twist:
        half = 0.5 * np.arctan2(y, x)
        ch, sh = np.cos(half), np.sin(half)
        turned_a, turned_b = ch * a + sh * b, -sh * a + ch * b
        rate_a, rate_b = p * turned_a - turned_a**3, -turned_b
        da = ch * rate_a - sh * rate_b - 0.5 * b
        db = sh * rate_a + ch * rate_b + 0.5 * a
    else:
        da, db = p * a - rotation * b, rotation * a + p * b
    return np.array([da * c - r * s, da * s + r * c, db])


def odd_system(state: np.ndarray, p: float) -> np.ndarray:
    """f(-x) = -f(x); cycle (cos t, sin t, 0) with x(t + pi) = -x(t).

    w' = (p - 1/2 + x1^2) w - w^3: over half a period w grows by e^{pi p}
    and S = -I flips it, so the half-period map has rho = -e^{pi p} (crossing
    -1 at p = 0: symmetry breaking), the radial rho = +e^{-2 pi}.
    """
    x1, x2, w = state
    r2 = x1 * x1 + x2 * x2
    return np.array([x1 - x2 - x1 * r2, x1 + x2 - x2 * r2, (p - 0.5 + x1 * x1) * w - w**3])


def reflection_system(state: np.ndarray, p: float) -> np.ndarray:
    """S = diag(1, 1, -1); cycle (cos t, sin t, 0) lies in Fix S.

    z' = (p + x1) z - z^3: multiplier of the antisymmetric block
    exp(int_0^{2 pi} (p + cos t) dt) = e^{2 pi p}, crossing +1 at p = 0.
    """
    x1, x2, z = state
    r2 = x1 * x1 + x2 * x2
    return np.array([x1 - x2 - x1 * r2, x1 + x2 - x2 * r2, (p + x1) * z - z**3])


# --------------------------------------------------------------------------- shooting


def test_hopf_normal_form_cycle_radius_period_multiplier():
    frequency, cubic, mu = 2.0, -1.5, 0.2
    rhs, jacobian = hopf_normal_form(frequency, cubic)
    for jac in (None, jacobian):  # finite-difference and exact Jacobian paths
        orbit = find_periodic_orbit(rhs, np.array([0.3, 0.1]), 3.0, mu, jacobian=jac)
        assert orbit.status == 0
        period = 2 * np.pi / frequency
        assert orbit.period == pytest.approx(period, rel=1e-9)
        assert np.linalg.norm(orbit.state) == pytest.approx(np.sqrt(-mu / cubic), rel=1e-9)
        # radial multiplier exp(T d/dr(mu r + a r^3)) = exp(-2 mu T)
        assert orbit.multipliers.shape == (1,)
        assert abs(orbit.multipliers[0] - np.exp(-2 * mu * period)) < 1e-8
        assert orbit.stable
        # the trivial multiplier, removed by construction, is still ~1 in M
        assert orbit.trivial_multiplier_error < 1e-8


def test_van_der_pol_mu_1_period_and_amplitude():
    # reference: T = 6.663286859323130, max x = 2.008619860874843, the
    # high-precision values quoted in the literature (e.g. Buonomo, SIAM J.
    # Appl. Math. 59 (1998) 156); rtol 1e-9 = Newton tolerance
    for segments in (1, 4):
        orbit = find_periodic_orbit(van_der_pol, np.array([2.0, 0.0]), 6.5, 1.0,
                                    segments=segments)
        assert orbit.status == 0
        assert orbit.period == pytest.approx(6.663286859323130, rel=1e-9)
        states = sample_orbit(van_der_pol, orbit.state, orbit.period, 1.0, samples=64)
        # the phase condition puts x(0) at the maximum here (f(x0) is vertical,
        # x' = 0); a 64-point sample cannot beat x(0) itself
        assert np.max(states[:, 0]) == pytest.approx(2.008619860874843, rel=1e-9)
        assert orbit.stable and 0 < orbit.multipliers[0].real < 1
        # Liouville (see the small-mu test): 64 samples resolve the smooth
        # mu = 1 cycle's divergence to ~1e-9 of the exponent
        liouville = np.exp(np.mean(1.0 - states[:, 0] ** 2) * orbit.period)
        assert abs(orbit.multipliers[0] - liouville) < 1e-9


def test_van_der_pol_small_mu_series():
    # Poincare-Lindstedt (Andersen & Geer, SIAM J. Appl. Math. 42 (1982) 678):
    # T = 2 pi (1 + mu^2/16 - 5 mu^4/3072 + c6 mu^6 + ...),
    # amplitude 2 + mu^2/96 - 1033 mu^4/552960 + O(mu^6)
    mu = 0.1
    orbit = find_periodic_orbit(van_der_pol, np.array([2.0, 0.0]), 2 * np.pi, mu)
    assert orbit.status == 0
    series_period = 2 * np.pi * (1 + mu**2 / 16 - 5 * mu**4 / 3072)
    # neglected c6 mu^6: the coefficients decrease (1/16, 5/3072), |c6| < 0.01 -> 6e-8
    assert orbit.period == pytest.approx(series_period, abs=2 * np.pi * 0.01 * mu**6)
    states = sample_orbit(van_der_pol, orbit.state, orbit.period, mu, samples=512)
    series_amplitude = 2 + mu**2 / 96 - 1033 * mu**4 / 552960
    # neglected O(mu^6) ~ 1e-6 c: bound 1e-8 (the mu^4 term, 1.9e-7, must show);
    # x(0) is the maximum (phase condition gives x'(0) = 0), so sampling adds nothing
    assert np.max(np.abs(states[:, 0])) == pytest.approx(series_amplitude, abs=1e-8)
    # Liouville: the nontrivial multiplier of a planar cycle is
    # exp(int_0^T div f dt) = exp(mu int_0^T (1 - x^2) dt); the trapezoidal rule
    # on 512 periodic samples is spectrally accurate
    divergence = mu * (1.0 - states[:, 0] ** 2)
    liouville = np.exp(np.mean(divergence) * orbit.period)
    assert abs(orbit.multipliers[0] - liouville) < 1e-9


def test_integrator_choice_agrees_and_bad_name_lists_valid_ones():
    rhs, jacobian = hopf_normal_form(1.0, -1.0)
    orbit = find_periodic_orbit(rhs, np.array([0.5, 0.0]), 6.0, 0.25, jacobian=jacobian,
                                integrator="Radau")
    assert orbit.status == 0
    # Radau at rtol 1e-10: period to ~1e-9
    assert orbit.period == pytest.approx(2 * np.pi, rel=1e-8)
    with pytest.raises(ValueError, match="DOP853"):
        find_periodic_orbit(rhs, np.array([0.5, 0.0]), 6.0, 0.25, integrator="euler")
    assert "Radau" in INTEGRATORS


def test_no_cycle_is_a_status_not_an_exception():
    # mu < 0, a < 0: only the stable focus exists; Newton must fail gracefully
    rhs, _ = hopf_normal_form(1.0, -1.0)
    orbit = find_periodic_orbit(rhs, np.array([0.5, 0.0]), 6.0, -0.3, max_iterations=8)
    assert orbit.status != 0
    assert orbit.message
    # a NaN guess (e.g. a predicted radius on the side without cycles) or NaN
    # period is a status too (solve_ivp alone would loop on a NaN end time)
    assert find_periodic_orbit(rhs, np.array([np.nan, 0.0]), 6.0, 0.3).status == 2
    assert find_periodic_orbit(rhs, np.array([0.5, 0.0]), np.nan, 0.3).status == 2


def test_hopf_cycle_guess_is_corrected():
    rhs, _ = hopf_normal_form(1.0, -1.0)
    q = np.array([1.0, -1.0j]) / np.sqrt(2.0)
    # rho^2 = -mu / (omega l1) with l1 = 2 a / omega (<q, q> = 1): rho = sqrt(mu / 2)
    guess = hopf_cycle_guess(np.zeros(2), q, 1.0, np.sqrt(0.04 / 2.0))
    assert np.linalg.norm(guess.state) == pytest.approx(0.2, rel=1e-12)  # exact for this q
    orbit = find_periodic_orbit(rhs, guess.state, guess.period, 0.04)
    assert orbit.status == 0 and orbit.iterations <= 3


# --------------------------------------------------------------------------- continuation


def test_hopf_normal_form_branch_matches_exact_cycles():
    frequency, cubic = 2.0, -1.5
    rhs, jacobian = hopf_normal_form(frequency, cubic)
    orbit = find_periodic_orbit(rhs, np.array([0.3, 0.0]), 3.0, 0.2, jacobian=jacobian)
    branch = continue_periodic_orbits(rhs, orbit.state, orbit.period, 0.2, (0.05, 0.8),
                                      step=0.05, jacobian=jacobian)
    assert branch.status == 0 and branch.parameter.size >= 5
    assert branch.parameter[-1] == pytest.approx(0.8, abs=1e-12)  # last point on the bound
    radius = np.sqrt(-branch.parameter / cubic)
    np.testing.assert_allclose(np.linalg.norm(branch.state, axis=1), radius, rtol=1e-8)
    # default amplitude measure: half peak-to-peak of each state = r (to the
    # sampling error 1 - cos(pi/256) ~ 8e-5 of a 256-point sample)
    np.testing.assert_allclose(branch.amplitude, radius[:, None] * np.ones((1, 2)), rtol=1e-4)
    np.testing.assert_allclose(branch.period, np.pi, rtol=1e-9)
    np.testing.assert_allclose(branch.multipliers[:, 0],
                               np.exp(-2 * branch.parameter * np.pi), atol=1e-8)
    assert branch.stable.all()
    assert branch.bifurcations == []


def test_bautin_fold_of_cycles_at_quarter():
    # r' = r (mu + r^2 - r^4): cycles mu = r^4 - r^2, fold at mu = -1/4, r^2 = 1/2
    branch = continue_periodic_orbits(bautin, np.array([1.0, 0.0]), 2 * np.pi, 0.0, (-1, 0.5),
                                      step=-0.05)
    r2 = np.sum(branch.state**2, axis=1)
    np.testing.assert_allclose(branch.parameter, r2**2 - r2, atol=1e-9)
    folds = [b for b in branch.bifurcations if b.kind == "fold"]
    assert len(folds) == 1 and len(branch.bifurcations) == 1
    fold = folds[0]
    assert fold.located
    # located to locate_tolerance 1e-8 in arclength; p is quadratic there, r^2 linear
    assert fold.parameter == pytest.approx(-0.25, abs=1e-9)
    assert np.sum(fold.state**2) == pytest.approx(0.5, abs=1e-6)
    assert abs(fold.multipliers[0] - 1.0) < 1e-5  # mu = exp(2 pi (2 r^2 - 4 r^4)) -> 1
    # stable outer cycles (r^2 > 1/2), unstable inner ones
    np.testing.assert_array_equal(branch.stable, r2 > 0.5)
    # inner branch ends at the Hopf point mu = 0
    assert branch.status == 5
    assert branch.parameter[-1] == pytest.approx(0.0, abs=0.05)


def test_natural_continuation_stops_at_fold():
    # start on the outer branch at mu = -0.2 (r^2 = (1 + sqrt(0.2)) / 2)
    start = np.array([np.sqrt((1 + np.sqrt(0.2)) / 2), 0.0])
    branch = continue_periodic_orbits(bautin, start, 2 * np.pi, -0.2, (-1, 0.5),
                                      step=-0.02, method="natural", min_step=1e-3,
                                      max_iterations=6)
    assert branch.status == 2
    # cannot pass the fold: the last point lies within ~2 min_step of -1/4
    assert -0.25 <= branch.parameter[-1] < -0.248
    np.testing.assert_allclose(np.diff(branch.parameter) < 0, True)


def test_period_doubling_on_twisted_band():
    def rhs(state, p):
        return twisted_band(state, p, twist=True)

    branch = continue_periodic_orbits(rhs, np.array([1.0, 0.0, 0.0]), 2 * np.pi, -0.2,
                                      (-0.2, 0.2), step=0.05)
    np.testing.assert_allclose(branch.period, 2 * np.pi, rtol=1e-9)
    leading = branch.multipliers[:, 0]
    np.testing.assert_allclose(leading, -np.exp(2 * np.pi * branch.parameter), atol=1e-8)
    kinds = [b.kind for b in branch.bifurcations]
    assert kinds == ["period_doubling"]
    # test function prod(mu + 1) is linear in p near 0: located to ~1e-8
    assert branch.bifurcations[0].parameter == pytest.approx(0.0, abs=1e-7)
    assert abs(branch.bifurcations[0].multipliers[0] + 1.0) < 1e-6


def test_neimark_sacker_on_rotating_band():
    nu = 0.15

    def rhs(state, p):
        return twisted_band(state, p, twist=False, rotation=nu)

    branch = continue_periodic_orbits(rhs, np.array([1.0, 0.0, 0.0]), 2 * np.pi, -0.2,
                                      (-0.2, 0.2), step=0.05)
    kinds = [b.kind for b in branch.bifurcations]
    assert kinds == ["neimark_sacker"]
    point = branch.bifurcations[0]
    assert point.parameter == pytest.approx(0.0, abs=1e-7)
    # e^{2 pi (p +- i nu)} on the unit circle at angle 2 pi nu
    assert np.abs(point.multipliers) == pytest.approx([1.0, 1.0], abs=1e-6)
    assert abs(np.angle(point.multipliers[0])) == pytest.approx(2 * np.pi * nu, abs=1e-7)


@pytest.mark.parametrize("enforce", [False, True])
def test_symmetry_breaking_half_period_symmetric_cycle(enforce):
    symmetry = -np.eye(3)
    branch = continue_periodic_orbits(odd_system, np.array([1.0, 0.0, 0.0]), 2 * np.pi, -0.2,
                                      (-0.2, 0.2), step=0.05, symmetry=symmetry,
                                      enforce_half_period_symmetry=enforce)
    assert (branch.symmetry_kind == 2).all()
    np.testing.assert_allclose(branch.period, 2 * np.pi, rtol=1e-9)
    rho = branch.half_period_multipliers
    # rho = -e^{pi p} (antisymmetric w) and +e^{-2 pi} (radial)
    np.testing.assert_allclose(np.sort(rho.real, axis=1),
                               np.column_stack([-np.exp(np.pi * branch.parameter),
                                                np.full(branch.parameter.size,
                                                        np.exp(-2 * np.pi))]),
                               atol=1e-8)
    np.testing.assert_allclose(np.sort(np.abs(branch.multipliers), axis=1)[:, 1],
                               np.exp(2 * np.pi * branch.parameter), rtol=1e-7)
    assert [b.kind for b in branch.bifurcations] == ["symmetry_breaking"]
    assert branch.bifurcations[0].parameter == pytest.approx(0.0, abs=1e-7)
    np.testing.assert_array_equal(branch.stable, branch.parameter < 0)


def test_symmetry_breaking_pointwise_symmetric_cycle_and_without_symmetry():
    symmetry = np.diag([1.0, 1.0, -1.0])
    branch = continue_periodic_orbits(reflection_system, np.array([1.0, 0.0, 0.0]),
                                      2 * np.pi, -0.1, (-0.1, 0.1), step=0.05,
                                      symmetry=symmetry)
    assert (branch.symmetry_kind == 1).all()
    assert [b.kind for b in branch.bifurcations] == ["symmetry_breaking"]
    assert branch.bifurcations[0].parameter == pytest.approx(0.0, abs=1e-7)
    # the largest multiplier is the antisymmetric e^{2 pi p} (the other is e^{-4 pi})
    np.testing.assert_allclose(branch.multipliers[:, 0].real,
                               np.exp(2 * np.pi * branch.parameter), rtol=1e-7)
    assert all(orbit.multiplier_group[0] == -1 for orbit in branch.orbits)
    # the same branch without the symmetry: an unclassified branch point
    plain = continue_periodic_orbits(reflection_system, np.array([1.0, 0.0, 0.0]),
                                     2 * np.pi, -0.1, (-0.1, 0.1), step=0.05)
    assert [b.kind for b in plain.bifurcations] == ["branch_point"]
    assert plain.bifurcations[0].parameter == pytest.approx(0.0, abs=1e-7)


def test_roll_pitch_toy_branch_from_hopf_is_half_period_symmetric():
    from stabmap.numerics.hopf import locate_hopf

    from .test_hopf import roll_pitch_toy

    mirror = np.diag([-1.0, -1.0, 1.0, 1.0])
    hopf = locate_hopf(roll_pitch_toy, np.zeros(4), -0.2, 0.3, vectorized=True)
    start = 0.02
    guess = hopf_cycle_guess(hopf.equilibrium, hopf.right_eigenvector, hopf.frequency,
                             float(hopf.predicted_radius(start)))
    branch = continue_periodic_orbits(
        roll_pitch_toy, guess.state, guess.period, start, (0.0, 0.2), step=0.05,
        symmetry=mirror, vectorized=True, measure=lambda states: np.max(np.abs(states[:, 0])),
    )
    assert branch.status == 0 and branch.parameter.size >= 4
    # roll oscillation with x(t + T/2) = S x(t): pitch at twice the frequency
    assert (branch.symmetry_kind == 2).all()
    assert branch.stable.all() and branch.bifurcations == []
    # averaging: A^2 = 52 alpha / 11 (see test_hopf) up to a relative O(alpha)
    # correction, measured ~0.3 alpha here; a wrong centre-manifold term (e.g.
    # the pitch feedback dropped: A^2 = 4 alpha) would be off by ~4 alpha
    predicted = np.sqrt(52 * branch.parameter / 11)
    assert np.all(np.abs(branch.amplitude / predicted - 1) < branch.parameter)
    # the symmetric half-period shooting finds the same cycle at the last point
    last = branch.orbits[-1]
    enforced = find_periodic_orbit(roll_pitch_toy, last.state, last.period, last.parameter,
                                   symmetry=mirror, enforce_half_period_symmetry=True,
                                   vectorized=True)
    assert enforced.status == 0 and enforced.symmetry_kind == 2
    assert enforced.period == pytest.approx(last.period, rel=1e-9)
    np.testing.assert_allclose(np.abs(enforced.multipliers), np.abs(last.multipliers), atol=1e-8)


def test_imperfect_pitchfork_is_followed_not_jumped():
    # reflection_system + 0.001: the pitchfork at p = 0 unfolds; the branch from
    # p < 0 bends smoothly onto the z > 0 cycles and stays stable (its largest
    # multiplier approaches 1 but never crosses it). Without the step refinement
    # on a +1 crossing, step 0.1 jumps the gap onto the unstable z ~ 0 cycles,
    # faking a branch point (checked: it then ends unstable at z = -0.003).
    def rhs(state, p):
        return reflection_system(state, p) + np.array([0.0, 0.0, 0.001])

    branch = continue_periodic_orbits(rhs, np.array([1.0, 0.0, 0.0]), 2 * np.pi, -0.2,
                                      (-0.2, 0.3), step=0.1, max_step=0.2)
    assert branch.status == 0
    assert branch.bifurcations == []
    assert branch.stable.all()
    assert np.all(np.abs(branch.multipliers[:, 0]) < 1.0)
    # the cycle ends with z > 0 (on the side the perturbation favours)
    assert branch.state[-1, 2] > 0.5


def test_multiple_shooting_converges_on_unstable_time_reversed_van_der_pol():
    # mu = -1 is Van der Pol run backwards: the same closed curve reflected
    # (x, y) -> (x, -y), the same period, and reciprocal multiplier (~1163).
    stable = find_periodic_orbit(van_der_pol, np.array([2.0, 0.0]), 6.6, 1.0)
    samples = sample_orbit(van_der_pol, stable.state, stable.period, 1.0, samples=4)
    # segment starts of the reversed orbit, 2 % off
    guess = 1.02 * np.roll((samples * np.array([1.0, -1.0]))[::-1], 1, axis=0)
    single = find_periodic_orbit(van_der_pol, guess[0], 1.02 * stable.period, -1.0)
    # a 2 % error grows ~1000-fold over one period and the outer solutions
    # escape: single shooting fails, as a status
    assert single.status != 0
    multiple = find_periodic_orbit(van_der_pol, guess, 1.02 * stable.period, -1.0, segments=4)
    assert multiple.status == 0 and not multiple.stable
    assert multiple.period == pytest.approx(stable.period, rel=1e-9)
    # product = 1: the stable multiplier 8.6e-4 carries ~1e-9 absolute error,
    # ~1e-6 relative (measured 4e-6)
    assert abs(multiple.multipliers[0] * stable.multipliers[0] - 1.0) < 2e-5


def test_switch_to_period_doubled_branch():
    def rhs(state, p):
        return twisted_band(state, p, twist=True)

    primary = continue_periodic_orbits(rhs, np.array([1.0, 0.0, 0.0]), 2 * np.pi, -0.1,
                                       (-0.1, 0.1), step=0.05)
    (doubling,) = primary.bifurcations
    assert doubling.kind == "period_doubling" and doubling.located
    # the critical direction is the twisted normal direction (a~ at theta = theta0)
    assert abs(np.linalg.norm(doubling.direction) - 1.0) < 1e-12
    doubled = switch_branch(rhs, doubling, (0.0, 0.2), distance=0.05, step=0.05)
    assert doubled.status == 0 and doubled.parameter.size >= 3
    assert (doubled.parameter > 0).all()
    np.testing.assert_allclose(doubled.period, 4 * np.pi, rtol=1e-9)
    # z = sqrt(p) sin(theta / 2): half peak-to-peak of z = sqrt(p), to the
    # 256-sample resolution 1 - cos(pi / 256) ~ 8e-5
    np.testing.assert_allclose(doubled.amplitude[:, 2], np.sqrt(doubled.parameter), rtol=1e-4)
    expected = np.column_stack([np.exp(-8 * np.pi * doubled.parameter),
                                np.full(doubled.parameter.size, np.exp(-4 * np.pi))])
    np.testing.assert_allclose(np.abs(doubled.multipliers), expected, atol=1e-8)
    assert doubled.stable.all()  # supercritical


@pytest.mark.parametrize("enforce", [False, True])
def test_switch_to_asymmetric_branch_at_symmetry_breaking(enforce):
    from scipy.integrate import quad

    symmetry = -np.eye(3)
    primary = continue_periodic_orbits(odd_system, np.array([1.0, 0.0, 0.0]), 2 * np.pi, -0.1,
                                       (-0.1, 0.1), step=0.05, symmetry=symmetry,
                                       enforce_half_period_symmetry=enforce)
    (breaking,) = primary.bifurcations
    assert breaking.kind == "symmetry_breaking"
    # the critical direction is w (the antisymmetric rho = -1 eigenvector)
    assert abs(abs(breaking.direction[2]) - 1.0) < 1e-8
    branch = switch_branch(odd_system, breaking, (0.0, 0.15), distance=0.05, step=0.05,
                           symmetry=symmetry)
    assert branch.status == 0 and branch.parameter.size >= 3
    assert (branch.parameter > 0).all() and (branch.symmetry_kind == 0).all()
    np.testing.assert_allclose(branch.period, 2 * np.pi, rtol=1e-9)
    # exact cycle: u = 1/w^2 solves the linear u' = -2 a(t) u + 2 with
    # a = p + cos(2t)/2, t = theta; its pi-periodic solution by quadrature
    for p, state in zip(branch.parameter, branch.state, strict=True):
        def exponent(t, p=p):
            return 2 * p * t + 0.5 * np.sin(2 * t)

        theta = np.arctan2(state[1], state[0]) % np.pi
        full = quad(lambda t: 2 * np.exp(exponent(t)), 0, np.pi, epsabs=0, epsrel=1e-13)[0]
        u0 = full * np.exp(-2 * np.pi * p) / (1 - np.exp(-2 * np.pi * p))
        part = quad(lambda t: 2 * np.exp(exponent(t)), 0, theta, epsabs=0, epsrel=1e-13)[0]
        u = np.exp(-exponent(theta)) * (u0 + part)
        # Newton 1e-9 and rtol 1e-10; near p = 0 w ~ sqrt(p) is well conditioned
        assert abs(state[2]) == pytest.approx(1 / np.sqrt(u), rel=1e-7)


def test_periodic_extrema_interpolate_far_beyond_the_largest_sample():
    """An asymmetric sum of harmonics whose extrema are known to rounding.

    The exact extrema come from a root of the analytic derivative (brentq on a
    bracket from a fine grid), independent of the interpolation under test.
    """
    from scipy.optimize import brentq

    from stabmap.numerics.periodic_orbits.extrema import periodic_extrema

    def y(t):
        return 0.1 + 0.2 * np.sin(t) + 0.07 * np.cos(2 * t) + 0.03 * np.sin(3 * t + 0.4)

    def dy(t):
        return 0.2 * np.cos(t) - 0.14 * np.sin(2 * t) + 0.09 * np.cos(3 * t + 0.4)

    fine = np.linspace(0.0, 2 * np.pi, 20001)
    crossings = np.nonzero(np.sign(dy(fine[:-1])) != np.sign(dy(fine[1:])))[0]
    roots = [brentq(dy, fine[i], fine[i + 1], xtol=1e-15) for i in crossings]
    exact_max, exact_min = max(y(r) for r in roots), min(y(r) for r in roots)
    assert exact_max - exact_min > 0.3  # a real, asymmetric oscillation
    assert abs(exact_max + exact_min) > 0.05

    count = 256
    # an offset start so that no sample sits on an extremum
    samples = y(0.3 + 2 * np.pi * np.arange(count) / count)
    sampled_error = (exact_max - samples.max()) / exact_max
    assert sampled_error > 1e-6  # the old method: visibly low
    maximum, minimum = periodic_extrema(samples)
    # trigonometric interpolation of a degree-3 polynomial is exact: only rounding remains
    assert abs(maximum - exact_max) / exact_max < 1e-9
    assert abs(minimum - exact_min) / abs(exact_min) < 1e-9
    # batch independence: a row's answer is the same alone and in a stack
    stack = np.vstack([samples, 2 * samples, samples[::-1]])
    stacked_max, stacked_min = periodic_extrema(stack)
    assert stacked_max[0] == maximum and stacked_min[0] == minimum
    assert stacked_max[1] == pytest.approx(2 * exact_max, rel=1e-9)
    nan_max, _ = periodic_extrema(np.full(8, np.nan))
    assert np.isnan(nan_max)
