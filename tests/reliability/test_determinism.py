"""The same case gives the same numbers: twice, any --jobs, any chunk size.

And the file is an ordinary netCDF4-style dataset: xarray opens it with
named dims and coords, and it converts to a pandas DataFrame.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import xarray
import yaml
from typer.testing import CliRunner

from stabmap.cli import app

CASE = """\
model: toy
analysis: map
parameters: {count: 2}
sweep:
  a: {start: 0.5, stop: 31.5, num: 63}
  b: {values: [0.25, 1.0, 4.0]}
solver: {harmonics: 4}
output: {file: out.h5}
"""
# 189 points: chunk sizes 1 and 50 cut the grid differently (50 leaves a
# ragged last chunk); the default is ceil(189 / 16) = 12.
RUNS = {
    "first": ["--jobs", "1"],
    "again": ["--jobs", "1"],
    "two-jobs": ["--jobs", "2"],
    "chunk-1": ["--jobs", "2", "--chunk-size", "1"],
    "chunk-50": ["--jobs", "1", "--chunk-size", "50"],
}


def _data(path: Path) -> dict[str, tuple[str, tuple[int, ...], bytes]]:
    """Every dataset's dtype, shape and raw bytes: bit-for-bit identity."""
    with h5py.File(path, "r") as handle:
        return {name: (str(handle[name].dtype), handle[name].shape, _bytes(handle[name][()]))
                for name in handle}


def _bytes(value: np.ndarray) -> bytes:
    # strings (object arrays) by their text: their raw bytes are pointers
    if value.dtype.kind == "O":
        return repr(value.tolist()).encode()
    return np.ascontiguousarray(value).tobytes()


@pytest.fixture(scope="module")
def outputs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    from tests.toy_model import registered

    work = tmp_path_factory.mktemp("determinism")
    (work / "case.yaml").write_text(CASE)
    paths = {}
    with registered(), pytest.MonkeyPatch.context() as patch:
        patch.chdir(work)
        for label, options in RUNS.items():
            result = CliRunner().invoke(app, ["run", "case.yaml", "-o", f"{label}.h5",
                                              "--no-plot", *options])
            assert result.exit_code == 3, result.output  # the toy's injected failures
            paths[label] = work / f"{label}.h5"
    return paths


@pytest.mark.parametrize("label", [label for label in RUNS if label != "first"])
def test_identical_data_variables(outputs: dict[str, Path], label: str) -> None:
    first, other = _data(outputs["first"]), _data(outputs[label])
    assert set(first) == set(other)
    for name in first:
        assert first[name] == other[name], f"{name} differs between 'first' and {label!r}"


@pytest.mark.parametrize("label", ["again", "two-jobs"])
def test_compare_command_agrees_exactly(outputs: dict[str, Path], label: str) -> None:
    result = CliRunner().invoke(app, ["compare", str(outputs["first"]), str(outputs[label]),
                                      "--rtol", "0", "--atol", "0"])
    assert result.exit_code == 0, result.output
    assert "equal" in result.stdout


def test_xarray_opens_with_named_dims_and_coords(outputs: dict[str, Path]) -> None:
    with xarray.open_dataset(outputs["first"], engine="h5netcdf") as dataset:
        assert not [dim for dim in dataset.dims if str(dim).startswith("phony_dim")]
        assert dict(dataset.sizes) == {"a": 63, "b": 3, "harmonic": 4, "edge_index": 2}
        assert {"a", "b", "harmonic", "edge_index"} <= set(dataset.coords)
        np.testing.assert_array_equal(dataset["b"].values, [0.25, 1.0, 4.0])
        assert dataset["growth_rate"].dims == ("a", "b")
        assert dataset["spectrum"].dims == ("a", "b", "harmonic")
        assert dataset["status"].dims == ("a", "b")
        assert dataset["status"].dtype == np.int8
        for name, variable in dataset.data_vars.items():
            assert "units" in variable.attrs and "long_name" in variable.attrs, name
        assert dataset.attrs["model"] == "toy" and dataset.attrs["analysis"] == "map"
        for key in ("stabmap_version", "case_sha256", "case_yaml", "created"):
            assert key in dataset.attrs
        point = dataset["growth_rate"].sel(a=2.5, b=4.0)
        assert float(point) == 2.5 * 4.0 - 1.0

        frame = dataset[["growth_rate", "stable", "status"]].to_dataframe()
        assert list(frame.index.names) == ["a", "b"]
        assert len(frame) == 63 * 3
        assert frame.loc[(2.5, 4.0), "growth_rate"] == 9.0
        spectrum = dataset["spectrum"].to_dataframe()
        assert list(spectrum.index.names) == ["a", "b", "harmonic"]
        assert len(spectrum) == 63 * 3 * 4
        whole = dataset.to_dataframe()  # every variable, broadcast over all dims
        assert len(whole) == 63 * 3 * 4 * 2


STRUCTURE_ROOT = Path(__file__).resolve().parents[2]
API_RUN = "import sys, stabmap; stabmap.run(sys.argv[1], output=sys.argv[2])"


def test_a_structure_case_through_the_api_is_the_console_run(tmp_path: Path) -> None:
    """A pulsating structure case in a fresh process through ``stabmap.run``
    gives the console's bytes.  The API's two grid threads first imported
    scipy.linalg at once, inside the one-thread BLAS limit; scipy's OpenBLAS
    kept two threads and the structure's modes moved by 3e-10, the stability
    margin by up to 1.6e-3 (the console starts OpenBLAS with one thread)."""
    case = yaml.safe_load((STRUCTURE_ROOT / "configs" / "sounding_rocket_pulsating.yaml")
                          .read_text())
    case["sweep"] = {"thrust": {"start": 1.0e5, "stop": 1.1e6, "num": 2},
                     "forcing_frequency": {"start": 0.5, "stop": 45.0, "num": 12}}
    case.pop("output")
    case_file = tmp_path / "structure.yaml"
    case_file.write_text(yaml.safe_dump(case))
    environment = {name: value for name, value in os.environ.items()
                   if not name.endswith("_NUM_THREADS")}
    console, api = tmp_path / "console.h5", tmp_path / "api.h5"
    subprocess.run([sys.executable, "-m", "stabmap", "run", str(case_file), "-o",
                    str(console), "--jobs", "2", "--no-plot", "--quiet"], check=True,
                   env=environment, cwd=tmp_path)
    subprocess.run([sys.executable, "-c", API_RUN, str(case_file), str(api)], check=True,
                   env=environment, cwd=tmp_path)
    assert _data(api) == _data(console)
