"""A toy analysis for engine tests: model 'toy', analyses 'map' and 'threads'.

Importing this module registers nothing (the registry tests must see only the
real models); :func:`register` / :func:`registered` add the toy to the model
and plot registries, and a toy solver unpickled in a joblib worker registers
it there.  The subprocess command :data:`CLI` registers it too.

growth_rate = a * b - 1, a 'spectrum' output with an extra dim, failures
injected at chosen points: a == 13 raises, a == 17 returns NaN, a == 19
reports not converged, a == 23 reports singular parameters, a == 29 returns
+inf; every chunk sleeps ``solver.delay`` seconds and finalize sleeps
``solver.finalize_delay`` seconds (for kill-and-resume trials).

'toy'/'early' has the outputs of 'map' and two early tasks
(``Analysis.early_tasks``): one that needs no grid point and one decided by
the points with a <= 5.

A second analysis 'toy'/'threads' reports, at every point, the largest thread
count of any BLAS library loaded in the process that evaluated it.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pydantic

from stabmap import models
from stabmap.models.base import (
    STATUS_NOT_CONVERGED,
    STATUS_SINGULAR,
    Analysis,
    Coordinate,
    Finalized,
    Parameter,
    Variable,
)

REPO = Path(__file__).resolve().parent.parent

# ``stabmap`` as a subprocess with the toy analyses registered (and, when the
# environment variable STABMAP_TEST_WRITE_DELAY is set, the result's temporary
# file held that many seconds once written, before its fsync returns and it is
# renamed into place: a test-only hook to kill a run in the middle of publishing
# its result).  The store builds the HDF5 image in memory, so the temporary
# exists only from its plain write on; the hook waits there.
CLI_SCRIPT = f"""
import os, re, sys, time
sys.path.insert(0, {str(REPO)!r})
import tests.toy_model
tests.toy_model.register()
delay = float(os.environ.get("STABMAP_TEST_WRITE_DELAY", "0"))
if delay:
    fsync = os.fsync
    def _slow_fsync(descriptor):
        fsync(descriptor)
        name = os.path.basename(os.readlink(f"/proc/self/fd/{{descriptor}}"))
        if re.fullmatch(r"[.].+[.]h5[.][0-9]+[.]tmp", name):  # the result's temporary
            time.sleep(delay)
    os.fsync = _slow_fsync
from stabmap.cli import app
app()
"""
CLI = [sys.executable, "-c", CLI_SCRIPT]


class _RegistersInWorker(pydantic.BaseModel):
    """A solver settings class whose unpickling (in a joblib worker, where the
    engine looks the analysis up by name) registers the toy analyses."""

    # strict and finite, as every analysis's solver options (a test holds them)
    model_config = pydantic.ConfigDict(extra="forbid", frozen=True, strict=True,
                                       allow_inf_nan=False)

    def __setstate__(self, state: Any) -> None:
        super().__setstate__(state)
        register()


class ToySolver(_RegistersInWorker):
    delay: float = 0.0
    finalize_delay: float = 0.0
    harmonics: int = 3


PARAMETERS = [
    Parameter("a", 1.0, "1", "first factor"),
    Parameter("b", 2.0, "1", "second factor", minimum=0.0),
    Parameter("count", 1, "1", "an integer", kind=int, minimum=1),
]


def outputs(fixed, axes, solver):
    return [
        Variable("growth_rate", "1", "a times b minus one"),
        Variable("stable", "1", "growth rate negative", dtype="int8"),
        Variable("spectrum", "1", "powers of a", dims=("harmonic",)),
    ]


def coordinates(fixed, axes, solver):
    return [Coordinate("harmonic", np.arange(1, solver.harmonics + 1), "1", "power")]


def evaluate(points, solver):
    if solver.delay:
        time.sleep(solver.delay)
    a, b = points["a"], points["b"]
    # test-only hook: the evaluating process dies outright (a segfault, the
    # OOM killer) at this value of a; an environment variable, so that the
    # resumed run, without it, is the same case
    crash = os.environ.get("STABMAP_TOY_CRASH_AT")
    if crash and np.any(a == float(crash)):
        os._exit(70)
    if np.any(a == 13):
        raise RuntimeError("injected failure")
    growth = a * b - 1.0
    growth = np.where(a == 17, np.nan, growth)
    growth = np.where(a == 29, np.inf, growth)
    status = np.where(a == 19, STATUS_NOT_CONVERGED, 0).astype(np.int8)
    status = np.where(a == 23, STATUS_SINGULAR, status).astype(np.int8)
    powers = a[:, None] ** np.arange(1, solver.harmonics + 1)[None, :]
    return {"growth_rate": growth, "stable": (growth < 0).astype(np.int8),
            "spectrum": powers, "status": status}


def finalize(axes, fixed, solver, grid, evaluate):
    # STABMAP_TEST_FINALIZE_HOLD: seconds more, outside the case (and its hash),
    # for a trial that must kill the run inside finalize on a loaded machine
    hold = solver.finalize_delay + float(os.environ.get("STABMAP_TEST_FINALIZE_HOLD", "0"))
    if hold:
        time.sleep(hold)
    # the first two values of the first axis, every other axis at its first value
    first = next(iter(axes))
    points = {name: np.repeat(values[:1], 2) for name, values in axes.items()}
    points[first] = np.resize(axes[first][:2], 2)
    extra = evaluate(points)
    return Finalized(
        variables={"edge": np.asarray(extra["growth_rate"], dtype=float)},
        descriptions=[Variable("edge", "1", "growth at the first two axis values",
                               dims=("edge_index",), grid=False)],
        coordinates=[Coordinate("edge_index", np.arange(2), "1", "edge index")],
        attributes={"toy_total": float(np.nansum(grid["growth_rate"]))},
    )


MAP = Analysis(model="toy", name="map", parameters=PARAMETERS, outputs=outputs,
               evaluate=evaluate, solver_options=ToySolver, coordinates=coordinates,
               finalize=finalize, status_codes={})


def _threads_outputs(fixed, axes, solver):
    return [Variable("blas_threads", "1", "largest BLAS thread count in the worker")]


def _threads_evaluate(points, solver):
    from threadpoolctl import threadpool_info

    counts = [pool["num_threads"] for pool in threadpool_info()
              if pool.get("user_api") == "blas"]
    a = points["a"]
    return {"blas_threads": np.full(a.shape, float(max(counts, default=0))),
            "status": np.zeros(a.shape, dtype=np.int8)}


class ThreadsSolver(_RegistersInWorker):
    pass


THREADS = Analysis(model="toy", name="threads", parameters=PARAMETERS,
                   outputs=_threads_outputs, evaluate=_threads_evaluate,
                   solver_options=ThreadsSolver)


class EarlySolver(_RegistersInWorker):
    """Registers 'toy'/'early' too where it is unpickled (a worker)."""

    def __setstate__(self, state: Any) -> None:
        super().__setstate__(state)
        register_early()

    delay: float = 0.0
    harmonics: int = 3
    early_fails: bool = False  # the grid-dependent task raises
    planner_fails: bool = False  # early_tasks itself raises (finalize plans alone)


EARLY_THRESHOLD = 5.0  # the grid task needs the points with a <= this


def model_task(a_max: float, harmonics: int) -> np.ndarray:
    """A task that needs no grid point: a pure function of the case."""
    return np.cumsum(np.sin(np.arange(1.0, 200.0) * a_max)) / harmonics


def grid_task(growth: np.ndarray, fails: bool) -> float:
    """A task decided by the first grid points (their growth rates)."""
    if fails:
        raise ValueError(f"injected early failure at {growth.size} points")
    return float(np.sum(np.sqrt(np.abs(growth)) * np.arange(1, growth.size + 1)))


def plan_early(axes, solver, grid, known, submitted=frozenset()):
    """The toy's tasks: ``model`` at once, ``grid`` once every point with
    a <= EARLY_THRESHOLD is known (on an ascending first axis), else None."""
    from stabmap.models.base import EarlyTask

    a = np.asarray(axes["a"], dtype=float)
    tasks = []
    if "model" not in submitted:
        tasks.append(EarlyTask("model", model_task, (float(np.max(a)), solver.harmonics)))
    rows = a <= EARLY_THRESHOLD
    if np.all(np.diff(a) > 0) and np.asarray(known)[rows].all():
        growth = np.asarray(grid["growth_rate"])[rows].ravel()
        tasks.append(EarlyTask(f"grid {growth.size}", grid_task, (growth, solver.early_fails)))
    return tasks


def early_tasks(fixed, axes, solver, grid, known, submitted):
    if solver.planner_fails:
        raise RuntimeError("injected planner failure")
    return plan_early(axes, solver, grid, known, submitted)


def finalize_early(axes, fixed, solver, grid, evaluate):
    from stabmap.models.base import run_tasks

    planned = plan_early(axes, solver, grid, np.ones(np.shape(grid["status"]), dtype=bool))
    early = getattr(evaluate, "early", None) or {}
    attributes = {"early_keys": sorted(early), "toy_total": float(np.nansum(grid["growth_rate"]))}
    try:
        model, from_grid = run_tasks(planned, getattr(evaluate, "tasks", None), early)
    except ValueError as error:
        attributes["early_error"] = str(error)
        model, from_grid = np.zeros(1), float("nan")
    attributes["grid_task"] = from_grid
    return Finalized(
        variables={"model_task": model},
        descriptions=[Variable("model_task", "1", "the model task's result",
                               dims=("task_index",), grid=False, allow_nonfinite=True)],
        coordinates=[Coordinate("task_index", np.arange(model.size), "1", "index")],
        attributes=attributes,
    )


EARLY = Analysis(model="toy", name="early", parameters=PARAMETERS, outputs=outputs,
                 evaluate=evaluate, solver_options=EarlySolver, coordinates=coordinates,
                 finalize=finalize_early, early_tasks=early_tasks, status_codes={})


KEYS = {("toy", "map"): "MAP", ("toy", "threads"): "THREADS"}
# registered only by the early-task tests (register_early): the other tests
# list the toy's analyses in their expected messages
EARLY_KEY = ("toy", "early")


def register_early() -> None:
    """Add 'toy'/'early' (and :func:`register`'s analyses) to the registries."""
    from stabmap import plots

    register()
    models.ANALYSES[EARLY_KEY] = "tests.toy_model:EARLY"
    plots.PLOTS[EARLY_KEY] = "tests.toy_model:plot_toy"


def register() -> None:
    """Add the toy analyses (and their plot) to the registries."""
    from stabmap import plots

    for key, attribute in KEYS.items():
        models.ANALYSES[key] = f"tests.toy_model:{attribute}"
        plots.PLOTS[key] = "tests.toy_model:plot_toy"


def unregister() -> None:
    """Remove what :func:`register` added."""
    from stabmap import plots

    for key in (*KEYS, EARLY_KEY):
        models.ANALYSES.pop(key, None)
        plots.PLOTS.pop(key, None)


@contextlib.contextmanager
def registered() -> Iterator[None]:
    """The toy analyses registered for the duration of a block (a test)."""
    register()
    try:
        yield
    finally:
        unregister()


def draw_toy(result, options):
    """The drawing half of the plotter contract: a bare Figure, not saved."""
    from matplotlib.figure import Figure

    figure = Figure()
    axis = figure.subplots()
    name = "growth_rate" if "growth_rate" in result else "blas_threads"
    axis.plot(result.data[name].ravel())
    return figure


def plot(result, path):
    """The file half (tests replace it to make figures fail)."""
    draw_toy(result, None).savefig(path)


def plot_toy(result, path):
    plot(result, path)  # looked up at call time: a test's replacement is used


