"""Benchmark: the Fig. 7 Floquet chart (120 x 400 points) on 2 cores.

Prints wall time of the whole run (grid + located boundaries), its split,
microseconds per grid point, and the ratio against a naive baseline measured
in the same run: one ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10)
full-period monodromy per point on a sample of points, extrapolated to the
grid.  Also the largest difference in Z between the two on the sample.

    .venv/bin/python tests/benchmarks/bench_floquet.py
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from threadpoolctl import threadpool_limits

from stabmap.case import load_case
from stabmap.models.beam_thrust import point_stability, pulsating_options
from stabmap.models.beam_thrust.matrices import constant_thrust_matrix, pulsating_thrust_matrix
from stabmap.numerics.hill import set_distance
from stabmap.sweep.engine import Engine

ROOT = Path(__file__).resolve().parents[2]
JOBS = 2
SAMPLE = 40


def baseline_z(thrust: float, frequency: float, fixed: dict) -> tuple[np.ndarray, float]:
    """Z by a generic adaptive integrator over the full period (the naive route)."""
    args = (2, np.array([thrust]), np.array([fixed["control_gain"]]),
            np.array([fixed["sensor_station"]]))
    mean = constant_thrust_matrix(*args)[0]
    ratio = frequency / fixed["longitudinal_frequency"]
    amplitude = fixed["thrust_ratio"] * pulsating_thrust_matrix(*args, np.array([ratio]))[0]
    m = mean.shape[0]

    def rhs(t, y):
        x = y.reshape(2 * m, 2 * m)
        stiffness = mean + np.cos(frequency * t) * amplitude
        return np.concatenate([x[m:], -stiffness @ x[:m]]).ravel()

    start = time.perf_counter()
    solution = solve_ivp(rhs, (0.0, 2 * np.pi / frequency), np.eye(2 * m).ravel(),
                         method="DOP853", rtol=1e-10, atol=1e-12)
    elapsed = time.perf_counter() - start
    monodromy = solution.y[:, -1].reshape(2 * m, 2 * m)
    # reversible system: M + M^-1 = 2 diag(M11, M22), so Z = eig(M11)
    return np.linalg.eigvals(monodromy[:m, :m]).astype(complex), elapsed


def main() -> None:
    case = load_case(ROOT / "configs" / "beal_fig7.yaml")
    size = case.size
    # the target is for first-order loci (the paper's chart); the
    # shipped case also searches second-order tongues: time both
    first_order = dataclasses.replace(
        case, solver=case.solver.model_copy(update={"loci_order": 1}))
    walls = {}
    for label, variant in (("loci_order 1", first_order),
                           (f"shipped, loci_order {case.solver.loci_order}", case)):
        with tempfile.TemporaryDirectory() as directory:
            engine = Engine(variant, jobs=JOBS)
            start = time.perf_counter()
            engine.run(Path(directory) / "fig7.h5")
            walls[label] = time.perf_counter() - start

    # grid alone, one process, for the per-point cost
    fixed = dict(case.fixed)
    thrust, frequency = np.meshgrid(case.axes["thrust"], case.axes["forcing_frequency"],
                                    indexing="ij")
    rng = np.random.default_rng(0)
    pick = rng.choice(size, 2048, replace=False)
    points = {name: np.full(pick.size, value) for name, value in fixed.items()}
    points.update(thrust=thrust.ravel()[pick], forcing_frequency=frequency.ravel()[pick])
    with threadpool_limits(1):
        start = time.perf_counter()
        ours = point_stability.evaluate_points(points, pulsating_options.PulsatingOptions())
        per_point = (time.perf_counter() - start) / pick.size
        ours_z = point_stability._floquet_method(  # Z for the accuracy comparison
            constant_thrust_matrix(2, points["thrust"][:SAMPLE], points["control_gain"][:SAMPLE],
                                   points["sensor_station"][:SAMPLE]),
            fixed["thrust_ratio"] * pulsating_thrust_matrix(
                2, points["thrust"][:SAMPLE], points["control_gain"][:SAMPLE],
                points["sensor_station"][:SAMPLE],
                points["forcing_frequency"][:SAMPLE] / fixed["longitudinal_frequency"]),
            points["forcing_frequency"][:SAMPLE], pulsating_options.PulsatingOptions()).z
        naive = []
        worst = 0.0
        for k in range(SAMPLE):
            z, elapsed = baseline_z(points["thrust"][k], points["forcing_frequency"][k], fixed)
            naive.append(elapsed)
            scale = 1.0 + np.abs(z).max()
            worst = max(worst, set_distance(ours_z[k:k + 1], z[None])[0] / scale)
    naive_per_point = float(np.mean(naive))
    failed = int(np.count_nonzero(ours["status"]))
    print(f"Fig. 7 chart: {size} points, {JOBS} jobs, load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores (figures scale with load)")
    for label, wall in walls.items():
        print(f"  wall time, grid + located boundaries ({label}): {wall:.2f} s"
              f" = {wall * JOBS / size * 1e6:.0f} us per grid point per core")
    print(f"  grid evaluation alone, 1 core: {per_point * 1e6:.1f} us per point "
          f"({failed} failed in the sample)")
    print(f"  naive solve_ivp monodromy (DOP853, rtol 1e-10): {naive_per_point * 1e6:.0f} us "
          f"per point on {SAMPLE} sampled points")
    print(f"  speed-up of the grid evaluation over the naive route: "
          f"{naive_per_point / per_point:.0f}x")
    print(f"  largest relative difference in Z against the naive route: {worst:.1e}")


if __name__ == "__main__":
    main()
