"""What every diagram shares: style presets, axis labels, slices, generic layouts.

A diagram reads a stored :class:`~stabmap.result.Result` and recomputes
nothing.  Its look comes from the case file's ``output`` section as stored in
the result (``output.style``, ``output.figure_slice``); its axis labels from
the symbol table below, or from the file's ``long_name``/``units``; log axes
from the sweep's recorded ``spacing`` (or geometric spacing of the values).

Nothing here changes matplotlib's global state: styles apply through
:func:`style_context` (an ``rc_context`` around drawing and saving only).
"""

from __future__ import annotations

import contextlib
import functools
import itertools
import re
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import ScalarFormatter

from stabmap.result import Result

# Resolution of raster output: print quality at the printed size.
DPI = 300


@dataclass(frozen=True)
class Style:
    """Figure sizes [in] and font sizes [pt] at the printed size."""

    name: str
    column_width: float  # one journal column
    page_width: float  # the full text width of a page
    font: float  # axis labels, tick labels, legends
    small: float  # annotations (never below 7 pt for ``paper``)
    title: float
    line: float  # default line width [pt]

    def rc(self) -> dict[str, Any]:
        """rcParams applied (temporarily) while a figure is drawn and saved."""
        return {
            "font.size": self.font,
            "axes.titlesize": self.title,
            "axes.labelsize": self.font,
            "xtick.labelsize": self.font,
            "ytick.labelsize": self.font,
            "legend.fontsize": self.small,
            "legend.title_fontsize": self.small,
            "figure.titlesize": self.title,
            "lines.linewidth": self.line,
            "axes.linewidth": 0.6 * self.line,
            "grid.linewidth": 0.4 * self.line,
            "savefig.dpi": DPI,
            "mathtext.fontset": "dejavusans",
        }


# paper: single column 3.5 in, page 7.2 in (common journal text widths),
# 8 pt labels and 7 pt annotations at that size; slide: 16:9 slide width.
STYLES: dict[str, Style] = {
    "paper": Style("paper", 3.5, 7.2, 8.0, 7.0, 8.5, 1.0),
    "slide": Style("slide", 6.5, 11.0, 14.0, 12.0, 15.0, 1.8),
}
DEFAULT_STYLE = "paper"


@dataclass(frozen=True)
class FigureOptions:
    """How to draw one result: its style, a chosen slice, its log axes."""

    style: Style = STYLES[DEFAULT_STYLE]
    figure_slice: dict[str, float] = field(default_factory=dict)
    log_axes: frozenset[str] = frozenset()


def _stored_case(result: Result) -> dict[str, Any]:
    """The case file stored in the result (validated when the run started)."""
    import yaml

    text = result.attrs.get("case_yaml", "")
    try:
        data = yaml.safe_load(text) if isinstance(text, str) and text else {}
    except yaml.YAMLError:
        data = {}
    return data if isinstance(data, dict) else {}


def is_geometric(values: np.ndarray) -> bool:
    """True for at least three positive values in a constant ratio (not constant steps)."""
    values = np.asarray(values, dtype=float)
    if values.ndim != 1 or values.size < 3 or not np.all(np.isfinite(values)) or np.any(
            values <= 0):
        return False
    ratios = values[1:] / values[:-1]
    steps = np.diff(values)
    # 1e-6: values written by np.geomspace and read back agree to rounding
    geometric = np.allclose(ratios, ratios[0], rtol=1e-6) and abs(ratios[0] - 1.0) > 1e-6
    linear = np.allclose(steps, steps[0], rtol=1e-6)
    return bool(geometric and not linear)


def figure_options(result: Result) -> FigureOptions:
    """Style, slice and log axes of ``result`` from its stored case file."""
    case = _stored_case(result)
    output: dict[str, Any] = case["output"] if isinstance(case.get("output"), dict) else {}
    style = STYLES.get(str(output.get("style", DEFAULT_STYLE)), STYLES[DEFAULT_STYLE])
    chosen = output.get("figure_slice") or {}
    figure_slice = {str(k): float(v) for k, v in chosen.items()} if isinstance(
        chosen, dict) else {}
    sweep: dict[str, Any] = case["sweep"] if isinstance(case.get("sweep"), dict) else {}
    log_axes = set()
    for name in result.axes:
        spec = sweep.get(name)
        recorded = isinstance(spec, dict) and spec.get("spacing") == "log"
        if name in result.data and (recorded or is_geometric(result.data[name])):
            log_axes.add(name)
    return FigureOptions(style, figure_slice, frozenset(log_axes))


@contextlib.contextmanager
def style_context(options: FigureOptions) -> Iterator[None]:
    """Apply the style's rcParams while drawing and saving, restored after."""
    import matplotlib as mpl

    with mpl.rc_context(options.style.rc()):  # type: ignore[arg-type]
        yield


def new_figure(options: FigureOptions, width: str = "column", aspect: float = 0.75,
               height: float | None = None) -> Figure:
    """A bare :class:`Figure` (no pyplot) at the style's column or page width.

    ``aspect`` is height/width unless ``height`` [in] is given.
    """
    inches = options.style.column_width if width == "column" else options.style.page_width
    return Figure(figsize=(inches, height if height is not None else aspect * inches),
                  layout="constrained")


# ----------------------------------------------------------------------------
# Names in words and symbols

# parameter -> (words, mathtext symbol); units come from the file
SYMBOLS: dict[str, tuple[str, str]] = {
    # beam-thrust (Beal 1965)
    "modes": ("number of modes", r"$N$"),
    "thrust": ("thrust", r"$\bar T_0$"),
    "control_gain": ("control gain", r"$K_\theta$"),
    "sensor_station": ("sensor station", r"$\xi_G$"),
    "thrust_ratio": ("thrust ratio", r"$\gamma = T_1/T_0$"),
    "forcing_frequency": ("forcing frequency", r"$\bar\Omega = \Omega/\omega_1$"),
    "longitudinal_frequency": ("longitudinal frequency", r"$\bar\omega_L$"),
    # wing-rock (Ahn, Sheen, Kim: wing rock by multiple time scales)
    "alpha0_deg": ("nominal angle of attack", r"$\alpha_0$"),
    "Ixx": ("roll moment of inertia", r"$I_{xx}$"),
    "Iyy": ("pitch moment of inertia", r"$I_{yy}$"),
    "Izz": ("yaw moment of inertia", r"$I_{zz}$"),
    "Ixz": ("product of inertia", r"$I_{xz}$"),
    "span": ("wing span", r"$b$"),
    "chord": ("wing chord", r"$c$"),
    "area": ("wing area", r"$S$"),
    "density": ("air density", r"$\rho$"),
    "airspeed": ("airspeed", r"$V$"),
    "initial_roll_deg": ("initial roll angle", r"$\phi(0)$"),
    "initial_pitch_deg": ("initial pitch angle", r"$\theta(0)$"),
    # spinning-rocket (Tomita)
    "mu": ("density ratio", r"$\mu = \rho S l/2M$"),
    "CL_sum": ("lift slope sum", r"$\Sigma C_{Li}$"),
    "Cm_sum": ("moment slope sum", r"$\Sigma C_{mi}$"),
    "Cm_d_sum": ("moment arm sum", r"$\Sigma C_{mi} d_i$"),
    "CL_f_sum": ("lift-mode sum", r"$\Sigma C_{Li} f_i$"),
    "CL_fp_sum": ("lift-slope-mode sum", r"$\Sigma C_{Li} f_i'$"),
    "CL_ffp_sum": ("lift mode-product sum", r"$\Sigma C_{Li} f_i f_i'$"),
    "CL_f2_sum": ("lift mode-square sum", r"$\Sigma C_{Li} f_i^2$"),
    "Cm_f_sum": ("moment-mode sum", r"$\Sigma C_{mi} f_i$"),
    "Cm_fp_sum": ("moment-slope-mode sum", r"$\Sigma C_{mi} f_i'$"),
    "gyration_sq": ("squared radius of gyration", r"$k^2$"),
    "magnus_force": ("Magnus force coefficient", r"$k_f$"),
    "magnus_moment": ("Magnus moment coefficient", r"$k_m$"),
    "magnus_mode": ("Magnus mode coefficient", r"$k_e$"),
    "inertia_ratio": ("inertia ratio", r"$i_0$"),
    "spin": ("spin rate", r"$P/\omega_B$"),
    "speed": ("flight speed", r"$U/(\omega_B l)$"),
}
# dimensional (SI) forms of nondimensional symbols, for a ``structure`` case
SI_SYMBOLS = {"thrust": r"$T_0$", "forcing_frequency": r"$f$", "speed": r"$U$",
              "spin": r"$P$"}


def units_text(units: object) -> str:
    """``m s-1`` -> ``m s$^{-1}$``, ``kg m2`` -> ``kg m$^{2}$``; ``1`` -> ``""``."""
    text = str(units or "").strip()
    if text in ("", "1"):
        return ""
    text = re.sub(r"\bdegree\b", "deg", text)  # the UDUNITS name, as figures print it
    return re.sub(r"\b([A-Za-z]+)(-?\d+)\b", r"\1$^{\2}$", text)


def words(text: str) -> str:
    """Plain words for a label: no code-style underscores outside mathtext."""
    parts = re.split(r"(\$[^$]*\$)", text)
    return "".join(part if part.startswith("$") else part.replace("_", " ") for part in parts)


def symbol(name: str, result: Result | None = None) -> str:
    """Mathtext symbol of a parameter (its name in words if it has none)."""
    if result is not None and name in SI_SYMBOLS and units_text(
            result.variable_attrs.get(name, {}).get("units")):
        return SI_SYMBOLS[name]
    if name in SYMBOLS:
        return SYMBOLS[name][1].split(" = ")[0] + ("$" if " = " in SYMBOLS[name][1] else "")
    return words(name)


def axis_label(result: Result, name: str) -> str:
    """``words symbol [units]`` for a coordinate or variable of ``result``."""
    attributes = result.variable_attrs.get(name, {})
    units = units_text(attributes.get("units"))
    if name.endswith("_deg"):
        units = units or "deg"
    if name in SYMBOLS:
        text, math = SYMBOLS[name]
        if name in SI_SYMBOLS and units:
            math = SI_SYMBOLS[name]
    else:
        text, math = words(str(attributes.get("long_name") or name)), ""
    label = f"{text} {math}".strip()
    return f"{label} [{units}]" if units else label


def value_text(value: Any) -> str:
    """A parameter value as printed in a title: ``10``, ``0.1``, ``1.5e+03``, ``∞``."""
    if isinstance(value, (bool, np.bool_)):
        return "on" if value else "off"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        if np.isinf(value):
            return r"$\infty$" if value > 0 else r"$-\infty$"
        return f"{float(value):.4g}"
    return words(str(value))


def parameter_text(name: str, value: Any, result: Result | None = None) -> str:
    """``$\\bar T_0$ = 10``: a fixed parameter as a symbol with its value."""
    units = ""
    if result is not None:
        units = units_text(result.variable_attrs.get(name, {}).get("units"))
    if name.endswith("_deg"):
        return f"{symbol(name, result)} = {value_text(value)}°"
    if units in _PREFIXABLE and isinstance(value, (float, np.floating)) and np.isfinite(value):
        return f"{symbol(name, result)} = {si_value_text(float(value), units)}"
    return f"{symbol(name, result)} = {value_text(value)}" + (f" {units}" if units else "")


def fixed_text(result: Result, names: Sequence[str]) -> str:
    """The fixed parameters among ``names`` (not swept), as symbols with values."""
    parts = [parameter_text(name, result.parameters[name], result) for name in names
             if name in result.parameters and name not in result.axes
             and isinstance(result.parameters[name], (int, float, np.number))]
    return ", ".join(parts)


def slice_values(result: Result) -> dict[str, Any]:
    """The axes a slice has fixed (recorded in ``attrs['slice']``)."""
    return dict(result.attrs.get("slice", {}))


# ----------------------------------------------------------------------------
# Slices of a result

def slice_result(result: Result, axis: str, index: int) -> Result:
    """The result at one value of a sweep axis; the axis becomes a fixed parameter.

    Every variable with that dimension is indexed; the value is recorded in
    ``parameters`` and in ``attrs['slice']`` (for panel titles).
    """
    value = np.asarray(result.data[axis])[index]
    sliced = Result(attrs=dict(result.attrs), axes=tuple(a for a in result.axes if a != axis),
                    parameters=dict(result.parameters),
                    variable_attrs=dict(result.variable_attrs))
    for name, values in result.data.items():
        dims = result.dims.get(name, ())
        if name == axis:
            continue
        if axis in dims:
            position = dims.index(axis)
            sliced.data[name] = np.take(values, index, axis=position)
            sliced.dims[name] = dims[:position] + dims[position + 1:]
        else:
            sliced.data[name] = values
            sliced.dims[name] = dims
    plain = value.item() if isinstance(value, np.generic) else value
    sliced.parameters[axis] = plain
    sliced.attrs["slice"] = {**slice_values(result), axis: plain}
    return sliced


def nearest_index(values: np.ndarray, wanted: float) -> int:
    """Index of the axis value closest to ``wanted``."""
    return int(np.argmin(np.abs(np.asarray(values, dtype=float) - wanted)))


def apply_figure_slice(result: Result, options: FigureOptions) -> Result:
    """Fix the axes named by ``output.figure_slice`` at their chosen values."""
    for axis, wanted in options.figure_slice.items():
        if axis in result.axes and axis in result.data:
            result = slice_result(result, axis, nearest_index(result.data[axis], wanted))
    return result


def grid_shape(figure: Figure, count: int, columns: int | None = None
               ) -> tuple[int, int]:
    """Rows and columns for ``count`` small multiples."""
    columns = columns or min(count, 3)
    return int(np.ceil(count / columns)), columns


def small_multiples(result: Result, axis: str, options: FigureOptions,
                    draw_panel: Callable[[Axes, Result, FigureOptions], None],
                    title: str, width: str = "page", panel_aspect: float = 0.8
                    ) -> Figure:
    """One panel per value of ``axis``, each drawn by ``draw_panel``, shared axes.

    Panel titles name the value (symbol = value); the figure title is ``title``.
    """
    values = np.asarray(result.data[axis])
    rows, columns = grid_shape(Figure(), values.size)
    inches = options.style.page_width if width == "page" else options.style.column_width
    figure = Figure(figsize=(inches, rows * panel_aspect * inches / columns + 0.5),
                    layout="constrained")
    axes = figure.subplots(rows, columns, squeeze=False, sharex=True, sharey=True)
    for index in range(rows * columns):
        ax = axes.flat[index]
        if index >= values.size:
            ax.set_visible(False)
            continue
        panel = slice_result(result, axis, index)
        draw_panel(ax, panel, options)
        ax.set_title(parameter_text(axis, panel.parameters[axis], result))
        if index % columns:
            ax.set_ylabel("")
        if index < (rows - 1) * columns and index + columns < values.size:
            ax.set_xlabel("")
    figure.suptitle(title)
    return figure


# ----------------------------------------------------------------------------
# Line styles that survive greyscale printing

_COLOURS = ("#000000", "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00",
            "#56B4E9", "#999999")  # Okabe-Ito: colour-blind safe
_DASHES: tuple[Any, ...] = ("-", "--", ":", "-.", (0, (6, 2, 1, 2, 1, 2)), (0, (1, 1)),
                            (0, (8, 3)), (0, (3, 1, 1, 1, 1, 1, 1, 1)))
_MARKERS = (None, "o", "s", "^", "v", "D", "x", "+")


def line_styles(count: int) -> list[dict[str, Any]]:
    """``count`` distinct (colour, dash, marker) combinations.

    Dash patterns alone tell the first eight apart in greyscale; markers
    (every few points) the next ones.
    """
    styles = []
    for index, (marker, dash) in enumerate(itertools.product(_MARKERS, _DASHES)):
        if index >= count:
            break
        styles.append({"color": _COLOURS[index % len(_COLOURS)], "linestyle": dash,
                       "marker": marker, "markevery": 0.1 if marker else None,
                       "markersize": 3.0, "markerfacecolor": "none"})
    return styles


def place_labels(ax: Axes, positions: Sequence[float], texts: Sequence[str],
                 colours: Sequence[str] | str, fontsize: float, side: str = "top",
                 ) -> list[Any]:
    """Labels of x positions in one row just outside the frame, spread apart.

    Labels are pushed sideways until no two overlap (each keeps the order of
    its point) and joined to their point on the frame by a thin leader line,
    so crowded values (N = 3, 4, 5 critical thrusts) stay readable.  ``side``
    is ``"top"`` (above the frame) or ``"bottom"`` (below the tick labels is
    the caller's business: use it for axes without tick labels).
    Returns the annotations.
    """
    colour_list = [colours] * len(texts) if isinstance(colours, str) else list(colours)
    figure = ax.get_figure()
    width_points = ax.get_position().width * figure.get_figwidth() * 72.0  # type: ignore[union-attr]
    low, high = ax.get_xlim()
    scale = ax.get_xscale()

    def fraction(x: float) -> float:
        if scale == "log":
            return float((np.log(x) - np.log(low)) / (np.log(high) - np.log(low)))
        return float((x - low) / (high - low))

    inside = [i for i, x in enumerate(positions) if low <= float(positions[i]) <= high
              and (scale != "log" or x > 0)]
    if not inside:
        return []
    anchors = np.array([fraction(float(positions[i])) * width_points for i in inside])
    halves = np.array([0.5 * 0.6 * fontsize * len(_plain(texts[i])) + 1.5 for i in inside])
    order = np.argsort(anchors, kind="stable")
    placed = _spread(anchors[order], halves[order], 0.0, width_points)
    sign = 1.0 if side == "top" else -1.0
    rise = 1.2 * fontsize
    notes = []
    for slot, rank in enumerate(order):
        index = inside[rank]
        offset = placed[slot] - anchors[rank]
        notes.append(ax.annotate(
            texts[index], xy=(float(positions[index]), 1.0 if side == "top" else 0.0),
            xycoords=("data", "axes fraction"), xytext=(offset, sign * rise),
            textcoords="offset points", ha="center",
            va="bottom" if side == "top" else "top", fontsize=fontsize,
            color=colour_list[index], annotation_clip=False,
            arrowprops={"arrowstyle": "-", "color": colour_list[index], "linewidth": 0.4,
                        "shrinkA": 0.0, "shrinkB": 0.0, "relpos": (0.5, 0.0 if side ==
                                                                   "top" else 1.0)}))
    return notes


def _spread(centres: np.ndarray, halves: np.ndarray, low: float, high: float) -> np.ndarray:
    """Sorted centres moved the least so intervals ``centre ± half`` do not overlap.

    Touching labels merge into a block centred on its points' mean (the
    classic 1-D label-placement sweep); blocks stay inside ``[low, high]``.
    """
    blocks: list[list[int]] = []
    for i in range(len(centres)):
        blocks.append([i])
        while True:
            block = blocks[-1]
            first, _ = _block_span(centres, halves, block, low, high)
            if len(blocks) > 1:
                previous = blocks[-2]
                _, end = _block_span(centres, halves, previous, low, high)
                if end > first:
                    blocks[-2:] = [previous + block]
                    continue
            break
    placed = np.empty(len(centres))
    for block in blocks:
        start, _ = _block_span(centres, halves, block, low, high)
        widths = 2.0 * halves[block]
        placed[block] = start + np.cumsum(widths) - 0.5 * widths
    return placed


def _block_span(centres: np.ndarray, halves: np.ndarray, block: list[int], low: float,
                high: float) -> tuple[float, float]:
    """Start and end of a block of labels centred on its points, kept in range."""
    total = float(2.0 * halves[block].sum())
    start = float(centres[block].mean()) - 0.5 * total
    start = max(min(start, high - total), low)
    return start, start + total


def _plain(text: str) -> str:
    """Roughly the printed characters of a mathtext label (for widths)."""
    return re.sub(r"\\[A-Za-z]+|[${}_^]", "", text) + "x"


# ----------------------------------------------------------------------------
# Generic layouts: any result, any number of axes

def main_variable(result: Result, preferred: Sequence[str]) -> str | None:
    """The first of ``preferred`` stored with exactly the sweep axes as dims."""
    for name in preferred:
        if name in result.data and set(result.dims.get(name, ())) == set(result.axes):
            return name
    candidates = [name for name in result.data if name not in result.axes
                  and set(result.dims.get(name, ())) == set(result.axes) and name != "status"
                  and np.asarray(result.data[name]).dtype.kind in "fiu"]
    return candidates[0] if candidates else None


def _finite(values: np.ndarray) -> np.ndarray:
    """float values with non-finite and absurd magnitudes (|v| > 1e300) as NaN."""
    values = np.asarray(values, dtype=float)
    return np.where(np.isfinite(values) & (np.abs(values) < 1e300), values, np.nan)


def coordinate(result: Result, name: str) -> tuple[np.ndarray, list[str] | None]:
    """Plot positions of an axis: its values, or 0, 1, 2 ... with value labels.

    Values beyond ±1e300 (a valid sweep over ±1e308, say) overflow any
    linear transform (their span is infinite); they are drawn at equal steps
    and the ticks name the values.
    """
    values = np.asarray(result.data[name], dtype=float)
    finite = np.all(np.isfinite(values)) and np.max(np.abs(values), initial=0.0) < 1e300
    if finite and np.isfinite(np.ptp(values)):
        return values, None
    return np.arange(values.size, dtype=float), [f"{v:.3g}" for v in values]


def name_ticks(ax: Axes, which: str, labels: list[str] | None) -> None:
    """Ticks at 0, 1, 2 ... named by ``labels`` (see :func:`coordinate`)."""
    if labels is None:
        return
    axis = ax.xaxis if which == "x" else ax.yaxis
    axis.set_ticks(np.arange(len(labels)), labels)


def ordered(result: Result, name: str, axes: Sequence[str]) -> np.ndarray:
    """``result[name]`` with its dims transposed into the order ``axes``."""
    dims = list(result.dims[name])
    return np.transpose(np.asarray(result.data[name]), [dims.index(a) for a in axes])


def set_scale(ax: Axes, options: FigureOptions, x: str | None = None,
              y: str | None = None) -> None:
    """Log axes for the sweep axes recorded (or detected) as log-spaced."""
    if x is not None and x in options.log_axes:
        ax.set_xscale("log")
    if y is not None and y in options.log_axes:
        ax.set_yscale("log")


def draw_lines(ax: Axes, result: Result, variable: str, x_axis: str,
               options: FigureOptions) -> None:
    """``variable`` over ``x_axis``; one line per value of another axis, if any."""
    x, names = coordinate(result, x_axis)
    others = [a for a in result.axes if a != x_axis]
    values = ordered(result, variable, others + [x_axis])
    families = list(itertools.product(*[range(len(result.data[a])) for a in others]))
    styles = line_styles(len(families))
    for family, style in zip(families, styles, strict=False):
        label = ", ".join(parameter_text(a, np.asarray(result.data[a])[i], result)
                          for a, i in zip(others, family, strict=True)) or None
        ax.plot(x, _finite(values[family]), label=label, **style)
    ax.set_xlabel(axis_label(result, x_axis))
    ax.set_ylabel(axis_label(result, variable))
    if names is None:
        set_scale(ax, options, x=x_axis)
    name_ticks(ax, "x", names)
    ax.grid(True, alpha=0.3)
    if len(families) > 1:
        ax.legend(loc="best")


def draw_map(ax: Axes, result: Result, variable: str, y_axis: str, x_axis: str,
             options: FigureOptions, cmap: str = "viridis") -> Any:
    """``variable`` as a colour map over two axes; returns the mesh."""
    x, x_names = coordinate(result, x_axis)
    y, y_names = coordinate(result, y_axis)
    values = _finite(ordered(result, variable, [y_axis, x_axis]))
    mesh = ax.pcolormesh(x, y, values, shading="nearest", cmap=cmap)
    ax.set_xlabel(axis_label(result, x_axis))
    ax.set_ylabel(axis_label(result, y_axis))
    set_scale(ax, options, x=x_axis if x_names is None else None,
              y=y_axis if y_names is None else None)
    name_ticks(ax, "x", x_names)
    name_ticks(ax, "y", y_names)
    return mesh


def draw_generic(result: Result, options: FigureOptions, variable: str,
                 title: str, x_axis: str | None = None, y_axis: str | None = None,
                 max_lines: int = 8) -> Figure:
    """Lines (one axis, or few curves), a map (two axes), small multiples (three).

    ``x_axis``/``y_axis`` choose the plotted axes when given (default: the
    fastest axis across, the next one up).
    """
    result = apply_figure_slice(result, options)
    axes_names = list(result.axes)
    x_axis = x_axis if x_axis in axes_names else axes_names[-1]
    remaining = [a for a in axes_names if a != x_axis]
    y_axis = y_axis if y_axis in remaining else (remaining[-1] if remaining else None)

    def panel(ax: Axes, part: Result, opts: FigureOptions) -> None:
        if y_axis is None or len(np.asarray(part.data[y_axis])) <= max_lines:
            draw_lines(ax, part, variable, x_axis, opts)
        else:
            mesh = draw_map(ax, part, variable, y_axis, x_axis, opts)
            ax.get_figure().colorbar(mesh, ax=ax,  # type: ignore[union-attr]
                                     label=axis_label(part, variable))

    extra = [a for a in remaining if a != y_axis]
    if extra:
        return small_multiples(result, extra[0], options, panel, title)
    figure = new_figure(options, "column" if y_axis is None else "page", aspect=0.7
                        if y_axis is None else 0.5)
    panel(figure.add_subplot(), result, options)
    figure.suptitle(title)
    return figure


def slice_title(result: Result) -> str:
    """``α0 = 30°`` for the axes a figure_slice fixed (empty when none)."""
    fixed = slice_values(result)
    return ", ".join(parameter_text(name, value, result) for name, value in fixed.items())


def two_lines(what: str, details: str) -> str:
    """A title: what is drawn, then the fixed parameters on a line of their own."""
    return f"{what}\n{details}" if details else what


# ----------------------------------------------------------------------------
# SI prefixes on dimensional axes (a structure case: thrust in N, 1e5-1e6)

# units that take a prefix as a whole; compound units (m s-1) keep their own
_PREFIXABLE = ("N", "Hz", "Pa", "N m", "W", "J")
_PREFIXES = {-6: "µ", -3: "m", 3: "k", 6: "M", 9: "G"}
_UNIT_IN_LABEL = re.compile(r"\[(" + "|".join(re.escape(u) for u in _PREFIXABLE) + r")\]$")


def prefix_exponent(largest: float) -> int:
    """The multiple of 3 that puts ``largest`` (> 0) into [1, 1000): 1.1e6 -> 6.

    Limited to the prefixes µ to G; 0 (no prefix) for values from 1 to 999
    and for a non-positive or non-finite ``largest``.
    """
    if not np.isfinite(largest) or largest <= 0.0:
        return 0
    exponent = 3 * int(np.floor(np.log10(largest) / 3.0))
    return exponent if exponent in _PREFIXES else 0


def si_value_text(value: float, units: str) -> str:
    """``1.187e6, "N"`` -> ``1.187 MN``: a value with the prefix that suits it."""
    exponent = prefix_exponent(abs(float(value))) if units in _PREFIXABLE else 0
    prefix = _PREFIXES.get(exponent, "")
    return f"{float(value) / 10.0 ** exponent:.4g} {prefix}{units}"


class _ScaledFormatter(ScalarFormatter):
    """Tick labels of ``value / scale``, with neither offset nor ``1e6`` factor."""

    def __init__(self, scale: float) -> None:
        super().__init__(useOffset=False)
        self.set_scientific(False)
        self.scale = scale

    def set_locs(self, locs: Any) -> None:
        super().set_locs([float(loc) / self.scale for loc in locs])

    def __call__(self, x: float, pos: int | None = None) -> str:
        return super().__call__(x / self.scale, pos)


def si_prefixes(figure: Figure) -> Figure:
    """Give each linear axis labelled ``[N]``, ``[Hz]``... the prefix its range needs.

    Matplotlib would print ``1e6`` above a thrust axis in newtons; a report
    wants ``thrust [MN]`` with ticks 0.2 ... 1.2.  Log axes keep their decades.
    """
    for ax in figure.axes:
        for axis, scale in ((ax.xaxis, ax.get_xscale()), (ax.yaxis, ax.get_yscale())):
            match = _UNIT_IN_LABEL.search(axis.get_label_text())
            if match is None or scale != "linear":
                continue
            exponent = prefix_exponent(float(np.max(np.abs(axis.get_view_interval()))))
            if exponent == 0:
                continue
            unit = match.group(1)
            axis.set_label_text(axis.get_label_text()[:match.start()]
                                + f"[{_PREFIXES[exponent]}{unit}]")
            axis.set_major_formatter(_ScaledFormatter(10.0 ** exponent))
    return figure


def with_si_prefixes(draw: Callable[..., Figure]) -> Callable[..., Figure]:
    """Decorator of a ``draw_*`` function: :func:`si_prefixes` on its figure."""

    @functools.wraps(draw)
    def drawn(*args: Any, **kwargs: Any) -> Figure:
        return si_prefixes(draw(*args, **kwargs))

    return drawn
