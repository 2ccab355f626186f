"""A real dask.distributed cluster on 127.0.0.1 for the backend tests.

The scheduler and each worker are subprocesses (``python -m
distributed.cli.dask_scheduler`` / ``dask_worker``), each in its own session
on a free port, single-threaded, without a nanny (a SIGKILLed worker stays
dead, so the test sees dask reschedule its chunks on the others) and with a
death timeout (a worker whose scheduler is gone exits by itself).  Start-up is
bounded in time, and every process is killed at the end of the module, even
when a test fails.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from tests.toy_model import REPO, registered

distributed = pytest.importorskip("distributed")

pytestmark = pytest.mark.cluster

START_TIMEOUT = 60.0  # seconds for a process to come up on a loaded 2-core machine
DEATH_TIMEOUT = "30"  # a worker left without its scheduler exits after this (s)

# A worker whose stabmap reports another version: the version is patched in
# the worker process itself (no nanny), before the worker starts.
OTHER_VERSION = "0.0.0+another"
OTHER_VERSION_WORKER = (
    "import stabmap, sys\n"
    f"stabmap.__version__ = {OTHER_VERSION!r}\n"
    "from distributed.cli.dask_worker import main\n"
    "sys.argv[0] = 'dask-worker'\n"
    "main()\n"
)


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def _environment() -> dict[str, str]:
    environment = dict(os.environ)
    # the toy analysis (tests.toy_model) must import in the workers
    environment["PYTHONPATH"] = os.pathsep.join(
        [str(REPO)] + ([environment["PYTHONPATH"]] if environment.get("PYTHONPATH") else []))
    return environment


@dataclass
class LocalDaskCluster:
    """A scheduler and its worker processes."""

    directory: Path
    address: str = ""
    scheduler: subprocess.Popen[bytes] | None = None
    workers: list[subprocess.Popen[bytes]] = field(default_factory=list)
    started: int = 0  # workers ever started: unique names (the scheduler refuses twins)

    def _spawn(self, arguments: list[str], log: str) -> subprocess.Popen[bytes]:
        handle = open(self.directory / log, "ab")  # noqa: SIM115 - owned by the process
        return subprocess.Popen(arguments, cwd=REPO, env=_environment(), stdout=handle,
                                stderr=subprocess.STDOUT, start_new_session=True)

    def start_scheduler(self) -> None:
        port = free_port()
        self.address = f"tcp://127.0.0.1:{port}"
        self.scheduler = self._spawn(
            [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
             "--port", str(port), "--no-dashboard"], "scheduler.log")

    def start_worker(self, other_version: bool = False) -> subprocess.Popen[bytes]:
        name = f"worker-{self.started}"
        self.started += 1
        program = ([sys.executable, "-c", OTHER_VERSION_WORKER] if other_version else
                   [sys.executable, "-m", "distributed.cli.dask_worker"])
        worker = self._spawn(
            program + [self.address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                       "--host", "127.0.0.1", "--death-timeout", DEATH_TIMEOUT,
                       "--name", name], f"{name}.log")
        self.workers.append(worker)
        return worker

    def client(self) -> Any:
        return distributed.Client(self.address, timeout=START_TIMEOUT, set_as_default=False)

    def live_workers(self) -> list[subprocess.Popen[bytes]]:
        return [worker for worker in self.workers if worker.poll() is None]

    def wait_for_workers(self, count: int) -> None:
        """Block until the scheduler knows exactly ``count`` workers (bounded)."""
        deadline = time.monotonic() + START_TIMEOUT
        with self.client() as client:
            while len(client.scheduler_info(n_workers=-1)["workers"]) != count:
                if time.monotonic() > deadline:
                    raise TimeoutError(f"dask cluster: not {count} workers within "
                                       f"{START_TIMEOUT:g} s; logs in {self.directory}")
                time.sleep(0.1)

    def ensure_workers(self, count: int) -> None:
        """Replace dead workers (a test killed one) until ``count`` are alive."""
        self.workers = self.live_workers()
        while len(self.workers) < count:
            self.start_worker()
        self.wait_for_workers(count)

    def kill(self, process: subprocess.Popen[bytes]) -> None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
        with contextlib.suppress(subprocess.TimeoutExpired):
            process.wait(timeout=10)

    def stop(self) -> None:
        for process in [*self.workers, *([self.scheduler] if self.scheduler else [])]:
            self.kill(process)


@contextlib.contextmanager
def running_cluster(directory: Path, workers: int) -> Iterator[LocalDaskCluster]:
    directory.mkdir(parents=True, exist_ok=True)
    cluster = LocalDaskCluster(directory)
    try:
        cluster.start_scheduler()
        for _ in range(workers):
            cluster.start_worker()
        cluster.wait_for_workers(workers)
        yield cluster
    finally:
        cluster.stop()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LocalDaskCluster]:
    """A scheduler and two single-threaded workers, shared by a test module."""
    with running_cluster(tmp_path_factory.mktemp("dask"), workers=2) as started:
        yield started


@pytest.fixture
def two_workers(cluster: LocalDaskCluster) -> LocalDaskCluster:
    """The shared cluster with two live workers (a previous test may have killed one)."""
    cluster.ensure_workers(2)
    return cluster


@pytest.fixture(autouse=True)
def _toy_registered() -> Iterator[None]:
    with registered():
        yield
