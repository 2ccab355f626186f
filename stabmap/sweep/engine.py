"""Evaluate an analysis over its grid, chunk by chunk, on the machine's cores.

The grid is the Cartesian product of the axes (first axis slowest), flattened
in C order and cut into chunks of consecutive points.  Each chunk goes to the
model's batched ``evaluate`` in a worker of the executor (joblib/loky
processes here, or a dask cluster: ``stabmap.sweep.backends``) with BLAS held
to one thread; finished chunks are checkpointed as they arrive; once every chunk is in, the
analysis's ``finalize`` runs on the whole grid.  Results do not depend on the
number of workers or the chunk size.
"""

from __future__ import annotations

import collections
import contextlib
import json
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from stabmap import __version__
from stabmap.case import Case
from stabmap.errors import CaseError, SolverError
from stabmap.models.base import (
    ENGINE_STATUS_CODES,
    STATUS_EXCEPTION,
    STATUS_NONFINITE,
    STATUS_OK,
    Analysis,
    Coordinate,
    EarlyTask,
    Finalized,
    Variable,
    _task_outcome,
)
from stabmap.numerics.threads import allow_kernel_threads, single_thread
from stabmap.sweep.backends import Executor, ExecutorLost, LokyExecutor, ThreadExecutor
from stabmap.sweep.checkpoint import Checkpoint

# Per chunk, the raising points' offsets and exception messages (first line).
EXCEPTION_INDEX, EXCEPTION_TEXT = "exception_index", "exception_text"
EXCEPTION_KEYS = (EXCEPTION_INDEX, EXCEPTION_TEXT)
EXCEPTION_CHARS = 200
# finalize batches larger than this are spread over the workers; below it a
# dispatch (~10 ms) costs more than it saves
FINALIZE_PIECE_POINTS = 2048
# finalize batches evaluated in this process (one job, or shared between the worker
# threads) go in pieces of up to this many points: evaluate's per-call cost falls
# with the batch (8192 random Fig. 7 points: 97.5 ms of CPU in one call, 113.3 ms in
# four of 2048, minimum of 15 alternating), for about 13 MB more memory
FINALIZE_LOCAL_PIECE_POINTS = 8192
# With worker threads (a GIL-free evaluate), a smaller finalize batch is
# shared between the threads when each gets at least this many points: the
# edge search is dozens of sequential rounds of a few hundred points each
THREAD_SHARE_POINTS = 128
DEFAULT_CHUNK_POINTS = 2048  # batched models amortise Python overhead over this
MIN_CHUNKS_PER_JOB = 4  # enough chunks for the progress bar and load balance


@dataclass
class SweepResult:
    """Everything the store writes: grid and finalize outputs together."""

    case: Case
    variables: dict[str, np.ndarray]
    descriptions: dict[str, Variable]
    coordinates: dict[str, Coordinate]
    attributes: dict[str, Any] = field(default_factory=dict)
    status_codes: dict[int, str] = field(default_factory=dict)
    wall_seconds: float = 0.0
    resumed_chunks: int = 0

    @property
    def failed(self) -> int:
        status = self.variables["status"]
        return int(np.count_nonzero(status != STATUS_OK))


def _scalar(value: Any) -> float | int:
    return int(value) if np.issubdtype(type(value), np.integer) else float(value)


def default_jobs() -> int:
    """Worker count when ``--jobs`` is not given: the usable cores."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def chunk_points(size: int, jobs: int, requested: int | None = None) -> int:
    """Points per chunk.  Fixed by the grid and ``requested`` alone, never by
    the job count, so that a resumed run with other ``--jobs`` matches."""
    del jobs  # deliberately unused: see docstring
    if requested is not None:
        return max(1, int(requested))
    return max(1, min(DEFAULT_CHUNK_POINTS, -(-size // 16)))


def grid_points(case: Case) -> dict[str, np.ndarray]:
    """Every axis value at every grid point, flattened (first axis slowest)."""
    mesh = np.meshgrid(*case.axes.values(), indexing="ij")
    return {name: values.ravel() for name, values in zip(case.axes, mesh, strict=True)}


def _broadcast(analysis: Analysis, fixed: Mapping[str, Any],
               points: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """Points with every scalar parameter as an array of the batch length."""
    count = len(next(iter(points.values()))) if points else 1
    full: dict[str, Any] = {}
    for parameter in analysis.parameters:
        if parameter.name in points:
            full[parameter.name] = np.asarray(points[parameter.name])
        elif parameter.kind in (int, float):
            full[parameter.name] = np.full(count, fixed[parameter.name],
                                           dtype=parameter.kind)
        else:
            full[parameter.name] = fixed[parameter.name]
    for parameter in analysis.parameters:
        if parameter.kind is int and parameter.name in points:
            full[parameter.name] = full[parameter.name].astype(int)
    return full


def _output_dtype(description: Variable) -> np.dtype:
    """The dtype of a declared output in a chunk (strings as ``U64``)."""
    return np.dtype("U64" if description.dtype == "str" else description.dtype)


def _empty(description: Variable, count: int, extra_shape: tuple[int, ...]) -> np.ndarray:
    dtype = _output_dtype(description)
    fill = description.fill if description.dtype != "str" else ""
    if dtype.kind in "iub" and isinstance(fill, float) and np.isnan(fill):
        fill = 0
    return np.full((count, *extra_shape), fill, dtype=dtype)


def _check_outputs(values: dict[str, np.ndarray], descriptions: list[Variable],
                   shapes: Mapping[str, tuple[int, ...]], count: int) -> dict[str, np.ndarray]:
    """Conform a model's returned arrays to the declared outputs."""
    status = np.asarray(values.get("status", np.zeros(count)), dtype=np.int8).reshape(count)
    checked: dict[str, np.ndarray] = {}
    for description in descriptions:
        array = values[description.name]
        target = (count, *shapes[description.name])
        array = np.asarray(array).astype(_output_dtype(description), copy=False).reshape(target)
        if not description.allow_nonfinite and array.dtype.kind == "f":
            bad = ~np.isfinite(array.reshape(count, -1)).all(axis=1)
            status = np.where((status == STATUS_OK) & bad, STATUS_NONFINITE, status)
        checked[description.name] = array
    checked["status"] = status.astype(np.int8)
    return checked


def evaluate_chunk(analysis: Analysis, fixed: Mapping[str, Any], solver: Any,
                   points: Mapping[str, np.ndarray], descriptions: list[Variable],
                   shapes: Mapping[str, tuple[int, ...]]) -> dict[str, np.ndarray]:
    """Evaluate one chunk, isolating failures to the points that fail.

    If the batch raises, the points are evaluated one by one; a point that
    still raises gets ``STATUS_EXCEPTION`` and fill values.
    """
    count = len(next(iter(points.values())))
    # an overflow or 0/0 inside a model is recorded through ``status`` (the
    # outputs' finiteness is checked below), never printed as numpy warnings
    with single_thread(), np.errstate(all="ignore"):
        try:
            values = analysis.evaluate(_broadcast(analysis, fixed, points), solver)
            return _check_outputs(values, descriptions, shapes, count)
        except Exception as error:  # noqa: BLE001 - isolate, then record per point
            if count == 1:
                failed = {d.name: _empty(d, 1, shapes[d.name]) for d in descriptions}
                failed["status"] = np.array([STATUS_EXCEPTION], dtype=np.int8)
                # why it failed, kept beside the chunk (sparse: raising points only)
                text = f"{type(error).__name__}: {error}".splitlines()[0]
                failed[EXCEPTION_INDEX] = np.zeros(1, dtype=np.int64)
                failed[EXCEPTION_TEXT] = np.array([text[:EXCEPTION_CHARS]],
                                                  dtype=f"U{EXCEPTION_CHARS}")
                return failed
    pieces = [evaluate_chunk(analysis, fixed, solver,
                             {k: v[i:i + 1] for k, v in points.items()}, descriptions, shapes)
              for i in range(count)]
    merged = {name: np.concatenate([piece[name] for piece in pieces])
              for name in pieces[0] if name not in EXCEPTION_KEYS}
    raised = [i for i, piece in enumerate(pieces) if EXCEPTION_INDEX in piece]
    if raised:
        merged[EXCEPTION_INDEX] = np.asarray(raised, dtype=np.int64)
        merged[EXCEPTION_TEXT] = np.concatenate([pieces[i][EXCEPTION_TEXT] for i in raised])
    return merged


PARENT_POLL_SECONDS = 0.5  # how soon an orphaned worker notices
_watched_parent: int | None = None


def _exit_with_parent(parent: int) -> None:
    """In a worker process: exit as soon as ``parent`` (the run) is gone.

    Killing only the run (SIGKILL from the OOM killer, SIGTERM to its pid)
    would otherwise leave the pool's workers, and through their pipes the
    resource tracker, running for as long as the machine is up.  A daemon
    thread polls the parent pid (portable; the kernel re-parents an orphan).
    """
    global _watched_parent
    if parent == os.getpid() or _watched_parent == parent:  # the run itself / started
        return
    _watched_parent = parent

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_SECONDS)
        os._exit(1)

    threading.Thread(target=watch, name="stabmap-parent-watch", daemon=True).start()


def handled_hang_up() -> set[int]:
    """``{SIGHUP}`` where this process has a Python handler for it (the CLI's,
    or an embedding program's), else nothing: the signal to block while
    processes are started that would otherwise die of a hang-up their run
    handles (ignored or at its default action, they share the run's fate)."""
    hang_up = getattr(signal, "SIGHUP", None)  # not on Windows
    return {hang_up} if hang_up is not None and callable(signal.getsignal(hang_up)) else set()


@contextlib.contextmanager
def _workers_without_sigint() -> Iterator[None]:
    """Block SIGINT in this thread while the pool starts its workers.

    Ctrl-C reaches the whole process group; a worker still importing its
    interpreter printed a KeyboardInterrupt traceback each (39 lines for two
    workers).  A signal mask is inherited through fork and exec and Python
    keeps it, so the workers never see SIGINT: the run receives it when the
    mask is lifted here and stops the pool, as on any Ctrl-C.  Threads the
    pool starts meanwhile inherit the mask, so later workers are spawned the
    same way.

    SIGHUP is blocked too where this thread has a Python handler for it (the
    CLI's, which stops the run as SIGTERM does, or an embedding program's):
    a closed terminal hangs up the whole process group, and workers that died
    of it would be a lost worker instead of the run's one line.  It is
    blocked before the resource trackers start, which then keep it blocked
    (their launch unblocks SIGINT and SIGTERM only): they outlive the run to
    clean up after it.  An ignored SIGHUP (``nohup``) is inherited as ignored.
    """
    block = getattr(signal, "pthread_sigmask", None)
    if block is None or threading.current_thread() is not threading.main_thread():
        yield
        return
    # The resource trackers' launch ends with SIG_UNBLOCK of SIGINT (Python
    # 3.11's multiprocessing), which would lift the mask before the workers
    # start: start them first (idempotent).
    from multiprocessing import resource_tracker as standard_tracker

    from joblib.externals.loky.backend import resource_tracker as loky_tracker

    # A Ctrl-C in the pool's start-up can leave a semaphore registered; the
    # tracker unlinks it once the run is gone and would say so in four lines
    # of UserWarning after the run's one-line message.  The clean-up is what
    # matters: the trackers start with their own warnings ignored (they read
    # the -W options from sys.warnoptions when they are launched).
    quiet = [f"ignore::UserWarning:{tracker.__name__}"
             for tracker in (standard_tracker, loky_tracker)]
    previous = block(signal.SIG_BLOCK, handled_hang_up())
    try:
        sys.warnoptions.extend(quiet)
        try:
            for tracker in (standard_tracker, loky_tracker):
                with contextlib.suppress(Exception):  # a tracker is an optimisation here
                    tracker.ensure_running()  # type: ignore[attr-defined]
        finally:
            for option in quiet:
                sys.warnoptions.remove(option)
        block(signal.SIG_BLOCK, {signal.SIGINT})
        yield
    finally:
        block(signal.SIG_SETMASK, previous)


def _worker(analysis_key: tuple[str, str], fixed: Mapping[str, Any], solver: Any,
            points: Mapping[str, np.ndarray], descriptions: list[Variable],
            shapes: Mapping[str, tuple[int, ...]], index: int
            ) -> tuple[int, dict[str, np.ndarray]]:
    from stabmap.models import get_analysis

    analysis = get_analysis(*analysis_key)
    return index, evaluate_chunk(analysis, fixed, solver, points, descriptions, shapes)


CHUNK, EARLY = "chunk", "early"  # what a run's stream carries


def _stream_item(kind: str, *args: Any) -> tuple[str, Any]:
    """One item of a run's stream on a worker: a chunk (``_worker``'s arguments)
    or an early task (key, function, arguments), tagged with its kind."""
    if kind == CHUNK:
        return CHUNK, _worker(*args)
    key, function, arguments = args
    return EARLY, (key, _task_outcome(function, arguments))


class _EarlyWork:
    """The analysis's early tasks during the grid (``Analysis.early_tasks``).

    Keeps the grid as it arrives (flat arrays, ``known`` points), asks the
    analysis for the tasks that can start after each chunk, queues the new
    ones for the stream (which hands them out before its next chunk) and
    collects their outcomes for finalize.  A task queued after the stream has
    handed out its last item never runs early: finalize runs it.
    """

    def __init__(self, engine: Engine, enabled: bool = True) -> None:
        self.engine = engine
        self.planner = engine.analysis.early_tasks if enabled else None
        size = engine.case.size if self.planner is not None else 0  # no copy without it
        self.grid = {d.name: _empty(d, size, engine.shapes[d.name])
                     for d in engine.grid_descriptions}
        self.grid["status"] = np.zeros(size, dtype=np.int8)
        self.known = np.zeros(size, dtype=bool)
        self.queue: collections.deque[EarlyTask] = collections.deque()
        self.submitted: set[str] = set()
        self.done: dict[str, tuple[bool, Any]] = {}

    def add(self, index: int, values: Mapping[str, np.ndarray]) -> None:
        if self.planner is None:
            return
        start = index * self.engine.chunk
        count = len(values["status"])
        for name, array in self.grid.items():
            array[start:start + count] = values[name]
        self.known[start:start + count] = True

    def plan(self) -> None:
        """Queue the tasks the analysis can start now (none once it has failed)."""
        if self.planner is None:
            return
        shape = self.engine.case.shape
        grid = {name: array.reshape(shape + array.shape[1:]) for name, array in self.grid.items()}
        case = self.engine.case
        try:
            with np.errstate(all="ignore"):
                tasks = self.planner(case.fixed, dict(case.axes), case.solver, grid,
                                     self.known.reshape(shape), frozenset(self.submitted))
        except Exception:  # noqa: BLE001 - finalize plans again and reports it
            self.planner = None
            return
        for task in tasks:
            if task.key not in self.submitted:
                self.submitted.add(task.key)
                self.queue.append(task)

    def items(self, chunks: Iterable[tuple[Any, ...]]) -> Iterator[tuple[Any, ...]]:
        """The stream's arguments: queued early tasks first, then the next chunk."""
        for chunk in chunks:
            yield from self._drain()
            yield (CHUNK, *chunk)
        yield from self._drain()

    def _drain(self) -> Iterator[tuple[Any, ...]]:
        while True:
            try:  # popleft is atomic: joblib may pull from its own thread
                task = self.queue.popleft()
            except IndexError:
                return
            yield (EARLY, task.key, task.function, task.arguments)


def _indexed_task(index: int, function: Callable[..., Any], *args: Any) -> tuple[int, Any]:
    """``(index, function(*args))``: a finalize task on a worker, put back in place after."""
    return index, function(*args)


def finalize_ascending(analysis: Analysis, axes: dict[str, np.ndarray], fixed: Mapping[str, Any],
                       solver: Any, grid: dict[str, np.ndarray], evaluate: Any,
                       grid_descriptions: Mapping[str, Variable]) -> Finalized:
    """Run ``analysis.finalize`` on ascending axes and map its outputs back.

    Every finalize (edge brackets, critical curves, onsets, continuation) is
    written for increasing abscissae; a case may give an axis descending
    (``start > stop``, or ``values`` listed downwards).  The grid is handed
    over on a sorted view of each axis, and every finalize variable that
    carries a swept axis among its dimensions is put back into the case's
    order, so the result is that of the ascending run of the same grid.
    """
    with np.errstate(all="ignore"):  # as in evaluate_chunk: status records it
        return _finalize_ascending(analysis, axes, fixed, solver, grid, evaluate,
                                   grid_descriptions)


def _finalize_ascending(analysis: Analysis, axes: dict[str, np.ndarray],
                        fixed: Mapping[str, Any], solver: Any, grid: dict[str, np.ndarray],
                        evaluate: Any, grid_descriptions: Mapping[str, Variable]) -> Finalized:
    order = {name: np.argsort(values, kind="stable") for name, values in axes.items()}
    order = {name: index for name, index in order.items()
             if not np.array_equal(index, np.arange(index.size))}
    if not order:
        return analysis.finalize(axes, fixed, solver, grid, evaluate)  # type: ignore[misc]
    names = list(axes)
    sorted_axes = {name: values[order[name]] if name in order else values
                   for name, values in axes.items()}
    sorted_grid = dict(grid)
    for key in grid:
        for name, index in order.items():
            sorted_grid[key] = np.take(sorted_grid[key], index, axis=names.index(name))
    extra = analysis.finalize(sorted_axes, fixed, solver,  # type: ignore[misc]
                              sorted_grid, evaluate)
    described = {d.name: d for d in extra.descriptions}
    for key, value in extra.variables.items():
        description = described.get(key, grid_descriptions.get(key))
        if description is None:
            continue
        dims = (tuple(names) + tuple(description.dims) if description.grid
                else tuple(description.dims))
        value = np.asarray(value)
        for name, index in order.items():
            if name in dims and value.ndim == len(dims):
                position = dims.index(name)
                if value.shape[position] == index.size:
                    value = np.take(value, np.argsort(index), axis=position)
        extra.variables[key] = value
    return extra


class Engine:
    """Runs one case."""

    def __init__(self, case: Case, jobs: int | None = None, chunk_size: int | None = None,
                 progress: Callable[[int, int], None] | None = None,
                 executor: Executor | None = None,
                 stage: Callable[[str, int, int | None], None] | None = None):
        """``progress(points_done, points_total)`` follows the grid;
        ``stage(name, done, total)`` names each step after it (``finalize``'s
        extra points evaluated so far as ``done``, ``total`` None: unknown)."""
        self.case = case
        self.executor = executor  # None: joblib/loky on this machine, below
        self.analysis = case.analysis
        self.jobs = jobs or default_jobs()
        self.points = grid_points(case)
        self.chunk = chunk_points(case.size, self.jobs, chunk_size)
        self.progress = progress or (lambda done, total: None)
        self.stage = stage or (lambda name, done, total: None)
        self._finalize_points = 0
        self._run_executor: Executor | None = None  # while run() runs
        self._early: _EarlyWork | None = None  # while run() runs
        axes = {name: values for name, values in case.axes.items()}
        try:  # a model refusing this combination of inputs: bad input, not a crash
            self.descriptions = self.analysis.outputs(case.fixed, axes, case.solver)
            self.coordinates = {c.name: c for c in
                                self.analysis.coordinates(case.fixed, axes, case.solver)}
        except ValueError as error:
            raise CaseError(f"{case.source_path}: {error}") from None
        self.shapes = {d.name: tuple(len(self.coordinates[dim].values) for dim in d.dims)
                       for d in self.descriptions if d.grid}
        self.grid_descriptions = [d for d in self.descriptions if d.grid]

    def manifest(self) -> dict[str, Any]:
        """What a resume must match."""
        return {"case_sha256": self.case.sha256, "stabmap_version": __version__,
                "points": self.case.size, "chunk_points": self.chunk,
                "model": self.case.model, "analysis": self.analysis.name,
                "case": self.case.normalised()}  # to name what differs

    def _chunks(self) -> Iterator[tuple[int, dict[str, np.ndarray]]]:
        for index, start in enumerate(range(0, self.case.size, self.chunk)):
            yield index, {k: v[start:start + self.chunk] for k, v in self.points.items()}

    def run(self, output: Path, resume: bool = False) -> SweepResult:
        """Evaluate every chunk (skipping checkpointed ones), then finalize."""
        started = time.perf_counter()
        self._checkpoint = Checkpoint(output, self.manifest())
        finished = self._usable(self._checkpoint.start(resume))
        resumed = len(finished)
        todo = [(i, p) for i, p in self._chunks() if i not in finished]
        total = self.case.size
        self.progress(sum(len(values["status"]) for values in finished.values()), total)
        key = (self.case.model, self.analysis.name)
        common = (self.case.fixed, self.case.solver)
        local = None if self.executor is not None else self._local_executor()
        executor = self.executor or local
        assert executor is not None
        self._run_executor = executor
        # in this process one after the other (one local job) an early task
        # gains nothing and would hold the progress display mid-grid: finalize
        # runs it, with the same result
        in_process = isinstance(executor, LokyExecutor) and executor.jobs == 1
        self._early = _EarlyWork(self, enabled=not in_process)
        for index, values in finished.items():  # resumed chunks count as known
            self._early.add(index, values)
        self._early.plan()
        stream = executor.imap_unordered(
            _stream_item, self._early.items(
                (key, *common, p, self.grid_descriptions, self.shapes, i) for i, p in todo))
        try:
            # one BLAS limit for the whole run: set and restored per chunk and
            # per finalize batch it cost 0.2 ms each, 28 ms on a 12,000-point chart
            with single_thread():
                self._collect(stream, finished, total)
                result = self._assemble(finished, parallel=True)
        except ExecutorLost as error:
            raise SolverError(f"{error}; the {len(finished)} finished chunks are kept in "
                              f"{self._checkpoint.directory}: rerun with --resume") from None
        finally:
            stream.close()  # a local pool stops here, also on Ctrl-C
            if local is not None:
                local.close()
            self._run_executor = None
        result.wall_seconds = time.perf_counter() - started
        result.resumed_chunks = resumed
        return result

    def _local_executor(self) -> Executor:
        """Threads for a GIL-free evaluate (Analysis.releases_gil), else loky workers."""
        releases_gil = self.analysis.releases_gil
        if self.jobs > 1 and releases_gil is not None and releases_gil(self.case.solver):
            return ThreadExecutor(self.jobs)
        return LokyExecutor(self.jobs)

    def _usable(self, loaded: dict[int, dict[str, np.ndarray]]
                ) -> dict[int, dict[str, np.ndarray]]:
        """Checkpointed chunks that fit this grid exactly, in the shapes and
        dtypes a chunk is written with; the rest are recomputed (a chunk
        rewritten with a float ``status`` was published as it was)."""
        names = {d.name for d in self.grid_descriptions} | {"status"}
        expected = {d.name: (_output_dtype(d), self.shapes[d.name])
                    for d in self.grid_descriptions}
        expected["status"] = (np.dtype(np.int8), ())
        usable = {}
        for index, values in loaded.items():
            start = index * self.chunk
            length = min(self.chunk, self.case.size - start)
            if length <= 0 or set(values) - set(EXCEPTION_KEYS) != names:
                continue
            if all(values[name].dtype == dtype and values[name].shape == (length, *shape)
                   for name, (dtype, shape) in expected.items()):
                usable[index] = values
        return usable

    def discard_checkpoint(self) -> None:
        """Remove the chunk folder (call once the result is published)."""
        self._checkpoint.remove()

    def _collect(self, stream: Iterator[tuple[str, Any]],
                 finished: dict[int, dict[str, np.ndarray]], total: int) -> None:
        done = sum(len(values["status"]) for values in finished.values())
        for kind, item in stream:
            assert self._early is not None
            if kind == EARLY:
                key, outcome = item
                self._early.done[key] = outcome
                continue
            index, values = item
            self._checkpoint.save(index, values)
            finished[index] = values
            done += len(values["status"])
            self.progress(done, total)
            self._early.add(index, values)
            self._early.plan()

    def _evaluator(self, parallel: bool
                   ) -> Callable[[Mapping[str, np.ndarray]], dict[str, np.ndarray]]:
        """``evaluate`` for finalize: partial points in, all outputs out."""
        key = (self.case.model, self.analysis.name)

        scalars = [p.name for p in self.analysis.parameters if p.kind in (int, float)]
        structured = {p.name for p in self.analysis.parameters} - set(scalars)

        def evaluate(points: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
            # Structured parameters are never swept: always the fixed value.
            points = {k: v for k, v in points.items() if k not in structured}
            # A swept parameter has no fixed value to fill in: without this
            # check every point would fail as a solver exception, silently.
            missing = [name for name in scalars
                       if name not in points and name not in self.case.fixed]
            unknown = [name for name in points if name not in scalars]
            if missing or unknown or not points:
                raise SolverError(
                    f"{self.case.model}/{self.analysis.name} finalize: evaluate() needs "
                    f"values for the swept parameters {', '.join(missing) or '(none)'}; "
                    f"unknown: {', '.join(unknown) or '(none)'}")
            points = {k: np.atleast_1d(np.asarray(v)) for k, v in points.items()}
            count = len(next(iter(points.values())))
            self._finalize_points += count
            self.stage(self.analysis.finalize_stage, self._finalize_points, None)
            if any(len(v) != count for v in points.values()):
                raise SolverError(f"{self.case.model}/{self.analysis.name} finalize: "
                                  "evaluate() points of unequal lengths")
            # the split into pieces depends on the batch alone, never on
            # --jobs or the chunk size; the share between threads does depend
            # on --jobs, which is safe because a point's result does not
            # depend on its batch (tests/unit/test_engine.py)
            executor = self._run_executor if parallel else None
            if isinstance(executor, ThreadExecutor) and count >= 2 * THREAD_SHARE_POINTS:
                return self._shared(executor, points, count)
            # where the pieces go: this process (no executor, or loky's one job) or
            # worker processes and clusters (a dispatch's cost bounds the piece there)
            target = (executor or self.executor) if parallel else None
            in_process = not parallel or (target is None and self.jobs == 1) or (
                isinstance(target, LokyExecutor) and target.jobs == 1)
            size = FINALIZE_LOCAL_PIECE_POINTS if in_process else FINALIZE_PIECE_POINTS
            pieces = [{k: v[s:s + size] for k, v in points.items()}
                      for s in range(0, count, size)]
            if parallel and len(pieces) > 1:  # spread over the workers (or the cluster)
                executor = executor or self.executor or self._local_executor()
                results = list(executor.imap_unordered(
                    _worker, ((key, self.case.fixed, self.case.solver, piece,
                               self.grid_descriptions, self.shapes, i)
                              for i, piece in enumerate(pieces))))
            else:
                results = [_worker(key, self.case.fixed, self.case.solver, piece,
                                   self.grid_descriptions, self.shapes, i)
                           for i, piece in enumerate(pieces)]
            results.sort(key=lambda item: item[0])
            return {name: np.concatenate([r[1][name] for r in results])
                    for name in results[0][1] if name not in EXCEPTION_KEYS}

        def tasks(function: Callable[..., Any], arguments: Iterable[tuple[Any, ...]]
                  ) -> list[Any]:
            """``function(*args)`` for each tuple (``function`` module-level, picklable),
            on the run's workers, which are idle during finalize; results in order."""
            arguments = list(arguments)
            executor = self._run_executor if parallel else None
            if executor is None or len(arguments) < 2:
                return [function(*args) for args in arguments]
            done = dict(executor.imap_unordered(
                _indexed_task, ((i, function, *args) for i, args in enumerate(arguments))))
            return [done[i] for i in range(len(arguments))]

        evaluate.tasks = tasks  # type: ignore[attr-defined]
        # the outcomes of the early tasks, by key (models.base.run_tasks)
        evaluate.early = (  # type: ignore[attr-defined]
            dict(self._early.done) if self._early is not None else {})
        return evaluate

    def _shared(self, executor: ThreadExecutor, points: Mapping[str, np.ndarray],
                count: int) -> dict[str, np.ndarray]:
        """A finalize batch shared between the worker threads, every
        ``shares``-th point to one share (neighbouring points cost alike).
        A point's result does not depend on its batch, so the bits are those
        of the whole batch in one call.

        Up to ``FINALIZE_LOCAL_PIECE_POINTS`` points a thread, a batch makes
        one share per thread; a larger one makes a multiple of the threads of
        equal shares (3,501 points on 2 threads: 1,751 and 1,750, where
        pieces of 2,048 gave one thread 2,048 and the other 1,453)."""
        key = (self.case.model, self.analysis.name)
        jobs = executor.jobs
        shares = min(jobs, count // THREAD_SHARE_POINTS)
        if count > jobs * FINALIZE_LOCAL_PIECE_POINTS:
            shares = jobs * -(-count // (jobs * FINALIZE_LOCAL_PIECE_POINTS))
        picks = [np.arange(share, count, shares) for share in range(shares)]
        results = dict(executor.imap_unordered(
            _worker, ((key, self.case.fixed, self.case.solver,
                       {k: v[pick] for k, v in points.items()}, self.grid_descriptions,
                       self.shapes, share) for share, pick in enumerate(picks))))
        merged: dict[str, np.ndarray] = {}
        for name, first in results[0].items():
            if name in EXCEPTION_KEYS:
                continue
            merged[name] = np.empty((count, *first.shape[1:]), dtype=first.dtype)
            for share, pick in enumerate(picks):
                merged[name][pick] = results[share][name]
        return merged

    def _exceptions(self, finished: dict[int, dict[str, np.ndarray]], order: list[int]
                    ) -> list[dict[str, Any]]:
        """Distinct exception messages: how many points, and the first one's
        coordinates (at most ten messages, most frequent first)."""
        seen: dict[str, dict[str, Any]] = {}
        for index in order:
            values = finished[index]
            if EXCEPTION_INDEX not in values:
                continue
            for offset, text in zip(values[EXCEPTION_INDEX], values[EXCEPTION_TEXT],
                                    strict=True):
                entry = seen.setdefault(str(text), {"message": str(text), "points": 0})
                entry["points"] += 1
                if "first_at" not in entry:
                    flat = index * self.chunk + int(offset)
                    entry["first_at"] = {name: _scalar(values_[flat]) for name, values_
                                         in self.points.items()}
        return sorted(seen.values(), key=lambda entry: -entry["points"])[:10]

    def _assemble(self, finished: dict[int, dict[str, np.ndarray]],
                  parallel: bool) -> SweepResult:
        shape = self.case.shape
        order = sorted(finished)
        variables: dict[str, np.ndarray] = {}
        for name in [d.name for d in self.grid_descriptions] + ["status"]:
            flat = np.concatenate([finished[i][name] for i in order])
            variables[name] = flat.reshape(shape + flat.shape[1:])
        descriptions = {d.name: d for d in self.grid_descriptions}
        coordinates = dict(self.coordinates)
        attributes: dict[str, Any] = {}
        exceptions = self._exceptions(finished, order)
        if exceptions:
            attributes["solver_exceptions"] = json.dumps(exceptions)
        if self.analysis.finalize is not None:
            self.stage(self.analysis.finalize_stage, 0, None)
            # the workers are idle now: the points finalize evaluates in this
            # thread may use the cores through the GIL-free kernels (batches
            # shared between worker threads keep one kernel thread each)
            with allow_kernel_threads(self.jobs):
                extra = finalize_ascending(self.analysis, dict(self.case.axes),
                                           self.case.fixed, self.case.solver, dict(variables),
                                           self._evaluator(parallel), descriptions)
            variables.update(extra.variables)
            descriptions.update({d.name: d for d in extra.descriptions})
            coordinates.update({c.name: c for c in extra.coordinates})
            attributes.update(extra.attributes)
        for description in self.descriptions:
            descriptions.setdefault(description.name, description)
        codes = dict(ENGINE_STATUS_CODES)
        codes.update(self.analysis.status_codes)
        return SweepResult(case=self.case, variables=variables, descriptions=descriptions,
                           coordinates=coordinates, attributes=attributes,
                           status_codes=codes)
