"""Diagrams.  Each reads a stored result; none recomputes physics."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from matplotlib.figure import Figure

# (model, analysis) -> "module:function"; function(result, path) draws the figure,
# writes it to path (a PNG) unless path is None, and returns it.
PLOTS: dict[tuple[str, str], str] = {
    ("beam-thrust", "constant"): "stabmap.plots.beam_thrust:plot_constant",
    ("beam-thrust", "critical"): "stabmap.plots.beam_thrust:plot_critical",
    ("beam-thrust", "pulsating"): "stabmap.plots.beam_thrust_pulsating:plot_pulsating",
    ("wing-rock", "amplitude"): "stabmap.plots.wing_rock:plot_amplitude",
    ("wing-rock", "response"): "stabmap.plots.wing_rock:plot_response",
    ("spinning-rocket", "boundary"): "stabmap.plots.spinning_rocket:plot_boundary",
}


def get_plotter(model: str, analysis: str) -> Callable[..., Figure]:
    """Import and return the plotting function for ``(model, analysis)``."""
    module_name, attribute = PLOTS[(model, analysis)].split(":")
    return getattr(importlib.import_module(module_name), attribute)


def save_figure(figure: Figure, path: str | Path | None, dpi: int) -> Figure:
    """Write ``figure`` to ``path`` (unless None) and return it, for the API's
    ``stabmap.plot`` to hand the Figure itself to a notebook."""
    if path is not None:
        figure.savefig(path, dpi=dpi)
    return figure
