"""The HDF5 store: contract layout, round trip, atomic publication."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import h5py
import numpy as np
import pytest

from stabmap import __version__, store
from stabmap.case import load_case_text
from stabmap.errors import ResultError
from stabmap.store import read_result, write_result
from stabmap.sweep.engine import Engine
from tests.toy_model import registered

TOY = """\
model: toy
analysis: map
parameters: {b: 2.0}
sweep:
  a: {start: 10, stop: 20, num: 11}
  count: {values: [1, 2]}
"""


@pytest.fixture(autouse=True)
def _toy() -> Iterator[None]:
    with registered():
        yield


@pytest.fixture
def result(tmp_path: Path):
    case = load_case_text(TOY, "toy.yaml", working=tmp_path)
    return Engine(case, jobs=1).run(tmp_path / "scratch.h5")


def test_layout_follows_the_contract(result, tmp_path: Path) -> None:
    path = tmp_path / "out.h5"
    write_result(result, path)
    with h5py.File(path, "r") as handle:
        for axis in ("a", "count", "harmonic", "edge_index"):
            assert handle[axis].is_scale and handle[axis].ndim == 1
        assert handle["count"].dtype.kind == "i"
        status = handle["status"]
        assert status.dtype == np.int8 and status.shape == (11, 2)
        assert [dim[0].name for dim in status.dims] == ["/a", "/count"]
        assert [dim[0].name for dim in handle["spectrum"].dims] == ["/a", "/count",
                                                                    "/harmonic"]
        for name in ("growth_rate", "stable", "spectrum", "status", "edge", "a"):
            assert "units" in handle[name].attrs and "long_name" in handle[name].attrs
        attrs = handle.attrs
        assert attrs["model"] == "toy" and attrs["analysis"] == "map"
        assert attrs["stabmap_version"] == __version__
        assert attrs["case_sha256"] == result.case.sha256
        assert attrs["case_yaml"] == TOY
        assert attrs["created"].endswith("+00:00")
        assert attrs["failed_points"] == 6  # a = 13, 17, 19 at both counts
        codes = json.loads(attrs["status_codes"])
        assert codes["1"] == "solver raised an exception at this point"
        # CF syntax: one word per flag value, in the order of flag_values
        meanings = status.attrs["flag_meanings"].split(" ")
        values = list(status.attrs["flag_values"])
        assert meanings[values.index(1)] == "solver_raised_an_exception_at_this_point"
        assert status.attrs["flag_values"].dtype == status.dtype


def test_round_trip(result, tmp_path: Path) -> None:
    path = tmp_path / "out.h5"
    write_result(result, path)
    back = read_result(path)
    assert back.model == "toy" and back.analysis == "map"
    assert back.axes == ("a", "count")
    assert back.parameters["b"] == 2.0
    assert back.dims["spectrum"] == ("a", "count", "harmonic")
    assert back.dims["edge"] == ("edge_index",)
    for name, values in result.variables.items():
        np.testing.assert_array_equal(back[name], values)
    assert back.variable_attrs["growth_rate"]["long_name"] == "a times b minus one"


def test_a_write_that_fails_half_way_leaves_the_old_file(result, tmp_path: Path,
                                                         monkeypatch) -> None:
    path = tmp_path / "out.h5"
    path.write_bytes(b"the previous complete result")

    def half(handle, result):
        handle["growth_rate"] = np.zeros(3)
        raise OSError("disk full")

    monkeypatch.setattr(store, "_fill", half)
    with pytest.raises(OSError, match="disk full"):
        write_result(result, path)
    assert path.read_bytes() == b"the previous complete result"
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "scratch.h5.partial") \
        == ["out.h5"]


def test_stale_temporaries_of_dead_writers_removed(result, tmp_path: Path) -> None:
    path = tmp_path / "out.h5"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    stale = tmp_path / f".out.h5.{int(dead.stdout)}.tmp"
    alive = tmp_path / f".out.h5.{os.getppid()}.tmp"  # a live writer's: not ours to touch
    unrelated = tmp_path / ".other.h5.1.tmp"
    for file in (stale, alive, unrelated):
        file.write_bytes(b"half")
    write_result(result, path)
    assert not stale.exists()
    assert alive.exists() and unrelated.exists()
    assert read_result(path).model == "toy"


def test_read_refuses_what_is_not_a_result(tmp_path: Path) -> None:
    (tmp_path / "text.h5").write_text("hello")
    with pytest.raises(ResultError, match="cannot open as HDF5"):
        read_result(tmp_path / "text.h5")
    with h5py.File(tmp_path / "bare.h5", "w") as handle:
        handle["x"] = [1.0]
    with pytest.raises(ResultError, match="root attribute 'model' missing"):
        read_result(tmp_path / "bare.h5")
    with pytest.raises(ResultError, match="cannot open as HDF5"):
        read_result(tmp_path / "absent.h5")


def test_inconsistent_variable_refused(result, tmp_path: Path) -> None:
    result.variables["growth_rate"] = np.zeros((3, 3))
    path = tmp_path / "out.h5"
    with pytest.raises(ResultError, match="growth_rate"):
        write_result(result, path)
    assert not path.exists()
    assert not list(tmp_path.glob(".out.h5.*"))
