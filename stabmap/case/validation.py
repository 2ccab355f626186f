"""Validate parsed case data into a :class:`~stabmap.case.validated.Case`: model
and analysis, sweep axes, parameters, solver options, output paths.

Validation happens once, here, at the boundary.  Every error is a
:class:`~stabmap.errors.CaseError` whose one-line message names the file, the
line where known, the YAML path, the offending value and what was expected.
"""

from __future__ import annotations

import math
import os
import re
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from stabmap import models as _models
from stabmap.case.plain import PlainAxis, PlainSpec, plain_spec
from stabmap.case.source import (
    _dotted,
    _fail,
    _field_error,
    _shown,
    _Source,
    load_yaml,
    read_case_text,
)
from stabmap.case.validated import Case
from stabmap.errors import CaseError
from stabmap.models.base import Analysis, Parameter

if TYPE_CHECKING:
    from stabmap.case.schema import AxisSpec, CaseSpec

# pydantic (stabmap.case.schema, pydantic's own modules: 0.15-0.18 s of a
# run's start-up) is imported only where a case is not plain: a structured
# parameter, a solver mapping or a case structure that plain_spec and
# Options.fast_values leave to it, and every refusal of one.

FIGURE_SUFFIXES = (".png", ".pdf", ".svg")  # the formats stabmap writes
MAX_GRID_POINTS = 5_000_000  # about 1 GB of float64 per output variable at most
MAX_AXES = 3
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
# Axes and parameters
# --------------------------------------------------------------------------


def _axis_values(spec: AxisSpec | PlainAxis, source: _Source,
                 location: tuple[Any, ...]) -> np.ndarray:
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


def plain_structured(schema: Any, value: Any) -> bool:
    """Whether ``value`` is valid for ``schema`` as it is, decided without
    pydantic: one of the names of a ``Literal`` of strings (pydantic returns
    such a value unchanged).  False leaves the decision to pydantic."""
    return (typing.get_origin(schema) is typing.Literal and type(value) is str
            and value in typing.get_args(schema))


def _check_structured(parameter: Parameter, value: Any, source: _Source,
                      location: tuple[Any, ...]) -> Any:
    schema = parameter.schema if parameter.schema_loader is None else parameter.schema_loader()
    if schema is None:
        return value
    if plain_structured(schema, value):
        return value
    import pydantic

    from stabmap.case.schema import _raise_pydantic

    try:
        return pydantic.TypeAdapter(schema).validate_python(value)
    except pydantic.ValidationError as error:
        # an unknown key's message lists the keys of the model it is in
        _raise_pydantic(source, location, error, data=value, schema=_without_none(schema))


def _without_none(schema: Any) -> Any:
    """``X`` of an optional ``X | None`` schema (the model whose keys are listed)."""
    if typing.get_origin(schema) in (typing.Union, types.UnionType):
        kept = [arg for arg in typing.get_args(schema) if arg is not type(None)]
        return kept[0] if len(kept) == 1 else None
    return schema


def _validate_parameters(analysis: Analysis, spec: CaseSpec | PlainSpec, source: _Source,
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


def _validate_axes(analysis: Analysis, spec: CaseSpec | PlainSpec,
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


def _schema_spec(data: Any, source: _Source) -> CaseSpec:
    """The case structure by the pydantic schema: a case plain_spec leaves to it."""
    import pydantic

    from stabmap.case.schema import CaseSpec, _raise_pydantic

    try:
        return CaseSpec.model_validate(data)
    except pydantic.ValidationError as error:
        _raise_pydantic(source, (), error, allowed=list(CaseSpec.model_fields),
                        schema=CaseSpec)


def _solver_options(schema: Any, values: Mapping[str, Any], source: _Source) -> Any:
    """The analysis's solver options: without pydantic where they are plain
    (:meth:`stabmap.models.options.Options.fast_values`), else by pydantic."""
    try:
        return schema.model_validate(values)
    except Exception as error:
        import pydantic  # loaded already: whatever refused the mapping was pydantic

        from stabmap.case.schema import _raise_pydantic

        if not isinstance(error, pydantic.ValidationError):
            raise
        # a pydantic schema names the keys of a nested mapping (solver.continuation)
        nested = schema if isinstance(schema, type) and issubclass(
            schema, pydantic.BaseModel) else None
        _raise_pydantic(source, ("solver",), error, allowed=list(schema.model_fields),
                        schema=nested)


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
    # a list or mapping is no name (and unhashable: the lookup would raise)
    if not isinstance(analysis_name, str) or (model, analysis_name) not in _models.ANALYSES:
        got = "nothing (required field missing)" if analysis_name is None \
            else _shown(analysis_name)
        raise _fail(source, ("analysis",), f"expected one of: "
                    f"{', '.join(_models.analyses_of(model))}; got {got}")
    spec = plain_spec(data) or _schema_spec(data, source)
    analysis = _models.get_analysis(str(model), str(analysis_name))
    axes = _validate_axes(analysis, spec, source)
    fixed = _validate_parameters(analysis, spec, source, axes)
    if analysis.prepare is not None:
        try:
            fixed = analysis.prepare(dict(fixed))
        except ValueError as error:
            raise CaseError(f"{source.path}: {error}") from None
    solver = _solver_options(analysis.solver_options, spec.solver, source)
    if analysis.check_sweep is not None:
        try:
            analysis.check_sweep(fixed, axes, solver)
        except ValueError as error:
            raise _field_error(source, str(error)) from None
    # an empty name is no name: refused, not silently the file's stem
    name = spec.name if spec.name is not None else Path(source.path).stem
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


def _validity_warnings(analysis: Analysis, spec: CaseSpec | PlainSpec, fixed: Mapping[str, Any],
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
