"""The validated, normalised :class:`Case`: everything a run depends on.

No pydantic here: a run of a well-formed case never imports it
(:mod:`stabmap.case.plain`).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from stabmap.models.base import Analysis


@dataclass(frozen=True)
class Case:
    """A validated, normalised case: everything a run depends on."""

    name: str
    model: str
    analysis: Analysis
    fixed: dict[str, Any]
    axes: dict[str, np.ndarray]
    # a pydantic model or an Options (stabmap.models.options): model_dump
    solver: Any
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
    # a pydantic model (a structured parameter) or Options, without importing pydantic
    if not isinstance(value, type) and callable(getattr(value, "model_dump", None)):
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
