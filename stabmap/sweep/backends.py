"""Where chunks run: one executor contract, a joblib/loky and a dask.distributed backend.

An executor takes a picklable module-level function and an iterable of
argument tuples and yields the function's results as they finish, in any
order (every result carries its chunk index, so the engine puts them back in
place).  Tasks are handed out as workers free up, never all at once: a sweep of
millions of points is thousands of chunks, and a task graph of that size costs
the scheduler memory and minutes before the first chunk runs.

The numbers do not depend on the backend: every chunk is evaluated by the same
function on the same points with BLAS held to one thread; only the process it
runs in differs.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import itertools
import logging
import os
import re
import signal
import threading
import warnings
from collections.abc import Callable, Generator, Iterable, Iterator
from types import FrameType
from typing import Any, Protocol

from stabmap import __version__
from stabmap.errors import CaseError

BACKENDS = ("loky", "dask")
SCHEDULER_ADDRESS = re.compile(r"tcp://(\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.\-]+):[0-9]{1,5}")
# Seconds to reach an existing scheduler.  A reachable scheduler answers in
# well under a second even on a loaded login node; the rest is a wrong address
# or a firewall, which should not look like a hang.
SCHEDULER_TIMEOUT_SECONDS = 10.0
# Tasks in flight per worker thread: one running, one queued beside it so that
# a worker never idles waiting for the client to submit its next chunk.
IN_FLIGHT_PER_THREAD = 2
MIN_IN_FLIGHT = 4  # while a cluster's workers are still arriving
DASK_EXTRA_HINT = "expected dask.distributed installed: pip install 'stabmap[dask]'"


class Executor(Protocol):
    """The contract the sweep engine calls."""

    name: str

    def imap_unordered(self, function: Callable[..., Any],
                       arguments: Iterable[tuple[Any, ...]]) -> Generator[Any, None, None]:
        """``function(*args)`` for every tuple, yielded as each finishes
        (closing the generator stops what is still running)."""
        ...

    def close(self) -> None:
        """Release workers (a cluster this executor started is shut down)."""
        ...


def _watched_call(parent: int, function: Callable[..., Any], *args: Any) -> Any:
    """In a loky worker: exit with the run (``parent``), then run the task."""
    from stabmap.sweep.engine import _exit_with_parent

    _exit_with_parent(parent)
    return function(*args)


class LokyExecutor:
    """Local worker processes through joblib's loky backend (``jobs == 1``: in process).

    The workers start with SIGINT blocked, and SIGHUP where the run handles
    it (both reach the whole process group; they are the run's to handle), and
    exit on their own when the run is gone (SIGKILL, OOM killer); a worker
    that dies mid-run is :class:`ExecutorLost`.  A Ctrl-C (SIGTERM, SIGHUP)
    during the pool's start-up is raised when the start-up ends, and a stream
    stopped early stops silently: the run's message stays one line.
    """

    name = "loky"

    def __init__(self, jobs: int):
        self.jobs = jobs

    def imap_unordered(self, function: Callable[..., Any],
                       arguments: Iterable[tuple[Any, ...]]) -> Generator[Any, None, None]:
        if self.jobs == 1:
            yield from (function(*args) for args in arguments)
            return
        # joblib (and loky) cost a run about 0.1 s of imports: only here, where
        # worker processes are started
        from joblib import Parallel, delayed
        from joblib.externals.loky.process_executor import TerminatedWorkerError

        from stabmap.sweep.engine import _workers_without_sigint

        try:
            with contextlib.ExitStack() as stack:
                stack.enter_context(_killing_workers_quietly())
                # Ctrl-C (SIGTERM) while the pool starts is raised once the
                # pool has started and its stop is in place: raised inside
                # loky's start-up it was loky's traceback, raised before the
                # stop joblib's "tasks cancelled" warning
                with _interrupts_deferred(), _workers_without_sigint():
                    # not entered as a context: on an abort joblib would start
                    # a fresh pool for the next call of a run that is stopping;
                    # loky's reusable pool serves the next stream all the same
                    parallel = Parallel(n_jobs=self.jobs, return_as="generator_unordered",
                                        pre_dispatch="n_jobs", batch_size=1)
                    # the call starts the pool and dispatches lazily, at most
                    # 2 * n_jobs tasks ahead
                    stream = parallel(delayed(_watched_call)(os.getpid(), function, *args)
                                      for args in arguments)
                    stack.callback(_stop_quietly, stream)
                # not `yield from`: closing this generator would close joblib's
                # stream outside _stop_quietly's filter
                for item in stream:  # noqa: UP028
                    yield item
        except TerminatedWorkerError as error:
            codes = str(error).split("exit codes of the workers are ")[-1].split("\n")[0]
            raise ExecutorLost(
                f"a worker process died ({codes if codes != str(error) else 'killed'}: "
                "a crash in native code, or the system killing it for memory)") from None

    def close(self) -> None:
        """Nothing to release: loky keeps its pool for the next run in this process."""


def _stop_quietly(stream: Generator[Any, None, None]) -> None:
    """Close joblib's result stream; stopping early is the run's intent.

    Closing stops the tasks still running (loky kills the workers) and joblib
    warns that they were cancelled, a second line after the run's one-line
    message.  A finished stream (all results, or an error raised through it)
    closes as a no-op.
    """
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=UserWarning, module=r"joblib(\.|$)")
        stream.close()


@contextlib.contextmanager
def _killing_workers_quietly() -> Iterator[None]:
    """Drop what loky's manager thread raises while it kills the workers on purpose.

    A stream stopped early (Ctrl-C, an error) shuts loky's pool down with
    ``kill_workers``: the thread drops the queued tasks, and when some were
    still waiting for a worker (workers still starting) it then looks one of
    them up and dies with ``KeyError`` (loky 3.6), a traceback after the
    run's one line.  The workers are killed all the same.  Any other thread,
    and that thread outside such a shutdown, reports as before.
    """
    from joblib.externals.loky.process_executor import _ExecutorManagerThread

    previous = threading.excepthook

    def report(args: Any) -> None:
        flags = getattr(args.thread, "executor_flags", None)
        if not (isinstance(args.thread, _ExecutorManagerThread)
                and getattr(flags, "kill_workers", False)):
            previous(args)

    threading.excepthook = report
    try:
        yield
    finally:
        if threading.excepthook is report:  # not replaced meanwhile
            threading.excepthook = previous


@contextlib.contextmanager
def _interrupts_deferred() -> Iterator[None]:
    """Hold Ctrl-C, SIGTERM and SIGHUP back in the block; raise them when it ends.

    The pool's start-up blocks SIGINT in the main thread so that the workers
    inherit the mask, but that keeps the signal from the workers only: the
    kernel hands it to another thread of the run (BLAS starts threads at
    import) and Python raises ``KeyboardInterrupt`` in the main thread at
    whatever line it runs: inside loky spawning a worker (loky's own
    ``UnboundLocalError`` traceback) or between the pool's start and the
    code that stops it (joblib's "tasks cancelled" warning).
    Here the signal is recorded and, when the block ends, passed to the
    handler it would have reached (the CLI's one line).  A second Ctrl-C or
    SIGTERM reaches it at once: a start-up that hangs can still be
    interrupted.  A second SIGHUP is the same hang-up again (the shell's, then
    the kernel's), held back as the first.  Only signals with a Python handler
    are held: an ignored SIGHUP (``nohup``) stays ignored.
    """
    if threading.current_thread() is not threading.main_thread():
        yield  # signal handlers belong to the main thread
        return
    received: list[tuple[int, FrameType | None]] = []
    previous: dict[int, Any] = {}
    restoring = False
    hang_up = getattr(signal, "SIGHUP", None)  # not on Windows

    def record(number: int, frame: FrameType | None) -> None:
        if received and not restoring and number != hang_up:  # a second signal: at once
            previous[number](number, frame)
        else:
            received.append((number, frame))

    try:
        for number in (int(signal.SIGINT), int(signal.SIGTERM),
                       *(() if hang_up is None else (int(hang_up),))):
            handler = signal.getsignal(number)
            if callable(handler):  # Python's handler (not SIG_DFL, SIG_IGN, None)
                previous[number] = handler
                signal.signal(number, record)
        yield
    finally:
        restoring = True  # a signal still pending is run through record here
        for number, handler in previous.items():
            signal.signal(number, handler)
    if received:
        number, frame = received[0]
        previous[number](number, frame)


@contextlib.contextmanager
def _hang_up_blocked() -> Iterator[None]:
    """Block SIGHUP in this thread where the run handles it, while a local
    dask cluster starts: its event-loop thread, nannies, workers and
    multiprocessing's resource tracker inherit the mask, so a hang-up of the
    whole process group is the run's alone (the tracker died of it, and its
    relaunch printed a traceback per semaphore after the run's one line)."""
    from stabmap.sweep.engine import handled_hang_up

    block = getattr(signal, "pthread_sigmask", None)
    held = handled_hang_up()
    if block is None or not held:
        yield
        return
    previous = block(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        block(signal.SIG_SETMASK, previous)


class ThreadExecutor:
    """Threads of the run's own process, for analyses whose evaluate releases the GIL.

    Chosen by the engine on the local backend when ``Analysis.releases_gil``
    says so (a compiled kernel): no worker start-up (imports, loading the
    compiled code), the same numbers (``evaluate`` is pure and pointwise).  BLAS
    is held to one thread for the whole pool (``single_thread`` is shared by
    the threads).  Tasks are submitted as threads free up; closing a stream
    (Ctrl-C, an error) drops its queued tasks and waits for its running ones.
    The threads are started once and serve every stream (the grid, then each
    round of finalize's probes) until :meth:`close`.
    """

    name = "threads"

    def __init__(self, jobs: int):
        self.jobs = jobs
        self._pool: concurrent.futures.ThreadPoolExecutor | None = None

    def imap_unordered(self, function: Callable[..., Any],
                       arguments: Iterable[tuple[Any, ...]]) -> Generator[Any, None, None]:
        from stabmap.numerics.threads import single_thread

        if self._pool is None:
            self._pool = concurrent.futures.ThreadPoolExecutor(
                max_workers=self.jobs, thread_name_prefix="stabmap-chunk")
        pool = self._pool
        pending = iter(arguments)
        running: set[concurrent.futures.Future[Any]] = set()
        try:
            with single_thread():
                running = {pool.submit(function, *args)
                           for args in itertools.islice(pending, IN_FLIGHT_PER_THREAD
                                                        * self.jobs)}
                while running:
                    done, running = concurrent.futures.wait(
                        running, return_when=concurrent.futures.FIRST_COMPLETED)
                    for args in itertools.islice(pending, len(done)):
                        running.add(pool.submit(function, *args))
                    for future in done:
                        yield future.result()
        finally:
            for future in running:
                future.cancel()
            concurrent.futures.wait(running)  # the running ones finish first

    def close(self) -> None:
        """Stop the threads (idempotent)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def _stabmap_version_here() -> str:
    """The version a worker's ``import stabmap`` gives (run on each worker)."""
    import stabmap

    return str(stabmap.__version__)


def _checked_call(expected_version: str, function: Callable[..., Any], *args: Any) -> Any:
    """Run a task on a worker, refusing a worker with another stabmap version.

    Workers that join after the start-up check (a cluster scaling up) are
    checked here, at their first task.
    """
    found = _stabmap_version_here()
    if found != expected_version:
        address = "a worker"
        with contextlib.suppress(Exception):
            from distributed import get_worker

            address = str(get_worker().address)
        raise VersionMismatch(address, found)
    return function(*args)


class ExecutorLost(Exception):
    """The executor cannot go on (workers or scheduler gone for good).

    The engine reports it in one line with the finished chunks it keeps.
    """


class VersionMismatch(Exception):
    """Raised on a worker whose stabmap is not the client's."""


def _version_error(versions: dict[str, str]) -> CaseError:
    listed = "; ".join(f"{address} has {version}" for address, version in
                       sorted(versions.items()))
    return CaseError(f"--scheduler: workers with another stabmap version ({listed}); "
                     f"expected stabmap {__version__} (this client's) on every worker")


class DaskExecutor:
    """Chunks as tasks on a dask.distributed cluster.

    Parameters
    ----------
    scheduler
        ``tcp://HOST:PORT`` of a running scheduler, an existing
        ``distributed.Client``, or None to start a ``LocalCluster`` of
        ``jobs`` single-threaded worker processes on this machine.
    jobs
        Worker processes of the local cluster (only without ``scheduler``).
    """

    name = "dask"

    def __init__(self, scheduler: Any = None, jobs: int | None = None):
        try:
            import distributed
        except ImportError:
            raise CaseError(f"--backend dask: dask.distributed is not installed; "
                            f"{DASK_EXTRA_HINT}") from None
        self._distributed = distributed
        self._cluster: Any = None
        self._own_client = True
        if scheduler is not None and not isinstance(scheduler, str):
            self.client = scheduler  # the user's Client: theirs to close
            self._own_client = False
        elif scheduler is not None:
            self.client = self._connect(scheduler)
        else:
            # no dashboard; its health/metrics server on any free port, not on
            # 8787, which another cluster on this machine may hold
            with _hang_up_blocked():
                self._cluster = distributed.LocalCluster(
                    n_workers=jobs or 1, threads_per_worker=1, processes=True,
                    host="127.0.0.1", dashboard_address=None, silence_logs=logging.ERROR,
                    scheduler_kwargs={"dashboard_address": ":0"})
            self.client = distributed.Client(self._cluster, set_as_default=False)
        try:
            self._check_versions()
        except BaseException:
            self.close()
            raise

    @staticmethod
    def _connect(address: str) -> Any:
        import distributed

        # checked here: a malformed address makes distributed leave a
        # half-built Client whose finaliser hangs 20 s and prints a traceback
        if not SCHEDULER_ADDRESS.fullmatch(address):
            raise CaseError(f"--scheduler {address}: not a scheduler address; expected "
                            "tcp://HOST:PORT (a TLS cluster: pass a distributed.Client to "
                            "stabmap.run)")
        try:
            return distributed.Client(address, timeout=SCHEDULER_TIMEOUT_SECONDS,
                                      set_as_default=False)
        except (OSError, TimeoutError) as error:
            reason = str(error).splitlines()[0] if str(error) else type(error).__name__
            raise CaseError(f"--scheduler {address}: unreachable within "
                            f"{SCHEDULER_TIMEOUT_SECONDS:g} s ({reason[:120]}); expected a "
                            "running dask scheduler at tcp://HOST:PORT") from None

    def _check_versions(self) -> None:
        """Refuse workers whose stabmap is another version (or missing)."""
        answers = self.client.run(_version_probe, on_error="return")
        versions: dict[str, str] = {}
        for address, answer in answers.items():
            if isinstance(answer, BaseException):
                versions[address] = f"no usable stabmap ({type(answer).__name__})"
            elif answer != __version__:
                versions[address] = str(answer)
        if versions:
            raise _version_error(versions)

    def _in_flight(self) -> int:
        threads = sum(self.client.nthreads().values())
        return max(MIN_IN_FLIGHT, IN_FLIGHT_PER_THREAD * threads)

    def imap_unordered(self, function: Callable[..., Any],
                       arguments: Iterable[tuple[Any, ...]]) -> Generator[Any, None, None]:
        distributed = self._distributed
        pending = iter(arguments)
        completed = distributed.as_completed(loop=self.client.loop)
        futures: set[Any] = set()

        def submit(count: int) -> None:
            for args in itertools.islice(pending, count):
                future = self.client.submit(_checked_call, __version__, function, *args,
                                            pure=False)
                futures.add(future)
                completed.add(future)

        try:
            submit(self._in_flight())
            for future in completed:
                try:
                    result = future.result()
                except VersionMismatch as error:
                    address, version = error.args
                    raise _version_error({address: version}) from None
                except distributed.KilledWorker as error:
                    raise ExecutorLost(
                        f"dask: a chunk killed every worker that ran it ({error}): a "
                        "crash in native code or the workers' memory limit") from None
                except (OSError, concurrent.futures.CancelledError) as error:
                    # the scheduler died or the network went: CommClosedError
                    # is an OSError, futures of a lost client are cancelled
                    reason = str(error).splitlines()[0] if str(error) else ""
                    reason = reason.split("for reason: ")[-1].rstrip(".")[:120]
                    raise ExecutorLost(
                        "dask: lost the connection to the scheduler "
                        f"({type(error).__name__}{': ' + reason if reason else ''})"
                    ) from None
                futures.discard(future)
                future.release()
                # one finished, one more in: the count in flight stays bounded
                # while adapting to workers that join or leave
                submit(max(1, self._in_flight() - len(futures)))
                yield result
        finally:
            if futures:
                with contextlib.suppress(Exception):
                    self.client.cancel(list(futures))

    def close(self) -> None:
        with contextlib.suppress(Exception):
            if self._own_client:
                self.client.close()
        if self._cluster is not None:
            with contextlib.suppress(Exception):
                self._cluster.close()


def _version_probe() -> str:
    # Imported by name on the worker: a worker whose stabmap lacks this
    # module fails here, and the client reports it as "no usable stabmap".
    return _stabmap_version_here()


def make_executor(backend: str | None, jobs: int, scheduler: Any = None) -> Executor:
    """The executor for ``--backend`` / ``--scheduler`` (a scheduler implies dask)."""
    if backend is None:
        backend = "dask" if scheduler is not None else "loky"
    if backend not in BACKENDS:
        raise CaseError(f"--backend {backend}: unknown backend; expected one of: "
                        f"{', '.join(BACKENDS)}")
    if backend == "loky":
        if scheduler is not None:
            raise CaseError("--backend loky: --scheduler needs the dask backend; expected "
                            "--backend dask (or no --backend)")
        return LokyExecutor(jobs)
    return DaskExecutor(scheduler, jobs)
