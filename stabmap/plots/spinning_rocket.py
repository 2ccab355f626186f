"""P-U stability chart of the spinning elastic rocket (Tomita Figs. 4-10).

Reads a stored ``spinning-rocket``/``boundary`` result; computes no physics
(the overlays were computed by the analysis's finalize and stored).  A sweep
over exactly spin and speed draws the paper's chart in the stored and the
normalised axes; a third axis gives one panel per value (or the value chosen
by ``output.figure_slice``); any other sweep draws the region type as a map,
or the growth rate against a single axis.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from stabmap.plots.common import (
    DPI,
    FigureOptions,
    _finite,
    _stored_case,
    apply_figure_slice,
    axis_label,
    coordinate,
    figure_options,
    fixed_text,
    line_styles,
    name_ticks,
    ordered,
    parameter_text,
    set_scale,
    slice_result,
    slice_title,
    style_context,
    two_lines,
    with_si_prefixes,
)
from stabmap.result import Result

# overlay variable -> label (equation numbers of Tomita's paper)
_OVERLAYS: dict[str, str] = {
    "overlay_divergence_eq29": "Eq. (29) divergence, $P = 0$",
    "overlay_rigid_eq40": "Eq. (40) rigid flutter (printed)",
    "overlay_rigid_corrected": "rigid flutter, Eq. (37) re-derived",
    "overlay_low_speed_eq52": "Eq. (52) low speed",
    "overlay_small_spin_eq69": "Eq. (69) small spin, A",
    "overlay_small_spin_eq70": "Eq. (70) small spin, B",
    "overlay_empirical_eq84": "Eq. (84) empirical",
    "overlay_empirical_eq85": "Eq. (85) empirical",
    "overlay_whirl_eq54": "Eq. (54) whirl",
}
_TYPE_COLOURS = ("#ffffff", "#f4a582", "#92c5de", "#c2a5cf")
_TYPE_NAMES = ("stable", "divergence", "flutter", "whirl")
_EQUATIONS = {"tomita-printed": "equations as printed by Tomita",
              "whirl-corrected": "equations with the whirl velocity restored"}
_SPEED = r"flight speed $U/(\omega_B l)$"
_SPIN = r"spin rate $P/\omega_B$"


def _kinds(result: Result, y_name: str, x_name: str) -> np.ndarray:
    kind = ordered(result, "instability_mechanism", [y_name, x_name]).astype(float)
    return np.where((kind < 0) | (kind > 3), np.nan, kind)


def _type_map(axis: Axes, x: np.ndarray, y: np.ndarray, kind: np.ndarray) -> None:
    axis.pcolormesh(x, y, kind, cmap=ListedColormap(_TYPE_COLOURS),
                    norm=BoundaryNorm(np.arange(-0.5, 4.5), 4), shading="nearest",
                    rasterized=True, antialiased=False)


def _panel(axis: Any, result: Result, speed_scale: float, spin_scale: float,
           styles: dict[str, dict[str, Any]]) -> None:
    speed = np.asarray(result.data["speed"], dtype=float) / speed_scale
    spin = np.asarray(result.data["spin"], dtype=float) / spin_scale
    _type_map(axis, speed, spin, _kinds(result, "spin", "speed"))
    if "unstable_lo" in result.data and result.dims["unstable_lo"][0] == "spin":
        for name in ("unstable_lo", "unstable_hi"):
            edges = _finite(np.asarray(result.data[name]))
            rows = np.broadcast_to(spin[:, None], edges.shape)
            inside = np.isfinite(edges) & (edges > speed.min() * speed_scale) & (
                edges < speed.max() * speed_scale)
            axis.plot(edges[inside] / speed_scale, rows[inside], "k.", markersize=1.5,
                      markeredgewidth=0, label="located edge" if name == "unstable_lo" else None)
    for name, label in _OVERLAYS.items():
        if name not in result.data or name not in styles:
            continue
        values = _finite(np.asarray(result.data[name]))
        if result.dims[name] == ("overlay_spin",):
            x = values / speed_scale
            y = np.asarray(result.data["overlay_spin"], dtype=float) / spin_scale
        else:
            x = np.asarray(result.data["overlay_speed"], dtype=float) / speed_scale
            y = values / spin_scale
        axis.plot(x, y, linewidth=0.9, label=label, **styles[name])
    if speed.max() > speed.min():  # one value: Matplotlib picks a span around it
        axis.set_xlim(speed.min(), speed.max())
    if spin.max() > spin.min():
        axis.set_ylim(spin.min(), spin.max())


def _overlay_styles(result: Result) -> dict[str, dict[str, Any]]:
    """Greyscale-safe (colour, dash, marker) for each overlay with finite values."""
    present = [name for name in _OVERLAYS if name in result.data
               and np.isfinite(_finite(np.asarray(result.data[name]))).any()]
    return dict(zip(present, line_styles(len(present)), strict=True))


def _line_handles(axis: Axes) -> list[Any]:
    """The panel's labelled lines; the tiny edge dots get a visible legend marker."""
    handles, labels = axis.get_legend_handles_labels()
    return [Line2D([], [], color="k", marker=".", ls="none", ms=4, label=label)
            if label == "located edge" else handle
            for handle, label in zip(handles, labels, strict=True)]


def _type_handles(kinds: np.ndarray) -> list[Any]:
    """Legend patches for the region types that appear on the chart only."""
    present = {int(k) for k in np.unique(kinds[np.isfinite(kinds)])}
    return [Patch(facecolor=_TYPE_COLOURS[k], edgecolor="0.5", label=_TYPE_NAMES[k])
            for k in (1, 2, 3) if k in present]


def _title(result: Result, what: str) -> str:
    given = _stored_case(result).get("parameters") or {}
    names = [n for n in ("mu", "gyration_sq", "magnus_force", "magnus_moment",
                         "inertia_ratio", "spin", "speed") if n in given]
    details = fixed_text(result, names)
    equations = str(result.attrs.get("equations", result.parameters.get(
        "equations", "tomita-printed")))
    parts = [p for p in (details, _EQUATIONS.get(equations, f"equations: {equations}"),
                         slice_title(result)) if p]
    return two_lines(what, ", ".join(parts))


def _chart(result: Result, options: FigureOptions) -> Figure:
    speed_scale = float(result.attrs.get("speed_scale_UcrP0", np.nan))
    spin_scale = float(result.attrs.get("spin_scale_PcrU0", 1.0))
    # a structure case: axes in m/s and rad/s; the scales are ω_B l and ω_B times them
    si = "bending_frequency" in result.attrs
    if si:
        speed_scale *= float(result.attrs["speed_scale"])
        spin_scale *= float(result.attrs["spin_scale"])
    panels = 2 if np.isfinite(speed_scale) and speed_scale > 0 else 1
    width = options.style.page_width if panels == 2 else options.style.column_width
    figure = Figure(figsize=(width, 0.62 * width if panels == 2 else 1.05 * width),
                    layout="constrained")
    axes = figure.subplots(1, panels, squeeze=False)
    styles = _overlay_styles(result)
    _panel(axes[0, 0], result, 1.0, 1.0, styles)
    axes[0, 0].set_xlabel(axis_label(result, "speed") if si else _SPEED)
    axes[0, 0].set_ylabel(axis_label(result, "spin") if si else _SPIN)
    if panels == 2:
        axes[0, 0].set_title("as computed")
        _panel(axes[0, 1], result, speed_scale, spin_scale, styles)
        axes[0, 1].set_title(rf"normalised: $U_0 = {speed_scale:.4g}$"
                             + (" m/s" if si else "") + r" (exact, $P = 0$), "
                             r"$P_0 = \omega_B$ (Eq. 47)")
        axes[0, 1].set_xlabel(r"$U/U_{cr,P=0}$")
        axes[0, 1].set_ylabel(r"$P/P_{cr,U=0}$")
    handles = _line_handles(axes[0, 0])
    handles += _type_handles(_kinds(result, "spin", "speed"))
    figure.legend(handles=handles, loc="outside lower center", ncol=4 if panels == 2 else 2,
                  frameon=False)
    figure.suptitle(_title(result, "Spinning elastic rocket: stability chart"))
    return figure


def _small_multiples(result: Result, options: FigureOptions, panel_axis: str) -> Figure:
    values = np.asarray(result.data[panel_axis])
    columns = min(values.size, 3)
    rows = int(np.ceil(values.size / columns))
    figure = Figure(figsize=(options.style.page_width,
                             rows * 0.85 * options.style.page_width / columns + 1.0),
                    layout="constrained")
    grid = figure.subplots(rows, columns, squeeze=False, sharex=True, sharey=True)
    kinds = np.full(1, np.nan)
    handles: list[Any] = []
    for index, ax in enumerate(grid.flat):
        if index >= values.size:
            ax.set_visible(False)
            continue
        part = slice_result(result, panel_axis, index)
        styles = _overlay_styles(part)
        _panel(ax, part, 1.0, 1.0, styles)
        kinds = np.concatenate([kinds, _kinds(part, "spin", "speed").ravel()])
        ax.set_title(parameter_text(panel_axis, part.parameters[panel_axis], result))
        if index % columns == 0:
            ax.set_ylabel(_SPIN)
        if index + columns >= values.size:
            ax.set_xlabel(_SPEED)
        if index == 0:
            handles = _line_handles(ax)
    figure.legend(handles=handles + _type_handles(kinds), loc="outside lower center", ncol=4,
                  frameon=False)
    figure.suptitle(_title(result, "Spinning elastic rocket: stability chart"))
    return figure


def _generic(result: Result, options: FigureOptions) -> Figure:
    """Sweeps other than (spin, speed): type map over two axes, growth rate over one."""
    dims = [n for n in result.dims["growth_rate"]]
    if len(dims) == 1:
        figure = Figure(figsize=(options.style.column_width,
                                 0.8 * options.style.column_width), layout="constrained")
        axis = figure.add_subplot()
        x, names = coordinate(result, dims[0])
        growth = _finite(np.asarray(result.data["growth_rate"]))
        axis.plot(x, growth, "k-", linewidth=1.0, label="growth rate")
        kinds = _finite(np.asarray(result.data["instability_mechanism"]))
        for code in (1, 2, 3):
            pick = kinds == code
            if pick.any():
                axis.plot(x[pick], growth[pick], "o", ms=3.0, ls="none",
                          color=_TYPE_COLOURS[code], markeredgecolor="0.3",
                          label=_TYPE_NAMES[code])
        axis.axhline(0.0, color="0.6", linewidth=0.6)
        axis.set_xlabel(axis_label(result, dims[0]))
        axis.set_ylabel(r"growth rate per unit $\omega_B t$")
        if names is None:
            set_scale(axis, options, x=dims[0])
        name_ticks(axis, "x", names)
        axis.grid(True, alpha=0.3)
        figure.legend(loc="outside lower center", ncol=2, frameon=False)
        figure.suptitle(_title(result, "Spinning elastic rocket: growth rate"))
        return figure
    y_name, x_name = dims[-2], dims[-1]
    extra = dims[:-2]

    def panel(ax: Axes, part: Result) -> np.ndarray:
        kind = _kinds(part, y_name, x_name)
        (x, x_names), (y, y_names) = coordinate(part, x_name), coordinate(part, y_name)
        _type_map(ax, x, y, kind)
        set_scale(ax, options, x=x_name if x_names is None else None,
                  y=y_name if y_names is None else None)
        name_ticks(ax, "x", x_names)
        name_ticks(ax, "y", y_names)
        return kind

    if extra:
        values = np.asarray(result.data[extra[0]])
        columns = min(values.size, 3)
        rows = int(np.ceil(values.size / columns))
        figure = Figure(figsize=(options.style.page_width,
                                 rows * 0.85 * options.style.page_width / columns + 1.0),
                        layout="constrained")
        grid = figure.subplots(rows, columns, squeeze=False, sharex=True, sharey=True)
        parts = [np.full(1, np.nan)]
        for index, ax in enumerate(grid.flat):
            if index >= values.size:
                ax.set_visible(False)
                continue
            part = slice_result(result, extra[0], index)
            parts.append(panel(ax, part).ravel())
            ax.set_title(parameter_text(extra[0], part.parameters[extra[0]], result))
            if index % columns == 0:
                ax.set_ylabel(axis_label(result, y_name))
            if index + columns >= values.size:
                ax.set_xlabel(axis_label(result, x_name))
        kind = np.concatenate(parts)
    else:
        figure = Figure(figsize=(options.style.column_width,
                                 0.95 * options.style.column_width), layout="constrained")
        ax = figure.add_subplot()
        kind = panel(ax, result)
        ax.set_xlabel(axis_label(result, x_name))
        ax.set_ylabel(axis_label(result, y_name))
    handles = [Patch(facecolor="#ffffff", edgecolor="0.5", label="stable")]
    handles += _type_handles(kind)
    figure.legend(handles=handles, loc="outside lower center", ncol=4, frameon=False)
    figure.suptitle(_title(result, "Spinning elastic rocket: region type"))
    return figure


@with_si_prefixes
def draw_boundary(result: Result, options: FigureOptions) -> Figure:
    """Draw the P-U chart of a ``boundary`` result (see the module docstring).

    Region types are shaded (white stable, legend entries only for the types
    present), located edges are dots, the paper's closed-form limits are
    overlaid in greyscale-safe line styles.
    """
    result = apply_figure_slice(result, options)
    dims = set(result.dims["instability_mechanism"])
    if dims == {"spin", "speed"}:
        return _chart(result, options)
    if {"spin", "speed"} < dims and len(dims) == 3:
        return _small_multiples(result, options, next(n for n in result.axes
                                                      if n not in ("spin", "speed")))
    return _generic(result, options)


def plot_boundary(result: Result, path: str | Path) -> None:
    """Draw :func:`draw_boundary` into ``path``.

    Parameters
    ----------
    result
        A ``spinning-rocket``/``boundary`` result.
    path
        Figure file to write.
    """
    options = figure_options(result)
    with style_context(options):
        draw_boundary(result, options).savefig(path, dpi=DPI)


