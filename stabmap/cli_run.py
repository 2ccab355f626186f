"""``stabmap run`` without typer: the console entry point and its fast path.

The ``stabmap`` console script (and ``python -m stabmap``) calls :func:`main`.
A ``stabmap run`` whose command line is plain -- the case file and ``run``'s
own options, each at most once, in the forms :func:`parse_run` reads -- runs
at once from here; anything else (another command, ``--help``, ``--version``,
an unknown, repeated or malformed option, a value typer would refuse) goes to
the typer app of :mod:`stabmap.cli`, so that every message and exit code of
a refused command line is typer's own.  Importing typer and building its
command (typer's option adapters) cost 50-80 ms of CPU before every run
(docs/performance.md, "Start-up").

What the commands share lives here: their error handling (:func:`guard`: a
stabmap error is one line on stderr and an exit code, the codes of
:mod:`stabmap.cli`), the progress display and the body of ``run``
(:func:`run_case`); :mod:`stabmap.cli` is the typer app over them.
"""

from __future__ import annotations

import contextlib
import gc
import os
import re
import signal
import stat
import sys
import types
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from stabmap.errors import CaseError, ResultError, StabmapError
from stabmap.memory import keep_freed_memory
from stabmap.paths import refuse_non_directory_parents

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_FAILED_POINTS = 0, 1, 2, 3
EXIT_FIGURE = 4  # the result is complete and published; only its figure failed
# as a shell reports SIGINT, SIGTERM, SIGHUP
EXIT_INTERRUPTED, EXIT_TERMINATED, EXIT_HUNG_UP = 130, 128 + 15, 128 + 1


# The garbage collector traversed the growing heap of imported modules some
# 50 times during a run's start-up (numpy, pydantic's schemas: 60-90 ms of
# CPU) and again at exit, though what is imported lives as long as the
# process.  It is paused while a command parses and imports
# (collector_paused; stabmap.cli pauses it for its own imports too), and a
# run freezes what its start-up built (start_up_done).
_resume_collection: list[bool] = []  # per nested command: was the collector on


@contextlib.contextmanager
def collector_paused() -> Iterator[None]:
    """No garbage collection while a command parses and imports (see above)."""
    _resume_collection.append(gc.isenabled())
    gc.disable()
    try:
        yield
    finally:
        if _resume_collection.pop():
            gc.enable()


def start_up_done() -> None:
    """Collect again from here on, but never traverse what start-up built.

    ``gc.freeze`` moves every object tracked so far (modules, classes, the
    case's validators) to the permanent generation: later collections and
    the one at exit skip them (a run's exit took 70-120 ms of CPU for them).
    """
    gc.freeze()
    if _resume_collection and _resume_collection[-1]:
        gc.enable()
    import atexit

    atexit.unregister(_unfreeze_for_open_files)  # once per process
    atexit.register(_unfreeze_for_open_files)


def _unfreeze_for_open_files() -> None:
    """At exit: give back to the collector what :func:`start_up_done` froze when
    a file is still open for writing.  The teardown frees objects in reference
    cycles in its last collection only, which skips the frozen ones: a file
    object that other code left open in a cycle was never flushed."""
    if files_open_for_writing():
        gc.unfreeze()


# click's pattern of the ANSI colour and style codes that it strips from
# output that is not a terminal
_ANSI_CODES = re.compile(r"\033\[[;?0-9]*[a-zA-Z]")


def echo(message: str, err: bool = False) -> None:
    """One line on stdout (``err``: stderr), flushed, as ``typer.echo`` writes
    it: ANSI codes stripped where the stream is not a terminal, nothing where
    there is no stream."""
    stream = sys.stderr if err else sys.stdout
    if stream is None:
        return
    text = message + "\n"
    isatty = getattr(stream, "isatty", None)
    if not (isatty is not None and isatty()):
        text = _ANSI_CODES.sub("", text)
    stream.write(text)
    stream.flush()


class _Terminated(KeyboardInterrupt):
    """SIGTERM (``kill``, ``timeout``, a batch scheduler), handled as Ctrl-C is."""


class _HungUp(KeyboardInterrupt):
    """SIGHUP (the terminal or the ssh session closed), handled as SIGTERM is."""


# how an interruption is reported: its word and exit code (Ctrl-C's otherwise)
_STOPS: dict[type[KeyboardInterrupt], tuple[str, int]] = {
    _Terminated: ("terminated", EXIT_TERMINATED), _HungUp: ("hung up", EXIT_HUNG_UP)}


class Stage:
    """What an interruption or a file-system fault leaves behind, for the
    one line that reports it."""

    def __init__(self) -> None:
        self.kept = "nothing was written"

    def __str__(self) -> str:
        return self.kept


def _raise_terminated(signum: int, frame: object) -> None:
    raise _Terminated()


def _hang_up_once() -> Callable[[int, object], None]:
    """A SIGHUP handler that raises :class:`_HungUp` the first time only.

    A closed terminal hangs its job up twice (the shell resends its SIGHUP to
    the job, the kernel sends one more when the shell has exited), and there
    is nobody left to insist: a second raise would cut short the clean-up the
    first one started.
    """
    received: list[int] = []

    def raise_hung_up(signum: int, frame: object) -> None:
        if not received:
            received.append(signum)
            raise _HungUp()

    return raise_hung_up


@contextlib.contextmanager
def _signals_as_interrupts() -> Iterator[None]:
    """Turn SIGTERM, and SIGHUP where it has its default action, into
    exceptions in the main thread, so that every ``finally`` (lock,
    temporaries, worker pool) runs as it does on Ctrl-C; the previous
    dispositions are restored at the end.

    A SIGHUP ignored when the command starts (``nohup``, ``setsid`` and daemon
    tools) stays ignored, and a handler of an embedding program's (or one
    Python cannot name: ``getsignal`` None) stays in place.
    """
    installed: dict[int, Any] = {}
    try:
        installed[signal.SIGTERM] = signal.signal(signal.SIGTERM, _raise_terminated)
        hang_up = getattr(signal, "SIGHUP", None)  # not on Windows
        if hang_up is not None and signal.getsignal(hang_up) is signal.SIG_DFL:
            installed[hang_up] = signal.signal(hang_up, _hang_up_once())
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        for number, previous in installed.items():
            signal.signal(number, previous)


def _os_message(error: OSError) -> str:
    where = str(error.filename) if error.filename is not None else ""
    if len(where) > 120:  # a path of thousands of characters, shortened
        where = where[:60] + "..." + where[-57:]
    cause = error.strerror or str(error) or type(error).__name__
    return f"{where}: {cause}" if where else cause


def _report(message: str) -> None:
    """The one line of a failed command on stderr, if stderr can take it: where it
    cannot (closed, or the same closed pipe as stdout: ``2>&1 | true``) the
    exit code alone tells, instead of an uncaught error's 1."""
    try:
        echo(message, err=True)
    except OSError:
        pass


def guard(action: Callable[[], int], stage: Stage | None = None) -> int:
    """Run a command body; its exit code, stabmap errors mapped to theirs
    with one line on stderr (the module docstring of :mod:`stabmap.cli`)."""
    stage = stage or Stage()
    try:
        with _signals_as_interrupts():
            return action()
    except (CaseError, ResultError) as error:
        _report(f"error: {error}")
        return EXIT_INPUT
    except StabmapError as error:
        _report(f"error: {error}")
        return EXIT_INTERNAL
    except KeyboardInterrupt as error:
        word, code = _STOPS.get(type(error), ("interrupted", EXIT_INTERRUPTED))
        _report(f"{word}: {stage}")
        return code
    except OSError as error:  # the user's environment (full disk, permissions)
        _report(f"error: cannot write or read {_os_message(error)}; {stage}")
        return EXIT_INPUT
    except Exception:  # noqa: BLE001 - an internal error, reported in full
        import traceback

        _report("internal error (please report):\n" + traceback.format_exc())
        return EXIT_INTERNAL


def _duration(seconds: float) -> str:
    """``42 s``, ``3 min 5 s``, ``2 h 4 min``: an ETA a reader takes in at a glance."""
    seconds = max(0.0, seconds)
    if seconds < 60:
        return f"{seconds:.0f} s"
    if seconds < 3600:
        return f"{int(seconds // 60)} min {int(seconds % 60)} s"
    return f"{int(seconds // 3600)} h {int(seconds % 3600 // 60)} min"


# Progress lines in a log start with this, as errors with "error: ": a reader
# (or `grep -v '^progress: '`) tells them from the one-line messages.
PROGRESS_PREFIX = "progress: "


class Progress:
    """What a run is doing: the grid in points, then each named stage.

    ``mode`` ``"bar"``: a rich progress bar (a terminal); ``"lines"``: one
    line per stage and about every 10 % of the grid on stderr (a batch job's
    log), each starting with :data:`PROGRESS_PREFIX`; ``"off"``: nothing
    (``--quiet``).  The rate and ETA are the points
    evaluated in this run over its elapsed time (steady, not a moving window).
    """

    LINE_STEP = 0.1  # fraction of the grid between two lines without a terminal

    def __init__(self, mode: str, label: str):
        self.mode = mode
        self.label = label
        self.bar: Any = None
        self.task: Any = None
        self.current = ""
        self.started: float | None = None
        self.first_done = 0
        self.next_line = 0.0
        if mode == "bar":
            from rich.progress import BarColumn, Progress, TextColumn

            self.bar = Progress(TextColumn(f"{label}: {{task.description}}"), BarColumn(),
                                TextColumn("{task.fields[detail]}"), transient=True)

    def __enter__(self) -> Progress:
        if self.bar is not None:
            self.bar.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def stop(self) -> None:
        """Take the bar off the terminal (idempotent): the sweep is over."""
        bar, self.bar = self.bar, None
        if bar is not None:
            try:
                bar.stop()
            except OSError:  # the terminal is gone (hung up: EIO): nothing to take off
                pass

    def _line(self, text: str) -> None:
        try:
            echo(f"{PROGRESS_PREFIX}{self.label}: {text}", err=True)
        except OSError:  # stderr closed (`2>&1 | head`): progress is not worth the run
            self.mode = "off"

    def _switch(self, name: str, total: float | None) -> None:
        """Start showing stage ``name`` (once per stage)."""
        if name == self.current:
            return
        self.current = name
        if self.bar is not None:
            if self.task is not None:
                self.bar.remove_task(self.task)
            self.task = self.bar.add_task(name, total=total, detail="")
        elif self.mode == "lines" and name != "sweeping the grid":
            self._line(name)

    def update(self, done: int, total: int) -> None:
        """The grid: ``done`` of ``total`` points evaluated."""
        import time

        now = time.monotonic()
        if self.started is None:
            self.started, self.first_done = now, done
        self._switch("sweeping the grid", total)
        counted, elapsed = done - self.first_done, now - self.started
        rate = counted / elapsed if counted and elapsed > 0 else 0.0
        detail = f"{done}/{total} points"
        if rate:
            detail += f", {rate:.3g} points/s, ETA {_duration((total - done) / rate)}"
        if self.bar is not None:
            self.bar.update(self.task, completed=done, total=total, detail=detail)
        elif self.mode == "lines" and total and (done / total >= self.next_line
                                                 or done == total):
            self._line(f"grid {detail} ({100 * done / total:.0f} %)")
            while self.next_line <= done / total:
                self.next_line += self.LINE_STEP

    def stage(self, name: str, done: int = 0, total: int | None = None) -> None:
        """A stage after the grid (``locating edges``, ``writing``, ``drawing``);
        ``done`` its steps so far (``total`` None: open-ended)."""
        self._switch(name, total)
        if self.bar is not None and done:
            detail = (f"{done}/{total}" if total else f"{done} extra points evaluated")
            self.bar.update(self.task, completed=done, detail=detail)


def run_case(case_file: Path, output: Path | None = None, jobs: int | None = None,
             resume: bool = False, overwrite: bool = False, no_plot: bool = False,
             quiet: bool = False, strict: bool = False, chunk_size: int | None = None,
             backend: str | None = None, scheduler: str | None = None,
             stage: Stage | None = None) -> int:
    """The body of ``stabmap run`` (its options are those of the command);
    returns the exit code.  ``stage``: what an interruption leaves behind,
    kept up to date for :func:`guard`'s message."""
    stage = stage if stage is not None else Stage()
    from stabmap.case import load_case

    case = load_case(case_file, strict=strict)  # before the heavy imports: fail fast
    warn(case.warnings)
    target = output if output is not None else case.output_file
    if output is not None:
        from stabmap.case import check_derived_names

        check_derived_names(target, "--output")
    from stabmap.case import FIGURE_SUFFIXES
    if target.is_dir():
        raise CaseError(f"--output {target}: is a directory; expected a file path")
    figure = case.figure_file if output is None else target.with_suffix(".png")
    if output is not None and target.resolve() == case_file.resolve():
        raise CaseError(f"--output {target}: is the case file itself; expected an HDF5 "
                        "path such as results/name.h5")
    if output is not None and target.resolve() == figure.resolve():
        raise CaseError(f"--output {target}: the figure would replace the result; "
                        "expected an HDF5 path such as results/name.h5")
    if output is not None and target.suffix.lower() in FIGURE_SUFFIXES:
        raise CaseError(f"--output {target}: a figure's name; expected an HDF5 path such "
                        "as results/name.h5")
    figure_option = "--output" if output is not None else f"{case_file}: output.figure"
    refuse_non_directory_parents(target, ("--output" if output is not None
                                          else f"{case_file}: output.file") + f" {target}")
    if not no_plot:
        refuse_non_directory_parents(figure, f"{figure_option} {figure}")

    import stabmap.store  # noqa: F401 - h5py, imported here to be frozen with the rest
    from stabmap.api import execute, quiet_distributed_logs, usable_cores

    start_up_done()

    workers = jobs
    cores = usable_cores()
    # with --scheduler, --jobs is refused (the cluster decides): that one line only
    if workers is not None and workers > cores and scheduler is None:
        warn((f"--jobs {workers}: this machine gives stabmap {cores} cores; using "
              f"{cores} (more workers only compete for them)",))
        workers = cores
    if backend is not None or scheduler is not None:
        quiet_distributed_logs()
    advice = f"stabmap plot {target}" + (
        "" if figure == target.with_suffix(".png") else f" -o {figure}")
    stages = {"sweeping": "the finished chunks are kept in {partial}; rerun with --resume",
              "published": f"the result {target} is complete; draw its figure with "
                           f"`{advice}`"}
    drawn = True
    # no stderr at all (started with it closed: sys.stderr is None): no progress
    mode = ("off" if quiet or sys.stderr is None
            else "bar" if sys.stderr.isatty() else "lines")
    with Progress(mode, case.name) as progress:

        def publish(result: Any) -> None:  # inside the run's lock, result written
            nonlocal drawn
            if not no_plot:
                progress.stage(f"drawing {figure}")
            drawn = no_plot or _draw_after_run(target, figure, advice)
            progress.stop()

        result = execute(case, target, figure=None if no_plot else figure,
                         figure_option=figure_option, jobs=workers, backend=backend,
                         scheduler=scheduler, resume=resume, overwrite=overwrite,
                         chunk_size=chunk_size, progress=progress.update,
                         progress_stage=progress.stage,
                         on_stage=lambda kind, partial: setattr(
                             stage, "kept", stages[kind].format(partial=partial)),
                         publish=publish)
    if not quiet:
        where = f"{target}" + ("" if no_plot or not drawn else f", {figure}")
        reused = (f", {result.resumed_chunks} finished chunks reused"
                  if result.resumed_chunks else "")
        echo(f"{case.name}: {case.size} points, {result.failed} failed"
                   f"{_failure_breakdown(result)}, {result.wall_seconds:.1f} s{reused}, "
                   f"{where}")
    if not drawn:
        return EXIT_FIGURE
    return EXIT_FAILED_POINTS if result.failed else EXIT_OK



def _draw_after_run(target: Path, figure: Path, advice: str) -> bool:
    """Draw the run's figure; a failure never undoes the published result.

    Returns whether the figure was drawn; otherwise one line on stderr names
    the cause and the command that draws it later.  Interruptions propagate.
    """
    try:
        draw_figure(target, figure)
    except Exception as error:  # noqa: BLE001 - any failure: the result stands
        cause = (_os_message(error) if isinstance(error, OSError)
                 else f"{type(error).__name__}: {(str(error).splitlines() or [''])[0]}")
        echo(f"error: figure {figure} not drawn ({cause[:200]}); the result {target} "
                   f"is complete: draw the figure with `{advice}`", err=True)
        return False
    return True


def _failure_breakdown(result: Any) -> str:
    """`` (2 <meaning of code 1>; 1 <meaning of code 3>)`` for the summary line."""
    import numpy as np

    status = result.variables["status"]
    codes, counts = np.unique(status[status != 0], return_counts=True)
    if not len(codes):
        return ""
    parts = [f"{count} {result.status_codes.get(int(code), 'status ' + str(code))}"
             for code, count in zip(codes, counts, strict=True)]
    return " (" + "; ".join(parts) + ")"


def draw_figure(result_file: Path, figure: Path) -> None:
    """Draw a stored result's figure atomically, in the format of its suffix."""
    from stabmap.api import draw

    draw(result_file, figure)


def warn(warnings: tuple[str, ...]) -> None:
    """One ``warning:`` line each on stderr, dropped where stderr cannot take
    them (a pipe whose reader has gone): like the progress lines, a warning is
    not worth the run."""
    for warning in warnings:
        try:
            echo(f"warning: {warning}", err=True)
        except OSError:
            return




# --------------------------------------------------------------------------
# The fast path of the console entry point
# --------------------------------------------------------------------------

# ``stabmap run``'s options as typer declares them (stabmap/cli.py: run):
# option -> the parameter it sets; tests/cli/test_fast_path.py holds the two
# lists equal.
RUN_FLAGS = {"--resume": "resume", "--overwrite": "overwrite", "--no-plot": "no_plot",
             "--quiet": "quiet", "-q": "quiet", "--strict": "strict"}
RUN_VALUES = {"-o": "output", "--output": "output", "--jobs": "jobs", "-j": "jobs",
              "--chunk-size": "chunk_size", "--backend": "backend",
              "--scheduler": "scheduler"}
_COUNTS = ("jobs", "chunk_size")  # integers >= 1 (typer: min=1)
_PATHS = ("output",)
_DIGITS = re.compile(r"[0-9]+")


def parse_run(arguments: Sequence[str]) -> dict[str, Any] | None:
    """The keyword arguments of :func:`run_case` for a plain ``stabmap run``
    command line, or None for anything typer is to parse (and refuse).

    Plain: ``run`` first, then one case file (not starting with ``-``) and
    ``run``'s options each at most once, a flag alone, an option's value as
    the next argument or after ``=`` of a long option, never empty and never
    starting with ``-``, a count written in ASCII digits and at least 1.
    Every such command line means the same to typer (the same values reach
    the command); everything else, valid or not, is left to it.
    """
    if not arguments or arguments[0] != "run":
        return None
    options: dict[str, Any] = {}
    case_file: str | None = None
    rest = list(arguments[1:])
    while rest:
        argument = rest.pop(0)
        value: Any
        if argument in RUN_FLAGS:
            name, value = RUN_FLAGS[argument], True
        elif not argument.startswith("-"):
            if case_file is not None or not argument:
                return None
            case_file = argument
            continue
        else:
            option, equals, attached = argument.partition("=")
            if option not in RUN_VALUES or (equals and not option.startswith("--")):
                return None
            if not equals:
                if not rest:
                    return None
                attached = rest.pop(0)
            if not attached or attached.startswith("-"):
                return None
            name = RUN_VALUES[option]
            if name in _COUNTS:
                if not _DIGITS.fullmatch(attached) or int(attached) < 1:
                    return None
                value = int(attached)
            else:
                value = Path(attached) if name in _PATHS else attached
        if name in options:
            return None
        options[name] = value
    if case_file is None:
        return None
    return {"case_file": Path(case_file), **options}


PYDANTIC_LOADER = "pydantic.plugin._loader"
# the values of PYDANTIC_DISABLE_PLUGINS that turn every plugin off (pydantic's
# documented variable; pydantic/plugin/_loader.py: get_plugins)
PLUGINS_OFF = ("__all__", "1", "true")


def without_pydantic_plugins() -> None:
    """No pydantic plugins in this process, and no scan for them.

    Sets ``PYDANTIC_DISABLE_PLUGINS`` (unless the environment sets it) and
    puts a stand-in for pydantic's plugin loader in ``sys.modules``: with
    plugins off pydantic's own ``get_plugins`` returns no plugins too, but
    importing its module imports ``importlib.metadata`` (17-26 ms with
    email, zipfile and csv) at the first validator of every run.  The
    stand-in answers the same while the variable turns plugins off, and hands
    every call or attribute to the real loader, imported then, once it does
    not (a program that enables plugins later gets them).
    """
    os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")
    if PYDANTIC_LOADER in sys.modules:
        return
    stand_in = types.ModuleType(PYDANTIC_LOADER, "Stand-in: stabmap.cli_run."
                                "without_pydantic_plugins")

    def real() -> types.ModuleType:
        if sys.modules.get(PYDANTIC_LOADER) is stand_in:
            del sys.modules[PYDANTIC_LOADER]
        import importlib

        return importlib.import_module(PYDANTIC_LOADER)

    def get_plugins(*args: Any, **kwargs: Any) -> Any:
        if os.environ.get("PYDANTIC_DISABLE_PLUGINS") in PLUGINS_OFF:
            return ()
        return real().get_plugins(*args, **kwargs)

    def attribute(name: str) -> Any:
        if name.startswith("__"):  # the import system's probes (__path__, ...)
            raise AttributeError(name)
        return getattr(real(), name)

    vars(stand_in).update(get_plugins=get_plugins, __getattr__=attribute)
    sys.modules[PYDANTIC_LOADER] = stand_in


def completion_requested() -> bool:
    """Whether click's shell-completion variable is set (``_STABMAP_COMPLETE``
    for the console script; click derives it from the program name, so any
    ``_..._COMPLETE``): typer answers such a request instead of running the
    command line, so the fast path hands it over."""
    return any(name.startswith("_") and name.endswith("_COMPLETE") and value
               for name, value in os.environ.items())


# Modules whose clean-up at exit is more than their atexit handlers (worker
# processes and their resource tracker, a dask cluster, a figure backend): a run
# that imported any of them exits the normal way.
EXIT_DUTIES = ("multiprocessing", "joblib", "dask", "distributed", "matplotlib")


# The frames of ``python -m`` between the interpreter and a module's top level
_RUNPY_FRAMES = ("_run_module_as_main", "_run_code")


def called_from_top_level() -> bool:
    """Whether :func:`main` was called by top-level code alone: the console
    script, ``python -m stabmap`` (runpy's frames) or ``python -c``.

    A function among the callers is a program that goes on after ``main``
    raises ``SystemExit``: ``python -m cProfile`` writes its statistics then,
    ``coverage run`` and ``python -m trace`` their data, a wrapper its report.
    """
    frame: types.FrameType | None = sys._getframe(1)
    while frame is not None and frame.f_code is not main.__code__:
        frame = frame.f_back
    if frame is None:  # not called from main
        return False
    frame = frame.f_back
    while frame is not None:
        code = frame.f_code
        if code.co_name != "<module>" and not (
                code.co_name in _RUNPY_FRAMES and frame.f_globals.get("__name__") == "runpy"):
            return False
        frame = frame.f_back
    return True


def files_open_for_writing() -> bool:
    """Whether a regular file besides stdin, stdout and stderr is open for writing
    in this process (or that cannot be told: not Linux or a BSD).

    A Python file object that other code wrote and never closed (a
    sitecustomize's log) keeps its last writes in its buffer until the
    teardown frees it; ``os._exit`` would drop them.  Every such object holds
    its descriptor open, so the descriptors tell without a walk of the heap
    (26 us).  Pipes and devices (a make jobserver's, /dev/null) do not count.
    """
    try:
        import fcntl

        descriptors = os.listdir("/proc/self/fd" if os.path.isdir("/proc/self/fd")
                                 else "/dev/fd")
    except (ImportError, OSError):
        return True
    for name in descriptors:
        descriptor = int(name)
        if descriptor <= 2:  # flushed before os._exit
            continue
        try:
            mode = os.fstat(descriptor).st_mode
            flags = fcntl.fcntl(descriptor, fcntl.F_GETFL)
        except OSError:  # the listing's own descriptor, closed since
            continue
        if stat.S_ISREG(mode) and flags & os.O_ACCMODE != os.O_RDONLY:
            return True
    return False


def exit_without_teardown(code: int) -> None:
    """End a finished run with exit code ``code`` now, without the interpreter's teardown.

    After a run Python's exit clears every module and frees what they hold
    (numpy's and pydantic's objects, the run's arrays): 15 ms of CPU of a
    one-point or a 12,000-point chart (docs/performance.md, "Start-up, fourth
    pass"), which change nothing outside the process.  The steps of that exit
    that do are taken here, in its order: threading's shutdown (its exit
    hooks, waiting for non-daemon threads; the idle kernel pools), the atexit
    handlers (logging, h5py, and a tool's such as coverage's), flushing
    stdout and stderr; then ``os._exit``.  Skipped are only the teardown and
    the C libraries' own exit hooks, which is why it needs every HDF5 file
    closed (the result was written, fsynced and renamed by ``write_result``).

    Returns, and the normal exit follows, where that is not known to be safe:
    a module of :data:`EXIT_DUTIES` imported, an HDF5 object still open,
    CPython's exit hooks missing, a stream that cannot be flushed, or
    :func:`main` called by a program with work left after it
    (:func:`called_from_top_level`: a profiler's statistics, ``coverage
    run``'s data), a file other than the standard streams open for writing
    (:func:`files_open_for_writing`: a buffer the teardown would flush).
    """
    if any(name in sys.modules for name in EXIT_DUTIES) or not called_from_top_level() \
            or files_open_for_writing():
        return
    if "h5py" in sys.modules:
        from h5py import h5f

        if h5f.get_obj_count(h5f.OBJ_ALL, h5f.OBJ_FILE | h5f.OBJ_GROUP | h5f.OBJ_DATASET
                             | h5f.OBJ_ATTR):
            return
    import atexit
    import threading

    shutdown = getattr(threading, "_shutdown", None)
    run_handlers = getattr(atexit, "_run_exitfuncs", None)
    if shutdown is None or run_handlers is None or threading.current_thread() is not \
            threading.main_thread():
        return
    shutdown()
    run_handlers()
    if files_open_for_writing():  # opened by a handler: the teardown flushes it
        gc.unfreeze()  # (the handler that would have done this ran before)
        return
    try:
        for stream in {id(s): s for s in (sys.stdout, sys.stderr, sys.__stdout__,
                                          sys.__stderr__) if s is not None}.values():
            stream.flush()
    except (OSError, ValueError):  # a closed pipe or stream: the normal exit reports it
        return
    os._exit(code)


def reopen_closed_streams() -> None:
    """A standard stream closed at start (``2>&-``, ``>&-``): /dev/null in its place.

    Python leaves ``sys.stdout``/``sys.stderr`` None then, and loky flushes
    them while it starts a worker process (the run ended as an internal
    error, exit 1, before its first chunk); a worker would also inherit the
    closed descriptor, and the next file opened would take its number.  The
    messages go nowhere, as they did.
    """
    for number, name, mode in ((0, "stdin", "r"), (1, "stdout", "w"), (2, "stderr", "w")):
        if getattr(sys, name) is not None:
            continue
        try:
            os.fstat(number)
        except OSError:  # still closed: /dev/null takes its number
            null = os.open(os.devnull, os.O_RDWR)
            if null != number:
                os.dup2(null, number)
                os.close(null)
            os.set_inheritable(number, True)  # os.open's are not; a standard stream is
            setattr(sys, name, open(number, mode, encoding="utf-8", closefd=False))
        else:  # a file opened before stabmap ran took the number: never write over it
            setattr(sys, name, open(os.devnull, mode, encoding="utf-8"))


def main() -> None:
    """The ``stabmap`` command: a plain ``run`` here, everything else by typer.

    Ends the process: ``SystemExit`` with the exit code, and a finished plain
    ``run`` through ``os._exit`` after the interpreter's exit handlers
    (:func:`exit_without_teardown`); a program runs cases with ``stabmap.run``.
    """
    # Before numpy is imported: OpenBLAS starts a thread per further core at
    # load (import numpy 140 instead of 200 ms of CPU, that thread's spinning
    # included).  Every computation runs with BLAS held to one thread anyway
    # (numerics/threads.py: single_thread), so the numbers do not change.  Set
    # before the route is chosen, so that a command line typer parses (``-j1``)
    # starts as its plain spelling (``--jobs 1``) does.  A value in the
    # environment wins.
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    completing = completion_requested()
    if not completing:  # a shell's TAB computes nothing
        keep_freed_memory()  # before the imports allocate
    reopen_closed_streams()
    options = None if completing else parse_run(sys.argv[1:])
    if options is None:
        from stabmap.cli import app

        app()
        return
    without_pydantic_plugins()  # as the typer app's callback does
    stage = Stage()
    try:
        with collector_paused():
            code = guard(lambda: run_case(**options, stage=stage), stage)
    except KeyboardInterrupt:  # outside the command's body, as click reports it
        _report("interrupted")
        code = EXIT_INTERRUPTED
    if code in (EXIT_OK, EXIT_FAILED_POINTS):  # finished: the result is published
        exit_without_teardown(code)  # returns where that is not safe
    sys.exit(code)

