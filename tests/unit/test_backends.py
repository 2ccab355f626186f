"""The executor contract and the backend options, without a cluster.

(The dask backend against a real scheduler and workers: tests/cluster/.)
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from stabmap.case import load_case_text
from stabmap.cli import app
from stabmap.errors import CaseError
from stabmap.sweep.backends import LokyExecutor, make_executor
from stabmap.sweep.engine import FINALIZE_PIECE_POINTS, Engine
from tests.toy_model import registered

TOY = """\
model: toy
analysis: map
parameters: {b: 2.0}
sweep:
  a: {start: 1, stop: 20, num: 20}
output: {file: out/toy.h5}
"""
RUN = ["run", "case.yaml", "--no-plot", "--quiet"]


@pytest.fixture(autouse=True)
def _toy() -> Iterator[None]:
    with registered():
        yield


@pytest.fixture
def work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    (tmp_path / "case.yaml").write_text(TOY)
    monkeypatch.chdir(tmp_path)
    return tmp_path


class Recording:
    """An executor that runs tasks in process and records how many it got."""

    name = "recording"

    def __init__(self) -> None:
        self.calls = 0
        self.tasks = 0

    def imap_unordered(self, function: Callable[..., Any],
                       arguments: Iterable[tuple[Any, ...]]) -> Iterator[Any]:
        self.calls += 1
        for args in reversed(list(arguments)):  # out of order on purpose
            self.tasks += 1
            yield function(*args)

    def close(self) -> None:
        pass


def _one_line_exit_2(arguments: list[str]) -> str:
    result = CliRunner().invoke(app, arguments, catch_exceptions=False)
    message = result.output.strip()
    assert result.exit_code == 2, message
    assert len(message.splitlines()) == 1 and message.startswith("error: "), message
    return message


def test_missing_dask_extra_is_a_one_line_error(work: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # import fails as if absent
    for options in (["--backend", "dask"], ["--scheduler", "tcp://127.0.0.1:8786"]):
        message = _one_line_exit_2([*RUN, *options])
        assert "pip install 'stabmap[dask]'" in message
    assert not (work / "out").exists() or not any((work / "out").iterdir())


@pytest.mark.parametrize(("options", "named"), [
    (["--backend", "spark"], "--backend spark: unknown backend; expected one of: loky, dask"),
    (["--backend", "loky", "--scheduler", "tcp://127.0.0.1:8786"], "--backend loky"),
    (["--scheduler", "tcp://127.0.0.1:8786", "--jobs", "2"], "--jobs"),
    (["--scheduler", "127.0.0.1:8786"], "expected tcp://HOST:PORT"),
    (["--scheduler", "tcp://127.0.0.1"], "expected tcp://HOST:PORT"),
])
def test_contradictory_or_malformed_backend_options(work: Path, options: list[str],
                                                    named: str) -> None:
    pytest.importorskip("distributed")
    assert named in _one_line_exit_2([*RUN, *options])
    assert not (work / "out" / "toy.h5.partial").exists()


def test_engine_streams_every_chunk_through_the_executor(work: Path) -> None:
    case = load_case_text(TOY, "toy.yaml")
    local = Engine(case, jobs=1, chunk_size=3).run(work / "a.h5")
    recording = Recording()
    remote = Engine(case, jobs=1, chunk_size=3, executor=recording).run(work / "b.h5")
    assert recording.calls == 1 and recording.tasks == 7  # 20 points in chunks of 3
    for name, values in local.variables.items():
        assert np.array_equal(values, remote.variables[name], equal_nan=True), name


def test_finalize_large_batches_go_to_the_executor(work: Path) -> None:
    """A finalize batch of more than one piece is spread by the executor
    (on a cluster: over its workers), with the in-process result."""
    case = load_case_text(TOY, "toy.yaml")
    count = 2 * FINALIZE_PIECE_POINTS + 5  # three pieces
    points = {"a": np.linspace(1.0, 20.0, count)}
    recording = Recording()
    spread = Engine(case, jobs=1, executor=recording)._evaluator(parallel=True)(points)
    here = Engine(case, jobs=1)._evaluator(parallel=False)(points)
    assert recording.calls == 1 and recording.tasks == 3
    for name, values in here.items():
        assert np.array_equal(values, spread[name], equal_nan=True), name


def test_loky_executor_yields_every_result() -> None:
    for jobs in (1, 2):
        results = sorted(LokyExecutor(jobs).imap_unordered(pow, ((n, 2) for n in range(9))))
        assert results == [n * n for n in range(9)]


def test_make_executor_defaults_to_loky() -> None:
    assert make_executor(None, 2).name == "loky"
    with pytest.raises(CaseError, match="unknown backend"):
        make_executor("ray", 2)


def test_closing_a_loky_stream_early_is_silent() -> None:
    """The engine closes the stream when a run stops (Ctrl-C, an error): the
    one-line message must not be followed by joblib's "tasks cancelled" warning."""
    import time
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        stream = LokyExecutor(2).imap_unordered(time.sleep, ((0.05,) for _ in range(20)))
        next(stream)
        stream.close()
    assert not [str(w.message) for w in caught if "cancelled" in str(w.message)]


def test_ctrl_c_in_the_pool_start_up_is_raised_once_the_pool_is_stopped(
        monkeypatch: pytest.MonkeyPatch, capfd: pytest.CaptureFixture[str]) -> None:
    """A Ctrl-C handled while the pool starts (here: right after it started,
    its first tasks queued and the workers still starting) is held until the
    start-up ends, then raised where the stream's stop is in place: no joblib
    warning, no traceback of loky's manager thread, the handlers restored and
    the next stream served."""
    import signal
    import threading
    import time
    import warnings

    from joblib.parallel import Parallel

    start = Parallel.__call__

    def start_then_ctrl_c(self: Parallel, iterable: Iterable[Any]) -> Any:
        stream = start(self, iterable)
        handler = signal.getsignal(signal.SIGINT)
        assert callable(handler)
        handler(signal.SIGINT, None)  # what Python runs when SIGINT arrives now
        return stream

    thread_errors: list[str] = []
    monkeypatch.setattr(threading, "excepthook", lambda args: thread_errors.append(
        f"{args.thread.name if args.thread else '?'}: {args.exc_type.__name__}"))
    before = (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM))
    monkeypatch.setattr(Parallel, "__call__", start_then_ctrl_c)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        stream = LokyExecutor(2).imap_unordered(time.sleep, ((0.05,) for _ in range(20)))
        with pytest.raises(KeyboardInterrupt):
            next(stream)
        stream.close()
    assert not thread_errors, thread_errors
    monkeypatch.undo()
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
    assert not [str(w.message) for w in caught], [str(w.message) for w in caught]
    assert sorted(LokyExecutor(2).imap_unordered(pow, ((n, 2) for n in range(5)))) == [
        n * n for n in range(5)]
    errors = capfd.readouterr().err
    assert "Traceback" not in errors and "Exception in thread" not in errors, errors
