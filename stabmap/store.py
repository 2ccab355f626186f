"""HDF5 results: the writer and reader of the contract in DESIGN.md.

Files are netCDF4-compatible: every dimension has a coordinate dataset made a
dimension scale, every variable carries ``units`` and ``long_name``, and the
root carries provenance.  A result is written to a temporary file beside the
output, fsynced and renamed into place, so the output path never holds a
half-written file.
"""

from __future__ import annotations

import datetime as _datetime
import json
import os
import re
import stat
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from stabmap import __version__
from stabmap.errors import ResultError
from stabmap.result import Result
from stabmap.sweep.checkpoint import fsync_directory, naming, remove_stale_temporaries
from stabmap.sweep.engine import SweepResult

_STRING = h5py.string_dtype("utf-8")
CONVENTIONS = "CF-1.10"
INDEX_DTYPE = np.int32  # every integer coordinate: one type, as CF readers expect
# The paper each model implements, by title (CF ``references``).
REFERENCES: dict[str, str] = {
    "beam-thrust": "Beal, T. R., Dynamic Stability of a Flexible Missile under Constant "
                   "and Pulsating Thrusts",
    "wing-rock": "Analysis of the Two-Degree-of-Freedom Wing Rock in Advanced Aircraft",
    "spinning-rocket": "Tomita, B., On the Dynamic Stability of Rockets",
}
SOURCE_TITLES: dict[str, str] = {
    "beam-thrust": "flexible missile under constant and pulsating thrust",
    "wing-rock": "two-degree-of-freedom (roll-pitch) wing rock",
    "spinning-rocket": "spinning elastic rocket",
}
_FLAG_CHARACTERS = re.compile(r"[^A-Za-z0-9_.+@-]+")


def flag_meaning(text: str) -> str:
    """One CF flag meaning: a word of letters, digits and ``_ - . + @`` only
    (CF-1.10 section 3.5), e.g. ``response diverged (no attractor)`` ->
    ``response_diverged_no_attractor``."""
    word = _FLAG_CHARACTERS.sub("_", text.strip()).strip("_")
    return word or "undocumented"


def flag_attributes(codes: Mapping[int, str], dtype: Any) -> dict[str, Any]:
    """``flag_values`` (in the variable's type) and ``flag_meanings`` of a
    categorical variable whose codes mean ``codes``."""
    ordered = sorted(codes.items())
    return {"flag_values": np.array([code for code, _ in ordered], dtype=dtype),
            "flag_meanings": " ".join(flag_meaning(text) for _, text in ordered)}


def _attribute(value: Any) -> Any:
    if isinstance(value, str):
        return value
    if isinstance(value, (bool, np.bool_)):
        return np.int8(value)
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value):
        return np.array(value, dtype=_STRING)
    return value


def _dataset(group: h5py.Group, name: str, values: np.ndarray) -> h5py.Dataset:
    if values.dtype.kind == "U":
        return group.create_dataset(name, data=values.astype(object), dtype=_STRING)
    return group.create_dataset(name, data=values)


def _write_coordinate(handle: h5py.File, name: str, values: np.ndarray, units: str,
                      long_name: str) -> h5py.Dataset:
    values = np.asarray(values)
    if values.dtype.kind in "iub":
        values = values.astype(INDEX_DTYPE)
    dataset = _dataset(handle, name, values)
    if values.dtype.kind not in "US":  # a label coordinate has no units
        dataset.attrs["units"] = units
    dataset.attrs["long_name"] = long_name
    dataset.make_scale(name)
    return dataset


def _dims_of(result: SweepResult, name: str) -> tuple[str, ...]:
    description = result.descriptions.get(name)
    axes = tuple(result.case.axes)
    if description is None:  # status
        return axes
    return (axes + description.dims) if description.grid else description.dims


def write_result(result: SweepResult, path: Path) -> None:
    """Write a sweep result atomically to ``path`` (HDF5, netCDF4-compatible)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_temporaries(path)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        # built in memory and written by plain file I/O: a full disk is then one
        # OSError, where HDF5's own failed writes left its library unable to close
        # the file (RuntimeError) and the process crashing at exit (segfault).  The
        # image is the file HDF5 writes itself, with ~1 kB of its unreleased
        # allocation blocks at the end (Fig. 7: 2195278 instead of 2194766 bytes)
        with h5py.File(temporary, "w", driver="core", backing_store=False,
                       track_order=True) as handle:
            _fill(handle, result)
            handle.flush()
            image = handle.id.get_file_image()
        with naming(path), open(temporary, "wb") as raw:  # the message names the file
            raw.write(image)
            raw.flush()
            os.fsync(raw.fileno())
        del image
        os.replace(temporary, path)
        fsync_directory(path.parent)
    finally:
        temporary.unlink(missing_ok=True)


def _remove_stale_temporaries(path: Path) -> None:
    """Delete temporaries of ``path`` left by writers that were killed."""
    remove_stale_temporaries(path.parent, f".{path.name}.", ".tmp")


def _fill(handle: h5py.File, result: SweepResult) -> None:
    case = result.case
    # the coordinates written, by name: an h5py lookup by name costs about
    # 0.2 ms, and every variable looks up each of its dims twice
    scales: dict[str, h5py.Dataset] = {}
    lengths: dict[str, int] = {}
    for parameter in case.analysis.parameters:
        if parameter.name in case.axes:
            # an analysis may restate an axis in the case's units (a structure's
            # thrust in N): same values, its units and long name
            restated = result.coordinates.get(parameter.name)
            units, long_name = ((restated.units, restated.long_name) if restated is not None
                                else (parameter.units, parameter.long_name))
            scales[parameter.name] = _write_coordinate(
                handle, parameter.name, case.axes[parameter.name], units, long_name)
    for coordinate in result.coordinates.values():
        if coordinate.name not in scales and coordinate.name not in handle:
            scales[coordinate.name] = _write_coordinate(
                handle, coordinate.name, coordinate.values, coordinate.units,
                coordinate.long_name)
    for name, values in result.variables.items():
        dims = _dims_of(result, name)
        values = np.asarray(values)
        if values.ndim != len(dims):
            raise ResultError(f"variable {name!r} has shape {values.shape}; expected "
                              f"dims {dims}")
        for dim, length in zip(dims, values.shape, strict=True):
            if dim not in scales:
                if dim in handle:  # written as a variable before
                    scales[dim] = handle[dim]
                else:  # an index dimension without a coordinate
                    scales[dim] = _write_coordinate(handle, dim, np.arange(length), "1",
                                                    f"{dim} index")
            if dim not in lengths:  # .shape asks the HDF5 library each time
                lengths[dim] = scales[dim].shape[0]
            if lengths[dim] != length:
                raise ResultError(f"variable {name!r} dim {dim!r} has length {length}; "
                                  f"the coordinate has {lengths[dim]}")
        dataset = _dataset(handle, name, values)
        description = result.descriptions.get(name)
        if description is None:
            dataset.attrs["units"] = "1"
            dataset.attrs["long_name"] = "point status (0 = ok)"
            for key, value in flag_attributes(result.status_codes, np.int8).items():
                dataset.attrs[key] = value
        else:
            dataset.attrs["units"] = description.units
            dataset.attrs["long_name"] = description.long_name
            if description.flags:
                for key, value in flag_attributes(description.flags, values.dtype).items():
                    dataset.attrs[key] = value
        for index, dim in enumerate(dims):
            dataset.dims[index].attach_scale(scales[dim])
    created = _datetime.datetime.now(_datetime.UTC).isoformat(timespec="seconds")
    attributes = {
        "Conventions": CONVENTIONS,
        "title": f"{case.name}: {case.model} {case.analysis.name} stability map",
        "source": f"stabmap {__version__}, model {case.model} "
                  f"({SOURCE_TITLES.get(case.model, case.model)}), analysis "
                  f"{case.analysis.name}",
        "history": f"{created} stabmap {__version__} run of case {case.name} "
                   f"(sha256 {case.sha256[:12]})",
        "references": REFERENCES.get(case.model, ""),
        "comment": "grid variables have exactly the sweep axes (root attribute 'axes') as "
                   "dimensions, one value per grid point; every other variable is a product "
                   "(per mode, time sample or interval, located edges, loci, overlays, "
                   "branches); stabmap.open_result(path, part='grid' or 'products') "
                   "opens one part",
        "model": case.model,
        "analysis": case.analysis.name,
        "name": case.name,
        "stabmap_version": __version__,
        "case_sha256": case.sha256,
        "case_yaml": case.text,
        "case_normalised": json.dumps(case.normalised(), sort_keys=True),
        "created": created,
        "axes": list(case.axes),
        "points": case.size,
        "failed_points": result.failed,
        "status_codes": json.dumps({str(k): v for k, v in sorted(result.status_codes.items())}),
    }
    attributes.update(result.attributes)
    for key, value in attributes.items():
        handle.attrs[key] = _attribute(value)


def _read_attribute(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray) and value.dtype.kind in "OS":
        return [v.decode() if isinstance(v, bytes) else str(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _check_regular_file(path: str | Path) -> None:
    """Refuse what is not a regular file before opening it: a FIFO would
    block the open forever, a directory gives h5py's two-line message."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise ResultError(f"{path}: cannot open as HDF5 (no such file); expected a "
                          "stabmap HDF5 result") from None
    except OSError as error:
        raise ResultError(f"{path}: cannot be read ({error.strerror}); expected a stabmap "
                          "HDF5 result") from None
    if stat.S_ISDIR(mode):
        raise ResultError(f"{path}: cannot open as HDF5 (a directory); expected a stabmap "
                          "HDF5 result file")
    if not stat.S_ISREG(mode):
        raise ResultError(f"{path}: cannot open as HDF5 (not a regular file: a FIFO, "
                          "socket or device); expected a stabmap HDF5 result file")


def read_result(path: str | Path) -> Result:
    """Read a stabmap HDF5 file back into a :class:`Result`.

    Anything that is not a whole stabmap result (not HDF5, damaged bytes,
    attributes or datasets missing or malformed) raises :class:`ResultError`
    with one line naming the file and what is wrong.
    """
    _check_regular_file(path)
    try:
        handle = h5py.File(path, "r")
    except OSError as error:
        cause = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise ResultError(f"{path}: cannot open as HDF5 ({cause})") from None
    try:
        with handle:
            result = _read(handle, path)
    except ResultError:
        raise
    except Exception as error:  # noqa: BLE001 - damaged bytes surface as anything
        cause = (str(error).splitlines() or [""])[0]
        raise ResultError(f"{path}: damaged or not a stabmap result "
                          f"({type(error).__name__}: {cause[:120]}); expected a whole "
                          "stabmap HDF5 result (rerun the case to rewrite it)") from None
    _check_complete(result, path)
    return result


def _check_complete(result: Result, path: str | Path) -> None:
    """What inspect, plot and compare rely on: status and every axis."""
    if "status" not in result.data:
        raise ResultError(f"{path}: dataset 'status' missing; expected a whole stabmap "
                          "result")
    for axis in result.axes:
        if axis not in result.data:
            raise ResultError(f"{path}: axis dataset {axis!r} missing; expected a whole "
                              "stabmap result")
        if result.data[axis].ndim != 1 or result.data[axis].dtype.kind not in "fiu":
            raise ResultError(f"{path}: axis dataset {axis!r} is not a 1-D numeric "
                              "scale; expected a whole stabmap result")
    expected = tuple(len(result.data[axis]) for axis in result.axes)
    if result.data["status"].shape != expected:
        raise ResultError(f"{path}: 'status' has shape {result.data['status'].shape}; "
                          f"expected {expected} (the axes)")


def _read(handle: h5py.File, path: str | Path) -> Result:
    """The contents of an open result file (checked by the caller)."""
    result = Result()
    result.attrs = {key: _read_attribute(value) for key, value in handle.attrs.items()}
    for key in ("model", "analysis", "case_normalised"):
        if key not in result.attrs:
            raise ResultError(f"{path}: root attribute {key!r} missing; expected a "
                              "stabmap result")
    for name, dataset in handle.items():
        if not isinstance(dataset, h5py.Dataset):
            continue
        values = dataset[()]
        if dataset.dtype.kind == "O":
            values = np.asarray(dataset.asstr()[()], dtype=str)
        result.data[name] = np.asarray(values)
        if dataset.is_scale:
            result.dims[name] = (name,)
        else:
            result.dims[name] = tuple(
                (dim[0].name.lstrip("/") if len(dim) else f"dim_{i}")
                for i, dim in enumerate(dataset.dims))
        result.variable_attrs[name] = {k: _read_attribute(v)
                                       for k, v in dataset.attrs.items()
                                       if k not in ("DIMENSION_LIST", "REFERENCE_LIST",
                                                    "CLASS", "NAME")}
    try:
        normalised = json.loads(result.attrs["case_normalised"])
    except (TypeError, ValueError):
        normalised = None
    if not isinstance(normalised, dict) or not isinstance(
            normalised.get("parameters"), dict):
        raise ResultError(f"{path}: root attribute 'case_normalised' is not the JSON "
                          "mapping of a case; expected a stabmap result")
    axes = normalised.get("axes", result.attrs.get("axes", ()))
    if not isinstance(axes, (list, tuple)) or not all(isinstance(a, str) for a in axes):
        raise ResultError(f"{path}: the axes of 'case_normalised' are not a list of "
                          "names; expected a stabmap result")
    result.axes = tuple(axes)
    result.parameters = {k: _number(v) for k, v in normalised["parameters"].items()}
    result.attrs["solver"] = normalised.get("solver", {})
    return result


def _number(value: Any) -> Any:
    if value == "inf":
        return float("inf")
    if value == "-inf":
        return float("-inf")
    return value


PARTS = ("grid", "products")


def part_of(dims: tuple[str, ...], axes: tuple[str, ...]) -> str:
    """``"grid"`` for a variable whose dimensions are exactly the sweep axes
    (one value per grid point), ``"products"`` for the rest: arrays with a
    further dimension (per mode, time sample, interval) and the finalize
    outputs (located edges, loci, overlays, branches, values per curve)."""
    return "grid" if axes and dims == axes else "products"


def open_dataset(path: str | Path, part: str | None = None) -> Any:
    """Open a stabmap result as an :class:`xarray.Dataset` (engine h5netcdf).

    Parameters
    ----------
    path
        A stabmap HDF5 result.
    part
        ``None``: the whole file as stored (root layout of the HDF5 contract).
        ``"grid"``: only the variables whose dimensions are exactly the sweep
        axes (with ``status``), so ``to_dataframe()`` gives one row per grid
        point.  ``"products"``: every other variable, with the coordinates it
        uses: per-point arrays with a further dimension (``mode``, ``time``,
        ``interval``) and the products of the whole grid (located edges,
        loci, overlays, branches), and every coordinate no grid variable
        uses (labels such as wing-rock's ``branch``), so the two parts are
        the whole file.  Their dimensions differ, so take them apart by
        variable (``ds["unstable_lo"].to_dataframe()``).

    Raises
    ------
    ResultError
        The file is not a readable stabmap result, or ``part`` is unknown.
    """
    if part is not None and part not in PARTS:
        raise ResultError(f"part={part!r}: expected one of {', '.join(PARTS)} or None")
    _check_regular_file(path)
    import xarray

    try:
        dataset = xarray.open_dataset(path, engine="h5netcdf")
    except Exception as error:  # noqa: BLE001 - h5py/h5netcdf raise anything on bad bytes
        cause = (str(error).splitlines() or [""])[0]
        raise ResultError(f"{path}: cannot open as a stabmap result "
                          f"({type(error).__name__}: {cause[:120]})") from None
    return select_part(dataset, part, path)


def select_part(dataset: Any, part: str | None, path: str | Path = "<dataset>") -> Any:
    """The ``part`` (``"grid"``, ``"products"``, None: all) of an open result;
    see :func:`open_dataset`."""
    if part is None:
        return dataset
    if part not in PARTS:
        raise ResultError(f"part={part!r}: expected one of {', '.join(PARTS)} or None")
    axes = _axes_of(dataset, path)
    grid = _variables_of_part(dataset, "grid", axes)
    if part == "grid":
        return grid
    products = _variables_of_part(dataset, "products", axes)
    # a coordinate no grid variable uses is a product too (the labels `branch`
    # that wing-rock's branch_id counts along): the two parts are the whole file
    left = {name: dataset.variables[name] for name in dataset.coords
            if name not in grid.coords and name not in products.coords}
    return products.assign_coords(left)


def _variables_of_part(dataset: Any, part: str, axes: tuple[str, ...]) -> Any:
    """The data variables of ``part`` with the coordinates they use."""
    names = [name for name, variable in dataset.data_vars.items()
             if part_of(tuple(str(dim) for dim in variable.dims), axes) == part]
    selected = dataset[names]
    unused = [name for name in selected.coords if name not in selected.dims]
    return selected.drop_vars(unused)


def _axes_of(dataset: Any, path: str | Path) -> tuple[str, ...]:
    """The sweep axes of an open result, slowest first."""
    axes = dataset.attrs.get("axes")
    if isinstance(axes, str):
        axes = [axes]
    if axes is None or not all(str(axis) in dataset.dims for axis in axes):
        raise ResultError(f"{path}: root attribute 'axes' missing or not the file's "
                          "dimensions; expected a stabmap result")
    return tuple(str(axis) for axis in axes)
