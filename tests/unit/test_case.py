"""Case files: safe strict YAML, validation, normalisation, hashing.

The hostile fixtures (one file per hazard, through the CLI) are in
``tests/reliability/test_hostile_cases.py``; these are the loader's pieces.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import yaml

from stabmap.case import (
    MAX_CASE_BYTES,
    MAX_YAML_NODES,
    load_case,
    load_case_text,
    load_yaml,
    read_case_text,
)
from stabmap.errors import CaseError
from tests.toy_model import registered

TOY = """\
model: toy
analysis: map
parameters:
  b: 2.0
sweep:
  a: {start: 1, stop: 4, num: 4}
"""


@pytest.fixture(autouse=True)
def _toy() -> Iterator[None]:
    with registered():
        yield


def _error(text: str, tmp_path: Path | None = None) -> str:
    with pytest.raises(CaseError) as raised:
        load_case_text(text, "c.yaml", working=tmp_path)
    message = str(raised.value)
    assert "\n" not in message
    return message


@pytest.mark.parametrize("text, value", [
    ("1e-6", 1e-6), ("1E6", 1e6), ("-2e+3", -2000.0), ("1.5", 1.5), (".5", 0.5),
    ("5.", 5.0), ("1.0e-3", 1e-3), (".inf", float("inf")), ("-.inf", float("-inf")),
])
def test_yaml_12_floats(text: str, value: float) -> None:
    loaded = load_yaml(f"x: {text}")[0]["x"]
    assert type(loaded) is float and loaded == value


@pytest.mark.parametrize("text, value", [
    ("17", 17), ("017", 17), ("-3", -3), ("+5", 5), ("0o17", 15), ("0x1F", 31), ("0", 0),
])
def test_yaml_12_integers(text: str, value: int) -> None:
    loaded = load_yaml(f"x: {text}")[0]["x"]
    assert type(loaded) is int and loaded == value


@pytest.mark.parametrize("text", ["1:30", "1_000", "0b101", "1e", "e5"])
def test_yaml_11_number_forms_are_strings(text: str) -> None:
    # a string is then refused where a number is due, never misread as one
    assert load_yaml(f"x: {text}")[0]["x"] == text


def test_yaml_11_sexagesimal_refused_as_parameter() -> None:
    message = _error(TOY.replace("b: 2.0", "b: 1:30"))
    assert message == "c.yaml:4: parameters.b: expected a number; got '1:30'"


@pytest.mark.parametrize("text, expected", [
    ("!!float 0x10", "expected a number; got '0x10'"),
    ("!!float abc", "expected a number; got 'abc'"),
    ("!!float ''", "expected a number; got ''"),
    ("!!bool maybe", "expected true or false; got 'maybe'"),
    ("!!bool ''", "expected true or false; got ''"),
])
def test_an_explicit_number_or_bool_tag_on_other_text_is_refused_in_one_line(
        text: str, expected: str) -> None:
    """``!!float 0x10`` and ``!!bool maybe`` were internal errors (ValueError,
    KeyError, IndexError from PyYAML's constructors: exit 1 with a traceback),
    as ``!!int abc`` is not."""
    with pytest.raises(CaseError) as caught:
        load_yaml(f"x: {text}", "c.yaml")
    assert str(caught.value) == f"c.yaml:1: not valid YAML ({expected})"


def test_nan_is_a_float_and_refused() -> None:
    assert np.isnan(load_yaml("x: .nan")[0]["x"])
    assert "expected a finite number" in _error(TOY.replace("b: 2.0", "b: .nan"))


def test_node_bomb_without_aliases_refused_fast() -> None:
    text = "x: [" + ",".join(["0"] * (MAX_YAML_NODES + 10)) + "]"
    assert len(text) < MAX_CASE_BYTES
    started = time.process_time()
    with pytest.raises(CaseError, match=f"more than {MAX_YAML_NODES} YAML nodes"):
        load_yaml(text, "c.yaml")
    # the exit-2-in-a-second promise; CPU time, robust on a loaded runner (the
    # pure-Python parser took 20 s here; libyaml's takes about 0.25 s).  A PyYAML
    # built without libyaml (from source without its headers) has only the
    # pure-Python parser: refused all the same, but not in a second
    # (docs/reliability.md)
    if yaml.__with_libyaml__:
        assert time.process_time() - started < 1.0


def test_oversized_file_refused(tmp_path: Path) -> None:
    path = tmp_path / "big.yaml"
    path.write_text("# " + "x" * MAX_CASE_BYTES)
    with pytest.raises(CaseError, match="expected a case file under"):
        read_case_text(path)


def test_directory_as_case_file_refused(tmp_path: Path) -> None:
    with pytest.raises(CaseError, match="is a directory; expected a case file"):
        read_case_text(tmp_path)


def test_line_numbers_point_at_the_offending_key() -> None:
    text = "\n".join(["model: toy", "analysis: map", "sweep:", "  a:", "    start: 1",
                      "    stop: 4", "    num: -1"]) + "\n"
    assert _error(text) == "c.yaml:7: sweep.a.num: expected an integer >= 1; got -1"


def test_defaults_filled_and_name_from_stem(tmp_path: Path) -> None:
    (tmp_path / "my-case.yaml").write_text(TOY)
    case = load_case(tmp_path / "my-case.yaml", working=tmp_path)
    assert case.name == "my-case"
    assert case.fixed == {"b": 2.0, "count": 1}
    assert str(case.output_file) == "results/my-case.h5"
    assert str(case.figure_file) == "results/my-case.png"
    assert case.solver.delay == 0.0 and case.solver.harmonics == 3
    assert case.shape == (4,) and case.size == 4


@pytest.mark.parametrize("axis, values", [
    ("{start: 1, stop: 4, num: 4}", [1, 2, 3, 4]),
    ("{start: 1, stop: 2, step: 0.25}", [1, 1.25, 1.5, 1.75, 2]),
    ("{start: 2, stop: 1, step: -0.5}", [2, 1.5, 1]),
    ("{start: 1, stop: 100, num: 3, spacing: log}", [1, 10, 100]),
    ("{values: [3, 1.5]}", [3, 1.5]),
    ("{start: 1, stop: 1, num: 1}", [1]),
])
def test_axis_forms(axis: str, values: list[float]) -> None:
    case = load_case_text(TOY.replace("{start: 1, stop: 4, num: 4}", axis), "c.yaml")
    np.testing.assert_allclose(case.axes["a"], values, rtol=1e-15)  # exact up to rounding


def test_integer_axis_kept_integer() -> None:
    case = load_case_text(TOY.replace("a: {start: 1, stop: 4, num: 4}",
                                      "count: {start: 1, stop: 5, step: 2}"), "c.yaml")
    assert case.axes["count"].dtype == np.int64
    assert case.axes["count"].tolist() == [1, 3, 5]
    assert _error(TOY.replace("a: {start: 1, stop: 4, num: 4}",
                              "count: {start: 1, stop: 2, num: 3}")) == \
        "c.yaml:6: sweep.count: expected an integer; got 1.5"


def test_parameter_both_fixed_and_swept_refused() -> None:
    message = _error(TOY.replace("b: 2.0", "a: 2.0"))
    assert message == "c.yaml:4: parameters.a: is also a sweep axis; expected it in one place"


def test_hash_ignores_formatting_but_not_values() -> None:
    base = load_case_text(TOY, "c.yaml").sha256
    reformatted = ("# same case\nanalysis: map\nmodel: toy\nsweep:\n  a:\n    num: 4\n"
                   "    start: 1.0\n    stop: 4\nparameters: {b: 2, count: 1}\n")
    assert load_case_text(reformatted, "c.yaml").sha256 == base
    for changed in (TOY.replace("b: 2.0", "b: 2.0000001"),
                    TOY.replace("num: 4", "num: 5"),
                    TOY + "solver: {harmonics: 4}\n",
                    TOY + "solver: {delay: 0.5}\n",
                    TOY.replace("b: 2.0", "b: 2.0\n  count: 2")):
        assert load_case_text(changed, "c.yaml").sha256 != base


def test_output_paths(tmp_path: Path) -> None:
    ok = load_case_text(TOY + "output: {file: deep/er/x.h5}\n", "c.yaml", working=tmp_path)
    assert str(ok.output_file) == "deep/er/x.h5"
    assert str(ok.figure_file) == "deep/er/x.png"
    inside = load_case_text(TOY + f"output: {{file: {tmp_path}/x.h5}}\n", "c.yaml",
                            working=tmp_path)
    assert inside.output_file == tmp_path / "x.h5"  # absolute but inside: allowed
    (tmp_path / "link").symlink_to(tmp_path.parent)
    assert "leaves the working directory" in _error(
        TOY + "output: {file: link/x.h5}\n", tmp_path)  # a symlink out is still out
    assert "is a directory" in _error(TOY + "output: {file: results/}\n", tmp_path)


def test_unknown_model_lists_registered_ones() -> None:
    message = _error(TOY.replace("model: toy", "model: toyy"))
    assert message.startswith("c.yaml:1: model: expected one of: ")
    assert "toy" in message and message.endswith("got 'toyy'")
