"""The ``structure`` schema, its finite-element model and mass properties."""

from __future__ import annotations

import numpy as np
import pydantic
import pytest

from stabmap.models import structure as st
from stabmap.numerics import beam_elements as fe
from stabmap.numerics.beam_modes import free_free_eigenvalues, free_free_modes

ISSUE_EXAMPLE = {
    "length": 12.0,
    "stations": [0.0, 2.0, 6.0, 10.0, 12.0],
    "bending_stiffness": [2.0e6, 6.0e6, 8.0e6, 8.0e6, 5.0e6],
    "mass_per_length": [40.0, 90.0, 110.0, 100.0, 70.0],
    "axial_stiffness": [1.0e9, 1.0e9, 1.0e9, 1.0e9, 1.0e9],
    "point_masses": [{"station": 12.0, "mass": 180.0, "rotary_inertia": 20.0},
                     {"station": 1.0, "mass": 60.0}],
}

UNIFORM = st.Structure(length=1.0, stations=[0.0, 1.0], bending_stiffness=[1.0, 1.0],
                       mass_per_length=[1.0, 1.0])


def _error(change: dict) -> dict:
    data = {**ISSUE_EXAMPLE, **change}
    with pytest.raises(pydantic.ValidationError) as caught:
        st.Structure.model_validate(data)
    return dict(caught.value.errors()[0])


def test_issue_example_is_valid_with_defaults() -> None:
    structure = st.Structure.model_validate(ISSUE_EXAMPLE)
    assert structure.point_masses[1].rotary_inertia == 0.0
    minimal = st.Structure.model_validate({k: ISSUE_EXAMPLE[k] for k in (
        "length", "stations", "bending_stiffness", "mass_per_length")})
    assert minimal.axial_stiffness is None and minimal.point_masses == []


@pytest.mark.parametrize(("change", "location"), [
    ({"stations": [0.0, 2.0, 2.0, 10.0, 12.0]}, ("stations", 2)),
    ({"stations": [0.0, 2.0, 6.0, 5.0, 12.0]}, ("stations", 3)),
    ({"stations": [1.0, 2.0, 6.0, 10.0, 12.0]}, ("stations", 0)),
    ({"stations": [0.0, 2.0, 6.0, 10.0, 11.0]}, ("stations", 4)),
    ({"bending_stiffness": [2.0e6, 6.0e6, 8.0e6, 8.0e6]}, ("bending_stiffness",)),
    ({"mass_per_length": [40.0, 90.0, 110.0, 100.0, 70.0, 1.0]}, ("mass_per_length",)),
    ({"axial_stiffness": [1.0e9, 1.0e9]}, ("axial_stiffness",)),
    ({"bending_stiffness": [2.0e6, 6.0e6, 0.0, 8.0e6, 5.0e6]}, ("bending_stiffness", 2)),
    ({"mass_per_length": [40.0, -90.0, 110.0, 100.0, 70.0]}, ("mass_per_length", 1)),
    ({"axial_stiffness": [1.0e9, 1.0e9, 1.0e9, 1.0e9, -1.0]}, ("axial_stiffness", 4)),
    ({"point_masses": [{"station": 1.0, "mass": -5.0}]}, ("point_masses", 0, "mass")),
    ({"point_masses": [{"station": 1.0, "mass": 5.0, "rotary_inertia": -1.0}]},
     ("point_masses", 0, "rotary_inertia")),
    ({"point_masses": [{"station": 1.0, "mass": 5.0}, {"station": 12.5, "mass": 1.0}]},
     ("point_masses", 1, "station")),
    ({"length": -1.0}, ("length",)),
    ({"stations": [0.0]}, ("stations",)),
    ({"point_masses": [{"station": 1.0, "mass": 5.0, "inertia": 1.0}]},
     ("point_masses", 0, "inertia")),
    ({"stiffness": 1.0}, ("stiffness",)),
    ({"bending_stiffness": [2.0e6, 6.0e6, 1.0, 8.0e6, 5.0e6]}, ("bending_stiffness", 2)),
    ({"mass_per_length": [40.0, 90.0, 110.0, 100.0, 1e31]}, ("mass_per_length", 4)),
    ({"point_masses": [{"station": 1.0, "mass": 1e10}]}, ("point_masses", 0, "mass")),
    ({"point_masses": [{"station": 1.0, "mass": 1.0, "rotary_inertia": 1e12}]},
     ("point_masses", 0, "rotary_inertia")),
    ({"stations": list(np.linspace(0.0, 12.0, 201))}, ("stations",)),
    ({"bending_stiffness": [2.0e6, 6.0e6, float("nan"), 8.0e6, 5.0e6]},
     ("bending_stiffness", 2)),
])
def test_bad_structures_name_the_field(change: dict, location: tuple) -> None:
    error = _error(change)
    assert tuple(error["loc"]) == location
    assert error["msg"]


def test_messages_say_what_was_expected() -> None:
    assert "ascending" in _error({"stations": [0.0, 2.0, 2.0, 10.0, 12.0]})["msg"]
    assert "5 values" in _error({"bending_stiffness": [1.0, 2.0]})["msg"]
    assert "on the body" in _error({"point_masses": [{"station": -1.0, "mass": 1.0}]})["msg"]


def test_mass_properties_by_hand() -> None:
    # m = 2 kg/m on [0, 4] plus 8 kg at x = 4 with J = 3 kg m²: M = 16 kg,
    # x_cg = (2*4*2 + 8*4)/16 = 3 m, I = ∫2(x-3)² + 8*1 + 3 = 2*(1 + 27)/3 + 11
    structure = st.Structure(length=4.0, stations=[0.0, 4.0], bending_stiffness=[1.0, 1.0],
                             mass_per_length=[2.0, 2.0],
                             point_masses=[{"station": 4.0, "mass": 8.0, "rotary_inertia": 3.0}])
    model = st.build(structure, 40)
    assert model.total_mass == pytest.approx(16.0, rel=1e-14)
    assert model.centre_of_mass == pytest.approx(3.0, rel=1e-14)
    assert model.pitch_inertia == pytest.approx(2 * 28 / 3 + 11, rel=1e-14)
    # the consistent mass matrix carries the same totals (rigid modes)
    rigid = model.rigid_modes()
    assert rigid[:, 0] @ model.beam.mass @ rigid[:, 0] == pytest.approx(16.0, rel=1e-12)
    assert rigid[:, 0] @ model.beam.mass @ rigid[:, 1] == pytest.approx(0.0, abs=1e-12)
    assert rigid[:, 1] @ model.beam.mass @ rigid[:, 1] == pytest.approx(model.pitch_inertia,
                                                                       rel=1e-12)
    # the axial load jumps by the point mass share just ahead of the engine
    assert model.load_fraction(np.array(4.0 - 1e-12)) == pytest.approx(0.5, rel=1e-9)


def test_load_fraction_jumps_at_an_interior_point_mass() -> None:
    mass = fe.PiecewiseLinear(np.array([0.0, 2.0]), np.array([1.0, 3.0]))  # 4 kg
    points = fe.PointMasses(np.array([1.0]), np.array([4.0]), np.array([0.0]))
    p = fe.load_fraction_ahead(np.array([1.0 - 1e-12, 1.0 + 1e-12, 2.0]), mass, points)
    # ∫0^1 (1 + x) = 1.5 kg ahead of x = 1: 1.5/8 then (1.5 + 4)/8, total 1
    assert p == pytest.approx([1.5 / 8, 5.5 / 8, 1.0], abs=1e-11)


def test_uniform_free_free_mode_matches_closed_form() -> None:
    model = st.build(UNIFORM)
    omega_sq, shapes = model.free_free_modes(3)
    # λn⁴ = ω² m l⁴/EI; the FE error at 240 elements is ~1e-9 (h⁴)
    assert omega_sq**0.25 == pytest.approx(free_free_eigenvalues(3), rel=1e-7)
    assert omega_sq[0] ** 0.25 == pytest.approx(4.7300407, abs=1e-6)
    stations = np.array([0.0, 0.2, 0.5, 0.77, 1.0])
    values = model.beam.rows(stations) @ shapes
    exact = free_free_modes(3, stations)
    sign = np.sign(values[0] / exact[0])
    # 1e-6: the issue's tolerance; both are normalised to ∫ m φ² = 1 (m = l = 1)
    np.testing.assert_allclose(values * sign, exact, atol=1e-6)


def test_uniform_bar_axial_force_is_beal_eq8() -> None:
    one = fe.PiecewiseLinear(np.array([0.0, 1.0]), np.ones(2))
    bar = fe.assemble_bar(fe.refined_mesh(1.0, [], 60), one, one)
    assert fe.bar_free_free_frequencies(bar, 3) / np.pi == pytest.approx([1, 2, 3], rel=1e-6)
    x = np.linspace(0.05, 1.0, 7)
    k = np.array([0.0, 1.3, 4.0])
    phi = fe.bar_axial_force(bar, k, x)
    np.testing.assert_allclose(phi[0], x, rtol=1e-14)
    np.testing.assert_allclose(phi[1:], np.sin(np.outer(k[1:], x)) / np.sin(k[1:, None]),
                               rtol=1e-6)
    assert np.all(np.isinf(fe.bar_axial_force(bar, fe.bar_free_free_frequencies(bar, 1), x)))


def test_bar_force_tends_to_rigid_distribution_with_point_masses() -> None:
    stiffness = fe.PiecewiseLinear(np.array([0.0, 3.0]), np.array([2e8, 1e8]))
    mass = fe.PiecewiseLinear(np.array([0.0, 3.0]), np.array([50.0, 20.0]))
    points = fe.PointMasses(np.array([1.0, 3.0]), np.array([30.0, 40.0]), np.zeros(2))
    bar = fe.assemble_bar(fe.refined_mesh(3.0, [1.0], 60), stiffness, mass, points)
    x = np.array([0.5, 0.99, 1.01, 2.9])
    slow = fe.bar_axial_force(bar, np.array([1e-3]), x)[0]
    np.testing.assert_allclose(slow, fe.load_fraction_ahead(x, mass, points), rtol=1e-9)


def test_refine_until_converged_stops_at_the_first_small_change() -> None:
    result = fe.refine_until_converged(lambda n: np.array([1.0 + 1.0 / n**4]),
                                       [2, 4, 8, 16, 32, 64], rtol=1e-5)
    # changes: 16 -> 32 is 1.4e-5, 32 -> 64 is 8.9e-7
    assert result.converged and result.level == 64
    assert not fe.refine_until_converged(lambda n: np.array([1.0 / n]), [1, 2, 4]).converged


def test_uniform_structure_reproduces_uniform_galerkin_matrices() -> None:
    from stabmap.models.beam_thrust import matrices as beam_thrust

    thrust = np.array([0.0, 30.0, 109.0])
    gain = np.array([0.0, 1.0, 0.3])
    station = np.array([0.5, 0.5, 0.2])
    projection = st.thrust_projection(UNIFORM, modes=5, enriched=False)
    mine = np.linalg.eigvals(st.constant_thrust_matrix(projection, thrust, gain, station))
    theirs = np.linalg.eigvals(beam_thrust.constant_thrust_matrix(5, thrust, gain, station))
    # same Galerkin space (rigid + 5 free-free modes): FE modes vs closed form, 1e-7
    np.testing.assert_allclose(np.sort_complex(mine), np.sort_complex(theirs), rtol=1e-7,
                               atol=1e-7)


def test_uniform_first_bending_mode_in_tomita_normalisation() -> None:
    # 3 m, 40 kg/m uniform: f must be the closed-form mode with ∫ φ² dξ = 1
    structure = st.Structure(length=3.0, stations=[0.0, 3.0], bending_stiffness=[2e5, 2e5],
                             mass_per_length=[40.0, 40.0])
    mode = st.first_bending_mode(structure)
    lam = (mode.angular_frequency**2 * 40.0 * 3.0**4 / 2e5) ** 0.25
    assert lam == pytest.approx(4.7300407, abs=1e-6)
    assert mode.generalised_mass == pytest.approx(120.0, rel=1e-12)
    assert mode.centre_of_mass == pytest.approx(1.5, rel=1e-14)
    assert mode.gyration_sq == pytest.approx(1.0 / 12.0, rel=1e-12)
    xi = np.array([0.0, 0.1, 0.35, 0.5, 0.95, 1.0])
    f, fp = mode.values(3.0 * xi)
    # 1e-6: the issue's tolerance; x_T points forward, so f' = -dφ/dξ
    np.testing.assert_allclose(f, free_free_modes(1, xi)[:, 0], atol=1e-6)
    np.testing.assert_allclose(fp, -free_free_modes(1, xi, 1)[:, 0], atol=1e-6)


def _closed_form_dofs(beam: fe.BeamMatrices, modes: int, length: float) -> np.ndarray:
    """DOFs (w, dw/dx per node) of the closed-form modes φn(x/l): their Hermite interpolant."""
    xi = beam.nodes / length
    dofs = np.zeros((beam.size, modes))
    dofs[0::2] = free_free_modes(modes, xi)
    dofs[1::2] = free_free_modes(modes, xi, 1) / length
    return dofs


@pytest.mark.parametrize("elements", [240, 480])
def test_first_bending_mode_shape_and_slope_to_round_off(elements: int) -> None:
    # the mode of the Tomita test above on 601 stations.  f: the closed form to
    # 1e-8, above the interpolation error max|φ⁗| h⁴/384 = 7.8e-10 at 240
    # elements (measured 4.2e-10; 3.8e-11 at 480); the eigensolver on (K, M)
    # gave 4e-8..4.5e-7 at 240 and 7e-6 at 480, by BLAS kernel.  f': against
    # the slope of the closed form's Hermite interpolant, which removes the
    # O(h³) interpolation error of a cubic's slope (0.008 h³ max|φ⁗| =
    # 5.8e-7 at 240) and leaves the nodal error (h⁴, measured 2.0e-9 and
    # 2.2e-10) and round-off; the eigensolver gave 1e-6..4e-6 and 3e-5
    structure = st.Structure(length=3.0, stations=[0.0, 3.0], bending_stiffness=[2e5, 2e5],
                             mass_per_length=[40.0, 40.0])
    mode = st.first_bending_mode(structure, elements)
    xi = np.linspace(0.0, 1.0, 601)
    f, fp = mode.values(3.0 * xi)
    np.testing.assert_allclose(f, free_free_modes(1, xi)[:, 0], rtol=0, atol=1e-8)
    beam = st.build(structure, elements).beam
    interpolant = -3.0 * beam.rows(3.0 * xi, 1) @ _closed_form_dofs(beam, 1, 3.0)[:, 0]
    np.testing.assert_allclose(fp, interpolant, rtol=0, atol=1e-8)


@pytest.mark.parametrize("count", [3, 24])
def test_free_free_modes_shapes_and_slopes_to_round_off(count: int) -> None:
    # modes 1-3 of the unit uniform beam at 480 elements, on 1201 stations:
    # nodal (h⁴) errors measured 2.8e-11/2.0e-10/7.7e-10 in φ and
    # 2.1e-10/1.6e-9/8.5e-9 in φ' (whatever the count); 1e-8 and 2e-8 hold
    # them with margin.  The eigensolver on (K, M) gave φ' errors of 9e-7
    # (24 modes) to 2e-5 (3 modes): round-off ∝ (element count)⁴
    model = st.build(UNIFORM, 480)
    omega_sq, shapes = model.free_free_modes(count)
    assert omega_sq[:3] ** 0.25 == pytest.approx(free_free_eigenvalues(3), rel=1e-9)
    xi = np.linspace(0.0, 1.0, 1201)
    exact = _closed_form_dofs(model.beam, 3, 1.0)
    np.testing.assert_allclose(model.beam.rows(xi) @ shapes[:, :3], free_free_modes(3, xi),
                               rtol=0, atol=1e-8)
    np.testing.assert_allclose(model.beam.rows(xi, 1) @ shapes[:, :3],
                               model.beam.rows(xi, 1) @ exact, rtol=0, atol=2e-8)


def test_stiffness_is_the_gram_matrix_of_its_factor() -> None:
    # piecewise-linear EI over 5 stations and two point masses (which enter M only)
    model = st.build(st.Structure.model_validate(ISSUE_EXAMPLE))
    factor = model.beam.stiffness_factor
    stiffness = model.beam.stiffness
    assert factor.shape == (4 * (len(model.beam.nodes) - 1), model.beam.size)
    np.testing.assert_allclose(factor.T @ factor, stiffness, rtol=0,
                               atol=1e-15 * np.abs(stiffness).max())
    assert np.abs(factor @ model.rigid_modes()).max() < 1e-12 * np.abs(factor).max()


def test_tomita_station_sums_by_hand() -> None:
    structure = st.Structure(length=2.0, stations=[0.0, 2.0], bending_stiffness=[1e5, 1e5],
                             mass_per_length=[10.0, 10.0])
    mode = st.first_bending_mode(structure)
    position = np.array([0.2, 1.9])
    sums = st.tomita_station_sums(mode, position, np.array([2.0, 8.0]))
    f, fp = mode.values(position)
    arm = np.array([0.4, -0.45])  # (x_cg - x)/l with x_cg = 1 m
    moment = np.array([2.0, 8.0]) * arm
    assert sums["Cm_sum"] == pytest.approx(moment.sum(), rel=1e-14)
    assert sums["Cm_d_sum"] == pytest.approx(moment @ arm, rel=1e-14)
    assert sums["CL_ffp_sum"] == pytest.approx(2 * f[0] * fp[0] + 8 * f[1] * fp[1], rel=1e-14)
    assert st.density_ratio(mode, 1.2, 0.5) == pytest.approx(1.2 * 0.5 * 2.0 / 40.0)


def test_uniform_structure_reproduces_uniform_pulsating_matrix() -> None:
    from stabmap.models.beam_thrust import matrices as beam_thrust

    # EA/m = 1e4 (l = 1): ω_L = 100 π; σ̄ = Ω/ω_L = 0.37 and the rigid limit
    structure = UNIFORM.model_copy(update={"axial_stiffness": [1e4, 1e4]})
    projection = st.thrust_projection(structure, modes=5, enriched=False)
    omega_l = float(st.build(structure).axial_frequencies(1)[0])
    assert omega_l == pytest.approx(100 * np.pi, rel=1e-7)
    ratio = np.array([0.0, 0.37])
    shape = projection.axial_force_shape(ratio * omega_l)
    thrust, gain, station = np.array([20.0, 20.0]), np.array([0.5, 0.5]), np.array([0.3, 0.3])
    mine = thrust[:, None, None] * (projection.pulsating_axial(shape)
                                    + gain[:, None, None] * projection.control(station))
    forcing = ratio * omega_l / st.build(structure).reference_frequency
    # Ω̄ ω_ref recovers Ω to rounding: 1e-12
    np.testing.assert_allclose(
        st.pulsating_thrust_matrix(projection, thrust, gain, station, forcing), mine,
        rtol=1e-12, atol=1e-12 * np.abs(mine).max())
    assert st.axial_resonance(projection, forcing, 1e-9).tolist() == [False, False]
    assert st.axial_resonance(projection, [omega_l / st.build(structure).reference_frequency],
                              1e-9).tolist() == [True]
    theirs = beam_thrust.pulsating_thrust_matrix(5, thrust, gain, station, ratio)
    # same Galerkin space; FE modes and the quadratic-element bar force, 1e-6
    np.testing.assert_allclose(mine, theirs, rtol=1e-6, atol=1e-6 * np.abs(theirs).max())


SOUNDING_ROCKET = st.Structure(
    length=8.0, stations=[0.0, 1.5, 6.5, 8.0], bending_stiffness=[3.0e5, 2.5e6, 2.5e6, 1.5e6],
    mass_per_length=[12.0, 35.0, 35.0, 25.0],
    point_masses=[{"station": 0.8, "mass": 45.0, "rotary_inertia": 1.5},
                  {"station": 2.0, "mass": 15.0},
                  {"station": 8.0, "mass": 120.0, "rotary_inertia": 6.0}])


@pytest.mark.parametrize("thrust", [1e-9, 1e-6, 1e-3])
def test_controlled_rotation_is_stable_at_vanishing_thrust(thrust: float) -> None:
    # the rigid rotation's ω² is T̄ Kθ (l − x_cg) w'(x_G)/I_cg to first order: > 0;
    # rounding in the projected stiffness once made it negative at T̄ ~ 1e-9
    projection = st.thrust_projection(SOUNDING_ROCKET)
    values = np.linalg.eigvals(st.constant_thrust_matrix(projection, thrust, 1.5, 0.3)[0])
    assert np.all(np.abs(values.imag) <= 1e-9 * np.maximum(1.0, np.abs(values)))
    assert np.all(values.real > 0.0)
