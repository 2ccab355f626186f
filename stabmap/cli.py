"""Command-line interface: the only place (with :mod:`stabmap.cli_run`, the
typer-free body of ``run`` and the console entry point) that maps errors to
exit codes.

Exit codes: 0 ok, 1 internal error, 2 bad input (or the environment: a full
disk, a read-only folder), 3 finished with failed points (``run``) or files
differ (``compare`` exits 1 as ``diff`` does), 4 the result is written but its
figure is not (``stabmap plot`` draws it), 130 interrupted (Ctrl-C), 143
terminated (SIGTERM), 129 hung up (SIGHUP: the terminal or the ssh session
closed; a run started with SIGHUP ignored, as under ``nohup``, keeps it
ignored).
"""

from __future__ import annotations

import gc

# The collector is paused for this module's imports (E402: the imports below
# follow on purpose), as stabmap.cli_run explains.
_COLLECTING_AT_IMPORT = gc.isenabled()
gc.disable()

import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from typer.core import TyperGroup

from stabmap import __version__
from stabmap.cli_run import (  # noqa: F401 - the exit codes and PROGRESS_PREFIX are this module's API
    EXIT_FAILED_POINTS,
    EXIT_FIGURE,
    EXIT_HUNG_UP,
    EXIT_INPUT,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_TERMINATED,
    PROGRESS_PREFIX,
    Stage,
    collector_paused,
    draw_figure,
    echo,
    guard,
    reopen_closed_streams,
    run_case,
    warn,
    without_pydantic_plugins,
)
from stabmap.cli_run import Progress as _Progress  # noqa: F401 - tests draw it alone
from stabmap.errors import CaseError

# typer's own copy of click's UsageError (typer 0.29 vendors click): the base
# of every malformed-command-line error
_USAGE_ERROR: type[Exception] = typer.BadParameter.__mro__[1]


class _OneLineUsageErrors(TyperGroup):
    """The command group, with click's usage errors as one ``error:`` line.

    click prints a usage box of five to seven lines for ``--jobs 0`` or an
    unknown option; every other refusal of stabmap is one line with exit 2.
    """

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None,
             complete_var: str | None = None, standalone_mode: bool = True,
             windows_expand_args: bool = True, **extra: Any) -> Any:
        try:
            with collector_paused():  # typer's option adapters import pydantic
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
            echo(f"error: {message}; see '{command} --help'", err=True)
            sys.exit(EXIT_INPUT)
        except typer.Abort:
            if not standalone_mode:
                raise
            echo("interrupted", err=True)
            sys.exit(EXIT_INTERRUPTED)
        if not standalone_mode:
            return code
        sys.exit(code if isinstance(code, int) else 0)


app = typer.Typer(add_completion=False, no_args_is_help=True, cls=_OneLineUsageErrors,
                  help="Batch generator of dynamic-stability maps for flight vehicles.",
                  pretty_exceptions_enable=False)


def _version(value: bool) -> None:
    if value:
        echo(f"stabmap {__version__}")
        raise typer.Exit(EXIT_OK)


@app.callback()
def main(version: Annotated[bool, typer.Option("--version", metavar="", callback=_version,
                                                is_eager=True,
                                                help="Print the version and exit.")] = False
         ) -> None:
    """stabmap: dynamic-stability maps from YAML case files."""
    # pydantic looks for third-party plugins (importlib.metadata entry points,
    # about 20 ms) when the case schema is built; a command-line run has none
    without_pydantic_plugins()
    reopen_closed_streams()  # as the console script does (app() called directly)


def _guard(action: Callable[[], int], stage: Stage | None = None) -> None:
    """Run a command body, mapping stabmap errors to exit codes
    (:func:`stabmap.cli_run.guard`)."""
    raise typer.Exit(guard(action, stage))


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
        "--backend dask; needs pip install 'stabmap\\[dask]').")] = None,
) -> None:
    """Run a case: sweep, write HDF5, draw the figure."""

    stage = Stage()
    _guard(lambda: run_case(case_file, output, jobs, resume, overwrite, no_plot, quiet, strict,
                            chunk_size, backend, scheduler, stage), stage)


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
        warn(case.warnings)
        axes = " x ".join(f"{name}[{len(values)}]" for name, values in case.axes.items())
        echo(f"{case.source_path}: ok: {case.model}/{case.analysis.name}, {axes} = "
                   f"{case.size} points -> {case.output_file}")
        units = {p.name: p.units for p in case.analysis.parameters}
        echo("  parameters (as run, defaults filled in):")
        for name, value in case.fixed.items():
            echo(f"    {name} = {_value_text(value)}{_units_text(units.get(name))}")
        for name, values in case.axes.items():
            echo(f"  axis {name}: {values.size} values {_label(values.min())} .. "
                       f"{_label(values.max())}{_units_text(units.get(name))}")
        solver = case.solver.model_dump(mode="json")
        if solver:
            echo("  solver:")
        for name, value in solver.items():
            echo(f"    {name} = {_value_text(value)}")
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
        from stabmap.plots.files import check_figure_path
        from stabmap.store import _check_regular_file

        target = figure if figure is not None else result_file.with_suffix(".png")
        _check_regular_file(result_file)
        if target.resolve() == result_file.resolve():
            raise CaseError(f"--output {target}: the figure would replace the result; "
                            "expected a .png, .pdf or .svg path")
        check_figure_path(target, "--output", overwrite)
        draw_figure(result_file, target)
        echo(str(target))
        return EXIT_OK

    _guard(body)


@app.command()
def inspect(result_file: Annotated[Path, typer.Argument(help="An HDF5 result.")]) -> None:
    """Summarise a stored result: provenance, dims, variables, failed points."""

    def body() -> int:
        from stabmap.store import read_result

        echo(_inspect_text(read_result(result_file), result_file))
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
        echo(report.text())
        return EXIT_OK if report.equal else 1

    _guard(body)


if _COLLECTING_AT_IMPORT:  # only this module's own imports ran without it
    gc.enable()
