"""Diagrams of the beam-thrust model: frequency-thrust curves, critical thrust.

Both read a stored :class:`~stabmap.result.Result` and recompute no physics
(Beal 1965, "Dynamic stability of a flexible missile under constant and
pulsating thrusts", Figs. 2, 3, 4, 6 style).  The layout follows the axes the
result has: frequency against thrust when thrust is swept (panels by a
further axis), otherwise frequency of each mode against the swept parameter.
"""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from stabmap.plots.common import (
    DPI,
    FigureOptions,
    apply_figure_slice,
    axis_label,
    figure_options,
    fixed_text,
    line_styles,
    new_figure,
    ordered,
    parameter_text,
    place_labels,
    set_scale,
    slice_title,
    style_context,
    two_lines,
    with_si_prefixes,
)
from stabmap.result import Result

# |Im ω̄²| above this fraction of max(1, |ω̄²|) is a coalesced (complex) root,
# the same threshold the model uses to classify stability
_IMAG_FRACTION = 1e-9
_FREQUENCY_LABEL = r"frequency $\bar\omega = \omega/\omega_1$"
# the parameters each analysis depends on, named in titles when fixed
_FIXED = {"constant": ("modes", "thrust", "control_gain", "sensor_station"),
          "critical": ("modes", "control_gain", "sensor_station")}


def _hertz(result: Result) -> float:
    """Hz per unit ω̄ for a structure case (ω_ref/2π), 1 for the uniform beam."""
    reference = result.attrs.get("reference_frequency")
    return float(reference) / (2.0 * np.pi) if reference is not None else 1.0


def _frequency_label(result: Result) -> str:
    return "frequency [Hz]" if "reference_frequency" in result.attrs else _FREQUENCY_LABEL


def _frequency_curves(real: np.ndarray, imag: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ω̄ where ω̄² is real positive, Re √ω̄² where complex; coalescence markers."""
    omega_sq = real + 1j * imag
    complex_ = np.abs(imag) > _IMAG_FRACTION * np.maximum(1.0, np.abs(omega_sq))
    with np.errstate(invalid="ignore"):
        real_frequency = np.where(~complex_ & (real > 0), np.sqrt(np.abs(real)), np.nan)
    coalesced_frequency = np.where(complex_, np.sqrt(omega_sq).real, np.nan)
    return real_frequency, coalesced_frequency, complex_


def _title(result: Result, what: str, extra: str = "") -> str:
    fixed = fixed_text(result, _FIXED.get(result.analysis, ()))
    basis = result.parameters.get("basis", "free-free")
    if basis != "free-free":
        fixed += (", " if fixed else "") + f"{basis} basis"
    return two_lines(what, ", ".join(p for p in (fixed, extra) if p))


def _family_styles(count: int) -> list[dict[str, Any]]:
    """Colour plus marker per family: solid/dotted already mean real/coalesced."""
    styles = line_styles(max(count, 1))
    markers = (None, "o", "s", "^", "v", "D", "x", "+")
    return [{"color": style["color"], "marker": markers[index % len(markers)],
             "markevery": 0.12, "markersize": 3.0, "markerfacecolor": "none"}
            for index, style in enumerate(styles)]


def _draw_thrust_panel(ax: Axes, result: Result, families: list[tuple[int, ...]],
                       others: list[str], options: FigureOptions,
                       styles: list[dict[str, Any]]) -> tuple[float, int, set[str]]:
    """Frequency curves of each family on one panel.

    Returns the y range wanted, the number of curves starting above it and
    which of "coalesced"/"critical" were drawn (legend entries only for those).
    """
    thrust = np.asarray(result.data["thrust"], dtype=float)
    order = others + ["thrust", "mode"]
    real = ordered(result, "omega_sq_real", order)
    imag = ordered(result, "omega_sq_imag", order)
    critical = ordered(result, "critical_thrust", others) if "critical_thrust" in \
        result.data else None
    y_top, starts = 0.0, []
    marks: dict[str, list[int]] = {}
    drawn: set[str] = set()
    ends: list[tuple[float, float, str]] = []  # curve names of a single family
    hertz = _hertz(result)  # a structure case draws Hz (ω̄ ω_ref/2π)
    for family, style in zip(families, styles, strict=True):
        re, im = real[family], imag[family]
        frequency, coalesced, complex_ = _frequency_curves(re, im)
        frequency, coalesced = frequency * hertz, coalesced * hertz
        for mode in range(re.shape[-1]):
            if np.all(np.nan_to_num(re[:, mode], nan=0.0) == 0.0):
                continue  # rigid-body curve (or padding)
            ax.plot(thrust, frequency[:, mode], color=style["color"], lw=1.0)
            ax.plot(thrust, coalesced[:, mode], color=style["color"], lw=0.8, ls=":")
            born = np.nonzero(complex_[1:, mode] & ~complex_[:-1, mode])[0] + 1
            ax.plot(thrust[born], coalesced[born, mode], "o", color=style["color"], ms=3.5,
                    mfc="none")
            first = frequency[0, mode]
            if np.isfinite(first):
                starts.append(float(first))
            if np.isfinite(coalesced[:, mode]).any():
                drawn.add("coalesced")
            finite = np.nonzero(np.isfinite(frequency[:, mode]))[0]
            if len(families) == 1 and finite.size:
                # Beal's names: (B) the control (rigid-body) root rising from 0,
                # (1), (2) ... the elastic ones in order of their start
                start = float(frequency[finite[0], mode])
                # elastic roots start at ω̄ >= 1 (ω̄ = ω/ω1), the control root near 0
                rank = sum(1 for _, s0, _ in ends if s0 >= 0.5 * hertz) + 1
                name = "B" if start < 0.5 * hertz else str(rank)
                ends.append((float(thrust[finite[0]]), start,
                             rf"$\bar\omega_{{({name})}}$"))
        # marker glyphs along the lowest curve only: tell families apart in greyscale
        if style["marker"] is not None:
            lowest = np.nanmin(np.where(np.isfinite(frequency), frequency, np.inf), axis=1)
            lowest = np.where(np.isfinite(lowest), lowest, np.nan)
            ax.plot(thrust, lowest, ls="none", color=style["color"], marker=style["marker"],
                    markevery=style["markevery"], ms=style["markersize"], mfc="none")
        if critical is not None and np.isfinite(critical[family]):
            value = float(critical[family])
            ax.axvline(value, color=style["color"], ls="-.", lw=0.6)
            drawn.add("critical")
            text = f"{value:.4g}" if hertz != 1.0 else f"{value:.2f}"
            marks.setdefault(text, []).append(families.index(family))
        # y range: up to the start of the highest curve that ever coalesces
        # (slots ascend at the first thrust), at least the two lowest curves
        initial = np.where(np.isfinite(frequency[0]), frequency[0], 0.0)
        coalescing = np.nonzero(complex_.any(axis=0))[0]
        highest = max(coalescing.max() if coalescing.size else 0, 2)
        y_top = max(y_top, 1.15 * float(np.max(initial[: highest + 1], initial=0.0)),
                    1.15 * float(np.nanmax(coalesced, initial=0.0)))
    # each curve named where it starts (the curves are farthest apart at zero
    # thrust); curves starting above the frame are counted in the legend instead
    for x_start, y_start, text in ends:
        if y_start <= y_top:
            ax.annotate(text, (x_start, y_start), textcoords="offset points",
                        xytext=(3, 1.5), va="bottom", ha="left",
                        fontsize=options.style.small, color=styles[0]["color"])
    # the uniform beam's Euler load; a structure case has none (thrust in N)
    euler = float(result.attrs.get("euler_load", np.pi**2)) if hertz == 1.0 else np.nan
    ax.set_xlim(thrust[0], thrust[-1])
    if thrust[0] <= euler <= thrust[-1]:
        ax.axvline(euler, color="0.5", ls="--", lw=0.6)
    # critical-thrust labels in their line's colour, staggered above the frame;
    # equal values of several families (coinciding lines) once, in black
    texts, positions, colours = [], [], []
    for text, members in marks.items():
        positions.append(float(text))
        texts.append(text)
        colours.append(styles[members[0]]["color"] if len(members) == 1 else "black")
    if thrust[0] <= euler <= thrust[-1]:
        positions.append(euler)
        texts.append(r"$\pi^2$")
        colours.append("0.4")
    place_labels(ax, positions, texts, colours, options.style.small)
    clipped = sum(1 for value in starts if value > y_top) if y_top > 0 else 0
    ax.set_xlabel(axis_label(result, "thrust"))
    set_scale(ax, options, x="thrust")
    ax.grid(alpha=0.3)
    return y_top, clipped, drawn


def _draw_against_thrust(result: Result, options: FigureOptions) -> Figure:
    dims = result.dims["omega_sq_real"]
    others = [name for name in dims if name not in ("thrust", "mode")]
    panel_axis = others[0] if len(others) >= 2 else None
    colour_axes = [n for n in others if n != panel_axis]
    panel_values = list(np.asarray(result.data[panel_axis])) if panel_axis else [None]
    count = len(panel_values)
    columns = min(count, 2)
    rows = int(np.ceil(count / columns))
    width = "column" if count == 1 else "page"
    figure = new_figure(options, width, height=(
        0.78 * options.style.column_width if count == 1
        else rows * 0.36 * options.style.page_width + 0.6))
    axes = figure.subplots(rows, columns, squeeze=False, sharey=True, sharex=True)
    colour_count = int(np.prod([len(result.data[n]) for n in colour_axes], dtype=int))
    styles = _family_styles(colour_count)
    y_top, clipped = 0.0, 0
    shown: set[str] = set()
    for p in range(rows * columns):
        ax = axes.flat[p]
        if p >= count:
            ax.set_visible(False)
            continue
        families = list(itertools.product(*[range(len(result.data[n])) for n in others]))
        families = [f for f in families if panel_axis is None or f[0] == p]
        top, hidden, kinds = _draw_thrust_panel(ax, result, families, others, options,
                                                styles)
        shown |= kinds
        y_top, clipped = max(y_top, top), max(clipped, hidden)
        if panel_axis:
            ax.set_title(parameter_text(panel_axis, panel_values[p], result), pad=
                         3.2 * options.style.small)
        if p % columns == 0:
            ax.set_ylabel(_frequency_label(result))
        if p < count - columns:
            ax.set_xlabel("")
    axes[0, 0].set_ylim(0.0, y_top if y_top > 0 else None)
    handles: list[Any] = []
    families = list(itertools.product(*[range(len(result.data[n])) for n in colour_axes]))
    if len(families) > 1:
        for family, style in zip(families, styles, strict=True):
            label = ", ".join(parameter_text(n, np.asarray(result.data[n])[i], result)
                              for n, i in zip(colour_axes, family, strict=True))
            handles.append(Line2D([], [], color=style["color"], marker=style["marker"],
                                  mfc="none", ms=3.0, label=label))
    if "coalesced" in shown:
        handles.append(Line2D([], [], color="0.3", ls=":",
                              label="coalesced pair, Re $\\bar\\omega$"))
    if "critical" in shown:
        handles.append(Line2D([], [], color="0.3", ls="-.", lw=0.6, label="critical thrust"))
    if clipped:
        handles.append(Line2D([], [], ls="none", label=f"{clipped} curve"
                              f"{'s start' if clipped > 1 else ' starts'} above "
                              + (f"{y_top:.3g} Hz" if _hertz(result) != 1.0
                                 else rf"$\bar\omega$ = {y_top:.3g}")))
    if handles:
        figure.legend(handles=handles, loc="outside lower center",
                      ncol=2 if count == 1 else 4, frameon=False)
    figure.suptitle(_title(result, "Frequency against thrust", slice_title(result)))
    return figure


def _draw_without_thrust(result: Result, options: FigureOptions) -> Figure:
    """Frequency of each elastic mode against the swept parameter(s)."""
    axes_names = [n for n in result.dims["omega_sq_real"] if n != "mode"]
    x_axis = axes_names[-1]
    others = axes_names[:-1]
    x = np.asarray(result.data[x_axis], dtype=float)
    real = ordered(result, "omega_sq_real", others + [x_axis, "mode"])
    imag = ordered(result, "omega_sq_imag", others + [x_axis, "mode"])
    families = list(itertools.product(*[range(len(result.data[n])) for n in others]))
    modes = real.shape[-1]
    figure = new_figure(options, "column", aspect=0.85)
    ax = figure.add_subplot()
    styles = line_styles(max(modes, len(families)))
    for f, family in enumerate(families):
        frequency, coalesced, _ = _frequency_curves(real[family], imag[family])
        frequency, coalesced = frequency * _hertz(result), coalesced * _hertz(result)
        prefix = ", ".join(parameter_text(n, np.asarray(result.data[n])[i], result)
                           for n, i in zip(others, family, strict=True))
        labelled = False
        for mode in range(modes):
            if np.all(np.nan_to_num(real[family][:, mode], nan=0.0) == 0.0):
                continue  # rigid-body curve (or padding)
            style = styles[f if len(families) > 1 else mode]
            if len(families) > 1:
                label = None if labelled else prefix
            else:
                label = rf"$\bar\omega_{{{mode}}}$"
            labelled = True
            ax.plot(x, frequency[:, mode], **{**style, "marker": style["marker"] or "."},
                    label=label)
            ax.plot(x, coalesced[:, mode], color=style["color"], ls=":", lw=0.8)
    ax.set_xlabel(axis_label(result, x_axis))
    ax.set_ylabel(_frequency_label(result))
    set_scale(ax, options, x=x_axis)
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    figure.legend(loc="outside lower center", ncol=3, frameon=False)
    figure.suptitle(_title(result, "Frequencies", slice_title(result)))
    return figure


@with_si_prefixes
def draw_constant(result: Result, options: FigureOptions) -> Figure:
    """Frequency ω̄ = ω/ω1 of the ``constant`` analysis.

    With a thrust axis: ω̄ against T̄0 (Beal Figs. 2-4, 6), solid real
    frequencies, dotted Re √ω̄² of a coalesced pair, circles at coalescence,
    dash-dot the located critical thrust of each family (labelled above the
    frame), grey dashed the Euler load π²; a further axis gives panels,
    another the colours.  Without one: each mode's ω̄ against the fastest
    swept axis.  The rigid-body curve ω̄ ≡ 0 is left out, as in the paper.
    """
    result = apply_figure_slice(result, options)
    if "thrust" in result.dims.get("omega_sq_real", ()):
        return _draw_against_thrust(result, options)
    return _draw_without_thrust(result, options)


def plot_constant(result: Result, path: str | Path) -> None:
    """Draw :func:`draw_constant` into ``path``."""
    options = figure_options(result)
    with style_context(options):
        draw_constant(result, options).savefig(path, dpi=DPI)


_MARKERS = {0: "x", 1: "o", 2: "s"}
_MECHANISMS = {0: "none found", 1: "coalescence", 2: "frequency through zero"}


@with_si_prefixes
def draw_critical(result: Result, options: FigureOptions) -> Figure:
    """Critical thrust against N (or the fastest axis), one line per other value.

    Marker shape gives the mechanism; grey lines the Euler load π² and
    Silverberg's N → ∞ limit for the controlled beam.
    """
    result = apply_figure_slice(result, options)
    dims = result.dims["critical_thrust"]
    axes_names = list(dims)  # sweep order, slowest first
    x_name = "modes" if "modes" in axes_names else axes_names[-1]
    others = [n for n in axes_names if n != x_name]
    critical = ordered(result, "critical_thrust", others + [x_name]).astype(float)
    mechanism = ordered(result, "mechanism", others + [x_name])
    x = np.asarray(result.data[x_name], dtype=float)
    figure = new_figure(options, "column", aspect=0.9)
    ax = figure.add_subplot()
    families = list(itertools.product(*[range(len(result.data[n])) for n in others]))
    styles = line_styles(len(families))
    for family, style in zip(families, styles, strict=True):
        label = ", ".join(parameter_text(n, np.asarray(result.data[n])[i], result)
                          for n, i in zip(others, family, strict=True))
        ax.plot(x, critical[family], color=style["color"], ls=style["linestyle"], lw=0.9,
                label=label or None)
        for code, marker in _MARKERS.items():
            pick = mechanism[family] == code
            if pick.any():
                ax.plot(x[pick], critical[family][pick], marker, color=style["color"], ms=3.5,
                        mfc="none" if code == 1 else style["color"], ls="none")
    for code, marker in _MARKERS.items():
        if (mechanism == code).any():
            ax.plot([], [], marker, color="k", mfc="none" if code == 1 else "k", ls="none",
                    label=_MECHANISMS[code])
    for key, text in (("euler_load", r"Euler load $\pi^2$"),
                      ("silverberg_limit", r"Silverberg limit, $N\to\infty$")):
        if key in result.attrs:
            ax.axhline(float(result.attrs[key]), color="0.5", ls="--", lw=0.6)
            # below its line: the controlled beam's curve converges onto it from above
            ax.annotate(f"{text} = {float(result.attrs[key]):.2f}",
                        (1.0, float(result.attrs[key])), xycoords=("axes fraction", "data"),
                        textcoords="offset points", xytext=(-2, -2), ha="right", va="top",
                        color="0.3", fontsize=options.style.small)
    ax.set_xlabel(axis_label(result, x_name))
    if x_name == "modes":
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylabel(r"critical thrust $T_{cr}$ [N]" if "reference_thrust" in result.attrs
                  else r"critical thrust $\bar T_{cr}$")
    finite = critical[np.isfinite(critical)]
    if x_name in options.log_axes:
        ax.set_xscale("log")
    ax.set_yscale("log" if finite.size and finite.max() > 4 * finite.min() else "linear")
    ax.grid(alpha=0.3, which="both")
    figure.legend(loc="outside lower center", ncol=2, frameon=False)
    figure.suptitle(_title(result, "Critical thrust", slice_title(result)))
    return figure


def plot_critical(result: Result, path: str | Path) -> None:
    """Draw :func:`draw_critical` into ``path``."""
    options = figure_options(result)
    with style_context(options):
        draw_critical(result, options).savefig(path, dpi=DPI)
