"""Physics models.  Each analysis is looked up by (model, analysis) name."""

from __future__ import annotations

import importlib

from stabmap.models.base import Analysis

# (model, analysis) -> "module:attribute" of an Analysis object; imported
# lazily so that one model's import cost is not paid by another's case.
ANALYSES: dict[tuple[str, str], str] = {
    ("beam-thrust", "constant"): "stabmap.models.beam_thrust:CONSTANT",
    ("beam-thrust", "critical"): "stabmap.models.beam_thrust:CRITICAL",
    ("beam-thrust", "pulsating"): "stabmap.models.beam_thrust:PULSATING",
    ("wing-rock", "amplitude"): "stabmap.models.wing_rock:AMPLITUDE",
    ("wing-rock", "response"): "stabmap.models.wing_rock:RESPONSE",
    ("spinning-rocket", "boundary"): "stabmap.models.spinning_rocket:BOUNDARY",
}

MODELS: tuple[str, ...] = tuple(sorted({model for model, _ in ANALYSES}))


def analyses_of(model: str) -> list[str]:
    """Names of the analyses a model offers."""
    return sorted(name for m, name in ANALYSES if m == model)


def get_analysis(model: str, analysis: str) -> Analysis:
    """Import and return the Analysis object for ``(model, analysis)``."""
    module_name, attribute = ANALYSES[(model, analysis)].split(":")
    return getattr(importlib.import_module(module_name), attribute)
