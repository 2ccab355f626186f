"""Wing-rock timings: MTS over a sweep, batched vs per-point simulation, continuation,
and the bifurcation diagram (configs/wingrock_bifurcation.yaml) split into the
simulation per alpha0 and the continuation.

Plain script (``make bench``); prints wall and CPU times and ratios against a
baseline measured in the same run: the previous release (``git archive`` of
``STABMAP_BASELINE_REF``, default main before the wing-rock speed work, run
from a temporary folder on the same interpreter), repeats alternating
(``STABMAP_BENCH_REPEAT``, default 3), minima printed.  The machine is shared:
CPU times (``time.process_time``, ``getrusage`` of the children) are the
reliable figures.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from baseline import baseline_tree

from stabmap.models.wing_rock import cubic, cycles, equations, mts, parameters, simulation
from stabmap.models.wing_rock.aero import PRESETS

AERO = PRESETS["appendix-b-uniform"]
VEHICLE = equations.Vehicle()
ROOT = Path(__file__).resolve().parents[2]
CASE = ROOT / "configs" / "wingrock_bifurcation.yaml"
# main when the wing-rock speed work began (issue 13); override to compare with another release
BASELINE_REF = os.environ.get("STABMAP_BASELINE_REF", "0ad4d61")
REPEAT = int(os.environ.get("STABMAP_BENCH_REPEAT", "3"))


def _clock(function):  # noqa: ANN001, ANN202
    """(CPU seconds of this process, value): the machine is shared, wall time is not."""
    start = time.process_time()
    value = function()
    return time.process_time() - start, value


def main() -> None:
    alpha0 = np.radians(np.arange(20.0, 40.001, 0.25))
    seconds, _ = _clock(lambda: mts.mts_coefficients(cubic.cubic_model(AERO, VEHICLE, alpha0)))
    print("CPU times of this process:")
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

    threshold = simulation.SCALAR_POINTS
    simulation.SCALAR_POINTS = 0  # every batch through the numpy integrator
    numpy_seconds, numpy_run = _clock(batched)
    simulation.SCALAR_POINTS = threshold
    keys = simulation.CycleMeasures.__dataclass_fields__
    same = all(np.array_equal(getattr(run.measures, k), getattr(numpy_run.measures, k),
                              equal_nan=True) for k in keys)
    print(f"the same {sample.size} points through the numpy batch: {numpy_seconds:.2f} s, "
          f"plain-float route (batches <= {threshold} points) x{numpy_seconds / batch_seconds:.1f}"
          f" faster, measures bitwise equal: {same}")

    options = parameters.ContinuationOptions()
    seconds, found = _clock(lambda: cycles.continue_cycles(AERO, VEHICLE, 27.34, 40.0, options))
    points = sum(len(b.parameter) for b in found["branches"])
    print(f"continuation from the Hopf point to 40 deg: {points} orbits, {seconds:.2f} s "
          f"({seconds / max(points, 1) * 1e3:.0f} ms per orbit)")


def stages(jobs: int = 1) -> dict[str, float]:
    """The 81-alpha0 diagram in this process: CPU and wall of the grid and of finalize.

    ``simulation`` is the engine's grid stage (the 81 points to their attractors,
    chunk by chunk, plus the MTS columns), ``continuation`` its finalize (onset,
    Hopf point, the periodic-orbit branches and their bifurcations).  CPU is
    this process's: with ``jobs`` 1 the whole cost of each stage; with 2 the
    walls are the ones that matter (the grid and the branches on the workers).
    A tree with early tasks (``Analysis.early_tasks``) runs continuations
    during the grid: with one job their CPU is moved from ``simulation`` to
    ``continuation`` (``early`` on its own), with 2 jobs the grid's wall
    includes them (``grid_wall``) and ``continuation_wall`` is what is left.
    """
    from stabmap.case import load_case
    from stabmap.sweep import engine as engine_module
    from stabmap.sweep.engine import Engine

    case = load_case(CASE)
    engine = Engine(case, jobs=jobs)
    marks: dict[str, float] = {"early": 0.0}
    collect, assemble = engine._collect, engine._assemble

    def timed(name, function):  # noqa: ANN001, ANN202
        def run(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
            start, wall = time.process_time(), time.perf_counter()
            value = function(*args, **kwargs)
            marks[name] = time.process_time() - start
            marks[f"{name}_wall"] = time.perf_counter() - wall
            return value
        return run

    item = getattr(engine_module, "_stream_item", None)
    if item is not None:  # in process (one job) the early tasks run inside _collect
        def counted(kind, *args):  # noqa: ANN001, ANN002, ANN202
            start = time.process_time()
            value = item(kind, *args)
            if kind == engine_module.EARLY:
                marks["early"] += time.process_time() - start
            return value

        engine_module._stream_item = counted
    engine._collect = timed("simulation", collect)  # type: ignore[method-assign]
    engine._assemble = timed("continuation", assemble)  # type: ignore[method-assign]
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as directory:
        engine.run(Path(directory) / "diagram.h5")
    marks["wall"] = time.perf_counter() - start
    marks["points"] = case.size
    marks["grid_wall"] = marks["simulation_wall"]
    if jobs == 1:
        marks["simulation"] -= marks["early"]
        marks["continuation"] += marks["early"]
    return marks


def _baseline_tree(directory: Path) -> Path | None:
    """The baseline's ``stabmap`` package (:func:`baseline.baseline_tree`)."""
    return baseline_tree(directory, BASELINE_REF)


def _environment(tree: Path | None) -> dict[str, str]:
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    return env


def _whole_run(output: Path, tree: Path | None) -> tuple[float, float]:
    """(wall, CPU of the process and its workers) of ``stabmap run --jobs 2``."""
    command = [sys.executable, "-m", "stabmap", "run", str(CASE),  # as the console script
               "-o", str(output), "--jobs", "2", "--overwrite", "--no-plot", "--quiet"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(command, env=_environment(tree), capture_output=True, text=True,
                          cwd=tree or ROOT)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode not in (0, 3):  # 3: finished, the divergent points recorded as such
        raise RuntimeError(f"stabmap run failed ({done.returncode}): {done.stderr[-500:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def _stage_run(tree: Path | None, jobs: int = 1) -> dict[str, float]:
    """:func:`stages` in a fresh interpreter on ``tree`` (None: this tree)."""
    done = subprocess.run([sys.executable, __file__, "--stages", str(jobs)],
                          env=_environment(tree),
                          capture_output=True, text=True, cwd=tree or ROOT, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def diagram() -> None:
    """The bifurcation diagram: whole runs on 2 jobs and the stage split, against the baseline.

    Repeats alternate between this tree and the baseline; minima are printed.
    """
    print(f"bifurcation diagram ({CASE.name}), baseline {BASELINE_REF}, minimum of {REPEAT}, "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as folder:
        directory = Path(folder)
        tree = _baseline_tree(directory)
        trees = {"this tree": None, "baseline": tree} if tree else {"this tree": None}
        runs: dict[str, list[tuple[float, float]]] = {name: [] for name in trees}
        split: dict[str, list[dict[str, float]]] = {name: [] for name in trees}
        walls: dict[str, list[dict[str, float]]] = {name: [] for name in trees}
        for _ in range(REPEAT):
            for name, path in trees.items():
                runs[name].append(_whole_run(directory / "diagram.h5", path))
                split[name].append(_stage_run(path))
                walls[name].append(_stage_run(path, jobs=2))
    best = {}
    for name in trees:
        wall = min(r[0] for r in runs[name])
        cpu = min(r[1] for r in runs[name])
        simulation = min(s["simulation"] for s in split[name])
        continuation = min(s["continuation"] for s in split[name])
        early = min(s.get("early", 0.0) for s in split[name])
        points = split[name][0]["points"]
        grid_wall = min(s.get("grid_wall", s["simulation_wall"]) for s in walls[name])
        finalize_wall = min(s["continuation_wall"] for s in walls[name])
        engine_wall = min(s["wall"] for s in walls[name])
        best[name] = (wall, cpu, simulation, continuation, engine_wall)
        print(f"  {name}: stabmap run --jobs 2: wall {wall:.1f} s (all repeats: "
              f"{', '.join(f'{r[0]:.1f}' for r in runs[name])}), CPU of all processes "
              f"{cpu:.1f} s")
        per_point = simulation / points * 1e3
        print(f"    one job, CPU: simulation {simulation:.1f} s = {per_point:.0f} ms "
              f"per simulated alpha0 ({points:.0f}); continuation and finalize {continuation:.1f} s"
              f" (of which run during the grid {early:.1f} s)")
        print(f"    2 jobs in one engine, wall: whole {engine_wall:.1f} s = grid {grid_wall:.1f} s "
              f"(with the early continuations) + finalize {finalize_wall:.1f} s")
    if "baseline" in best:
        ours, base = best["this tree"], best["baseline"]
        ratios = ", ".join(f"{label} x{b / o:.2f}" for label, o, b in zip(
            ("run wall", "run CPU", "simulation CPU", "continuation CPU", "engine wall (2 jobs)"),
            ours, base, strict=True))
        print(f"  baseline / this tree: {ratios}")
    print(f"  load average at the end {os.getloadavg()[0]:.1f}")


def timeline() -> dict:
    """The 2-job engine in this process with every task timed inside its worker.

    Works on this tree and on a baseline without early tasks.  Returns the
    wall clock of the engine's stages, each task's (label, start, end, CPU
    in the worker) and a replay of the tasks on two free workers: the tasks'
    CPU durations handed out in the order the run handed them out (chunks in
    order, early tasks once chunk 7 is in, finalize tasks after the grid), a
    load-free estimate of the engine's wall time.
    """
    from stabmap.case import load_case
    from stabmap.sweep import backends
    from stabmap.sweep import engine as engine_module

    origin, cpu_origin = time.perf_counter(), time.process_time()
    log: list[tuple[str, int, float, float, float]] = []

    def traced(function, label):  # noqa: ANN001, ANN202
        def run(*args):  # noqa: ANN002, ANN202
            start, cpu = time.perf_counter(), time.process_time()
            value = function(*args)
            return ("traced", value, (label(args), os.getpid(), start,
                                      time.perf_counter(), time.process_time() - cpu))
        return run

    if hasattr(engine_module, "_stream_item"):
        engine_module._stream_item = traced(  # type: ignore[assignment]
            engine_module._stream_item,
            lambda a: f"{a[0]} {a[-1] if a[0] == 'chunk' else a[1]}")
    else:
        engine_module._worker = traced(engine_module._worker,  # type: ignore[assignment]
                                       lambda a: f"chunk {a[-1]}")
    engine_module._indexed_task = traced(engine_module._indexed_task,  # type: ignore[assignment]
                                         lambda a: f"task {a[0]}")
    stream = backends.LokyExecutor.imap_unordered

    def untraced(self, function, arguments):  # noqa: ANN001, ANN202
        for item in stream(self, function, arguments):
            if isinstance(item, tuple) and len(item) == 3 and item[0] == "traced":
                log.append(item[2])
                item = item[1]
            yield item

    backends.LokyExecutor.imap_unordered = untraced  # type: ignore[method-assign]
    case = load_case(CASE)
    engine = engine_module.Engine(case, jobs=2)
    ready = time.perf_counter() - origin
    with tempfile.TemporaryDirectory() as directory:
        engine.run(Path(directory) / "diagram.h5")
    end = time.perf_counter() - origin
    workers: dict[int, float] = {}
    for _, pid, _, _, cpu in log:
        workers[pid] = workers.get(pid, 0.0) + cpu
    tasks = [(label, start - origin, stop - origin, cpu)
             for label, _, start, stop, cpu in sorted(log, key=lambda entry: entry[2])]
    return {"engine_ready": ready, "first_task": tasks[0][1], "end": end,
            "main_cpu": time.process_time() - cpu_origin,
            "worker_cpu": sorted(workers.values()), "tasks": tasks,
            "replay": _replay(tasks), "load": os.getloadavg()[0]}


def _replay(tasks: list[tuple[str, float, float, float]], gate: str = "chunk 7") -> float:
    """Makespan on two free workers of ``tasks`` (CPU durations), handed out in the
    order they started, each to the first free worker: a load-free estimate.

    A task waits for what it needs: the branches through the simulated cycle for
    ``gate`` (the chunk whose points decide them), finalize's tasks for the
    whole grid.
    """
    workers, done = [0.0, 0.0], {}
    for label, _, _, cpu in tasks:  # in the order they started
        worker = min(range(2), key=lambda k: workers[k])
        ready = 0.0
        if label.startswith("early simulated"):
            ready = done.get(gate, 0.0)
        elif label.startswith("task"):
            ready = max((end for name, end in done.items() if name.startswith("chunk")),
                        default=0.0)
        workers[worker] = max(workers[worker], ready) + cpu
        done[label] = workers[worker]
    return max(workers)


def timelines() -> None:
    """:func:`timeline` of this tree and of the baseline, alternating, in fresh interpreters."""
    with tempfile.TemporaryDirectory() as folder:
        tree = _baseline_tree(Path(folder))
        trees = {"this tree": None, "baseline": tree} if tree else {"this tree": None}
        for _ in range(REPEAT):
            for name, path in trees.items():
                done = subprocess.run([sys.executable, __file__, "--timeline-run"],
                                      env=_environment(path), capture_output=True, text=True,
                                      cwd=path or ROOT, check=True)
                marks = json.loads(done.stdout.strip().splitlines()[-1])
                cpu = sum(t[3] for t in marks["tasks"])
                print(f"  {name} (load {marks['load']:.1f}): engine ready "
                      f"{marks['engine_ready']:.2f} s, first task {marks['first_task']:.1f} s, "
                      f"end {marks['end']:.1f} s wall; tasks {cpu:.1f} s CPU, per worker "
                      f"{', '.join(f'{w:.1f}' for w in marks['worker_cpu'])} s; replayed on "
                      f"2 free workers {marks['replay']:.1f} s (perfect split {cpu / 2:.1f} s)")
                for label, start, stop, seconds in marks["tasks"]:
                    print(f"      {label:45s} {start:6.2f} -> {stop:6.2f} s, {seconds:.2f} s CPU")


if __name__ == "__main__":
    if "--timeline-run" in sys.argv:
        print(json.dumps(timeline()))
    elif "--timeline" in sys.argv:
        timelines()
    elif "--stages" in sys.argv:
        print(json.dumps(stages(int(sys.argv[sys.argv.index("--stages") + 1]))))
    else:
        if "--diagram" not in sys.argv:  # --diagram: the bifurcation diagram alone
            main()
        diagram()
