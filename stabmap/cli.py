"""Command-line interface: the only place that maps errors to exit codes.

Exit codes: 0 ok, 1 internal error, 2 bad input (or the environment: a full
disk, a read-only folder), 3 finished with failed points (``run``) or files
differ (``compare`` exits 1 as ``diff`` does), 4 the result is written but its
figure is not (``stabmap plot`` draws it), 130 interrupted (Ctrl-C), 143
terminated (SIGTERM).
"""

from __future__ import annotations

import gc

# The garbage collector traversed the growing heap of imported modules some
# 50 times during a run's start-up (numpy, typer, pydantic's schemas: 60-90 ms
# of CPU) and again at exit, though what is imported lives as long as the
# process.  It is paused for this module's imports (E402: the imports below
# follow on purpose) and for a command's (_collector_paused), and a run
# freezes what its start-up built (_start_up_done).
_COLLECTING_AT_IMPORT = gc.isenabled()
gc.disable()

import contextlib
import os
import signal
import sys
import traceback
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from typer.core import TyperGroup

from stabmap import __version__
from stabmap.errors import CaseError, ResultError, StabmapError

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_FAILED_POINTS = 0, 1, 2, 3
EXIT_FIGURE = 4  # the result is complete and published; only its figure failed
EXIT_INTERRUPTED, EXIT_TERMINATED = 130, 128 + 15  # as a shell reports SIGINT, SIGTERM


# typer's own copy of click's UsageError (typer 0.29 vendors click): the base
# of every malformed-command-line error
_USAGE_ERROR: type[Exception] = typer.BadParameter.__mro__[1]


_resume_collection: list[bool] = []  # per nested command: was the collector on


@contextlib.contextmanager
def _collector_paused() -> Iterator[None]:
    """No garbage collection while a command parses and imports (see above)."""
    _resume_collection.append(gc.isenabled())
    gc.disable()
    try:
        yield
    finally:
        if _resume_collection.pop():
            gc.enable()


def _start_up_done() -> None:
    """Collect again from here on, but never traverse what start-up built.

    ``gc.freeze`` moves every object tracked so far (modules, classes, the
    case's validators) to the permanent generation: later collections and
    the one at exit skip them (a run's exit took 70-120 ms of CPU for them).
    """
    gc.freeze()
    if _resume_collection and _resume_collection[-1]:
        gc.enable()


class _OneLineUsageErrors(TyperGroup):
    """The command group, with click's usage errors as one ``error:`` line.

    click prints a usage box of five to seven lines for ``--jobs 0`` or an
    unknown option; every other refusal of stabmap is one line with exit 2.
    """

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None,
             complete_var: str | None = None, standalone_mode: bool = True,
             windows_expand_args: bool = True, **extra: Any) -> Any:
        try:
            with _collector_paused():  # typer's option adapters import pydantic
                code = super().main(args, prog_name, complete_var, standalone_mode=False,
                                    windows_expand_args=windows_expand_args, **extra)
        except _USAGE_ERROR as error:
            if not standalone_mode:
                raise
            if type(error).__name__ == "NoArgsIsHelpError":  # bare `stabmap`: the help
                error.show()  # type: ignore[attr-defined]
                sys.exit(error.exit_code)  # type: ignore[attr-defined]
            context = getattr(error, "ctx", None)
            command = context.command_path if context is not None else "stabmap"
            message = " ".join(error.format_message().split()).rstrip(".")  # type: ignore[attr-defined]
            typer.echo(f"error: {message}; see '{command} --help'", err=True)
            sys.exit(EXIT_INPUT)
        except typer.Abort:
            if not standalone_mode:
                raise
            typer.echo("interrupted", err=True)
            sys.exit(EXIT_INTERRUPTED)
        if not standalone_mode:
            return code
        sys.exit(code if isinstance(code, int) else 0)


app = typer.Typer(add_completion=False, no_args_is_help=True, cls=_OneLineUsageErrors,
                  help="Batch generator of dynamic-stability maps for flight vehicles.",
                  pretty_exceptions_enable=False)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"stabmap {__version__}")
        raise typer.Exit(EXIT_OK)


@app.callback()
def main(version: Annotated[bool, typer.Option("--version", metavar="", callback=_version,
                                                is_eager=True,
                                                help="Print the version and exit.")] = False
         ) -> None:
    """stabmap: dynamic-stability maps from YAML case files."""
    # pydantic looks for third-party plugins (importlib.metadata entry points,
    # about 20 ms) when the case schema is built; a command-line run has none
    os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")


class _Terminated(KeyboardInterrupt):
    """SIGTERM (``kill``, ``timeout``, a batch scheduler), handled as Ctrl-C is."""


class _Stage:
    """What an interruption or a file-system fault leaves behind, for the
    one line that reports it."""

    def __init__(self) -> None:
        self.kept = "nothing was written"

    def __str__(self) -> str:
        return self.kept


def _raise_terminated(signum: int, frame: object) -> None:
    raise _Terminated()


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """Turn SIGTERM into an exception in the main thread, so that every
    ``finally`` (lock, temporaries, worker pool) runs as it does on Ctrl-C."""
    try:
        previous = signal.signal(signal.SIGTERM, _raise_terminated)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _os_message(error: OSError) -> str:
    where = str(error.filename) if error.filename is not None else ""
    if len(where) > 120:  # a path of thousands of characters, shortened
        where = where[:60] + "..." + where[-57:]
    cause = error.strerror or str(error) or type(error).__name__
    return f"{where}: {cause}" if where else cause


def _guard(action: Callable[[], int], stage: _Stage | None = None) -> None:
    """Run a command body, mapping stabmap errors to exit codes."""
    stage = stage or _Stage()
    try:
        with _sigterm_as_interrupt():
            code = action()
    except (CaseError, ResultError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(EXIT_INPUT) from None
    except StabmapError as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(EXIT_INTERNAL) from None
    except KeyboardInterrupt as error:
        terminated = isinstance(error, _Terminated)
        typer.echo(f"{'terminated' if terminated else 'interrupted'}: {stage}", err=True)
        raise typer.Exit(EXIT_TERMINATED if terminated else EXIT_INTERRUPTED) from None
    except typer.Exit:
        raise
    except OSError as error:  # the user's environment (full disk, permissions)
        typer.echo(f"error: cannot write or read {_os_message(error)}; {stage}", err=True)
        raise typer.Exit(EXIT_INPUT) from None
    except Exception:  # noqa: BLE001 - an internal error, reported in full
        typer.echo("internal error (please report):\n" + traceback.format_exc(), err=True)
        raise typer.Exit(EXIT_INTERNAL) from None
    raise typer.Exit(code)


def _refuse_non_directory_parents(path: Path, option: str) -> None:
    """A folder on the way to ``path`` that exists as a file: one line."""
    for parent in reversed(path.parents):
        if parent.exists() and not parent.is_dir():
            raise CaseError(f"{option} {path}: {parent} exists and is not a directory; "
                            "expected a folder there")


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


class _Progress:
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

    def __enter__(self) -> _Progress:
        if self.bar is not None:
            self.bar.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def stop(self) -> None:
        """Take the bar off the terminal (idempotent): the sweep is over."""
        if self.bar is not None:
            self.bar.stop()
            self.bar = None

    def _line(self, text: str) -> None:
        try:
            typer.echo(f"{PROGRESS_PREFIX}{self.label}: {text}", err=True)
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


@app.command()
def run(
    case_file: Annotated[Path, typer.Argument(help="The YAML case file.")],
    output: Annotated[Path | None, typer.Option("-o", "--output",
                                                 help="HDF5 output (overrides the case).")
                      ] = None,
    jobs: Annotated[int | None, typer.Option("--jobs", "-j", min=1,
                                             help="Worker processes (default: cores).")
                    ] = None,
    resume: Annotated[bool, typer.Option("--resume", metavar="",
                                         help="Reuse finished chunks of a killed run.")
                      ] = False,
    overwrite: Annotated[bool, typer.Option("--overwrite", metavar="",
                                            help="Replace an existing output file.")
                         ] = False,
    no_plot: Annotated[bool, typer.Option("--no-plot", metavar="", help="Skip the PNG.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", metavar="",
                                            help="No progress, no summary.")
                     ] = False,
    strict: Annotated[bool, typer.Option(
        "--strict", metavar="",
        help="Values outside the documented validity range of a model's data are "
             "errors (default: warnings).")] = False,
    chunk_size: Annotated[int | None, typer.Option(
        "--chunk-size", min=1,
        help="Grid points per chunk (default: up to 2048, at least 16 chunks; results do "
             "not depend on it; a --resume must use the same).")] = None,
    backend: Annotated[str | None, typer.Option(
        "--backend", help="loky (default: local worker processes) or dask (a local dask "
        "cluster of --jobs workers, or the cluster of --scheduler).")] = None,
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", help="tcp://HOST:PORT of a dask.distributed scheduler (implies "
        "--backend dask; needs pip install 'stabmap[dask]').")] = None,
) -> None:
    """Run a case: sweep, write HDF5, draw the figure."""

    stage = _Stage()

    def body() -> int:
        from stabmap.case import load_case

        case = load_case(case_file, strict=strict)  # before the heavy imports: fail fast
        _warn(case.warnings)
        target = output if output is not None else case.output_file
        if output is not None:
            from stabmap.case import check_derived_names

            check_derived_names(target, "--output")
        if target.is_dir():
            raise CaseError(f"--output {target}: is a directory; expected a file path")
        figure = case.figure_file if output is None else target.with_suffix(".png")
        if output is not None and target.resolve() == case_file.resolve():
            raise CaseError(f"--output {target}: is the case file itself; expected an HDF5 "
                            "path such as results/name.h5")
        if output is not None and target.resolve() == figure.resolve():
            raise CaseError(f"--output {target}: the figure would replace the result; "
                            "expected an HDF5 path such as results/name.h5")
        figure_option = "--output" if output is not None else f"{case_file}: output.figure"
        _refuse_non_directory_parents(target, "--output" if output is not None
                                      else f"{case_file}: output.file")
        if not no_plot:
            _refuse_non_directory_parents(figure, figure_option)

        import stabmap.store  # noqa: F401 - h5py, imported here to be frozen with the rest
        from stabmap.api import execute, quiet_distributed_logs, usable_cores

        _start_up_done()

        workers = jobs
        cores = usable_cores()
        if workers is not None and workers > cores:
            typer.echo(f"warning: --jobs {workers}: this machine gives stabmap {cores} "
                       f"cores; using {cores} (more workers only compete for them)",
                       err=True)
            workers = cores
        if backend is not None or scheduler is not None:
            quiet_distributed_logs()
        advice = f"stabmap plot {target}" + (
            "" if figure == target.with_suffix(".png") else f" -o {figure}")
        stages = {"sweeping": "the finished chunks are kept in {partial}; rerun with --resume",
                  "published": f"the result {target} is complete; draw its figure with "
                               f"`{advice}`"}
        drawn = True
        mode = "off" if quiet else ("bar" if sys.stderr.isatty() else "lines")
        with _Progress(mode, case.name) as progress:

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
            typer.echo(f"{case.name}: {case.size} points, {result.failed} failed"
                       f"{_failure_breakdown(result)}, {result.wall_seconds:.1f} s{reused}, "
                       f"{where}")
        if not drawn:
            return EXIT_FIGURE
        return EXIT_FAILED_POINTS if result.failed else EXIT_OK

    _guard(body, stage)


def _draw_after_run(target: Path, figure: Path, advice: str) -> bool:
    """Draw the run's figure; a failure never undoes the published result.

    Returns whether the figure was drawn; otherwise one line on stderr names
    the cause and the command that draws it later.  Interruptions propagate.
    """
    try:
        _draw(target, figure)
    except Exception as error:  # noqa: BLE001 - any failure: the result stands
        cause = (_os_message(error) if isinstance(error, OSError)
                 else f"{type(error).__name__}: {(str(error).splitlines() or [''])[0]}")
        typer.echo(f"error: figure {figure} not drawn ({cause[:200]}); the result {target} "
                   f"is complete: draw the figure with `{advice}`", err=True)
        return False
    return True


def _failure_breakdown(result: Any) -> str:
    """`` (2 <meaning of code 1>; 1 <meaning of code 3>)`` for the summary line."""
    status = result.variables["status"]
    codes, counts = np.unique(status[status != 0], return_counts=True)
    if not len(codes):
        return ""
    parts = [f"{count} {result.status_codes.get(int(code), 'status ' + str(code))}"
             for code, count in zip(codes, counts, strict=True)]
    return " (" + "; ".join(parts) + ")"


def _draw(result_file: Path, figure: Path) -> None:
    """Draw a stored result's figure atomically, in the format of its suffix."""
    from stabmap.api import draw

    draw(result_file, figure)


def _warn(warnings: tuple[str, ...]) -> None:
    for warning in warnings:
        typer.echo(f"warning: {warning}", err=True)


@app.command()
def validate(
    case_file: Annotated[Path, typer.Argument(help="The YAML case file.")],
    strict: Annotated[bool, typer.Option(
        "--strict", metavar="",
        help="Values outside the documented validity range of a model's data are "
             "errors (default: warnings).")] = False,
) -> None:
    """Check a case file; print what it would run, with every parameter resolved."""

    def body() -> int:
        from stabmap.case import load_case

        case = load_case(case_file, strict=strict)
        _warn(case.warnings)
        axes = " x ".join(f"{name}[{len(values)}]" for name, values in case.axes.items())
        typer.echo(f"{case.source_path}: ok: {case.model}/{case.analysis.name}, {axes} = "
                   f"{case.size} points -> {case.output_file}")
        units = {p.name: p.units for p in case.analysis.parameters}
        typer.echo("  parameters (as run, defaults filled in):")
        for name, value in case.fixed.items():
            typer.echo(f"    {name} = {_value_text(value)}{_units_text(units.get(name))}")
        for name, values in case.axes.items():
            typer.echo(f"  axis {name}: {values.size} values {_label(values.min())} .. "
                       f"{_label(values.max())}{_units_text(units.get(name))}")
        solver = case.solver.model_dump(mode="json")
        if solver:
            typer.echo("  solver:")
        for name, value in solver.items():
            typer.echo(f"    {name} = {_value_text(value)}")
        return EXIT_OK

    _guard(body)


@app.command()
def plot(
    result_file: Annotated[Path, typer.Argument(help="An HDF5 result.")],
    figure: Annotated[Path | None, typer.Option(
        "-o", "--output", help="Figure path: .png, .pdf or .svg (the format follows it).")
    ] = None,
    overwrite: Annotated[bool, typer.Option("--overwrite", metavar="",
                                            help="Replace an existing figure.")] = False,
) -> None:
    """Redraw the figure of a stored result (no recomputation)."""

    def body() -> int:
        from stabmap.plots.files import check_figure_target
        from stabmap.store import _check_regular_file

        target = figure if figure is not None else result_file.with_suffix(".png")
        _check_regular_file(result_file)
        if target.resolve() == result_file.resolve():
            raise CaseError(f"--output {target}: the figure would replace the result; "
                            "expected a .png, .pdf or .svg path")
        _refuse_non_directory_parents(target, "--output")
        check_figure_target(target, "--output", overwrite)
        _draw(result_file, target)
        typer.echo(str(target))
        return EXIT_OK

    _guard(body)


@app.command()
def inspect(result_file: Annotated[Path, typer.Argument(help="An HDF5 result.")]) -> None:
    """Summarise a stored result: provenance, dims, variables, failed points."""

    def body() -> int:
        from stabmap.store import read_result

        typer.echo(_inspect_text(read_result(result_file), result_file))
        return EXIT_OK

    _guard(body)


def _label(value: Any) -> str:
    """A coordinate as short as ``:g`` where that is exact, else every digit
    needed to tell it from its neighbours (1.999999999999 is not 2)."""
    number = float(value)
    short = f"{number:g}"
    return short if float(short) == number else repr(number)


def _units_text(units: str | None) -> str:
    return f" [{units}]" if units and units != "1" else ""


def _value_text(value: Any, limit: int = 200) -> str:
    """A parameter or solver value on one line (structures as compact JSON)."""
    import json

    if isinstance(value, float):
        return _label(value) if np.isfinite(value) else str(value)
    if isinstance(value, (int, str)):
        return str(value)
    if hasattr(value, "model_dump"):
        value = value.model_dump(mode="json")
    try:
        text = json.dumps(value, sort_keys=True, default=str)
    except TypeError:
        text = str(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _inspect_text(result: Any, path: Path) -> str:
    import json

    lines = [f"{path}: {result.model}/{result.analysis}, stabmap "
             f"{result.attrs.get('stabmap_version')}, created {result.attrs.get('created')}"]
    lines.append(f"  case_sha256 {result.attrs.get('case_sha256')}")
    lines.append("  parameters:")
    for name, value in result.parameters.items():
        lines.append(f"    {name} = {_value_text(value)}")
    solver = result.attrs.get("solver") or {}
    if solver:
        lines.append("  solver:")
    for name, value in (solver.items() if isinstance(solver, dict) else ()):
        lines.append(f"    {name} = {_value_text(value)}")
    for name in result.axes:
        values = result.data[name]
        lines.append(f"  axis {name}: {values.size} values {_label(values.min())} .. "
                     f"{_label(values.max())} [{result.variable_attrs[name].get('units')}]")
    for name, values in result.data.items():
        if name in result.axes:
            continue
        attrs = result.variable_attrs[name]
        dims = ", ".join(result.dims[name])
        lines.append(f"  {name}({dims}) {values.dtype} [{attrs.get('units')}] "
                     f"{attrs.get('long_name')}")
    skipped = {"case_yaml", "case_normalised", "status_codes", "solver", "solver_exceptions"}
    for key, value in result.attrs.items():
        if key not in skipped and key not in ("model", "analysis", "created",
                                              "stabmap_version", "case_sha256"):
            lines.append(f"  attr {key} = {value}")
    status = result.data["status"]
    failed = np.argwhere(status != 0)
    codes = json.loads(result.attrs.get("status_codes", "{}"))
    lines.append(f"  failed points: {len(failed)} of {status.size}")
    for code in sorted(set(status[status != 0].tolist())):
        count = int(np.count_nonzero(status == code))
        lines.append(f"    status {code} ({codes.get(str(code), '?')}): {count}")
    for entry in json.loads(result.attrs.get("solver_exceptions", "[]")):
        first = ", ".join(f"{k}={_label(v)}" for k, v in entry["first_at"].items())
        lines.append(f"    raised at {entry['points']} points: {entry['message']} "
                     f"(first at {first})")
    for index in failed[:20]:
        where = ", ".join(f"{axis}={_label(result.data[axis][i])}"
                          for axis, i in zip(result.axes, index, strict=True))
        lines.append(f"    at {where}: status {status[tuple(index)]}")
    if len(failed) > 20:
        lines.append(f"    ... {len(failed) - 20} more")
    return "\n".join(lines)


@app.command()
def compare(
    first: Annotated[Path, typer.Argument(help="Result A.")],
    second: Annotated[Path, typer.Argument(help="Result B.")],
    rtol: Annotated[float, typer.Option(help="Relative tolerance.")] = 1e-9,
    atol: Annotated[float, typer.Option(help="Absolute tolerance.")] = 1e-12,
) -> None:
    """Compare the data of two results; exit 0 if equal within tolerance, else 1."""

    def body() -> int:
        from stabmap.compare import compare_results
        from stabmap.store import read_result

        for option, value in (("--rtol", rtol), ("--atol", atol)):
            if not (np.isfinite(value) and value >= 0):  # inf*0 is NaN: "differs"
                raise CaseError(f"{option} {value}: expected a finite number >= 0")
        report = compare_results(read_result(first), read_result(second), rtol, atol)
        typer.echo(report.text())
        return EXIT_OK if report.equal else 1

    _guard(body)


if _COLLECTING_AT_IMPORT:  # only this module's own imports ran without it
    gc.enable()
