"""The case structure: the pydantic schema of a case file and pydantic's
refusals as one-line messages.

A well-formed case is read without pydantic (:mod:`stabmap.case.plain`); this
schema decides every other one, and its refusals are the messages a user
sees.  The validated :class:`~stabmap.case.validated.Case` is re-exported
here."""

from __future__ import annotations

import types
import typing
from collections.abc import Mapping, Sequence
from typing import Annotated, Any, Literal, NoReturn

import pydantic

from stabmap.case.source import _fail, _shown, _Source
from stabmap.case.validated import Case, _jsonable

__all__ = ["AxisSpec", "Case", "CaseSpec", "OutputSpec", "_jsonable", "_raise_pydantic"]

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
    return f"expected {text}; got {_shown(got, 60)}{_number_text_hint(error)}"


_NUMBER_TYPES = ("float_type", "int_type", "float_parsing", "int_parsing")


def _number_text_hint(error: dict[str, Any]) -> str:
    """Why a number arrived as text, where it reads as one: quoted, or a case
    dict from a YAML 1.1 reader (``yaml.safe_load`` reads ``3.0e5`` as text)."""
    got = error.get("input")
    if error["type"] not in _NUMBER_TYPES or not isinstance(got, str):
        return ""
    try:
        float(got)
    except ValueError:
        return ""
    return (" (text that reads as a number: write it unquoted; yaml.safe_load, a YAML 1.1 "
            "reader, reads 3.0e5 as text: write 3.0e+5, or give stabmap the file's path)")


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


_NO_DATA = object()


def _data_location(data: Any, location: Sequence[Any]) -> tuple[Any, ...]:
    """pydantic's location as a path into ``data``: without the parts that
    name a branch of a union (``model`` of a tagged one, ``list[Station]``),
    no key of the data where the next part is one.  A missing key stays."""

    def child(current: Any, part: Any) -> tuple[bool, Any]:
        if isinstance(current, Mapping) and part in current:
            return True, current[part]
        if isinstance(current, (list, tuple)) and isinstance(part, int) and \
                0 <= part < len(current):
            return True, current[part]
        return False, None

    path: list[Any] = []
    current = data
    for index, part in enumerate(location):
        found, value = child(current, part)
        if not found and index + 1 < len(location) and child(current, location[index + 1])[0]:
            continue  # a branch's name: the data are one level up still
        path.append(part)
        current = value
    return tuple(path)


def _raise_pydantic(source: _Source, prefix: tuple[Any, ...],
                    error: pydantic.ValidationError,
                    allowed: Sequence[str] | None = None,
                    schema: type[pydantic.BaseModel] | None = None,
                    data: Any = _NO_DATA) -> NoReturn:
    first = error.errors()[0]
    parts = tuple(part for part in first["loc"] if part not in ("function-after",
                                                                 "list[float]"))
    location = prefix + (parts if data is _NO_DATA else _data_location(data, parts))
    message = _pydantic_message(dict(first))
    if first["type"] == "extra_forbidden":
        nested = _allowed_keys(schema, location[len(prefix):-1]) if schema else None
        allowed = nested if nested is not None else allowed
        if allowed:
            message += f"; expected one of: {', '.join(sorted(allowed))}"
    raise _fail(source, location, message) from None
