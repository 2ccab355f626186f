"""Wing-rock timings: MTS over a sweep, batched vs per-point simulation, continuation.

Plain script (``make bench``); prints wall times and ratios against a baseline
measured in the same run.
"""

from __future__ import annotations

import time

import numpy as np

from stabmap.models.wing_rock import cubic, cycles, equations, mts, parameters, simulation
from stabmap.models.wing_rock.aero import PRESETS

AERO = PRESETS["appendix-b-uniform"]
VEHICLE = equations.Vehicle()


def _clock(function):  # noqa: ANN001, ANN202
    start = time.perf_counter()
    value = function()
    return time.perf_counter() - start, value


def main() -> None:
    alpha0 = np.radians(np.arange(20.0, 40.001, 0.25))
    seconds, _ = _clock(lambda: mts.mts_coefficients(cubic.cubic_model(AERO, VEHICLE, alpha0)))
    print(f"MTS coefficients, {alpha0.size} points: {seconds * 1e3:.1f} ms")
    seconds, _ = _clock(lambda: cycles.p1_normal_form(cubic.cubic_model(AERO, VEHICLE, alpha0)))
    print(f"p1 by Lyapunov coefficient, {alpha0.size} points: {seconds:.2f} s")

    sample = np.radians(np.array([28.0, 29.0, 30.0, 32.0, 33.0, 34.0, 36.0, 38.0]))
    initial = np.zeros((4, sample.size))
    initial[0], initial[2] = 0.04, -0.02

    def batched():  # noqa: ANN202
        system = equations.exact_system(AERO, VEHICLE, sample)
        return simulation.simulate_to_attractor(system, initial)

    def one_by_one():  # noqa: ANN202
        return [
            simulation.simulate_to_attractor(
                equations.exact_system(AERO, VEHICLE, sample[i : i + 1]), initial[:, i : i + 1]
            )
            for i in range(sample.size)
        ]

    batch_seconds, run = _clock(batched)
    loop_seconds, runs = _clock(one_by_one)
    difference = max(
        abs(run.measures.roll_amplitude[i] - r.measures.roll_amplitude[0])
        for i, r in enumerate(runs)
        if np.isfinite(r.measures.roll_amplitude[0])
    )
    print(
        f"simulation to attractor, {sample.size} points: batched {batch_seconds:.2f} s, "
        f"per point {loop_seconds:.2f} s, ratio {loop_seconds / batch_seconds:.2f}x "
        f"(max amplitude difference {np.degrees(difference):.1e} deg)"
    )

    options = parameters.ContinuationOptions()
    seconds, found = _clock(lambda: cycles.continue_cycles(AERO, VEHICLE, 27.34, 40.0, options))
    points = sum(len(b.parameter) for b in found["branches"])
    print(f"continuation from the Hopf point to 40 deg: {points} orbits, {seconds:.2f} s "
          f"({seconds / max(points, 1) * 1e3:.0f} ms per orbit)")


if __name__ == "__main__":
    main()
