"""Benchmark: beam-thrust constant-thrust spectrum and critical-thrust search.

Plain script (``make bench``).  Prints wall times and the ratio of the batched
spectrum against a per-point Python loop measured in the same run.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from stabmap.models.beam_thrust.intervals import stability_intervals
from stabmap.models.beam_thrust.matrices import constant_thrust_matrix
from stabmap.models.beam_thrust.spectrum import constant_thrust_spectrum


def best_of(function: Callable[[], object], repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def per_point_loop(modes: int, thrust: np.ndarray, gain: np.ndarray,
                   station: np.ndarray) -> None:
    for i in range(thrust.size):
        np.linalg.eigvals(constant_thrust_matrix(modes, thrust[i], gain[i], station[i])[0])


def bench_spectrum(modes: int, points: int = 20_000, loop_points: int = 2_000) -> None:
    thrust = np.linspace(0.0, 130.0, points)
    gain = np.full(points, 1.0)
    station = np.full(points, 0.5)
    batched = best_of(lambda: constant_thrust_spectrum(modes, thrust, gain, station))
    looped = best_of(lambda: per_point_loop(modes, thrust[:loop_points], gain, station),
                     repeat=1) * points / loop_points
    print(f"spectrum N={modes:2d}: {points} points batched {batched:.3f} s "
          f"({batched / points * 1e6:.1f} us/point); per-point loop (extrapolated) "
          f"{looped:.3f} s; speed-up x{looped / batched:.1f}")


def bench_critical(modes: int, k: int = 50) -> None:
    gain = np.linspace(0.0, 2.0, k)
    station = np.full(k, 0.3)
    samples = np.linspace(0.0, 1000.0, 2001)
    elapsed = best_of(lambda: stability_intervals(modes, gain, station, samples, rtol=1e-8),
                      repeat=1)
    print(f"critical N={modes}: {k} points x {samples.size} samples + refinement "
          f"{elapsed:.3f} s ({elapsed / k * 1e3:.1f} ms/point)")


def main() -> None:
    for modes in (2, 5, 20):
        bench_spectrum(modes)
    for modes in (2, 8):
        bench_critical(modes)


if __name__ == "__main__":
    main()
