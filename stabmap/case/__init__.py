"""Load and validate case files.

:mod:`.source` reads the text and parses its YAML, :mod:`.plain` reads a
well-formed case's structure, :mod:`.schema` holds the pydantic schema that
decides every other case (imported only then), :mod:`.validated` the
validated :class:`Case`, :mod:`.validation` checks the axes, parameters,
solver options and output paths.

Validation happens once, here, at the boundary.  Every error is a
:class:`~stabmap.errors.CaseError` whose one-line message names the file, the
line where known, the YAML path, the offending value and what was expected.
"""

from typing import Any

from stabmap.case.source import (
    MAX_CASE_BYTES,
    MAX_YAML_DEPTH,
    MAX_YAML_NODES,
    _CaseLoader,
    load_yaml,
    read_case_text,
)
from stabmap.case.validated import Case
from stabmap.case.validation import (
    DERIVED_NAME_BYTES,
    DERIVED_PATH_BYTES,
    FIGURE_SUFFIXES,
    MAX_AXES,
    MAX_GRID_POINTS,
    NAME_MAX_BYTES,
    PATH_MAX_BYTES,
    check_derived_names,
    derived_name_problem,
    load_case,
    load_case_text,
    validate_case,
)

__all__ = ["DERIVED_NAME_BYTES", "DERIVED_PATH_BYTES", "FIGURE_SUFFIXES", "MAX_AXES",
           "MAX_CASE_BYTES", "MAX_GRID_POINTS", "MAX_YAML_DEPTH", "MAX_YAML_NODES",
           "NAME_MAX_BYTES", "PATH_MAX_BYTES", "AxisSpec", "Case", "CaseSpec", "OutputSpec",
           "_CaseLoader", "check_derived_names", "derived_name_problem", "load_case",
           "load_case_text", "load_yaml", "read_case_text", "validate_case"]

_SCHEMA_NAMES = ("AxisSpec", "CaseSpec", "OutputSpec")


def __getattr__(name: str) -> Any:
    """The pydantic schema's classes, imported on first use (PEP 562)."""
    if name in _SCHEMA_NAMES:
        from stabmap.case import schema

        return getattr(schema, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
