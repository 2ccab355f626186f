"""The compiled Floquet kernel against the numpy route it replaces.

Both routes do the same operations per point in the same order except for the
summation order inside numpy's batched products, so they agree to round-off;
each route on its own is pointwise (a point's result does not depend on its
batch), which the chunking and determinism promises rest on.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import sysconfig

import numpy as np
import pytest

from stabmap.models.beam_thrust import point_stability, pulsating_options
from stabmap.numerics import floquet as fl
from stabmap.numerics import floquet_arithmetic, floquet_kernel
from stabmap.numerics import floquet_roots as roots

needs_kernel = pytest.mark.skipif(not floquet_kernel.AVAILABLE,
                                  reason="compiled kernel not built (no C compiler at install)")


def _system(count: int, modes: int, seed: int) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    mean = np.diag(np.arange(1.0, modes + 1.0) ** 2)[None] + 0.3 * rng.standard_normal(
        (count, modes, modes))
    amplitude = 0.4 * rng.standard_normal((count, modes, modes))
    frequency = rng.uniform(0.3, 4.0, count)
    # step counts spread over a decade, with large steps that need squaring
    steps = rng.integers(1, 40, count)
    return mean, amplitude, frequency, np.pi / frequency, steps


def _maps(enabled: bool, mean: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray,
          span: np.ndarray, steps: np.ndarray, monkeypatch: pytest.MonkeyPatch) -> np.ndarray:
    monkeypatch.setattr(floquet_kernel, "ENABLED", enabled)
    stiffness = fl.cosine_stiffness(mean, amplitude, frequency)
    return fl.propagate(stiffness, np.arange(span.size), span, steps)


@needs_kernel
@pytest.mark.parametrize("modes", [1, 2, 3, 6])
def test_kernel_matches_numpy_route(modes: int, monkeypatch: pytest.MonkeyPatch) -> None:
    system = _system(150, modes, seed=modes)
    compiled = _maps(True, *system, monkeypatch)
    reference = _maps(False, *system, monkeypatch)
    # the same steps; only the order of the sums in each small product
    # differs, amplified by at most the fundamental matrix's growth
    scale = np.abs(reference).max(axis=(-2, -1), keepdims=True)
    np.testing.assert_allclose(compiled, reference, rtol=0, atol=1e-12 * scale.max())
    assert np.all(np.abs(compiled - reference) <= 1e-12 * scale)


@needs_kernel
def test_kernel_point_does_not_depend_on_its_batch(monkeypatch: pytest.MonkeyPatch) -> None:
    mean, amplitude, frequency, span, steps = _system(200, 3, seed=11)
    together = _maps(True, mean, amplitude, frequency, span, steps, monkeypatch)
    for pick in (np.array([5]), np.arange(3, 200, 7), np.arange(199, -1, -1)):
        alone = _maps(True, mean[pick], amplitude[pick], frequency[pick], span[pick],
                      steps[pick], monkeypatch)
        np.testing.assert_array_equal(alone, together[pick])


def _fig7_points(count: int, seed: int) -> dict[str, np.ndarray]:
    """``count`` random points of the Fig. 7 chart (its fixed parameters)."""
    rng = np.random.default_rng(seed)
    return {"modes": np.full(count, 2), "control_gain": np.full(count, 1.0),
            "sensor_station": np.full(count, 0.5), "thrust_ratio": np.full(count, 0.1),
            "longitudinal_frequency": np.full(count, 100.0),
            "thrust": rng.uniform(0.5, 26.5, count),
            "forcing_frequency": rng.uniform(0.05, 7.0, count)}


@needs_kernel
def test_beam_thrust_points_agree_on_both_routes(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fig. 7 parameters: every output the same to round-off, flags identical."""
    points = _fig7_points(300, seed=4)
    options = pulsating_options.PulsatingOptions()
    monkeypatch.setattr(floquet_kernel, "ENABLED", True)
    compiled = point_stability.evaluate_points(points, options)
    monkeypatch.setattr(floquet_kernel, "ENABLED", False)
    reference = point_stability.evaluate_points(points, options)
    for name, value in reference.items():
        if value.dtype.kind == "f":
            # 1e-11 relative: round-off of the monodromy, far below max_z_error 1e-7
            np.testing.assert_allclose(compiled[name], value, rtol=1e-11, atol=1e-11,
                                       err_msg=name)
        else:
            np.testing.assert_array_equal(compiled[name], value, err_msg=name)


@needs_kernel
def test_kernel_threads_change_no_bit(monkeypatch: pytest.MonkeyPatch) -> None:
    from stabmap.numerics.threads import allow_kernel_threads

    system = _system(700, 3, seed=5)
    one = _maps(True, *system, monkeypatch)
    with allow_kernel_threads(2):
        two = _maps(True, *system, monkeypatch)
    np.testing.assert_array_equal(one, two)


@needs_kernel
def test_threaded_sweep_is_bitwise_the_serial_one(tmp_path) -> None:  # noqa: ANN001
    """jobs 2 runs the kernel in threads (no worker processes): same bits as jobs 1."""
    from pathlib import Path

    from stabmap.case import load_case
    from stabmap.sweep.engine import Engine

    case = load_case(Path(__file__).parents[1] / "regression" / "cases"
                     / "beal_pulsating_small.yaml")
    assert case.analysis.releases_gil is not None and case.analysis.releases_gil(case.solver)
    from stabmap.sweep.backends import ThreadExecutor

    serial = Engine(case, jobs=1).run(tmp_path / "one.h5")
    engine = Engine(case, jobs=2, chunk_size=7)
    assert isinstance(engine._local_executor(), ThreadExecutor)
    threaded = engine.run(tmp_path / "two.h5")
    assert serial.variables.keys() == threaded.variables.keys()
    for name, value in serial.variables.items():
        np.testing.assert_array_equal(threaded.variables[name], value, err_msg=name)


def _compiler_present() -> bool:
    """Whether a C compiler is on PATH: the one setuptools would call (``CC``, else
    the one Python was built with) or plain ``cc``."""
    names = [os.environ.get("CC"), sysconfig.get_config_var("CC"), "cc"]
    return any(shutil.which(name.split()[0]) for name in names if name and name.split())


@pytest.mark.skipif(not _compiler_present(),
                    reason="no C compiler here: the numpy route is expected")
def test_kernel_was_built_where_it_can_be() -> None:
    """An optional extension fails silently at install: without it runs are 5x slower.

    Asked wherever a compiler exists, CI or not; a machine without one (CI's
    included) runs the numpy route, which the docs promise works."""
    assert floquet_kernel.AVAILABLE, (
        "stabmap/numerics/_floquet_kernel.c was not built although a C compiler is "
        "available: see the output of pip install -e . for the error")


@needs_kernel
@pytest.mark.skipif(floquet_kernel._AVX2_LIBRARY_FILE is None, reason="no AVX2 build")
def test_avx2_build_gives_the_bits_of_the_portable_one(monkeypatch: pytest.MonkeyPatch
                                                       ) -> None:
    """No fused multiply-adds: 2 or 4 lanes per vector, the same IEEE operations."""
    portable = ctypes.CDLL(floquet_kernel._LIBRARY_FILE)
    if not portable.stabmap_cpu_has_avx2():
        pytest.skip("this processor has no AVX2")
    system = _system(100, 3, seed=8)
    wide = _maps(True, *system, monkeypatch)
    assert floquet_kernel.lanes() == 4
    function = portable.stabmap_half_period_maps
    function.restype = ctypes.c_int
    function.argtypes = floquet_kernel._load().stabmap_half_period_maps.argtypes
    portable.stabmap_lanes.restype = ctypes.c_int
    monkeypatch.setattr(floquet_kernel, "_library", portable)
    assert floquet_kernel.lanes() == 2
    np.testing.assert_array_equal(_maps(True, *system, monkeypatch), wide)


@needs_kernel
def test_compiled_sine_ratio_is_numpys(monkeypatch: pytest.MonkeyPatch) -> None:
    """sin(π σ ξ) / sin(π σ) as numpy computes it, to an ulp (bitwise where
    numpy's sin is libm's), and the same bits from the portable build."""
    rng = np.random.default_rng(11)
    ratio = np.r_[0.0, 1.0, rng.uniform(-25.0, 25.0, 400), rng.uniform(0.0, 0.1, 400)]
    xi = np.r_[0.0, rng.uniform(0.0, 1.0, 77), 1.0]
    compiled = floquet_arithmetic.sine_ratio(ratio, xi)
    with np.errstate(divide="ignore", invalid="ignore"):
        expected = np.sin(np.pi * ratio[:, None] * xi) / np.sin(np.pi * ratio[:, None])
    assert compiled.shape == (ratio.size, xi.size)
    finite = np.isfinite(expected)
    assert (np.isfinite(compiled) == finite).all()
    np.testing.assert_array_max_ulp(compiled[finite], expected[finite], maxulp=1)
    portable = ctypes.CDLL(floquet_kernel._LIBRARY_FILE)
    portable.stabmap_sine_ratio.restype = None
    portable.stabmap_sine_ratio.argtypes = floquet_kernel._load().stabmap_sine_ratio.argtypes
    monkeypatch.setattr(floquet_kernel, "_library", portable)
    np.testing.assert_array_equal(floquet_arithmetic.sine_ratio(ratio, xi), compiled)


@needs_kernel
@pytest.mark.parametrize("modes", [1, 2, 3, 6, 25])
def test_compiled_monodromy_block_matches_numpy(modes: int, monkeypatch: pytest.MonkeyPatch
                                                ) -> None:
    """LU with partial pivoting against LAPACK's inverse: round-off times cond(W)."""
    mean, amplitude, frequency, span, steps = _system(60, modes, seed=20 + modes)
    maps = _maps(False, mean, amplitude, frequency, span, steps, monkeypatch)
    compiled = floquet_kernel.monodromy_blocks(maps)
    reference = fl.monodromy_block(maps)  # ENABLED is False here: numpy's inverse
    condition = np.linalg.cond(maps)[:, None, None]
    scale = np.abs(maps).max(axis=(-2, -1), keepdims=True) ** 2
    # 1e-15 per unit of cond(W) ||W||^2: the backward error of either inverse
    assert np.all(np.abs(compiled - reference) <= 1e-15 * condition * scale)


@needs_kernel
@pytest.mark.parametrize("modes", [1, 2, 3, 4, 10, 25])
def test_compiled_eigenvalues_match_lapack(modes: int) -> None:
    """Francis QR against LAPACK's geev on matrices scaled over 10 decades."""
    rng = np.random.default_rng(modes)
    matrices = rng.standard_normal((300, modes, modes)) * np.exp(
        rng.uniform(-11.5, 11.5, (300, 1, 1)))
    compiled = np.sort_complex(floquet_kernel.eigenvalues(matrices))
    reference = np.sort_complex(np.linalg.eigvals(matrices).astype(complex))
    scale = np.abs(reference).max(axis=-1, keepdims=True)
    # random matrices have well-separated roots: a few hundred eps of the largest
    assert np.all(np.abs(compiled - reference) <= 1e-13 * scale)
    # conjugate pairs in LAPACK's order (positive imaginary part first)
    pair = floquet_kernel.eigenvalues(np.array([[[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0],
                                                 [0.0, 0.0, 2.0]]]))
    np.testing.assert_array_equal(pair, [[1j, -1j, 2.0]])


def _floquet_one_call_at_a_time(stiffness: fl.CosineStiffness, period: np.ndarray,
                                steps: np.ndarray, coarse_block: np.ndarray | None
                                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The compiled route of floquet_even as it was: five kernel calls, numpy between."""
    half = 0.5 * period
    args = ((fl._GAUSS_NODES), (fl._ALPHA_1, fl._ALPHA_2), fl._QUADRATIC_COEFFICIENTS,
            fl._SCALED_NORM)
    system = (stiffness.mean, stiffness.amplitude, stiffness.frequency, half)
    block = floquet_kernel.monodromy_blocks(floquet_kernel.half_period_maps(
        *system, steps, *args))
    coarse = coarse_block if coarse_block is not None else floquet_kernel.monodromy_blocks(
        floquet_kernel.half_period_maps(*system, np.maximum(steps // 2, 1), *args))
    difference = block - coarse
    error = np.abs(difference).max(axis=(-2, -1)) / 15.0
    return block, error, floquet_kernel.eigenvalues(block + difference / 15.0)


@needs_kernel
@pytest.mark.parametrize("modes", [1, 2, 3, 5])
def test_fused_floquet_call_is_bitwise_the_calls_one_by_one(
        modes: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """One compiled call for maps, blocks, Richardson and QR: the same bits as five."""
    from stabmap.numerics.threads import allow_kernel_threads

    mean, amplitude, frequency, span, steps = _system(300, modes, seed=30 + modes)
    stiffness = fl.cosine_stiffness(mean, amplitude, frequency)
    period = 2.0 * span
    steps = 2 * steps  # even, as half_period_steps gives
    monkeypatch.setattr(floquet_kernel, "ENABLED", True)
    block, error, z = _floquet_one_call_at_a_time(stiffness, period, steps, None)
    result = fl.floquet_even(stiffness, period, steps)
    np.testing.assert_array_equal(result.block, block)
    np.testing.assert_array_equal(result.z_error, error)
    np.testing.assert_array_equal(result.z, np.take_along_axis(z, np.argsort(z.real, axis=-1),
                                                               axis=-1))
    # a step doubling with the coarse block given, in kernel threads too
    retry = fl.floquet_even(stiffness, period, 2 * steps, coarse_block=result.block)
    again = _floquet_one_call_at_a_time(stiffness, period, 2 * steps, result.block)
    np.testing.assert_array_equal(retry.block, again[0])
    np.testing.assert_array_equal(retry.z_error, again[1])
    with allow_kernel_threads(2):
        threaded = fl.floquet_even(stiffness, period, steps)
    np.testing.assert_array_equal(threaded.z, result.z)
    np.testing.assert_array_equal(threaded.z_error, result.z_error)


@needs_kernel
@pytest.mark.parametrize("modes", [1, 2, 3, 4])
def test_compiled_classification_is_bitwise_numpys(modes: int,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """classify: region type, margin, indicator and scale as numpy's functions give them,
    bit for bit, at ties, on the boundary, with NaN and inf roots and unknown errors."""
    rng = np.random.default_rng(modes)
    n = 4000
    z = (rng.choice([-1.0, 1.0, 0.0, 0.5], (n, modes)) + rng.normal(0, 1e-9, (n, modes))
         * rng.integers(0, 2, (n, modes)))
    z = z + 1j * rng.normal(0, 1e-9, (n, modes)) * rng.integers(0, 2, (n, modes))
    z[::7] = rng.normal(0, 1.5, (len(z[::7]), modes)) + 1j * rng.normal(0, 0.3,
                                                                       (len(z[::7]), modes))
    z[::11, 0] = z[::11, -1]  # equal roots (zero gaps, argmax ties)
    z[5::97, 0] = np.nan
    z[9::89, -1] = np.inf
    z[3::13] = z[3::13].real + 1j * np.abs(z[3::13].imag) * np.where(
        np.arange(modes) % 2, -1.0, 1.0)  # conjugate-like pairs
    z_error = rng.choice([1e-12, 1e-9, 1e-7, np.nan, np.inf], n)
    with np.errstate(invalid="ignore"):  # inf - inf in the gaps: NaN, as intended
        monkeypatch.setattr(floquet_kernel, "ENABLED", True)
        compiled = roots.classify(z, z_error)
        monkeypatch.setattr(floquet_kernel, "ENABLED", False)
        reference = roots.classify(z, z_error)
        tolerance = roots.z_tolerance(z_error, z)
        np.testing.assert_array_equal(reference.kind, roots.region_type(z, tolerance))
    for name in ("tolerance", "kind", "margin", "indicator", "scale"):
        np.testing.assert_array_equal(getattr(compiled, name), getattr(reference, name),
                                      err_msg=name)


def _roots_of_batches(modes: int, seed: int) -> np.ndarray:
    """Unsorted roots as the kernel returns them (real, complex pairs, NaN where QR
    failed) and the one-time check's probe roots, with inf and NaN parts."""
    mean, amplitude, frequency, span, steps = _system(600, modes, seed=seed)
    values = floquet_kernel.floquet_even(
        mean, amplitude, frequency, span, 2 * steps, steps, None, fl._GAUSS_NODES,
        (fl._ALPHA_1, fl._ALPHA_2), fl._QUADRATIC_COEFFICIENTS, fl._SCALED_NORM)[2]
    rng = np.random.default_rng(seed)
    near = rng.choice([-1.0, 1.0, 0.5], (300, modes)) + rng.normal(0, 1e-9, (300, modes))
    return np.concatenate([values, near.astype(complex),
                           floquet_arithmetic._probe_roots(200, modes)])


def _numpys_complex_loops_are_its_fma3_ones() -> bool:
    """Whether numpy runs a fused-multiply-add build of its complex product and
    modulus here (AVX2/FMA3, or AVX-512 on a processor that has it).  Asked of
    numpy (numpy >= 2.0), not of the processor: with NPY_DISABLE_CPU_FEATURES, or
    a numpy built without run-time dispatch, an FMA3 processor runs numpy's
    baseline loops; numpy 1.26 cannot tell, and the processor's flags stand in."""
    import platform

    if platform.machine().lower() not in ("x86_64", "amd64"):
        return False
    try:
        from numpy.lib.introspect import opt_func_info
    except ImportError:  # numpy 1.26
        from numpy.core._multiarray_umath import __cpu_features__

        return bool(__cpu_features__.get("FMA3") and __cpu_features__.get("AVX2"))
    loops = opt_func_info(func_name="^(multiply|absolute)$", signature="complex128")
    current = [loop["current"] for name in ("multiply", "absolute")
               for loop in loops.get(name, {}).values()]
    # numpy 2.4 names its builds X86_V3 / X86_V4, numpy 2.0-2.3 after their
    # features (FMA3__AVX2, AVX512F); baseline(X86_V2) has no FMA
    return len(current) == 2 and all(
        any(name in target for name in ("X86_V3", "X86_V4", "FMA3", "AVX512"))
        for target in current)


@needs_kernel
def test_compiled_roots_are_numpys_on_x86_64_with_fma(monkeypatch: pytest.MonkeyPatch) -> None:
    """numpy's complex loops on x86-64 with FMA3 are what the compiled finish and
    classification mirror: there the one-time check passes (and the compiled route
    is taken); elsewhere it may fail, and numpy's parts are kept."""
    if not _numpys_complex_loops_are_its_fma3_ones():
        pytest.skip("numpy's complex loops here are not its x86-64 FMA ones")
    monkeypatch.setattr(floquet_arithmetic, "_roots_check", None)
    assert floquet_arithmetic.roots_are_numpys()


@needs_kernel
@pytest.mark.parametrize("modes", [1, 2, 3, 4, 6])
def test_compiled_finish_and_classification_are_bitwise_numpys(modes: int) -> None:
    """Sorted roots, multipliers, growth rates and the classification from one C call
    each: the bits of numpy's arithmetic (sort, multipliers_from_z, _growth_rate, and
    classify's moduli, distances and gaps), where the one-time check passed."""
    if not floquet_arithmetic.roots_are_numpys():
        pytest.skip("numpy's complex arithmetic here is not the one mirrored")
    z = _roots_of_batches(modes, seed=20 + modes)
    period = np.linspace(0.3, 90.0, z.shape[0])
    z_error = np.where(np.arange(z.shape[0]) % 7 == 0, np.nan, 1e-9)
    with np.errstate(all="ignore"):
        compiled = floquet_arithmetic.finish(z, period)
        reference = fl._sorted_roots_numpy(z, period)
        for name, value, expected in zip(("z", "multipliers", "growth"), compiled, reference,
                                         strict=True):
            assert value.dtype == expected.dtype and value.shape == expected.shape, name
            assert value.tobytes() == expected.tobytes(), name
        np.testing.assert_array_equal(compiled[1], fl.multipliers_from_z(reference[0]))
        ordered = reference[0]
        classes = floquet_arithmetic.classify_roots(ordered, z_error, 1e-11)
        parts = roots._classify_numpy_parts(ordered, z_error, 1e-11)
        for value, expected in zip(classes, parts, strict=True):
            assert value.tobytes() == expected.tobytes()
        tolerance = roots.z_tolerance(z_error, ordered)
        np.testing.assert_array_equal(classes[1], roots.region_type(ordered, tolerance))
        np.testing.assert_array_equal(classes[2], roots.stability_margin(ordered, tolerance))
        np.testing.assert_array_equal(classes[3], roots.edge_indicator(ordered, tolerance))


@needs_kernel
def test_points_are_bitwise_the_same_where_the_check_fails(monkeypatch: pytest.MonkeyPatch
                                                           ) -> None:
    """With the one-time check failed, numpy's sort, multipliers and classification
    parts are used: the same outputs, here where both agree."""
    points = _fig7_points(500, seed=8)
    options = pulsating_options.PulsatingOptions()
    monkeypatch.setattr(floquet_kernel, "ENABLED", True)
    if not floquet_arithmetic.roots_are_numpys():
        pytest.skip("numpy's complex arithmetic here is not the one mirrored")
    compiled = point_stability.evaluate_points(points, options)
    monkeypatch.setattr(floquet_arithmetic, "_roots_check", False)
    kept = point_stability.evaluate_points(points, options)
    for name, value in compiled.items():
        assert value.tobytes() == kept[name].tobytes(), name


@needs_kernel
@pytest.mark.parametrize("arguments", [(1.0, 8, 2.0**0.125, 2**40), (0.3, 2, 2.0**0.25, 2**14),
                                       (2.5, 17, 2.0**0.125, 1001)])
def test_compiled_step_counts_are_numpys(arguments: tuple, monkeypatch: pytest.MonkeyPatch
                                         ) -> None:
    """half_period_steps compiled: numpy's counts, at the rungs of the ladder, over
    the limit, for zero, inf and NaN norms and periods; scalars and broadcasting too."""
    if not floquet_arithmetic.steps_are_numpys():
        pytest.skip("numpy's float64 log and power here are not libm's")
    rng = np.random.default_rng(3)
    period = np.r_[rng.uniform(0.01, 200.0, 3000), 1.0, 0.0, np.inf, np.nan, np.full(400, 2.0)]
    norm = np.r_[10.0 ** rng.uniform(-12, 12, 3000), np.nan, 4.0, 1.0, 1.0,
                 (arguments[2] ** (np.arange(400) / 2.0) / arguments[0]) ** 2]
    routes = {}
    for enabled in (True, False):
        monkeypatch.setattr(floquet_kernel, "ENABLED", enabled)
        with np.errstate(all="ignore"):
            routes[enabled] = (fl.half_period_steps(period, norm, *arguments),
                               fl.half_period_steps(period[:5], 3.0, *arguments),
                               fl.half_period_steps(7.0, 2.0, *arguments))
    for compiled, reference in zip(routes[True], routes[False], strict=True):
        assert compiled.dtype == reference.dtype and compiled.shape == reference.shape
        np.testing.assert_array_equal(compiled, reference)
    assert (routes[True][0] > arguments[3]).any()  # some over the limit


@needs_kernel
def test_numpys_step_counts_kept_where_the_check_fails(monkeypatch: pytest.MonkeyPatch) -> None:
    """With the one-time check failed the numpy ladder is used: the same counts here."""
    period, norm = np.linspace(0.1, 50.0, 300), np.linspace(0.0, 900.0, 300)
    compiled = fl.half_period_steps(period, norm, 1.0, 8)
    monkeypatch.setattr(floquet_arithmetic, "_steps_check", False)
    np.testing.assert_array_equal(fl.half_period_steps(period, norm, 1.0, 8), compiled)


def _refined_loop(stiffness: fl.CosineStiffness, period: np.ndarray, steps: np.ndarray,
                  refinements: int, max_z_error: float, max_steps: int) -> fl.FloquetResult:
    """The retry loop as point_stability ran it: one floquet_even call a round."""
    result = fl.floquet_even(stiffness, period, steps)
    z, z_error, growth, block = result.z, result.z_error, result.growth_rate, result.block
    assert block is not None
    steps = np.array(steps)
    for _ in range(refinements):
        retry = np.nonzero(~(z_error <= max_z_error * (1.0 + np.abs(z).max(axis=-1)))
                           & (2 * steps <= max_steps))[0]
        if retry.size == 0:
            break
        steps[retry] *= 2
        again = fl.floquet_even(stiffness.subset(retry), period[retry], steps[retry],
                                coarse_block=block[retry])
        z[retry], z_error[retry], growth[retry] = again.z, again.z_error, again.growth_rate
        block = block.copy()
        block[retry] = again.block
    return fl.FloquetResult(z=z, multipliers=result.multipliers, growth_rate=growth,
                            z_error=z_error, period=period, steps=steps, block=block)


@pytest.mark.parametrize("route", ["compiled", "numpy"])
@pytest.mark.parametrize("margin", [None, 1e300])
def test_refinement_in_one_call_is_bitwise_the_loop(route: str, margin: float | None,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """The step doublings inside the compiled call (or left to numpy's decision,
    margin 1e300: every point pending) give the bits of one call a round."""
    if route == "compiled" and not floquet_kernel.AVAILABLE:
        pytest.skip("compiled kernel not built")
    monkeypatch.setattr(floquet_kernel, "ENABLED", route == "compiled")
    if margin is not None:
        monkeypatch.setattr(floquet_kernel, "DECISION_MARGIN", margin)
    mean, amplitude, frequency, span, steps = _system(400, 3, seed=41)
    stiffness = fl.cosine_stiffness(mean, amplitude, frequency)
    period, steps = 2.0 * span, 2 * (steps + 1)
    # a quarter of the points end at 1, 2, 4 and 8 times their steps; the
    # longest ones stop at max_steps
    max_z_error, max_steps = 1e-9, 8 * int(np.median(steps))
    expected = _refined_loop(stiffness, period, steps, 3, max_z_error, max_steps)
    result = fl.floquet_even_refined(stiffness, period, steps, 3, max_z_error, max_steps)
    doubled = result.steps // steps
    assert set(np.unique(doubled)) == {1, 2, 4, 8}
    assert ((doubled < 8) & (2 * result.steps > max_steps)).any()  # stopped by max_steps
    np.testing.assert_array_equal(result.steps, expected.steps)
    for name in ("z", "z_error", "growth_rate", "block"):
        np.testing.assert_array_equal(getattr(result, name), getattr(expected, name),
                                      err_msg=name)
