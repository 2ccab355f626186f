"""Hostile I/O (issue 10): figures, checkpoint folders, signals, orphaned
workers, long names, damaged results and a hostile environment.

Each test is a case the hostile trial found: a finished computation turned
into exit 1 by its figure, a file the figure wrote over, a folder deleted that
stabmap never wrote, workers left running after their run was killed, a
traceback where one line was promised.  In-process through typer's CliRunner
unless the case needs a real process (signals, orphaned workers, a FIFO).
"""

from __future__ import annotations

import errno
import fcntl
import io
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner, Result

from stabmap.case import NAME_MAX_BYTES
from stabmap.cli import PROGRESS_PREFIX, app
from stabmap.sweep.checkpoint import partial_directory
from tests import toy_model
from tests.processes import PARENT, alive, live_processes, needs_worker_processes
from tests.toy_model import CLI

CASE = """\
model: toy
analysis: map
parameters: {b: 2.0}
sweep:
  a: {start: 1, stop: 10, num: 10}
  count: {values: [1, 2]}
output: {file: results/toy.h5}
"""
PNG = b"\x89PNG\r\n\x1a\n"
DEAD_PID = 2**31 - 2  # above any pid_max: os.kill gives ProcessLookupError
TIMEOUT = 60.0  # per subprocess: a hang is a failure, not a wait


def invoke(*args: str) -> Result:
    return CliRunner().invoke(app, list(args))


def _lines(text: str) -> list[str]:
    """The messages on stderr: without a terminal a run also logs its progress
    there, on lines of their own that start with ``progress: ``."""
    return [line for line in text.splitlines()
            if line.strip() and not line.startswith(PROGRESS_PREFIX)]


def _one_line(result: Result, code: int, *fragments: str) -> str:
    """The command exited ``code`` with one line on stderr holding ``fragments``."""
    assert result.exit_code == code, (result.exit_code, result.output)
    lines = _lines(result.stderr)
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr and "internal error" not in result.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    return lines[0]


def _listing(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() else b"<dir>")
            for p in sorted(root.rglob("*"))}


@pytest.fixture
def work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "case.yaml").write_text(CASE)
    return tmp_path


def _case(work: Path, text: str = CASE, name: str = "case.yaml") -> str:
    (work / name).write_text(text)
    return name


# --------------------------------------------------------------------------
# A. A figure failure never turns a finished computation into exit 1
# --------------------------------------------------------------------------


def _raising_plot(error: BaseException):
    def plot(result, path):
        Path(path).write_bytes(b"half a figure")  # as a killed savefig leaves it
        raise error
    return plot


@pytest.mark.parametrize("error, cause", [
    (ValueError("the axes are not what this diagram expects"), "ValueError: the axes"),
    (OSError(errno.ENOSPC, "No space left on device", "results/toy.png"),
     "No space left on device"),
])
def test_figure_failure_keeps_the_result_exit_4(work: Path, monkeypatch: pytest.MonkeyPatch,
                                               error: BaseException, cause: str) -> None:
    monkeypatch.setattr(toy_model, "plot", _raising_plot(error))
    result = invoke("run", "case.yaml", "--jobs", "1")
    _one_line(result, 4, "figure results/toy.png not drawn", cause,
              "the result results/toy.h5 is complete", "`stabmap plot results/toy.h5`")
    assert result.stdout.startswith("case: 20 points, 0 failed")
    assert result.stdout.strip().endswith("results/toy.h5")  # no figure claimed
    # the result stands, published; the checkpoint is gone; no temporary left
    assert sorted(p.name for p in (work / "results").iterdir()) == ["toy.h5"]
    monkeypatch.undo()
    monkeypatch.chdir(work)
    with toy_model.registered():
        assert invoke("plot", "results/toy.h5").exit_code == 0  # the advice works
    assert (work / "results" / "toy.png").read_bytes()[:8] == PNG


def test_interrupt_during_plotting_says_stabmap_plot(work: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(toy_model, "plot", _raising_plot(KeyboardInterrupt()))
    result = invoke("run", "case.yaml", "--jobs", "1")
    line = _one_line(result, 130, "interrupted", "results/toy.h5 is complete",
                     "stabmap plot results/toy.h5")
    assert "--resume" not in line
    assert sorted(p.name for p in (work / "results").iterdir()) == ["toy.h5"]


def test_killed_figure_write_is_cleaned_by_the_next_write(work: Path) -> None:
    assert invoke("run", "case.yaml", "--no-plot").exit_code == 0
    stale = work / "results" / f".toy.{DEAD_PID}.tmp.png"  # a killed writer's
    stale.write_bytes(b"half a figure")
    live = work / "results" / f".toy.{os.getppid()}.tmp.png"  # a live writer's
    live.write_bytes(b"being written")
    assert invoke("plot", "results/toy.h5").exit_code == 0
    assert not stale.exists() and live.exists()


# --------------------------------------------------------------------------
# B. The figure never writes onto a file that is not a figure stabmap made
# --------------------------------------------------------------------------


def _result(work: Path) -> Path:
    assert invoke("run", "case.yaml", "--no-plot").exit_code == 0
    return work / "results" / "toy.h5"


@pytest.mark.parametrize("figure, fragment", [
    ("results/other.h5", "expected a path ending in .png, .pdf, .svg"),
    ("mycase2.yaml", "expected a path ending in .png, .pdf, .svg"),
    ("results/figure.jpg", "expected a path ending in .png, .pdf, .svg"),
])
def test_run_figure_suffix_refused_in_validation(work: Path, figure: str,
                                                 fragment: str) -> None:
    (work / "results").mkdir()
    (work / "results" / "other.h5").write_bytes(b"another case's 2 MB result")
    (work / "mycase2.yaml").write_text("model: toy\n")
    _case(work, CASE.replace("output: {file: results/toy.h5}",
                             f"output: {{file: results/toy.h5, figure: {figure}}}"))
    before = _listing(work)
    for command in ("validate", "run"):
        _one_line(invoke(command, "case.yaml"), 2, "output.figure", fragment)
        assert _listing(work) == before


@pytest.mark.parametrize("content", [b"<hdf5 result renamed .png>", PNG + b"not ours",
                                     b"notes"])
def test_run_never_writes_the_figure_onto_a_foreign_file(work: Path, content: bytes) -> None:
    (work / "results").mkdir()
    foreign = work / "results" / "toy.png"
    foreign.write_bytes(content)
    before = _listing(work)
    for flags in ([], ["--overwrite"]):
        _one_line(invoke("run", "case.yaml", *flags), 2, "results/toy.png",
                  "not a figure stabmap made")
        assert _listing(work) == before  # nothing computed, nothing touched


def test_run_replaces_its_own_figure_only_with_overwrite(work: Path) -> None:
    assert invoke("run", "case.yaml").exit_code == 0
    (work / "results" / "toy.h5").unlink()  # the figure alone is left
    figure = (work / "results" / "toy.png").read_bytes()
    _one_line(invoke("run", "case.yaml"), 2, "results/toy.png: exists",
              "expected --overwrite")
    assert (work / "results" / "toy.png").read_bytes() == figure
    assert not (work / "results" / "toy.h5").exists()
    assert invoke("run", "case.yaml", "--overwrite").exit_code == 0


@pytest.mark.parametrize("name, content", [
    ("result.h5", None), ("case.yaml", None), ("notes.txt", b"notes"),
    ("fake.png", b"plain text named .png"), ("data.pdf", b"%PDF-1.4 a report of mine"),
])
def test_plot_output_never_replaces_a_foreign_file(work: Path, name: str,
                                                   content: bytes | None) -> None:
    result_file = _result(work)
    if name == "result.h5":
        (work / name).write_bytes(result_file.read_bytes())
    elif content is not None:
        (work / name).write_bytes(content)
    before = _listing(work)
    for flags in ([], ["--overwrite"]):
        result = invoke("plot", "results/toy.h5", "-o", name, *flags)
        assert result.exit_code == 2, result.output
        assert len(_lines(result.stderr)) == 1 and "Traceback" not in result.stderr
        assert _listing(work) == before


def test_plot_replaces_a_figure_only_with_overwrite(work: Path) -> None:
    _result(work)
    assert invoke("plot", "results/toy.h5").exit_code == 0
    _one_line(invoke("plot", "results/toy.h5"), 2, "results/toy.png: exists",
              "expected --overwrite")
    assert invoke("plot", "results/toy.h5", "--overwrite").exit_code == 0


@pytest.mark.parametrize("suffix, magic", [(".png", PNG), (".pdf", b"%PDF-"),
                                           (".svg", b"<?xml")])
def test_figure_format_follows_the_suffix(work: Path, suffix: str, magic: bytes) -> None:
    _result(work)
    target = work / f"figure{suffix}"
    assert invoke("plot", "results/toy.h5", "-o", target.name).exit_code == 0
    assert target.read_bytes()[:len(magic)] == magic
    assert invoke("plot", "results/toy.h5", "-o", target.name, "--overwrite").exit_code == 0
    _case(work, CASE.replace("output: {file: results/toy.h5}",
                             f"output: {{file: results/b.h5, figure: results/b{suffix}}}"),
          "b.yaml")
    assert invoke("run", "b.yaml").exit_code == 0
    assert (work / "results" / f"b{suffix}").read_bytes()[:len(magic)] == magic
    assert sorted(p.name for p in work.glob("**/.*tmp*")) == []


def test_plot_output_unknown_suffix_and_directory(work: Path) -> None:
    _result(work)
    (work / "figures").mkdir()
    _one_line(invoke("plot", "results/toy.h5", "-o", "figures"), 2, "figures",
              "is a directory")
    _one_line(invoke("plot", "results/toy.h5", "-o", "figure.jpg"), 2,
              "expected a figure path ending in .png, .pdf, .svg")
    assert sorted(p.name for p in work.iterdir()) == ["case.yaml", "figures", "results"]


# --------------------------------------------------------------------------
# C. Only what stabmap provably wrote is ever deleted from a checkpoint folder
# --------------------------------------------------------------------------


def _interrupted(work: Path) -> Path:
    """A checkpoint as a killed run leaves it (4 of 7 chunks)."""
    from stabmap.case import load_case
    from stabmap.sweep.engine import Engine

    case = load_case("case.yaml")
    Engine(case, jobs=1, chunk_size=3).run(case.output_file)
    partial = partial_directory(case.output_file)
    for chunk in sorted(partial.glob("chunk_*.npz"))[4:]:
        chunk.unlink()
    return partial


@pytest.mark.parametrize("flags", [[], ["--overwrite"], ["--resume"]])
def test_chunks_without_manifest_are_never_deleted(work: Path, flags: list[str]) -> None:
    partial = _interrupted(work)
    (partial / "manifest.json").unlink()
    before = _listing(work)
    _one_line(invoke("run", "case.yaml", "--chunk-size", "3", *flags), 2, str(partial),
              "no manifest.json")
    assert _listing(work) == before


@pytest.mark.parametrize("flags", [[], ["--overwrite"]])
def test_user_folder_named_like_a_checkpoint_is_never_deleted(work: Path,
                                                              flags: list[str]) -> None:
    folder = work / "results" / "toy.h5.partial"
    folder.mkdir(parents=True)
    (folder / "notes.txt").write_text("my notes")
    before = _listing(work)
    _one_line(invoke("run", "case.yaml", *flags), 2, "holds files stabmap did not write",
              "notes.txt")
    assert _listing(work) == before


def test_foreign_file_in_a_real_checkpoint_is_kept(work: Path) -> None:
    partial = _interrupted(work)
    (partial / "notes.txt").write_text("my notes")
    before = _listing(work)
    for flags in (["--resume"], ["--overwrite"]):
        _one_line(invoke("run", "case.yaml", "--chunk-size", "3", *flags), 2, "notes.txt")
        assert _listing(work) == before


@pytest.mark.parametrize("entry", ["chunk_-00001.npz", "chunk_000002.npz/"])
def test_checkpoint_entries_stabmap_never_writes_refused(work: Path, entry: str) -> None:
    partial = _interrupted(work)
    if entry.endswith("/"):
        (partial / "chunk_000002.npz").unlink()
        (partial / "chunk_000002.npz").mkdir()
    else:
        (partial / entry).write_bytes((partial / "chunk_000001.npz").read_bytes())
    before = _listing(work)
    _one_line(invoke("run", "case.yaml", "--chunk-size", "3", "--resume"), 2,
              entry.rstrip("/"), "stabmap did not write")
    assert _listing(work) == before


def test_published_result_removes_only_the_checkpoint(work: Path) -> None:
    partial = _interrupted(work)
    (partial / f".chunk_000005.{DEAD_PID}.tmp").write_bytes(b"killed mid-write")
    result = invoke("run", "case.yaml", "--chunk-size", "3", "--resume", "--no-plot")
    assert result.exit_code == 0, result.output
    assert not partial.exists()


# --------------------------------------------------------------------------
# D, E. Signals: workers die with their run; SIGTERM is handled like Ctrl-C
# --------------------------------------------------------------------------

SLOW = CASE.replace("num: 10}", "num: 40}").replace(
    "output: {file: results/toy.h5}", "solver: {delay: 0.25}\noutput: {file: results/toy.h5}")


def _children(pid: int) -> set[int]:
    """Live processes whose parent is ``pid``."""
    return live_processes(PARENT, pid)


def _start_slow_run(work: Path) -> subprocess.Popen[str]:
    (work / "slow.yaml").write_text(SLOW)
    process = subprocess.Popen([*CLI, "run", "slow.yaml", "--jobs", "2", "--chunk-size",
                                "1", "--no-plot"], cwd=work, text=True,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               start_new_session=True)
    deadline = time.monotonic() + TIMEOUT
    partial = work / "results" / "toy.h5.partial"
    while len(list(partial.glob("chunk_*.npz"))) < 2:  # workers running
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, "the run never started its chunks"
        time.sleep(0.05)
    return process


def _kill_all(process: subprocess.Popen[str], pids: set[int]) -> None:
    """Clean-up: whatever the test left, by pid (only our own processes)."""
    for pid in pids | {process.pid}:
        if alive(pid):
            os.kill(pid, signal.SIGKILL)
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    process.communicate(timeout=TIMEOUT)


@needs_worker_processes
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGTERM])
def test_workers_exit_when_only_the_run_is_killed(work: Path, signum: int) -> None:
    process = _start_slow_run(work)
    workers: set[int] = set()
    try:
        workers = _children(process.pid)
        assert workers, "no worker processes found"
        descendants = set(workers)
        for worker in workers:
            descendants |= _children(worker)
        os.kill(process.pid, signum)  # the run only, as the OOM killer does
        process.wait(timeout=TIMEOUT)
        # every worker (and the resource tracker, through its pipe) must go:
        # PARENT_POLL_SECONDS is 0.5 s; 20 s allows a loaded machine
        deadline = time.monotonic() + 20.0
        while any(alive(pid) for pid in descendants) and time.monotonic() < deadline:
            time.sleep(0.1)
        left = {pid for pid in descendants if alive(pid)}
        assert not left, f"processes still running after their run died: {left}"
    finally:
        _kill_all(process, workers)


@needs_worker_processes
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigterm_is_handled_like_ctrl_c(work: Path) -> None:
    process = _start_slow_run(work)
    workers: set[int] = set()
    try:
        workers = _children(process.pid)
        process.send_signal(signal.SIGTERM)
        stdout, stderr = process.communicate(timeout=TIMEOUT)
        assert process.returncode == 143, stderr
        lines = _lines(stderr)
        assert len(lines) == 1, stderr  # no loky leaked-semaphore warnings
        assert lines[0].startswith("terminated: the finished chunks are kept in "
                                   "results/toy.h5.partial; rerun with --resume"), stderr
        names = sorted(p.name for p in (work / "results").iterdir())
        assert names == ["toy.h5.partial"], names  # no .lock, no .h5.PID.tmp
        assert not list((work / "results" / "toy.h5.partial").glob(".*tmp"))
    finally:
        _kill_all(process, workers)
    resumed = subprocess.run([*CLI, "run", "slow.yaml", "--resume", "--no-plot",
                              "--chunk-size", "1"],
                             cwd=work, capture_output=True, text=True, timeout=TIMEOUT)
    assert resumed.returncode == 0, resumed.stderr
    assert "finished chunks reused" in resumed.stdout


@needs_worker_processes
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("delay", [0.0, 0.1, 0.2, 0.35, 0.6])
def test_ctrl_c_during_worker_start_up_is_one_line(work: Path, delay: float) -> None:
    """Ctrl-C reaches the whole process group; workers still starting their
    interpreter printed a KeyboardInterrupt traceback each (39 lines)."""
    (work / "slow.yaml").write_text(SLOW)
    process = subprocess.Popen([*CLI, "run", "slow.yaml", "--jobs", "2", "--chunk-size",
                                "1", "--no-plot"], cwd=work, text=True,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               start_new_session=True)
    try:
        manifest = work / "results" / "toy.h5.partial" / "manifest.json"
        deadline = time.monotonic() + TIMEOUT
        while not manifest.exists():  # the pool starts right after it is written
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.002)
        time.sleep(delay)
        os.killpg(process.pid, signal.SIGINT)  # what the terminal does on Ctrl-C
        _, stderr = process.communicate(timeout=TIMEOUT)
        assert process.returncode == 130, stderr
        assert _lines(stderr) == ["interrupted: the finished chunks are kept in "
                                  "results/toy.h5.partial; rerun with --resume"], stderr
    finally:
        _kill_all(process, set())


# Prepended to the CLI script: at one chosen call of the pool's start-up the run
# is sent Ctrl-C as the terminal sends it (to the process group; or SIGTERM to
# the run, as `kill` does; or SIGHUP twice to the process group, as the shell
# and then the kernel send it when the terminal closes) and its main thread is
# given 0.2 s to handle it there.  STABMAP_TEST_CTRL_C_AT is
# MODULE:FUNCTION:before|after:CALLER_FILE (only calls from that file; empty:
# any).  The file ctrl-c-sent says the hook fired: an internal of joblib that
# moved fails the test instead of passing it without its signal.
CTRL_C_HOOK = """
import importlib, os, signal, sys, threading, time
_module, _name, _when, _caller = os.environ["STABMAP_TEST_CTRL_C_AT"].split(":")
_signal = os.environ.get("STABMAP_TEST_SIGNAL")
_owner = importlib.import_module(_module)
*_path, _attribute = _name.split(".")
for _part in _path:
    _owner = getattr(_owner, _part)
_original = getattr(_owner, _attribute)
_sent = []

def _ctrl_c():
    if not _sent:
        _sent.append(True)
        open("ctrl-c-sent", "w").close()
        if _signal == "SIGTERM":
            os.kill(os.getpid(), signal.SIGTERM)
        elif _signal == "SIGHUP":
            os.killpg(os.getpgrp(), signal.SIGHUP)
            os.killpg(os.getpgrp(), signal.SIGHUP)
        else:
            os.killpg(os.getpgrp(), signal.SIGINT)
        time.sleep(0.2)

def _wrapped(*args, **kwargs):
    if _caller and not sys._getframe(1).f_code.co_filename.endswith(_caller):
        return _original(*args, **kwargs)
    if _when == "before":
        _ctrl_c()
    result = _original(*args, **kwargs)
    if _when == "after":
        _ctrl_c()
    return result

setattr(_owner, _attribute, _wrapped)
# a library's thread that does not block SIGINT (OpenBLAS starts some at
# import): the kernel hands it the signal the start-up blocks in the main thread
threading.Thread(target=threading.Event().wait, daemon=True).start()
"""


@needs_worker_processes
@pytest.mark.parametrize("moment", [
    # loky's own traceback (UnboundLocalError: parent_r) before the fix
    "os:pipe:before:popen_loky_posix.py",
    # held until the start-up ends, the stop drops tasks still queued for
    # workers still starting: loky's manager thread dies with KeyError
    "joblib._parallel_backends:LokyBackend.submit:after:",
    # joblib's UserWarning "4 tasks ... have been cancelled" before the fix
    "joblib.parallel:Parallel.__call__:after:",
    "joblib.parallel:Parallel._retrieve:before:",
    "os:pipe:before:resource_tracker.py",
], ids=["spawning-a-worker", "first-task-submitted", "pool-started", "first-result-awaited",
        "tracker-starting"])
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP],
                         ids=["ctrl-c", "sigterm", "sighup"])
def test_ctrl_c_at_each_moment_of_the_pool_start_up_is_one_line(work: Path, moment: str,
                                                                signum: int) -> None:
    """The timing test above, made exact: Ctrl-C (SIGTERM, SIGHUP) at a chosen call
    of the pool's start-up.  Blocking SIGINT in the main thread keeps it from
    the workers, not from the run: another thread receives it and Python
    raises it in the main thread wherever that is (under load a joblib warning
    or a loky traceback after the one line, 2 runs of 90 of the test above)."""
    (work / "slow.yaml").write_text(SLOW)
    process = subprocess.Popen([sys.executable, "-c", CTRL_C_HOOK + CLI[-1], "run",
                                "slow.yaml", "--jobs", "2", "--chunk-size", "1", "--no-plot"],
                               cwd=work, text=True, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, start_new_session=True,
                               env={**os.environ, "STABMAP_TEST_CTRL_C_AT": moment,
                                    "STABMAP_TEST_SIGNAL": signal.Signals(signum).name},
                               # SIGHUP at its default action, as in a terminal,
                               # even where the tests run under nohup
                               preexec_fn=lambda: signal.signal(signal.SIGHUP, signal.SIG_DFL))
    try:
        _, stderr = process.communicate(timeout=TIMEOUT)
        assert (work / "ctrl-c-sent").exists(), stderr  # the hook fired
        code, word = {signal.SIGINT: (130, "interrupted"), signal.SIGTERM: (143, "terminated"),
                      signal.SIGHUP: (129, "hung up")}[signum]
        assert process.returncode == code, stderr
        assert _lines(stderr) == [f"{word}: the finished chunks are kept in "
                                  "results/toy.h5.partial; rerun with --resume"], stderr
        assert (work / "results" / "toy.h5.partial" / "manifest.json").exists()
    finally:
        _kill_all(process, set())


# --------------------------------------------------------------------------
# F. Names and paths: refused in validation when a derived name cannot exist
# --------------------------------------------------------------------------


@pytest.mark.parametrize("length", [243, 300, 5000])
def test_long_name_refused_in_validation(work: Path, length: int) -> None:
    _case(work, f"name: {'n' * length}\n" + CASE.replace("output: {file: results/toy.h5}\n",
                                                          ""))
    for command in ("validate", "run"):
        _one_line(invoke(command, "case.yaml"), 2, "case.yaml:1: name:", "expected at most")
        assert sorted(p.name for p in work.iterdir()) == ["case.yaml"]


def test_longest_accepted_name_runs(work: Path) -> None:
    # 235 + ".png" = 239 bytes: the longest a figure name may be (its temporary
    # adds 16 to reach the 255-byte limit)
    if os.pathconf(work, "PC_NAME_MAX") < NAME_MAX_BYTES:  # eCryptfs: 143
        pytest.skip(f"this file system's names are shorter than {NAME_MAX_BYTES} bytes")
    _case(work, f"name: {'n' * 235}\n" + CASE.replace("output: {file: results/toy.h5}\n",
                                                      ""))
    result = invoke("run", "case.yaml", "--jobs", "1")
    assert result.exit_code == 0, result.output


def test_name_too_long_for_this_file_system_is_one_line(
        work: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # a file system with 143-byte names (eCryptfs) under a name the case
    # validation accepts (it allows 255): refused by the first file created
    import builtins

    real_open, real_mkdir = builtins.open, Path.mkdir

    def short_names(path: object) -> None:
        if any(len(os.fsencode(part)) > 143 for part in Path(os.fspath(path)).parts):
            raise OSError(errno.ENAMETOOLONG, "File name too long", os.fspath(path))

    def open_short(file, *args, **kwargs):  # noqa: ANN001, ANN202 - open's
        if isinstance(file, (str, os.PathLike)):
            short_names(file)
        return real_open(file, *args, **kwargs)

    def mkdir_short(self, *args, **kwargs):  # noqa: ANN001, ANN202 - Path.mkdir's
        short_names(self)
        return real_mkdir(self, *args, **kwargs)

    _case(work, f"name: {'n' * 200}\n" + CASE.replace("output: {file: results/toy.h5}\n", ""))
    monkeypatch.setattr(builtins, "open", open_short)
    monkeypatch.setattr(Path, "mkdir", mkdir_short)
    result = invoke("run", "case.yaml", "--jobs", "1")
    monkeypatch.undo()
    _one_line(result, 2, "File name too long", "nothing was written")
    assert sorted(p.name for p in work.rglob("*")) in (["case.yaml"],
                                                      ["case.yaml", "results"])


@pytest.mark.parametrize("path", ["results/" + "x" * 240 + ".h5",
                                  "/".join(["d" * 200] * 21) + "/x.h5",
                                  "results/" + "x" * 5000 + ".h5"])
def test_long_output_path_refused_in_validation(work: Path, path: str) -> None:
    _case(work, CASE.replace("results/toy.h5", path))
    for command in ("validate", "run"):
        _one_line(invoke(command, "case.yaml"), 2, "output.file", "expected at most")
    assert sorted(p.name for p in work.iterdir()) == ["case.yaml"]
    _case(work, CASE)
    _one_line(invoke("run", "case.yaml", "-o", path), 2, "--output", "expected at most")


@pytest.mark.parametrize("key", ["file", "figure"])
def test_control_characters_in_output_paths_refused(work: Path, key: str) -> None:
    suffix = "h5" if key == "file" else "png"
    _case(work, CASE.replace("output: {file: results/toy.h5}",
                             f'output: {{{key}: "results/to\\nx.{suffix}"}}'))
    _one_line(invoke("validate", "case.yaml"), 2, f"output.{key}", "control character")
    _case(work, CASE)
    _one_line(invoke("run", "case.yaml", "-o", "results/a\nb.h5"), 2, "control character")
    assert sorted(p.name for p in work.iterdir()) == ["case.yaml"]


# --------------------------------------------------------------------------
# G. Damaged results, a hostile environment: one line, exit 2, nothing lost
# --------------------------------------------------------------------------


def _damaged(work: Path, kind: str) -> Path:
    source = _result(work)
    target = work / f"{kind}.h5"
    target.write_bytes(source.read_bytes())
    if kind == "no_datasets":
        with h5py.File(target, "a") as handle:
            for name in list(handle):
                del handle[name]
    elif kind == "no_status":
        with h5py.File(target, "a") as handle:
            del handle["status"]
    elif kind == "no_axis":
        with h5py.File(target, "a") as handle:
            del handle["count"]
    elif kind in ("normalised_not_json", "normalised_list"):
        with h5py.File(target, "a") as handle:
            handle.attrs["case_normalised"] = ("{not json" if kind == "normalised_not_json"
                                               else "[1, 2, 3]")
    return target


DAMAGE = ["no_datasets", "no_status", "no_axis", "normalised_not_json", "normalised_list"]


@pytest.mark.parametrize("kind", DAMAGE)
def test_damaged_result_one_line_exit_2(work: Path, kind: str) -> None:
    damaged = _damaged(work, kind)
    for args in (["inspect", damaged.name], ["plot", damaged.name, "-o", "x.png"],
                 ["compare", damaged.name, "results/toy.h5"],
                 ["compare", "results/toy.h5", damaged.name]):
        _one_line(invoke(*args), 2, damaged.name, "expected")
    assert not (work / "x.png").exists()


def test_inverted_bytes_never_give_a_traceback(work: Path) -> None:
    source = _result(work).read_bytes()
    size = len(source)
    for offset in range(0, size - 2000, max(1, (size - 2000) // 12)):
        damaged = bytearray(source)
        damaged[offset:offset + 2000] = bytes(255 - b for b in damaged[offset:offset + 2000])
        (work / "damaged.h5").write_bytes(bytes(damaged))
        for args in (["inspect", "damaged.h5"], ["compare", "damaged.h5", "results/toy.h5"]):
            result = invoke(*args)
            # a flip inside data still reads (compare then reports the values)
            assert result.exit_code in (0, 1, 2), (offset, result.output)
            assert "Traceback" not in result.stderr, (offset, result.stderr)
            assert "internal error" not in result.stderr, (offset, result.stderr)
            assert len(_lines(result.stderr)) <= 1, (offset, result.stderr)


def test_directory_and_fifo_as_result(work: Path) -> None:
    _result(work)
    (work / "folder.h5").mkdir()
    for args in (["inspect", "folder.h5"], ["plot", "folder.h5", "-o", "x.png"],
                 ["compare", "folder.h5", "results/toy.h5"]):
        _one_line(invoke(*args), 2, "folder.h5", "a directory")
    os.mkfifo(work / "pipe.h5")
    for args in (["inspect", "pipe.h5"], ["plot", "pipe.h5", "-o", "x.png"],
                 ["compare", "results/toy.h5", "pipe.h5"]):
        # a subprocess: a regression would block in open() forever
        process = subprocess.run([*CLI, *args], cwd=work, capture_output=True, text=True,
                                 timeout=TIMEOUT)
        assert process.returncode == 2, process.stderr
        assert _lines(process.stderr) == ["error: pipe.h5: cannot open as HDF5 (not a "
                                          "regular file: a FIFO, socket or device); "
                                          "expected a stabmap HDF5 result file"]


def test_results_existing_as_a_regular_file(work: Path) -> None:
    (work / "results").write_text("not a folder")
    before = _listing(work)
    _one_line(invoke("run", "case.yaml"), 2, "results exists and is not a directory")
    assert _listing(work) == before


def test_read_only_output_directory(work: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import builtins

    real_open = builtins.open

    def denied(file, *args, **kwargs):  # tests run as root: chmod would not stop it
        if str(file).endswith(".lock"):
            raise PermissionError(errno.EACCES, "Permission denied", str(file))
        return real_open(file, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", denied)
    _one_line(invoke("run", "case.yaml"), 2, "results/.toy.h5.lock: Permission denied")


def _disk_full(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


def test_disk_full_at_the_checkpoint(work: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import stabmap.sweep.checkpoint as checkpoint

    opened = [0]

    class FillsUp(io.FileIO):
        """The third chunk's file: half its bytes written, then the disk is full."""

        def write(self, data):  # noqa: ANN001, ANN202 - io.FileIO's
            super().write(bytes(data)[: len(data) // 2])
            _disk_full()

    def open_chunk(path, mode="r", *args, **kwargs):  # noqa: ANN001, ANN202 - open's
        if ".chunk_" in str(path) and "w" in mode:
            opened[0] += 1
            if opened[0] == 3:
                return FillsUp(path, "wb")
        return open(path, mode, *args, **kwargs)

    monkeypatch.setattr(checkpoint, "open", open_chunk, raising=False)
    result = invoke("run", "case.yaml", "--jobs", "1", "--chunk-size", "3")
    _one_line(result, 2, "No space left on device",
              "the finished chunks are kept in results/toy.h5.partial; rerun with --resume")
    partial = work / "results" / "toy.h5.partial"
    assert sorted(p.name for p in partial.iterdir()) == [
        "chunk_000000.npz", "chunk_000001.npz", "manifest.json"]  # no .chunk_*.tmp
    monkeypatch.undo()
    monkeypatch.chdir(work)
    with toy_model.registered():
        result = invoke("run", "case.yaml", "--jobs", "1", "--chunk-size", "3", "--resume")
    assert result.exit_code == 0, result.output
    assert "2 finished chunks reused" in result.stdout


def test_disk_full_at_the_hdf5_file(work: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import stabmap.store as store

    monkeypatch.setattr(store, "_fill", _disk_full)
    result = invoke("run", "case.yaml", "--jobs", "1", "--chunk-size", "3")
    _one_line(result, 2, "No space left on device", "kept in results/toy.h5.partial")
    assert sorted(p.name for p in (work / "results").iterdir()) == ["toy.h5.partial"]
    monkeypatch.undo()
    monkeypatch.chdir(work)
    with toy_model.registered():
        result = invoke("run", "case.yaml", "--jobs", "1", "--chunk-size", "3", "--resume")
    assert result.exit_code == 0 and "7 finished chunks reused" in result.stdout


def test_disk_full_at_plot(work: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _result(work)
    monkeypatch.setattr(toy_model, "plot", _raising_plot(
        OSError(errno.ENOSPC, "No space left on device")))
    _one_line(invoke("plot", "results/toy.h5", "-o", "x.png"), 2, "No space left on device")
    assert sorted(p.name for p in work.iterdir()) == ["case.yaml", "results"]


# --------------------------------------------------------------------------
# H. Minor: tolerances, --jobs, reading, the lock, labels
# --------------------------------------------------------------------------


@pytest.mark.parametrize("option, value", [("--rtol", "inf"), ("--rtol", "-1"),
                                           ("--atol", "nan"), ("--atol", "-1e-12")])
def test_compare_refuses_meaningless_tolerances(work: Path, option: str, value: str) -> None:
    _result(work)
    _one_line(invoke("compare", "results/toy.h5", "results/toy.h5", option, value), 2,
              option, "expected a finite number >= 0")


def test_jobs_beyond_the_cores_capped_with_a_warning(work: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    import stabmap.sweep.engine as engine

    used: list[int] = []
    real_init = engine.Engine.__init__

    def init(self, case, jobs=None, **kwargs):
        used.append(jobs)
        real_init(self, case, jobs=1, **kwargs)  # the sweep itself serial: fast

    monkeypatch.setattr(engine, "default_jobs", lambda: 2)
    monkeypatch.setattr(engine.Engine, "__init__", init)
    result = invoke("run", "case.yaml", "--jobs", "64", "--no-plot")
    assert result.exit_code == 0, result.output
    assert used == [2]
    assert _lines(result.stderr) == ["warning: --jobs 64: this machine gives stabmap 2 "
                                     "cores; using 2 (more workers only compete for them)"]


def test_huge_case_file_refused_before_reading(work: Path) -> None:
    with open(work / "huge.yaml", "wb") as handle:  # sparse: 3 GB, no disk used
        handle.truncate(3 * 2**30)
    started = time.process_time()
    _one_line(invoke("validate", "huge.yaml"), 2, "huge.yaml: 3221225472 bytes",
              "expected a case file under")
    assert time.process_time() - started < 1.0  # reading 3 GB would take seconds


def test_lock_taken_on_an_unlinked_inode_is_retaken(work: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    """The race: this run opens the lock file, the previous holder unlinks it
    and exits, a third run creates a new one and locks it, then this run locks
    the unlinked inode.  Both would run; the inode re-check refuses."""
    lock_path = work / "results" / ".toy.h5.lock"
    real_flock = fcntl.flock
    third: list[object] = []

    def racing_flock(descriptor, operation):
        real_flock(descriptor, operation)
        if not third:  # between our open and our lock, as the race has it
            lock_path.unlink()
            handle = open(lock_path, "a+")  # noqa: SIM115 - the third run's
            real_flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            third.append(handle)

    monkeypatch.setattr(fcntl, "flock", racing_flock)
    try:
        _one_line(invoke("run", "case.yaml"), 2, "another stabmap run is writing it")
        assert not (work / "results" / "toy.h5").exists()
    finally:
        for handle in third:
            handle.close()  # type: ignore[attr-defined]


def test_inspect_tells_close_coordinates_apart(work: Path) -> None:
    _case(work, CASE.replace("a: {start: 1, stop: 10, num: 10}",
                             "a: {values: [12.999999999999, 13.0]}"))
    assert invoke("run", "case.yaml", "--no-plot").exit_code == 3
    text = invoke("inspect", "results/toy.h5").stdout
    assert "axis a: 2 values 12.999999999999 .. 13 [1]" in text, text
    assert "at a=13, count=1: status 1" in text, text


def test_step_overshooting_stop_by_an_ulp_is_clamped(tmp_path: Path) -> None:
    pytest.importorskip("stabmap.models.beam_thrust")
    from stabmap.case import load_case_text

    # 0.09 + 13 * 0.07 is 1.0000000000000002: the last value is stop
    case = load_case_text("model: beam-thrust\nanalysis: constant\nsweep:\n"
                          "  sensor_station: {start: 0.09, stop: 1.0, step: 0.07}\n",
                          "case.yaml", working=tmp_path)
    values = case.axes["sensor_station"]
    assert len(values) == 14 and values[-1] == 1.0
    np.testing.assert_array_equal(values[:-1], 0.09 + 0.07 * np.arange(13))


def test_sigterm_handler_is_restored(work: Path) -> None:
    before = signal.getsignal(signal.SIGTERM)
    assert invoke("validate", "case.yaml").exit_code == 0
    assert signal.getsignal(signal.SIGTERM) is before


def test_resource_tracker_cleans_a_leaked_semaphore_without_warning(tmp_path: Path) -> None:
    """Ctrl-C in the pool's start-up can leave a semaphore registered: the
    tracker removes it when the run is gone, and must not print 4 lines of
    UserWarning after the one-line message (seen on CI under load)."""
    probe = (
        "import os\n"
        "from stabmap.sweep.engine import _workers_without_sigint\n"
        "with _workers_without_sigint():\n"
        "    pass\n"
        "from joblib.externals.loky.backend import resource_tracker as tracker\n"
        "tracker.register('/loky-stabmap-probe-%d' % os.getpid(), 'semlock')\n"
        "os._exit(0)  # as a killed run: nothing unregistered\n"
    )
    done = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stderr == "", done.stderr


def test_a_full_disk_in_hdf5s_own_writes_is_one_line_exit_2(work: Path) -> None:
    """HDF5 writing the result meets a full disk (here RLIMIT_FSIZE: a file may
    not grow past 40 kB, the result needs more, each checkpoint chunk less).

    HDF5's failed writes left its library in a state in which closing the file
    raised RuntimeError (an internal error, exit 1) or the process crashed at
    exit (segfault), with 'Exception ignored' tracebacks: a 3 MB tmpfs under the
    Fig. 7 chart did the same.  The contract is one line, exit 2, the finished
    chunks kept for --resume."""
    resource = pytest.importorskip("resource")
    _case(work, CASE.replace("stop: 10, num: 10", "stop: 2000, num: 2000"))

    def limited() -> None:  # in the child: EFBIG from write(), not the SIGXFSZ signal
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (40_000, 40_000))

    process = subprocess.run([*CLI, "run", "case.yaml", "--jobs", "1", "--chunk-size", "100",
                              "--no-plot"], cwd=work, capture_output=True, text=True,
                             timeout=TIMEOUT, preexec_fn=limited)  # noqa: PLW1509
    assert process.returncode == 2, (process.returncode, process.stderr)
    lines = _lines(process.stderr)
    assert len(lines) == 1 and "Traceback" not in process.stderr, process.stderr
    assert "File too large" in lines[0] and "results/toy.h5" in lines[0], lines[0]
    assert "kept in results/toy.h5.partial; rerun with --resume" in lines[0], lines[0]
    assert sorted(p.name for p in (work / "results").iterdir()) == ["toy.h5.partial"]
    resumed = subprocess.run([*CLI, "run", "case.yaml", "--jobs", "1", "--chunk-size", "100",
                              "--no-plot", "--resume"], cwd=work, capture_output=True,
                             text=True, timeout=TIMEOUT)
    # exit 3: the toy fails at a few chosen points (tests/toy_model.py)
    assert resumed.returncode == 3 and "40 finished chunks reused" in resumed.stdout, \
        resumed.stderr
