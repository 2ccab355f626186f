"""Benchmark: a 400 x 400 spinning-rocket P-U map (Tomita Example 1).

Prints the wall time of ``evaluate`` on all 160,000 points with the default
closed-form quartic route and with LAPACK eigenvalues of the 4x4 state
matrix (the baseline, measured in the same run), their ratio, and the time
of ``finalize`` (edge bisection to 1e-8, critical curves, overlays).
"""

from __future__ import annotations

import time

import numpy as np

from stabmap.models.spinning_rocket import boundary, parameters


def _points(spin: np.ndarray, speed: np.ndarray) -> dict:
    fixed = {p.name: p.default for p in parameters.PARAMETERS if p.name not in ("spin", "speed")}
    points = {k: np.full(spin.size, v, dtype=float) for k, v in fixed.items()
              if k not in parameters.STRUCTURED_NAMES}
    points.update(stations=None, equations=fixed["equations"], spin=spin, speed=speed)
    return points


def main() -> None:
    spin_axis = np.linspace(0.0, 1.5, 400)
    speed_axis = np.linspace(0.0, 4.0, 400)
    spin, speed = (a.ravel() for a in np.meshgrid(spin_axis, speed_axis, indexing="ij"))
    points = _points(spin, speed)
    timings = {}
    results = {}
    for method in ("eigenvalues", "quartic"):
        solver = parameters.BoundarySolver(method=method)
        best = np.inf
        for _ in range(3):
            start = time.perf_counter()
            results[method] = boundary.evaluate(points, solver)
            best = min(best, time.perf_counter() - start)
        timings[method] = best
    solver = parameters.BoundarySolver()
    grid = {k: v.reshape(400, 400) for k, v in results["quartic"].items()}
    fixed = {p.name: p.default for p in parameters.PARAMETERS if p.name not in ("spin", "speed")}
    start = time.perf_counter()
    boundary.finalize({"spin": spin_axis, "speed": speed_axis}, fixed, solver, grid,
                lambda q: boundary.evaluate(q, solver))
    finalize_time = time.perf_counter() - start
    difference = np.abs(results["quartic"]["growth_rate"]
                        - results["eigenvalues"]["growth_rate"]).max()
    print(f"400x400 evaluate, eigenvalues (baseline): {timings['eigenvalues']:.3f} s")
    print(f"400x400 evaluate, quartic (default):      {timings['quartic']:.3f} s")
    ratio = timings["eigenvalues"] / timings["quartic"]
    print(f"speed-up quartic/eigenvalues:             {ratio:.1f}x")
    print(f"finalize (edges to 1e-8, curves):         {finalize_time:.3f} s")
    print(f"max |growth_rate difference|:             {difference:.2e}")


if __name__ == "__main__":
    main()
