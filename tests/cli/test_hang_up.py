"""SIGHUP (the terminal or the ssh session closes) is handled like SIGTERM.

A run started with SIGHUP at its default action stops as on Ctrl-C: every
clean-up runs (lock, temporaries, worker pool), the finished chunks are kept
for ``--resume``, one line says so, exit code 129 (128 + 1, as a shell reports
SIGHUP).  A run started with SIGHUP ignored (``nohup``, daemon tools) keeps it
ignored and finishes; an embedding program's own handler is left alone.  The
hang-up is sent as the shell and the kernel send it, to the run's whole
process group (the run and its workers), or made real: the run's controlling
terminal is closed, so that its stderr fails with EIO as it does then.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import select
import signal
import subprocess
import sys
import termios
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import h5py
import pytest

from stabmap import cli_run
from stabmap.cli import PROGRESS_PREFIX
from tests.processes import GROUP, alive, live_processes, needs_worker_processes
from tests.toy_model import CLI, CLI_SCRIPT

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="process groups, ptys and /proc")

CHUNKS = 40
CASE = f"""\
model: toy
analysis: map
parameters: {{b: 2.0}}
sweep:
  a: {{start: 30, stop: {29 + CHUNKS}, num: {CHUNKS}}}  # no failing point
solver: {{delay: 0.25}}
output: {{file: results/toy.h5}}
"""
RUN = ["run", "case.yaml", "--jobs", "2", "--chunk-size", "1", "--no-plot"]
RUN_ONE_JOB = ["run", "case.yaml", "--jobs", "1", "--chunk-size", "1", "--no-plot"]
KEPT = "the finished chunks are kept in results/toy.h5.partial; rerun with --resume"
TIMEOUT = 90.0  # per subprocess: a hang is a failure, not a wait

# The console script's route (the fast path of stabmap.cli_run.main) with the
# toy registered, beside tests.toy_model.CLI (the typer app)
_TYPER_CALL = "from stabmap.cli import app\napp()\n"
assert CLI_SCRIPT.endswith(_TYPER_CALL)
CONSOLE = [sys.executable, "-c",
           CLI_SCRIPT[:-len(_TYPER_CALL)] + "from stabmap.cli_run import main\nmain()\n"]
ROUTES = {"console": CONSOLE, "typer": CLI}


def _lines(text: str) -> list[str]:
    """The messages on stderr, without the progress lines of a run without a terminal."""
    return [line for line in text.splitlines()
            if line.strip() and not line.startswith(PROGRESS_PREFIX)]


def _hang_up_default() -> None:
    """In the child: SIGHUP at its default action whatever the test runner has
    (pytest itself may run under nohup)."""
    signal.signal(signal.SIGHUP, signal.SIG_DFL)


def _hang_up_ignored() -> None:
    """In the child: SIGHUP ignored across exec, as ``nohup`` starts a command."""
    signal.signal(signal.SIGHUP, signal.SIG_IGN)


def _group(pgid: int) -> set[int]:
    """Live processes of process group ``pgid``."""
    return live_processes(GROUP, pgid)


def _chunks(work: Path) -> int:
    return len(list((work / "results" / "toy.h5.partial").glob("chunk_*.npz")))


def _wait_for_chunks(process: subprocess.Popen[bytes], work: Path, count: int = 2) -> None:
    """Until ``count`` chunks are on disk: the workers are running."""
    deadline = time.monotonic() + TIMEOUT
    while _chunks(work) < count:
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, "the run never started its chunks"
        time.sleep(0.05)


@pytest.fixture
def processes() -> Iterator[Callable[[subprocess.Popen[bytes]], subprocess.Popen[bytes]]]:
    """Register a started run: whatever is left of its process group is killed by
    pid at the end (only our own processes)."""
    started: list[subprocess.Popen[bytes]] = []

    def track(process: subprocess.Popen[bytes]) -> subprocess.Popen[bytes]:
        started.append(process)
        return process

    yield track
    for process in started:
        for pid in _group(process.pid):
            if alive(pid):
                os.kill(pid, signal.SIGKILL)
        if process.poll() is None:
            process.kill()
        process.communicate(timeout=TIMEOUT)


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The case run once without interruption."""
    work = tmp_path_factory.mktemp("uninterrupted")
    (work / "case.yaml").write_text(CASE)
    finished = subprocess.run([*CLI, *RUN], cwd=work, capture_output=True, text=True,
                              timeout=TIMEOUT)
    assert finished.returncode == 0, finished.stderr
    return work / "results" / "toy.h5"


def _assert_same_data(result: Path, reference: Path) -> None:
    """Every dataset equal byte for byte to the uninterrupted run's."""
    with h5py.File(result) as mine, h5py.File(reference) as theirs:
        assert sorted(mine) == sorted(theirs)
        for name in theirs:
            assert mine[name][()].tobytes() == theirs[name][()].tobytes(), name


def _assert_kept_for_resume(work: Path) -> None:
    """What a stopped run leaves: its checkpoint, no lock, no temporary."""
    names = sorted(p.name for p in (work / "results").iterdir())
    assert names == ["toy.h5.partial"], names
    partial = work / "results" / "toy.h5.partial"
    assert (partial / "manifest.json").exists()
    assert not list(partial.glob(".*tmp")), sorted(p.name for p in partial.iterdir())
    assert 2 <= _chunks(work) < CHUNKS


def _resume_gives_the_uninterrupted_result(work: Path, reference: Path) -> None:
    resumed = subprocess.run([*CLI, *RUN, "--resume"], cwd=work, capture_output=True,
                             text=True, timeout=TIMEOUT)
    assert resumed.returncode == 0, resumed.stderr
    assert "finished chunks reused" in resumed.stdout, resumed.stdout
    assert sorted(p.name for p in (work / "results").iterdir()) == ["toy.h5"]
    _assert_same_data(work / "results" / "toy.h5", reference)


def _hung_up_twice(processes: Callable[..., Any], command: list[str], work: Path
                   ) -> tuple[subprocess.Popen[bytes], str]:
    """Start ``command`` in its own process group, hang the group up twice once
    chunks are on disk (the shell, then the kernel), wait: exit 129 asserted;
    the process and its stderr."""
    process = processes(subprocess.Popen(
        command, cwd=work, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        start_new_session=True, preexec_fn=_hang_up_default))
    _wait_for_chunks(process, work)
    os.killpg(process.pid, signal.SIGHUP)
    os.killpg(process.pid, signal.SIGHUP)
    _, stderr_bytes = process.communicate(timeout=TIMEOUT)
    stderr = stderr_bytes.decode()
    assert process.returncode == 129, stderr
    return process, stderr


@needs_worker_processes
@pytest.mark.parametrize("route", sorted(ROUTES))
def test_hang_up_mid_run_is_one_line_exit_129_and_resumes(
        tmp_path: Path, route: str, reference: Path, processes: Callable[..., Any]) -> None:
    """The hang-up reaches the run and its workers (the shell sends it to the job's
    process group, and the kernel again when the shell has exited: twice)."""
    (tmp_path / "case.yaml").write_text(CASE)
    process, stderr = _hung_up_twice(processes, [*ROUTES[route], *RUN], tmp_path)
    assert "Traceback" not in stderr, stderr
    assert _lines(stderr) == [f"hung up: {KEPT}"], stderr  # no worker's or loky's lines
    # the workers and the resource trackers go with the run (the workers poll
    # for their parent every 0.5 s; 20 s allows a loaded machine)
    deadline = time.monotonic() + 20.0
    while _group(process.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _group(process.pid), "processes of the run still running after it"
    _assert_kept_for_resume(tmp_path)
    _resume_gives_the_uninterrupted_result(tmp_path, reference)


@needs_worker_processes
@pytest.mark.cluster
def test_hang_up_on_a_local_dask_cluster_is_one_line(tmp_path: Path,
                                                     processes: Callable[..., Any]) -> None:
    """The cluster's nannies, workers and multiprocessing's resource tracker are
    in the run's process group too: they must not die of the hang-up (the
    tracker's relaunch printed a traceback per semaphore after the one line)."""
    pytest.importorskip("distributed")
    (tmp_path / "case.yaml").write_text(CASE)
    _, stderr = _hung_up_twice(processes, [*CONSOLE, *RUN, "--backend", "dask"], tmp_path)
    assert _lines(stderr) == [f"hung up: {KEPT}"], stderr
    _assert_kept_for_resume(tmp_path)


@needs_worker_processes
@pytest.mark.parametrize("route", sorted(ROUTES))
def test_hang_up_ignored_at_start_stays_ignored(
        tmp_path: Path, route: str, reference: Path, processes: Callable[..., Any]) -> None:
    """Under ``nohup`` (SIGHUP ignored when the run starts) the run finishes."""
    (tmp_path / "case.yaml").write_text(CASE)
    process = processes(subprocess.Popen(
        [*ROUTES[route], *RUN], cwd=tmp_path, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, start_new_session=True, preexec_fn=_hang_up_ignored))
    _wait_for_chunks(process, tmp_path)
    os.killpg(process.pid, signal.SIGHUP)
    stdout, stderr_bytes = process.communicate(timeout=TIMEOUT)
    stderr = stderr_bytes.decode()
    assert process.returncode == 0, stderr
    assert _lines(stderr) == [], stderr
    assert stdout.decode().count("\n") == 1, stdout  # the summary line
    assert sorted(p.name for p in (tmp_path / "results").iterdir()) == ["toy.h5"]
    _assert_same_data(tmp_path / "results" / "toy.h5", reference)


def _controlling_terminal(terminal: int) -> Callable[[], None]:
    """In the child: a session of its own whose controlling terminal is ``terminal``
    (as a login shell's job has), SIGHUP at its default action."""

    def start() -> None:
        _hang_up_default()
        os.setsid()
        fcntl.ioctl(terminal, termios.TIOCSCTTY, 0)

    return start


def _drain(terminal: int, stop: threading.Event) -> None:
    """Read the terminal's output until ``stop`` (a terminal nobody reads fills up
    and blocks its writers)."""
    while not stop.is_set():
        if select.select([terminal], [], [], 0.05)[0]:
            try:
                os.read(terminal, 65536)
            except OSError:  # EIO: the run has closed its side
                return


@pytest.mark.parametrize("route", sorted(ROUTES))
def test_hang_up_of_the_controlling_terminal_is_exit_129(
        tmp_path: Path, route: str, processes: Callable[..., Any]) -> None:
    """The run's terminal closes: the kernel sends SIGHUP to the run (its
    session's leader here), and every write to the terminal fails with EIO, the
    one line's and the progress bar's.  Still exit 129 (not an uncaught error's
    1, nor 2 for an OSError of the bar, nor Python's 120 for a stream it cannot
    flush at exit), the checkpoint kept."""
    (tmp_path / "case.yaml").write_text(CASE)
    master, terminal = os.openpty()
    stop = threading.Event()
    reader = threading.Thread(target=_drain, args=(master, stop), daemon=True)
    reader.start()
    try:
        process = processes(subprocess.Popen(
            [*ROUTES[route], *RUN], cwd=tmp_path, stdin=terminal, stdout=terminal,
            stderr=terminal, preexec_fn=_controlling_terminal(terminal)))
        _wait_for_chunks(process, tmp_path)
    finally:
        stop.set()
        reader.join()
        os.close(terminal)
        os.close(master)  # the last of the terminal's master side: it hangs up
    process.wait(timeout=TIMEOUT)
    assert process.returncode == 129
    _assert_kept_for_resume(tmp_path)


@pytest.mark.parametrize("stderr", ["broken-pipe", "closed"])
@pytest.mark.parametrize("route", sorted(ROUTES))
def test_hang_up_where_stderr_cannot_be_written_is_still_exit_129(
        tmp_path: Path, route: str, stderr: str, processes: Callable[..., Any]) -> None:
    """The one line cannot be written: stderr is a pipe whose reader has gone
    (EPIPE), or there is no stderr at all.  Still exit 129, the checkpoint kept."""
    (tmp_path / "case.yaml").write_text(CASE)
    read_end, write_end = os.pipe()
    os.close(read_end)

    def start() -> None:
        _hang_up_default()
        if stderr == "closed":
            os.close(2)

    try:
        process = processes(subprocess.Popen(
            [*ROUTES[route], *RUN], cwd=tmp_path, stdout=subprocess.DEVNULL,
            stderr=write_end, start_new_session=True, preexec_fn=start))
    finally:
        os.close(write_end)
    _wait_for_chunks(process, tmp_path)
    os.killpg(process.pid, signal.SIGHUP)
    process.wait(timeout=TIMEOUT)
    assert process.returncode == 129
    _assert_kept_for_resume(tmp_path)


# --------------------------------------------------------------------------
# In process: which disposition the run replaces, and what it restores
# --------------------------------------------------------------------------


def _custom_handler(signum: int, frame: object) -> None:
    """An embedding program's own handler."""


@pytest.mark.parametrize("before", [signal.SIG_DFL, signal.SIG_IGN, _custom_handler],
                         ids=["default", "ignored", "program's handler"])
def test_only_a_default_hang_up_is_taken_over_and_it_is_restored(before: Any) -> None:
    seen: list[Any] = []
    previous = signal.signal(signal.SIGHUP, before)
    try:
        assert cli_run.guard(lambda: seen.append(signal.getsignal(signal.SIGHUP)) or 0) == 0
        after = signal.getsignal(signal.SIGHUP)
    finally:
        signal.signal(signal.SIGHUP, previous)
    assert after is before
    if before is signal.SIG_DFL:
        assert callable(seen[0]), seen
    else:
        assert seen == [before]


def test_hang_up_in_process_is_the_stage_line_and_129(capfd: pytest.CaptureFixture[str]
                                                       ) -> None:
    stage = cli_run.Stage()
    stage.kept = "what was kept"

    def body() -> int:
        # without a handler of the run's the signal would end the test process
        if not callable(signal.getsignal(signal.SIGHUP)):
            raise AssertionError("SIGHUP is not handled by the run")
        os.kill(os.getpid(), signal.SIGHUP)
        deadline = time.monotonic() + TIMEOUT
        while time.monotonic() < deadline:  # the handler raises here
            time.sleep(0.01)
        return 0

    previous = signal.signal(signal.SIGHUP, signal.SIG_DFL)
    try:
        code = cli_run.guard(body, stage)
    finally:
        signal.signal(signal.SIGHUP, previous)
    assert code == 129 == cli_run.EXIT_HUNG_UP
    assert capfd.readouterr().err == "hung up: what was kept\n"


def test_workers_start_with_hang_up_blocked_while_the_run_handles_it() -> None:
    """The pool's workers inherit the signal mask: a hang-up sent to the whole
    process group is then the run's alone to handle, as Ctrl-C is."""
    from stabmap.sweep.engine import _workers_without_sigint

    masks: list[set[int]] = []
    previous = signal.signal(signal.SIGHUP, signal.SIG_DFL)
    try:
        for handled in (False, True):
            with contextlib.ExitStack() as stack:
                if handled:
                    stack.enter_context(cli_run._signals_as_interrupts())
                stack.enter_context(_workers_without_sigint())
                masks.append(signal.pthread_sigmask(signal.SIG_BLOCK, set()))
    finally:
        signal.signal(signal.SIGHUP, previous)
    assert signal.SIGINT in masks[0] and signal.SIGHUP not in masks[0]
    assert {signal.SIGINT, signal.SIGHUP} <= masks[1]
    assert signal.SIGHUP not in signal.pthread_sigmask(signal.SIG_BLOCK, set())


@needs_worker_processes
@pytest.mark.parametrize("route", sorted(ROUTES))
@pytest.mark.parametrize("closed", [1, 2])
def test_a_run_with_a_closed_stream_and_worker_processes_finishes(tmp_path: Path, route: str,
                                                                  closed: int) -> None:
    """``stabmap run case --jobs 2 2>&-`` with worker processes (a cron job):
    Python's sys.stderr is None, and loky flushes it as it starts a worker,
    so the run ended as an internal error (exit 1) before its first chunk."""
    (tmp_path / "case.yaml").write_text(CASE.replace("delay: 0.25", "delay: 0.0"))

    def close() -> None:
        _hang_up_default()
        os.close(closed)

    done = subprocess.run(ROUTES[route] + RUN, cwd=tmp_path, capture_output=True, text=True,
                          timeout=TIMEOUT, preexec_fn=close)  # noqa: PLW1509
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in (tmp_path / "results").iterdir()) == ["toy.h5"]


def test_a_file_that_took_a_closed_streams_number_is_left_alone(tmp_path: Path) -> None:
    """A program started with stderr closed opens its log, which gets descriptor
    2, then starts stabmap's command: /dev/null must not be put over the log;
    sys.stderr then writes to a /dev/null of its own."""
    program = ("import os, sys\n"
               "log = open('audit.log', 'w', buffering=1)\n"
               "assert log.fileno() == 2 and sys.stderr is None\n"
               "from stabmap.cli_run import reopen_closed_streams\n"
               "reopen_closed_streams()\n"
               "sys.stderr.write('lost\\n')\n"
               "log.write('after\\n')\n"
               "print(os.readlink('/proc/self/fd/2'), sys.stderr.name)\n")
    done = subprocess.run([sys.executable, "-c", program], cwd=tmp_path, capture_output=True,
                          text=True, timeout=TIMEOUT, preexec_fn=lambda: os.close(2))  # noqa: PLW1509
    assert done.returncode == 0, done.stdout
    assert done.stdout.split() == [str(tmp_path / "audit.log"), os.devnull]
    assert (tmp_path / "audit.log").read_text() == "after\n"
