"""The case structure: the pydantic schema of a case file, the validated
:class:`Case`, and pydantic's refusals as one-line messages."""

from __future__ import annotations

import hashlib
import json
import math
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import pydantic

from stabmap.case.source import _fail, _Source
from stabmap.models.base import Analysis

# --------------------------------------------------------------------------
# The case structure
# --------------------------------------------------------------------------


class _Strict(pydantic.BaseModel):
    model_config = pydantic.ConfigDict(extra="forbid", strict=False)


# A number as written: an int or a float, never a bool (YAML 1.1 reads `yes`
# and `on` as true, which lax pydantic would turn into 1.0) nor a quoted string.
Number = Annotated[float, pydantic.Strict()]


class AxisSpec(_Strict):
    """One sweep axis in any of the contract's forms."""

    start: Number | None = None
    stop: Number | None = None
    num: pydantic.StrictInt | None = None
    step: Number | None = None
    values: list[Number] | None = None
    spacing: Literal["linear", "log"] = "linear"


class OutputSpec(_Strict):
    """Where results go (relative to the working directory) and how the figure looks.

    ``style``: ``paper`` (journal column/page widths, 8 pt text) or ``slide``
    (large fonts).  ``figure_slice``: sweep axis -> one of its values; the
    figure shows the result at that value (instead of one panel per value).
    """

    file: str | None = None
    figure: str | None = None
    style: Literal["paper", "slide"] = "paper"
    figure_slice: dict[str, Number] = pydantic.Field(default_factory=dict)


class CaseSpec(_Strict):
    """The top level of a case file."""

    name: str | None = None
    model: str
    analysis: str
    parameters: dict[str, Any] = pydantic.Field(default_factory=dict)
    sweep: dict[str, AxisSpec]
    solver: dict[str, Any] = pydantic.Field(default_factory=dict)
    output: OutputSpec = pydantic.Field(default_factory=OutputSpec)


@dataclass(frozen=True)
class Case:
    """A validated, normalised case: everything a run depends on."""

    name: str
    model: str
    analysis: Analysis
    fixed: dict[str, Any]
    axes: dict[str, np.ndarray]
    solver: pydantic.BaseModel
    output_file: Path
    figure_file: Path
    text: str
    source_path: str
    # the case leaves a documented validity range of the model's data: one
    # line each, printed as warnings (errors under --strict)
    warnings: tuple[str, ...] = ()

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(values) for values in self.axes.values())

    @property
    def size(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64))

    def normalised(self) -> dict[str, Any]:
        """The case as plain JSON-able data (defaults filled in)."""
        return {
            "name": self.name,
            "model": self.model,
            "axes": list(self.axes),  # order matters: it fixes the grid layout
            "analysis": self.analysis.name,
            # a parameter this analysis does not use is not stored as if used
            "parameters": {key: _jsonable(value) for key, value in self.fixed.items()
                           if key not in self.unused},
            "sweep": {key: values.tolist() for key, values in self.axes.items()},
            "solver": _jsonable(self.solver.model_dump(mode="json")),
        }

    @property
    def unused(self) -> set[str]:
        """Parameters this analysis does not use (their defaults are passed,
        never stored)."""
        return {p.name for p in self.analysis.parameters if p.unused_reason}

    @property
    def sha256(self) -> str:
        """Hash of the normalised case: what a resume must match."""
        text = json.dumps(self.normalised(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def _jsonable(value: Any) -> Any:
    if isinstance(value, pydantic.BaseModel):
        return _jsonable(value.model_dump(mode="json"))
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, float)):
        number = float(value)
        return "inf" if number == math.inf else ("-inf" if number == -math.inf else number)
    if isinstance(value, np.integer):
        return int(value)
    return value


def _pydantic_message(error: dict[str, Any]) -> str:
    got = error.get("input")
    text = str(error["msg"])
    text = text[0].lower() + text[1:] if text else text
    if error["type"] == "extra_forbidden":
        return "unknown key"
    if error["type"] == "missing":
        return "required field missing; expected a value here"
    if text.startswith("input should be "):
        text = text[len("input should be "):]
    shown = repr(got)
    if len(shown) > 60:
        shown = shown[:57] + "..."
    return f"expected {text}; got {shown}"


def _allowed_keys(schema: type[pydantic.BaseModel], location: Sequence[Any]
                  ) -> list[str] | None:
    """Field names of the pydantic model found at ``location`` inside ``schema``."""
    current: Any = schema
    for part in location:
        if not (isinstance(current, type) and issubclass(current, pydantic.BaseModel)):
            # dict[str, Model]: the key is a free name, the value is the model
            args = getattr(current, "__args__", ())
            current = args[-1] if args else None
            if current is None:
                return None
            continue
        field_info = current.model_fields.get(str(part))
        if field_info is None:
            return None
        current = field_info.annotation
        if typing.get_origin(current) in (typing.Union, types.UnionType):  # X | None
            for candidate in typing.get_args(current):
                if isinstance(candidate, type) and issubclass(candidate, pydantic.BaseModel):
                    current = candidate
    if isinstance(current, type) and issubclass(current, pydantic.BaseModel):
        return list(current.model_fields)
    return None


def _raise_pydantic(source: _Source, prefix: tuple[Any, ...],
                    error: pydantic.ValidationError,
                    allowed: Sequence[str] | None = None,
                    schema: type[pydantic.BaseModel] | None = None) -> None:
    first = error.errors()[0]
    location = prefix + tuple(part for part in first["loc"] if part not in
                              ("function-after", "list[float]"))
    message = _pydantic_message(dict(first))
    if first["type"] == "extra_forbidden":
        nested = _allowed_keys(schema, location[len(prefix):-1]) if schema else None
        allowed = nested if nested is not None else allowed
        if allowed:
            message += f"; expected one of: {', '.join(sorted(allowed))}"
    raise _fail(source, location, message) from None
