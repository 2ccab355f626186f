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
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from stabmap import __version__
from stabmap.errors import ResultError
from stabmap.result import Result
from stabmap.sweep.checkpoint import fsync_directory
from stabmap.sweep.engine import SweepResult

_STRING = h5py.string_dtype("utf-8")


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
                      long_name: str) -> None:
    dataset = _dataset(handle, name, np.asarray(values))
    dataset.attrs["units"] = units
    dataset.attrs["long_name"] = long_name
    dataset.make_scale(name)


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
        with h5py.File(temporary, "w", track_order=True) as handle:
            _fill(handle, result)
        with open(temporary, "rb+") as raw:
            os.fsync(raw.fileno())
        os.replace(temporary, path)
        fsync_directory(path.parent)
    finally:
        temporary.unlink(missing_ok=True)


def _remove_stale_temporaries(path: Path) -> None:
    """Delete temporaries of ``path`` left by writers that were killed."""
    for temporary in path.parent.glob(f".{path.name}.*.tmp"):
        pid_text = temporary.name[len(path.name) + 2:-len(".tmp")]
        if not pid_text.isdigit() or int(pid_text) == os.getpid():
            continue
        try:
            os.kill(int(pid_text), 0)
        except ProcessLookupError:  # its writer is gone
            temporary.unlink(missing_ok=True)
        except PermissionError:  # alive, someone else's
            continue


def _fill(handle: h5py.File, result: SweepResult) -> None:
    case = result.case
    for parameter in case.analysis.parameters:
        if parameter.name in case.axes:
            # an analysis may restate an axis in the case's units (a structure's
            # thrust in N): same values, its units and long name
            restated = result.coordinates.get(parameter.name)
            units, long_name = ((restated.units, restated.long_name) if restated is not None
                                else (parameter.units, parameter.long_name))
            _write_coordinate(handle, parameter.name, case.axes[parameter.name], units,
                              long_name)
    for coordinate in result.coordinates.values():
        if coordinate.name not in handle:
            _write_coordinate(handle, coordinate.name, coordinate.values, coordinate.units,
                              coordinate.long_name)
    for name, values in result.variables.items():
        dims = _dims_of(result, name)
        values = np.asarray(values)
        if values.ndim != len(dims):
            raise ResultError(f"variable {name!r} has shape {values.shape}; expected "
                              f"dims {dims}")
        for dim, length in zip(dims, values.shape, strict=True):
            if dim not in handle:  # an index dimension without a coordinate
                _write_coordinate(handle, dim, np.arange(length), "1", f"{dim} index")
            if handle[dim].shape[0] != length:
                raise ResultError(f"variable {name!r} dim {dim!r} has length {length}; "
                                  f"the coordinate has {handle[dim].shape[0]}")
        dataset = _dataset(handle, name, values)
        description = result.descriptions.get(name)
        if description is None:
            dataset.attrs["units"] = "1"
            dataset.attrs["long_name"] = "point status (0 = ok)"
            dataset.attrs["flag_values"] = np.array(sorted(result.status_codes), dtype=np.int8)
            dataset.attrs["flag_meanings"] = " ".join(
                f"{code}:{text.replace(' ', '_')}" for code, text in
                sorted(result.status_codes.items()))
        else:
            dataset.attrs["units"] = description.units
            dataset.attrs["long_name"] = description.long_name
        for index, dim in enumerate(dims):
            dataset.dims[index].attach_scale(handle[dim])
    attributes = {
        "model": case.model,
        "analysis": case.analysis.name,
        "name": case.name,
        "stabmap_version": __version__,
        "case_sha256": case.sha256,
        "case_yaml": case.text,
        "case_normalised": json.dumps(case.normalised(), sort_keys=True),
        "created": _datetime.datetime.now(_datetime.UTC).isoformat(timespec="seconds"),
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


def read_result(path: str | Path) -> Result:
    """Read a stabmap HDF5 file back into a :class:`Result`."""
    try:
        handle = h5py.File(path, "r")
    except (OSError, FileNotFoundError) as error:
        raise ResultError(f"{path}: cannot open as HDF5 ({error})") from None
    with handle:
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
        normalised = json.loads(result.attrs["case_normalised"])
        result.axes = tuple(normalised.get("axes", result.attrs.get("axes", ())))
        result.parameters = {k: _number(v) for k, v in normalised["parameters"].items()}
        result.attrs["solver"] = normalised.get("solver", {})
    return result


def _number(value: Any) -> Any:
    if value == "inf":
        return float("inf")
    if value == "-inf":
        return float("-inf")
    return value
