"""The sweep engine: chunking, failure isolation, checkpoints, BLAS threads."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from threadpoolctl import threadpool_info, threadpool_limits

from stabmap.case import load_case_text
from stabmap.errors import CaseError, SolverError
from stabmap.models.base import (
    STATUS_EXCEPTION,
    STATUS_NONFINITE,
    STATUS_NOT_CONVERGED,
    STATUS_OK,
    Analysis,
    Finalized,
    Variable,
)
from stabmap.sweep.backends import ThreadExecutor
from stabmap.sweep.checkpoint import Checkpoint, partial_directory
from stabmap.sweep.engine import (
    DEFAULT_CHUNK_POINTS,
    Engine,
    chunk_points,
    evaluate_chunk,
    grid_points,
)
from tests import toy_model
from tests.toy_model import registered

TOY = """\
model: toy
analysis: map
parameters: {b: 2.0}
sweep:
  a: {start: 1, stop: 20, num: 20}
  count: {values: [1, 2]}
"""


@pytest.fixture(autouse=True)
def _toy() -> Iterator[None]:
    with registered():
        yield


def _case(text: str = TOY, tmp: Path | None = None):
    return load_case_text(text, "toy.yaml", working=tmp)


def test_chunking_ignores_jobs() -> None:
    for size in (1, 15, 16, 17, 1000, 10_000, 5_000_000):
        chunks = {chunk_points(size, jobs) for jobs in (1, 2, 3, 8, 64)}
        assert len(chunks) == 1, size
    assert chunk_points(100, 4, requested=7) == 7
    assert chunk_points(10_000_000, 1) == DEFAULT_CHUNK_POINTS


def test_grid_points_first_axis_slowest() -> None:
    case = _case()
    points = grid_points(case)
    assert points["a"][:4].tolist() == [1.0, 1.0, 2.0, 2.0]
    assert points["count"][:4].tolist() == [1, 2, 1, 2]
    assert len(points["a"]) == case.size == 40


def test_engine_result_shape_and_values(tmp_path: Path) -> None:
    case = _case()
    result = Engine(case, jobs=1, chunk_size=3).run(tmp_path / "out.h5")
    growth = result.variables["growth_rate"]
    assert growth.shape == (20, 2)
    assert result.variables["spectrum"].shape == (20, 2, 3)
    a = case.axes["a"][:, None]
    ok = result.variables["status"] == STATUS_OK
    np.testing.assert_array_equal(growth[ok], np.broadcast_to(a * 2.0 - 1.0, (20, 2))[ok])
    assert result.failed == 6  # a = 13, 17, 19 at both counts
    assert result.variables["edge"].tolist() == [1.0, 3.0]  # finalize saw a = 1, 2


def _descriptions():
    return [Variable("growth_rate", "1", "g"), Variable("stable", "1", "s", dtype="int8"),
            Variable("spectrum", "1", "p", dims=("harmonic",))]


def test_batch_that_raises_fails_only_the_raising_points() -> None:
    solver = toy_model.ToySolver()
    points = {"a": np.array([12.0, 13.0, 14.0, 13.0]), "count": np.ones(4, int)}
    out = evaluate_chunk(toy_model.MAP, {"b": 2.0}, solver, points, _descriptions(),
                         {"growth_rate": (), "stable": (), "spectrum": (3,)})
    assert out["status"].tolist() == [STATUS_OK, STATUS_EXCEPTION, STATUS_OK,
                                      STATUS_EXCEPTION]
    assert out["growth_rate"][[0, 2]].tolist() == [23.0, 27.0]
    assert np.isnan(out["growth_rate"][[1, 3]]).all()
    assert out["spectrum"].shape == (4, 3)


def _analysis(evaluate, outputs=None) -> Analysis:
    return Analysis(model="toy", name="map", parameters=toy_model.PARAMETERS,
                    outputs=outputs or (lambda f, a, s: [Variable("x", "1", "x"),
                                                         Variable("y", "1", "y",
                                                                  allow_nonfinite=True)]),
                    evaluate=evaluate)


def test_nonfinite_at_an_ok_point_is_marked_unless_allowed() -> None:
    def evaluate(points, solver):
        a = points["a"]
        return {"x": np.where(a == 2, -np.inf, a), "y": np.where(a == 3, np.nan, a),
                "status": np.where(a == 4, STATUS_NOT_CONVERGED, 0)}

    analysis = _analysis(evaluate)
    descriptions = analysis.outputs(None, None, None)
    out = evaluate_chunk(analysis, {"b": 1.0, "count": 1}, None,
                         {"a": np.arange(1.0, 6.0)}, descriptions, {"x": (), "y": ()})
    # a=2: x is -inf -> non-finite; a=3: NaN only in y, which allows it;
    # a=4: the model's own code is kept
    assert out["status"].tolist() == [0, STATUS_NONFINITE, 0, STATUS_NOT_CONVERGED, 0]


@pytest.mark.parametrize("bad", ["omits an output", "wrong shape"])
def test_malformed_model_output_is_a_failed_point_not_a_number(bad: str) -> None:
    def evaluate(points, solver):
        a = points["a"]
        if bad == "omits an output":
            return {"x": a, "status": np.zeros(len(a))}
        return {"x": np.zeros(len(a) + 1), "y": a, "status": np.zeros(len(a))}

    analysis = _analysis(evaluate)
    out = evaluate_chunk(analysis, {"b": 1.0, "count": 1}, None, {"a": np.arange(3.0)},
                         analysis.outputs(None, None, None), {"x": (), "y": ()})
    assert out["status"].tolist() == [STATUS_EXCEPTION] * 3
    assert np.isnan(out["x"]).all() and np.isnan(out["y"]).all()


def test_finalize_evaluate_refuses_points_missing_a_swept_parameter(tmp_path: Path,
                                                                    monkeypatch) -> None:
    def finalize(axes, fixed, solver, grid, evaluate):
        evaluate({"a": np.array([1.0, 2.0])})  # forgets 'count', which is swept
        return Finalized()

    monkeypatch.setattr(toy_model, "MAP", toy_model.MAP.__class__(
        **{**toy_model.MAP.__dict__, "finalize": finalize}))
    case = _case()
    with pytest.raises(SolverError, match="needs values for the swept parameters count"):
        Engine(case, jobs=1).run(tmp_path / "out.h5")


def test_blas_limited_to_one_thread_per_worker(tmp_path: Path) -> None:
    blas = [pool for pool in threadpool_info() if pool.get("user_api") == "blas"]
    if not blas:
        pytest.skip("no BLAS library loaded by numpy")
    text = TOY.replace("analysis: map", "analysis: threads")
    case = _case(text)
    # control: the probe does see a thread count other than one
    with threadpool_limits(limits=2, user_api="blas"):
        probe = toy_model.THREADS.evaluate({"a": np.ones(2)}, None)
    assert probe["blas_threads"].tolist() == [2.0, 2.0]
    for jobs in (1, 2):
        result = Engine(case, jobs=jobs, chunk_size=5).run(tmp_path / f"jobs{jobs}.h5")
        np.testing.assert_array_equal(result.variables["blas_threads"], 1.0)
        assert result.failed == 0


def test_checkpoint_resume_reuses_exactly_the_saved_chunks(tmp_path: Path) -> None:
    case = _case()
    output = tmp_path / "out.h5"
    clean = Engine(case, jobs=1, chunk_size=3).run(output)
    partial = partial_directory(output)
    chunks = sorted(partial.glob("chunk_*.npz"))
    assert len(chunks) == 14  # ceil(40 / 3)
    for chunk in chunks[::2]:
        chunk.unlink()
    resumed = Engine(case, jobs=1, chunk_size=3).run(output, resume=True)
    assert resumed.resumed_chunks == 7
    for name, values in clean.variables.items():
        np.testing.assert_array_equal(values, resumed.variables[name])


def test_chunks_numpy_savez_wrote_are_reused(tmp_path: Path) -> None:
    # what stabmap wrote before sweep.archive (fb11d62 and earlier): an
    # interrupted run of that version resumes in this one
    case = _case()
    output = tmp_path / "out.h5"
    clean = Engine(case, jobs=1, chunk_size=3).run(output)
    chunks = sorted(partial_directory(output).glob("chunk_*.npz"))
    for chunk in chunks:
        with np.load(chunk) as archive:
            values = {name: archive[name] for name in archive.files}
        with chunk.open("wb") as handle:
            np.savez(handle, **values)
    resumed = Engine(case, jobs=1, chunk_size=3).run(output, resume=True)
    assert resumed.resumed_chunks == len(chunks) == 14
    for name, values in clean.variables.items():
        np.testing.assert_array_equal(values, resumed.variables[name])


def _damage(chunk: Path, kind: str) -> None:
    data = chunk.read_bytes()
    if kind == "garbage":
        chunk.write_bytes(b"not an npz archive")
    elif kind == "empty":  # what a machine crash can leave after a rename
        chunk.write_bytes(b"")
    elif kind == "truncated":
        chunk.write_bytes(data[:len(data) // 2])
    elif kind == "bit-flip":
        chunk.write_bytes(data[:100] + bytes([data[100] ^ 0xFF]) + data[101:])
    elif kind == "wrong-length":
        with np.load(chunk) as archive:
            values = {name: archive[name][:1] for name in archive.files}
        np.savez(chunk, **values)
    elif kind == "missing-variable":
        with np.load(chunk) as archive:
            values = {name: archive[name] for name in archive.files if name != "stable"}
        np.savez(chunk, **values)
    elif kind == "index-out-of-range":
        chunk.rename(chunk.with_name("chunk_000099.npz"))


@pytest.mark.parametrize("kind", ["garbage", "empty", "truncated", "bit-flip",
                                  "wrong-length", "missing-variable",
                                  "index-out-of-range"])
def test_damaged_chunk_is_recomputed(tmp_path: Path, kind: str) -> None:
    case = _case()
    output = tmp_path / "out.h5"
    clean = Engine(case, jobs=1, chunk_size=4).run(output)
    chunk = sorted(partial_directory(output).glob("chunk_*.npz"))[2]
    with chunk.open("rb") as handle:  # np.savez adds .npz to names without it
        assert handle.read(2) == b"PK"
    _damage(chunk, kind)
    resumed = Engine(case, jobs=1, chunk_size=4).run(output, resume=True)
    assert resumed.resumed_chunks == 9
    for name, values in clean.variables.items():
        np.testing.assert_array_equal(values, resumed.variables[name])


def test_manifest_mismatch_refused_and_chunks_kept(tmp_path: Path) -> None:
    output = tmp_path / "out.h5"
    Engine(_case(), jobs=1, chunk_size=4).run(output)
    partial = partial_directory(output)
    before = sorted(partial.iterdir())
    other = _case(TOY.replace("b: 2.0", "b: 2.5"))
    with pytest.raises(CaseError, match=r"differs in parameters\.b \(2\.0 then, 2\.5 now\)"):
        Engine(other, jobs=1, chunk_size=4).run(output, resume=True)
    assert sorted(partial.iterdir()) == before
    manifest = json.loads((partial / "manifest.json").read_text())
    assert set(manifest) == {"case_sha256", "stabmap_version", "points", "chunk_points",
                             "model", "analysis", "case"}


def test_fresh_start_clears_an_old_checkpoint(tmp_path: Path) -> None:
    output = tmp_path / "out.h5"
    partial = partial_directory(output)
    partial.mkdir()
    (partial / "manifest.json").write_text('{"case_sha256": "old"}')
    (partial / "chunk_000000.npz").write_bytes(b"stale")
    (partial / ".chunk_000001.99999999.tmp").write_bytes(b"a killed writer's")
    checkpoint = Checkpoint(output, {"case_sha256": "x"})
    assert checkpoint.start(resume=False) == {}
    assert sorted(p.name for p in partial.iterdir()) == ["manifest.json"]


@pytest.mark.parametrize("resume", [False, True])
def test_chunks_without_manifest_are_refused_not_deleted(tmp_path: Path,
                                                         resume: bool) -> None:
    # stabmap writes the manifest before any chunk, so chunks without one are
    # not provably its own (issue 10: they were deleted silently)
    output = tmp_path / "out.h5"
    partial = partial_directory(output)
    partial.mkdir()
    (partial / "chunk_000000.npz").write_bytes(b"whose?")
    with pytest.raises(CaseError, match="no manifest.json"):
        Checkpoint(output, {"case_sha256": "x"}).start(resume=resume)
    assert sorted(p.name for p in partial.iterdir()) == ["chunk_000000.npz"]


def test_discard_checkpoint(tmp_path: Path) -> None:
    output = tmp_path / "out.h5"
    engine = Engine(_case(), jobs=1)
    engine.run(output)
    assert partial_directory(output).is_dir()
    engine.discard_checkpoint()
    assert not partial_directory(output).exists()


def test_finalize_evaluate_takes_structured_parameters_from_the_case(tmp_path: Path,
                                                                     monkeypatch) -> None:
    """A finalize that passes every fixed value along, structured ones included
    (as spinning-rocket's does), gets the same numbers as the grid."""
    from stabmap.models.base import Parameter

    seen = {}

    def finalize(axes, fixed, solver, grid, evaluate):
        points = {**fixed, "a": np.array([1.0, 2.0]),
                  "count": np.array([1, 1]), "b": np.full(2, fixed["b"])}
        seen.update(evaluate(points))
        return Finalized()

    table = Parameter("table", [1.0], "1", "a structured parameter", kind=object,
                      sweepable=False, schema=list[float])
    analysis = toy_model.MAP.__class__(**{**toy_model.MAP.__dict__, "finalize": finalize,
                                          "parameters": [*toy_model.PARAMETERS, table]})
    monkeypatch.setattr(toy_model, "MAP", analysis)
    result = Engine(_case(), jobs=1).run(tmp_path / "out.h5")
    assert seen["status"].tolist() == [0, 0]
    np.testing.assert_array_equal(seen["growth_rate"], result.variables["growth_rate"][:2, 0])


@pytest.mark.parametrize("pieces", [0, 2])
def test_finalize_batch_shared_between_threads_is_bitwise_one_call(pieces: int) -> None:
    """With worker threads, a finalize batch is split between them (every
    second point to one thread; beyond a piece per thread, every fourth
    point to one of four shares); a point's result does not depend on its
    batch, so the outputs are those of one call with the whole batch."""
    from stabmap.case import load_case
    from stabmap.sweep.engine import FINALIZE_LOCAL_PIECE_POINTS, THREAD_SHARE_POINTS, Engine

    case = load_case(Path(__file__).parents[1] / "regression" / "cases"
                     / "beal_pulsating_small.yaml")
    rng = np.random.default_rng(3)
    # uneven shares
    count = 2 * THREAD_SHARE_POINTS + 33 + pieces * FINALIZE_LOCAL_PIECE_POINTS
    points = {"thrust": rng.uniform(0.5, 26.5, count),
              "forcing_frequency": rng.uniform(0.05, 7.0, count)}
    points = {name: values for name, values in points.items() if name in case.axes}
    assert len(points) == 2
    engine = Engine(case, jobs=2)
    alone = engine._evaluator(parallel=False)(points)
    executor, calls = _counting_executor(engine)
    try:
        shared = engine._evaluator(parallel=True)(points)
    finally:
        executor.close()
    assert calls == [1]
    assert shared.keys() == alone.keys()
    for name, values in alone.items():
        np.testing.assert_array_equal(shared[name], values, err_msg=name)


def _counting_executor(engine: Engine) -> tuple[ThreadExecutor, list[int]]:
    """A 2-thread executor installed as ``engine``'s run executor, and the list
    that gets one entry per stream opened on it."""
    executor = ThreadExecutor(2)
    calls: list[int] = []
    stream = executor.imap_unordered

    def counted(function, arguments):  # noqa: ANN001, ANN202
        calls.append(1)
        return stream(function, arguments)

    executor.imap_unordered = counted  # type: ignore[method-assign]
    engine._run_executor = executor
    return executor, calls


def test_finalize_tasks_run_on_the_workers_in_order() -> None:
    """``evaluate.tasks`` runs independent finalize work on the run's executor (one
    stream for all tasks) and returns the results in the order of the arguments;
    outside a run, or not parallel, in this process."""

    engine = Engine(_case(), jobs=2)
    arguments = [(base, 3) for base in range(7)]
    expected = [pow(*a) for a in arguments]
    assert engine._evaluator(parallel=False).tasks(pow, arguments) == expected  # type: ignore[attr-defined]
    executor, calls = _counting_executor(engine)
    try:
        assert engine._evaluator(parallel=True).tasks(pow, arguments) == expected  # type: ignore[attr-defined]
    finally:
        executor.close()
    assert calls == [1]
