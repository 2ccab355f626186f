"""A non-uniform structure against an independent route (shooting) and the uniform model.

Critical thrusts are located here by bisection on the stability flag of the
structure's Galerkin matrix (test-side, 1e-12 relative), so the comparison does
not depend on the model's own search machinery.
"""

from __future__ import annotations

import numpy as np
import pytest

from stabmap.models import structure as st
from stabmap.numerics.beam_elements import refine_until_converged
from tests.validation import structure_shooting as ref

UNIFORM = st.Structure(length=1.0, stations=[0.0, 1.0], bending_stiffness=[1.0, 1.0],
                       mass_per_length=[1.0, 1.0])

# EI 3e6 -> 5e6 N m², m 60 -> 80 kg/m over 8 m, a 40 kg engine (J = 5 kg m²) at the gimbal:
# with K_theta = 0 its critical thrust is a genuine 1st/2nd coalescence (a heavier
# engine turns it into the first root running through zero)
TAPERED = st.Structure(length=8.0, stations=[0.0, 8.0], bending_stiffness=[3e6, 5e6],
                       mass_per_length=[60.0, 80.0],
                       point_masses=[{"station": 8.0, "mass": 40.0, "rotary_inertia": 5.0}])


def _reference_beam(structure: st.Structure) -> ref.TaperedBeam:
    model = st.build(structure)
    stiffness, mass, length = model.reference_stiffness, model.reference_mass, model.length
    tip = structure.point_masses[0] if structure.point_masses else None
    return ref.TaperedBeam(
        (structure.bending_stiffness[0] / stiffness, structure.bending_stiffness[-1] / stiffness),
        (structure.mass_per_length[0] / mass, structure.mass_per_length[-1] / mass),
        tip.mass / (mass * length) if tip else 0.0,
        tip.rotary_inertia / (mass * length**3) if tip else 0.0)


def _unstable(projection: st.ThrustProjection, thrust: float, gain: float,
              station: float) -> bool:
    matrix = st.constant_thrust_matrix(projection, thrust, gain, station)[0]
    if gain * thrust == 0.0:  # rigid rotation decoupled at zero (not vibratory)
        matrix = matrix[:-1, :-1]
    values = np.linalg.eigvals(matrix)
    coalesced = np.abs(values.imag) > 1e-9 * np.maximum(1.0, np.abs(values))
    return bool(np.any(coalesced) or np.any(values.real < 0.0))


def _critical(projection: st.ThrustProjection, gain: float, station: float,
              lower: float, upper: float) -> float:
    assert not _unstable(projection, lower, gain, station)
    assert _unstable(projection, upper, gain, station)
    while upper - lower > 1e-12 * upper:
        middle = 0.5 * (lower + upper)
        if _unstable(projection, middle, gain, station):
            upper = middle
        else:
            lower = middle
    return 0.5 * (lower + upper)


def test_uniform_structure_reproduces_converged_beal_critical_thrusts() -> None:
    projection = st.thrust_projection(UNIFORM)
    # converged values of docs/validation.md (collocation, Bessel root); 1e-6: the
    # issue's tolerance; the default basis is within 6.9e-7 / 7e-10 of them (measured,
    # docs/models/structure.md: the bare beam without control converges slowest in N)
    assert _critical(projection, 0.0, 0.5, 100.0, 115.0) == pytest.approx(109.6891920,
                                                                           rel=1e-6)
    assert _critical(projection, 1.0, 0.5, 20.0, 30.0) == pytest.approx(25.6381814, rel=1e-6)


def test_tapered_beam_with_tip_mass_frequencies_agree_with_shooting() -> None:
    projection = st.thrust_projection(TAPERED)
    beam = _reference_beam(TAPERED)
    for thrust, gain in ((0.0, 0.0), (40.0, 0.0), (20.0, 1.0)):
        matrix = st.constant_thrust_matrix(projection, thrust, gain, 0.4)[0]
        values = np.sort(np.linalg.eigvals(matrix).real)
        elastic = values[values > 1e-6][:3] * st.LAMBDA1_4
        for value in elastic:
            root = ref.frequency_root(beam, (value * (1 - 1e-5), value * (1 + 1e-5)), thrust,
                                      gain, 0.4)
            # 1e-6: the agreement; measured ~4e-9 (FE + modal truncation)
            assert value == pytest.approx(root, rel=1e-6)


def test_tapered_beam_with_tip_mass_coalescence_agrees_with_shooting() -> None:
    projection = st.thrust_projection(TAPERED)
    critical = _critical(projection, 0.0, 0.5, 100.0, 130.0)
    matrix = st.constant_thrust_matrix(projection, critical * (1 - 1e-9), 0.0, 0.5)[0]
    pair = np.sort(np.linalg.eigvals(matrix[:-1, :-1]).real)[0] * st.LAMBDA1_4
    thrust, double_root = ref.coalescence_thrust(_reference_beam(TAPERED), (critical, pair))
    # 1e-6: the agreement; measured 5e-9
    assert critical == pytest.approx(thrust, rel=1e-6)
    assert pair == pytest.approx(double_root, rel=1e-3)  # square-root branch: 1e-9 in T


@pytest.mark.parametrize(("gain", "station"), [(1.0, 0.5), (0.3, 0.1), (2.5, 0.9)])
def test_divergence_thrust_is_independent_of_gain_and_sensor(gain: float,
                                                             station: float) -> None:
    projection = st.thrust_projection(TAPERED)
    divergence = ref.divergence_thrust(_reference_beam(TAPERED), (5.0, 100.0))
    critical = _critical(projection, gain, station, 1.0, divergence * 1.01)
    # the first instability with control is the zero crossing (31.155); 1e-6 as above
    assert critical == pytest.approx(divergence, rel=1e-6)


def test_default_discretisation_is_converged() -> None:
    def evaluate(level: int) -> np.ndarray:
        projection = st.thrust_projection(TAPERED, modes=level)
        values = np.sort(np.linalg.eigvals(st.constant_thrust_matrix(
            projection, 40.0, 0.0, 0.5)[0, :-1, :-1]).real)[:3]
        return np.r_[_critical(projection, 0.0, 0.5, 100.0, 130.0), values]

    result = refine_until_converged(evaluate, [8, 12, 16, 24], rtol=1e-5)
    assert result.converged and result.level <= st.DEFAULT_MODES


def _shooting_axial_force(structure: st.Structure, omega: float, x: np.ndarray) -> np.ndarray:
    """Φ(x) of the bar by shooting: u' = N/EA, N' = −Ω² m u from the free nose (N = 0),
    N jumping by −Ω² m_k u_k at point masses; Φ = N / (total inertia force)."""
    from scipy.integrate import solve_ivp

    stations = np.asarray(structure.stations)
    ea = np.asarray(structure.axial_stiffness)
    mass = np.asarray(structure.mass_per_length)

    def rhs(position: float, z: np.ndarray) -> np.ndarray:
        return np.array([z[1] / np.interp(position, stations, ea),
                         -omega**2 * np.interp(position, stations, mass) * z[0]])

    points = sorted(structure.point_masses, key=lambda p: p.station)
    breaks = np.unique(np.r_[0.0, [p.station for p in points], structure.length])
    state = np.array([1.0, 0.0])
    samples: list[tuple[np.ndarray, np.ndarray]] = []
    for a, b in zip(breaks[:-1], breaks[1:], strict=True):
        for p in points:
            if p.station == a:
                state = state + np.array([0.0, -omega**2 * p.mass * state[0]])
        inside = x[(x > a) & (x < b)]
        solution = solve_ivp(rhs, (a, b), state, method="DOP853", rtol=1e-12, atol=1e-14,
                             t_eval=np.r_[inside, b])
        samples.append((inside, solution.y[1, :-1]))
        state = solution.y[:, -1]
    for p in points:
        if p.station == structure.length:
            state = state + np.array([0.0, -omega**2 * p.mass * state[0]])
    force = np.concatenate([n for _, n in samples])
    where = np.concatenate([s for s, _ in samples])
    return force[np.argsort(where)] / state[1]


def test_non_uniform_bar_force_agrees_with_shooting() -> None:
    structure = TAPERED.model_copy(update={
        "axial_stiffness": [4e6, 1e6],
        "point_masses": [*TAPERED.point_masses, st.PointMass(station=3.0, mass=25.0)]})
    model = st.build(structure)
    first = float(model.axial_frequencies(1)[0])
    x = np.array([0.5, 2.0, 2.99, 3.01, 6.0, 7.9])
    from stabmap.numerics.beam_elements import bar_axial_force

    for omega in (0.3 * first, 1.7 * first):
        mine = bar_axial_force(model.bar, np.array([omega]), x)[0]
        # 1e-6: quadratic elements at 240 elements against an adaptive integrator
        np.testing.assert_allclose(mine, _shooting_axial_force(structure, omega, x),
                                   rtol=1e-6, atol=1e-9)
