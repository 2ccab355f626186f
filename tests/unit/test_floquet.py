"""Unit tests of the batched commutator-free Magnus Floquet integrator."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from stabmap.numerics import floquet as fl
from stabmap.numerics import floquet_kernel
from stabmap.numerics import floquet_roots as roots
from stabmap.numerics.hill import set_distance


@pytest.fixture(autouse=True, params=["compiled", "numpy"])
def kernel_route(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Every test here on both routes: the compiled kernel and the numpy fallback."""
    if request.param == "compiled" and not floquet_kernel.AVAILABLE:
        pytest.skip("compiled kernel not built")
    monkeypatch.setattr(floquet_kernel, "ENABLED", request.param == "compiled")
    return str(request.param)


def _two_dof_system(count: int, seed: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random non-symmetric 2-dof stiffness (follower-force like) + modulation."""
    rng = np.random.default_rng(seed)
    mean = np.diag([1.0, 4.0])[None] + 0.3 * rng.standard_normal((count, 2, 2))
    amplitude = 0.4 * rng.standard_normal((count, 2, 2))
    frequency = rng.uniform(0.8, 4.0, count)
    return mean, amplitude, frequency


def _reference_monodromy(mean, amplitude, frequency) -> np.ndarray:
    """Full-period monodromy by a tight adaptive Runge-Kutta (independent route)."""
    m = mean.shape[0]
    period = 2 * np.pi / frequency

    def rhs(t, y):
        x = y.reshape(2 * m, 2 * m)
        stiffness = mean + np.cos(frequency * t) * amplitude
        return np.vstack([x[m:], -stiffness @ x[:m]]).ravel()

    solution = solve_ivp(
        rhs, (0, period), np.eye(2 * m).ravel(), method="DOP853", rtol=1e-12, atol=1e-13
    )
    return solution.y[:, -1].reshape(2 * m, 2 * m)


def test_frozen_flow_matches_expm():
    rng = np.random.default_rng(0)
    stiffness = rng.standard_normal((5, 3, 3)) + 3 * np.eye(3)
    step = np.full(5, 0.3)
    flow = fl.frozen_flow(step, stiffness)
    for k in range(5):
        generator = np.block([[np.zeros((3, 3)), np.eye(3)], [-stiffness[k], np.zeros((3, 3))]])
        # series truncated far below eps for ||X|| <= 1: agree to round-off
        np.testing.assert_allclose(flow[k], expm(step[k] * generator), atol=1e-14)


def test_constant_stiffness_is_exact_with_one_step():
    mean = np.array([[[2.0, 0.3], [0.1, 5.0]]])
    stiffness = fl.cosine_stiffness(mean, np.zeros_like(mean), np.array([1.0]))
    span = np.array([0.4])
    flow = fl.propagate(stiffness, np.array([0]), span, 1)
    generator = np.block([[np.zeros((2, 2)), np.eye(2)], [-mean[0], np.zeros((2, 2))]])
    # the method is exact for constant coefficients: only round-off remains
    np.testing.assert_allclose(flow[0], expm(span[0] * generator), atol=1e-14)


def test_half_period_symmetry_and_z_match_full_period_reference():
    mean, amplitude, frequency = _two_dof_system(4)
    period = 2 * np.pi / frequency
    result = fl.floquet_even(fl.cosine_stiffness(mean, amplitude, frequency), period,
                             np.full(4, 64))
    for k in range(4):
        monodromy = _reference_monodromy(mean[k], amplitude[k], frequency[k])
        reference_z = np.linalg.eigvals(monodromy[:2, :2]).astype(complex)
        # both routes are converged to ~1e-10; 1e-8 leaves room for
        # the adaptive reference's accumulated tolerance (order-free
        # comparison: a conjugate pair may be listed either way round)
        assert set_distance(result.z[k:k + 1], reference_z[None])[0] < 1e-8
        rho = np.linalg.eigvals(monodromy)
        assert np.max(np.abs(rho)) == pytest.approx(
            np.max(np.abs(result.multipliers[k])), rel=1e-7
        )
        # det M = 1 (trace A = 0): reciprocal pairs of multipliers
        assert np.prod(rho).real == pytest.approx(1.0, abs=1e-8)


def test_order_four_and_extrapolated_order_six():
    mean, amplitude, frequency = _two_dof_system(3, seed=5)
    stiffness = fl.cosine_stiffness(mean, amplitude, frequency)
    index = np.arange(3)
    half = np.pi / frequency
    reference = fl.monodromy_block(fl.propagate(stiffness, index, half, 512))
    errors = []
    for steps in (16, 32):
        block = fl.monodromy_block(fl.propagate(stiffness, index, half, steps))
        errors.append(np.abs(block - reference).max())
    # fourth order: halving the step divides the error by ~16
    assert 12 < errors[0] / errors[1] < 20
    extrapolated = []
    for steps in (16, 32):
        result = fl.floquet_even(stiffness, 2 * half, np.full(3, steps))
        exact = np.linalg.eigvals(reference)
        extrapolated.append(set_distance(result.z, exact.astype(complex)).max())
    # sixth order after Richardson: a ratio of ~64 (>= 40 allows pre-asymptotic drift)
    assert extrapolated[0] / extrapolated[1] > 40


def test_error_estimate_bounds_true_error():
    mean, amplitude, frequency = _two_dof_system(6, seed=7)
    stiffness = fl.cosine_stiffness(mean, amplitude, frequency)
    period = 2 * np.pi / frequency
    coarse = fl.floquet_even(stiffness, period, np.full(6, 16))
    fine = fl.floquet_even(stiffness, period, np.full(6, 256))
    true_error = set_distance(coarse.z, fine.z)
    assert np.all(true_error <= coarse.z_error)


def test_multipliers_z_round_trip_and_growth():
    z = np.array([[0.3 + 0j, 1.5 + 0j], [-2.0 + 0j, 0.2 + 0.1j]])
    rho = fl.multipliers_from_z(z)
    np.testing.assert_allclose(0.5 * (rho[:, :2] + 1 / rho[:, :2]), z, atol=1e-14)
    growth = fl.growth_rate_from_z(z, np.array([2.0, 1.0]))
    assert growth[0] == pytest.approx(np.log(1.5 + np.sqrt(1.25)) / 2.0)
    assert growth[1] == pytest.approx(np.log(2.0 + np.sqrt(3.0)))


def test_region_type_and_margin():
    z = np.array(
        [[0.2, 0.9], [0.2, 1.3], [0.5 + 0.2j, 0.5 - 0.2j], [0.2, 1.0 + 1e-13]], dtype=complex
    )
    kind = roots.region_type(z, 1e-10)
    np.testing.assert_array_equal(kind, [0, 1, 2, 0])
    margin = roots.stability_margin(z, 1e-10)
    assert margin[0] == pytest.approx(0.1)
    assert margin[1] == pytest.approx(-0.3)
    assert margin[2] == pytest.approx(-0.2)
    assert abs(margin[3]) < 1e-12


def test_step_ladder_is_even_and_respects_series_bound():
    period = np.array([0.5, 10.0, 100.0])
    norm = np.array([1.0, 10.0, 1e4])
    steps = fl.half_period_steps(period, norm, 1.0, 4)
    assert np.all(steps % 2 == 0)
    # h sqrt(||P||) <= 1 keeps the frozen-flow series at machine precision
    assert np.all(0.5 * period / steps * np.sqrt(norm) <= 1.0)
    assert steps[0] >= 4


def test_frozen_flow_large_steps_by_scaling_and_squaring():
    rng = np.random.default_rng(8)
    stiffness = rng.standard_normal((3, 3, 3)) + 6 * np.eye(3)
    step = np.array([0.05, 1.0, 4.0])  # ||X|| from ~0.02 to ~100
    flow = fl.frozen_flow(step, stiffness)
    for k in range(3):
        generator = np.block([[np.zeros((3, 3)), np.eye(3)], [-stiffness[k], np.zeros((3, 3))]])
        exact = expm(step[k] * generator)
        # squaring amplifies round-off by about the flow's norm
        np.testing.assert_allclose(flow[k], exact, atol=1e-12 * np.abs(exact).max())


def test_frozen_flow_of_a_point_does_not_depend_on_its_batch():
    rng = np.random.default_rng(9)
    stiffness = rng.standard_normal((6, 2, 2)) + 3 * np.eye(2)
    step = np.array([0.01, 0.1, 0.5, 1.0, 2.0, 3.0])
    together = fl.frozen_flow(step, stiffness)
    for k in range(6):
        alone = fl.frozen_flow(step[k:k + 1], stiffness[k:k + 1])
        np.testing.assert_array_equal(alone[0], together[k])
