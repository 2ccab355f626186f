"""Wing-rock timings: MTS over a sweep, batched vs per-point simulation, continuation,
and the bifurcation diagram (configs/wingrock_bifurcation.yaml) split into the
simulation per alpha0 and the continuation.

Plain script (``make bench``); prints wall and CPU times and ratios against a
baseline measured in the same run.  The machine is shared: CPU times
(``time.process_time``) are the reliable figures.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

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


def diagram() -> None:
    """The 81-alpha0 diagram in one process: simulation per point, continuation apart."""
    from stabmap.case import load_case
    from stabmap.sweep.engine import Engine

    case = load_case(Path(__file__).resolve().parents[2] / "configs"
                     / "wingrock_bifurcation.yaml")
    engine = Engine(case, jobs=1)
    marks: dict[str, float] = {}
    collect, assemble = engine._collect, engine._assemble

    def timed(name, function):  # noqa: ANN001, ANN202
        def run(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
            start = time.process_time()
            value = function(*args, **kwargs)
            marks[name] = time.process_time() - start
            return value
        return run

    engine._collect = timed("simulation", collect)  # type: ignore[method-assign]
    engine._assemble = timed("continuation", assemble)  # type: ignore[method-assign]
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as directory:
        engine.run(Path(directory) / "diagram.h5")
    wall = time.perf_counter() - start
    print(f"bifurcation diagram, {case.size} alpha0, one process (load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores): wall {wall:.1f} s; CPU: "
          f"simulation {marks['simulation']:.1f} s ({marks['simulation'] / case.size:.2f} s "
          f"per alpha0), continuation and finalize {marks['continuation']:.1f} s")


if __name__ == "__main__":
    main()
    diagram()
