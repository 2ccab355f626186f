"""A well-formed case's structure, read without pydantic.

:class:`~stabmap.case.schema.CaseSpec` (pydantic) costs a run 0.15-0.18 s of
imports on the project's machine (docs/performance.md).  :func:`plain_spec`
reads the top level of a case the way the schema would when every key is
known and every value has its field's type exactly: the same fields, the
same defaults, ints converted to float where a number goes.  Anything else it
leaves to the schema (returns None), whose refusal is the message a user
sees, or whose conversion the run gets: so a case is accepted here only where
the schema accepts it, with the same values (``tests/unit/test_plain_case.py``
holds the two together).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

# ints whose float is exact; pydantic converts larger ones too, or refuses
# them, and decides that itself
_EXACT_INTEGER = 2**53
_AXIS_KEYS = frozenset({"start", "stop", "num", "step", "values", "spacing"})
_OUTPUT_KEYS = frozenset({"file", "figure", "style", "figure_slice"})
_CASE_KEYS = frozenset({"name", "model", "analysis", "parameters", "sweep", "solver",
                        "output"})


class _Undecided(Exception):
    """The schema decides this case."""


@dataclass(frozen=True)
class PlainAxis:
    """One sweep axis, as :class:`~stabmap.case.schema.AxisSpec` holds it."""

    start: float | None = None
    stop: float | None = None
    num: int | None = None
    step: float | None = None
    values: list[float] | None = None
    spacing: str = "linear"


@dataclass(frozen=True)
class PlainOutput:
    """``output``, as :class:`~stabmap.case.schema.OutputSpec` holds it."""

    file: str | None = None
    figure: str | None = None
    style: str = "paper"
    figure_slice: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class PlainSpec:
    """The top level, as :class:`~stabmap.case.schema.CaseSpec` holds it."""

    model: str
    analysis: str
    sweep: dict[str, PlainAxis]
    name: str | None = None
    parameters: dict[str, Any] = field(default_factory=dict)
    solver: dict[str, Any] = field(default_factory=dict)
    output: PlainOutput = field(default_factory=PlainOutput)


def plain_spec(data: Any) -> PlainSpec | None:
    """The case's structure, or None where the pydantic schema must decide."""
    try:
        return _spec(data)
    except _Undecided:
        return None


def _spec(data: Any) -> PlainSpec:
    mapping = _mapping(data, _CASE_KEYS)
    if "model" not in mapping or "analysis" not in mapping or "sweep" not in mapping:
        raise _Undecided
    sweep = {name: _axis(value) for name, value in _string_keys(mapping["sweep"]).items()}
    return PlainSpec(
        model=_string(mapping["model"]), analysis=_string(mapping["analysis"]), sweep=sweep,
        name=_optional_string(mapping.get("name")),
        parameters=dict(_string_keys(mapping.get("parameters", {}))),
        solver=dict(_string_keys(mapping.get("solver", {}))),
        output=_output(mapping["output"]) if "output" in mapping else PlainOutput())


def _axis(data: Any) -> PlainAxis:
    mapping = _mapping(data, _AXIS_KEYS)
    values = mapping.get("values")
    if values is not None:
        if type(values) is not list:
            raise _Undecided
        values = [_number(value) for value in values]
    num = mapping.get("num")
    if num is not None and type(num) is not int:
        raise _Undecided
    return PlainAxis(start=_optional_number(mapping.get("start")),
                     stop=_optional_number(mapping.get("stop")), num=num,
                     step=_optional_number(mapping.get("step")), values=values,
                     spacing=_choice(mapping.get("spacing", "linear"), ("linear", "log")))


def _output(data: Any) -> PlainOutput:
    mapping = _mapping(data, _OUTPUT_KEYS)
    chosen = {name: _number(value)
              for name, value in _string_keys(mapping.get("figure_slice", {})).items()}
    return PlainOutput(file=_optional_string(mapping.get("file")),
                       figure=_optional_string(mapping.get("figure")),
                       style=_choice(mapping.get("style", "paper"), ("paper", "slide")),
                       figure_slice=chosen)


def _mapping(data: Any, keys: frozenset[str]) -> dict[str, Any]:
    """A dict whose keys are all known field names."""
    if type(data) is not dict or not all(type(key) is str and key in keys for key in data):
        raise _Undecided
    return data


def _string_keys(data: Any) -> dict[str, Any]:
    if type(data) is not dict or not all(type(key) is str for key in data):
        raise _Undecided
    return data


def _string(value: Any) -> str:
    if type(value) is not str:
        raise _Undecided
    return value


def _optional_string(value: Any) -> str | None:
    return None if value is None else _string(value)


def _choice(value: Any, choices: tuple[str, ...]) -> str:
    if type(value) is not str or value not in choices:
        raise _Undecided
    return value


def _number(value: Any) -> float:
    """A strict number: an int (exactly representable) or a float, never a bool."""
    if type(value) is float:
        return value
    if type(value) is int and abs(value) <= _EXACT_INTEGER:
        return float(value)
    raise _Undecided


def _optional_number(value: Any) -> float | None:
    return None if value is None else _number(value)


__all__ = ["PlainAxis", "PlainOutput", "PlainSpec", "plain_spec"]
