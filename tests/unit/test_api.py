"""The Python API: stabmap.run / open_result / plot, case dicts, no files left behind."""

from __future__ import annotations

import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import yaml

import stabmap
from stabmap.api import case_text, load
from stabmap.store import read_result
from tests.toy_model import registered

TOY = {
    "model": "toy",
    "analysis": "map",
    "parameters": {"b": 2.0},
    "sweep": {"a": {"start": 1.0, "stop": 8.0, "num": 8}, "count": {"values": [1, 2]}},
}


@pytest.fixture(autouse=True)
def _toy() -> Iterator[None]:
    with registered():
        yield


@pytest.fixture
def work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """An empty working directory, and a private temporary directory."""
    monkeypatch.chdir(tmp_path)
    scratch = tmp_path.parent / (tmp_path.name + "-scratch")
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    return tmp_path


def test_in_memory_run_leaves_nothing_on_disk(work: Path) -> None:
    result = stabmap.run(TOY, jobs=1)
    assert list(work.iterdir()) == []
    assert list(Path(tempfile.gettempdir()).iterdir()) == []  # checkpoints removed
    assert result["growth_rate"].dims == ("a", "count")
    assert result["growth_rate"].attrs["units"] == "1"
    np.testing.assert_array_equal(result["growth_rate"].sel(count=1).values[:3],
                                  [1.0, 3.0, 5.0])  # a * b - 1 at a = 1, 2, 3


def test_dict_and_file_of_the_same_case_give_the_same_result(work: Path) -> None:
    (work / "toy.yaml").write_text(yaml.safe_dump({**TOY, "name": "case"}))
    from_file = stabmap.run("toy.yaml", output="file.h5")
    from_dict = stabmap.run(TOY, output="dict.h5")
    assert from_file.attrs["case_sha256"] == from_dict.attrs["case_sha256"]
    for name in from_file.variables:
        assert np.array_equal(from_file[name].values, from_dict[name].values,
                              equal_nan=True), name
    assert sorted(p.name for p in work.iterdir()) == ["dict.h5", "file.h5", "toy.yaml"]


def test_numpy_values_in_a_dict_and_the_stored_case_text(work: Path) -> None:
    case = {**TOY, "sweep": {"a": {"values": np.linspace(1.0, 3.0, 3)},
                             "count": {"values": np.array([1, 2])}}}
    validated = load(case)
    np.testing.assert_array_equal(validated.axes["a"], [1.0, 2.0, 3.0])
    # the stored text reads back to the same validated case
    assert load(yaml.safe_load(case_text(case))).sha256 == validated.sha256
    # a string the case loader would read as a number stays a string
    assert yaml.safe_load(case_text({"name": "0o17"}))["name"] == "0o17"
    assert "'0o17'" in case_text({"name": "0o17"})


@pytest.mark.parametrize(("change", "named"), [
    ({"sweep": {"a": {"start": 1.0, "stop": 2.0, "num": 0}}}, "sweep.a.num: expected"),
    ({"parameters": {"b": "two"}}, "parameters.b: expected a number; got 'two'"),
    ({"parameters": {"b": -1.0}}, "parameters.b: expected a number >= 0"),
    ({"solver": {"delays": 1.0}}, "solver.delays: unknown key"),
    ({"sweep": {"a": {"values": [1.0, object()]}}}, "sweep.a.values[1]: object"),
])
def test_a_bad_dict_field_raises_case_error_naming_its_key_path(
        work: Path, change: dict[str, object], named: str) -> None:
    with pytest.raises(stabmap.CaseError) as raised:
        stabmap.run({**TOY, **change})
    message = str(raised.value)
    assert message.startswith("<case dict>: ") and named in message, message
    assert list(work.iterdir()) == []


def test_zero_dimensional_arrays_and_numpy_strings_are_their_scalars(work: Path) -> None:
    """A 0-d array is its scalar and np.str_ a str (val10: TypeError and
    yaml's RepresenterError before)."""
    case = {**TOY, "model": np.str_("toy"), "parameters": {"b": np.array(2.0)},
            "sweep": {"a": {"values": np.array(1.0)}, "count": {"values": [1]}}}
    # a single value for values is refused by the schema as a list would be,
    # with a CaseError naming it, not a TypeError from iterating a 0-d array
    with pytest.raises(stabmap.CaseError, match=r"sweep\.a\.values: expected a valid list"):
        load(case)
    case["sweep"]["a"] = {"values": [np.array(1.0), np.array(3.0)]}
    validated = load(case)
    assert validated.model == "toy" and type(validated.model) is str
    assert validated.fixed["b"] == 2.0
    np.testing.assert_array_equal(validated.axes["a"], [1.0, 3.0])


def _nested(depth: int) -> dict[str, object]:
    inner: dict[str, object] = {}
    outer = inner
    for _ in range(depth):
        inner["x"] = {}
        inner = inner["x"]  # type: ignore[assignment]
    return outer


def test_a_dict_nested_too_deep_or_holding_itself_is_a_case_error(work: Path) -> None:
    """RecursionError before (val10)."""
    with pytest.raises(stabmap.CaseError, match=r"^<case dict>: parameters(\.x)+: nested "
                       r"more than 64 levels deep; expected a small case$"):
        load({**TOY, "parameters": _nested(3000)})
    looped: dict[str, object] = {"b": 2.0}
    looped["self"] = looped
    with pytest.raises(stabmap.CaseError, match=r"^<case dict>: parameters\.self: holds "
                       r"itself \(a cycle\); expected a tree of values$"):
        load({**TOY, "parameters": looped})
    listed: list[object] = [1.0]
    listed.append(listed)
    with pytest.raises(stabmap.CaseError, match=r"sweep\.a\.values\[1\]: holds itself"):
        load({**TOY, "sweep": {"a": {"values": listed}}})
    # the same dict twice, side by side, is no cycle
    shared = {"start": 1.0, "stop": 2.0, "num": 2}
    assert load({**TOY, "sweep": {"a": shared, "count": {"values": [1]}}}).axes["a"].size == 2
    assert load({**TOY, "parameters": _nested(0) | {"b": 2.0}}).fixed["b"] == 2.0


def test_output_resume_overwrite_and_plot(work: Path) -> None:
    first = stabmap.run(TOY, output="out/toy.h5", plot=True)
    assert (work / "out" / "toy.png").is_file()
    with pytest.raises(stabmap.CaseError, match="exists; expected --overwrite"):
        stabmap.run(TOY, output="out/toy.h5")
    again = stabmap.run(TOY, output="out/toy.h5", overwrite=True)
    assert first.equals(again)
    with pytest.raises(stabmap.CaseError, match="resume=True"):
        stabmap.run(TOY, resume=True)
    with pytest.raises(stabmap.CaseError, match="plot=True"):
        stabmap.run(TOY, plot=True)


def test_open_result_is_the_file(work: Path) -> None:
    stabmap.run(TOY, output="toy.h5")
    dataset = stabmap.open_result("toy.h5")
    stored = read_result("toy.h5")
    for name, values in stored.data.items():
        assert np.array_equal(dataset[name].values, values, equal_nan=True), name
        assert dataset[name].dims == stored.dims[name], name
        assert dataset[name].attrs["units"] == stored.variable_attrs[name]["units"], name
    assert dataset.attrs["model"] == "toy" and dataset["status"].dtype == np.int8
    with pytest.raises(stabmap.ResultError, match="no such result file"):
        stabmap.open_result("missing.h5")


def test_plot_takes_a_dataset_or_a_file_and_returns_the_figure(work: Path) -> None:
    from matplotlib.figure import Figure

    result = stabmap.run(TOY, output="toy.h5")
    figure = stabmap.plot(result)
    assert isinstance(figure, Figure) and figure.axes
    assert list(work.iterdir()) == [work / "toy.h5"]  # path=None: nothing written
    stabmap.plot("toy.h5", path="figures/toy.png")
    assert (work / "figures" / "toy.png").stat().st_size > 0
