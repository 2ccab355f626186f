"""How a console ``stabmap run`` ends: a finished run without the teardown.

:func:`stabmap.cli_run.exit_without_teardown` ends a finished fast-path run
with ``os._exit`` once threading's shutdown and the atexit handlers have run
and stdout and stderr are flushed (docs/performance.md, "Start-up, fourth
pass").  These tests pin what that must keep: the exit code, every line of
stdout and stderr when they are files, the atexit handlers, a whole result;
and that a failed run or one whose clean-up is more than its handlers exits
the normal way.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from stabmap import cli_run
from stabmap.store import read_result
from tests.cli.test_fast_path import CASE, ROUTES

# The console entry point, with os._exit reported on stderr and an atexit
# handler of the kind a tool (coverage) registers before the command runs.
PROBE = """\
import atexit, os, sys
real_exit = os._exit
def reported_exit(code):
    os.write(2, b"os._exit %d\\n" % code)
    real_exit(code)
os._exit = reported_exit
atexit.register(lambda: os.write(2, b"atexit handler ran\\n"))
{before}
from stabmap.cli_run import main
main()
"""


def _probe(arguments: list[str], cwd: Path, before: str = "") -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of the console entry point, both streams
    written to files (not pipes: nothing reads them while the process runs)."""
    out, err = cwd / "stdout.txt", cwd / "stderr.txt"
    with out.open("w") as stdout, err.open("w") as stderr:
        process = subprocess.run([sys.executable, "-c", PROBE.format(before=before),
                                  *arguments], cwd=cwd, stdout=stdout, stderr=stderr)
    return process.returncode, out.read_text(), err.read_text()


def test_a_finished_run_keeps_its_output_lines_handlers_and_result(tmp_path: Path) -> None:
    """The summary line (stdout), a warning (stderr), the handlers, the file."""
    (tmp_path / "case.yaml").write_text(CASE)
    code, out, err = _probe(["run", "case.yaml", "--no-plot", "--jobs", "9999",
                             "-o", "fast.h5"], tmp_path)
    assert code == 0, err
    assert out.endswith(", fast.h5\n") and out.count("\n") == 1, out
    assert err.startswith("warning: --jobs 9999: this machine gives stabmap"), err
    assert err.endswith("atexit handler ran\nos._exit 0\n"), err
    read_result(tmp_path / "fast.h5")  # a whole result, or ResultError
    # the same data as a run that exits the normal way (the typer route)
    typer_run = subprocess.run([sys.executable, "-c", ROUTES[1], "run", "case.yaml",
                                "--no-plot", "-q", "-o", "typer.h5"], cwd=tmp_path,
                               capture_output=True, text=True)
    assert typer_run.returncode == 0, typer_run.stderr
    with h5py.File(tmp_path / "fast.h5") as fast, h5py.File(tmp_path / "typer.h5") as typer:
        assert sorted(fast) == sorted(typer)
        for name in fast:
            np.testing.assert_array_equal(fast[name][()], typer[name][()], name)


def test_a_failed_run_exits_the_normal_way(tmp_path: Path) -> None:
    code, out, err = _probe(["run", "missing.yaml", "--no-plot"], tmp_path)
    assert code == 2
    assert out == ""
    assert err.startswith("error: ") and err.endswith("atexit handler ran\n"), err
    assert "os._exit" not in err


@pytest.mark.parametrize("module", cli_run.EXIT_DUTIES)
def test_a_run_with_more_to_clean_up_exits_the_normal_way(tmp_path: Path,
                                                          module: str) -> None:
    """With worker processes, a cluster or a figure backend imported (here
    before the run, as a stand-in) the process ends through the teardown."""
    pytest.importorskip(module)
    (tmp_path / "case.yaml").write_text(CASE)
    code, out, err = _probe(["run", "case.yaml", "--no-plot", "-q", "-o", "slow.h5"],
                            tmp_path, before=f"import {module}")
    assert code == 0, err
    assert err == "atexit handler ran\n"
    read_result(tmp_path / "slow.h5")


def test_an_open_hdf5_file_keeps_the_normal_exit(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """HDF5 flushes an open file in its own C exit hook, which os._exit skips."""
    import threading

    def refused(*arguments: object) -> None:
        raise AssertionError("reached the exit with an HDF5 file open")

    monkeypatch.setattr(cli_run, "EXIT_DUTIES", ())
    # called here from a test, not by main() from the top level: as if it were
    monkeypatch.setattr(cli_run, "called_from_top_level", lambda: True)
    monkeypatch.setattr(threading, "_shutdown", refused)
    monkeypatch.setattr(cli_run.os, "_exit", refused)
    with h5py.File(tmp_path / "open.h5", "w") as handle:
        handle["x"] = np.arange(3)
        cli_run.exit_without_teardown(0)  # returns


# A program that runs the command and has work left when it returns: a
# profiler writes its statistics, ``coverage run`` saves its data, a wrapper
# reports.  os._exit inside main() skipped all of it, exit code 0.
WRAPPER = """\
import sys
from stabmap.cli_run import main
def wrapper():
    try:
        main()
    except SystemExit as stop:
        open("after.txt", "w").write(f"code {stop.code}")
wrapper()
"""


def test_a_profiled_run_keeps_the_profilers_statistics(tmp_path: Path) -> None:
    """``python -m cProfile -o FILE -m stabmap run ...`` (docs/performance.md
    profiles runs so) writes FILE after the command returns."""
    (tmp_path / "case.yaml").write_text(CASE)
    process = subprocess.run([sys.executable, "-m", "cProfile", "-o", "run.prof", "-m",
                              "stabmap", "run", "case.yaml", "--no-plot", "-q", "-o",
                              "profiled.h5"], cwd=tmp_path, capture_output=True, text=True)
    assert process.returncode == 0, process.stderr
    assert (tmp_path / "run.prof").is_file()
    read_result(tmp_path / "profiled.h5")


def test_a_caller_of_main_gets_its_exit_code_back(tmp_path: Path) -> None:
    (tmp_path / "case.yaml").write_text(CASE)
    process = subprocess.run([sys.executable, "-c", WRAPPER, "run", "case.yaml", "--no-plot",
                              "-q", "-o", "wrapped.h5"], cwd=tmp_path, capture_output=True,
                             text=True)
    assert process.returncode == 0, process.stderr
    assert (tmp_path / "after.txt").read_text() == "code 0"


def test_python_dash_m_stabmap_keeps_the_fast_exit(tmp_path: Path) -> None:
    """``python -m stabmap`` (runpy's frames under stabmap/__main__.py) is a
    top-level run as the console script is: os._exit still ends it."""
    (tmp_path / "case.yaml").write_text(CASE)
    code, out, err = _probe(["run", "case.yaml", "--no-plot", "-q", "-o", "dash_m.h5"],
                            tmp_path, before="import runpy\nrunpy._run_module_as_main("
                            "'stabmap')\nraise SystemExit('not reached')")
    assert code == 0, err
    assert err.endswith("atexit handler ran\nos._exit 0\n"), err


@pytest.mark.parametrize("closed", [1, 2])
def test_a_run_with_a_closed_stream_still_writes_its_result(tmp_path: Path,
                                                            closed: int) -> None:
    """``stabmap run case 2>&-`` (a daemon, a cron job): Python's sys.stderr is
    None; the run asked it whether it is a terminal and ended as an internal
    error (exit 1) without a result.  Progress and messages then go nowhere,
    as typer's echo does; the result is written and the exit code is 0."""
    import os

    (tmp_path / "case.yaml").write_text(CASE)
    process = subprocess.run([sys.executable, "-m", "stabmap", "run", "case.yaml", "--no-plot",
                              "-o", "closed.h5"], cwd=tmp_path, capture_output=True,
                             preexec_fn=lambda: os.close(closed))  # noqa: PLW1509
    assert process.returncode == 0
    read_result(tmp_path / "closed.h5")


def test_a_file_left_open_by_other_code_is_flushed(tmp_path: Path) -> None:
    """A sitecustomize's log written but never closed: the normal exit flushes
    its buffer when it frees the file object, os._exit dropped it (the file
    stayed empty)."""
    (tmp_path / "case.yaml").write_text(CASE)
    program = ("audit = open('audit.log', 'a')\naudit.write('run started\\n')\n"
               "from stabmap.cli_run import main\nmain()\n")
    process = subprocess.run([sys.executable, "-c", program, "run", "case.yaml", "--no-plot",
                              "-q", "-o", "logged.h5"], cwd=tmp_path, capture_output=True,
                             text=True)
    assert process.returncode == 0, process.stderr
    assert (tmp_path / "audit.log").read_text() == "run started\n"
    read_result(tmp_path / "logged.h5")


def test_a_file_left_open_in_a_reference_cycle_is_flushed(tmp_path: Path) -> None:
    """The same log where a cycle holds it: _probe's os._exit stand-in, a
    function of __main__ kept by the os module, holds __main__'s globals.  The
    teardown frees such objects in its last collection only, which skipped
    what the run's gc.freeze froze: the normal exit left the file empty too."""
    (tmp_path / "case.yaml").write_text(CASE)
    code, out, err = _probe(["run", "case.yaml", "--no-plot", "-q", "-o", "cycle.h5"],
                            tmp_path, before="audit = open('audit.log', 'a')\n"
                            "audit.write('run started\\n')")
    assert code == 0, err
    assert "os._exit" not in err
    assert (tmp_path / "audit.log").read_text() == "run started\n"


def test_a_file_an_atexit_handler_leaves_open_is_flushed(tmp_path: Path) -> None:
    """An atexit handler (registered before the run, so it runs after stabmap's
    own) that opens a log, writes and does not close it: os._exit came after
    the handlers and dropped the buffer."""
    (tmp_path / "case.yaml").write_text(CASE)
    code, out, err = _probe(["run", "case.yaml", "--no-plot", "-q", "-o", "late.h5"],
                            tmp_path, before="def late():\n    global log\n"
                            "    log = open('late.log', 'a')\n    log.write('run ended\\n')\n"
                            "atexit.register(late)")
    assert code == 0, err
    assert (tmp_path / "late.log").read_text() == "run ended\n"


def _run_into_closed_pipes(tmp_path: Path, stderr_too: bool) -> int:
    """Exit code of a console run whose stdout (and ``stderr_too``: stderr) is a
    pipe nobody reads any more (``stabmap run ... 2>&1 | true``)."""
    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader has gone before the run writes anything
    try:
        process = subprocess.run(
            [sys.executable, "-m", "stabmap", "run", "case.yaml", "--no-plot", "-o", "r.h5"],
            cwd=tmp_path, stdout=write_end,
            stderr=write_end if stderr_too else subprocess.DEVNULL)
    finally:
        os.close(write_end)
    return process.returncode


@pytest.mark.parametrize("stderr_too", [False, True], ids=["stdout", "stdout-and-stderr"])
def test_closed_pipes_give_exit_2_and_keep_the_result(tmp_path: Path, stderr_too: bool
                                                      ) -> None:
    """The summary cannot reach a closed stdout: exit 2 (a file-system fault of
    the user's environment), the published result kept.  With stderr in the
    same closed pipe the one line cannot be written either; the exit code is
    still 2, not an uncaught error's 1."""
    (tmp_path / "case.yaml").write_text(CASE)
    assert _run_into_closed_pipes(tmp_path, stderr_too) == 2
    result = read_result(tmp_path / "r.h5")
    assert np.all(np.asarray(result["status"]) >= 0)
