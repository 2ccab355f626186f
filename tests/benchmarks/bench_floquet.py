"""Benchmark: pulsating (Floquet) charts, whole runs against earlier versions.

Plain script (``make bench``).  Each chart is run as ``stabmap run`` in a
subprocess (start-up included), with this tree and with two baselines, each
``git archive`` of a commit run from a temporary folder on the same
interpreter: the previous release (``STABMAP_BASELINE_REF``, main before the
speed work) and main with the numba kernel (``STABMAP_NUMBA_REF``, main
before the C kernel; it runs its numpy route where numba is not installed,
and says so).  Each ``REPEAT`` times in alternation; the minimum is kept.
Printed per run: wall time, CPU time of the process and its workers
(``getrusage`` of the children: the machine is shared, wall clock is only a
guide), microseconds per grid point per core, and the ratios to the
baselines measured in the same run; per chart its 2-job speed-up, beside
the best a second core could give with the one-point run's start-up serial.
A 1,000,000-point chart, where the compute outweighs the start-up, runs with
this tree only.  Then: the grid evaluation alone per
point (2048 random Fig. 7 points, one core, in subprocesses alternating with
the numba baseline; here on both routes, C kernel and numpy), against a naive
per-point ``solve_ivp`` monodromy, with the largest difference in Z; the
split of one run into grid and edges; the grid stage alone at jobs 1 and 2 with
its 2-job speed-up, against main (``STABMAP_BENCH_ONLY=grid`` runs only that);
the machine's own two-core ceiling (:mod:`machine`: the bound on any 2-job
speed-up here, ``STABMAP_BENCH_ONLY=machine`` runs only that);
and the cold start (the first run after install, before Python has cached the
package's byte code) against a warm one.

    .venv/bin/python tests/benchmarks/bench_floquet.py
"""

from __future__ import annotations

import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml
from baseline import baseline_tree
from machine import report as machine_ceiling
from refinement_lane import STEP_COUNTER, worker_figures
from refinement_lane import report as refinement_lanes
from scipy.integrate import solve_ivp

from stabmap.models.beam_thrust import point_stability, pulsating_options
from stabmap.models.beam_thrust.matrices import constant_thrust_matrix, pulsating_thrust_matrix
from stabmap.numerics import floquet_kernel
from stabmap.numerics.hill import set_distance
from stabmap.numerics.threads import single_thread

ROOT = Path(__file__).resolve().parents[2]
# main before the speed work (issue 13); override to compare with another release
BASELINE_REF = os.environ.get("STABMAP_BASELINE_REF", "1eb291e")
# main with the numba kernel, just before the C kernel replaced it
NUMBA_REF = os.environ.get("STABMAP_NUMBA_REF", "0ad4d61")
# main with the C kernel (start-up, threads and exit work is measured against it);
# empty to leave it out
MAIN_REF = os.environ.get("STABMAP_MAIN_REF", "main")
REPEAT = int(os.environ.get("STABMAP_BENCH_REPEAT", "3"))
SAMPLE = 40

FIXED = {"modes": 2, "control_gain": 1.0, "sensor_station": 0.5, "thrust_ratio": 0.1,
         "longitudinal_frequency": 100.0}
CHART_12K = {
    "name": "chart_12k", "model": "beam-thrust", "analysis": "pulsating",
    "parameters": FIXED,
    "sweep": {"thrust": {"start": 0.5, "stop": 26.5, "num": 60},
              "forcing_frequency": {"start": 0.05, "stop": 7.0, "num": 200}},
    "solver": {"method": "floquet", "edge_tolerance": 1e-8},
}

# the 12k chart's ranges at 500 x 2000: the start-up is 3-5 % of its run
CHART_1M = dict(CHART_12K, name="chart_1m", sweep={
    "thrust": {"start": 0.5, "stop": 26.5, "num": 500},
    "forcing_frequency": {"start": 0.05, "stop": 7.0, "num": 2000}})


def _fig7(loci_order: int) -> dict:
    case = yaml.safe_load((ROOT / "configs" / "beal_fig7.yaml").read_text())
    case["solver"]["loci_order"] = loci_order
    case["name"] = f"fig7_loci{loci_order}"
    case.pop("output", None)
    return case


def _baseline_tree(directory: Path, ref: str = BASELINE_REF, name: str = "baseline"
                   ) -> Path | None:
    """The ``stabmap`` package of commit ``ref`` (:func:`baseline.baseline_tree`)."""
    return baseline_tree(directory, ref, name)


def _run(case_file: Path, jobs: int, output: Path, tree: Path | None,
         environment: dict[str, str] | None = None) -> tuple[float, float]:
    """(wall, CPU of the process and its workers) of one ``stabmap run``."""
    env = dict(os.environ, **(environment or {}))
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    command = [sys.executable, "-m", "stabmap", "run",  # as the console script
               str(case_file), "-o", str(output), "--jobs", str(jobs), "--overwrite",
               "--no-plot", "--quiet"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(command, env=env, capture_output=True, text=True,
                          cwd=tree or ROOT)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode not in (0, 3):
        raise RuntimeError(f"stabmap run failed ({done.returncode}): {done.stderr[-500:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def start_up(directory: Path, baselines: dict[str, Path]) -> float:
    """A one-point chart: interpreter, imports, validation, loading the kernel,
    writing the file; what every run pays before (and after) its grid.
    Returns this tree's wall time (minimum)."""
    case = dict(CHART_12K, name="one_point",
                sweep={"thrust": {"values": [10.0]}, "forcing_frequency": {"values": [1.0]}})
    case_file = directory / "one_point.yaml"
    case_file.write_text(yaml.safe_dump(case))
    runs: dict[str, list[tuple[float, float]]] = {"this tree": []}
    runs.update({label: [] for label in baselines})
    for _ in range(REPEAT + 2):
        runs["this tree"].append(_run(case_file, 1, directory / "one.h5", None))
        for label, tree in baselines.items():
            runs[label].append(_run(case_file, 1, directory / "one_base.h5", tree))
    line = "start-up (a one-point run, jobs 1): "
    for label, values in runs.items():
        line += (f"{label} wall {min(v[0] for v in values):.2f} s, "
                 f"CPU {min(v[1] for v in values):.2f} s; ")
    print(line.rstrip("; "))
    return min(v[0] for v in runs["this tree"])


def whole_runs(directory: Path, baselines: dict[str, Path], start: float) -> None:
    """Each chart at jobs 1 and 2, against the baselines; the 1,000,000-point
    chart (where the compute outweighs the start-up ``start``) with this tree
    only: the previous release would take minutes."""
    charts = [("12,000-point chart", CHART_12K, baselines),
              ("Fig. 7, loci_order 1", _fig7(1), baselines),
              ("Fig. 7, shipped loci_order 2", _fig7(2), baselines),
              ("1,000,000-point chart", CHART_1M, {})]
    for label, case, trees in charts:
        case_file = directory / f"{case['name']}.yaml"
        case_file.write_text(yaml.safe_dump(case))
        size = int(np.prod([axis["num"] for axis in case["sweep"].values()]))
        print(f"{label}: {size} points")
        ours: dict[int, tuple[float, float]] = {}
        for jobs in (1, 2):
            runs: dict[str, list[tuple[float, float]]] = {"this tree": []}
            runs.update({name: [] for name in trees})
            for _ in range(REPEAT):
                runs["this tree"].append(_run(case_file, jobs, directory / "ours.h5", None))
                for name, tree in trees.items():
                    runs[name].append(_run(case_file, jobs, directory / "base.h5", tree))
            wall = min(r[0] for r in runs["this tree"])
            cpu = min(r[1] for r in runs["this tree"])
            ours[jobs] = (wall, cpu)
            print(f"  jobs {jobs}: wall {wall:.2f} s ({wall * jobs / size * 1e6:.0f} us per "
                  f"point per core), CPU {cpu:.2f} s ({cpu / size * 1e6:.0f} us per point)")
            for name in trees:
                base_wall = min(r[0] for r in runs[name])
                base_cpu = min(r[1] for r in runs[name])
                print(f"    {name}: wall {base_wall:.2f} s, CPU {base_cpu:.2f} s: this tree "
                      f"x{base_wall / wall:.1f} wall, x{base_cpu / cpu:.1f} CPU")
        # the start-up is serial: no second core can do better than halve the rest
        bound = ours[1][0] / (start + max(ours[1][0] - start, 0.0) / 2)
        print(f"  2-job speed-up (wall, noisy under load): x{ours[1][0] / ours[2][0]:.2f}; "
              f"upper bound, a perfect halving of all but the {start:.2f} s start-up: "
              f"x{bound:.2f}")


def _points(count: int, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    points = {name: np.full(count, value) for name, value in FIXED.items()}
    points["thrust"] = rng.uniform(0.5, 26.5, count)
    points["forcing_frequency"] = rng.uniform(0.05, 7.0, count)
    return points


def naive_z(thrust: float, frequency: float) -> tuple[np.ndarray, float]:
    """Z by a generic adaptive integrator over the full period (the naive route)."""
    args = (2, np.array([thrust]), np.array([1.0]), np.array([0.5]))
    mean = constant_thrust_matrix(*args)[0]
    amplitude = 0.1 * pulsating_thrust_matrix(*args, np.array([frequency / 100.0]))[0]
    m = mean.shape[0]

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        x = y.reshape(2 * m, 2 * m)
        stiffness = mean + np.cos(frequency * t) * amplitude
        return np.concatenate([x[m:], -stiffness @ x[:m]]).ravel()

    start = time.process_time()
    solution = solve_ivp(rhs, (0.0, 2 * np.pi / frequency), np.eye(2 * m).ravel(),
                         method="DOP853", rtol=1e-10, atol=1e-12)
    elapsed = time.process_time() - start
    monodromy = solution.y[:, -1].reshape(2 * m, 2 * m)
    # reversible system: M + M^-1 = 2 diag(M11, M22), so Z = eig(M11)
    return np.linalg.eigvals(monodromy[:m, :m]).astype(complex), elapsed


# evaluate_points on 2048 random Fig. 7 points, one core: CPU per point, the
# minimum of REPEAT; run in a subprocess from a tree (this one or a baseline)
GRID_SNIPPET = """
import json, sys, time
import numpy as np
from stabmap.models.beam_thrust import point_stability, pulsating_options
from stabmap.numerics import floquet_kernel
from stabmap.numerics.threads import single_thread
rng = np.random.default_rng(0)
n, repeat = 2048, int(sys.argv[1])
points = {name: np.full(n, value) for name, value in json.loads(sys.argv[2]).items()}
points["thrust"] = rng.uniform(0.5, 26.5, n)
points["forcing_frequency"] = rng.uniform(0.05, 7.0, n)
options = pulsating_options.PulsatingOptions()
with single_thread():
    point_stability.evaluate_points(points, options)  # load the kernel, warm caches
    best = np.inf
    for _ in range(repeat):
        start = time.process_time()
        point_stability.evaluate_points(points, options)
        best = min(best, time.process_time() - start)
print(json.dumps({"per_point": best / n, "compiled": bool(floquet_kernel.AVAILABLE)}))
"""


def _grid_in(tree: Path | None) -> tuple[float, bool]:
    """(CPU per point, whether the compiled kernel ran) of GRID_SNIPPET from ``tree``."""
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    done = subprocess.run([sys.executable, "-c", GRID_SNIPPET, str(REPEAT), json.dumps(FIXED)],
                          env=env, capture_output=True, text=True, cwd=tree or ROOT, check=True)
    answer = json.loads(done.stdout.strip().splitlines()[-1])
    return float(answer["per_point"]), bool(answer["compiled"])


def grid_alone(numba_tree: Path | None) -> None:
    options = pulsating_options.PulsatingOptions()
    points = _points(2048)
    per_point = {}
    # this tree's compiled route and main's numba kernel, alternating subprocesses
    runs: dict[str, list[float]] = {"C kernel": [], "main (numba)": []}
    numba_ran = False
    for _ in range(REPEAT):
        runs["C kernel"].append(_grid_in(None)[0])
        if numba_tree is not None:
            value, numba_ran = _grid_in(numba_tree)
            runs["main (numba)"].append(value)
    per_point["C kernel"] = min(runs["C kernel"])
    if runs["main (numba)"]:
        label = "main (numba)" if numba_ran else "main (numba not installed: its numpy route)"
        per_point[label] = min(runs["main (numba)"])
    with single_thread():
        floquet_kernel.ENABLED = False
        point_stability.evaluate_points(points, options)  # warm caches
        best = np.inf
        for _ in range(REPEAT):
            start = time.process_time()
            point_stability.evaluate_points(points, options)
            best = min(best, time.process_time() - start)
        per_point["numpy route"] = best / 2048
        floquet_kernel.ENABLED = floquet_kernel.AVAILABLE
        sample = _points(SAMPLE, seed=1)
        ours = point_stability.evaluate_points(sample, options)
        del ours
        args = (2, sample["thrust"], sample["control_gain"], sample["sensor_station"])
        ours_z = point_stability._floquet_method(
            constant_thrust_matrix(*args),
            0.1 * pulsating_thrust_matrix(*args, sample["forcing_frequency"] / 100.0),
            sample["forcing_frequency"], options).z
        naive, worst = [], 0.0
        for k in range(SAMPLE):
            z, elapsed = naive_z(sample["thrust"][k], sample["forcing_frequency"][k])
            naive.append(elapsed)
            worst = max(worst, set_distance(ours_z[k:k + 1], z[None])[0]
                        / (1.0 + np.abs(z).max()))
    naive_point = float(np.mean(naive))
    print("grid evaluation alone, 1 core, CPU time per point (2048 random Fig. 7 points):")
    for route, value in per_point.items():
        print(f"  {route}: {value * 1e6:.1f} us  (naive solve_ivp x{naive_point / value:.0f})")
    print(f"  naive solve_ivp monodromy (DOP853, rtol 1e-10): {naive_point * 1e6:.0f} us; "
          f"largest relative difference in Z against it: {worst:.1e}")


def split(directory: Path) -> None:
    """Grid and edges of the 12,000-point chart in one process (jobs 1), CPU time."""
    from stabmap.case import load_case
    from stabmap.sweep.engine import Engine

    case_file = directory / "chart_12k.yaml"
    case = load_case(case_file)
    engine = Engine(case, jobs=1)
    marks: dict[str, float] = {}
    collect, assemble = engine._collect, engine._assemble

    def timed_collect(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        start = time.process_time()
        collect(*args, **kwargs)
        marks["grid"] = time.process_time() - start

    def timed_assemble(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        start = time.process_time()
        value = assemble(*args, **kwargs)
        marks["edges"] = time.process_time() - start
        return value

    engine._collect, engine._assemble = timed_collect, timed_assemble  # type: ignore[method-assign]
    engine.run(directory / "split.h5")
    size = case.size
    print(f"12,000-point chart in one process (warm): grid {marks['grid']:.2f} s CPU "
          f"({marks['grid'] / size * 1e6:.1f} us per point), edges and loci "
          f"{marks['edges']:.2f} s CPU")


# the baseline of edges_split: main (the edge rounds as merged), run as a tree beside
# this one with the same kernels; override with another commit
EDGES_BASELINE_REF = os.environ.get("STABMAP_EDGES_BASELINE_REF", "main")

_EDGES_WORKER = """
import json, sys, threading, time
import numpy as np
from stabmap.case import load_case
from stabmap.models.beam_thrust import pulsating
from stabmap.numerics import floquet_kernel
from stabmap.sweep.engine import Engine

case_file, jobs, repeat, intervals = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
engine = Engine(load_case(case_file), jobs=jobs)
counts = {"rounds": 0, "points": 0}
row_probe = pulsating._row_probe
# half-period steps the kernel integrates (first fine and coarse, then each doubling),
# in the grid and in one finalize call: the same code per step in both, so their
# ratio is that of the stages' kernel times while the probe points and their bits stay
steps = {"grid_steps": 0, "finalize_steps": 0}
stage = {"name": "grid_steps"}
""" + STEP_COUNTER + r"""
def counting_row_probe(*args, **kwargs):
    probe = row_probe(*args, **kwargs)
    def counted(row, x):
        counts["rounds"] += 1
        counts["points"] += int(np.size(x))
        return probe(row, x)
    return counted

pulsating._row_probe = counting_row_probe
collect, assemble = engine._collect, engine._assemble
best = {"cpu": float("inf"), "wall": float("inf")}

def timed_collect(*args, **kwargs):
    cpu, wall = time.process_time(), time.perf_counter()
    collect(*args, **kwargs)
    best["grid_cpu"], best["grid_wall"] = time.process_time() - cpu, time.perf_counter() - wall

def timed_assemble(finished, parallel):
    for _ in range(repeat):  # the grid once, finalize repeatedly (it is pure)
        counts.update(rounds=0, points=0)
        stage["name"], steps["finalize_steps"] = "finalize_steps", 0
        cpu, wall = time.process_time(), time.perf_counter()
        value = assemble(finished, parallel)
        best["cpu"] = min(best["cpu"], time.process_time() - cpu)
        best["wall"] = min(best["wall"], time.perf_counter() - wall)
    np.savez(intervals, lower=value.variables["unstable_lo"], upper=value.variables["unstable_hi"])
    return value

engine._collect, engine._assemble = timed_collect, timed_assemble
engine.run(__import__("pathlib").Path(intervals).with_suffix(".h5"))
print(json.dumps(dict(best, **counts, **steps)))
"""


def _edges_run(case_file: Path, jobs: int, tree: Path | None, intervals: Path
               ) -> dict[str, float]:
    """Grid (its first run in the process: the kernel's load included) and finalize of
    one chart in a fresh process: best CPU and wall of ``REPEAT`` finalize calls, probe
    rounds and points; the intervals are saved to ``intervals`` (npz)."""
    return worker_figures(_EDGES_WORKER, case_file, jobs, intervals, tree, "edges split")


def _best(runs: list[dict[str, float]]) -> dict[str, float]:
    """Per figure the minimum over the runs (the counts are the same in every run)."""
    return {key: min(run[key] for run in runs) for key in runs[0]}


def _step_ratio(best: dict[str, float]) -> str:
    """finalize / grid of the kernel's half-period steps ("n/a" where the baseline tree
    does not count them): the ratio of the two stages' kernel times, which no change
    that keeps every probe point and its bits can lower (the kernel is 74-81 % of
    either stage; docs/performance.md, "the kernel's floor")."""
    if not best.get("grid_steps"):
        return "n/a"
    return f"{best['finalize_steps'] / best['grid_steps']:.3f}"


def _interval_differences(ours: Path, base: Path, tolerance: float) -> list[str]:
    """Rows whose intervals differ by more than ``tolerance`` (or in number), one line
    each with both lists; decide which is right by a dense probe of the row."""
    mine, theirs = np.load(ours), np.load(base)
    lines = []
    for row in range(mine["lower"].shape[0]):
        a = [np.asarray(v[row][np.isfinite(v[row])]) for v in (mine["lower"], mine["upper"])]
        b = [np.asarray(v[row][np.isfinite(v[row])]) for v in (theirs["lower"], theirs["upper"])]
        same = a[0].size == b[0].size and all(
            np.abs(x - y).max(initial=0.0) <= tolerance for x, y in zip(a, b, strict=True))
        if not same:
            lines.append(f"    row {row}: this tree {np.c_[a[0], a[1]].round(7).tolist()}, "
                         f"baseline {np.c_[b[0], b[1]].round(7).tolist()}")
    return lines


def edges_split(directory: Path) -> None:
    """Finalize (edges and loci) against the grid of the 12,000-point and Fig. 7 charts, at
    jobs 1 and 2: wall and CPU of each (in-process stage timer, minimum of the repeats),
    probe rounds and points, against the baseline tree measured in the same run
    (alternating fresh processes); then every row's intervals against the baseline's;
    then finalize's two lanes apart, the edge refinement and the narrow-region search,
    each against the grid (:mod:`refinement_lane`)."""
    _edges_against_baseline(directory)
    refinement_lanes(directory, [("12,000-point chart", CHART_12K),
                                 ("Fig. 7 (loci_order 2)", _fig7(2))])


def _edges_against_baseline(directory: Path) -> None:
    tree = baseline_tree(directory, EDGES_BASELINE_REF, "edges_baseline")
    print(f"finalize (edges and loci) against the grid, in-process; minimum of {REPEAT} "
          f"finalize calls in each of 2 alternating processes per tree; baseline "
          f"{EDGES_BASELINE_REF}; load average {os.getloadavg()[0]:.1f}:")
    for label, case in (("12,000-point chart", CHART_12K), ("Fig. 7 (loci_order 2)", _fig7(2))):
        case_file = directory / f"edges_{case['name']}.yaml"
        case_file.write_text(yaml.safe_dump(case))
        trees = {"this tree": None} if tree is None else {"this tree": None, "baseline": tree}
        for jobs in (1, 2):
            runs: dict[str, list[dict[str, float]]] = {name: [] for name in trees}
            for _ in range(2):
                for name, path in trees.items():
                    runs[name].append(_edges_run(case_file, jobs, path,
                                                 directory / f"{name[:4]}_{jobs}.npz"))
            for name in trees:
                best = _best(runs[name])
                print(f"  {label}, jobs {jobs}, {name}: grid wall {best['grid_wall']:.3f} s, "
                      f"CPU {best['grid_cpu']:.3f} s; finalize wall {best['wall']:.3f} s, "
                      f"CPU {best['cpu']:.3f} s (x{best['wall'] / best['grid_wall']:.2f} the "
                      f"grid's wall, x{best['cpu'] / best['grid_cpu']:.2f} its CPU); "
                      f"{best['rounds']:.0f} rounds, {best['points']:.0f} probe points; "
                      f"kernel half-period steps: finalize {best['finalize_steps']:.0f}, grid "
                      f"{best['grid_steps']:.0f} (x{_step_ratio(best)})")
            if tree is not None:
                ours, base = _best(runs["this tree"]), _best(runs["baseline"])
                print(f"    finalize against the baseline: x{base['cpu'] / ours['cpu']:.2f} "
                      f"CPU, x{base['wall'] / ours['wall']:.2f} wall; load average "
                      f"{os.getloadavg()[0]:.1f}")
        if tree is not None:
            tolerance = float(case["solver"].get("edge_tolerance", 1e-8))
            for jobs in (1, 2):
                lines = _interval_differences(directory / f"this_{jobs}.npz",
                                              directory / f"base_{jobs}.npz", tolerance)
                print(f"  {label}, jobs {jobs}: {len(lines)} rows whose intervals differ from "
                      f"the baseline's by more than {tolerance:g}")
                for line in lines:
                    print(line)


# the grid stage alone (the engine's collection of every chunk, checkpoint
# saves included; finalize skipped) in one process, best of `repeat` fresh engines
_GRID_STAGE_WORKER = """
import json, sys, time
from pathlib import Path
from stabmap.case import load_case
from stabmap.sweep.engine import Engine

case_file, jobs, repeat = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
best = {"wall": float("inf"), "cpu": float("inf")}

class GridDone(Exception):
    pass

for attempt in range(repeat + 1):  # the first loads the kernel and warms the caches
    engine = Engine(load_case(case_file), jobs=jobs)
    collect = engine._collect

    def timed_collect(*args, **kwargs):
        cpu, wall = time.process_time(), time.perf_counter()
        collect(*args, **kwargs)
        if attempt:
            best["cpu"] = min(best["cpu"], time.process_time() - cpu)
            best["wall"] = min(best["wall"], time.perf_counter() - wall)
        raise GridDone

    engine._collect = timed_collect
    try:
        engine.run(Path(case_file).with_suffix(f".grid{jobs}.h5"))
    except GridDone:
        pass
    engine.discard_checkpoint()
print(json.dumps(best))
"""


def _grid_stage_run(case_file: Path, jobs: int, tree: Path | None) -> dict[str, float]:
    """Best wall and CPU of the grid stage in a fresh process of ``tree`` (None: this one)."""
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    done = subprocess.run([sys.executable, "-c", _GRID_STAGE_WORKER, str(case_file), str(jobs),
                           str(REPEAT)], env=env, capture_output=True, text=True,
                          cwd=tree or ROOT)
    if done.returncode != 0:
        raise RuntimeError(f"grid stage failed: {done.stderr[-500:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def grid_stage(directory: Path) -> None:
    """The grid stage (chunks in threads, issue 13's 2-job speed-up) at jobs 1 and 2,
    wall and CPU, this tree against main (``MAIN_REF``) in the same run, alternating."""
    tree = baseline_tree(directory, MAIN_REF, "grid_main") if MAIN_REF else None
    trees = {"this tree": None} | ({f"main ({MAIN_REF})": tree} if tree is not None else {})
    print(f"grid stage in-process (engine, checkpoint saves included; best of {REPEAT} in "
          f"each of {REPEAT} alternating processes), load average "
          f"{os.getloadavg()[0]:.1f} at the start:")
    for label, case in (("12,000-point chart", CHART_12K), ("Fig. 7 (48,000 points)", _fig7(2))):
        case_file = directory / f"grid_{case['name']}.yaml"
        case_file.write_text(yaml.safe_dump(case))
        size = int(np.prod([axis["num"] for axis in case["sweep"].values()]))
        best: dict[tuple[str, int], dict[str, float]] = {}
        for _ in range(REPEAT):
            for jobs in (1, 2):
                for name, path in trees.items():
                    run = _grid_stage_run(case_file, jobs, path)
                    old = best.get((name, jobs), {"wall": np.inf, "cpu": np.inf})
                    best[name, jobs] = {key: min(old[key], run[key]) for key in old}
        for name in trees:
            one, two = best[name, 1], best[name, 2]
            print(f"  {label}, {name}: jobs 1 wall {one['wall']:.3f} s, CPU {one['cpu']:.3f} s "
                  f"({one['cpu'] / size * 1e6:.1f} us per point); jobs 2 wall "
                  f"{two['wall']:.3f} s, CPU {two['cpu']:.3f} s; 2-job speed-up "
                  f"x{one['wall'] / two['wall']:.2f} (wall)")
    print(f"  load average {os.getloadavg()[0]:.1f} at the end")


def cold_start(directory: Path) -> None:
    """First run after install (no byte code cached for stabmap) against a warm run.

    An editable install compiles nothing: the first run compiles stabmap's
    modules to byte code and loads the C kernel from disk.  A fresh copy of
    this tree's package with the built libraries beside it has exactly that
    state; its second run is warm.
    """
    case_file = directory / "chart_12k.yaml"
    fresh = directory / "fresh"
    shutil.copytree(ROOT / "stabmap", fresh / "stabmap",
                    ignore=shutil.ignore_patterns("__pycache__"))
    cold = _run(case_file, 1, directory / "cold.h5", fresh)
    warm = min((_run(case_file, 1, directory / "warm.h5", fresh) for _ in range(REPEAT)),
               key=lambda run: run[0])
    print(f"cold start (first run after install, no byte code yet): wall {cold[0]:.2f} s, "
          f"CPU {cold[1]:.2f} s, against warm wall {warm[0]:.2f} s, CPU {warm[1]:.2f} s "
          f"(12,000-point chart, jobs 1)")


def main() -> None:
    load = os.getloadavg()[0]
    kernel = (f"C kernel {Path(floquet_kernel.library_file()).name}, "
              f"{floquet_kernel.lanes()} lanes" if floquet_kernel.AVAILABLE
              else "C kernel not built (numpy route)")
    print(f"load average {load:.1f} on {os.cpu_count()} cores (CPU times are the reliable "
          f"figures; wall times scale with the load); {kernel}; baselines: previous "
          f"release {BASELINE_REF}, main with numba {NUMBA_REF}, main {MAIN_REF or '(none)'}")
    with tempfile.TemporaryDirectory() as name:
        directory = Path(name)
        only = os.environ.get("STABMAP_BENCH_ONLY")
        if only in ("grid", "machine"):
            machine_ceiling(3 * REPEAT)
            if only == "grid":
                grid_stage(directory)
            return
        only_edges = only == "edges"
        if not only_edges:
            baselines = {}
            release = _baseline_tree(directory, BASELINE_REF, "release")
            if release is not None:
                baselines["previous release"] = release
            numba_tree = _baseline_tree(directory, NUMBA_REF, "numba")
            if numba_tree is not None:
                baselines["main (numba)"] = numba_tree
            main_tree = _baseline_tree(directory, MAIN_REF, "main") if MAIN_REF else None
            if main_tree is not None:
                baselines[f"main ({MAIN_REF}, C kernel)"] = main_tree
            start = start_up(directory, baselines)
            machine_ceiling(3 * REPEAT)  # what any 2-job speed-up below is bounded by
            whole_runs(directory, baselines, start)
            split(directory)
            grid_stage(directory)
        edges_split(directory)
        if only_edges:
            return
        cold_start(directory)
        grid_alone(numba_tree)


if __name__ == "__main__":
    main()
