"""Batched DOP853 with per-point step control: accuracy and batch independence."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from stabmap.numerics.batched_ode import (
    STATUS_DIVERGED,
    STATUS_OK,
    STATUS_STEP_UNDERFLOW,
    integrate_batch,
)

MU = np.array([0.3, 1.0, 2.0, 0.1, 3.0, 1.5, 0.7])  # Van der Pol parameters of a batch of 7


def van_der_pol(parameters: np.ndarray):  # noqa: ANN201
    """Elementwise per point: column j uses only y[:, j] and parameters[index[j]]."""

    def rhs(_t: np.ndarray, y: np.ndarray, index: np.ndarray) -> np.ndarray:
        mu = parameters[index]
        return np.stack([y[1], mu * (1 - y[0] * y[0]) * y[1] - y[0]])

    return rhs


def vdp_initial(n: int) -> np.ndarray:
    return np.vstack([np.linspace(2.0, 0.5, n), np.linspace(0.0, -1.0, n)])


def test_harmonic_oscillator_matches_cos_sin() -> None:
    omega = np.array([0.5, 1.0, 2.0, 3.0])

    def rhs(_t: np.ndarray, y: np.ndarray, index: np.ndarray) -> np.ndarray:
        return np.stack([y[1], -(omega[index] ** 2) * y[0]])

    t = np.linspace(0.0, 10.0, 101)
    result = integrate_batch(rhs, np.vstack([np.ones(4), np.zeros(4)]), t, rtol=1e-10, atol=1e-12)
    exact = np.cos(np.outer(omega, t))
    assert np.all(result.status == STATUS_OK)
    # rtol 1e-10 per step over up to 5 periods at unit amplitude: global error a few
    # 1e-10 x number of steps (~100-300); 1e-8 leaves an order of magnitude of margin
    np.testing.assert_allclose(result.y[0], exact, atol=1e-8)
    np.testing.assert_allclose(result.y[1], -omega[:, None] * np.sin(np.outer(omega, t)), atol=3e-8)


def test_exponential_decay_matches_exp() -> None:
    rate = np.array([0.1, 1.0, 5.0])

    def rhs(_t: np.ndarray, y: np.ndarray, index: np.ndarray) -> np.ndarray:
        return -rate[index] * y

    t = np.linspace(0.0, 4.0, 41)
    result = integrate_batch(rhs, np.ones((1, 3)), t, rtol=1e-10, atol=1e-14)
    exact = np.exp(-np.outer(rate, t))
    # relative error control on a monotone decay: global relative error ~ rtol x steps
    # (measured 1e-9) while |y| > atol/rtol = 1e-4; below it (rate 5, t > 1.8) atol
    # governs, hence the absolute 1e-14 (measured 3e-16)
    np.testing.assert_allclose(result.y[0], exact, rtol=1e-8, atol=1e-14)


def test_van_der_pol_matches_scipy_dop853_per_point() -> None:
    t = np.linspace(0.0, 20.0, 201)
    y0 = vdp_initial(MU.size)
    result = integrate_batch(van_der_pol(MU), y0, t, rtol=1e-10, atol=1e-12)
    for j, mu in enumerate(MU):
        reference = solve_ivp(
            lambda _t, y, mu=mu: [y[1], mu * (1 - y[0] ** 2) * y[1] - y[0]],
            (t[0], t[-1]),
            y0[:, j],
            method="DOP853",
            t_eval=t,
            rtol=1e-13,
            atol=1e-14,
        )
        # the reference is ~1000x tighter; our global error at rtol 1e-10 over ~10
        # limit-cycle periods with |y| up to ~4 (mu = 3) is measured at <= 4e-9
        np.testing.assert_allclose(result.y[:, j], reference.y, atol=2e-8)
        # same algorithm and tolerances as scipy on one point: identical steps, so
        # the two differ only by rounding (different summation order)
        same = solve_ivp(
            lambda _t, y, mu=mu: [y[1], mu * (1 - y[0] ** 2) * y[1] - y[0]],
            (t[0], t[-1]),
            y0[:, j],
            method="DOP853",
            t_eval=t,
            rtol=1e-10,
            atol=1e-12,
        )
        np.testing.assert_allclose(result.y[:, j], same.y, atol=1e-11)


def test_point_is_bitwise_independent_of_batch() -> None:
    t = np.linspace(0.0, 15.0, 151)
    y0 = vdp_initial(MU.size)
    batch = integrate_batch(van_der_pol(MU), y0, t, rtol=1e-9, atol=1e-11)
    order = np.arange(MU.size)[::-1]
    reversed_run = integrate_batch(van_der_pol(MU[order]), y0[:, order], t, rtol=1e-9, atol=1e-11)
    for j in range(MU.size):
        alone = integrate_batch(van_der_pol(MU[j : j + 1]), y0[:, j : j + 1], t, 1e-9, 1e-11)
        assert np.array_equal(alone.y[:, 0], batch.y[:, j])
        assert alone.steps[0] == batch.steps[j] and alone.rejected[0] == batch.rejected[j]
    assert np.array_equal(reversed_run.y[:, ::-1], batch.y)
    assert len(set(batch.steps.tolist())) > 1  # points really took their own steps


def test_error_scales_with_rtol_as_order() -> None:
    """Global error of an 8th-order method with tolerance control ~ rtol^(8/8)..(8/9).

    Per step the controller keeps the local error ~ rtol, so the global error is
    proportional to rtol up to the factor steps ~ rtol^(-1/8): over two decades of
    rtol the error must drop by between 100^(7/8) (~56) and ~100^(9/8).
    """
    omega = np.array([1.0, 2.0])

    def rhs(_t: np.ndarray, y: np.ndarray, index: np.ndarray) -> np.ndarray:
        return np.stack([y[1], -(omega[index] ** 2) * y[0]])

    t = np.linspace(0.0, 20.0, 41)
    y0 = np.vstack([np.ones(2), np.zeros(2)])
    errors = []
    for rtol in (1e-6, 1e-8):
        result = integrate_batch(rhs, y0, t, rtol=rtol, atol=rtol * 1e-3)
        errors.append(np.abs(result.y[0] - np.cos(np.outer(omega, t))).max(axis=1))
    ratio = errors[0] / errors[1]
    assert np.all(ratio > 100 ** (7 / 8) / 3), ratio  # /3: one realisation, not a fit
    assert np.all(ratio < 100 ** (9 / 8) * 3), ratio


def test_diverging_point_is_masked_without_disturbing_others() -> None:
    rate = np.array([-1.0, 2.0, -0.5])  # point 1 grows exponentially

    def rhs(_t: np.ndarray, y: np.ndarray, index: np.ndarray) -> np.ndarray:
        return rate[index] * y

    def beyond(_t: np.ndarray, y: np.ndarray, _index: np.ndarray) -> np.ndarray:
        return np.abs(y[0]) > 10.0

    t = np.linspace(0.0, 5.0, 51)
    result = integrate_batch(rhs, np.ones((1, 3)), t, 1e-10, 1e-12, diverged=beyond)
    assert result.status.tolist() == [STATUS_OK, STATUS_DIVERGED, STATUS_OK]
    stop = result.t_stop[1]
    assert np.log(10.0) / 2 <= stop < np.log(10.0) / 2 + 0.5  # first accepted step past 10
    frozen = result.y[0, 1, t > stop]
    assert np.all(frozen == frozen[0]) and frozen[0] > 10.0
    for j in (0, 2):
        alone = integrate_batch(
            lambda tt, y, i, j=j: rate[j] * y, np.ones((1, 1)), t, 1e-10, 1e-12, diverged=beyond
        )
        assert np.array_equal(alone.y[0, 0], result.y[0, j])


def test_singular_point_fails_alone() -> None:
    """y' = 1/(1 - t) blows up at t = 1: step-size underflow or NaN, others fine."""
    scale = np.array([0.0, 1.0])

    def rhs(t: np.ndarray, y: np.ndarray, index: np.ndarray) -> np.ndarray:
        return np.stack([scale[index] / (1.0 - t) ** 2 - (1 - scale[index]) * y[0]])

    t = np.linspace(0.0, 2.0, 21)
    result = integrate_batch(rhs, np.ones((1, 2)), t, 1e-8, 1e-10)
    assert result.status[0] == STATUS_OK
    assert result.status[1] == STATUS_STEP_UNDERFLOW
    np.testing.assert_allclose(result.y[0, 0], np.exp(-t), rtol=1e-6)
    assert np.all(np.isnan(result.y[0, 1, t > 1.0]))


def test_rejects_bad_time_grid() -> None:
    with pytest.raises(ValueError, match="strictly increasing"):
        integrate_batch(van_der_pol(MU[:1]), vdp_initial(1), np.array([0.0, 1.0, 1.0]))


def test_plain_float_point_is_bitwise_the_batched_point() -> None:
    """scalar_ode.integrate_point: the same steps, samples, status and counts per point."""
    from stabmap.numerics.scalar_ode import ScalarSystem, integrate_point

    source = ScalarSystem(
        2, ("{out}0 = {x}1", "{out}1 = mu * (1 - {x}0 * {x}0) * {x}1 - {x}0"), ("mu",), "vdp"
    )
    t = np.linspace(0.0, 20.0, 777)
    y0 = vdp_initial(MU.size)
    for rtol, atol in ((1e-10, 1e-12), (1e-6, 1e-9)):
        batch = integrate_batch(van_der_pol(MU), y0, t, rtol, atol)
        for j in range(MU.size):
            states, status, steps, rejected, t_stop = integrate_point(
                source, [float(MU[j])], y0[:, j].tolist(), t, rtol, atol
            )
            assert np.array_equal(states, batch.y[:, j])
            assert (status, steps, rejected, t_stop) == (
                batch.status[j], batch.steps[j], batch.rejected[j], batch.t_stop[j]
            )


def test_plain_float_point_stops_on_divergence_as_the_batch() -> None:
    from stabmap.numerics.scalar_ode import ScalarSystem, integrate_point

    rate = np.array([0.5, -0.5, 2.0])
    source = ScalarSystem(1, ("{out}0 = rate * {x}0",), ("rate",), "exponential")
    t = np.linspace(0.0, 3.0, 61)

    def beyond(_t: np.ndarray, y: np.ndarray, _index: np.ndarray) -> np.ndarray:
        return ~(np.abs(y[0]) < 2.0)

    batch = integrate_batch(lambda tt, y, i: rate[i] * y, np.ones((1, 3)), t, 1e-10, 1e-12,
                            diverged=beyond)
    assert batch.status[0] == STATUS_DIVERGED and batch.status[1] == STATUS_OK
    for j in range(rate.size):
        states, status, *_ = integrate_point(source, [float(rate[j])], [1.0], t, 1e-10, 1e-12,
                                             divergence_bound=2.0, divergence_components=(0,))
        assert status == batch.status[j]
        assert np.array_equal(states, batch.y[:, j])


def test_dop853_tableau_is_scipy_s_without_importing_scipy_integrate():
    """The integrators' coefficients are scipy's own arrays, bit for bit, loaded
    without the scipy.integrate package (0.85 s of start-up per process)."""
    import subprocess
    import sys

    from scipy.integrate._ivp import dop853_coefficients as theirs

    from stabmap.numerics.dop853_tableau import dop853_coefficients as ours

    names = [name for name in dir(theirs) if name.isupper()]
    assert {"A", "B", "C", "E3", "E5", "D", "N_STAGES"} <= set(names)
    for name in names:
        mine, scipy_s = np.asarray(getattr(ours, name)), np.asarray(getattr(theirs, name))
        assert mine.dtype == scipy_s.dtype and mine.tobytes() == scipy_s.tobytes(), name
    code = ("import sys, stabmap.numerics.scalar_ode, stabmap.models.wing_rock.amplitude; "
            "print(sorted(m for m in sys.modules if m.startswith('scipy.integrate')))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    assert done.stdout.strip() == "[]"


@pytest.mark.parametrize("text", [
    "from ._tables import A, B, C, D, E3, E5\n",  # a relative import (another layout)
    "import numpy as np\nN_STAGES = 12\n",  # a file without the tableau's names
])
def test_dop853_tableau_of_another_scipy_layout_is_scipy_s_import(tmp_path, monkeypatch, text):
    """A coefficient file that does not run alone, or lacks the names the
    integrators read, falls back to scipy's own import (the same arrays), not
    an ImportError naming a stabmap module or an AttributeError at import."""
    import importlib.util

    from scipy.integrate._ivp import dop853_coefficients as theirs

    from stabmap.numerics import dop853_tableau

    fake = tmp_path / "scipy"
    (fake / "integrate" / "_ivp").mkdir(parents=True)
    (fake / "__init__.py").write_text("")
    (fake / "integrate" / "_ivp" / "dop853_coefficients.py").write_text(text)
    real_find_spec = importlib.util.find_spec

    def find_spec(name, *args, **kwargs):
        if name == "scipy":
            return importlib.util.spec_from_file_location("scipy", fake / "__init__.py")
        return real_find_spec(name, *args, **kwargs)

    monkeypatch.setattr(importlib.util, "find_spec", find_spec)
    assert dop853_tableau._load() is theirs
