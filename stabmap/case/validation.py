"""Load and validate case files.

Validation happens once, here, at the boundary.  Every error is a
:class:`~stabmap.errors.CaseError` whose one-line message names the file, the
line where known, the YAML path, the offending value and what was expected.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import pydantic
import yaml

from stabmap import models as _models
from stabmap.errors import CaseError
from stabmap.models.base import Analysis, Parameter

FIGURE_SUFFIXES = (".png", ".pdf", ".svg")  # the formats stabmap writes
MAX_GRID_POINTS = 5_000_000  # about 1 GB of float64 per output variable at most
MAX_AXES = 3
MAX_CASE_BYTES = 1_000_000
MAX_YAML_NODES = 200_000  # far beyond any real case; stops node bombs cold
MAX_YAML_DEPTH = 64  # a case nests 4 levels; deeper input would exhaust the stack
# File-system limits (Linux, macOS): a name of at most 255 bytes, a path of at
# most 4096.  Every name stabmap derives from an output adds to it: the
# temporary ``.<name>.<pid>.tmp`` (pid up to 10 digits) 16 bytes, the lock
# ``.<name>.lock`` 6, the checkpoint ``<name>.partial`` 8, the figure's
# temporary ``.<stem>.<pid>.tmp<suffix>`` 16; inside the checkpoint a chunk's
# temporary ``.partial/.chunk_000000.<pid>.tmp`` adds 40 bytes to the path.
NAME_MAX_BYTES = 255
PATH_MAX_BYTES = 4096
DERIVED_NAME_BYTES = 16
DERIVED_PATH_BYTES = 64


# --------------------------------------------------------------------------
# YAML: safe, line-aware, strict
# --------------------------------------------------------------------------


class _CaseLoader(yaml.SafeLoader):
    """SafeLoader whose numbers follow YAML 1.2: ``1e-6`` is a float, ``017``
    is seventeen (not octal 15) and ``1:30`` is a string (not sexagesimal 90)."""


_NUMBER_TAGS = ("tag:yaml.org,2002:float", "tag:yaml.org,2002:int")
_CaseLoader.yaml_implicit_resolvers = {
    key: [(tag, regexp) for tag, regexp in resolvers if tag not in _NUMBER_TAGS]
    for key, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_CaseLoader.add_implicit_resolver(
    "tag:yaml.org,2002:int",
    re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$"),
    list("-+0123456789"),
)


def _construct_int(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> int:
    """YAML 1.2 core integers: decimal (leading zeros allowed), 0o octal, 0x hex."""
    text = str(loader.construct_scalar(node))
    if text.startswith("0o"):
        return int(text[2:], 8)
    if text.startswith("0x"):
        return int(text[2:], 16)
    try:
        return int(text, 10)
    except ValueError:  # an explicit !!int on a non-integer: not a plain value
        raise yaml.constructor.ConstructorError(
            None, None, f"expected an integer; got {text!r}", node.start_mark) from None


_CaseLoader.add_constructor("tag:yaml.org,2002:int", _construct_int)
_CaseLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)

if getattr(yaml, "__with_libyaml__", False):
    from yaml.cyaml import CParser

    class _FastCaseLoader(CParser, _CaseLoader):  # type: ignore[misc]
        """The same loader on libyaml's parser: a bomb of many plain nodes is
        scanned in a fraction of a second instead of tens of seconds."""

        def __init__(self, stream: str) -> None:
            CParser.__init__(self, stream)
            yaml.constructor.SafeConstructor.__init__(self)
            yaml.resolver.Resolver.__init__(self)

    _LOADER: type = _FastCaseLoader
else:  # pragma: no cover - PyYAML built without libyaml
    _LOADER = _CaseLoader

_STANDARD_TAGS = {
    "tag:yaml.org,2002:" + name
    for name in ("str", "int", "float", "bool", "null", "map", "seq")
}


@dataclass
class _Source:
    """The case text and where each YAML path was written."""

    path: str
    lines: dict[tuple[Any, ...], int] = field(default_factory=dict)

    def where(self, location: Sequence[Any]) -> str:
        key = tuple(location)
        while key and key not in self.lines:
            key = key[:-1]
        line = self.lines.get(key)
        return f"{self.path}:{line}" if line else self.path


def _shown(value: Any, limit: int = 40) -> str:
    """A value for a message: a 300-digit integer is not printed in full."""
    text = repr(value)
    if len(text) <= limit:
        return text
    if isinstance(value, int) and not isinstance(value, bool):
        return f"an integer of {len(str(abs(value)))} digits"
    return text[:limit - 3] + "..."


def _fail(source: _Source, location: Sequence[Any], message: str) -> CaseError:
    dotted = _dotted(location)
    prefix = f"{source.where(location)}: "
    return CaseError(prefix + (f"{dotted}: {message}" if dotted else message))


def _field_error(source: _Source, message: str) -> CaseError:
    """A model's ``"dotted.path: message"`` refusal, with the line of that path."""
    path, separator, rest = message.partition(": ")
    if separator and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*", path):
        return _fail(source, tuple(path.split(".")), rest)
    return CaseError(f"{source.path}: {message}")


def _dotted(location: Sequence[Any]) -> str:
    text = ""
    for part in location:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text


def _construct(node: yaml.Node, loader: _CaseLoader, source: _Source,
               location: tuple[Any, ...], counter: list[int]) -> Any:
    counter[0] += 1
    if counter[0] > MAX_YAML_NODES:
        raise _fail(source, location, f"more than {MAX_YAML_NODES} YAML nodes; "
                    "expected a small case file")
    source.lines.setdefault(location, node.start_mark.line + 1)
    if node.tag not in _STANDARD_TAGS:
        raise _fail(source, location, f"YAML tag {node.tag!r} is not allowed; "
                    "expected plain YAML values")
    if isinstance(node, yaml.MappingNode):
        result: dict[str, Any] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag == \
                    "tag:yaml.org,2002:merge":
                raise _fail(source, location, "expected plain string keys (no merge keys)")
            key = str(loader.construct_scalar(key_node))
            if key in result:
                source.lines[location + (key,)] = key_node.start_mark.line + 1
                raise _fail(source, location + (key,), "duplicate key; "
                            "expected each key once")
            source.lines[location + (key,)] = key_node.start_mark.line + 1
            result[key] = _construct(value_node, loader, source, location + (key,), counter)
        return result
    if isinstance(node, yaml.SequenceNode):
        return [_construct(item, loader, source, location + (index,), counter)
                for index, item in enumerate(node.value)]
    return loader.construct_object(node, deep=True)


def _refuse_aliases(text: str, source: _Source) -> None:
    """Scan the event stream (nothing is built) and refuse the first alias,
    naming the YAML path where it was written."""
    # each open collection: [is_mapping, current key or index, expecting a key]
    stack: list[list[Any]] = []
    nodes = 0
    for event in yaml.parse(text, Loader=_LOADER):
        node_event = isinstance(event, (yaml.ScalarEvent, yaml.AliasEvent,
                                        yaml.MappingStartEvent, yaml.SequenceStartEvent))
        nodes += node_event
        if nodes > MAX_YAML_NODES:  # refused before anything is built
            raise CaseError(f"{source.path}:{event.start_mark.line + 1}: more than "
                            f"{MAX_YAML_NODES} YAML nodes; expected a small case file")
        if not node_event:
            if isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                stack.pop()
                _advance(stack)
            continue
        top = stack[-1] if stack else None
        is_key = top is not None and top[0] and top[2]
        if isinstance(event, yaml.AliasEvent):
            location = [entry[1] for entry in stack if entry[1] is not None]
            if is_key:
                location = location[:-1] if top and top[1] is not None else location
            line = event.start_mark.line + 1
            where = _dotted(location)
            raise CaseError(f"{source.path}:{line}: {where + ': ' if where else ''}YAML "
                            f"aliases (*{event.anchor}) are not allowed; expected each "
                            "value written out")
        if is_key and top is not None:
            if not isinstance(event, yaml.ScalarEvent):  # a mapping or list as a key
                where = _dotted([entry[1] for entry in stack if entry[1] is not None])
                raise CaseError(f"{source.path}:{event.start_mark.line + 1}: "
                                f"{where + ': ' if where else ''}expected plain string "
                                "keys")
            top[1] = getattr(event, "value", "?")
            top[2] = False
            continue
        if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)) and \
                len(stack) >= MAX_YAML_DEPTH:  # refused before anything is built
            raise CaseError(f"{source.path}:{event.start_mark.line + 1}: nested more than "
                            f"{MAX_YAML_DEPTH} levels deep; expected a small case file")
        if isinstance(event, yaml.MappingStartEvent):
            stack.append([True, None, True])
        elif isinstance(event, yaml.SequenceStartEvent):
            stack.append([False, 0, False])
        else:
            _advance(stack)


def _advance(stack: list[list[Any]]) -> None:
    """A value was completed in the innermost collection."""
    if not stack:
        return
    top = stack[-1]
    if top[0]:
        top[2] = True
    else:
        top[1] += 1


def load_yaml(text: str, path: str = "<case>") -> tuple[Any, _Source]:
    """Parse case text safely: no aliases, no custom tags, no duplicate keys.

    Returns the plain Python value and the line map used in messages.
    """
    source = _Source(path)
    try:
        _refuse_aliases(text, source)
        loader = _LOADER(text)
        try:
            node = loader.get_single_node()
            if node is None:
                raise CaseError(f"{path}: the case file is empty; expected a mapping "
                                "with model, analysis, parameters and sweep")
            return _construct(node, loader, source, (), [0]), source
        finally:
            loader.dispose()
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"{path}:{mark.line + 1}" if mark is not None else path
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        if "nesting depth" in str(problem):  # libyaml's own limit, met before ours
            raise CaseError(f"{where}: nested more than {MAX_YAML_DEPTH} levels deep; "
                            "expected a small case file") from None
        raise CaseError(f"{where}: not valid YAML ({problem})") from None


def read_case_text(path: str | Path) -> str:
    """Read a case file as UTF-8 text, with a one-line error otherwise."""
    file = Path(path)
    if not file.is_file():
        raise CaseError(f"{path}: no such case file")
    size = file.stat().st_size  # before reading: a 3 GB file is not read at all
    if size > MAX_CASE_BYTES:
        raise CaseError(f"{path}: {size} bytes; expected a case file under "
                        f"{MAX_CASE_BYTES} bytes")
    with open(file, "rb") as handle:
        data = handle.read(MAX_CASE_BYTES + 1)  # it may have grown since the stat
    if len(data) > MAX_CASE_BYTES:
        raise CaseError(f"{path}: more than {MAX_CASE_BYTES} bytes; expected a case file "
                        f"under {MAX_CASE_BYTES} bytes")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        line = data[:error.start].count(b"\n") + 1
        raise CaseError(f"{path}:{line}: byte {error.start} is not UTF-8; expected UTF-8 "
                        "text") from None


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


# --------------------------------------------------------------------------
# Axes and parameters
# --------------------------------------------------------------------------


def _axis_values(spec: AxisSpec, source: _Source, location: tuple[Any, ...]) -> np.ndarray:
    forms = {"values": spec.values is not None, "num": spec.num is not None,
             "step": spec.step is not None}
    if forms["values"]:
        if spec.start is not None or spec.stop is not None or forms["num"] or forms["step"]:
            raise _fail(source, location, "give either values or start/stop with num or "
                        "step, not both")
        if not spec.values:
            raise _fail(source, location + ("values",), "expected at least one value")
        for index, value in enumerate(spec.values):
            if math.isnan(value):
                raise _fail(source, location + ("values", index), "expected a number; "
                            "got NaN")
        values = np.asarray(spec.values, dtype=float)
    else:
        if spec.start is None or spec.stop is None:
            raise _fail(source, location, "expected {values: [...]} or {start, stop, num} "
                        "or {start, stop, step}")
        if forms["num"] == forms["step"]:
            raise _fail(source, location, "expected exactly one of num or step")
        if not (math.isfinite(spec.start) and math.isfinite(spec.stop)):
            raise _fail(source, location, "expected finite start and stop")
        if spec.num is not None:
            if spec.num < 1:
                raise _fail(source, location + ("num",), f"expected an integer >= 1; got "
                            f"{_shown(spec.num)}")
            if spec.num > MAX_GRID_POINTS:
                raise _fail(source, location + ("num",), f"expected at most "
                            f"{MAX_GRID_POINTS} points; got {_shown(spec.num)}")
            count = spec.num
        else:
            step = float(spec.step)  # type: ignore[arg-type]
            if not math.isfinite(step) or step == 0:
                raise _fail(source, location + ("step",), f"expected a finite non-zero "
                            f"step; got {step}")
            # stop - start and the quotient may overflow to inf (-1e308 .. 1e308,
            # a step of 1e-300): that is only "too many points"
            span = (spec.stop - spec.start) / step
            if span < 0:
                raise _fail(source, location + ("step",), f"expected a step of the sign "
                            f"of stop - start; got {step}")
            if not span + 1 <= MAX_GRID_POINTS:
                got = f"{math.floor(span) + 1}" if math.isfinite(span) else \
                    f"about {abs(spec.stop - spec.start) / abs(step):.3g}"
                raise _fail(source, location, f"expected at most {MAX_GRID_POINTS} points; "
                            f"got {got}")
            count = int(math.floor(span + 1e-9)) + 1
        if spec.spacing == "log":
            if spec.start <= 0 or spec.stop <= 0:
                raise _fail(source, location + ("spacing",), "log spacing: expected "
                            f"start > 0 and stop > 0; got {spec.start:g}, {spec.stop:g}")
            if spec.step is not None:
                raise _fail(source, location + ("spacing",), "log spacing goes with num, "
                            "not step")
            values = np.geomspace(spec.start, spec.stop, count)
        elif spec.num is not None:
            values = np.linspace(spec.start, spec.stop, count)
        else:
            values = spec.start + float(spec.step) * np.arange(count)  # type: ignore[arg-type]
            # start + k*step rounds: the last value may pass stop by an ulp or two
            # (0.1 * 10 steps to 1.0000000000000002); within a few ulps it is stop
            overshoot = (values[-1] - spec.stop) * np.sign(float(spec.step))  # type: ignore[arg-type]
            if 0 < overshoot <= 4 * np.spacing(max(abs(spec.stop), abs(spec.start))):
                values[-1] = spec.stop
    if values.size > 1:
        difference = np.diff(values)
        if not (np.all(difference > 0) or np.all(difference < 0)):
            raise _fail(source, location, "expected strictly monotonic, distinct values")
    return values


def _check_scalar(parameter: Parameter, value: Any, source: _Source,
                  location: tuple[Any, ...]) -> float | int:
    expected = "an integer" if parameter.kind is int else "a number"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(source, location, f"expected {expected}; got {_shown(value)}")
    if parameter.kind is int:
        if isinstance(value, float) and not value.is_integer():
            raise _fail(source, location, f"expected an integer; got {value!r}")
        value = int(value)
    else:
        try:
            value = float(value)
        except OverflowError:  # an integer of hundreds of digits
            raise _fail(source, location, f"expected a finite number (at most about "
                        f"1.8e308); got {_shown(value)}") from None
        if math.isnan(value) or (math.isinf(value) and not parameter.allow_inf):
            raise _fail(source, location, f"expected a finite number; got {value!r}")
    low, high = parameter.minimum, parameter.maximum
    if low is not None and (value < low or (parameter.exclusive_minimum and value == low)):
        relation = ">" if parameter.exclusive_minimum else ">="
        raise _fail(source, location, f"expected {expected} {relation} {low:g}; got "
                    f"{_shown(value)}")
    if high is not None and (value > high or (parameter.exclusive_maximum and value == high)):
        relation = "<" if parameter.exclusive_maximum else "<="
        raise _fail(source, location, f"expected {expected} {relation} {high:g}; got "
                    f"{_shown(value)}")
    return value


def _check_structured(parameter: Parameter, value: Any, source: _Source,
                      location: tuple[Any, ...]) -> Any:
    if parameter.schema is None:
        return value
    try:
        return pydantic.TypeAdapter(parameter.schema).validate_python(value)
    except pydantic.ValidationError as error:
        _raise_pydantic(source, location, error)


def _validate_parameters(analysis: Analysis, spec: CaseSpec, source: _Source,
                         axes_specs: Mapping[str, np.ndarray]) -> dict[str, Any]:
    known = {parameter.name: parameter for parameter in analysis.parameters}
    for name in spec.parameters:
        if name not in known:
            raise _fail(source, ("parameters", name), "unknown parameter of "
                        f"{analysis.model}; expected one of: {', '.join(known)}")
        if name in axes_specs:
            raise _fail(source, ("parameters", name), "is also a sweep axis; expected it "
                        "in one place")
        if known[name].unused_reason:
            raise _fail(source, ("parameters", name), f"{known[name].unused_reason}; "
                        "expected it left out")
    fixed: dict[str, Any] = {}
    for name, parameter in known.items():
        if name in axes_specs:
            continue
        location = ("parameters", name)
        value = spec.parameters.get(name, parameter.default)
        if value is None and name not in spec.parameters:
            # a scalar without a fixed default: the model's prepare hook sets it
            fixed[name] = None
            continue
        if parameter.kind in (int, float):
            fixed[name] = _check_scalar(parameter, value, source, location)
        else:
            fixed[name] = _check_structured(parameter, value, source, location)
    return fixed


def _validate_axes(analysis: Analysis, spec: CaseSpec,
                   source: _Source) -> dict[str, np.ndarray]:
    known = {parameter.name: parameter for parameter in analysis.parameters}
    if not 1 <= len(spec.sweep) <= MAX_AXES:
        raise _fail(source, ("sweep",), f"expected 1 to {MAX_AXES} axes; got "
                    f"{len(spec.sweep)}")
    axes: dict[str, np.ndarray] = {}
    total = 1
    for name, axis in spec.sweep.items():
        location = ("sweep", name)
        parameter = known.get(name)
        if parameter is None:
            sweepable = [p.name for p in analysis.parameters if p.sweepable]
            raise _fail(source, location, f"unknown parameter of {analysis.model}; "
                        f"expected one of: {', '.join(sweepable)}")
        if parameter.unused_reason:
            raise _fail(source, location, f"{parameter.unused_reason}; expected it left out")
        if parameter.kind not in (int, float):
            raise _fail(source, location, "cannot be swept: a structured (fixed) parameter; "
                        "expected it under parameters")
        if not parameter.sweepable:
            reason = parameter.not_sweepable_reason or "this analysis takes it fixed only"
            raise _fail(source, location, f"cannot be swept: {reason}; expected it under "
                        "parameters")
        values = _axis_values(axis, source, location)
        total *= values.size
        if total > MAX_GRID_POINTS:
            raise _fail(source, ("sweep",), f"grid of more than {MAX_GRID_POINTS} points; "
                        "expected a smaller sweep")
        for index, value in enumerate(values):
            checked = _check_scalar(parameter, float(value), source, location)
            if parameter.kind is int and checked != value:
                raise _fail(source, location + (index,), f"expected integers; got {value}")
        axes[name] = values.astype(np.int64) if parameter.kind is int else values
    return axes


def _output_path(text: str | None, default: str, source: _Source,
                 location: tuple[Any, ...], working: Path) -> Path:
    raw = text if text is not None else default
    control = [c for c in raw if ord(c) < 0x20 or ord(c) == 0x7F]
    if control:
        raise _fail(source, location, f"{_shown(raw)} holds the control character "
                    f"{control[0]!r}; expected a path of printable characters")
    path = Path(raw)
    problem = derived_name_problem(working / path)  # before any system call on it
    if problem:
        raise _fail(source, location, problem)
    resolved = (working / path).resolve() if not path.is_absolute() else path.resolve()
    if resolved.is_dir() or raw.endswith(("/", "\\")) or not path.name:
        raise _fail(source, location, f"{raw!r} is a directory; expected a file path")
    if working.resolve() not in resolved.parents:
        raise _fail(source, location, f"{raw!r} leaves the working directory; expected a "
                    "relative path inside it")
    return path


def derived_name_problem(path: Path) -> str | None:
    """Why the files stabmap derives from ``path`` (temporary, lock,
    checkpoint, figure temporary) would exceed the file-system limits, or
    None when they fit."""
    name_bytes = len(os.fsencode(path.name))
    longest = NAME_MAX_BYTES - DERIVED_NAME_BYTES
    if name_bytes > longest:
        return (f"file name of {name_bytes} bytes; expected at most {longest} (its "
                f"temporary and lock files add {DERIVED_NAME_BYTES} to the "
                f"{NAME_MAX_BYTES}-byte limit of a name)")
    for part in path.parts[:-1]:
        if len(os.fsencode(part)) > NAME_MAX_BYTES:
            return (f"folder name of {len(os.fsencode(part))} bytes; expected at most "
                    f"{NAME_MAX_BYTES}")
    path_bytes = len(os.fsencode(os.path.abspath(path)))
    if path_bytes > PATH_MAX_BYTES - DERIVED_PATH_BYTES:
        return (f"path of {path_bytes} bytes; expected at most "
                f"{PATH_MAX_BYTES - DERIVED_PATH_BYTES} (the checkpoint's files add "
                f"{DERIVED_PATH_BYTES} to the {PATH_MAX_BYTES}-byte limit of a path)")
    return None


def check_derived_names(path: Path, option: str) -> None:
    """:func:`derived_name_problem` as a :class:`CaseError` (``-o`` paths)."""
    control = [c for c in str(path) if ord(c) < 0x20 or ord(c) == 0x7F]
    if control:
        raise CaseError(f"{option} {_shown(str(path))}: holds the control character "
                        f"{control[0]!r}; expected a path of printable characters")
    problem = derived_name_problem(path)
    if problem:
        raise CaseError(f"{option} {_shown(str(path))}: {problem}")


def _refuse_bool_numbers(schema: type[pydantic.BaseModel], values: Mapping[str, Any],
                         source: _Source) -> None:
    """A boolean where a solver setting is a number: `yes` would become 1."""
    for key, value in values.items():
        field_info = schema.model_fields.get(key)
        if field_info is None or not isinstance(value, bool):
            continue
        annotation = field_info.annotation
        kinds = set(typing.get_args(annotation)) if typing.get_origin(annotation) in (
            typing.Union, types.UnionType) else {annotation}
        if kinds and kinds <= {int, float, type(None)}:
            raise _fail(source, ("solver", key), f"expected a number; got {value!r}")


def _refuse_clobbering(output_file: Path, figure_file: Path, source: _Source,
                       working: Path) -> None:
    """The figure must not replace the result, and neither the case file."""
    result, figure = (working / output_file).resolve(), (working / figure_file).resolve()
    if figure == result:
        raise _fail(source, ("output", "figure"), f"{str(figure_file)!r} is also the "
                    "output file; expected a different path for the figure")
    case_file = Path(source.path)
    if case_file.is_file():
        for location, path in ((("output", "file"), result), (("output", "figure"), figure)):
            if path == case_file.resolve():
                raise _fail(source, location, f"{str(path.name)!r} is the case file "
                            "itself; expected a different path")
    if figure == result.with_name(result.name + ".partial") or \
            result.with_name(result.name + ".partial") in figure.parents:
        raise _fail(source, ("output", "figure"), "is inside the checkpoint folder; "
                    "expected a different path")


def _validate_figure_slice(chosen: Mapping[str, float], axes: Mapping[str, np.ndarray],
                           source: _Source) -> None:
    """Each ``output.figure_slice`` key is a sweep axis, its value one of the axis values."""
    for name, value in chosen.items():
        location = ("output", "figure_slice", name)
        if name not in axes:
            raise _fail(source, location, f"is not a sweep axis; expected one of: "
                        f"{', '.join(axes)}")
        values = np.asarray(axes[name], dtype=float)
        # a value as written in the case file: equal to a grid value up to the
        # rounding of the grid's own construction (linspace/geomspace)
        scale = max(float(np.max(np.abs(values))), 1e-300)
        if not np.any(np.abs(values - value) <= 1e-9 * scale):
            shown = ", ".join(f"{v:g}" for v in values[:8]) + (", ..." if values.size > 8 else "")
            raise _fail(source, location, f"expected one of the axis values ({shown}); "
                        f"got {value:g}")
    if chosen and len(chosen) >= len(axes):
        raise _fail(source, ("output", "figure_slice"), f"fixes every sweep axis; expected "
                    f"at most {len(axes) - 1} of: {', '.join(axes)}")


def validate_case(data: Any, source: _Source, text: str,
                  working: Path | None = None) -> Case:
    """Validate parsed case data into a :class:`Case`."""
    working = working or Path.cwd()
    if not isinstance(data, Mapping):
        raise _fail(source, (), f"expected a mapping with model, analysis, parameters "
                    f"and sweep; got {type(data).__name__}")
    # Looked up at call time so that analyses registered after import count.
    known_models = sorted({name for name, _ in _models.ANALYSES})
    model = data.get("model")
    if model not in known_models:
        got = "nothing (required field missing)" if model is None else repr(model)
        raise _fail(source, ("model",), f"expected one of: {', '.join(known_models)}; "
                    f"got {got}")
    analysis_name = data.get("analysis")
    if (model, analysis_name) not in _models.ANALYSES:
        got = "nothing (required field missing)" if analysis_name is None \
            else repr(analysis_name)
        raise _fail(source, ("analysis",), f"expected one of: "
                    f"{', '.join(_models.analyses_of(model))}; got {got}")
    try:
        spec = CaseSpec.model_validate(data)
    except pydantic.ValidationError as error:
        _raise_pydantic(source, (), error, allowed=list(CaseSpec.model_fields),
                        schema=CaseSpec)
    analysis = _models.get_analysis(str(model), str(analysis_name))
    axes = _validate_axes(analysis, spec, source)
    fixed = _validate_parameters(analysis, spec, source, axes)
    if analysis.prepare is not None:
        try:
            fixed = analysis.prepare(dict(fixed))
        except ValueError as error:
            raise CaseError(f"{source.path}: {error}") from None
    _refuse_bool_numbers(analysis.solver_options, spec.solver, source)
    try:
        solver = analysis.solver_options.model_validate(spec.solver)
    except pydantic.ValidationError as error:
        _raise_pydantic(source, ("solver",), error,
                        allowed=list(analysis.solver_options.model_fields))
    if analysis.check_sweep is not None:
        try:
            analysis.check_sweep(fixed, axes, solver)
        except ValueError as error:
            raise _field_error(source, str(error)) from None
    name = spec.name or Path(source.path).stem
    if not re.fullmatch(r"[A-Za-z0-9_.\-]+", name):
        raise _fail(source, ("name",), f"expected letters, digits, '-', '_' or '.'; "
                    f"got {_shown(name)}")
    if spec.output.file is None:  # the name makes the output's file name
        problem = derived_name_problem(working / "results" / f"{name}.h5")
        if problem:
            raise _fail(source, ("name",), f"{len(name)} characters: the output "
                        f"results/<name>.h5 would have a {problem}")
    output_file = _output_path(spec.output.file, f"results/{name}.h5", source,
                               ("output", "file"), working)
    figure_file = _output_path(spec.output.figure, str(output_file.with_suffix(".png")),
                               source, ("output", "figure"), working)
    _refuse_clobbering(output_file, figure_file, source, working)
    if figure_file.suffix.lower() not in FIGURE_SUFFIXES:
        raise _fail(source, ("output", "figure"), f"expected a path ending in "
                    f"{', '.join(FIGURE_SUFFIXES)} (the format follows it); got "
                    f"{_shown(str(figure_file))}")
    _validate_figure_slice(spec.output.figure_slice, axes, source)
    warnings = _validity_warnings(analysis, spec, fixed, axes, source)
    return Case(name=name, model=model, analysis=analysis, fixed=fixed, axes=axes,
                solver=solver, output_file=output_file, figure_file=figure_file,
                text=text, source_path=source.path, warnings=warnings)


def _validity_warnings(analysis: Analysis, spec: CaseSpec, fixed: Mapping[str, Any],
                       axes: Mapping[str, np.ndarray], source: _Source) -> tuple[str, ...]:
    """One line per parameter whose value (fixed, or any axis value) leaves
    the range the model's data are documented for."""
    found = []
    for parameter in analysis.parameters:
        low, high = parameter.valid_minimum, parameter.valid_maximum
        if (low is None and high is None) or parameter.kind not in (int, float):
            continue
        if parameter.validity_applies is not None and not parameter.validity_applies(fixed):
            continue
        if parameter.name in axes:
            values, location = np.asarray(axes[parameter.name], float), ("sweep",
                                                                        parameter.name)
        elif parameter.name in spec.parameters:
            values = np.atleast_1d(np.asarray(fixed[parameter.name], float))
            location = ("parameters", parameter.name)
        else:  # a default lies in its own range
            continue
        below = low is not None and bool((values < low).any())
        above = high is not None and bool((values > high).any())
        if below or above:
            span = (f"{values.min():g} .. {values.max():g}" if values.size > 1
                    else f"{values[0]:g}")
            documented = f"{low:g} .. {high:g}" if low is not None and high is not None \
                else (f">= {low:g}" if low is not None else f"<= {high:g}")
            note = f" ({parameter.validity_note})" if parameter.validity_note else ""
            found.append(f"{source.where(location)}: {_dotted(location)}: {span} leaves "
                         f"{documented} [{parameter.units}], the range the model's data "
                         f"are documented for{note}")
    return tuple(found)


def _strict(case: Case, strict: bool) -> Case:
    if strict and case.warnings:
        raise CaseError(f"{case.warnings[0]}; expected values inside it (--strict)")
    return case


def load_case(path: str | Path, working: Path | None = None, strict: bool = False) -> Case:
    """Read, parse and validate a case file.

    ``strict``: a value outside a documented validity range of the model's
    data (``Case.warnings``) is an error instead of a warning.
    """
    text = read_case_text(path)
    data, source = load_yaml(text, str(path))
    return _strict(validate_case(data, source, text, working), strict)


def load_case_text(text: str, path: str = "<case>", working: Path | None = None,
                   strict: bool = False) -> Case:
    """Parse and validate case text (as stored in a result's ``case_yaml``)."""
    data, source = load_yaml(text, path)
    return _strict(validate_case(data, source, text, working), strict)
