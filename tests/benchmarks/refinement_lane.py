"""Benchmark: the edge refinement alone against the grid (issue 13's "the edge
refinement costs no more than the grid and runs on both cores").

Finalize runs two lanes in the same probe rounds (``edges.locate_intervals``):
the **refinement** of every bracket to ``edge_tolerance`` (the grid's brackets,
the seeded and the spawned ones; ``refine_edges`` when issue 13 was filed) and
the **narrow-region search** at the Mettler loci (window samples, parabolic and
golden-section steps; ``_seed_narrow_regions`` then).  In one fresh process per
chart and jobs setting this records each round's two requests, then, while the
run's thread pool is still up, evaluates each lane's points of each round as a
probe call of its own (the same batches and the same threads, ``REPEAT``
times, minimum kept) and times each lane's own bookkeeping (its objects'
methods, exclusive of each other).  A lane's cost is its replayed evaluation
plus its bookkeeping; every probe call's fixed cost is paid once per lane, so
the split overstates both lanes a little.  The kernel's half-period steps are
counted per lane exactly (the same C code per step as the grid's).

    .venv/bin/python tests/benchmarks/refinement_lane.py
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
REPEAT = int(os.environ.get("STABMAP_BENCH_REPEAT", "3"))

# Counts the kernel's half-period steps (first fine and coarse integrations,
# then each doubling) into steps[stage["name"]]: a worker defines both dicts
# and then runs this.  The same C code per step in the grid and in finalize, so
# the ratio of two stages' counts is that of their kernel times.
STEP_COUNTER = r"""
lock = threading.Lock()
refined = getattr(floquet_kernel, "floquet_refined", None)  # absent in older trees

def counting_refined(mean, amplitude, frequency, span, first, coarse, *args, **kwargs):
    out = refined(mean, amplitude, frequency, span, first, coarse, *args, **kwargs)
    first = np.broadcast_to(np.asarray(first), out[3].shape)
    coarse = np.broadcast_to(np.asarray(coarse), out[3].shape)
    # doublings 2s + 4s + ... + last = 2 last - 2 s
    work = int((first + coarse + 2 * out[3] - 2 * first).sum())
    with lock:
        steps[stage["name"]] += work
    return out

if refined is not None and floquet_kernel.ENABLED:
    floquet_kernel.floquet_refined = counting_refined
"""

_WORKER = r"""
import json, sys, threading, time
from pathlib import Path
import numpy as np
from stabmap.case import load_case
from stabmap.models.beam_thrust import edges, pulsating, refinement
from stabmap.numerics import floquet_kernel
from stabmap.sweep.engine import Engine

case_file, jobs, repeat, output = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
steps = {"grid": 0, "refinement": 0, "search": 0, "finalize": 0}
stage = {"name": "grid"}
""" + STEP_COUNTER + r"""

# each lane's bookkeeping, exclusive: a search method that calls the refiner
# (a seed's brackets) hands that time to the refinement
own = {"refinement": 0.0, "search": 0.0}
running = []

def timed(method, lane):
    def wrapper(*args, **kwargs):
        now = time.thread_time()
        if running:
            own[running[-1][0]] += now - running[-1][1]
        running.append([lane, now])
        try:
            return method(*args, **kwargs)
        finally:
            end = time.thread_time()
            own[lane] += end - running.pop()[1]
            if running:
                running[-1][1] = end
    return wrapper

for cls, lane, names in ((refinement.EdgeRefiner, "refinement",
                          ("add", "request", "receive", "spawned", "results")),
                         (edges._NarrowSearch, "search",
                          ("__init__", "request", "receive", "intervals"))):
    for name in names:
        setattr(cls, name, timed(getattr(cls, name), lane))

rounds = []
request_refiner, request_search = edges.EdgeRefiner.request, edges._NarrowSearch.request

def recorded_refiner(self):
    out = request_refiner(self)
    rounds.append({"refinement": out})
    return out

def recorded_search(self):
    out = request_search(self)
    rounds[-1]["search"] = out
    return out

edges.EdgeRefiner.request, edges._NarrowSearch.request = recorded_refiner, recorded_search
locate = pulsating.locate_intervals
best = {}

def replayed(x, unstable, edge_values, probe, loci, solver):
    stage["name"] = "finalize"
    cpu, wall = time.process_time(), time.perf_counter()
    value = locate(x, unstable, edge_values, probe, loci, solver)
    best["locate_cpu"], best["locate_wall"] = time.process_time() - cpu, time.perf_counter() - wall
    best["rounds"] = len(rounds) - 1  # the last request is empty and ends the loop
    for lane in ("refinement", "search"):
        best[f"{lane}_bookkeeping"] = own[lane]
        lane_rounds = [r[lane] for r in rounds if r[lane][1].size]
        best[f"{lane}_points"] = sum(int(x.size) for _, x in lane_rounds)
        best[f"{lane}_rounds"] = len(lane_rounds)
        stage["name"] = lane
        for attempt in range(repeat):
            steps[lane] = 0
            cpu, wall = time.process_time(), time.perf_counter()
            for rows, points in lane_rounds:
                probe(rows, points)
            cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
            best[f"{lane}_cpu"] = min(best.get(f"{lane}_cpu", cpu), cpu)
            best[f"{lane}_wall"] = min(best.get(f"{lane}_wall", wall), wall)
    stage["name"] = "finalize"
    return value

pulsating.locate_intervals = replayed

def timed_collect(*args, **kwargs):
    cpu, wall = time.process_time(), time.perf_counter()
    collect(*args, **kwargs)
    best["grid_cpu"], best["grid_wall"] = time.process_time() - cpu, time.perf_counter() - wall

# the second run is the one reported: the first loads the kernel and fills the
# once-per-process checks and caches, which the replays would otherwise not pay
for run in range(2):
    engine = Engine(load_case(case_file), jobs=jobs)
    collect = engine._collect
    engine._collect = timed_collect
    rounds.clear()
    best.clear()
    own.update(refinement=0.0, search=0.0)
    steps.update(grid=0, refinement=0, search=0, finalize=0)
    stage["name"] = "grid"
    engine.run(Path(output).with_suffix(f".{run}.h5"))
best.update({f"{name}_steps": value for name, value in steps.items()})
print(json.dumps(best))
"""


def worker_figures(script: str, case_file: Path, jobs: int, output: Path,
                   tree: Path | None = None, what: str = "worker") -> dict[str, float]:
    """Run a worker ``script`` (``case_file jobs REPEAT output`` as its arguments) in a
    fresh process on ``tree``'s package (this tree's if None); its last stdout line,
    JSON."""
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    done = subprocess.run([sys.executable, "-c", script, str(case_file), str(jobs),
                           str(REPEAT), str(output)], env=env, capture_output=True,
                          text=True, cwd=tree or ROOT)
    if done.returncode not in (0, 3):
        raise RuntimeError(f"{what} failed: {done.stderr[-800:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def lane_run(case_file: Path, jobs: int, output: Path, tree: Path | None = None
             ) -> dict[str, float]:
    """One fresh process: grid, finalize and each lane replayed (see the module)."""
    return worker_figures(_WORKER, case_file, jobs, output, tree, "refinement lane run")


def lane_costs(run: dict[str, float]) -> dict[str, float]:
    """Each lane's CPU (replayed evaluation plus bookkeeping) over the grid's, its
    kernel steps over the grid's, and its evaluation's CPU over wall.

    Raises if the lanes' kernel steps do not add up to finalize's: the split
    then missed a probe call and its figures would be wrong.
    """
    lanes = run["refinement_steps"] + run["search_steps"]
    if lanes != run["finalize_steps"]:
        raise RuntimeError(f"the lanes' {lanes:.0f} kernel steps are not finalize's "
                           f"{run['finalize_steps']:.0f}")
    costs = {"finalize_cpu": run["locate_cpu"] / run["grid_cpu"],
             "finalize_steps": run["finalize_steps"] / run["grid_steps"]}
    for lane in ("refinement", "search"):
        cpu = run[f"{lane}_cpu"] + run[f"{lane}_bookkeeping"]
        costs[f"{lane}_cpu"] = cpu / run["grid_cpu"]
        costs[f"{lane}_steps"] = run[f"{lane}_steps"] / run["grid_steps"]
        costs[f"{lane}_threads"] = run[f"{lane}_cpu"] / run[f"{lane}_wall"]
    return costs


def _spread(values: list[float]) -> str:
    ordered = sorted(values)
    return "/".join(f"{v:.2f}" for v in (ordered[0], ordered[len(ordered) // 2], ordered[-1]))


def lane_lines(label: str, jobs: int, runs: list[dict[str, float]]) -> list[str]:
    """Both lanes against the grid over the runs (ratios per process, then min /
    median / max over the processes; the counts are the same in every run)."""
    costs = [lane_costs(run) for run in runs]
    first = runs[0]
    lines = [f"  {label}, jobs {jobs}: grid {first['grid_steps']:.0f} kernel steps, CPU "
             f"{_spread([run['grid_cpu'] for run in runs])} s (min/median/max)"]
    for lane, name in (("refinement", "edge refinement"), ("search", "narrow-region search")):
        lines.append(
            f"    {name}: {first[f'{lane}_points']:.0f} points in "
            f"{first[f'{lane}_rounds']:.0f} rounds, x{costs[0][f'{lane}_steps']:.3f} the "
            f"grid's steps, x{_spread([c[f'{lane}_cpu'] for c in costs])} its CPU, "
            f"evaluation CPU / wall {_spread([c[f'{lane}_threads'] for c in costs])}")
    lines.append(f"    finalize's edges and loci together: x{costs[0]['finalize_steps']:.3f} "
                 f"the grid's steps, x{_spread([c['finalize_cpu'] for c in costs])} its CPU")
    return lines


def report(directory: Path, charts: list[tuple[str, dict]], processes: int = 3) -> None:
    """Print :func:`lane_lines` for each chart and jobs setting over ``processes``
    fresh processes."""
    print(f"the edge refinement and the narrow-region search against the grid (lanes "
          f"replayed in process, {REPEAT} replays each, {processes} processes; load "
          f"average {os.getloadavg()[0]:.1f}):")
    for label, case in charts:
        case_file = directory / f"lanes_{case['name']}.yaml"
        case_file.write_text(yaml.safe_dump(case))
        for jobs in (1, 2):
            runs = [lane_run(case_file, jobs, directory / f"lanes_{jobs}.h5")
                    for _ in range(processes)]
            for line in lane_lines(label, jobs, runs):
                print(line)


def main() -> None:
    from bench_floquet import CHART_12K, _fig7  # the script's folder is on sys.path

    with tempfile.TemporaryDirectory() as name:
        report(Path(name), [("12,000-point chart", CHART_12K), ("Fig. 7 (loci_order 2)", _fig7(2))])


if __name__ == "__main__":
    main()
