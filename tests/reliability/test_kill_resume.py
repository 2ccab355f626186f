"""Kill ``stabmap run`` with SIGKILL at random points, resume, compare bit for bit.

A toy sweep of 40 chunks (``solver.delay`` per chunk, a slow ``finalize``)
runs as a subprocess in its own session (two joblib workers; one job in two
trials, so that the serial path is killed too); the test kills the whole process
group (the run and its joblib workers) with SIGKILL, no chance to clean up,
at seeded random points of its progress, plus four targeted moments: during
start-up (before the checkpoint exists), after the checkpoint exists but
before the first chunk, during ``finalize`` and in the middle of writing the
HDF5 file.  After every kill the output path must be absent or the previous
complete file; ``--resume`` must reuse exactly the chunks on disk and give a
file whose data equal an uninterrupted run's, checked with
``stabmap compare --rtol 0 --atol 0`` and byte for byte per dataset.
"""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from stabmap.cli import PROGRESS_PREFIX, app
from tests.processes import GROUP, live_processes, needs_worker_processes
from tests.toy_model import CLI

pytestmark = pytest.mark.resume

CHUNKS = 40
CASE = f"""\
model: toy
analysis: map
parameters: {{b: 2.0}}
sweep:
  a: {{start: 1, stop: {CHUNKS}, num: {CHUNKS}}}
  count: {{values: [1, 2]}}
solver: {{delay: 0.02, finalize_delay: 0.25}}
output: {{file: out/toy.h5}}
"""
PREVIOUS_CASE = CASE.replace("b: 2.0", "b: 3.0")  # a different complete result
RUN = ["run", "case.yaml", "--chunk-size", "2", "--no-plot"]  # 80 points, 40 chunks
SEED = 20261212
WRITE_DELAY = "0.4"  # seconds the test hook holds the HDF5 temporary open
# seconds the killed run's finalize waits beyond the case's 0.25 (the toy's
# hook): the kill comes at most 0.15 s after the last chunk, and a loaded
# machine may wake the polling test late
FINALIZE_HOLD = "2.0"
TIMEOUT = 60.0  # per subprocess; a hang is a failure, not a wait


@dataclass
class Trial:
    kind: str  # "startup", "before-first-chunk", "progress", "finalize", "write"
    target: int = 0  # chunks on disk before the kill ("progress")
    jitter: float = 0.0  # extra seconds before the kill
    previous: bool = False  # a complete older file sits at the output path
    run_jobs: int = 2  # the killed run's --jobs
    resume_jobs: int = 2
    kill_resume_at: int | None = None  # also kill the first resume at this many chunks


def _trials() -> list[Trial]:
    rng = np.random.default_rng(SEED)
    trials = [Trial("startup", jitter=float(rng.uniform(0.0, 0.3)), resume_jobs=1),
              Trial("before-first-chunk", previous=True),
              Trial("finalize", jitter=float(rng.uniform(0.0, 0.15)), resume_jobs=1),
              Trial("write", previous=True, resume_jobs=1)]
    for index, target in enumerate(sorted(rng.choice(np.arange(1, CHUNKS), 7,
                                                     replace=False))):
        trials.append(Trial("progress", target=int(target),
                            jitter=float(rng.uniform(0.0, 0.03)),
                            previous=bool(index % 3 == 1),
                            run_jobs=1 if index in (1, 4) else 2,
                            resume_jobs=2 if index in (2, 5) else 1,
                            kill_resume_at=(int(target) + CHUNKS) // 2 if index == 3
                            else None))
    return trials


def _chunks_on_disk(partial: Path) -> int:
    try:
        return sum(1 for name in os.listdir(partial) if name.startswith("chunk_"))
    except FileNotFoundError:
        return 0


def _start(work: Path, extra: list[str], env: dict[str, str] | None = None
           ) -> subprocess.Popen[str]:
    return subprocess.Popen([*CLI, *RUN, *extra], cwd=work, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, **(env or {})})


def _moment(kind: str, target: int, output: Path) -> Callable[[], bool]:
    """A poll that turns true at the moment a trial kills the run."""
    partial = output.with_name(output.name + ".partial")
    if kind == "startup":
        return lambda: True
    if kind == "before-first-chunk":
        return lambda: (partial / "manifest.json").exists()
    if kind == "progress":
        return lambda: _chunks_on_disk(partial) >= target
    if kind == "finalize":
        return lambda: _chunks_on_disk(partial) >= CHUNKS
    assert kind == "write"
    return lambda: any(name.startswith(f".{output.name}.") and name.endswith(".tmp")
                       for name in os.listdir(output.parent))


def _kill_when(process: subprocess.Popen[str], ready: Callable[[], bool],
               jitter: float) -> bool:
    """SIGKILL the process group once ``ready()``; False if it finished first."""
    deadline = time.monotonic() + TIMEOUT
    while not ready():
        if process.poll() is not None:
            return False
        assert time.monotonic() < deadline, "the run neither progressed nor finished"
        time.sleep(0.002)
    time.sleep(jitter)
    if process.poll() is not None:
        return False
    os.killpg(process.pid, signal.SIGKILL)
    process.communicate(timeout=TIMEOUT)
    _wait_group_gone(process.pid)
    return True


def _group_alive(group: int) -> bool:
    """Whether a process of the group still runs (zombies awaiting their reaper,
    which a container's init may be slow to be, do not count)."""
    if not os.path.isdir("/proc"):  # pragma: no cover - not Linux
        try:
            os.killpg(group, 0)
        except ProcessLookupError:
            return False
        return True
    return bool(live_processes(GROUP, group))


def _wait_group_gone(group: int) -> None:
    """Wait until no live process of the killed group remains (workers too)."""
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        if not _group_alive(group):
            return
        time.sleep(0.01)
    pytest.fail(f"processes of group {group} survived SIGKILL")


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _datasets_bytes(path: Path) -> dict[str, bytes]:
    with h5py.File(path, "r") as handle:
        return {name: np.ascontiguousarray(handle[name][()]).tobytes() for name in handle}


def _root_attributes(path: Path) -> dict[str, object]:
    with h5py.File(path, "r") as handle:
        return {key: (value.tolist() if isinstance(value, np.ndarray) else value)
                # both carry the time of the run (CF's history names it)
                for key, value in handle.attrs.items() if key not in ("created", "history")}


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """An uninterrupted run (one job: the killed runs use two, the resumes mostly
    one, and all must agree bit for bit), and a complete file of another case."""
    paths = {}
    for label, text in (("reference", CASE), ("previous", PREVIOUS_CASE)):
        work = tmp_path_factory.mktemp(label)
        (work / "case.yaml").write_text(text)
        process = subprocess.run([*CLI, *RUN, "--jobs", "1"], cwd=work, capture_output=True,
                                 text=True, timeout=TIMEOUT)
        assert process.returncode == 3, process.stderr  # the toy's injected failures
        paths[label] = work / "out" / "toy.h5"
    return paths


def _check_output_after_kill(output: Path, previous_digest: str | None,
                             reference: Path) -> str:
    """Absent, the previous complete file, or (killed after publishing) complete."""
    if not output.exists():
        return "absent"
    if previous_digest is not None and _digest(output) == previous_digest:
        return "previous"
    assert _datasets_bytes(output) == _datasets_bytes(reference), \
        "a file at the output path that is neither the previous nor a complete result"
    return "complete"


def test_sigkill_at_random_points_then_resume_equals_clean_run(
        reference: dict[str, Path], tmp_path: Path) -> None:
    trials = _trials()
    assert len(trials) >= 10
    kills = 0
    seen: list[tuple[str, int, str]] = []
    for number, trial in enumerate(trials):
        started = time.perf_counter()
        work = tmp_path / f"trial{number:02d}"
        (work / "out").mkdir(parents=True)
        (work / "case.yaml").write_text(CASE)
        output = work / "out" / "toy.h5"
        partial = work / "out" / "toy.h5.partial"
        previous_digest = None
        extra = ["--jobs", str(trial.run_jobs)]
        if trial.previous:
            output.write_bytes(reference["previous"].read_bytes())
            previous_digest = _digest(output)
            extra.append("--overwrite")

        env = ({"STABMAP_TEST_WRITE_DELAY": WRITE_DELAY} if trial.kind == "write"
               else {"STABMAP_TEST_FINALIZE_HOLD": FINALIZE_HOLD} if trial.kind == "finalize"
               else None)
        process = _start(work, extra, env)
        killed = _kill_when(process, _moment(trial.kind, trial.target, output),
                            trial.jitter)
        kills += killed
        if trial.kind == "startup":
            assert killed and _chunks_on_disk(partial) == 0
        if trial.kind == "before-first-chunk":
            assert killed and _chunks_on_disk(partial) == 0
        if trial.kind in ("finalize", "write"):
            assert killed and _chunks_on_disk(partial) == CHUNKS
        state = _check_output_after_kill(output, previous_digest, reference["reference"])
        killed_at = time.perf_counter() - started
        if trial.kind == "write":
            assert state == "previous"  # the temporary never replaced it
        on_disk = _chunks_on_disk(partial)
        seen.append((trial.kind, on_disk, state))

        resume = ["--resume", "--jobs", str(trial.resume_jobs)]
        if trial.previous:
            resume.append("--overwrite")
        if trial.kill_resume_at is not None:
            second = _start(work, resume)
            kills += _kill_when(second, _moment("progress", trial.kill_resume_at, output),
                                0.0)
            _check_output_after_kill(output, previous_digest, reference["reference"])
            on_disk = _chunks_on_disk(partial)
        finished = subprocess.run([*CLI, *RUN, *resume], cwd=work, capture_output=True,
                                  text=True, timeout=TIMEOUT)
        assert finished.returncode == 3, finished.stderr
        assert "Traceback" not in finished.stderr
        reused = f"{on_disk} finished chunks reused" if on_disk else None
        if reused:  # exactly the chunks on disk were reused, the rest recomputed
            assert reused in finished.stdout, (trial, finished.stdout)
        else:
            assert "reused" not in finished.stdout, (trial, finished.stdout)

        compared = CliRunner().invoke(app, ["compare", str(reference["reference"]),
                                            str(output), "--rtol", "0", "--atol", "0"])
        assert compared.exit_code == 0, (trial, compared.output)
        assert _datasets_bytes(output) == _datasets_bytes(reference["reference"])
        assert _root_attributes(output) == _root_attributes(reference["reference"])
        assert not partial.exists()  # the checkpoint goes once the result is published
        assert sorted(os.listdir(output.parent)) == ["toy.h5"]  # no temporaries left
        print(f"trial {number}: {trial.kind} target={trial.target} killed with {on_disk} "
              f"chunks on disk, output {state}; kill {killed_at:.1f} s, total "
              f"{time.perf_counter() - started:.1f} s")
    assert kills >= 10, seen
    kinds = {kind for kind, _, _ in seen}
    assert {"startup", "before-first-chunk", "finalize", "write", "progress"} <= kinds


@needs_worker_processes
def test_worker_that_dies_loses_no_finished_chunk(reference: dict[str, Path],
                                                  tmp_path: Path) -> None:
    """A joblib worker killed outright (segfault, OOM killer) mid-sweep: the run
    stops with exit 1 and a message, the finished chunks stay, and a resume
    finishes the same case to the same numbers."""
    (tmp_path / "case.yaml").write_text(CASE)
    output = tmp_path / "out" / "toy.h5"
    partial = output.with_name("toy.h5.partial")
    crashed = subprocess.run([*CLI, *RUN, "--jobs", "2"], cwd=tmp_path, capture_output=True,
                             text=True, timeout=TIMEOUT,
                             env={**os.environ, "STABMAP_TOY_CRASH_AT": "31"})
    assert crashed.returncode == 1, crashed.stderr
    on_disk = _chunks_on_disk(partial)
    messages = [line for line in crashed.stderr.splitlines()
                if line.strip() and not line.startswith(PROGRESS_PREFIX)]  # progress log
    assert messages == [
        "error: a worker process died ({EXIT(70)}: a crash in native code, or the system "
        f"killing it for memory); the {on_disk} finished chunks are kept in "
        "out/toy.h5.partial: rerun with --resume"], crashed.stderr
    assert not output.exists()
    assert 0 < on_disk < CHUNKS  # a = 31 is chunk 30 of 40; chunks before it were saved
    finished = subprocess.run([*CLI, *RUN, "--resume", "--jobs", "1"], cwd=tmp_path,
                              capture_output=True, text=True, timeout=TIMEOUT)
    assert finished.returncode == 3, finished.stderr
    assert f"{on_disk} finished chunks reused" in finished.stdout
    assert _datasets_bytes(output) == _datasets_bytes(reference["reference"])
