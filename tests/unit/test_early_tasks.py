"""Early tasks (``Analysis.early_tasks``): finalize work run on the workers during the grid.

Whatever ran early, in whatever order the chunks and tasks came back, after a
resume or with a failing task or planner, the result is the one finalize gives
when it runs every task itself.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Generator, Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from stabmap.case import load_case_text
from stabmap.models.base import EarlyTask, run_tasks
from stabmap.sweep.backends import ThreadExecutor
from stabmap.sweep.checkpoint import partial_directory
from stabmap.sweep.engine import Engine, SweepResult
from tests import toy_model
from tests.toy_model import registered

EARLY = """\
model: toy
analysis: early
parameters: {b: 2.0}
sweep:
  a: {start: 1, stop: 20, num: 20}
  count: {values: [1, 2]}
solver: {SOLVER}
"""


@pytest.fixture(autouse=True)
def _toy() -> Iterator[None]:
    with registered():
        toy_model.register_early()
        yield


def _case(solver: str = "{}", text: str = EARLY):
    return load_case_text(text.replace("{SOLVER}", solver), "toy.yaml")


def _without_early_tasks(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(toy_model, "EARLY",
                        dataclasses.replace(toy_model.EARLY, early_tasks=None))


def _same(first: SweepResult, second: SweepResult) -> None:
    assert first.variables.keys() == second.variables.keys()
    for name, values in first.variables.items():
        np.testing.assert_array_equal(values, second.variables[name], err_msg=name)
    ignore = {"early_keys"}
    np.testing.assert_equal({k: v for k, v in first.attributes.items() if k not in ignore},
                            {k: v for k, v in second.attributes.items() if k not in ignore})


class ShufflingExecutor:
    """In process; holds ``window`` tasks at a time and hands their results back in an
    order drawn from ``seed`` (a worker pool finishing them in another order)."""

    name = "shuffling"

    def __init__(self, seed: int, window: int = 3) -> None:
        self.random = np.random.default_rng(seed)
        self.window = window
        self.items: list[str] = []

    def imap_unordered(self, function: Callable[..., Any],
                       arguments: Iterable[tuple[Any, ...]]) -> Generator[Any, None, None]:
        pending = iter(arguments)
        held: list[Any] = []
        for args in pending:
            held.append(function(*args))
            self.items.append(str(args[0]))
            if len(held) == self.window:
                for index in self.random.permutation(len(held)):
                    yield held[index]
                held = []
        for index in self.random.permutation(len(held)):
            yield held[index]

    def close(self) -> None:
        """Nothing to release."""


def _in_order(case, **options: Any) -> Engine:
    """An engine on an executor that runs the stream in order, in this process
    (one local job runs no early tasks: finalize does)."""
    return Engine(case, jobs=2, chunk_size=3, executor=ShufflingExecutor(0, window=1),
                  **options)


def test_early_tasks_run_during_the_grid_and_give_finalize_s_result(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    case = _case()
    assert Engine(case, jobs=1).run(tmp_path / "one.h5").attributes["early_keys"] == []
    early = _in_order(case).run(tmp_path / "early.h5")
    # the grid task (a <= 5: 10 points) is decided by the first 4 chunks of 3
    assert early.attributes["early_keys"] == ["grid 10", "model"]
    _without_early_tasks(monkeypatch)
    alone = _in_order(_case()).run(tmp_path / "alone.h5")
    assert alone.attributes["early_keys"] == []
    _same(early, alone)


@pytest.mark.parametrize("seed", range(4))
def test_result_does_not_depend_on_the_order_results_come_back(tmp_path: Path,
                                                               seed: int) -> None:
    case = _case()
    reference = Engine(case, jobs=1, chunk_size=3).run(tmp_path / "reference.h5")
    executor = ShufflingExecutor(seed)
    shuffled = Engine(case, jobs=2, chunk_size=3, executor=executor).run(tmp_path / "out.h5")
    _same(reference, shuffled)
    # the model task went out before the first chunk, the grid task between chunks
    assert executor.items[0] == "early"
    assert executor.items.count("early") == 2 and executor.items[-1] == "chunk"


def test_early_tasks_on_worker_processes_and_threads(tmp_path: Path) -> None:
    case = _case()
    reference = Engine(case, jobs=1, chunk_size=3).run(tmp_path / "reference.h5")
    on_threads = Engine(case, jobs=2, chunk_size=3, executor=ThreadExecutor(2))
    try:
        threads = on_threads.run(tmp_path / "threads.h5")
    finally:
        assert on_threads.executor is not None
        on_threads.executor.close()
    processes = Engine(case, jobs=2, chunk_size=3).run(tmp_path / "processes.h5")
    for result in (threads, processes):
        _same(reference, result)
        assert "model" in result.attributes["early_keys"]


def test_resume_after_an_interruption_with_early_tasks(tmp_path: Path) -> None:
    """Ctrl-C in the grid keeps the chunks; the resumed run plans its early tasks
    from the chunks on disk (the grid task at once) and gives the clean result."""
    case = _case()
    clean = Engine(case, jobs=1, chunk_size=3).run(tmp_path / "clean.h5")
    output = tmp_path / "out.h5"

    def interrupt(done: int, total: int) -> None:
        if done >= 15:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        Engine(case, jobs=1, chunk_size=3, progress=interrupt).run(output)
    assert len(list(partial_directory(output).glob("chunk_*.npz"))) == 5
    engine = Engine(case, jobs=1, chunk_size=3)
    executor = ShufflingExecutor(0, window=1)
    engine.executor = executor
    resumed = engine.run(output, resume=True)
    assert resumed.resumed_chunks == 5
    assert executor.items[:2] == ["early", "early"]  # both decided before the first chunk
    assert resumed.attributes["early_keys"] == ["grid 10", "model"]
    _same(clean, resumed)


def test_a_failing_early_task_fails_in_finalize_as_it_would_there(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    solver = "{early_fails: true}"
    early = _in_order(_case(solver)).run(tmp_path / "early.h5")
    assert early.attributes["early_keys"] == ["grid 10", "model"]
    assert early.attributes["early_error"] == "injected early failure at 10 points"
    _without_early_tasks(monkeypatch)
    alone = Engine(_case(solver), jobs=1, chunk_size=3).run(tmp_path / "alone.h5")
    _same(early, alone)


def test_a_failing_planner_leaves_the_work_to_finalize(tmp_path: Path) -> None:
    result = _in_order(_case("{planner_fails: true}")).run(tmp_path / "out.h5")
    assert result.attributes["early_keys"] == []
    reference = Engine(_case(), jobs=1, chunk_size=3).run(tmp_path / "reference.h5")
    _same(reference, result)


def test_a_descending_axis_runs_the_grid_task_in_finalize(tmp_path: Path) -> None:
    text = EARLY.replace("{start: 1, stop: 20, num: 20}", "{start: 20, stop: 1, num: 20}")
    result = _in_order(_case(text=text)).run(tmp_path / "out.h5")
    assert result.attributes["early_keys"] == ["model"]
    reference = Engine(_case(), jobs=1, chunk_size=3).run(tmp_path / "reference.h5")
    assert result.attributes["grid_task"] == reference.attributes["grid_task"]


def _twice(value: float) -> float:
    return 2 * value


def _fails() -> float:
    raise ZeroDivisionError("no")


def test_run_tasks_takes_early_outcomes_and_runs_the_rest_in_order() -> None:
    planned = [EarlyTask("a", _twice, (1.0,)), EarlyTask("b", _twice, (2.0,)),
               EarlyTask("c", _twice, (3.0,))]
    calls: list[int] = []

    def tasks(function, arguments):  # noqa: ANN001, ANN202
        calls.append(len(arguments))
        return [function(*a) for a in arguments]

    assert run_tasks(planned, tasks, {"b": (True, 40.0)}) == [2.0, 40.0, 6.0]
    assert calls == [2]  # one call for the two not run early
    assert run_tasks(planned) == [2.0, 4.0, 6.0]
    with pytest.raises(ZeroDivisionError, match="no"):
        run_tasks([EarlyTask("x", _fails)] + planned)
    with pytest.raises(KeyError):
        run_tasks(planned, None, {"a": (False, KeyError("early"))})
