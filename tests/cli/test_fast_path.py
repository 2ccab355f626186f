"""The console entry point's fast path for ``stabmap run`` is typer's ``run``.

:func:`stabmap.cli_run.main` runs a plain ``stabmap run`` command line
without building the typer app (start-up, docs/performance.md) and hands
everything else to typer.  These tests hold the two to one contract
(``../shared/DESIGN.md``, CLI): the same option set, the same values for
every command line the fast parser accepts, a hand-over for every one it
does not (so every refusal is typer's one line and exit 2), and the same
messages and exit codes from a command body's errors on both routes.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import typer.main

from stabmap.cli import app
from stabmap.cli_run import RUN_FLAGS, RUN_VALUES, parse_run

CASE = """\
model: beam-thrust
analysis: pulsating
parameters: {modes: 2, control_gain: 1.0, sensor_station: 0.5, thrust_ratio: 0.1,
             longitudinal_frequency: 100.0}
sweep:
  thrust: {values: [10.0]}
  forcing_frequency: {values: [1.0]}
solver: {method: floquet}
output: {file: one.h5}
"""


def _run_command() -> Any:
    group = typer.main.get_command(app)
    context = group.make_context("stabmap", ["run", "x.yaml"], resilient_parsing=True)
    return group.get_command(context, "run")


def _typer_values(arguments: list[str]) -> dict[str, Any]:
    """What typer hands the ``run`` function for ``stabmap run ARGUMENTS``."""
    return dict(_run_command().make_context("run", arguments).params)


def test_fast_parser_knows_exactly_typers_run_options() -> None:
    command = _run_command()
    flags, valued = {}, {}
    for parameter in command.params:
        if parameter.param_type_name == "argument":
            assert parameter.name == "case_file"
            continue
        for option in parameter.opts + parameter.secondary_opts:
            (flags if parameter.is_flag else valued)[option] = parameter.name
    assert flags == RUN_FLAGS
    assert valued == RUN_VALUES


PLAIN = [
    ["case.yaml"],
    ["case.yaml", "--no-plot", "--quiet", "--overwrite"],
    ["--jobs", "2", "case.yaml", "-o", "out/result.h5"],
    ["case.yaml", "-j", "1", "-q", "--strict", "--resume", "--chunk-size", "16"],
    ["case.yaml", "--output=r.h5", "--jobs=02", "--chunk-size=2048"],
    ["case.yaml", "--backend", "dask", "--scheduler", "tcp://127.0.0.1:8786"],
    ["case.yaml", "--backend=loky", "--scheduler=tcp://host:1"],
    ["dir/with space/case.yaml", "-o", "a b.h5"],
]


@pytest.mark.parametrize("arguments", PLAIN, ids=" ".join)
def test_fast_parser_gives_typers_values(arguments: list[str]) -> None:
    parsed = parse_run(["run", *arguments])
    assert parsed is not None
    defaults = {"output": None, "jobs": None, "resume": False, "overwrite": False,
                "no_plot": False, "quiet": False, "strict": False, "chunk_size": None,
                "backend": None, "scheduler": None}
    assert {**defaults, **parsed} == _typer_values(arguments)


# Valid or not, typer parses these: the fast parser hands them over.
HANDED_OVER = [
    [], ["--version"], ["--help"], ["validate", "case.yaml"], ["run"], ["run", "--help"],
    ["run", "case.yaml", "--help"], ["run", "case.yaml", "extra.yaml"],
    ["run", "case.yaml", "--jobs", "0"], ["run", "case.yaml", "--jobs", "-1"],
    ["run", "case.yaml", "--jobs", "two"], ["run", "case.yaml", "--jobs", " 2"],
    ["run", "case.yaml", "--jobs", "2.0"], ["run", "case.yaml", "--jobs", "+2"],
    ["run", "case.yaml", "--chunk-size", "0"], ["run", "case.yaml", "-j2"],
    ["run", "case.yaml", "-j=2"], ["run", "case.yaml", "--jobs"], ["run", "case.yaml", "-o"],
    ["run", "case.yaml", "-o", ""], ["run", "case.yaml", "--output="],
    ["run", "case.yaml", "-o", "-q"], ["run", "case.yaml", "--unknown"],
    ["run", "case.yaml", "--no-plot", "--no-plot"], ["run", "case.yaml", "-q", "--quiet"],
    ["run", "case.yaml", "-j", "1", "--jobs", "2"], ["run", "case.yaml", "-qo", "x.h5"],
    ["run", "--", "case.yaml"], ["run", "-"], ["run", ""], ["run", "case.yaml", "--no-plot=1"],
    ["run", "case.yaml", "--jobs", "\u0662"], ["run", "--quie", "case.yaml"],
    ["--version", "run", "case.yaml"], ["ru", "case.yaml"],
]


@pytest.mark.parametrize("arguments", HANDED_OVER, ids=lambda a: " ".join(a) or "(none)")
def test_fast_parser_hands_anything_else_to_typer(arguments: list[str]) -> None:
    assert parse_run(arguments) is None


ROUTES = ("from stabmap.cli_run import main; main()",  # the console script's
          "from stabmap.cli import app; app()")  # the typer app alone


def _route(code: str, arguments: list[str], cwd: Path) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of a fresh ``stabmap`` process."""
    process = subprocess.run([sys.executable, "-c", code, *arguments], cwd=cwd,
                             capture_output=True, text=True)
    return process.returncode, process.stdout, process.stderr


def _both_routes(arguments: list[str], cwd: Path) -> list[tuple[int, str, str]]:
    return [_route(code, arguments, cwd) for code in ROUTES]


REFUSED = [
    (["run", "missing.yaml"], 2),
    (["run", "bad.yaml"], 2),
    (["run", "case.yaml", "-o", "sub"], 2),
    (["run", "case.yaml", "-o", "case.yaml"], 2),
    (["run", "case.yaml", "--backend", "cloud"], 2),
    (["run", "case.yaml", "--jobs", "0"], 2),
    (["run", "case.yaml", "--frobnicate"], 2),
    (["run", "case.yaml", "--jobs"], 2),
]


@pytest.mark.parametrize(("arguments", "code"), REFUSED, ids=lambda a: " ".join(a)
                         if isinstance(a, list) else str(a))
def test_refusals_are_the_same_one_line_on_both_routes(tmp_path: Path, arguments: list[str],
                                                      code: int) -> None:
    (tmp_path / "case.yaml").write_text(CASE)
    (tmp_path / "bad.yaml").write_text(CASE.replace("modes: 2", "modes: two"))
    (tmp_path / "sub").mkdir()
    (fast_code, fast_out, fast_err), (typer_code, typer_out, typer_err) = _both_routes(
        arguments, tmp_path)
    assert (fast_code, fast_out, fast_err) == (typer_code, typer_out, typer_err)
    assert fast_code == code
    assert len(fast_err.splitlines()) == 1 and fast_err.startswith("error: "), fast_err


def test_a_run_is_the_same_on_both_routes(tmp_path: Path) -> None:
    """Same exit code, the same summary line (but its wall time) and the same data."""
    import h5py

    (tmp_path / "case.yaml").write_text(CASE)
    outputs = []
    for index, route in enumerate(ROUTES):
        code, out, err = _route(route, ["run", "case.yaml", "--no-plot", "-o", f"run{index}.h5"],
                                tmp_path)
        assert code == 0, err
        outputs.append((out.split(", ")[:2], out.split(", ")[-1].replace(f"run{index}", "")))
    assert outputs[0] == outputs[1]
    with h5py.File(tmp_path / "run0.h5") as first, h5py.File(tmp_path / "run1.h5") as second:
        assert sorted(first) == sorted(second)
        for name in first:
            np.testing.assert_array_equal(first[name][()], second[name][()], name)


def test_blas_threads_do_not_depend_on_how_the_options_are_spelled(tmp_path: Path) -> None:
    """``--jobs 1`` runs on the fast path, ``-j1`` is handed to typer: both are
    one console command line and give the same numbers.  A structure case's
    finite-element set-up runs BLAS outside ``single_thread``, so the console
    must hold OpenBLAS to one thread on both routes (it did on the fast path
    only: 3664 of 3666 ``omega_sq_real`` differed, by up to 0.12)."""
    import os

    import h5py

    case = Path(__file__).parents[2] / "configs" / "sounding_rocket_frequencies.yaml"
    environment = {key: value for key, value in os.environ.items()
                   if key != "OPENBLAS_NUM_THREADS"}
    spellings = (["--jobs", "1"], ["-j1"])
    assert parse_run(["run", str(case), *spellings[0]]) is not None
    assert parse_run(["run", str(case), *spellings[1]]) is None
    for index, jobs in enumerate(spellings):
        process = subprocess.run(
            [sys.executable, "-c", ROUTES[0], "run", str(case), "--no-plot", "-q", *jobs,
             "-o", str(tmp_path / f"run{index}.h5")],
            cwd=tmp_path, capture_output=True, text=True, env=environment)
        assert process.returncode == 0, process.stderr
    with h5py.File(tmp_path / "run0.h5") as first, h5py.File(tmp_path / "run1.h5") as second:
        assert sorted(first) == sorted(second)
        for name in first:
            np.testing.assert_array_equal(first[name][()], second[name][()], name)


def test_a_shell_completion_request_is_typers_on_both_routes(tmp_path: Path) -> None:
    """With click's completion variable set (``_STABMAP_COMPLETE``) typer answers
    the completion request and runs nothing; the fast path ran the case."""
    import os

    script = Path(sys.executable).parent / "stabmap"
    if not script.exists():
        pytest.skip("no console script next to this interpreter")
    (tmp_path / "case.yaml").write_text(CASE)
    environment = {**os.environ, "_STABMAP_COMPLETE": "bash_complete",
                   "COMP_WORDS": "stabmap run ", "COMP_CWORD": "2"}
    answers = []
    for extra in ([], ["--no-plot"]):  # the fast path's line, one typer parses (repeated)
        process = subprocess.run([str(script), "run", "case.yaml", "--no-plot", *extra],
                                 cwd=tmp_path, capture_output=True, text=True,
                                 env=environment)
        answers.append((process.returncode, process.stdout, process.stderr))
    assert answers[0] == answers[1]
    assert not (tmp_path / "one.h5").exists()
