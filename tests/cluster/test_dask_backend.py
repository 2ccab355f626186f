"""The dask.distributed backend against a real scheduler and workers on 127.0.0.1.

Every comparison is with a local run made in the same test on this machine,
at zero tolerance (``stabmap compare --rtol 0 --atol 0``): the cluster runs the
same chunk function on the same points, so the numbers must be the same bits.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

import stabmap
from stabmap.case import load_case
from stabmap.cli import app
from stabmap.compare import compare_results
from stabmap.errors import SolverError
from stabmap.store import read_result, write_result
from stabmap.sweep import backends
from stabmap.sweep.backends import IN_FLIGHT_PER_THREAD, DaskExecutor
from stabmap.sweep.engine import Engine
from tests.cluster.conftest import (
    OTHER_VERSION,
    LocalDaskCluster,
    free_port,
    running_cluster,
)
from tests.toy_model import CLI, REPO

pytestmark = pytest.mark.cluster

CHUNKS = 40
TOY_CASE = f"""\
model: toy
analysis: map
parameters: {{b: 2.0}}
sweep:
  a: {{start: 1, stop: {CHUNKS}, num: {CHUNKS}}}
  count: {{values: [1, 2]}}
solver: {{delay: 0.1}}
output: {{file: out/toy.h5}}
"""
TOY_RUN = ["run", "case.yaml", "--chunk-size", "2", "--no-plot", "--quiet"]  # 40 chunks
REAL_CASE = REPO / "tests" / "regression" / "cases" / "beal_pulsating_small.yaml"
TIMEOUT = 60.0  # per subprocess or wait: a hang is a failure


def _invoke(arguments: list[str]) -> Any:
    return CliRunner().invoke(app, arguments, catch_exceptions=False)


def _identical(first: Path, second: Path) -> None:
    result = _invoke(["compare", str(first), str(second), "--rtol", "0", "--atol", "0"])
    assert result.exit_code == 0, result.output


@pytest.fixture
def toy_work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    (tmp_path / "case.yaml").write_text(TOY_CASE)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_cluster_and_local_cluster_give_the_local_numbers(
        two_workers: LocalDaskCluster, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A real case with a finalize (located edges): loky, --scheduler and a
    LocalCluster (--backend dask) write the same data."""
    shutil.copy(REAL_CASE, tmp_path / "case.yaml")
    monkeypatch.chdir(tmp_path)
    common = ["run", "case.yaml", "--no-plot", "--quiet"]
    runs = {"local.h5": ["--jobs", "1"],
            "cluster.h5": ["--scheduler", two_workers.address],
            "local_cluster.h5": ["--backend", "dask", "--jobs", "2"]}
    for name, options in runs.items():
        result = _invoke([*common, "-o", name, *options])
        assert result.exit_code in (0, 3), result.output
        assert not Path(name + ".partial").exists()  # the checkpoint is removed
    _identical(tmp_path / "local.h5", tmp_path / "cluster.h5")
    _identical(tmp_path / "local.h5", tmp_path / "local_cluster.h5")


def test_worker_killed_mid_run_changes_nothing(two_workers: LocalDaskCluster,
                                               toy_work: Path) -> None:
    """SIGKILL a worker that is running a chunk: dask reruns its chunks on the
    other worker, the run finishes with the local run's data, and the number of
    tasks the scheduler holds stays bounded (no graph of every chunk)."""
    case = load_case(toy_work / "case.yaml")
    local = Engine(case, jobs=1, chunk_size=2).run(toy_work / "local.h5")
    write_result(local, toy_work / "local.h5")

    executor = DaskExecutor(two_workers.address)
    client = executor.client
    pids = client.run(os.getpid)
    killed: list[str] = []
    held: list[int] = []

    def progress(done: int, total: int) -> None:
        held.append(client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks)))
        if done == 4 * 2 and not killed:  # progress counts points: 4 chunks of 2
            busy = [address for address, keys in client.processing().items() if keys]
            victim = next(process for process in two_workers.workers
                          if process.pid == pids[busy[0]])
            two_workers.kill(victim)
            killed.append(busy[0])

    try:
        engine = Engine(case, chunk_size=2, progress=progress, executor=executor)
        remote = engine.run(toy_work / "cluster.h5")
        write_result(remote, toy_work / "cluster.h5")
        survivors = set(client.scheduler_info(n_workers=-1)["workers"])
    finally:
        executor.close()
    assert killed and killed[0] not in survivors
    assert max(held) <= IN_FLIGHT_PER_THREAD * 2 < CHUNKS
    report = compare_results(read_result(toy_work / "local.h5"),
                             read_result(toy_work / "cluster.h5"), 0.0, 0.0)
    assert report.equal, report.text()


def _chunks_on_disk(partial: Path) -> int:
    return len(list(partial.glob("chunk_*.npz"))) if partial.is_dir() else 0


def test_client_killed_then_resume_with_the_cluster(two_workers: LocalDaskCluster,
                                                    toy_work: Path) -> None:
    """SIGKILL the client (``stabmap run --scheduler``) mid-run; ``--resume``
    with the cluster reuses its checkpointed chunks and gives the local data."""
    partial = toy_work / "out" / "toy.h5.partial"
    process = subprocess.Popen([*CLI, *TOY_RUN, "--scheduler", two_workers.address],
                               cwd=toy_work, start_new_session=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + TIMEOUT
    try:
        while _chunks_on_disk(partial) < 6:
            assert process.poll() is None, process.stderr.read() if process.stderr else ""
            assert time.monotonic() < deadline, "no chunks checkpointed in time"
            time.sleep(0.02)
    finally:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=TIMEOUT)
    kept = _chunks_on_disk(partial)
    assert 6 <= kept < CHUNKS and not (toy_work / "out" / "toy.h5").exists()

    resumed = _invoke([*TOY_RUN[:-1], "--scheduler", two_workers.address, "--resume"])
    assert resumed.exit_code == 3, resumed.output  # the toy's injected failing points
    assert f"{kept} finished chunks reused" in resumed.output
    local = _invoke([*TOY_RUN, "-o", "local.h5", "--jobs", "1"])
    assert local.exit_code == 3, local.output
    _identical(toy_work / "local.h5", toy_work / "out" / "toy.h5")


def test_workers_with_another_stabmap_version_are_refused(tmp_path: Path,
                                                          toy_work: Path) -> None:
    with running_cluster(tmp_path / "other", workers=0) as other:
        other.start_worker(other_version=True)
        other.wait_for_workers(1)
        result = _invoke([*TOY_RUN, "--scheduler", other.address])
    assert result.exit_code == 2
    message = result.output.strip()
    assert len(message.splitlines()) == 1, message
    assert OTHER_VERSION in message and f"stabmap {stabmap.__version__}" in message
    assert not (toy_work / "out").exists() or not any((toy_work / "out").iterdir())


def test_unreachable_scheduler_is_a_one_line_error_within_the_timeout(
        toy_work: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    timeout = 2.0  # shortened from the shipped 10 s to keep the suite fast
    monkeypatch.setattr(backends, "SCHEDULER_TIMEOUT_SECONDS", timeout)
    address = f"tcp://127.0.0.1:{free_port()}"  # nothing listens there
    started = time.monotonic()
    result = _invoke([*TOY_RUN, "--scheduler", address])
    elapsed = time.monotonic() - started
    assert result.exit_code == 2
    message = result.output.strip()
    assert len(message.splitlines()) == 1 and address in message and "unreachable" in message
    # the timeout plus slack for a loaded 2-core machine; a hang would be ~forever
    assert elapsed < timeout + 20.0
    assert not (toy_work / "out" / "toy.h5.partial").exists()


def test_api_run_on_the_cluster_matches_a_local_api_run(two_workers: LocalDaskCluster,
                                                        toy_work: Path) -> None:
    local = stabmap.run("case.yaml", jobs=1)
    remote = stabmap.run("case.yaml", scheduler=two_workers.address)
    for name in local.variables:
        assert np.array_equal(local[name].values, remote[name].values, equal_nan=True), name
    assert not any(toy_work.iterdir()) or sorted(p.name for p in toy_work.iterdir()) == \
        ["case.yaml"]


def test_scheduler_lost_mid_run_keeps_the_chunks_for_resume(tmp_path: Path,
                                                            toy_work: Path) -> None:
    """The scheduler dies mid-run: a one-line SolverError (not a hang, not a
    traceback), the finished chunks stay, and a local --resume finishes with
    the local run's data."""
    case = load_case(toy_work / "case.yaml")
    with running_cluster(tmp_path / "lost", workers=1) as doomed:
        executor = DaskExecutor(doomed.address)

        def progress(done: int, total: int) -> None:
            if done == 3 * 2 and doomed.scheduler is not None:  # 3 chunks of 2 points
                doomed.kill(doomed.scheduler)

        try:
            with pytest.raises(SolverError, match="lost the connection to the scheduler") as lost:
                Engine(case, chunk_size=2, progress=progress, executor=executor).run(
                    toy_work / "out" / "toy.h5")
        finally:
            executor.close()
    message = str(lost.value)
    assert len(message.splitlines()) == 1 and "--resume" in message
    kept = _chunks_on_disk(toy_work / "out" / "toy.h5.partial")
    assert f"the {kept} finished chunks are kept in" in message
    assert _chunks_on_disk(toy_work / "out" / "toy.h5.partial") >= 3
    resumed = _invoke([*TOY_RUN[:-1], "--jobs", "1", "--resume"])
    assert resumed.exit_code == 3, resumed.output
    assert "finished chunks reused" in resumed.output
    local = _invoke([*TOY_RUN, "-o", "local.h5", "--jobs", "1"])
    assert local.exit_code == 3, local.output
    _identical(toy_work / "local.h5", toy_work / "out" / "toy.h5")


def test_blas_holds_one_thread_in_cluster_workers(two_workers: LocalDaskCluster,
                                                  toy_work: Path) -> None:
    """As in loky workers: no thread-count-dependent summation order on a cluster."""
    probe = TOY_CASE.replace("analysis: map", "analysis: threads").replace(
        "solver: {delay: 0.1}", "solver: {}")
    (toy_work / "threads.yaml").write_text(probe)
    result = stabmap.run("threads.yaml", scheduler=two_workers.address)
    assert result["blas_threads"].size == 2 * CHUNKS
    np.testing.assert_array_equal(result["blas_threads"].values, 1.0)


def test_api_takes_a_client_and_leaves_it_open(two_workers: LocalDaskCluster,
                                               toy_work: Path) -> None:
    with two_workers.client() as client:
        result = stabmap.run("case.yaml", scheduler=client)
        assert client.status == "running"  # the user's client: theirs to close
        assert client.submit(abs, -2).result() == 2
    assert int(result["status"].size) == 2 * CHUNKS
