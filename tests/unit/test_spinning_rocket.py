"""Unit tests of the spinning-rocket model and the batched polynomial numerics."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from stabmap.models.spinning_rocket import boundary, classification, parameters
from stabmap.models.spinning_rocket import closed_forms as closed
from stabmap.models.spinning_rocket import equations as sr_equations
from stabmap.numerics import polynomial

DEFAULTS = {p.name: p.default for p in parameters.PARAMETERS if p.name not in ("spin", "speed")}
SOLVER = parameters.BoundarySolver()


EQUATIONS = (parameters.EQUATIONS_PRINTED, parameters.EQUATIONS_WHIRL_CORRECTED)


def _points(spin: np.ndarray, speed: np.ndarray, **overrides: float | str) -> dict:
    params = {**DEFAULTS, **overrides}
    points = {k: np.full(spin.size, v, dtype=float) for k, v in params.items()
              if k not in parameters.STRUCTURED_NAMES}
    points["stations"] = None
    points["equations"] = params["equations"]
    points["spin"] = spin
    points["speed"] = speed
    return points


# ---------------------------------------------------------------- numerics


def test_polynomial_roots_match_numpy_roots() -> None:
    rng = np.random.default_rng(1)
    coefficients = rng.normal(size=(50, 5)) + 1j * rng.normal(size=(50, 5))
    ours = polynomial.roots(coefficients)
    for row, found in zip(coefficients, ours, strict=True):
        reference = np.roots(row[::-1])
        distance = np.abs(found[:, None] - reference[None, :]).min(axis=1)
        # both are companion-matrix eigenvalues of well-separated random roots
        assert distance.max() < 1e-9


def test_polynomial_determinant_matches_numeric_determinant() -> None:
    rng = np.random.default_rng(2)
    matrix = rng.normal(size=(7, 3, 3, 3)) + 1j * rng.normal(size=(7, 3, 3, 3))
    det = polynomial.determinant(matrix)
    for x in (0.3, -1.7 + 0.4j, 2.0j):
        numeric = np.linalg.det(polynomial.evaluate(matrix, x))
        # exact expansion vs LU: agreement to rounding of O(10) numbers
        np.testing.assert_allclose(polynomial.evaluate(det, x), numeric, rtol=1e-11, atol=1e-11)


def test_characteristic_polynomial_matches_numpy_poly() -> None:
    rng = np.random.default_rng(3)
    matrices = rng.normal(size=(20, 4, 4)) + 1j * rng.normal(size=(20, 4, 4))
    ours = polynomial.characteristic_polynomial(matrices)
    for matrix, row in zip(matrices, ours, strict=True):
        # Faddeev-LeVerrier on 4x4 O(1) matrices: rounding-level agreement
        np.testing.assert_allclose(row[::-1], np.poly(matrix), rtol=1e-10, atol=1e-10)


# ---------------------------------------------------------------- model


@pytest.mark.parametrize("equations", EQUATIONS)
def test_state_matrix_roots_match_determinant_route(equations: str) -> None:
    rng = np.random.default_rng(4)
    spin = rng.uniform(-2.0, 2.0, 500)
    speed = rng.uniform(0.0, 5.0, 500)
    params = {**DEFAULTS, "magnus_force": 0.3, "magnus_moment": 0.04, "magnus_mode": 0.8,
              "inertia_ratio": 0.02, "equations": equations}
    damping, stiffness = sr_equations.equation_matrices(params, spin, speed)
    eig = np.linalg.eigvals(sr_equations.state_matrix(damping, stiffness))
    det_roots = polynomial.roots(sr_equations.characteristic_coefficients(damping, stiffness))
    # (companion route; the closed-form quartic route is tested below)
    distance = np.abs(eig[:, :, None] - det_roots[:, None, :]).min(axis=2)
    # two independent routes on O(1) roots; near-double roots at small speed
    # (the two rigid roots coincide at i0 = k_f = 0) lose half the digits
    assert distance.max() < 1e-6
    np.testing.assert_allclose(eig.real.max(axis=1), det_roots.real.max(axis=1), atol=1e-9)
    faddeev = polynomial.characteristic_polynomial(sr_equations.state_matrix(damping, stiffness))
    np.testing.assert_allclose(
        faddeev, sr_equations.characteristic_coefficients(damping, stiffness), atol=1e-12)


@pytest.mark.parametrize("equations", EQUATIONS)
def test_zero_speed_roots_are_the_analytic_spin_roots(equations: str) -> None:
    spin = np.array([0.3, 1.0, 1.7])
    params = {**DEFAULTS, "magnus_force": 0.2, "inertia_ratio": 0.05, "equations": equations}
    roots = sr_equations.eigenvalues(params, spin, np.zeros(3))
    for p, found in zip(spin, roots, strict=True):
        expected = np.array([-1j * p * (1 + params["mu"] * 0.2), -1j * p * (1 - 0.05),
                             1j * (-p + 1), 1j * (-p - 1)])
        distance = np.abs(found[:, None] - expected[None, :]).min(axis=0)
        assert distance.max() < 1e-12  # triangular system at U = 0: exact roots


def test_zero_speed_is_a_regular_point() -> None:
    spin = np.full(3, 1.2)
    at_zero = sr_equations.eigenvalues(DEFAULTS, spin, np.zeros(3))
    near = sr_equations.eigenvalues(DEFAULTS, spin, np.full(3, 1e-7))
    distance = np.abs(np.sort_complex(at_zero[0])[:, None] - near[0][None, :]).min(axis=1)
    assert distance.max() < 1e-6  # roots move O(speed) from the U = 0 roots


def test_growth_rate_is_even_in_spin() -> None:
    # conjugating Eqs. (23) and flipping eta maps P to -P: conjugate roots
    rng = np.random.default_rng(5)
    spin = rng.uniform(0, 2, 200)
    speed = rng.uniform(0, 4, 200)
    over = {"magnus_force": 0.3, "magnus_moment": 0.05, "magnus_mode": 0.5, "inertia_ratio": 0.1}
    plus = boundary.evaluate(_points(spin, speed, **over), SOLVER)
    minus = boundary.evaluate(_points(-spin, speed, **over), SOLVER)
    np.testing.assert_allclose(plus["growth_rate"], minus["growth_rate"], atol=1e-12)
    np.testing.assert_allclose(plus["frequency_inertial"], -minus["frequency_inertial"],
                               atol=1e-9)


def test_zero_spin_quartic_has_real_coefficients() -> None:
    damping, stiffness = sr_equations.equation_matrices(DEFAULTS, np.zeros(4),
                                                        np.linspace(0.5, 4, 4))
    coefficients = sr_equations.characteristic_coefficients(damping, stiffness)
    assert np.abs(coefficients.imag).max() < 1e-15  # Eq. (26): real quartic at P = 0


def test_evaluate_shapes_types_and_frames() -> None:
    spin = np.array([0.0, 0.5, 1.3, 0.5])
    speed = np.array([1.0, 3.0, 0.3, 0.0])
    result = boundary.evaluate(_points(spin, speed), SOLVER)
    for name in ("growth_rate", "stable", "frequency", "frequency_inertial",
                 "instability_type", "status"):
        assert result[name].shape == (4,)
    assert result["stable"].dtype == np.int8
    assert result["instability_type"].dtype == np.int8
    assert result["status"].dtype == np.int8
    np.testing.assert_allclose(result["frequency_inertial"] - result["frequency"], spin)
    assert list(result["stable"]) == [1, 0, 0, 1]
    # above Eq. (29)'s speed: divergence; spin beyond omega_B at low speed: whirl
    assert list(result["instability_mechanism"]) == [
        0, classification.TYPE_DIVERGENCE, classification.TYPE_WHIRL, 0]
    # the contract's instability_type: 2 for flutter and whirl alike
    assert list(result["instability_type"]) == [0, 1, 2, 0]


def test_equations_parameter_is_structured_and_defaults_to_printed() -> None:
    parameter = {p.name: p for p in parameters.PARAMETERS}["equations"]
    assert parameter.default == parameters.EQUATIONS_PRINTED
    assert parameter.kind is object and not parameter.sweepable
    # a missing key (older callers) is the printed form, bit for bit
    rng = np.random.default_rng(8)
    spin, speed = rng.uniform(-2, 2, 50), rng.uniform(0, 5, 50)
    legacy = {k: v for k, v in DEFAULTS.items() if k != "equations"}
    for a, b in zip(sr_equations.equation_matrices(legacy, spin, speed),
                    sr_equations.equation_matrices(DEFAULTS, spin, speed), strict=True):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="parameters.equations"):
        sr_equations.equation_matrices(dict(DEFAULTS, equations="corrected"), spin, speed)


def test_whirl_correction_changes_only_the_zeta_stiffness_column() -> None:
    rng = np.random.default_rng(9)
    spin, speed = rng.uniform(-2, 2, 50), rng.uniform(0, 5, 50)
    params = {**DEFAULTS, "magnus_force": 0.3, "magnus_moment": 0.04, "magnus_mode": 0.8,
              "inertia_ratio": 0.02}
    C0, K0 = sr_equations.equation_matrices(params, spin, speed)
    corrected = dict(params, equations=parameters.EQUATIONS_WHIRL_CORRECTED)
    C1, K1 = sr_equations.equation_matrices(corrected, spin, speed)
    np.testing.assert_array_equal(C0, C1)
    np.testing.assert_array_equal(K0[:, :, :2], K1[:, :, :2])
    # (D + j p) zeta: the added stiffness is j p times the aerodynamic damping
    # entry of zeta (Eq. 23c's Coriolis 2 j p is inertial, not aerodynamic)
    aero = C0[:, :, 2].copy()
    aero[:, 2] -= 2j * spin
    np.testing.assert_allclose(K1[:, :, 2] - K0[:, :, 2], 1j * spin[:, None] * aero,
                               rtol=0, atol=4e-15)  # the difference of O(1)-O(4) entries
    # and at P = 0 the two forms are the same equations
    zero = np.zeros(50)
    for a, b in zip(sr_equations.equation_matrices(params, zero, speed),
                    sr_equations.equation_matrices(
                        dict(params, equations=parameters.EQUATIONS_WHIRL_CORRECTED), zero, speed),
                    strict=True):
        np.testing.assert_array_equal(a, b)


def test_nonfinite_point_is_a_status_not_an_exception() -> None:
    result = boundary.evaluate(_points(np.array([0.5, np.nan]), np.array([1.0, 1.0])), SOLVER)
    assert list(result["status"]) == [0, 2]


def test_station_sums_of_example_1() -> None:
    stations = [parameters.Station(name="nose", CL=2.0, Cm=0.9, mode=1.0, mode_slope=0.0),
                parameters.Station(name="tail", CL=8.0, Cm=-2.8, mode=1.0, mode_slope=0.0)]
    sums = parameters.station_sums(stations)
    assert sums["CL_sum"] == pytest.approx(10.0, abs=1e-14)
    assert sums["Cm_sum"] == pytest.approx(-1.9, abs=1e-14)
    # Cm_d = sum Cm d with d = Cm/CL
    assert sums["Cm_d_sum"] == pytest.approx(0.9**2 / 2 + 2.8**2 / 8, abs=1e-14)


def test_station_arm_and_moment_must_agree() -> None:
    bad = [parameters.Station(CL=2.0, Cm=0.9, arm=0.5, mode=1.0, mode_slope=0.0)]
    with pytest.raises(ValueError, match=r"parameters.stations\[0\].Cm"):
        parameters.station_sums(bad)
    none = [parameters.Station(CL=2.0, mode=1.0, mode_slope=0.0)]
    with pytest.raises(ValueError, match=r"parameters.stations\[0\]"):
        parameters.station_sums(none)


def test_prepare_forms_sums_and_rejects_conflicts() -> None:
    stations = [parameters.Station(CL=2.0, arm=0.45, mode=1.2, mode_slope=11.5),
                parameters.Station(CL=8.0, arm=-0.35, mode=0.6, mode_slope=-9.8)]
    fixed = dict(DEFAULTS, stations=stations)
    prepared = parameters.prepare(dict(fixed))
    assert prepared["CL_f_sum"] == pytest.approx(2 * 1.2 + 8 * 0.6)
    conflicting = dict(fixed, CL_sum=12.0)
    with pytest.raises(ValueError, match="parameters.CL_sum"):
        parameters.prepare(conflicting)
    swept = {k: v for k, v in fixed.items() if k != "Cm_sum"}
    with pytest.raises(ValueError, match="parameters.stations"):
        parameters.prepare(swept)


def test_station_schema_forbids_unknown_keys() -> None:
    with pytest.raises(Exception, match="extra"):
        parameters.Station(CL=1.0, Cm=0.1, mode=1.0, mode_slope=0.0, lift=3.0)


def test_finalize_locates_edges_to_tolerance() -> None:
    spin = np.linspace(0.0, 1.4, 8)
    speed = np.linspace(0.0, 4.0, 21)
    grid_spin, grid_speed = np.meshgrid(spin, speed, indexing="ij")
    result = boundary.evaluate(_points(grid_spin.ravel(), grid_speed.ravel()), SOLVER)
    grid = {k: v.reshape(grid_spin.shape) for k, v in result.items()}

    def batch(points: dict) -> dict:
        return boundary.evaluate(points, SOLVER)

    final = boundary.finalize({"spin": spin, "speed": speed}, dict(DEFAULTS), SOLVER, grid, batch)
    lo = final.variables["unstable_lo"]
    assert lo.shape[0] == spin.size
    edge = lo[0, 0]
    # the edge must straddle the sign change of the growth rate within 1e-8
    inside = boundary.evaluate(_points(np.zeros(2), np.array([edge - 1e-8, edge + 1e-8])), SOLVER)
    assert list(inside["stable"]) == [1, 0]
    names = {v.name for v in final.descriptions}
    assert {"unstable_lo", "unstable_hi", "critical_speed", "critical_spin",
            "overlay_empirical_eq84", "overlay_whirl_eq54"} <= names
    for variable in final.descriptions:
        assert final.variables[variable.name].ndim == len(variable.dims)
    assert final.attributes["divergence_speed_exact"] == pytest.approx(edge, abs=1e-7)


def test_models_and_numerics_import_no_io_layers() -> None:
    forbidden = {"h5py", "matplotlib", "typer", "yaml", "stabmap.case", "stabmap.sweep",
                 "stabmap.store"}
    package = Path(closed.__file__).parent
    for path in [*sorted(package.glob("*.py")), Path(polynomial.__file__)]:
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            else:
                continue
            for name in names:
                assert not any(name == f or name.startswith(f + ".") for f in forbidden), name


def test_rigid_flutter_ratio_needs_condition_39() -> None:
    params = {**DEFAULTS, "magnus_moment": 0.0, "inertia_ratio": 0.05}
    assert closed.rigid_condition_eq39(params) < 0
    assert np.isnan(closed.rigid_flutter_ratio_eq40(params))


def test_plot_boundary_writes_png(tmp_path: Path) -> None:
    from stabmap.plots.spinning_rocket import plot_boundary
    from stabmap.result import Result

    spin = np.linspace(0.0, 1.4, 6)
    speed = np.linspace(0.0, 4.0, 9)
    grid_spin, grid_speed = np.meshgrid(spin, speed, indexing="ij")
    values = boundary.evaluate(_points(grid_spin.ravel(), grid_speed.ravel(), magnus_moment=0.05),
                         SOLVER)
    grid = {k: v.reshape(grid_spin.shape) for k, v in values.items()}
    params = dict(DEFAULTS, magnus_moment=0.05)
    final = boundary.finalize({"spin": spin, "speed": speed}, params, SOLVER, grid,
                        lambda points: boundary.evaluate(points, SOLVER))
    data = {**grid, **final.variables, "spin": spin, "speed": speed}
    dims = {name: ("spin", "speed") for name in grid}
    dims.update({v.name: v.dims for v in final.descriptions})
    for coordinate in final.coordinates:
        data[coordinate.name] = coordinate.values
        dims[coordinate.name] = (coordinate.name,)
    result = Result(attrs={"model": "spinning-rocket", "analysis": "boundary",
                           **final.attributes},
                    data=data, dims=dims, axes=("spin", "speed"), parameters=params)
    path = tmp_path / "chart.png"
    plot_boundary(result, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_quartic_roots_match_companion_roots_including_multiple_roots() -> None:
    rng = np.random.default_rng(6)
    chosen = rng.normal(size=(300, 4)) + 1j * rng.normal(size=(300, 4))
    chosen[:50, 1] = chosen[:50, 0]  # exact double roots: take the fallback
    chosen[50:100, 1] = chosen[50:100, 0] + 1e-5  # nearly double
    coefficients = np.stack([np.poly(row)[::-1] for row in chosen])
    found = polynomial.quartic_roots(coefficients)
    distance = np.abs(found[:, :, None] - chosen[:, None, :]).min(axis=1)
    # simple roots to rounding; a double root is ill-conditioned for any
    # polynomial root finder: rounding eps of O(10) coefficients moves it by
    # sqrt(10 eps) ~ 5e-8, times O(1) factors
    assert distance[100:].max() < 1e-10
    assert distance[:100].max() < 1e-6


@pytest.mark.parametrize("equations", EQUATIONS)
def test_explicit_and_leibniz_determinants_agree(equations: str) -> None:
    rng = np.random.default_rng(7)
    spin = rng.uniform(-2.0, 2.0, 100)
    speed = rng.uniform(0.0, 5.0, 100)
    params = {**DEFAULTS, "magnus_force": 0.3, "magnus_moment": 0.04, "magnus_mode": 0.8,
              "inertia_ratio": 0.02, "equations": equations}
    damping, stiffness = sr_equations.equation_matrices(params, spin, speed)
    np.testing.assert_allclose(sr_equations.characteristic_coefficients(damping, stiffness),
                               sr_equations.characteristic_coefficients_leibniz(damping, stiffness),
                               atol=1e-13)  # same exact expansion, summed differently


@pytest.mark.parametrize("equations", EQUATIONS)
def test_quartic_and_eigenvalue_methods_give_the_same_map(equations: str) -> None:
    spin = np.repeat(np.linspace(0.0, 1.5, 31), 41)
    speed = np.tile(np.linspace(0.0, 4.0, 41), 31)
    over = {"magnus_moment": 0.05, "magnus_force": 0.5, "magnus_mode": 1.0,
            "inertia_ratio": 0.02, "equations": equations}
    quartic = boundary.evaluate(_points(spin, speed, **over),
                                parameters.BoundarySolver(method="quartic"))
    eig = boundary.evaluate(_points(spin, speed, **over),
                            parameters.BoundarySolver(method="eigenvalues"))
    # two independent root routes: agreement to rounding of O(1) roots
    np.testing.assert_allclose(quartic["growth_rate"], eig["growth_rate"], atol=1e-12)
    np.testing.assert_allclose(quartic["frequency"], eig["frequency"], atol=1e-9)
    np.testing.assert_array_equal(quartic["instability_type"], eig["instability_type"])


def test_plot_boundary_one_axis_sweep(tmp_path: Path) -> None:
    from stabmap.plots.spinning_rocket import plot_boundary
    from stabmap.result import Result

    speed = np.linspace(0.0, 4.0, 9)
    values = boundary.evaluate(_points(np.zeros(9), speed), SOLVER)
    data = {**values, "speed": speed}
    dims = {name: ("speed",) for name in data}
    result = Result(attrs={"model": "spinning-rocket", "analysis": "boundary"}, data=data,
                    dims=dims, axes=("speed",), parameters=dict(DEFAULTS))
    path = tmp_path / "line.png"
    plot_boundary(result, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_finalize_skips_overlays_when_a_vehicle_parameter_is_swept() -> None:
    mu = np.array([5e-4, 1e-3])
    speed = np.linspace(0.0, 4.0, 11)
    grid_mu, grid_speed = np.meshgrid(mu, speed, indexing="ij")
    fixed = {k: v for k, v in DEFAULTS.items() if k != "mu"}
    points = _points(np.zeros(grid_mu.size), grid_speed.ravel())
    points["mu"] = grid_mu.ravel()
    values = boundary.evaluate(points, SOLVER)
    grid = {k: v.reshape(grid_mu.shape) for k, v in values.items()}
    final = boundary.finalize({"mu": mu, "speed": speed}, dict(fixed, spin=0.0), SOLVER, grid,
                        lambda q: boundary.evaluate(q, SOLVER))
    assert "mu" in final.attributes["overlays"]
    assert final.variables["unstable_lo"].shape[0] == 2
    # divergence speed scales as mu^(-1/2) to leading order (Eq. 29): at
    # mu = 5e-4 it lies beyond the grid, at 1e-3 at 2.849
    assert np.isnan(final.variables["critical_speed"][0])
    assert final.variables["critical_speed"][1] == pytest.approx(2.8493, abs=1e-4)
