"""Diagrams.  Each reads a stored result; none recomputes physics.

Every ``(model, analysis)`` has a ``plot_*(result, path)`` that writes the
figure file and a ``draw_*(result, options) -> Figure`` behind it that only
draws (what tests and the Python API use).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

# (model, analysis) -> "module:function"; function(result, path) draws the PNG.
PLOTS: dict[tuple[str, str], str] = {
    ("beam-thrust", "constant"): "stabmap.plots.beam_thrust:plot_constant",
    ("beam-thrust", "critical"): "stabmap.plots.beam_thrust:plot_critical",
    ("beam-thrust", "pulsating"): "stabmap.plots.beam_thrust_pulsating:plot_pulsating",
    ("wing-rock", "amplitude"): "stabmap.plots.wing_rock:plot_amplitude",
    ("wing-rock", "response"): "stabmap.plots.wing_rock:plot_response",
    ("spinning-rocket", "boundary"): "stabmap.plots.spinning_rocket:plot_boundary",
}


def get_plotter(model: str, analysis: str) -> Callable[..., None]:
    """Import and return the plotting function for ``(model, analysis)``."""
    module_name, attribute = PLOTS[(model, analysis)].split(":")
    return getattr(importlib.import_module(module_name), attribute)


def draw(result: Any) -> Any:
    """The :class:`~matplotlib.figure.Figure` of ``result``, drawn, not saved.

    Uses the style and slice of the result's stored case file; the caller
    closes nothing (a bare Figure holds no pyplot state).
    """
    from stabmap.plots.common import figure_options, style_context

    module_name, attribute = PLOTS[(result.model, result.analysis)].split(":")
    drawer = getattr(importlib.import_module(module_name),
                     attribute.replace("plot_", "draw_", 1))
    options = figure_options(result)
    with style_context(options):
        return drawer(result, options)
