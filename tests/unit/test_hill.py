"""Unit tests of Hill's method and its cross-check against the monodromy."""

from __future__ import annotations

import numpy as np
import pytest

from stabmap.numerics import floquet as fl
from stabmap.numerics import floquet_roots as roots
from stabmap.numerics import hill


def test_hill_matrix_structure():
    mean = np.array([[[2.0, 0.1], [0.3, 5.0]]])
    amplitude = np.array([[[0.5, 0.0], [0.2, 0.4]]])
    matrix = hill.hill_matrix(mean, amplitude, np.array([1.5]), 2)
    assert matrix.shape == (1, 20, 20)
    # block diagonal: A0 - i k W I; first block is k = -2
    np.testing.assert_allclose(np.diag(matrix[0, :4, :4]), [3j] * 4)
    np.testing.assert_allclose(matrix[0, 6:8, 0:2], -0.5 * amplitude[0])
    # blocks two harmonics apart do not couple
    assert np.all(matrix[0, 8:12, 0:4] == 0)


def test_constant_system_gives_cos_omega_period():
    frequencies = np.array([0.7, 1.7])  # no combination resonance at W = 1.3
    mean = np.diag(frequencies**2)[None]
    result = hill.hill_floquet(mean, np.zeros_like(mean), np.array([1.3]))
    expected = np.sort(np.cos(frequencies * 2 * np.pi / 1.3))
    # exact up to eigensolver round-off
    np.testing.assert_allclose(result.z[0].real, expected, atol=1e-10)
    assert np.all(result.z_error < 1e-10)


def test_cluster_keeps_conjugate_pair_apart():
    z = np.array([[0.3 + 0.2j, 0.3 - 0.2j, 0.3 + 0.2j, 0.3 - 0.2j, 5.0, 0.3 + 0.2j]])
    centroid = np.array([[0.1, 0.2, 0.9, 0.8, 4.0, 1.1]])
    merged = hill.cluster_z(z, centroid, 2)
    assert hill.set_distance(merged, np.array([[0.3 - 0.2j, 0.3 + 0.2j]]))[0] < 1e-15


@pytest.mark.parametrize("seed", [1, 2])
def test_hill_agrees_with_monodromy_on_a_grid(seed):
    """Two independent routes: Hill's determinant vs the half-period monodromy."""
    rng = np.random.default_rng(seed)
    count = 40
    mean = np.diag([1.0, 3.0])[None] + 0.2 * rng.standard_normal((count, 2, 2))
    amplitude = 0.5 * rng.standard_normal((count, 2, 2))
    frequency = np.linspace(0.8, 5.0, count)
    period = 2 * np.pi / frequency
    by_hill = hill.hill_floquet(mean, amplitude, frequency, extra_harmonics=10)
    by_floquet = fl.floquet_even(fl.cosine_stiffness(mean, amplitude, frequency), period,
                                 np.full(count, 96))
    # both converged far below 1e-8 (their error estimates say so)
    assert by_hill.z_error.max() < 1e-9 and by_floquet.z_error.max() < 1e-8
    assert hill.set_distance(by_hill.z, by_floquet.z).max() < 1e-7
    stable_margin = roots.stability_margin(by_floquet.z, 1e-9)
    clear = np.abs(stable_margin) > 1e-5  # classification is exact away from the edges
    np.testing.assert_array_equal(roots.region_type(by_hill.z, 1e-9)[clear],
                                  roots.region_type(by_floquet.z, 1e-9)[clear])
    np.testing.assert_allclose(by_hill.growth_rate, by_floquet.growth_rate, atol=1e-5)


def test_set_distance_is_order_free():
    first = np.array([[0.2 + 0.1j, 0.2 - 0.1j, 0.9 + 0j]])
    second = first[:, ::-1] + 1e-12
    assert hill.set_distance(first, second)[0] < 2e-12
    assert hill.set_distance(first, first + 0.5)[0] == pytest.approx(0.5)
