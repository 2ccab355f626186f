"""Stability chart of the ``beam-thrust`` ``pulsating`` analysis (Beal Figs. 7-9).

Reads a stored :class:`stabmap.result.Result`; recomputes nothing.  The chart
is the forcing frequency Ω̄ across against the other swept axis (thrust,
thrust ratio, ...) up; a third axis gives one panel per value (or the value
chosen by ``output.figure_slice``); a sweep without ``forcing_frequency``, or
with one axis only, draws the growth rate as lines or a map.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from stabmap.plots.common import (
    DPI,
    FigureOptions,
    apply_figure_slice,
    axis_label,
    draw_generic,
    figure_options,
    fixed_text,
    ordered,
    parameter_text,
    place_labels,
    set_scale,
    si_value_text,
    slice_result,
    slice_title,
    style_context,
    two_lines,
    with_si_prefixes,
)
from stabmap.result import Result

_FIXED = ("modes", "thrust", "thrust_ratio", "control_gain", "sensor_station",
          "longitudinal_frequency", "forcing_frequency")
_GROWTH_LABEL = r"growth rate $\max\,\ln|\rho|/T$ per unit $\tau$"
_CMAP = "YlOrRd"


def locus_mathtext(label: str, symbol: str = r"\omega") -> str:
    """Mettler locus as mathtext: ``2*omega(1)`` -> ``$2\\omega_{(1)}$``.

    ``(2*omega(1))/2`` simplifies to ``$\\omega_{(1)}$``; ``2*omega_L`` ->
    ``$2\\omega_L$``.  ``symbol`` is the frequencies' letter: ``f`` on a
    chart in Hz (a structure), where the loci are the same sums of ``f_(i)``.
    """
    text = label.replace(" ", "")
    text = re.sub(r"^\(2\*(omega\(\w+\))\)/2$", r"\1", text)
    text = re.sub(r"^\(2\*(omega_L)\)/2$", r"\1", text)
    text = text.replace("*", "")
    text = re.sub(r"omega\((\w+)\)", lambda match: f"{symbol}_{{({match.group(1)})}}", text)
    text = text.replace("omega_L", symbol + "_L")
    return f"${text}$"


def _loci(result: Result) -> tuple[list[str], list[int]]:
    """Each locus's label (the string coordinate ``locus``) and kind
    (``locus_kind``); files before CF-1.10 kept both as ``;``-joined root
    attributes."""
    if "locus" in result.data and result.data["locus"].dtype.kind in "USO":
        labels = [str(label) for label in result.data["locus"]]
        kinds = [int(k) for k in result.data.get("locus_kind", np.zeros(len(labels), int))]
        return labels, kinds
    labels = [label for label in _as_text(result.attrs.get("locus_labels", "")).split(";")
              if label]
    kinds = [int(k) for k in _as_text(result.attrs.get("locus_kinds", "")).split(";") if k]
    return labels, kinds


def _as_text(value: object) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _growth_norm(result: Result) -> LogNorm | None:
    """One log colour scale for the growth rate of every unstable grid point."""
    growth = np.asarray(result.data["growth_rate"], dtype=float)
    stable = np.asarray(result.data["stable"])
    shaded = growth[(stable == 0) & np.isfinite(growth) & (growth > 0)]
    if not shaded.size:
        return None
    high = float(shaded.max())
    # at most 4 decades: fainter growth is indistinguishable from the edge
    return LogNorm(vmin=max(float(shaded.min()), 1e-4 * high), vmax=high)


def _draw_chart(ax: Axes, result: Result, options: FigureOptions, slow_name: str,
                norm: LogNorm | None) -> bool:
    """One chart panel; True if an interval's growth rate was not sampled (grey)."""
    data = result.data
    x = np.asarray(data["forcing_frequency"], dtype=float)
    y = np.asarray(data[slow_name], dtype=float)
    growth = ordered(result, "growth_rate", [slow_name, "forcing_frequency"]).astype(float)
    stable = ordered(result, "stable", [slow_name, "forcing_frequency"])
    unstable = (stable == 0) & (growth > 0)
    unsampled = False
    if "unstable_lo" in data:
        unsampled = _draw_intervals(ax, data, x, y, growth, unstable, norm)
    elif norm is not None:
        # no located edges (a 3-axis sweep): the unstable grid points themselves
        shaded = np.where(unstable, growth, np.nan)
        ax.pcolormesh(x, y, shaded, shading="nearest", cmap=_CMAP, norm=norm,
                      rasterized=True, antialiased=False)

    labels, kinds = _loci(result)
    if "locus_frequency" in data and labels:
        loci = ordered(result, "locus_frequency", [slow_name, "locus"]).astype(float)
        positions, numbers = [], []
        for index, _label in enumerate(labels):
            curve = loci[:, index]
            visible = np.isfinite(curve) & (curve >= x.min()) & (curve <= x.max())
            if not visible.any():
                continue
            resonance = index < len(kinds) and kinds[index] == 0
            ax.plot(curve, y, linestyle=":" if resonance else "--", color="#0072B2",
                    linewidth=0.6, zorder=2)
            # numbered below the frame at the lowest row, where the loci are
            # farthest apart; the key under the chart spells them out
            first = np.nonzero(visible)[0][0]
            positions.append(float(curve[first]))
            numbers.append(str(index + 1))
        place_labels(ax, positions, numbers, "#0072B2", options.style.small, side="bottom")
        # the frequency scale goes on top, clear of the numbers
        ax.xaxis.set_ticks_position("both")
        ax.xaxis.set_tick_params(labeltop=True, labelbottom=False)
        ax.xaxis.set_label_position("top")

    critical = result.attrs.get("critical_thrust")
    # the rows' extent in ascending terms (an axis may be swept downwards)
    y_min, y_max = float(np.min(y)), float(np.max(y))
    if slow_name == "thrust" and critical is not None and np.isfinite(float(critical)) \
            and y_min <= float(critical) <= y_max + 0.1 * (y_max - y_min):
        ax.axhline(float(critical), color="#D55E00", linewidth=0.9)
        # a structure case states it in N (docs/models/structure.md)
        text = (rf"critical thrust (Part I) $T_0$ = {si_value_text(float(critical), 'N')}"
                if "reference_thrust" in result.attrs
                else rf"critical thrust (Part I) $\bar T_0 = {float(critical):.2f}$")
        ax.annotate(text,
                    (x[-1], float(critical)), xytext=(-3, -3), textcoords="offset points",
                    ha="right", va="top", fontsize=options.style.small, color="#D55E00",
                    bbox={"facecolor": "white", "edgecolor": "none", "pad": 0.8},
                    zorder=4)
    if x.size > 1:  # one frequency: Matplotlib picks a span around it
        ax.set_xlim(x[0], x[-1])
    # half a row beyond the first and last rows, in the axis's own scale (a
    # linear half-step went below zero on a log axis: no figure at all)
    if y.size < 2:
        low, high = (y_min / 1.5, y_max * 1.5) if slow_name in options.log_axes and y_min > 0 \
            else (y_min - max(0.5, 0.05 * abs(y_min)), y_max + max(0.5, 0.05 * abs(y_max)))
    elif slow_name in options.log_axes:
        ratio = np.sqrt(np.sort(y)[1] / y_min)
        low, high = y_min / ratio, y_max * np.sqrt(y_max / np.sort(y)[-2])
    else:
        half_row = 0.5 * float(np.min(np.abs(np.diff(y))))
        low, high = y_min - half_row, y_max + half_row
    near = critical is not None and np.isfinite(float(critical)) and \
        float(critical) <= high + 0.1 * (high - low)
    if slow_name == "thrust" and near and critical is not None:
        high = max(high, float(critical) * 1.02)
    ax.set_ylim((low, high) if y[0] <= y[-1] else (high, low))  # the sweep's direction
    if not (np.asarray(stable) == 0).any() and "unstable_lo" not in data:
        ax.text(0.5, 0.5, "no unstable grid point", transform=ax.transAxes, ha="center",
                va="center", fontsize=options.style.small, color="0.4")
    ax.set_xlabel(axis_label(result, "forcing_frequency"))
    ax.set_ylabel(axis_label(result, slow_name))
    set_scale(ax, options, x="forcing_frequency", y=slow_name)
    return unsampled


def _draw_intervals(ax: Axes, data: dict[str, np.ndarray], x: np.ndarray, y: np.ndarray,
                    growth: np.ndarray, unstable: np.ndarray, norm: LogNorm | None) -> bool:
    """Each row's located unstable intervals as a bar coloured by its growth rate.

    A bar is as thick as the row spacing allows (at most 4 pt), so fine rows
    merge into regions while coarse rows stay separate lines: what was
    computed, with no staircase between rows.  Its colour is the largest growth
    rate at the grid points inside it (or at the nearest grid point, for an
    interval narrower than the grid step); the edges are black dots, so a
    region narrower than a bar's length still shows.
    """
    from matplotlib import colormaps
    from matplotlib.collections import LineCollection

    lower = np.asarray(data["unstable_lo"], dtype=float)
    upper = np.asarray(data["unstable_hi"], dtype=float)
    rows = np.broadcast_to(y[:, None], lower.shape)
    finite = np.isfinite(lower) & np.isfinite(upper)
    values = np.full(lower.shape, np.nan)
    for row, slot in zip(*np.nonzero(finite), strict=True):
        inside = (x >= lower[row, slot]) & (x <= upper[row, slot]) & unstable[row]
        if inside.any():
            values[row, slot] = growth[row, inside].max()
        else:
            nearest = int(np.argmin(np.abs(x - 0.5 * (lower[row, slot] + upper[row, slot]))))
            if unstable[row, nearest]:
                values[row, slot] = growth[row, nearest]
    figure = ax.get_figure()
    height_points = ax.get_position().height * figure.get_figheight() * 72.0  # type: ignore[union-attr]
    spacing = float(np.min(np.diff(y))) if y.size > 1 else 1.0
    span = float(y[-1] - y[0]) + spacing
    width = float(np.clip(0.9 * height_points * spacing / span, 0.8, 4.0))
    segments = np.stack([np.stack([lower[finite], rows[finite]], axis=-1),
                         np.stack([upper[finite], rows[finite]], axis=-1)], axis=1)
    # growth unknown between grid points: dark grey
    cmap = colormaps[_CMAP].with_extremes(bad="0.25")
    bars = LineCollection(list(segments), linewidths=width, capstyle="butt", cmap=cmap,
                          norm=norm, zorder=3, antialiased=False)
    bars.set_array(np.ma.masked_invalid(values[finite]))
    ax.add_collection(bars)
    unsampled = bool(np.isnan(values[finite]).any())
    ax.plot(np.concatenate([lower[finite], upper[finite]]),
            np.concatenate([rows[finite], rows[finite]]), "k.", markersize=1.0,
            markeredgewidth=0, zorder=4, antialiased=False)
    return unsampled


def _locus_key(figure: Figure, result: Result, columns: int, unsampled: bool) -> None:
    """The numbered loci spelled out: a legend table under the chart."""
    labels, kinds = _loci(result)
    if "locus_frequency" not in result.data or not labels:
        return
    x = np.asarray(result.data["forcing_frequency"], dtype=float)
    loci = np.asarray(result.data["locus_frequency"], dtype=float)
    locus_axis = result.dims["locus_frequency"].index("locus")
    # a structure's chart is in Hz: the key in the axis's f, not Ω̄ = Ω/ω1
    forcing, symbol = ((r"$f$", "f") if "reference_thrust" in result.attrs
                       else (r"$\bar\Omega$", r"\omega"))
    handles: list[Any] = []
    for index, label in enumerate(labels):
        curve = np.take(loci, index, axis=locus_axis)
        if not (np.isfinite(curve) & (curve >= x.min()) & (curve <= x.max())).any():
            continue
        handles.append(Line2D([], [], ls="none",
                              label=f"{index + 1}: {forcing} = {locus_mathtext(label, symbol)}"))
    resonance = any(k == 0 for k in kinds)
    handles += [Line2D([], [], color="#0072B2", ls="--", lw=0.6, label="Mettler locus")]
    if resonance:
        handles.append(Line2D([], [], color="#0072B2", ls=":", lw=0.6, label="resonance"))
    handles.append(Line2D([], [], color="#D7301F", lw=2.5, marker=".", ms=2.5, mfc="black",
                          mec="black", label="located unstable interval of a row"))
    if unsampled:
        handles.append(Line2D([], [], color="0.25", lw=2.5,
                              label="interval between grid points (growth not sampled)"))
    figure.legend(handles=handles, loc="outside lower center", ncol=columns, frameon=False,
                  handlelength=1.2, columnspacing=1.0, handletextpad=0.3)


def _title(result: Result) -> str:
    # with a structure the axial dynamics are its bar's: no ω̄L to state
    fixed = tuple(n for n in _FIXED if not (n == "longitudinal_frequency"
                                            and "reference_thrust" in result.attrs))
    details = fixed_text(result, fixed)
    if result.parameters.get("basis", "free-free") != "free-free":
        details += f", {result.parameters['basis']} basis"
    extra = slice_title(result)
    return two_lines("Stability under pulsating thrust",
                     ", ".join(p for p in (details, extra) if p))


@with_si_prefixes
def draw_pulsating(result: Result, options: FigureOptions) -> Figure:
    """Draw the chart: Ω̄ across, the other axis up, regions from located edges.

    The growth rate of each unstable grid point is shaded (log colour bar);
    the located unstable interval of every row is a thin black line with dots
    at its edges, so regions narrower than the grid step still show; Mettler
    loci are dashed (resonances dotted), numbered above the frame and spelled
    out below; the Part-I critical thrust is marked.
    """
    result = apply_figure_slice(result, options)
    axes_names = list(result.dims.get("growth_rate", result.axes))
    if "forcing_frequency" not in axes_names or len(axes_names) == 1:
        return draw_generic(result, options, "growth_rate", _title(result),
                            x_axis="forcing_frequency")
    others = [name for name in axes_names if name != "forcing_frequency"]
    slow_name = others[-1]
    norm = _growth_norm(result)
    if len(others) == 1:
        figure = Figure(figsize=(options.style.page_width, 0.7 * options.style.page_width),
                        layout="constrained")
        ax = figure.add_subplot()
        unsampled = _draw_chart(ax, result, options, slow_name, norm)
        panels = [ax]
    else:
        panel_axis = others[0]
        values = np.asarray(result.data[panel_axis])
        columns = min(values.size, 2)
        rows = int(np.ceil(values.size / columns))
        figure = Figure(figsize=(options.style.page_width,
                                 rows * 0.42 * options.style.page_width + 1.2),
                        layout="constrained")
        grid = figure.subplots(rows, columns, squeeze=False, sharex=True, sharey=True)
        panels = []
        unsampled = False
        for index, ax in enumerate(grid.flat):
            if index >= values.size:
                ax.set_visible(False)
                continue
            part = slice_result(result, panel_axis, index)
            unsampled = _draw_chart(ax, part, options, slow_name, norm) or unsampled
            ax.set_title(parameter_text(panel_axis, part.parameters[panel_axis], result),
                         pad=2.5 * options.style.small)
            if index % columns:
                ax.set_ylabel("")
            if index >= columns:
                ax.set_xlabel("")
            panels.append(ax)
    if norm is not None:
        figure.colorbar(ScalarMappable(norm=norm, cmap=_CMAP), ax=panels,
                        label=_GROWTH_LABEL, shrink=0.9)
    _locus_key(figure, result, columns=4 if options.style.name == "paper" else 3,
               unsampled=unsampled)
    figure.suptitle(_title(result))
    return figure


def plot_pulsating(result: Result, path: str | Path) -> None:
    """Draw :func:`draw_pulsating` into ``path``."""
    options = figure_options(result)
    with style_context(options):
        draw_pulsating(result, options).savefig(path, dpi=DPI)
