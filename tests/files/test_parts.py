"""A result file taken apart: the grid part gives one row per grid point.

Real outputs of every model x analysis (``tests/files/cases``), opened with
``stabmap.store.open_dataset(path, part=...)``; docs/reliability.md points here.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import xarray

import stabmap
from stabmap.errors import ResultError
from stabmap.store import open_dataset
from tests.files.conftest import CASE_NAMES

# the two ways to open a part: stabmap.open_result (into memory) and the lazy
# stabmap.store.open_dataset; both must split a file the same way
OPENERS = {"open_result": stabmap.open_result, "open_dataset": open_dataset}


def test_every_model_and_analysis_has_a_case() -> None:
    from stabmap.models import ANALYSES

    expected = {f"{model}_{analysis}".replace("-", "_") for model, analysis in ANALYSES
                if model != "toy"}
    # plus the SI variants of a real vehicle (parameters.structure)
    assert expected == {name for name in CASE_NAMES if not name.endswith("_structure")}


@pytest.mark.parametrize("opener", OPENERS)
@pytest.mark.parametrize("name", CASE_NAMES)
def test_grid_part_gives_one_row_per_point(results: dict[str, Path], name: str,
                                           opener: str) -> None:
    whole = xarray.open_dataset(results[name], engine="h5netcdf")
    axes = list(whole.attrs["axes"]) if not isinstance(whole.attrs["axes"], str) else [
        whole.attrs["axes"]]
    points = math.prod(whole.sizes[axis] for axis in axes)
    grid = OPENERS[opener](results[name], part="grid")
    frame = grid.to_dataframe()
    assert len(frame) == points
    assert list(frame.index.names) == axes
    assert "status" in frame.columns
    for column in frame.columns:  # the grid's values, in the file's order (NaN = NaN)
        expected = whole[column].transpose(*axes).values.ravel()
        assert frame[column].to_numpy().tolist() == pytest.approx(
            expected.tolist(), nan_ok=True, rel=0, abs=0), column


@pytest.mark.parametrize("name", CASE_NAMES)
def test_parts_split_the_file(results: dict[str, Path], name: str) -> None:
    whole = open_dataset(results[name])
    grid = open_dataset(results[name], part="grid")
    products = open_dataset(results[name], part="products")
    assert set(grid.data_vars) | set(products.data_vars) == set(whole.data_vars)
    assert not set(grid.data_vars) & set(products.data_vars)
    for variable in products.data_vars.values():  # each product converts on its own
        if variable.ndim:  # a scalar product (a value per case) is no table
            assert len(variable.to_dataframe()) == variable.size


@pytest.mark.parametrize("opener", OPENERS)
@pytest.mark.parametrize("name", CASE_NAMES)
def test_parts_together_are_the_whole_file(results: dict[str, Path], name: str,
                                           opener: str) -> None:
    # every variable and coordinate of the file is in one part or the other,
    # with its values and attributes: a coordinate no grid variable uses (the
    # labels `branch` of wing-rock's branch_id) belongs to the products
    whole = xarray.open_dataset(results[name], engine="h5netcdf")
    grid = OPENERS[opener](results[name], part="grid")
    products = OPENERS[opener](results[name], part="products")
    assert set(grid.variables) | set(products.variables) == set(whole.variables)
    assert set(grid.coords) | set(products.coords) == set(whole.coords)
    for part in (grid, products):
        for variable_name, variable in part.variables.items():
            xarray.testing.assert_identical(variable, whole.variables[variable_name])
        assert part.attrs.keys() == whole.attrs.keys()
        for key, value in whole.attrs.items():  # NaN attributes (a flutter speed not found)
            expected = np.asarray(value)
            equal_nan = expected.dtype.kind in "fc"
            assert np.array_equal(np.asarray(part.attrs[key]), expected,
                                  equal_nan=equal_nan), key


def test_branch_labels_are_in_the_products(results: dict[str, Path]) -> None:
    # branch_id (products) is a position along the string coordinate `branch`
    products = open_dataset(results["wing_rock_amplitude"], part="products")
    assert products["branch"].attrs["long_name"] == "how each continued branch was started"
    assert "branch_id" in products
    assert int(products["branch_id"].max()) < products.sizes["branch"]


@pytest.mark.parametrize("opener", OPENERS)
def test_unknown_part_is_one_line(results: dict[str, Path], opener: str) -> None:
    path = results[CASE_NAMES[0]]
    with pytest.raises(ResultError, match=r"part='edges': expected one of grid, products"):
        OPENERS[opener](path, part="edges")


def test_missing_file_is_one_line(tmp_path: Path) -> None:
    with pytest.raises(ResultError, match="no such file"):
        open_dataset(tmp_path / "absent.h5", part="grid")
